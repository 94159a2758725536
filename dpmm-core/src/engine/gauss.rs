//! Allocation-free Gaussian algebra of the sparse sampler's hot loop: the
//! marginal of one trajectory with `beta ~ N(0, sigma2 diag(tau2))`
//! integrated out, and the Gaussian posterior of `beta`, sharing one
//! Cholesky factor (MATH.md sections 4 and 6).
//!
//! With `A = X'X + diag(tau2)^-1 = L L'` and `z = L^-1 X'Y`:
//!
//! ```text
//! log N(Y | 0, s2 (I + X D X')) = -n/2 log(2 pi s2) - 1/2 (log det A + sum_j log tau2_j)
//!                                 - (Y'Y - ||z||^2) / (2 s2)
//! beta | Y, tau2 ~ N(L^-T z, s2 A^-1):   beta = L^-T (z + sqrt(s2) e),  e ~ N(0, I)
//! ```
//!
//! since `det(I + D^1/2 X'X D^1/2) = det(D) det(A)`. `tau2_j = +inf` (a flat
//! prior, `lambda = 0`) contributes `0` to `A` and is excluded from the
//! determinant (the marginal is then improper and only the posterior is used).
//! These are the same formulas as [`crate::marginal::gaussian`], fused so that
//! the factor computed for an auxiliary's weight is reused to draw its `beta`.

use super::batch::{TW, cholesky_bordered};
use crate::data::SuffStats;
use crate::error::{DpmmError, Result};
use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// A Cholesky factor of `A = X'X + diag(tau2)^-1` with `z = L^-1 X'Y`,
/// computed as the blocked Cholesky of the bordered matrix
/// `[A, X'Y; Y'X, Y'Y]` (`super::batch::cholesky_bordered`): its last row
/// is `z'` and its last pivot `Y'Y - ||z||^2`.
#[derive(Debug, Clone)]
pub(crate) struct GaussFactor {
    p: usize,
    /// Leading dimension: `p + 1` rounded up to a multiple of eight.
    ld: usize,
    /// Column-major `ld x ld`: the factor `L` in the lower triangle of the
    /// leading `p x p` block, `z'` in row `p`; rows past `p` stay zero.
    m: Vec<f64>,
    /// `log det A`.
    ln_det: f64,
    /// `sum_j log tau2_j` over finite `tau2_j`.
    ln_det_d: f64,
    /// `Y'Y - ||z||^2`.
    schur: f64,
}

impl GaussFactor {
    pub(crate) fn new(p: usize) -> Self {
        let ld = padded_ld(p);
        Self {
            p,
            ld,
            m: vec![0.0; ld * ld],
            ln_det: 0.0,
            ln_det_d: 0.0,
            schur: 0.0,
        }
    }

    /// Number of coefficients `p`.
    pub(crate) fn p(&self) -> usize {
        self.p
    }

    /// Factor `A` for `stats` and `tau2` (no allocation). Errors if `A` is
    /// not positive definite (only possible with `tau2 = +inf` and a
    /// rank-deficient `X'X`).
    pub(crate) fn factor(&mut self, stats: &SuffStats, tau2: &[f64]) -> Result<()> {
        // compiled for the best instruction set found at run time
        pulp::Arch::new().dispatch(FactorOp {
            f: self,
            stats,
            tau2,
        })
    }

    #[inline(always)]
    fn factor_inner(&mut self, stats: &SuffStats, tau2: &[f64]) -> Result<()> {
        let (p, ld) = (self.p, self.ld);
        debug_assert_eq!(stats.p(), p);
        for (j, col) in stats.xtx.column_iter().enumerate() {
            self.m[j * ld..j * ld + p].copy_from_slice(col.as_slice());
            self.m[j * ld + p] = stats.xty[j];
        }
        self.m[p * ld + p] = stats.yty;
        let mut ln_det_d = LnProd::new();
        for (j, &t) in tau2.iter().enumerate().take(p) {
            if t.is_finite() {
                self.m[j * ld + j] += 1.0 / t;
                ln_det_d.push(t);
            }
        }
        self.ln_det_d = ln_det_d.finish();
        let mut res = [(0.0, 0.0)];
        cholesky_bordered(&mut self.m, ld, p, &mut res)?;
        (self.ln_det, self.schur) = res[0];
        Ok(())
    }

    /// The integrated marginal (module formula) for the factored statistics.
    pub(crate) fn ln_marginal(&self, stats: &SuffStats, sigma2: f64) -> f64 {
        let n = stats.n as f64;
        let quad = self.schur.max(0.0);
        -0.5 * n * (2.0 * std::f64::consts::PI * sigma2).ln()
            - 0.5 * (self.ln_det + self.ln_det_d)
            - quad / (2.0 * sigma2)
    }

    /// `Y'(I + X D X')^-1 Y = Y'Y - (X'Y)' A^-1 X'Y` (clamped at `0`) for
    /// the factored statistics: the quadratic form of the marginal, which
    /// makes a noise variance's conditional with `beta` integrated out
    /// inverse gamma with scale `b + residual / 2`.
    pub(crate) fn residual(&self) -> f64 {
        self.schur.max(0.0)
    }

    /// `x = L^-T x` in place.
    fn backward_solve(&self, x: &mut [f64]) {
        backward_solve_ld(&self.m, self.ld, self.p, x);
    }

    /// The posterior mean `A^-1 X'Y = L^-T z` into `out`.
    pub(crate) fn mean_beta(&self, out: &mut DVector<f64>) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.m[j * self.ld + self.p];
        }
        self.backward_solve(out.as_mut_slice());
    }

    /// Draw `beta` from the posterior `N(A^-1 X'Y, sigma2 A^-1)` into `out`.
    pub(crate) fn draw_beta<R: Rng + ?Sized>(
        &self,
        sigma2: f64,
        rng: &mut R,
        out: &mut DVector<f64>,
    ) {
        let s = sigma2.sqrt();
        for (j, o) in out.iter_mut().enumerate() {
            let e: f64 = StandardNormal.sample(rng);
            *o = self.m[j * self.ld + self.p] + s * e;
        }
        self.backward_solve(out.as_mut_slice());
    }
}

/// [`GaussFactor::factor`] as a [`pulp::WithSimd`] operation.
struct FactorOp<'a> {
    f: &'a mut GaussFactor,
    stats: &'a SuffStats,
    tau2: &'a [f64],
}

impl pulp::WithSimd for FactorOp<'_> {
    type Output = Result<()>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Result<()> {
        self.f.factor_inner(self.stats, self.tau2)
    }
}

/// `sum_j log x_j` for positive finite `x_j`, with one logarithm per many
/// terms: the factors are multiplied while the product stays in
/// `[1e-200, 1e200]` (factors outside `[1e-100, 1e100]` are logged at once).
#[derive(Debug, Clone, Copy)]
pub(crate) struct LnProd {
    ln: f64,
    prod: f64,
}

impl LnProd {
    #[inline(always)]
    pub(crate) fn new() -> Self {
        Self { ln: 0.0, prod: 1.0 }
    }
    #[inline(always)]
    pub(crate) fn push(&mut self, x: f64) {
        if (1e-100..=1e100).contains(&x) {
            self.prod *= x;
            if !(1e-200..=1e200).contains(&self.prod) {
                self.ln += self.prod.ln();
                self.prod = 1.0;
            }
        } else {
            self.ln += x.ln();
        }
    }
    #[inline(always)]
    pub(crate) fn finish(&self) -> f64 {
        self.ln + self.prod.ln()
    }
}

/// Solve `L x = b` in place, `L` the lower factor of the leading `n x n`
/// block of a column-major buffer with leading dimension `ld` (the layout of
/// `super::batch::cholesky_bordered`).
pub(crate) fn forward_solve_ld(m: &[f64], ld: usize, n: usize, x: &mut [f64]) {
    for k in 0..n {
        let xk = x[k] / m[k * ld + k];
        x[k] = xk;
        for (xi, lik) in x[k + 1..n].iter_mut().zip(&m[k * ld + k + 1..k * ld + n]) {
            *xi -= lik * xk;
        }
    }
}

/// Solve `L' x = b` in place (same layout as [`forward_solve_ld`]).
pub(crate) fn backward_solve_ld(m: &[f64], ld: usize, n: usize, x: &mut [f64]) {
    for k in (0..n).rev() {
        let col = &m[k * ld + k + 1..k * ld + n];
        let s: f64 = col.iter().zip(&x[k + 1..n]).map(|(a, b)| a * b).sum();
        x[k] = (x[k] - s) / m[k * ld + k];
    }
}

/// Leading dimension of the bordered `(n + 1) x (n + 1)` buffers: `n + 1`
/// rounded up to a multiple of eight.
pub(crate) fn padded_ld(n: usize) -> usize {
    (n + 1).div_ceil(TW) * TW
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::LinearSystem;
    use rand::SeedableRng;

    fn system(n: usize, p: usize) -> LinearSystem {
        let x = DMatrix::from_fn(n, p, |r, c| {
            ((r * 31 + c * 17) % 11) as f64 / 5.0 - 1.0 + 0.3 * c as f64
        });
        let y = DVector::from_fn(n, |r, _| ((r * 13) % 7) as f64 / 3.0 - 1.0);
        LinearSystem::new("t", y, x).unwrap()
    }

    /// The fused marginal equals the dense n x n formula
    /// `log N(Y | 0, s2 (I + X D X'))` to 1e-10 (also with n < p).
    #[test]
    fn marginal_matches_dense_formula() {
        for (n, p) in [(9, 3), (5, 8)] {
            let sys = system(n, p);
            let s = sys.suff_stats();
            let tau2 = DVector::from_fn(p, |j, _| 0.3 + 0.7 * j as f64);
            let s2 = 0.8;
            let mut f = GaussFactor::new(p);
            f.factor(&s, tau2.as_slice()).unwrap();
            let got = f.ln_marginal(&s, s2);
            let d = DMatrix::from_diagonal(&tau2);
            let cov = (DMatrix::identity(n, n) + sys.x() * d * sys.x().transpose()) * s2;
            let chol = cov.clone().cholesky().unwrap();
            let ln_det: f64 = chol.l().diagonal().iter().map(|v| 2.0 * v.ln()).sum();
            let quad = sys.y().dot(&chol.solve(sys.y()));
            let want = -0.5 * (n as f64 * (2.0 * std::f64::consts::PI).ln() + ln_det + quad);
            assert!(
                (got - want).abs() < 1e-10 * want.abs().max(1.0),
                "{got} vs {want}"
            );
        }
    }

    /// Posterior draws have mean `A^-1 X'Y` and covariance `s2 A^-1`
    /// (checked to 5 standard errors on 20k draws).
    #[test]
    fn posterior_draws_have_exact_moments() {
        let sys = system(7, 2);
        let s = sys.suff_stats();
        let tau2 = DVector::from_vec(vec![0.5, 2.0]);
        let s2 = 0.6;
        let mut f = GaussFactor::new(2);
        f.factor(&s, tau2.as_slice()).unwrap();
        let a = &s.xtx + DMatrix::from_diagonal(&tau2.map(|t| 1.0 / t));
        let ainv = a.clone().try_inverse().unwrap();
        let mean = &ainv * &s.xty;
        let cov = &ainv * s2;
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let n = 20_000;
        let mut b = DVector::zeros(2);
        let mut sum = DVector::zeros(2);
        let mut dev0 = Vec::with_capacity(n);
        for _ in 0..n {
            f.draw_beta(s2, &mut rng, &mut b);
            sum += &b;
            dev0.push((b[0] - mean[0]) * (b[1] - mean[1]));
        }
        let m = sum / n as f64;
        for j in 0..2 {
            let se = (cov[(j, j)] / n as f64).sqrt();
            assert!((m[j] - mean[j]).abs() < 5.0 * se, "mean {j}");
        }
        let c01 = dev0.iter().sum::<f64>() / n as f64;
        let se01 = ((cov[(0, 0)] * cov[(1, 1)] + cov[(0, 1)].powi(2)) / n as f64).sqrt();
        assert!(
            (c01 - cov[(0, 1)]).abs() < 5.0 * se01,
            "cov {c01} vs {}",
            cov[(0, 1)]
        );
    }

    /// The low-rank path gives the dense path's marginal (1e-10) and
    /// posterior moments (5 standard errors on 20k draws), with n < p.
    #[test]
    fn low_rank_matches_dense() {
        let (n, p) = (4, 7);
        let sys = system(n, p);
        let s = sys.suff_stats();
        let eig = nalgebra::SymmetricEigen::new(s.xtx.clone());
        let keep: Vec<usize> = (0..p).filter(|&j| eig.eigenvalues[j] > 1e-10).collect();
        let r_fac = DMatrix::from_fn(keep.len(), p, |a, c| {
            eig.eigenvalues[keep[a]].sqrt() * eig.eigenvectors[(c, keep[a])]
        });
        let tau2 = DVector::from_fn(p, |j, _| 0.2 + 0.5 * j as f64);
        let s2 = 0.9;
        let mut dense = GaussFactor::new(p);
        dense.factor(&s, tau2.as_slice()).unwrap();
        let mut low = LowRankFactor::new(p);
        low.factor(&s, keep.len(), |a, j| r_fac[(a, j)], tau2.as_slice())
            .unwrap();
        let (a, b) = (dense.ln_marginal(&s, s2), low.ln_marginal(&s, s2));
        assert!((a - b).abs() < 1e-10 * a.abs().max(1.0), "{a} vs {b}");
        let prec = &s.xtx + DMatrix::from_diagonal(&tau2.map(|t| 1.0 / t));
        let cov = prec.clone().try_inverse().unwrap() * s2;
        let mean = prec.try_inverse().unwrap() * &s.xty;
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let draws = 20_000;
        let mut out = DVector::zeros(p);
        let mut sum = DVector::zeros(p);
        let mut sq = DVector::zeros(p);
        for _ in 0..draws {
            low.draw_beta(&s, s2, &mut rng, &mut out);
            sum += &out;
            sq += (&out - &mean).map(|v| v * v);
        }
        for j in 0..p {
            let m = sum[j] / draws as f64;
            let se = (cov[(j, j)] / draws as f64).sqrt();
            assert!(
                (m - mean[j]).abs() < 5.0 * se,
                "mean {j}: {m} vs {}",
                mean[j]
            );
            let v = sq[j] / draws as f64;
            let se_v = cov[(j, j)] * (2.0 / draws as f64).sqrt();
            assert!(
                (v - cov[(j, j)]).abs() < 5.0 * se_v,
                "var {j}: {v} vs {}",
                cov[(j, j)]
            );
        }
    }

    #[test]
    fn cholesky_rejects_indefinite() {
        let s = SuffStats {
            xtx: DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]),
            xty: DVector::zeros(2),
            yty: 1.0,
            n: 3,
        };
        let mut f = GaussFactor::new(2);
        assert!(f.factor(&s, &[f64::INFINITY; 2]).is_err());
    }
}

/// `sum_j a_j b_j` with eight independent accumulators (vectorises).
#[inline(always)]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = acc.iter().sum::<f64>();
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// The same marginal and posterior as [`GaussFactor`], through an `r x r`
/// system when `X'X = R'R` has rank `r < p` (fewer rows than features), by
/// Sylvester's determinant identity and Woodbury:
///
/// ```text
/// M = I_r + R D R',  det(I_p + D^1/2 X'X D^1/2) = det M,
/// A = X'X + D^-1:    b'A^-1 b = b'D b - (R D b)' M^-1 (R D b),   b = X'Y,
/// beta = D^1/2 [D^1/2 b + s g - (R D^1/2)' M^-1 (R D b + s (R D^1/2 g + d))],
/// ```
///
/// with `g ~ N(0, I_p)`, `d ~ N(0, I_r)`, `s = sqrt(sigma2)`: the sampler of
/// Bhattacharya, Chakraborty & Mallick (2016, Biometrika 103:985) shifted by
/// the posterior mean. `O(r^2 p)` instead of `O(p^3)`. Needs finite `tau2`.
#[derive(Debug, Clone)]
pub(crate) struct LowRankFactor {
    /// `(R D^1/2)'`, `p x r` (columns contiguous).
    rdt: DMatrix<f64>,
    /// `R D^1/2`, `r x p`.
    rd: DMatrix<f64>,
    /// `M`.
    m: DMatrix<f64>,
    /// The bordered `[M, R D b; b'D R', b'D b]` in the padded layout of
    /// `super::batch::cholesky_bordered`, then its factor.
    mp: Vec<f64>,
    ld: usize,
    sd: DVector<f64>,
    /// `R D b`, `r`.
    rdb: DVector<f64>,
    z: DVector<f64>,
    t: DVector<f64>,
    g: DVector<f64>,
    ln_det_m: f64,
    bdb: f64,
}

impl LowRankFactor {
    pub(crate) fn new(p: usize) -> Self {
        Self {
            rdt: DMatrix::zeros(p, 0),
            rd: DMatrix::zeros(0, p),
            m: DMatrix::zeros(0, 0),
            mp: Vec::new(),
            ld: 0,
            sd: DVector::zeros(p),
            rdb: DVector::zeros(0),
            z: DVector::zeros(0),
            t: DVector::zeros(0),
            g: DVector::zeros(p),
            ln_det_m: 0.0,
            bdb: 0.0,
        }
    }

    /// Factor for `stats` with `X'X = R'R`, `R` the `r x p` matrix with
    /// entries `r_fac(a, j)`.
    pub(crate) fn factor(
        &mut self,
        stats: &SuffStats,
        r: usize,
        r_fac: impl Fn(usize, usize) -> f64,
        tau2: &[f64],
    ) -> Result<()> {
        let p = stats.p();
        if self.rdt.ncols() != r {
            self.rdt = DMatrix::zeros(p, r);
            self.rd = DMatrix::zeros(r, p);
            self.m = DMatrix::zeros(r, r);
            self.ld = padded_ld(r);
            self.mp = vec![0.0; self.ld * self.ld];
            self.rdb = DVector::zeros(r);
            self.z = DVector::zeros(r);
            self.t = DVector::zeros(r);
        }
        let mut bdb = 0.0;
        for (j, &t) in tau2.iter().enumerate().take(p) {
            if !(t.is_finite() && t > 0.0) {
                return Err(DpmmError::invalid(
                    "tau2",
                    t,
                    "low-rank factor needs finite tau2 > 0",
                ));
            }
            self.sd[j] = t.sqrt();
            bdb += t * stats.xty[j] * stats.xty[j];
        }
        self.bdb = bdb;
        for a in 0..r {
            for j in 0..p {
                let v = r_fac(a, j) * self.sd[j];
                self.rdt[(j, a)] = v;
                self.rd[(a, j)] = v;
            }
        }
        // M = I + (R D^1/2)(R D^1/2)' as one matrix product (matrixmultiply)
        self.m.gemm(1.0, &self.rd, &self.rdt, 0.0);
        let rdt = self.rdt.as_slice();
        for a in 0..r {
            self.m[(a, a)] += 1.0;
            // R D b = (R D^1/2)(D^1/2 b)
            let ca = &rdt[a * p..(a + 1) * p];
            self.rdb[a] = ca
                .iter()
                .zip(self.sd.iter().zip(stats.xty.iter()))
                .map(|(c, (d, b))| c * d * b)
                .sum();
        }
        let ld = self.ld;
        for (u, col) in self.m.column_iter().enumerate() {
            self.mp[u * ld..u * ld + r].copy_from_slice(col.as_slice());
            self.mp[u * ld + r] = self.rdb[u];
        }
        self.mp[r * ld + r] = bdb;
        let mut res = [(0.0, 0.0)];
        cholesky_bordered(&mut self.mp, ld, r, &mut res)?;
        self.ln_det_m = res[0].0;
        for (u, z) in self.z.iter_mut().enumerate() {
            *z = self.mp[u * ld + r];
        }
        Ok(())
    }

    /// The integrated marginal (same value as [`GaussFactor::ln_marginal`];
    /// the sweep computes it with `super::batch::ln_marginals`).
    #[cfg(test)]
    pub(crate) fn ln_marginal(&self, stats: &SuffStats, sigma2: f64) -> f64 {
        let n = stats.n as f64;
        let quad = (stats.yty - self.bdb + self.z.norm_squared()).max(0.0);
        -0.5 * n * (2.0 * std::f64::consts::PI * sigma2).ln()
            - 0.5 * self.ln_det_m
            - quad / (2.0 * sigma2)
    }

    /// Draw `beta ~ N(A^-1 b, sigma2 A^-1)` into `out`.
    pub(crate) fn draw_beta<R: Rng + ?Sized>(
        &mut self,
        stats: &SuffStats,
        sigma2: f64,
        rng: &mut R,
        out: &mut DVector<f64>,
    ) {
        let p = self.sd.len();
        let r = self.rdb.len();
        let s = sigma2.sqrt();
        for v in self.g.iter_mut() {
            *v = StandardNormal.sample(rng);
        }
        let rdt = self.rdt.as_slice();
        for a in 0..r {
            let d: f64 = StandardNormal.sample(rng);
            let rg = dot(&rdt[a * p..(a + 1) * p], self.g.as_slice());
            self.t[a] = self.rdb[a] + s * (rg + d);
        }
        forward_solve_ld(&self.mp, self.ld, r, self.t.as_mut_slice());
        backward_solve_ld(&self.mp, self.ld, r, self.t.as_mut_slice());
        for j in 0..p {
            let mut c = 0.0;
            for a in 0..r {
                c += rdt[a * p + j] * self.t[a];
            }
            out[j] = self.sd[j] * (self.sd[j] * stats.xty[j] + s * self.g[j] - c);
        }
    }
}
