dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ Jeffreys;
        c[i] ~ DirichletProcess(1.0) {
            tau2[j] ~ Exponential(0.5);
            beta[j] ~ Normal(0, sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
    }
}

fn main() {}
