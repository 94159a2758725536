//! Dense kernels of the assignment sweep, compiled through `pulp` for the
//! best instruction set found at run time (AVX-512, AVX2/FMA, or scalar):
//! register-tiled products of four rows against a tile of [`KT`] columns
//! (used for the likelihood matrix and for `I + R D R'`), and the integrated
//! marginals (MATH.md section 6) of one trajectory under several scale
//! vectors at once through its `r x r` system.
//!
//! With `R` (`r x p`, `R'R = X'X`) and scales `d_a`, Sylvester's identity and
//! Woodbury give (same formulas as `LowRankFactor`)
//!
//! ```text
//! M_a = I_r + R D_a R',  log det(I_p + D_a^1/2 X'X D_a^1/2) = log det M_a,
//! b'(D_a^-1 + X'X)^-1 b = b'D_a b - (R D_a b)' M_a^-1 (R D_a b),    b = X'Y,
//! ```
//!
//! The lower triangle of each `M_a - I = (R D_a) R'` is computed by the
//! tiled kernel (`r^2 p` flops per scale vector instead of `2 r^2 p` for a
//! full product), then one `r x r` Cholesky per scale vector.

use super::gauss::{cholesky_slice, dot, forward_solve_slice};
use crate::data::SuffStats;
use crate::error::Result;

/// Buffers of [`ln_marginals_low_rank`] (grown on demand, never shrunk).
#[derive(Debug, Clone, Default)]
pub(crate) struct BatchWork {
    rd: Vec<f64>,
    g: Vec<f64>,
    m: Vec<f64>,
    z: Vec<f64>,
    rt: Vec<f64>,
}

/// `log N(Y | 0, s2_a (I + X D_a X'))` for `a in 0..k` (module formula),
/// with `rows` the factor `R` (`r x p` row-major), `scales` the `k` scale
/// vectors back to back (`k x p`, all finite and `> 0`), `noise[a] = s2_a`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn ln_marginals_low_rank(
    rows: &[f64],
    r: usize,
    p: usize,
    s: &SuffStats,
    scales: &[f64],
    noise: &[f64],
    out: &mut [f64],
    ws: &mut BatchWork,
) -> Result<()> {
    // compile the loops below for the best instruction set found at run time
    pulp::Arch::new().dispatch(Marginals {
        rows,
        r,
        p,
        s,
        scales,
        noise,
        out,
        ws,
    })
}

/// The arguments of [`ln_marginals_low_rank`], for [`pulp::WithSimd`].
struct Marginals<'a> {
    rows: &'a [f64],
    r: usize,
    p: usize,
    s: &'a SuffStats,
    scales: &'a [f64],
    noise: &'a [f64],
    out: &'a mut [f64],
    ws: &'a mut BatchWork,
}

impl pulp::WithSimd for Marginals<'_> {
    type Output = Result<()>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Result<()> {
        let Self {
            rows,
            r,
            p,
            s,
            scales,
            noise,
            out,
            ws,
        } = self;
        marginals_inner(rows, r, p, s, scales, noise, out, ws)
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn marginals_inner(
    rows: &[f64],
    r: usize,
    p: usize,
    s: &SuffStats,
    scales: &[f64],
    noise: &[f64],
    out: &mut [f64],
    ws: &mut BatchWork,
) -> Result<()> {
    let k = noise.len();
    let kr = k * r;
    grow(&mut ws.rd, kr * p);
    grow(&mut ws.g, kr * r);
    grow(&mut ws.m, r * r);
    grow(&mut ws.z, r);
    for a in 0..k {
        let d = &scales[a * p..(a + 1) * p];
        for t in 0..r {
            let src = &rows[t * p..(t + 1) * p];
            let dst = &mut ws.rd[(a * r + t) * p..(a * r + t + 1) * p];
            for ((o, x), y) in dst.iter_mut().zip(src).zip(d) {
                *o = x * y;
            }
        }
    }
    // G = [R D_1; ..; R D_k] R'   (k r x r, column-major), lower triangle
    // of each block only (all that the Cholesky reads): R' in column tiles
    // (R' is R row-major), four rows of R D_a at a time
    pack_tiles(rows, p, r, &mut ws.rt);
    for a in 0..k {
        let rda = &ws.rd[a * r * p..(a + 1) * r * p];
        let mut t0 = 0;
        while t0 < r {
            let nrow = (r - t0).min(4);
            for (ut, bt) in ws.rt.chunks_exact(p * KT).enumerate() {
                let u0 = ut * KT;
                if u0 > t0 + nrow - 1 {
                    break;
                }
                let acc = if nrow == 4 {
                    tile4(&rda[t0 * p..(t0 + 4) * p], p, bt)
                } else {
                    let mut acc = [[0.0; KT]; 4];
                    for (i, row) in rda[t0 * p..(t0 + nrow) * p].chunks_exact(p).enumerate() {
                        acc[i] = row_tile(row, bt);
                    }
                    acc
                };
                for (i, acc_i) in acc.iter().enumerate().take(nrow) {
                    for (lane, &v) in acc_i.iter().enumerate() {
                        let u = u0 + lane;
                        if u < r {
                            ws.g[u * kr + a * r + t0 + i] = v;
                        }
                    }
                }
            }
            t0 += nrow;
        }
    }
    let xty = s.xty.as_slice();
    let n = s.n as f64;
    for a in 0..k {
        let d = &scales[a * p..(a + 1) * p];
        for u in 0..r {
            let col = &ws.g[u * kr + a * r..u * kr + (a + 1) * r];
            ws.m[u * r..(u + 1) * r].copy_from_slice(col);
            ws.m[u * r + u] += 1.0;
        }
        let ln_det = cholesky_slice(&mut ws.m[..r * r], r)?;
        let mut bdb = 0.0;
        for (b, dj) in xty.iter().zip(d) {
            bdb += dj * b * b;
        }
        for t in 0..r {
            ws.z[t] = dot(&ws.rd[(a * r + t) * p..(a * r + t + 1) * p], xty);
        }
        forward_solve_slice(&ws.m[..r * r], r, &mut ws.z[..r]);
        let zz: f64 = ws.z[..r].iter().map(|v| v * v).sum();
        let s2 = noise[a];
        let quad = (s.yty - bdb + zz).max(0.0);
        out[a] =
            -0.5 * n * (2.0 * std::f64::consts::PI * s2).ln() - 0.5 * ln_det - quad / (2.0 * s2);
    }
    Ok(())
}

/// Width of a column tile of the likelihood kernel.
pub(crate) const KT: usize = 8;

/// `betas` (`p x k` column-major) as column tiles of width [`KT`]: tile `c`
/// is columns `c KT .. c KT + KT` as a `p x KT` row-major block (zero padded).
pub(crate) fn pack_tiles(betas: &[f64], p: usize, k: usize, t: &mut Vec<f64>) {
    let nt = k.div_ceil(KT);
    t.clear();
    t.resize(nt * p * KT, 0.0);
    for c in 0..k {
        let (tile, lane) = (c / KT, c % KT);
        for j in 0..p {
            t[(tile * p + j) * KT + lane] = betas[c * p + j];
        }
    }
}

/// For one trajectory: `quad[c] = ||R b_c||^2`, `lin[c] = X'Y . b_c` for
/// every column of every tile (`R` row-major, `r x p`). Four rows of `R` at a
/// time against one tile: `4 x KT` accumulators stay in registers.
#[inline(always)]
pub(crate) fn tiled_products(
    rows: &[f64],
    xty: &[f64],
    p: usize,
    tiles: &[f64],
    quad: &mut [f64],
    lin: &mut [f64],
) {
    for (ti, bt) in tiles.chunks_exact(p * KT).enumerate() {
        let mut q = [0.0f64; KT];
        let mut quads = rows.chunks_exact(4 * p);
        for four in &mut quads {
            let acc = tile4(four, p, bt);
            for a in &acc {
                for c in 0..KT {
                    q[c] = a[c].mul_add(a[c], q[c]);
                }
            }
        }
        for row in quads.remainder().chunks_exact(p) {
            let acc = row_tile(row, bt);
            for c in 0..KT {
                q[c] = acc[c].mul_add(acc[c], q[c]);
            }
        }
        quad[ti * KT..(ti + 1) * KT].copy_from_slice(&q);
        lin[ti * KT..(ti + 1) * KT].copy_from_slice(&row_tile(xty, bt));
    }
}

/// `rows_t . b_c` for four consecutive rows (`4 p` values) and the `KT`
/// columns of one tile: `4 x KT` accumulators in registers.
#[inline(always)]
pub(crate) fn tile4(four: &[f64], p: usize, bt: &[f64]) -> [[f64; KT]; 4] {
    let (r0, rest) = four.split_at(p);
    let (r1, rest) = rest.split_at(p);
    let (r2, r3) = rest.split_at(p);
    let mut acc = [[0.0f64; KT]; 4];
    for ((((&a0, &a1), &a2), &a3), bj) in r0
        .iter()
        .zip(r1)
        .zip(r2)
        .zip(&r3[..p])
        .zip(bt.chunks_exact(KT))
    {
        let bj: &[f64; KT] = bj.try_into().expect("tile row");
        for c in 0..KT {
            acc[0][c] = a0.mul_add(bj[c], acc[0][c]);
            acc[1][c] = a1.mul_add(bj[c], acc[1][c]);
            acc[2][c] = a2.mul_add(bj[c], acc[2][c]);
            acc[3][c] = a3.mul_add(bj[c], acc[3][c]);
        }
    }
    acc
}

/// `row . b_c` for the `KT` columns of one tile.
#[inline(always)]
pub(crate) fn row_tile(row: &[f64], bt: &[f64]) -> [f64; KT] {
    let mut acc = [0.0f64; KT];
    for (&a, bj) in row.iter().zip(bt.chunks_exact(KT)) {
        let bj: &[f64; KT] = bj.try_into().expect("tile row");
        for c in 0..KT {
            acc[c] = a.mul_add(bj[c], acc[c]);
        }
    }
    acc
}

fn grow(v: &mut Vec<f64>, n: usize) {
    if v.len() < n {
        v.resize(n, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::LinearSystem;
    use crate::sparse::gauss::GaussFactor;
    use nalgebra::{DMatrix, DVector};

    /// Batched low-rank marginals equal the dense `p x p` path to 1e-10, for
    /// five scale vectors with different noise variances (n < p).
    #[test]
    fn batched_marginals_match_dense_path() {
        // r = 6 (one tile, a partial row block) and r = 13 (two tiles)
        for (n, p) in [(6, 11), (13, 20)] {
            let x = DMatrix::from_fn(n, p, |r, c| ((r * 31 + c * 17) % 11) as f64 / 5.0 - 1.0);
            let y = DVector::from_fn(n, |r, _| ((r * 13) % 7) as f64 / 3.0 - 1.0);
            let s = LinearSystem::new("t", y, x.clone()).unwrap().suff_stats();
            let rows: Vec<f64> = x.transpose().as_slice().to_vec(); // R = X (R'R = X'X)
            // five scale vectors: one full group of lanes and one padded group
            let scales: Vec<f64> = (0..5 * p).map(|v| 0.2 + (v % 7) as f64 * 0.3).collect();
            let noise = [0.4, 0.9, 2.5, 1.1, 0.05];
            let mut out = [0.0; 5];
            let mut ws = BatchWork::default();
            ln_marginals_low_rank(&rows, n, p, &s, &scales, &noise, &mut out, &mut ws).unwrap();
            let mut f = GaussFactor::new(p);
            for a in 0..5 {
                f.factor(&s, &scales[a * p..(a + 1) * p]).unwrap();
                let want = f.ln_marginal(&s, noise[a]);
                assert!(
                    (out[a] - want).abs() < 1e-10 * want.abs().max(1.0),
                    "{a}: {} vs {want}",
                    out[a]
                );
            }
        }
    }
}
