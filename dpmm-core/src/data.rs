//! Linear systems, their sufficient statistics, and named datasets.
//!
//! A trajectory, once passed through a [`Representation`](crate::repr::Representation),
//! is a linear system `Y = X beta + noise` with `Y` of length `n` and `X` of
//! size `n x p` (MATH.md section 1). Every likelihood in the crate depends on
//! it only through [`SuffStats`] `(X'X, X'Y, Y'Y, n)` (MATH.md section 2), so
//! a cluster's statistics are sums of its members' and cost `O(p^2)` to
//! evaluate, whatever the trajectory length.

use crate::error::{DpmmError, Result};
use nalgebra::{DMatrix, DVector};

/// One trajectory as a linear system `Y = X beta + noise`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearSystem {
    y: DVector<f64>,
    x: DMatrix<f64>,
}

impl LinearSystem {
    /// Build a system, checking that `y.len() == x.nrows()`, that there is at
    /// least one row and one column, and that every value is finite.
    /// `name` is used only in error messages.
    ///
    /// ```
    /// use dpmm_core::data::LinearSystem;
    /// use nalgebra::{DMatrix, DVector};
    /// let s = LinearSystem::new("t0", DVector::from_vec(vec![1.0, 2.0]),
    ///                           DMatrix::from_row_slice(2, 1, &[1.0, 2.0])).unwrap();
    /// assert_eq!(s.n_rows(), 2);
    /// ```
    pub fn new(name: &str, y: DVector<f64>, x: DMatrix<f64>) -> Result<Self> {
        if y.is_empty() {
            return Err(DpmmError::Empty {
                what: format!("trajectory {name}: no rows"),
            });
        }
        if x.ncols() == 0 {
            return Err(DpmmError::Empty {
                what: format!("trajectory {name}: no features"),
            });
        }
        if x.nrows() != y.len() {
            return Err(DpmmError::DimensionMismatch {
                trajectory: name.to_string(),
                field: "x rows".into(),
                expected: y.len(),
                got: x.nrows(),
            });
        }
        if let Some((row, &value)) = y.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(DpmmError::NonFinite {
                trajectory: name.to_string(),
                field: "y".into(),
                row,
                value,
            });
        }
        for row in 0..x.nrows() {
            for col in 0..x.ncols() {
                let value = x[(row, col)];
                if !value.is_finite() {
                    return Err(DpmmError::NonFinite {
                        trajectory: name.to_string(),
                        field: format!("x column {col}"),
                        row,
                        value,
                    });
                }
            }
        }
        Ok(Self { y, x })
    }

    /// The response vector `Y` (length `n`).
    #[must_use]
    pub fn y(&self) -> &DVector<f64> {
        &self.y
    }

    /// The design matrix `X` (`n x p`).
    #[must_use]
    pub fn x(&self) -> &DMatrix<f64> {
        &self.x
    }

    /// Number of rows `n`.
    #[must_use]
    pub fn n_rows(&self) -> usize {
        self.y.len()
    }

    /// Number of features `p`.
    #[must_use]
    pub fn n_features(&self) -> usize {
        self.x.ncols()
    }

    /// The sufficient statistics of this system.
    #[must_use]
    pub fn suff_stats(&self) -> SuffStats {
        SuffStats {
            xtx: self.x.tr_mul(&self.x),
            xty: self.x.tr_mul(&self.y),
            yty: self.y.dot(&self.y),
            n: self.y.len(),
        }
    }

    /// Gaussian log-likelihood `log N(Y | X beta, sigma2 I)` from the raw rows,
    /// `O(n p)`. Used to check [`SuffStats::ln_likelihood`]; samplers use that.
    #[must_use]
    pub fn ln_likelihood_rows(&self, beta: &DVector<f64>, sigma2: f64) -> f64 {
        let resid = &self.y - &self.x * beta;
        let n = self.y.len() as f64;
        -0.5 * n * (2.0 * std::f64::consts::PI * sigma2).ln()
            - resid.norm_squared() / (2.0 * sigma2)
    }
}

/// Sufficient statistics `(X'X, X'Y, Y'Y, n)` of one or more linear systems.
///
/// Statistics of a cluster are sums of its members' ([`SuffStats::add`],
/// [`SuffStats::subtract`]); all likelihoods below cost `O(p^2)`.
#[derive(Debug, Clone, PartialEq)]
pub struct SuffStats {
    /// `X'X` (`p x p`, symmetric).
    pub xtx: DMatrix<f64>,
    /// `X'Y` (length `p`).
    pub xty: DVector<f64>,
    /// `Y'Y`.
    pub yty: f64,
    /// Number of rows `n`.
    pub n: usize,
}

impl SuffStats {
    /// Statistics of no data, for `p` features.
    ///
    /// ```
    /// let s = dpmm_core::data::SuffStats::zeros(3);
    /// assert_eq!(s.n, 0);
    /// assert_eq!(s.p(), 3);
    /// ```
    #[must_use]
    pub fn zeros(p: usize) -> Self {
        Self {
            xtx: DMatrix::zeros(p, p),
            xty: DVector::zeros(p),
            yty: 0.0,
            n: 0,
        }
    }

    /// Number of features `p`.
    #[must_use]
    pub fn p(&self) -> usize {
        self.xty.len()
    }

    /// Whether these are the statistics of no data.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Add another system's statistics in place (no allocation).
    pub fn add(&mut self, other: &SuffStats) {
        self.xtx += &other.xtx;
        self.xty += &other.xty;
        self.yty += other.yty;
        self.n += other.n;
    }

    /// [`SuffStats::add`] of the lower triangle of `X'X` only (with `X'Y`,
    /// `Y'Y` and `n`): half the memory traffic. Follow a run of these with
    /// [`SuffStats::mirror_lower`]; the result equals a run of
    /// [`SuffStats::add`] bit for bit when every `X'X` added is exactly
    /// symmetric.
    pub(crate) fn add_lower(&mut self, other: &SuffStats) {
        let p = self.p();
        let (dst, src) = (self.xtx.as_mut_slice(), other.xtx.as_slice());
        for j in 0..p {
            let col = j * p + j..(j + 1) * p;
            for (d, &v) in dst[col.clone()].iter_mut().zip(&src[col]) {
                *d += v;
            }
        }
        self.xty += &other.xty;
        self.yty += other.yty;
        self.n += other.n;
    }

    /// Copy the lower triangle of `X'X` onto the upper one.
    pub(crate) fn mirror_lower(&mut self) {
        let p = self.p();
        for j in 0..p {
            for r in j + 1..p {
                self.xtx[(j, r)] = self.xtx[(r, j)];
            }
        }
    }

    /// Whether `X'X` is exactly (bitwise) symmetric.
    pub(crate) fn is_exactly_symmetric(&self) -> bool {
        let p = self.p();
        (0..p).all(|j| (j + 1..p).all(|r| self.xtx[(j, r)].to_bits() == self.xtx[(r, j)].to_bits()))
    }

    /// Remove another system's statistics in place (no allocation). When the
    /// result holds no rows it is reset to exact zeros, so round-off does not
    /// accumulate in an emptied cluster.
    pub fn subtract(&mut self, other: &SuffStats) {
        debug_assert!(self.n >= other.n, "subtracting more rows than present");
        self.n -= other.n;
        if self.n == 0 {
            self.xtx.fill(0.0);
            self.xty.fill(0.0);
            self.yty = 0.0;
        } else {
            self.xtx -= &other.xtx;
            self.xty -= &other.xty;
            self.yty -= other.yty;
        }
    }

    /// Residual sum of squares `||Y - X beta||^2 = Y'Y - 2 beta'X'Y + beta'X'X beta`,
    /// clamped at zero against round-off. `O(p^2)`, no allocation.
    #[must_use]
    pub fn rss(&self, beta: &DVector<f64>) -> f64 {
        // (X'X beta)_j = sum_k X'X_jk beta_k, k ascending, for a block of
        // rows j at a time: contiguous column reads (X'X is column-major)
        const ROWS: usize = 64;
        let p = self.p();
        let a = self.xtx.as_slice();
        let b = beta.as_slice();
        let mut quad = 0.0;
        let mut row = [0.0f64; ROWS];
        for j0 in (0..p).step_by(ROWS) {
            let w = ROWS.min(p - j0);
            let row = &mut row[..w];
            row.fill(0.0);
            for (k, &bk) in b.iter().enumerate().take(p) {
                for (r, &x) in row.iter_mut().zip(&a[k * p + j0..k * p + j0 + w]) {
                    *r += x * bk;
                }
            }
            for (&bj, &r) in b[j0..j0 + w].iter().zip(row.iter()) {
                quad += bj * r;
            }
        }
        (self.yty - 2.0 * beta.dot(&self.xty) + quad).max(0.0)
    }

    /// Gaussian log-likelihood `log N(Y | X beta, sigma2 I)` (MATH.md section 2),
    /// `-n/2 log(2 pi sigma2) - RSS(beta) / (2 sigma2)`. `O(p^2)`.
    ///
    /// ```
    /// use dpmm_core::data::LinearSystem;
    /// use nalgebra::{DMatrix, DVector};
    /// let s = LinearSystem::new("t", DVector::from_vec(vec![1.0, 0.5, -0.2]),
    ///     DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.3, 1.0, -1.0, 2.0])).unwrap();
    /// let beta = DVector::from_vec(vec![0.4, -0.1]);
    /// let a = s.suff_stats().ln_likelihood(&beta, 0.7);
    /// let b = s.ln_likelihood_rows(&beta, 0.7);
    /// assert!((a - b).abs() < 1e-12);
    /// ```
    #[must_use]
    pub fn ln_likelihood(&self, beta: &DVector<f64>, sigma2: f64) -> f64 {
        let n = self.n as f64;
        -0.5 * n * (2.0 * std::f64::consts::PI * sigma2).ln() - self.rss(beta) / (2.0 * sigma2)
    }
}

/// A set of named trajectories as linear systems, with their statistics
/// computed once.
#[derive(Debug, Clone)]
pub struct Dataset {
    names: Vec<String>,
    systems: Vec<LinearSystem>,
    stats: Vec<SuffStats>,
}

impl Dataset {
    /// Build a dataset. Checks that it is not empty, that names are unique,
    /// and that every system has the same number of features.
    ///
    /// ```
    /// use dpmm_core::data::{Dataset, LinearSystem};
    /// use nalgebra::{DMatrix, DVector};
    /// let s = LinearSystem::new("a", DVector::from_vec(vec![1.0]),
    ///                           DMatrix::from_row_slice(1, 1, &[1.0])).unwrap();
    /// let d = Dataset::new(vec![("a".to_string(), s)]).unwrap();
    /// assert_eq!(d.len(), 1);
    /// ```
    pub fn new(items: Vec<(String, LinearSystem)>) -> Result<Self> {
        if items.is_empty() {
            return Err(DpmmError::Empty {
                what: "dataset has no trajectories".into(),
            });
        }
        let p = items[0].1.n_features();
        let mut seen = std::collections::HashSet::new();
        for (name, sys) in &items {
            if !seen.insert(name.clone()) {
                return Err(DpmmError::Config(format!(
                    "duplicate trajectory name {name:?}"
                )));
            }
            if sys.n_features() != p {
                return Err(DpmmError::DimensionMismatch {
                    trajectory: name.clone(),
                    field: "features".into(),
                    expected: p,
                    got: sys.n_features(),
                });
            }
        }
        // Each trajectory's statistics depend on it alone: built in parallel
        // on the ambient rayon pool, identical for any number of threads.
        let stats = {
            use rayon::prelude::*;
            items.par_iter().map(|(_, s)| s.suff_stats()).collect()
        };
        let (names, systems) = items.into_iter().unzip();
        Ok(Self {
            names,
            systems,
            stats,
        })
    }

    /// Build a dataset from unnamed systems; names are `"0"`, `"1"`, ...
    pub fn from_systems(systems: Vec<LinearSystem>) -> Result<Self> {
        Self::new(
            systems
                .into_iter()
                .enumerate()
                .map(|(i, s)| (i.to_string(), s))
                .collect(),
        )
    }

    /// Number of trajectories `m`.
    #[must_use]
    pub fn len(&self) -> usize {
        self.systems.len()
    }

    /// Always false: a dataset is never empty.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.systems.is_empty()
    }

    /// Number of features `p`.
    #[must_use]
    pub fn n_features(&self) -> usize {
        self.systems[0].n_features()
    }

    /// Total number of rows `N = sum_i n_i`.
    #[must_use]
    pub fn total_rows(&self) -> usize {
        self.stats.iter().map(|s| s.n).sum()
    }

    /// Trajectory names, in order.
    #[must_use]
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The linear systems, in order.
    #[must_use]
    pub fn systems(&self) -> &[LinearSystem] {
        &self.systems
    }

    /// Per-trajectory sufficient statistics, in order.
    #[must_use]
    pub fn stats(&self) -> &[SuffStats] {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn system(name: &str, rows: &[(f64, f64, f64)]) -> LinearSystem {
        let y = DVector::from_iterator(rows.len(), rows.iter().map(|r| r.0));
        let x = DMatrix::from_row_iterator(rows.len(), 2, rows.iter().flat_map(|r| [r.1, r.2]));
        LinearSystem::new(name, y, x).unwrap()
    }

    #[test]
    fn add_then_subtract_is_identity_and_sums_match_stacking() {
        let a = system("a", &[(1.0, 0.5, -1.0), (0.2, 1.0, 2.0)]);
        let b = system("b", &[(-0.3, 0.1, 0.4)]);
        let stacked = system("ab", &[(1.0, 0.5, -1.0), (0.2, 1.0, 2.0), (-0.3, 0.1, 0.4)]);
        let mut s = a.suff_stats();
        s.add(&b.suff_stats());
        let t = stacked.suff_stats();
        assert!((s.xtx.clone() - t.xtx).norm() < 1e-12);
        assert!((s.yty - t.yty).abs() < 1e-12);
        s.subtract(&b.suff_stats());
        assert!((&s.xtx - a.suff_stats().xtx).norm() < 1e-12);
        s.subtract(&a.suff_stats());
        assert_eq!(s, SuffStats::zeros(2));
    }

    #[test]
    fn errors_name_the_trajectory_and_field() {
        let y = DVector::from_vec(vec![1.0, f64::NAN]);
        let x = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
        let e = LinearSystem::new("walk-7", y, x).unwrap_err();
        assert!(e.to_string().contains("walk-7") && e.to_string().contains("row 1"));
        let y = DVector::from_vec(vec![1.0]);
        let x = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
        assert!(matches!(
            LinearSystem::new("t", y, x),
            Err(DpmmError::DimensionMismatch { .. })
        ));
        assert!(matches!(Dataset::new(vec![]), Err(DpmmError::Empty { .. })));
    }
}
