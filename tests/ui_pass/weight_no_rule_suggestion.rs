// The suggestion of tests/ui/weight_no_rule.stderr, applied.
dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        w[i] ~ Gamma(2.0, 2.0);
        c[i] ~ DirichletProcess(1.0) {
            beta[j] ~ Normal(0, sigma2);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2 / w[i]);
        new_cluster = ExactAuxiliary(2);
    }
}

fn main() {
    assert!(M::PLAN.iter().any(|s| s.variable == "w"));
}
