//! A run of a 3D config (`start.position = [x, y, z]`): the flags 3D planning supports checked
//! first (the others refused by name, exit 2), then the 2D run's order of work and its pieces
//! (`run`): `--print-config`, the input checks and `--check`, the solve from the per-axis seed
//! guess (or the starts of multi-start or global), the states rolled out from the start, the
//! clearance of knots and exact path, the limits (a limit the exact path exceeds is exit 4, as in
//! 2D), `--compare` and the requirements, and the CSV, the plot, the Crazyflie export, the
//! compare report and the summary staged and published together.

use std::process::ExitCode;
use std::time::Instant;

use plan::io::compare;
use plan::io::config::{self, LoadedSpatial};
use plan::io::crazyflie::{Export, spatial_pieces};
use plan::io::output::{self, OutputError};
use plan::io::spatial::{
    SPATIAL_CSV_HEADER, SpatialStartJson, SpatialSummary, spatial_dense_rows, spatial_rows, write_spatial_rows,
};
use plan::model::trajectory::state_index;
use plan::strategy::spatial::plan_spatial;

use crate::cli::args::Cli;
use crate::cli::error::AppError;
use crate::cli::phases;
use crate::cli::requirements::{Asks, limit_excess, limit_key};
use crate::cli::signals::Signals;
use crate::cli::verdict::{self, Outcome};

/// The flags a 3D run does not support yet, each with whether it was given.
fn unsupported(cli: &Cli) -> Option<&'static str> {
    [("--jobs", cli.jobs > 1)].into_iter().find_map(|(flag, given)| given.then_some(flag))
}

/// Runs a validated 3D config; returns the exit code as a 2D run would choose it (0, 1, 3, 4, or
/// the signal's code).
pub(crate) fn run(cli: &Cli, loaded: LoadedSpatial) -> Result<ExitCode, AppError> {
    if let Some(flag) = unsupported(cli) {
        return Err(AppError::Usage(format!(
            "{flag} is not supported for 3D problems yet ({}: start.position has 3 numbers); \
             a 3D run takes every other flag",
            config::display_name(&cli.config).display()
        )));
    }
    let config_name = config::display_name(&cli.config);
    if cli.print_config {
        return phases::print_config(cli, &config::to_toml_spatial(&loaded, &config_name)?, &loaded.warnings);
    }
    // Every input checked as a 2D run checks it, in the same order, before any Ipopt call.
    let to = phases::destinations(cli, loaded.from_csv.as_deref())?;
    let LoadedSpatial { mut problem, strategy, goal_tolerance, goal_velocity_tolerance, mut warnings, export, .. } =
        loaded;
    let export = match cli.export_crazyflie {
        Some(_) => Some(Export::<3>::new(&export, problem.steps, &config_name)?),
        None => None,
    };
    if cli.quiet {
        problem.solver.print_level = 0;
    }
    if let Some(sample_dt) = cli.sample_dt {
        plan::io::dense::dense_row_count(problem.steps as f64 * problem.dt, sample_dt)?;
    }
    let reference = phases::reference(cli, &SPATIAL_CSV_HEADER)?;
    warnings.extend(reference.as_ref().and_then(|(r, _)| r.ignored_warning("--compare")));
    if cli.check {
        phases::check_outputs(&to)?;
        plan::solver::probe_settings(&problem.solver)?;
        return Ok(phases::check_passed(cli, &warnings, problem.steps, problem.obstacles.len()));
    }
    let interrupt = Signals::install()?;
    let pending = phases::prepare_outputs(&to)?;
    phases::print_warnings(cli, &warnings);

    let deadline = cli.max_seconds.map(|t| Instant::now() + std::time::Duration::from_secs_f64(t));
    let options = plan::solver::options::settings_options(
        &problem.solver,
        cli.verbose,
        &[],
        deadline.map(|d| d.saturating_duration_since(Instant::now())),
    );
    let goal_reached = |z: &[f64]| {
        let x = state_index::<3>(problem.steps);
        let error =
            |offset: usize, goal: &[f64; 3]| (0..3).map(|i| (z[x + offset + i] - goal[i]).powi(2)).sum::<f64>().sqrt();
        error(0, &problem.goal[0]) <= goal_tolerance && error(3, &problem.goal[1]) <= goal_velocity_tolerance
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
    (summary.route_search, summary.routes) = plan::io::spatial::spatial_routes_json(&plan);
    summary.warnings = warnings.into_iter().chain(std::mem::take(&mut summary.warnings)).collect();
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
    let write_trajectory = converged || cli.write_failed;
    // The rows of the trajectory CSV (dense with --sample-dt): what is written is what is compared.
    let rows = if write_trajectory || reference.is_some() {
        match cli.sample_dt {
            Some(sample_dt) => spatial_dense_rows(&problem, &z, sample_dt)?,
            None => spatial_rows(&problem, &z),
        }
    } else {
        Vec::new()
    };
    if let Some((reference, tolerances)) = &reference {
        summary.compare = Some(compare::compare(&rows, reference, tolerances).of_trajectory_written(write_trajectory));
    }
    let asks = Asks::of(cli);
    if let Some(search) = summary.route_search.as_ref().filter(|r| !r.connected) {
        // 3D has no penalty.ensure_clearance to set the margin with.
        let from = "the default: the clearance a collision-free path keeps, 0 m";
        failed_requirements.push(crate::cli::requirements::no_route_text(
            "initial_guess.strategy",
            search.margin,
            from,
            search.cut_short,
        ));
    }
    if let Some(asked_by) = asks.goal()
        && !summary.goal_reached
    {
        failed_requirements.push(format!("{asked_by}: the goal was missed"));
    }
    if let Some((margin, asked_by)) = asks.clearance()
        && summary.path_clearance < margin
    {
        failed_requirements.push(format!(
            "{asked_by}: the exact path's clearance is {} m; required clearance >= {margin} m",
            plan::human::fixed(summary.path_clearance, 9)
        ));
    }
    failed_requirements.extend(summary.body.outside_text());
    summary.exit_code = verdict::exit_code(Outcome {
        converged,
        compare_passed: summary.compare.as_ref().map(|c| c.passed()),
        requirements_held: failed_requirements.is_empty(),
    });
    summary.trajectory_written = write_trajectory;
    // The Crazyflie export only for a success, or with --write-failed (marked) (`io::body`).
    let write_export = match &cli.export_crazyflie {
        Some(path) if write_trajectory => {
            let (write, warning) =
                summary.body.gate_export(summary.exit_code, summary.collision_free, cli.write_failed, path);
            summary.warnings.extend(warning.clone());
            findings.extend(warning);
            write
        }
        _ => false,
    };

    let mut staged = Vec::new();
    if write_trajectory {
        let (problem, z, rows, plan_routes) = (&problem, &z, &rows, plan.routes.as_ref());
        staged.push(pending.trajectory.stage(move |w| write_spatial_rows(w, rows))?);
        // The plot shows what the CSV holds, and says so when that did not converge.
        if let Some(pending) = pending.plot {
            let banner = plan::io::plot::banner(converged, summary.status, summary.path_clearance);
            let svg = plan::io::plot::spatial::render_spatial_svg(problem, z, banner.as_deref(), plan_routes)?;
            staged.push(pending.stage(move |w| w.write_all(svg.as_bytes()))?);
        }
        if let (Some(pending), Some(export), true) = (pending.export, &export, write_export) {
            staged.push(pending.stage(|w| export.write(w, problem.dt, spatial_pieces(problem, z)))?);
        }
    } else {
        // Dropping the pending outputs removes their temporary files; the targets stay as they were.
        drop(pending.trajectory);
        drop(pending.plot);
        drop(pending.export);
    }
    if let (Some(pending), Some(c), Some((reference, _))) = (pending.report, &summary.compare, &reference) {
        staged.push(pending.stage(|w| c.write_report(w, &rows, reference))?);
    }
    if let Some(pending) = pending.summary {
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
        let (status, iterations) = (summary.status, summary.iterations);
        eprintln!(
            "plan: error: {}",
            crate::cli::report::not_converged(cli, status, iterations, write_trajectory, &to.trajectory)
        );
    }
    if let Some(c) = &summary.compare {
        crate::cli::report::report_compare(cli, c);
    }
    for r in &failed_requirements {
        eprintln!("plan: error: {r}");
    }
    Ok(ExitCode::from(summary.exit_code))
}
