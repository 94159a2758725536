//! Each figure writes a non-empty PNG, and bad data is a typed error.

use dpmm_plot::*;
use nalgebra::DMatrix;

fn out(name: &str) -> String {
    let dir = std::env::temp_dir().join("dpmm-plot-tests");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name).to_string_lossy().into_owned()
}

fn png_ok(path: &str) {
    let bytes = std::fs::read(path).unwrap();
    assert!(bytes.len() > 1000, "{path} too small");
    assert_eq!(&bytes[1..4], b"PNG");
}

#[test]
fn every_figure_writes_a_png() {
    let m = DMatrix::from_fn(12, 12, |i, j| if i / 4 == j / 4 { 0.9 } else { 0.05 });
    let opts = HeatmapOptions {
        groups: Some((0..12).map(|i| i / 4).collect()),
        ..Default::default()
    };
    let p = out("heat.png");
    heatmap(&p, &m, "Co-clustering", &opts).unwrap();
    png_ok(&p);
    let p = out("hist.png");
    histogram(
        &p,
        &[(2, 0.1), (3, 0.7), (4, 0.2)],
        "Posterior of K",
        "K",
        "frequency",
    )
    .unwrap();
    png_ok(&p);
    let p = out("bars.png");
    let groups = vec!["50".to_string(), "100".into(), "200".into()];
    let series = vec![
        ("DPMM".to_string(), vec![0.3, 0.31, 0.32]),
        ("EM".into(), vec![0.4, 0.35, 0.33]),
    ];
    grouped_bars(&p, &groups, &series, "Test RMSE", "steps", "RMSE").unwrap();
    png_ok(&p);
    let p = out("trace.png");
    lines(
        &p,
        &[("K".to_string(), vec![5.0, 6.0, 5.0, 4.0])],
        "Trace",
        "sweep",
        "K",
    )
    .unwrap();
    png_ok(&p);
    let p = out("traj.png");
    let paths = vec![
        Path2d {
            points: vec![(0.0, 0.0), (1.0, 1.0)],
            group: 0,
        },
        Path2d {
            points: vec![(1.0, 0.0), (0.0, 2.0)],
            group: 1,
        },
    ];
    trajectories(&p, &paths, &["a".to_string(), "b".into()], "Trajectories").unwrap();
    png_ok(&p);
}

#[test]
fn bad_data_is_an_error_not_a_panic() {
    let p = out("bad.png");
    assert!(heatmap(&p, &DMatrix::zeros(0, 0), "x", &HeatmapOptions::default()).is_err());
    let nan = DMatrix::from_element(2, 2, f64::NAN);
    assert!(heatmap(&p, &nan, "x", &HeatmapOptions::default()).is_err());
    assert!(histogram(&p, &[], "x", "a", "b").is_err());
    assert!(
        grouped_bars(
            &p,
            &["a".into()],
            &[("s".into(), vec![1.0, 2.0])],
            "x",
            "a",
            "b"
        )
        .is_err()
    );
    assert!(lines(&p, &[("s".into(), vec![f64::INFINITY])], "x", "a", "b").is_err());
}
