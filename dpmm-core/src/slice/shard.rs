//! One shard's part of a slice sweep (steps 2-3 of the module
//! documentation): for each of its trajectories, the slice variable, the
//! new assignment among the components above it, the next sweep's slice
//! uniform, and the trajectory's contribution to its component's exact
//! sums. No allocation per trajectory.

use super::fixed::{LIMBS, Limbs};
use super::reduce::Sums;
use super::{Global, SliceDefect, SliceDpmm, width};
use crate::data::SuffStats;
use crate::dp::sample_log_weights;
use crate::engine::indexed_stream;
use crate::error::{DpmmError, Result};
use rand_distr::{Distribution, Open01};

/// Trajectory `i`'s slice uniform `s_i` of the sweep with `seed`: the first
/// draw of its stream.
pub(super) fn slice_uniform(seed: u64, i: usize) -> f64 {
    Open01.sample(&mut indexed_stream(seed, i))
}

/// Assign the local trajectories `first..first + labels.len()` (their
/// global index, which names their streams, adds the sampler's offset) and
/// accumulate their sums.
pub(super) fn assign(
    model: &SliceDpmm,
    first: usize,
    labels: &mut [usize],
    stats: &[SuffStats],
    g: &Global,
    sums: &mut Sums,
) -> Result<()> {
    let kstar = g.weights.len();
    let e = model.scale.len();
    let w = width(&model.scale);
    let mut acc = vec![0i128; kstar * e];
    let mut ll = vec![0.0f64; kstar];
    let half_inv = 0.5 / g.sigma2;
    for (off, label) in labels.iter_mut().enumerate() {
        let local = first + off;
        let st = &stats[local];
        // the trajectory's index in the whole data set names its stream
        let i = model.offset + local;
        let mut rng = indexed_stream(g.seed, i);
        let s: f64 = Open01.sample(&mut rng);
        let own = *label;
        if own >= kstar {
            return Err(DpmmError::Config(format!(
                "trajectory {i}: label {own} beyond the {kstar} components"
            )));
        }
        let u = g.weights[own] * s;
        let all = model.defect == SliceDefect::IgnoreSlice;
        for ((l, &wj), beta) in ll.iter_mut().zip(&g.weights).zip(&g.betas) {
            *l = if all || wj > u {
                -st.rss(beta) * half_inv
            } else {
                f64::NEG_INFINITY
            };
        }
        let c = sample_log_weights(&ll, &mut rng)?;
        *label = c;
        let s_next = slice_uniform(g.next_seed, i);
        sums.ints[c * w] += 1;
        sums.ints[c * w + 1] += st.n as i64;
        sums.mins[c] = sums.mins[c].min(s_next);
        model.scale.add(
            &model.encoded[local * e..(local + 1) * e],
            &mut acc[c * e..(c + 1) * e],
        );
    }
    for (j, a) in acc.chunks(e).enumerate() {
        let base = j * w + 2;
        for (t, &q) in a.iter().enumerate() {
            Limbs::split(q, &mut sums.ints[base + t * LIMBS..base + (t + 1) * LIMBS]);
        }
    }
    Ok(())
}
