//! The sparse DP mixture end to end: recovers well-separated behaviours with
//! sparse coefficients (adjusted Rand index), never produces NaN, validates
//! its settings, and honours `lambda = 0` (no new cluster can open).

use dpmm_core::data::{Dataset, LinearSystem};
use dpmm_core::error::DpmmError;
use dpmm_core::model::{Init, Model};
use dpmm_core::sparse::{AlphaPrior, LambdaPrior, NewClusterScheme, SparseDpmm, SparseDpmmConfig};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// `m` trajectories from 3 behaviours with sparse coefficients on p = 6
/// features, n = 30 rows each, noise sd 0.2. Returns the data and labels.
fn simulate(m: usize, seed: u64) -> (Dataset, Vec<usize>) {
    let betas = [
        [1.5, 0.0, 0.0, -1.0, 0.0, 0.0],
        [0.0, -1.2, 0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 1.4, 0.0, 0.0, -1.3],
    ];
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut systems = Vec::new();
    let mut labels = Vec::new();
    for i in 0..m {
        let k = i % 3;
        let x = DMatrix::from_fn(30, 6, |_, _| StandardNormal.sample(&mut rng));
        let e = DVector::from_fn(30, |_, _| {
            0.2 * {
                let z: f64 = StandardNormal.sample(&mut rng);
                z
            }
        });
        let y = &x * DVector::from_row_slice(&betas[k]) + e;
        systems.push(LinearSystem::new(&format!("t{i}"), y, x).unwrap());
        labels.push(k);
    }
    (Dataset::from_systems(systems).unwrap(), labels)
}

/// Adjusted Rand index (Hubert & Arabie 1985).
fn ari(a: &[usize], b: &[usize]) -> f64 {
    let ka = a.iter().max().unwrap() + 1;
    let kb = b.iter().max().unwrap() + 1;
    let mut t = vec![vec![0f64; kb]; ka];
    for (&x, &y) in a.iter().zip(b) {
        t[x][y] += 1.0;
    }
    let c2 = |n: f64| n * (n - 1.0) / 2.0;
    let sij: f64 = t.iter().flatten().map(|&n| c2(n)).sum();
    let sa: f64 = t.iter().map(|r| c2(r.iter().sum())).sum();
    let sb: f64 = (0..kb).map(|j| c2(t.iter().map(|r| r[j]).sum())).sum();
    let exp = sa * sb / c2(a.len() as f64);
    (sij - exp) / (0.5 * (sa + sb) - exp)
}

fn fit(scheme: NewClusterScheme, init: Init, sweeps: usize) -> (f64, usize) {
    let (data, truth) = simulate(30, 3);
    let config = SparseDpmmConfig {
        scheme,
        init,
        ..SparseDpmmConfig::default()
    };
    let model = SparseDpmm::new(data, config).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(4);
    let mut state = model.init(&mut rng).unwrap();
    for _ in 0..sweeps {
        model.sweep(&mut state, &mut rng).unwrap();
        assert!(state.sigma2 > 0.0 && state.sigma2.is_finite());
        assert!(state.lambda2 > 0.0 && state.alpha > 0.0);
        assert!(model.log_joint(&state).is_finite());
        for c in &state.clusters {
            assert!(c.beta.iter().chain(c.tau2.iter()).all(|v| v.is_finite()));
        }
        let d = model.record(&state);
        assert_eq!(d.scalars.len(), model.scalar_names().len());
        assert!(d.scalars.iter().all(|v| v.is_finite()));
    }
    (ari(&state.labels, &truth), state.clusters.len())
}

#[test]
fn exact_scheme_recovers_behaviours_from_singletons_and_one_cluster() {
    for init in [Init::Singletons, Init::OneCluster] {
        let (a, k) = fit(
            NewClusterScheme::ExactAuxiliary { m_aux: 3 },
            init.clone(),
            60,
        );
        eprintln!("{init:?}: ARI {a}, K {k}");
        assert!(a > 0.95, "{init:?}: ARI {a}");
    }
}

#[test]
fn paper_scheme_runs_and_recovers_from_singletons() {
    let (a, k) = fit(NewClusterScheme::PaperLaplace, Init::Singletons, 60);
    eprintln!("paper: ARI {a}, K {k}");
    assert!(a > 0.9, "ARI {a}");
}

#[test]
fn lambda_zero_never_opens_a_cluster() {
    let (data, _) = simulate(9, 5);
    let config = SparseDpmmConfig {
        lambda: LambdaPrior::Fixed(0.0),
        init: Init::OneCluster,
        ..SparseDpmmConfig::default()
    };
    let model = SparseDpmm::new(data, config).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    let mut state = model.init(&mut rng).unwrap();
    for _ in 0..20 {
        model.sweep(&mut state, &mut rng).unwrap();
        assert_eq!(state.clusters.len(), 1);
        assert!(model.log_joint(&state).is_finite());
    }
}

#[test]
fn settings_are_validated() {
    let (data, _) = simulate(3, 1);
    let bad = |config: SparseDpmmConfig| SparseDpmm::new(data.clone(), config).unwrap_err();
    let base = SparseDpmmConfig::default();
    assert!(matches!(
        bad(SparseDpmmConfig { lambda: LambdaPrior::Fixed(-1.0), ..base.clone() }),
        DpmmError::InvalidParameter { ref name, .. } if name == "lambda"
    ));
    assert!(matches!(
        bad(SparseDpmmConfig {
            alpha: AlphaPrior::Gamma {
                shape: 0.0,
                rate: 1.0
            },
            ..base.clone()
        }),
        DpmmError::InvalidParameter { .. }
    ));
    assert!(matches!(
        bad(SparseDpmmConfig { scheme: NewClusterScheme::ExactAuxiliary { m_aux: 0 }, ..base.clone() }),
        DpmmError::InvalidParameter { ref name, .. } if name == "m_aux"
    ));
    assert!(matches!(
        bad(SparseDpmmConfig {
            init: Init::Labels(vec![0, 1]),
            ..base.clone()
        }),
        DpmmError::DimensionMismatch { .. }
    ));
    let model = SparseDpmm::new(data, base).unwrap();
    let plan = model.plan();
    assert!(
        plan.iter()
            .any(|s| s.variable == "c" && s.update.contains("Algorithm 8"))
    );
    assert!(
        plan.iter()
            .any(|s| s.variable == "sigma2" && s.update.contains("(N + K p)/2"))
    );
}
