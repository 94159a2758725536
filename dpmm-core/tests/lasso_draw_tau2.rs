//! `conjugate::lasso::draw_tau2` (all scales of a cluster at once, the
//! random numbers drawn first and the arithmetic pipelined) must give, bit
//! for bit, the draws of `tau2_conditional(beta_j, sigma2, lambda2).draw`
//! one after the other with the same random stream: for coefficients of
//! every size including exact zeros (the Levy limit, `mean = +inf`), across
//! the internal chunk boundary (lengths 1, 31, 32, 33, 71, 100), and it must
//! leave the stream where the one-by-one draws leave it.

use dpmm_core::conjugate::lasso::{draw_tau2, tau2_conditional};
use dpmm_core::dist::Dist;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

#[test]
fn batched_tau2_draws_equal_one_by_one_draws() {
    let mut gen_rng = StdRng::seed_from_u64(3);
    for (case, len) in [1usize, 31, 32, 33, 71, 100].into_iter().enumerate() {
        for (sigma2, lambda2) in [(1.0, 1.0), (0.03, 250.0), (40.0, 1e-4)] {
            let beta: Vec<f64> = (0..len)
                .map(|j| match j % 5 {
                    0 => 0.0,
                    1 => 1e-12 * gen_rng.random::<f64>(),
                    2 => -3.0 * gen_rng.random::<f64>(),
                    3 => 1e6 * gen_rng.random::<f64>(),
                    _ => gen_rng.random::<f64>() - 0.5,
                })
                .collect();
            let seed = 100 + case as u64;
            let mut rng = StdRng::seed_from_u64(seed);
            let mut got = vec![0.0; len];
            draw_tau2(&beta, sigma2, lambda2, &mut got, &mut rng).unwrap();
            let after: u64 = rng.random();
            let mut rng = StdRng::seed_from_u64(seed);
            let expected: Vec<f64> = beta
                .iter()
                .map(|&b| tau2_conditional(b, sigma2, lambda2).unwrap().draw(&mut rng))
                .collect();
            let after_expected: u64 = rng.random();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(&got),
                bits(&expected),
                "len {len}, sigma2 {sigma2}, lambda2 {lambda2}"
            );
            assert_eq!(after, after_expected, "the random stream is left elsewhere");
            assert!(got.iter().all(|t| t.is_finite() && *t > 0.0));
        }
    }
}

#[test]
fn batched_tau2_errors_name_the_input() {
    let mut rng = StdRng::seed_from_u64(1);
    let mut out = [0.0; 3];
    let err = draw_tau2(&[0.1, f64::INFINITY, 0.2], 1.0, 1.0, &mut out, &mut rng).unwrap_err();
    assert!(err.to_string().contains("beta[1]"), "{err}");
    let err = draw_tau2(&[0.1; 3], -1.0, 1.0, &mut out, &mut rng).unwrap_err();
    assert!(err.to_string().contains("sigma2"), "{err}");
    let err = draw_tau2(&[0.1; 3], 1.0, 0.0, &mut out, &mut rng).unwrap_err();
    assert!(err.to_string().contains("lambda2"), "{err}");
    assert!(draw_tau2(&[0.1; 2], 1.0, 1.0, &mut out, &mut rng).is_err());
}
