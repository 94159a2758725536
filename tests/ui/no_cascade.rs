// One mistake in the block gives one error: the code that uses the model
// (its constructor, the Model and GenerativeModel traits, PLAN) still
// type-checks against the stub emitted next to the error.
use dpmm::model::Model;
use dpmm::testing::geweke::{Generated, GewekeConfig, geweke_test};

dpmm::model! {
    pub model M {
        data y, x;
        sigma2 ~ InvGamma(3.0, 2.0);
        c[i] ~ DirichletProcess(1.0) {
            beta[j] ~ Normal(0, sigma2);
        }
        y[i] ~ Normal(x[i] * beta[c[i]], sigma2 / w[i]);
    }
}

fn run(data: &dpmm::Dataset) -> dpmm::Result<()> {
    let model = M::new(data, MSettings::default())?;
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(1);
    let mut state = model.init(&mut rng)?;
    model.sweep(&mut state, &mut rng)?;
    let _ = (M::PLAN.len(), model.log_joint(&state));
    let _ = geweke_test(&Generated::new(model), &GewekeConfig::new())?;
    Ok(())
}

fn main() {
    let _ = run;
}
