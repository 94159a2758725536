//! Compile-fail snapshots of the `model!` checks (trybuild), and the
//! suggestions of those messages applied (`tests/ui_pass/`, each must
//! compile and run). Regenerate with
//! `TRYBUILD=overwrite cargo test --release --test macro_ui` and review the diff.

#[test]
fn ui() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
    t.pass("tests/ui_pass/*.rs");
}
