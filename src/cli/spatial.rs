//! A run of a 3D config (`start.position = [x, y, z]`): the flags 3D planning supports checked
//! first (the others refused by name, exit 2), then the solve from the per-axis seed guess, the
//! states rolled out from the start, the clearance of knots and exact path, the limits (a limit
//! the exact path exceeds is exit 4, as in 2D), and the CSV, the plot and the summary staged and
//! published together as for a 2D run.

use std::process::ExitCode;
use std::time::Instant;

use plan::io::config::{self, LoadedSpatial};
use plan::io::output::{self, OutputError, PendingOutput};
use plan::io::paths::{self, Destination};
use plan::io::spatial::{SpatialStartJson, SpatialSummary, write_spatial_csv, write_spatial_dense_csv};
use plan::model::spatial::SpatialProblem;
use plan::strategy::spatial::plan_spatial;

use crate::cli::args::Cli;
use crate::cli::error::AppError;
use crate::cli::requirements::{limit_excess, limit_key};
use crate::cli::signals::Signals;
use crate::cli::verdict::{self, Outcome};

/// The flags a 3D run does not support yet, each with whether it was given.
fn unsupported(cli: &Cli) -> Option<&'static str> {
    [
        ("--check", cli.check),
        ("--print-config", cli.print_config),
        ("--compare", cli.compare.is_some()),
        ("--compare-report", cli.compare_report.is_some()),
        ("--export-crazyflie", cli.export_crazyflie.is_some()),
        ("--strict", cli.strict),
        ("--jobs", cli.jobs > 1),
    ]
    .into_iter()
    .find_map(|(flag, given)| given.then_some(flag))
}

/// Runs a validated 3D config; returns the exit code as a 2D run would choose it (0, 1, 4, or
/// the signal's code).
pub(crate) fn run(cli: &Cli, loaded: LoadedSpatial) -> Result<ExitCode, AppError> {
    if let Some(flag) = unsupported(cli) {
        return Err(AppError::Usage(format!(
            "{flag} is not supported for 3D problems yet ({}: start.position has 3 numbers); \
             a 3D run takes --out, --summary, --plot, --sample-dt, --init, --set, --write-failed, --require-goal, \
             --require-clearance, --max-seconds, -q and --verbose",
            config::display_name(&cli.config).display()
        )));
    }
    let LoadedSpatial { mut problem, strategy, goal_tolerance, goal_velocity_tolerance, warnings, from_csv } = loaded;
    let out_arg = cli.out.as_deref().unwrap_or("-".as_ref());
    paths::check_clashes(
        &[("--out", Some(out_arg)), ("--summary", cli.summary.as_deref()), ("--plot", cli.plot.as_deref())],
        &[
            ("--config", Some(cli.config.as_path())),
            ("--init", cli.init.as_deref()),
            ("initial_guess.from_csv", from_csv.as_deref()),
        ],
    )
    .map_err(|e| AppError::Usage(e.to_string()))?;
    if cli.quiet {
        problem.solver.print_level = 0;
    }
    if let Some(sample_dt) = cli.sample_dt {
        plan::io::dense::dense_row_count(problem.steps as f64 * problem.dt, sample_dt)?;
    }
    let interrupt = Signals::install()?;
    let trajectory_to = Destination::parse(out_arg);
    let pending_trajectory = PendingOutput::prepare("the trajectory", &trajectory_to)?;
    let pending_plot =
        cli.plot.as_deref().map(|s| PendingOutput::prepare("the plot", &Destination::parse(s))).transpose()?;
    let pending_summary =
        cli.summary.as_deref().map(|s| PendingOutput::prepare("the summary", &Destination::parse(s))).transpose()?;
    if !cli.quiet {
        for w in &warnings {
            eprintln!("plan: warning: {w}");
        }
    }

    let deadline = cli.max_seconds.map(|t| Instant::now() + std::time::Duration::from_secs_f64(t));
    let options = plan::solver::options::settings_options(
        &problem.solver,
        cli.verbose,
        &[],
        deadline.map(|d| d.saturating_duration_since(Instant::now())),
    );
    let goal_reached = |z: &[f64]| {
        let x = SpatialProblem::<3>::state_index(problem.steps);
        let error =
            |offset: usize, goal: &[f64; 3]| (0..3).map(|i| (z[x + offset + i] - goal[i]).powi(2)).sum::<f64>().sqrt();
        error(0, &problem.goal_position) <= goal_tolerance
            && error(3, &problem.goal_velocity) <= goal_velocity_tolerance
    };
    let plan = plan_spatial(&problem, strategy, goal_reached, &options, Some(interrupt.flag()), deadline)?;
    if interrupt.received().is_some() {
        return Ok(interrupt.report());
    }
    // What is reported and written is the exact motion of the returned controls from the start
    // (the strategy rolled every start out).
    let best = plan.best();
    let (z, outcome) = (best.z.clone(), best.outcome);

    let converged = outcome.status.converged();
    let mut summary = SpatialSummary::new(
        cli.config.clone(),
        &problem,
        (goal_tolerance, goal_velocity_tolerance),
        &z,
        outcome.status.name(),
        converged,
        outcome.iterations,
        outcome.solve_seconds,
    );
    summary.set = cli.set.iter().map(|o| o.argument().to_string()).collect();
    summary.starts = plan
        .starts
        .iter()
        .map(|s| SpatialStartJson {
            guess: s.guess.clone(),
            status: s.outcome.status.name(),
            converged: s.outcome.status.converged(),
            iterations: s.outcome.iterations,
            cost: s.cost,
            path_clearance: s.clearance,
            goal_reached: s.goal_reached,
        })
        .collect();
    summary.chosen_start = plan.chosen;
    summary.warnings = warnings;
    let mut findings = summary.findings();
    // As in 2D: a configured hard limit beyond `max_accel` is a requirement of every run (exit 4
    // when the exact path exceeds it); `max_accel`, a bound Ipopt keeps, is a finding if broken.
    let mut failed_requirements = Vec::new();
    for r in summary.limits.0.iter().filter(|r| !r.held()) {
        let text = format!("{}: {}", limit_key(r.name), limit_excess(r));
        if r.name != "max_accel" {
            failed_requirements.push(text);
        } else if converged {
            findings.push(text);
        }
    }
    summary.warnings.extend(findings.iter().cloned());
    if cli.require_goal && !summary.goal_reached {
        failed_requirements.push("--require-goal: the goal was missed".to_string());
    }
    if let Some(margin) = cli.require_clearance
        && summary.path_clearance < margin
    {
        failed_requirements.push(format!(
            "--require-clearance {margin}: the exact path's clearance is {} m",
            plan::human::fixed(summary.path_clearance, 9)
        ));
    }
    summary.exit_code = verdict::exit_code(Outcome {
        converged,
        compare_passed: None,
        requirements_held: failed_requirements.is_empty(),
    });
    let write_trajectory = converged || cli.write_failed;
    summary.trajectory_written = write_trajectory;

    let mut staged = Vec::new();
    if write_trajectory {
        let (problem, z) = (&problem, &z);
        staged.push(match cli.sample_dt {
            Some(sample_dt) => pending_trajectory.stage(move |w| write_spatial_dense_csv(w, problem, z, sample_dt))?,
            None => pending_trajectory.stage(move |w| write_spatial_csv(w, problem, z))?,
        });
        // The plot shows what the CSV holds, and says so when that did not converge.
        if let Some(pending) = pending_plot {
            let banner = (!converged).then(|| format!("not converged: {}", summary.status));
            let svg = plan::io::plot::spatial::render_spatial_svg(problem, z, banner.as_deref())?;
            staged.push(pending.stage(move |w| w.write_all(svg.as_bytes()))?);
        }
    } else {
        // Dropping the pending outputs removes their temporary files; the targets stay as they were.
        drop(pending_trajectory);
        drop(pending_plot);
    }
    if let Some(pending) = pending_summary {
        let json = &summary;
        staged.push(pending.stage(move |w| output::write_json(w, json))?);
    }
    match output::publish(staged, Some(interrupt.flag())) {
        Err(OutputError::Interrupted) => return Ok(interrupt.report()),
        result => result?,
    }
    if !cli.quiet {
        eprintln!("{}", summary.human());
        for f in &findings {
            eprintln!("plan: warning: {f}");
        }
    }
    if !converged {
        let written = match (write_trajectory, cli.plot.is_some()) {
            (true, false) => "the trajectory was written (--write-failed)",
            (true, true) => "the trajectory and the plot were written (--write-failed)",
            (false, false) => "no trajectory was written",
            (false, true) => "no trajectory or plot was written",
        };
        eprintln!("plan: error: the solver did not converge ({}); {written}", summary.status);
    }
    for r in &failed_requirements {
        eprintln!("plan: error: {r}");
    }
    Ok(ExitCode::from(summary.exit_code))
}
