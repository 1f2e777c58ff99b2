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
    free_time: bool,
    warnings: &mut Vec<String>,
) -> Result<(crate::io::compare::WarmStart, PathBuf), ConfigError> {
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
    // The double integrator's (p, v, a) stage vector: a higher-order problem lifts it.
    let order = 2;
    let mut z = vec![0.0; variable_count::<2>(order, steps)];
    let mut times = Vec::with_capacity(steps + 1);
    for (k, (row, line)) in csv.rows.iter().zip(&csv.lines).enumerate() {
        let previous = times.last().copied();
        if let Some(expected) = crate::io::compare::knot_time_expected(k, row[0], row[1], previous, dt, free_time) {
            return Err(loc.invalid(
                KEY,
                format!(
                    "{shown}, line {line}: k = {}, t = {}; {expected}",
                    crate::io::compare::show_k(row[0]),
                    show(row[1])
                ),
            ));
        }
        times.push(row[1].unwrap_or_default());
        for c in 0..4 {
            // The reader refuses empty states; kept as an error, not a panic.
            z[state_index::<2>(order, k) + c] = row[2 + c].ok_or_else(|| {
                loc.invalid(KEY, format!("{shown}, line {line} (k = {k}): column {} is empty", CSV_HEADER[2 + c]))
            })?;
        }
        if k < steps {
            for c in 0..2 {
                z[control_index::<2>(order, k) + c] = row[6 + c].ok_or_else(|| {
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
    Ok((crate::io::compare::WarmStart { z, times }, absolute))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The trajectory and its path, or the key and message of an `Invalid` error.
    type Guess = Result<(Vec<f64>, PathBuf), (String, String)>;

    /// Reads `csv` (written into a fresh directory as `guess.csv`, named relative to it) for a
    /// horizon of `steps` × `dt`.
    fn read(csv: &str, steps: usize, dt: f64) -> (Guess, Vec<String>) {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("guess.csv"), csv).unwrap();
        let loc = Locator { path: Path::new("c.toml"), base: dir.path(), text: "", overrides: &[] };
        let mut warnings = Vec::new();
        let got = initial_trajectory(&loc, Path::new("guess.csv"), steps, dt, false, &mut warnings)
            .map(|(w, p)| (w.z, p))
            .map_err(|e| match e {
                ConfigError::Invalid { key, message, .. } => (key, message),
                other => panic!("not Invalid: {other}"),
            });
        (got, warnings)
    }

    const TWO_STEPS: &str = "k,t,px,py,vx,vy,ax,ay\n0,0,1,2,3,4,5,6\n1,0.5,7,8,9,10,11,12\n2,1,13,14,15,16,,\n";

    #[test]
    fn rows_fill_states_and_controls_in_the_variable_layout() {
        let (got, warnings) = read(TWO_STEPS, 2, 0.5);
        let (z, path) = got.unwrap();
        assert!(warnings.is_empty());
        assert!(path.is_absolute() && path.ends_with("guess.csv"), "{}", path.display());
        let mut expected = vec![0.0; variable_count::<2>(2, 2)];
        for (k, row) in [[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [7.0, 8.0, 9.0, 10.0, 11.0, 12.0]].iter().enumerate() {
            expected[state_index::<2>(2, k)..state_index::<2>(2, k) + 4].copy_from_slice(&row[..4]);
            expected[control_index::<2>(2, k)..control_index::<2>(2, k) + 2].copy_from_slice(&row[4..]);
        }
        expected[state_index::<2>(2, 2)..state_index::<2>(2, 2) + 4].copy_from_slice(&[13.0, 14.0, 15.0, 16.0]);
        assert_eq!(z, expected);
    }

    #[test]
    fn an_unreadable_file_is_an_error_of_the_key() {
        let dir = tempfile::tempdir().unwrap();
        let loc = Locator { path: Path::new("c.toml"), base: dir.path(), text: "", overrides: &[] };
        let Err(ConfigError::Invalid { key, message, .. }) =
            initial_trajectory(&loc, Path::new("missing.csv"), 2, 0.5, false, &mut Vec::new())
        else {
            panic!("a missing file was read")
        };
        assert_eq!(key, "initial_guess.from_csv");
        assert!(message.contains("missing.csv"), "{message}");
    }

    #[test]
    fn a_file_of_another_horizon_is_refused_with_both_row_counts() {
        let (got, _) = read(TWO_STEPS, 3, 0.5);
        let (key, message) = got.unwrap_err();
        assert_eq!(key, "initial_guess.from_csv");
        assert!(message.ends_with("guess.csv has 3 data rows; horizon.steps = 3 needs 4 (k = 0..3)"), "{message}");
    }

    #[test]
    fn rows_off_the_grid_name_the_line_and_the_expected_k_and_t() {
        let (got, _) = read(TWO_STEPS, 2, 0.25);
        let (key, message) = got.unwrap_err();
        assert_eq!(key, "initial_guess.from_csv");
        assert!(
            message.ends_with("guess.csv, line 3: k = 1, t = 0.5; expected k = 1, t = 0.25 (horizon.dt = 0.25)"),
            "{message}"
        );
        let (got, _) = read(&TWO_STEPS.replace("\n1,0.5,", "\n2,0.5,"), 2, 0.5);
        assert!(got.unwrap_err().1.ends_with("line 3: k = 2, t = 0.5; expected k = 1, t = 0.5 (horizon.dt = 0.5)"));
        // Within 1e-9 relative of the grid is on it.
        assert!(read(&TWO_STEPS.replace("\n1,0.5,", "\n1,0.5000000001,"), 2, 0.5).0.is_ok());
    }

    #[test]
    fn a_missing_control_before_the_last_row_is_refused() {
        let (got, _) = read(&TWO_STEPS.replace("9,10,11,12", "9,10,11,"), 2, 0.5);
        let (key, message) = got.unwrap_err();
        assert_eq!(key, "initial_guess.from_csv");
        assert!(
            message.ends_with(
                "guess.csv, line 3 (k = 1): column ay is empty; every row but the last (k = 2) needs a control"
            ),
            "{message}"
        );
    }

    #[test]
    fn extra_columns_are_a_warning_of_the_key() {
        let csv = "k,t,px,py,vx,vy,ax,ay,cost\n0,0,1,2,3,4,5,6,0\n1,1,7,8,9,10,,,0\n";
        let (got, warnings) = read(csv, 1, 1.0);
        assert!(got.is_ok());
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].starts_with("initial_guess.from_csv ") && warnings[0].contains("`cost`"), "{warnings:?}");
    }
}
