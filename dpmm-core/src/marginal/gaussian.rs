//! Exact marginal and posterior under a Gaussian prior `beta ~ N(0, sigma2 diag(v))`
//! (MATH.md section 6), from sufficient statistics only.
//!
//! With `D = diag(v)` and `B = I + D^1/2 X'X D^1/2`,
//!
//! ```text
//! log N(Y | 0, sigma2 (I + X D X')) = -n/2 log(2 pi sigma2) - 1/2 log det B
//!                                     - (Y'Y - (X'Y)' (D^-1 + X'X)^-1 (X'Y)) / (2 sigma2)
//! ```
//!
//! and `(D^-1 + X'X)^-1 = D^1/2 B^-1 D^1/2`, so everything is computed from one
//! Cholesky factor `L L' = B`: `log det B = 2 sum ln L_kk` and the quadratic form
//! is `||L^-1 D^1/2 X'Y||^2`. `B` has every eigenvalue `>= 1` whatever the
//! scales, so the factorisation stays well conditioned for tiny `v` (then
//! `B -> I`) and for a rank-deficient `X'X`; `v_j = 0` is allowed and simply
//! drops feature `j`. The posterior of `beta` is `N(mean, sigma2 A^-1)` with
//! `A = X'X + D^-1 = D^-1/2 B D^-1/2`, so `mean = D^1/2 L^-T L^-1 D^1/2 X'Y` and a
//! draw is `D^1/2 L^-T (L^-1 D^1/2 X'Y + sqrt(sigma2) z)`.
//!
//! The factorisation is the engine's blocked bordered Cholesky
//! (`crate::engine::batch::cholesky_bordered`, the one dense Cholesky of the
//! crate) of `[B, D^1/2 X'Y; Y'X D^1/2, Y'Y]`: its last row is `w'` and its
//! last pivot the residual `Y'Y - ||w||^2`. The engine's own factor
//! (`crate::engine::gauss`) uses the same kernel on `A = X'X + D^-1`; this
//! module keeps the `B` form because it allows `v_j = 0` and stays well
//! conditioned as `v -> 0`, which the plug-in marginals need, while the
//! engine needs `v_j = +inf` (a flat prior).
//!
//! Cost: `O(p^3 / 3)` flops for the factorisation, no `n x n` matrix, no
//! allocation given a [`GaussianWorkspace`]. At the shapes of interest
//! (`p = 71`, `n = 44`) the dense `p x p` factorisation is cheaper than a
//! low-rank (`n x n`) route through the matrix determinant lemma
//! (`n^2 p + n^3/3` flops), so only the dense route is implemented.

use super::{BaseParams, Marginal};
use crate::data::SuffStats;
use crate::dist::MvNormalPrecision;
use crate::engine::batch::cholesky_bordered;
use crate::engine::gauss::{backward_solve_ld, padded_ld};
use crate::error::{DpmmError, Result, positive};
use nalgebra::{Cholesky, DMatrix, DVector};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use std::f64::consts::PI;

/// Relative jitter added to the diagonal of `B` on the first retry after a
/// failed factorisation; multiplied by 100 per retry.
const JITTER_START: f64 = 1e-12;
/// Number of jittered retries (largest relative jitter `1e-12 * 100^3 = 1e-6`).
const JITTER_STEPS: i32 = 4;

/// Reusable scratch space (a `p x p` matrix and vectors) so the hot loop does
/// not allocate.
///
/// After [`GaussianWorkspace::factor`] it holds the Cholesky factor `L` of
/// `B = I + D^1/2 X'X D^1/2`, `D^1/2`, and `w = L^-1 D^1/2 X'Y`, from which the
/// marginal ([`ln_marginal_diag`]) and posterior draws
/// ([`GaussianWorkspace::draw_posterior_into`]) follow in `O(p^2)`.
#[derive(Debug, Clone)]
pub struct GaussianWorkspace {
    p: usize,
    /// Leading dimension of `chol`: `p + 1` rounded up to a multiple of eight.
    ld: usize,
    /// Column-major `ld x ld` bordered matrix `[B, D^1/2 X'Y; ., Y'Y]`; after
    /// `factor`, `L` in the lower triangle of its leading `p x p` block and
    /// `w' = (L^-1 D^1/2 X'Y)'` in row `p`. Rows past `p` stay zero.
    chol: Vec<f64>,
    /// `sqrt(v_j)`.
    sd: Vec<f64>,
    /// Scratch for draws.
    tmp: Vec<f64>,
}

/// The pieces of the Gaussian marginal that do not depend on `sigma2`, as
/// computed by [`GaussianWorkspace::factor`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussianFactor {
    /// `log det(I + D^1/2 X'X D^1/2)`.
    pub ln_det: f64,
    /// `Y' (I + X D X')^-1 Y = Y'Y - (X'Y)'(D^-1 + X'X)^-1 X'Y`, clamped at 0.
    pub resid: f64,
    /// Number of rows `n`.
    pub n: usize,
}

impl GaussianFactor {
    /// `log N(Y | 0, sigma2 (I + X D X'))` for this factor (MATH.md section 6).
    #[must_use]
    pub fn ln_marginal(&self, sigma2: f64) -> f64 {
        -0.5 * self.n as f64 * (2.0 * PI * sigma2).ln()
            - 0.5 * self.ln_det
            - self.resid / (2.0 * sigma2)
    }
}

impl GaussianWorkspace {
    /// Scratch for `p` features.
    ///
    /// ```
    /// let ws = dpmm_core::marginal::GaussianWorkspace::new(3);
    /// assert_eq!(ws.p(), 3);
    /// ```
    #[must_use]
    pub fn new(p: usize) -> Self {
        let ld = padded_ld(p);
        Self {
            p,
            ld,
            chol: vec![0.0; ld * ld],
            sd: vec![0.0; p],
            tmp: vec![0.0; p],
        }
    }

    /// Number of features this workspace serves.
    #[must_use]
    pub fn p(&self) -> usize {
        self.p
    }

    /// Factor `B = I + D^1/2 X'X D^1/2`, `D = diag(prior_var)`, and compute
    /// `w = L^-1 D^1/2 X'Y`. `O(p^3/3)`, no allocation.
    ///
    /// Every `prior_var[j]` must be finite and `>= 0`. If the factorisation
    /// fails (only possible through round-off on extreme inputs, since `B >= I`),
    /// it is retried with a diagonal jitter of `1e-12, 1e-10, 1e-8, 1e-6` times
    /// the mean diagonal; after that the error is
    /// [`DpmmError::NotPositiveDefinite`].
    pub fn factor(
        &mut self,
        stats: &SuffStats,
        prior_var: &DVector<f64>,
    ) -> Result<GaussianFactor> {
        let p = self.p;
        check_dims(stats, prior_var, p)?;
        for (j, (&v, s)) in prior_var.iter().zip(self.sd.iter_mut()).enumerate() {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DpmmError::invalid(
                    &format!("prior variance (tau2) of feature {j}"),
                    v,
                    "must be finite and >= 0",
                ));
            }
            *s = v.sqrt();
        }
        self.factor_from_sd(stats)
    }

    /// [`GaussianWorkspace::factor`] with `sqrt(prior_var)` already in `self.sd`.
    fn factor_from_sd(&mut self, stats: &SuffStats) -> Result<GaussianFactor> {
        let (p, ld) = (self.p, self.ld);
        let g = stats.xtx.as_slice();
        let mut trace = 0.0;
        for k in 0..p {
            trace += 1.0 + self.sd[k] * self.sd[k] * g[k * p + k];
        }
        let mut res = [(0.0, 0.0)];
        let mut attempt = 0;
        loop {
            if attempt > 0 {
                // a failed factorisation may leave garbage past row `p`
                self.chol.fill(0.0);
            }
            self.fill_bordered(stats);
            if attempt > 0 {
                let jitter = JITTER_START * 100f64.powi(attempt - 1) * trace / p as f64;
                for k in 0..p {
                    self.chol[k * ld + k] += jitter;
                }
            }
            if cholesky_bordered(&mut self.chol, ld, p, &mut res).is_ok() {
                break;
            }
            if attempt == JITTER_STEPS {
                return Err(DpmmError::NotPositiveDefinite {
                    context: "Gaussian marginal: I + D^1/2 X'X D^1/2".into(),
                    jitter: JITTER_START * 100f64.powi(JITTER_STEPS - 1),
                });
            }
            attempt += 1;
        }
        let [(ln_det, pivot)] = res;
        let resid = pivot.max(0.0);
        if !(ln_det.is_finite() && resid.is_finite()) {
            return Err(DpmmError::Numerical {
                context: "Gaussian marginal: log det or residual".into(),
            });
        }
        Ok(GaussianFactor {
            ln_det,
            resid,
            n: stats.n,
        })
    }

    /// Lower triangle of the bordered matrix `[B, D^1/2 X'Y; ., Y'Y]`,
    /// `B = I + D^1/2 G D^1/2`, column-major into the factor buffer (column
    /// `j` of the lower triangle is contiguous in `G`'s column-major storage).
    fn fill_bordered(&mut self, stats: &SuffStats) {
        let (p, ld) = (self.p, self.ld);
        let g = stats.xtx.as_slice();
        for j in 0..p {
            let sj = self.sd[j];
            let col = &mut self.chol[j * ld + j..j * ld + p];
            let gcol = &g[j * p + j..j * p + p];
            for ((b, &gv), &si) in col.iter_mut().zip(gcol).zip(&self.sd[j..]) {
                *b = si * sj * gv;
            }
            col[0] += 1.0;
            self.chol[j * ld + p] = sj * stats.xty[j];
        }
        self.chol[p * ld + p] = stats.yty;
    }

    /// `w_j = (L^-1 D^1/2 X'Y)_j`, row `p` of the factored bordered matrix.
    fn w(&self, j: usize) -> f64 {
        self.chol[j * self.ld + self.p]
    }

    /// Draw `beta` from its Gaussian posterior `N(A^-1 X'Y, sigma2 A^-1)`,
    /// `A = X'X + D^-1`, using the factor of the last successful
    /// [`GaussianWorkspace::factor`] call (which must be for the same statistics
    /// and scales). `O(p^2)`, no allocation; `out.len()` must be `p`.
    /// A feature with `v_j = 0` gets `beta_j = 0`.
    pub fn draw_posterior_into<R: Rng + ?Sized>(
        &mut self,
        sigma2: f64,
        rng: &mut R,
        out: &mut DVector<f64>,
    ) -> Result<()> {
        positive("sigma2", sigma2)?;
        if out.len() != self.p {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: "beta output".into(),
                expected: self.p,
                got: out.len(),
            });
        }
        let s = sigma2.sqrt();
        for j in 0..self.p {
            let z: f64 = StandardNormal.sample(rng);
            self.tmp[j] = self.w(j) + s * z;
        }
        backward_solve_ld(&self.chol, self.ld, self.p, &mut self.tmp);
        for ((o, &t), &sd) in out.iter_mut().zip(&self.tmp).zip(&self.sd) {
            *o = sd * t;
        }
        Ok(())
    }

    /// Posterior mean `A^-1 X'Y` from the last factorisation, into `out`.
    pub fn posterior_mean_into(&mut self, out: &mut DVector<f64>) {
        for j in 0..self.p {
            self.tmp[j] = self.w(j);
        }
        backward_solve_ld(&self.chol, self.ld, self.p, &mut self.tmp);
        for ((o, &t), &sd) in out.iter_mut().zip(&self.tmp).zip(&self.sd) {
            *o = sd * t;
        }
    }
}

fn check_dims(stats: &SuffStats, prior_var: &DVector<f64>, p: usize) -> Result<()> {
    let mismatch = |field: &str, got: usize| DpmmError::DimensionMismatch {
        trajectory: "-".into(),
        field: field.into(),
        expected: p,
        got,
    };
    if stats.xtx.nrows() != p || stats.xtx.ncols() != p {
        return Err(mismatch("X'X", stats.xtx.nrows()));
    }
    if stats.xty.len() != p {
        return Err(mismatch("X'Y", stats.xty.len()));
    }
    if prior_var.len() != p {
        return Err(mismatch("prior variances", prior_var.len()));
    }
    Ok(())
}

/// `log N(Y | 0, sigma2 (I + X D X'))`, `D = diag(prior_var)`:
/// `-n/2 log(2 pi sigma2) - 1/2 log det(I + D^1/2 X'X D^1/2) - (Y'Y - (X'Y)'(D^-1 + X'X)^-1 X'Y) / (2 sigma2)`.
///
/// This is the marginal likelihood of `Y = X beta + e` with
/// `beta ~ N(0, sigma2 D)`, `e ~ N(0, sigma2 I)` (MATH.md section 6), from the
/// sufficient statistics only: `O(p^3/3)`, no allocation. `prior_var` entries
/// must be finite and `>= 0`; `ws.p()` must equal `stats.p()`.
///
/// ```
/// use dpmm_core::data::LinearSystem;
/// use dpmm_core::marginal::{gaussian::ln_marginal_diag, GaussianWorkspace};
/// use nalgebra::{DMatrix, DVector};
/// // One row, one feature: Y ~ N(0, sigma2 (1 + x^2 v)).
/// let s = LinearSystem::new("t", DVector::from_vec(vec![0.8]),
///                           DMatrix::from_row_slice(1, 1, &[2.0])).unwrap().suff_stats();
/// let mut ws = GaussianWorkspace::new(1);
/// let got = ln_marginal_diag(&s, 0.5, &DVector::from_vec(vec![0.3]), &mut ws).unwrap();
/// let var = 0.5 * (1.0 + 4.0 * 0.3);
/// let want = -0.5 * (2.0 * std::f64::consts::PI * var).ln() - 0.64 / (2.0 * var);
/// assert!((got - want).abs() < 1e-12);
/// ```
pub fn ln_marginal_diag(
    stats: &SuffStats,
    sigma2: f64,
    prior_var: &DVector<f64>,
    ws: &mut GaussianWorkspace,
) -> Result<f64> {
    positive("sigma2", sigma2)?;
    Ok(ws.factor(stats, prior_var)?.ln_marginal(sigma2))
}

/// Posterior of `beta` given the statistics, `sigma2`, and `D = diag(prior_var)`:
/// `N(A^-1 X'Y, sigma2 A^-1)`, `A = X'X + D^-1` (MATH.md section 4).
///
/// The Cholesky factor of `A` is `D^-1/2 L` with `L L' = I + D^1/2 X'X D^1/2`,
/// so it is as stable as the marginal. Every `prior_var[j]` must be finite and
/// `> 0` (`A` needs `D^-1`); allocates (the returned value owns its factor).
pub fn posterior_diag(
    stats: &SuffStats,
    sigma2: f64,
    prior_var: &DVector<f64>,
) -> Result<MvNormalPrecision> {
    positive("sigma2", sigma2)?;
    let p = stats.p();
    if let Some((j, &v)) = prior_var
        .iter()
        .enumerate()
        .find(|(_, v)| v.is_nan() || **v <= 0.0)
    {
        return Err(DpmmError::invalid(
            &format!("prior variance (tau2) of feature {j}"),
            v,
            "must be > 0 for the posterior precision",
        ));
    }
    let mut ws = GaussianWorkspace::new(p);
    ws.factor(stats, prior_var)?;
    let mut mean = DVector::zeros(p);
    ws.posterior_mean_into(&mut mean);
    let mut l = DMatrix::zeros(p, p);
    for k in 0..p {
        for i in k..p {
            l[(i, k)] = ws.chol[k * ws.ld + i] / ws.sd[i];
        }
    }
    if !l.iter().all(|x| x.is_finite()) {
        return Err(DpmmError::Numerical {
            context:
                "Gaussian posterior: Cholesky factor of X'X + D^-1 (a prior variance underflows)"
                    .into(),
        });
    }
    MvNormalPrecision::new(mean, Cholesky::pack_dirty(l), sigma2)
}

/// Conjugate ridge prior `beta ~ N(0, sigma2 * prior_var * I)` (no sparsity);
/// its marginal is closed form and exact: [`ln_marginal_diag`] with
/// `D = prior_var * I`.
///
/// ```
/// use dpmm_core::marginal::{BaseParams, Marginal, RidgeMarginal};
/// use dpmm_core::data::LinearSystem;
/// use nalgebra::{DMatrix, DVector};
/// let s = LinearSystem::new("t", DVector::from_vec(vec![0.8]),
///                           DMatrix::from_row_slice(1, 1, &[2.0])).unwrap().suff_stats();
/// let ridge = RidgeMarginal { prior_var: 0.3 };
/// let params = BaseParams { sigma2: 0.5, lambda2: 1.0 };
/// let got = ridge.ln_marginal(&s, &ridge.prepare(&s).unwrap(), &params).unwrap();
/// let var = 0.5 * (1.0 + 4.0 * 0.3);
/// let want = -0.5 * (2.0 * std::f64::consts::PI * var).ln() - 0.64 / (2.0 * var);
/// assert!((got - want).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy)]
pub struct RidgeMarginal {
    /// Prior variance factor `v` (`beta ~ N(0, sigma2 v I)`).
    pub prior_var: f64,
}

impl RidgeMarginal {
    /// The ridge log marginal with caller-provided scratch (no allocation
    /// after the workspace exists; the trait method keeps one per thread).
    pub fn ln_marginal_with(
        &self,
        stats: &SuffStats,
        params: &BaseParams,
        ws: &mut GaussianWorkspace,
    ) -> Result<f64> {
        positive("ridge prior_var", self.prior_var)?;
        positive("sigma2", params.sigma2)?;
        let p = stats.p();
        if ws.p() != p {
            *ws = GaussianWorkspace::new(p);
        }
        check_dims(stats, &stats.xty, p)?;
        let sd = self.prior_var.sqrt();
        ws.sd.iter_mut().for_each(|s| *s = sd);
        Ok(ws.factor_from_sd(stats)?.ln_marginal(params.sigma2))
    }
}

impl Marginal for RidgeMarginal {
    type Cache = ();
    fn name(&self) -> &'static str {
        "ridge"
    }
    fn prepare(&self, _stats: &SuffStats) -> Result<()> {
        Ok(())
    }
    fn ln_marginal(&self, stats: &SuffStats, _cache: &(), params: &BaseParams) -> Result<f64> {
        thread_local! {
            static WS: std::cell::RefCell<GaussianWorkspace> =
                std::cell::RefCell::new(GaussianWorkspace::new(0));
        }
        WS.with(|ws| self.ln_marginal_with(stats, params, &mut ws.borrow_mut()))
    }
}
