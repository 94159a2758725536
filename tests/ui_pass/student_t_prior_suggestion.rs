// The suggestion of tests/ui/student_t_prior.stderr, applied.
dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        beta[j] ~ Laplace(0, sigma2);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {
    assert!(M::PLAN.iter().any(|s| s.variable.starts_with("tau2_beta")));
}
