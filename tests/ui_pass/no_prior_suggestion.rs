// The suggestion of tests/ui/no_prior.stderr, applied.
dpmm::model! {
    model M {
        hyper v: f64 = 1.0;
        data y, x;
        sigma2 ~ Jeffreys;
        beta[j] ~ Normal(0, sigma2 * v);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {
    assert_eq!(MSettings::default().v, 1.0);
}
