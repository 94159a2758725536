dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ InvGamma(1.0, lambda2);
        lambda2 ~ Gamma(1.0, sigma2);
        tau2[j] ~ Exponential(lambda2 / 2);
        beta[j] ~ Normal(0, sigma2 * tau2[j]);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {}
