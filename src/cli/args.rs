//! The command line's arguments: the clap `Cli` struct with its `--help` text (AFTER_HELP),
//! the value parsers, `--init` as a `--set`, and clap's errors rewritten as plan's one-line
//! `plan: error:` message.

use std::ffi::OsString;
use std::path::PathBuf;

use clap::Parser;

use plan::io::compare::{self, ToleranceSpec};
use plan::io::overrides::Override;

use crate::cli::error::AppError;

/// `plan 0.1.0 (built against Ipopt 3.11.9, static link)`: the link is the one build.rs chose
/// (`static`: Ipopt and MUMPS from their archives; `dynamic`: `-lipopt`).
const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (built against Ipopt ",
    env!("PLAN_IPOPT_VERSION"),
    ", ",
    env!("PLAN_IPOPT_LINK"),
    " link)"
);

const AFTER_HELP: &str = "\
Exit codes:
  0  success: converged, --compare (if given) passed, and every requirement held
  1  the solver did not converge (status in the summary), or an internal failure was caught
  2  bad input or usage: config file, --set, command line, unreadable or unwritable files,
     an output naming an input or another output, a closed standard output, malformed
     --compare reference, an option Ipopt rejects
  3  --compare found a cell outside --tol (+ --rtol·|reference|), an empty cell against a
     number, or a reference on another grid (row count, k, t); the outputs are still written
  4  converged, but a requirement was not met: --require-clearance, --require-goal, --strict,
     penalty.ensure_clearance, a configured limits.max_velocity, max_speed or max_accel_norm
     exceeded on the exact path, or initial_guess.strategy = \"global\" found no route (the
     summary's `requirements` says which, with the numbers); the outputs are still written
  When several of 1, 3, 4 apply, the first wins; the summary's `exit_code` is the code.
  130, 143  stopped by SIGINT / SIGTERM, at once at any moment: nothing written, existing
            files untouched, worker processes ended
  141  (in the shell) killed by SIGPIPE, quietly: the reader of the pipe went away

Examples:
  plan --config configs/default.toml --out traj.csv --summary run.json
  plan --config configs/default.toml --set weights.obstacle=250 --set goal.position=[9,7] -q --out w250.csv
  plan --config configs/default.toml --compare tests/reference/seed_default.csv --tol 1e-6 --out /dev/null
  plan --config configs/homotopy.toml --compare tests/reference/homotopy.csv --tol 1e-5 \
       --compare-report mismatches.csv -q --out /dev/null
  plan --config configs/default.toml --set goal.position=[9,7] --print-config > resolved.toml
  plan --config resolved.toml --check --out traj.csv --summary run.json
  plan --config configs/default.toml --set export.altitude=1.0 --export-crazyflie fly.csv -q --out traj.csv

Results are byte-identical from run to run at every N: plan sets MUMPS's AMF ordering
(mumps_pivot_order=2); [solver.ipopt] mumps_pivot_order = 7 is Ipopt's automatic choice, which
is not reproducible from N = 1000 on. A config warning names penalty.alpha when it makes the
penalty leak far outside an obstacle or vanish between samples.

Batch sweeps: plan sweep SPEC.toml --out-dir DIR [--jobs N] [--shard I/N] [--resume] [--merge]
  [--warm-start none|neighbour] [--no-trajectories] [-q] solves every point of a spec, resumably,
  into DIR/results.csv (see plan sweep --help).

The reference is in docs/ (README.md links it): every config key in docs/config.md, every flag,
exit code and failure in docs/cli.md, the CSV and JSON formats in docs/output.md, the
formulation in docs/formulation.md.";

/// Plans a minimum-effort, obstacle-avoiding trajectory for a double-integrator quadrotor in 2D
/// or 3D (the length of start.position decides) with Ipopt, and writes it as CSV.
#[derive(Debug, Parser)]
#[command(name = "plan", version = VERSION, about, long_about = None, after_help = AFTER_HELP)]
pub(crate) struct Cli {
    /// Problem setup (TOML; see configs/default.toml and docs/config.md for every key); `-`:
    /// standard input (named `<stdin>` in messages; a relative initial_guess.from_csv is then
    /// relative to the working directory).
    #[arg(long, value_name = "FILE")]
    pub(crate) config: PathBuf,

    /// Check everything a run checks before solving (the config, --set, --init, --compare's
    /// reference, that every output can be written) and exit 0, or 2 with the error; solves and
    /// writes nothing. Prints `plan: FILE: OK (...)` on stderr unless -q.
    #[arg(long)]
    pub(crate) check: bool,

    /// Print the fully resolved problem (defaults filled in, --set and --init applied, plan's
    /// own Ipopt options as comments) as config TOML on standard output and exit 0 without
    /// solving; `plan --config` of that output solves the identical problem.
    #[arg(long, conflicts_with_all = ["check", "out", "summary", "plot", "compare", "export_crazyflie"])]
    pub(crate) print_config: bool,

    /// Trajectory CSV (k,t,px,py,vx,vy,ax,ay; in 3D k,t,px,py,pz,vx,vy,vz,ax,ay,az); `-` or
    /// absent: standard output.
    #[arg(long, value_name = "FILE")]
    pub(crate) out: Option<PathBuf>,

    /// JSON summary (status, iterations, cost, errors, clearance, times); `-`: standard output.
    #[arg(long, value_name = "FILE")]
    pub(crate) summary: Option<PathBuf>,

    /// Override one config key before validation, VALUE in TOML syntax; repeatable.
    /// E.g. weights.obstacle=250, goal.position=[9,7], obstacles.0.min=[2,3],
    /// 'obstacles=[{min=[2,3],max=[4,7]}]'.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
    pub(crate) set: Vec<Override>,

    /// After solving, compare what is written (the dense rows with --sample-dt) with this
    /// reference CSV: the grid (row count, k, t) must match and every px..ay cell (px..az in 3D)
    /// be within tolerance; exit 3 otherwise. Reads plan's CSV and the same columns from numpy savetxt
    /// (`# ` header, nan) or pandas to_csv (index column), in any order; extra columns are ignored.
    #[arg(long, value_name = "REF.csv")]
    pub(crate) compare: Option<PathBuf>,

    /// Largest allowed |difference| for --compare: one T for every column, or COLUMN=T,...
    /// (px, py, vx, vy, ax, ay, and for a 3D run pz, vz, az; e.g. px=1e-6,py=1e-6,ax=1e-5,ay=1e-5;
    /// columns not named keep 1e-6, or a bare T in the list).
    #[arg(long, value_name = "T|COLUMN=T,...", requires = "compare", default_value = "1e-6", value_parser = compare::parse_tolerances, allow_negative_numbers = true)]
    pub(crate) tol: ToleranceSpec,

    /// Relative tolerance for --compare: a cell passes when |computed - reference| <= tol + R·|reference|.
    #[arg(long, value_name = "R", requires = "compare", default_value = "0", value_parser = compare::parse_relative_tolerance, allow_negative_numbers = true)]
    pub(crate) rtol: f64,

    /// Write every failing --compare cell to this CSV (k,t,column,computed,reference,difference,allowed);
    /// written (header only when nothing fails) whenever the comparison ran.
    #[arg(long, value_name = "FILE.csv", requires = "compare")]
    pub(crate) compare_report: Option<PathBuf>,

    /// Write the trajectory even when the solver did not converge (exit code stays 1), and the
    /// Crazyflie export even of a run that did not succeed (named in the summary's unsafe_export).
    #[arg(long)]
    pub(crate) write_failed: bool,

    /// Start from this trajectory CSV (written by plan, same horizon) instead of the bang-bang
    /// guess; same as initial_guess.from_csv, but relative to the working directory.
    #[arg(long, value_name = "FILE.csv")]
    pub(crate) init: Option<PathBuf>,

    /// Exit 4 when the exact continuous path comes closer than MARGIN metres to an obstacle.
    #[arg(long, value_name = "MARGIN", value_parser = parse_distance, allow_negative_numbers = true)]
    pub(crate) require_clearance: Option<f64>,

    /// Exit 4 when the goal is missed: the terminal position error exceeds goal.tolerance
    /// (default 0.05 m) or the terminal velocity error exceeds goal.velocity_tolerance
    /// (default 0.05 m/s).
    #[arg(long)]
    pub(crate) require_goal: bool,

    /// Both safety requirements at once: --require-clearance 0 (the exact path never enters an
    /// obstacle) and --require-goal.
    #[arg(long)]
    pub(crate) strict: bool,

    /// Write the trajectory CSV at this fixed rate (seconds) from the exact piecewise-quadratic
    /// motion instead of at the knots; `k` becomes the sample index.
    #[arg(long, value_name = "DT", value_parser = parse_positive, allow_negative_numbers = true)]
    pub(crate) sample_dt: Option<f64>,

    /// Draw the obstacles, knots, exact path, start, goal, closest approach and the controls
    /// against their bounds as an SVG file (with "global" also its routes; for a 3D config a
    /// top view, a side view and the speed).
    #[arg(long, value_name = "FILE.svg")]
    pub(crate) plot: Option<PathBuf>,

    /// Also write the plan as the Crazyswarm/Crazyflie piecewise-polynomial trajectory CSV that
    /// uploadTrajectory loads: one exact piece per interval (at most export.max_pieces, default
    /// 31), z = export.altitude (required for a 2D plan; a 3D plan flies its own z), yaw =
    /// export.yaw; written only for a run that succeeded (exit 0, the body clear of every
    /// obstacle and inside the workspace), unless --write-failed (then marked in the summary).
    #[arg(long, value_name = "FILE.csv")]
    pub(crate) export_crazyflie: Option<PathBuf>,

    /// Time budget for the whole run, in seconds of wall time: every start and ensure_clearance
    /// round gets what is left and none starts once it is spent; then the run ends as a timeout
    /// (status max_cpu_time, exit 1).
    #[arg(long, value_name = "T", value_parser = parse_positive, allow_negative_numbers = true)]
    pub(crate) max_seconds: Option<f64>,

    /// Worker processes for the starts of initial_guess.strategy = "multi-start" or "global"
    /// (Ipopt is not thread-safe, so each start is solved in a process of its own): the result
    /// is the same for every N. Default 1: every start in this process, one after another.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub(crate) jobs: u32,

    /// Internal: run as a start worker of the plan with this pid (its problem hash after the
    /// colon), reading the config and the starts to solve from standard input.
    #[arg(long, hide = true, value_name = "PID:HASH")]
    pub(crate) start_worker: Option<String>,

    /// Print nothing on stderr but errors (no human summary, no warnings, no Ipopt output even
    /// when solver.print_level is set).
    #[arg(long, short, conflicts_with = "verbose")]
    pub(crate) quiet: bool,

    /// Show Ipopt's iteration log on stderr (print level 5 unless solver.print_level is set).
    #[arg(long, short)]
    pub(crate) verbose: bool,
}

fn parse_override(arg: &str) -> Result<Override, String> {
    // Clap already names the flag and the argument (`invalid value 'X' for '--set <KEY=VALUE>'`).
    arg.parse().map_err(|e: plan::io::overrides::OverrideError| {
        let text = e.to_string();
        let prefix = format!("--set {}: ", plan::io::overrides::printable(arg));
        text.strip_prefix(&prefix).map_or(text.clone(), str::to_string)
    })
}

pub(crate) fn parse_positive(arg: &str) -> Result<f64, String> {
    match arg.parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 => Ok(t),
        _ => Err(format!("`{arg}` is not a finite number > 0")),
    }
}

fn parse_distance(arg: &str) -> Result<f64, String> {
    match arg.parse::<f64>() {
        Ok(t) if t.is_finite() => Ok(t),
        _ => Err(format!("`{arg}` is not a finite distance in metres")),
    }
}

/// The command line, or the usage error (`plan: error: …`, exit 2). `--help` and `--version`
/// print on standard output and exit 0 here.
pub(crate) fn parse(args: impl IntoIterator<Item = impl Into<OsString> + Clone>) -> Result<Cli, AppError> {
    parse_as(args)
}

/// A clap command line (`plan`'s or `plan sweep`'s), with `--help`, `--version` and usage
/// errors handled as [`parse`] describes.
pub(crate) fn parse_as<P: Parser>(args: impl IntoIterator<Item = impl Into<OsString> + Clone>) -> Result<P, AppError> {
    match P::try_parse_from(args) {
        Ok(cli) => Ok(cli),
        Err(e) => {
            use clap::error::ErrorKind;
            match e.kind() {
                // --help and --version print on stdout and exit 0.
                ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => e.exit(),
                // Usage errors are reported like every other error: `plan: error: …`, exit 2.
                _ => Err(AppError::Usage(clap_message(&e))),
            }
        }
    }
}

/// Clap's rendered error as plan's message: its first paragraph on one line (without clap's own
/// `error: ` prefix), then any further lines (tip, `Usage:`, `--help` pointer) as they are.
pub(crate) fn clap_message(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut paragraphs = text.split("\n\n").map(str::trim).filter(|p| !p.is_empty());
    let first = paragraphs.next().unwrap_or("invalid command line");
    let first = first.strip_prefix("error:").unwrap_or(first);
    let mut lines = vec![first.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")];
    lines.extend(paragraphs.flat_map(str::lines).map(str::trim).filter(|l| !l.is_empty()).map(String::from));
    lines.join("\n")
}

/// `--init FILE` is `initial_guess.from_csv`, resolved against the working directory.
pub(crate) fn init_override(init: &std::path::Path) -> Result<Override, AppError> {
    let absolute = std::path::absolute(init).map_err(|e| AppError::Usage(format!("--init {}: {e}", init.display())))?;
    // A TOML string holds only UTF-8: refuse rather than read some other file.
    let Some(absolute) = absolute.to_str() else {
        return Err(AppError::Usage(format!(
            "--init {}: the path is not valid UTF-8 (it becomes initial_guess.from_csv, a TOML string); \
             rename the file or give a UTF-8 symbolic link to it",
            init.display()
        )));
    };
    let quoted = toml::Value::String(absolute.to_string()).to_string();
    let set: Override = format!("initial_guess.from_csv={quoted}")
        .parse()
        .map_err(|e| AppError::Usage(format!("--init {}: {e}", init.display())))?;
    Ok(set.given_as(format!("--init {}", init.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn usage_error(args: &[&str]) -> String {
        match parse(["plan"].iter().chain(args)) {
            Err(AppError::Usage(message)) => message,
            other => panic!("{args:?}: expected a usage error, got {other:?}"),
        }
    }

    #[test]
    fn a_clap_error_becomes_one_line_then_clap_s_usage_and_help_pointer() {
        let message = usage_error(&["--config", "c.toml", "--max-seconds", "-1"]);
        let lines: Vec<&str> = message.lines().collect();
        assert_eq!(
            lines[0], "invalid value '-1' for '--max-seconds <T>': `-1` is not a finite number > 0",
            "{message}"
        );
        assert_eq!(lines[1..], ["For more information, try '--help'."], "{message}");
    }

    #[test]
    fn a_multi_line_first_paragraph_is_joined_and_never_keeps_clap_s_prefix() {
        // clap puts the missing arguments on lines of their own under its first line.
        let message = usage_error(&[]);
        let first = message.lines().next().unwrap();
        assert_eq!(first, "the following required arguments were not provided: --config <FILE>", "{message}");
        assert!(message.contains("\nUsage: plan --config <FILE>\n"), "{message}");
        for args in
            [&["--config", "c", "--bogus"][..], &["--config", "c", "--tol", "1e-3"], &["--config", "c", "--set", "x"]]
        {
            let message = usage_error(args);
            assert!(!message.starts_with("error:") && !message.starts_with(' '), "{message}");
            assert!(!message.contains("\n\n") && message.ends_with("For more information, try '--help'."), "{message}");
        }
    }

    #[test]
    fn value_parsers_name_what_is_wrong() {
        assert_eq!(parse_positive("0"), Err("`0` is not a finite number > 0".to_string()));
        assert_eq!(parse_positive("inf"), Err("`inf` is not a finite number > 0".to_string()));
        assert_eq!(parse_positive("0.5"), Ok(0.5));
        assert_eq!(parse_distance("nan"), Err("`nan` is not a finite distance in metres".to_string()));
        assert_eq!(parse_distance("-0.25"), Ok(-0.25));
        // clap names the flag already: the override's own `--set KEY=VALUE: ` prefix is dropped.
        let err = parse_override("weights.obstacle").unwrap_err();
        assert!(!err.starts_with("--set"), "{err}");
    }
}
