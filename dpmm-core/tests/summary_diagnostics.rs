//! Split R-hat and ESS against theory: AR(1) chains have
//! `ESS = n (1 - rho) / (1 + rho)`; iid chains have R-hat near 1; chains with
//! shifted locations or scales, or a trend, have R-hat above 1.1.
//!
//! Tolerances: the relative standard deviation of an integrated
//! autocorrelation time estimate with window `W` is about
//! `sqrt(2 (2W + 1) / N)` (Sokal 1997, "Monte Carlo methods in statistical
//! mechanics", eq. 3.19); each test states its `W`, `N` and the multiple of
//! that standard deviation it allows.

use dpmm_core::summary::{ess_basic, ess_bulk, mcse_mean, split_rhat, split_rhat_basic};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};

fn ar1(rho: f64, n: usize, seed: u64) -> Vec<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut x: f64 = StandardNormal.sample(&mut rng);
    (0..n)
        .map(|_| {
            let z: f64 = StandardNormal.sample(&mut rng);
            x = rho * x + (1.0 - rho * rho).sqrt() * z;
            x
        })
        .collect()
}

fn refs(chains: &[Vec<f64>]) -> Vec<&[f64]> {
    chains.iter().map(Vec::as_slice).collect()
}

#[test]
fn ess_of_ar1_chains_matches_theory() {
    // (rho, chains, draws per chain, window W where the monotone sequence
    // typically stops). Allow 4 relative standard deviations.
    for (rho, m, n, w) in [
        (0.5, 4, 5000, 10.0),
        (0.9, 4, 25_000, 60.0),
        (0.0, 4, 5000, 4.0),
    ] {
        let chains: Vec<Vec<f64>> = (0..m).map(|c| ar1(rho, n, 100 + c as u64)).collect();
        let total = (m * n) as f64;
        let theory = total * (1.0 - rho) / (1.0 + rho);
        let rel_sd = (2.0 * (2.0 * w + 1.0) / total).sqrt();
        for (name, ess) in [
            ("basic", ess_basic(&refs(&chains)).unwrap()),
            ("bulk", ess_bulk(&refs(&chains)).unwrap()),
        ] {
            let rel = (ess / theory - 1.0).abs();
            assert!(
                rel < 4.0 * rel_sd,
                "rho {rho} {name}: ESS {ess:.0} vs theory {theory:.0} (rel. error {rel:.3}, sd {rel_sd:.3})"
            );
        }
    }
}

#[test]
fn antithetic_chain_has_ess_above_n() {
    // rho = -0.5: ESS = 3 n. Geyer's pairing handles negative correlations.
    let chains: Vec<Vec<f64>> = (0..4).map(|c| ar1(-0.5, 5000, 7 + c)).collect();
    let ess = ess_basic(&refs(&chains)).unwrap();
    let theory = 3.0 * 20_000.0;
    let rel_sd = (2.0 * 9.0 / 20_000.0f64).sqrt();
    assert!(
        (ess / theory - 1.0).abs() < 4.0 * rel_sd,
        "ESS {ess} vs {theory}"
    );
}

#[test]
fn mcse_is_sd_over_root_ess() {
    let chains: Vec<Vec<f64>> = (0..4).map(|c| ar1(0.5, 4000, 40 + c)).collect();
    let se = mcse_mean(&refs(&chains)).unwrap();
    // Theory: sd 1, ESS = 16000 / 3.
    let theory = (3.0f64 / 16_000.0).sqrt();
    assert!((se / theory - 1.0).abs() < 0.15, "{se} vs {theory}");
}

#[test]
fn rhat_is_near_one_for_iid_and_large_for_disagreeing_chains() {
    let iid: Vec<Vec<f64>> = (0..4).map(|c| ar1(0.0, 1000, 200 + c)).collect();
    let r = split_rhat(&refs(&iid)).unwrap();
    // Under iid draws R-hat - 1 is O(1/n); 1.01 is Vehtari et al.'s threshold.
    assert!(r < 1.01, "iid R-hat {r}");
    assert!(split_rhat_basic(&refs(&iid)).unwrap() < 1.01);

    // One chain shifted by one standard deviation.
    let mut shifted = iid.clone();
    shifted[0].iter_mut().for_each(|v| *v += 1.0);
    let r = split_rhat(&refs(&shifted)).unwrap();
    assert!(r > 1.1, "shifted R-hat {r}");

    // One chain with three times the scale: the location R-hat misses it,
    // the folded (tail) part of the rank-normalised R-hat catches it.
    let mut scaled = iid.clone();
    scaled[0].iter_mut().for_each(|v| *v *= 3.0);
    let basic = split_rhat_basic(&refs(&scaled)).unwrap();
    let r = split_rhat(&refs(&scaled)).unwrap();
    assert!(
        basic < 1.05,
        "basic R-hat should not see a scale change: {basic}"
    );
    assert!(r > 1.1, "folded R-hat {r}");

    // A single chain with a trend: only the split catches it.
    let trend: Vec<f64> = (0..2000)
        .map(|i| i as f64 / 500.0 + iid[1][i % 1000])
        .collect();
    let r = split_rhat(&[&trend]).unwrap();
    assert!(r > 1.1, "trend R-hat {r}");
}

#[test]
fn diagnostics_reject_bad_input() {
    assert!(split_rhat(&[]).is_err());
    assert!(ess_bulk(&[&[1.0, 2.0, 3.0]]).is_err());
    assert!(ess_bulk(&[&[1.0, 2.0, 3.0, 4.0], &[1.0, 2.0, 3.0]]).is_err());
    assert!(split_rhat(&[&[1.0, f64::NAN, 3.0, 4.0]]).is_err());
}

#[test]
fn scalar_diagnostics_agree_with_the_single_functions() {
    use dpmm_core::model::Draw;
    use dpmm_core::summary::scalar_diagnostics;
    let traces: Vec<Vec<f64>> = (0..3).map(|c| ar1(0.7, 500, 300 + c)).collect();
    let chains: Vec<Vec<Draw>> = traces
        .iter()
        .map(|t| {
            t.iter()
                .map(|&x| Draw {
                    scalars: vec![x, 2.0],
                    ..Draw::default()
                })
                .collect()
        })
        .collect();
    let s = scalar_diagnostics(&chains, &["x".into(), "fixed".into()]).unwrap();
    assert_eq!(s[0].rhat, split_rhat(&refs(&traces)).unwrap());
    assert_eq!(s[0].ess_bulk, ess_bulk(&refs(&traces)).unwrap());
    assert_eq!(s[0].mcse, mcse_mean(&refs(&traces)).unwrap());
    let all: Vec<f64> = traces.concat();
    let m = all.iter().sum::<f64>() / all.len() as f64;
    assert!((s[0].mean - m).abs() < 1e-12);
    assert_eq!(
        (s[1].mean, s[1].sd, s[1].rhat, s[1].ess_bulk),
        (2.0, 0.0, 1.0, 1500.0)
    );
}
