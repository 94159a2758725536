dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        c[i] ~ DirichletProcess(1.0) {
            beta[j] ~ Normal(0, sigma2);
        }
        y[i] ~ Laplace(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

fn main() {}
