//! One assignment sweep of Neal's (2000) Algorithm 2 and Algorithm 8 in the
//! textbook form: each item is removed, scored against every cluster and the
//! new-cluster option(s), drawn, and inserted: one short loop.
//!
//! Production samplers run [`crate::engine::assignment_sweep`]; these loops
//! are its test oracle, short enough to check by reading, for any
//! [`Component`](super::Component) a test writes (conjugate or not).

use super::component::{AuxiliaryNew, CollapsedNew};
use crate::data::SuffStats;
use crate::dp::{Partition, sample_log_weights};
use crate::error::{DpmmError, Result};
use rand::Rng;

/// Reusable buffers of the assignment kernels.
#[derive(Debug, Clone)]
pub struct KernelScratch<P, A = ()> {
    weights: Vec<f64>,
    aux: Vec<A>,
    spare: Vec<P>,
}

impl<P, A> Default for KernelScratch<P, A> {
    fn default() -> Self {
        Self::new()
    }
}

impl<P, A> KernelScratch<P, A> {
    /// Empty buffers (they grow on first use).
    #[must_use]
    pub fn new() -> Self {
        Self {
            weights: Vec::new(),
            aux: Vec::new(),
            spare: Vec::new(),
        }
    }

    /// Give back parameters of removed clusters for reuse.
    pub fn recycle(&mut self, params: impl IntoIterator<Item = P>) {
        self.spare.extend(params);
    }
}

fn check_items<P>(part: &Partition<P>, items: &[SuffStats]) -> Result<()> {
    if items.len() == part.n_items() {
        Ok(())
    } else {
        Err(DpmmError::DimensionMismatch {
            trajectory: "-".into(),
            field: "kernel items".into(),
            expected: part.n_items(),
            got: items.len(),
        })
    }
}

fn check_alpha(alpha: f64) -> Result<f64> {
    crate::error::positive("alpha", alpha).map(f64::ln)
}

/// One sweep of Neal's (2000) Algorithm 2 over every item, in order.
///
/// For item `i`: remove it (dropping its cluster if it was a singleton), then
/// draw its cluster with weights `n_{-i,k} F(y_i | phi_k)` for existing `k`
/// and `alpha q0_i` ([`CollapsedNew::ln_marginal`]) for a new one, whose
/// parameters come from [`CollapsedNew::draw_new`]. Exact when `q0_i` and the
/// new-cluster draw are exact (conjugate models).
pub fn algorithm2_sweep<C, R>(
    part: &mut Partition<C::Params>,
    comp: &mut C,
    items: &[SuffStats],
    alpha: f64,
    scratch: &mut KernelScratch<C::Params>,
    rng: &mut R,
) -> Result<()>
where
    C: CollapsedNew,
    R: Rng + ?Sized,
{
    let ln_alpha = check_alpha(alpha)?;
    check_items(part, items)?;
    for (i, item) in items.iter().enumerate() {
        let old = part.unassign(i, item);
        if part.count(old) == 0 {
            let p = part.remove_cluster(old);
            scratch.spare.push(p);
        }
        let k = part.n_clusters();
        scratch.weights.resize(k + 1, 0.0);
        let w = &mut scratch.weights[..k + 1];
        comp.ln_likelihoods(i, part.params(), &mut w[..k]);
        for (c, wc) in w[..k].iter_mut().enumerate() {
            *wc += (part.count(c) as f64).ln();
        }
        w[k] = ln_alpha + comp.ln_marginal(i)?;
        let mut c = sample_log_weights(w, rng)?;
        if c == k {
            let mut p = match scratch.spare.pop() {
                Some(p) => p,
                None => comp.new_params(),
            };
            comp.draw_new(i, rng, &mut p)?;
            c = part.push_cluster(p);
        }
        part.reassign(i, c, item);
    }
    Ok(())
}

/// One sweep of Neal's (2000) Algorithm 8 with `m_aux` auxiliary components.
///
/// For item `i`: remove it; if it was a singleton, its cluster becomes the
/// first auxiliary ([`AuxiliaryNew::aux_from_params`]) and is weighted like
/// the others; the remaining auxiliaries are drawn from the prior. Weights are
/// `n_{-i,k} F(y_i | phi_k)` for occupied clusters and
/// `(alpha / m_aux) w_j` ([`AuxiliaryNew::ln_aux_weight`]) for auxiliaries. A
/// chosen auxiliary becomes a cluster via [`AuxiliaryNew::complete`] (for a
/// singleton choosing its own auxiliary, its cluster is re-completed in
/// place); a singleton's cluster not chosen is removed. Exact for any `G0`
/// one can draw from (and for the partially collapsed scheme of MATH.md
/// section 6).
pub fn algorithm8_sweep<C, R>(
    part: &mut Partition<C::Params>,
    comp: &mut C,
    items: &[SuffStats],
    alpha: f64,
    m_aux: usize,
    scratch: &mut KernelScratch<C::Params, C::Aux>,
    rng: &mut R,
) -> Result<()>
where
    C: AuxiliaryNew,
    R: Rng + ?Sized,
{
    if m_aux == 0 {
        return Err(DpmmError::invalid(
            "m_aux",
            0.0,
            "Algorithm 8 needs m_aux >= 1",
        ));
    }
    let ln_alpha_m = check_alpha(alpha)? - (m_aux as f64).ln();
    while scratch.aux.len() < m_aux {
        scratch.aux.push(comp.new_aux());
    }
    check_items(part, items)?;
    for (i, item) in items.iter().enumerate() {
        let old = part.unassign(i, item);
        let singleton = part.count(old) == 0;
        let start = if singleton {
            comp.aux_from_params(part.param(old), &mut scratch.aux[0]);
            1
        } else {
            0
        };
        for a in &mut scratch.aux[start..m_aux] {
            comp.draw_aux(rng, a);
        }
        let k = part.n_clusters();
        scratch.weights.resize(k + m_aux, 0.0);
        let w = &mut scratch.weights[..k + m_aux];
        comp.ln_likelihoods(i, part.params(), &mut w[..k]);
        for (c, wc) in w[..k].iter_mut().enumerate() {
            let n = part.count(c);
            *wc = if n == 0 {
                f64::NEG_INFINITY
            } else {
                *wc + (n as f64).ln()
            };
        }
        for (j, a) in scratch.aux[..m_aux].iter_mut().enumerate() {
            w[k + j] = ln_alpha_m + comp.ln_aux_weight(i, a)?;
        }
        let c = sample_log_weights(w, rng)?;
        if c < k {
            part.reassign(i, c, item);
            if singleton {
                let p = part.remove_cluster(old);
                scratch.spare.push(p);
            }
        } else {
            let a = &mut scratch.aux[c - k];
            if singleton {
                comp.complete(i, a, rng, part.param_mut(old))?;
                part.reassign(i, old, item);
            } else {
                let mut p = match scratch.spare.pop() {
                    Some(p) => p,
                    None => comp.new_params(),
                };
                comp.complete(i, a, rng, &mut p)?;
                let new = part.push_cluster(p);
                part.reassign(i, new, item);
            }
        }
    }
    Ok(())
}
