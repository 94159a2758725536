//! Inverse-gamma variance factors of a regression's coefficient prior and
//! inverse-gamma priors on their scales: a [`FactorGraph`]. The horseshoe in
//! Makalic & Schmidt's (2016) all-inverse-gamma form is one such graph:
//!
//! ```text
//! beta[j] ~ Normal(0, sigma2 * tau2 * lambda2[j])
//! lambda2[j] ~ InvGamma(1/2, 1 / nu[j]);   nu[j] ~ InvGamma(1/2, 1)
//! tau2 ~ InvGamma(1/2, 1 / xi);            xi ~ InvGamma(1/2, 1)
//! ```
//!
//! Each node is global or per feature, has an `InvGamma(a, b)` (or, without
//! a parent, Jeffreys) prior whose scale may be divided by a parent node
//! (`InvGamma(a, b / parent)`), and may be a factor of every coefficient's
//! prior variance. Given the rest, a node's element is inverse gamma: its
//! prior updated by the coefficients it scales (registry rule `InvGamma x
//! NormalVariance`, BDA3 s. 2.6) and by the children whose scale it divides
//! (`InvGamma x InvGammaScale`, [`crate::conjugate::inv_gamma_scale`]). The
//! elements of a per-feature node are independent given the rest, so a whole
//! node is one block draw. Generated code (`model!`) only wires these
//! functions to the state's fields.

use crate::conjugate::inv_gamma_scale::{InvGammaScale, InvGammaScaleStats, ScaleDivisor};
use crate::conjugate::{Conjugate, Jeffreys, NormalVariance, SquaresStats};
use crate::dist::{Dist, InvGamma};
use crate::error::{DpmmError, Result};
use rand::Rng;

/// A node's prior (its deterministic part; a parent divides the scale).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FactorPrior {
    /// `InvGamma(shape, scale [/ parent])`.
    InvGamma {
        /// Shape `a`.
        shape: f64,
        /// Scale `b` (divided by the parent's value when there is one).
        scale: f64,
    },
    /// The improper `1 / x` (no parent).
    Jeffreys,
}

/// One node of a [`FactorGraph`].
#[derive(Debug, Clone, PartialEq)]
pub struct FactorNode {
    /// Its name in the model (for errors).
    pub name: String,
    /// One value per feature (else one value).
    pub per_feature: bool,
    /// Its prior.
    pub prior: FactorPrior,
    /// The node whose value divides this node's prior scale.
    pub parent: Option<usize>,
    /// Whether it is a factor of every coefficient's prior variance.
    pub in_coef: bool,
}

/// Variance factors with inverse-gamma priors (module doc), over `p`
/// features. Values are passed as one slice per node (length `p` for a
/// per-feature node, 1 for a global one).
#[derive(Debug, Clone, PartialEq)]
pub struct FactorGraph {
    nodes: Vec<FactorNode>,
    p: usize,
}

impl FactorGraph {
    /// Errors: a parent out of range, itself, per feature under a global
    /// child, or forming a cycle; a Jeffreys node with a parent; a node that
    /// nothing observes (neither a coefficient factor nor a parent); prior
    /// parameters not finite and `> 0`.
    ///
    /// ```
    /// use dpmm_core::dsl::scales::{FactorGraph, FactorNode, FactorPrior};
    /// let ig = |a, b| FactorPrior::InvGamma { shape: a, scale: b };
    /// let node = |name: &str, pf, prior, parent, in_coef| FactorNode {
    ///     name: name.into(), per_feature: pf, prior, parent, in_coef,
    /// };
    /// // the horseshoe: tau2, xi, lambda2[j], nu[j]
    /// let g = FactorGraph::new(vec![
    ///     node("tau2", false, ig(0.5, 1.0), Some(1), true),
    ///     node("xi", false, ig(0.5, 1.0), None, false),
    ///     node("lambda2", true, ig(0.5, 1.0), Some(3), true),
    ///     node("nu", true, ig(0.5, 1.0), None, false),
    /// ], 3).unwrap();
    /// let (tau2, xi, lam, nu) = ([2.0], [1.0], [1.0, 0.5, 4.0], [1.0; 3]);
    /// let vals: [&[f64]; 4] = [&tau2, &xi, &lam, &nu];
    /// let mut d = [0.0; 3];
    /// g.product(&vals, &mut d);
    /// assert_eq!(d, [2.0, 1.0, 8.0]);
    /// ```
    pub fn new(nodes: Vec<FactorNode>, p: usize) -> Result<Self> {
        let bad = |k: usize, why: &str| {
            DpmmError::Config(format!("variance factor `{}`: {why}", nodes[k].name))
        };
        for (k, n) in nodes.iter().enumerate() {
            if let FactorPrior::InvGamma { shape, scale } = n.prior {
                for (what, v) in [("shape", shape), ("scale", scale)] {
                    if !(v.is_finite() && v > 0.0) {
                        return Err(DpmmError::invalid(
                            &format!("prior {what} of `{}`", n.name),
                            v,
                            "must be finite and > 0",
                        ));
                    }
                }
            }
            if let Some(q) = n.parent {
                if q >= nodes.len() || q == k {
                    return Err(bad(k, "its parent is not another node"));
                }
                if nodes[q].per_feature && !n.per_feature {
                    return Err(bad(k, "a global node cannot have a per-feature parent"));
                }
                if n.prior == FactorPrior::Jeffreys {
                    return Err(bad(k, "a Jeffreys prior has no scale to divide"));
                }
            }
            let mut at = k;
            for _ in 0..=nodes.len() {
                match nodes[at].parent {
                    Some(q) if q < nodes.len() => at = q,
                    _ => break,
                }
                if at == k {
                    return Err(bad(k, "its parents form a cycle"));
                }
            }
            if !n.in_coef && !nodes.iter().any(|c| c.parent == Some(k)) {
                return Err(bad(k, "nothing observes it"));
            }
        }
        Ok(Self { nodes, p })
    }

    /// The nodes.
    #[must_use]
    pub fn nodes(&self) -> &[FactorNode] {
        &self.nodes
    }

    /// Values of node `k` (`p` or 1).
    #[must_use]
    pub fn width(&self, k: usize) -> usize {
        if self.nodes[k].per_feature { self.p } else { 1 }
    }

    /// `out[j] = prod` of the coefficient factors at feature `j`.
    pub fn product(&self, values: &[&[f64]], out: &mut [f64]) {
        out.fill(1.0);
        for (n, v) in self.nodes.iter().zip(values) {
            if n.in_coef {
                for (j, o) in out.iter_mut().enumerate() {
                    *o *= at(v, j);
                }
            }
        }
    }

    /// The prior of element `j` of node `k` given its parent (`None` for
    /// Jeffreys).
    pub fn prior_at(&self, k: usize, j: usize, values: &[&[f64]]) -> Result<Option<InvGamma>> {
        let n = &self.nodes[k];
        match n.prior {
            FactorPrior::Jeffreys => Ok(None),
            FactorPrior::InvGamma { shape, scale } => {
                let s = match n.parent {
                    Some(q) => scale / at(values[q], j),
                    None => scale,
                };
                InvGamma::new(shape, s).map(Some).map_err(|_| {
                    DpmmError::invalid(
                        &format!("prior scale of {}", self.label(k, j)),
                        s,
                        "must be finite and > 0 (its parent's value is not)",
                    )
                })
            }
        }
    }

    fn label(&self, k: usize, j: usize) -> String {
        if self.nodes[k].per_feature {
            format!("`{}[{j}]`", self.nodes[k].name)
        } else {
            format!("`{}`", self.nodes[k].name)
        }
    }

    /// The conditional of element `j` (0 for a global node) of node `k`
    /// given the rest: `beta` the coefficients and `var[j]` their full prior
    /// variances at the current values (so `beta_j^2 x_k / var_j` is the
    /// square of `beta_j` over the rest of its variance).
    pub fn conditional(
        &self,
        k: usize,
        j: usize,
        values: &[&[f64]],
        beta: &[f64],
        var: &[f64],
    ) -> Result<InvGamma> {
        let node = &self.nodes[k];
        let x = at(values[k], j);
        let feats = if node.per_feature {
            j..j + 1
        } else {
            0..self.p
        };
        let mut sq = SquaresStats { n: 0, ss: 0.0 };
        if node.in_coef {
            for f in feats.clone() {
                sq.n += 1;
                sq.ss += beta[f] * beta[f] * x / var[f];
            }
        }
        let mut ch = InvGammaScaleStats::default();
        for (c, cn) in self.nodes.iter().enumerate() {
            if cn.parent != Some(k) {
                continue;
            }
            let FactorPrior::InvGamma { shape, scale } = cn.prior else {
                continue;
            };
            let elems = if cn.per_feature && !node.per_feature {
                0..self.p
            } else {
                j..j + 1
            };
            for e in elems {
                ch.shape_sum += shape;
                ch.inv_sum += scale / at(values[c], e);
            }
        }
        let has_children = ch.shape_sum > 0.0;
        let children = |p: InvGamma| -> Result<InvGamma> {
            if has_children {
                <ScaleDivisor<InvGamma> as Conjugate<InvGammaScale>>::posterior(
                    &ScaleDivisor(p),
                    &ch,
                )
            } else {
                Ok(p)
            }
        };
        match (self.prior_at(k, j, values)?, sq.n > 0) {
            (Some(prior), true) => children(<InvGamma as Conjugate<NormalVariance>>::posterior(
                &prior, &sq,
            )?),
            (Some(prior), false) => children(prior),
            (None, true) => children(<Jeffreys as Conjugate<NormalVariance>>::posterior(
                &Jeffreys, &sq,
            )?),
            (None, false) => ScaleDivisor(Jeffreys).posterior(&ch),
        }
    }

    /// Draw every element of node `k` from its conditional into `out`
    /// (`width(k)` values).
    #[allow(clippy::too_many_arguments)]
    pub fn draw<R: Rng + ?Sized>(
        &self,
        k: usize,
        values: &[&[f64]],
        beta: &[f64],
        var: &[f64],
        rng: &mut R,
        out: &mut [f64],
    ) -> Result<()> {
        for (j, o) in out.iter_mut().enumerate().take(self.width(k)) {
            let law = self.conditional(k, j, values, beta, var)?;
            *o = super::draw::positive(&self.label(k, j), law.draw(rng))?;
        }
        Ok(())
    }

    /// `sum` of every element's log prior density given its parent (Jeffreys:
    /// `-ln x`); `-inf` outside the support.
    #[must_use]
    pub fn ln_prior(&self, values: &[&[f64]]) -> f64 {
        let mut l = 0.0;
        for k in 0..self.nodes.len() {
            for j in 0..self.width(k) {
                let x = at(values[k], j);
                l += match self.prior_at(k, j, values) {
                    Ok(Some(d)) => d.ln_pdf(&x),
                    Ok(None) if x > 0.0 => -x.ln(),
                    _ => f64::NEG_INFINITY,
                };
            }
        }
        if l.is_nan() { f64::NEG_INFINITY } else { l }
    }

    /// Values drawn from the prior, parents first (an error naming the node
    /// when its prior is improper).
    pub fn sample_prior<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<Vec<Vec<f64>>> {
        let mut vals: Vec<Vec<f64>> = (0..self.nodes.len())
            .map(|k| vec![1.0; self.width(k)])
            .collect();
        let mut done = vec![false; self.nodes.len()];
        while done.iter().any(|d| !d) {
            for k in 0..self.nodes.len() {
                if done[k] || self.nodes[k].parent.is_some_and(|q| !done[q]) {
                    continue;
                }
                for j in 0..self.width(k) {
                    let refs: Vec<&[f64]> = vals.iter().map(Vec::as_slice).collect();
                    let Some(law) = self.prior_at(k, j, &refs)? else {
                        return Err(super::simulate::improper(
                            &self.nodes[k].name,
                            "the Jeffreys prior 1/x",
                        ));
                    };
                    vals[k][j] = super::simulate::positive_draw(&law, rng);
                }
                done[k] = true;
            }
        }
        Ok(vals)
    }
}

/// `v[j]`, or `v[0]` for a global node.
fn at(v: &[f64], j: usize) -> f64 {
    if v.len() == 1 { v[0] } else { v[j] }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn ig(a: f64, b: f64) -> FactorPrior {
        FactorPrior::InvGamma { shape: a, scale: b }
    }

    fn node(
        name: &str,
        pf: bool,
        prior: FactorPrior,
        parent: Option<usize>,
        in_coef: bool,
    ) -> FactorNode {
        FactorNode {
            name: name.into(),
            per_feature: pf,
            prior,
            parent,
            in_coef,
        }
    }

    fn horseshoe(p: usize) -> FactorGraph {
        FactorGraph::new(
            vec![
                node("tau2", false, ig(0.5, 1.0), Some(1), true),
                node("xi", false, ig(0.5, 1.0), None, false),
                node("lambda2", true, ig(0.5, 1.0), Some(3), true),
                node("nu", true, ig(0.5, 1.0), None, false),
            ],
            p,
        )
        .unwrap()
    }

    fn ln_normal(b: f64, v: f64) -> f64 {
        -0.5 * (2.0 * std::f64::consts::PI * v).ln() - 0.5 * b * b / v
    }

    /// Exact: for every node and element, the conditional's log-density
    /// differences equal those of the joint `sum_j ln N(beta_j | 0, s2 d_j) +
    /// ln_prior` (the conditional is the joint up to a constant).
    #[test]
    fn conditionals_are_the_joint_up_to_a_constant() {
        let p = 3;
        let g = horseshoe(p);
        let s2 = 0.7;
        let beta = [0.4, -1.3, 0.05];
        let base: Vec<Vec<f64>> = vec![
            vec![0.8],
            vec![1.7],
            vec![0.3, 2.0, 0.9],
            vec![0.6, 1.1, 4.0],
        ];
        let joint = |vals: &Vec<Vec<f64>>| {
            let refs: Vec<&[f64]> = vals.iter().map(Vec::as_slice).collect();
            let mut d = vec![0.0; p];
            g.product(&refs, &mut d);
            (0..p).map(|j| ln_normal(beta[j], s2 * d[j])).sum::<f64>() + g.ln_prior(&refs)
        };
        for k in 0..4 {
            for j in 0..g.width(k) {
                let refs: Vec<&[f64]> = base.iter().map(Vec::as_slice).collect();
                let mut d = vec![0.0; p];
                g.product(&refs, &mut d);
                let var: Vec<f64> = d.iter().map(|x| s2 * x).collect();
                let law = g.conditional(k, j, &refs, &beta, &var).unwrap();
                let (x1, x2) = (0.45, 2.9);
                let (mut a, mut b) = (base.clone(), base.clone());
                a[k][j] = x1;
                b[k][j] = x2;
                let want = joint(&a) - joint(&b);
                let got = law.ln_pdf(&x1) - law.ln_pdf(&x2);
                assert!(
                    (want - got).abs() < 1e-10 * (1.0 + want.abs()),
                    "node {k}[{j}]: {want} vs {got}"
                );
            }
        }
    }

    /// Monte Carlo: draw the horseshoe's factors from the prior and the
    /// coefficients given them, then one block draw of a node from its
    /// conditional; the node's new values must follow its prior again.
    /// Checked for `lambda2` (coefficient role) and `nu` (scale role) on
    /// `P(sqrt(lambda2_0) > q) = 1 - (2 / pi) atan(q)` (half-Cauchy) and
    /// `P(nu_0 > q) = erf(sqrt(1 / q))`, 20 000 draws each, tolerance 4.5
    /// binomial standard errors (false-alarm rate about 1e-5 each).
    #[test]
    fn block_draws_preserve_the_prior() {
        let p = 2;
        let g = horseshoe(p);
        let mut rng = rand::rngs::StdRng::seed_from_u64(17);
        let n = 20_000;
        let qs = [0.3, 1.0, 5.0];
        let mut counts = [[0usize; 3]; 2];
        for _ in 0..n {
            let vals = g.sample_prior(&mut rng).unwrap();
            let refs: Vec<&[f64]> = vals.iter().map(Vec::as_slice).collect();
            let mut d = vec![0.0; p];
            g.product(&refs, &mut d);
            let beta: Vec<f64> = d
                .iter()
                .map(|v| crate::dist::Normal::new(0.0, *v).unwrap().draw(&mut rng))
                .collect();
            for (c, k) in [2usize, 3].into_iter().enumerate() {
                let mut out = vec![0.0; p];
                g.draw(k, &refs, &beta, &d, &mut rng, &mut out).unwrap();
                let x = if k == 2 { out[0].sqrt() } else { out[0] };
                for (t, q) in qs.iter().enumerate() {
                    counts[c][t] += usize::from(x > *q);
                }
            }
        }
        for (c, name) in ["sqrt lambda2", "nu"].iter().enumerate() {
            for (t, q) in qs.iter().enumerate() {
                let want = if c == 0 {
                    1.0 - 2.0 / std::f64::consts::PI * q.atan()
                } else {
                    statrs::function::erf::erf((1.0 / q).sqrt())
                };
                let f = counts[c][t] as f64 / n as f64;
                let se = (want * (1.0 - want) / n as f64).sqrt();
                assert!((f - want).abs() < 4.5 * se, "{name} > {q}: {f} vs {want}");
            }
        }
    }

    #[test]
    fn rejects_malformed_graphs() {
        let bad = [
            vec![node("a", false, ig(1.0, 1.0), Some(0), true)],
            vec![
                node("a", false, ig(1.0, 1.0), Some(1), true),
                node("b", true, ig(1.0, 1.0), None, false),
            ],
            vec![
                node("a", false, FactorPrior::Jeffreys, Some(1), true),
                node("b", false, ig(1.0, 1.0), None, false),
            ],
            vec![node("a", false, ig(1.0, 1.0), None, false)],
            vec![node("a", false, ig(-1.0, 1.0), None, true)],
            vec![
                node("a", false, ig(1.0, 1.0), Some(1), true),
                node("b", false, ig(1.0, 1.0), Some(0), false),
            ],
        ];
        for (t, nodes) in bad.into_iter().enumerate() {
            assert!(FactorGraph::new(nodes, 2).is_err(), "case {t}");
        }
        let j =
            FactorGraph::new(vec![node("v", false, FactorPrior::Jeffreys, None, true)], 2).unwrap();
        assert!(
            j.sample_prior(&mut rand::rngs::StdRng::seed_from_u64(1))
                .is_err()
        );
    }
}
