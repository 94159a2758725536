dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ InvGamma(1.0);
        beta[j] ~ Normal(0, sigma2, 1.0);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {}
