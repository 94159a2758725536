dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ Cauchy(1.0);
        beta[j] ~ Normal(0, sigma2);
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {}
