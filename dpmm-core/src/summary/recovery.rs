//! Coefficient summaries: test RMSE (MATH.md section 7), per-cluster
//! posterior mean coefficients aligned through a point clustering, and their
//! recovery of known coefficients (paper Tables 1-2) with an optimal matching
//! of recovered to true classes (Hungarian algorithm).

use crate::data::{LinearSystem, SuffStats};
use crate::error::{DpmmError, Result};
use crate::model::Draw;
use nalgebra::{DMatrix, DVector};

fn check_p(what: &str, p: usize, beta: &DVector<f64>) -> Result<()> {
    if beta.len() == p {
        Ok(())
    } else {
        Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: what.into(),
            expected: p,
            got: beta.len(),
        })
    }
}

/// Test RMSE from sufficient statistics: for each test system `i`,
/// `min_k sqrt(||Y_i - X_i beta_k||^2 / n_i)`, averaged over systems
/// (MATH.md section 7; paper Figs. 5-6, Tables 1-2).
///
/// ```
/// use dpmm_core::data::LinearSystem;
/// use dpmm_core::summary::test_rmse;
/// use nalgebra::{DMatrix, DVector};
/// let s = LinearSystem::new("t", DVector::from_vec(vec![1.0, 3.0]),
///                           DMatrix::from_row_slice(2, 1, &[1.0, 1.0])).unwrap();
/// // beta = 2 leaves residuals (-1, 1): RMSE 1; beta = 0 gives sqrt(5).
/// let betas = [DVector::from_vec(vec![0.0]), DVector::from_vec(vec![2.0])];
/// let r = test_rmse(&[s.suff_stats()], &betas).unwrap();
/// assert!((r - 1.0).abs() < 1e-12);
/// ```
pub fn test_rmse(test: &[SuffStats], betas: &[DVector<f64>]) -> Result<f64> {
    if test.is_empty() || betas.is_empty() {
        return Err(DpmmError::Empty {
            what: "test RMSE needs test systems and at least one coefficient vector".into(),
        });
    }
    let mut total = 0.0;
    for (i, s) in test.iter().enumerate() {
        if s.n == 0 {
            return Err(DpmmError::Empty {
                what: format!("test system {i} has no rows"),
            });
        }
        let mut best = f64::INFINITY;
        for b in betas {
            check_p("coefficients", s.p(), b)?;
            best = best.min((s.rss(b) / s.n as f64).sqrt());
        }
        total += best;
    }
    Ok(total / test.len() as f64)
}

/// [`test_rmse`] from the raw rows (`O(n p)` per pair; exact residuals
/// without the cancellation of `Y'Y - 2 b'X'Y + b'X'X b`).
pub fn test_rmse_rows(test: &[LinearSystem], betas: &[DVector<f64>]) -> Result<f64> {
    if test.is_empty() || betas.is_empty() {
        return Err(DpmmError::Empty {
            what: "test RMSE needs test systems and at least one coefficient vector".into(),
        });
    }
    let mut total = 0.0;
    for s in test {
        let mut best = f64::INFINITY;
        for b in betas {
            check_p("coefficients", s.n_features(), b)?;
            let r = s.y() - s.x() * b;
            best = best.min((r.norm_squared() / s.n_rows() as f64).sqrt());
        }
        total += best;
    }
    Ok(total / test.len() as f64)
}

/// Posterior mean coefficients of each cluster of a point clustering: for
/// point cluster `g`, the average of `beta_{c_i^(s)}` over its members `i`
/// and the draws `s`. This aligns label-switched draws through the point
/// clustering (a draw's labels need not match across draws). Returns one
/// vector per point-cluster label `0..K` (labels of `point` must be `0..K`,
/// as [`super::dahl`] returns them).
pub fn cluster_coefficients(draws: &[Draw], point: &[usize]) -> Result<Vec<DVector<f64>>> {
    let k = super::n_clusters(point);
    if draws.is_empty() || k == 0 {
        return Err(DpmmError::Empty {
            what: "cluster coefficients need draws and a point clustering".into(),
        });
    }
    if point.iter().any(|&g| g >= k) {
        return Err(DpmmError::Config(
            "point clustering labels must be 0..K (canonical)".into(),
        ));
    }
    let p = draws[0].coefficients.first().map_or(0, DVector::len);
    let mut sums = vec![DVector::zeros(p); k];
    let mut counts = vec![0usize; k];
    for (s, d) in draws.iter().enumerate() {
        let labels = d.assignments.as_ref().ok_or_else(|| {
            DpmmError::Config(format!("draw {s} has no assignments (not a mixture)"))
        })?;
        if labels.len() != point.len() {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: format!("assignments of draw {s}"),
                expected: point.len(),
                got: labels.len(),
            });
        }
        for (i, (&c, &g)) in labels.iter().zip(point).enumerate() {
            let beta = d.coefficients.get(c).ok_or_else(|| {
                DpmmError::Config(format!(
                    "draw {s}: trajectory {i} has label {c} but only {} coefficient vectors",
                    d.coefficients.len()
                ))
            })?;
            check_p(&format!("coefficients of draw {s}"), p, beta)?;
            sums[g] += beta;
            counts[g] += 1;
        }
    }
    Ok(sums
        .into_iter()
        .zip(counts)
        .map(|(s, c)| s / c as f64)
        .collect())
}

/// Optimal assignment (Hungarian / Kuhn-Munkres algorithm, `O(r^2 c)`,
/// shortest augmenting paths with potentials): the injective map of rows to
/// columns minimising the total `cost`. Needs `rows <= cols`; returns the
/// column of each row. Costs must be finite.
///
/// ```
/// use nalgebra::DMatrix;
/// let cost = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 3.0, 2.0, 0.0, 5.0, 3.0, 2.0, 2.0]);
/// assert_eq!(dpmm_core::summary::hungarian(&cost).unwrap(), vec![1, 0, 2]);
/// ```
pub fn hungarian(cost: &DMatrix<f64>) -> Result<Vec<usize>> {
    let (n, m) = cost.shape();
    if n > m {
        return Err(DpmmError::Config(format!(
            "assignment needs rows <= columns, got {n} x {m}"
        )));
    }
    if let Some(v) = cost.iter().find(|v| !v.is_finite()) {
        return Err(DpmmError::invalid("assignment cost", *v, "must be finite"));
    }
    // 1-based arrays with a virtual column 0 (e-maxx formulation).
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; m + 1];
    let mut way = vec![0usize; m + 1];
    let mut row_of = vec![0usize; m + 1];
    for i in 1..=n {
        row_of[0] = i;
        let mut j0 = 0;
        let mut minv = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = row_of[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=m {
                if !used[j] {
                    let cur = cost[(i0 - 1, j - 1)] - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[row_of[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if row_of[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            row_of[j0] = row_of[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut col_of_row = vec![0usize; n];
    for j in 1..=m {
        if row_of[j] > 0 {
            col_of_row[row_of[j] - 1] = j - 1;
        }
    }
    Ok(col_of_row)
}

/// Pearson correlation of two vectors (`None` when either is constant).
#[must_use]
pub fn correlation(a: &DVector<f64>, b: &DVector<f64>) -> Option<f64> {
    if a.len() != b.len() || a.len() < 2 {
        return None;
    }
    let (ma, mb) = (a.mean(), b.mean());
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b.iter()) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

/// How well one true class's coefficients were recovered (paper Tables 1-2).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ClassRecovery {
    /// Index of the true class.
    pub true_class: usize,
    /// The recovered cluster matched to it (`None` when there are fewer
    /// recovered clusters than true classes and this one got none).
    pub recovered: Option<usize>,
    /// `||beta_true||_1`.
    pub true_l1: f64,
    /// `||beta_recovered||_1` (NaN-free: `None` when unmatched).
    pub l1: Option<f64>,
    /// `corr(beta_true, beta_recovered)` (`None` when unmatched or constant).
    pub correlation: Option<f64>,
}

/// Match recovered clusters to true classes and report L1 norms and
/// correlations (paper Tables 1-2).
///
/// The matching maximises the total correlation (minimises the sum of
/// `1 - corr`; a constant vector counts as correlation 0) with the
/// Hungarian algorithm, so each recovered cluster serves at most one class.
/// Use [`match_by_overlap`] instead when true labels of the trajectories are
/// known and a point clustering is at hand.
pub fn coefficient_recovery(
    recovered: &[DVector<f64>],
    truth: &[DVector<f64>],
) -> Result<Vec<ClassRecovery>> {
    if truth.is_empty() {
        return Err(DpmmError::Empty {
            what: "no true coefficient vectors".into(),
        });
    }
    let p = truth[0].len();
    for b in recovered.iter().chain(truth) {
        check_p("coefficients", p, b)?;
    }
    let mut cost = DMatrix::zeros(truth.len(), recovered.len());
    for (t, bt) in truth.iter().enumerate() {
        for (r, br) in recovered.iter().enumerate() {
            cost[(t, r)] = 1.0 - correlation(bt, br).unwrap_or(0.0);
        }
    }
    let matching = match_rows(&cost)?;
    Ok(report(recovered, truth, &matching))
}

/// Like [`coefficient_recovery`], but matching each true class to the point
/// cluster that shares most trajectories with it (maximum total overlap,
/// Hungarian algorithm on the contingency table of `point` against `labels`).
/// `point` labels must be `0..recovered.len()`; `labels` must be
/// `0..truth.len()`.
pub fn match_by_overlap(
    recovered: &[DVector<f64>],
    truth: &[DVector<f64>],
    point: &[usize],
    labels: &[usize],
) -> Result<Vec<ClassRecovery>> {
    if point.len() != labels.len() {
        return Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: "true labels".into(),
            expected: point.len(),
            got: labels.len(),
        });
    }
    if truth.is_empty() {
        return Err(DpmmError::Empty {
            what: "no true coefficient vectors".into(),
        });
    }
    let mut overlap = DMatrix::zeros(truth.len(), recovered.len());
    for (i, (&g, &t)) in point.iter().zip(labels).enumerate() {
        if g >= recovered.len() || t >= truth.len() {
            return Err(DpmmError::Config(format!(
                "trajectory {i}: label out of range (point {g}, true {t})"
            )));
        }
        overlap[(t, g)] -= 1.0;
    }
    let matching = match_rows(&overlap)?;
    Ok(report(recovered, truth, &matching))
}

/// Hungarian matching of rows to columns that also works with fewer columns
/// than rows (then some rows stay unmatched).
fn match_rows(cost: &DMatrix<f64>) -> Result<Vec<Option<usize>>> {
    let (n, m) = cost.shape();
    if m == 0 {
        return Ok(vec![None; n]);
    }
    if n <= m {
        Ok(hungarian(cost)?.into_iter().map(Some).collect())
    } else {
        let cols = hungarian(&cost.transpose())?;
        let mut out = vec![None; n];
        for (c, r) in cols.into_iter().enumerate() {
            out[r] = Some(c);
        }
        Ok(out)
    }
}

fn report(
    recovered: &[DVector<f64>],
    truth: &[DVector<f64>],
    matching: &[Option<usize>],
) -> Vec<ClassRecovery> {
    truth
        .iter()
        .zip(matching)
        .enumerate()
        .map(|(t, (bt, m))| ClassRecovery {
            true_class: t,
            recovered: *m,
            true_l1: bt.lp_norm(1),
            l1: m.map(|r| recovered[r].lp_norm(1)),
            correlation: m.and_then(|r| correlation(bt, &recovered[r])),
        })
        .collect()
}
