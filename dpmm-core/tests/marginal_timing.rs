//! CPU-time measurements of the marginal plug-ins at the sizes,
//! independent of machine load (criterion measures wall time, which on a
//! shared 2-core machine is inflated by other processes). Reads the thread's
//! on-CPU nanoseconds from `/proc/thread-self/schedstat` (Linux).
//!
//! Run with
//! `cargo test --release -p dpmm-core --test marginal_timing -- --ignored --nocapture`.

mod marginal_common;
use marginal_common::*;

use dpmm_core::marginal::{
    AuxiliaryScales, BaseParams, GaussianWorkspace, LaplaceMarginal, Marginal,
};
use nalgebra::DVector;
use std::hint::black_box;

fn cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

#[test]
#[ignore = "timing: run with cargo test --release -p dpmm-core --test marginal_timing -- --ignored --nocapture"]
fn cpu_time_of_marginals() {
    let Some(_) = cpu_ns() else {
        eprintln!("no /proc/thread-self/schedstat: skipped");
        return;
    };
    let params = BaseParams {
        sigma2: 0.5,
        lambda2: 2.0,
    };
    // Algorithm 8 auxiliary weights: m = 474 trajectories, m_aux = 3, p = 71, n = 44.
    let (m, m_aux, p, n) = (474, 3, 71, 44);
    let stats: Vec<_> = (0..m)
        .map(|i| correlated_system(n, p, 0.7, 0.3, i as u64).suff_stats())
        .collect();
    let aux = AuxiliaryScales { p };
    let mut ws = GaussianWorkspace::new(p);
    let mut tau2 = DVector::zeros(p);
    let mut r = rng(1);
    let sweeps = 10;
    let t0 = cpu_ns().unwrap();
    let mut acc = 0.0;
    for _ in 0..sweeps {
        for s in &stats {
            for _ in 0..m_aux {
                aux.draw_scales(&params, &mut r, &mut tau2);
                acc += aux.ln_weight(s, &tau2, &params, &mut ws).unwrap();
            }
        }
    }
    let per_sweep = (cpu_ns().unwrap() - t0) as f64 / sweeps as f64;
    black_box(acc);
    eprintln!(
        "auxiliary weights (draw scales + weight), m {m}, m_aux {m_aux}, p {p}, n {n}: {:.2} ms CPU per sweep, {:.2} us per weight",
        per_sweep / 1e6,
        per_sweep / 1e3 / (m * m_aux) as f64
    );
    // Reference point for this machine: nalgebra's (allocating) Cholesky of a
    // 71 x 71 SPD matrix.
    let a = &stats[0].xtx + nalgebra::DMatrix::<f64>::identity(p, p);
    let reps = 2000;
    let t0 = cpu_ns().unwrap();
    for _ in 0..reps {
        acc += black_box(a.clone()).cholesky().unwrap().l_dirty()[(p - 1, p - 1)];
    }
    eprintln!(
        "reference: nalgebra Cholesky::new of a {p} x {p} matrix (with clone): {:.2} us CPU",
        (cpu_ns().unwrap() - t0) as f64 / reps as f64 / 1e3
    );
    let reps = 2000;
    let t0 = cpu_ns().unwrap();
    for _ in 0..reps {
        acc += ws.factor(black_box(&stats[0]), &tau2).unwrap().ln_det;
    }
    eprintln!(
        "GaussianWorkspace::factor at p {p}: {:.2} us CPU",
        (cpu_ns().unwrap() - t0) as f64 / reps as f64 / 1e3
    );
    let t0 = cpu_ns().unwrap();
    for _ in 0..reps {
        aux.draw_scales(&params, &mut r, &mut tau2);
    }
    eprintln!(
        "AuxiliaryScales::draw_scales at p {p}: {:.2} us CPU",
        (cpu_ns().unwrap() - t0) as f64 / reps as f64 / 1e3
    );
    // Laplace marginal, cached and uncached.
    for (p, n) in [(12, 400), (71, 44)] {
        let s = correlated_system(n, p, 0.7, 0.3, 3).suff_stats();
        let cache = LaplaceMarginal.prepare(&s).unwrap();
        let reps = 20_000;
        let t0 = cpu_ns().unwrap();
        for _ in 0..reps {
            acc += LaplaceMarginal
                .ln_marginal(black_box(&s), &cache, &params)
                .unwrap();
        }
        let cached = (cpu_ns().unwrap() - t0) as f64 / reps as f64;
        let reps = 200;
        let t0 = cpu_ns().unwrap();
        for _ in 0..reps {
            let c = LaplaceMarginal.prepare(black_box(&s)).unwrap();
            acc += LaplaceMarginal.ln_marginal(&s, &c, &params).unwrap();
        }
        let uncached = (cpu_ns().unwrap() - t0) as f64 / reps as f64;
        eprintln!(
            "laplace p {p} n {n}: cached {:.2} us, uncached (eigen-decomposition each call) {:.1} us CPU",
            cached / 1e3,
            uncached / 1e3
        );
    }
    black_box(acc);
}

/// The Laplace `q0` of one Algorithm-2 sweep at the size: `ln_marginal`
/// from the cached decompositions of the 474 trajectories of
/// `sparse_linear_mixture(474, 71, 44, 30, 0.3, 42)` (rank 44 each), on
/// this thread, at three `(sigma2, lambda2)`: CPU time per sweep and per
/// coordinate (mean of 400 sweeps), and the wall time of the fastest of
/// 40 blocks of 10 sweeps.
#[test]
#[ignore = "timing: run with cargo test --release -p dpmm-core --test marginal_timing -- --ignored --nocapture"]
fn cpu_time_of_laplace_q0_sweep() {
    let Some(_) = cpu_ns() else {
        eprintln!("no /proc/thread-self/schedstat: skipped");
        return;
    };
    let (m, p, n) = (474, 71, 44);
    let (data, _) = dpmm_core::sim::synthetic::sparse_linear_mixture(m, p, n, 30, 0.3, 42).unwrap();
    let stats = data.stats();
    let caches: Vec<_> = stats
        .iter()
        .map(|s| LaplaceMarginal.prepare(s).unwrap())
        .collect();
    let mut acc = 0.0;
    for (sigma2, lambda2) in [(0.09, 1.0), (0.5, 2.0), (0.01, 100.0)] {
        let params = BaseParams { sigma2, lambda2 };
        // 40 blocks of 10 sweeps: CPU time of all 400 (schedstat is only
        // updated at scheduler ticks, too coarse for one block), and the
        // fastest block's wall time, the figure least disturbed by other
        // processes on the machine
        let c0 = cpu_ns().unwrap();
        let mut blocks: Vec<f64> = (0..40)
            .map(|_| {
                let t0 = std::time::Instant::now();
                for _ in 0..10 {
                    for (s, c) in stats.iter().zip(&caches) {
                        acc += LaplaceMarginal
                            .ln_marginal(black_box(s), c, &params)
                            .unwrap();
                    }
                }
                t0.elapsed().as_secs_f64() * 1e9 / 10.0
            })
            .collect();
        let cpu = (cpu_ns().unwrap() - c0) as f64 / 400.0;
        blocks.sort_by(f64::total_cmp);
        eprintln!(
            "laplace q0 sweep, m {m}, p {p}, n {n}, sigma2 {sigma2}, lambda2 {lambda2}: \
             {:.3} ms CPU per sweep ({:.2} ns per coordinate); fastest block {:.3} ms wall per sweep",
            cpu / 1e6,
            cpu / (m * p) as f64,
            blocks[0] / 1e6,
        );
    }
    black_box(acc);
}
