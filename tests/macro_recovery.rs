//! Issue 3's "done when": the sampler that `dpmm::model!` generates for the
//! paper's model (MATH.md section 3) recovers the five behaviours of the
//! simulated robot arena (paper Section 5.1, `dpmm::sim`) as well as the
//! hand-written composition of the core kernels (`dpmm::sparse::SparseDpmm`).
//!
//! Both samplers get the same data, hyperparameters (Jeffreys `sigma2`,
//! `lambda2 ~ Gamma(1, 0.1)`, `alpha ~ Gamma(1, 1)`), initialisation (one
//! cluster per trajectory, the paper's Algorithm 1), new-cluster scheme
//! (exact auxiliary scales, `m_aux = 3`), chain settings and master seeds; the
//! chains themselves differ because the two implementations consume the
//! random stream differently. Point estimates are Dahl's least-squares draw
//! and the min-VI draw (`dpmm::summary`), scored by the adjusted Rand index
//! against the true behaviour labels, with the posterior of K.
//!
//! A second test checks the paper's Laplace scheme: started from one cluster
//! on 71 correlated features with 44 rows, neither implementation opens a
//! second cluster, while the exact scheme opens many (issue 2's note).
use dpmm::chain::{ChainConfig, Runner, VecSink};
use dpmm::model::{Init, Model};
use dpmm::sim::{ArenaConfig, Behavior, FeatureSet, RobotArena};
use dpmm::sparse::{NewClusterScheme, SparseDpmm, SparseDpmmConfig};
use dpmm::summary;
use rand::SeedableRng;
use rand::rngs::StdRng;
use std::time::Instant;

dpmm::model! {
    /// The paper's model, exact new-cluster scheme (Algorithm 8, m_aux = 3).
    pub model PaperExact {
        hyper a: f64 = 1.0, b: f64 = 0.1, a_alpha: f64 = 1.0, b_alpha: f64 = 1.0;
        data y, x;
        sigma2 ~ Jeffreys;
        lambda2 ~ Gamma(a, b);
        alpha ~ Gamma(a_alpha, b_alpha);
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(3);
    }
}

dpmm::model! {
    /// The paper's model, the paper's sampler (Algorithm 2, Laplace marginal).
    pub model PaperLaplace {
        hyper a: f64 = 1.0, b: f64 = 0.1, a_alpha: f64 = 1.0, b_alpha: f64 = 1.0;
        data y, x;
        sigma2 ~ Jeffreys;
        lambda2 ~ Gamma(a, b);
        alpha ~ Gamma(a_alpha, b_alpha);
        c[i] ~ DirichletProcess(alpha) {
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = LaplaceMarginal;
    }
}

/// Chain settings shared by both samplers: 4 chains of 200 burn-in + 200
/// kept sweeps, pooled.
const BURN_IN: usize = 200;
const SAMPLES: usize = 200;
const CHAINS: usize = 4;

/// What one sampler achieved on one data set.
#[derive(Debug, Clone, Copy)]
struct Fit {
    /// ARI of Dahl's least-squares draw against the true behaviours.
    ari_dahl: f64,
    /// ARI of the min-VI draw.
    ari_min_vi: f64,
    /// Number of clusters of Dahl's draw.
    k_dahl: usize,
    /// Posterior probability of K = 5 over the pooled draws.
    p_k5: f64,
}

/// Runs `model` from its initial partition and summarises its pooled draws.
fn fit<M: Model>(model: &M, truth: &[usize], seed: u64) -> Fit {
    let chain = ChainConfig::new()
        .burn_in(BURN_IN)
        .samples(SAMPLES)
        .thin(1)
        .chains(CHAINS)
        .seed(seed);
    let sink = VecSink::new();
    Runner::new(model, chain).run(&sink).expect("chain runs");
    let draws: Vec<_> = sink.into_chains().into_iter().flatten().collect();
    let assign = summary::assignments(&draws).unwrap();
    let dahl = summary::dahl(&assign).unwrap().labels;
    let min_vi = summary::min_vi(&assign).unwrap().labels;
    let post_k = summary::posterior_k(&assign).unwrap();
    Fit {
        ari_dahl: summary::adjusted_rand_index(&dahl, truth).unwrap(),
        ari_min_vi: summary::adjusted_rand_index(&min_vi, truth).unwrap(),
        k_dahl: summary::n_clusters(&dahl),
        p_k5: post_k.get(&5).copied().unwrap_or(0.0),
    }
}

/// Both samplers on robot data set `seed` (12 training trajectories of each
/// of the five behaviours, `steps` transitions, the paper's 12 features).
fn both(arena: &ArenaConfig, steps: usize, seed: u64) -> (Fit, Fit) {
    let arena = RobotArena::new(arena.clone()).unwrap();
    let data = arena.generate(&Behavior::ALL, 12, steps, seed).unwrap();
    let truth = data.train_labels();
    let train = arena.dataset(&data.train, FeatureSet::Base12).unwrap();
    let generated = PaperExact::new(&train, PaperExactSettings::default()).unwrap();
    let core = SparseDpmm::new(train, SparseDpmmConfig::default()).unwrap();
    assert_eq!(
        core.config().scheme,
        NewClusterScheme::ExactAuxiliary { m_aux: 3 }
    );
    let chain_seed = 1000 + seed;
    let g = fit(&generated, &truth, chain_seed);
    let c = fit(&core, &truth, chain_seed);
    println!("{steps} steps, data seed {seed}: generated {g:?}");
    println!("{steps} steps, data seed {seed}: core      {c:?}");
    (g, c)
}

/// Issue 4's arena (`ArenaConfig::wide_routed`: route rule on, 100 steps): both samplers find the five
/// behaviours exactly on each of three data sets (the measured ARI is 1.0 and
/// P(K = 5) is 1.0 for both; the threshold leaves room for one stray
/// trajectory, which alone gives an ARI of about 0.96).
#[test]
fn generated_and_core_recover_the_five_behaviours() {
    let started = Instant::now();
    for seed in [2013, 7, 99] {
        let (g, c) = both(&ArenaConfig::wide_routed(), 100, seed);
        for (who, f) in [("generated", g), ("core", c)] {
            assert!(
                f.ari_dahl >= 0.95 && f.ari_min_vi >= 0.95 && f.k_dahl == 5,
                "{who}, data seed {seed}: {f:?}"
            );
        }
    }
    println!("{:.1} s", started.elapsed().as_secs_f64());
}

/// Where both samplers make mistakes, so the comparison has teeth: no route
/// rule (objects placed uniformly, so avoiding and ignoring an object are
/// often indistinguishable) and 50 steps, over ten data sets. Both must reach
/// a mean Dahl ARI of 0.75, and the generated sampler's mean may trail the
/// core's by at most `MARGIN`.
///
/// Scale of the margin: chains settle at K = 4 or 5 (the pair 2/3 or 4/5
/// merged or not), so one data set's ARI moves by about 0.1 between chain
/// seeds (the core sampler run twice differed by sd 0.09 over these ten data
/// sets). Measured here (after the core's sweep rewrite of 2026-12-13): mean
/// Dahl ARI generated 0.842, core 0.804, paired difference +0.039 with
/// standard error 0.023, mean P(K = 5) 0.88 and 0.74 (before it: core 0.819,
/// se 0.037). The margin is about 2 standard errors below zero difference.
/// About 30 s of CPU in release for the three tests of this file.
#[test]
fn generated_is_no_worse_than_core_on_a_harder_arena() {
    const MARGIN: f64 = 0.05;
    let started = Instant::now();
    let arena = ArenaConfig {
        route_prob: 0.0,
        ..ArenaConfig::wide_routed()
    };
    let fits: Vec<(Fit, Fit)> = (0..10).map(|seed| both(&arena, 50, seed)).collect();
    let n = fits.len() as f64;
    let mean = |f: &dyn Fn(&(Fit, Fit)) -> f64| fits.iter().map(f).sum::<f64>() / n;
    let (ari_g, ari_c) = (mean(&|p| p.0.ari_dahl), mean(&|p| p.1.ari_dahl));
    let (pk_g, pk_c) = (mean(&|p| p.0.p_k5), mean(&|p| p.1.p_k5));
    let diff = ari_g - ari_c;
    let sd = (fits
        .iter()
        .map(|p| (p.0.ari_dahl - p.1.ari_dahl - diff).powi(2))
        .sum::<f64>()
        / (n - 1.0))
        .sqrt();
    println!(
        "mean Dahl ARI generated {ari_g:.3}, core {ari_c:.3}; paired difference {diff:.3} (se {:.3}); \
         mean P(K = 5) generated {pk_g:.2}, core {pk_c:.2}; {:.1} s",
        sd / n.sqrt(),
        started.elapsed().as_secs_f64()
    );
    assert!(ari_g >= 0.75 && ari_c >= 0.75, "{ari_g} {ari_c}");
    assert!(diff >= -MARGIN, "generated {ari_g} vs core {ari_c}");
}

/// K after each of `sweeps` sweeps from one cluster.
fn k_path<M: Model>(model: &M, sweeps: usize, seed: u64) -> Vec<usize> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut state = model.init(&mut rng).unwrap();
    (0..sweeps)
        .map(|_| {
            model.sweep(&mut state, &mut rng).unwrap();
            summary::n_clusters(&model.record(&state).assignments.unwrap())
        })
        .collect()
}

#[test]
fn laplace_scheme_from_one_cluster_behaves_like_the_core() {
    let (data, _) = dpmm::sim::synthetic::sparse_linear_mixture(120, 71, 44, 10, 0.3, 42).unwrap();
    let one = |scheme| SparseDpmmConfig {
        scheme,
        init: Init::OneCluster,
        ..SparseDpmmConfig::default()
    };
    let gen_laplace = PaperLaplace::new(
        &data,
        PaperLaplaceSettings {
            init: Init::OneCluster,
            ..PaperLaplaceSettings::default()
        },
    )
    .unwrap();
    let gen_exact = PaperExact::new(
        &data,
        PaperExactSettings {
            init: Init::OneCluster,
            ..PaperExactSettings::default()
        },
    )
    .unwrap();
    let core_laplace = SparseDpmm::new(data.clone(), one(NewClusterScheme::PaperLaplace)).unwrap();
    let core_exact =
        SparseDpmm::new(data, one(NewClusterScheme::ExactAuxiliary { m_aux: 3 })).unwrap();
    let paths = [
        ("generated laplace", k_path(&gen_laplace, 20, 1)),
        ("core laplace", k_path(&core_laplace, 20, 1)),
        ("generated exact", k_path(&gen_exact, 10, 1)),
        ("core exact", k_path(&core_exact, 10, 1)),
    ];
    for (who, p) in &paths {
        println!("{who}: K = {p:?}");
    }
    for (who, p) in &paths[..2] {
        assert!(p.iter().all(|&k| k == 1), "{who}: {p:?}");
    }
    for (who, p) in &paths[2..] {
        assert!(*p.last().unwrap() >= 5, "{who}: {p:?}");
    }
}
