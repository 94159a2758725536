dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ Jeffreys;
        beta[j] ~ Normal(0, sigma2);
        y ~ Normal(z * beta, sigma2);
    }
}

fn main() {}
