//! `SparseDpmm` keeps the cluster statistics of the last sweep (keyed by
//! exact membership) in a pool shared by the chains running on one model.
//! The cache must never change a draw: a chain on a model whose cache is
//! always warm equals, bit for bit, the same chain where every sweep runs on
//! a fresh model (cold cache, full rebuild); chains sharing one model, taking
//! turns or running at once on two threads, equal chains on their own
//! models. The log joint density, computed from cluster statistics, equals
//! an independent evaluation from the raw rows and the priors (MATH.md
//! section 3) to 1e-9 relative.

use dpmm_core::data::Dataset;
use dpmm_core::model::{Init, Model};
use dpmm_core::sim::synthetic::sparse_linear_mixture;
use dpmm_core::sparse::{
    AlphaPrior, LambdaPrior, NewClusterScheme, SparseDpmm, SparseDpmmConfig, SparseState,
};
use rand::SeedableRng;
use rand::rngs::StdRng;
use statrs::distribution::{Continuous, Exp, Gamma, Normal};
use statrs::function::gamma::ln_gamma;

const SWEEPS: usize = 12;

fn data() -> (Dataset, Vec<usize>) {
    sparse_linear_mixture(60, 6, 10, 3, 0.3, 3).unwrap()
}

fn config(scheme: NewClusterScheme, labels: &[usize]) -> SparseDpmmConfig {
    SparseDpmmConfig {
        scheme,
        init: match scheme {
            // the paper's scheme cannot open clusters from one cluster
            NewClusterScheme::PaperLaplace => Init::Singletons,
            _ => Init::Labels(labels.iter().map(|&l| l % 2).collect()),
        },
        ..SparseDpmmConfig::default()
    }
}

const SCHEMES: [NewClusterScheme; 2] = [
    NewClusterScheme::ExactAuxiliary { m_aux: 2 },
    NewClusterScheme::PaperLaplace,
];

/// `SWEEPS` sweeps of one chain on `model`, recording every state.
fn chain(model: &SparseDpmm, seed: u64) -> Vec<SparseState> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut state = model.init(&mut rng).unwrap();
    (0..SWEEPS)
        .map(|_| {
            model.sweep(&mut state, &mut rng).unwrap();
            state.clone()
        })
        .collect()
}

#[test]
fn warm_cache_gives_the_chain_of_a_cold_one() {
    let (data, labels) = data();
    for scheme in SCHEMES {
        let warm = SparseDpmm::new(data.clone(), config(scheme, &labels)).unwrap();
        let expected = chain(&warm, 9);
        // every sweep on a new model: nothing cached, statistics rebuilt in full
        let mut rng = StdRng::seed_from_u64(9);
        let mut state = SparseDpmm::new(data.clone(), config(scheme, &labels))
            .unwrap()
            .init(&mut rng)
            .unwrap();
        let mut cold = Vec::new();
        for _ in 0..SWEEPS {
            let fresh = SparseDpmm::new(data.clone(), config(scheme, &labels)).unwrap();
            fresh.sweep(&mut state, &mut rng).unwrap();
            cold.push(state.clone());
        }
        let ks: Vec<usize> = expected.iter().map(|s| s.clusters.len()).collect();
        assert!(
            ks.iter().any(|&k| k > 1),
            "{scheme:?}: trivial chain {ks:?}"
        );
        // PartialEq on f64: bitwise-equal values (no NaN occurs)
        assert_eq!(expected, cold, "{scheme:?}: the cache changed the chain");
    }
}

#[test]
fn chains_sharing_a_model_equal_chains_on_their_own() {
    let (data, labels) = data();
    for scheme in SCHEMES {
        let alone: Vec<Vec<SparseState>> = [1, 2]
            .iter()
            .map(|&seed| {
                let model = SparseDpmm::new(data.clone(), config(scheme, &labels)).unwrap();
                chain(&model, seed)
            })
            .collect();
        // taking turns on one model: each sweep finds the other chain's
        // statistics in the pool as well as its own
        let shared = SparseDpmm::new(data.clone(), config(scheme, &labels)).unwrap();
        let mut rngs = [StdRng::seed_from_u64(1), StdRng::seed_from_u64(2)];
        let mut states: Vec<SparseState> =
            rngs.iter_mut().map(|r| shared.init(r).unwrap()).collect();
        let mut turns = [Vec::new(), Vec::new()];
        for _ in 0..SWEEPS {
            for c in 0..2 {
                shared.sweep(&mut states[c], &mut rngs[c]).unwrap();
                // the log joint uses the pool too
                assert!(shared.log_joint(&states[c]).is_finite());
                turns[c].push(states[c].clone());
            }
        }
        assert_eq!(alone[0], turns[0], "{scheme:?}: chain 1 taking turns");
        assert_eq!(alone[1], turns[1], "{scheme:?}: chain 2 taking turns");
        // at once, on two threads
        let both: Vec<Vec<SparseState>> = std::thread::scope(|s| {
            let handles: Vec<_> = [1, 2]
                .iter()
                .map(|&seed| {
                    let shared = &shared;
                    s.spawn(move || chain(shared, seed))
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert_eq!(alone, both, "{scheme:?}: chains running at once");
    }
}

/// The log joint density of MATH.md section 3 evaluated independently:
/// likelihood from the raw rows, statrs densities for the priors.
fn reference_log_joint(data: &Dataset, state: &SparseState) -> f64 {
    let s2 = state.sigma2;
    let l2 = state.lambda2;
    let a = state.alpha;
    let mut lj = 0.0;
    for (sys, &c) in data.systems().iter().zip(&state.labels) {
        lj += sys.ln_likelihood_rows(&state.clusters[c].beta, s2);
    }
    let tau_prior = Exp::new(l2 / 2.0).unwrap();
    for cl in &state.clusters {
        for (&b, &t) in cl.beta.iter().zip(cl.tau2.iter()) {
            lj += Normal::new(0.0, (s2 * t).sqrt()).unwrap().ln_pdf(b);
            lj += tau_prior.ln_pdf(t);
        }
    }
    // lambda2 ~ Gamma(1, rate 0.1), Jeffreys sigma2, alpha ~ Gamma(1, rate 1)
    lj += Gamma::new(1.0, 0.1).unwrap().ln_pdf(l2);
    lj -= s2.ln();
    lj += Gamma::new(1.0, 1.0).unwrap().ln_pdf(a);
    let m = state.labels.len() as f64;
    let k = state.clusters.len();
    lj += k as f64 * a.ln() + ln_gamma(a) - ln_gamma(a + m);
    for c in 0..k {
        let n = state.labels.iter().filter(|&&l| l == c).count();
        lj += ln_gamma(n as f64);
    }
    lj
}

#[test]
fn log_joint_from_cluster_statistics_matches_the_rows() {
    let (data, labels) = data();
    let cfg = SparseDpmmConfig {
        lambda: LambdaPrior::Gamma {
            shape: 1.0,
            rate: 0.1,
        },
        alpha: AlphaPrior::Gamma {
            shape: 1.0,
            rate: 1.0,
        },
        ..config(NewClusterScheme::ExactAuxiliary { m_aux: 2 }, &labels)
    };
    let model = SparseDpmm::new(data.clone(), cfg).unwrap();
    let mut rng = StdRng::seed_from_u64(4);
    let mut state = model.init(&mut rng).unwrap();
    for it in 0..SWEEPS {
        model.sweep(&mut state, &mut rng).unwrap();
        let expected = reference_log_joint(&data, &state);
        // twice: a warm cache (right after the sweep) and after another
        // chain's statistics replaced it
        for pass in 0..2 {
            let got = model.log_joint(&state);
            let rel = (got - expected).abs() / expected.abs();
            assert!(
                rel < 1e-9,
                "sweep {it} pass {pass}: log joint {got} vs {expected} (rel {rel:e})"
            );
            let mut other = state.clone();
            other.labels.iter_mut().for_each(|l| *l = 0);
            other.clusters.truncate(1);
            assert!(model.log_joint(&other).is_finite());
        }
        let mut bad = state.clone();
        bad.labels[0] = bad.clusters.len();
        assert!(model.log_joint(&bad).is_nan());
    }
}
