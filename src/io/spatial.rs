//! The old names of the 3D outputs, kept as thin wrappers over the outputs of either dimension
//! (`io::output`'s rows and writer, `io::dense`, `io::compare::read_warm_start`) until their
//! call sites move.

use std::io::{self, Write};

use crate::io::output::Row;
use crate::model::problem::Problem;
use crate::model::trajectory::Trajectory;

/// The 3D CSV header, fixed by the interface (`io::output::csv_header::<3>()`).
pub const SPATIAL_CSV_HEADER: [&str; 11] = ["k", "t", "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az"];

/// One 3D CSV row.
pub type SpatialRow = Row<3>;

/// z as a trajectory of `problem`'s grid.
fn trajectory(problem: &Problem<3>, z: &[f64]) -> Trajectory {
    Trajectory { steps: problem.steps, dt: problem.dt, z: z.to_vec() }
}

/// z as the rows of the 3D trajectory CSV (`io::output::csv_rows::<3>`).
pub fn spatial_rows(problem: &Problem<3>, z: &[f64]) -> Vec<SpatialRow> {
    crate::io::output::csv_rows::<3>(&trajectory(problem, z))
}

/// z sampled at t = i·`sample_dt` as 3D CSV rows (`io::dense::dense_rows::<3>`).
pub fn spatial_dense_rows(
    problem: &Problem<3>,
    z: &[f64],
    sample_dt: f64,
) -> Result<Vec<SpatialRow>, crate::io::dense::DenseError> {
    crate::io::dense::dense_rows::<3>(&trajectory(problem, z), sample_dt)
}

/// Writes rows as the 3D trajectory CSV (`io::output::write_rows_csv`).
pub fn write_spatial_rows(out: impl Write, rows: &[SpatialRow]) -> io::Result<()> {
    crate::io::output::write_rows_csv(out, rows)
}

/// Reads a 3D starting trajectory (`initial_guess.from_csv`): the one reader of either
/// dimension, [`crate::io::compare::read_warm_start`].
pub fn read_spatial_trajectory(path: &std::path::Path, steps: usize, dt: f64) -> Result<Vec<f64>, String> {
    crate::io::compare::read_warm_start::<3>(path, steps, dt, "initial_guess.from_csv").map(|(z, _)| z)
}
