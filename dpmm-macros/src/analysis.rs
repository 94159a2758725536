//! Conjugacy analysis at compile time: for each random variable, from its
//! prior family and how it appears in its children (a factor of a Normal
//! variance, a factor of an Exponential rate, the coefficients of a linear
//! mean, a DP concentration), pick the closed-form rule that updates it, or
//! report that no rule matches and what would make it samplable. The DP's
//! new-cluster step is matched to a plug-in the same way.

use crate::ast::{Expr, Index, Op, Sample};
use crate::check::{Resolved, Sym};
use crate::ctxt::Ctxt;
use crate::ir::*;
use quote::quote;
use syn::Ident;

/// How a variable appears in one child statement.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Role {
    /// A multiplicative factor of the variance of a Normal child; `usize::MAX`
    /// is the likelihood, otherwise the child's variable index.
    VarianceFactor(usize),
    /// A divisor of the variance of a Normal child (a precision factor).
    PrecisionFactor(usize),
    /// A multiplicative factor of the rate of an Exponential child.
    RateFactor(usize),
    /// A divisor of the scale of an InvGamma child (`InvGamma(a, b / nu)`).
    ScaleDivisor(usize),
    /// The coefficients of the likelihood's linear mean.
    LinearCoef,
    /// The mean of a Normal child (`beta[j] ~ Normal(mu[j], ..)`).
    NormalMean(usize),
    /// The probability of a Bernoulli child (`g[j] ~ Bernoulli(pi)`).
    BernoulliProb(usize),
    /// The DP concentration.
    Concentration,
    /// Anything else (a sum, a divisor, a parameter of a Gamma...).
    Other(usize),
}

const LIK: usize = usize::MAX;

fn strip(e: &Expr) -> &Expr {
    match e {
        Expr::Paren(a, _) => strip(a),
        _ => e,
    }
}

/// Flatten a product/quotient into `(factor, divides)`.
fn factors<'e>(e: &'e Expr, div: bool, out: &mut Vec<(&'e Expr, bool)>) {
    match strip(e) {
        Expr::Bin(a, Op::Mul, b) => {
            factors(a, div, out);
            factors(b, div, out);
        }
        Expr::Bin(a, Op::Div, b) => {
            factors(a, div, out);
            factors(b, !div, out);
        }
        other => out.push((other, div)),
    }
}

fn var_of(r: &Resolved, e: &Expr) -> Option<usize> {
    match strip(e) {
        Expr::Name(n, _) => match r.syms.get(&n.to_string()) {
            Some(Sym::Var(k)) => Some(*k),
            _ => None,
        },
        _ => None,
    }
}

fn mentions(r: &Resolved, e: &Expr, v: usize) -> bool {
    let mut names = Vec::new();
    crate::check::vars_in(e, &mut names);
    names
        .iter()
        .any(|n| r.syms.get(&n.to_string()) == Some(&Sym::Var(v)))
}

/// Split a product into its random factors and the deterministic rest.
/// Random factors `(variable, divides)` and deterministic factors of a product.
type Split<'e> = (Vec<(usize, bool)>, Vec<(&'e Expr, bool)>);

fn split<'e>(r: &Resolved, e: &'e Expr) -> Split<'e> {
    let mut fs = Vec::new();
    factors(e, false, &mut fs);
    let mut random = Vec::new();
    let mut det = Vec::new();
    for (f, d) in fs {
        match var_of(r, f) {
            Some(k) => random.push((k, d)),
            None => det.push((f, d)),
        }
    }
    (random, det)
}

/// Rebuild the deterministic part of a product as one expression (`1` if empty).
fn det_expr(det: &[(&Expr, bool)], span: proc_macro2::Span) -> Expr {
    let mut e = Expr::Num(1.0, span);
    for (f, d) in det {
        e = Expr::Bin(
            Box::new(e),
            if *d { Op::Div } else { Op::Mul },
            Box::new((*f).clone()),
        );
    }
    e
}

fn is_zero(e: &Expr) -> bool {
    matches!(strip(e), Expr::Num(v, _) if *v == 0.0)
}

fn args(s: &Sample) -> &[Expr] {
    s.dist.args.as_deref().unwrap_or(&[])
}

/// Roles of variable `v` in every statement.
fn roles(r: &Resolved, v: usize) -> Vec<Role> {
    let mut out = Vec::new();
    let visit = |s: &Sample, child: usize, out: &mut Vec<Role>| {
        let a = args(s);
        let dist = s.dist.name.to_string();
        for (pos, e) in a.iter().enumerate() {
            if !mentions(r, e, v) {
                continue;
            }
            let single = |divides: bool| {
                let (rand, _) = split(r, e);
                rand.iter().filter(|(k, _)| *k == v).count() == 1
                    && rand.iter().all(|(k, d)| *k != v || *d == divides)
                    && !has_sum_with(r, e, v)
            };
            let single_factor = || single(false);
            let role = match (dist.as_str(), pos) {
                ("Normal", 1) if single_factor() => Role::VarianceFactor(child),
                ("Normal", 1) if single(true) => Role::PrecisionFactor(child),
                ("Normal", 0) if child == LIK => Role::LinearCoef,
                ("Normal", 0) if var_of(r, e) == Some(v) => Role::NormalMean(child),
                ("Bernoulli", 0) if var_of(r, e) == Some(v) => Role::BernoulliProb(child),
                ("Exponential", 0) if single_factor() => Role::RateFactor(child),
                ("InvGamma", 1) if single(true) => Role::ScaleDivisor(child),
                ("DirichletProcess", 0) if var_of(r, e) == Some(v) => Role::Concentration,
                _ => Role::Other(child),
            };
            out.push(role);
        }
    };
    if let Some(l) = r.likelihood {
        visit(l, LIK, &mut out);
    }
    if let Some(dp) = r.dp {
        visit(dp, LIK - 1, &mut out);
    }
    for (k, d) in r.vars.iter().enumerate() {
        visit(d.sample, k, &mut out);
    }
    out
}

/// Whether `v` sits inside a sum or negation (so it is not a pure factor).
fn has_sum_with(r: &Resolved, e: &Expr, v: usize) -> bool {
    match strip(e) {
        Expr::Bin(a, Op::Add | Op::Sub, b) => mentions(r, a, v) || mentions(r, b, v),
        Expr::Bin(a, _, b) => has_sum_with(r, a, v) || has_sum_with(r, b, v),
        Expr::Neg(a, _) => mentions(r, a, v),
        _ => false,
    }
}

fn describe(r: &Resolved, role: &Role) -> String {
    let child = |k: usize| {
        if k == LIK {
            "the likelihood".to_string()
        } else if k == LIK - 1 {
            "the DirichletProcess".to_string()
        } else {
            format!(
                "`{} ~ {}`",
                r.vars[k].sample.lhs, r.vars[k].sample.dist.name
            )
        }
    };
    match role {
        Role::VarianceFactor(k) => format!("a factor of the variance of {}", child(*k)),
        Role::PrecisionFactor(k) => format!("a divisor of the variance of {}", child(*k)),
        Role::RateFactor(k) => format!("a factor of the rate of {}", child(*k)),
        Role::ScaleDivisor(k) => format!("a divisor of the scale of {}", child(*k)),
        Role::LinearCoef => "the coefficients of the likelihood's linear mean".into(),
        Role::NormalMean(k) => format!("the mean of {}", child(*k)),
        Role::BernoulliProb(k) => format!("the probability of {}", child(*k)),
        Role::Concentration => "the DP concentration".into(),
        Role::Other(k) => format!("a non-factor term in {}", child(*k)),
    }
}

/// What would make variable `k`, observed as `role`, samplable: a concrete
/// statement with the user's names that the macro accepts in that place
/// (each suggestion is compiled by a `tests/ui_pass/` case).
fn hint(r: &Resolved, k: usize, role: &Role) -> String {
    let d = &r.vars[k];
    let v = &d.sample.lhs;
    let mixture = r.dp.is_some();
    let i = r
        .traj_index
        .map_or_else(|| "i".to_string(), |i| i.to_string());
    let child_is_coef = |c: usize| c != LIK && c < r.vars.len() && r.vars[c].per_feature;
    match role {
        Role::VarianceFactor(c) if child_is_coef(*c) && d.per_feature && mixture => format!(
            "declare it inside the DirichletProcess block as `{v}[j] ~ Exponential(1.0)` (Bayesian-Lasso rule Exponential x Normal scale; inverse-gamma factors per feature are supported in a regression only in this version){}",
            if r.new_cluster.is_none() {
                ", with `new_cluster = ExactAuxiliary(3);`"
            } else {
                ""
            }
        ),
        Role::VarianceFactor(c) if child_is_coef(*c) && d.per_feature => format!(
            "write `{v}[j] ~ InvGamma(2.0, 1.0)` (rule InvGamma x Normal variance) or `{v}[j] ~ Exponential(1.0)` (Bayesian-Lasso rule Exponential x Normal scale)"
        ),
        Role::VarianceFactor(c) if child_is_coef(*c) && mixture => format!(
            "a global random scale of per-cluster coefficients has no rule in a mixture yet: replace the statement by a fixed value, `hyper {v}: f64 = 1.0;`"
        ),
        Role::VarianceFactor(_) if d.per_cluster => format!(
            "write `{v} ~ InvGamma(2.0, 1.0)` (rule InvGamma x Normal variance; a per-cluster variable needs a proper prior)"
        ),
        Role::VarianceFactor(_) => format!(
            "write `{v} ~ InvGamma(2.0, 1.0)` or `{v} ~ Jeffreys` (rule InvGamma x Normal variance)"
        ),
        Role::PrecisionFactor(_) if !mixture => format!(
            "no rule: a divisor of the likelihood variance is a per-trajectory weight, supported in a DirichletProcess mixture only in this version; remove `{v}` from the variance"
        ),
        Role::PrecisionFactor(_) => format!(
            "declare it on the trajectory plate with a Gamma prior, `{v}[{i}] ~ Gamma(2.0, 2.0)` (rule Gamma x Normal precision)"
        ),
        Role::RateFactor(_) => {
            format!("write `{v} ~ Gamma(1.0, 1.0)` (rule Gamma x Exponential rate)")
        }
        Role::ScaleDivisor(_) => format!(
            "write `{v} ~ InvGamma(0.5, 1.0)` (rule InvGamma x InvGamma scale, the half-Cauchy augmentation)"
        ),
        Role::LinearCoef => {
            format!("write `{v}[j] ~ Normal(0, 1.0)` (rule Normal x linear-Gaussian)")
        }
        Role::NormalMean(_) => format!(
            "write `{v}[j] ~ Normal(0, 1.0)` outside the DirichletProcess block, as the mean of per-cluster coefficients (rule Normal x Normal mean, unequal variances)"
        ),
        Role::BernoulliProb(_) => format!("write `{v} ~ Beta(1.0, 1.0)` (rule Beta x Bernoulli)"),
        Role::Concentration => format!(
            "write `{v} ~ Gamma(1.0, 1.0)` (Escobar-West) or replace the statement by a fixed value, `hyper {v}: f64 = 1.0;`"
        ),
        Role::Other(_) => "use it as a single multiplicative factor of a variance or a rate".into(),
    }
}

/// Build the validated [`Spec`]; errors go to `cx`.
pub fn analyse(r: &Resolved, cx: &mut Ctxt) -> Option<Spec> {
    let input = r.input;
    let lik = r.likelihood?;
    let mut ok = true;
    // Likelihood: y ~ Normal(x * beta, sigma2)
    let mut design: Option<Ident> = None;
    let mut coef_var: Option<usize> = None;
    let mut noise_var: Option<usize> = None;
    let mut weight_var: Option<usize> = None;
    let mut factor_var: Option<usize> = None;
    if lik.dist.name != "Normal" {
        cx.push(syn::Error::new(
            lik.dist.name.span(),
            format!(
                "no registered rule covers a `{}` likelihood; the registered likelihood is linear-Gaussian, `{} ~ Normal(x * beta, sigma2)`",
                lik.dist.name, lik.lhs
            ),
        ));
        return None;
    }
    let la = args(lik);
    if la.len() == 2 {
        if let Expr::Bin(a, Op::Mul, b) = strip(&la[0]) {
            if let Expr::Name(x, _) = strip(a)
                && r.syms.get(&x.to_string()) == Some(&Sym::Data)
            {
                design = Some(x.clone());
            }
            coef_var = var_of(r, b);
        }
        if design.is_none() || coef_var.is_none() {
            cx.push(la[0].range().error(
                "no registered rule matches this mean: the likelihood mean must be linear, `x * beta` (data times a coefficient vector with a Normal prior)",
            ));
            ok = false;
        }
        let (rand, det) = split(r, &la[1]);
        let noise: Vec<usize> = rand.iter().filter(|(_, d)| !d).map(|(k, _)| *k).collect();
        let divisors: Vec<usize> = rand.iter().filter(|(_, d)| *d).map(|(k, _)| *k).collect();
        let weight_ok = match divisors.as_slice() {
            [] => true,
            [k] if r.vars[*k].per_trajectory => {
                weight_var = Some(*k);
                true
            }
            _ => false,
        };
        // `sigma2 * v[c[i]]`: a global noise variance times a per-cluster factor
        let factor_pair = match noise.as_slice() {
            [a, b] if r.dp.is_some() => {
                let (ga, gb) = (is_global(&r.vars[*a]), is_global(&r.vars[*b]));
                let pcl = |k: usize| r.vars[k].per_cluster && !r.vars[k].per_feature;
                if ga && pcl(*b) {
                    Some((*a, *b))
                } else if gb && pcl(*a) {
                    Some((*b, *a))
                } else {
                    None
                }
            }
            _ => None,
        };
        if let Some((g, f)) = factor_pair.filter(|_| det.is_empty() && weight_ok) {
            noise_var = Some(g);
            factor_var = Some(f);
        } else if noise.len() == 1 && det.is_empty() && weight_ok {
            noise_var = Some(noise[0]);
        } else {
            cx.push(la[1].range().error(
                "the likelihood variance must be one variable with a prior, e.g. `sigma2` (or `sigma2[c[i]]` per cluster), optionally divided by a per-trajectory weight, `sigma2 / w[i]`, or, in a mixture, a shared variance times a per-cluster factor, `sigma2 * v[c[i]]`",
            ));
            ok = false;
        }
    }
    if let Some(y) = r.data.first()
        && *y != &lik.lhs
    {
        let _ = y;
    }
    // Rules per variable.
    let mut rules: Vec<Option<Rule>> = vec![None; r.vars.len()];
    for (k, d) in r.vars.iter().enumerate() {
        let rs = roles(r, k);
        let fam = d.sample.dist.name.to_string();
        let all = |f: &dyn Fn(&Role) -> bool| !rs.is_empty() && rs.iter().all(f);
        use Rule::*;
        let rule = match fam.as_str() {
            "Normal" if rs == [Role::LinearCoef] => Some(NormalLinear),
            "Exponential"
                if d.per_feature
                    && rs.len() == 1
                    && matches!(rs[0], Role::VarianceFactor(c) if c != LIK && r.vars[c].per_feature
                        && (is_zero(&args(r.vars[c].sample)[0]) || var_of(r, &args(r.vars[c].sample)[0]).is_some())) =>
            {
                Some(ExponentialScale)
            }
            "InvGamma" | "Jeffreys"
                if all(&|x| matches!(x, Role::VarianceFactor(_))) && !d.per_feature =>
            {
                Some(Variance)
            }
            "InvGamma" | "Jeffreys"
                if all(&|x| {
                    matches!(x, Role::VarianceFactor(c) if *c != LIK && *c < r.vars.len() && r.vars[*c].per_feature)
                        || matches!(x, Role::ScaleDivisor(c) if *c != LIK && *c < r.vars.len())
                }) =>
            {
                Some(Factor)
            }
            "Gamma" if all(&|x| matches!(x, Role::RateFactor(_))) && !d.per_feature => {
                Some(GammaRate)
            }
            "Gamma" if rs == [Role::Concentration] => Some(EscobarWest),
            "Beta"
                if is_global(d)
                    && all(
                        &|x| matches!(x, Role::BernoulliProb(c) if *c < r.vars.len() && r.vars[*c].sample.dist.name == "Bernoulli"),
                    ) =>
            {
                Some(BetaBernoulli)
            }
            "Bernoulli"
                if d.per_feature
                    && d.per_cluster == r.dp.is_some()
                    && all(
                        &|x| matches!(x, Role::Other(c) if *c < r.vars.len() && r.vars[*c].per_feature && r.vars[*c].sample.dist.name == "Normal"),
                    ) =>
            {
                Some(Indicator)
            }
            "Normal"
                if d.per_feature
                    && !d.per_cluster
                    && !d.per_trajectory
                    && r.dp.is_some()
                    && matches!(rs.as_slice(), [Role::NormalMean(c)] if *c < r.vars.len() && r.vars[*c].per_cluster) =>
            {
                Some(SharedMean)
            }
            "Gamma" if d.per_trajectory && rs == [Role::PrecisionFactor(LIK)] => Some(Weights),
            "Gamma" | "InvGamma" | "Exponential" | "Normal"
                if is_global(d)
                    && all(
                        &|x| matches!(x, Role::Other(c) if *c != LIK && *c < r.vars.len() && r.vars[*c].per_trajectory),
                    ) =>
            {
                Some(Slice)
            }
            _ => None,
        };
        match rule {
            Some(rule) => rules[k] = Some(rule),
            None => {
                ok = false;
                if rs.is_empty() {
                    cx.push(d.sample.range.error(format!(
                        "`{}` is not used by the likelihood or by any other prior: nothing observes it",
                        d.sample.lhs
                    )));
                } else {
                    let seen: Vec<String> = rs.iter().map(|x| describe(r, x)).collect();
                    cx.push(d.sample.range.error(format!(
                        "no registered rule updates `{} ~ {}` observed as {}, and no plug-in covers it; to make it samplable, {}",
                        d.sample.lhs,
                        fam,
                        seen.join(" and "),
                        hint(r, k, &rs[0])
                    )));
                }
            }
        }
    }
    if !ok {
        return None;
    }
    let coef_k = coef_var?;
    let noise_k = noise_var?;
    // Coefficients.
    let cd = &r.vars[coef_k];
    let ca = args(cd.sample);
    let mean_k = var_of(r, &ca[0]).filter(|&k| rules[k] == Some(Rule::SharedMean));
    if !is_zero(&ca[0]) && mean_k.is_none() {
        cx.push(ca[0].range().error(format!(
            "no registered rule matches a nonzero prior mean for the coefficients; write `{} ~ Normal(0, {})`",
            crate::shorthand::show_lhs(cd.sample),
            crate::shorthand::show(&ca[1])
        )));
        return None;
    }
    if !cd.per_feature {
        cx.push(cd.sample.range.error(format!(
            "the coefficients are a vector over features: write `{}[j] ~ Normal(0, {})`",
            cd.sample.lhs,
            crate::shorthand::show(&ca[1])
        )));
        return None;
    }
    let (crand, mut cdet) = split(r, &ca[1]);
    let mut spike = None;
    if let Some(at) = cdet
        .iter()
        .position(|(f, _)| first_var(r, f).is_some_and(|k| rules[k] == Some(Rule::Indicator)))
    {
        let (f, div) = cdet.remove(at);
        match (div, parse_spike(r, f)) {
            (false, Some((gk, slab, sp))) => {
                let gs = r.vars[gk].sample;
                match var_of(r, &args(gs)[0]).filter(|&q| rules[q] == Some(Rule::BetaBernoulli)) {
                    Some(q) => {
                        let ps = r.vars[q].sample;
                        spike = Some(crate::ir::SpikeSlab {
                            g: gs.lhs.clone(),
                            pi: ps.lhs.clone(),
                            a: args(ps)[0].clone(),
                            b: args(ps)[1].clone(),
                            slab,
                            spike: sp,
                        });
                    }
                    None => {
                        cx.push(args(gs)[0].range().error(format!(
                            "the inclusion probability of `{}` must be a variable with a Beta prior: write `pi ~ Beta(1.0, 1.0);` and `{}[j] ~ Bernoulli(pi)`",
                            gs.lhs, gs.lhs
                        )));
                        return None;
                    }
                }
            }
            _ => {
                cx.push(f.range().error(
                    "write a spike-and-slab variance factor as `g[j] * 10.0 + (1 - g[j]) * 0.01` (slab factor, then spike factor: numbers or hypers)",
                ));
                return None;
            }
        }
    }
    if let Some(sp) = &spike
        && (crand.iter().any(|(k, _)| *k != noise_k)
            || (r.dp.is_some() && (r.vars[noise_k].per_cluster || factor_var.is_some())))
    {
        cx.push(syn::Error::new(
            sp.g.span(),
            format!(
                "spike-and-slab indicators `{}` are supported with a coefficient variance `sigma2 * (..)` or `(..)` and, in a mixture, a shared noise variance only in this version",
                sp.g
            ),
        ));
        return None;
    }
    let mut scaled = false;
    let mut scales_k = None;
    let mut gscale_k = None;
    let mut factor_ks: Vec<usize> = Vec::new();
    for (k, div) in &crand {
        if *div {
            cx.push(
                ca[1]
                    .range()
                    .error("a random variable cannot divide the prior variance"),
            );
            return None;
        }
        if *k == noise_k {
            scaled = true;
        } else if rules[*k] == Some(Rule::ExponentialScale) {
            scales_k = Some(*k);
        } else if rules[*k] == Some(Rule::Variance) && is_global(&r.vars[*k]) && gscale_k.is_none()
        {
            gscale_k = Some(*k);
        } else if rules[*k] == Some(Rule::Factor)
            || (rules[*k] == Some(Rule::Variance) && is_global(&r.vars[*k]))
        {
            factor_ks.push(*k);
        } else {
            cx.push(ca[1].range().error(format!(
                "no registered rule: `{}` in the coefficient variance must be the noise variance, an Exponential scale `tau2[j]` or one global `InvGamma`/`Jeffreys` scale",
                r.vars[*k].sample.lhs
            )));
            return None;
        }
    }
    // The variance-factor graph: when a factor is per feature with an
    // InvGamma prior, or a factor's prior scale is random, every random
    // factor but the noise (and their scale divisors) is a graph node.
    let scale_is_random = |k: usize| {
        let s = r.vars[k].sample;
        s.dist.name == "InvGamma" && args(s).get(1).is_some_and(|a| first_var(r, a).is_some())
    };
    if (!factor_ks.is_empty() || gscale_k.is_some_and(scale_is_random))
        && let Some(g) = gscale_k.take()
    {
        factor_ks.push(g);
    }
    let factors = factor_graph(r, &rules, factor_ks, cx, &mut ok);
    let gscale = gscale_k.map(|k| {
        let s = r.vars[k].sample;
        GlobalScale {
            name: s.lhs.clone(),
            prior: match s.dist.name.to_string().as_str() {
                "Jeffreys" => NoisePrior::Jeffreys,
                _ => NoisePrior::InvGamma(args(s)[0].clone(), args(s)[1].clone()),
            },
        }
    });
    if let Some(g) = &gscale
        && (scales_k.is_some() || r.dp.is_some())
    {
        cx.push(syn::Error::new(
            g.name.span(),
            format!(
                "a global scale `{}` of the coefficient variance is supported in a regression without Exponential scales only in this version",
                g.name
            ),
        ));
        ok = false;
    }
    let mean = mean_k.map(|k| {
        let s = r.vars[k].sample;
        for a in args(s) {
            if let Some(v) = first_var(r, a) {
                cx.push(a.range().error(format!(
                    "the prior of the shared mean `{}` may use numbers and hypers only, not the random `{}`",
                    s.lhs, r.vars[v].sample.lhs
                )));
                ok = false;
            }
        }
        crate::ir::SharedMean {
            name: s.lhs.clone(),
            m0: args(s)[0].clone(),
            s: args(s)[1].clone(),
        }
    });
    let coef = Coef {
        name: cd.sample.lhs.clone(),
        gscale,
        scaled,
        det: det_expr(&cdet, cd.sample.lhs.span()),
        mean,
        spike,
    };
    // Scales and their rate.
    let mut rate = None;
    let scales = scales_k.map(|k| {
        let s = r.vars[k].sample;
        let (rr, rdet) = split(r, &args(s)[0]);
        let random_rate = !rr.is_empty();
        if let Some((rk, _)) = rr.first() {
            let rs = r.vars[*rk].sample;
            let ga = args(rs);
            rate = Some(RateVar {
                name: rs.lhs.clone(),
                shape: ga[0].clone(),
                rate: ga[1].clone(),
            });
        }
        Scales {
            name: s.lhs.clone(),
            random_rate,
            det: det_expr(&rdet, s.lhs.span()),
        }
    });
    if let Some(f) = factors.iter().find(|f| f.in_coef)
        && (scales.is_some() || r.dp.is_some())
    {
        cx.push(syn::Error::new(
            f.name.span(),
            format!(
                "inverse-gamma variance factors per feature or with a random scale (`{}`) are supported in a regression without Exponential scales or a mixture only in this version",
                f.name
            ),
        ));
        ok = false;
    }
    // Noise.
    let nd = &r.vars[noise_k];
    let prior = match nd.sample.dist.name.to_string().as_str() {
        "Jeffreys" => NoisePrior::Jeffreys,
        _ => NoisePrior::InvGamma(args(nd.sample)[0].clone(), args(nd.sample)[1].clone()),
    };
    let factor = factor_var.and_then(|k| {
        let s = r.vars[k].sample;
        if s.dist.name != "InvGamma" {
            cx.push(s.range.error(format!(
                "a per-cluster factor of the noise variance needs a proper prior (new clusters draw it): write `{} ~ InvGamma(2.0, 1.0)`",
                s.lhs
            )));
            ok = false;
            return None;
        }
        for a in args(s) {
            if let Some(v) = first_var(r, a) {
                cx.push(a.range().error(format!(
                    "the prior of `{}` may use numbers and hypers only, not the random `{}`",
                    s.lhs, r.vars[v].sample.lhs
                )));
                ok = false;
            }
        }
        Some(crate::ir::NoiseFactor {
            name: s.lhs.clone(),
            shape: args(s)[0].clone(),
            scale: args(s)[1].clone(),
        })
    });
    let noise = Noise {
        name: nd.sample.lhs.clone(),
        prior,
        per_cluster: nd.per_cluster,
        factor,
    };
    if let (Some(f), Some(wk)) = (&noise.factor, weight_var) {
        cx.push(syn::Error::new(
            f.name.span(),
            format!(
                "a per-cluster noise factor `{}` together with the weights `{}[i]` is not supported in this version",
                f.name, r.vars[wk].sample.lhs
            ),
        ));
        ok = false;
    }
    if let (Some(mu), Some(wk)) = (&coef.mean, weight_var) {
        cx.push(syn::Error::new(
            mu.name.span(),
            format!(
                "a shared coefficient mean `{}` together with the weights `{}[i]` is not supported in this version",
                mu.name, r.vars[wk].sample.lhs
            ),
        ));
        ok = false;
    }
    // a cluster's noise variance is its own, for the plug-in checks below
    let cluster_noise = nd.per_cluster || noise.factor.is_some();
    // Every random variable must be one of the roles above.
    for (k, d) in r.vars.iter().enumerate() {
        let known = k == coef_k
            || k == noise_k
            || Some(k) == weight_var
            || Some(k) == factor_var
            || Some(k) == mean_k
            || coef
                .spike
                .as_ref()
                .is_some_and(|sp| sp.g == d.sample.lhs || sp.pi == d.sample.lhs)
            || Some(k) == gscale_k
            || factors.iter().any(|f| f.name == d.sample.lhs)
            || rules[k] == Some(Rule::Slice)
            || Some(k) == scales_k
            || rate.as_ref().is_some_and(|x| x.name == d.sample.lhs)
            || rules[k] == Some(Rule::EscobarWest);
        if !known {
            cx.push(d.sample.range.error(format!(
                "`{}` has a rule but the generated sampler cannot place it (supported: coefficients, their exponential scales, one Gamma rate, the noise variance, a per-trajectory weight dividing it, the DP concentration, scalars of the weight's prior)",
                d.sample.lhs
            )));
            ok = false;
        }
    }
    // Per-cluster checks.
    if r.dp.is_none() {
        for d in &r.vars {
            let _ = d;
        }
    } else {
        if !cd.per_cluster {
            cx.push(cd.sample.range.error(format!(
                "in a mixture the coefficients are per cluster: move `{}` into the DirichletProcess block",
                cd.sample.lhs
            )));
            ok = false;
        }
        if let Some(k) = scales_k
            && !r.vars[k].per_cluster
        {
            cx.push(
                r.vars[k]
                    .sample
                    .range
                    .error("the scales of per-cluster coefficients must be per cluster too"),
            );
            ok = false;
        }
    }
    // Per-trajectory weight and the slice-sampled scalars of its prior.
    let slice_ks: Vec<usize> = (0..r.vars.len())
        .filter(|&k| rules[k] == Some(Rule::Slice))
        .collect();
    let slices: Vec<SliceNode> = slice_ks
        .iter()
        .map(|&k| {
            let s = r.vars[k].sample;
            for a in args(s) {
                if let Some(v) = first_var(r, a) {
                    cx.push(a.range().error(format!(
                        "the prior of the slice-sampled `{}` may use numbers and hypers only, not the random `{}`",
                        s.lhs, r.vars[v].sample.lhs
                    )));
                    ok = false;
                }
            }
            SliceNode {
                name: s.lhs.clone(),
                family: s.dist.name.clone(),
                args: args(s).to_vec(),
            }
        })
        .collect();
    let weights = weight_var.map(|k| {
        let s = r.vars[k].sample;
        for a in args(s) {
            let mut names = Vec::new();
            crate::check::vars_in(a, &mut names);
            for n in names {
                if let Some(Sym::Var(v)) = r.syms.get(&n.to_string())
                    && rules[*v] != Some(Rule::Slice)
                {
                    cx.push(syn::Error::new(
                        n.span(),
                        format!(
                            "the prior of the weight `{}` may use numbers, hypers and global scalars with a prior only (`{n}` is on {})",
                            s.lhs,
                            r.vars[*v].plate()
                        ),
                    ));
                    ok = false;
                }
            }
        }
        crate::ir::Weights {
            name: s.lhs.clone(),
            shape: args(s)[0].clone(),
            rate: args(s)[1].clone(),
        }
    });
    if let Some(w) = &weights
        && r.dp.is_none()
    {
        cx.push(syn::Error::new(
            w.name.span(),
            format!(
                "a per-trajectory weight `{}[i]` is supported in a DirichletProcess mixture only in this version",
                w.name
            ),
        ));
        ok = false;
    }
    if nd.per_cluster && matches!(noise.prior, NoisePrior::Jeffreys) {
        cx.push(nd.sample.range.error(format!(
            "a per-cluster noise variance needs a proper prior (new clusters draw it): write `{} ~ InvGamma(2.0, 1.0)`",
            nd.sample.lhs
        )));
        ok = false;
    }
    // DP and plug-in.
    let mut mixture = None;
    if let Some(dp) = r.dp {
        let a = &args(dp)[0];
        let alpha = match var_of(r, a) {
            Some(k) => {
                let s = r.vars[k].sample;
                Alpha::Gamma {
                    name: s.lhs.clone(),
                    shape: args(s)[0].clone(),
                    rate: args(s)[1].clone(),
                }
            }
            None => Alpha::Fixed(a.clone()),
        };
        let scheme = match r.new_cluster {
            Some(nc) => match nc.name.to_string().as_str() {
                "ExactAuxiliary" => {
                    let m = match nc.args.as_deref() {
                        Some([Expr::Num(v, _)]) if *v >= 1.0 && v.fract() == 0.0 => *v as usize,
                        Some([e]) => {
                            cx.push(e.range().error("the number of auxiliary clusters is a positive integer literal, e.g. `ExactAuxiliary(3)`"));
                            ok = false;
                            1
                        }
                        _ => 3,
                    };
                    Scheme::Auxiliary(m)
                }
                "LaplaceMarginal" => {
                    if let Some(w) = &weights {
                        cx.push(nc.range.error(format!(
                            "`LaplaceMarginal` is prepared once from the unweighted data and cannot follow the weights `{}[i]`; write `new_cluster = ExactAuxiliary(3);`",
                            w.name
                        )));
                        ok = false;
                    }
                    if scales.is_none()
                        || !coef.scaled
                        || cluster_noise
                        || coef.mean.is_some()
                        || per_feature_det(r, &coef.det)
                        || scales.as_ref().is_some_and(|s| per_feature_det(r, &s.det))
                    {
                        cx.push(nc.range.error(
                            "`LaplaceMarginal` covers only the paper's prior: `beta[j] ~ Normal(0, sigma2 * tau2[j])`, `tau2[j] ~ Exponential(lambda2 / 2)` with a shared noise variance and no per-feature weights; write `new_cluster = ExactAuxiliary(3);`",
                        ));
                        ok = false;
                    }
                    Scheme::Laplace
                }
                _ => {
                    if cluster_noise {
                        cx.push(nc.range.error(format!(
                            "`GaussianMarginal` needs a shared noise variance; with a per-cluster `{}` write `new_cluster = ExactAuxiliary(3);`",
                            noise.factor.as_ref().map_or(&nd.sample.lhs, |f| &f.name)
                        )));
                        ok = false;
                    }
                    if scales.is_some() {
                        cx.push(nc.range.error(format!(
                            "`GaussianMarginal` needs a Gaussian prior on `{}` with no random scales; with `{}` write `new_cluster = ExactAuxiliary(3);` (or `new_cluster = LaplaceMarginal;` for the paper's Lasso prior)",
                            coef.name,
                            scales.as_ref().map(|s| s.name.to_string()).unwrap_or_default()
                        )));
                        ok = false;
                    }
                    Scheme::Gaussian
                }
            },
            None if scales.is_none() && !cluster_noise && coef.spike.is_none() => Scheme::Gaussian,
            None => {
                cx.push(dp.range.error(format!(
                    "no registered rule gives the DP a closed-form new-cluster probability for this prior on `{}`, and no plug-in covers it: add `new_cluster = ExactAuxiliary(3);` (exact, Neal's Algorithm 8) or `new_cluster = LaplaceMarginal;` (the paper's approximation)",
                    coef.name
                )));
                ok = false;
                Scheme::Auxiliary(3)
            }
        };
        if let (Some(sp), false, Some(nc)) = (
            &coef.spike,
            matches!(scheme, Scheme::Auxiliary(_)),
            r.new_cluster,
        ) {
            cx.push(nc.range.error(format!(
                "with spike-and-slab indicators `{}` per cluster write `new_cluster = ExactAuxiliary(3);`",
                sp.g
            )));
            ok = false;
        }
        mixture = Some(Mixture {
            labels: dp.lhs.clone(),
            alpha,
            scheme,
        });
    }
    if !ok {
        return None;
    }
    // Plan, in sweep order.
    use Rule::*;
    let mut plan = Vec::new();
    if let Some(m) = &mixture {
        let rule = match m.scheme {
            Scheme::Auxiliary(_) => Algorithm8,
            Scheme::Laplace => Algorithm2Laplace,
            Scheme::Gaussian => Algorithm2Gaussian,
        };
        plan.push(PlanEntry {
            variable: m.labels.to_string(),
            rule,
        });
    }
    plan.push(PlanEntry {
        variable: coef.name.to_string(),
        rule: NormalLinear,
    });
    if let Some(mu) = &coef.mean {
        plan.push(PlanEntry {
            variable: mu.name.to_string(),
            rule: SharedMean,
        });
    }
    if let Some(sp) = &coef.spike {
        plan.push(PlanEntry {
            variable: sp.g.to_string(),
            rule: Indicator,
        });
        plan.push(PlanEntry {
            variable: sp.pi.to_string(),
            rule: BetaBernoulli,
        });
    }
    if let Some(s) = &scales {
        plan.push(PlanEntry {
            variable: s.name.to_string(),
            rule: ExponentialScale,
        });
    }
    if let Some(g) = &coef.gscale {
        plan.push(PlanEntry {
            variable: g.name.to_string(),
            rule: CoefScale,
        });
    }
    for f in &factors {
        let jeffreys = f.prior.is_none();
        plan.push(PlanEntry {
            variable: f.name.to_string(),
            rule: if f.in_coef {
                FactorVariance(jeffreys)
            } else {
                FactorScale(jeffreys)
            },
        });
    }
    plan.push(PlanEntry {
        variable: noise.name.to_string(),
        rule: Variance,
    });
    if let Some(f) = &noise.factor {
        plan.push(PlanEntry {
            variable: f.name.to_string(),
            rule: NoiseFactor,
        });
    }
    if let Some(w) = &weights {
        plan.push(PlanEntry {
            variable: w.name.to_string(),
            rule: Weights,
        });
    }
    if let Some(rv) = &rate {
        plan.push(PlanEntry {
            variable: rv.name.to_string(),
            rule: GammaRate,
        });
    }
    if let Some(Mixture {
        alpha: Alpha::Gamma { name, .. },
        ..
    }) = &mixture
    {
        plan.push(PlanEntry {
            variable: name.to_string(),
            rule: EscobarWest,
        });
    }
    for sl in &slices {
        plan.push(PlanEntry {
            variable: sl.name.to_string(),
            rule: Slice,
        });
    }
    let krate = match r.krate {
        Some(p) => quote!(#p),
        None => quote!(::dpmm),
    };
    let hypers = r
        .hypers
        .iter()
        .map(|h| Hyper {
            name: h.name.clone(),
            per_feature: h.index.is_some(),
            default: h.default.clone().unwrap_or(Expr::Num(0.0, h.name.span())),
        })
        .collect();
    let _ = Index::Var;
    Some(Spec {
        attrs: input.attrs.clone(),
        vis: input.vis.clone(),
        name: input.name.clone(),
        krate,
        hypers,
        y: lik.lhs.clone(),
        x: design?,
        noise,
        rate,
        scales,
        coef,
        mixture,
        weights,
        slices,
        factors,
        plan,
        expansions: Vec::new(),
    })
}

/// The variance-factor graph from the coefficient factors `ks` and, walking
/// up, the variables dividing their priors' scales; nodes in declaration
/// order. Errors (at the prior's argument) for a shape that is not
/// deterministic or a scale that is not `det` or `det / node`.
fn factor_graph(
    r: &Resolved,
    rules: &[Option<Rule>],
    mut ks: Vec<usize>,
    cx: &mut Ctxt,
    ok: &mut bool,
) -> Vec<FactorIr> {
    let in_coef: Vec<usize> = ks.clone();
    let mut parent_of: Vec<(usize, Option<usize>)> = Vec::new();
    let mut at = 0;
    while at < ks.len() {
        let k = ks[at];
        at += 1;
        let s = r.vars[k].sample;
        let mut parent = None;
        if s.dist.name == "InvGamma" {
            let a = args(s);
            if let Some(v) = first_var(r, &a[0]) {
                cx.push(a[0].range().error(format!(
                    "the shape of `{}`'s prior may use numbers and hypers only, not the random `{}`",
                    s.lhs, r.vars[v].sample.lhs
                )));
                *ok = false;
            }
            let (rand, _) = split(r, &a[1]);
            match rand.as_slice() {
                [] => {}
                [(q, true)]
                    if matches!(rules[*q], Some(Rule::Factor | Rule::Variance))
                        && !has_sum_with(r, &a[1], *q) =>
                {
                    parent = Some(*q);
                    if !ks.contains(q) {
                        ks.push(*q);
                    }
                }
                _ => {
                    cx.push(a[1].range().error(format!(
                        "the scale of `{}`'s prior may be a number or a number divided by one variable with an InvGamma prior, e.g. `InvGamma(0.5, 1 / nu)`",
                        s.lhs
                    )));
                    *ok = false;
                }
            }
        }
        parent_of.push((k, parent));
    }
    let mut order: Vec<usize> = ks.clone();
    order.sort_unstable();
    let pos = |k: usize| order.iter().position(|&x| x == k);
    order
        .iter()
        .map(|&k| {
            let d = &r.vars[k];
            let s = d.sample;
            let parent = parent_of
                .iter()
                .find(|(x, _)| *x == k)
                .and_then(|(_, q)| q.and_then(pos));
            let prior = (s.dist.name == "InvGamma").then(|| {
                let a = args(s);
                let (_, det) = split(r, &a[1]);
                (a[0].clone(), det_expr(&det, s.lhs.span()))
            });
            FactorIr {
                name: s.lhs.clone(),
                per_feature: d.per_feature,
                prior,
                parent,
                in_coef: in_coef.contains(&k),
            }
        })
        .collect()
}

/// A variable on the global plate (not per feature, cluster or trajectory).
fn is_global(d: &crate::check::VarDecl) -> bool {
    !d.per_feature && !d.per_cluster && !d.per_trajectory
}

/// The first random variable an expression mentions.
fn first_var(r: &Resolved, e: &Expr) -> Option<usize> {
    let mut names = Vec::new();
    crate::check::vars_in(e, &mut names);
    names.iter().find_map(|n| match r.syms.get(&n.to_string()) {
        Some(Sym::Var(k)) => Some(*k),
        _ => None,
    })
}

/// Whether a deterministic expression uses a per-feature hyper.
fn per_feature_det(r: &Resolved, e: &Expr) -> bool {
    let mut names = Vec::new();
    crate::check::vars_in(e, &mut names);
    names.iter().any(|n| {
        matches!(
            r.syms.get(&n.to_string()),
            Some(Sym::Hyper {
                per_feature: true,
                ..
            })
        )
    })
}

/// `g[j] * slab + (1 - g[j]) * spike` (either order, the factors in any
/// order): the indicator and the two deterministic factors.
fn parse_spike(r: &Resolved, e: &Expr) -> Option<(usize, Expr, Expr)> {
    let Expr::Bin(a, Op::Add, b) = strip(e) else {
        return None;
    };
    // one side: `g * det`; the other: `(1 - g) * det`
    let side = |x: &Expr, complement: bool| -> Option<(usize, Expr)> {
        let mut fs = Vec::new();
        factors(x, false, &mut fs);
        let mut g = None;
        let mut rest = Vec::new();
        for (f, d) in fs {
            let k = if complement {
                match strip(f) {
                    Expr::Bin(one, Op::Sub, gv) if matches!(strip(one), Expr::Num(v, _) if *v == 1.0) => {
                        var_of(r, gv)
                    }
                    _ => None,
                }
            } else {
                var_of(r, f)
            };
            match k {
                Some(k) if g.is_none() && !d => g = Some(k),
                _ if first_var(r, f).is_none() => rest.push((f, d)),
                _ => return None,
            }
        }
        Some((g?, det_expr(&rest, proc_macro2::Span::call_site())))
    };
    for (x, y) in [(a, b), (b, a)] {
        if let (Some((g1, slab)), Some((g0, spike))) = (side(x, false), side(y, true))
            && g1 == g0
        {
            return Some((g1, slab, spike));
        }
    }
    None
}
