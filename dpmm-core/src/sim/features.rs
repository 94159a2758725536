//! The robot arena's feature library (paper Section 5.1), private to the
//! simulator until `repr::PotentialField` is used for it.
//!
//! For the robot position `p` and a location `p_o` the paper uses
//! `phi_o = { exp(-a ||p - p_o||^2), ||p - p_o|| }`, gated by the holding
//! indicator `h` and by `1 - h`, for `o` in `{base, object 1, object 2}`:
//! 12 features, ordered
//!
//! ```text
//! j = 4 o + 0: exp(-a d_o^2) h      j = 4 o + 1: d_o h
//! j = 4 o + 2: exp(-a d_o^2) (1-h)  j = 4 o + 3: d_o (1-h)
//! ```
//!
//! with `o = 0` the base (a fixed point), `o = 1, 2` the objects (state
//! columns 2-3 and 4-5). The extended set of Table 2 appends the 78 products
//! `phi_i phi_j`, `i <= j`, in lexicographic order (90 features). Only the
//! gradient with respect to the robot position (state columns 0-1, the
//! controlled dimensions) enters the linear system; the objects are not
//! driven by the controller.

use crate::data::LinearSystem;
use crate::error::{DpmmError, Result};
use crate::repr::Trajectory;
use nalgebra::{DMatrix, DVector};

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

    /// Human-readable feature names, length [`FeatureSet::len`].
    #[must_use]
    pub fn names(self) -> Vec<String> {
        let places = ["base", "obj1", "obj2"];
        let mut base = Vec::with_capacity(N_BASE);
        for place in places {
            base.push(format!("bump({place})*h"));
            base.push(format!("dist({place})*h"));
            base.push(format!("bump({place})*(1-h)"));
            base.push(format!("dist({place})*(1-h)"));
        }
        if self == FeatureSet::Base12 {
            return base;
        }
        let mut all = base.clone();
        for i in 0..N_BASE {
            for j in i..N_BASE {
                all.push(format!("{}.{}", base[i], base[j]));
            }
        }
        all
    }
}

/// Values and robot-position gradients of the 12 base features at one state.
///
/// `state` is the 6-D state `(p, o1, o2)`, `h` the holding indicator, `base`
/// the base location and `a` the bump rate. `grad[j] = d phi_j / d p`.
/// The gradient of a distance at zero distance is taken as zero (its
/// subgradient of least norm).
pub fn base_features(
    state: &[f64; 6],
    h: f64,
    base: [f64; 2],
    a: f64,
    value: &mut [f64; N_BASE],
    grad: &mut [[f64; 2]; N_BASE],
) {
    let places = [base, [state[2], state[3]], [state[4], state[5]]];
    for (o, q) in places.iter().enumerate() {
        let r = [state[0] - q[0], state[1] - q[1]];
        let d2 = r[0] * r[0] + r[1] * r[1];
        let d = d2.sqrt();
        let e = (-a * d2).exp();
        let ge = [-2.0 * a * r[0] * e, -2.0 * a * r[1] * e];
        let gd = if d > 1e-12 {
            [r[0] / d, r[1] / d]
        } else {
            [0.0, 0.0]
        };
        for (k, (gate, v, g)) in [(h, e, ge), (h, d, gd), (1.0 - h, e, ge), (1.0 - h, d, gd)]
            .into_iter()
            .enumerate()
        {
            value[4 * o + k] = gate * v;
            grad[4 * o + k] = [gate * g[0], gate * g[1]];
        }
    }
}

/// Gradient (robot dims) of every feature of `set` at one state, written into
/// `out` (`p x 2`, row `j` = `d phi_j / d p`). Product rule for products.
pub fn gradients(
    set: FeatureSet,
    state: &[f64; 6],
    h: f64,
    base: [f64; 2],
    a: f64,
    out: &mut [[f64; 2]],
) {
    let mut value = [0.0; N_BASE];
    let mut grad = [[0.0; 2]; N_BASE];
    base_features(state, h, base, a, &mut value, &mut grad);
    out[..N_BASE].copy_from_slice(&grad);
    if set == FeatureSet::Extended90 {
        let mut k = N_BASE;
        for i in 0..N_BASE {
            for j in i..N_BASE {
                for dim in 0..2 {
                    out[k][dim] = value[i] * grad[j][dim] + value[j] * grad[i][dim];
                }
                k += 1;
            }
        }
    }
}

/// Values of every feature of `set` at one state (used to test the gradients
/// against finite differences and to evaluate potentials).
pub fn values(set: FeatureSet, state: &[f64; 6], h: f64, base: [f64; 2], a: f64) -> Vec<f64> {
    let mut value = [0.0; N_BASE];
    let mut grad = [[0.0; 2]; N_BASE];
    base_features(state, h, base, a, &mut value, &mut grad);
    let mut out = value.to_vec();
    if set == FeatureSet::Extended90 {
        for i in 0..N_BASE {
            for j in i..N_BASE {
                out.push(value[i] * value[j]);
            }
        }
    }
    out
}

/// The linear system of paper Eq. 2 for one arena trajectory:
/// for every transition `t -> t+1` two rows (robot `u`, `v`),
/// `y = (p(t+dt) - p(t)) / sqrt(dt)` and `X = -sqrt(dt) d phi / d p (x_t, h_t)`
/// (MATH.md section 1, restricted to the controlled dimensions).
///
/// The trajectory needs 6 state columns, a covariate column `h` and at least
/// two steps; errors name the trajectory.
pub fn linear_system(
    trajectory: &Trajectory,
    set: FeatureSet,
    base: [f64; 2],
    a: f64,
) -> Result<LinearSystem> {
    let name = &trajectory.name;
    let states = &trajectory.states;
    if states.ncols() != 6 {
        return Err(DpmmError::DimensionMismatch {
            trajectory: name.clone(),
            field: "state columns".into(),
            expected: 6,
            got: states.ncols(),
        });
    }
    if trajectory.covariates.ncols() != 1 || trajectory.covariates.nrows() != states.nrows() {
        return Err(DpmmError::DimensionMismatch {
            trajectory: name.clone(),
            field: "covariate h (columns)".into(),
            expected: 1,
            got: trajectory.covariates.ncols(),
        });
    }
    if states.nrows() < 2 {
        return Err(DpmmError::TooShort {
            trajectory: name.clone(),
            needed: 2,
            got: states.nrows(),
        });
    }
    let dt = crate::error::positive("dt", trajectory.dt)?;
    let steps = states.nrows() - 1;
    let p = set.len();
    let sq = dt.sqrt();
    let mut y = DVector::zeros(2 * steps);
    let mut x = DMatrix::zeros(2 * steps, p);
    let mut g = vec![[0.0; 2]; p];
    for t in 0..steps {
        let mut s = [0.0; 6];
        for (c, v) in s.iter_mut().enumerate() {
            *v = states[(t, c)];
        }
        let h = trajectory.covariates[(t, 0)];
        gradients(set, &s, h, base, a, &mut g);
        for dim in 0..2 {
            y[2 * t + dim] = (states[(t + 1, dim)] - states[(t, dim)]) / sq;
            for (j, gj) in g.iter().enumerate() {
                x[(2 * t + dim, j)] = -sq * gj[dim];
            }
        }
    }
    LinearSystem::new(name, y, x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradients_match_central_differences() {
        let base = [5.0, 5.0];
        let a = 0.5;
        let eps = 1e-6;
        for (state, h) in [
            ([3.0, 4.0, 4.2, 3.1, 6.0, 6.5], 0.0),
            ([5.5, 5.2, 4.2, 3.1, 5.9, 5.0], 1.0),
        ] {
            for set in [FeatureSet::Base12, FeatureSet::Extended90] {
                let mut g = vec![[0.0; 2]; set.len()];
                gradients(set, &state, h, base, a, &mut g);
                for dim in 0..2 {
                    let mut up = state;
                    up[dim] += eps;
                    let mut dn = state;
                    dn[dim] -= eps;
                    let vu = values(set, &up, h, base, a);
                    let vd = values(set, &dn, h, base, a);
                    for j in 0..set.len() {
                        let fd = (vu[j] - vd[j]) / (2.0 * eps);
                        assert!((fd - g[j][dim]).abs() < 1e-6, "feature {j} dim {dim}");
                    }
                }
            }
        }
        assert_eq!(FeatureSet::Extended90.names().len(), 90);
    }
}
