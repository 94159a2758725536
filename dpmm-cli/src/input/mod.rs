//! Readers of the two input formats of `dpmm fit` and `dpmm predict`.
//!
//! - [`linear`]: linear systems already built, header `trajectory,y,x1,...,xp`,
//!   one row per row of `Y_i` / `X_i` (MATH.md section 1).
//! - [`trajectories`]: recorded states, header `trajectory,t,<state columns...>`,
//!   turned into linear systems by a potential-field representation (paper Eq. 2).
//!
//! Both readers stream the file through one reused [`csv::ByteRecord`] and
//! parse floats from bytes with the standard library's (Eisel-Lemire) parser,
//! so a 20k-row, 72-column file reads in a few tens of milliseconds. Every
//! error names the file, the line and the column, or the trajectory id.

pub mod linear;
pub mod trajectories;

use crate::error::{CliError, CliResult};
use std::path::Path;

/// Which layout an input file has.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// Decide from the header: second column `y` means `linear`, `t` means `trajectories`.
    Auto,
    /// `trajectory,y,x1,...,xp`: linear systems already built.
    Linear,
    /// `trajectory,t,<state columns...>`: recorded states.
    Trajectories,
}

/// Open a CSV reader on `path` that reports every record (we check the
/// number of fields ourselves, to name the line and both counts).
pub(crate) fn open(path: &Path) -> CliResult<csv::Reader<std::fs::File>> {
    let file = std::fs::File::open(path).map_err(|e| CliError::io(path, e))?;
    Ok(csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(file))
}

/// Display name of a path in messages.
pub(crate) fn shown(path: &Path) -> String {
    path.display().to_string()
}

/// Read the header record, or fail with a message naming the expected layout.
/// Check that a header starts with `trajectory,<second>` and has at least one
/// more column; the error quotes the expected shape and what was found.
pub(crate) fn check_header(
    header: &[String],
    file: &str,
    second: &str,
    expected: &str,
    columns: &str,
) -> CliResult<()> {
    let ok = header.len() >= 3
        && header[0].eq_ignore_ascii_case("trajectory")
        && header[1].eq_ignore_ascii_case(second);
    if ok {
        Ok(())
    } else {
        Err(CliError::input(
            file,
            Some(1),
            None,
            format!(
                "expected the header `{expected}` (at least one {columns}), found `{}`",
                header.join(",")
            ),
        ))
    }
}

pub(crate) fn read_header(
    rdr: &mut csv::Reader<std::fs::File>,
    file: &str,
    expected: &str,
) -> CliResult<Vec<String>> {
    let mut rec = csv::ByteRecord::new();
    let got = rdr
        .read_byte_record(&mut rec)
        .map_err(|e| csv_error(file, &e))?;
    if !got {
        return Err(CliError::input(
            file,
            Some(1),
            None,
            format!("empty file: expected a header `{expected}`"),
        ));
    }
    rec.iter()
        .enumerate()
        .map(|(i, b)| {
            std::str::from_utf8(b).map(str::to_string).map_err(|_| {
                CliError::input(
                    file,
                    Some(1),
                    Some((i + 1, "?")),
                    "header is not valid UTF-8",
                )
            })
        })
        .collect()
}

/// Detect the format from the header's second column.
pub fn detect(path: &Path) -> CliResult<Format> {
    let file = shown(path);
    let mut rdr = open(path)?;
    let header = read_header(&mut rdr, &file, "trajectory,y,x1,... or trajectory,t,...")?;
    match header.get(1).map(|s| s.to_ascii_lowercase()) {
        Some(s) if s == "y" => Ok(Format::Linear),
        Some(s) if s == "t" => Ok(Format::Trajectories),
        _ => Err(CliError::input(
            &file,
            Some(1),
            None,
            format!(
                "cannot tell the format from the header `{}`: expected `trajectory,y,x1,...,xp` (linear) or `trajectory,t,<state columns>` (trajectories)",
                header.join(",")
            ),
        )),
    }
}

/// Turn a csv error into a one-line input error with its line.
pub(crate) fn csv_error(file: &str, e: &csv::Error) -> CliError {
    let line = e.position().map(|p| p.line());
    let message = match e.kind() {
        csv::ErrorKind::Io(io) => format!("read error: {io}"),
        csv::ErrorKind::Utf8 { err, .. } => format!("invalid UTF-8: {err}"),
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("{len} fields, but the header has {expected_len}"),
        _ => format!("malformed CSV: {e}"),
    };
    CliError::input(file, line, None, message)
}

/// Parse one numeric cell; NaN, infinities, empty and non-numeric cells are
/// errors naming the place.
#[inline]
pub(crate) fn parse_cell(
    bytes: &[u8],
    file: &str,
    line: u64,
    col: usize,
    header: &[String],
) -> CliResult<f64> {
    let parsed = std::str::from_utf8(bytes)
        .ok()
        .and_then(|s| s.parse::<f64>().ok());
    match parsed {
        Some(v) if v.is_finite() => Ok(v),
        Some(v) => Err(CliError::input(
            file,
            Some(line),
            Some((col + 1, &header[col])),
            format!("{v} is not allowed (values must be finite numbers)"),
        )),
        None => {
            let text = String::from_utf8_lossy(bytes);
            let message = if text.is_empty() {
                "empty cell (expected a number)".to_string()
            } else {
                format!("{text:?} is not a number")
            };
            Err(CliError::input(
                file,
                Some(line),
                Some((col + 1, &header[col])),
                message,
            ))
        }
    }
}

/// Rows of one trajectory as they were read: its id, the line of its first
/// row, and its numeric cells (row-major, every column after the id).
#[derive(Debug, Clone)]
pub(crate) struct Group {
    pub id: String,
    pub first_line: u64,
    pub lines: Vec<u64>,
    pub values: Vec<f64>,
}

/// Records tokenized before their cells are parsed in parallel.
const PARSE_BATCH: usize = 1 << 14;

/// Read every data row of a file with `header`, grouping contiguous rows by
/// their first column. Checks field counts, numeric cells and that each id's
/// rows are contiguous.
///
/// The CSV is tokenized serially (ids, field counts, contiguity) in batches
/// of [`PARSE_BATCH`] records whose numeric cells are then parsed in
/// parallel on the ambient rayon pool. The values and the error do not
/// depend on the number of threads: the error is always the first one in
/// file order, as a serial reader would report it. Progress (`parsing`, by
/// bytes of the `file_bytes`-byte file) is shown unless `quiet`.
pub(crate) fn read_groups(
    rdr: &mut csv::Reader<std::fs::File>,
    file: &str,
    header: &[String],
    file_bytes: u64,
    quiet: bool,
) -> CliResult<Vec<Group>> {
    let bar = crate::progress::Phase::new("parsing", file_bytes, "bytes", quiet);
    // Reused record buffers of one batch, with each record's group and line.
    let mut batch: Vec<(csv::ByteRecord, usize, u64)> = Vec::new();
    let mut filled = 0usize;
    let mut groups: Vec<Group> = Vec::new();
    let mut seen: std::collections::HashMap<String, u64> = std::collections::HashMap::new();
    loop {
        if filled == batch.len() {
            if filled == PARSE_BATCH {
                parse_batch(&batch[..filled], &mut groups, file, header)?;
                filled = 0;
                bar.set(batch[PARSE_BATCH - 1].0.position().map_or(0, |p| p.byte()));
            } else {
                batch.push((csv::ByteRecord::new(), 0, 0));
            }
        }
        let rec = &mut batch[filled].0;
        let more = match rdr.read_byte_record(rec) {
            Ok(more) => more,
            Err(e) => {
                parse_batch(&batch[..filled], &mut groups, file, header)?;
                return Err(csv_error(file, &e));
            }
        };
        if !more {
            break;
        }
        let rec = &batch[filled].0;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() == 1 && rec[0].is_empty() {
            continue; // blank line
        }
        if let Err(e) = check_record(rec, line, &mut groups, &mut seen, file, header) {
            // Cells of earlier lines come first in file order.
            parse_batch(&batch[..filled], &mut groups, file, header)?;
            return Err(e);
        }
        let g = groups.len() - 1;
        groups[g].lines.push(line);
        batch[filled].1 = g;
        batch[filled].2 = line;
        filled += 1;
    }
    parse_batch(&batch[..filled], &mut groups, file, header)?;
    bar.finish();
    if groups.is_empty() {
        return Err(CliError::input(
            file,
            None,
            None,
            "no data rows after the header",
        ));
    }
    Ok(groups)
}

/// The structural checks of one record (field count, id, contiguity); opens
/// a new group when the id changes.
fn check_record(
    rec: &csv::ByteRecord,
    line: u64,
    groups: &mut Vec<Group>,
    seen: &mut std::collections::HashMap<String, u64>,
    file: &str,
    header: &[String],
) -> CliResult<()> {
    let ncols = header.len();
    if rec.len() != ncols {
        return Err(CliError::input(
            file,
            Some(line),
            None,
            format!(
                "{} fields, but the header has {ncols} (`{}`)",
                rec.len(),
                header.join(",")
            ),
        ));
    }
    let id_bytes = &rec[0];
    if id_bytes.is_empty() {
        return Err(CliError::input(
            file,
            Some(line),
            Some((1, &header[0])),
            "empty trajectory id",
        ));
    }
    if groups.last().is_some_and(|g| g.id.as_bytes() == id_bytes) {
        return Ok(());
    }
    let id = std::str::from_utf8(id_bytes)
        .map_err(|_| CliError::input(file, Some(line), Some((1, &header[0])), "id is not UTF-8"))?
        .to_string();
    if let Some(first) = seen.get(&id) {
        return Err(CliError::input(
            file,
            Some(line),
            Some((1, &header[0])),
            format!(
                "rows of trajectory {id:?} are not contiguous (it first appears at line {first}); group each trajectory's rows together"
            ),
        ));
    }
    seen.insert(id.clone(), line);
    groups.push(Group {
        id,
        first_line: line,
        lines: Vec::new(),
        values: Vec::with_capacity(64 * (ncols - 1)),
    });
    Ok(())
}

/// Parse the numeric cells of a batch of checked records in parallel and
/// append them to their groups in file order; the error is the first in
/// file order.
fn parse_batch(
    batch: &[(csv::ByteRecord, usize, u64)],
    groups: &mut [Group],
    file: &str,
    header: &[String],
) -> CliResult<()> {
    use rayon::prelude::*;
    const CHUNK: usize = 512;
    let ncols = header.len();
    let parsed: Vec<CliResult<Vec<f64>>> = batch
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut out = Vec::with_capacity(chunk.len() * (ncols - 1));
            for (rec, _, line) in chunk {
                for col in 1..ncols {
                    out.push(parse_cell(&rec[col], file, *line, col, header)?);
                }
            }
            Ok(out)
        })
        .collect();
    for (chunk, values) in batch.chunks(CHUNK).zip(parsed) {
        let values = values?;
        for ((_, g, _), row) in chunk.iter().zip(values.chunks_exact(ncols - 1)) {
            groups[*g].values.extend_from_slice(row);
        }
    }
    Ok(())
}

/// Quote a CSV field if it holds a comma, a quote or a line break.
pub(crate) fn csv_field(s: &str) -> std::borrow::Cow<'_, str> {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\"")).into()
    } else {
        s.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `linear` file of `m` trajectories of `rows` rows each (3 columns:
    /// id, y, x1), with `edit(line, row_text)` applied to every data line.
    fn write(dir: &Path, m: usize, rows: usize, edit: &dyn Fn(u64, String) -> String) -> String {
        let path = dir.join("in.csv");
        let mut text = String::from("trajectory,y,x1\n");
        let mut line = 1u64;
        for i in 0..m {
            for r in 0..rows {
                line += 1;
                let row = format!("t{i},{}.5,{}", i * rows + r, r as f64 * 0.25 - 1.0);
                text.push_str(&edit(line, row));
                text.push('\n');
            }
        }
        std::fs::write(&path, text).unwrap();
        path.display().to_string()
    }

    fn read_with(path: &str, threads: usize) -> CliResult<Vec<Group>> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let p = Path::new(path);
            let mut rdr = open(p)?;
            let header = read_header(&mut rdr, path, "trajectory,y,x1")?;
            read_groups(&mut rdr, path, &header, 0, true)
        })
    }

    fn line_of(e: &CliError) -> Option<u64> {
        match e {
            CliError::Input { line, .. } => *line,
            _ => None,
        }
    }

    /// Three batches of records: every value where it was written, the same
    /// on one thread and on three.
    #[test]
    fn parallel_parsing_keeps_file_order_and_values() {
        let dir = tempfile::tempdir().unwrap();
        let rows = 7;
        let m = 2 * PARSE_BATCH / rows + 11;
        let path = write(dir.path(), m, rows, &|_, s| s);
        let one = read_with(&path, 1).unwrap();
        let three = read_with(&path, 3).unwrap();
        assert_eq!(one.len(), m);
        for (i, (a, b)) in one.iter().zip(&three).enumerate() {
            assert_eq!(
                (&a.id, a.first_line, &a.lines),
                (&b.id, b.first_line, &b.lines)
            );
            assert_eq!(a.values, b.values);
            assert_eq!(a.id, format!("t{i}"));
            for r in 0..rows {
                assert_eq!(a.values[2 * r], (i * rows + r) as f64 + 0.5);
                assert_eq!(a.values[2 * r + 1], r as f64 * 0.25 - 1.0);
            }
        }
    }

    /// The error is the first in file order whatever its kind and batch: a
    /// bad cell before a wrong field count, a wrong field count before a bad
    /// cell, and a bad cell in the second batch before one in the third.
    #[test]
    fn parallel_parsing_reports_the_first_error_in_file_order() {
        let dir = tempfile::tempdir().unwrap();
        let (b, rows) = (PARSE_BATCH as u64, 5);
        let m = 3 * PARSE_BATCH / rows;
        let cases: [(u64, u64, bool); 3] = [
            (300, 400, true),
            (300, 400, false),
            (b + 20, 2 * b + 20, true),
        ];
        for (first, second, cell_first) in cases {
            let path = write(dir.path(), m, rows, &|line, s| {
                let bad_cell = format!("{},oops", s.rsplit_once(',').unwrap().0);
                let bad_count = format!("{s},1");
                match (line == first, line == second) {
                    (true, _) => {
                        if cell_first {
                            bad_cell
                        } else {
                            bad_count
                        }
                    }
                    (_, true) => {
                        if cell_first {
                            bad_count
                        } else {
                            bad_cell
                        }
                    }
                    _ => s,
                }
            });
            for threads in [1, 2] {
                let e = read_with(&path, threads).unwrap_err();
                assert_eq!(line_of(&e), Some(first), "{threads} threads: {e}");
                let text = e.to_string();
                assert!(text.contains(&path), "{text}");
                if cell_first {
                    assert!(text.contains("x1") && text.contains("oops"), "{text}");
                } else {
                    assert!(text.contains("fields"), "{text}");
                }
            }
        }
    }
}
