dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        beta[j] ~ StudentT(3.0, 0, sigma2);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {}
