//! Partition summaries: co-clustering matrix, posterior of K, point
//! clusterings (Dahl 2006; Binder and variation-of-information losses), and
//! agreement between clusterings (adjusted Rand index, VI).
//!
//! A *clustering* is a slice of labels, one per trajectory; labels are
//! arbitrary `usize` values (only equality matters).

use crate::error::{DpmmError, Result};
use nalgebra::DMatrix;
use std::collections::{BTreeMap, HashMap};

fn check(draws: &[Vec<usize>]) -> Result<usize> {
    let first = draws.first().ok_or_else(|| DpmmError::Empty {
        what: "no clustering draws".into(),
    })?;
    let n = first.len();
    if n == 0 {
        return Err(DpmmError::Empty {
            what: "clustering draws label no trajectory".into(),
        });
    }
    for (s, d) in draws.iter().enumerate() {
        if d.len() != n {
            return Err(DpmmError::DimensionMismatch {
                trajectory: "-".into(),
                field: format!("labels of draw {s}"),
                expected: n,
                got: d.len(),
            });
        }
    }
    Ok(n)
}

/// Relabel to `0..K` in order of first appearance (the canonical form:
/// two labellings are the same partition iff their canonical forms are equal).
///
/// ```
/// assert_eq!(dpmm_core::summary::canonical(&[7, 3, 7, 9]), vec![0, 1, 0, 2]);
/// ```
#[must_use]
pub fn canonical(labels: &[usize]) -> Vec<usize> {
    let mut map = HashMap::new();
    labels
        .iter()
        .map(|l| {
            let next = map.len();
            *map.entry(*l).or_insert(next)
        })
        .collect()
}

/// Co-clustering (correspondence) matrix `P_ij` = share of draws with
/// `c_i = c_j` (MATH.md section 7; paper Figs. 3-6). `O(S n^2)`.
///
/// ```
/// let p = dpmm_core::summary::coclustering(&[vec![0, 0, 1], vec![0, 1, 1]]).unwrap();
/// assert_eq!(p[(0, 1)], 0.5);
/// assert_eq!(p[(0, 2)], 0.0);
/// assert_eq!(p[(2, 2)], 1.0);
/// ```
pub fn coclustering(draws: &[Vec<usize>]) -> Result<DMatrix<f64>> {
    let n = check(draws)?;
    let mut p = DMatrix::zeros(n, n);
    for d in draws {
        for j in 0..n {
            for i in j..n {
                if d[i] == d[j] {
                    p[(i, j)] += 1.0;
                }
            }
        }
    }
    let s = draws.len() as f64;
    for j in 0..n {
        for i in j..n {
            let v = p[(i, j)] / s;
            p[(i, j)] = v;
            p[(j, i)] = v;
        }
    }
    Ok(p)
}

/// Posterior of the number of clusters: `K -> share of draws with K clusters`
/// (MATH.md section 7; paper Figs. 3-4).
///
/// ```
/// let pk = dpmm_core::summary::posterior_k(&[vec![0, 0], vec![0, 1], vec![3, 5]]).unwrap();
/// assert_eq!(pk[&1], 1.0 / 3.0);
/// assert_eq!(pk[&2], 2.0 / 3.0);
/// ```
pub fn posterior_k(draws: &[Vec<usize>]) -> Result<BTreeMap<usize, f64>> {
    check(draws)?;
    let mut counts = BTreeMap::new();
    for d in draws {
        *counts.entry(super::n_clusters(d)).or_insert(0usize) += 1;
    }
    let s = draws.len() as f64;
    Ok(counts.into_iter().map(|(k, c)| (k, c as f64 / s)).collect())
}

/// A point clustering chosen among the draws, with its loss.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PointClustering {
    /// Index of the chosen draw.
    pub draw: usize,
    /// Its labels, canonical (`0..K` by first appearance).
    pub labels: Vec<usize>,
    /// The loss it minimises, at the minimum.
    pub loss: f64,
}

/// Dahl's (2006) least-squares clustering: the draw minimising
/// `sum_{i,j} (delta(c_i = c_j) - P_ij)^2` over all ordered pairs, with `P`
/// the co-clustering matrix of the same draws. (D. B. Dahl, "Model-based
/// clustering for expression data via a Dirichlet process mixture model",
/// in *Bayesian Inference for Gene Expression and Proteomics*, 2006.)
///
/// ```
/// use dpmm_core::summary::dahl;
/// let draws = vec![vec![0, 0, 1], vec![0, 0, 1], vec![0, 1, 1]];
/// let best = dahl(&draws).unwrap();
/// assert_eq!(best.labels, vec![0, 0, 1]);
/// ```
pub fn dahl(draws: &[Vec<usize>]) -> Result<PointClustering> {
    let p = coclustering(draws)?;
    best_draw(draws, |d| {
        let n = d.len();
        let mut loss = 0.0;
        for i in 0..n {
            for j in 0..n {
                let delta = if d[i] == d[j] { 1.0 } else { 0.0 };
                loss += (delta - p[(i, j)]).powi(2);
            }
        }
        loss
    })
}

/// The draw minimising the posterior expected Binder loss with equal costs,
/// `sum_{i<j} |delta(c_i = c_j) - P_ij|` (Binder 1978, "Bayesian cluster
/// analysis", Biometrika 65; Lau & Green 2007), searched over the draws.
pub fn binder(draws: &[Vec<usize>]) -> Result<PointClustering> {
    let p = coclustering(draws)?;
    best_draw(draws, |d| {
        let n = d.len();
        let mut loss = 0.0;
        for j in 0..n {
            for i in j + 1..n {
                let delta = if d[i] == d[j] { 1.0 } else { 0.0 };
                loss += (delta - p[(i, j)]).abs();
            }
        }
        loss
    })
}

/// The draw minimising the posterior expected variation of information,
/// `(1/S) sum_s VI(c, c^(s))` (Meila 2007; Wade & Ghahramani 2018, "Bayesian
/// cluster analysis: point estimation and credible balls", Bayesian Analysis
/// 13), searched over the distinct partitions among the draws. Exact
/// expectation over the draws: `O(U S n)` for `U` distinct partitions.
pub fn min_vi(draws: &[Vec<usize>]) -> Result<PointClustering> {
    check(draws)?;
    let canon: Vec<Vec<usize>> = draws.iter().map(|d| canonical(d)).collect();
    let mut distinct: HashMap<&[usize], (usize, usize)> = HashMap::new();
    for (s, c) in canon.iter().enumerate() {
        distinct.entry(c.as_slice()).or_insert((s, 0)).1 += 1;
    }
    let mut uniques: Vec<(usize, usize)> = distinct.into_values().collect();
    uniques.sort_unstable();
    let mut best: Option<PointClustering> = None;
    for &(s, _) in &uniques {
        let mut total = 0.0;
        for &(t, count) in &uniques {
            total += count as f64 * variation_of_information(&canon[s], &canon[t])?;
        }
        let loss = total / draws.len() as f64;
        if best.as_ref().is_none_or(|b| loss < b.loss) {
            best = Some(PointClustering {
                draw: s,
                labels: canon[s].clone(),
                loss,
            });
        }
    }
    best.ok_or_else(|| DpmmError::Empty {
        what: "no clustering draws".into(),
    })
}

fn best_draw(draws: &[Vec<usize>], loss: impl Fn(&[usize]) -> f64) -> Result<PointClustering> {
    let mut best: Option<PointClustering> = None;
    for (s, d) in draws.iter().enumerate() {
        let l = loss(d);
        if best.as_ref().is_none_or(|b| l < b.loss) {
            best = Some(PointClustering {
                draw: s,
                labels: canonical(d),
                loss: l,
            });
        }
    }
    best.ok_or_else(|| DpmmError::Empty {
        what: "no clustering draws".into(),
    })
}

/// Contingency table of two labellings of the same items (canonical labels).
fn contingency(a: &[usize], b: &[usize]) -> Result<(DMatrix<f64>, usize)> {
    if a.len() != b.len() {
        return Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: "second labelling".into(),
            expected: a.len(),
            got: b.len(),
        });
    }
    if a.is_empty() {
        return Err(DpmmError::Empty {
            what: "labellings of no item".into(),
        });
    }
    let (ca, cb) = (canonical(a), canonical(b));
    let ka = ca.iter().max().map_or(0, |m| m + 1);
    let kb = cb.iter().max().map_or(0, |m| m + 1);
    let mut t = DMatrix::zeros(ka, kb);
    for (i, j) in ca.iter().zip(&cb) {
        t[(*i, *j)] += 1.0;
    }
    Ok((t, a.len()))
}

fn choose2(x: f64) -> f64 {
    x * (x - 1.0) / 2.0
}

/// Adjusted Rand index of Hubert & Arabie (1985, "Comparing partitions",
/// Journal of Classification 2): `(sum_ij C(n_ij, 2) - E) / (M - E)` with
/// `E = sum_i C(a_i, 2) sum_j C(b_j, 2) / C(n, 2)` and
/// `M = (sum_i C(a_i, 2) + sum_j C(b_j, 2)) / 2`. 1 for identical partitions,
/// about 0 for independent ones. When both partitions are trivial in the
/// same way (`M = E`) it returns 1 if they are equal, else 0.
///
/// ```
/// use dpmm_core::summary::adjusted_rand_index as ari;
/// assert_eq!(ari(&[0, 0, 1, 1], &[5, 5, 2, 2]).unwrap(), 1.0);
/// // Hubert & Arabie's formula by hand: n_ij = [[2,1],[0,2]] -> ARI = 1/6.
/// let v = ari(&[0, 0, 0, 1, 1], &[0, 0, 1, 1, 1]).unwrap();
/// assert!((v - 1.0 / 6.0).abs() < 1e-12);
/// ```
pub fn adjusted_rand_index(a: &[usize], b: &[usize]) -> Result<f64> {
    let (t, n) = contingency(a, b)?;
    let index: f64 = t.iter().map(|&x| choose2(x)).sum();
    let sa: f64 = t.row_sum().iter().map(|&x| choose2(x)).sum();
    let sb: f64 = t.column_sum().iter().map(|&x| choose2(x)).sum();
    let total = choose2(n as f64);
    if total == 0.0 {
        return Ok(1.0);
    }
    let expected = sa * sb / total;
    let max = 0.5 * (sa + sb);
    if (max - expected).abs() < 1e-12 {
        return Ok(if canonical(a) == canonical(b) {
            1.0
        } else {
            0.0
        });
    }
    Ok((index - expected) / (max - expected))
}

/// Variation of information `H(A) + H(B) - 2 I(A; B)` in nats (Meila 2007,
/// "Comparing clusterings: an information based distance", JMVA 98).
///
/// ```
/// use dpmm_core::summary::variation_of_information as vi;
/// assert_eq!(vi(&[0, 0, 1, 1], &[1, 1, 0, 0]).unwrap(), 0.0);
/// // One cluster against all singletons: VI = ln n.
/// assert!((vi(&[0, 0, 0, 0], &[0, 1, 2, 3]).unwrap() - 4f64.ln()).abs() < 1e-12);
/// ```
pub fn variation_of_information(a: &[usize], b: &[usize]) -> Result<f64> {
    let (t, n) = contingency(a, b)?;
    let n = n as f64;
    let h = |x: f64| {
        if x > 0.0 {
            -(x / n) * (x / n).ln()
        } else {
            0.0
        }
    };
    let ha: f64 = t.row_sum().iter().map(|&x| h(x)).sum();
    let hb: f64 = t.column_sum().iter().map(|&x| h(x)).sum();
    let hab: f64 = t.iter().map(|&x| h(x)).sum();
    // VI = 2 H(A,B) - H(A) - H(B).
    Ok((2.0 * hab - ha - hb).max(0.0))
}
