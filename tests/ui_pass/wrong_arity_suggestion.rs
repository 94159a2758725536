// The suggestions of tests/ui/wrong_arity.stderr, applied.
dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ InvGamma(2.0, 1.0);
        beta[j] ~ Normal(0, 1.0);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {
    assert!(M::PLAN.iter().any(|s| s.variable == "beta"));
}
