// A DP mixture of spike-and-slab controllers, in its natural spelling.
dpmm::model! {
    model M {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        pi ~ Beta(1.0, 1.0);
        c[i] ~ DirichletProcess(1.0) {
            g[j] ~ Bernoulli(pi);
            beta[j] ~ Normal(0, sigma2 * (g[j] * 10.0 + (1 - g[j]) * 0.01));
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2);
        new_cluster = ExactAuxiliary(3);
    }
}

fn main() {
    assert!(M::PLAN.iter().any(|s| s.variable == "g"));
}
