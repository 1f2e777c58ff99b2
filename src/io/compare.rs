//! Trajectory CSV files read back: the one reader shared by `--compare` and the warm start
//! (`--init`, `initial_guess.from_csv`), and `--compare` itself: per-column and relative
//! tolerances, the cell-by-cell comparison, its summary and its `--compare-report` CSV. Both
//! work on rows of either dimension `D` (`output::Row<D>`): the columns of its header
//! (`output::csv_header`): `k,t`, the state (positions, velocities), the control (the last D
//! columns, empty on the final row).

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::ser::SerializeMap;

use crate::human::exact;
use crate::io::output::{Row, csv_header, format_float};
use crate::model::kinematics::DIM;
use crate::model::trajectory::{control_index, state_index, variable_count};

/// Largest trajectory CSV read (N = 100 000 at ~170 bytes a row is 17 MB).
pub(crate) const MAX_TRAJECTORY_CSV_BYTES: u64 = 256 * 1024 * 1024;

/// Every data column `--tol` may name: those of a 2D or a 3D trajectory CSV.
pub const TOLERANCE_COLUMNS: [&str; 9] = ["px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az"];

/// The first control column of a row in `D` dimensions: k, t, 2 × D state components, D controls.
const fn first_control(d: usize) -> usize {
    2 + 2 * d
}

/// The absolute tolerance of every column not named in `--tol`.
pub(crate) const DEFAULT_TOLERANCE: f64 = 1e-6;

/// Two grid times are the same when they differ by at most this times max(1, |t|).
const GRID_TIME_TOLERANCE: f64 = 1e-9;

/// The header of the `--compare-report` CSV.
pub(crate) const REPORT_HEADER: [&str; 7] = ["k", "t", "column", "computed", "reference", "difference", "allowed"];

/// A trajectory CSV that cannot be read. Messages start with the file and, where one is meant,
/// its line (1-based, the header is line 1) and the row's k; the caller says which file it is
/// (the `--compare` reference, the `--init` file).
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    #[error("{path} is larger than {MAX_TRAJECTORY_CSV_BYTES} bytes; it is not a trajectory CSV")]
    TooLarge { path: PathBuf },
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: io::Error },
    #[error("{path} is empty; it needs the header {expected}")]
    Empty { path: PathBuf, expected: String },
    #[error("{path}, line {line}: {message}")]
    Syntax { path: PathBuf, line: u64, message: String },
    #[error(
        "{path}, line {line}: header `{found}` {problem}; it needs the columns {expected} (in any order; a leading unnamed index column and other columns are ignored)"
    )]
    Header { path: PathBuf, line: u64, found: String, problem: String, expected: String },
    #[error("{path}, line {line} (k = {k}): column {column} is `{text}`, {reason}")]
    Field { path: PathBuf, line: u64, k: usize, column: &'static str, text: String, reason: String },
}

/// A trajectory CSV as read: rows in plan's column order (`header`), whatever order the file had.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryCsv<const D: usize = DIM> {
    pub path: PathBuf,
    /// The columns read, in the order of each row: plan's header of this dimension.
    pub header: &'static [&'static str],
    /// `k` and `t` and the states are always numbers; the controls are `None` where the file
    /// has an empty field or `nan` (the last row's controls).
    pub rows: Vec<Row<D>>,
    /// The file line of each row (1-based; the header is line 1).
    pub lines: Vec<u64>,
    /// Named columns the file has beyond plan's, in file order; they were not read.
    pub ignored_columns: Vec<String>,
}

impl<const D: usize> TrajectoryCsv<D> {
    /// The warning to show when columns were ignored; `role` names the file (`--compare`).
    pub fn ignored_warning(&self, role: &str) -> Option<String> {
        (!self.ignored_columns.is_empty()).then(|| {
            let names: Vec<String> = self.ignored_columns.iter().map(|c| format!("`{c}`")).collect();
            format!(
                "{role} {}: ignoring column{} {} (only {} are read)",
                self.path.display(),
                if names.len() == 1 { "" } else { "s" },
                names.join(", "),
                self.header.join(",")
            )
        })
    }
}

/// The `--compare` reference (a 2D one by default).
pub type Reference<const D: usize = DIM> = TrajectoryCsv<D>;

/// Reads a 2D `--compare` reference (any row count: a different grid is a mismatch, found later).
pub fn read_reference(path: &Path) -> Result<Reference, CsvError> {
    read_reference_of::<2>(path)
}

/// Reads a trajectory CSV (a `--compare` reference, a warm start) with the columns of plan's
/// header of dimension `D` (a file lacking one of them is malformed, exit 2), as
/// [`read_trajectory_csv`] describes.
pub fn read_reference_of<const D: usize>(path: &Path) -> Result<Reference<D>, CsvError> {
    // `-` is standard input, named `<stdin>` in messages (as `--config -` is).
    let shown = if path.as_os_str() == "-" { Path::new("<stdin>") } else { path };
    let bytes = crate::io::output::read_bounded(path, MAX_TRAJECTORY_CSV_BYTES)
        .map_err(|source| CsvError::Read { path: shown.into(), source })?
        .ok_or_else(|| CsvError::TooLarge { path: shown.into() })?;
    parse_rows(shown, &bytes)
}

/// Reads a trajectory CSV: plan's own output, and the same columns as written by other tools:
/// numpy's `savetxt` (`# ` before the header, `%.18e` numbers, `nan` for the empty controls),
/// pandas' `to_csv` (a leading index column, unnamed or named), columns in any order (matched
/// by name) and extra columns (ignored, listed in `ignored_columns`). Commas only.
pub(crate) fn read_trajectory_csv(path: &Path) -> Result<TrajectoryCsv, CsvError> {
    read_reference_of::<2>(path)
}

/// A starting trajectory (`initial_guess.from_csv`, `--init`) read from a trajectory CSV of
/// dimension `D` (any file [`read_trajectory_csv`] takes) into the variable layout of a problem
/// of `steps` × `dt`, with the warning about the columns it ignored (`role` names the file in
/// it). It must have `steps + 1` rows on the grid (k = 0..N, t = k·dt within 1e-9·(1 + |t|)) and
/// a control on every row but the last. The error names the file and, where one is meant, its
/// line and k, for the caller to name its key.
pub fn read_warm_start<const D: usize>(
    path: &Path,
    steps: usize,
    dt: f64,
    free_time: bool,
    role: &str,
) -> Result<(WarmStart, Option<String>), String> {
    let csv = read_reference_of::<D>(path).map_err(|e| e.to_string())?;
    let shown = path.display();
    if csv.rows.len() != steps + 1 {
        return Err(format!(
            "{shown} has {} data rows; horizon.steps = {steps} needs {} (k = 0..{steps})",
            csv.rows.len(),
            steps + 1
        ));
    }
    let show = |v: Option<f64>| v.map_or_else(String::new, format_float);
    let header = csv_header::<D>();
    // Read as the double integrator's (p, v, a) stage vector: a higher-order problem lifts it
    // (`guess::lift`).
    let order = 2;
    let mut z = vec![0.0; variable_count::<D>(order, steps)];
    let mut times = Vec::with_capacity(steps + 1);
    for (k, (row, line)) in csv.rows.iter().zip(&csv.lines).enumerate() {
        if let Some(expected) = knot_time_expected(k, row[0], row[1], times.last().copied(), dt, free_time) {
            return Err(format!("{shown}, line {line}: k = {}, t = {}; {expected}", show_k(row[0]), show(row[1])));
        }
        times.push(row[1].unwrap_or_default());
        for c in 0..2 * D {
            // The reader refuses empty states; kept as an error, not a panic.
            z[state_index::<D>(order, k) + c] = row[2 + c]
                .ok_or_else(|| format!("{shown}, line {line} (k = {k}): column {} is empty", header[2 + c]))?;
        }
        if k < steps {
            for c in 0..D {
                let column = first_control(D) + c;
                z[control_index::<D>(order, k) + c] = row[column].ok_or_else(|| {
                    format!(
                        "{shown}, line {line} (k = {k}): column {} is empty; every row but the last (k = {steps}) needs a control",
                        header[column]
                    )
                })?;
            }
        }
    }
    Ok((WarmStart { z, times }, csv.ignored_warning(role)))
}

/// A starting trajectory read from a CSV: the double integrator's stage vector and each row's t.
#[derive(Debug, Clone, PartialEq)]
pub struct WarmStart {
    pub z: Vec<f64>,
    pub times: Vec<f64>,
}

/// What row k of a starting trajectory should have said, or None when its `k` and `t` fit: on
/// the fixed grid t = k·dt (to 1e-9 relative); with `horizon.free_time` (`free_time`) any
/// strictly increasing t from 0, `previous` the row before's (the CSV of a free-time plan,
/// whose t is non-uniform: read as the first guess of the intervals).
pub(crate) fn knot_time_expected(
    k: usize,
    index: Option<f64>,
    t: Option<f64>,
    previous: Option<f64>,
    dt: f64,
    free_time: bool,
) -> Option<String> {
    let grid = k as f64 * dt;
    let fits = match (t, previous) {
        (Some(t), _) if !free_time => (t - grid).abs() <= 1e-9 * (1.0 + t.abs()),
        (Some(t), None) => t == 0.0,
        (Some(t), Some(before)) => t.is_finite() && t > before,
        (None, _) => false,
    };
    if index == Some(k as f64) && fits {
        return None;
    }
    Some(match (free_time, previous) {
        (false, _) => format!("expected k = {k}, t = {} (horizon.dt = {dt})", format_float(grid)),
        (true, None) => format!("expected k = {k}, t = 0"),
        (true, Some(before)) => format!(
            "expected k = {k} and t above the previous row's {} (with horizon.free_time t may step unevenly, \
             but only forwards)",
            format_float(before)
        ),
    })
}

/// [`read_trajectory_csv`] on bytes already read (`path` is used in messages only).
#[cfg(test)]
pub(crate) fn parse_trajectory_csv(path: &Path, bytes: &[u8]) -> Result<TrajectoryCsv, CsvError> {
    parse_rows::<2>(path, bytes)
}

/// Reads the columns of `header` from a trajectory CSV's bytes, as [`read_trajectory_csv`]
/// describes (`path` is used in messages only).
fn parse_rows<const D: usize>(path: &Path, bytes: &[u8]) -> Result<TrajectoryCsv<D>, CsvError> {
    let header_wanted = csv_header::<D>();
    let expected = header_wanted.join(",");
    let control_from = first_control(D);
    // "ax and ay", "ax, ay and az".
    let controls = match header_wanted[control_from..].split_last() {
        Some((last, [])) => last.to_string(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
        None => String::new(),
    };
    let mut body = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    // numpy.savetxt writes its header as a comment: `# k,t,...`. Only line 1 is affected, so
    // line numbers stay those of the file.
    if let Some(rest) = body.strip_prefix(b"#") {
        body = rest.trim_ascii_start();
    }
    if body.iter().all(u8::is_ascii_whitespace) {
        return Err(CsvError::Empty { path: path.into(), expected });
    }
    // The file line of a position the reader reports, counted here from its byte offset: after a
    // CRLF record the csv crate puts the next record's start on the CR's '\n' and counts one
    // line short (a Windows file); the '\n' at the offset itself is counted as that line's start.
    let skipped = bytes.len() - body.len();
    let line_of = |position: &csv::Position| {
        let end = (skipped + position.byte() as usize + 1).min(bytes.len());
        1 + bytes[..end].iter().filter(|&&b| b == b'\n').count() as u64
    };
    let syntax = |e: csv::Error| {
        let line = e.position().map_or(0, line_of);
        let message = match e.kind() {
            csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
                format!("has {len} fields; the header has {expected_len}")
            }
            csv::ErrorKind::Utf8 { .. } => "is not UTF-8 text".to_string(),
            _ => e.to_string(),
        };
        CsvError::Syntax { path: path.into(), line, message }
    };
    let mut reader = csv::ReaderBuilder::new().has_headers(true).trim(csv::Trim::All).from_reader(body);
    let header = reader.headers().map_err(syntax)?.clone();
    let header_line = header.position().map_or(1, line_of);
    let header_error = |problem: String| CsvError::Header {
        path: path.into(),
        line: header_line,
        found: header.iter().collect::<Vec<_>>().join(","),
        problem,
        expected: expected.clone(),
    };

    // Fast path: plan's own header maps column c to field c.
    let mut field_of: Vec<Option<usize>> = vec![None; header_wanted.len()];
    let mut ignored_columns = Vec::new();
    if header.iter().eq(header_wanted.iter().copied()) {
        field_of = (0..header_wanted.len()).map(Some).collect();
    } else {
        if header.len() == 1 && header[0].split_ascii_whitespace().count() > 1 {
            return Err(header_error("is not comma-separated (numpy: np.savetxt(..., delimiter=\",\"))".to_string()));
        }
        for (i, name) in header.iter().enumerate() {
            match header_wanted.iter().position(|c| *c == name) {
                Some(c) if field_of[c].is_some() => {
                    return Err(header_error(format!("names column {name} twice")));
                }
                Some(c) => field_of[c] = Some(i),
                // pandas' to_csv writes its index first, under an empty name.
                None if name.is_empty() && i == 0 => {}
                None if name.is_empty() => {
                    return Err(header_error(format!("has an unnamed column (field {})", i + 1)));
                }
                None => ignored_columns.push(name.to_string()),
            }
        }
        let missing: Vec<&str> =
            header_wanted.iter().zip(&field_of).filter(|(_, f)| f.is_none()).map(|(c, _)| *c).collect();
        if !missing.is_empty() {
            return Err(header_error(format!(
                "lacks column{} {}",
                if missing.len() == 1 { "" } else { "s" },
                missing.join(", ")
            )));
        }
    }

    let mut rows = Vec::new();
    let mut lines = Vec::new();
    let mut record = csv::StringRecord::new();
    while reader.read_record(&mut record).map_err(syntax)? {
        let line = record.position().map_or(0, line_of);
        let k = rows.len();
        let mut row = Row::<D>::empty();
        for (c, column) in header_wanted.iter().enumerate() {
            let field = field_of[c].expect("every column is mapped");
            let text = record.get(field).unwrap_or("");
            let control = c >= control_from;
            let bad =
                |reason: String| CsvError::Field { path: path.into(), line, k, column, text: text.into(), reason };
            row[c] = match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Some(v),
                Ok(v) if v.is_nan() && control => None,
                _ if text.is_empty() && control => None,
                _ if text.is_empty() => {
                    return Err(bad(format!("which is empty; only {controls} may be (no control at the final k)")));
                }
                Ok(v) if v.is_nan() => {
                    return Err(bad(format!("not a number; only {controls} may be nan (no control at the final k)")));
                }
                _ => return Err(bad("which is not a finite number".to_string())),
            };
        }
        rows.push(row);
        lines.push(line);
    }
    Ok(TrajectoryCsv { path: path.to_path_buf(), header: header_wanted, rows, lines, ignored_columns })
}

/// One number per data column of a trajectory CSV (`columns`: its header after `k,t`),
/// serialised as `{"px": …, …, "ay": …}`.
#[derive(Debug, Clone, PartialEq)]
pub struct PerColumn {
    columns: &'static [&'static str],
    values: Vec<f64>,
}

impl PerColumn {
    /// The same number for every column.
    pub fn uniform(columns: &'static [&'static str], value: f64) -> PerColumn {
        PerColumn { columns, values: vec![value; columns.len()] }
    }

    /// One number per column, in the columns' order.
    pub fn new(columns: &'static [&'static str], values: Vec<f64>) -> PerColumn {
        assert_eq!(columns.len(), values.len(), "one value per column");
        PerColumn { columns, values }
    }

    pub fn columns(&self) -> &'static [&'static str] {
        self.columns
    }

    pub fn values(&self) -> &[f64] {
        &self.values
    }
}

impl Serialize for PerColumn {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.values.len()))?;
        for (name, value) in self.columns.iter().zip(&self.values) {
            map.serialize_entry(name, value)?;
        }
        map.end()
    }
}

/// What `--compare` accepts: a cell passes when |computed − reference| ≤ absolute[column] +
/// relative·|reference|.
#[derive(Debug, Clone, PartialEq)]
pub struct Tolerances {
    pub absolute: PerColumn,
    pub relative: f64,
}

/// `--tol` as given: a tolerance for every column not named, and those named, before the run's
/// dimension says which columns there are ([`ToleranceSpec::of_columns`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ToleranceSpec {
    default: f64,
    named: Vec<(&'static str, f64)>,
}

impl ToleranceSpec {
    /// The tolerance of each of `columns` (a trajectory CSV's data columns); a named column the
    /// trajectory does not have (`pz` of a 2D run) is an error naming it and the columns there are.
    pub fn of_columns(&self, columns: &'static [&'static str]) -> Result<PerColumn, String> {
        if let Some((column, _)) = self.named.iter().find(|(c, _)| !columns.contains(c)) {
            return Err(format!(
                "--tol {column}=...: this run's trajectory has no column {column} ({}D: {}); name one of them",
                (columns.len()) / 3,
                columns.join(", ")
            ));
        }
        let values =
            columns.iter().map(|c| self.named.iter().find(|(n, _)| n == c).map_or(self.default, |&(_, t)| t)).collect();
        Ok(PerColumn { columns, values })
    }
}

fn tolerance_number(text: &str, what: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.0 => Ok(t),
        _ => Err(format!("{what} `{}` is not a finite number >= 0", text.trim())),
    }
}

/// Parses `--tol`: `T` (every column), or `COLUMN=T,…` (the others keep 1e-6), where a bare `T`
/// in the list sets the tolerance of the columns not named. The columns are those of either
/// dimension ([`TOLERANCE_COLUMNS`]); the run's own are checked by [`ToleranceSpec::of_columns`].
pub fn parse_tolerances(arg: &str) -> Result<ToleranceSpec, String> {
    let mut named: Vec<(&'static str, f64)> = Vec::new();
    let mut default: Option<f64> = None;
    for item in arg.split(',') {
        match item.split_once('=') {
            None => {
                if default.is_some() {
                    return Err(format!("`{arg}` gives the default tolerance twice"));
                }
                default = Some(tolerance_number(item, "tolerance")?);
            }
            Some((column, value)) => {
                let column = column.trim();
                let c = TOLERANCE_COLUMNS.iter().find(|d| **d == column).ok_or_else(|| {
                    if column == "k" || column == "t" {
                        format!(
                            "column {column} is the grid (checked structurally, not with a tolerance); name one of {}",
                            TOLERANCE_COLUMNS.join(", ")
                        )
                    } else {
                        format!("`{column}` is not a column; name one of {}", TOLERANCE_COLUMNS.join(", "))
                    }
                })?;
                if named.iter().any(|(n, _)| n == c) {
                    return Err(format!("column {column} is given twice"));
                }
                named.push((c, tolerance_number(value, &format!("the tolerance of {column}"))?));
            }
        }
    }
    Ok(ToleranceSpec { default: default.unwrap_or(DEFAULT_TOLERANCE), named })
}

/// Parses `--rtol`.
pub fn parse_relative_tolerance(arg: &str) -> Result<f64, String> {
    tolerance_number(arg, "relative tolerance")
}

/// One cell that failed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failure {
    pub k: usize,
    pub t: f64,
    pub column: &'static str,
    /// The reference file's line of this row (1-based; the header is line 1).
    pub line: u64,
    /// Absent when the computed cell is empty (`missing` is then "computed").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub computed: Option<f64>,
    /// Absent when the reference cell is empty or `nan` (`missing` is then "reference").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<f64>,
    /// |computed − reference|; absent when one side is missing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub difference: Option<f64>,
    /// tol[column] + rtol·|reference| (tol[column] when the reference is missing).
    pub allowed: f64,
    /// "computed" or "reference": the side that is empty while the other is a number.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub missing: Option<&'static str>,
}

/// The result of `--compare`: what was compared, with what tolerances, and what failed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Serialised as `reference_file` (`reference` is a cell's value in a failure).
    #[serde(rename = "reference_file", serialize_with = "crate::io::json::lossy_path")]
    pub reference: PathBuf,
    passed: bool,
    pub tolerance: PerColumn,
    pub rtol: f64,
    /// Rows of the trajectory written (the dense rows with `--sample-dt`).
    pub rows: usize,
    pub reference_rows: usize,
    /// Why the two files do not share a grid (row count, k or t); then no cell is compared.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grid_mismatch: Option<String>,
    pub cells_compared: usize,
    /// Cells over their allowed difference, plus cells where exactly one side is empty.
    pub failing_cells: usize,
    /// Of `failing_cells`, those where exactly one side is empty.
    pub missing_cells: usize,
    /// Largest |difference| per column over the cells where both sides are numbers; absent on a
    /// grid mismatch, when no cell was compared (0 there would claim agreement).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_difference: Option<PerColumn>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_failure: Option<Failure>,
    /// The failing cell with the largest |difference| (a missing one only when none other fails).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_failure: Option<Failure>,
    /// What was compared: `"written"` (the trajectory written, the default) or `"not written"`
    /// (the solver did not converge and nothing was written without `--write-failed`: the
    /// iterate the solver returned was compared, see [`Comparison::of_trajectory_written`]).
    pub trajectory: &'static str,
}

/// A cell and its verdict, as visited by [`cells`].
struct Cell {
    failure: Option<Failure>,
    column: usize,
    difference: Option<f64>,
}

/// Where the grids differ, if they do: the reference's k column (0, 1, 2, … row by row, so a
/// repeated or skipped row is named by its line), then the row count, then t, row by row.
fn grid_mismatch<const D: usize>(computed: &[Row<D>], reference: &Reference<D>) -> Option<String> {
    for (k, (b, line)) in reference.rows.iter().zip(&reference.lines).enumerate() {
        if b[0] != Some(k as f64) {
            return Some(format!("line {line} of the reference has k = {}; expected k = {k}", show_k(b[0])));
        }
    }
    let (n, m) = (computed.len(), reference.rows.len());
    let span = |rows: usize| if rows == 0 { "none".to_string() } else { format!("k = 0..{}", rows - 1) };
    if n != m {
        return Some(format!("the reference has {m} rows ({}), the trajectory written has {n} ({})", span(m), span(n)));
    }
    for (k, (a, b)) in computed.iter().zip(&reference.rows).enumerate() {
        let line = reference.lines[k];
        let show = |v: Option<f64>| v.map_or_else(|| "(empty)".to_string(), format_float);
        let same_time =
            matches!((a[1], b[1]), (Some(ta), Some(tb)) if (ta - tb).abs() <= GRID_TIME_TOLERANCE * ta.abs().max(1.0));
        if !same_time {
            return Some(format!(
                "at k = {k} (line {line}) the reference has t = {}, the trajectory written has t = {}",
                show(b[1]),
                show(a[1])
            ));
        }
    }
    None
}

/// Visits every data cell of two rows sets on the same grid, with its verdict.
fn cells<const D: usize>(
    computed: &[Row<D>],
    reference: &Reference<D>,
    tolerances: &Tolerances,
    mut visit: impl FnMut(Cell),
) {
    debug_assert_eq!(tolerances.absolute.columns, &reference.header[2..]);
    for (k, (a, b)) in computed.iter().zip(&reference.rows).enumerate() {
        for (d, column) in reference.header[2..].iter().enumerate() {
            let c = d + 2;
            let x = a[c].filter(|v| v.is_finite());
            let y = b[c];
            let tol = tolerances.absolute.values[d];
            let allowed = y.map_or(tol, |y| tol + tolerances.relative * y.abs()).min(f64::MAX);
            let difference = match (x, y) {
                (Some(x), Some(y)) => Some((x - y).abs().min(f64::MAX)),
                _ => None,
            };
            let missing = match (x, y) {
                (None, Some(_)) => Some("computed"),
                (Some(_), None) => Some("reference"),
                _ => None,
            };
            let failed = missing.is_some() || difference.is_some_and(|e| e > allowed);
            let failure = failed.then(|| Failure {
                k,
                t: a[1].unwrap_or(0.0),
                column,
                line: reference.lines[k],
                computed: x,
                reference: y,
                difference,
                allowed,
                missing,
            });
            visit(Cell { failure, column: d, difference });
        }
    }
}

/// Compares the rows written with the reference: the grid (row count, k, t) structurally,
/// every data cell with `tolerances` (one per data column of the reference's header).
pub fn compare<const D: usize>(computed: &[Row<D>], reference: &Reference<D>, tolerances: &Tolerances) -> Comparison {
    let mut comparison = Comparison {
        reference: reference.path.clone(),
        passed: false,
        tolerance: tolerances.absolute.clone(),
        rtol: tolerances.relative,
        rows: computed.len(),
        reference_rows: reference.rows.len(),
        grid_mismatch: grid_mismatch(computed, reference),
        cells_compared: 0,
        failing_cells: 0,
        missing_cells: 0,
        max_difference: None,
        first_failure: None,
        worst_failure: None,
        trajectory: "written",
    };
    if comparison.grid_mismatch.is_none() {
        let c = &mut comparison;
        let max_difference = c.max_difference.insert(PerColumn::uniform(&reference.header[2..], 0.0));
        cells(computed, reference, tolerances, |cell| {
            c.cells_compared += 1;
            if let Some(e) = cell.difference {
                let max = &mut max_difference.values[cell.column];
                *max = max.max(e);
            }
            let Some(failure) = cell.failure else { return };
            c.failing_cells += 1;
            c.missing_cells += usize::from(failure.missing.is_some());
            let worse = match &c.worst_failure {
                None => true,
                Some(w) => match (failure.difference, w.difference) {
                    (Some(e), Some(we)) => e > we,
                    (Some(_), None) => true,
                    (None, _) => false,
                },
            };
            if c.first_failure.is_none() {
                c.first_failure = Some(failure.clone());
            }
            if worse {
                c.worst_failure = Some(failure);
            }
        });
    }
    comparison.passed = comparison.grid_mismatch.is_none() && comparison.failing_cells == 0;
    comparison
}

/// A `k` read from a file, for messages: an integer as the file has it (`7`, not `7.0`), anything
/// else in its shortest exact form (`7.5`), `(empty)` for an empty cell.
pub(crate) fn show_k(k: Option<f64>) -> String {
    match k {
        Some(v) if v.fract() == 0.0 && v.abs() < 9.007_199_254_740_992e15 => format!("{}", v as i64),
        Some(v) => format_float(v),
        None => "(empty)".to_string(),
    }
}

fn describe(f: &Failure, reference: &Path) -> String {
    let show = |v: Option<f64>| v.map_or_else(|| "(empty)".to_string(), format_float);
    let verdict = match f.difference {
        Some(e) => format!("|difference| {} > allowed {}", exact(e), exact(f.allowed)),
        None => format!("the {} cell is empty", f.missing.unwrap_or("other")),
    };
    format!(
        "column {} at k = {} (t = {}, line {} of {}): computed {}, reference {}, {verdict}",
        f.column,
        f.k,
        format_float(f.t),
        f.line,
        reference.display(),
        show(f.computed),
        show(f.reference)
    )
}

impl Comparison {
    /// True when the grids match and every cell is within its allowed difference.
    pub fn passed(&self) -> bool {
        self.passed
    }

    /// Records whether the rows compared are the trajectory written. When they are not (the solve
    /// did not converge and `--write-failed` was not given), the comparison is of the iterate the
    /// solver returned, which `--compare` still checks so the gap to the reference is known; the
    /// summary's `compare.trajectory` says `"not written"` and the stderr lines say so.
    /// A comparison passes only for a trajectory that was written: a gate reading
    /// `compare.passed` never passes a run that wrote nothing, even when the returned iterate
    /// matches the reference (`describe_failures` then says so).
    pub fn of_trajectory_written(mut self, written: bool) -> Comparison {
        self.trajectory = if written { "written" } else { "not written" };
        self.passed &= written;
        self
    }

    /// The reference and, when nothing was written, that the returned iterate was compared.
    fn subject(&self) -> String {
        match self.trajectory {
            "written" => format!("--compare {}", self.reference.display()),
            _ => format!(
                "--compare {} (of the returned iterate, which was not written: the solver did not converge)",
                self.reference.display()
            ),
        }
    }

    /// One line for stderr saying what failed (empty when it passed): the grid difference, or
    /// the number of failing cells, the worst and the first of them.
    pub fn describe_failures(&self) -> String {
        if let Some(grid) = &self.grid_mismatch {
            return format!(
                "{}: mismatch: {grid}; no cell was compared (if the new grid is intended, regenerate the reference from the trajectory written)",
                self.subject()
            );
        }
        let (Some(worst), Some(first)) = (&self.worst_failure, &self.first_failure) else {
            return if self.passed {
                String::new()
            } else {
                format!(
                    "{}: every one of the {} cells matches, but nothing was written, so the comparison does not pass",
                    self.subject(),
                    self.cells_compared
                )
            };
        };
        let missing = if self.missing_cells > 0 {
            format!(" ({} with one side empty)", self.missing_cells)
        } else {
            String::new()
        };
        let mut text = format!(
            "{}: mismatch: {} of {} cells fail{missing}; worst: {}",
            self.subject(),
            self.failing_cells,
            self.cells_compared,
            describe(worst, &self.reference)
        );
        if first != worst {
            text.push_str(&format!("; first: {}", describe(first, &self.reference)));
        }
        text
    }

    /// One line for stderr when it passed: the largest |difference| against its tolerance.
    pub fn describe_pass(&self) -> String {
        let Some(max_difference) = &self.max_difference else { return String::new() };
        let (d, e) = max_difference
            .values
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
            .map_or((0, 0.0), |(d, e)| (d, *e));
        let rtol = if self.rtol > 0.0 { format!(" + {}·|reference|", exact(self.rtol)) } else { String::new() };
        format!(
            "{}: passed ({} cells; max |difference| {} in {}, tolerance {}{rtol})",
            self.subject(),
            self.cells_compared,
            exact(e),
            max_difference.columns[d],
            exact(self.tolerance.values[d])
        )
    }

    /// Writes every failing cell as CSV (`k,t,column,computed,reference,difference,allowed`;
    /// empty fields for the missing side and its difference). `computed` and `reference` must be
    /// the rows this comparison was made from; a grid mismatch writes the header only.
    pub fn write_report<const D: usize>(
        &self,
        out: impl Write,
        computed: &[Row<D>],
        reference: &Reference<D>,
    ) -> io::Result<()> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(REPORT_HEADER).map_err(crate::io::output::csv_io_error)?;
        if self.grid_mismatch.is_none() {
            let tolerances = Tolerances { absolute: self.tolerance.clone(), relative: self.rtol };
            let show = |v: Option<f64>| v.map_or_else(String::new, format_float);
            let mut result = Ok(());
            cells(computed, reference, &tolerances, |cell| {
                let Some(f) = cell.failure else { return };
                if result.is_ok() {
                    result = w.write_record([
                        f.k.to_string(),
                        format_float(f.t),
                        f.column.to_string(),
                        show(f.computed),
                        show(f.reference),
                        show(f.difference),
                        format_float(f.allowed),
                    ]);
                }
            });
            result.map_err(crate::io::output::csv_io_error)?;
        }
        w.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::output::{CSV_HEADER, Row};

    /// The data columns of a 2D trajectory CSV (`k` and `t` are the grid).
    const DATA_COLUMNS: &[&str] = CSV_HEADER.split_at(2).1;
    /// The 3D CSV header, spelled out (the test's own oracle of `csv_header::<3>()`).
    const SPATIAL_CSV_HEADER: [&str; 11] = ["k", "t", "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az"];

    fn reference(rows: Vec<Row>) -> Reference {
        let lines = (0..rows.len() as u64).map(|i| i + 2).collect();
        Reference { path: "ref.csv".into(), header: &CSV_HEADER, rows, lines, ignored_columns: Vec::new() }
    }

    fn tolerance(t: f64) -> Tolerances {
        Tolerances { absolute: PerColumn::uniform(DATA_COLUMNS, t), relative: 0.0 }
    }

    /// Two rows on the grid k = 0, 1 (t = 0, 0.25).
    fn two_rows() -> Vec<Row> {
        vec![
            Row::from_cells(&[Some(0.0), Some(0.0), Some(0.0), Some(0.0), Some(0.0), Some(0.0), Some(0.0), Some(0.0)]),
            Row::from_cells(&[Some(1.0), Some(0.25), Some(1.0), Some(2.0), Some(0.0), Some(0.0), None, None]),
        ]
    }

    fn parse(text: &str) -> Result<TrajectoryCsv, CsvError> {
        parse_trajectory_csv(Path::new("r.csv"), text.as_bytes())
    }

    #[test]
    fn finds_the_worst_and_the_first_failure() {
        let a = two_rows();
        let mut b = a.clone();
        b[1][3] = Some(2.5);
        b[0][2] = Some(1e-5);
        let c = compare(&a, &reference(b), &tolerance(1e-6));
        assert!(!c.passed());
        assert_eq!(c.failing_cells, 2);
        assert_eq!(c.cells_compared, 12);
        let w = c.worst_failure.as_ref().unwrap();
        assert_eq!((w.column, w.k, w.line, w.difference), ("py", 1, 3, Some(0.5)));
        let f = c.first_failure.as_ref().unwrap();
        assert_eq!((f.column, f.k, f.difference), ("px", 0, Some(1e-5)));
        assert_eq!(c.max_difference.as_ref().unwrap().values(), [1e-5, 0.5, 0.0, 0.0, 0.0, 0.0]);
        let text = c.describe_failures();
        assert!(
            text.contains("2 of 12 cells fail")
                && text.contains("column py at k = 1")
                && text.contains("first: column px at k = 0"),
            "{text}"
        );
        assert!(compare(&a, &reference(a.clone()), &tolerance(0.0)).passed());
        // Ordinary numbers in plain form, never `5e-1`; the user's tolerance as given.
        assert!(text.contains("|difference| 0.5 > allowed 1e-6"), "{text}");
        assert!(text.contains("|difference| 0.00001 > allowed 1e-6"), "{text}");
        assert!(!text.contains("e0") && !text.contains("e-1 "), "{text}");
    }

    #[test]
    fn a_comparison_of_an_unwritten_iterate_says_so() {
        let a = two_rows();
        let mut b = a.clone();
        b[1][3] = Some(2.5);
        let c = compare(&a, &reference(b), &tolerance(1e-6));
        assert_eq!(c.trajectory, "written");
        assert!(!c.describe_failures().contains("not written"));
        let c = c.of_trajectory_written(false);
        assert_eq!(c.trajectory, "not written");
        let text = c.describe_failures();
        assert!(text.starts_with("--compare ref.csv (of the returned iterate, which was not written"), "{text}");
        // An iterate that matches every cell still does not pass when nothing was written.
        let matched = compare(&a, &reference(a.clone()), &tolerance(0.0));
        assert!(matched.passed);
        let unwritten = matched.of_trajectory_written(false);
        assert!(!unwritten.passed);
        let text = unwritten.describe_failures();
        assert!(text.contains("which was not written") && text.contains("does not pass"), "{text}");
        assert_eq!(serde_json::to_value(&unwritten).unwrap()["trajectory"], "not written");
        assert_eq!(serde_json::to_value(&unwritten).unwrap()["passed"], false);
    }

    #[test]
    fn k_is_shown_as_the_integer_the_file_has() {
        assert_eq!(show_k(Some(7.0)), "7");
        assert_eq!(show_k(Some(-1.0)), "-1");
        assert_eq!(show_k(Some(7.5)), "7.5");
        assert_eq!(show_k(Some(1e300)), "1e300");
        assert_eq!(show_k(None), "(empty)");
    }

    #[test]
    fn per_column_and_relative_tolerances_decide_each_cell() {
        let a = two_rows();
        let mut b = a.clone();
        b[1][2] = Some(1.0 + 4e-6); // px: |d| = 4e-6
        b[1][3] = Some(2.0 - 3e-6); // py: |d| = 3e-6
        let tol = |px: f64, py: f64, rtol: f64| Tolerances {
            absolute: PerColumn::new(DATA_COLUMNS, vec![px, py, 1e-6, 1e-6, 1e-6, 1e-6]),
            relative: rtol,
        };
        assert_eq!(compare(&a, &reference(b.clone()), &tol(1e-6, 1e-6, 0.0)).failing_cells, 2);
        assert_eq!(compare(&a, &reference(b.clone()), &tol(5e-6, 1e-6, 0.0)).failing_cells, 1);
        assert!(compare(&a, &reference(b.clone()), &tol(5e-6, 5e-6, 0.0)).passed());
        // 1e-6 + 2e-6·|1.000004| ≥ 4e-6 fails just short; 1e-6 + 2e-6·|1.999997| ≥ 3e-6 passes.
        let c = compare(&a, &reference(b.clone()), &tol(1e-6, 1e-6, 2e-6));
        assert_eq!(c.failing_cells, 1);
        assert_eq!(c.worst_failure.unwrap().column, "px");
        assert!(compare(&a, &reference(b), &tol(1e-6, 1e-6, 3e-6)).passed());
    }

    #[test]
    fn an_empty_cell_against_a_number_is_a_missing_failure_not_an_infinite_difference() {
        let a = two_rows();
        let mut b = a.clone();
        b[0][6] = None;
        b[1][7] = Some(0.0);
        let c = compare(&a, &reference(b.clone()), &tolerance(1.0));
        assert!(!c.passed());
        assert_eq!((c.failing_cells, c.missing_cells), (2, 2));
        let f = c.first_failure.as_ref().unwrap();
        assert_eq!((f.column, f.k, f.missing, f.reference, f.difference), ("ax", 0, Some("reference"), None, None));
        let w = serde_json::to_value(&c).unwrap();
        assert_eq!(w["worst_failure"]["missing"], "reference");
        assert!(w["worst_failure"].get("reference").is_none() && w["worst_failure"].get("difference").is_none(), "{w}");
        assert!(!w.to_string().contains("null"), "{w}");
        let mut report = Vec::new();
        c.write_report(&mut report, &a, &reference(b)).unwrap();
        assert_eq!(
            String::from_utf8(report).unwrap(),
            "k,t,column,computed,reference,difference,allowed\n0,0.0,ax,0.0,,,1.0\n1,0.25,ay,,0.0,,1.0\n"
        );
    }

    #[test]
    fn a_different_grid_is_a_mismatch_without_cells() {
        let a = two_rows();
        let c = compare(&a, &reference(a[..1].to_vec()), &tolerance(1.0));
        assert!(!c.passed());
        assert_eq!(c.cells_compared, 0);
        assert!(
            c.grid_mismatch
                .as_deref()
                .unwrap()
                .contains("the reference has 1 rows (k = 0..0), the trajectory written has 2")
        );
        let mut b = a.clone();
        b[1][1] = Some(0.5);
        let c = compare(&a, &reference(b), &tolerance(1.0));
        assert!(
            c.describe_failures().contains("at k = 1 (line 3) the reference has t = 0.5"),
            "{}",
            c.describe_failures()
        );
        let mut b = a.clone();
        b[1][0] = Some(2.0);
        assert!(
            compare(&a, &reference(b), &tolerance(1.0)).grid_mismatch.unwrap().contains("has k = 2; expected k = 1")
        );
    }

    #[test]
    fn tolerance_flags_parse_and_refuse() {
        let planar = |arg: &str| parse_tolerances(arg).unwrap().of_columns(DATA_COLUMNS).unwrap().values().to_vec();
        assert_eq!(planar("1e-5"), [1e-5; 6]);
        assert_eq!(planar("px=1e-6,ay=2e-5"), [1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 2e-5]);
        assert_eq!(planar("1e-3, vx = 0"), [1e-3, 1e-3, 0.0, 1e-3, 1e-3, 1e-3]);
        // The 3D columns parse; a 2D run refuses them by name, a 3D one takes them.
        let spatial = &SPATIAL_CSV_HEADER[2..];
        let e = parse_tolerances("pz=1e-3").unwrap().of_columns(DATA_COLUMNS).unwrap_err();
        assert!(e.contains("no column pz (2D: px, py, vx, vy, ax, ay)"), "{e}");
        assert_eq!(
            parse_tolerances("1e-5,pz=1e-3,az=2e-3").unwrap().of_columns(spatial).unwrap().values(),
            [1e-5, 1e-5, 1e-3, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 2e-3]
        );
        for (bad, says) in [
            ("qx=1", "`qx` is not a column"),
            ("k=1", "grid"),
            ("px=-1", "px `-1`"),
            ("px=inf", "`inf`"),
            ("nan", "`nan`"),
            ("px=1,px=2", "px is given twice"),
            ("1,2", "twice"),
            ("px=", "``"),
        ] {
            let e = parse_tolerances(bad).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
        assert_eq!(parse_relative_tolerance("1e-3").unwrap(), 1e-3);
        assert!(parse_relative_tolerance("-1").is_err() && parse_relative_tolerance("inf").is_err());
    }

    #[test]
    fn reads_plan_numpy_and_pandas_files_alike() {
        let plan =
            parse("k,t,px,py,vx,vy,ax,ay\n0,0.0,0.0,0.0,0.0,0.0,1.5,-3.0\n1,0.25,0.046875,-0.09375,0.375,-0.75,,\n")
                .unwrap();
        let numpy = parse(
            "# k,t,px,py,vx,vy,ax,ay\n\
             0.000000000000000000e+00,0.000000000000000000e+00,0.000000000000000000e+00,0.000000000000000000e+00,0.000000000000000000e+00,0.000000000000000000e+00,1.500000000000000000e+00,-3.000000000000000000e+00\n\
             1.000000000000000000e+00,2.500000000000000000e-01,4.687500000000000000e-02,-9.375000000000000000e-02,3.750000000000000000e-01,-7.500000000000000000e-01,nan,nan\n",
        )
        .unwrap();
        let pandas = parse(",t,k,py,px,vx,vy,ax,ay,cost\n0,0.0,0,0.0,0.0,0.0,0.0,1.5,-3.0,1\n1,0.25,1,-0.09375,0.046875,0.375,-0.75,,,2\n").unwrap();
        assert_eq!(numpy.rows, plan.rows);
        assert_eq!(pandas.rows, plan.rows);
        assert_eq!(plan.lines, [2, 3]);
        assert!(plan.ignored_columns.is_empty() && numpy.ignored_columns.is_empty());
        assert_eq!(pandas.ignored_columns, ["cost"]);
        assert!(pandas.ignored_warning("--compare").unwrap().contains("ignoring column `cost`"));
    }

    #[test]
    fn malformed_files_name_the_line_k_and_reason() {
        let header = |e: CsvError| match e {
            CsvError::Header { problem, line, .. } => (line, problem),
            other => panic!("{other}"),
        };
        assert_eq!(header(parse("k,t,x\n0,0,0\n").unwrap_err()), (1, "lacks columns px, py, vx, vy, ax, ay".into()));
        assert!(header(parse("k,t,px,py,vx,vy,ax,ay,px\n").unwrap_err()).1.contains("px twice"));
        assert!(header(parse("k t px py vx vy ax ay\n").unwrap_err()).1.contains("delimiter"));
        let e = parse("k,t,px,py,vx,vy,ax,ay\n0,0,0,0,0,0,1,1\n1,0.25,0,0,0,0,1,1\n2,0.5,nan,0,0,0,,\n").unwrap_err();
        assert!(matches!(e, CsvError::Field { line: 4, k: 2, column: "px", .. }), "{e}");
        assert!(e.to_string().starts_with("r.csv, line 4 (k = 2): column px is `nan`"), "{e}");
        let e = parse("k,t,px,py,vx,vy,ax,ay\n0,0,0,0,0,abc,1,1\n").unwrap_err();
        assert_eq!(e.to_string(), "r.csv, line 2 (k = 0): column vy is `abc`, which is not a finite number");
        assert!(matches!(parse("k,t,px,py,vx,vy,ax,ay\n0,0,,0,0,0,1,1\n"), Err(CsvError::Field { column: "px", .. })));
        assert!(matches!(
            parse("k,t,px,py,vx,vy,ax,ay\n0,0,0,0,0,0,inf,1\n"),
            Err(CsvError::Field { column: "ax", .. })
        ));
        let e = parse("k,t,px,py,vx,vy,ax,ay\n0,0,0,0,0,0,1,1\n1,0,0\n").unwrap_err();
        assert_eq!(e.to_string(), "r.csv, line 3: has 3 fields; the header has 8");
        assert!(matches!(parse("\n"), Err(CsvError::Empty { .. })));
    }

    #[test]
    fn a_3d_reference_is_read_with_its_columns_and_a_2d_one_lacks_them() {
        assert_eq!(csv_header::<3>(), &SPATIAL_CSV_HEADER[..]);
        assert_eq!(csv_header::<2>(), &CSV_HEADER[..]);
        let parse3 = |text: &str| parse_rows::<3>(Path::new("r.csv"), text.as_bytes());
        let plan = parse3("k,t,px,py,pz,vx,vy,vz,ax,ay,az\n0,0.0,1,2,3,4,5,6,7,8,9\n1,0.25,1,2,3,4,5,6,,,\n").unwrap();
        let pandas =
            parse3(",az,ay,ax,vz,vy,vx,pz,py,px,t,k\n0,9,8,7,6,5,4,3,2,1,0.0,0\n1,,,,6,5,4,3,2,1,0.25,1\n").unwrap();
        assert_eq!(plan.rows, pandas.rows);
        let first: Vec<f64> = plan.rows[0].cells().map(|x| x.unwrap()).collect();
        assert_eq!(first, [0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
        assert_eq!(plan.rows[1].cells().skip(8).collect::<Vec<_>>(), [None, None, None]);
        let e = parse3("k,t,px,py,vx,vy,ax,ay\n0,0,0,0,0,0,1,1\n").unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("lacks columns pz, vz, az; it needs the columns k,t,px,py,pz,vx,vy,vz,ax,ay,az"),
            "{text}"
        );
        let e = parse3("k,t,px,py,pz,vx,vy,vz,ax,ay,az\n0,0,0,0,,0,0,0,1,1,1\n").unwrap_err();
        assert!(
            e.to_string()
                .ends_with("column pz is ``, which is empty; only ax, ay and az may be (no control at the final k)"),
            "{e}"
        );
        // A comparison of 3D rows names the 3D columns.
        let mut b = plan.rows.clone();
        b[0][4] = Some(3.5);
        let reference = Reference { rows: b, ..plan.clone() };
        let tolerances = Tolerances { absolute: PerColumn::uniform(&SPATIAL_CSV_HEADER[2..], 1e-6), relative: 0.0 };
        let c = compare(&plan.rows, &reference, &tolerances);
        assert_eq!((c.cells_compared, c.failing_cells), (18, 1));
        assert_eq!(c.worst_failure.as_ref().unwrap().column, "pz");
        let json = serde_json::to_value(&c).unwrap();
        assert_eq!(json["max_difference"]["pz"], 0.5);
        assert_eq!(json["tolerance"].as_object().unwrap().len(), 9);
    }
}
