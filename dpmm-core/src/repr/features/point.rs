//! Features of the position `p = x[pos]` relative to an anchor `p_o`: the
//! distance `||p - p_o||` and the Gaussian bump `exp(-a ||p - p_o||^2)`
//! (the paper's `phi_o`, Section 5.1).

use super::{Feature, check_dims, fmt_dims};
use crate::error::{DpmmError, Result};

/// Where the reference point `p_o` of a [`Distance`] or [`Bump`] is.
#[derive(Debug, Clone, PartialEq)]
pub enum Anchor {
    /// A fixed point (for example the robot's base).
    Fixed(Vec<f64>),
    /// A slice of the state, by dimension indices (for example an object's
    /// position, dims `2..4` of the robot arena's state). The gradient then
    /// has entries at these dimensions too (with the opposite sign).
    State(Vec<usize>),
}

impl Anchor {
    /// Length of the anchor point.
    #[must_use]
    pub fn len(&self) -> usize {
        match self {
            Anchor::Fixed(p) => p.len(),
            Anchor::State(d) => d.len(),
        }
    }

    /// Whether the anchor has no coordinates.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Coordinate `k` of the anchor at `state`.
    #[inline]
    fn coord(&self, state: &[f64], k: usize) -> f64 {
        match self {
            Anchor::Fixed(p) => p[k],
            Anchor::State(d) => state[d[k]],
        }
    }

    fn describe(&self) -> String {
        match self {
            Anchor::Fixed(p) => format!(
                "({})",
                p.iter()
                    .map(|v| format!("{v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            Anchor::State(d) => fmt_dims(d),
        }
    }

    fn validate(&self, feature: &str, pos_len: usize, dim: usize) -> Result<()> {
        if self.len() != pos_len {
            return Err(DpmmError::Config(format!(
                "feature {feature}: anchor has {} coordinates, the position has {pos_len}",
                self.len()
            )));
        }
        match self {
            Anchor::Fixed(p) => {
                if let Some(v) = p.iter().find(|v| !v.is_finite()) {
                    return Err(DpmmError::Config(format!(
                        "feature {feature}: anchor coordinate {v} is not finite"
                    )));
                }
                Ok(())
            }
            Anchor::State(d) => check_dims(feature, d, dim),
        }
    }
}

/// Shared geometry: `p - p_o` accumulated into the gradient with weight `w_k
/// = coef * (p_k - p_o,k)` at the position dims and `-w_k` at a state anchor's.
#[inline]
fn scatter(pos: &[usize], anchor: &Anchor, state: &[f64], coef: f64, grad: &mut [f64]) {
    grad.fill(0.0);
    if coef == 0.0 {
        return;
    }
    for (k, &i) in pos.iter().enumerate() {
        let w = coef * (state[i] - anchor.coord(state, k));
        grad[i] += w;
        if let Anchor::State(d) = anchor {
            grad[d[k]] -= w;
        }
    }
}

#[inline]
fn squared_distance(pos: &[usize], anchor: &Anchor, state: &[f64]) -> f64 {
    pos.iter()
        .enumerate()
        .map(|(k, &i)| {
            let diff = state[i] - anchor.coord(state, k);
            diff * diff
        })
        .sum()
}

fn check_pos(feature: &str, pos: &[usize], dim: usize) -> Result<()> {
    if pos.is_empty() {
        return Err(DpmmError::Config(format!(
            "feature {feature}: the position has no dimensions"
        )));
    }
    check_dims(feature, pos, dim)
}

/// The distance `r = ||p - p_o||`, `p = x[pos]`. Gradient `(p - p_o) / r`
/// with respect to `p` (and its negative at a [`Anchor::State`] anchor's
/// dimensions). At `r = 0` the distance is not differentiable; the gradient
/// returned there is `0` (a subgradient).
///
/// ```
/// use dpmm_core::repr::features::{value_and_gradient, Anchor, Distance};
/// let f = Distance::new(0..2, Anchor::Fixed(vec![0.0, 0.0]));
/// let (v, g) = value_and_gradient(&f, &[3.0, 4.0], &[]);
/// assert_eq!(v, 5.0);
/// assert!((g[0] - 0.6).abs() < 1e-15 && (g[1] - 0.8).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Distance {
    pos: Vec<usize>,
    anchor: Anchor,
}

impl Distance {
    /// Distance of the state slice `pos` to `anchor`.
    pub fn new(pos: impl IntoIterator<Item = usize>, anchor: Anchor) -> Self {
        Self {
            pos: pos.into_iter().collect(),
            anchor,
        }
    }
}

impl Feature for Distance {
    fn name(&self) -> String {
        format!("dist({}, {})", fmt_dims(&self.pos), self.anchor.describe())
    }

    fn eval(&self, state: &[f64], _cov: &[f64], grad: &mut [f64], _scratch: &mut [f64]) -> f64 {
        let r = squared_distance(&self.pos, &self.anchor, state).sqrt();
        let coef = if r > 0.0 { 1.0 / r } else { 0.0 };
        scatter(&self.pos, &self.anchor, state, coef, grad);
        r
    }

    fn validate(&self, dim: usize) -> Result<()> {
        let name = self.name();
        check_pos(&name, &self.pos, dim)?;
        self.anchor.validate(&name, self.pos.len(), dim)
    }
}

/// The Gaussian bump `v = exp(-a ||p - p_o||^2)`, `p = x[pos]`, `a > 0`.
/// Gradient `-2 a (p - p_o) v` with respect to `p` (and its negative at a
/// [`Anchor::State`] anchor's dimensions). A Gaussian of width `w` has
/// `a = 1 / (2 w^2)`.
///
/// ```
/// use dpmm_core::repr::features::{value_and_gradient, Anchor, Bump};
/// let f = Bump::new([0], Anchor::Fixed(vec![1.0]), 0.5);
/// let (v, g) = value_and_gradient(&f, &[3.0], &[]);
/// assert!((v - (-2.0f64).exp()).abs() < 1e-15);
/// assert!((g[0] + 2.0 * (-2.0f64).exp()).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Bump {
    pos: Vec<usize>,
    anchor: Anchor,
    a: f64,
}

impl Bump {
    /// Bump of rate `a` of the state slice `pos` around `anchor`.
    pub fn new(pos: impl IntoIterator<Item = usize>, anchor: Anchor, a: f64) -> Self {
        Self {
            pos: pos.into_iter().collect(),
            anchor,
            a,
        }
    }

    /// The rate `a`.
    #[must_use]
    pub fn rate(&self) -> f64 {
        self.a
    }
}

impl Feature for Bump {
    fn name(&self) -> String {
        format!(
            "bump({}, {}, a={})",
            fmt_dims(&self.pos),
            self.anchor.describe(),
            self.a
        )
    }

    fn eval(&self, state: &[f64], _cov: &[f64], grad: &mut [f64], _scratch: &mut [f64]) -> f64 {
        let v = (-self.a * squared_distance(&self.pos, &self.anchor, state)).exp();
        scatter(&self.pos, &self.anchor, state, -2.0 * self.a * v, grad);
        v
    }

    fn validate(&self, dim: usize) -> Result<()> {
        let name = self.name();
        if !(self.a.is_finite() && self.a > 0.0) {
            return Err(DpmmError::Config(format!(
                "feature {name}: rate a = {} must be finite and > 0",
                self.a
            )));
        }
        check_pos(&name, &self.pos, dim)?;
        self.anchor.validate(&name, self.pos.len(), dim)
    }
}
