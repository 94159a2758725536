//! The tiled kernels as named cases for the criterion bench `kernels`
//! (`cargo bench -p dpmm-core --bench kernels`). The inputs are built here,
//! where the kernels are visible; the timing is criterion's, in `benches/`.
//! Not part of the public API (re-exported doc-hidden as
//! `dpmm_core::engine::bench_cases`).
//!
//! Sizes: one trajectory of rank `r = 44` and `p = 71` features (the
//! pedestrian-like benchmark shape), three auxiliaries, 32 cluster columns;
//! the "items in turn" cases cycle through 474 trajectories' tiles (12 MB,
//! beyond the private caches), as Algorithm 8's fused pass reads them.

use super::cholesky::cholesky_tiles;
use super::marginals::gram_lower;
use super::*;

/// One kernel call, named.
pub struct KernelCase {
    /// What one call does (`kernel/variant`).
    pub name: &'static str,
    /// One call of the kernel on inputs it owns.
    pub run: Box<dyn FnMut()>,
}

impl std::fmt::Debug for KernelCase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KernelCase")
            .field("name", &self.name)
            .finish()
    }
}

/// Rank and features of the benchmark trajectory.
const R: usize = 44;
const P: usize = 71;
/// Trajectories of the "in turn" cases.
const MANY: usize = 474;

/// The benchmark trajectory's factor rows (`R x P` row-major), made
/// upper-trapezoidal (row `a` zero before feature `a`, as an echelon
/// factor is) when `echelon`, and its `c`.
fn rows(echelon: bool) -> (Vec<f64>, Vec<f64>) {
    let rows = (0..R * P)
        .map(|v| {
            if echelon && v % P < v / P {
                0.0
            } else {
                ((v * 37) % 101) as f64 / 50.0 - 1.0
            }
        })
        .collect();
    (rows, (0..R).map(|v| v as f64 / 10.0).collect())
}

/// `copies` copies of the benchmark trajectory's tiles.
fn tiles(echelon: bool, copies: usize) -> Tiles {
    let (rows, c) = rows(echelon);
    let mut t = Tiles::default();
    for _ in 0..copies {
        t.push(&rows, &c, R, P);
    }
    t
}

/// Item `i` of `t` (the `i`-th copy of the benchmark trajectory).
fn item(t: &Tiles, i: usize) -> ItemTiles<'_> {
    t.item(i * r_tiles(R), R, P, 1e3, 44)
}

/// Auxiliary scales (three vectors of `P`) and noise variances.
fn scales() -> (Vec<f64>, [f64; 3]) {
    let s = (0..3 * P).map(|v| 0.2 + (v % 7) as f64 * 0.3).collect();
    (s, [0.4, 0.9, 2.5])
}

/// 32 packed cluster coefficient vectors.
fn bpack() -> Vec<f64> {
    (0..P * 32)
        .map(|v| ((v * 7) % 13) as f64 / 6.0 - 1.0)
        .collect()
}

struct Gram<'a>(ItemTiles<'a>, &'a [f64], &'a mut [f64], &'a mut [f64]);
impl pulp::WithSimd for Gram<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let Self(item, d, e, m) = self;
        gram_lower(simd, &item, d, e, m);
    }
}

struct Chol<'a>(&'a mut [f64]);
impl pulp::WithSimd for Chol<'_> {
    type Output = crate::error::Result<(f64, f64)>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Self::Output {
        cholesky_tiles(simd, self.0, Layout::packed(), R)
    }
}

struct Rss<'a>(ItemTiles<'a>, &'a [f64], &'a mut [f64]);
impl pulp::WithSimd for Rss<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let kp = self.2.len();
        for cb in 0..kp / TW {
            rss_block(simd, &self.0, self.1, kp, cb, None, self.2);
        }
    }
}

struct Times<'a>(ItemTiles<'a>, &'a [f64], &'a mut [f64]);
impl pulp::WithSimd for Times<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        super::bounds::times::<S, 3>(simd, &self.0, self.1, self.2);
    }
}

struct TransposeTimes<'a>(ItemTiles<'a>, &'a [f64], &'a mut [f64]);
impl pulp::WithSimd for TransposeTimes<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let o = self.2;
        super::bounds::transpose_times::<S, 3>(simd, &self.0, self.1, |j, w| {
            o[j] += w[0] + w[1] + w[2]
        });
    }
}

/// The integrated marginals of three auxiliaries (one call; divide by three
/// for one auxiliary).
fn marginals_case(name: &'static str, echelon: bool) -> KernelCase {
    let t = tiles(echelon, 1);
    let (s, noise) = scales();
    let (mut out, mut ws) = ([0.0; 3], BatchWork::default());
    KernelCase {
        name,
        run: Box::new(move || {
            ln_marginals(item(&t, 0), &s, &noise, &mut out, &mut ws).expect("marginals");
        }),
    }
}

/// The upper bounds on three auxiliaries' marginals; `first_only` stops
/// after the first bounds (a limit no bound reaches).
fn bounds_case(name: &'static str, first_only: bool) -> KernelCase {
    let t = tiles(false, 1);
    let (s, noise) = scales();
    let cols: Vec<u32> = (0..R as u32).collect();
    let mut rtc = vec![0.0; P];
    rtc_of(item(&t, 0), &mut rtc);
    let (mut out, mut bw) = ([0.0; 3], BoundWork::default());
    let limit = if first_only {
        f64::INFINITY
    } else {
        f64::NEG_INFINITY
    };
    KernelCase {
        name,
        run: Box::new(move || {
            let terms = BoundTerms {
                rtc: &rtc,
                cols: &cols,
                ln_det2: 1.0,
            };
            ln_marginal_bounds(item(&t, 0), terms, &s, &noise, limit, &mut out, &mut bw);
        }),
    }
}

/// The Gram block `I + R D R'` (lower tiles, packed).
fn gram_case(name: &'static str, echelon: bool) -> KernelCase {
    let t = tiles(echelon, 1);
    let d = vec![0.5; P];
    let mut e = vec![0.0; P * TW];
    let mut m = vec![0.0; Layout::packed().size(n_tiles(R))];
    KernelCase {
        name,
        run: Box::new(move || {
            pulp::Arch::new().dispatch(Gram(item(&t, 0), &d, &mut e, &mut m));
        }),
    }
}

/// Residual sums of squares against 32 clusters; `in_turn` cycles
/// through [`MANY`] trajectories.
fn rss_case(name: &'static str, echelon: bool, in_turn: bool) -> KernelCase {
    let t = tiles(echelon, if in_turn { MANY } else { 1 });
    let b = bpack();
    let mut rss = vec![0.0; 32];
    let mut next = 0;
    KernelCase {
        name,
        run: Box::new(move || {
            if in_turn {
                next = (next + 1) % MANY;
            }
            pulp::Arch::new().dispatch(Rss(item(&t, next), &b, &mut rss));
        }),
    }
}

/// Every case of the bench, in the order of the old timing report.
#[must_use]
pub fn kernel_cases() -> Vec<KernelCase> {
    let mut cases = vec![
        marginals_case("ln_marginals/3 auxiliaries", false),
        bounds_case("ln_marginal_bounds/first bounds only, 3 auxiliaries", true),
        bounds_case("ln_marginal_bounds/3 auxiliaries", false),
    ];
    {
        let t = tiles(false, 1);
        let (s, _) = scales();
        let mut mc = vec![0.0; 3 * item(&t, 0).c.len()];
        cases.push(KernelCase {
            name: "bounds/R v, 3 vectors",
            run: Box::new(move || {
                pulp::Arch::new().dispatch(Times(item(&t, 0), &s, &mut mc));
            }),
        });
    }
    {
        let t = tiles(false, 1);
        let mc = vec![0.5; 3 * item(&t, 0).c.len()];
        let mut wo = vec![0.0; P];
        cases.push(KernelCase {
            name: "bounds/R'v, 3 vectors",
            run: Box::new(move || {
                pulp::Arch::new().dispatch(TransposeTimes(item(&t, 0), &mc, &mut wo));
            }),
        });
    }
    {
        let t = tiles(false, 1);
        let (s, _) = scales();
        let cols: Vec<u32> = (0..R as u32).collect();
        let mut rtc = vec![0.0; P];
        rtc_of(item(&t, 0), &mut rtc);
        let mut out = [0.0; 3];
        cases.push(KernelCase {
            name: "bounds/ln det, 3 auxiliaries",
            run: Box::new(move || {
                let terms = BoundTerms {
                    rtc: &rtc,
                    cols: &cols,
                    ln_det2: 1.0,
                };
                for (a, o) in out.iter_mut().enumerate() {
                    *o = super::bounds::ln_det_lower_bound(terms, &s[a * P..(a + 1) * P]);
                }
            }),
        });
    }
    cases.push(gram_case("gram_lower/dense R", false));
    cases.push(gram_case("gram_lower/upper-trapezoidal R", true));
    cases.push(marginals_case(
        "ln_marginals/upper-trapezoidal R, 3 auxiliaries",
        true,
    ));
    {
        // the Gram block once, then copy + factor per call
        let t = tiles(false, 1);
        let d = vec![0.5; P];
        let mut e = vec![0.0; P * TW];
        let mut m0 = vec![0.0; Layout::packed().size(n_tiles(R))];
        pulp::Arch::new().dispatch(Gram(item(&t, 0), &d, &mut e, &mut m0));
        let mut m = m0.clone();
        cases.push(KernelCase {
            name: "cholesky/copy + factor",
            run: Box::new(move || {
                m.copy_from_slice(&m0);
                pulp::Arch::new().dispatch(Chol(&mut m)).expect("factor");
            }),
        });
    }
    cases.push(rss_case("rss_block/32 columns", false, false));
    cases.push(rss_case(
        "rss_block/upper-trapezoidal R, 32 columns",
        true,
        false,
    ));
    cases.push(rss_case(
        "rss_block/upper-trapezoidal R, 32 columns, 474 items in turn",
        true,
        true,
    ));
    {
        let t = tiles(true, MANY);
        let (s, noise) = scales();
        let b = bpack();
        let (mut out, mut ws, mut rss) = ([0.0; 3], BatchWork::default(), vec![0.0; 32]);
        let mut next = 0;
        cases.push(KernelCase {
            name: "rss_block then ln_marginals/upper-trapezoidal R, 474 items in turn",
            run: Box::new(move || {
                next = (next + 1) % MANY;
                let it = item(&t, next);
                pulp::Arch::new().dispatch(Rss(it, &b, &mut rss));
                ln_marginals(it, &s, &noise, &mut out, &mut ws).expect("marginals");
            }),
        });
    }
    {
        let x =
            nalgebra::DMatrix::from_fn(200, P, |i, j| ((i * 31 + j * 17) % 23) as f64 / 11.0 - 1.0);
        let y = nalgebra::DVector::from_fn(200, |i, _| (i % 7) as f64 / 3.0);
        let st = crate::data::LinearSystem::new("t", y, x)
            .expect("system")
            .suff_stats();
        let tau2 = vec![0.7; P];
        let mut f = crate::engine::gauss::GaussFactor::new(P);
        cases.push(KernelCase {
            name: "GaussFactor::factor/p = 71",
            run: Box::new(move || f.factor(&st, &tau2).expect("factor")),
        });
    }
    cases
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every case runs (twice: the cycling ones keep their state) and the
    /// names are distinct, so the bench's group ids are.
    #[test]
    fn every_case_runs_once_and_names_are_distinct() {
        let mut cases = kernel_cases();
        for c in &mut cases {
            (c.run)();
            (c.run)();
        }
        let mut names: Vec<_> = cases.iter().map(|c| c.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), cases.len());
    }
}
