// The suggestion of tests/ui/gaussian_needs_shared_noise.stderr, applied.
dpmm::model! {
    model M {
        data y, x;
        c[i] ~ DirichletProcess(1.0) {
            sigma2 ~ InvGamma(2.0, 1.0);
            beta[j] ~ Normal(0, sigma2 * 10.0);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2[c[i]]);
        new_cluster = ExactAuxiliary(3);
    }
}

fn main() {
    assert!(M::PLAN.iter().any(|s| s.variable == "c"));
}
