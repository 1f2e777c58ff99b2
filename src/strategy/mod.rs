//! Strategies that turn a problem into a plan: the starts (seed guess, detours, warm start), the
//! `ensure_clearance` refinement, multi-start selection and the run budget. Never prints and
//! never reads the environment: everything it needs comes in a `SolveRequest`.
//!
//! `plan` is the entry point; `solve::solve_once` is a single solve without refinement or
//! further starts. The parts, lowest first: `result` (what a plan holds), `solve` (one solve:
//! formulation dispatch and the feasibility repair), `guesses` (multi-start detours), `refine`
//! (the `ensure_clearance` rounds of one start and why they stopped), `select` (which start wins).

pub(crate) mod guesses;
pub mod refine;
pub mod result;
pub(crate) mod select;
pub mod solve;

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use crate::model::clearance::Obstacles;
use crate::model::guess::bang_bang_guess;
use crate::model::problem::{OptionValue, Problem, Strategy};
use crate::solver::ipopt::IpoptError;
use crate::solver::status::SolveStatus;
use crate::strategy::guesses::detour_guesses;
use crate::strategy::refine::refine_start;
use crate::strategy::result::{Plan, RefinementStop};
use crate::strategy::select::choose;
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

/// Plans: every start of the configured strategy (with `ensure_clearance` rounds,
/// `refine::refine_start`), then the best start (`select::choose`: converged; goal and margin
/// reached; margin reached; within a rank the cheapest by the configured J, ties to the earlier
/// start, so the seed guess wins when it is as good). With a deadline, no start or round begins
/// once it has passed (`timed_out`). The union of the obstacles is built once, here.
pub fn plan(problem: &Problem, request: &SolveRequest<'_>) -> Result<Plan, PlanError> {
    let obstacles = Obstacles::new(&problem.obstacles);
    let first = match &problem.initial_trajectory {
        Some(z) => ("initial_guess.from_csv".to_string(), z.clone()),
        None => ("bang-bang (the seed guess)".to_string(), bang_bang_guess(problem)),
    };
    let mut guesses = vec![first];
    if problem.strategy == Strategy::MultiStart && !problem.obstacles.is_empty() {
        guesses.extend(detour_guesses(problem));
    }
    let mut starts = Vec::with_capacity(guesses.len());
    let mut timed_out = false;
    for (description, z) in guesses {
        // The first start always gets its first solve, so there is a trajectory to report.
        let start = refine_start(problem, &obstacles, description, z, request, starts.is_empty())?;
        let Some(start) = start else {
            timed_out = true;
            break;
        };
        let stopped = start.solution.outcome.stopped;
        // Only plan's budget counts: a max_cpu_time set in [solver.ipopt] that stops a solve
        // while the budget lasts is an ordinary failure of that start.
        timed_out |= start.refinement == RefinementStop::TimeLimit
            || (start.solution.outcome.status == SolveStatus::MaxCpuTime && request.out_of_time());
        starts.push(start);
        if stopped || timed_out {
            break;
        }
    }
    let chosen = choose(&starts);
    let solve_seconds = starts.iter().flat_map(|s| &s.rounds).map(|r| r.solve_seconds).sum();
    Ok(Plan { starts, chosen, solve_seconds, timed_out })
}
