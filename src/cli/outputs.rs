//! The files a run writes, by the dimension of its plan: the trajectory CSV's rows (knots or
//! `--sample-dt`) and header (which `--compare` reads its reference with), the plot, and the
//! Crazyflie export's pieces. The one generic run (`run`) asks `Dim<D>: Outputs<D>` for them;
//! nothing else about a run depends on the dimension.

use std::io::{self, Write};

use plan::io::compare::{Comparison, Reference, Tolerances};
use plan::io::crazyflie::{Piece, planar_pieces, spatial_pieces};
use plan::io::dense::DenseError;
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

impl Outputs<2> for Dim<2> {
    type Row = plan::io::output::Row;
    type Reference = Reference;

    fn reference(cli: &Cli) -> Result<Option<(Self::Reference, Tolerances)>, AppError> {
        crate::cli::phases::reference(cli, &plan::io::output::CSV_HEADER)
    }
    fn ignored_warning(reference: &Self::Reference) -> Option<String> {
        reference.ignored_warning("--compare")
    }
    fn rows(_: &Problem<2>, trajectory: &Trajectory, sample_dt: Option<f64>) -> Result<Vec<Self::Row>, DenseError> {
        match sample_dt {
            Some(sample_dt) => plan::io::dense::dense_rows(trajectory, sample_dt),
            None => Ok(plan::io::output::csv_rows(trajectory)),
        }
    }
    fn write_rows(out: &mut dyn Write, rows: &[Self::Row]) -> io::Result<()> {
        plan::io::output::write_rows_csv(out, rows)
    }
    fn compare(rows: &[Self::Row], reference: &Self::Reference, tolerances: &Tolerances) -> Comparison {
        plan::io::compare::compare(rows, reference, tolerances)
    }
    fn write_report(
        c: &Comparison,
        out: &mut dyn Write,
        rows: &[Self::Row],
        reference: &Self::Reference,
    ) -> io::Result<()> {
        c.write_report(out, rows, reference)
    }
    fn plot(
        problem: &Problem<2>,
        trajectory: &Trajectory,
        closest: Option<ObstacleClearance<2>>,
        banner: Option<&str>,
        routes: Option<&RouteSearch<2>>,
    ) -> Result<String, PlotError> {
        plan::io::plot::render_svg(problem, trajectory, closest, banner, routes)
    }
    fn pieces(_: &Problem<2>, trajectory: &Trajectory) -> Vec<Piece<2>> {
        planar_pieces(trajectory).collect()
    }
}

impl Outputs<3> for Dim<3> {
    type Row = plan::io::spatial::SpatialRow;
    type Reference = Reference<{ plan::io::spatial::SPATIAL_CSV_COLUMNS }>;

    fn reference(cli: &Cli) -> Result<Option<(Self::Reference, Tolerances)>, AppError> {
        crate::cli::phases::reference(cli, &plan::io::spatial::SPATIAL_CSV_HEADER)
    }
    fn ignored_warning(reference: &Self::Reference) -> Option<String> {
        reference.ignored_warning("--compare")
    }
    fn rows(
        problem: &Problem<3>,
        trajectory: &Trajectory,
        sample_dt: Option<f64>,
    ) -> Result<Vec<Self::Row>, DenseError> {
        match sample_dt {
            Some(sample_dt) => plan::io::spatial::spatial_dense_rows(problem, &trajectory.z, sample_dt),
            None => Ok(plan::io::spatial::spatial_rows(problem, &trajectory.z)),
        }
    }
    fn write_rows(out: &mut dyn Write, rows: &[Self::Row]) -> io::Result<()> {
        plan::io::spatial::write_spatial_rows(out, rows)
    }
    fn compare(rows: &[Self::Row], reference: &Self::Reference, tolerances: &Tolerances) -> Comparison {
        plan::io::compare::compare(rows, reference, tolerances)
    }
    fn write_report(
        c: &Comparison,
        out: &mut dyn Write,
        rows: &[Self::Row],
        reference: &Self::Reference,
    ) -> io::Result<()> {
        c.write_report(out, rows, reference)
    }
    fn plot(
        problem: &Problem<3>,
        trajectory: &Trajectory,
        _closest: Option<ObstacleClearance<3>>,
        banner: Option<&str>,
        routes: Option<&RouteSearch<3>>,
    ) -> Result<String, PlotError> {
        plan::io::plot::spatial::render_spatial_svg(problem, &trajectory.z, banner, routes)
    }
    fn pieces(problem: &Problem<3>, trajectory: &Trajectory) -> Vec<Piece<3>> {
        spatial_pieces(problem, &trajectory.z).collect()
    }
}
