//! The distribution values against independent references: densities
//! against statrs' implementations, CDFs and moments against numerical
//! integration of the density (to 1e-5; the quadrature error is about 1e-7),
//! draws by KS at a false-alarm rate of 1e-3 (20000 draws), and the inverse
//! Gaussian sampler through Shuster's (1968) identity
//! `lambda (X - mu)^2 / (mu^2 X) ~ chi^2_1`, which uses neither our CDF nor
//! our density.

mod conjugate_support;

use conjugate_support::{GridPosterior, rel};
use dpmm_core::dist::{
    Beta, Dist, Exponential, Gamma, InvGamma, InverseGaussian, Normal, ReciprocalInverseGaussian,
    Univariate,
};
use dpmm_core::testing::ks::{ks_test, ks_test_dist};
use rand::SeedableRng;
use rand::rngs::StdRng;
use statrs::distribution::{Continuous, ContinuousCDF};

const FALSE_ALARM: f64 = 1e-3;

/// CDF and moments against the integrated density, and draws by KS against the CDF.
fn check_law<D: Univariate>(name: &str, d: &D, lo: f64, hi: f64, log_scale: bool, seed: u64) {
    let grid = GridPosterior::new(lo, hi, 60_001, log_scale, |x| d.ln_pdf(&x));
    let gap = grid.max_cdf_gap(d);
    assert!(gap < 1e-5, "{name}: cdf gap {gap}");
    if let Some(m) = d.mean() {
        assert!(
            rel(m, grid.mean) < 1e-5,
            "{name}: mean {m} vs {}",
            grid.mean
        );
    }
    if let Some(v) = d.variance() {
        assert!(rel(v, grid.var) < 1e-4, "{name}: var {v} vs {}", grid.var);
    }
    let ks = ks_test_dist(d, 20_000, seed, FALSE_ALARM).unwrap();
    assert!(ks.passed, "{name}: {ks:?}");
}

#[test]
fn densities_match_statrs() {
    let xs = [0.05, 0.3, 1.0, 2.7, 9.0];
    let g = Gamma::new(2.5, 1.7).unwrap();
    let sg = statrs::distribution::Gamma::new(2.5, 1.7).unwrap();
    let ig = InvGamma::new(3.5, 2.0).unwrap();
    let sig = statrs::distribution::InverseGamma::new(3.5, 2.0).unwrap();
    let e = Exponential::new(0.6).unwrap();
    let se = statrs::distribution::Exp::new(0.6).unwrap();
    let n = Normal::new(0.5, 2.0).unwrap();
    let sn = statrs::distribution::Normal::new(0.5, 2f64.sqrt()).unwrap();
    for &x in &xs {
        assert!((g.ln_pdf(&x) - sg.ln_pdf(x)).abs() < 1e-12);
        assert!((g.cdf(x) - sg.cdf(x)).abs() < 1e-12);
        assert!((ig.ln_pdf(&x) - sig.ln_pdf(x)).abs() < 1e-12);
        assert!((ig.cdf(x) - sig.cdf(x)).abs() < 1e-10);
        assert!((e.ln_pdf(&x) - se.ln_pdf(x)).abs() < 1e-12);
        assert!((n.ln_pdf(&x) - sn.ln_pdf(x)).abs() < 1e-12);
        assert!((n.cdf(x) - sn.cdf(x)).abs() < 1e-11);
    }
    let b = Beta::new(2.5, 0.8).unwrap();
    let sb = statrs::distribution::Beta::new(2.5, 0.8).unwrap();
    for &x in &[0.05, 0.3, 0.5, 0.9, 0.99] {
        assert!((b.ln_pdf(&x) - sb.ln_pdf(x)).abs() < 1e-12);
        assert!((b.cdf(x) - sb.cdf(x)).abs() < 1e-12);
    }
}

#[test]
fn gamma_family_laws() {
    check_law("Gamma", &Gamma::new(2.5, 1.7).unwrap(), 1e-8, 1e3, true, 1);
    check_law(
        "Gamma small shape",
        &Gamma::new(0.4, 2.0).unwrap(),
        1e-40,
        1e3,
        true,
        2,
    );
    check_law(
        "InvGamma",
        &InvGamma::new(4.5, 2.0).unwrap(),
        1e-4,
        1e6,
        true,
        3,
    );
    check_law(
        "Exponential",
        &Exponential::new(0.6).unwrap(),
        1e-12,
        1e3,
        true,
        4,
    );
    check_law(
        "Normal",
        &Normal::new(0.5, 2.0).unwrap(),
        -20.0,
        20.0,
        false,
        5,
    );
    check_law("Beta", &Beta::new(2.5, 3.5).unwrap(), 0.0, 1.0, false, 6);
}

#[test]
fn inverse_gaussian_laws() {
    for (i, &(mu, lambda)) in [(1.0, 1.0), (2.0, 5.0), (0.3, 20.0), (5.0, 0.5)]
        .iter()
        .enumerate()
    {
        let w = InverseGaussian::new(mu, lambda).unwrap();
        check_law("InverseGaussian", &w, 1e-6, 1e5, true, 10 + i as u64);
        let t = ReciprocalInverseGaussian::new(mu, lambda).unwrap();
        // Density with the Jacobian, CDF from the IG survival function, moments.
        check_law(
            "ReciprocalInverseGaussian",
            &t,
            1e-6,
            1e6,
            true,
            20 + i as u64,
        );
    }
}

/// Shuster (1968): `lambda (X - mu)^2 / (mu^2 X) ~ chi^2_1` for X ~ IG(mu,
/// lambda), including `mu / lambda = 1e10`, where the unrearranged
/// Michael-Schucany-Haas formula of `rand_distr` cancels catastrophically
/// (measured: 89% of its draws are <= 0 there, KS p-value 0). The statistic
/// is invariant under `x -> mu^2 / x`, so it does not see which root the
/// sampler keeps; `inverse_gaussian_laws` does (breaking the acceptance
/// test `u <= mu / (mu + x)` fails it).
#[test]
fn inverse_gaussian_sampler_satisfies_shusters_identity() {
    let chi2 = statrs::distribution::ChiSquared::new(1.0).unwrap();
    for (i, &(mu, lambda)) in [
        (1.0, 1.0),
        (2.0, 5.0),
        (1e6, 1.0),
        (1e10, 1.0),
        (1e3, 1e-3),
        (1e-3, 1e3),
    ]
    .iter()
    .enumerate()
    {
        let w = InverseGaussian::new(mu, lambda).unwrap();
        let mut rng = StdRng::seed_from_u64(40 + i as u64);
        let v: Vec<f64> = (0..20_000)
            .map(|_| {
                let x = w.draw(&mut rng);
                assert!(x > 0.0 && x.is_finite());
                lambda * (x / mu - 1.0).powi(2) / x
            })
            .collect();
        let ks = ks_test(&v, |q| chi2.cdf(q), FALSE_ALARM).unwrap();
        assert!(ks.passed, "IG({mu}, {lambda}): {ks:?}");
    }
}

/// `mean = +inf`: the Levy law; `1 / X ~ Gamma(1/2, rate lambda / 2)`.
#[test]
fn levy_limit_is_a_gamma_reciprocal() {
    let lambda = 1.7;
    let t = ReciprocalInverseGaussian::new(f64::INFINITY, lambda).unwrap();
    let g = Gamma::new(0.5, lambda / 2.0).unwrap();
    for &x in &[0.01, 0.3, 1.0, 4.0] {
        assert!((t.cdf(x) - g.cdf(x)).abs() < 1e-10, "cdf at {x}");
        assert!((t.ln_pdf(&x) - g.ln_pdf(&x)).abs() < 1e-10, "pdf at {x}");
    }
    assert_eq!(t.mean(), g.mean());
    let ks = ks_test_dist(&t, 20_000, 50, FALSE_ALARM).unwrap();
    assert!(ks.passed, "{ks:?}");
}

#[test]
fn constructors_name_the_bad_parameter() {
    let msg = |e: dpmm_core::DpmmError| e.to_string();
    assert!(msg(Gamma::new(-1.0, 1.0).unwrap_err()).contains("shape"));
    assert!(msg(Gamma::new(1.0, f64::NAN).unwrap_err()).contains("rate"));
    assert!(msg(InvGamma::new(1.0, 0.0).unwrap_err()).contains("scale"));
    assert!(msg(Exponential::new(f64::INFINITY).unwrap_err()).contains("rate"));
    assert!(msg(InverseGaussian::new(0.0, 1.0).unwrap_err()).contains("mean"));
    assert!(msg(InverseGaussian::new(1.0, -2.0).unwrap_err()).contains("shape"));
    assert!(msg(Normal::new(0.0, -1.0).unwrap_err()).contains("variance"));
    assert!(msg(Beta::new(1.0, 0.0).unwrap_err()).contains("beta"));
    let d = dpmm_core::dist::Dirichlet::new(nalgebra::DVector::from_vec(vec![1.0, -1.0]));
    assert!(msg(d.unwrap_err()).contains("alpha[1]"));
}

#[test]
fn mv_normal_precision_validates_and_draws_without_reallocating() {
    use dpmm_core::dist::MvNormalPrecision;
    use nalgebra::{Cholesky, DMatrix, DVector};
    let a = DMatrix::from_row_slice(2, 2, &[2.0, 0.3, 0.3, 1.0]);
    let chol = Cholesky::new(a).unwrap();
    assert!(MvNormalPrecision::new(DVector::zeros(3), chol.clone(), 1.0).is_err());
    assert!(MvNormalPrecision::new(DVector::zeros(2), chol.clone(), 0.0).is_err());
    let mvn = MvNormalPrecision::new(DVector::from_vec(vec![1.0, 2.0]), chol, 0.5).unwrap();
    let mut out = DVector::zeros(2);
    let ptr = out.as_ptr();
    let mut rng = StdRng::seed_from_u64(3);
    let (mut s0, mut s1) = (0.0, 0.0);
    let n = 20_000;
    for _ in 0..n {
        mvn.draw_into(&mut rng, &mut out);
        s0 += out[0];
        s1 += out[1];
    }
    assert_eq!(ptr, out.as_ptr());
    // Means within 5 standard errors.
    let cov = mvn.covariance();
    assert!((s0 / n as f64 - 1.0).abs() < 5.0 * (cov[(0, 0)] / n as f64).sqrt());
    assert!((s1 / n as f64 - 2.0).abs() < 5.0 * (cov[(1, 1)] / n as f64).sqrt());
}
