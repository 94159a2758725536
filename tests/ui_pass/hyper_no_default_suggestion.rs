// The suggestion of tests/ui/hyper_no_default.stderr, applied.
dpmm::model! {
    model M {
        hyper a0: f64 = 1.0, b0: f64 = 1.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        beta[j] ~ Normal(0, sigma2);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {
    assert_eq!(MSettings::default().a0, 1.0);
}
