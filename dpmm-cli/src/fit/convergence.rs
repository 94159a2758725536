//! The one-line convergence warning at the end of `dpmm fit`: split R-hat of
//! `K` or `log_joint` above [`RHAT_LIMIT`] in `summary.json` means the
//! chains disagree, and the point clustering should not be trusted yet.

use serde_json::Value;
use std::path::Path;

/// Split R-hat above which a run is reported as not converged.
pub const RHAT_LIMIT: f64 = 1.01;

/// The warning for a `summary.json` value, if any (one line).
pub fn warning(summary: &Value) -> Option<String> {
    let mut bad = Vec::new();
    for name in ["K", "log_joint"] {
        if let Some(r) = summary["diagnostics"][name]["split_rhat"].as_f64()
            && r > RHAT_LIMIT
        {
            bad.push(format!("{name} {r:.3}"));
        }
    }
    (!bad.is_empty()).then(|| {
        format!(
            "warning: chains have not converged (split R-hat {} > {RHAT_LIMIT}); run longer (--burn-in, --samples), try --split-merge (more with --split-merge-moves), or use more --chains",
            bad.join(", ")
        )
    })
}

/// Print [`warning`] for `dir/summary.json` on stderr, if any.
pub fn warn(dir: &Path) {
    let Ok(text) = std::fs::read(dir.join("summary.json")) else {
        return;
    };
    if let Ok(v) = serde_json::from_slice::<Value>(&text)
        && let Some(w) = warning(&v)
    {
        eprintln!("{w}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn warns_only_above_the_limit() {
        let ok =
            json!({"diagnostics": {"K": {"split_rhat": 1.004}, "log_joint": {"split_rhat": 1.0}}});
        assert_eq!(warning(&ok), None);
        let bad =
            json!({"diagnostics": {"K": {"split_rhat": 1.55}, "log_joint": {"split_rhat": 1.03}}});
        let w = warning(&bad).unwrap();
        assert!(
            w.contains("K 1.550") && w.contains("log_joint 1.030"),
            "{w}"
        );
        assert!(!w.contains('\n'));
        let missing = json!({"diagnostics": {"K": {"split_rhat": null}}});
        assert_eq!(warning(&missing), None);
    }
}
