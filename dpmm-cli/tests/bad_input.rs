//! One test per bad-input case of issue 5: each must exit non-zero with one
//! line `error: ...` naming the file and the line and column (or the
//! trajectory id), never a panic or a backtrace.

mod common;
use common::{assert_one_line_error, run, write};

fn fit(path: &std::path::Path, dir: &tempfile::TempDir, extra: &[&str]) -> std::process::Output {
    let out = dir.path().join("out");
    let mut args = vec![
        "fit",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ];
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn non_numeric_cell_names_file_line_and_column() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "lin.csv",
        "trajectory,y,x1,x2\na,1,2,3\na,1,2,abc\n",
    );
    assert_one_line_error(
        &fit(&f, &d, &[]),
        2,
        &["lin.csv:3", "column 4 (\"x2\")", "\"abc\" is not a number"],
    );
}

#[test]
fn nan_cell_is_rejected_with_its_place() {
    let d = tempfile::tempdir().unwrap();
    let f = write(d.path(), "lin.csv", "trajectory,y,x1\na,1,2\nb,NaN,2\n");
    assert_one_line_error(
        &fit(&f, &d, &[]),
        2,
        &["lin.csv:3", "column 2 (\"y\")", "NaN"],
    );
    let f = write(d.path(), "tr.csv", "trajectory,t,u\na,0,1\na,1,inf\n");
    assert_one_line_error(
        &fit(&f, &d, &[]),
        2,
        &["tr.csv:3", "column 3 (\"u\")", "inf"],
    );
}

#[test]
fn inconsistent_column_counts_name_the_line() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "lin.csv",
        "trajectory,y,x1,x2\na,1,2,3\na,1,2,3\nb,1,2\n",
    );
    assert_one_line_error(
        &fit(&f, &d, &[]),
        2,
        &["lin.csv:4", "3 fields, but the header has 4"],
    );
}

#[test]
fn trajectory_with_too_few_rows_is_named() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "tr.csv",
        "trajectory,t,u,v\nwalk-1,0,0,0\nwalk-1,1,1,1\nwalk-2,0,1,1\n",
    );
    assert_one_line_error(
        &fit(&f, &d, &[]),
        2,
        &["tr.csv", "trajectory \"walk-2\"", "1 row(s)"],
    );
}

#[test]
fn malformed_files_are_reported_not_panicked_on() {
    let d = tempfile::tempdir().unwrap();
    // Not the expected header.
    let f = write(d.path(), "hdr.csv", "id,value\na,1\n");
    assert_one_line_error(
        &fit(&f, &d, &[]),
        2,
        &["hdr.csv:1", "cannot tell the format"],
    );
    let f = write(d.path(), "hdr2.csv", "id,value\na,1\n");
    assert_one_line_error(
        &fit(&f, &d, &["--format", "linear"]),
        2,
        &["hdr2.csv:1", "trajectory,y,x1"],
    );
    // Empty file, and a header with no data.
    let f = write(d.path(), "empty.csv", "");
    assert_one_line_error(
        &fit(&f, &d, &["--format", "linear"]),
        2,
        &["empty.csv", "empty file"],
    );
    let f = write(d.path(), "only.csv", "trajectory,y,x1\n");
    assert_one_line_error(&fit(&f, &d, &[]), 2, &["only.csv", "no data rows"]);
    // Rows of one trajectory split by another's.
    let f = write(
        d.path(),
        "split.csv",
        "trajectory,y,x1\na,1,1\nb,1,1\na,2,2\n",
    );
    assert_one_line_error(
        &fit(&f, &d, &[]),
        2,
        &["split.csv:4", "\"a\" are not contiguous", "line 2"],
    );
    // Unsorted and unevenly spaced time.
    let f = write(
        d.path(),
        "sort.csv",
        "trajectory,t,u\na,0,1\na,2,1\na,1,1\n",
    );
    assert_one_line_error(
        &fit(&f, &d, &[]),
        2,
        &["sort.csv:4", "column 2 (\"t\")", "does not increase"],
    );
    let f = write(d.path(), "gap.csv", "trajectory,t,u\na,0,1\na,1,1\na,3,1\n");
    assert_one_line_error(&fit(&f, &d, &[]), 2, &["gap.csv:3", "not evenly spaced"]);
    // Invalid UTF-8 in an id.
    let p = d.path().join("bytes.csv");
    std::fs::write(&p, b"trajectory,y,x1\n\xff\xfe,1,1\n").unwrap();
    assert_one_line_error(&fit(&p, &d, &[]), 2, &["bytes.csv:2", "column 1"]);
    // A missing file.
    let missing = d.path().join("missing.csv");
    let o = fit(&missing, &d, &[]);
    assert_ne!(o.status.code(), Some(0));
    assert!(
        common::stderr(&o).starts_with("error: ") && common::stderr(&o).contains("missing.csv")
    );
}

#[test]
fn bad_options_are_one_line_errors() {
    let d = tempfile::tempdir().unwrap();
    let f = write(d.path(), "lin.csv", "trajectory,y,x1\na,1,1\n");
    assert_one_line_error(
        &fit(&f, &d, &["--lambda-prior", "1"]),
        2,
        &["--lambda-prior"],
    );
    assert_one_line_error(&fit(&f, &d, &["--alpha", "-1"]), 2, &["--alpha -1"]);
    assert_one_line_error(
        &fit(&f, &d, &["--init", "nope.csv"]),
        2,
        &["--init \"nope.csv\""],
    );
    let labels = write(d.path(), "labels.csv", "trajectory,label\nzzz,1\n");
    assert_one_line_error(
        &fit(&f, &d, &["--init", labels.to_str().unwrap()]),
        2,
        &["labels.csv", "trajectory \"a\"", "no label"],
    );
}

#[test]
fn unknown_feature_spec_quotes_the_item() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "tr.csv",
        "trajectory,t,u,v\na,0,0,0\na,1,1,1\na,2,2,1\n",
    );
    assert_one_line_error(
        &fit(&f, &d, &["--features", "poly:2,spline:3"]),
        2,
        &["--features", "spline:3"],
    );
    assert_one_line_error(
        &fit(&f, &d, &["--features", "rbf-grid:8x8:width=abc"]),
        2,
        &["abc"],
    );
}
