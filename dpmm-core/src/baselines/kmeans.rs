//! k-means (Lloyd's algorithm with k-means++ seeding, Arthur & Vassilvitskii
//! 2007, several restarts, the lowest within-cluster sum of squares kept),
//! and the raw-trajectory baseline built on it.

use super::check_k;
use crate::chain::seed::derive_seed;
use crate::error::{DpmmError, Result};
use crate::repr::Trajectory;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// A k-means clustering.
#[derive(Debug, Clone, PartialEq)]
pub struct KMeansFit {
    /// Cluster of each point (`0..K`).
    pub labels: Vec<usize>,
    /// Cluster centres.
    pub centers: Vec<Vec<f64>>,
    /// Within-cluster sum of squared distances.
    pub inertia: f64,
}

fn sq(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// k-means of `points` (all of one length) into `k` clusters, `restarts`
/// runs from k-means++ seeds, deterministic from `seed`. An emptied cluster
/// is re-seeded with the point farthest from its centre.
///
/// ```
/// use dpmm_core::baselines::kmeans;
/// let pts = vec![vec![0.0], vec![0.1], vec![5.0], vec![5.2]];
/// let fit = kmeans(&pts, 2, 5, 1).unwrap();
/// assert_eq!(fit.labels[0], fit.labels[1]);
/// assert_ne!(fit.labels[0], fit.labels[2]);
/// ```
pub fn kmeans(points: &[Vec<f64>], k: usize, restarts: usize, seed: u64) -> Result<KMeansFit> {
    let m = points.len();
    check_k(k, m)?;
    let q = points[0].len();
    for (i, p) in points.iter().enumerate() {
        if p.len() != q {
            return Err(DpmmError::DimensionMismatch {
                trajectory: i.to_string(),
                field: "k-means point".into(),
                expected: q,
                got: p.len(),
            });
        }
        if let Some((row, &value)) = p.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(DpmmError::NonFinite {
                trajectory: i.to_string(),
                field: "k-means point".into(),
                row,
                value,
            });
        }
    }
    let mut best: Option<KMeansFit> = None;
    for r in 0..restarts.max(1) {
        let mut rng = StdRng::seed_from_u64(derive_seed(seed, &[r as u64]));
        let fit = lloyd(points, k, &mut rng);
        if best.as_ref().is_none_or(|b| fit.inertia < b.inertia) {
            best = Some(fit);
        }
    }
    best.ok_or_else(|| DpmmError::Config("k-means: no restart".into()))
}

fn lloyd(points: &[Vec<f64>], k: usize, rng: &mut StdRng) -> KMeansFit {
    let m = points.len();
    // k-means++ seeding: each new centre drawn with probability proportional
    // to the squared distance to the nearest chosen centre.
    let mut centers = vec![points[rng.random_range(0..m)].clone()];
    let mut d2: Vec<f64> = points.iter().map(|p| sq(p, &centers[0])).collect();
    while centers.len() < k {
        let total: f64 = d2.iter().sum();
        let pick = if total > 0.0 {
            let mut u = rng.random::<f64>() * total;
            let mut idx = m - 1;
            for (i, &d) in d2.iter().enumerate() {
                if u < d {
                    idx = i;
                    break;
                }
                u -= d;
            }
            idx
        } else {
            rng.random_range(0..m)
        };
        centers.push(points[pick].clone());
        for (i, p) in points.iter().enumerate() {
            d2[i] = d2[i].min(sq(p, &centers[centers.len() - 1]));
        }
    }
    let mut labels = vec![0; m];
    for _ in 0..300 {
        let mut changed = false;
        for (i, p) in points.iter().enumerate() {
            let (mut bl, mut bd) = (0, f64::INFINITY);
            for (c, ctr) in centers.iter().enumerate() {
                let d = sq(p, ctr);
                if d < bd {
                    bd = d;
                    bl = c;
                }
            }
            if labels[i] != bl {
                labels[i] = bl;
                changed = true;
            }
        }
        let q = points[0].len();
        let mut sums = vec![vec![0.0; q]; k];
        let mut counts = vec![0usize; k];
        for (p, &l) in points.iter().zip(&labels) {
            counts[l] += 1;
            for (s, v) in sums[l].iter_mut().zip(p) {
                *s += v;
            }
        }
        for c in 0..k {
            if counts[c] == 0 {
                // Re-seed an empty cluster with the worst-fitted point.
                let far = (0..m)
                    .max_by(|&a, &b| {
                        sq(&points[a], &centers[labels[a]])
                            .total_cmp(&sq(&points[b], &centers[labels[b]]))
                    })
                    .unwrap_or(0);
                centers[c] = points[far].clone();
                labels[far] = c;
                changed = true;
            } else {
                centers[c] = sums[c].iter().map(|s| s / counts[c] as f64).collect();
            }
        }
        if !changed {
            break;
        }
    }
    let inertia = points
        .iter()
        .zip(&labels)
        .map(|(p, &l)| sq(p, &centers[l]))
        .sum();
    KMeansFit {
        labels,
        centers,
        inertia,
    }
}

/// Resample a trajectory's states to `len` points by linear interpolation in
/// time and flatten them (row-major: point by point, all state columns).
pub fn resample(t: &Trajectory, len: usize) -> Result<Vec<f64>> {
    let n = t.states.nrows();
    if n < 2 || len < 2 {
        return Err(DpmmError::TooShort {
            trajectory: t.name.clone(),
            needed: 2,
            got: n.min(len),
        });
    }
    let d = t.states.ncols();
    let mut out = Vec::with_capacity(len * d);
    for s in 0..len {
        let pos = s as f64 * (n - 1) as f64 / (len - 1) as f64;
        let i = (pos.floor() as usize).min(n - 2);
        let w = pos - i as f64;
        for c in 0..d {
            out.push((1.0 - w) * t.states[(i, c)] + w * t.states[(i + 1, c)]);
        }
    }
    Ok(out)
}

/// The raw-trajectory baseline: k-means on the trajectories resampled to
/// `len` points (all state columns), `restarts` k-means++ runs.
pub fn kmeans_raw(
    trajectories: &[Trajectory],
    k: usize,
    len: usize,
    restarts: usize,
    seed: u64,
) -> Result<KMeansFit> {
    let pts = trajectories
        .iter()
        .map(|t| resample(t, len))
        .collect::<Result<Vec<_>>>()?;
    kmeans(&pts, k, restarts, seed)
}
