//! Convergence diagnostics for scalar chains: split R-hat and effective sample
//! size, rank-normalised as in Vehtari, Gelman, Simpson, Carpenter & Bürkner
//! (2021), "Rank-normalization, folding, and localization: an improved R-hat
//! for assessing convergence of MCMC", Bayesian Analysis 16(2), 667-718, and
//! their plain versions (Gelman & Rubin 1992 split R-hat; Geyer 1992 initial
//! monotone sequence ESS). The algorithms follow the R package `posterior`
//! (`rhat`, `ess_bulk`, `ess_basic`).
//!
//! Input is one slice per chain, all of the same length `>= 4`.

use crate::error::{DpmmError, Result};
use statrs::distribution::{ContinuousCDF, Normal};

fn check(chains: &[&[f64]]) -> Result<usize> {
    let n = chains
        .first()
        .map(|c| c.len())
        .ok_or_else(|| DpmmError::Empty {
            what: "no chains".into(),
        })?;
    if n < 4 {
        return Err(DpmmError::Config(format!(
            "diagnostics need at least 4 draws per chain, got {n}"
        )));
    }
    for (c, x) in chains.iter().enumerate() {
        if x.len() != n {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: format!("draws of chain {c}"),
                expected: n,
                got: x.len(),
            });
        }
        if let Some((i, v)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(DpmmError::Numerical {
                context: format!("draw {i} of chain {c} is {v}"),
            });
        }
    }
    Ok(n)
}

/// Split each chain into its first and second halves (dropping the middle
/// draw of an odd-length chain), doubling the number of chains.
fn split(chains: &[&[f64]]) -> Vec<Vec<f64>> {
    let n = chains[0].len();
    let half = n / 2;
    chains
        .iter()
        .flat_map(|c| [c[..half].to_vec(), c[n - half..].to_vec()])
        .collect()
}

/// Rank-normalise all draws jointly: `Phi^-1((r - 3/8) / (S + 1/4))` with
/// average ranks for ties (Vehtari et al. 2021, eq. 14; Blom 1958).
fn z_scale(chains: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = chains[0].len();
    let mut all: Vec<(f64, usize)> = chains
        .iter()
        .flatten()
        .copied()
        .enumerate()
        .map(|(i, v)| (v, i))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let s = all.len();
    let mut ranks = vec![0.0; s];
    let mut i = 0;
    while i < s {
        let mut j = i;
        while j + 1 < s && all[j + 1].0 == all[i].0 {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for item in &all[i..=j] {
            ranks[item.1] = avg;
        }
        i = j + 1;
    }
    let normal = Normal::standard();
    let z: Vec<f64> = ranks
        .iter()
        .map(|r| normal.inverse_cdf((r - 0.375) / (s as f64 + 0.25)))
        .collect();
    z.chunks(n).map(<[f64]>::to_vec).collect()
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn var(x: &[f64]) -> f64 {
    let m = mean(x);
    x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() as f64 - 1.0)
}

/// Gelman-Rubin potential scale reduction of (already split) chains:
/// `sqrt(((n - 1)/n W + B/n) / W)`, `W` the mean within-chain variance and
/// `B/n` the variance of the chain means. 1 when every chain is constant at
/// the same value; infinity when chains are constant at different values.
fn rhat_raw(chains: &[Vec<f64>]) -> f64 {
    let n = chains[0].len() as f64;
    let means: Vec<f64> = chains.iter().map(|c| mean(c)).collect();
    let w = chains.iter().map(|c| var(c)).sum::<f64>() / chains.len() as f64;
    let b_over_n = if chains.len() > 1 { var(&means) } else { 0.0 };
    if w == 0.0 {
        return if b_over_n == 0.0 { 1.0 } else { f64::INFINITY };
    }
    (((n - 1.0) / n * w + b_over_n) / w).sqrt()
}

/// Autocovariance of `x` at `lag`, with denominator `n` (the biased
/// estimator, as in Geyer 1992 and `posterior`).
fn autocov(x: &[f64], m: f64, lag: usize) -> f64 {
    let n = x.len();
    let mut s = 0.0;
    for t in 0..n - lag {
        s += (x[t] - m) * (x[t + lag] - m);
    }
    s / n as f64
}

/// Multi-chain ESS with Geyer's initial monotone sequence estimator
/// (Vehtari et al. 2021, section 3.2 and appendix A; `posterior::ess_basic`
/// without the splitting and ranking done by the callers).
fn ess_raw(chains: &[Vec<f64>]) -> f64 {
    let m = chains.len();
    let n = chains[0].len();
    let means: Vec<f64> = chains.iter().map(|c| mean(c)).collect();
    let acov = |lag: usize| -> f64 {
        chains
            .iter()
            .zip(&means)
            .map(|(c, &mu)| autocov(c, mu, lag))
            .sum::<f64>()
            / m as f64
    };
    let mean_var = acov(0) * n as f64 / (n as f64 - 1.0);
    let mut var_plus = mean_var * (n as f64 - 1.0) / n as f64;
    if m > 1 {
        var_plus += var(&means);
    }
    let total = (m * n) as f64;
    if var_plus == 0.0 {
        return total;
    }
    let rho = |lag: usize| 1.0 - (mean_var - acov(lag)) / var_plus;
    let mut rho_hat = vec![0.0; n];
    rho_hat[0] = 1.0;
    let mut even = 1.0;
    let mut odd = rho(1);
    rho_hat[1] = odd;
    let mut t = 0;
    while t + 5 < n && even + odd > 0.0 {
        t += 2;
        even = rho(t);
        odd = rho(t + 1);
        if even + odd >= 0.0 {
            rho_hat[t] = even;
            rho_hat[t + 1] = odd;
        }
    }
    let max_t = t;
    if even > 0.0 {
        rho_hat[max_t] = even;
    }
    // Geyer's initial monotone sequence: pair sums must not increase.
    let mut t = 0;
    while t + 4 <= max_t {
        t += 2;
        let prev = rho_hat[t - 2] + rho_hat[t - 1];
        if rho_hat[t] + rho_hat[t + 1] > prev {
            rho_hat[t] = prev / 2.0;
            rho_hat[t + 1] = prev / 2.0;
        }
    }
    let tau = -1.0 + 2.0 * rho_hat[..max_t].iter().sum::<f64>() + rho_hat[max_t];
    let tau = tau.max(1.0 / total.log10());
    total / tau
}

/// Rank-normalised split R-hat (Vehtari et al. 2021, eq. 16): the larger of
/// the split R-hat of the rank-normalised draws and of the rank-normalised
/// folded draws `|x - median|`. Values above 1.01 (their recommendation) or
/// the older 1.1 suggest the chains have not mixed.
///
/// ```
/// use dpmm_core::summary::split_rhat;
/// let a: Vec<f64> = (0..100).map(|i| ((i * 37) % 101) as f64).collect();
/// let b: Vec<f64> = (0..100).map(|i| ((i * 53) % 101) as f64).collect();
/// let r = split_rhat(&[&a, &b]).unwrap();
/// assert!(r < 1.05);
/// ```
pub fn split_rhat(chains: &[&[f64]]) -> Result<f64> {
    check(chains)?;
    let s = split(chains);
    let bulk = rhat_raw(&z_scale(&s));
    let all: Vec<f64> = chains.iter().flat_map(|c| c.iter().copied()).collect();
    let med = median(&all);
    let folded: Vec<Vec<f64>> = s
        .iter()
        .map(|c| c.iter().map(|v| (v - med).abs()).collect())
        .collect();
    let tail = rhat_raw(&z_scale(&folded));
    Ok(bulk.max(tail))
}

/// Classic split R-hat on the raw draws (Gelman et al., *Bayesian Data
/// Analysis*, 3rd ed., section 11.4).
pub fn split_rhat_basic(chains: &[&[f64]]) -> Result<f64> {
    check(chains)?;
    Ok(rhat_raw(&split(chains)))
}

/// Bulk effective sample size (Vehtari et al. 2021, section 4.3): Geyer's
/// initial-monotone-sequence ESS of the split, rank-normalised chains.
///
/// ```
/// use dpmm_core::summary::ess_bulk;
/// let a: Vec<f64> = (0..200).map(|i| ((i * 37) % 211) as f64).collect();
/// let ess = ess_bulk(&[&a]).unwrap();
/// assert!(ess > 100.0);
/// ```
pub fn ess_bulk(chains: &[&[f64]]) -> Result<f64> {
    check(chains)?;
    Ok(ess_raw(&z_scale(&split(chains))))
}

/// ESS of the raw split chains (Geyer's initial monotone sequence, no rank
/// normalisation): the ESS that governs the Monte Carlo error of the mean
/// when the variance is finite (`posterior::ess_basic`).
pub fn ess_basic(chains: &[&[f64]]) -> Result<f64> {
    check(chains)?;
    Ok(ess_raw(&split(chains)))
}

/// Monte Carlo standard error of the mean: `sd / sqrt(ess_basic)`.
pub fn mcse_mean(chains: &[&[f64]]) -> Result<f64> {
    let ess = ess_basic(chains)?;
    let all: Vec<f64> = chains.iter().flat_map(|c| c.iter().copied()).collect();
    Ok((var(&all) / ess).sqrt())
}

fn median(x: &[f64]) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Posterior summary and convergence diagnostics of one scalar quantity.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ScalarSummary {
    /// Name of the quantity.
    pub name: String,
    /// Posterior mean over all chains.
    pub mean: f64,
    /// Posterior standard deviation over all chains.
    pub sd: f64,
    /// Rank-normalised split R-hat ([`split_rhat`]).
    pub rhat: f64,
    /// Bulk ESS ([`ess_bulk`]).
    pub ess_bulk: f64,
    /// Monte Carlo standard error of the mean ([`mcse_mean`]).
    pub mcse: f64,
}

/// [`ScalarSummary`] of each named scalar over several chains of draws
/// (`chains[c][s]`, the draws of chain `c`, all chains of equal length
/// `>= 4`). A quantity constant over every chain (a fixed parameter) gets
/// R-hat 1 and ESS equal to the number of draws.
///
/// ```
/// use dpmm_core::model::Draw;
/// use dpmm_core::summary::scalar_diagnostics;
/// let chain = |o: usize| (0..100)
///     .map(|i| Draw { scalars: vec![((i * 37 + o) % 101) as f64, 1.0], ..Draw::default() })
///     .collect::<Vec<_>>();
/// let s = scalar_diagnostics(&[chain(0), chain(5)], &["x".into(), "fixed".into()]).unwrap();
/// assert!(s[0].rhat < 1.05);
/// assert_eq!(s[1].rhat, 1.0);
/// ```
pub fn scalar_diagnostics(
    chains: &[Vec<crate::model::Draw>],
    names: &[String],
) -> Result<Vec<ScalarSummary>> {
    names
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let traces = super::scalar_traces(chains, j)?;
            let refs: Vec<&[f64]> = traces.iter().map(Vec::as_slice).collect();
            let all: Vec<f64> = traces.iter().flatten().copied().collect();
            let m = mean(&all);
            let sd = var(&all).sqrt();
            let constant = all.iter().all(|v| *v == all[0]);
            let (rhat, ess, mcse) = if constant {
                (1.0, all.len() as f64, 0.0)
            } else {
                (split_rhat(&refs)?, ess_bulk(&refs)?, mcse_mean(&refs)?)
            };
            Ok(ScalarSummary {
                name: name.clone(),
                mean: m,
                sd,
                rhat,
                ess_bulk: ess,
                mcse,
            })
        })
        .collect()
}
