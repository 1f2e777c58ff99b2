//! What the strategy returns: one solve (`Solution`), one `ensure_clearance` round (`Round`), one
//! start after its rounds (`Start`, with its clearance measured once) and the whole run (`Plan`).

use serde::Serialize;

use crate::model::cost::CostTerms;
use crate::model::dimension::Route;
use crate::model::kinematics::DIM;
use crate::model::trajectory::{ObstacleClearance, Trajectory};
use crate::solver::ipopt::SolveOutcome;
use crate::solver::status::SolveStatus;

/// The result of one solve: the final iterate (converged or not) and what Ipopt said about it.
#[derive(Debug, Clone)]
pub struct Solution {
    pub trajectory: Trajectory,
    pub outcome: SolveOutcome,
    /// J of the problem that was solved, at the final iterate.
    pub cost_terms: CostTerms,
}

/// How far one obstacle was grown for the penalty in a refinement round.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Inflation {
    /// Index into the configured obstacles.
    pub obstacle: usize,
    /// Metres added on every side.
    pub by: f64,
}

/// One solve of an `ensure_clearance` refinement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Round {
    pub round: usize,
    pub samples_per_step: usize,
    /// The largest amount any obstacle was grown by for the penalty in this round, m (0 in
    /// round 0; only obstacles whose margin was violated grow, see `inflated`).
    pub inflation: f64,
    /// Every obstacle grown in this round and by how much; the others kept their size.
    pub inflated: Vec<Inflation>,
    pub status: &'static str,
    pub iterations: u32,
    /// The objective of this round's (refined) problem.
    pub objective: f64,
    /// Exact continuous-path clearance to the configured obstacles, m.
    pub path_clearance: Option<f64>,
    pub solve_seconds: f64,
}

/// The start or the goal, in `RefinementStop::Unreachable`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Endpoint {
    Start,
    Goal,
}

/// Why a start's `ensure_clearance` refinement stopped (data for the summary; the strategy
/// prints nothing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "reason")]
pub enum RefinementStop {
    /// `penalty.ensure_clearance` is not set: one solve, nothing to refine.
    NotRequested,
    /// The exact path keeps the margin from every obstacle.
    MarginReached,
    /// The start or goal position is closer than the margin to an obstacle (inside it when
    /// `distance` < 0), so no path can keep the margin; refinement was not attempted.
    Unreachable { endpoint: Endpoint, obstacle: usize, distance: f64 },
    /// The last round did not converge (its status is the start's).
    NotConverged,
    /// SIGINT or SIGTERM ended the last round.
    Interrupted,
    /// The run's `--max-seconds` budget ran out before the margin was reached.
    TimeLimit,
    /// `MAX_CLEARANCE_ROUNDS` solves were made and the margin is still violated.
    RoundLimit,
}

/// One start of the strategy, after all its rounds.
#[derive(Debug, Clone)]
pub struct Start<const D: usize = DIM> {
    pub guess: String,
    pub solution: Solution,
    /// J of the configured problem at this start's final trajectory.
    pub cost: CostTerms,
    /// Per configured obstacle, the closest approach of the exact continuous path of this start's
    /// final trajectory (`Trajectory::path_clearance`), measured once: the summary reads it.
    pub obstacle_clearance: Vec<ObstacleClearance<D>>,
    /// The distance of the closest of `obstacle_clearance` (`ObstacleClearance::closest`); `None`
    /// without obstacles.
    pub path_clearance: Option<f64>,
    /// The smallest signed distance of a knot to the union of the obstacles
    /// (`Trajectory::knot_clearance`); `None` without obstacles.
    pub knot_clearance: Option<f64>,
    pub rounds: Vec<Round>,
    /// `ensure_clearance` reached (true without the option).
    pub clear: bool,
    /// The final trajectory reaches the goal (`Problem::goal_reached`: position within
    /// `goal.tolerance` and velocity within `goal.velocity_tolerance`).
    pub goal_reached: bool,
    /// Why the refinement stopped (`NotRequested` without `ensure_clearance`).
    pub refinement: RefinementStop,
}

impl<const D: usize> Start<D> {
    pub fn converged(&self) -> bool {
        self.solution.outcome.status.converged()
    }
    pub fn iterations(&self) -> u32 {
        self.rounds.iter().map(|r| r.iterations).sum()
    }
    /// Converged with the margin (if any) kept and the goal reached: what the user asked for.
    pub fn succeeded(&self) -> bool {
        self.converged() && self.clear && self.goal_reached
    }
}

/// Everything a run produced: every start, and which one was chosen.
#[derive(Debug, Clone)]
pub struct Plan<const D: usize = DIM> {
    pub starts: Vec<Start<D>>,
    pub chosen: usize,
    /// Wall time spent inside Ipopt, over every solve.
    pub solve_seconds: f64,
    /// The `--max-seconds` budget ran out: a solve was cut short (status `max_cpu_time`) or a
    /// round or start was not begun. The run is a timeout even if the chosen start converged.
    pub timed_out: bool,
    /// With `initial_guess.strategy = "global"`: what the front-end found.
    pub routes: Option<RouteSearch<D>>,
}

/// The global front-end's result: the margin the obstacles were grown by and the routes, route i
/// being start `first_start + i` (when that start was run: a spent budget stops the starts).
#[derive(Debug, Clone)]
pub struct RouteSearch<const D: usize = DIM> {
    pub margin: f64,
    /// `"penalty.ensure_clearance"` or `"default"` (`model::free_space::route_margin`).
    pub margin_from: &'static str,
    /// Empty when the grown free space does not connect start and goal (or `cut_short`).
    pub routes: Vec<Route<D>>,
    pub first_start: usize,
    /// The run's deadline (`--max-seconds`) stopped the search: `routes` are those found by then.
    pub cut_short: bool,
    /// The search stopped at its own limit of work with fewer routes than asked
    /// (`model::free_space::Found::capped`): `routes` are the shortest, at least one.
    pub capped: bool,
}

impl<const D: usize> Plan<D> {
    pub fn best(&self) -> &Start<D> {
        &self.starts[self.chosen]
    }

    /// The run's status: `MaxCpuTime` when the budget ran out, else the chosen start's.
    pub fn status(&self) -> SolveStatus {
        if self.timed_out { SolveStatus::MaxCpuTime } else { self.best().solution.outcome.status }
    }
}
