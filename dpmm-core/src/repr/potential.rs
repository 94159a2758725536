//! The potential-field representation of Eq. 2 (paper Section 3, MATH.md
//! section 1), with the learned field's velocity and its Euler rollout
//! (reconstruction, paper Fig. 7e).

use super::features::{self, Feature, FeatureExt, FeatureRef, pairwise_products};
use super::{Representation, Trajectory};
use crate::data::LinearSystem;
use crate::error::{DpmmError, Result};
use nalgebra::{DMatrix, DVector};
use std::sync::Arc;

/// The potential field `V(x) = phi(x)' beta` over a feature library, as a
/// [`Representation`] (Eq. 2 of the paper, MATH.md section 1).
///
/// Only the *controlled* dimensions `C = (c_0, ..., c_{d_c - 1})` of the state
/// are explained by the field (default: all `d` dimensions; in the robot arena
/// the robot's position, dims `0..2`, while the objects' positions are inputs).
/// For a trajectory of `T` states sampled every `dt`, step `t = 0..T-1`
/// contributes `d_c` rows:
///
/// ```text
/// y[t d_c + k]      = (x_{t+1}[c_k] - x_t[c_k]) / sqrt(dt)
/// X[t d_c + k, j]   = -sqrt(dt) * d phi_j / d x[c_k]  at (x_t, covariates row t)
/// ```
///
/// so rows are **step-major** (all controlled dims of step 0, then step 1, ...),
/// `n = d_c (T - 1)` rows and `p` columns. A feature with zero gradient (the
/// constant) is a zero column: legal (MATH.md section 1). The covariates used
/// at step `t` are row `t` (the mode the robot is in when it moves).
///
/// ```
/// use dpmm_core::repr::features::{Anchor, Bump, Distance};
/// use dpmm_core::repr::{FeatureExt, PotentialField, Representation, Trajectory};
/// use nalgebra::DMatrix;
/// // The paper's 12 robot features, built from the library by hand ...
/// let base = Anchor::Fixed(vec![0.1, 0.1]);
/// let objects = [Anchor::State(vec![2, 3]), Anchor::State(vec![4, 5])];
/// let mut b = PotentialField::builder(6).controlled(0..2);
/// for anchor in std::iter::once(base).chain(objects) {
///     for complement in [false, true] {
///         let bump = Bump::new(0..2, anchor.clone(), 2.0);
///         let dist = Distance::new(0..2, anchor.clone());
///         b = if complement {
///             b.feature(bump.gated_complement(0)).feature(dist.gated_complement(0))
///         } else {
///             b.feature(bump.gated(0)).feature(dist.gated(0))
///         };
///     }
/// }
/// let by_hand = b.build().unwrap();
/// // ... or with the convenience constructor (same order, readable names).
/// let field = PotentialField::robot_arena([0.1, 0.1], 2.0).unwrap();
/// assert_eq!(field.n_features(), 12);
/// assert_eq!(field.feature_names()[3], "dist(base)*(1-h)");
/// // Holding indicator h as covariate column 0.
/// let states = DMatrix::from_row_slice(3, 6, &[
///     0.2, 0.2, 0.5, 0.5, 0.9, 0.1,
///     0.25, 0.22, 0.5, 0.5, 0.9, 0.1,
///     0.3, 0.25, 0.5, 0.5, 0.9, 0.1]);
/// let h = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
/// let traj = Trajectory::new("robot-0", states, h, 0.1).unwrap();
/// let a = field.linear_system(&traj).unwrap();
/// let b = by_hand.linear_system(&traj).unwrap();
/// assert_eq!(a.n_rows(), 4); // 2 steps x 2 controlled dims
/// assert!((a.x() - b.x()).norm() < 1e-15);
/// ```
#[derive(Debug, Clone)]
pub struct PotentialField {
    dim: usize,
    controlled: Vec<usize>,
    features: Vec<FeatureRef>,
    scratch_len: usize,
    n_covariates: usize,
    /// `plan[j] = Some((a, b))` when feature `j` is the product of features
    /// `a, b < j` of this field (same `Arc`): evaluated from their cached
    /// values and gradients by the product rule instead of re-evaluating them.
    plan: Vec<Option<(usize, usize)>>,
}

/// Builder of a [`PotentialField`]: state dimension, controlled dimensions,
/// features.
#[derive(Debug, Clone)]
pub struct PotentialFieldBuilder {
    dim: usize,
    controlled: Option<Vec<usize>>,
    features: Vec<FeatureRef>,
}

impl PotentialFieldBuilder {
    /// Set the controlled dimensions (default: all `0..dim`).
    #[must_use]
    pub fn controlled(mut self, dims: impl IntoIterator<Item = usize>) -> Self {
        self.controlled = Some(dims.into_iter().collect());
        self
    }

    /// Add one feature.
    #[must_use]
    pub fn feature<F: Feature + 'static>(mut self, f: F) -> Self {
        self.features.push(f.into_ref());
        self
    }

    /// Add already type-erased features (for example from
    /// [`polynomial`](features::polynomial) or [`gaussian_grid`](features::gaussian_grid)).
    #[must_use]
    pub fn features(mut self, fs: impl IntoIterator<Item = FeatureRef>) -> Self {
        self.features.extend(fs);
        self
    }

    /// Validate and build: at least one feature; controlled dimensions
    /// non-empty, distinct and `< dim`; every feature valid for `dim`
    /// ([`Feature::validate`]). Errors are [`DpmmError::Config`] or
    /// [`DpmmError::Empty`].
    pub fn build(self) -> Result<PotentialField> {
        let dim = self.dim;
        if dim == 0 {
            return Err(DpmmError::Empty {
                what: "potential field: state dimension 0".into(),
            });
        }
        let controlled = self.controlled.unwrap_or_else(|| (0..dim).collect());
        if controlled.is_empty() {
            return Err(DpmmError::Empty {
                what: "potential field: no controlled dimensions".into(),
            });
        }
        for (k, &c) in controlled.iter().enumerate() {
            if c >= dim || controlled[..k].contains(&c) {
                return Err(DpmmError::Config(format!(
                    "potential field: controlled dimension {c} is out of range (state dimension {dim}) or repeated"
                )));
            }
        }
        if self.features.is_empty() {
            return Err(DpmmError::Empty {
                what: "potential field: no features".into(),
            });
        }
        for f in &self.features {
            f.validate(dim)?;
        }
        let scratch_len = self
            .features
            .iter()
            .map(|f| f.scratch_len(dim))
            .max()
            .unwrap_or(0);
        let n_covariates = self
            .features
            .iter()
            .map(|f| f.n_covariates())
            .max()
            .unwrap_or(0);
        let position = |f: &FeatureRef, before: usize| {
            self.features[..before]
                .iter()
                .position(|g| std::ptr::addr_eq(Arc::as_ptr(g), Arc::as_ptr(f)))
        };
        let plan = (0..self.features.len())
            .map(|j| {
                let (f, g) = self.features[j].factors()?;
                Some((position(f, j)?, position(g, j)?))
            })
            .collect();
        Ok(PotentialField {
            dim,
            controlled,
            features: self.features,
            scratch_len,
            n_covariates,
            plan,
        })
    }
}

/// Reusable buffers for evaluating features row by row without allocating.
struct Workspace {
    state: Vec<f64>,
    cov: Vec<f64>,
    /// Feature values, length `p`.
    values: Vec<f64>,
    /// Feature gradients w.r.t. the full state, feature-major (`p x d`).
    grads: Vec<f64>,
    scratch: Vec<f64>,
}

impl PotentialField {
    /// Start building a field over a `dim`-dimensional state.
    #[must_use]
    pub fn builder(dim: usize) -> PotentialFieldBuilder {
        PotentialFieldBuilder {
            dim,
            controlled: None,
            features: Vec::new(),
        }
    }

    /// A field over a `dim`-dimensional state, all dimensions controlled.
    pub fn new(dim: usize, features: Vec<FeatureRef>) -> Result<Self> {
        Self::builder(dim).features(features).build()
    }

    /// The paper's robot arena field (Section 5.1): 6-D state (robot `0..2`,
    /// object 1 `2..4`, object 2 `4..6`), robot dims controlled, holding
    /// indicator `h` in covariate column 0, the 12 features of
    /// [`features::robot_arena`] (order documented there).
    pub fn robot_arena(base: [f64; 2], a: f64) -> Result<Self> {
        Self::builder(6)
            .controlled(0..2)
            .features(features::robot_arena(base, a))
            .build()
    }

    /// The extended robot field of the paper's Table 2: the 12 features and
    /// their 78 pairwise products with squares, 90 in all (products after
    /// the 12, ordered as [`pairwise_products`], named `phi_i.phi_j` as in
    /// [`crate::sim::FeatureSet::names`]).
    pub fn robot_arena_extended(base: [f64; 2], a: f64) -> Result<Self> {
        let base_features = features::robot_arena(base, a);
        let products = pairwise_products(&base_features, true);
        let mut names = Vec::with_capacity(products.len());
        for i in 0..base_features.len() {
            for j in i..base_features.len() {
                names.push(format!(
                    "{}.{}",
                    base_features[i].name(),
                    base_features[j].name()
                ));
            }
        }
        let products = products
            .into_iter()
            .zip(names)
            .map(|(f, name)| f.labelled(name).into_ref());
        Self::builder(6)
            .controlled(0..2)
            .features(base_features)
            .features(products)
            .build()
    }

    /// State dimension `d`.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The controlled dimensions, in row order within a step.
    #[must_use]
    pub fn controlled(&self) -> &[usize] {
        &self.controlled
    }

    /// The features, in column order.
    #[must_use]
    pub fn features(&self) -> &[FeatureRef] {
        &self.features
    }

    /// Number of covariate columns the features read.
    #[must_use]
    pub fn n_covariates(&self) -> usize {
        self.n_covariates
    }

    fn workspace(&self) -> Workspace {
        Workspace {
            state: vec![0.0; self.dim],
            cov: vec![0.0; self.n_covariates],
            values: vec![0.0; self.features.len()],
            grads: vec![0.0; self.features.len() * self.dim],
            scratch: vec![0.0; self.scratch_len],
        }
    }

    /// Values and full-state gradients of every feature at one point into
    /// `ws.values` / `ws.grads`, no allocation. Products of features of this
    /// field use the cached factors (`plan`).
    fn eval_all(&self, state: &[f64], cov: &[f64], ws: &mut Workspace) {
        let d = self.dim;
        for (j, f) in self.features.iter().enumerate() {
            let (done, rest) = ws.grads.split_at_mut(j * d);
            let grad = &mut rest[..d];
            ws.values[j] = match self.plan[j] {
                Some((a, b)) => {
                    let (va, vb) = (ws.values[a], ws.values[b]);
                    let (ga, gb) = (&done[a * d..(a + 1) * d], &done[b * d..(b + 1) * d]);
                    for i in 0..d {
                        grad[i] = ga[i] * vb + va * gb[i];
                    }
                    va * vb
                }
                None => f.eval(state, cov, grad, &mut ws.scratch),
            };
        }
    }

    /// Check a single state, covariate row and optionally a coefficient vector.
    fn check_point(
        &self,
        state: &[f64],
        covariates: &[f64],
        beta: Option<&DVector<f64>>,
    ) -> Result<()> {
        let mismatch = |field: &str, expected, got| DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: field.into(),
            expected,
            got,
        };
        if state.len() != self.dim {
            return Err(mismatch("state", self.dim, state.len()));
        }
        if covariates.len() < self.n_covariates {
            return Err(mismatch("covariates", self.n_covariates, covariates.len()));
        }
        if let Some(b) = beta
            && b.len() != self.features.len()
        {
            return Err(mismatch("beta", self.features.len(), b.len()));
        }
        let bad = state
            .iter()
            .chain(covariates)
            .chain(beta.map(|b| b.as_slice()).unwrap_or(&[]))
            .find(|v| !v.is_finite());
        if let Some(&v) = bad {
            return Err(DpmmError::invalid(
                "state/covariates/beta",
                v,
                "must be finite",
            ));
        }
        Ok(())
    }

    /// Feature values `phi(x)` (length `p`) and the Jacobian restricted to the
    /// controlled dimensions, `J[k, j] = d phi_j / d x[c_k]` (`d_c x p`), at one point.
    pub fn evaluate(
        &self,
        state: &[f64],
        covariates: &[f64],
    ) -> Result<(DVector<f64>, DMatrix<f64>)> {
        self.check_point(state, covariates, None)?;
        let mut ws = self.workspace();
        self.eval_all(state, covariates, &mut ws);
        let d = self.dim;
        let values = DVector::from_column_slice(&ws.values);
        let jac = DMatrix::from_fn(self.controlled.len(), self.features.len(), |k, j| {
            ws.grads[j * d + self.controlled[k]]
        });
        Ok((values, jac))
    }

    /// The potential `V(x) = phi(x)' beta`.
    pub fn potential(&self, state: &[f64], covariates: &[f64], beta: &DVector<f64>) -> Result<f64> {
        self.check_point(state, covariates, Some(beta))?;
        let (values, _) = self.evaluate(state, covariates)?;
        Ok(values.dot(beta))
    }

    /// Velocity of the controlled dimensions under the field,
    /// `dx[C]/dt = -grad_{x[C]} V(x) = -J_phi(x)' beta` (paper Eq. 1),
    /// length `d_c`, ordered as [`PotentialField::controlled`].
    ///
    /// ```
    /// use dpmm_core::repr::{features::polynomial, PotentialField};
    /// use nalgebra::DVector;
    /// // V = x0^2 + x1^2 / 2: velocity (-2 x0, -x1)
    /// let field = PotentialField::new(2, polynomial(&[0, 1], 2)).unwrap();
    /// let beta = DVector::from_vec(vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.5]);
    /// let v = field.velocity(&[1.0, 2.0], &[], &beta).unwrap();
    /// assert_eq!(v.as_slice(), &[-2.0, -2.0]);
    /// ```
    pub fn velocity(
        &self,
        state: &[f64],
        covariates: &[f64],
        beta: &DVector<f64>,
    ) -> Result<DVector<f64>> {
        self.check_point(state, covariates, Some(beta))?;
        let mut ws = self.workspace();
        let mut v = DVector::zeros(self.controlled.len());
        self.velocity_into(state, covariates, beta, &mut ws, v.as_mut_slice());
        Ok(v)
    }

    fn velocity_into(
        &self,
        state: &[f64],
        cov: &[f64],
        beta: &DVector<f64>,
        ws: &mut Workspace,
        out: &mut [f64],
    ) {
        out.fill(0.0);
        self.eval_all(state, cov, ws);
        let d = self.dim;
        for (j, &b) in beta.iter().enumerate() {
            for (k, &c) in self.controlled.iter().enumerate() {
                out[k] -= b * ws.grads[j * d + c];
            }
        }
    }

    /// Euler integration of `dx[C]/dt = -J_phi(x)' beta` from `start` for
    /// `steps` steps of length `dt`, the uncontrolled dimensions held fixed
    /// and the covariates fixed at `covariates` (reconstruction, paper Fig. 7e;
    /// MATH.md section 7). Returns `(steps + 1) x d`, row 0 = `start`.
    /// [`DpmmError::Numerical`] if the state leaves the finite numbers.
    ///
    /// ```
    /// use dpmm_core::repr::{features::polynomial, PotentialField};
    /// use nalgebra::DVector;
    /// // V = x0^2 / 2: x decays by the factor (1 - dt) per step.
    /// let field = PotentialField::new(1, polynomial(&[0], 2)).unwrap();
    /// let beta = DVector::from_vec(vec![0.0, 0.0, 0.5]);
    /// let path = field.rollout(&[1.0], &[], &beta, 0.1, 3).unwrap();
    /// assert!((path[(3, 0)] - 0.9f64.powi(3)).abs() < 1e-12);
    /// ```
    pub fn rollout(
        &self,
        start: &[f64],
        covariates: &[f64],
        beta: &DVector<f64>,
        dt: f64,
        steps: usize,
    ) -> Result<DMatrix<f64>> {
        self.check_point(start, covariates, Some(beta))?;
        let fixed = covariates.to_vec();
        self.rollout_with(start, beta, dt, steps, |_, _, cov| {
            cov.copy_from_slice(&fixed[..cov.len()])
        })
    }

    /// As [`PotentialField::rollout`], with the covariates of step `s` written
    /// by `covariates(s, state, out)` (`out` has [`PotentialField::n_covariates`]
    /// entries; for example set `h` when the robot reaches an object).
    pub fn rollout_with<F>(
        &self,
        start: &[f64],
        beta: &DVector<f64>,
        dt: f64,
        steps: usize,
        mut covariates: F,
    ) -> Result<DMatrix<f64>>
    where
        F: FnMut(usize, &[f64], &mut [f64]),
    {
        crate::error::positive("rollout dt", dt)?;
        let mut ws = self.workspace();
        let mut cov = vec![0.0; self.n_covariates];
        // sizes first (the callback may index the state), then values
        self.check_point(start, &cov, Some(beta))?;
        covariates(0, start, &mut cov);
        self.check_point(start, &cov, Some(beta))?;
        let mut path = DMatrix::zeros(steps + 1, self.dim);
        let mut x = start.to_vec();
        let mut v = vec![0.0; self.controlled.len()];
        path.row_mut(0).copy_from_slice(&x);
        for s in 0..steps {
            if s > 0 {
                covariates(s, &x, &mut cov);
            }
            self.velocity_into(&x, &cov, beta, &mut ws, &mut v);
            for (k, &c) in self.controlled.iter().enumerate() {
                x[c] += dt * v[k];
            }
            if x.iter().any(|z| !z.is_finite()) {
                return Err(DpmmError::Numerical {
                    context: format!("potential field rollout at step {}", s + 1),
                });
            }
            path.row_mut(s + 1).copy_from_slice(&x);
        }
        Ok(path)
    }
}

impl Representation for PotentialField {
    fn n_features(&self) -> usize {
        self.features.len()
    }

    fn feature_names(&self) -> Vec<String> {
        self.features.iter().map(|f| f.name()).collect()
    }

    fn min_steps(&self) -> usize {
        2
    }

    fn linear_system(&self, trajectory: &Trajectory) -> Result<LinearSystem> {
        trajectory.check_for(self.dim, self.n_covariates, self.min_steps())?;
        let states = &trajectory.states;
        let covs = &trajectory.covariates;
        let steps = trajectory.n_steps() - 1;
        let dc = self.controlled.len();
        let p = self.features.len();
        let sq = trajectory.dt.sqrt();
        let mut y = DVector::zeros(steps * dc);
        let mut x = DMatrix::zeros(steps * dc, p);
        let mut ws = self.workspace();
        for t in 0..steps {
            for (i, s) in ws.state.iter_mut().enumerate() {
                *s = states[(t, i)];
            }
            for (i, c) in ws.cov.iter_mut().enumerate() {
                *c = covs[(t, i)];
            }
            for (k, &c) in self.controlled.iter().enumerate() {
                y[t * dc + k] = (states[(t + 1, c)] - states[(t, c)]) / sq;
            }
            let state = std::mem::take(&mut ws.state);
            let cov = std::mem::take(&mut ws.cov);
            self.eval_all(&state, &cov, &mut ws);
            ws.state = state;
            ws.cov = cov;
            let d = self.dim;
            for (j, f) in self.features.iter().enumerate() {
                let mut col = x.column_mut(j);
                for (k, &c) in self.controlled.iter().enumerate() {
                    let g = ws.grads[j * d + c];
                    if !g.is_finite() {
                        return Err(DpmmError::NonFinite {
                            trajectory: trajectory.name.clone(),
                            field: format!("gradient of feature {j} ({})", f.name()),
                            row: t,
                            value: g,
                        });
                    }
                    col[t * dc + k] = -sq * g;
                }
            }
        }
        LinearSystem::new(&trajectory.name, y, x)
    }
}
