//! `initial_guess.from_csv` (and `--init`): a starting trajectory read from a trajectory CSV of
//! the same horizon, every row checked against the config's grid.

use std::path::{Path, PathBuf};

use crate::io::output::CSV_HEADER;
use crate::model::trajectory::{control_index, state_index, variable_count};

use super::error::ConfigError;
use super::locate::Locator;

/// Reads a starting trajectory from a trajectory CSV of the same horizon
/// (`initial_guess.from_csv`, or `--init`, which the error's origin then names); warnings
/// (ignored columns) go to `warnings`. Returns the trajectory and the absolute path it was read
/// from.
pub(super) fn initial_trajectory(
    loc: &Locator<'_>,
    file: &Path,
    steps: usize,
    dt: f64,
    warnings: &mut Vec<String>,
) -> Result<(Vec<f64>, PathBuf), ConfigError> {
    const KEY: &str = "initial_guess.from_csv";
    // Relative to the config file (standard input: the working directory), unless it came from
    // --init (which makes it absolute).
    let path = if file.is_relative() { loc.base.join(file) } else { file.to_path_buf() };
    let shown = path.display();
    let csv = crate::io::compare::read_trajectory_csv(&path).map_err(|e| loc.invalid(KEY, e.to_string()))?;
    if csv.rows.len() != steps + 1 {
        return Err(loc.invalid(
            KEY,
            format!(
                "{shown} has {} data rows; horizon.steps = {steps} needs {} (k = 0..{steps})",
                csv.rows.len(),
                steps + 1
            ),
        ));
    }
    warnings.extend(csv.ignored_warning(KEY));
    let show = |v: Option<f64>| v.map_or_else(String::new, crate::io::output::format_float);
    let mut z = vec![0.0; variable_count(steps)];
    for (k, (row, line)) in csv.rows.iter().zip(&csv.lines).enumerate() {
        let on_grid = row[1].is_some_and(|t| (t - k as f64 * dt).abs() <= 1e-9 * (1.0 + t.abs()));
        if row[0] != Some(k as f64) || !on_grid {
            return Err(loc.invalid(
                KEY,
                format!(
                    "{shown}, line {line}: k = {}, t = {}; expected k = {k}, t = {} (horizon.dt = {dt})",
                    show(row[0]),
                    show(row[1]),
                    crate::io::output::format_float(k as f64 * dt)
                ),
            ));
        }
        for c in 0..4 {
            // The reader refuses empty states; kept as an error, not a panic.
            z[state_index(k) + c] = row[2 + c].ok_or_else(|| {
                loc.invalid(KEY, format!("{shown}, line {line} (k = {k}): column {} is empty", CSV_HEADER[2 + c]))
            })?;
        }
        if k < steps {
            for c in 0..2 {
                z[control_index(k) + c] = row[6 + c].ok_or_else(|| {
                    loc.invalid(
                        KEY,
                        format!(
                            "{shown}, line {line} (k = {k}): column {} is empty; every row but the last (k = {steps}) needs a control",
                            CSV_HEADER[6 + c]
                        ),
                    )
                })?;
            }
        }
    }
    let absolute = std::path::absolute(&path).map_err(|e| loc.invalid(KEY, format!("{}: {e}", path.display())))?;
    Ok((z, absolute))
}
