// Spike-and-slab regression with a continuous spike, in its natural spelling.
dpmm::model! {
    model M {
        hyper s_slab: f64 = 10.0, s_spike: f64 = 0.01;
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        pi ~ Beta(1.0, 1.0);
        g[j] ~ Bernoulli(pi);
        beta[j] ~ Normal(0, sigma2 * (g[j] * s_slab + (1 - g[j]) * s_spike));
        y ~ Normal(x * beta, sigma2);
    }
}

fn main() {
    assert!(M::PLAN.iter().any(|s| s.variable == "g"));
    assert!(M::PLAN.iter().any(|s| s.variable == "pi"));
}
