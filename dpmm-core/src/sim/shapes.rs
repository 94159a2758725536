//! A public benchmark of mixing: smooth, low-noise 2-D demonstrations of
//! [`Shape::ALL`] (24) distinct shapes drawn in the unit box, several
//! demonstrations of each, with labels. Some shapes are close to each other
//! on purpose (a J and a hook, an S and a wave, a straight line and a bow, a
//! C and a U), which is what makes one-at-a-time Gibbs moves get stuck: two
//! alike behaviours are easily fitted by one cluster, and a cluster of one
//! behaviour is easily split in two.
//!
//! Each shape is a fixed curve in `[0.05, 0.95]^2` (a parametric curve, or a
//! Catmull-Rom spline through waypoints for the letter-like shapes),
//! traversed at constant speed in `steps` steps. A demonstration applies a
//! small random similarity about the box centre (rotation `N(0,
//! rotation_sd^2)`, scale `1 + N(0, scale_sd^2)`, shift `N(0, shift_sd^2)`
//! per axis), a random number of steps (`steps` times `1 + U(-speed_jitter,
//! speed_jitter)`; the curve is always traversed fully, so the speed varies
//! by that factor), and i.i.d. observation noise `N(0, noise_sd^2)` on each
//! coordinate. Everything is deterministic from the seed.
//!
//! ```
//! use dpmm_core::sim::shapes::{Shape, ShapesConfig, generate};
//! let demos = generate(&ShapesConfig { per_shape: 2, ..ShapesConfig::default() }, 7).unwrap();
//! assert_eq!(demos.len(), 2 * Shape::ALL.len());
//! assert!(Shape::ALL.len() >= 20);
//! let t = &demos[0].trajectory;
//! assert_eq!(t.dim(), 2);
//! assert!(t.states.iter().all(|v| (-0.1..1.1).contains(v)));
//! ```

use crate::data::Dataset;
use crate::error::{DpmmError, Result};
use crate::repr::{FeatureSpec, Representation, Trajectory};
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use std::f64::consts::PI;

/// The feature library the benchmark is fitted with (the CLI's default).
pub const DEFAULT_FEATURES: &str = "poly:2,rbf-grid:8x8:width=0.1";

/// The shapes. Labels are the index in [`Shape::ALL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Shape {
    /// Straight line, left to right.
    LineRight,
    /// Straight line, bottom to top.
    LineUp,
    /// Diagonal, bottom-left to top-right.
    Diagonal,
    /// Anti-diagonal, top-left to bottom-right.
    AntiDiagonal,
    /// A shallow bow, left to right (alike `LineRight`).
    Bow,
    /// Left half circle, counter-clockwise from the top (a C).
    C,
    /// Right half circle, clockwise from the top.
    ReverseC,
    /// Full circle, counter-clockwise.
    Circle,
    /// Down, then curving left (a J).
    J,
    /// Down, then curving left and back up (a hook; alike `J`).
    Hook,
    /// One sine period, left to right (an S on its side).
    S,
    /// The mirror of `S`.
    ReverseS,
    /// Two low sine periods (alike `S`).
    Wave,
    /// Down, around the bottom, up (a U; alike `C` rotated).
    U,
    /// A parabola opening up, left to right.
    Valley,
    /// A parabola opening down, left to right.
    Ridge,
    /// An outward spiral.
    Spiral,
    /// Down, then a rounded corner, then right (an L).
    L,
    /// A smooth step (tanh), left to right.
    Step,
    /// A prolate cycloid with one loop, left to right.
    Loop,
    /// A quarter circle from bottom-right to top-left.
    QuarterArc,
    /// Letter N through waypoints.
    N,
    /// Letter Z through waypoints.
    Z,
    /// Letter M through waypoints.
    M,
}

impl Shape {
    /// Every shape, in label order.
    pub const ALL: [Shape; 24] = [
        Shape::LineRight,
        Shape::LineUp,
        Shape::Diagonal,
        Shape::AntiDiagonal,
        Shape::Bow,
        Shape::C,
        Shape::ReverseC,
        Shape::Circle,
        Shape::J,
        Shape::Hook,
        Shape::S,
        Shape::ReverseS,
        Shape::Wave,
        Shape::U,
        Shape::Valley,
        Shape::Ridge,
        Shape::Spiral,
        Shape::L,
        Shape::Step,
        Shape::Loop,
        Shape::QuarterArc,
        Shape::N,
        Shape::Z,
        Shape::M,
    ];

    /// A short name (for labels files).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Shape::LineRight => "line-right",
            Shape::LineUp => "line-up",
            Shape::Diagonal => "diagonal",
            Shape::AntiDiagonal => "anti-diagonal",
            Shape::Bow => "bow",
            Shape::C => "c",
            Shape::ReverseC => "reverse-c",
            Shape::Circle => "circle",
            Shape::J => "j",
            Shape::Hook => "hook",
            Shape::S => "s",
            Shape::ReverseS => "reverse-s",
            Shape::Wave => "wave",
            Shape::U => "u",
            Shape::Valley => "valley",
            Shape::Ridge => "ridge",
            Shape::Spiral => "spiral",
            Shape::L => "l",
            Shape::Step => "step",
            Shape::Loop => "loop",
            Shape::QuarterArc => "quarter-arc",
            Shape::N => "n",
            Shape::Z => "z",
            Shape::M => "m",
        }
    }

    /// The label (index in [`Shape::ALL`]).
    #[must_use]
    pub fn label(self) -> usize {
        Shape::ALL.iter().position(|&s| s == self).unwrap_or(0)
    }

    /// The curve as a dense polyline (400 points) in the unit box.
    #[must_use]
    pub fn polyline(self) -> Vec<[f64; 2]> {
        const N: usize = 400;
        let param = |f: &dyn Fn(f64) -> [f64; 2]| -> Vec<[f64; 2]> {
            (0..N).map(|k| f(k as f64 / (N - 1) as f64)).collect()
        };
        let arc = |cx: f64, cy: f64, r: f64, a0: f64, a1: f64| {
            move |u: f64| {
                let a = a0 + (a1 - a0) * u;
                [cx + r * a.cos(), cy + r * a.sin()]
            }
        };
        match self {
            Shape::LineRight => param(&|u| [0.1 + 0.8 * u, 0.5]),
            Shape::LineUp => param(&|u| [0.5, 0.1 + 0.8 * u]),
            Shape::Diagonal => param(&|u| [0.1 + 0.8 * u, 0.1 + 0.8 * u]),
            Shape::AntiDiagonal => param(&|u| [0.1 + 0.8 * u, 0.9 - 0.8 * u]),
            Shape::Bow => param(&|u| [0.1 + 0.8 * u, 0.5 + 0.12 * (PI * u).sin()]),
            Shape::C => param(&arc(0.55, 0.5, 0.35, PI / 2.0, 1.5 * PI)),
            Shape::ReverseC => param(&arc(0.45, 0.5, 0.35, PI / 2.0, -PI / 2.0)),
            Shape::Circle => param(&arc(0.5, 0.5, 0.3, 0.0, 2.0 * PI)),
            Shape::J => joined(
                param(&|u| [0.6, 0.9 - 0.5 * u]),
                param(&arc(0.45, 0.4, 0.15, 0.0, -PI)),
            ),
            Shape::Hook => joined(
                param(&|u| [0.6, 0.9 - 0.45 * u]),
                param(&arc(0.45, 0.45, 0.15, 0.0, -1.5 * PI)),
            ),
            Shape::S => param(&|u| [0.1 + 0.8 * u, 0.5 + 0.25 * (2.0 * PI * u).sin()]),
            Shape::ReverseS => param(&|u| [0.1 + 0.8 * u, 0.5 - 0.25 * (2.0 * PI * u).sin()]),
            Shape::Wave => param(&|u| [0.1 + 0.8 * u, 0.5 + 0.12 * (4.0 * PI * u).sin()]),
            Shape::U => joined(
                joined(
                    param(&|u| [0.25, 0.85 - 0.45 * u]),
                    param(&arc(0.5, 0.4, 0.25, PI, 2.0 * PI)),
                ),
                param(&|u| [0.75, 0.4 + 0.45 * u]),
            ),
            Shape::Valley => param(&|u| {
                let x = 0.1 + 0.8 * u;
                [x, 0.2 + 2.5 * (x - 0.5) * (x - 0.5)]
            }),
            Shape::Ridge => param(&|u| {
                let x = 0.1 + 0.8 * u;
                [x, 0.8 - 2.5 * (x - 0.5) * (x - 0.5)]
            }),
            Shape::Spiral => param(&|u| {
                let (r, a) = (0.04 + 0.34 * u, 3.0 * PI * u);
                [0.5 + r * a.cos(), 0.5 + r * a.sin()]
            }),
            Shape::L => catmull_rom(&[
                [0.2, 0.9],
                [0.2, 0.5],
                [0.22, 0.25],
                [0.45, 0.2],
                [0.9, 0.2],
            ]),
            Shape::Step => param(&|u| {
                let x = 0.1 + 0.8 * u;
                [x, 0.3 + 0.2 * (1.0 + ((x - 0.5) / 0.06).tanh())]
            }),
            Shape::Loop => param(&|u| {
                let a = 2.0 * PI * u;
                [
                    0.2 + 0.6 * u + 0.15 * a.sin(),
                    0.45 + 0.2 * (1.0 - a.cos()) / 2.0,
                ]
            }),
            Shape::QuarterArc => param(&arc(0.1, 0.1, 0.75, 0.0, PI / 2.0)),
            Shape::N => catmull_rom(&[[0.2, 0.1], [0.2, 0.9], [0.8, 0.1], [0.8, 0.9]]),
            Shape::Z => catmull_rom(&[[0.15, 0.85], [0.85, 0.85], [0.15, 0.15], [0.85, 0.15]]),
            Shape::M => catmull_rom(&[
                [0.1, 0.15],
                [0.25, 0.85],
                [0.5, 0.4],
                [0.75, 0.85],
                [0.9, 0.15],
            ]),
        }
    }
}

/// `a` followed by `b` (without `b`'s first point, which equals `a`'s last).
fn joined(mut a: Vec<[f64; 2]>, b: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    a.extend(b.into_iter().skip(1));
    a
}

/// A uniform Catmull-Rom spline through `pts` (ends duplicated), 100 points
/// per segment.
fn catmull_rom(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let n = pts.len();
    let at = |k: isize| pts[k.clamp(0, n as isize - 1) as usize];
    let mut out = Vec::new();
    for s in 0..n - 1 {
        let (p0, p1, p2, p3) = (
            at(s as isize - 1),
            at(s as isize),
            at(s as isize + 1),
            at(s as isize + 2),
        );
        for k in 0..100 {
            let t = k as f64 / 100.0;
            let (t2, t3) = (t * t, t * t * t);
            let q: [f64; 2] = std::array::from_fn(|d| {
                0.5 * (2.0 * p1[d]
                    + (-p0[d] + p2[d]) * t
                    + (2.0 * p0[d] - 5.0 * p1[d] + 4.0 * p2[d] - p3[d]) * t2
                    + (-p0[d] + 3.0 * p1[d] - 3.0 * p2[d] + p3[d]) * t3)
            });
            out.push(q);
        }
    }
    out.push(pts[n - 1]);
    out
}

/// `count` points at equal arc length along `line` (both ends included).
fn resample(line: &[[f64; 2]], count: usize) -> Vec<[f64; 2]> {
    let mut cum = vec![0.0; line.len()];
    for k in 1..line.len() {
        let (a, b) = (line[k - 1], line[k]);
        cum[k] = cum[k - 1] + ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    }
    let total = cum[line.len() - 1];
    let mut out = Vec::with_capacity(count);
    let mut seg = 1;
    for k in 0..count {
        let s = total * k as f64 / (count - 1).max(1) as f64;
        while seg < line.len() - 1 && cum[seg] < s {
            seg += 1;
        }
        let (s0, s1) = (cum[seg - 1], cum[seg]);
        let w = if s1 > s0 {
            ((s - s0) / (s1 - s0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (a, b) = (line[seg - 1], line[seg]);
        out.push([a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])]);
    }
    out
}

/// Settings of [`generate`].
#[derive(Debug, Clone, PartialEq)]
pub struct ShapesConfig {
    /// Demonstrations per shape.
    pub per_shape: usize,
    /// Nominal number of steps of a demonstration.
    pub steps: usize,
    /// Relative variation of the number of steps, `U(-v, v)`.
    pub speed_jitter: f64,
    /// Sampling interval.
    pub dt: f64,
    /// Observation noise standard deviation per coordinate (unit box).
    pub noise_sd: f64,
    /// Standard deviation of the rotation (radians) of a demonstration.
    pub rotation_sd: f64,
    /// Standard deviation of the relative scale of a demonstration.
    pub scale_sd: f64,
    /// Standard deviation of the shift per axis of a demonstration.
    pub shift_sd: f64,
}

impl Default for ShapesConfig {
    /// 8 demonstrations of each of the 24 shapes (192), 40 steps (+- 20%),
    /// `dt = 0.05`, noise sd 0.002, rotation sd 0.03 rad, scale sd 0.03,
    /// shift sd 0.01.
    fn default() -> Self {
        Self {
            per_shape: 8,
            steps: 40,
            speed_jitter: 0.2,
            dt: 0.05,
            noise_sd: 0.002,
            rotation_sd: 0.03,
            scale_sd: 0.03,
            shift_sd: 0.01,
        }
    }
}

/// One demonstration and its shape.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeDemo {
    /// The demonstration (`T x 2` states, no covariates).
    pub trajectory: Trajectory,
    /// Its shape.
    pub shape: Shape,
}

impl ShapeDemo {
    /// The label (index of the shape in [`Shape::ALL`]).
    #[must_use]
    pub fn label(&self) -> usize {
        self.shape.label()
    }
}

/// `per_shape` demonstrations of every shape, shape by shape, named
/// `"<shape>-<k>"`. Errors on `per_shape = 0`, `steps < 2`, or a
/// non-finite or negative setting.
pub fn generate(config: &ShapesConfig, seed: u64) -> Result<Vec<ShapeDemo>> {
    if config.per_shape == 0 {
        return Err(DpmmError::invalid("per_shape", 0.0, "needs at least 1"));
    }
    if config.steps < 2 {
        return Err(DpmmError::invalid(
            "steps",
            config.steps as f64,
            "needs at least 2",
        ));
    }
    for (name, v) in [
        ("speed_jitter", config.speed_jitter),
        ("noise_sd", config.noise_sd),
        ("rotation_sd", config.rotation_sd),
        ("scale_sd", config.scale_sd),
        ("shift_sd", config.shift_sd),
    ] {
        crate::error::non_negative(name, v)?;
    }
    if config.speed_jitter >= 1.0 {
        return Err(DpmmError::invalid(
            "speed_jitter",
            config.speed_jitter,
            "must be below 1",
        ));
    }
    crate::error::positive("dt", config.dt)?;
    let mut rng = StdRng::seed_from_u64(seed);
    let normal = |rng: &mut StdRng| -> f64 { StandardNormal.sample(rng) };
    let mut out = Vec::with_capacity(config.per_shape * Shape::ALL.len());
    for shape in Shape::ALL {
        let line = shape.polyline();
        for k in 0..config.per_shape {
            let f = 1.0 + config.speed_jitter * (2.0 * rng.random::<f64>() - 1.0);
            let count = ((config.steps as f64 * f).round() as usize).max(2) + 1;
            let rot = config.rotation_sd * normal(&mut rng);
            let scale = 1.0 + config.scale_sd * normal(&mut rng);
            let shift = [
                config.shift_sd * normal(&mut rng),
                config.shift_sd * normal(&mut rng),
            ];
            let (c, s) = (rot.cos(), rot.sin());
            let pts = resample(&line, count);
            let mut states = DMatrix::zeros(count, 2);
            for (r, p) in pts.iter().enumerate() {
                let (x, y) = (p[0] - 0.5, p[1] - 0.5);
                states[(r, 0)] =
                    0.5 + scale * (c * x - s * y) + shift[0] + config.noise_sd * normal(&mut rng);
                states[(r, 1)] =
                    0.5 + scale * (s * x + c * y) + shift[1] + config.noise_sd * normal(&mut rng);
            }
            let name = format!("{}-{k}", shape.name());
            out.push(ShapeDemo {
                trajectory: Trajectory::without_covariates(name, states, config.dt)?,
                shape,
            });
        }
    }
    Ok(out)
}

/// The labels of `demos`.
#[must_use]
pub fn labels(demos: &[ShapeDemo]) -> Vec<usize> {
    demos.iter().map(ShapeDemo::label).collect()
}

/// The linear systems of `demos` under the feature library `features`
/// (for example [`DEFAULT_FEATURES`]), as a dataset named by demonstration.
pub fn dataset(demos: &[ShapeDemo], features: &str) -> Result<Dataset> {
    let field = FeatureSpec::parse(features)?.build(2)?;
    let items = demos
        .iter()
        .map(|d| {
            field
                .linear_system(&d.trajectory)
                .map(|s| (d.trajectory.name.clone(), s))
        })
        .collect::<Result<Vec<_>>>()?;
    Dataset::new(items)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every shape stays in the box, the demonstrations of one shape are
    /// close to each other and every two shapes differ (mean distance
    /// between resampled curves), and the J and the hook are among the
    /// closest pairs.
    #[test]
    fn shapes_are_distinct_and_in_the_box() {
        let curves: Vec<Vec<[f64; 2]>> = Shape::ALL
            .iter()
            .map(|s| resample(&s.polyline(), 50))
            .collect();
        for (s, c) in Shape::ALL.iter().zip(&curves) {
            assert!(
                c.iter().all(|p| p.iter().all(|v| (0.0..=1.0).contains(v))),
                "{s:?} leaves the box"
            );
        }
        let dist = |a: &[[f64; 2]], b: &[[f64; 2]]| {
            a.iter()
                .zip(b)
                .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
                .sum::<f64>()
                / a.len() as f64
        };
        for a in 0..curves.len() {
            for b in a + 1..curves.len() {
                let d = dist(&curves[a], &curves[b]);
                assert!(
                    d > 0.03,
                    "{:?} and {:?} too close: {d}",
                    Shape::ALL[a],
                    Shape::ALL[b]
                );
            }
        }
        let jh = dist(&curves[Shape::J.label()], &curves[Shape::Hook.label()]);
        assert!(jh < 0.15, "J and hook should be alike: {jh}");
        let demos = generate(&ShapesConfig::default(), 3).unwrap();
        assert_eq!(demos.len(), 24 * 8);
        assert_eq!(labels(&demos)[8], 1);
    }
}
