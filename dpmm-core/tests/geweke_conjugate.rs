//! Geweke's joint-distribution test on a conjugate Normal model with unknown
//! mean and variance: the exact Gibbs sampler passes; the same sampler with
//! the variance shape off by 1/2 (the kind of slip in the paper's sigma2
//! erratum, MATH.md section 4) is rejected. A tiny two-component mixture with
//! discrete labels passes too.
//!
//! Model: `s2 ~ InvGamma(a0, b0)`, `mu | s2 ~ N(m0, s2 / k0)`,
//! `y_j | mu, s2 ~ N(mu, s2)`, `j = 1..n`. Gibbs:
//! `mu | s2, y ~ N((k0 m0 + sum y) / (k0 + n), s2 / (k0 + n))`,
//! `s2 | mu, y ~ InvGamma(a0 + (n + 1)/2, b0 + (sum (y - mu)^2 + k0 (mu - m0)^2) / 2)`.

use dpmm_core::Result;
use dpmm_core::model::{Draw, Model, PlanStep};
use dpmm_core::testing::geweke::{GewekeConfig, JointModel, geweke_test, moment_names, moments};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, Gamma, StandardNormal};

const N_OBS: usize = 5;
const M0: f64 = 0.5;
const K0: f64 = 2.0;
const A0: f64 = 6.0;
const B0: f64 = 5.0;

fn inv_gamma<R: Rng + ?Sized>(shape: f64, scale: f64, rng: &mut R) -> f64 {
    // 1 / Gamma(shape, rate = scale); rand_distr's Gamma takes (shape, scale = 1/rate).
    1.0 / Gamma::new(shape, 1.0 / scale).unwrap().sample(rng)
}

struct NormalVar {
    /// Added to the correct shape of the s2 conditional (0 for the exact sampler).
    shape_error: f64,
}

struct NormalVarSampler {
    y: Vec<f64>,
    shape_error: f64,
}

impl Model for NormalVarSampler {
    type State = (f64, f64);
    fn init<R: Rng + ?Sized>(&self, _: &mut R) -> Result<(f64, f64)> {
        Ok((M0, 1.0))
    }
    fn sweep<R: Rng + ?Sized>(&self, s: &mut (f64, f64), rng: &mut R) -> Result<()> {
        let n = self.y.len() as f64;
        let sum: f64 = self.y.iter().sum();
        let z: f64 = StandardNormal.sample(rng);
        s.0 = (K0 * M0 + sum) / (K0 + n) + (s.1 / (K0 + n)).sqrt() * z;
        let ss: f64 = self.y.iter().map(|v| (v - s.0).powi(2)).sum();
        let shape = A0 + (n + 1.0) / 2.0 + self.shape_error;
        s.1 = inv_gamma(shape, B0 + (ss + K0 * (s.0 - M0).powi(2)) / 2.0, rng);
        Ok(())
    }
    fn log_joint(&self, _: &(f64, f64)) -> f64 {
        0.0
    }
    fn scalar_names(&self) -> Vec<String> {
        vec!["mu".into(), "s2".into()]
    }
    fn record(&self, s: &(f64, f64)) -> Draw {
        Draw {
            scalars: vec![s.0, s.1],
            ..Draw::default()
        }
    }
    fn plan(&self) -> &[PlanStep] {
        &[]
    }
}

impl JointModel for NormalVar {
    type Sampler = NormalVarSampler;
    type Data = Vec<f64>;
    fn sample_prior<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<((f64, f64), Vec<f64>)> {
        let s2 = inv_gamma(A0, B0, rng);
        let z: f64 = StandardNormal.sample(rng);
        let theta = (M0 + (s2 / K0).sqrt() * z, s2);
        Ok((theta, self.sample_data(&theta, rng)?))
    }
    fn sample_data<R: Rng + ?Sized>(&self, s: &(f64, f64), rng: &mut R) -> Result<Vec<f64>> {
        Ok((0..N_OBS)
            .map(|_| {
                let z: f64 = StandardNormal.sample(rng);
                s.0 + s.1.sqrt() * z
            })
            .collect())
    }
    fn sampler(&self, y: &Vec<f64>) -> Result<NormalVarSampler> {
        Ok(NormalVarSampler {
            y: y.clone(),
            shape_error: self.shape_error,
        })
    }
    fn test_names(&self) -> Vec<String> {
        moment_names(&["mu", "s2"])
    }
    fn test_functions(&self, s: &(f64, f64), _: &Vec<f64>) -> Vec<f64> {
        moments(&[s.0, s.1])
    }
}

fn config(n: usize, seed: u64) -> GewekeConfig {
    GewekeConfig::new()
        .marginal(n)
        .successive(n / 2)
        .chains(2)
        .alpha(0.01)
        .seed(seed)
}

#[test]
fn exact_sampler_passes() {
    // 4 test functions, family-wise false-alarm rate 1% (Bonferroni |z| < 3.02).
    for seed in 0..3 {
        let report = geweke_test(&NormalVar { shape_error: 0.0 }, &config(40_000, seed)).unwrap();
        assert!(report.passed(), "seed {seed}: {report}");
    }
}

#[test]
fn shape_off_by_one_half_is_caught() {
    // The sigma2 shape a0 + (n + 1)/2 - 1/2: rejected at family-wise 1% with
    // 40 000 draws per simulator (see `detection_scan` for how few suffice).
    let report = geweke_test(&NormalVar { shape_error: -0.5 }, &config(40_000, 0)).unwrap();
    assert!(!report.passed(), "{report}");
    assert!(report.max_abs_z() > 5.0, "{report}");
}

/// Many short chains, one batch each (`batches(1)`: the standard error of
/// the successive simulator from the spread of 200 chain means of 100 draws,
/// the Student-t threshold with 199 degrees of freedom): the exact sampler
/// passes, the wrong shape is caught.
#[test]
fn many_short_chains_pass_and_catch_the_wrong_shape() {
    let short = |seed| {
        GewekeConfig::new()
            .marginal(20_000)
            .successive(100)
            .chains(200)
            .batches(1)
            .alpha(0.01)
            .seed(seed)
    };
    for seed in 0..3 {
        let report = geweke_test(&NormalVar { shape_error: 0.0 }, &short(seed)).unwrap();
        assert!(report.passed(), "seed {seed}: {report}");
    }
    let report = geweke_test(&NormalVar { shape_error: -0.5 }, &short(0)).unwrap();
    assert!(!report.passed(), "{report}");
    // one batch per chain needs many chains
    let few = GewekeConfig::new().successive(100).chains(4).batches(1);
    assert!(geweke_test(&NormalVar { shape_error: 0.0 }, &few).is_err());
}

#[test]
#[ignore = "slow: run with cargo test --release -- --ignored detection_scan --nocapture"]
fn detection_scan() {
    for n in [1_000, 2_000, 5_000, 10_000, 20_000, 40_000, 100_000] {
        let mut rejected = 0;
        let mut zs = vec![];
        for seed in 0..10 {
            let r = geweke_test(&NormalVar { shape_error: -0.5 }, &config(n, seed)).unwrap();
            rejected += usize::from(!r.passed());
            zs.push(r.max_abs_z());
        }
        let mut ok = 0;
        for seed in 0..10 {
            let r = geweke_test(&NormalVar { shape_error: 0.0 }, &config(n, 100 + seed)).unwrap();
            ok += usize::from(r.passed());
        }
        let mean_z = zs.iter().sum::<f64>() / zs.len() as f64;
        println!(
            "n = {n:>6}: bug rejected {rejected}/10 (mean max|z| {mean_z:.1}); exact passed {ok}/10"
        );
    }
}

/// A two-component mixture with known weights and unit noise:
/// `mu_k ~ N(0, 4)`, `c_i ~ Cat(0.3, 0.7)`, `y_i ~ N(mu_{c_i}, 1)`, 4 points.
struct Mixture;

const W: [f64; 2] = [0.3, 0.7];
const TAU2: f64 = 4.0;

#[derive(Clone, Debug)]
struct MixState {
    mu: [f64; 2],
    c: Vec<usize>,
}

struct MixSampler(Vec<f64>);

impl Model for MixSampler {
    type State = MixState;
    fn init<R: Rng + ?Sized>(&self, _: &mut R) -> Result<MixState> {
        Ok(MixState {
            mu: [0.0, 0.0],
            c: vec![0; self.0.len()],
        })
    }
    fn sweep<R: Rng + ?Sized>(&self, s: &mut MixState, rng: &mut R) -> Result<()> {
        for (i, y) in self.0.iter().enumerate() {
            let l: Vec<f64> = (0..2)
                .map(|k| W[k] * (-0.5 * (y - s.mu[k]).powi(2)).exp())
                .collect();
            s.c[i] = usize::from(rng.random::<f64>() * (l[0] + l[1]) >= l[0]);
        }
        for k in 0..2 {
            let (mut n, mut sum) = (0.0, 0.0);
            for (y, c) in self.0.iter().zip(&s.c) {
                if *c == k {
                    n += 1.0;
                    sum += y;
                }
            }
            let prec = 1.0 / TAU2 + n;
            let z: f64 = StandardNormal.sample(rng);
            s.mu[k] = sum / prec + z / prec.sqrt();
        }
        Ok(())
    }
    fn log_joint(&self, _: &MixState) -> f64 {
        0.0
    }
    fn scalar_names(&self) -> Vec<String> {
        vec![]
    }
    fn record(&self, s: &MixState) -> Draw {
        Draw {
            assignments: Some(s.c.clone()),
            ..Draw::default()
        }
    }
    fn plan(&self) -> &[PlanStep] {
        &[]
    }
}

impl JointModel for Mixture {
    type Sampler = MixSampler;
    type Data = Vec<f64>;
    fn sample_prior<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<(MixState, Vec<f64>)> {
        let mut mu = [0.0; 2];
        for m in &mut mu {
            let z: f64 = StandardNormal.sample(rng);
            *m = TAU2.sqrt() * z;
        }
        let c = (0..4)
            .map(|_| usize::from(rng.random::<f64>() >= W[0]))
            .collect();
        let s = MixState { mu, c };
        let y = self.sample_data(&s, rng)?;
        Ok((s, y))
    }
    fn sample_data<R: Rng + ?Sized>(&self, s: &MixState, rng: &mut R) -> Result<Vec<f64>> {
        Ok(s.c
            .iter()
            .map(|&k| {
                let z: f64 = StandardNormal.sample(rng);
                s.mu[k] + z
            })
            .collect())
    }
    fn sampler(&self, y: &Vec<f64>) -> Result<MixSampler> {
        Ok(MixSampler(y.clone()))
    }
    fn test_names(&self) -> Vec<String> {
        let mut n = moment_names(&["mu0", "mu1"]);
        n.extend(["n0".into(), "c0==c1".into()]);
        n
    }
    fn test_functions(&self, s: &MixState, _: &Vec<f64>) -> Vec<f64> {
        let mut g = moments(&s.mu);
        g.push(s.c.iter().filter(|&&c| c == 0).count() as f64);
        g.push(f64::from(u8::from(s.c[0] == s.c[1])));
        g
    }
}

#[test]
fn mixture_sampler_passes() {
    let report = geweke_test(&Mixture, &config(40_000, 5)).unwrap();
    assert!(report.passed(), "{report}");
}

mod sbc_tests {
    use super::*;
    use dpmm_core::testing::sbc::{SbcConfig, rank_uniformity, sbc};

    fn cfg(seed: u64) -> SbcConfig {
        // 5000 data sets, 99 draws (ranks 0..=99) after 20 burn-in sweeps,
        // thin 2, 20 bins of 5 ranks; family-wise alpha 1% over the test functions.
        SbcConfig::new()
            .replicates(5000)
            .draws(99)
            .burn_in(20)
            .thin(2)
            .bins(20)
            .alpha(0.01)
            .seed(seed)
    }

    #[test]
    fn sbc_passes_the_exact_sampler() {
        let report = sbc(&NormalVar { shape_error: 0.0 }, &cfg(1)).unwrap();
        assert!(report.passed(), "{report}");
    }

    #[test]
    fn sbc_needs_thinning_on_the_slowly_mixing_mixture() {
        // The mixture's Gibbs sampler moves mu slowly (labels and means are
        // strongly coupled), so unthinned draws are autocorrelated and the
        // ranks pile up at both ends (Talts et al. 2018, section 4.2): measured
        // adjusted p 2e-8 at thin 1, 1e-2 at thin 5, 0.29 at thin 20.
        let stuck = sbc(&Mixture, &cfg(2).replicates(1000).burn_in(100).thin(1)).unwrap();
        assert!(!stuck.passed(), "{stuck}");
        let thinned = sbc(&Mixture, &cfg(2).replicates(1000).burn_in(100).thin(40)).unwrap();
        assert!(thinned.passed(), "{thinned}");
    }

    #[test]
    fn sbc_catches_the_wrong_shape() {
        // Measured on seed 1: s2 ranks rejected with p 0.10 at 1000 replicates
        // (missed), 2e-5 at 2000, 5e-15 at 5000.
        let report = sbc(&NormalVar { shape_error: -0.5 }, &cfg(1)).unwrap();
        assert!(!report.passed(), "{report}");
        assert!(report.p_value() < 1e-8, "{report}");
    }

    #[test]
    fn rank_uniformity_by_hand() {
        // 4 bins of width 5 over ranks 0..=19: counts [2, 1, 0, 1], expected 1 each,
        // chi2 = (1 + 0 + 1 + 0) / 1 = 2 with 3 degrees of freedom.
        let (counts, chi2, p) = rank_uniformity(&[0, 4, 7, 19], 19, 4).unwrap();
        assert_eq!(counts, vec![2, 1, 0, 1]);
        assert!((chi2 - 2.0).abs() < 1e-12);
        // P(chi2_3 > 2) = 0.5724067 (tables).
        assert!((p - 0.572_406_7).abs() < 1e-6, "{p}");
        assert!(rank_uniformity(&[0], 19, 3).is_err());
    }
}

#[test]
fn reports_do_not_depend_on_the_thread_count() {
    use dpmm_core::testing::sbc::{SbcConfig, sbc};
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let g = geweke_test(&NormalVar { shape_error: 0.0 }, &config(2_000, 3)).unwrap();
            let s = sbc(
                &NormalVar { shape_error: 0.0 },
                &SbcConfig::new().replicates(200).draws(19).bins(4).seed(3),
            )
            .unwrap();
            (g, s)
        })
    };
    assert_eq!(run(1), run(2));
}
