//! Name resolution and structural checks: duplicates, undefined names,
//! variables without a prior, distributions and their arity, indices, the
//! likelihood, and cycles. Every problem is pushed to the [`Ctxt`] at the
//! user's tokens; nothing returns early, so all errors are reported at once.

use crate::ast::{Call, Expr, HyperItem, Index, ModelInput, Sample, Stmt};
use crate::ctxt::Ctxt;
use std::collections::HashMap;
use syn::Ident;

/// A known distribution: name, parameter names.
pub const DISTRIBUTIONS: &[(&str, &[&str])] = &[
    ("Normal", &["mean", "variance"]),
    ("Gamma", &["shape", "rate"]),
    ("InvGamma", &["shape", "scale"]),
    ("Exponential", &["rate"]),
    ("Jeffreys", &[]),
    ("DirichletProcess", &["concentration"]),
    ("Beta", &["alpha", "beta"]),
    ("Bernoulli", &["p"]),
];

/// A well-formed call of each distribution in [`DISTRIBUTIONS`], quoted by
/// the arity error (each is accepted by the macro: `tests/ui_pass/`).
pub const EXAMPLES: &[(&str, &str)] = &[
    ("Normal", "Normal(0, 1.0)"),
    ("Gamma", "Gamma(2.0, 1.0)"),
    ("InvGamma", "InvGamma(2.0, 1.0)"),
    ("Exponential", "Exponential(1.0)"),
    ("Jeffreys", "Jeffreys"),
    ("DirichletProcess", "DirichletProcess(1.0)"),
    ("Beta", "Beta(1.0, 1.0)"),
    ("Bernoulli", "Bernoulli(0.5)"),
];

/// A known new-cluster plug-in: name, (min, max) arguments, what it needs.
pub const PLUGINS: &[(&str, usize, usize)] = &[
    ("ExactAuxiliary", 0, 1),
    ("LaplaceMarginal", 0, 0),
    ("GaussianMarginal", 0, 0),
];

/// What a name refers to.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Sym {
    /// A hyper (per feature or not; with a default or not).
    Hyper {
        /// `w[j]`.
        per_feature: bool,
        /// Has `= value`.
        has_default: bool,
    },
    /// Data.
    Data,
    /// A random variable: index into [`Resolved::vars`].
    Var(usize),
    /// The DP labels.
    Labels,
}

/// A random variable's declaration.
pub struct VarDecl<'a> {
    /// Its statement.
    pub sample: &'a Sample,
    /// Declared inside the DP block (one per cluster).
    pub per_cluster: bool,
    /// Declared with a feature index (`tau2[j]`).
    pub per_feature: bool,
    /// Declared with the trajectory index (`w[i]`, `i` bound by the labels
    /// `c[i]` or the likelihood `y[i]`): one per trajectory.
    pub per_trajectory: bool,
}

impl VarDecl<'_> {
    /// The plate of the variable, for messages.
    pub fn plate(&self) -> &'static str {
        if self.per_trajectory {
            "the trajectory plate"
        } else if self.per_cluster && self.per_feature {
            "the cluster x feature plate"
        } else if self.per_cluster {
            "the cluster plate"
        } else if self.per_feature {
            "the feature plate"
        } else {
            "the global plate"
        }
    }
}

/// The result of resolution, for the analysis.
pub struct Resolved<'a> {
    /// The input.
    pub input: &'a ModelInput,
    /// Symbols.
    pub syms: HashMap<String, Sym>,
    /// Hypers, in order.
    pub hypers: Vec<&'a HyperItem>,
    /// Random variables, in order.
    pub vars: Vec<VarDecl<'a>>,
    /// The DP statement, if any.
    pub dp: Option<&'a Sample>,
    /// The likelihood.
    pub likelihood: Option<&'a Sample>,
    /// Data names `(y, x)` as declared.
    pub data: Vec<&'a Ident>,
    /// `new_cluster = ...`.
    pub new_cluster: Option<&'a Call>,
    /// `crate = path`.
    pub krate: Option<&'a syn::Path>,
    /// The trajectory index (`i`), bound by the DP labels `c[i]` or by the
    /// likelihood `y[i]`.
    pub traj_index: Option<&'a Ident>,
}

/// Where an expression sits, for resolution messages.
#[derive(Clone, Copy)]
struct Place<'a> {
    /// The feature index of the statement (`j` in `tau2[j] ~ ...`).
    feature: Option<&'a Ident>,
    /// Inside the DP block.
    in_cluster: bool,
    /// In the likelihood.
    likelihood: bool,
    /// The DP's trajectory index and labels (`c[i]`).
    labels: Option<(&'a Ident, &'a Ident)>,
}

/// Resolve and check `input`.
pub fn resolve<'a>(input: &'a ModelInput, cx: &mut Ctxt) -> Resolved<'a> {
    let mut r = Resolved {
        input,
        syms: HashMap::new(),
        hypers: Vec::new(),
        vars: Vec::new(),
        dp: None,
        likelihood: None,
        data: Vec::new(),
        new_cluster: None,
        krate: None,
        traj_index: None,
    };
    let mut first: HashMap<String, proc_macro2::Span> = HashMap::new();
    let mut define = |r: &mut Resolved<'a>, cx: &mut Ctxt, name: &Ident, sym: Sym| {
        let key = name.to_string();
        if let Some(prev) = first.get(&key) {
            cx.push(syn::Error::new(
                name.span(),
                format!("`{key}` is defined twice in this model"),
            ));
            cx.push(syn::Error::new(
                *prev,
                format!("first definition of `{key}`"),
            ));
        } else {
            first.insert(key.clone(), name.span());
            r.syms.insert(key, sym);
        }
    };
    // Pass 1: declarations.
    let mut samples: Vec<(&'a Sample, bool)> = Vec::new();
    for st in &input.stmts {
        match st {
            Stmt::Hyper(items) => {
                for h in items {
                    if let Some(ty) = &h.ty
                        && ty != "f64"
                    {
                        cx.push(syn::Error::new(
                            ty.span(),
                            format!("hyperparameters are `f64`, not `{ty}`"),
                        ));
                    }
                    let sym = Sym::Hyper {
                        per_feature: h.index.is_some(),
                        has_default: h.default.is_some(),
                    };
                    define(&mut r, cx, &h.name, sym);
                    r.hypers.push(h);
                }
            }
            Stmt::Data(names) => {
                for n in names {
                    define(&mut r, cx, n, Sym::Data);
                    r.data.push(n);
                }
            }
            Stmt::NewCluster(kw, call) => {
                if r.new_cluster.is_some() {
                    cx.push(syn::Error::new(kw.span(), "`new_cluster` is given twice"));
                }
                r.new_cluster = Some(call);
            }
            Stmt::Crate(p) => r.krate = Some(p),
            Stmt::Sample(s) => {
                if let Some(block) = &s.block {
                    if s.dist.name != "DirichletProcess" {
                        cx.push(s.dist.name_error_block());
                    }
                    if r.dp.is_some() {
                        cx.push(s.range.error("only one DirichletProcess per model"));
                    }
                    r.dp = Some(s);
                    define(&mut r, cx, &s.lhs, Sym::Labels);
                    for b in block {
                        if b.block.is_some() {
                            cx.push(b.range.error("DirichletProcess blocks do not nest"));
                        }
                        samples.push((b, true));
                    }
                } else {
                    samples.push((s, false));
                }
            }
        }
    }
    // The trajectory plate's index: bound by the labels `c[i]`, else by the
    // likelihood `y[i]`.
    r.traj_index =
        r.dp.and_then(|dp| match &dp.index {
            Some(Index::Var(i)) => Some(i),
            _ => None,
        })
        .or_else(|| {
            samples
                .iter()
                .find_map(|(s, _)| match (r.syms.get(&s.lhs.to_string()), &s.index) {
                    (Some(Sym::Data), Some(Index::Var(i))) => Some(i),
                    _ => None,
                })
        });
    for (s, in_cluster) in &samples {
        if r.syms.get(&s.lhs.to_string()) == Some(&Sym::Data) {
            if *in_cluster {
                cx.push(
                    s.range
                        .error("the likelihood belongs outside the DirichletProcess block"),
                );
            }
            if r.likelihood.is_some() {
                cx.push(s.range.error("only one likelihood statement is supported"));
            }
            r.likelihood = Some(s);
            continue;
        }
        let id = r.vars.len();
        let on_traj = matches!(&s.index, Some(Index::Var(k)) if r.traj_index == Some(k));
        if on_traj && *in_cluster {
            cx.push(s.index.as_ref().unwrap().range().error(format!(
                "`{}` is indexed by the trajectory index `{}` but declared inside the DirichletProcess block, whose variables are on the cluster plate: move `{}[{}] ~ ...` out of the block",
                s.lhs,
                r.traj_index.unwrap(),
                s.lhs,
                r.traj_index.unwrap()
            )));
        }
        r.vars.push(VarDecl {
            sample: s,
            // a trajectory-indexed variable inside the block is reported
            // above and then treated as per trajectory, so its uses add no
            // follow-on errors
            per_cluster: *in_cluster && !on_traj,
            per_feature: matches!(s.index, Some(Index::Var(_))) && !on_traj,
            per_trajectory: on_traj,
        });
        define(&mut r, cx, &s.lhs, Sym::Var(id));
        if let Some(Index::Nested(..)) = &s.index {
            cx.push(s.index.as_ref().unwrap().range().error(
                "a prior is declared per feature (`tau2[j]`) or per cluster (inside the DirichletProcess block), not as `v[c[i]]`",
            ));
        }
    }
    // Pass 2: distributions, arity, expressions.
    let labels = r.dp.and_then(|dp| match &dp.index {
        Some(Index::Var(i)) => Some((&dp.lhs, i)),
        _ => {
            cx.push(dp.range.error("the DP labels are indexed by trajectory: write `c[i] ~ DirichletProcess(alpha) { ... }`"));
            None
        }
    });
    if let Some(dp) = r.dp {
        check_call(&dp.dist, cx);
        let place = Place {
            feature: None,
            in_cluster: false,
            likelihood: false,
            labels,
        };
        for a in dp.dist.args.iter().flatten() {
            resolve_expr(&r, a, place, cx);
        }
    }
    for (s, in_cluster) in &samples {
        check_call(&s.dist, cx);
        if s.dist.name == "DirichletProcess" {
            cx.push(s.range.error("DirichletProcess needs a block of per-cluster priors: `c[i] ~ DirichletProcess(alpha) { ... }`"));
        }
        let is_lik = r.likelihood.is_some_and(|l| std::ptr::eq(l, *s));
        let feature = match &s.index {
            Some(Index::Var(j)) if !is_lik && r.traj_index != Some(j) => Some(j),
            _ => None,
        };
        let place = Place {
            feature,
            in_cluster: *in_cluster,
            likelihood: is_lik,
            labels,
        };
        for a in s.dist.args.iter().flatten() {
            resolve_expr(&r, a, place, cx);
        }
        if let Some(dp) = r.dp
            && is_lik
        {
            let ok =
                matches!(&s.index, Some(Index::Var(i)) if labels.is_some_and(|(_, li)| li == i));
            if !ok {
                cx.push(s.range.error(format!(
                    "in a mixture the likelihood is per trajectory: write `{}[{}] ~ ...`",
                    s.lhs,
                    labels.map_or("i".to_string(), |(_, i)| i.to_string())
                )));
            }
            let _ = dp;
        }
    }
    if let Some(nc) = r.new_cluster {
        match PLUGINS.iter().find(|p| nc.name == p.0) {
            None => cx.push(syn::Error::new(
                nc.name.span(),
                format!(
                    "unknown new-cluster plug-in `{}`; known plug-ins: `ExactAuxiliary(3)` (any positive number of auxiliary clusters), `LaplaceMarginal`, `GaussianMarginal`",
                    nc.name
                ),
            )),
            Some((_, lo, hi)) => {
                let n = nc.args.as_ref().map_or(0, Vec::len);
                if n < *lo || n > *hi {
                    cx.push(nc.range.error(format!(
                        "`{}` takes {} argument(s), found {n}",
                        nc.name,
                        if lo == hi { lo.to_string() } else { format!("{lo} to {hi}") }
                    )));
                }
            }
        }
        if r.dp.is_none() {
            cx.push(
                nc.range
                    .error("`new_cluster` needs a DirichletProcess in the model"),
            );
        }
    }
    if r.likelihood.is_none() {
        cx.push(syn::Error::new(
            input.name.span(),
            format!(
                "model `{}` has no likelihood: declare the data (`data y, x;`) and add a statement for the response, e.g. `y ~ Normal(x * beta, sigma2);`",
                input.name
            ),
        ));
    }
    check_cycles(&r, cx);
    r
}

trait BlockError {
    fn name_error_block(&self) -> syn::Error;
}
impl BlockError for Call {
    fn name_error_block(&self) -> syn::Error {
        syn::Error::new(
            self.name.span(),
            format!("only DirichletProcess takes a block, not `{}`", self.name),
        )
    }
}

/// Known distribution and its arity.
fn check_call(c: &Call, cx: &mut Ctxt) {
    let Some((_, params)) = DISTRIBUTIONS.iter().find(|d| c.name == d.0) else {
        let known: Vec<&str> = DISTRIBUTIONS
            .iter()
            .chain(crate::shorthand::SHORTHANDS)
            .map(|d| d.0)
            .collect();
        cx.push(syn::Error::new(
            c.name.span(),
            format!(
                "unknown distribution `{}`; known distributions: {}",
                c.name,
                known.join(", ")
            ),
        ));
        return;
    };
    let n = c.args.as_ref().map_or(0, Vec::len);
    if n != params.len() {
        let example = EXAMPLES.iter().find(|d| c.name == d.0).map_or("", |d| d.1);
        let takes = if params.is_empty() {
            format!("takes no arguments, `{example}`")
        } else {
            format!(
                "takes {} argument(s) ({}), e.g. `{example}`",
                params.len(),
                params.join(", ")
            )
        };
        cx.push(
            c.range
                .error(format!("`{}` {takes}, but {n} were given", c.name)),
        );
    }
}

fn resolve_expr(r: &Resolved, e: &Expr, place: Place, cx: &mut Ctxt) {
    match e {
        Expr::Num(..) => {}
        Expr::Bin(a, _, b) => {
            resolve_expr(r, a, place, cx);
            resolve_expr(r, b, place, cx);
        }
        Expr::Neg(a, _) | Expr::Paren(a, _) => resolve_expr(r, a, place, cx),
        Expr::Name(n, idx) => resolve_name(r, n, idx.as_ref(), place, cx),
    }
}

fn check_feature_index(idx: &Index, n: &Ident, place: Place, cx: &mut Ctxt) {
    if let Index::Var(k) = idx {
        match place.feature {
            Some(j) if j == k => {}
            Some(j) => cx.push(syn::Error::new(
                k.span(),
                format!("undefined index `{k}`: this statement is over features `{j}`"),
            )),
            None => cx.push(syn::Error::new(
                k.span(),
                format!(
                    "undefined index `{k}`: index `{n}` by a feature only in a statement over features (`v[{k}] ~ ...`)"
                ),
            )),
        }
    }
}

fn resolve_name(r: &Resolved, n: &Ident, idx: Option<&Index>, place: Place, cx: &mut Ctxt) {
    let key = n.to_string();
    let Some(sym) = r.syms.get(&key) else {
        if idx.is_some() || place.likelihood {
            cx.push(syn::Error::new(
                n.span(),
                format!("undefined name `{n}`: it is not a hyper, data or a random variable of this model"),
            ));
        } else {
            cx.push(syn::Error::new(
                n.span(),
                format!(
                    "`{n}` is used as a parameter but has no prior: make it a fixed value, `hyper {n}: f64 = 1.0;`, or declare its prior (the rule table of `model!` lists the priors each role accepts)"
                ),
            ));
        }
        return;
    };
    let scalar_index = |what: &str, cx: &mut Ctxt| {
        if let Some(i) = idx {
            cx.push(i.range().error(format!(
                "index used on a scalar: `{n}` is {what}, not indexed by `{}`",
                match i {
                    Index::Var(k) => k.to_string(),
                    Index::Nested(c, i) => format!("{c}[{i}]"),
                }
            )));
        }
    };
    match *sym {
        Sym::Hyper {
            per_feature,
            has_default,
        } => {
            if !has_default {
                cx.push(syn::Error::new(
                    n.span(),
                    format!("hyper `{n}` has no default value but is used here: give it one, `hyper {n}: f64 = 1.0;`"),
                ));
            }
            if per_feature {
                match idx {
                    Some(i @ Index::Var(_)) => check_feature_index(i, n, place, cx),
                    Some(i) => cx.push(
                        i.range()
                            .error(format!("`{n}` is per feature, not per cluster")),
                    ),
                    None => cx.push(syn::Error::new(
                        n.span(),
                        format!(
                            "`{n}` is per feature: write `{n}[j]` in a statement over features"
                        ),
                    )),
                }
            } else {
                scalar_index("a scalar hyper", cx);
            }
        }
        Sym::Data => {
            if !place.likelihood {
                cx.push(syn::Error::new(
                    n.span(),
                    format!("`{n}` is data; data can only appear in the likelihood"),
                ));
            } else if let Some(i) = idx {
                let ok = matches!(i, Index::Var(k) if r.traj_index == Some(k));
                if !ok {
                    cx.push(i.range().error(format!(
                        "data are on the trajectory plate{}",
                        r.traj_index.map_or(String::new(), |li| format!(": index them by `{li}`"))
                    )));
                }
            }
        }
        Sym::Labels => cx.push(syn::Error::new(
            n.span(),
            format!("`{n}` are the cluster labels; use them as an index, `beta[{n}[i]]`"),
        )),
        Sym::Var(id) => {
            let v = &r.vars[id];
            match idx {
                Some(Index::Nested(c, i)) => {
                    let ok_labels = place.labels.is_some_and(|(lc, li)| lc == c && li == i);
                    if !v.per_cluster {
                        cx.push(idx.unwrap().range().error(format!(
                            "index used on a scalar: `{n}` is shared by all clusters (declared outside the DirichletProcess block), so it has no `[{c}[{i}]]`"
                        )));
                    } else if !ok_labels {
                        cx.push(
                            idx.unwrap()
                                .range()
                                .error(format!("undefined labels `{c}[{i}]`")),
                        );
                    } else if !place.likelihood {
                        cx.push(
                            idx.unwrap()
                                .range()
                                .error("index by cluster only in the likelihood"),
                        );
                    }
                }
                Some(i @ Index::Var(k)) => {
                    if v.per_trajectory {
                        if r.traj_index != Some(k) {
                            cx.push(syn::Error::new(
                                k.span(),
                                format!(
                                    "`{n}` is on the trajectory plate (index `{}`), but `{k}` is {}",
                                    r.traj_index.map_or("i".to_string(), |t| t.to_string()),
                                    if place.feature == Some(k) { "the feature plate's index" } else { "not the trajectory index" }
                                ),
                            ));
                        } else if !place.likelihood {
                            cx.push(syn::Error::new(
                                n.span(),
                                format!("`{n}[{k}]` is on the trajectory plate: only the likelihood can use it"),
                            ));
                        }
                    } else if v.per_feature {
                        if r.traj_index == Some(k) && place.feature != Some(k) {
                            cx.push(syn::Error::new(
                                k.span(),
                                format!(
                                    "`{n}` is on {}, but `{k}` is the trajectory index: index it by the feature index of a statement over features",
                                    v.plate()
                                ),
                            ));
                        } else {
                            check_feature_index(i, n, place, cx);
                        }
                    } else {
                        scalar_index(&format!("on {}", v.plate()), cx);
                    }
                }
                None => {
                    if v.per_trajectory {
                        cx.push(syn::Error::new(
                            n.span(),
                            format!(
                                "`{n}` is on the trajectory plate: write `{n}[{}]`",
                                r.traj_index.map_or("i".to_string(), |t| t.to_string())
                            ),
                        ));
                    }
                    if v.per_feature && !place.likelihood {
                        cx.push(syn::Error::new(
                            n.span(),
                            format!("`{n}` is a vector over features: write `{n}[j]` in a statement over features"),
                        ));
                    }
                    if v.per_cluster && !place.in_cluster && place.likelihood {
                        cx.push(syn::Error::new(
                            n.span(),
                            format!(
                                "`{n}` is per cluster: write `{n}[c[i]]` with the cluster labels"
                            ),
                        ));
                    }
                    if v.per_cluster && !place.in_cluster && !place.likelihood {
                        cx.push(syn::Error::new(
                            n.span(),
                            format!("`{n}` is per cluster; a shared prior cannot depend on it"),
                        ));
                    }
                }
            }
        }
    }
}

/// Names of the random variables an expression mentions.
pub fn vars_in<'e>(e: &'e Expr, out: &mut Vec<&'e Ident>) {
    match e {
        Expr::Num(..) => {}
        Expr::Bin(a, _, b) => {
            vars_in(a, out);
            vars_in(b, out);
        }
        Expr::Neg(a, _) | Expr::Paren(a, _) => vars_in(a, out),
        Expr::Name(n, _) => out.push(n),
    }
}

fn check_cycles(r: &Resolved, cx: &mut Ctxt) {
    let nv = r.vars.len();
    let deps: Vec<Vec<usize>> = r
        .vars
        .iter()
        .map(|v| {
            let mut names = Vec::new();
            for a in v.sample.dist.args.iter().flatten() {
                vars_in(a, &mut names);
            }
            names
                .into_iter()
                .filter_map(|n| match r.syms.get(&n.to_string()) {
                    Some(Sym::Var(k)) => Some(*k),
                    _ => None,
                })
                .collect()
        })
        .collect();
    // 0 = unvisited, 1 = on stack, 2 = done
    let mut state = vec![0u8; nv];
    let mut stack = Vec::new();
    let mut reported = false;
    fn dfs(
        u: usize,
        deps: &[Vec<usize>],
        state: &mut [u8],
        stack: &mut Vec<usize>,
        found: &mut Option<Vec<usize>>,
    ) {
        state[u] = 1;
        stack.push(u);
        for &v in &deps[u] {
            if found.is_some() {
                break;
            }
            if state[v] == 1 {
                let pos = stack.iter().position(|&x| x == v).unwrap_or(0);
                let mut cyc = stack[pos..].to_vec();
                cyc.push(v);
                *found = Some(cyc);
            } else if state[v] == 0 {
                dfs(v, deps, state, stack, found);
            }
        }
        stack.pop();
        state[u] = 2;
    }
    for u in 0..nv {
        if state[u] == 0 && !reported {
            let mut found = None;
            dfs(u, &deps, &mut state, &mut stack, &mut found);
            if let Some(cyc) = found {
                let names: Vec<String> = cyc
                    .iter()
                    .map(|&k| r.vars[k].sample.lhs.to_string())
                    .collect();
                let s = r.vars[cyc[0]].sample;
                cx.push(s.range.error(format!(
                    "cycle in the model: {}; a variable's prior cannot depend on itself",
                    names.join(" -> ")
                )));
                reported = true;
            }
        }
    }
}
