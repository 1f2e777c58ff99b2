//! `--compare`: reading a reference trajectory CSV and comparing it with a solution, column by column.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::output::{CSV_HEADER, Row};

/// Largest trajectory CSV read (N = 100 000 at ~170 bytes a row is 17 MB).
pub const MAX_REFERENCE_BYTES: u64 = 256 * 1024 * 1024;

#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("{path} is larger than {MAX_REFERENCE_BYTES} bytes; it is not a plan trajectory CSV")]
    TooLarge { path: PathBuf },
    #[error("cannot read reference {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("reference {path} is not CSV: {message}")]
    Csv { path: PathBuf, message: String },
    #[error("reference {path} has header `{found}`; it must be exactly `{}`", CSV_HEADER.join(","))]
    Header { path: PathBuf, found: String },
    #[error("reference {path} has {found} data rows; this config's trajectory has {expected} (horizon.steps + 1)")]
    RowCount { path: PathBuf, found: usize, expected: usize },
    #[error("reference {path}, row {row}: column {column} is `{text}`, which is not a finite number")]
    Field { path: PathBuf, row: usize, column: &'static str, text: String },
}

/// A reference trajectory, already checked against the expected shape.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    pub path: PathBuf,
    pub rows: Vec<Row>,
}

/// Reads a reference CSV in plan's format with exactly `expected_rows` data rows.
pub fn read_reference(path: &Path, expected_rows: usize) -> Result<Reference, CompareError> {
    let text = crate::output::read_bounded(path, MAX_REFERENCE_BYTES)
        .map_err(|source| CompareError::Read { path: path.into(), source })?
        .ok_or_else(|| CompareError::TooLarge { path: path.into() })?;
    let csv_err = |e: csv::Error| CompareError::Csv { path: path.into(), message: e.to_string() };
    let mut reader = csv::ReaderBuilder::new().has_headers(true).trim(csv::Trim::All).from_reader(&text[..]);
    let header = reader.headers().map_err(csv_err)?.clone();
    if header.iter().ne(CSV_HEADER.iter().copied()) {
        return Err(CompareError::Header { path: path.into(), found: header.iter().collect::<Vec<_>>().join(",") });
    }
    let mut rows = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(csv_err)?;
        let mut row: Row = [None; 8];
        for (c, column) in CSV_HEADER.iter().enumerate() {
            let text = record.get(c).unwrap_or("");
            row[c] = if text.is_empty() {
                None
            } else {
                match text.parse::<f64>() {
                    Ok(v) if v.is_finite() => Some(v),
                    _ => {
                        return Err(CompareError::Field { path: path.into(), row: i + 1, column, text: text.into() });
                    }
                }
            };
        }
        rows.push(row);
    }
    if rows.len() != expected_rows {
        return Err(CompareError::RowCount { path: path.into(), found: rows.len(), expected: expected_rows });
    }
    Ok(Reference { path: path.to_path_buf(), rows })
}

/// The largest difference found, and where.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Worst {
    pub column: &'static str,
    /// Data row, 0-based (equals k).
    pub row: usize,
    pub computed: Option<f64>,
    pub reference: Option<f64>,
    /// |computed − reference|; infinite when exactly one of the two fields is empty.
    pub difference: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    pub reference: PathBuf,
    pub tolerance: f64,
    pub passed: bool,
    pub worst: Option<Worst>,
}

/// Compares every column of every row; passes when every |difference| ≤ tolerance.
pub fn compare(computed: &[Row], reference: &Reference, tolerance: f64) -> Comparison {
    let mut worst: Option<Worst> = None;
    for (row, (a, b)) in computed.iter().zip(&reference.rows).enumerate() {
        for (c, column) in CSV_HEADER.iter().enumerate() {
            let difference = match (a[c], b[c]) {
                (None, None) => 0.0,
                (Some(x), Some(y)) => (x - y).abs(),
                _ => f64::INFINITY,
            };
            if worst.as_ref().is_none_or(|w| difference > w.difference) {
                worst = Some(Worst { column, row, computed: a[c], reference: b[c], difference });
            }
        }
    }
    let passed = computed.len() == reference.rows.len() && worst.as_ref().is_none_or(|w| w.difference <= tolerance);
    Comparison { reference: reference.path.clone(), tolerance, passed, worst }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(rows: Vec<Row>) -> Reference {
        Reference { path: "ref.csv".into(), rows }
    }

    #[test]
    fn finds_the_worst_column_and_row() {
        let a: Vec<Row> = vec![[Some(0.0); 8], [Some(1.0), Some(0.25), Some(1.0), Some(2.0), Some(0.0), Some(0.0), None, None]];
        let mut b = a.clone();
        b[1][3] = Some(2.5);
        b[0][2] = Some(1e-7);
        let c = compare(&a, &reference(b), 1e-6);
        assert!(!c.passed);
        let w = c.worst.unwrap();
        assert_eq!((w.column, w.row, w.difference), ("py", 1, 0.5));
        assert!(compare(&a, &reference(a.clone()), 0.0).passed);
    }

    #[test]
    fn an_empty_field_against_a_number_fails() {
        let a: Vec<Row> = vec![[Some(0.0), Some(0.0), Some(0.0), Some(0.0), Some(0.0), Some(0.0), None, None]];
        let mut b = a.clone();
        b[0][6] = Some(0.0);
        let c = compare(&a, &reference(b), 1.0);
        assert!(!c.passed);
        assert_eq!(c.worst.unwrap().column, "ax");
    }

    #[test]
    fn malformed_references_are_typed_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.csv");
        std::fs::write(&p, "k,t,x\n0,0,0\n").unwrap();
        assert!(matches!(read_reference(&p, 1), Err(CompareError::Header { .. })));
        std::fs::write(&p, "k,t,px,py,vx,vy,ax,ay\n0,0,0,0,0,0,1,1\n1,0.25,0,0,0,0,,\n").unwrap();
        assert!(matches!(read_reference(&p, 3), Err(CompareError::RowCount { found: 2, expected: 3, .. })));
        assert!(read_reference(&p, 2).is_ok());
        std::fs::write(&p, "k,t,px,py,vx,vy,ax,ay\n0,0,nan,0,0,0,1,1\n").unwrap();
        assert!(matches!(read_reference(&p, 1), Err(CompareError::Field { column: "px", .. })));
    }
}
