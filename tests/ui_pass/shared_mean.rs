// Issue #16's example: a coefficient mean shared across clusters and a
// per-cluster noise factor, in its natural spelling.
dpmm::model! {
    model M {
        hyper s: f64 = 1.0;
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        lambda2 ~ Gamma(2.0, 1.0);
        mu[j] ~ Normal(0, s);
        c[i] ~ DirichletProcess(1.0) {
            v ~ InvGamma(3.0, 2.0);
            tau2[j] ~ Exponential(lambda2 / 2);
            beta[j] ~ Normal(mu[j], sigma2 * tau2[j]);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2 * v[c[i]]);
        new_cluster = ExactAuxiliary(3);
    }
}

fn main() {
    assert!(M::PLAN.iter().any(|s| s.variable == "mu"));
}
