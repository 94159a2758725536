//! The settings of a run, as parsed from the command line and saved in
//! `DIR/run.json`, so `--resume DIR` continues with exactly the same ones.

use crate::cli::{FitArgs, MarginalArg, SamplerArg};
use crate::error::{CliError, CliResult};
use crate::input::Format;
use dpmm::conjugate::lasso::Sigma2Prior;
use dpmm::model::Init;
use dpmm::sparse::{AlphaPrior, LambdaPrior, NewClusterScheme, SparseDpmmConfig};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A prior or a fixed value of a positive scalar.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scalar {
    /// Fixed value.
    Fixed(f64),
    /// `Gamma(shape, rate)`.
    Gamma {
        /// Shape.
        shape: f64,
        /// Rate.
        rate: f64,
    },
}

/// Initial partition, as given on the command line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitArg {
    /// One cluster per trajectory.
    Singletons,
    /// All in one cluster.
    One,
    /// Labels read from a `trajectory,label` CSV.
    Labels(PathBuf),
}

/// Everything that determines a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSettings {
    /// Input file (absolute path).
    pub input: PathBuf,
    /// Size and FNV-1a hash of the input, checked on resume.
    pub input_fingerprint: (u64, u64),
    /// Resolved input format (never `auto`).
    pub format: Format,
    /// Feature spec (trajectories input).
    pub features: String,
    /// Whether states are scaled to the unit box (trajectories input).
    pub normalize: bool,
    /// Sampling interval override.
    pub dt: Option<f64>,
    /// Kept draws per chain.
    pub samples: usize,
    /// Burn-in sweeps per chain.
    pub burn_in: usize,
    /// Thinning interval.
    pub thin: usize,
    /// Number of chains.
    pub chains: usize,
    /// Seed.
    pub seed: u64,
    /// New-cluster scheme.
    pub marginal: MarginalArg,
    /// Auxiliary components.
    pub m_aux: usize,
    /// lambda (fixed, as lambda) or lambda^2's Gamma prior.
    pub lambda: Scalar,
    /// alpha, fixed or its Gamma prior.
    pub alpha: Scalar,
    /// sigma^2 prior: `None` is Jeffreys, else `(shape, scale)` of an InvGamma.
    pub sigma2_inv_gamma: Option<(f64, f64)>,
    /// `--noise per-cluster`: `(shape, scale)` of each sigma^2_k's InvGamma
    /// prior (`None`: one global sigma^2; absent in older runs).
    #[serde(default)]
    pub cluster_noise: Option<(f64, f64)>,
    /// Initial partition.
    pub init: InitArg,
    /// Labels file for the ARI in the summary (optional).
    pub labels: Option<PathBuf>,
    /// Whether plots are drawn.
    pub plots: bool,
    /// Split-merge moves per sweep (`0`: off; absent in runs written before
    /// the moves existed, which resume without them).
    #[serde(default)]
    pub split_merge_moves: usize,
    /// The assignment sampler (absent in runs written before the slice
    /// sampler existed: Gibbs).
    #[serde(default)]
    pub sampler: SamplerArg,
}

impl RunSettings {
    /// Total sweeps per chain.
    #[must_use]
    pub fn sweeps(&self) -> usize {
        self.burn_in + self.samples * self.thin
    }

    /// Build from the command line (not for `--resume`).
    pub fn from_args(a: &FitArgs, input: &Path) -> CliResult<Self> {
        let input = std::fs::canonicalize(input).map_err(|e| CliError::io(input, e))?;
        let format = match a.format {
            Format::Auto => crate::input::detect(&input)?,
            f => f,
        };
        if a.samples == 0 || a.thin == 0 || a.chains == 0 {
            return Err(CliError::Usage(
                "--samples, --thin and --chains must be at least 1".into(),
            ));
        }
        if a.chains > MAX_CHAINS {
            return Err(CliError::Usage(format!(
                "--chains {}: at most {MAX_CHAINS} chains (each runs in its own thread and holds its own state)",
                a.chains
            )));
        }
        check_counts(a.samples, a.burn_in, a.thin, a.chains)?;
        if a.m_aux == 0 {
            return Err(CliError::Usage("--m-aux must be at least 1".into()));
        }
        let lambda = match a.lambda {
            Some(v) if v.is_finite() && v >= 0.0 => Scalar::Fixed(v),
            Some(v) => return Err(CliError::Usage(format!("--lambda {v}: must be >= 0"))),
            None => {
                let (shape, rate) = pair("--lambda-prior", &a.lambda_prior)?;
                Scalar::Gamma { shape, rate }
            }
        };
        let alpha = match a.alpha {
            Some(v) if v.is_finite() && v > 0.0 => Scalar::Fixed(v),
            Some(v) => return Err(CliError::Usage(format!("--alpha {v}: must be > 0"))),
            None => {
                let (shape, rate) = pair("--alpha-prior", &a.alpha_prior)?;
                Scalar::Gamma { shape, rate }
            }
        };
        let sigma2_inv_gamma = if a.sigma2_prior.eq_ignore_ascii_case("jeffreys") {
            None
        } else {
            Some(pair("--sigma2-prior", &a.sigma2_prior)?)
        };
        let cluster_noise = match a.noise {
            crate::cli::NoiseArg::Global => None,
            crate::cli::NoiseArg::PerCluster => {
                let refuse = |why: &str| {
                    Err(CliError::Usage(format!(
                        "--noise per-cluster: not available {why}"
                    )))
                };
                if a.marginal == MarginalArg::Laplace {
                    return refuse(
                        "with --marginal laplace (the paper's q0 is computed at one global sigma^2): use --marginal auxiliary",
                    );
                }
                if matches!(lambda, Scalar::Fixed(l) if l == 0.0) {
                    return refuse("with --lambda 0 (the coefficients need a proper prior)");
                }
                if a.split_merge && !a.no_split_merge {
                    return refuse("with --split-merge (the moves' proposal assumes one sigma^2)");
                }
                if a.sampler == SamplerArg::Slice {
                    return refuse("with --sampler slice (it has one global sigma^2)");
                }
                Some(pair("--noise-prior", &a.noise_prior)?)
            }
        };
        let init = match a.init.as_str() {
            "singletons" => InitArg::Singletons,
            "one" => InitArg::One,
            path => InitArg::Labels(std::fs::canonicalize(path).map_err(|e| {
                CliError::Usage(format!(
                    "--init {path:?}: expected `singletons`, `one` or a labels CSV ({e})"
                ))
            })?),
        };
        let labels = match &a.labels {
            Some(p) => Some(std::fs::canonicalize(p).map_err(|e| CliError::io(p, e))?),
            None => None,
        };
        if a.sampler == SamplerArg::Slice && a.marginal == MarginalArg::Laplace {
            return Err(CliError::Usage(
                "--marginal laplace is a scheme of the Gibbs sampler, not of --sampler slice (which is exact)".into(),
            ));
        }
        Ok(Self {
            input_fingerprint: fingerprint(&input)?,
            input,
            format,
            features: a.features.clone(),
            normalize: a.normalize,
            dt: a.dt,
            samples: a.samples,
            burn_in: a.burn_in,
            thin: a.thin,
            chains: a.chains,
            seed: a.seed,
            marginal: a.marginal,
            m_aux: a.m_aux,
            lambda,
            alpha,
            sigma2_inv_gamma,
            cluster_noise,
            init,
            labels,
            plots: !a.no_plots,
            split_merge_moves: if a.split_merge && !a.no_split_merge {
                if a.sampler == SamplerArg::Slice {
                    return Err(CliError::Usage(
                        "--split-merge is not available with --sampler slice".into(),
                    ));
                }
                a.split_merge_moves
            } else {
                0
            },
            sampler: a.sampler,
        })
    }

    /// The split-merge settings of the sampler (`moves_per_sweep = 0`: off).
    #[must_use]
    pub fn split_merge(&self) -> dpmm::sparse::SplitMerge {
        dpmm::sparse::SplitMerge {
            moves_per_sweep: self.split_merge_moves,
            ..dpmm::sparse::SplitMerge::default()
        }
    }

    /// The library's sampler settings; `init` is resolved by the caller.
    #[must_use]
    pub fn config(&self, init: Init) -> SparseDpmmConfig {
        SparseDpmmConfig {
            sigma2_prior: match self.sigma2_inv_gamma {
                None => Sigma2Prior::Jeffreys,
                Some((shape, scale)) => Sigma2Prior::InvGamma { shape, scale },
            },
            lambda: match self.lambda {
                Scalar::Fixed(v) => LambdaPrior::Fixed(v),
                Scalar::Gamma { shape, rate } => LambdaPrior::Gamma { shape, rate },
            },
            alpha: match self.alpha {
                Scalar::Fixed(v) => AlphaPrior::Fixed(v),
                Scalar::Gamma { shape, rate } => AlphaPrior::Gamma { shape, rate },
            },
            scheme: match self.marginal {
                MarginalArg::Auxiliary => NewClusterScheme::ExactAuxiliary { m_aux: self.m_aux },
                MarginalArg::Laplace => NewClusterScheme::PaperLaplace,
            },
            init,
        }
    }
}

/// Most chains one run may have.
pub const MAX_CHAINS: usize = 1024;

/// Check that the sweep and draw counts of a run fit in a `u64` (and in the
/// kept-draw indices of the draws files): `burn_in + samples * thin` sweeps
/// per chain, times `chains`.
pub fn check_counts(samples: usize, burn_in: usize, thin: usize, chains: usize) -> CliResult<()> {
    let sweeps = samples
        .checked_mul(thin)
        .and_then(|s| s.checked_add(burn_in));
    let total = sweeps.and_then(|s| s.checked_mul(chains));
    let draws = samples.checked_mul(chains);
    match (total, draws) {
        (Some(t), Some(_)) if u64::try_from(t).is_ok() => Ok(()),
        _ => Err(CliError::Usage(format!(
            "--burn-in {burn_in} + --samples {samples} x --thin {thin}, times --chains {chains}: too many sweeps (the count overflows)"
        ))),
    }
}

/// Parse `A,B` into two positive numbers.
fn pair(flag: &str, s: &str) -> CliResult<(f64, f64)> {
    let bad = || CliError::Usage(format!("{flag} {s:?}: expected two numbers > 0 as `A,B`"));
    let (a, b) = s.split_once(',').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    if a.is_finite() && b.is_finite() && a > 0.0 && b > 0.0 {
        Ok((a, b))
    } else {
        Err(bad())
    }
}

/// Size and a 64-bit FNV-1a-style hash of a file, taken over 8-byte words
/// (eight times fewer steps than bytewise FNV; it only has to notice that
/// the input changed between a run and its `--resume`).
pub fn fingerprint(path: &Path) -> CliResult<(u64, u64)> {
    let bytes = std::fs::read(path).map_err(|e| CliError::io(path, e))?;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        h ^= u64::from_le_bytes(w.try_into().expect("8 bytes"));
        h = h.wrapping_mul(0x0100_0000_01b3);
        h ^= h >> 29;
    }
    for &b in words.remainder() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    Ok((bytes.len() as u64, h))
}
