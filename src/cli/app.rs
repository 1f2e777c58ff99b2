//! The command line: arguments, the order of work (validate everything, then solve, then write),
//! exit codes and error reporting.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;

use plan::human::{exact, fixed};
use plan::io::compare::{self, CsvError, PerColumn};
use plan::io::config::{self, ConfigError};
use plan::io::output::{self, OutputError, PendingOutput};
use plan::io::overrides::Override;
use plan::io::paths;
use plan::io::paths::Destination;
use plan::io::summary::Summary;
use plan::model::problem::Problem;
use plan::solver::ipopt::IpoptError;
use plan::strategy::planner::{self, SolveRequest};

use crate::cli::verdict::{self, Outcome};
use crate::cli::verdict::{EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_NOT_CONVERGED, EXIT_OK, EXIT_TERMINATED};
use plan::model::requirement::{Bound, Requirement};

const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (built against Ipopt ", env!("PLAN_IPOPT_VERSION"), ")");

const AFTER_HELP: &str = "\
Exit codes:
  0  success (converged; --compare, if given, passed)
  1  the solver did not converge (status in the summary), or an internal failure was caught
  2  bad input or usage: config file, --set, command line, unreadable or unwritable files,
     an output naming an input or another output, a closed standard output, malformed
     --compare reference, an option Ipopt rejects
  3  --compare found a cell outside --tol (+ --rtol·|reference|), an empty cell against a
     number, or a reference on another grid (row count, k, t); the outputs are still written
  When several apply, the first of 1, 3, 4 wins; the summary's `exit_code` is the code.
  4  converged, but a requirement was not met: --require-clearance, --require-goal, --strict,
     or penalty.ensure_clearance (the summary's `requirements` says which, with the numbers)
  130, 143  stopped by SIGINT / SIGTERM: nothing written, existing files untouched
  141  (in the shell) killed by SIGPIPE, quietly: the reader of the pipe went away

Examples:
  plan --config configs/default.toml --out traj.csv --summary run.json
  plan --config configs/default.toml --set weights.obstacle=250 --set goal.position=[9,7] -q --out w250.csv
  plan --config configs/default.toml --compare tests/reference/seed_default.csv --tol 1e-6 --out /dev/null
  plan --config configs/homotopy.toml --compare tests/reference/homotopy.csv --tol 1e-5 \
       --compare-report mismatches.csv -q --out /dev/null
  plan --config configs/default.toml --set goal.position=[9,7] --print-config > resolved.toml
  plan --config resolved.toml --check --out traj.csv --summary run.json

Results are byte-identical from run to run at every N: plan sets MUMPS's AMF ordering
(mumps_pivot_order=2); [solver.ipopt] mumps_pivot_order = 7 is Ipopt's automatic choice, which
is not reproducible from N = 1000 on. A config warning names penalty.alpha when it makes the
penalty leak far outside an obstacle or vanish between samples.

The README documents the formulation, every config key and the CSV and JSON formats.";

/// Plans a minimum-effort, obstacle-avoiding trajectory for a 2D double-integrator quadrotor
/// with Ipopt, and writes it as CSV.
#[derive(Debug, Parser)]
#[command(name = "plan", version = VERSION, about, long_about = None, after_help = AFTER_HELP)]
pub struct Cli {
    /// Problem setup (TOML; see configs/default.toml and the README for every key); `-`:
    /// standard input (named `<stdin>` in messages; a relative initial_guess.from_csv is then
    /// relative to the working directory).
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,

    /// Check everything a run checks before solving (the config, --set, --init, --compare's
    /// reference, that every output can be written) and exit 0, or 2 with the error; solves and
    /// writes nothing. Prints `plan: FILE: OK (...)` on stderr unless -q.
    #[arg(long)]
    pub check: bool,

    /// Print the fully resolved problem (defaults filled in, --set and --init applied, plan's
    /// own Ipopt options as comments) as config TOML on standard output and exit 0 without
    /// solving; `plan --config` of that output solves the identical problem.
    #[arg(long, conflicts_with_all = ["check", "out", "summary", "plot", "compare"])]
    pub print_config: bool,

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

    /// After solving, compare what is written (the dense rows with --sample-dt) with this
    /// reference CSV: the grid (row count, k, t) must match and every px..ay cell be within
    /// tolerance; exit 3 otherwise. Reads plan's CSV and the same columns from numpy savetxt
    /// (`# ` header, nan) or pandas to_csv (index column), in any order; extra columns are ignored.
    #[arg(long, value_name = "REF.csv")]
    pub compare: Option<PathBuf>,

    /// Largest allowed |difference| for --compare: one T for every column, or COLUMN=T,...
    /// (px, py, vx, vy, ax, ay; e.g. px=1e-6,py=1e-6,ax=1e-5,ay=1e-5; columns not named keep
    /// 1e-6, or a bare T in the list).
    #[arg(long, value_name = "T|COLUMN=T,...", requires = "compare", default_value = "1e-6", value_parser = compare::parse_tolerances, allow_negative_numbers = true)]
    pub tol: PerColumn,

    /// Relative tolerance for --compare: a cell passes when |computed - reference| <= tol + R·|reference|.
    #[arg(long, value_name = "R", requires = "compare", default_value = "0", value_parser = compare::parse_relative_tolerance, allow_negative_numbers = true)]
    pub rtol: f64,

    /// Write every failing --compare cell to this CSV (k,t,column,computed,reference,difference,allowed);
    /// written (header only when nothing fails) whenever the comparison ran.
    #[arg(long, value_name = "FILE.csv", requires = "compare")]
    pub compare_report: Option<PathBuf>,

    /// Write the trajectory even when the solver did not converge (exit code stays 1).
    #[arg(long)]
    pub write_failed: bool,

    /// Start from this trajectory CSV (written by plan, same horizon) instead of the bang-bang
    /// guess; same as initial_guess.from_csv, but relative to the working directory.
    #[arg(long, value_name = "FILE.csv")]
    pub init: Option<PathBuf>,

    /// Exit 4 when the exact continuous path comes closer than MARGIN metres to an obstacle.
    #[arg(long, value_name = "MARGIN", value_parser = parse_distance, allow_negative_numbers = true)]
    pub require_clearance: Option<f64>,

    /// Exit 4 when the goal is missed: the terminal position error exceeds goal.tolerance
    /// (default 0.05 m) or the terminal velocity error exceeds goal.velocity_tolerance
    /// (default 0.05 m/s).
    #[arg(long)]
    pub require_goal: bool,

    /// Both safety requirements at once: --require-clearance 0 (the exact path never enters an
    /// obstacle) and --require-goal.
    #[arg(long)]
    pub strict: bool,

    /// Write the trajectory CSV at this fixed rate (seconds) from the exact piecewise-quadratic
    /// motion instead of at the knots; `k` becomes the sample index.
    #[arg(long, value_name = "DT", value_parser = parse_positive, allow_negative_numbers = true)]
    pub sample_dt: Option<f64>,

    /// Draw the obstacles, knots, exact path, start, goal, closest approach and the controls
    /// against their bounds as an SVG file.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,

    /// Time budget for the whole run, in seconds of wall time: every start and ensure_clearance
    /// round gets what is left and none starts once it is spent; then the run ends as a timeout
    /// (status max_cpu_time, exit 1).
    #[arg(long, value_name = "T", value_parser = parse_positive, allow_negative_numbers = true)]
    pub max_seconds: Option<f64>,

    /// Print nothing on stderr but errors (no human summary, no warnings, no Ipopt output even
    /// when solver.print_level is set).
    #[arg(long, short, conflicts_with = "verbose")]
    pub quiet: bool,

    /// Show Ipopt's iteration log on stderr (print level 5 unless solver.print_level is set).
    #[arg(long, short)]
    pub verbose: bool,
}

fn parse_override(arg: &str) -> Result<Override, String> {
    // Clap already names the flag and the argument (`invalid value 'X' for '--set <KEY=VALUE>'`).
    arg.parse().map_err(|e: plan::io::overrides::OverrideError| {
        let text = e.to_string();
        let prefix = format!("--set {}: ", plan::io::overrides::printable(arg));
        text.strip_prefix(&prefix).map_or(text.clone(), str::to_string)
    })
}

fn parse_positive(arg: &str) -> Result<f64, String> {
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

/// Every failure that ends a run early, typed by where it came from.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("--compare: reference {0}")]
    Reference(#[from] CsvError),
    #[error("{0}")]
    Usage(String),
    #[error("{0}")]
    Ipopt(#[from] IpoptError),
    #[error("--sample-dt: {0}")]
    Dense(#[from] plan::io::dense::DenseError),
    #[error("--plot: {0}")]
    Plot(#[from] plan::io::plot::PlotError),
    #[error("cannot install the SIGINT/SIGTERM handler: {0}")]
    Signal(std::io::Error),
}

impl AppError {
    pub fn exit_code(&self) -> ExitCode {
        ExitCode::from(match self {
            AppError::Config(_)
            | AppError::Output(_)
            | AppError::Reference(_)
            | AppError::Usage(_)
            | AppError::Dense(_) => EXIT_BAD_INPUT,
            AppError::Plot(_) | AppError::Signal(_) => EXIT_NOT_CONVERGED,
            AppError::Ipopt(
                IpoptError::OptionRejected { .. } | IpoptError::OptionNul { .. } | IpoptError::OptionUnusable { .. },
            ) => EXIT_BAD_INPUT,
            AppError::Ipopt(_) => EXIT_NOT_CONVERGED,
        })
    }

    /// The reader of a pipe plan writes to went away (`plan | head`).
    pub fn is_broken_pipe(&self) -> bool {
        matches!(self, AppError::Output(OutputError::BrokenPipe { .. }))
    }
}

/// Ends the process as a broken pipe ends Unix tools (`cat`, `seq`): quietly, killed by SIGPIPE,
/// which the shell reports as 141. Rust ignores SIGPIPE, so writes saw EPIPE instead; by now
/// every temporary file has been removed. Exits 141 should the signal somehow not end it.
pub fn end_by_broken_pipe() -> ExitCode {
    ExitCode::from(plan::io::os::die_by_sigpipe())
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
            use clap::error::ErrorKind;
            match e.kind() {
                // --help and --version print on stdout and exit 0.
                ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => e.exit(),
                // Usage errors are reported like every other error: `plan: error: …`, exit 2.
                _ => return Err(AppError::Usage(clap_message(&e))),
            }
        }
    };

    // 1. Everything that can be wrong with the input is found before any Ipopt call.
    let mut overrides = cli.set.clone();
    if let Some(init) = &cli.init {
        overrides.push(init_override(init)?);
    }
    let mut loaded = config::load(&cli.config, &overrides)?;
    if cli.print_config {
        let text = config::to_toml(&loaded, &config::display_name(&cli.config))?;
        if !cli.quiet {
            for w in &loaded.warnings {
                eprintln!("plan: warning: {w}");
            }
        }
        use std::io::Write;
        let what = "the config";
        paths::fd_writable(1).map_err(|source| OutputError::Stdout { what, source })?;
        let mut stdout = std::io::stdout().lock();
        stdout.write_all(text.as_bytes()).and_then(|()| stdout.flush()).map_err(|source| match source.kind() {
            std::io::ErrorKind::BrokenPipe => OutputError::BrokenPipe { what },
            _ => OutputError::Stdout { what, source },
        })?;
        return Ok(ExitCode::from(EXIT_OK));
    }
    // No output may be an input, another output or a stream another output uses: one line each.
    let out_arg = cli.out.as_deref().unwrap_or("-".as_ref());
    let outputs = [
        ("--out", Some(out_arg)),
        ("--summary", cli.summary.as_deref()),
        ("--plot", cli.plot.as_deref()),
        ("--compare-report", cli.compare_report.as_deref()),
    ];
    let inputs = [
        ("--config", Some(cli.config.as_path())),
        ("--compare", cli.compare.as_deref()),
        ("--init", cli.init.as_deref()),
        ("initial_guess.from_csv", loaded.from_csv.as_deref()),
    ];
    paths::check_clashes(&outputs, &inputs).map_err(|e| AppError::Usage(e.to_string()))?;
    let mut problem = loaded.problem;
    if cli.quiet {
        // -q promises nothing on stderr but errors: it wins over solver.print_level.
        problem.solver.print_level = 0;
    }
    let trajectory_to = Destination::parse(out_arg);
    let summary_to = cli.summary.as_deref().map(Destination::parse);
    let plot_to = cli.plot.as_deref().map(Destination::parse);
    let report_to = cli.compare_report.as_deref().map(Destination::parse);
    if let Some(sample_dt) = cli.sample_dt {
        plan::io::dense::dense_row_count(problem.steps as f64 * problem.dt, sample_dt)?;
    }
    // A reference on another grid is a mismatch found after solving (exit 3), not bad input.
    let reference = match &cli.compare {
        Some(path) => Some(compare::read_reference(path)?),
        None => None,
    };
    loaded.warnings.extend(reference.as_ref().and_then(|r| r.ignored_warning("--compare")));
    if cli.check {
        // The same checks as a run up to the solve, temporary files included (removed on drop).
        for (what, destination) in [
            ("the trajectory", Some(&trajectory_to)),
            ("the summary", summary_to.as_ref()),
            ("the plot", plot_to.as_ref()),
            ("the compare report", report_to.as_ref()),
        ] {
            if let Some(d) = destination {
                drop(PendingOutput::prepare(what, d)?);
            }
        }
        if !cli.quiet {
            for w in &loaded.warnings {
                eprintln!("plan: warning: {w}");
            }
            let count = problem.obstacles.len();
            eprintln!(
                "plan: {}: OK (N = {}, {count} obstacle{})",
                config::display_name(&cli.config).display(),
                problem.steps,
                if count == 1 { "" } else { "s" }
            );
        }
        return Ok(ExitCode::from(EXIT_OK));
    }
    // Handlers first: a signal from here on ends the run through the normal path, which removes
    // the temporary files created next.
    let interrupt = Signals::install()?;
    let pending_trajectory = PendingOutput::prepare("the trajectory", &trajectory_to)?;
    let pending_summary = match &summary_to {
        Some(d) => Some(PendingOutput::prepare("the summary", d)?),
        None => None,
    };
    let pending_plot = match &plot_to {
        Some(d) => Some(PendingOutput::prepare("the plot", d)?),
        None => None,
    };
    let pending_report = match &report_to {
        Some(d) => Some(PendingOutput::prepare("the comparison report", d)?),
        None => None,
    };
    if !cli.quiet {
        for w in &loaded.warnings {
            eprintln!("plan: warning: {w}");
        }
    }

    // 2. Solve; SIGINT and SIGTERM end it at the next iteration.
    // --max-seconds is one budget for the whole run: every start and round gets what is left.
    let deadline = cli.max_seconds.map(|t| Instant::now() + std::time::Duration::from_secs_f64(t));
    let request = SolveRequest { verbose: cli.verbose, stop: Some(interrupt.flag()), extra_options: &[], deadline };
    let plan = planner::plan(&problem, &request)?;
    if interrupt.received().is_some() {
        // Dropping the pending outputs removes their temporary files; targets stay as they were.
        return Ok(interrupt.report());
    }
    let best = plan.best();
    let solution = &best.solution;
    let converged = best.converged() && !plan.timed_out;
    let mut summary = Summary::new(cli.config.clone(), &problem, &plan, loaded.warnings);
    let write_trajectory = converged || cli.write_failed;
    // The rows of the trajectory CSV (dense with --sample-dt): what is written is what is compared.
    let rows = if write_trajectory || reference.is_some() {
        match cli.sample_dt {
            Some(sample_dt) => plan::io::dense::dense_rows(&solution.trajectory, sample_dt)?,
            None => output::csv_rows(&solution.trajectory),
        }
    } else {
        Vec::new()
    };
    if let Some(reference) = &reference {
        let tolerances = compare::Tolerances { absolute: cli.tol, relative: cli.rtol };
        summary.compare = Some(compare::compare(&rows, reference, &tolerances));
    }
    let requirements = requirements(&cli, &problem, &summary);
    let findings = findings(&summary, &requirements);
    summary.warnings.extend(findings.iter().map(|f| f.text.clone()));
    let exit = verdict::exit_code(Outcome {
        converged,
        compare_passed: summary.compare.as_ref().map(|c| c.passed()),
        requirements_held: requirements.iter().all(Requirement::held),
    });
    summary.exit_code = exit;
    summary.requirements = plan::io::summary::Requirements(requirements);

    // 3. Write: the trajectory and the plot only when they show a converged result (or are asked
    // for anyway, and then the plot says so). Every output is staged in full before any becomes
    // visible, so one failing write changes nothing.
    summary.trajectory_written = write_trajectory;
    let mut staged = Vec::new();
    if write_trajectory {
        staged.push(pending_trajectory.stage(|w| output::write_rows_csv(w, &rows))?);
        if let Some(pending) = pending_plot {
            let banner = (!converged).then(|| format!("not converged: {}", summary.status));
            let svg = plan::io::plot::render_svg(&problem, &solution.trajectory, banner.as_deref())?;
            staged.push(pending.stage(move |w| w.write_all(svg.as_bytes()))?);
        }
    } else {
        // Dropping the pending outputs removes their temporary files; the targets stay as they were.
        drop(pending_trajectory);
        drop(pending_plot);
    }
    if let (Some(pending), Some(c), Some(reference)) = (pending_report, &summary.compare, &reference) {
        staged.push(pending.stage(|w| c.write_report(w, &rows, reference))?);
    }
    summary.timing.total_seconds = started.elapsed().as_secs_f64();
    if let Some(pending) = pending_summary {
        let json = &summary;
        staged.push(pending.stage(move |w| output::write_json(w, json))?);
    }
    // The signal flag is checked again inside, at the last moment before anything is visible.
    match output::publish(staged, Some(interrupt.flag())) {
        Err(OutputError::Interrupted) => return Ok(interrupt.report()),
        result => result?,
    }

    // 4. Report: the human summary, then every finding and every failed verdict, each once.
    if !cli.quiet {
        eprintln!("{}", summary.human());
    }
    for finding in &findings {
        if finding.is_error {
            eprintln!("plan: error: {}", finding.text);
        } else if !cli.quiet {
            eprintln!("plan: warning: {}", finding.text);
        }
    }
    if !converged {
        let not_written = match &trajectory_to {
            Destination::File(p) | Destination::Descriptor { path: p, .. } => match &cli.plot {
                Some(plot) => format!("nothing was written to {} or {}", p.display(), plot.display()),
                None => format!("nothing was written to {}", p.display()),
            },
            Destination::Stdout => "no trajectory was written".to_string(),
        };
        let what = if write_trajectory {
            "the trajectory was written anyway (--write-failed)".to_string()
        } else {
            format!("{not_written} (--write-failed writes it anyway)")
        };
        eprintln!(
            "plan: error: the solver did not converge: {} after {} iterations; {what}",
            summary.status, summary.iterations
        );
    }
    if let Some(c) = &summary.compare {
        if !c.passed() {
            eprintln!("plan: error: {}", c.describe_failures());
        } else if !cli.quiet {
            eprintln!("plan: {}", c.describe_pass());
        }
    }
    for r in summary.requirements.0.iter().filter(|r| !r.held()) {
        eprintln!("plan: error: {}", requirement_failure(r, &summary));
    }
    Ok(ExitCode::from(exit))
}

/// Every requirement the run was asked to meet, from the flags and the config.
fn requirements(cli: &Cli, problem: &Problem, summary: &Summary) -> Vec<Requirement> {
    let mut out = Vec::new();
    let clearance = match (cli.require_clearance, cli.strict) {
        (Some(margin), strict) => Some((if strict { margin.max(0.0) } else { margin }, "--require-clearance")),
        (None, true) => Some((0.0, "--strict")),
        (None, false) => None,
    };
    if let Some((threshold, asked_by)) = clearance {
        out.push(Requirement {
            name: "clearance",
            asked_by,
            threshold,
            measured: summary.path_clearance,
            bound: Bound::AtLeast,
            unit: "m",
        });
    }
    if let Some(margin) = problem.ensure_clearance {
        out.push(Requirement {
            name: "ensure_clearance",
            asked_by: "penalty.ensure_clearance",
            threshold: margin,
            measured: summary.path_clearance,
            bound: Bound::AtLeast,
            unit: "m",
        });
    }
    // ensure_clearance buys clearance with cost; a result that gave up the goal for it is not a
    // success, so it implies the goal requirement.
    let goal_asked_by = if cli.require_goal {
        Some("--require-goal")
    } else if cli.strict {
        Some("--strict")
    } else {
        problem.ensure_clearance.map(|_| "penalty.ensure_clearance")
    };
    if let Some(asked_by) = goal_asked_by {
        out.push(Requirement {
            name: "goal",
            asked_by,
            threshold: problem.goal_tolerance,
            measured: summary.terminal_position_error,
            bound: Bound::AtMost,
            unit: "m",
        });
        out.push(Requirement {
            name: "goal_velocity",
            asked_by,
            threshold: problem.goal_velocity_tolerance,
            measured: summary.terminal_velocity_error,
            bound: Bound::AtMost,
            unit: "m/s",
        });
    }
    out
}

/// Something about the result the user must hear even when the run succeeds: a collision of the
/// exact path, a missed goal. An error when a requirement covers it, else a warning.
struct Finding {
    text: String,
    is_error: bool,
}

/// Most penetrated obstacles named one by one; the rest are counted.
const MAX_NAMED_PENETRATIONS: usize = 5;

fn findings(summary: &Summary, requirements: &[Requirement]) -> Vec<Finding> {
    let covered = |name: &str| requirements.iter().any(|r| r.name == name && !r.held());
    let mut out = Vec::new();
    let inside = summary.penetrations();
    for c in inside.iter().take(MAX_NAMED_PENETRATIONS) {
        out.push(Finding {
            text: format!(
                "the exact path enters obstacle {} by {} m (segment {}, t = {:.3} s, at ({}, {})); it collides",
                c.obstacle,
                fixed(-c.distance, 4),
                c.segment,
                c.time,
                fixed(c.position[0], 4),
                fixed(c.position[1], 4)
            ),
            is_error: false,
        });
    }
    if inside.len() > MAX_NAMED_PENETRATIONS {
        out.push(Finding {
            text: format!(
                "the exact path enters {} more obstacles (see obstacle_clearance in the summary)",
                inside.len() - MAX_NAMED_PENETRATIONS
            ),
            is_error: false,
        });
    }
    if summary.converged && !summary.goal_reached && !covered("goal") && !covered("goal_velocity") {
        out.push(Finding { text: goal_missed_message(summary), is_error: false });
    }
    out
}

/// The stderr line for a requirement that did not hold.
fn requirement_failure(r: &Requirement, summary: &Summary) -> String {
    match r.name {
        "clearance" | "ensure_clearance" => {
            let worst = summary.obstacle_clearance.iter().min_by(|a, b| a.distance.total_cmp(&b.distance));
            let at = worst.map_or(String::new(), |c| format!(" (obstacle {}, t = {:.3} s)", c.obstacle, c.time));
            let how = if r.measured < 0.0 {
                format!("enters an obstacle by {} m", fixed(-r.measured, 4))
            } else {
                format!("comes within {} m of an obstacle", fixed(r.measured, 4))
            };
            if r.name == "ensure_clearance" {
                format!(
                    "{} = {} m not reached after {} rounds: the exact path {how}{at}",
                    r.asked_by,
                    r.threshold,
                    summary.rounds.len()
                )
            } else {
                format!("{}: the exact path {how}{at}; required clearance >= {} m", r.asked_by, r.threshold)
            }
        }
        "goal_velocity" => format!(
            "{}: the goal velocity was missed by {} m/s (goal.velocity_tolerance = {} m/s)",
            r.asked_by,
            fixed(r.measured, 6),
            exact(r.threshold)
        ),
        _ => format!(
            "{}: the goal was missed by {} m (goal.tolerance = {} m)",
            r.asked_by,
            fixed(r.measured, 6),
            exact(r.threshold)
        ),
    }
}

/// Which part of the goal a converged run missed (position, velocity or both), with the numbers.
fn goal_missed_message(s: &Summary) -> String {
    let position = (s.terminal_position_error > s.goal_tolerance).then(|| {
        format!("by {} m (goal.tolerance = {} m)", fixed(s.terminal_position_error, 6), exact(s.goal_tolerance))
    });
    let velocity = (s.terminal_velocity_error > s.goal_velocity_tolerance).then(|| {
        format!(
            "{} m/s (goal.velocity_tolerance = {} m/s)",
            fixed(s.terminal_velocity_error, 6),
            exact(s.goal_velocity_tolerance)
        )
    });
    let missed = match (position, velocity) {
        (Some(p), Some(v)) => format!("the goal was missed {p} and its velocity by {v}"),
        (Some(p), None) => format!("the goal was missed {p}"),
        (None, Some(v)) => format!("the goal velocity was missed by {v}"),
        (None, None) => "the goal was missed".to_string(),
    };
    format!("{missed}: the terminal cost is a penalty, so a goal out of reach still converges")
}

/// Clap's rendered error as plan's message: its first paragraph on one line (without clap's own
/// `error: ` prefix), then any further lines (tip, `Usage:`, `--help` pointer) as they are.
fn clap_message(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut paragraphs = text.split("\n\n").map(str::trim).filter(|p| !p.is_empty());
    let first = paragraphs.next().unwrap_or("invalid command line");
    let first = first.strip_prefix("error:").unwrap_or(first);
    let mut lines = vec![first.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")];
    lines.extend(paragraphs.flat_map(str::lines).map(str::trim).filter(|l| !l.is_empty()).map(String::from));
    lines.join("\n")
}

/// `--init FILE` is `initial_guess.from_csv`, resolved against the working directory.
fn init_override(init: &std::path::Path) -> Result<Override, AppError> {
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

/// SIGINT and SIGTERM set flags that the solver checks once per iteration.
struct Signals {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    sigint: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl Signals {
    fn install() -> Result<Signals, AppError> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let sigint = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        for (signal, flag) in [(SIGINT, &sigint), (SIGINT, &stop), (SIGTERM, &stop)] {
            signal_hook::flag::register(signal, std::sync::Arc::clone(flag)).map_err(AppError::Signal)?;
        }
        Ok(Signals { stop, sigint })
    }

    fn flag(&self) -> &std::sync::atomic::AtomicBool {
        &self.stop
    }

    /// The exit code for the signal received, if any.
    fn received(&self) -> Option<u8> {
        use std::sync::atomic::Ordering;
        if !self.stop.load(Ordering::SeqCst) {
            return None;
        }
        Some(if self.sigint.load(Ordering::SeqCst) { EXIT_INTERRUPTED } else { EXIT_TERMINATED })
    }

    /// Says which signal stopped the run and returns its exit code (call once one was received).
    fn report(&self) -> ExitCode {
        let code = self.received().unwrap_or(EXIT_INTERRUPTED);
        let name = if code == EXIT_INTERRUPTED { "SIGINT" } else { "SIGTERM" };
        eprintln!("plan: error: interrupted by {name}; nothing was written");
        ExitCode::from(code)
    }
}
