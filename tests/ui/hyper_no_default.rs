dpmm::model! {
    model M {
        hyper a0: f64, b0: f64 = 1.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        beta[j] ~ Normal(0, sigma2);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {}
