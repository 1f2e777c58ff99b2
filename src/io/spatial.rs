//! The outputs of a 3D plan: the trajectory CSV rows (`k,t,px,py,pz,vx,vy,vz,ax,ay,az`, the
//! planar format with a z column per quantity; what is written is what `--compare` compares)
//! and the summary JSON (a subset of the planar summary's fields, with `dimension: 3`, the
//! starts, where the path comes closest, the `limits` object of the planar summary with
//! 3-vectors, and with `"global"` the routes).

use std::io::{self, Write};

use crate::io::output::format_float;
use crate::model::problem::Problem;
use crate::model::trajectory::{control_index, state_index, variable_count};

/// The 3D CSV header, fixed by the interface.
pub const SPATIAL_CSV_HEADER: [&str; 11] = ["k", "t", "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az"];

/// Columns of a 3D CSV row.
pub const SPATIAL_CSV_COLUMNS: usize = SPATIAL_CSV_HEADER.len();

/// One 3D CSV row as numbers; `None` is an empty field (the last row's controls).
pub type SpatialRow = [Option<f64>; SPATIAL_CSV_COLUMNS];

/// A row: index k, time t, position and velocity, and the control in force (`None` on the last row).
fn spatial_row(k: usize, t: f64, p: &[f64], v: &[f64], u: Option<&[f64]>) -> SpatialRow {
    let mut row = [None; SPATIAL_CSV_COLUMNS];
    row[0] = Some(k as f64);
    row[1] = Some(t);
    for (cell, &x) in row[2..].iter_mut().zip(p.iter().chain(v).chain(u.into_iter().flatten())) {
        *cell = Some(x);
    }
    row
}

/// z as the rows of the 3D trajectory CSV: row k holds t_k = k·dt, x_k and the control applied
/// on [t_k, t_{k+1}) (empty on the last row).
pub fn spatial_rows(problem: &Problem<3>, z: &[f64]) -> Vec<SpatialRow> {
    (0..=problem.steps)
        .map(|k| {
            let x = state_index::<3>(k);
            let u = control_index::<3>(k);
            let control = (k < problem.steps).then(|| &z[u..u + 3]);
            spatial_row(k, k as f64 * problem.dt, &z[x..x + 3], &z[x + 3..x + 6], control)
        })
        .collect()
}

/// z sampled at t = i·`sample_dt` (and at T if the grid does not land on it) as 3D CSV rows,
/// exactly as 2D `--sample-dt` does (`io::dense`): `k` is the sample index, each row the exact
/// state at t and the control in force on the interval holding t, the row at T x_N with empty
/// controls.
pub fn spatial_dense_rows(
    problem: &Problem<3>,
    z: &[f64],
    sample_dt: f64,
) -> Result<Vec<SpatialRow>, crate::io::dense::DenseError> {
    let n = problem.steps;
    let horizon = n as f64 * problem.dt;
    let count = crate::io::dense::dense_row_count(horizon, sample_dt)?;
    Ok((0..count)
        .map(|i| {
            let t = if i == count - 1 { horizon } else { i as f64 * sample_dt };
            match crate::io::dense::interval_at(n, problem.dt, t) {
                Some((k, tau)) => {
                    let (p, v) = problem.motion_at(z, k, tau);
                    let u = control_index::<3>(k);
                    spatial_row(i, t, &p, &v, Some(&z[u..u + 3]))
                }
                None => {
                    let x = state_index::<3>(n);
                    spatial_row(i, t, &z[x..x + 3], &z[x + 3..x + 6], None)
                }
            }
        })
        .collect())
}

/// Writes rows as the 3D trajectory CSV (header [`SPATIAL_CSV_HEADER`]), as 2D rows are written.
pub fn write_spatial_rows(out: impl Write, rows: &[SpatialRow]) -> io::Result<()> {
    crate::io::output::write_rows_with_header(out, &SPATIAL_CSV_HEADER, rows)
}

/// Reads a 3D trajectory CSV as plan writes it (header exactly [`SPATIAL_CSV_HEADER`]) into the
/// variable layout of a problem of `steps` × `dt`: a starting trajectory (`--init`,
/// `initial_guess.from_csv`). Every row's k and t must be on the grid, every cell but the last
/// row's controls a finite number. The error says which line and cell, for the caller to name
/// its key.
pub fn read_spatial_trajectory(path: &std::path::Path, steps: usize, dt: f64) -> Result<Vec<f64>, String> {
    let shown = path.display();
    let limit = 64 * 1024 * 1024 + 4096 * steps as u64;
    let bytes = crate::io::output::read_bounded(path, limit)
        .map_err(|e| format!("cannot read {shown}: {e}"))?
        .ok_or_else(|| format!("{shown} is larger than {limit} bytes, more than a plan of {steps} steps"))?;
    let mut reader = csv::ReaderBuilder::new().has_headers(true).from_reader(bytes.as_slice());
    let header = reader.headers().map_err(|e| format!("{shown}: {e}"))?.clone();
    if !header.iter().eq(SPATIAL_CSV_HEADER.iter().copied()) {
        return Err(format!(
            "{shown}: the header is `{}`; a 3D problem starts from a 3D trajectory CSV with the header `{}`",
            header.iter().collect::<Vec<_>>().join(","),
            SPATIAL_CSV_HEADER.join(",")
        ));
    }
    let mut z = vec![0.0; variable_count::<3>(steps)];
    let mut rows = 0;
    for (k, record) in reader.records().enumerate() {
        let record = record.map_err(|e| format!("{shown}: {e}"))?;
        let line = record.position().map_or(k + 2, |p| p.line() as usize);
        if k > steps {
            return Err(format!(
                "{shown} has more than {} data rows; horizon.steps = {steps} needs k = 0..{steps}",
                steps + 1
            ));
        }
        let cell = |c: usize| -> Result<Option<f64>, String> {
            let text = record.get(c).unwrap_or("");
            if text.is_empty() {
                return Ok(None);
            }
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some(v)),
                _ => Err(format!("{shown}, line {line}: {} = `{text}` is not a finite number", SPATIAL_CSV_HEADER[c])),
            }
        };
        let (kk, t) = (cell(0)?, cell(1)?);
        let on_grid = t.is_some_and(|t| (t - k as f64 * dt).abs() <= 1e-9 * (1.0 + t.abs()));
        if kk != Some(k as f64) || !on_grid {
            return Err(format!(
                "{shown}, line {line}: expected k = {k}, t = {} (horizon.dt = {dt})",
                format_float(k as f64 * dt)
            ));
        }
        for c in 0..6 {
            z[state_index::<3>(k) + c] = cell(2 + c)?.ok_or_else(|| {
                format!("{shown}, line {line} (k = {k}): column {} is empty", SPATIAL_CSV_HEADER[2 + c])
            })?;
        }
        if k < steps {
            for c in 0..3 {
                z[control_index::<3>(k) + c] = cell(8 + c)?.ok_or_else(|| {
                    format!(
                        "{shown}, line {line} (k = {k}): column {} is empty; every row but the last (k = {steps}) needs a control",
                        SPATIAL_CSV_HEADER[8 + c]
                    )
                })?;
            }
        }
        rows += 1;
    }
    if rows != steps + 1 {
        return Err(format!(
            "{shown} has {rows} data rows; horizon.steps = {steps} needs {} (k = 0..{steps})",
            steps + 1
        ));
    }
    Ok(z)
}
