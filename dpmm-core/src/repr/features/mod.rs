//! The composable feature library for potential fields `V(x) = phi(x)' beta`
//! (paper Section 3, Eq. 1-2; MATH.md section 1).
//!
//! A [`Feature`] is one scalar function `phi_j(x, c)` of the state `x` (length
//! `d`) and of the step's covariates `c` (mode indicators such as the robot's
//! holding flag `h`, which are inputs but not differentiated). Its single
//! method [`Feature::eval`] returns the value **and** writes the gradient with
//! respect to the full state, so value and gradient come from one definition
//! and cannot disagree. Each built-in feature's gradient is tested against
//! central finite differences (`tests/repr_features.rs`).
//!
//! Built in:
//!
//! | feature | value | gradient w.r.t. `p` |
//! |---|---|---|
//! | [`Distance`] | `\|\|p - p_o\|\|` | `(p - p_o) / \|\|p - p_o\|\|` (0 at `p = p_o`) |
//! | [`Bump`] | `exp(-a \|\|p - p_o\|\|^2)` | `-2 a (p - p_o) exp(-a \|\|p - p_o\|\|^2)` |
//! | [`Monomial`] | `prod_k x_{i_k}^{e_k}` (the constant `1` included) | the usual power rule |
//! | [`Gated`] | `h phi(x)` or `(1 - h) phi(x)`, `h` a covariate column | `h grad phi` or `(1 - h) grad phi` |
//! | [`Product`] | `f g` | `f' g + f g'` |
//!
//! `p = x[pos]` is a slice of the state (the robot's position) and the anchor
//! `p_o` is either a fixed point or another slice of the state
//! ([`Anchor::State`], an object's position); with a state anchor the
//! gradient also has the entries `-(d phi / d p)` at the anchor's dimensions,
//! so whichever dimensions a [`PotentialField`](super::PotentialField)
//! controls, it reads the correct partial derivatives.
//! Families: [`polynomial`] (all monomials up to a degree), [`gaussian_grid`]
//! (a grid of Gaussian attractors over a box), [`pairwise_products`], and
//! [`robot_arena`] (the paper's 12 features of Section 5.1).
//!
//! ```
//! use dpmm_core::repr::features::{value_and_gradient, Anchor, Bump, Distance};
//! use dpmm_core::repr::FeatureExt;
//! // exp(-4 ||p - q||^2) * (1 - h), p = x[0..2], q = x[2..4], h = covariate 0
//! let f = Bump::new(0..2, Anchor::State((2..4).collect()), 4.0).gated_complement(0);
//! let (v, g) = value_and_gradient(&f, &[0.5, 0.0, 0.0, 0.0], &[0.0]);
//! assert!((v - (-1.0f64).exp()).abs() < 1e-15);
//! assert!((g[0] + 4.0 * (-1.0f64).exp()).abs() < 1e-12); // -2 a (p - q) v
//! assert!((g[2] - 4.0 * (-1.0f64).exp()).abs() < 1e-12); // opposite sign at the anchor
//! let (v, _) = value_and_gradient(&f, &[0.5, 0.0, 0.0, 0.0], &[1.0]);
//! assert_eq!(v, 0.0); // gated off while holding
//! # let _ = Distance::new(0..2, Anchor::Fixed(vec![0.0, 0.0]));
//! ```

mod algebra;
mod point;

pub use algebra::{Gated, Labelled, Monomial, Product};
pub use point::{Anchor, Bump, Distance};

use crate::error::{DpmmError, Result};
use std::fmt;
use std::sync::Arc;

/// A shared, type-erased feature (what a [`PotentialField`](super::PotentialField) holds).
pub type FeatureRef = Arc<dyn Feature>;

/// One feature `phi_j(x, c)` of a potential field: its value and its
/// gradient with respect to the state `x`, from one definition.
///
/// Implement it to add a feature of your own; test its gradient with
/// [`max_gradient_error`].
pub trait Feature: Send + Sync + fmt::Debug {
    /// A short human-readable name (used for feature names in outputs).
    fn name(&self) -> String;

    /// Value of the feature at `state` (length `d`) with the step's
    /// `covariates`, and its gradient with respect to the state written into
    /// `grad` (length `d`; **every** entry is overwritten, zero where the
    /// feature does not depend on that dimension). `scratch` has at least
    /// [`Feature::scratch_len`]`(d)` entries of workspace, so evaluation does
    /// not allocate. Inputs have been checked by [`Feature::validate`] and the
    /// caller, so this method does not fail.
    fn eval(&self, state: &[f64], covariates: &[f64], grad: &mut [f64], scratch: &mut [f64])
    -> f64;

    /// Workspace [`Feature::eval`] needs for a state of dimension `dim`.
    fn scratch_len(&self, _dim: usize) -> usize {
        0
    }

    /// Check the feature against a state dimension: indices in range,
    /// anchors of the right length, parameters in their domain.
    /// Errors are [`DpmmError::Config`] naming the feature.
    fn validate(&self, dim: usize) -> Result<()>;

    /// Number of covariate columns the feature reads (largest index + 1).
    fn n_covariates(&self) -> usize {
        0
    }

    /// The factors `(f, g)` if this feature is the plain product `f g`
    /// ([`Product`], possibly [`Labelled`]); a
    /// [`PotentialField`](super::PotentialField) then evaluates it from its
    /// factors' cached values when they are features of the same field.
    fn factors(&self) -> Option<(&FeatureRef, &FeatureRef)> {
        None
    }
}

impl Feature for Arc<dyn Feature> {
    fn name(&self) -> String {
        (**self).name()
    }
    fn eval(
        &self,
        state: &[f64],
        covariates: &[f64],
        grad: &mut [f64],
        scratch: &mut [f64],
    ) -> f64 {
        (**self).eval(state, covariates, grad, scratch)
    }
    fn scratch_len(&self, dim: usize) -> usize {
        (**self).scratch_len(dim)
    }
    fn validate(&self, dim: usize) -> Result<()> {
        (**self).validate(dim)
    }
    fn n_covariates(&self) -> usize {
        (**self).n_covariates()
    }
    fn factors(&self) -> Option<(&FeatureRef, &FeatureRef)> {
        (**self).factors()
    }
}

/// Combinators available on every feature.
pub trait FeatureExt: Feature + Sized + 'static {
    /// Type-erase into a [`FeatureRef`].
    fn into_ref(self) -> FeatureRef {
        Arc::new(self)
    }
    /// `c_k * phi`: gate by covariate column `k` (for example the holding indicator `h`).
    fn gated(self, covariate: usize) -> Gated {
        Gated::new(self.into_ref(), covariate, false)
    }
    /// `(1 - c_k) * phi`: gate by the complement of covariate column `k`.
    fn gated_complement(self, covariate: usize) -> Gated {
        Gated::new(self.into_ref(), covariate, true)
    }
    /// The pointwise product `phi * other`.
    fn times<G: Feature + 'static>(self, other: G) -> Product {
        Product::new(self.into_ref(), other.into_ref())
    }
    /// The same feature under another name.
    fn labelled(self, label: impl Into<String>) -> Labelled {
        Labelled::new(label, self.into_ref())
    }
}

impl<F: Feature + 'static> FeatureExt for F {}

/// Value and gradient of one feature at one point, allocating (for tests and
/// exploration; a [`PotentialField`](super::PotentialField) reuses buffers).
#[must_use]
pub fn value_and_gradient(
    feature: &dyn Feature,
    state: &[f64],
    covariates: &[f64],
) -> (f64, Vec<f64>) {
    let d = state.len();
    let mut grad = vec![0.0; d];
    let mut scratch = vec![0.0; feature.scratch_len(d)];
    let v = feature.eval(state, covariates, &mut grad, &mut scratch);
    (v, grad)
}

/// Largest discrepancy between [`Feature::eval`]'s gradient and the central
/// finite difference `(phi(x + h e_i) - phi(x - h e_i)) / (2h)`, relative to
/// `1 + |gradient|`, over the dimensions `i` of `state`. The truncation
/// error is `h^2 / 6 |phi'''|` and the round-off about `eps |phi| / h`, so with
/// `h = 1e-5` a correct smooth feature scores around `1e-9`.
#[must_use]
pub fn max_gradient_error(feature: &dyn Feature, state: &[f64], covariates: &[f64], h: f64) -> f64 {
    let (_, grad) = value_and_gradient(feature, state, covariates);
    let mut x = state.to_vec();
    let mut worst = 0.0f64;
    for i in 0..state.len() {
        x[i] = state[i] + h;
        let (up, _) = value_and_gradient(feature, &x, covariates);
        x[i] = state[i] - h;
        let (down, _) = value_and_gradient(feature, &x, covariates);
        x[i] = state[i];
        let fd = (up - down) / (2.0 * h);
        worst = worst.max((fd - grad[i]).abs() / (1.0 + grad[i].abs()));
    }
    worst
}

/// All monomials `prod_k x_{dims[k]}^{e_k}` with total degree `0..=degree`
/// in the given dimensions: the constant `1` first, then by degree, and
/// within a degree by decreasing power of the earlier dimensions (for two
/// dimensions and degree 2: `1, x0, x1, x0^2, x0*x1, x1^2`). There are `C(k + degree, degree)` of them for `k` dimensions.
/// The constant has zero gradient: a zero column of `X`, which is legal
/// (MATH.md section 1).
///
/// ```
/// use dpmm_core::repr::features::polynomial;
/// let names: Vec<String> = polynomial(&[0, 1], 2).iter().map(|f| f.name()).collect();
/// assert_eq!(names, ["1", "x0", "x1", "x0^2", "x0*x1", "x1^2"]);
/// ```
#[must_use]
pub fn polynomial(dims: &[usize], degree: u32) -> Vec<FeatureRef> {
    let mut out: Vec<FeatureRef> = Vec::new();
    let mut exps = vec![0u32; dims.len()];
    for total in 0..=degree {
        push_monomials(dims, &mut exps, 0, total, &mut out);
    }
    out
}

/// Enumerate exponent vectors with entries from position `k` on summing to
/// `left`, earlier dimensions taking the larger powers first.
fn push_monomials(
    dims: &[usize],
    exps: &mut [u32],
    k: usize,
    left: u32,
    out: &mut Vec<FeatureRef>,
) {
    if k == dims.len() {
        if left == 0 {
            let (d, e): (Vec<usize>, Vec<u32>) = dims
                .iter()
                .zip(exps.iter())
                .filter(|(_, e)| **e > 0)
                .map(|(d, e)| (*d, *e))
                .unzip();
            out.push(Arc::new(Monomial::new(d, e)));
        }
        return;
    }
    for e in (0..=left).rev() {
        exps[k] = e;
        push_monomials(dims, exps, k + 1, left - e, out);
    }
    exps[k] = 0;
}

/// A grid of Gaussian attractors `exp(-||p - c_g||^2 / (2 width^2))` over the
/// box `[lo, hi]` in the dimensions `dims` of the state, with `counts[k]`
/// centres evenly spaced from `lo[k]` to `hi[k]` inclusive along dimension
/// `k` (one centre sits at the midpoint). Ordered with the last dimension
/// varying fastest. An `8 x 8` grid over the unit square with width `0.1` is
/// `gaussian_grid(&[0, 1], &[8, 8], &[0.0, 0.0], &[1.0, 1.0], 0.1)`.
///
/// Errors ([`DpmmError::Config`]): lengths that disagree, a zero count, a
/// non-finite or empty box, a width that is not finite and `> 0`.
///
/// ```
/// use dpmm_core::repr::features::gaussian_grid;
/// let g = gaussian_grid(&[0, 1], &[8, 8], &[0.0, 0.0], &[1.0, 1.0], 0.1).unwrap();
/// assert_eq!(g.len(), 64);
/// ```
pub fn gaussian_grid(
    dims: &[usize],
    counts: &[usize],
    lo: &[f64],
    hi: &[f64],
    width: f64,
) -> Result<Vec<FeatureRef>> {
    let k = dims.len();
    if k == 0 || counts.len() != k || lo.len() != k || hi.len() != k {
        return Err(DpmmError::Config(format!(
            "gaussian grid: dims ({k}), counts ({}), lo ({}) and hi ({}) must have the same non-zero length",
            counts.len(),
            lo.len(),
            hi.len()
        )));
    }
    if !(width.is_finite() && width > 0.0) {
        return Err(DpmmError::Config(format!(
            "gaussian grid: width {width} must be finite and > 0"
        )));
    }
    for i in 0..k {
        if counts[i] == 0 {
            return Err(DpmmError::Config("gaussian grid: a count is 0".into()));
        }
        if !(lo[i].is_finite() && hi[i].is_finite() && lo[i] <= hi[i]) {
            return Err(DpmmError::Config(format!(
                "gaussian grid: box [{}, {}] in dimension {} is not a finite interval",
                lo[i], hi[i], dims[i]
            )));
        }
    }
    let a = 1.0 / (2.0 * width * width);
    let total: usize = counts.iter().product();
    let mut out: Vec<FeatureRef> = Vec::with_capacity(total);
    let mut idx = vec![0usize; k];
    for _ in 0..total {
        let centre: Vec<f64> = (0..k)
            .map(|i| {
                if counts[i] == 1 {
                    0.5 * (lo[i] + hi[i])
                } else {
                    lo[i] + (hi[i] - lo[i]) * idx[i] as f64 / (counts[i] - 1) as f64
                }
            })
            .collect();
        out.push(Arc::new(Bump::new(dims.to_vec(), Anchor::Fixed(centre), a)));
        // odometer increment, last dimension fastest
        for i in (0..k).rev() {
            idx[i] += 1;
            if idx[i] < counts[i] {
                break;
            }
            idx[i] = 0;
        }
    }
    Ok(out)
}

/// Pairwise products `phi_i * phi_j` of a feature set, for `i < j`, or
/// `i <= j` with `include_squares` (the paper's Table 2 uses the 78 products
/// of its 12 features with squares: `12 * 13 / 2`). Ordered by `i`, then `j`.
///
/// ```
/// use dpmm_core::repr::features::{pairwise_products, robot_arena};
/// let base = robot_arena([0.0, 0.0], 1.0);
/// assert_eq!(pairwise_products(&base, true).len(), 78);
/// assert_eq!(pairwise_products(&base, false).len(), 66);
/// ```
#[must_use]
pub fn pairwise_products(features: &[FeatureRef], include_squares: bool) -> Vec<FeatureRef> {
    let mut out: Vec<FeatureRef> = Vec::new();
    for i in 0..features.len() {
        let start = if include_squares { i } else { i + 1 };
        for j in start..features.len() {
            out.push(Arc::new(Product::new(
                features[i].clone(),
                features[j].clone(),
            )));
        }
    }
    out
}

/// The 12 features of the paper's robot arena (Section 5.1):
/// `{exp(-a ||p - p_o||^2), ||p - p_o||} x {h, 1 - h} x {base, object 1, object 2}`,
/// for the 6-D state `x = (robot p in dims 0..2, object 1 in 2..4, object 2
/// in 4..6)`, the fixed `base` position, and the holding indicator `h` in
/// covariate column 0. Ordered by location (base, object 1, object 2), then
/// gate (`h`, `1 - h`), then kind (bump, distance): feature `4 o + 2 g + k`.
/// Names read like `bump(base)*h`, `dist(obj1)*(1-h)`.
///
/// ```
/// use dpmm_core::repr::features::robot_arena;
/// let f = robot_arena([0.5, 0.5], 2.0);
/// assert_eq!(f.len(), 12);
/// assert_eq!(f[0].name(), "bump(base)*h");
/// assert_eq!(f[7].name(), "dist(obj1)*(1-h)");
/// ```
#[must_use]
pub fn robot_arena(base: [f64; 2], a: f64) -> Vec<FeatureRef> {
    let anchors = [
        ("base", Anchor::Fixed(base.to_vec())),
        ("obj1", Anchor::State(vec![2, 3])),
        ("obj2", Anchor::State(vec![4, 5])),
    ];
    let mut out: Vec<FeatureRef> = Vec::with_capacity(12);
    for (label, anchor) in anchors {
        for complement in [false, true] {
            let gate = if complement { "*(1-h)" } else { "*h" };
            let bump = Bump::new(0..2, anchor.clone(), a).labelled(format!("bump({label})"));
            let dist = Distance::new(0..2, anchor.clone()).labelled(format!("dist({label})"));
            for f in [bump, dist] {
                let name = format!("{}{gate}", f.name());
                out.push(
                    Gated::new(f.into_ref(), 0, complement)
                        .labelled(name)
                        .into_ref(),
                );
            }
        }
    }
    out
}

/// Format a list of state dimensions compactly: `x[0..2]` when contiguous,
/// else `x[0,3]`.
pub(crate) fn fmt_dims(dims: &[usize]) -> String {
    let contiguous = dims.windows(2).all(|w| w[1] == w[0] + 1);
    match (dims.first(), dims.last()) {
        (Some(a), Some(b)) if contiguous && dims.len() > 1 => format!("x[{a}..{}]", b + 1),
        _ => format!(
            "x[{}]",
            dims.iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(",")
        ),
    }
}

/// Check that every index in `dims` is below `dim`, naming the feature.
pub(crate) fn check_dims(feature: &str, dims: &[usize], dim: usize) -> Result<()> {
    if let Some(bad) = dims.iter().find(|&&i| i >= dim) {
        return Err(DpmmError::Config(format!(
            "feature {feature}: state dimension {bad} out of range for a {dim}-dimensional state"
        )));
    }
    Ok(())
}
