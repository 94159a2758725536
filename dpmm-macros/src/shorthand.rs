//! Shorthand distributions, expanded to their scale mixtures before name
//! resolution, so the checks and the conjugacy analysis see only the
//! distributions they have rules for (and every message about an expanded
//! node is at the user's shorthand tokens):
//!
//! - Student-t noise, `y[i] ~ StudentT(nu, mean, s2)` (`s2` the squared
//!   scale), is `w_y[i] ~ Gamma(nu / 2, nu / 2); y[i] ~ Normal(mean, s2 /
//!   w_y[i])`: a Gamma mixture of Normals (Andrews & Mallows 1974; Geweke
//!   1993), one weight per trajectory.
//! - A Laplace prior, `beta[j] ~ Laplace(0, b2)` with `b2 = n / d` the
//!   squared scale (a product `n` over a product `d`), is `tau2_beta[j] ~
//!   Exponential(d / 2); beta[j] ~ Normal(0, n * tau2_beta[j])`: an
//!   exponential mixture of Normals (Andrews & Mallows 1974), the Bayesian
//!   Lasso's hierarchy when `b2 = sigma2 / lambda2` (Park & Casella 2008,
//!   Eq. 2). Moving the divisor into the rate is exact: if `t ~ Exp(1 / 2)`
//!   then `t / d ~ Exp(d / 2)`.
//!
//! - A half-Cauchy on a variance, `lambda2[j] ~ HalfCauchy(A)` (declaring
//!   `lambda2_j = lambda_j^2` with `lambda_j ~ C+(0, A)`, the DSL's variables
//!   being variances), is `nu_lambda2[j] ~ InvGamma(0.5, 1 / (A * A));
//!   lambda2[j] ~ InvGamma(0.5, 1 / nu_lambda2[j])` (Makalic & Schmidt 2016,
//!   Eq. 2): the horseshoe's local and global scales.
//!
//! Each expansion is recorded ([`Expansion`]) so `PLAN` and the rustdoc show
//! it next to the generated variable.

use crate::ast::{Call, Expr, Index, ModelInput, Op, Range, Sample, Stmt};
use crate::ctxt::Ctxt;
use syn::Ident;

/// The shorthands: name, parameter names.
pub const SHORTHANDS: &[(&str, &[&str])] = &[
    ("StudentT", &["degrees of freedom", "mean", "squared scale"]),
    ("Laplace", &["mean", "squared scale"]),
    ("HalfCauchy", &["scale"]),
];

/// One expanded shorthand: the variable it introduced and the expansion, as
/// text for `PLAN` and the docs.
pub struct Expansion {
    /// The variable the expansion introduced (`w_y`, `tau2_beta`).
    pub variable: String,
    /// `statement => statement; statement`.
    pub text: String,
}

/// Expand every shorthand of `input` in place; errors go to `cx`.
pub fn expand(input: &mut ModelInput, cx: &mut Ctxt) -> Vec<Expansion> {
    let data: Vec<String> = input
        .stmts
        .iter()
        .filter_map(|s| match s {
            Stmt::Data(v) => Some(v.iter().map(ToString::to_string).collect::<Vec<_>>()),
            _ => None,
        })
        .flatten()
        .collect();
    let mut names = Vec::new();
    for s in &input.stmts {
        match s {
            Stmt::Hyper(hs) => names.extend(hs.iter().map(|h| h.name.to_string())),
            Stmt::Data(v) => names.extend(v.iter().map(ToString::to_string)),
            Stmt::Sample(s) => collect_names(s, &mut names),
            _ => {}
        }
    }
    let mut out = Vec::new();
    let stmts = std::mem::take(&mut input.stmts);
    for st in stmts {
        match st {
            Stmt::Sample(s) => {
                for e in expand_sample(s, &data, &names, cx, &mut out) {
                    input.stmts.push(Stmt::Sample(e));
                }
            }
            other => input.stmts.push(other),
        }
    }
    out
}

fn collect_names(s: &Sample, names: &mut Vec<String>) {
    names.push(s.lhs.to_string());
    for b in s.block.iter().flatten() {
        collect_names(b, names);
    }
}

/// The statements `s` expands to (itself when it is not a shorthand; its
/// DP block expanded).
fn expand_sample(
    mut s: Sample,
    data: &[String],
    names: &[String],
    cx: &mut Ctxt,
    out: &mut Vec<Expansion>,
) -> Vec<Sample> {
    if let Some(block) = s.block.take() {
        let mut inner = Vec::new();
        for b in block {
            inner.extend(expand_sample(b, data, names, cx, out));
        }
        s.block = Some(inner);
        return vec![s];
    }
    let dist = s.dist.name.to_string();
    let Some((_, params)) = SHORTHANDS.iter().find(|(n, _)| *n == dist) else {
        return vec![s];
    };
    let args = s.dist.args.clone().unwrap_or_default();
    if args.len() != params.len() {
        cx.push(s.dist.range.error(format!(
            "`{dist}` takes {} parameter{} ({}), found {}",
            params.len(),
            if params.len() == 1 { "" } else { "s" },
            params.join(", "),
            args.len()
        )));
        return vec![neutral(s, &[])];
    }
    let is_lik = data.contains(&s.lhs.to_string());
    match (dist.as_str(), is_lik) {
        ("StudentT", true) => student_t(s, args, names, cx, out),
        ("Laplace", false) => laplace(s, args, names, cx, out),
        ("HalfCauchy", false) => half_cauchy(s, args, names, out),
        ("HalfCauchy", true) => {
            cx.push(s.range.error(format!(
                "`HalfCauchy` is a prior on a variance (`lambda2[j] ~ HalfCauchy(1.0)` for a half-Cauchy `lambda_j`), not a likelihood; write `{} ~ Normal({}, sigma2)`",
                show_lhs(&s),
                show(&args[0]),
            )));
            vec![neutral(s, &[])]
        }
        ("StudentT", false) => {
            cx.push(s.range.error(format!(
                "`StudentT` is a shorthand for Student-t noise of the likelihood only; a Student-t prior on `{}` would need an InvGamma scale per coefficient, which no registered rule updates yet: for a heavy-tailed prior write `{} ~ Laplace({}, {})` (Bayesian-Lasso scales)",
                s.lhs,
                show_lhs(&s),
                show(&args[1]),
                show(&args[2]),
            )));
            vec![neutral(s, &args[1..])]
        }
        _ => {
            cx.push(s.range.error(format!(
                "Laplace noise of the likelihood `{}` would be a scale mixture per row, and per-row weights are not supported yet; for heavy-tailed noise write `{} ~ StudentT(4, {}, {})` (one weight per trajectory)",
                s.lhs,
                show_lhs(&s),
                show(&args[0]),
                show(&args[1]),
            )));
            vec![neutral(s, &args)]
        }
    }
}

/// After an error at a shorthand: the statement as `Normal(mean, variance)`
/// from `args` (or `Normal(0, 1)`), so the checks of the other statements
/// still run without a second error at this one.
fn neutral(mut s: Sample, args: &[Expr]) -> Sample {
    let span = s.dist.name.span();
    let args = match args {
        [m, v, ..] => vec![m.clone(), v.clone()],
        _ => vec![Expr::Num(0.0, span), Expr::Num(1.0, span)],
    };
    s.dist = call("Normal", span, args, s.dist.range);
    s
}

/// A fresh name `{prefix}_{base}` (with trailing `_` until it is unused).
fn fresh(prefix: &str, base: &Ident, names: &[String]) -> Ident {
    let mut n = format!("{prefix}_{base}");
    while names.contains(&n) {
        n.push('_');
    }
    Ident::new(&n, base.span())
}

fn student_t(
    mut s: Sample,
    args: Vec<Expr>,
    names: &[String],
    cx: &mut Ctxt,
    out: &mut Vec<Expansion>,
) -> Vec<Sample> {
    let Some(Index::Var(i)) = s.index.clone() else {
        cx.push(s.range.error(format!(
            "Student-t noise has one weight per trajectory: index the likelihood by the trajectory, `{}[i] ~ StudentT(nu, x[i] * beta[c[i]], sigma2)`",
            s.lhs
        )));
        return vec![neutral(s, &args[1..])];
    };
    let span = s.dist.name.span();
    let w = fresh("w", &s.lhs, names);
    let Ok([nu, mean, s2]) = <[Expr; 3]>::try_from(args) else {
        return vec![s]; // arity checked by the caller
    };
    let half_nu = || {
        Expr::Bin(
            Box::new(paren(nu.clone())),
            Op::Div,
            Box::new(Expr::Num(2.0, span)),
        )
    };
    let weight = Sample {
        lhs: w.clone(),
        index: Some(Index::Var(i.clone())),
        dist: call("Gamma", span, vec![half_nu(), half_nu()], s.dist.range),
        block: None,
        range: s.range,
    };
    let wi = Expr::Name(w.clone(), Some(Index::Var(i)));
    let var = Expr::Bin(Box::new(paren(s2)), Op::Div, Box::new(wi));
    let before = show_sample(&s);
    s.dist = call("Normal", span, vec![mean, var], s.dist.range);
    out.push(Expansion {
        variable: w.to_string(),
        text: format!(
            "`{before}` => `{}; {}`",
            show_sample(&weight),
            show_sample(&s)
        ),
    });
    let _ = cx;
    vec![weight, s]
}

fn laplace(
    mut s: Sample,
    args: Vec<Expr>,
    names: &[String],
    cx: &mut Ctxt,
    out: &mut Vec<Expansion>,
) -> Vec<Sample> {
    let Some(index) = s.index.clone() else {
        cx.push(s.range.error(format!(
            "a Laplace prior is a scale mixture with one scale per coefficient: index it by the feature, `{}[j] ~ Laplace({})`",
            s.lhs,
            args.iter().map(show).collect::<Vec<_>>().join(", ")
        )));
        return vec![neutral(s, &args)];
    };
    let span = s.dist.name.span();
    let tau = fresh("tau2", &s.lhs, names);
    let Ok([mean, b2]) = <[Expr; 2]>::try_from(args.clone()) else {
        return vec![s]; // arity checked by the caller
    };
    let mut fs = Vec::new();
    factors(&b2, false, &mut fs);
    let (num, den): (Vec<_>, Vec<_>) = fs.into_iter().partition(|(_, d)| !d);
    let product = |v: Vec<(Expr, bool)>| {
        v.into_iter()
            .map(|(e, _)| e)
            .reduce(|a, b| Expr::Bin(Box::new(a), Op::Mul, Box::new(b)))
    };
    let rate = match product(den) {
        Some(d) => Expr::Bin(Box::new(d), Op::Div, Box::new(Expr::Num(2.0, span))),
        None => Expr::Num(0.5, span),
    };
    let scale = Sample {
        lhs: tau.clone(),
        index: Some(index.clone()),
        dist: call("Exponential", span, vec![rate], s.dist.range),
        block: None,
        range: s.range,
    };
    let ti = Expr::Name(tau.clone(), Some(index));
    let var = match product(num) {
        Some(n) => Expr::Bin(Box::new(n), Op::Mul, Box::new(ti)),
        None => ti,
    };
    let before = show_sample(&s);
    s.dist = call("Normal", span, vec![mean, var], s.dist.range);
    out.push(Expansion {
        variable: tau.to_string(),
        text: format!(
            "`{before}` => `{}; {}`",
            show_sample(&scale),
            show_sample(&s)
        ),
    });
    let _ = cx;
    vec![scale, s]
}

fn half_cauchy(
    mut s: Sample,
    args: Vec<Expr>,
    names: &[String],
    out: &mut Vec<Expansion>,
) -> Vec<Sample> {
    let span = s.dist.name.span();
    let nu = fresh("nu", &s.lhs, names);
    let a = paren(args[0].clone());
    let a2 = Expr::Bin(Box::new(a.clone()), Op::Mul, Box::new(a));
    let r = a2.range();
    let aux_scale = Expr::Bin(
        Box::new(Expr::Num(1.0, span)),
        Op::Div,
        Box::new(Expr::Paren(Box::new(a2), r)),
    );
    let aux = Sample {
        lhs: nu.clone(),
        index: s.index.clone(),
        dist: call(
            "InvGamma",
            span,
            vec![Expr::Num(0.5, span), aux_scale],
            s.dist.range,
        ),
        block: None,
        range: s.range,
    };
    let nu_at = Expr::Name(nu.clone(), s.index.clone());
    let scale = Expr::Bin(Box::new(Expr::Num(1.0, span)), Op::Div, Box::new(nu_at));
    let before = show_sample(&s);
    s.dist = call(
        "InvGamma",
        span,
        vec![Expr::Num(0.5, span), scale],
        s.dist.range,
    );
    out.push(Expansion {
        variable: nu.to_string(),
        text: format!("`{before}` => `{}; {}`", show_sample(&aux), show_sample(&s)),
    });
    vec![aux, s]
}

fn call(name: &str, span: proc_macro2::Span, args: Vec<Expr>, range: Range) -> Call {
    Call {
        name: Ident::new(name, span),
        args: Some(args),
        range,
    }
}

/// `(e)` unless `e` is a single name or number.
fn paren(e: Expr) -> Expr {
    match e {
        Expr::Num(..) | Expr::Name(..) | Expr::Paren(..) => e,
        other => {
            let r = other.range();
            Expr::Paren(Box::new(other), r)
        }
    }
}

/// Flatten a product/quotient into `(factor, divides)` (parentheses kept
/// around anything that is not a product).
fn factors(e: &Expr, div: bool, out: &mut Vec<(Expr, bool)>) {
    match e {
        Expr::Paren(a, _) if matches!(**a, Expr::Bin(_, Op::Mul | Op::Div, _)) => {
            factors(a, div, out)
        }
        Expr::Bin(a, Op::Mul, b) => {
            factors(a, div, out);
            factors(b, div, out);
        }
        Expr::Bin(a, Op::Div, b) => {
            factors(a, div, out);
            factors(b, !div, out);
        }
        other => out.push((paren(other.clone()), div)),
    }
}

/// Source text of a statement's left-hand side, with its index.
pub fn show_lhs(s: &Sample) -> String {
    match &s.index {
        None => s.lhs.to_string(),
        Some(i) => format!("{}[{}]", s.lhs, show_index(i)),
    }
}

fn show_index(i: &Index) -> String {
    match i {
        Index::Var(k) => k.to_string(),
        Index::Nested(c, k) => format!("{c}[{k}]"),
    }
}

/// Source text of a statement (without its `;`).
pub fn show_sample(s: &Sample) -> String {
    let args = s
        .dist
        .args
        .as_ref()
        .map(|a| format!("({})", a.iter().map(show).collect::<Vec<_>>().join(", ")))
        .unwrap_or_default();
    format!("{} ~ {}{args}", show_lhs(s), s.dist.name)
}

/// Source text of an expression, with its indices.
pub fn show(e: &Expr) -> String {
    match e {
        Expr::Num(v, _) => format!("{v}"),
        Expr::Name(n, None) => n.to_string(),
        Expr::Name(n, Some(i)) => format!("{n}[{}]", show_index(i)),
        Expr::Bin(a, op, b) => {
            let o = match op {
                Op::Add => "+",
                Op::Sub => "-",
                Op::Mul => "*",
                Op::Div => "/",
            };
            format!("{} {o} {}", show(a), show(b))
        }
        Expr::Neg(a, _) => format!("-{}", show(a)),
        Expr::Paren(a, _) => format!("({})", show(a)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn expanded(src: &str) -> (Vec<String>, Vec<String>, Vec<String>) {
        let mut m: ModelInput = syn::parse_str(src).expect("parses");
        let mut cx = Ctxt::default();
        let ex = expand(&mut m, &mut cx);
        let mut stmts = Vec::new();
        fn walk(s: &Sample, out: &mut Vec<String>) {
            out.push(show_sample(s));
            for b in s.block.iter().flatten() {
                walk(b, out);
            }
        }
        for s in &m.stmts {
            if let Stmt::Sample(s) = s {
                walk(s, &mut stmts);
            }
        }
        let errs = match cx.finish() {
            Ok(()) => Vec::new(),
            Err(e) => e.into_iter().map(|e| e.to_string()).collect(),
        };
        (stmts, ex.into_iter().map(|e| e.text).collect(), errs)
    }

    #[test]
    fn student_t_noise_becomes_gamma_weights() {
        let (s, ex, errs) = expanded(
            "model M { data y, x; sigma2 ~ Jeffreys; c[i] ~ DirichletProcess(1.0) { beta[j] ~ Normal(0, sigma2); }
             y[i] ~ StudentT(nu + 1, x[i] * beta[c[i]], sigma2); }",
        );
        assert!(errs.is_empty(), "{errs:?}");
        assert!(
            s.contains(&"w_y[i] ~ Gamma((nu + 1) / 2, (nu + 1) / 2)".to_string()),
            "{s:?}"
        );
        assert!(
            s.contains(&"y[i] ~ Normal(x[i] * beta[c[i]], sigma2 / w_y[i])".to_string()),
            "{s:?}"
        );
        assert_eq!(ex.len(), 1);
        assert!(
            ex[0].starts_with("`y[i] ~ StudentT(nu + 1, x[i] * beta[c[i]], sigma2)` => `w_y[i]")
        );
    }

    #[test]
    fn laplace_prior_becomes_exponential_scales_in_its_block() {
        let (s, ex, errs) = expanded(
            "model M { data y, x; sigma2 ~ Jeffreys; lambda2 ~ Gamma(1, 1); c[i] ~ DirichletProcess(1.0) {
               beta[j] ~ Laplace(0, 2 * sigma2 / lambda2); }
             y[i] ~ Normal(x[i] * beta[c[i]], sigma2); }",
        );
        assert!(errs.is_empty(), "{errs:?}");
        // the scale sits in the DP block, right before the coefficient
        let k = s
            .iter()
            .position(|v| v == "tau2_beta[j] ~ Exponential(lambda2 / 2)")
            .expect("scale");
        assert_eq!(s[k + 1], "beta[j] ~ Normal(0, 2 * sigma2 * tau2_beta[j])");
        assert_eq!(ex.len(), 1);
        // no divisor: the standard Laplace(0, b) mixture, Exp(1/2)
        let (s, _, _) = expanded(
            "model M { data y, x; sigma2 ~ Jeffreys; tau2_beta ~ Jeffreys; beta[j] ~ Laplace(0, 3); y ~ Normal(x * beta, sigma2); }",
        );
        assert!(
            s.contains(&"tau2_beta_[j] ~ Exponential(0.5)".to_string()),
            "{s:?}"
        );
        assert!(
            s.contains(&"beta[j] ~ Normal(0, 3 * tau2_beta_[j])".to_string()),
            "{s:?}"
        );
    }

    #[test]
    fn half_cauchy_becomes_two_inverse_gammas() {
        let (s, ex, errs) = expanded(
            "model M { data y, x; sigma2 ~ Jeffreys; tau2 ~ HalfCauchy(a + 1); lambda2[j] ~ HalfCauchy(1.0);
             beta[j] ~ Normal(0, sigma2 * tau2 * lambda2[j]); y ~ Normal(x * beta, sigma2); }",
        );
        assert!(errs.is_empty(), "{errs:?}");
        for want in [
            "nu_tau2 ~ InvGamma(0.5, 1 / ((a + 1) * (a + 1)))",
            "tau2 ~ InvGamma(0.5, 1 / nu_tau2)",
            "nu_lambda2[j] ~ InvGamma(0.5, 1 / (1 * 1))",
            "lambda2[j] ~ InvGamma(0.5, 1 / nu_lambda2[j])",
        ] {
            assert!(s.contains(&want.to_string()), "{want}: {s:?}");
        }
        assert_eq!(ex.len(), 2);
    }

    #[test]
    fn misplaced_shorthands_are_errors() {
        let (_, _, errs) = expanded(
            "model M { data y, x; sigma2 ~ Jeffreys; beta[j] ~ StudentT(3, 0, 1); y[i] ~ Laplace(x * beta, sigma2); u ~ Laplace(0, 1); v[j] ~ Laplace(0); }",
        );
        assert_eq!(errs.len(), 4, "{errs:?}");
        assert!(errs[0].contains("likelihood only"));
        assert!(errs[1].contains("per row"));
        assert!(errs[2].contains("index it by the feature"));
        assert!(errs[3].contains("takes 2 parameters"));
    }
}
