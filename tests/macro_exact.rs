//! Whole-sampler check without proper-prior Geweke machinery: for m = 4
//! trajectories and p = 2 features under the conjugate ridge mixture, the exact
//! posterior over the 15 partitions is computable in closed form (beta and the
//! shared sigma2 integrated out: a multivariate Student marginal). The
//! generated samplers' partition frequencies must match it cell by cell
//! (`dpmm::testing::partition::partition_check`: max |z| over the 15 cells
//! with batch-means standard errors, Bonferroni Student-t threshold,
//! family-wise false alarm 1e-3), and (power) the same draws must be rejected
//! against the exact posterior of a slightly different model (prior
//! variance 1 instead of 10).

use dpmm::model::Model;
use dpmm::testing::partition::{PartitionCheck, partition_check};
use dpmm::{Dataset, LinearSystem};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

dpmm::model! {
    /// Conjugate ridge mixture, Algorithm 2 with the Gaussian marginal.
    pub model RidgeA2 {
        hyper v: f64 = 10.0, a0: f64 = 3.0, b0: f64 = 1.0, alpha: f64 = 1.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        c[i] ~ DirichletProcess(alpha) {
            beta[j] ~ Normal(0, sigma2 * v);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = GaussianMarginal;
    }
}

dpmm::model! {
    /// The same model, Algorithm 8 with integrated auxiliary components.
    pub model RidgeA8 {
        hyper v: f64 = 10.0, a0: f64 = 3.0, b0: f64 = 1.0, alpha: f64 = 1.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        c[i] ~ DirichletProcess(alpha) {
            beta[j] ~ Normal(0, sigma2 * v);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

fn systems() -> Vec<LinearSystem> {
    let mut rng = StdRng::seed_from_u64(42);
    let b = [[1.0, -0.5], [1.2, -0.3], [-1.0, 0.8], [-0.2, 0.1]];
    (0..4)
        .map(|i| {
            let x = DMatrix::from_fn(3, 2, |_, _| rng.random::<f64>() * 2.0 - 1.0);
            let beta = DVector::from_vec(b[i].to_vec());
            let e = DVector::from_fn(3, |_, _| 0.6 * (rng.random::<f64>() - 0.5));
            LinearSystem::new(&format!("t{i}"), &x * beta + e, x).unwrap()
        })
        .collect()
}

/// All set partitions of 4 items as restricted-growth strings.
fn partitions() -> Vec<[usize; 4]> {
    let mut out = Vec::new();
    for b in 0..2 {
        for c in 0..=(b + 1).min(2) {
            let m3 = *[0, b, c].iter().max().unwrap();
            if c > b + 1 {
                continue;
            }
            for d in 0..=(m3 + 1) {
                out.push([0, b, c, d]);
            }
        }
    }
    out.sort();
    out.dedup();
    out
}

fn ln_gamma(x: f64) -> f64 {
    dpmm::dsl::draw::ln_gamma_fn(x)
}

/// Exact log posterior (unnormalised) of a partition, and the posterior mean of
/// sigma2 given it: `(b0 + Q/2) / (a0 + N/2 - 1)`.
fn ln_post(
    sys: &[LinearSystem],
    part: &[usize; 4],
    v: f64,
    a0: f64,
    b0: f64,
    alpha: f64,
) -> (f64, f64) {
    let k = part.iter().max().unwrap() + 1;
    let mut ln_det = 0.0;
    let mut q = 0.0;
    let mut n_tot = 0;
    let mut ln_crp = k as f64 * alpha.ln() + ln_gamma(alpha) - ln_gamma(alpha + 4.0);
    for block in 0..k {
        let members: Vec<usize> = (0..4).filter(|&i| part[i] == block).collect();
        ln_crp += ln_gamma(members.len() as f64);
        let n: usize = members.iter().map(|&i| sys[i].n_rows()).sum();
        let mut x = DMatrix::zeros(n, 2);
        let mut y = DVector::zeros(n);
        let mut r = 0;
        for &i in &members {
            for row in 0..sys[i].n_rows() {
                x.set_row(r, &sys[i].x().row(row));
                y[r] = sys[i].y()[row];
                r += 1;
            }
        }
        let c = DMatrix::identity(n, n) + &x * x.transpose() * v;
        let ch = c.cholesky().unwrap();
        ln_det += ch.ln_determinant();
        q += y.dot(&ch.solve(&y));
        n_tot += n;
    }
    let nh = n_tot as f64 / 2.0;
    let mean_s2 = (b0 + q / 2.0) / (a0 + nh - 1.0);
    let lp = ln_crp - nh * (2.0 * std::f64::consts::PI).ln() - 0.5 * ln_det + a0 * b0.ln()
        - ln_gamma(a0)
        + ln_gamma(a0 + nh)
        - (a0 + nh) * (b0 + q / 2.0).ln();
    (lp, mean_s2)
}

/// Exact partition probabilities and the exact posterior mean of sigma2.
fn exact(sys: &[LinearSystem], v: f64) -> (Vec<f64>, f64) {
    let parts = partitions();
    let lp: Vec<(f64, f64)> = parts
        .iter()
        .map(|p| ln_post(sys, p, v, 3.0, 1.0, 1.0))
        .collect();
    let mx = lp.iter().map(|x| x.0).fold(f64::NEG_INFINITY, f64::max);
    let w: Vec<f64> = lp.iter().map(|l| (l.0 - mx).exp()).collect();
    let t: f64 = w.iter().sum();
    let probs: Vec<f64> = w.iter().map(|x| x / t).collect();
    let mean = probs.iter().zip(&lp).map(|(p, l)| p * l.1).sum();
    (probs, mean)
}

fn canonical(labels: &[usize]) -> [usize; 4] {
    let mut map = Vec::new();
    let mut out = [0; 4];
    for (i, &l) in labels.iter().enumerate() {
        let k = match map.iter().position(|&m| m == l) {
            Some(k) => k,
            None => {
                map.push(l);
                map.len() - 1
            }
        };
        out[i] = k;
    }
    out
}

/// The visited partitions (cell indices, in chain order), and the mean of
/// sigma2 with its batch-means standard error (50 batches).
fn visits<M: Model>(m: &M, sweeps: usize, seed: u64) -> (Vec<usize>, f64, f64) {
    let parts = partitions();
    let mut cells = Vec::with_capacity(sweeps);
    let mut s2 = Vec::with_capacity(sweeps);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut s = m.init(&mut rng).unwrap();
    for it in 0..(sweeps + 500) {
        m.sweep(&mut s, &mut rng).unwrap();
        if it >= 500 {
            let l = m.record(&s).assignments.unwrap();
            let c = canonical(&l);
            let k = parts.iter().position(|p| *p == c).unwrap();
            cells.push(k);
            s2.push(m.record(&s).scalars[1]);
        }
    }
    let mean = s2.iter().sum::<f64>() / sweeps as f64;
    let b = sweeps / 50;
    let bm: Vec<f64> = s2
        .chunks(b)
        .map(|c| c.iter().sum::<f64>() / c.len() as f64)
        .collect();
    let var = bm.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (bm.len() - 1) as f64;
    let se = (var / bm.len() as f64).sqrt();
    (cells, mean, se)
}

/// The suite's per-cell check: 50 batches, family-wise false alarm 1e-3.
fn check(cells: &[usize], exact: &[f64]) -> PartitionCheck {
    partition_check(cells, exact, 50, 1e-3).unwrap()
}

#[test]
fn partition_posterior_matches_enumeration() {
    let sys = systems();
    assert_eq!(partitions().len(), 15);
    let d = Dataset::from_systems(sys.clone()).unwrap();
    let (truth, s2_exact) = exact(&sys, 10.0);
    let (wrong, _) = exact(&sys, 1.0);
    let m2 = RidgeA2::new(&d, RidgeA2Settings::default()).unwrap();
    let (c2, s2_a2, se_a2) = visits(&m2, 20_000, 1);
    let m8 = RidgeA8::new(&d, RidgeA8Settings::default()).unwrap();
    let (c8, s2_a8, se_a8) = visits(&m8, 20_000, 2);
    let (k2, k8, kw) = (check(&c2, &truth), check(&c8, &truth), check(&c2, &wrong));
    println!("Algorithm 2: {k2}\nAlgorithm 8: {k8}\nagainst the wrong model: {kw}");
    println!(
        "E[sigma2]: exact {s2_exact:.5}, A2 {s2_a2:.5} +- {se_a2:.5}, A8 {s2_a8:.5} +- {se_a8:.5}"
    );
    // 5 batch-means standard errors
    assert!((s2_a2 - s2_exact).abs() < 5.0 * se_a2, "A2 sigma2 mean");
    assert!((s2_a8 - s2_exact).abs() < 5.0 * se_a8, "A8 sigma2 mean");
    assert!(k2.passed(), "Algorithm 2: {k2}");
    assert!(k8.passed(), "Algorithm 8: {k8}");
    assert!(!kw.passed(), "the check has no power here: {kw}");
}
