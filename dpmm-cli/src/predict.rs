//! `dpmm predict --model DIR INPUT.csv`: posterior predictive membership
//! probabilities of new trajectories for the behaviors learned by `dpmm fit`,
//! and their RMSE under each behavior.
//!
//! For a new trajectory with statistics `S` (MATH.md section 2) and each saved
//! draw `s` (up to 100, evenly spaced over the kept draws), the weight of draw
//! cluster `l` is `n_l N(Y | X beta_l, sigma2 I)` (the CRP predictive times the
//! likelihood, conditional on joining an existing cluster); each draw cluster
//! counts for the learned behavior that holds most of its members, and the
//! probabilities are averaged over draws. `rmse[k]` is
//! `sqrt(||Y - X beta_k||^2 / n)` at behavior `k`'s posterior mean `beta_k`.

use crate::cli::PredictArgs;
use crate::error::{CliError, CliResult};
use crate::fit::data::{self, Transform};
use crate::fit::lossless;
use nalgebra::DVector;
use serde::Deserialize;
use std::io::Write;

#[derive(Deserialize)]
struct Behavior {
    label: usize,
    #[serde(deserialize_with = "lossless::vec::deserialize")]
    beta: Vec<f64>,
}

#[derive(Deserialize)]
struct SavedCluster {
    count: usize,
    behavior: usize,
    #[serde(deserialize_with = "lossless::vec::deserialize")]
    beta: Vec<f64>,
}

#[derive(Deserialize)]
struct SavedDraw {
    #[serde(with = "lossless::one")]
    sigma2: f64,
    clusters: Vec<SavedCluster>,
}

#[derive(Deserialize)]
struct ModelFile {
    /// `"global"` or `"per-cluster"` (absent in older files: global).
    #[serde(default)]
    noise: Option<String>,
    transform: Transform,
    feature_names: Vec<String>,
    behaviors: Vec<Behavior>,
    draws: Vec<SavedDraw>,
}

/// One saved draw: `sigma2` and, per draw cluster, `(ln n_l, behavior, beta_l)`.
type PredictiveDraw = (f64, Vec<(f64, usize, DVector<f64>)>);

/// Run `dpmm predict`.
pub fn run(args: &PredictArgs) -> CliResult<()> {
    let path = args.model.join("model.json");
    let bytes = std::fs::read(&path).map_err(|e| {
        CliError::io(
            &path,
            format!("{e} (was {} written by `dpmm fit`?)", args.model.display()),
        )
    })?;
    let model: ModelFile = serde_json::from_slice(&bytes)
        .map_err(|e| CliError::io(&path, format!("not a dpmm model file: {e}")))?;
    if model.noise.as_deref() == Some("per-cluster") {
        return Err(CliError::Usage(format!(
            "{}: fitted with --noise per-cluster; `dpmm predict` needs each cluster's own sigma^2 in the saved draws, which are not recorded yet (refit with --noise global to predict)",
            path.display()
        )));
    }
    let mut transform = model.transform.clone();
    let loaded = data::load(&args.input, &mut transform, false, true)?;
    let p = model.feature_names.len();
    if loaded.feature_names.len() != p {
        return Err(CliError::input(
            &args.input.display().to_string(),
            Some(1),
            None,
            format!(
                "{} features, but the model was fitted with {p}",
                loaded.feature_names.len()
            ),
        ));
    }
    let kb = model.behaviors.len();
    let betas: Vec<DVector<f64>> = model
        .behaviors
        .iter()
        .map(|b| DVector::from_column_slice(&b.beta))
        .collect();
    let draws: Vec<PredictiveDraw> = model
        .draws
        .iter()
        .map(|d| {
            (
                d.sigma2,
                d.clusters
                    .iter()
                    .map(|c| {
                        (
                            (c.count as f64).ln(),
                            c.behavior,
                            DVector::from_column_slice(&c.beta),
                        )
                    })
                    .collect(),
            )
        })
        .collect();

    let mut out = String::from("trajectory,best");
    for b in &model.behaviors {
        out.push_str(&format!(",p[{}]", b.label));
    }
    for b in &model.behaviors {
        out.push_str(&format!(",rmse[{}]", b.label));
    }
    out.push('\n');
    let mut logw = Vec::new();
    for (name, sys) in loaded.names.iter().zip(&loaded.systems) {
        let st = sys.suff_stats();
        let mut prob = vec![0.0; kb];
        for (sigma2, clusters) in &draws {
            logw.clear();
            logw.extend(
                clusters
                    .iter()
                    .map(|(lc, _, b)| lc + st.ln_likelihood(b, *sigma2)),
            );
            let mx = logw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let z: f64 = logw.iter().map(|w| (w - mx).exp()).sum();
            for ((_, k, _), w) in clusters.iter().zip(&logw) {
                if *k < kb {
                    prob[*k] += (w - mx).exp() / z / draws.len() as f64;
                }
            }
        }
        let total: f64 = prob.iter().sum();
        if total > 0.0 {
            for v in &mut prob {
                *v /= total; // remove round-off: the shares sum to 1
            }
        }
        let best = (0..kb)
            .max_by(|&a, &b| prob[a].total_cmp(&prob[b]))
            .map_or(0, |k| model.behaviors[k].label);
        out.push_str(&format!("{},{best}", crate::input::csv_field(name)));
        for v in &prob {
            out.push_str(&format!(",{v:?}"));
        }
        for b in &betas {
            out.push_str(&format!(",{:?}", (st.rss(b) / st.n as f64).sqrt()));
        }
        out.push('\n');
    }
    match &args.out {
        Some(p) => std::fs::write(p, out).map_err(|e| CliError::io(p, e)),
        None => std::io::stdout()
            .write_all(out.as_bytes())
            .map_err(|e| CliError::io("stdout", e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `model.json` numbers are read losslessly: the strings `"inf"`,
    /// `"-inf"` and `"NaN"` that `dpmm fit` writes for non-finite values.
    #[test]
    fn model_file_reads_non_finite_numbers() {
        let text = r#"{
            "transform": {"format": "linear", "features": "", "normalization": null, "dt": null},
            "feature_names": ["a", "b"],
            "behaviors": [{"label": 0, "size": 1, "beta": [1.5, "inf"]}],
            "draws": [{"sigma2": "inf", "clusters": [{"count": 1, "behavior": 0, "beta": ["NaN", "-inf"]}]}]
        }"#;
        let m: ModelFile = serde_json::from_str(text).unwrap();
        assert_eq!(m.behaviors[0].beta, vec![1.5, f64::INFINITY]);
        assert_eq!(m.draws[0].sigma2, f64::INFINITY);
        let b = &m.draws[0].clusters[0].beta;
        assert!(b[0].is_nan() && b[1] == f64::NEG_INFINITY);
        assert!(serde_json::from_str::<ModelFile>(&text.replace("\"inf\"]", "null]")).is_err());
    }
}
