//! Summaries of the draws used by `dpmm fit` (MATH.md section 7).
//!
//! FALLBACK: `dpmm::summary` was still empty on main when this was written;
//! these are small private versions of the summaries the CLI needs, to be
//! replaced by the library's when it lands.
//! - co-clustering matrix `P_ij` = share of draws with `c_i = c_j`;
//! - Dahl's (2006) least-squares clustering: the draw minimising
//!   `sum_ij (delta_ij - P_ij)^2`;
//! - adjusted Rand index (Hubert & Arabie 1985);
//! - split R-hat and effective sample size (Gelman et al., BDA3 section 11.4-11.5,
//!   with Geyer's initial monotone sequence).

/// Co-clustering matrix (row-major `m x m`) of a set of label vectors.
#[must_use]
pub fn coclustering(draws: &[&[usize]], m: usize) -> Vec<f64> {
    let mut counts = vec![0u32; m * m];
    let mut members: Vec<Vec<usize>> = Vec::new();
    for labels in draws {
        for v in &mut members {
            v.clear();
        }
        for (i, &l) in labels.iter().enumerate() {
            if l >= members.len() {
                members.resize_with(l + 1, Vec::new);
            }
            members[l].push(i);
        }
        for group in &members {
            for &i in group {
                let row = &mut counts[i * m..(i + 1) * m];
                for &j in group {
                    row[j] += 1;
                }
            }
        }
    }
    let s = draws.len().max(1) as f64;
    counts.into_iter().map(|c| f64::from(c) / s).collect()
}

/// Index of Dahl's least-squares draw: argmin over draws of
/// `sum_ij (delta_ij - P_ij)^2`, computed as `sum_{i,j same} (1 - 2 P_ij)`
/// (the other terms do not depend on the draw).
#[must_use]
pub fn dahl(draws: &[&[usize]], p: &[f64], m: usize) -> usize {
    let mut best = (0usize, f64::INFINITY);
    let mut members: Vec<Vec<usize>> = Vec::new();
    for (d, labels) in draws.iter().enumerate() {
        for v in &mut members {
            v.clear();
        }
        for (i, &l) in labels.iter().enumerate() {
            if l >= members.len() {
                members.resize_with(l + 1, Vec::new);
            }
            members[l].push(i);
        }
        let mut loss = 0.0;
        for group in &members {
            for &i in group {
                for &j in group {
                    loss += 1.0 - 2.0 * p[i * m + j];
                }
            }
        }
        if loss < best.1 {
            best = (d, loss);
        }
    }
    best.0
}

/// Relabel to `0..K` in order of first appearance.
#[must_use]
pub fn canonical(labels: &[usize]) -> Vec<usize> {
    let mut map = std::collections::HashMap::new();
    labels
        .iter()
        .map(|l| {
            let next = map.len();
            *map.entry(*l).or_insert(next)
        })
        .collect()
}

/// Adjusted Rand index of two partitions of the same items.
#[must_use]
pub fn ari(a: &[usize], b: &[usize]) -> f64 {
    let (a, b) = (canonical(a), canonical(b));
    let ka = a.iter().max().map_or(0, |x| x + 1);
    let kb = b.iter().max().map_or(0, |x| x + 1);
    let mut table = vec![0f64; ka * kb];
    for (&x, &y) in a.iter().zip(&b) {
        table[x * kb + y] += 1.0;
    }
    let c2 = |n: f64| n * (n - 1.0) / 2.0;
    let sum_ij: f64 = table.iter().map(|&n| c2(n)).sum();
    let sum_a: f64 = (0..ka)
        .map(|i| c2(table[i * kb..(i + 1) * kb].iter().sum()))
        .sum();
    let sum_b: f64 = (0..kb)
        .map(|j| c2((0..ka).map(|i| table[i * kb + j]).sum()))
        .sum();
    let total = c2(a.len() as f64);
    let expected = sum_a * sum_b / total;
    let max = 0.5 * (sum_a + sum_b);
    if (max - expected).abs() < 1e-12 {
        return 1.0; // both partitions trivial and identical in structure
    }
    (sum_ij - expected) / (max - expected)
}

/// Split each chain in two halves (dropping a middle draw if odd).
fn split(chains: &[Vec<f64>]) -> Vec<&[f64]> {
    let n = chains.iter().map(Vec::len).min().unwrap_or(0) / 2;
    chains
        .iter()
        .flat_map(|c| [&c[..n], &c[c.len() - n..]])
        .collect()
}

fn mean_var(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var)
}

/// `(W, var+)` of BDA3 eq. 11.3 over split chains, or `None` if too short.
fn variances(halves: &[&[f64]]) -> Option<(f64, f64, usize)> {
    let n = halves.first()?.len();
    if n < 2 {
        return None;
    }
    let mv: Vec<(f64, f64)> = halves.iter().map(|h| mean_var(h)).collect();
    let w = mv.iter().map(|x| x.1).sum::<f64>() / mv.len() as f64;
    let means: Vec<f64> = mv.iter().map(|x| x.0).collect();
    let b_over_n = if means.len() > 1 {
        mean_var(&means).1
    } else {
        0.0
    };
    let var_plus = (n as f64 - 1.0) / n as f64 * w + b_over_n;
    Some((w, var_plus, n))
}

/// Split R-hat (BDA3 section 11.4); `None` for constant or too-short series.
#[must_use]
pub fn split_rhat(chains: &[Vec<f64>]) -> Option<f64> {
    let halves = split(chains);
    let (w, var_plus, _) = variances(&halves)?;
    (w > 0.0).then(|| (var_plus / w).sqrt())
}

/// Effective sample size over split chains (BDA3 section 11.5): variogram
/// autocorrelations summed with Geyer's initial positive, monotone sequence.
#[must_use]
pub fn ess(chains: &[Vec<f64>]) -> Option<f64> {
    let halves = split(chains);
    let (w, var_plus, n) = variances(&halves)?;
    if w <= 0.0 {
        return None;
    }
    let mch = halves.len() as f64;
    let rho = |t: usize| {
        let mut v = 0.0;
        for h in &halves {
            for i in t..n {
                v += (h[i] - h[i - t]).powi(2);
            }
        }
        v /= mch * (n - t) as f64;
        1.0 - v / (2.0 * var_plus)
    };
    let mut sum = 0.0;
    let mut prev_pair = f64::INFINITY;
    let mut t = 1;
    while t + 1 < n {
        let mut pair = rho(t) + rho(t + 1);
        if pair <= 0.0 {
            break;
        }
        pair = pair.min(prev_pair);
        sum += pair;
        prev_pair = pair;
        t += 2;
    }
    Some(mch * n as f64 / (1.0 + 2.0 * sum - 0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use dpmm::rand_distr::{Distribution, StandardNormal};
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    #[test]
    fn ari_is_one_for_relabelled_partitions_and_near_zero_for_independent_ones() {
        assert!((ari(&[0, 0, 1, 1, 2], &[5, 5, 3, 3, 9]) - 1.0).abs() < 1e-12);
        // Hand-computed example: a = {0,0,0,1,1,1}, b = {0,0,1,1,2,2}:
        // sum_ij = 1 + 1 = 2, sum_a = 6, sum_b = 3, total = 15,
        // expected = 18/15 = 1.2, max = 4.5, ARI = 0.8 / 3.3.
        let v = ari(&[0, 0, 0, 1, 1, 1], &[0, 0, 1, 1, 2, 2]);
        assert!((v - 0.8 / 3.3).abs() < 1e-12, "{v}");
    }

    #[test]
    fn coclustering_and_dahl_pick_the_majority_partition() {
        let a: &[usize] = &[0, 0, 1, 1];
        let b: &[usize] = &[0, 1, 2, 3];
        let draws = [a, a, b, a];
        let p = coclustering(&draws, 4);
        assert!((p[1] - 0.75).abs() < 1e-12 && (p[2] - 0.0).abs() < 1e-12);
        assert!((p[5] - 1.0).abs() < 1e-12);
        assert_eq!(dahl(&draws, &p, 4), 0);
    }

    #[test]
    fn rhat_near_one_and_ess_near_n_for_iid_chains_and_large_for_shifted_chains() {
        let mut rng = StdRng::seed_from_u64(3);
        let chains: Vec<Vec<f64>> = (0..4)
            .map(|_| (0..2000).map(|_| StandardNormal.sample(&mut rng)).collect())
            .collect();
        let r = split_rhat(&chains).unwrap();
        assert!((r - 1.0).abs() < 0.01, "{r}");
        // iid: ESS ~ 8000; its sampling spread is a few percent.
        let e = ess(&chains).unwrap();
        assert!((e / 8000.0 - 1.0).abs() < 0.15, "{e}");
        let mut shifted = chains.clone();
        for v in &mut shifted[0] {
            *v += 3.0;
        }
        assert!(split_rhat(&shifted).unwrap() > 1.3);
        // AR(1) with phi = 0.9: ESS / N = (1 - phi) / (1 + phi) = 0.0526.
        let ar: Vec<Vec<f64>> = (0..4)
            .map(|_| {
                let mut x = 0.0;
                (0..5000)
                    .map(|_| {
                        let z: f64 = StandardNormal.sample(&mut rng);
                        x = 0.9 * x + z;
                        x
                    })
                    .collect()
            })
            .collect();
        let e = ess(&ar).unwrap() / 20000.0;
        assert!((e / 0.0526 - 1.0).abs() < 0.3, "{e}");
        assert!(split_rhat(&[vec![1.0; 10]]).is_none());
    }
}
