//! The files a run writes: the trajectory CSV's rows (knots or `--sample-dt`) and header (which
//! `--compare` reads its reference with), the plot, and the Crazyflie export's pieces. The one
//! generic run (`run`) asks `Dim<D>: Outputs<D>` for them; every dimension's are the generic
//! ones of `plan::io`, so nothing about a run depends on the dimension.

use std::io::{self, Write};

use plan::io::compare::{Comparison, Reference, Tolerances};
use plan::io::crazyflie::{Piece, pieces};
use plan::io::dense::DenseError;
use plan::io::output::Row;
use plan::io::plot::PlotError;
use plan::model::dimension::{Dim, Geometry};
use plan::model::problem::Problem;
use plan::model::trajectory::{ObstacleClearance, Trajectory};
use plan::strategy::result::RouteSearch;

use crate::cli::args::Cli;
use crate::cli::error::AppError;

/// What a run of a `D`-dimensional plan writes (see the module note).
pub(crate) trait Outputs<const D: usize>: Geometry<D> {
    /// One row of the trajectory CSV (`k`, `t`, then the state and the control).
    type Row: Copy;
    /// `--compare`'s reference, read with this dimension's header.
    type Reference;

    /// `--compare`'s reference and `--tol` for its columns (`None` without `--compare`).
    fn reference(cli: &Cli) -> Result<Option<(Self::Reference, Tolerances)>, AppError>;
    /// The warning for the reference's columns that are not read.
    fn ignored_warning(reference: &Self::Reference) -> Option<String>;
    /// The rows of the trajectory CSV: one per knot, or every `sample_dt` seconds.
    fn rows(
        problem: &Problem<D>,
        trajectory: &Trajectory,
        sample_dt: Option<f64>,
    ) -> Result<Vec<Self::Row>, DenseError>;
    fn write_rows(out: &mut dyn Write, rows: &[Self::Row]) -> io::Result<()>;
    fn compare(rows: &[Self::Row], reference: &Self::Reference, tolerances: &Tolerances) -> Comparison;
    fn write_report(
        c: &Comparison,
        out: &mut dyn Write,
        rows: &[Self::Row],
        reference: &Self::Reference,
    ) -> io::Result<()>;
    /// The SVG plot (`banner`: what it says of a result that did not converge or collides).
    fn plot(
        problem: &Problem<D>,
        trajectory: &Trajectory,
        closest: Option<ObstacleClearance<D>>,
        banner: Option<&str>,
        routes: Option<&RouteSearch<D>>,
    ) -> Result<String, PlotError>;
    /// The trajectory's intervals as the Crazyflie export's pieces.
    fn pieces(problem: &Problem<D>, trajectory: &Trajectory) -> Vec<Piece<D>>;
}

/// Every dimension's outputs are the generic ones of `plan::io` (one CSV, one reader, one
/// dense path, one plot, one piece builder).
impl<const D: usize> Outputs<D> for Dim<D>
where
    Dim<D>: Geometry<D>,
{
    type Row = Row<D>;
    type Reference = Reference<D>;

    fn reference(cli: &Cli) -> Result<Option<(Self::Reference, Tolerances)>, AppError> {
        crate::cli::phases::reference::<D>(cli)
    }
    fn ignored_warning(reference: &Self::Reference) -> Option<String> {
        reference.ignored_warning("--compare")
    }
    fn rows(_: &Problem<D>, trajectory: &Trajectory, sample_dt: Option<f64>) -> Result<Vec<Self::Row>, DenseError> {
        match sample_dt {
            Some(sample_dt) => plan::io::dense::dense_rows::<D>(trajectory, sample_dt),
            None => Ok(plan::io::output::csv_rows::<D>(trajectory)),
        }
    }
    fn write_rows(out: &mut dyn Write, rows: &[Self::Row]) -> io::Result<()> {
        plan::io::output::write_rows_csv(out, rows)
    }
    fn compare(rows: &[Self::Row], reference: &Self::Reference, tolerances: &Tolerances) -> Comparison {
        // A jerk or snap model's rows compare their k, t, position, velocity and acceleration.
        let rows: Vec<Row<D>> = rows.iter().map(Row::kinematic).collect();
        plan::io::compare::compare(&rows, reference, tolerances)
    }
    fn write_report(
        c: &Comparison,
        out: &mut dyn Write,
        rows: &[Self::Row],
        reference: &Self::Reference,
    ) -> io::Result<()> {
        let rows: Vec<Row<D>> = rows.iter().map(Row::kinematic).collect();
        c.write_report(out, &rows, reference)
    }
    fn plot(
        problem: &Problem<D>,
        trajectory: &Trajectory,
        closest: Option<ObstacleClearance<D>>,
        banner: Option<&str>,
        routes: Option<&RouteSearch<D>>,
    ) -> Result<String, PlotError> {
        plan::io::plot::render_svg(problem, trajectory, closest, banner, routes)
    }
    fn pieces(_: &Problem<D>, trajectory: &Trajectory) -> Vec<Piece<D>> {
        pieces::<D>(trajectory).collect()
    }
}
