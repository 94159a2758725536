//! `--help` snapshot of every subcommand, compared with the checked-in
//! `tests/snapshots/help.txt`.
//!
//! To regenerate after an intended change of the command line:
//! `UPDATE_SNAPSHOTS=1 cargo test --release -p dpmm-cli --test help`
//! and review the diff of `dpmm-cli/tests/snapshots/help.txt`.

mod common;

const COMMANDS: &[&[&str]] = &[
    &["--help"],
    &["fit", "--help"],
    &["simulate", "--help"],
    &["simulate", "robot", "--help"],
    &["predict", "--help"],
    &["check", "--help"],
];

fn render() -> String {
    let mut out = String::new();
    for args in COMMANDS {
        let o = common::dpmm()
            .args(*args)
            .env("COLUMNS", "100")
            .output()
            .unwrap();
        assert!(o.status.success(), "dpmm {args:?} failed");
        out.push_str(&format!("$ dpmm {}\n", args.join(" ")));
        out.push_str(&String::from_utf8(o.stdout).unwrap());
        out.push('\n');
    }
    out
}

#[test]
fn help_matches_snapshot_and_every_subcommand_has_examples() {
    let got = render();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/help.txt");
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&path, &got).unwrap();
    }
    let want = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        got == want,
        "help output changed; regenerate with UPDATE_SNAPSHOTS=1 (see this file's header).\n--- got ---\n{got}"
    );
    // Every page with options (all but the `simulate` group) shows examples.
    for page in got
        .split("$ dpmm ")
        .filter(|p| !p.is_empty() && !p.starts_with("simulate --help"))
    {
        assert!(page.contains("Examples:"), "no examples in: {page}");
    }
}
