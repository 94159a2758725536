// Four independent mistakes: each is reported once, at its own tokens, and the
// code that uses the model below adds no further errors (the macro emits a stub).
dpmm::model! {
    pub model Broken {
        hyper a: f64 = 1.0;
        data y, x;
        sigma2 ~ Jeffreys;
        lambda2 ~ Gamma(a);
        tau2[j] ~ Exponentail(lambda2 / 2);
        tau2[j] ~ Exponential(lambda2 / 2);
        beta[j] ~ Normal(0, sigma2 * tau2[k]);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {
    let data = dpmm::Dataset::from_systems(vec![]).unwrap();
    let _model = Broken::new(&data, BrokenSettings::default());
}
