//! Strategies that turn a problem into a plan: the starts (seed guess, detours, routes, warm start), the
//! `ensure_clearance` refinement, multi-start selection and the run budget. Never prints and
//! never reads the environment: everything it needs comes in a `SolveRequest`.
//!
//! One code path in any dimension (`const D: usize`, D = 2 or 3): what differs between the plane
//! and space (the detours, the route search, the one-box clearance) is the model's
//! `Geometry` of `Dim<D>`.
//!
//! `plan` is the entry point; `solve::solve_once` is a single solve without refinement or
//! further starts. The parts, lowest first: `result` (what a plan holds), `solve` (one solve:
//! formulation dispatch and the feasibility repair), `refine` (the `ensure_clearance` rounds of
//! one start and why they stopped), `select` (which start wins).

pub mod refine;
pub mod result;
pub(crate) mod select;
pub mod solve;
mod tour;

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use crate::model::dimension::{Dim, Geometry};
use crate::model::free_space::route_margin;
use crate::model::guess::{bang_bang_guess, route_guess};
use crate::model::kinematics::DIM;
use crate::model::problem::{OptionValue, Problem, Strategy};
use crate::model::union::Union;
use crate::solver::ipopt::IpoptError;
use crate::solver::status::SolveStatus;
use crate::strategy::refine::refine_start;
use crate::strategy::result::{Plan, RefinementStop, RouteSearch, Start};
use crate::strategy::select::{choose, choose_collision_free};
use crate::transcription::single_shooting::SingleShootingError;

/// Why a strategy produced no plan at all. (A solve that ends without converging is no error:
/// it is a `Plan` whose status says so.)
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// Ipopt refused the problem or an option, or failed inside (see `IpoptError`).
    #[error(transparent)]
    Solver(#[from] IpoptError),
    /// The single-shooting transcription refused the problem (its horizon is too long).
    #[error(transparent)]
    SingleShooting(#[from] SingleShootingError),
}

/// How to run a solve, beyond the problem itself.
#[derive(Debug, Clone, Copy, Default)]
pub struct SolveRequest<'a> {
    /// Show Ipopt's iteration log on standard error.
    pub verbose: bool,
    /// Raising this flag ends the solve at the next iteration.
    pub stop: Option<&'a AtomicBool>,
    /// Further Ipopt options, set after plan's own.
    pub extra_options: &'a [(String, OptionValue)],
    /// When the whole run's time budget (`--max-seconds`) ends. Every solve gets what is left
    /// (Ipopt's `max_cpu_time` and a wall-clock check at each iteration); no solve starts after
    /// it. A solve cut short ends with status `max_cpu_time`.
    pub deadline: Option<Instant>,
}

impl SolveRequest<'_> {
    /// The budget left now; `None` without a deadline, zero once it has passed.
    pub fn remaining(&self) -> Option<Duration> {
        self.deadline.map(|d| d.saturating_duration_since(Instant::now()))
    }

    /// Whether the budget is spent, so no further solve may start.
    pub fn out_of_time(&self) -> bool {
        self.remaining().is_some_and(|r| r.is_zero())
    }
}

/// The starts of the configured strategy, in the order they are tried, and what the global
/// front-end found: `starts(problem)` is a pure function of the problem, so every process that
/// computes it (a `plan --jobs` worker included) gets the same list.
#[derive(Debug, Clone)]
pub struct Starts<const D: usize = DIM> {
    /// Each start's description (the summary's `guess`) and starting point (stage-major).
    pub guesses: Vec<(String, Vec<f64>)>,
    /// With `initial_guess.strategy = "global"`: the routes, route i being start `first_start + i`.
    pub routes: Option<RouteSearch<D>>,
}

/// The starts of `problem`'s strategy: `initial_guess.from_csv` or the seed guess first, then
/// with `"multi-start"` the detours (`Geometry::detours`), with `"global"` one start per
/// route of the front-end (`Geometry::routes`), searched to the end.
pub fn starts<const D: usize>(problem: &Problem<D>) -> Starts<D>
where
    Dim<D>: Geometry<D>,
{
    starts_until(problem, None)
}

/// [`starts`] with the route search stopped at `deadline` (the run's `--max-seconds`): then the
/// routes are the first of [`starts`]'s (the search finds them shortest first), so a `--jobs`
/// worker that searches to the end has the same start i for every i the run asks of it.
pub fn starts_until<const D: usize>(problem: &Problem<D>, deadline: Option<Instant>) -> Starts<D>
where
    Dim<D>: Geometry<D>,
{
    if !problem.waypoints.is_empty() {
        return tour::tour_starts(problem, deadline);
    }
    let first = match &problem.initial_trajectory {
        Some(z) => ("initial_guess.from_csv".to_string(), z.clone()),
        None => ("bang-bang (the seed guess)".to_string(), bang_bang_guess(problem)),
    };
    let mut guesses = vec![first];
    let mut routes = None;
    match problem.strategy {
        Strategy::MultiStart if !problem.obstacles.is_empty() => {
            guesses.extend(<Dim<D> as Geometry<D>>::detours(problem))
        }
        Strategy::Global { routes: wanted } => {
            let search = route_search(problem, wanted, guesses.len(), deadline);
            for (i, r) in search.routes.iter().enumerate() {
                let description = format!("route {i} ({:.3} m)", r.length);
                guesses.push((description, route_guess(problem, &r.waypoints)));
            }
            routes = Some(search);
        }
        _ => {}
    }
    lift_all(problem, &mut guesses);
    guesses.iter_mut().for_each(|(_, z)| problem.keep_inside(z));
    Starts { guesses, routes }
}

/// Every guess in the layout of the problem's chain (`guess::lift`).
pub(crate) fn lift_all<const D: usize>(problem: &Problem<D>, guesses: &mut [(String, Vec<f64>)]) {
    for (_, z) in guesses {
        *z = crate::model::guess::lift(problem, std::mem::take(z));
    }
}

/// One start after its `ensure_clearance` rounds, and whether the run's time budget
/// (`--max-seconds`) was spent by the time it ended.
#[derive(Debug, Clone)]
pub struct StartRun<const D: usize = DIM> {
    pub start: Start<D>,
    /// The budget ran out: a round was cut short by it or not begun, so no later start may count.
    pub timed_out: bool,
}

/// Runs start `index` of a plan from its guess `z` (`refine::refine_start`); `None` when the
/// budget was spent before it began. Start 0 always gets its first solve, so that a plan has a
/// trajectory to report. `obstacles` is the union of `problem.obstacles`.
pub fn run_start<const D: usize>(
    problem: &Problem<D>,
    obstacles: &Union<D>,
    index: usize,
    guess: &(String, Vec<f64>),
    request: &SolveRequest<'_>,
) -> Result<Option<StartRun<D>>, PlanError>
where
    Dim<D>: Geometry<D>,
{
    let (description, z) = guess;
    let Some(start) = refine_start(problem, obstacles, description.clone(), z.clone(), request, index == 0)? else {
        return Ok(None);
    };
    // Only plan's budget counts: a max_cpu_time set in [solver.ipopt] that stops a solve while
    // the budget lasts is an ordinary failure of that start.
    let timed_out = start.refinement == RefinementStop::TimeLimit
        || (start.solution.outcome.status == SolveStatus::MaxCpuTime && request.out_of_time());
    Ok(Some(StartRun { start, timed_out }))
}

/// Who runs the starts of a plan: in this process one after another ([`InProcess`]), or elsewhere
/// (the CLI's worker processes for `--jobs`). The strategy decides what the starts are and which
/// wins; a runner only runs them, and must return what [`run_start`] returns for each.
pub trait StartRunner<const D: usize> {
    /// The runner's own failures (a worker process that dies), besides the strategy's.
    type Error: From<PlanError>;

    /// Runs `starts.guesses` in order: entry i is `run_start` of guess i, or `None` when it was
    /// not begun. A runner may stop early (the entries after the first `None`, stopped or timed
    /// out start are never used) and may run later starts before earlier ones have ended.
    fn run(
        &mut self,
        problem: &Problem<D>,
        obstacles: &Union<D>,
        starts: &Starts<D>,
        request: &SolveRequest<'_>,
    ) -> Result<Vec<Option<StartRun<D>>>, Self::Error>;
}

/// Whether no start after this one counts: it was not begun, or it was stopped or timed out.
pub fn is_last<const D: usize>(run: &Option<StartRun<D>>) -> bool {
    run.as_ref().is_none_or(|r| r.timed_out || r.start.solution.outcome.stopped)
}

/// The starts one after another in this process, stopping at the first stopped or timed-out one.
#[derive(Debug, Clone, Copy, Default)]
pub struct InProcess;

impl<const D: usize> StartRunner<D> for InProcess
where
    Dim<D>: Geometry<D>,
{
    type Error = PlanError;

    fn run(
        &mut self,
        problem: &Problem<D>,
        obstacles: &Union<D>,
        starts: &Starts<D>,
        request: &SolveRequest<'_>,
    ) -> Result<Vec<Option<StartRun<D>>>, PlanError> {
        let mut runs = Vec::with_capacity(starts.guesses.len());
        for (index, guess) in starts.guesses.iter().enumerate() {
            let run = run_start(problem, obstacles, index, guess, request)?;
            let last = is_last(&run);
            runs.push(run);
            if last {
                break;
            }
        }
        Ok(runs)
    }
}

/// Plans: every start of the configured strategy (with `ensure_clearance` rounds,
/// `refine::refine_start`; with `"global"` the seed guess then one start per route,
/// `Geometry::routes`, chosen by `select::choose_collision_free`),
/// then the best start (`select::choose`: converged; goal and margin
/// reached; margin reached; within a rank the cheapest by the configured J, ties to the earlier
/// start, so the seed guess wins when it is as good). With a deadline, no start or round begins
/// once it has passed (`timed_out`). The union of the obstacles is built once, here.
pub fn plan<const D: usize>(problem: &Problem<D>, request: &SolveRequest<'_>) -> Result<Plan<D>, PlanError>
where
    Dim<D>: Geometry<D>,
{
    plan_with(problem, request, &mut InProcess)
}

/// [`plan`] with the starts run by `runner`: the same plan whoever runs them, as long as every
/// start ends within the budget (the starts before the first stopped, timed-out or unbegun one
/// count, in order).
pub fn plan_with<const D: usize, R: StartRunner<D>>(
    problem: &Problem<D>,
    request: &SolveRequest<'_>,
    runner: &mut R,
) -> Result<Plan<D>, R::Error>
where
    Dim<D>: Geometry<D>,
{
    let obstacles = Union::new(&problem.obstacles);
    let plan_starts = starts_until(problem, request.deadline);
    let runs = runner.run(problem, &obstacles, &plan_starts, request)?;
    let mut starts = Vec::with_capacity(runs.len());
    // A route search the budget cut short is a timed-out run too.
    let mut timed_out = plan_starts.routes.as_ref().is_some_and(|r| r.cut_short);
    for run in runs {
        let Some(StartRun { start, timed_out: spent }) = run else {
            timed_out = true;
            break;
        };
        let stopped = start.solution.outcome.stopped;
        timed_out |= spent;
        starts.push(start);
        if stopped || timed_out {
            break;
        }
    }
    assert!(!starts.is_empty(), "start 0 always runs (run_start), and a runner returns it first");
    let routes = plan_starts.routes;
    let chosen = if routes.is_some() { choose_collision_free(&starts) } else { choose(&starts) };
    let solve_seconds = starts.iter().flat_map(|s| &s.rounds).map(|r| r.solve_seconds).sum();
    Ok(Plan { starts, chosen, solve_seconds, timed_out, routes })
}

/// The global front-end's routes for `problem` (`Geometry::routes`: obstacles grown by what the
/// path must keep clear, `model::free_space::route_margin`), the first of which becomes start
/// `first_start`; the search stops at `deadline`.
fn route_search<const D: usize>(
    problem: &Problem<D>,
    wanted: usize,
    first_start: usize,
    deadline: Option<Instant>,
) -> RouteSearch<D>
where
    Dim<D>: Geometry<D>,
{
    // The body's margin (plus `vehicle.radius`), the workspace's walls as boxes (`model::body`).
    let margin = problem.route_margin_for_body(route_margin(problem.ensure_clearance));
    let margin_from = if problem.ensure_clearance.is_some() { "penalty.ensure_clearance" } else { "default" };
    let (s, g) = (problem.start[0], problem.goal[0]);
    let mut found = <Dim<D> as Geometry<D>>::routes(&problem.route_boxes(), s, g, margin, wanted, deadline);
    found.routes.iter_mut().for_each(|r| r.sides.truncate(problem.obstacles.len()));
    RouteSearch {
        margin,
        margin_from,
        routes: found.routes,
        first_start,
        cut_short: found.cut_short,
        capped: found.capped,
    }
}
