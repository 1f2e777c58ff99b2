//! A sweep worker: a child process of the coordinator that solves the points it is sent, many
//! in one process, each exactly as `plan --config BASE --set …` would (the same config path,
//! validation, strategy and verdict), writes each converged trajectory, and reports each result
//! (with `--warm-start-check K`, a picked warm-started point is also solved cold, separately,
//! and the comparison added to its result).
//!
//! Protocol, one line each way: the coordinator writes `solve P1 P2 … [failed=Q]` (points of
//! one chunk, in order; Q, the point before P1, did not converge) or `quit` on the worker's
//! standard input; the worker writes `begin P` before solving
//! P and `done JSON` (a `PointResult`) after, on its standard output, or `fatal MESSAGE` when it
//! cannot go on (an output it cannot write). It dies with its
//! coordinator (PR_SET_PDEATHSIG) and ends quietly at SIGINT or SIGTERM without reporting the
//! point it was solving.

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use plan::io::config::{Base, Loaded, Validated};
use plan::io::output;
use plan::io::summary::Summary;
use plan::io::sweep::record::{ColdCheck, FileCheck, PointResult, Start, status, trajectory_name};
use plan::io::sweep::spec::{Spec, cell};
use plan::model::dimension::Dim;
use plan::model::trajectory::Stages;
use plan::strategy::SolveRequest;

use crate::cli::error::AppError;
use crate::cli::outputs::Outputs;
use crate::cli::requirements::Asks;
use crate::cli::signals::Signals;
use crate::cli::sweep::{SweepCli, WarmStart, cold_checked};

/// What a worker needs for every point.
struct Context<'a> {
    spec: Spec,
    base: Base,
    warm: bool,
    /// `--warm-start-check K` (0: no cold checks).
    check_every: usize,
    trajectories: Option<PathBuf>,
    max_seconds: Option<f64>,
    signals: &'a Signals,
}

/// A solved point: its result, and its solution when it converged (a neighbour's start).
struct Solved {
    result: PointResult,
    solution: Option<Vec<f64>>,
    /// The dimension of its plan and its steps (how `solution` is laid out).
    dimension: usize,
    steps: usize,
    csv: Option<Vec<u8>>,
}

impl Solved {
    /// The knots' positions of a converged solve (what a cold check compares).
    fn positions<const D: usize>(&self) -> Option<Vec<[f64; D]>> {
        let z = self.solution.as_deref()?;
        let stages = Stages::<D>::new(self.steps, z);
        Some((0..=self.steps).map(|k| stages.position(k)).collect())
    }

    /// The cold check of this warm solve against `cold`, the cold solve of the same point.
    fn cold_check(&self, cold: &Solved) -> ColdCheck {
        fn of<const D: usize>(warm: &Solved, cold: &Solved) -> ColdCheck {
            let (w, c) = (warm.positions::<D>(), cold.positions::<D>());
            ColdCheck::compare((warm.result.cost, w.as_deref()), (cold.result.cost, c.as_deref()))
        }
        if self.dimension == 3 { of::<3>(self, cold) } else { of::<2>(self, cold) }
    }
}

pub(super) fn run(cli: &SweepCli, worker: &str) -> Result<ExitCode, AppError> {
    let (parent, hash) = worker.split_once(':').ok_or_else(|| AppError::Usage("--worker needs PID:HASH".into()))?;
    let parent: u32 = parent.parse().map_err(|_| AppError::Usage("--worker needs PID:HASH".into()))?;
    if !plan::io::os::die_with_parent(parent).map_err(|e| AppError::Sweep(format!("worker: prctl: {e}")))? {
        return Ok(ExitCode::from(crate::cli::verdict::EXIT_TERMINATED));
    }
    let signals = Signals::install()?;
    signals.farewell(""); // the coordinator says what a signal did
    let spec = Spec::load(&cli.spec)?;
    let base = Base::load(&spec.config)?;
    if plan::io::sweep::spec::spec_hash(&spec.canonical(), &base.canonical()) != hash {
        return Err(AppError::Sweep(format!(
            "{} or its base config changed while the sweep was starting; run it again",
            cli.spec.display()
        )));
    }
    let context = Context {
        spec,
        base,
        warm: cli.warm_start == WarmStart::Neighbour,
        check_every: cli.warm_start_check()?,
        trajectories: (!cli.no_trajectories).then(|| cli.out_dir.join("trajectories")),
        max_seconds: cli.max_seconds,
        signals: &signals,
    };
    let mut last: Option<(usize, Option<Vec<f64>>)> = None;
    let stdin = std::io::stdin();
    let mut stdout = std::io::stdout();
    for line in stdin.lock().lines() {
        let Ok(line) = line else { break };
        let mut words = line.split_whitespace();
        match words.next() {
            Some("solve") => {}
            _ => break,
        }
        let mut points = Vec::new();
        for word in words {
            // `failed=Q`: point Q did not converge (its worker died on it): no warm start from it.
            if let Some(q) = word.strip_prefix("failed=") {
                let q: usize = q.parse().map_err(|_| AppError::Sweep(format!("worker: bad word `{word}`")))?;
                last = Some((q, None));
            } else {
                points.push(word);
            }
        }
        for p in points {
            let p: usize = p.parse().map_err(|_| AppError::Sweep(format!("worker: bad point `{p}`")))?;
            if say(&mut stdout, &format!("begin {p}")).is_err() {
                return Ok(ExitCode::from(crate::cli::verdict::EXIT_TERMINATED));
            }
            let mut solved = solve_with_start(&context, p, &mut last)?;
            if matches!(solved.result.start, Start::Warm { .. }) && cold_checked(p, context.check_every) {
                // A separate cold solve of the same point: only the check's fields come of it.
                let cold = solve(&context, p, None, false)?;
                solved.result.cold_check = Some(solved.cold_check(&cold));
            }
            if let Some(code) = signals.received() {
                // The point was cut short: it is not reported, so a resumed sweep solves it.
                return Ok(ExitCode::from(code));
            }
            let mut result = solved.result;
            if let (Some(dir), Some(csv)) = (&context.trajectories, &solved.csv) {
                // Whole or not at all: a signal waits for it.
                if let Err(e) = output::whole(|| write_trajectory(dir, p, csv)) {
                    // Said once, by the coordinator, which stops the sweep; the point is not recorded.
                    let _ = say(
                        &mut stdout,
                        &format!("fatal cannot write {}: {e}", dir.join(trajectory_name(p)).display()),
                    );
                    return Ok(ExitCode::from(crate::cli::verdict::EXIT_BAD_INPUT));
                }
                result.trajectory = Some(FileCheck::of(csv));
            }
            last = Some((p, solved.solution));
            let json = serde_json::to_string(&result).map_err(|e| AppError::Sweep(e.to_string()))?;
            if say(&mut stdout, &format!("done {json}")).is_err() {
                return Ok(ExitCode::from(crate::cli::verdict::EXIT_TERMINATED));
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// One protocol line, in one write: a worker killed mid-line leaves no half record the
/// coordinator could take for a whole one.
fn say(out: &mut std::io::Stdout, line: &str) -> std::io::Result<()> {
    let mut out = out.lock();
    out.write_all(format!("{line}\n").as_bytes())?;
    out.flush()
}

/// Solves point `p` from the start the spec gives it: cold, or (neighbour mode) from the
/// solution of its neighbour when that converged, solving the neighbour first when this
/// process has not just solved it (a resumed chunk).
fn solve_with_start(
    context: &Context<'_>,
    p: usize,
    last: &mut Option<(usize, Option<Vec<f64>>)>,
) -> Result<Solved, AppError> {
    let neighbour = if context.warm { context.spec.neighbour(p) } else { None };
    let Some(q) = neighbour else { return solve(context, p, None, true) };
    let guess = match last {
        Some((l, solution)) if *l == q => solution.clone(),
        _ => {
            let solved = solve_with_start(context, q, last)?;
            *last = Some((q, solved.solution.clone()));
            solved.solution
        }
    };
    solve(context, p, guess.map(|z| (q, z)), true)
}

/// Solves one point as `plan --config BASE --set …` (with `--init` of the neighbour's
/// trajectory when `guess` is given) would; `write` false makes no trajectory file's content
/// (a cold check's solve).
fn solve(context: &Context<'_>, p: usize, guess: Option<(usize, Vec<f64>)>, write: bool) -> Result<Solved, AppError> {
    // Test hook, debug builds only: `PLAN_SWEEP_ABORT_AT=P` makes solving point P kill the
    // worker, as a crash in the solver or the OOM killer would.
    #[cfg(debug_assertions)]
    if std::env::var("PLAN_SWEEP_ABORT_AT").ok().and_then(|v| v.parse::<usize>().ok()) == Some(p) {
        std::process::abort();
    }
    let overrides = context.spec.overrides(p);
    match context.base.with(&overrides)? {
        Validated::Plane(loaded) => solve_loaded(context, p, loaded, guess, write),
        Validated::Space(loaded) => solve_loaded(context, p, loaded, guess, write),
    }
}

/// [`solve`] of the point's validated problem of `D` dimensions.
fn solve_loaded<const D: usize>(
    context: &Context<'_>,
    p: usize,
    loaded: Loaded<D>,
    guess: Option<(usize, Vec<f64>)>,
    write: bool,
) -> Result<Solved, AppError>
where
    Dim<D>: Outputs<D>,
{
    let spec = &context.spec;
    let values: Vec<String> = spec.values(p).iter().map(cell).collect();
    let overrides = spec.overrides(p);
    let problem_hash = plan::io::config::problem_hash(&loaded);
    let mut problem = loaded.problem;
    problem.solver.print_level = 0;
    let start = match &guess {
        Some((q, _)) => Start::Warm { from: *q },
        None => Start::Cold,
    };
    if let Some((_, z)) = guess {
        problem.initial_trajectory = Some(z);
    }
    let steps = problem.steps;
    let deadline = context.max_seconds.map(|t| Instant::now() + Duration::from_secs_f64(t));
    let request = SolveRequest { verbose: false, stop: Some(context.signals.flag()), extra_options: &[], deadline };
    let plan = match plan::strategy::plan(&problem, &request) {
        Ok(plan) => plan,
        Err(e) => {
            let result = PointResult::failed(p, values, status::ERROR, e.to_string(), problem_hash);
            let result = PointResult { start, ..result };
            return Ok(Solved { result, solution: None, dimension: D, steps, csv: None });
        }
    };
    let converged = crate::cli::run::converged(&plan);
    let mut summary = Summary::new(spec.config.clone(), &problem, &plan, loaded.warnings);
    summary.set = overrides.iter().map(|o| o.argument().to_string()).collect();
    summary.map = loaded.map;
    summary.problem_hash = problem_hash;
    crate::cli::run::judge(&mut summary, &problem, Asks::default(), converged);
    let trajectory = &plan.best().solution.trajectory;
    let csv = if converged && write && context.trajectories.is_some() {
        // What `plan --out` writes for this point.
        let rows = <Dim<D> as Outputs<D>>::rows(&problem, trajectory, None)?;
        let mut bytes = Vec::new();
        <Dim<D> as Outputs<D>>::write_rows(&mut bytes, &rows).map_err(|e| AppError::Sweep(e.to_string()))?;
        Some(bytes)
    } else {
        None
    };
    let result = PointResult::from_summary(p, values, &summary, start);
    Ok(Solved { result, solution: converged.then(|| trajectory.z.clone()), dimension: D, steps, csv })
}

/// Writes a trajectory file whole or not at all (a temporary file renamed over it). Not synced
/// here: the coordinator syncs the file system before it publishes results.csv, and `--resume`
/// checks each recorded file's size and CRC.
fn write_trajectory(dir: &Path, p: usize, csv: &[u8]) -> std::io::Result<()> {
    let path = dir.join(trajectory_name(p));
    let (Some(sub), Some(name)) = (path.parent(), path.file_name().and_then(|n| n.to_str())) else {
        return Err(std::io::Error::other("a trajectory path has a directory and a name"));
    };
    // Its subdirectory of 1 000 files (another worker may create it at the same moment).
    std::fs::create_dir_all(sub)?;
    use std::os::unix::fs::PermissionsExt;
    // 0666 minus the umask, as `plan --out` creates a file.
    let mode = std::fs::Permissions::from_mode(0o666);
    let mut temp =
        tempfile::Builder::new().prefix(&format!(".{name}.")).suffix(".tmp").permissions(mode).tempfile_in(sub)?;
    temp.write_all(csv)?;
    temp.persist(&path).map_err(|e| e.error)?;
    Ok(())
}
