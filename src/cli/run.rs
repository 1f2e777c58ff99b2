//! The order of work of one run: parse, load and check every input (the `--print-config` and
//! `--check` exits), prepare the outputs, solve, assess, stage and publish, report. Each phase is
//! a function returning what the next one needs.

use std::ffi::OsString;
use std::process::ExitCode;
use std::time::Instant;

use plan::io::compare;
use plan::io::config::{self, Loaded};
use plan::io::crazyflie::Export;
use plan::io::output::{self, OutputError};
use plan::io::paths::Destination;
use plan::io::summary::{self, Summary};
use plan::model::dimension::Dim;
use plan::model::problem::Problem;
use plan::model::requirement::Requirement;
use plan::model::trajectory::{ObstacleClearance, Trajectory};
use plan::strategy::SolveRequest;
use plan::strategy::result::{Plan, RouteSearch};

use crate::cli::args::{self, Cli};
use crate::cli::error::AppError;
use crate::cli::outputs::Outputs;
use crate::cli::phases::{
    Destinations, Pending, check_outputs, check_passed, destinations, for_this_run, overrides, prepare_outputs,
    print_config, print_warnings,
};
use crate::cli::report::{self, Verdicts};
use crate::cli::requirements::{self, Asks, Finding};
use crate::cli::signals::Signals;
use crate::cli::verdict::{self, Outcome};

/// Runs the planner for the given command line and returns the process exit code: one run for a
/// plan in either dimension (`run_loaded`, generic over it), from the config's validation on.
pub(crate) fn run(args: impl IntoIterator<Item = impl Into<OsString> + Clone>) -> Result<ExitCode, AppError> {
    let started = Instant::now();
    let args: Vec<OsString> = args.into_iter().map(Into::into).collect();
    if args.get(1).is_some_and(|a| a == "sweep") {
        return crate::cli::sweep::run(args.into_iter().skip(2));
    }
    let cli = args::parse(args.iter().cloned())?;
    if let Some(worker) = &cli.start_worker {
        return crate::cli::starts::serve(&cli, worker);
    }
    // 1. Everything that can be wrong with the input is found before any Ipopt call.
    let stdin_readers = [
        ("--config", Some(cli.config.as_path())),
        ("--compare", cli.compare.as_deref()),
        ("--init", cli.init.as_deref()),
    ];
    plan::io::paths::one_stdin_reader(&stdin_readers).map_err(|e| AppError::Usage(e.to_string()))?;
    let source = config::Source::read(&cli.config)?;
    let run = Run { cli: &cli, args: &args[1..], source: &source, started };
    match source.load(&overrides(&cli)?)? {
        config::Validated::Plane(loaded) => run.loaded(loaded),
        config::Validated::Space(loaded) => run.loaded(loaded),
    }
}

/// A run whose command line was parsed and whose config was read.
struct Run<'a> {
    cli: &'a Cli,
    /// The command line after the program name (what `--jobs` workers are started with).
    args: &'a [OsString],
    source: &'a config::Source,
    started: Instant,
}

impl Run<'_> {
    /// The run of a validated config of `D` dimensions: `--print-config`, the input checks and
    /// `--check`, the solve, the assessment, the outputs and the report.
    fn loaded<const D: usize>(&self, loaded: Loaded<D>) -> Result<ExitCode, AppError>
    where
        Dim<D>: Outputs<D>,
    {
        let cli = self.cli;
        if cli.print_config {
            let text = config::to_toml(&loaded, &config::display_name(&cli.config))?;
            return print_config(cli, &text, &loaded.warnings);
        }
        let inputs = check_inputs(cli, loaded)?;
        if cli.check {
            return check(cli, &inputs);
        }
        // Handlers first: a signal from here on ends the run through the normal path, which
        // removes the temporary files created next.
        let interrupt = Signals::install()?;
        let pending = prepare_outputs(&inputs.to)?;
        print_warnings(cli, &inputs.warnings);
        // 2. Solve; SIGINT and SIGTERM end it at the next iteration.
        let jobs = Jobs { args: self.args, source: self.source, problem_hash: &inputs.problem_hash };
        let Some(plan) = solve(cli, &inputs.problem, &interrupt, &jobs)? else {
            // Dropping the pending outputs removes their temporary files; targets stay as they were.
            return Ok(interrupt.report());
        };
        let mut assessed = assess(cli, &inputs, &plan)?;
        // 3. Write.
        if !stage_and_publish(&inputs, &mut assessed, pending, &interrupt, self.started)? {
            return Ok(interrupt.report());
        }
        // 4. Report.
        report::report(cli, &assessed.verdicts(&inputs.to.trajectory));
        Ok(ExitCode::from(assessed.summary.exit_code))
    }
}

/// Every input, checked: the problem, the warnings so far, the `--compare` reference and where
/// each output goes.
struct Inputs<const D: usize>
where
    Dim<D>: Outputs<D>,
{
    problem: Problem<D>,
    problem_hash: String,
    warnings: Vec<String>,
    reference: Option<(<Dim<D> as Outputs<D>>::Reference, compare::Tolerances)>,
    /// `--export-crazyflie`'s settings, checked against the plan's size.
    export: Option<Export<D>>,
    to: Destinations,
    /// `[map]`: what the summary reports of the map read.
    map: Option<plan::io::map::MapInfo>,
}

/// The checks after the config: no output clashes with an input or another output, the
/// `--sample-dt` grid fits, the `--compare` reference reads.
fn check_inputs<const D: usize>(cli: &Cli, loaded: Loaded<D>) -> Result<Inputs<D>, AppError>
where
    Dim<D>: Outputs<D>,
{
    let to = destinations(cli, loaded.from_csv.as_deref())?;
    let problem_hash = config::problem_hash(&loaded);
    let Loaded { mut problem, mut warnings, export, map, .. } = loaded;
    // A plan that cannot be flown as asked is refused before solving (exit 2).
    let export = match cli.export_crazyflie {
        Some(_) => Some(Export::new(&export, problem.steps, &config::display_name(&cli.config))?),
        None => None,
    };
    // -q promises nothing on stderr but errors: it wins over solver.print_level.
    for_this_run(cli, &mut problem);
    if let Some(sample_dt) = cli.sample_dt {
        // A free-time plan's duration is known after the solve: checked against its longest.
        let horizon = match problem.free_time {
            Some(f) if f.max_duration.is_finite() => f.max_duration,
            _ => problem.steps as f64 * problem.dt,
        };
        plan::io::dense::dense_row_count(horizon, sample_dt)?;
    }
    let reference = <Dim<D> as Outputs<D>>::reference(cli)?;
    warnings.extend(reference.as_ref().and_then(|(r, _)| <Dim<D> as Outputs<D>>::ignored_warning(r)));
    Ok(Inputs { problem, problem_hash, warnings, reference, export, to, map })
}

/// `--check`: the same checks as a run up to the solve, temporary files included (removed on
/// drop); exit 0.
fn check<const D: usize>(cli: &Cli, inputs: &Inputs<D>) -> Result<ExitCode, AppError>
where
    Dim<D>: Outputs<D>,
{
    check_outputs(&inputs.to)?;
    // Last, the only check that calls Ipopt: the options a run would set, on a trivial problem
    // (Ipopt refuses the same ones).
    plan::solver::probe_options(&inputs.problem)?;
    Ok(check_passed(cli, &inputs.warnings, inputs.problem.steps, inputs.problem.obstacles.len()))
}

/// What `--jobs` workers need to validate the run's problem as it did.
struct Jobs<'a> {
    /// The command line after the program name.
    args: &'a [OsString],
    source: &'a config::Source,
    problem_hash: &'a str,
}

/// The plan, or `None` when SIGINT or SIGTERM stopped it.
fn solve<const D: usize>(
    cli: &Cli,
    problem: &Problem<D>,
    interrupt: &Signals,
    jobs: &Jobs<'_>,
) -> Result<Option<Plan<D>>, AppError>
where
    Dim<D>: Outputs<D>,
{
    // --max-seconds is one budget for the whole run: every start and round gets what is left.
    let deadline = cli.max_seconds.map(|t| Instant::now() + std::time::Duration::from_secs_f64(t));
    let request = SolveRequest { verbose: cli.verbose, stop: Some(interrupt.flag()), extra_options: &[], deadline };
    let plan = if cli.jobs > 1 {
        let mut workers = crate::cli::starts::Workers {
            jobs: cli.jobs as usize,
            args: jobs.args,
            source: jobs.source,
            problem_hash: jobs.problem_hash,
            signals: interrupt,
        };
        plan::strategy::plan_with(problem, &request, &mut workers)?
    } else {
        plan::strategy::plan(problem, &request)?
    };
    Ok(if interrupt.received().is_some() { None } else { Some(plan) })
}

/// What the run found: the summary with its verdicts and exit code, the rows to write and compare.
struct Assessed<'p, const D: usize>
where
    Dim<D>: Outputs<D>,
{
    summary: Summary<D>,
    rows: Vec<<Dim<D> as Outputs<D>>::Row>,
    findings: Vec<Finding>,
    converged: bool,
    write_trajectory: bool,
    /// The Crazyflie export is written (`io::body::BodyJson::gate_export`).
    write_export: bool,
    trajectory: &'p Trajectory,
    /// The returned trajectory's closest approach, as the strategy measured it.
    closest: Option<ObstacleClearance<D>>,
    /// `"global"`'s routes, drawn behind the path in the plot.
    routes: Option<&'p RouteSearch<D>>,
}

impl<const D: usize> Assessed<'_, D>
where
    Dim<D>: Outputs<D>,
{
    fn verdicts<'a>(&'a self, trajectory_to: &'a Destination) -> Verdicts<'a, D> {
        Verdicts {
            summary: &self.summary,
            findings: &self.findings,
            converged: self.converged,
            write_trajectory: self.write_trajectory,
            trajectory_to,
        }
    }
}

/// The summary, `--compare`, the requirements and the findings, and the exit code they imply.
fn assess<'p, const D: usize>(cli: &Cli, inputs: &Inputs<D>, plan: &'p Plan<D>) -> Result<Assessed<'p, D>, AppError>
where
    Dim<D>: Outputs<D>,
{
    let best = plan.best();
    let trajectory = &best.solution.trajectory;
    let converged = converged(plan);
    let mut summary = Summary::new(cli.config.clone(), &inputs.problem, plan, inputs.warnings.clone());
    summary.set = cli.set.iter().map(|o| o.argument().to_string()).collect();
    summary.map = inputs.map.clone();
    summary.problem_hash = inputs.problem_hash.clone();
    summary.timing.jobs = cli.jobs;
    let write_trajectory = converged || cli.write_failed;
    // The rows of the trajectory CSV (dense with --sample-dt): what is written is what is compared.
    let rows = if write_trajectory || inputs.reference.is_some() {
        <Dim<D> as Outputs<D>>::rows(&inputs.problem, trajectory, cli.sample_dt)?
    } else {
        Vec::new()
    };
    if let Some((reference, tolerances)) = &inputs.reference {
        let comparison = <Dim<D> as Outputs<D>>::compare(&rows, reference, tolerances);
        summary.compare = Some(comparison.of_trajectory_written(write_trajectory));
    }
    let mut findings = judge(&mut summary, &inputs.problem, Asks::of(cli), converged);
    summary.trajectory_written = write_trajectory;
    // The Crazyflie export only for a success, or with --write-failed (marked) (`io::body`).
    let write_export = match &cli.export_crazyflie {
        Some(path) if write_trajectory => {
            let (write, warning) =
                summary.body.gate_export(summary.exit_code, summary.collision_free, cli.write_failed, path);
            summary.warnings.extend(warning.clone());
            findings.extend(warning.map(|text| Finding { text }));
            write
        }
        _ => false,
    };
    let closest = ObstacleClearance::closest(&best.obstacle_clearance);
    let routes = plan.routes.as_ref();
    Ok(Assessed { summary, rows, findings, converged, write_trajectory, write_export, trajectory, closest, routes })
}

/// Whether a run converged: its chosen start did, within the run's time budget.
pub(crate) fn converged<const D: usize>(plan: &Plan<D>) -> bool {
    plan.best().converged() && !plan.timed_out
}

/// Judges a solved run whose summary is complete but for its verdicts (`compare` set when it
/// ran): the requirements, the findings (added to its warnings), the exit code. The one
/// definition of the exit code of a run, for `plan` and for every point of `plan sweep`.
pub(crate) fn judge<const D: usize>(
    summary: &mut Summary<D>,
    problem: &Problem<D>,
    asks: Asks,
    converged: bool,
) -> Vec<Finding> {
    let requirements = requirements::requirements(asks, problem, summary);
    let findings = requirements::findings(summary, &requirements);
    summary.warnings.extend(findings.iter().map(|f| f.text.clone()));
    summary.exit_code = verdict::exit_code(Outcome {
        converged,
        compare_passed: summary.compare.as_ref().map(|c| c.passed()),
        requirements_held: requirements.iter().all(Requirement::held),
    });
    summary.requirements = summary::Requirements(requirements);
    findings
}

/// Writes the trajectory and the plot only when they show a converged result (or are asked for
/// anyway, and then the plot says so). Every output is staged in full before any becomes
/// visible, so one failing write changes nothing. `false`: a signal stopped it before publishing.
fn stage_and_publish<const D: usize>(
    inputs: &Inputs<D>,
    assessed: &mut Assessed<'_, D>,
    pending: Pending,
    interrupt: &Signals,
    started: Instant,
) -> Result<bool, AppError>
where
    Dim<D>: Outputs<D>,
{
    let Assessed { summary, rows, converged, write_trajectory, write_export, trajectory, closest, routes, .. } =
        assessed;
    let mut staged = Vec::new();
    if *write_trajectory {
        staged.push(pending.trajectory.stage(|w| <Dim<D> as Outputs<D>>::write_rows(w, rows))?);
        if let Some(pending) = pending.plot {
            let banner = plan::io::plot::banner(*converged, summary.status, summary.path_clearance);
            let svg = <Dim<D> as Outputs<D>>::plot(&inputs.problem, trajectory, *closest, banner.as_deref(), *routes)?;
            staged.push(pending.stage(move |w| w.write_all(svg.as_bytes()))?);
        }
        if let (Some(pending), Some(export), true) = (pending.export, &inputs.export, *write_export) {
            let pieces = <Dim<D> as Outputs<D>>::pieces(&inputs.problem, trajectory);
            staged.push(pending.stage(|w| match trajectory.intervals.is_empty() {
                true => export.write(w, trajectory.dt, pieces),
                // A free-time plan's pieces last its allocated intervals.
                false => export.write_lasting(w, &trajectory.intervals, pieces),
            })?);
        }
    } else {
        // Dropping the pending outputs removes their temporary files; the targets stay as they were.
        drop(pending.trajectory);
        drop(pending.plot);
        drop(pending.export);
    }
    if let (Some(pending), Some(c), Some((reference, _))) = (pending.report, &summary.compare, &inputs.reference) {
        staged.push(pending.stage(|w| <Dim<D> as Outputs<D>>::write_report(c, w, rows, reference))?);
    }
    summary.timing.total_seconds = started.elapsed().as_secs_f64();
    if let Some(pending) = pending.summary {
        let json = &*summary;
        staged.push(pending.stage(move |w| output::write_json(w, json))?);
    }
    // The signal flag is checked again inside, at the last moment before anything is visible.
    match output::publish(staged, Some(interrupt.flag())) {
        Err(OutputError::Interrupted) => Ok(false),
        result => result.map(|()| true).map_err(AppError::from),
    }
}
