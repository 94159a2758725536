// The suggestion of tests/ui/no_rule.stderr, applied.
dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ Jeffreys;
        lambda2 ~ Gamma(1.0, 1.0);
        tau2[j] ~ Exponential(lambda2 / 2);
        beta[j] ~ Normal(0, sigma2 * tau2[j]);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {
    assert!(M::PLAN.iter().any(|s| s.variable == "lambda2"));
}
