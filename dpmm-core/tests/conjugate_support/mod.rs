//! Shared helpers of the conjugate/dist tests: a posterior computed
//! independently of any rule, by numerical integration of an unnormalised
//! log density (prior x likelihood) on a fine grid.
#![allow(dead_code)]

use dpmm_core::dist::Univariate;

/// A univariate density tabulated on a grid, with its CDF and moments
/// obtained by the trapezoid rule. For a positive parameter the grid is
/// uniform in `u = ln x` (integrand `f(e^u) e^u`), which resolves both a
/// sharp peak and a long right tail.
pub struct GridPosterior {
    /// Grid in the integration variable (`x` or `ln x`).
    u: Vec<f64>,
    /// Normalised CDF at each grid point.
    cdf: Vec<f64>,
    log_scale: bool,
    /// Posterior mean.
    pub mean: f64,
    /// Posterior variance.
    pub var: f64,
}

impl GridPosterior {
    /// Tabulate `exp(log_density(x))` for `x` in `[lo, hi]` with `n` points;
    /// `log_scale` puts the grid in `ln x` (then `lo > 0`). Panics if the
    /// density at either end exceeds `1e-10` of its maximum (the grid would
    /// truncate mass).
    pub fn new(
        lo: f64,
        hi: f64,
        n: usize,
        log_scale: bool,
        log_density: impl Fn(f64) -> f64,
    ) -> Self {
        let (a, b) = if log_scale {
            (lo.ln(), hi.ln())
        } else {
            (lo, hi)
        };
        let h = (b - a) / (n - 1) as f64;
        let u: Vec<f64> = (0..n).map(|i| a + h * i as f64).collect();
        let x_of = |u: f64| if log_scale { u.exp() } else { u };
        // Log of the integrand in u (Jacobian e^u on the log scale).
        let lg: Vec<f64> = u
            .iter()
            .map(|&ui| log_density(x_of(ui)) + if log_scale { ui } else { 0.0 })
            .collect();
        let mx = lg.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let g: Vec<f64> = lg.iter().map(|l| (l - mx).exp()).collect();
        assert!(
            g[0] < 1e-10 && g[n - 1] < 1e-10,
            "grid truncates mass: ends {} {}",
            g[0],
            g[n - 1]
        );
        let mut cdf = vec![0.0; n];
        let (mut m1, mut m2) = (0.0, 0.0);
        for i in 1..n {
            cdf[i] = cdf[i - 1] + 0.5 * h * (g[i - 1] + g[i]);
            let (x0, x1) = (x_of(u[i - 1]), x_of(u[i]));
            m1 += 0.5 * h * (g[i - 1] * x0 + g[i] * x1);
            m2 += 0.5 * h * (g[i - 1] * x0 * x0 + g[i] * x1 * x1);
        }
        let z = cdf[n - 1];
        for c in &mut cdf {
            *c /= z;
        }
        let mean = m1 / z;
        Self {
            u,
            cdf,
            log_scale,
            mean,
            var: m2 / z - mean * mean,
        }
    }

    /// The CDF at `x` (linear interpolation on the grid).
    pub fn cdf(&self, x: f64) -> f64 {
        let v = if self.log_scale {
            if x <= 0.0 {
                return 0.0;
            }
            x.ln()
        } else {
            x
        };
        let n = self.u.len();
        if v <= self.u[0] {
            return 0.0;
        }
        if v >= self.u[n - 1] {
            return 1.0;
        }
        let h = self.u[1] - self.u[0];
        let i = (((v - self.u[0]) / h) as usize).min(n - 2);
        let t = (v - self.u[i]) / h;
        self.cdf[i] * (1.0 - t) + self.cdf[i + 1] * t
    }

    /// The quantile at `p` (inverse of [`cdf`](Self::cdf) on the grid).
    pub fn quantile(&self, p: f64) -> f64 {
        let i = self
            .cdf
            .partition_point(|&c| c < p)
            .clamp(1, self.u.len() - 1);
        let (c0, c1) = (self.cdf[i - 1], self.cdf[i]);
        let t = if c1 > c0 { (p - c0) / (c1 - c0) } else { 0.0 };
        let v = self.u[i - 1] + t * (self.u[i] - self.u[i - 1]);
        if self.log_scale { v.exp() } else { v }
    }

    /// `max |F_rule(x) - F_grid(x)|` over the grid's 1%..99% quantiles.
    pub fn max_cdf_gap<D: Univariate>(&self, rule: &D) -> f64 {
        (1..100)
            .map(|k| {
                let x = self.quantile(k as f64 / 100.0);
                (rule.cdf(x) - self.cdf(x)).abs()
            })
            .fold(0.0, f64::max)
    }
}

/// Relative difference `|a - b| / |b|`.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}
