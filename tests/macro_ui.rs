//! Compile-fail snapshots of the `model!` checks (trybuild). Regenerate with
//! `TRYBUILD=overwrite cargo test --release --test macro_ui` and review the diff.

#[test]
fn ui() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}
