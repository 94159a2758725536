//! Dense kernels of the assignment sweep on row-tiled factors, compiled
//! through `pulp` for the best instruction set found at run time (AVX-512,
//! AVX2/FMA, or scalar).
//!
//! **Layout.** Each trajectory's factor `R` (`r x p`, `R'R = X'X`) is
//! stored in tiles of [`TW`] rows: tile `T` holds, for each feature `j`, the
//! eight values `R[8T..8T+8, j]` contiguously, and zero rows pad the last
//! tile. Beside it are `c` with `R'c = X'Y` (for data, `c = Q'Y` when
//! `X = Q R`), zero padded to whole tiles, and each tile's leading zero
//! features ([`leading_zeros`]), which every kernel skips: an echelon `R`
//! (row `i` zero before feature `i`) has tile `T` zero before feature `8T`.
//! A product with any vector is then one 8-lane fused multiply-add per
//! (tile, feature), whatever the rank, and every kernel below is the same
//! register block ([`block`]): `NT` tiles times eight columns, `8 NT`
//! accumulators of eight lanes (16 for `NT = 2`, enough to hide the FMA
//! latency on two ports).
//!
//! **Point likelihoods** ([`rss_block`]): `R B` for a block of eight
//! coefficient vectors gives the residual sums of squares
//! `||Y - X b_k||^2 = (Y'Y - c'c) + ||R b_k - c||^2`, a sum of two
//! non-negative terms (no cancellation between `Y'Y` and `2 b'X'Y`).
//! Since every tile only adds squares, a block may stop after its first
//! tiles once each of its partial sums passes a limit (Algorithm 8's
//! screen of negligible clusters, `super::shared::Screen`).
//!
//! **Integrated marginals** ([`ln_marginals`], MATH.md section 6). With scale
//! vector `d`, `D = diag(d)` and `M = I_r + R D R'`, the push-through
//! identity `R (D^-1 + R'R)^-1 R' = I - M^-1` gives
//! `b'(D^-1 + X'X)^-1 b = c'c - c'M^-1 c` for `b = X'Y = R'c`, which is the
//! last pivot of the Cholesky of the bordered matrix
//!
//! ```text
//! [ M    c  ]            M = L L',   w = L^-1 c,
//! [ c'   c'c ]:          last pivot c'c - ||w||^2,
//! ```
//!
//! and with Sylvester's identity `det(I_n + X D X') = det M`,
//!
//! ```text
//! log N(Y | 0, s2 (I + X D X')) = -n/2 log(2 pi s2) - 1/2 log det M
//!                                 - (Y'Y - c'c + ||w||^2) / (2 s2).
//! ```
//!
//! The Gram block costs `r^2 p / 2` multiply-adds (lower tiles only, written
//! packed tile by tile with `I_r` added on the way; features at which a tile
//! of `R` is zero are skipped) and the blocked Cholesky
//! ([`cholesky_bordered`]) `r^3 / 6`, its panel updates by the same register
//! block and its column steps in registers.
//!
//! **Bounds on the marginals** ([`ln_marginal_bounds`]): from two products
//! with `R`, upper bounds that let Algorithm 8 leave an auxiliary's marginal
//! uncomputed when it is certain to be negligible (module `bounds`).
//!
//! Here: the layout, the register blocks and the lane helpers; in
//! `likelihood`, `marginals`, `cholesky` and `bounds`, the kernels.

pub(crate) mod bench_cases;
mod bounds;
mod cholesky;
mod likelihood;
mod marginals;
#[cfg(test)]
mod tests;

pub(crate) use bounds::{BoundTerms, BoundWork, ln_marginal_bounds, rtc_of};
pub(crate) use cholesky::cholesky_bordered;
pub(crate) use likelihood::{rss_block, rss_one};
pub(crate) use marginals::{BatchWork, ln_marginals};

/// Rows per tile (and columns per register block).
pub(crate) const TW: usize = 8;

/// Eight lanes.
type Lane = [f64; TW];

/// Row tiles of the bordered matrix `[M, c; c', c'c]` of a trajectory of
/// rank `r` (`r + 1` rows).
#[must_use]
pub(crate) fn n_tiles(r: usize) -> usize {
    (r + 1).div_ceil(TW)
}

/// Tiles of a factor of rank `r` (`r` rows).
#[must_use]
pub(crate) fn r_tiles(r: usize) -> usize {
    r.div_ceil(TW)
}

/// Tiled factors of trajectories, back to back: the tiles, each tile's
/// leading zero features and each tile's eight values of `c`.
#[derive(Debug, Clone, Default)]
pub(crate) struct Tiles {
    values: Vec<f64>,
    lz: Vec<usize>,
    border: Vec<f64>,
}

impl Tiles {
    /// Room for `n_tiles` tiles of `p` features (so that pushing that many
    /// never reallocates and the buffers hold no spare capacity).
    pub(crate) fn with_capacity(n_tiles: usize, p: usize) -> Self {
        Self {
            values: Vec::with_capacity(n_tiles * p * TW),
            lz: Vec::with_capacity(n_tiles),
            border: Vec::with_capacity(n_tiles * TW),
        }
    }

    /// Append the [`r_tiles`]`(r)` tiles of `rows` (`R`, `r x p` row-major)
    /// with `c` (`r` values, `R'c = X'Y`).
    pub(crate) fn push(&mut self, rows: &[f64], c: &[f64], r: usize, p: usize) {
        let nt = r_tiles(r);
        let base = self.values.len();
        self.values.resize(base + nt * p * TW, 0.0);
        for (t, row) in rows[..r * p].chunks_exact(p).enumerate() {
            let (tile, lane) = (t / TW, t % TW);
            for (j, &v) in row.iter().enumerate() {
                self.values[base + (tile * p + j) * TW + lane] = v;
            }
        }
        leading_zeros(&self.values[base..], nt, p, &mut self.lz);
        let b0 = self.border.len();
        self.border.resize(b0 + nt * TW, 0.0);
        self.border[b0..b0 + r].copy_from_slice(&c[..r]);
    }

    /// Tiles so far.
    pub(crate) fn len(&self) -> usize {
        self.lz.len()
    }

    /// The trajectory whose tiles are `t0..t0 + r_tiles(r)`, with `Y'Y`
    /// and `n`.
    pub(crate) fn item(&self, t0: usize, r: usize, p: usize, yty: f64, n: usize) -> ItemTiles<'_> {
        let t1 = t0 + r_tiles(r);
        let c = &self.border[t0 * TW..t1 * TW];
        ItemTiles {
            tiles: &self.values[t0 * p * TW..t1 * p * TW],
            lz: &self.lz[t0..t1],
            c,
            cc: c.iter().map(|v| v * v).sum(),
            r,
            p,
            yty,
            n,
        }
    }
}

/// Append, for each of the `nt` tiles of `tiles` (`p` features), the
/// number of leading features at which all its rows are zero (`p` for an
/// all-zero tile).
fn leading_zeros(tiles: &[f64], nt: usize, p: usize, lz: &mut Vec<usize>) {
    let ts = p * TW;
    lz.extend(tiles[..nt * ts].chunks_exact(ts).map(|tile| {
        tile.chunks_exact(TW)
            .take_while(|x| x.iter().all(|&v| v == 0.0))
            .count()
    }));
}

/// One trajectory's tiles (rank `r`, `p` features) with `c` and `c'c`,
/// `Y'Y` and `n`: all that its likelihoods and integrated marginals read.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ItemTiles<'a> {
    pub(crate) tiles: &'a [f64],
    /// Leading zero features of each tile.
    pub(crate) lz: &'a [usize],
    /// `c` (`R'c = X'Y`), zero padded to whole tiles.
    pub(crate) c: &'a [f64],
    pub(crate) cc: f64,
    pub(crate) r: usize,
    pub(crate) p: usize,
    pub(crate) yty: f64,
    pub(crate) n: usize,
}

impl ItemTiles<'_> {
    /// `R[a, j]` (`a < r`, `j < p`).
    #[inline(always)]
    #[must_use]
    pub(crate) fn r_at(&self, a: usize, j: usize) -> f64 {
        self.tiles[((a / TW) * self.p + j) * TW + a % TW]
    }

    /// `Y'Y - c'c`: the residual sum of squares of least squares (`>= 0`).
    #[must_use]
    pub(crate) fn rss0(&self) -> f64 {
        (self.yty - self.cc).max(0.0)
    }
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
