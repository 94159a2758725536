//! Cross-check of the composable feature library against the robot
//! simulator's own hand-written features (`dpmm_core::sim::features`, an
//! independent implementation of paper Section 5.1): on simulated arena
//! trajectories, [`PotentialField::robot_arena`] and
//! [`PotentialField::robot_arena_extended`] give the same linear systems
//! (to round-off, 1e-12 relative) and the same feature names.

use dpmm_core::repr::{PotentialField, Representation};
use dpmm_core::sim::{ArenaConfig, Behavior, FeatureSet, RobotArena};

#[test]
fn library_robot_features_equal_the_simulators() {
    let config = ArenaConfig::default();
    let arena = RobotArena::new(config.clone()).unwrap();
    let data = arena.generate(&Behavior::ALL, 1, 60, 3).unwrap();
    for (set, field) in [
        (
            FeatureSet::Base12,
            PotentialField::robot_arena(config.base, config.bump_rate).unwrap(),
        ),
        (
            FeatureSet::Extended90,
            PotentialField::robot_arena_extended(config.base, config.bump_rate).unwrap(),
        ),
    ] {
        assert_eq!(field.feature_names(), set.names());
        for t in &data.train {
            let ours = field.linear_system(&t.trajectory).unwrap();
            let theirs = arena.linear_system(t, set).unwrap();
            assert_eq!(ours.y(), theirs.y());
            let scale = 1.0 + theirs.x().amax();
            let diff = (ours.x() - theirs.x()).amax();
            assert!(diff <= 1e-12 * scale, "{}: {diff:e}", t.trajectory.name);
            // and the coefficients that generated the data fit it as well under both
            let beta = arena.coefficients(t.behavior, set);
            let (a, b) = (ours.suff_stats().rss(&beta), theirs.suff_stats().rss(&beta));
            assert!((a - b).abs() <= 1e-9 * (1.0 + b));
        }
    }
}
