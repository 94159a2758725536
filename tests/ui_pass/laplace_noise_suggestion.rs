// The suggestion of tests/ui/laplace_noise.stderr, applied.
dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        c[i] ~ DirichletProcess(1.0) {
            beta[j] ~ Normal(0, sigma2);
        }
        y[i] ~ StudentT(4, x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(2);
    }
}

fn main() {
    assert!(M::PLAN.iter().any(|s| s.variable.starts_with("w_y")));
}
