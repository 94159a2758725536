//! Which of the robot arena's two feature libraries (paper Section 5.1) a
//! linear system is built over. The features themselves are defined once, in
//! the representation library: [`PotentialField::robot_arena`] (the paper's
//! 12) and [`PotentialField::robot_arena_extended`] (Table 2's 90: the 12 and
//! their 78 pairwise products `phi_i phi_j`, `i <= j`). The order of the 12:
//!
//! ```text
//! j = 4 o + 0: exp(-a d_o^2) h      j = 4 o + 1: d_o h
//! j = 4 o + 2: exp(-a d_o^2) (1-h)  j = 4 o + 3: d_o (1-h)
//! ```
//!
//! with `d_o` the distance of the robot to `o = 0` the base, `o = 1, 2` the
//! objects (state columns 2-3 and 4-5), and `h` the holding indicator
//! (covariate column 0). The test `dpmm-core/tests/repr_robot.rs` checks the
//! library against an independent hand-written implementation.

use crate::error::Result;
use crate::repr::{PotentialField, Representation};

/// Number of base features (paper Section 5.1).
pub const N_BASE: usize = 12;
/// Number of features of the extended set (12 + 78 pairwise products, Table 2).
pub const N_EXTENDED: usize = N_BASE + N_BASE * (N_BASE + 1) / 2;

/// Which feature library to build linear systems with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FeatureSet {
    /// The paper's 12 features.
    Base12,
    /// The 12 features and their 78 pairwise products (`i <= j`), Table 2.
    Extended90,
}

impl FeatureSet {
    /// Number of features `p`.
    #[must_use]
    pub fn len(self) -> usize {
        match self {
            FeatureSet::Base12 => N_BASE,
            FeatureSet::Extended90 => N_EXTENDED,
        }
    }

    /// Always false (every set has features).
    #[must_use]
    pub fn is_empty(self) -> bool {
        false
    }

    /// The potential field of this set for the base location `base` and bump
    /// rate `a` ([`PotentialField::robot_arena`] or
    /// [`PotentialField::robot_arena_extended`]).
    pub fn field(self, base: [f64; 2], a: f64) -> Result<PotentialField> {
        match self {
            FeatureSet::Base12 => PotentialField::robot_arena(base, a),
            FeatureSet::Extended90 => PotentialField::robot_arena_extended(base, a),
        }
    }

    /// Human-readable feature names, length [`FeatureSet::len`]
    /// (`bump(base)*h`, ..., and `phi_i.phi_j` for the products), as the
    /// library's field names them.
    ///
    /// ```
    /// use dpmm_core::sim::FeatureSet;
    /// let names = FeatureSet::Extended90.names();
    /// assert_eq!(names.len(), 90);
    /// assert_eq!(names[1], "dist(base)*h");
    /// assert_eq!(names[12], "bump(base)*h.bump(base)*h");
    /// ```
    #[must_use]
    pub fn names(self) -> Vec<String> {
        // The names do not depend on the base or the bump rate.
        self.field([0.0, 0.0], 1.0)
            .map(|f| f.feature_names())
            .unwrap_or_default()
    }
}
