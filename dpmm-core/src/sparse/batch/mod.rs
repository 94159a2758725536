//! Dense kernels of the assignment sweep on row-tiled factors, compiled
//! through `pulp` for the best instruction set found at run time (AVX-512,
//! AVX2/FMA, or scalar).
//!
//! **Layout.** Each trajectory's augmented factor `F = [R; b']`
//! (`(r + 1) x p`, `R'R = X'X`, `b = X'Y`) is stored in tiles of [`TW`]
//! rows: tile `T` holds, for each feature `j`, the eight values
//! `F[8T..8T+8, j]` contiguously, and zero rows pad the last tile. A product
//! with any vector is then one 8-lane fused multiply-add per (tile, feature),
//! whatever the rank, and every kernel below is the same register block
//! ([`block`]): `NT` tiles times eight columns, `8 NT` accumulators of eight
//! lanes (16 for `NT = 2`, enough to hide the FMA latency on two ports).
//!
//! **Point likelihoods** ([`quad_lin`]): `F B` for a block of eight
//! coefficient vectors gives `||R b_k||^2` (sum of squares of the first `r`
//! rows) and `b'b_k` (row `r`) in one pass.
//!
//! **Integrated marginals** ([`ln_marginals`], MATH.md section 6). With scale
//! vector `d` and `E = F diag(d)`, the lower triangle of `F E'` is the
//! bordered matrix
//!
//! ```text
//! [ R D R'   R D b ]            M = I_r + R D R' = L L',   w = L^-1 R D b,
//! [ b'D R'   b'D b ]  (+ I_r):  Cholesky of the bordered matrix has last row w'
//!                               and last pivot b'D b - ||w||^2 = b'(D^-1 + X'X)^-1 b,
//! ```
//!
//! by Sylvester's identity and Woodbury (same formulas as
//! `gauss::LowRankFactor`), so
//!
//! ```text
//! log N(Y | 0, s2 (I + X D X')) = -n/2 log(2 pi s2) - 1/2 log det M
//!                                 - (Y'Y - b'(D^-1 + X'X)^-1 b) / (2 s2).
//! ```
//!
//! The Gram block costs `r^2 p / 2` multiply-adds (lower tiles only, written
//! packed tile by tile with `I_r` added on the way; features at which a tile
//! of `F` is zero are skipped) and the blocked Cholesky
//! ([`cholesky_bordered`]) `r^3 / 6`, its panel updates by the same register
//! block and its column steps in registers.
//!
//! Here: the layout, the register blocks and the lane helpers; in
//! `likelihood`, `marginals` and `cholesky`, the three kernels.

mod cholesky;
mod likelihood;
mod marginals;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod timing;

pub(crate) use cholesky::cholesky_bordered;
pub(crate) use likelihood::{quad_lin, quad_lin_one};
pub(crate) use marginals::{BatchWork, ln_marginals};

/// Rows per tile (and columns per register block).
pub(crate) const TW: usize = 8;

/// Eight lanes.
type Lane = [f64; TW];

/// Tiles of the augmented factor of a trajectory of rank `r`.
#[must_use]
pub(crate) fn n_tiles(r: usize) -> usize {
    (r + 1).div_ceil(TW)
}

/// Append the tiles of `[rows; b']` (`rows`: `r x p` row-major) to `out`.
pub(crate) fn push_tiles(rows: &[f64], b: &[f64], r: usize, p: usize, out: &mut Vec<f64>) {
    let base = out.len();
    out.resize(base + n_tiles(r) * p * TW, 0.0);
    for t in 0..=r {
        let src = if t < r { &rows[t * p..(t + 1) * p] } else { b };
        let (tile, lane) = (t / TW, t % TW);
        for (j, &v) in src.iter().enumerate() {
            out[base + (tile * p + j) * TW + lane] = v;
        }
    }
}

/// One trajectory's tiles (rank `r`, `p` features) with `Y'Y` and `n`: all
/// that its likelihoods and integrated marginals read.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ItemTiles<'a> {
    pub(crate) tiles: &'a [f64],
    pub(crate) r: usize,
    pub(crate) p: usize,
    pub(crate) yty: f64,
    pub(crate) n: usize,
}

/// Where the lower tiles of a matrix with tiles of [`TW`] rows live: entry
/// `(i, j)`, `i >= 8 floor(j / 8)`, at `base(i / 8) + j cs + i % 8`. Both
/// layouts stream a row of tiles as `TW`-vectors `cs` apart, which is what
/// the register block reads.
#[derive(Debug, Clone, Copy)]
struct Layout {
    /// Column stride.
    cs: usize,
    /// Row tiles packed back to back (tile row `t` holds `t + 1` tiles)
    /// instead of column-major with leading dimension `cs`.
    packed: bool,
}

impl Layout {
    /// Column-major with leading dimension `ld`.
    fn column_major(ld: usize) -> Self {
        Self {
            cs: ld,
            packed: false,
        }
    }

    /// Lower tiles only, row tile by row tile, each tile column by column.
    fn packed() -> Self {
        Self {
            cs: TW,
            packed: true,
        }
    }

    /// Offset of row tile `t`.
    #[inline(always)]
    fn base(self, t: usize) -> usize {
        if self.packed {
            TW * TW * t * (t + 1) / 2
        } else {
            TW * t
        }
    }

    /// Values of a packed matrix of `nt` row tiles.
    fn size(self, nt: usize) -> usize {
        self.base(nt)
    }

    /// Offset of column `c` of tile `(t, u)`.
    #[inline(always)]
    fn col(self, t: usize, u: usize, c: usize) -> usize {
        self.base(t) + (u * TW + c) * self.cs
    }
}

/// The register block: `acc[n][c][l] = sum_{j < nj} a[n ts + j lda + l] b[j ldb + c]`
/// for `NT` tiles of eight rows of `a` (tile stride `ts`, feature stride
/// `lda`) against eight columns of `b` (feature stride `ldb`), with
/// explicit vectors (the compiler does not always vectorise the
/// single-tile case by itself).
#[inline(always)]
pub(crate) fn block<S: pulp::Simd, const NT: usize>(
    simd: S,
    a: &[f64],
    ts: usize,
    lda: usize,
    b: &[f64],
    ldb: usize,
    nj: usize,
) -> [[Lane; TW]; NT] {
    let mut acc = [[[0.0; TW]; TW]; NT];
    if nj == 0 {
        return acc;
    }
    assert!(a.len() >= (NT - 1) * ts + (nj - 1) * lda + TW && b.len() >= (nj - 1) * ldb + TW);
    for j in 0..nj {
        let bj: &Lane = b[j * ldb..j * ldb + TW].try_into().expect("lane");
        for (n, acc_n) in acc.iter_mut().enumerate() {
            let o = n * ts + j * lda;
            let (x, _) = S::as_simd_f64s(&a[o..o + TW]);
            for (acc_c, &bc) in acc_n.iter_mut().zip(bj) {
                let bv = simd.splat_f64s(bc);
                let (av, _) = S::as_mut_simd_f64s(acc_c);
                for (v, &xl) in av.iter_mut().zip(x) {
                    *v = simd.mul_add_f64s(xl, bv, *v);
                }
            }
        }
    }
    acc
}

/// `acc -= x b` on eight lanes.
#[inline(always)]
fn fnma<S: pulp::Simd>(simd: S, acc: &mut Lane, x: &Lane, b: f64) {
    let bv = simd.splat_f64s(b);
    let (av, _) = S::as_mut_simd_f64s(acc);
    let (xv, _) = S::as_simd_f64s(x);
    for (a, &x) in av.iter_mut().zip(xv) {
        *a = simd.negate_mul_add_f64s(x, bv, *a);
    }
}

/// `acc *= b` on eight lanes.
#[inline(always)]
fn scale<S: pulp::Simd>(simd: S, acc: &mut Lane, b: f64) {
    let bv = simd.splat_f64s(b);
    let (av, _) = S::as_mut_simd_f64s(acc);
    for a in av {
        *a = simd.mul_f64s(*a, bv);
    }
}

fn grow(v: &mut Vec<f64>, n: usize) {
    if v.len() < n {
        v.resize(n, 0.0);
    }
}
