//! Command-line structure (clap derive): `dpmm fit`, `dpmm simulate robot`,
//! `dpmm predict`. Every subcommand's `--help` ends with examples.

use crate::input::Format;
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

const ABOUT: &str = "Cluster unlabeled trajectories into behaviors with the sparse Dirichlet-process \
mixture of linear controllers (ICML 2013), sampled exactly by Gibbs sampling.";

const MAIN_EXAMPLES: &str = "\
Examples:
  dpmm simulate robot --out robot.csv            # robot arena data + robot.labels.csv
  dpmm fit robot.csv --out run1                  # fit it: summary.json, draws.csv, plots
  dpmm predict --model run1 new.csv              # assign new trajectories to the behaviors";

/// The `dpmm` command line.
#[derive(Debug, Parser)]
#[command(name = "dpmm", version, about = ABOUT, after_help = MAIN_EXAMPLES)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the sparse DPMM sampler on a CSV file and write draws, summaries and plots.
    Fit(Box<FitArgs>),
    /// Simulate data sets.
    #[command(subcommand)]
    Simulate(SimulateCommand),
    /// Assign new trajectories to the behaviors learned by `dpmm fit`.
    Predict(PredictArgs),
    /// Read and validate an input file as `fit` would, and print its shape.
    Check(CheckArgs),
    /// The slice sampler sharded over MPI ranks (run under `mpirun -np R`):
    /// each rank keeps its share of the trajectories; rank 0 writes the trace.
    #[cfg(feature = "mpi")]
    MpiFit(MpiFitArgs),
}

/// Options of `dpmm mpi-fit`.
#[cfg(feature = "mpi")]
#[derive(Debug, Args)]
pub struct MpiFitArgs {
    /// The input and how it becomes linear systems (as `dpmm check`).
    #[command(flatten)]
    pub input: CheckArgs,
    /// Output directory (written by rank 0).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Sweeps.
    #[arg(long, default_value_t = 100)]
    pub sweeps: usize,
    /// Seed (rank 0 draws from chain 0's streams of this seed).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Initial clusters: trajectory i starts in cluster i mod N (more than
    /// the behaviours expected: the slice sampler opens clusters slowly).
    #[arg(long, default_value_t = 16, value_name = "N")]
    pub init_clusters: usize,
}

const CHECK_EXAMPLES: &str = "\
Examples:
  dpmm check robot.csv
  dpmm check people.csv --format trajectories --features poly:2,rbf-grid:8x8:width=0.1";

/// Options of `dpmm check`.
#[derive(Debug, Args)]
#[command(after_help = CHECK_EXAMPLES)]
pub struct CheckArgs {
    /// Input CSV file.
    pub input: PathBuf,
    /// Input format.
    #[arg(long, value_enum, default_value_t = Format::Auto)]
    pub format: Format,
    /// Feature library for `trajectories` input.
    #[arg(long, default_value = "poly:2,rbf-grid:8x8:width=0.1")]
    pub features: String,
    /// Scale each state column to [0, 1] before building features.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set, value_name = "BOOL")]
    pub normalize: bool,
    /// Sampling interval of trajectories (default: from the t column).
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
}

const FIT_EXAMPLES: &str = "\
Input formats:
  linear        header `trajectory,y,x1,...,xp`: one row per row of Y_i / X_i
  trajectories  header `trajectory,t,<state columns...>`: rows grouped by trajectory
                id, sorted by t; turned into a linear system by --features

Feature specs (--features, trajectories input): comma-separated items, each a kind of
feature of the state p (after --normalize, in the unit box); at most 1000 features in all
  poly:DEG                  every monomial of total degree <= DEG (constant included;
                            its gradient is zero, so poly:0 alone makes all-zero features)
  rbf-grid:NxM[:width=W][:lo=A][:hi=B]
                            a grid of N x M Gaussian attractors (one count per state
                            column), width W (default: the grid spacing), over the box
                            lo..hi (default 0..1; one value, or one per column as A1;A2)
  distance:P1;P2            ||p - P||, the distance to the point P
  bump:P1;P2[:a=A]          exp(-A ||p - P||^2) (A defaults to 1)
  products[:squares]        pairwise products of all features listed before it
                            (and their squares with :squares)
  for example  poly:2,rbf-grid:8x8:width=0.1,distance:0.5;0.5

Outputs in DIR:
  summary.json      posterior of K, point clustering (SALSO, VI loss), coefficients,
                    R-hat/ESS, settings, wall time of every phase, notes on what was skipped
  draws.csv         one row per kept draw per chain: .chain,.iteration,.draw, scalars,
                    K and c[1..m] (labels; trajectory order as in summary.json)
                    R:      posterior::as_draws_df(read.csv(\"draws.csv\", check.names = FALSE))
                    Python: df = pandas.read_csv(\"draws.csv\"); arviz.from_dict(posterior={
                              v: df.pivot(index=\".iteration\", columns=\".chain\", values=v).T.values
                              for v in [\"K\", \"sigma2\"]})
  coclustering.csv  share of kept draws in which trajectories i and j share a cluster
                    (up to 3000 trajectories; the heatmap shows at most 600, sorted)
  model.json        what `dpmm predict` needs
  *.png             co-clustering heatmap, histogram of K, trace plots, reconstructions

Examples:
  dpmm fit robot.csv --out run1
  dpmm fit robot.csv --out run2 --chains 4 --samples 2000 --burn-in 1000 --seed 7
  dpmm fit people.csv --format trajectories --features poly:2,rbf-grid:8x8:width=0.1 --out run3
  dpmm fit robot.csv --out run4 --marginal laplace --lambda 1.0 --init one
  dpmm fit --resume run2                         # continue an interrupted run (Ctrl-C)";

/// Options of `dpmm fit`.
#[derive(Debug, Args)]
#[command(after_help = FIT_EXAMPLES)]
pub struct FitArgs {
    /// Input CSV file (`linear` or `trajectories` format).
    #[arg(required_unless_present = "resume")]
    pub input: Option<PathBuf>,

    /// Output directory (created; must be empty or absent unless --force).
    #[arg(
        long,
        short,
        required_unless_present = "resume",
        conflicts_with = "resume"
    )]
    pub out: Option<PathBuf>,

    /// Continue the interrupted run in this directory (its settings are
    /// reused; other options, except -q, are an error).
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,

    /// Overwrite the files of an earlier run in --out.
    #[arg(long)]
    pub force: bool,

    /// Input format.
    #[arg(long, value_enum, default_value_t = Format::Auto)]
    pub format: Format,

    /// Feature library for `trajectories` input.
    #[arg(long, default_value = "poly:2,rbf-grid:8x8:width=0.1")]
    pub features: String,

    /// Scale each state column to [0, 1] before building features (trajectories input).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set, value_name = "BOOL")]
    pub normalize: bool,

    /// Sampling interval of trajectories (default: from the t column).
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,

    /// Kept draws per chain.
    #[arg(long, default_value_t = 1000)]
    pub samples: usize,

    /// Sweeps discarded at the start of each chain.
    #[arg(long, default_value_t = 500)]
    pub burn_in: usize,

    /// Keep every THIN-th sweep after burn-in.
    #[arg(long, default_value_t = 1)]
    pub thin: usize,

    /// Number of chains, run in parallel.
    #[arg(long, default_value_t = 2)]
    pub chains: usize,

    /// Seed of the random streams (chain c uses an independent stream derived from it).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,

    /// How a trajectory is offered a new cluster: `auxiliary` is exact (Neal's
    /// Algorithm 8, beta integrated out); `laplace` is the paper's approximation.
    #[arg(long, value_enum, default_value_t = MarginalArg::Auxiliary)]
    pub marginal: MarginalArg,

    /// The assignment sampler: `gibbs` (one trajectory at a time, with
    /// --marginal) or `slice` (the exact slice sampler: trajectories updated
    /// independently given explicit weights; the kernel of sharded runs).
    #[arg(long, value_enum, default_value_t = SamplerArg::Gibbs)]
    pub sampler: SamplerArg,

    /// Auxiliary components per assignment step (with --marginal auxiliary).
    #[arg(long, default_value_t = 3)]
    pub m_aux: usize,

    /// Fix the Laplace rate lambda (0 = no sparsity).
    #[arg(long, conflicts_with = "lambda_prior", allow_negative_numbers = true)]
    pub lambda: Option<f64>,

    /// Gamma(shape, rate) prior on lambda^2.
    #[arg(long, value_name = "SHAPE,RATE", default_value = "1,0.1")]
    pub lambda_prior: String,

    /// Fix the DP concentration alpha.
    #[arg(long, conflicts_with = "alpha_prior", allow_negative_numbers = true)]
    pub alpha: Option<f64>,

    /// Gamma(shape, rate) prior on alpha (Escobar-West update).
    #[arg(long, value_name = "SHAPE,RATE", default_value = "1,1")]
    pub alpha_prior: String,

    /// Prior on sigma^2: `jeffreys` (1/sigma^2, the paper's) or `SHAPE,SCALE` of an inverse gamma.
    #[arg(long, default_value = "jeffreys")]
    pub sigma2_prior: String,

    /// Initial partition: `singletons`, `one`, or a CSV `trajectory,label`.
    #[arg(long, default_value = "singletons")]
    pub init: String,

    /// Interleave exact split-merge moves with the sweeps: they merge and
    /// split whole clusters, which one-at-a-time moves cannot. Off by default
    /// (on the README's mixing benchmark they reach partitions of higher
    /// posterior probability but do not yet improve R-hat or ESS per second).
    #[arg(long, overrides_with = "no_split_merge")]
    pub split_merge: bool,

    /// No split-merge moves (the default).
    #[arg(long, overrides_with = "split_merge")]
    pub no_split_merge: bool,

    /// Split-merge moves before each sweep (with --split-merge).
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub split_merge_moves: usize,

    /// Noise model: `global` (one sigma^2, the paper's) or `per-cluster` (each
    /// behaviour its own sigma^2_k ~ InvGamma(--noise-prior), drawn with its
    /// coefficients as one block; exact scheme only, not with --lambda 0 or
    /// --split-merge).
    #[arg(long, value_enum, default_value_t = NoiseArg::Global)]
    pub noise: NoiseArg,

    /// With `--noise per-cluster`: `SHAPE,SCALE` of the inverse-gamma prior on
    /// each sigma^2_k (a proper prior: the DP's base measure draws from it).
    /// The default is weak for data in the unit box (the default
    /// normalisation): median about 1.4e-3, mean undefined.
    #[arg(long, value_name = "SHAPE,SCALE", default_value = "1,1e-3")]
    pub noise_prior: String,

    /// Known labels (`trajectory,label` CSV): the summary reports the adjusted
    /// Rand index of the point clustering against them.
    #[arg(long, value_name = "CSV")]
    pub labels: Option<PathBuf>,

    /// Do not draw the PNG plots.
    #[arg(long)]
    pub no_plots: bool,

    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,

    /// Seconds between checkpoints (hidden: for tests).
    #[arg(long, hide = true, default_value_t = 1.0)]
    pub checkpoint_every: f64,

    /// Act as if Ctrl-C came right after sampling (hidden: for tests).
    #[arg(long, hide = true)]
    pub interrupt_after_sampling: bool,

    /// Act as if Ctrl-C came once this many sweeps (over all chains) are
    /// done: the chains checkpoint and the run exits with code 130 (hidden:
    /// a deterministic interrupt for tests).
    #[arg(long, hide = true, value_name = "N")]
    pub interrupt_after_sweeps: Option<u64>,

    /// Ids of the options given on the command line (not defaults); filled
    /// by `main` from clap's matches, so `--resume` can reject the others.
    #[arg(skip)]
    pub given: Vec<String>,
}

/// The noise model, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseArg {
    /// One noise variance for all clusters.
    Global,
    /// A noise variance per cluster.
    PerCluster,
}

/// The assignment sampler, by name.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum SamplerArg {
    /// Gibbs sweeps over the trajectories (with the --marginal scheme).
    #[default]
    Gibbs,
    /// The exact slice sampler (`dpmm::slice`).
    Slice,
}

/// The new-cluster scheme, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MarginalArg {
    /// Exact: Algorithm 8 with auxiliary scales, beta integrated out (MATH.md section 6).
    Auxiliary,
    /// The paper's Appendix-A approximation (a lower bound on correlated designs).
    Laplace,
}

const SIM_EXAMPLES: &str = "\
Examples:
  dpmm simulate robot --out robot.csv
  dpmm simulate robot --out robot3.csv --behaviors 3 --per-behavior 20 --steps 100 --seed 5
  dpmm simulate robot --out routed.csv --arena routed
  dpmm simulate shapes --out shapes.csv";

/// Simulators.
#[derive(Debug, Subcommand)]
pub enum SimulateCommand {
    /// The paper's robot arena (Section 5.1): writes OUT in the `linear` format,
    /// OUT's stem + `.labels.csv` (`trajectory,label`), and a test set
    /// (stem + `.test.csv`, `.test.labels.csv`).
    #[command(after_help = SIM_EXAMPLES)]
    Robot(RobotArgs),
    /// The mixing benchmark: smooth, low-noise 2-D demonstrations of 24 shapes
    /// (some alike, like a J and a hook), in the `trajectories` format, with
    /// OUT's stem + `.labels.csv` (`trajectory,label`).
    Shapes(ShapesArgs),
}

/// Options of `dpmm simulate shapes`.
#[derive(Debug, Args)]
pub struct ShapesArgs {
    /// Output CSV (trajectories format: `trajectory,t,x,y`).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Demonstrations per shape.
    #[arg(long, default_value_t = 8)]
    pub per_shape: usize,
    /// Nominal steps per demonstration (varied by +-20%).
    #[arg(long, default_value_t = 40)]
    pub steps: usize,
    /// Observation noise standard deviation (the shapes fill the unit box).
    #[arg(long, default_value_t = 0.002)]
    pub noise: f64,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// No message on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Options of `dpmm simulate robot`.
#[derive(Debug, Args)]
pub struct RobotArgs {
    /// Output CSV (linear format).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Number of behaviors (1 to 5, in the paper's order).
    #[arg(long, default_value_t = 5)]
    pub behaviors: usize,
    /// Trajectories per behavior.
    #[arg(long, default_value_t = 12)]
    pub per_behavior: usize,
    /// Steps per trajectory.
    #[arg(long, default_value_t = 200)]
    pub steps: usize,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Use the 90 features of the paper's Table 2 (the 12 and their pairwise products).
    #[arg(long)]
    pub extended: bool,
    /// Object placement: `paper` (uniform, as in the paper) or `routed` (the ignored object on the robot's path)
    #[arg(long, value_enum, default_value_t = ArenaArg::Paper)]
    pub arena: ArenaArg,
    /// No message on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The robot arena of `dpmm simulate robot` (`dpmm::sim::ArenaConfig`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ArenaArg {
    // `ArenaConfig::paper()`: objects placed uniformly (plain comments: a
    // documented variant would switch the help to its long layout).
    Paper,
    // `ArenaConfig::routed()`: the ignored object on the robot's path with probability 0.9.
    Routed,
}

const PREDICT_EXAMPLES: &str = "\
Output (CSV, to stdout or --out): trajectory, best behavior, membership
probability p[k] of each learned behavior k (posterior predictive, averaged over
saved draws), and rmse[k], the RMSE of the trajectory under behavior k's
posterior mean coefficients.

Examples:
  dpmm predict --model run1 test.csv
  dpmm predict --model run1 test.csv --out test-pred.csv";

/// Options of `dpmm predict`.
#[derive(Debug, Args)]
#[command(after_help = PREDICT_EXAMPLES)]
pub struct PredictArgs {
    /// Directory written by `dpmm fit`.
    #[arg(long, short)]
    pub model: PathBuf,
    /// New trajectories, in the format the model was fitted on.
    pub input: PathBuf,
    /// Write the CSV here instead of stdout.
    #[arg(long, short)]
    pub out: Option<PathBuf>,
}
