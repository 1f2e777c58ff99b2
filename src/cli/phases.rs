//! The phases every run path shares before and after its solve: the config's overrides, the
//! flags that change how a problem is solved, `--print-config`, where each output goes and its
//! temporary file, `--compare`'s reference, the `--check` exit and the warnings. Below `run`
//! (the order of work, in either dimension) and `starts`, which both call it, so neither imports
//! each other.

use std::process::ExitCode;

use plan::io::compare::{self, Reference};
use plan::io::config;
use plan::io::output::{OutputError, PendingOutput};
use plan::io::paths::{self, Destination};
use plan::model::problem::Problem;

use crate::cli::args::{self, Cli};
use crate::cli::error::AppError;
use crate::cli::verdict::EXIT_OK;

/// Every `--set`, then `--init` as `initial_guess.from_csv`: what the config is overridden with.
pub(crate) fn overrides(cli: &Cli) -> Result<Vec<plan::io::overrides::Override>, AppError> {
    let mut overrides = cli.set.clone();
    if let Some(init) = &cli.init {
        overrides.push(args::init_override(init)?);
    }
    Ok(overrides)
}

/// The flags that change how the problem is solved, not what it is: `-q` silences Ipopt
/// whatever solver.print_level says. (A `--jobs` worker applies them as the run does.)
pub(crate) fn for_this_run<const D: usize>(cli: &Cli, problem: &mut Problem<D>) {
    if cli.quiet {
        problem.solver.print_level = 0;
    }
}

/// `--print-config`: the resolved problem's TOML `text` on standard output after the config's
/// warnings, exit 0.
pub(crate) fn print_config(cli: &Cli, text: &str, warnings: &[String]) -> Result<ExitCode, AppError> {
    use std::io::Write;
    print_warnings(cli, warnings);
    let what = "the config";
    paths::fd_writable(1).map_err(|source| OutputError::Stdout { what, source })?;
    let mut stdout = std::io::stdout().lock();
    stdout.write_all(text.as_bytes()).and_then(|()| stdout.flush()).map_err(|source| match source.kind() {
        std::io::ErrorKind::BrokenPipe => OutputError::BrokenPipe { what },
        _ => OutputError::Stdout { what, source },
    })?;
    Ok(ExitCode::from(EXIT_OK))
}

/// Where each output goes (`--out` absent: standard output).
pub(crate) struct Destinations {
    pub(crate) trajectory: Destination,
    pub(crate) summary: Option<Destination>,
    pub(crate) plot: Option<Destination>,
    pub(crate) report: Option<Destination>,
    pub(crate) export: Option<Destination>,
}

/// Where each output goes, once no output is found to be an input (the config, `--compare`'s
/// reference, `--init`, the config's `from_csv`), another output or a stream another output
/// uses: one line each.
pub(crate) fn destinations(cli: &Cli, from_csv: Option<&std::path::Path>) -> Result<Destinations, AppError> {
    let out_arg = cli.out.as_deref().unwrap_or("-".as_ref());
    let outputs = [
        ("--out", Some(out_arg)),
        ("--summary", cli.summary.as_deref()),
        ("--plot", cli.plot.as_deref()),
        ("--compare-report", cli.compare_report.as_deref()),
        ("--export-crazyflie", cli.export_crazyflie.as_deref()),
    ];
    let inputs = [
        ("--config", Some(cli.config.as_path())),
        ("--compare", cli.compare.as_deref()),
        ("--init", cli.init.as_deref()),
        ("initial_guess.from_csv", from_csv),
    ];
    paths::check_clashes(&outputs, &inputs).map_err(|e| AppError::Usage(e.to_string()))?;
    Ok(Destinations {
        trajectory: Destination::parse(out_arg),
        summary: cli.summary.as_deref().map(Destination::parse),
        plot: cli.plot.as_deref().map(Destination::parse),
        report: cli.compare_report.as_deref().map(Destination::parse),
        export: cli.export_crazyflie.as_deref().map(Destination::parse),
    })
}

/// `--compare`'s reference, read with the columns of the run's trajectory CSV header (of
/// dimension `D`), and `--tol` for those columns. A reference on another grid is a mismatch found
/// after solving (exit 3), not bad input.
pub(crate) fn reference<const D: usize>(cli: &Cli) -> Result<Option<(Reference<D>, compare::Tolerances)>, AppError> {
    let Some(path) = &cli.compare else { return Ok(None) };
    let absolute = cli.tol.of_columns(&plan::io::output::csv_header::<D>()[2..]).map_err(AppError::Usage)?;
    let reference = compare::read_reference_of::<D>(path)?;
    Ok(Some((reference, compare::Tolerances { absolute, relative: cli.rtol })))
}

/// `--check`'s test of every output: its temporary file created, then removed (on drop).
pub(crate) fn check_outputs(to: &Destinations) -> Result<(), AppError> {
    for (what, destination) in [
        ("the trajectory", Some(&to.trajectory)),
        ("the summary", to.summary.as_ref()),
        ("the plot", to.plot.as_ref()),
        ("the compare report", to.report.as_ref()),
        ("the Crazyflie export", to.export.as_ref()),
    ] {
        if let Some(d) = destination {
            drop(PendingOutput::prepare(what, d)?);
        }
    }
    Ok(())
}

/// The end of a `--check` that found nothing wrong: the warnings, `plan: FILE: OK (N = …, …
/// obstacles)` unless -q, exit 0.
pub(crate) fn check_passed(cli: &Cli, warnings: &[String], steps: usize, obstacles: usize) -> ExitCode {
    if !cli.quiet {
        print_warnings(cli, warnings);
        eprintln!(
            "plan: {}: OK (N = {steps}, {obstacles} obstacle{})",
            config::display_name(&cli.config).display(),
            if obstacles == 1 { "" } else { "s" }
        );
    }
    ExitCode::from(EXIT_OK)
}

pub(crate) fn print_warnings(cli: &Cli, warnings: &[String]) {
    if !cli.quiet {
        for w in warnings {
            eprintln!("plan: warning: {w}");
        }
    }
}

/// Every output's temporary file, created before the solve so that an unwritable one fails first.
pub(crate) struct Pending {
    pub(crate) trajectory: PendingOutput,
    pub(crate) summary: Option<PendingOutput>,
    pub(crate) plot: Option<PendingOutput>,
    pub(crate) report: Option<PendingOutput>,
    pub(crate) export: Option<PendingOutput>,
}

pub(crate) fn prepare_outputs(to: &Destinations) -> Result<Pending, AppError> {
    let prepare = |what, d: &Option<Destination>| d.as_ref().map(|d| PendingOutput::prepare(what, d)).transpose();
    Ok(Pending {
        trajectory: PendingOutput::prepare("the trajectory", &to.trajectory)?,
        summary: prepare("the summary", &to.summary)?,
        plot: prepare("the plot", &to.plot)?,
        report: prepare("the comparison report", &to.report)?,
        export: prepare("the Crazyflie export", &to.export)?,
    })
}
