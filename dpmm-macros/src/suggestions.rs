//! Every suggestion an error message makes is accepted by the macro: for each
//! message, a model that triggers it, the suggested statement quoted in the
//! message, and the same model with that statement applied, which must then
//! pass every check and the analysis. (The cases with trybuild snapshots are
//! also compiled and run as `tests/ui_pass/*_suggestion.rs`.)

use crate::tests::errors;

/// A regression (`{V}`: the statement under test, `{USE}`: its use in the
/// coefficient variance).
const REGRESSION: &str = "model M {
    data y, x;
    sigma2 ~ InvGamma(3.0, 2.0);
    {V}
    beta[j] ~ Normal(0, sigma2 * {USE});
    y ~ Normal(x * beta, sigma2);
}";

/// A mixture with per-cluster coefficients.
const MIXTURE: &str = "model M {
    data y, x;
    {OUTER}
    c[i] ~ DirichletProcess({ALPHA}) {
        {BLOCK}
    }
    y[i] ~ Normal(x[i] * beta[c[i]], {NOISE});
    {TAIL}
}";

fn fill(template: &str, subs: &[(&str, &str)]) -> String {
    let mut s = template.to_string();
    for (k, v) in subs {
        s = s.replace(k, v);
    }
    s
}

fn regression(v: &str, used: &str) -> String {
    fill(REGRESSION, &[("{V}", v), ("{USE}", used)])
}

fn mixture(outer: &str, alpha: &str, block: &str, noise: &str, tail: &str) -> String {
    fill(
        MIXTURE,
        &[
            ("{OUTER}", outer),
            ("{ALPHA}", alpha),
            ("{BLOCK}", block),
            ("{NOISE}", noise),
            ("{TAIL}", tail),
        ],
    )
}

/// `bad` gives an error quoting `` `suggestion` ``; applying the edits
/// (`from` -> `to`, the suggestion and what it says to do with it) to `bad`
/// gives a model without errors.
#[track_caller]
fn accepted(bad: &str, suggestion: &str, edits: &[(&str, &str)]) {
    let e = errors(bad);
    let quoted = format!("`{suggestion}`");
    assert!(
        e.iter().any(|m| m.contains(&quoted)),
        "no message suggests {quoted}: {e:?}"
    );
    let mut fixed = bad.to_string();
    for (from, to) in edits {
        assert!(fixed.contains(from), "{from} not in the model");
        fixed = fixed.replacen(from, to, 1);
    }
    let e = errors(&fixed);
    assert!(e.is_empty(), "{quoted} applied:\n{fixed}\n{e:?}");
}

/// The suggestion replaces the statement `from`.
#[track_caller]
fn replaces(bad: &str, from: &str, suggestion: &str) {
    accepted(bad, suggestion, &[(from, suggestion)]);
}

#[test]
fn variance_factor_hints() {
    // a global factor of the coefficient variance, regression
    let bad = regression("v ~ Gamma(2.0, 1.0);", "v");
    replaces(&bad, "v ~ Gamma(2.0, 1.0)", "v ~ InvGamma(2.0, 1.0)");
    replaces(&bad, "v ~ Gamma(2.0, 1.0)", "v ~ Jeffreys");
    // per feature, regression: the factor graph or the Lasso scales
    let bad = regression("v[j] ~ Gamma(2.0, 1.0);", "v[j]");
    replaces(&bad, "v[j] ~ Gamma(2.0, 1.0)", "v[j] ~ InvGamma(2.0, 1.0)");
    replaces(&bad, "v[j] ~ Gamma(2.0, 1.0)", "v[j] ~ Exponential(1.0)");
    // per cluster x feature, mixture: the Lasso scales and the plug-in they need
    let block = "v[j] ~ Gamma(2.0, 1.0); beta[j] ~ Normal(0, sigma2 * v[j]);";
    let bad = mixture("sigma2 ~ InvGamma(3.0, 2.0);", "1.0", block, "sigma2", "");
    accepted(
        &bad,
        "new_cluster = ExactAuxiliary(3);",
        &[
            ("v[j] ~ Gamma(2.0, 1.0)", "v[j] ~ Exponential(1.0)"),
            ("    \n}", "new_cluster = ExactAuxiliary(3);\n}"),
        ],
    );
    // a global random scale of per-cluster coefficients: a fixed value instead
    let bad = mixture(
        "sigma2 ~ InvGamma(3.0, 2.0); v ~ Gamma(2.0, 1.0);",
        "1.0",
        "beta[j] ~ Normal(0, sigma2 * v);",
        "sigma2",
        "",
    );
    replaces(&bad, "v ~ Gamma(2.0, 1.0);", "hyper v: f64 = 1.0;");
    // the noise of a regression, and a per-cluster noise (proper prior only)
    let bad = regression("", "1.0").replace("InvGamma(3.0, 2.0)", "Gamma(2.0, 1.0)");
    replaces(
        &bad,
        "sigma2 ~ Gamma(2.0, 1.0)",
        "sigma2 ~ InvGamma(2.0, 1.0)",
    );
    replaces(&bad, "sigma2 ~ Gamma(2.0, 1.0)", "sigma2 ~ Jeffreys");
    let bad = mixture(
        "",
        "1.0",
        "sigma2 ~ Gamma(2.0, 1.0); beta[j] ~ Normal(0, 1.0);",
        "sigma2[c[i]]",
        "new_cluster = ExactAuxiliary(3);",
    );
    let e = errors(&bad);
    assert!(
        !e.iter().any(|m| m.contains("`sigma2 ~ Jeffreys`")),
        "{e:?}"
    );
    replaces(
        &bad,
        "sigma2 ~ Gamma(2.0, 1.0)",
        "sigma2 ~ InvGamma(2.0, 1.0)",
    );
}

#[test]
fn hints_of_the_other_roles() {
    // a factor of an Exponential rate
    let bad = regression(
        "lambda2 ~ InvGamma(1.0, 1.0); tau2[j] ~ Exponential(lambda2 / 2);",
        "tau2[j]",
    );
    replaces(
        &bad,
        "lambda2 ~ InvGamma(1.0, 1.0)",
        "lambda2 ~ Gamma(1.0, 1.0)",
    );
    // a divisor of an InvGamma scale (the half-Cauchy augmentation)
    let bad = regression(
        "nu ~ Gamma(2.0, 1.0); lambda2[j] ~ InvGamma(0.5, 1 / nu);",
        "lambda2[j]",
    );
    replaces(&bad, "nu ~ Gamma(2.0, 1.0)", "nu ~ InvGamma(0.5, 1.0)");
    // the coefficients of the linear mean
    let bad = "model M { data y, x; sigma2 ~ Jeffreys; beta[j] ~ Gamma(1.0, 1.0); y ~ Normal(x * beta, sigma2); }";
    replaces(bad, "beta[j] ~ Gamma(1.0, 1.0)", "beta[j] ~ Normal(0, 1.0)");
    // the DP concentration: Escobar-West or a fixed value
    let bad = mixture(
        "sigma2 ~ InvGamma(3.0, 2.0); alpha ~ InvGamma(2.0, 1.0);",
        "alpha",
        "beta[j] ~ Normal(0, sigma2);",
        "sigma2",
        "",
    );
    replaces(
        &bad,
        "alpha ~ InvGamma(2.0, 1.0)",
        "alpha ~ Gamma(1.0, 1.0)",
    );
    replaces(
        &bad,
        "alpha ~ InvGamma(2.0, 1.0);",
        "hyper alpha: f64 = 1.0;",
    );
    // a per-trajectory weight with the wrong prior (mixture)
    let bad = mixture(
        "sigma2 ~ InvGamma(3.0, 2.0); w[i] ~ InvGamma(2.0, 2.0);",
        "1.0",
        "beta[j] ~ Normal(0, sigma2);",
        "sigma2 / w[i]",
        "new_cluster = ExactAuxiliary(2);",
    );
    replaces(&bad, "w[i] ~ InvGamma(2.0, 2.0)", "w[i] ~ Gamma(2.0, 2.0)");
}

#[test]
fn coefficient_and_plug_in_messages() {
    // a nonzero prior mean, and coefficients that are not a vector
    let bad = regression("", "1.0").replace("Normal(0, sigma2 * 1.0)", "Normal(1.0, sigma2)");
    replaces(
        &bad,
        "beta[j] ~ Normal(1.0, sigma2)",
        "beta[j] ~ Normal(0, sigma2)",
    );
    let bad = bad.replace("beta[j] ~ Normal(1.0, sigma2)", "beta ~ Normal(0, sigma2)");
    replaces(
        &bad,
        "beta ~ Normal(0, sigma2)",
        "beta[j] ~ Normal(0, sigma2)",
    );
    // a per-cluster Jeffreys noise
    let bad = mixture(
        "",
        "1.0",
        "sigma2 ~ Jeffreys; beta[j] ~ Normal(0, 1.0);",
        "sigma2[c[i]]",
        "new_cluster = ExactAuxiliary(3);",
    );
    replaces(&bad, "sigma2 ~ Jeffreys", "sigma2 ~ InvGamma(2.0, 1.0)");
    // plug-ins that do not fit the prior
    let ok_block = "sigma2 ~ InvGamma(2.0, 1.0); beta[j] ~ Normal(0, sigma2 * 10.0);";
    let bad = mixture(
        "",
        "1.0",
        ok_block,
        "sigma2[c[i]]",
        "new_cluster = GaussianMarginal;",
    );
    replaces(
        &bad,
        "new_cluster = GaussianMarginal;",
        "new_cluster = ExactAuxiliary(3);",
    );
    let bad = mixture(
        "sigma2 ~ Jeffreys;",
        "1.0",
        "beta[j] ~ Normal(0, sigma2 * 10.0);",
        "sigma2",
        "new_cluster = LaplaceMarginal;",
    );
    replaces(
        &bad,
        "new_cluster = LaplaceMarginal;",
        "new_cluster = ExactAuxiliary(3);",
    );
    let bad = bad.replace("LaplaceMarginal", "ExactAuxiliary(2.5)");
    replaces(&bad, "ExactAuxiliary(2.5)", "ExactAuxiliary(3)");
    let bad = bad.replace("ExactAuxiliary(2.5)", "Exact");
    accepted(
        &bad,
        "ExactAuxiliary(3)",
        &[("Exact;", "ExactAuxiliary(3);")],
    );
    let bad = bad
        .replace("Exact;", "ExactAuxiliary(3);")
        .replace("10.0", "tau2[j]");
    let bad = bad.replace("beta[j] ~", "tau2[j] ~ Exponential(1.0); beta[j] ~");
    let bad = bad.replace(
        "new_cluster = ExactAuxiliary(3);",
        "new_cluster = GaussianMarginal;",
    );
    replaces(
        &bad,
        "new_cluster = GaussianMarginal;",
        "new_cluster = ExactAuxiliary(3);",
    );
}

#[test]
fn resolution_messages() {
    // a hyper without a default
    let bad = "model M { hyper a0: f64; data y, x; sigma2 ~ InvGamma(a0, 1.0); beta[j] ~ Normal(0, sigma2); y ~ Normal(x * beta, sigma2); }";
    replaces(bad, "hyper a0: f64;", "hyper a0: f64 = 1.0;");
    // a name without a prior
    let bad = regression("", "v");
    accepted(
        &bad,
        "hyper v: f64 = 1.0;",
        &[("data y, x;", "data y, x; hyper v: f64 = 1.0;")],
    );
    // wrong arity: the example call of each distribution
    for (bad, good) in [
        ("InvGamma(3.0)", "InvGamma(2.0, 1.0)"),
        ("Jeffreys(3.0)", "Jeffreys"),
    ] {
        let m = regression("", "1.0").replace("InvGamma(3.0, 2.0)", bad);
        replaces(&m, bad, good);
    }
    let m = regression(
        "lambda2 ~ Gamma(3.0); tau2[j] ~ Exponential(lambda2 / 2);",
        "tau2[j]",
    );
    replaces(&m, "Gamma(3.0)", "Gamma(2.0, 1.0)");
    let m = regression("", "1.0").replace("Normal(0, sigma2 * 1.0)", "Normal(0)");
    replaces(&m, "Normal(0)", "Normal(0, 1.0)");
    let m = regression("tau2[j] ~ Exponential(1.0, 2.0);", "tau2[j]");
    replaces(&m, "Exponential(1.0, 2.0)", "Exponential(1.0)");
    let m = mixture(
        "sigma2 ~ InvGamma(3.0, 2.0);",
        "1.0, 2.0",
        "beta[j] ~ Normal(0, sigma2);",
        "sigma2",
        "",
    );
    replaces(&m, "DirichletProcess(1.0, 2.0)", "DirichletProcess(1.0)");
    // a Laplace prior without an index keeps the user's arguments
    let m = regression("", "1.0").replace(
        "beta[j] ~ Normal(0, sigma2 * 1.0)",
        "lambda2 ~ Gamma(1.0, 1.0); beta ~ Laplace(0, sigma2 / lambda2)",
    );
    replaces(
        &m,
        "beta ~ Laplace(0, sigma2 / lambda2)",
        "beta[j] ~ Laplace(0, sigma2 / lambda2)",
    );
}
