// The suggestion of tests/ui/laplace_needs_lasso.stderr, applied.
dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ Jeffreys;
        c[i] ~ DirichletProcess(1.0) {
            beta[j] ~ Normal(0, sigma2 * 10.0);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(3);
    }
}

fn main() {
    assert!(M::PLAN.iter().any(|s| s.variable == "c"));
}
