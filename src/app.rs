//! The command line: arguments, the order of work (validate everything, then solve, then write),
//! exit codes and error reporting.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;

use crate::compare::{self, CompareError};
use crate::config::{self, ConfigError};
use crate::ipopt::IpoptError;
use crate::output::{self, Destination, OutputError, PendingOutput};
use crate::overrides::Override;
use crate::planner::{self, SolveRequest};
use crate::summary::Summary;

/// Exit code: the run succeeded.
pub const EXIT_OK: u8 = 0;
/// Exit code: the solver did not converge, or an internal failure was caught.
pub const EXIT_NOT_CONVERGED: u8 = 1;
/// Exit code: bad input or usage (config, command line, unreadable or unwritable files, reference).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code: `--compare` found a difference above the tolerance.
pub const EXIT_COMPARE_MISMATCH: u8 = 3;

const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (built against Ipopt ", env!("PLAN_IPOPT_VERSION"), ")");

const AFTER_HELP: &str = "\
Exit codes:
  0  success (converged; --compare, if given, passed)
  1  the solver did not converge (status in the summary), or an internal failure was caught
  2  bad input or usage: config file, --set, command line, unreadable or unwritable files,
     malformed --compare reference, an option Ipopt rejects
  3  --compare found a difference larger than --tol

Examples:
  plan --config configs/default.toml --out traj.csv --summary run.json
  plan --config configs/default.toml --set weights.obstacle=250 --set goal.position=[9,7] -q --out w250.csv
  plan --config configs/default.toml --compare tests/reference/seed_default.csv --tol 1e-6 --out /dev/null

The README documents the formulation, every config key and the CSV and JSON formats.";

/// Plans a minimum-effort, obstacle-avoiding trajectory for a 2D double-integrator quadrotor
/// with Ipopt, and writes it as CSV.
#[derive(Debug, Parser)]
#[command(name = "plan", version = VERSION, about, long_about = None, after_help = AFTER_HELP)]
pub struct Cli {
    /// Problem setup (TOML; see configs/default.toml and the README for every key).
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,

    /// Trajectory CSV (k,t,px,py,vx,vy,ax,ay); `-` or absent: standard output.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,

    /// JSON summary (status, iterations, cost, errors, clearance, times); `-`: standard output.
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,

    /// Override one config key before validation, VALUE in TOML syntax; repeatable.
    /// E.g. weights.obstacle=250, goal.position=[9,7], obstacles.0.min=[2,3],
    /// 'obstacles=[{min=[2,3],max=[4,7]}]'.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
    pub set: Vec<Override>,

    /// After solving, compare every column with this reference CSV; exit 3 on a mismatch.
    #[arg(long, value_name = "REF.csv")]
    pub compare: Option<PathBuf>,

    /// Largest allowed |difference| for --compare.
    #[arg(long, value_name = "T", requires = "compare", default_value = "1e-6", value_parser = parse_tolerance)]
    pub tol: f64,

    /// Write the trajectory even when the solver did not converge (exit code stays 1).
    #[arg(long)]
    pub write_failed: bool,

    /// Print nothing on stderr but errors (no human summary, no warnings).
    #[arg(long, short, conflicts_with = "verbose")]
    pub quiet: bool,

    /// Show Ipopt's iteration log on stderr (print level 5 unless solver.print_level is set).
    #[arg(long, short)]
    pub verbose: bool,
}

fn parse_override(arg: &str) -> Result<Override, String> {
    arg.parse().map_err(|e| format!("{e}"))
}

fn parse_tolerance(arg: &str) -> Result<f64, String> {
    match arg.parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.0 => Ok(t),
        _ => Err(format!("`{arg}` is not a finite number >= 0")),
    }
}

/// Every failure that ends a run early, typed by where it came from.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("--compare: {0}")]
    Reference(#[from] CompareError),
    #[error("{0}")]
    Usage(String),
    #[error("{0}")]
    Ipopt(#[from] IpoptError),
}

impl AppError {
    pub fn exit_code(&self) -> ExitCode {
        ExitCode::from(match self {
            AppError::Config(_) | AppError::Output(_) | AppError::Reference(_) | AppError::Usage(_) => {
                EXIT_BAD_INPUT
            }
            AppError::Ipopt(IpoptError::OptionRejected { .. } | IpoptError::OptionNul { .. }) => EXIT_BAD_INPUT,
            AppError::Ipopt(_) => EXIT_NOT_CONVERGED,
        })
    }
}

/// The error and its causes on one line, each cause only if the message does not already say it.
pub fn error_chain(err: &dyn std::error::Error) -> String {
    let mut text = err.to_string();
    let mut source = err.source();
    while let Some(cause) = source {
        let c = cause.to_string();
        if !text.contains(&c) {
            text = format!("{text}: {c}");
        }
        source = cause.source();
    }
    text
}

/// Runs the planner for the given command line and returns the process exit code.
pub fn run(args: impl IntoIterator<Item = impl Into<OsString> + Clone>) -> Result<ExitCode, AppError> {
    let started = Instant::now();
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version print and exit 0; usage errors print and exit 2.
            e.exit();
        }
    };

    // 1. Everything that can be wrong with the input is found before any Ipopt call.
    let loaded = config::load(&cli.config, &cli.set)?;
    let problem = loaded.problem;
    let trajectory_to = Destination::parse(cli.out.as_deref().unwrap_or("-".as_ref()));
    let summary_to = cli.summary.as_deref().map(Destination::parse);
    match (&trajectory_to, &summary_to) {
        (Destination::Stdout, Some(Destination::Stdout)) => {
            return Err(AppError::Usage(
                "--summary - and the trajectory would both go to standard output; give --out FILE".into(),
            ));
        }
        (Destination::File(a), Some(Destination::File(b))) if a == b => {
            return Err(AppError::Usage(format!("--out and --summary are the same file {}", a.display())));
        }
        _ => {}
    }
    let reference = match &cli.compare {
        Some(path) => Some(compare::read_reference(path, problem.steps + 1)?),
        None => None,
    };
    let pending_trajectory = PendingOutput::prepare("the trajectory", &trajectory_to)?;
    let pending_summary = match &summary_to {
        Some(d) => Some(PendingOutput::prepare("the summary", d)?),
        None => None,
    };
    if !cli.quiet {
        for w in &loaded.warnings {
            eprintln!("plan: warning: {w}");
        }
    }

    // 2. Solve.
    let request = SolveRequest { verbose: cli.verbose, ..SolveRequest::default() };
    let solution = planner::solve(&problem, &request)?;
    let converged = solution.outcome.status.converged();
    let mut summary = Summary::new(cli.config.clone(), &problem, &solution, loaded.warnings);
    let rows = output::csv_rows(&solution.trajectory);
    if let Some(reference) = &reference {
        summary.compare = Some(compare::compare(&rows, reference, cli.tol));
    }

    // 3. Write: the trajectory only when it is a converged one (or asked for anyway).
    let write_trajectory = converged || cli.write_failed;
    summary.trajectory_written = write_trajectory;
    if write_trajectory {
        pending_trajectory.commit(|w| output::write_csv(w, &solution.trajectory))?;
    } else {
        drop(pending_trajectory);
    }
    summary.total_seconds = started.elapsed().as_secs_f64();
    if let Some(pending) = pending_summary {
        pending.commit(|w| output::write_json(w, &summary))?;
    }

    if !cli.quiet {
        eprintln!("{}", summary.human());
    }
    if !converged {
        let what = match (&trajectory_to, write_trajectory) {
            (_, true) => "the trajectory was written anyway (--write-failed)".to_string(),
            (Destination::File(p), false) => {
                format!("nothing was written to {} (--write-failed writes it anyway)", p.display())
            }
            (Destination::Stdout, false) => "no trajectory was written (--write-failed writes it anyway)".into(),
        };
        eprintln!(
            "plan: error: the solver did not converge: {} after {} iterations; {what}",
            summary.status, summary.iterations
        );
        return Ok(ExitCode::from(EXIT_NOT_CONVERGED));
    }
    if let Some(c) = &summary.compare {
        if !c.passed {
            let w = c.worst.as_ref().expect("a failed comparison has a worst entry");
            let show = |v: Option<f64>| v.map_or_else(|| "(empty)".to_string(), output::format_float);
            eprintln!(
                "plan: error: --compare {}: mismatch: column {} at k = {}: computed {}, reference {}, |difference| {:e} > tolerance {:e}",
                c.reference.display(),
                w.column,
                w.row,
                show(w.computed),
                show(w.reference),
                w.difference,
                c.tolerance
            );
            return Ok(ExitCode::from(EXIT_COMPARE_MISMATCH));
        }
        if !cli.quiet {
            let worst = c.worst.as_ref().map_or(0.0, |w| w.difference);
            eprintln!("plan: --compare {}: passed (max |difference| {worst:e} <= {:e})", c.reference.display(), c.tolerance);
        }
    }
    Ok(ExitCode::from(EXIT_OK))
}
