// A shared noise variance times a per-cluster factor, in its natural spelling.
dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        c[i] ~ DirichletProcess(1.0) {
            v ~ InvGamma(3.0, 2.0);
            beta[j] ~ Normal(0, sigma2 * 10.0);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2 * v[c[i]]);
        new_cluster = ExactAuxiliary(3);
    }
}

fn main() {
    assert!(M::PLAN.iter().any(|s| s.variable == "v"));
}
