// The suggestion of tests/ui/missing_likelihood.stderr, applied.
dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ Jeffreys;
        beta[j] ~ Normal(0, sigma2);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {
    assert!(M::PLAN.iter().any(|s| s.variable == "sigma2"));
}
