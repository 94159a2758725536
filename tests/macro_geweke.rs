//! Geweke's joint-distribution test (`dpmm::testing::geweke`) for a generated
//! sampler: the proper-prior Bayesian Lasso regression (InvGamma noise, Gamma
//! rate), fixed design of 6 rows x 2 features. Family-wise false-alarm rate
//! alpha = 0.01 (Bonferroni over 4 test functions), 6 000 marginal draws and 2
//! successive chains of 6 000 (batch-means standard errors).

use dpmm::model::Model;
use dpmm::rand_distr::{Distribution, StandardNormal};
use dpmm::testing::geweke::{GewekeConfig, JointModel, geweke_test};
use dpmm::{Dataset, LinearSystem};
use nalgebra::{DMatrix, DVector};
use rand::Rng;

dpmm::model! {
    /// Bayesian Lasso regression with proper priors (for Geweke's test).
    pub model ProperLasso {
        hyper a0: f64 = 4.0, b0: f64 = 3.0, a: f64 = 4.0, b: f64 = 2.0;
        data y, x;
        sigma2 ~ InvGamma(a0, b0);
        lambda2 ~ Gamma(a, b);
        tau2[j] ~ Exponential(lambda2 / 2);
        beta[j] ~ Normal(0, sigma2 * tau2[j]);
        y ~ Normal(x * beta, sigma2);
    }
}

struct Joint {
    x: DMatrix<f64>,
}

impl Joint {
    fn data(
        &self,
        beta: &DVector<f64>,
        sigma2: f64,
        rng: &mut (impl Rng + ?Sized),
    ) -> dpmm::Result<Dataset> {
        let e = DVector::from_fn(self.x.nrows(), |_, _| {
            let z: f64 = StandardNormal.sample(rng);
            z * sigma2.sqrt()
        });
        Dataset::from_systems(vec![LinearSystem::new(
            "g",
            &self.x * beta + e,
            self.x.clone(),
        )?])
    }
}

impl JointModel for Joint {
    type Sampler = ProperLasso;
    type Data = Dataset;

    fn sample_prior<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
    ) -> dpmm::Result<(ProperLassoState, Dataset)> {
        let s = ProperLassoSettings::default();
        let sigma2 = dpmm::dsl::draw::inv_gamma("sigma2", s.a0, s.b0, rng)?;
        let lambda2 = dpmm::dsl::draw::gamma("lambda2", s.a, s.b, rng)?;
        let tau2 = DVector::from_fn(2, |_, _| {
            dpmm::dsl::draw::exponential("tau2", lambda2 / 2.0, rng).unwrap()
        });
        let beta = DVector::from_fn(2, |j, _| {
            let z: f64 = StandardNormal.sample(rng);
            z * (sigma2 * tau2[j]).sqrt()
        });
        let data = self.data(&beta, sigma2, rng)?;
        // The state's workspace is private: start from `init`, then set every parameter.
        let mut state = ProperLasso::new(&data, s)?.init(rng)?;
        state.sigma2 = sigma2;
        state.lambda2 = lambda2;
        state.tau2 = tau2;
        state.beta = beta;
        Ok((state, data))
    }

    fn sample_data<R: Rng + ?Sized>(
        &self,
        state: &ProperLassoState,
        rng: &mut R,
    ) -> dpmm::Result<Dataset> {
        self.data(&state.beta, state.sigma2, rng)
    }

    fn sampler(&self, data: &Dataset) -> dpmm::Result<ProperLasso> {
        ProperLasso::new(data, ProperLassoSettings::default())
    }

    fn test_names(&self) -> Vec<String> {
        ["beta0", "beta1", "ln sigma2", "ln lambda2"]
            .map(String::from)
            .to_vec()
    }

    fn test_functions(&self, state: &ProperLassoState, _data: &Dataset) -> Vec<f64> {
        vec![
            state.beta[0],
            state.beta[1],
            state.sigma2.ln(),
            state.lambda2.ln(),
        ]
    }
}

#[test]
fn geweke_generated_lasso_regression() {
    let x = DMatrix::from_row_slice(
        6,
        2,
        &[
            1.0, 0.3, -0.5, 1.0, 0.2, -0.8, 1.5, 0.1, -1.0, -0.4, 0.6, 0.9,
        ],
    );
    let j = Joint { x };
    let cfg = GewekeConfig::new().marginal(6000).successive(6000).seed(3);
    let report = geweke_test(&j, &cfg).unwrap();
    println!("{report}");
    assert!(report.passed(), "{report}");
}
