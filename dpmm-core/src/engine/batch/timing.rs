//! Ignored timing of the tiled kernels.

use super::cholesky::cholesky_tiles;
use super::marginals::gram_lower;
use super::*;
use crate::error::Result;

/// Microseconds per call of one batch of `reps` calls.
fn batch_us(reps: usize, f: &mut impl FnMut()) -> f64 {
    let t0 = std::time::Instant::now();
    for _ in 0..reps {
        f();
    }
    t0.elapsed().as_secs_f64() / reps as f64 * 1e6
}

/// Prints min and median over 31 batches of `reps` calls (the host is
/// noisy: compare variants in one process, alternating, not across
/// runs).
fn report(name: &str, reps: usize, mut f: impl FnMut()) {
    let mut t: Vec<f64> = (0..31).map(|_| batch_us(reps, &mut f)).collect();
    t.sort_by(f64::total_cmp);
    eprintln!("{name}: min {:.2} med {:.2} us", t[0], t[t.len() / 2]);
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
struct Chol<'a>(&'a mut [f64], usize);
impl pulp::WithSimd for Chol<'_> {
    type Output = Result<(f64, f64)>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Self::Output {
        cholesky_tiles(simd, self.0, Layout::packed(), self.1)
    }
}
struct Quad<'a>(ItemTiles<'a>, &'a [f64], &'a mut [f64]);
impl pulp::WithSimd for Quad<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let kp = self.2.len();
        for cb in 0..kp / TW {
            rss_block(simd, &self.0, self.1, kp, cb, None, self.2);
        }
    }
}

/// Per-call cost of the kernels at the benchmark size (r = 44, p = 71):
/// `cargo test --release -p dpmm-core --lib batch_kernel_timing -- --ignored --nocapture`.
#[test]
#[ignore = "timing"]
fn batch_kernel_timing() {
    let (r, p) = (44, 71);
    let rows: Vec<f64> = (0..r * p)
        .map(|v| ((v * 37) % 101) as f64 / 50.0 - 1.0)
        .collect();
    let c: Vec<f64> = (0..r).map(|v| v as f64 / 10.0).collect();
    let mut tiles = Tiles::default();
    tiles.push(&rows, &c, r, p);
    let item = tiles.item(0, r, p, 1e3, 44);
    let scales: Vec<f64> = (0..3 * p).map(|v| 0.2 + (v % 7) as f64 * 0.3).collect();
    let noise = [0.4, 0.9, 2.5];
    let mut out = [0.0; 3];
    let mut ws = BatchWork::default();
    report("ln_marginals, 3 auxiliaries (divide by 3)", 2000, || {
        ln_marginals(item, &scales, &noise, &mut out, &mut ws).unwrap();
    });
    let cols: Vec<u32> = (0..r as u32).collect();
    let mut rtc = vec![0.0; p];
    rtc_of(item, &mut rtc);
    let pivots = BoundTerms {
        rtc: &rtc,
        cols: &cols,
        ln_det2: 1.0,
    };
    let mut bw = BoundWork::default();
    report(
        "ln_marginal_bounds, first bounds only, 3 auxiliaries (divide by 3)",
        2000,
        || {
            ln_marginal_bounds(
                item,
                pivots,
                &scales,
                &noise,
                f64::INFINITY,
                &mut out,
                &mut bw,
            );
        },
    );
    report(
        "ln_marginal_bounds, 3 auxiliaries (divide by 3)",
        2000,
        || {
            ln_marginal_bounds(
                item,
                pivots,
                &scales,
                &noise,
                f64::NEG_INFINITY,
                &mut out,
                &mut bw,
            );
        },
    );
    struct Times<'a>(ItemTiles<'a>, &'a [f64], &'a mut [f64]);
    impl pulp::WithSimd for Times<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) {
            super::bounds::times::<S, 3>(simd, &self.0, self.1, self.2);
        }
    }
    struct TTimes<'a>(ItemTiles<'a>, &'a [f64], &'a mut [f64]);
    impl pulp::WithSimd for TTimes<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) {
            let o = self.2;
            super::bounds::transpose_times::<S, 3>(simd, &self.0, self.1, |j, w| {
                o[j] += w[0] + w[1] + w[2]
            });
        }
    }
    let mut mc = vec![0.0; 3 * item.c.len()];
    let mut wo = vec![0.0; p];
    report("bounds: R v, 3 vectors", 2000, || {
        pulp::Arch::new().dispatch(Times(item, &scales, &mut mc));
    });
    report("bounds: R'v, 3 vectors", 2000, || {
        pulp::Arch::new().dispatch(TTimes(item, &mc, &mut wo));
    });
    report("bounds: ln det, 3 auxiliaries", 2000, || {
        for a in 0..3 {
            out[a] = super::bounds::ln_det_lower_bound(pivots, &scales[a * p..(a + 1) * p]);
        }
    });
    let nt = n_tiles(r);
    let d = vec![0.5; p];
    let mut e = vec![0.0; p * TW];
    let mut m = vec![0.0; Layout::packed().size(nt)];
    report("gram_lower", 2000, || {
        pulp::Arch::new().dispatch(Gram(item, &d, &mut e, &mut m));
    });
    // the same with an upper-trapezoidal R (row i zero before feature i)
    let tri: Vec<f64> = (0..r * p)
        .map(|v| if v % p < v / p { 0.0 } else { rows[v] })
        .collect();
    let mut tiles_tri = Tiles::default();
    tiles_tri.push(&tri, &c, r, p);
    let item_tri = tiles_tri.item(0, r, p, 1e3, 44);
    let mut m_tri = m.clone();
    report("gram_lower, upper-trapezoidal R", 2000, || {
        pulp::Arch::new().dispatch(Gram(item_tri, &d, &mut e, &mut m_tri));
    });
    report(
        "ln_marginals, upper-trapezoidal R, 3 auxiliaries (divide by 3)",
        2000,
        || {
            ln_marginals(item_tri, &scales, &noise, &mut out, &mut ws).unwrap();
        },
    );
    let m0 = m.clone();
    report("copy (subtract below)", 2000, || m.copy_from_slice(&m0));
    report("copy + cholesky", 2000, || {
        m.copy_from_slice(&m0);
        pulp::Arch::new().dispatch(Chol(&mut m, r)).unwrap();
    });
    let bpack: Vec<f64> = (0..p * 32)
        .map(|v| ((v * 7) % 13) as f64 / 6.0 - 1.0)
        .collect();
    let mut rss = vec![0.0; 32];
    report("rss_block, 32 columns", 2000, || {
        pulp::Arch::new().dispatch(Quad(item, &bpack, &mut rss));
    });
    report("rss_block, upper-trapezoidal R, 32 columns", 2000, || {
        pulp::Arch::new().dispatch(Quad(item_tri, &bpack, &mut rss));
    });
    // 474 trajectories' tiles (12 MB, beyond the private caches) in turn,
    // as the fused pass of Algorithm 8 reads them: what a cold factor costs
    let many = 474;
    let mut cold = Tiles::default();
    for _ in 0..many {
        cold.push(&tri, &c, r, p);
    }
    let nt_r = r_tiles(r);
    let mut next = 0;
    let item_at = |next: &mut usize| {
        *next = (*next + 1) % many;
        cold.item(*next * nt_r, r, p, 1e3, 44)
    };
    report(
        "rss_block, upper-trapezoidal R, 32 columns, 474 items in turn",
        474,
        || {
            pulp::Arch::new().dispatch(Quad(item_at(&mut next), &bpack, &mut rss));
        },
    );
    report(
        "ln_marginals, upper-trapezoidal R, 3 auxiliaries, 474 items in turn",
        474,
        || {
            ln_marginals(item_at(&mut next), &scales, &noise, &mut out, &mut ws).unwrap();
        },
    );
    report(
        "rss_block then ln_marginals (3), upper-trapezoidal R, 474 items in turn",
        474,
        || {
            let it = item_at(&mut next);
            pulp::Arch::new().dispatch(Quad(it, &bpack, &mut rss));
            ln_marginals(it, &scales, &noise, &mut out, &mut ws).unwrap();
        },
    );
    let x = nalgebra::DMatrix::from_fn(200, p, |i, j| ((i * 31 + j * 17) % 23) as f64 / 11.0 - 1.0);
    let y = nalgebra::DVector::from_fn(200, |i, _| (i % 7) as f64 / 3.0);
    let st = crate::data::LinearSystem::new("t", y, x)
        .unwrap()
        .suff_stats();
    let tau2 = vec![0.7; p];
    let mut f = crate::engine::gauss::GaussFactor::new(p);
    report("GaussFactor::factor, p = 71", 2000, || {
        f.factor(&st, &tau2).unwrap();
    });
}
