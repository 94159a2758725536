//! Horseshoe regression (Carvalho, Polson & Scott 2010) through the
//! half-Cauchy's inverse-gamma augmentation (Makalic & Schmidt 2016), in
//! both spellings: `HalfCauchy` on the variances (`tau2 ~ HalfCauchy(1.0)`
//! declares `tau2 = tau^2` with `tau ~ C+(0, 1)`), and the
//! all-inverse-gamma form written out. Checks:
//! - `PLAN`: the local and global variances by `InvGamma x NormalVariance`,
//!   their auxiliaries by `InvGamma x InvGammaScale`, the expansion named;
//! - the `HalfCauchy` spelling is exactly its expansion (same chain, draw for
//!   draw, as the hand-written inverse-gamma model);
//! - every conditional's log-density differences equal `log_joint`'s;
//! - the prior: `sqrt(lambda2_j)` is half-Cauchy, `P(sqrt(lambda2_j) > q) =
//!   1 - (2 / pi) atan(q)` (20 000 values, tolerance 4.5 binomial standard
//!   errors, false-alarm rate about 1e-5 each);
//! - Geweke's joint-distribution test (4 000 marginal draws and 2 chains of
//!   4 000 kept of 40 000 sweeps each, thinned by 10; family-wise
//!   false-alarm rate 0.01 by Bonferroni over the test functions), on a
//!   weak design (see the test for why).

#[allow(dead_code)] // `run` is not used: this test sets its own thinning
mod macro_common;

use dpmm::dist::Dist;
use dpmm::model::Model;
use dpmm::testing::geweke::{Generated, GewekeConfig, geweke_test};
use macro_common::designs;
use rand::SeedableRng;
use rand::rngs::StdRng;

dpmm::model! {
    /// Horseshoe regression, half-Cauchy local and global scales.
    pub model Horseshoe {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        tau2 ~ HalfCauchy(1.0);
        lambda2[j] ~ HalfCauchy(1.0);
        beta[j] ~ Normal(0, sigma2 * tau2 * lambda2[j]);
        y ~ Normal(x * beta, sigma2);
    }
}

dpmm::model! {
    /// The same, in Makalic & Schmidt's all-inverse-gamma form.
    pub model HorseshoeInvGamma {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        nu_tau2 ~ InvGamma(0.5, 1 / (1.0 * 1.0));
        tau2 ~ InvGamma(0.5, 1 / nu_tau2);
        nu_lambda2[j] ~ InvGamma(0.5, 1 / (1.0 * 1.0));
        lambda2[j] ~ InvGamma(0.5, 1 / nu_lambda2[j]);
        beta[j] ~ Normal(0, sigma2 * tau2 * lambda2[j]);
        y ~ Normal(x * beta, sigma2);
    }
}

#[test]
fn plan_names_the_rules_and_the_expansion() {
    let steps: Vec<(&str, &str)> = Horseshoe::PLAN
        .iter()
        .map(|s| (s.variable, s.update))
        .collect();
    assert_eq!(steps[0].0, "beta");
    for v in ["tau2", "lambda2"] {
        assert!(
            steps
                .iter()
                .any(|(n, u)| *n == v && *u == "InvGamma-Normal (variance)"),
            "{v}: {steps:?}"
        );
    }
    assert!(
        steps.iter().any(|(n, u)| *n
            == "nu_lambda2 (from `lambda2[j] ~ HalfCauchy(1)` => `nu_lambda2[j] ~ InvGamma(0.5, 1 / (1 * 1)); lambda2[j] ~ InvGamma(0.5, 1 / nu_lambda2[j])`)"
            && *u == "InvGamma-InvGamma (scale)"),
        "{steps:?}"
    );
    let updates =
        |s: &[dpmm::model::PlanStep]| -> Vec<&str> { s.iter().map(|x| x.update).collect() };
    assert_eq!(updates(Horseshoe::PLAN), updates(HorseshoeInvGamma::PLAN));
}

fn warm() -> (HorseshoeInvGamma, <HorseshoeInvGamma as Model>::State) {
    let base = HorseshoeInvGamma::new(
        &designs(3, 2, 6, 3, 0.0),
        HorseshoeInvGammaSettings::default(),
    )
    .unwrap();
    let mut rng = StdRng::seed_from_u64(4);
    let truth = base.sample_prior(&mut rng).unwrap();
    let data = base.sample_data(&truth, &mut rng).unwrap();
    let model = base.with_data(&data).unwrap();
    let mut state = model.init(&mut rng).unwrap();
    for _ in 0..10 {
        model.sweep(&mut state, &mut rng).unwrap();
    }
    (model, state)
}

#[test]
fn half_cauchy_is_its_expansion() {
    let hand = HorseshoeInvGamma::new(
        &designs(5, 2, 6, 3, 0.0),
        HorseshoeInvGammaSettings::default(),
    )
    .unwrap();
    let mut rng = StdRng::seed_from_u64(8);
    let truth = hand.sample_prior(&mut rng).unwrap();
    let data = hand.sample_data(&truth, &mut rng).unwrap();
    let hand = hand.with_data(&data).unwrap();
    let short = Horseshoe::new(&data, HorseshoeSettings::default()).unwrap();
    let (mut ra, mut rb) = (StdRng::seed_from_u64(3), StdRng::seed_from_u64(3));
    let mut sa = short.init(&mut ra).unwrap();
    let mut sb = hand.init(&mut rb).unwrap();
    for sweep in 0..20 {
        short.sweep(&mut sa, &mut ra).unwrap();
        hand.sweep(&mut sb, &mut rb).unwrap();
        assert_eq!(short.record(&sa), hand.record(&sb), "sweep {sweep}");
        assert_eq!(sa.lambda2, sb.lambda2);
        assert_eq!(sa.nu_lambda2, sb.nu_lambda2);
    }
}

#[test]
fn conditionals_are_the_joint_up_to_a_constant() {
    let (model, state) = warm();
    let check = |name: &str,
                 set: &dyn Fn(&mut <HorseshoeInvGamma as Model>::State, f64),
                 law: &dpmm::dist::InvGamma| {
        let (x1, x2) = (0.35, 2.6);
        let (mut a, mut b) = (state.clone(), state.clone());
        set(&mut a, x1);
        set(&mut b, x2);
        // the coefficient prior reads the cached product of the factors
        dpmm::testing::geweke::GenerativeModel::refresh(&model, &mut a).unwrap();
        dpmm::testing::geweke::GenerativeModel::refresh(&model, &mut b).unwrap();
        let joint = model.log_joint(&a) - model.log_joint(&b);
        let cond = law.ln_pdf(&x1) - law.ln_pdf(&x2);
        assert!(
            (joint - cond).abs() < 1e-9 * (1.0 + joint.abs()),
            "{name}: joint {joint} vs conditional {cond}"
        );
    };
    check(
        "tau2",
        &|s, x| s.tau2 = x,
        &model.conditional_tau2(&state).unwrap(),
    );
    check(
        "nu_tau2",
        &|s, x| s.nu_tau2 = x,
        &model.conditional_nu_tau2(&state).unwrap(),
    );
    for j in 0..3 {
        check(
            "lambda2",
            &|s, x| s.lambda2[j] = x,
            &model.conditional_lambda2(&state, j).unwrap(),
        );
        check(
            "nu_lambda2",
            &|s, x| s.nu_lambda2[j] = x,
            &model.conditional_nu_lambda2(&state, j).unwrap(),
        );
    }
    let law = model.conditional_sigma2(&state).unwrap();
    check("sigma2", &|s, x| s.sigma2 = x, &law);
}

#[test]
fn local_scales_are_half_cauchy_a_priori() {
    let model = Horseshoe::new(&designs(6, 1, 2, 4, 0.0), HorseshoeSettings::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(15);
    let qs = [0.2, 1.0, 6.0];
    let (mut n, mut counts) = (0, [0usize; 3]);
    for _ in 0..5_000 {
        let s = model.sample_prior(&mut rng).unwrap();
        for l in s.lambda2.iter() {
            n += 1;
            for (k, q) in qs.iter().enumerate() {
                counts[k] += usize::from(l.sqrt() > *q);
            }
        }
    }
    for (k, q) in qs.iter().enumerate() {
        let p = 1.0 - 2.0 / std::f64::consts::PI * q.atan();
        let f = counts[k] as f64 / n as f64;
        let se = (p * (1.0 - p) / n as f64).sqrt();
        assert!((f - p).abs() <= 4.5 * se, "q {q}: {f} vs {p}");
    }
}

/// `designs(seed, m, n, p, 0)` with every design scaled by `s`.
fn scaled_designs(seed: u64, m: usize, n: usize, p: usize, s: f64) -> dpmm::Dataset {
    let d = designs(seed, m, n, p, 0.0);
    let systems = d
        .systems()
        .iter()
        .enumerate()
        .map(|(i, sys)| {
            dpmm::LinearSystem::new(&format!("t{i}"), sys.y().clone(), sys.x() * s).unwrap()
        })
        .collect();
    dpmm::Dataset::from_systems(systems).unwrap()
}

/// Horseshoe regression, 2 trajectories x 3 rows, p = 3, designs scaled by
/// 0.01. Geweke's successive-conditional chain alternates `beta | y` and `y
/// | beta`; with an informative design a large `beta` moves by about one
/// least-squares standard error per sweep, so the chain reaches the
/// horseshoe's polynomial tails only by a slow random walk and under-visits
/// them. Measured (same seeds, 2 x 4 000 draws): designs scaled by 1 (thin
/// 25) give max |z| 6.8 on `mean ln |beta|^2`, by 0.1 (thin 10) 4.5, by 0.01
/// 0.9; the same graphs with light-tailed `InvGamma(3, 2)` priors pass at
/// scale 1 (per-feature factors, a per-feature and a global parent). So the
/// weak design tests the new part, the prior side (the half-Cauchy
/// augmentation's conditionals), while the likelihood side is covered by the
/// other Geweke tests. The successive chains are thinned by 10.
#[test]
fn geweke_horseshoe() {
    let m = Horseshoe::new(
        &scaled_designs(7, 2, 3, 3, 0.01),
        HorseshoeSettings::default(),
    )
    .unwrap();
    let cfg = GewekeConfig::new()
        .marginal(4_000)
        .successive(4_000)
        .chains(2)
        .thin(10)
        .alpha(0.01)
        .seed(41);
    let t = std::time::Instant::now();
    let r = geweke_test(&Generated::new(m), &cfg).unwrap();
    println!("{r}  wall time {:.2} s", t.elapsed().as_secs_f64());
    assert!(r.passed(), "{r}");
}

/// The informative design (scale 1) that the batch-means test rejects, with
/// many short successive chains instead (`GewekeConfig::batches(1)`: each
/// of 400 chains starts from its own exact prior draw and is one batch, so
/// the standard error comes from the spread of the chain means and is valid
/// however slowly each chain reaches the tails). Family-wise false alarm
/// 0.01, Student-t threshold with 399 degrees of freedom.
#[test]
fn geweke_horseshoe_informative_design_many_short_chains() {
    let m = Horseshoe::new(
        &scaled_designs(7, 2, 3, 3, 1.0),
        HorseshoeSettings::default(),
    )
    .unwrap();
    let cfg = GewekeConfig::new()
        .marginal(20_000)
        .successive(50)
        .chains(400)
        .batches(1)
        .thin(4)
        .alpha(0.01)
        .seed(43);
    let r = geweke_test(&Generated::new(m), &cfg).unwrap();
    println!("{r}");
    assert!(r.passed(), "{r}");
}
