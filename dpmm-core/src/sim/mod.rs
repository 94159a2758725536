//! The paper's robot arena (Section 5.1), deterministic from a seed.
//!
//! A robot collects objects of two classes in a square arena and takes them
//! to a base. Its 6-D observed state is `(p, o1, o2)`: the robot position and
//! the positions of one object of each class; the holding indicator `h` is a
//! covariate. The robot follows a servoing controller `dp/dt = -grad_p V(x, h)`
//! with `V = phi(x, h)' beta` over the paper's 12 features ([`features`]);
//! each [`Behavior`] has its own sparse `beta` ([`Behavior::coefficients`]).
//!
//! # The arena (every constant is a field of [`ArenaConfig`])
//! Three named arenas: [`ArenaConfig::paper`] (the default, also
//! [`ArenaConfig::default`], and the study's: uniform placement, narrow
//! bumps for local avoidance; see its doc), [`ArenaConfig::routed`] (the
//! same with the route rule below) and [`ArenaConfig::wide_routed`] (issue
//! 4's arena: route rule and the constants listed here).
//! - Arena `[0, 10]^2`, base at `(5, 5)`, sampling interval `dt = 1`.
//! - Bump rate `a = 0.25` (bumps `exp(-0.25 d^2)`, standard width 1.41,
//!   wide against the observation noise so that features computed from noisy
//!   states are not much attenuated).
//! - Attraction to a place: distance coefficient `+0.5` (speed 0.5 per unit
//!   time) and bump coefficient `-1` (a well that speeds the final approach).
//!   Avoidance of an object: bump coefficient `+1`, whose largest push
//!   (`1 * sqrt(2a) * exp(-1/2) = 0.43`, at distance 1.41) is below the
//!   attraction speed, so an avoiding robot is deflected and slowed but never
//!   stalls. "Collect both" attracts to object 1 with weight 1 and to object
//!   2 with weight 0.7 (equal weights would make the segment between the
//!   objects a flat valley of `V` where the robot stalls).
//! - Pick-up when not holding and within radius `1` of an object of a class
//!   the behaviour collects (`h` becomes 1). Drop when holding and within
//!   `1` of the base (`h` becomes 0). The radius exceeds half the largest
//!   step, so the robot cannot oscillate around a target. The delivered
//!   object then reappears at a random place, as the paper says
//!   ([`Reappear::OnDelivery`], the paper's arenas); while carried it is
//!   observed where it was picked up (not at the robot: an object observed
//!   at the robot would make the noise of the robot's position leak into
//!   the distance features; in holding mode no behaviour's coefficients use
//!   the carried object). Issue 4's arena ([`Reappear::OnPickup`]) moved it
//!   at the pick-up instead.
//! - Motion. The controller runs `substeps` times per sampling interval
//!   (Euler steps of `dt / substeps`, [`ArenaConfig::substeps`]): 10 in the
//!   paper's arenas, so the robot moves on a smooth path (kept in
//!   [`SimTrajectory::path`] for figures) and the linear system of Eq. 2,
//!   one Euler step over `dt`, is an approximation of it; 1 in
//!   [`ArenaConfig::wide_routed`], where Eq. 2 is exact.
//! - Process noise `N(0, 0.05^2)` per robot coordinate per step (so no
//!   trajectory sits on an unstable equilibrium), observation noise
//!   `N(0, 0.05 I_6)` (variance 0.05, as in the paper) on all six observed
//!   coordinates; `h` is observed exactly.
//! - Placement. Objects appear uniformly in `[1, 9]^2` at the start and
//!   each time one is picked up (`route_prob = 0`: the paper's arena,
//!   [`ArenaConfig::paper`]). The route rule of issue 4
//!   ([`ArenaConfig::routed`], [`ArenaConfig::wide_routed`]) adds what the
//!   paper does not have: for the
//!   four single-class behaviours, with probability `route_prob = 0.9` the
//!   *other* object is moved onto the leg the robot is about to travel (at
//!   the start and after each drop, onto the route robot -> collected
//!   object; after each pick-up, onto the route robot -> base), at a
//!   fraction `U(0.3, 0.7)` along the leg, offset perpendicular by
//!   `N(0, 0.5^2)`, clamped to the arena. The rule depends only on which
//!   class is collected, so the pairs that differ by avoidance (2/3, 4/5)
//!   get the same placements; it makes the avoid-or-ignore choice visible
//!   on most legs. "Collect both" places objects uniformly in both arenas.
//!
//! With uniform placement a robot often never passes near the other object
//! and an avoiding behaviour is indistinguishable from an ignoring one (the
//! paper's "if they do not find an obstacle, they will generate identical
//! trajectories"); [`identifiability_share`] measures this (see its doc and
//! the sim tests for the numbers).
//!
//! The robot's controller and the linear systems both use the feature
//! library's definition of the 12 features ([`FeatureSet::field`],
//! [`PotentialField::robot_arena`]). A trajectory of `steps` transitions has
//! `steps + 1` states and gives a linear system of `2 * steps` rows
//! (paper Eq. 2, [`RobotArena::linear_system`]).

pub mod features;
pub mod shapes;
pub mod study;
pub mod synthetic;

pub use features::{FeatureSet, N_BASE, N_EXTENDED};

use crate::data::{Dataset, LinearSystem};
use crate::error::{DpmmError, Result};
use crate::repr::{PotentialField, Representation, Trajectory};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};

/// The five behaviours of paper Section 5.1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Behavior {
    /// 1: collect both classes.
    CollectBoth,
    /// 2: collect class 1, ignore class 2.
    Collect1Ignore2,
    /// 3: collect class 1, avoid class 2.
    Collect1Avoid2,
    /// 4: collect class 2, ignore class 1.
    Collect2Ignore1,
    /// 5: collect class 2, avoid class 1.
    Collect2Avoid1,
}

impl Behavior {
    /// All five, in the paper's order.
    pub const ALL: [Behavior; 5] = [
        Behavior::CollectBoth,
        Behavior::Collect1Ignore2,
        Behavior::Collect1Avoid2,
        Behavior::Collect2Ignore1,
        Behavior::Collect2Avoid1,
    ];

    /// Short label (`"b1"` .. `"b5"`).
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Behavior::CollectBoth => "b1",
            Behavior::Collect1Ignore2 => "b2",
            Behavior::Collect1Avoid2 => "b3",
            Behavior::Collect2Ignore1 => "b4",
            Behavior::Collect2Avoid1 => "b5",
        }
    }

    /// A description, for reports.
    #[must_use]
    pub fn description(self) -> &'static str {
        match self {
            Behavior::CollectBoth => "collect both classes",
            Behavior::Collect1Ignore2 => "collect class 1, ignore class 2",
            Behavior::Collect1Avoid2 => "collect class 1, avoid class 2",
            Behavior::Collect2Ignore1 => "collect class 2, ignore class 1",
            Behavior::Collect2Avoid1 => "collect class 2, avoid class 1",
        }
    }

    /// Whether the behaviour picks up objects of class `class` (1 or 2).
    #[must_use]
    pub fn collects(self, class: usize) -> bool {
        match self {
            Behavior::CollectBoth => true,
            Behavior::Collect1Ignore2 | Behavior::Collect1Avoid2 => class == 1,
            Behavior::Collect2Ignore1 | Behavior::Collect2Avoid1 => class == 2,
        }
    }

    /// The true sparse coefficients over the 12 base features (order of
    /// [`features`]), with the default gains of [`ArenaConfig`].
    #[must_use]
    pub fn coefficients(self, config: &ArenaConfig) -> DVector<f64> {
        let mut b = DVector::zeros(N_BASE);
        let (bump, dist) = (config.attract_bump, config.attract_dist);
        // Holding: go to the base (index 0 = bump*h, 1 = dist*h).
        b[0] = bump;
        b[1] = dist;
        // Not holding: go to the collected object(s); o=1 at 4.., o=2 at 8..
        let attract = |b: &mut DVector<f64>, o: usize, w: f64| {
            b[4 * o + 2] = w * bump;
            b[4 * o + 3] = w * dist;
        };
        let avoid = |b: &mut DVector<f64>, o: usize| {
            b[4 * o] = config.avoid_bump;
            b[4 * o + 2] = config.avoid_bump;
        };
        match self {
            Behavior::CollectBoth => {
                attract(&mut b, 1, 1.0);
                attract(&mut b, 2, config.both_second_weight);
            }
            Behavior::Collect1Ignore2 => attract(&mut b, 1, 1.0),
            Behavior::Collect1Avoid2 => {
                attract(&mut b, 1, 1.0);
                avoid(&mut b, 2);
            }
            Behavior::Collect2Ignore1 => attract(&mut b, 2, 1.0),
            Behavior::Collect2Avoid1 => {
                attract(&mut b, 2, 1.0);
                avoid(&mut b, 1);
            }
        }
        b
    }
}

/// Every constant of the arena (defaults documented in the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct ArenaConfig {
    /// Side of the square arena `[0, size]^2`.
    pub size: f64,
    /// Base location.
    pub base: [f64; 2],
    /// Sampling interval `dt`.
    pub dt: f64,
    /// Bump rate `a` in `exp(-a d^2)`.
    pub bump_rate: f64,
    /// Distance coefficient of an attraction (speed).
    pub attract_dist: f64,
    /// Bump coefficient of an attraction (negative: a well).
    pub attract_bump: f64,
    /// Bump coefficient of an avoidance (positive: a hill).
    pub avoid_bump: f64,
    /// Weight of the class-2 attraction in "collect both".
    pub both_second_weight: f64,
    /// Pick-up and drop radius.
    pub radius: f64,
    /// Standard deviation of the process noise per robot coordinate per step.
    pub process_sd: f64,
    /// Variance of the observation noise on each of the six coordinates.
    pub obs_var: f64,
    /// Distance of new objects from the walls.
    pub margin: f64,
    /// Probability that the non-collected object is placed on the route.
    pub route_prob: f64,
    /// Standard deviation of the perpendicular offset from the route.
    pub route_offset_sd: f64,
    /// When a collected object reappears at a random place.
    pub reappear: Reappear,
    /// Controller updates per sampling interval: the robot integrates its
    /// servoing velocity with `substeps` Euler steps of `dt / substeps`
    /// (the process noise of an interval spread evenly over them; pick-up
    /// and drop are checked at the sampling instants, so the mode `h` is
    /// constant over an interval). `1` is the explicit Euler step
    /// of paper Eq. 2 itself, which the linear systems then solve exactly;
    /// more gives the continuous path of a robot whose controller runs
    /// faster than it is observed, which Eq. 2 only approximates.
    pub substeps: usize,
}

/// When a collected object reappears at a random place ([`ArenaConfig::reappear`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reappear {
    /// When it is taken to the base, as paper Section 5.1 says ("every time
    /// an object was taken to the base it reappeared in a random
    /// location"); while carried it is observed where it was picked up.
    OnDelivery,
    /// As soon as it is picked up (issue 4's arena,
    /// [`ArenaConfig::wide_routed`]).
    OnPickup,
}

impl Default for ArenaConfig {
    /// The paper's arena, [`ArenaConfig::paper`] (uniform placement). Use
    /// [`ArenaConfig::routed`] or [`ArenaConfig::wide_routed`] explicitly
    /// for the arenas with the route rule.
    ///
    /// ```
    /// use dpmm_core::sim::ArenaConfig;
    /// assert_eq!(ArenaConfig::default(), ArenaConfig::paper());
    /// ```
    fn default() -> Self {
        Self::paper()
    }
}

impl ArenaConfig {
    /// The arena read from paper Section 5.1, the study's default: every
    /// object appears uniformly at random (`route_prob = 0`), and obstacle
    /// avoidance is local: bump rate `a = 1` (standard width 0.71, against
    /// 1.41 in [`ArenaConfig::wide_routed`]) and avoidance bump `0.5`, whose
    /// largest push (`0.5 sqrt(2a) exp(-1/2) = 0.43`, at distance 0.71) is
    /// the wide arena's, below the speed 0.5. The paper gives no widths; this
    /// follows its text ("obstacle avoidance is a short and local maneuver
    /// that does not accumulate over time"): with the wide arena's bumps
    /// and uniform placement every avoiding trajectory still shows its
    /// avoidance (identifiability share 0.98-1.00 at 50-200 steps), with
    /// these it does not always (0.77 / 0.85 / 0.90 over five data sets,
    /// `tests/sim_arena.rs`). `dt = 1` with
    /// observation variance 0.05 puts the noise floor of the test RMSE at
    /// `sqrt(2 * 0.05) = 0.32`, the paper's 0.30-0.35.
    ///
    /// ```
    /// use dpmm_core::sim::ArenaConfig;
    /// assert_eq!(ArenaConfig::paper().route_prob, 0.0);
    /// assert_eq!(ArenaConfig::paper().placement_name(), "uniform");
    /// ```
    #[must_use]
    pub fn paper() -> Self {
        Self {
            bump_rate: 1.0,
            avoid_bump: 0.5,
            route_prob: 0.0,
            reappear: Reappear::OnDelivery,
            substeps: 10,
            ..Self::wide_routed()
        }
    }

    /// The arena of issue 4 (the default before the paper's arena became
    /// it): the route rule with `route_prob = 0.9`, wide bumps (`a = 0.25`,
    /// standard width 1.41) and avoidance bump `1`, the constants listed in
    /// the module doc. Kept for the tests whose measurements were made on it
    /// (`tests/macro_recovery.rs`).
    ///
    /// ```
    /// use dpmm_core::sim::ArenaConfig;
    /// let w = ArenaConfig::wide_routed();
    /// assert_eq!((w.bump_rate, w.avoid_bump, w.route_prob), (0.25, 1.0, 0.9));
    /// ```
    #[must_use]
    pub fn wide_routed() -> Self {
        Self {
            size: 10.0,
            base: [5.0, 5.0],
            dt: 1.0,
            bump_rate: 0.25,
            attract_dist: 0.5,
            attract_bump: -1.0,
            avoid_bump: 1.0,
            both_second_weight: 0.7,
            radius: 1.0,
            process_sd: 0.05,
            obs_var: 0.05,
            margin: 1.0,
            route_prob: 0.9,
            route_offset_sd: 0.5,
            reappear: Reappear::OnPickup,
            substeps: 1,
        }
    }

    /// The paper's arena ([`ArenaConfig::paper`]) with the placement rule of
    /// issue 4, which is not in the paper: with probability
    /// `route_prob = 0.9` the object a single-class behaviour does not
    /// collect is put on the leg the robot is about to travel, so that an
    /// avoiding behaviour shows its avoidance on most legs. The study's
    /// contrast arena.
    ///
    /// ```
    /// use dpmm_core::sim::ArenaConfig;
    /// let r = ArenaConfig::routed();
    /// assert_eq!(r.placement_name(), "route rule (p = 0.9)");
    /// assert_eq!(ArenaConfig { route_prob: 0.0, ..r }, ArenaConfig::paper());
    /// ```
    #[must_use]
    pub fn routed() -> Self {
        Self {
            route_prob: 0.9,
            ..Self::paper()
        }
    }

    /// A short name of the placement rule, for reports: `"uniform"` or
    /// `"route rule (p = ...)"`.
    #[must_use]
    pub fn placement_name(&self) -> String {
        if self.route_prob == 0.0 {
            "uniform".into()
        } else {
            format!("route rule (p = {})", self.route_prob)
        }
    }

    fn validate(&self) -> Result<()> {
        use crate::error::{non_negative, positive};
        positive("size", self.size)?;
        positive("dt", self.dt)?;
        positive("bump_rate", self.bump_rate)?;
        positive("radius", self.radius)?;
        if self.substeps == 0 {
            return Err(DpmmError::invalid("substeps", 0.0, "must be >= 1"));
        }
        non_negative("process_sd", self.process_sd)?;
        non_negative("obs_var", self.obs_var)?;
        non_negative("route_offset_sd", self.route_offset_sd)?;
        if !(0.0..=1.0).contains(&self.route_prob) {
            return Err(DpmmError::invalid(
                "route_prob",
                self.route_prob,
                "must be in [0, 1]",
            ));
        }
        if !(self.margin >= 0.0 && 2.0 * self.margin < self.size) {
            return Err(DpmmError::invalid(
                "margin",
                self.margin,
                "must be in [0, size/2)",
            ));
        }
        for (name, v) in [
            ("attract_dist", self.attract_dist),
            ("attract_bump", self.attract_bump),
            ("avoid_bump", self.avoid_bump),
            ("both_second_weight", self.both_second_weight),
        ] {
            if !v.is_finite() {
                return Err(DpmmError::invalid(name, v, "must be finite"));
            }
        }
        Ok(())
    }
}

/// One simulated trajectory with its ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct SimTrajectory {
    /// The observed trajectory (`steps + 1` states x 6; covariate `h`).
    pub trajectory: Trajectory,
    /// The noise-free states behind the observations (`steps + 1` x 6:
    /// robot, object 1, object 2), for figures.
    pub true_states: DMatrix<f64>,
    /// The noise-free robot position after every controller update
    /// (`steps * substeps + 1` x 2, [`ArenaConfig::substeps`]): the
    /// continuous path between the sampled states, for figures.
    pub path: DMatrix<f64>,
    /// The behaviour that generated it.
    pub behavior: Behavior,
    /// Number of objects delivered to the base.
    pub deliveries: usize,
}

/// A simulated training and test set.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotData {
    /// Behaviours present, in label order (label `k` = `behaviors[k]`).
    pub behaviors: Vec<Behavior>,
    /// Transitions per trajectory.
    pub steps: usize,
    /// Training trajectories, grouped by behaviour.
    pub train: Vec<SimTrajectory>,
    /// Test trajectories (independent starts), grouped by behaviour.
    pub test: Vec<SimTrajectory>,
}

impl RobotData {
    fn labels(&self, set: &[SimTrajectory]) -> Vec<usize> {
        set.iter()
            .map(|s| {
                self.behaviors
                    .iter()
                    .position(|&b| b == s.behavior)
                    .unwrap_or(usize::MAX)
            })
            .collect()
    }

    /// True label (index into [`RobotData::behaviors`]) of each training trajectory.
    #[must_use]
    pub fn train_labels(&self) -> Vec<usize> {
        self.labels(&self.train)
    }

    /// True label of each test trajectory.
    #[must_use]
    pub fn test_labels(&self) -> Vec<usize> {
        self.labels(&self.test)
    }
}

/// The arena simulator: its constants and the two feature fields built from
/// them (base location and bump rate).
#[derive(Debug, Clone)]
pub struct RobotArena {
    config: ArenaConfig,
    base12: PotentialField,
    extended90: PotentialField,
}

impl PartialEq for RobotArena {
    /// Arenas are equal when their constants are (the fields follow from them).
    fn eq(&self, other: &Self) -> bool {
        self.config == other.config
    }
}

// seeds are the chain module's business; kept here under its old path
pub use crate::chain::seed::derive_seed;

impl RobotArena {
    /// A simulator with validated constants.
    ///
    /// ```
    /// use dpmm_core::sim::{ArenaConfig, Behavior, RobotArena};
    /// let arena = RobotArena::new(ArenaConfig::default()).unwrap();
    /// let t = arena.simulate(Behavior::Collect1Avoid2, 50, "demo", 7).unwrap();
    /// assert_eq!(t.trajectory.states.nrows(), 51);
    /// ```
    pub fn new(config: ArenaConfig) -> Result<Self> {
        config.validate()?;
        let base12 = FeatureSet::Base12.field(config.base, config.bump_rate)?;
        let extended90 = FeatureSet::Extended90.field(config.base, config.bump_rate)?;
        Ok(Self {
            config,
            base12,
            extended90,
        })
    }

    /// The constants.
    #[must_use]
    pub fn config(&self) -> &ArenaConfig {
        &self.config
    }

    /// The potential field of `set` for this arena's base and bump rate.
    #[must_use]
    pub fn field(&self, set: FeatureSet) -> &PotentialField {
        match set {
            FeatureSet::Base12 => &self.base12,
            FeatureSet::Extended90 => &self.extended90,
        }
    }

    /// True coefficients of `behavior` over `set` (the extended set pads the
    /// products with zeros: the true potential uses only the 12 base features).
    #[must_use]
    pub fn coefficients(&self, behavior: Behavior, set: FeatureSet) -> DVector<f64> {
        let b = behavior.coefficients(&self.config);
        let mut out = DVector::zeros(set.len());
        out.rows_mut(0, N_BASE).copy_from(&b);
        out
    }

    fn uniform_point(&self, rng: &mut StdRng) -> [f64; 2] {
        let (lo, hi) = (self.config.margin, self.config.size - self.config.margin);
        [rng.random_range(lo..hi), rng.random_range(lo..hi)]
    }

    /// A point on the route `from -> to` (fraction `U(0.3, 0.7)`, normal
    /// perpendicular offset), clamped to the arena.
    fn route_point(&self, from: [f64; 2], to: [f64; 2], rng: &mut StdRng) -> [f64; 2] {
        let f = rng.random_range(0.3..0.7);
        let d = [to[0] - from[0], to[1] - from[1]];
        let len = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-9);
        let perp = [-d[1] / len, d[0] / len];
        let off = self.config.route_offset_sd * standard_normal(rng);
        let c = |v: f64| v.clamp(0.0, self.config.size);
        [
            c(from[0] + f * d[0] + off * perp[0]),
            c(from[1] + f * d[1] + off * perp[1]),
        ]
    }

    /// For single-class behaviours, maybe move the non-collected object onto
    /// the leg `from -> to` (see the module doc).
    fn maybe_route(
        &self,
        behavior: Behavior,
        objects: &mut [[f64; 2]; 2],
        from: [f64; 2],
        to: [f64; 2],
        rng: &mut StdRng,
    ) {
        let other = match behavior {
            Behavior::CollectBoth => return,
            Behavior::Collect1Ignore2 | Behavior::Collect1Avoid2 => 1,
            Behavior::Collect2Ignore1 | Behavior::Collect2Avoid1 => 0,
        };
        if rng.random::<f64>() < self.config.route_prob {
            objects[other] = self.route_point(from, to, rng);
        }
    }

    /// The collected object of a single-class behaviour (0-based), or `None`.
    fn collected(behavior: Behavior) -> Option<usize> {
        match behavior {
            Behavior::CollectBoth => None,
            Behavior::Collect1Ignore2 | Behavior::Collect1Avoid2 => Some(0),
            Behavior::Collect2Ignore1 | Behavior::Collect2Avoid1 => Some(1),
        }
    }

    /// Simulate one trajectory of `steps` transitions of `behavior` from a
    /// random start, deterministically from `seed`.
    pub fn simulate(
        &self,
        behavior: Behavior,
        steps: usize,
        name: &str,
        seed: u64,
    ) -> Result<SimTrajectory> {
        if steps == 0 {
            return Err(DpmmError::TooShort {
                trajectory: name.to_string(),
                needed: 1,
                got: 0,
            });
        }
        let cfg = &self.config;
        let mut rng = StdRng::seed_from_u64(seed);
        let beta = behavior.coefficients(cfg);
        let obs = Normal::new(0.0, cfg.obs_var.sqrt())
            .map_err(|_| DpmmError::invalid("obs_var", cfg.obs_var, "not a valid variance"))?;
        let mut robot = self.uniform_point(&mut rng);
        let mut objects = [self.uniform_point(&mut rng), self.uniform_point(&mut rng)];
        if let Some(c) = Self::collected(behavior) {
            let target = objects[c];
            self.maybe_route(behavior, &mut objects, robot, target, &mut rng);
        }
        let mut holding: Option<usize> = None;
        let mut deliveries = 0;
        let mut states = DMatrix::zeros(steps + 1, 6);
        let mut true_states = DMatrix::zeros(steps + 1, 6);
        let mut cov = DMatrix::zeros(steps + 1, 1);
        let n_sub = cfg.substeps;
        let h_sub = cfg.dt / n_sub as f64;
        let mut path = Vec::with_capacity(steps * n_sub + 1);
        path.push(robot);
        for t in 0..=steps {
            let truth = [
                robot[0],
                robot[1],
                objects[0][0],
                objects[0][1],
                objects[1][0],
                objects[1][1],
            ];
            for (c, v) in truth.iter().enumerate() {
                true_states[(t, c)] = *v;
                states[(t, c)] = v + obs.sample(&mut rng);
            }
            let h = if holding.is_some() { 1.0 } else { 0.0 };
            cov[(t, 0)] = h;
            if t == steps {
                break;
            }
            // Servoing (paper Eq. 1) along -grad_p V at the true state,
            // `substeps` controller updates per sampling interval. The
            // process noise is a displacement drawn once per interval and
            // spread evenly over its updates (a slip, not a jitter).
            let slip = [
                cfg.process_sd * standard_normal(&mut rng),
                cfg.process_sd * standard_normal(&mut rng),
            ];
            for _ in 0..n_sub {
                let truth = [
                    robot[0],
                    robot[1],
                    objects[0][0],
                    objects[0][1],
                    objects[1][0],
                    objects[1][1],
                ];
                let v = self.base12.velocity(&truth, &[h], &beta)?;
                for dim in 0..2 {
                    robot[dim] += v[dim] * h_sub + slip[dim] / n_sub as f64;
                }
                path.push(robot);
            }
            // Pick up or drop, at the sampling instants: the mode is
            // constant over each interval, as `h_t` in Eq. 2 says.
            match holding {
                None => {
                    for o in 0..2 {
                        if behavior.collects(o + 1) && dist(robot, objects[o]) <= cfg.radius {
                            holding = Some(o);
                            if cfg.reappear == Reappear::OnPickup {
                                objects[o] = self.uniform_point(&mut rng);
                            }
                            self.maybe_route(behavior, &mut objects, robot, cfg.base, &mut rng);
                            break;
                        }
                    }
                }
                Some(o) => {
                    if dist(robot, cfg.base) <= cfg.radius {
                        holding = None;
                        deliveries += 1;
                        if cfg.reappear == Reappear::OnDelivery {
                            objects[o] = self.uniform_point(&mut rng);
                        }
                        if let Some(c) = Self::collected(behavior) {
                            let target = objects[c];
                            self.maybe_route(behavior, &mut objects, robot, target, &mut rng);
                        }
                    }
                }
            }
        }
        Ok(SimTrajectory {
            trajectory: Trajectory {
                name: name.to_string(),
                states,
                covariates: cov,
                dt: cfg.dt,
            },
            true_states,
            path: DMatrix::from_fn(path.len(), 2, |i, d| path[i][d]),
            behavior,
            deliveries,
        })
    }

    /// Training and test sets: `per_behavior` trajectories of each behaviour
    /// in each, `steps` transitions each; trajectory `i` of behaviour `b`
    /// uses the seed `derive_seed(seed, [split, b, i])`.
    ///
    /// ```
    /// use dpmm_core::sim::{ArenaConfig, Behavior, RobotArena};
    /// let arena = RobotArena::new(ArenaConfig::default()).unwrap();
    /// let data = arena.generate(&Behavior::ALL[..2], 3, 20, 1).unwrap();
    /// assert_eq!(data.train.len(), 6);
    /// assert_eq!(data.train_labels(), vec![0, 0, 0, 1, 1, 1]);
    /// ```
    pub fn generate(
        &self,
        behaviors: &[Behavior],
        per_behavior: usize,
        steps: usize,
        seed: u64,
    ) -> Result<RobotData> {
        if behaviors.is_empty() || per_behavior == 0 {
            return Err(DpmmError::Empty {
                what: "robot data: no behaviours or no trajectories per behaviour".into(),
            });
        }
        let mut sets = [Vec::new(), Vec::new()];
        for (split, set) in sets.iter_mut().enumerate() {
            let tag = ["train", "test"][split];
            for &b in behaviors {
                let bi = Behavior::ALL.iter().position(|&x| x == b).unwrap_or(0) as u64;
                for i in 0..per_behavior {
                    let name = format!("{tag}-{}-{i:02}", b.label());
                    let s = derive_seed(seed, &[split as u64, bi, i as u64]);
                    set.push(self.simulate(b, steps, &name, s)?);
                }
            }
        }
        let [train, test] = sets;
        Ok(RobotData {
            behaviors: behaviors.to_vec(),
            steps,
            train,
            test,
        })
    }

    /// The linear system of paper Eq. 2 of one simulated trajectory over
    /// `set`: for every transition two rows (robot `u`, `v`),
    /// `y = (p(t+dt) - p(t)) / sqrt(dt)`, `X = -sqrt(dt) d phi / d p (x_t, h_t)`
    /// ([`Representation::linear_system`] of [`RobotArena::field`]).
    pub fn linear_system(&self, t: &SimTrajectory, set: FeatureSet) -> Result<LinearSystem> {
        self.field(set).linear_system(&t.trajectory)
    }

    /// A [`Dataset`] of linear systems (names are the trajectory names).
    pub fn dataset(&self, trajectories: &[SimTrajectory], set: FeatureSet) -> Result<Dataset> {
        let items = trajectories
            .iter()
            .map(|t| Ok((t.trajectory.name.clone(), self.linear_system(t, set)?)))
            .collect::<Result<Vec<_>>>()?;
        Dataset::new(items)
    }
}

/// Share of trajectories whose own behaviour's true coefficients give the
/// smallest residual sum of squares `||Y - X beta_b||^2` among all five
/// behaviours (12 features): how identifiable the behaviours are from the
/// data at all (issue 4). An independent simulator with uniform placements
/// reached 0.77 / 0.78 / 0.87 at 50 / 100 / 200 steps.
pub fn identifiability_share(arena: &RobotArena, trajectories: &[SimTrajectory]) -> Result<f64> {
    if trajectories.is_empty() {
        return Err(DpmmError::Empty {
            what: "identifiability: no trajectories".into(),
        });
    }
    let betas: Vec<DVector<f64>> = Behavior::ALL
        .iter()
        .map(|&b| arena.coefficients(b, FeatureSet::Base12))
        .collect();
    let mut hits = 0usize;
    for t in trajectories {
        let stats = arena.linear_system(t, FeatureSet::Base12)?.suff_stats();
        let rss: Vec<f64> = betas.iter().map(|b| stats.rss(b)).collect();
        let own = Behavior::ALL
            .iter()
            .position(|&b| b == t.behavior)
            .unwrap_or(0);
        if rss
            .iter()
            .enumerate()
            .all(|(k, &r)| k == own || rss[own] < r)
        {
            hits += 1;
        }
    }
    Ok(hits as f64 / trajectories.len() as f64)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

fn standard_normal(rng: &mut StdRng) -> f64 {
    rand_distr::StandardNormal.sample(rng)
}
