//! The planner's library entry point: a validated `Problem` in, a solved `Trajectory` out.
//!
//! Beyond a single solve of the seed formulation this is where the two trust features live:
//! `ensure_clearance` (refine and re-solve until the exact continuous path keeps a margin) and
//! the `multi-start` strategy (solve from detour guesses around each obstacle and keep the
//! cheapest converged result).

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::model::clearance::{Rect, signed_distance};
use crate::model::cost::{CostTerms, cost_terms};
use crate::model::guess::bang_bang_guess;
use crate::model::problem::OptionValue;
use crate::model::problem::{Formulation, MAX_PENALTY_TERMS, MAX_SAMPLES_PER_STEP, Problem, Strategy};
use crate::model::trajectory::{ObstacleClearance, Trajectory, control_index, state_index, variable_count};
use crate::solver::ipopt::{IpoptError, SolveOutcome};
use crate::solver::options::{check_options_usable, ipopt_options};
use crate::solver::status::SolveStatus;
use crate::transcription::nlp::MultipleShooting;
use crate::transcription::single_shooting::SingleShooting;

/// Most solves one `ensure_clearance` run makes per start.
pub const MAX_CLEARANCE_ROUNDS: usize = 8;
/// Extra inflation added each refinement round beyond the measured shortfall, m.
pub const INFLATION_SLACK: f64 = 0.02;
/// Most obstacles combined in multi-start detours (2^4 = 16 side assignments).
pub const MAX_DETOUR_OBSTACLES: usize = 4;
/// Two converged starts whose costs differ by less than this (relative) reached the same local
/// optimum up to Ipopt's tolerance; the earlier start is kept, so the seed guess wins ties.
/// Distinct homotopy classes differ by percents.
pub const SAME_OPTIMUM_RELATIVE_COST: f64 = 1e-6;
/// How far outside an obstacle's extent a detour guess passes, m.
pub const DETOUR_MARGIN: f64 = 0.5;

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

/// The result of one solve: the final iterate (converged or not) and what Ipopt said about it.
#[derive(Debug, Clone)]
pub struct Solution {
    pub trajectory: Trajectory,
    pub outcome: SolveOutcome,
    /// J of the problem that was solved, at the final iterate.
    pub cost_terms: CostTerms,
}

/// Solves `problem` once from the starting point `z` (stage-major), with the configured
/// transcription. Single shooting uses only the controls of `z`; its states are rolled out.
pub fn solve_from(problem: &Problem, z: Vec<f64>, request: &SolveRequest<'_>) -> Result<Solution, IpoptError> {
    let options = ipopt_options(problem, request.verbose, request.extra_options, request.remaining());
    let (z, outcome) = match problem.formulation {
        Formulation::MultipleShooting => {
            let nlp = MultipleShooting::new(problem);
            let mut z = z;
            let outcome = crate::solver::solve(&nlp, &options, &mut z, request.stop, request.deadline)?;
            check_options_usable(problem, &outcome)?;
            if outcome.status.converged() {
                make_exactly_feasible(problem, &mut z);
            }
            (z, outcome)
        }
        Formulation::SingleShooting => {
            let nlp = SingleShooting::new(problem).map_err(|e| IpoptError::Refused(e.to_string()))?;
            let mut u = nlp.controls(&z);
            let outcome = crate::solver::solve(&nlp, &options, &mut u, request.stop, request.deadline)?;
            check_options_usable(problem, &outcome)?;
            (nlp.expand(&u), outcome)
        }
    };
    let trajectory = Trajectory { steps: problem.steps, dt: problem.dt, z };
    let cost_terms = cost_terms(problem, trajectory.stages());
    Ok(Solution { trajectory, outcome, cost_terms })
}

/// Re-rolls the states of a converged multiple-shooting solution from the start with its
/// (bound-clipped) controls, so the returned trajectory satisfies x_0 = start and
/// x_{k+1} = A x_k + B u_k to rounding and the bounds exactly.
///
/// Ipopt relaxes bounds by `bound_relax_factor` (1e-8) while iterating and clips the final
/// controls back onto them, which leaves the states of a control on its bound inconsistent with
/// the dynamics by up to ~1e-8; the rollout moves the states by that much and no more.
fn make_exactly_feasible(problem: &Problem, z: &mut [f64]) {
    let dynamics = crate::model::dynamics::Dynamics::new(problem.dt);
    z[state_index(0)..state_index(0) + 4].copy_from_slice(&problem.start);
    for k in 0..problem.steps {
        let (i, j) = (state_index(k), control_index(k));
        let x = [z[i], z[i + 1], z[i + 2], z[i + 3]];
        let mut u = [z[j], z[j + 1]];
        for c in 0..2 {
            u[c] = u[c].clamp(-problem.max_accel[c], problem.max_accel[c]);
            z[j + c] = u[c];
        }
        let next = dynamics.step(&x, &u);
        z[state_index(k + 1)..state_index(k + 1) + 4].copy_from_slice(&next);
    }
}

/// Solves the seed formulation of `problem` once from its configured starting point.
pub fn solve(problem: &Problem, request: &SolveRequest<'_>) -> Result<Solution, IpoptError> {
    let z = problem.initial_trajectory.clone().unwrap_or_else(|| bang_bang_guess(problem));
    solve_from(problem, z, request)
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

/// Why a start's `ensure_clearance` refinement stopped (data for the summary; the planner prints
/// nothing).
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
pub struct Start {
    pub guess: String,
    pub solution: Solution,
    /// J of the configured problem at this start's final trajectory.
    pub cost: CostTerms,
    pub path_clearance: Option<f64>,
    pub rounds: Vec<Round>,
    /// `ensure_clearance` reached (true without the option).
    pub clear: bool,
    /// The final terminal position error is within `goal.tolerance`.
    pub goal_reached: bool,
    /// Why the refinement stopped (`NotRequested` without `ensure_clearance`).
    pub refinement: RefinementStop,
}

impl Start {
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
pub struct Plan {
    pub starts: Vec<Start>,
    pub chosen: usize,
    /// Wall time spent inside Ipopt, over every solve.
    pub solve_seconds: f64,
    /// The `--max-seconds` budget ran out: a solve was cut short (status `max_cpu_time`) or a
    /// round or start was not begun. The run is a timeout even if the chosen start converged.
    pub timed_out: bool,
}

impl Plan {
    pub fn best(&self) -> &Start {
        &self.starts[self.chosen]
    }

    /// The run's status: `MaxCpuTime` when the budget ran out, else the chosen start's.
    pub fn status(&self) -> SolveStatus {
        if self.timed_out { SolveStatus::MaxCpuTime } else { self.best().solution.outcome.status }
    }
}

fn grown(rect: &Rect, by: f64) -> Rect {
    Rect { min: [rect.min[0] - by, rect.min[1] - by], max: [rect.max[0] + by, rect.max[1] + by] }
}

/// The first obstacle (by index) that the start or goal position is closer than `margin` to:
/// then no path can keep the margin.
fn margin_unreachable(problem: &Problem, margin: f64) -> Option<RefinementStop> {
    for (endpoint, x) in [(Endpoint::Start, &problem.start), (Endpoint::Goal, &problem.goal)] {
        for (obstacle, r) in problem.obstacles.iter().enumerate() {
            let distance = signed_distance([x[0], x[1]], r);
            if distance < margin {
                return Some(RefinementStop::Unreachable { endpoint, obstacle, distance });
            }
        }
    }
    None
}

/// The largest S ≤ `wanted` that keeps steps × obstacles × S within `MAX_PENALTY_TERMS` (and at
/// least the current S, which validation already allowed).
fn samples_within_limit(problem: &Problem, current: usize, wanted: usize) -> usize {
    let per_sample = problem.steps.saturating_mul(problem.obstacles.len()).max(1);
    wanted.min(MAX_SAMPLES_PER_STEP).min(MAX_PENALTY_TERMS / per_sample).max(current)
}

/// The next round's per-obstacle inflation from this round's exact clearances `clearance[i]`
/// (to the configured obstacles) and the inflation `current[i]` that produced them:
/// - an obstacle the path keeps the margin from keeps its inflation;
/// - a violated one grows, in the first refinement to the margin itself, later by its own
///   shortfall `margin − d_i` plus `INFLATION_SLACK` (the path settles about as deep into the
///   penalised rectangle as before, so that is what brings it out to the margin), but by at most
///   `margin + INFLATION_SLACK` per round: a path inside the obstacle (d_i < 0) is in the wrong
///   basin, which growing the rectangle by its depth does not fix, while it closes gaps;
/// - no rectangle grows so far that it contains the start or the goal position (the distance
///   from either to the obstacle caps its inflation), which would trade the goal for the margin.
pub fn next_inflation(problem: &Problem, margin: f64, first: bool, current: &[f64], clearance: &[f64]) -> Vec<f64> {
    problem
        .obstacles
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let d = clearance[i];
            if d >= margin {
                return current[i];
            }
            let step = (margin - d + INFLATION_SLACK).min(margin + INFLATION_SLACK);
            let wanted = if first { margin.max(current[i]) } else { current[i] + step };
            let room = [&problem.start, &problem.goal]
                .iter()
                .map(|x| signed_distance([x[0], x[1]], r))
                .fold(f64::INFINITY, f64::min);
            wanted.min(room.max(current[i]))
        })
        .collect()
}

/// Solves from `z`, then, with `ensure_clearance = margin`, refines while the exact path is
/// closer than the margin to some obstacle, warm-starting each round from the previous
/// trajectory: round 1 samples the penalty between knots (S = max(4, 2S)); each later round
/// doubles S (up to `MAX_SAMPLES_PER_STEP` and within `MAX_PENALTY_TERMS`); only the obstacles
/// whose margin is violated grow (`next_inflation`). Stops when the margin is reached, at once
/// when it is provably unreachable (start or goal within the margin of an obstacle), when a round
/// does not converge, on a signal, when the time budget is spent, or after
/// `MAX_CLEARANCE_ROUNDS` solves. `None` when the budget was spent before the first solve
/// (unless `always` asks for that one solve anyway: it then ends at once as `max_cpu_time`).
fn solve_start(
    problem: &Problem,
    guess: String,
    z: Vec<f64>,
    request: &SolveRequest<'_>,
    always: bool,
) -> Result<Option<Start>, IpoptError> {
    if !always && request.out_of_time() {
        return Ok(None);
    }
    let mut refined = problem.clone();
    let mut growth = vec![0.0; problem.obstacles.len()];
    let mut z = z;
    let mut rounds = Vec::new();
    loop {
        let solution = solve_from(&refined, z, request)?;
        let per_obstacle = solution.trajectory.path_clearance(&problem.obstacles);
        let clearance = ObstacleClearance::closest(&per_obstacle).map(|c| c.distance);
        let inflated: Vec<Inflation> = growth
            .iter()
            .enumerate()
            .filter(|&(_, &by)| by > 0.0)
            .map(|(obstacle, &by)| Inflation { obstacle, by })
            .collect();
        rounds.push(Round {
            round: rounds.len(),
            samples_per_step: refined.samples_per_step,
            inflation: growth.iter().copied().fold(0.0, f64::max),
            inflated,
            status: solution.outcome.status.name(),
            iterations: solution.outcome.iterations,
            objective: solution.cost_terms.total(),
            path_clearance: clearance,
            solve_seconds: solution.outcome.solve_seconds,
        });
        let status = solution.outcome.status;
        let stop = match (problem.ensure_clearance, clearance) {
            (None, _) => Some(RefinementStop::NotRequested),
            // No obstacles: every path keeps any margin.
            (Some(_), None) => Some(RefinementStop::MarginReached),
            (Some(margin), Some(d)) if d >= margin => Some(RefinementStop::MarginReached),
            _ if solution.outcome.stopped => Some(RefinementStop::Interrupted),
            _ if status == SolveStatus::MaxCpuTime && request.deadline.is_some() => Some(RefinementStop::TimeLimit),
            _ if !status.converged() => Some(RefinementStop::NotConverged),
            (Some(margin), _) if margin_unreachable(problem, margin).is_some() => margin_unreachable(problem, margin),
            _ if rounds.len() >= MAX_CLEARANCE_ROUNDS => Some(RefinementStop::RoundLimit),
            _ if request.out_of_time() => Some(RefinementStop::TimeLimit),
            _ => None,
        };
        if let Some(refinement) = stop {
            let clear = matches!(refinement, RefinementStop::NotRequested | RefinementStop::MarginReached);
            let cost = cost_terms(problem, solution.trajectory.stages());
            let goal_reached = solution.trajectory.terminal_position_error(&problem.goal) <= problem.goal_tolerance;
            return Ok(Some(Start {
                guess,
                solution,
                cost,
                path_clearance: clearance,
                rounds,
                clear,
                goal_reached,
                refinement,
            }));
        }
        let margin = problem.ensure_clearance.unwrap_or(0.0);
        let distances: Vec<f64> = per_obstacle.iter().map(|c| c.distance).collect();
        growth = next_inflation(problem, margin, rounds.len() == 1, &growth, &distances);
        let wanted = (refined.samples_per_step * 2).max(4);
        refined.samples_per_step = samples_within_limit(problem, refined.samples_per_step, wanted);
        refined.obstacles = problem.obstacles.iter().zip(&growth).map(|(r, &by)| grown(r, by)).collect();
        z = solution.trajectory.z;
    }
}

/// A starting trajectory that follows the polyline start → waypoints → goal at constant speed.
fn polyline_guess(problem: &Problem, waypoints: &[[f64; 2]]) -> Vec<f64> {
    let n = problem.steps;
    let mut points = vec![[problem.start[0], problem.start[1]]];
    points.extend_from_slice(waypoints);
    points.push([problem.goal[0], problem.goal[1]]);
    let lengths: Vec<f64> = points.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).collect();
    let total: f64 = lengths.iter().sum();
    let at = |s: f64| -> [f64; 2] {
        let mut s = s;
        for (i, &l) in lengths.iter().enumerate() {
            if s <= l || i + 1 == lengths.len() {
                let f = if l > 0.0 { (s / l).clamp(0.0, 1.0) } else { 0.0 };
                return [
                    points[i][0] + f * (points[i + 1][0] - points[i][0]),
                    points[i][1] + f * (points[i + 1][1] - points[i][1]),
                ];
            }
            s -= l;
        }
        points[points.len() - 1]
    };
    let positions: Vec<[f64; 2]> = (0..=n).map(|k| at(total * k as f64 / n as f64)).collect();
    let mut z = vec![0.0; variable_count(n)];
    let velocity = |k: usize| -> [f64; 2] {
        if k == 0 || k == n {
            return [0.0; 2];
        }
        let (a, b) = (positions[k - 1], positions[k + 1]);
        [(b[0] - a[0]) / (2.0 * problem.dt), (b[1] - a[1]) / (2.0 * problem.dt)]
    };
    for (k, p) in positions.iter().enumerate() {
        let i = state_index(k);
        let v = velocity(k);
        z[i] = p[0];
        z[i + 1] = p[1];
        z[i + 2] = v[0];
        z[i + 3] = v[1];
        if k < n {
            let next = velocity(k + 1);
            let j = control_index(k);
            for c in 0..2 {
                let a = problem.max_accel[c];
                z[j + c] = ((next[c] - v[c]) / problem.dt).clamp(-a, a);
            }
        }
    }
    z
}

/// The multi-start guesses after the seed's: for the (up to `MAX_DETOUR_OBSTACLES`) obstacles
/// nearest the straight line from start to goal, every assignment of a side (left or right of
/// that line, looking from start to goal) to each, as a polyline through a waypoint
/// `DETOUR_MARGIN` beyond the obstacle's extent on that side. Deterministic: obstacles are ranked
/// by distance, then index, and taken in order along the line; the assignments are enumerated
/// with each obstacle's *near* side (the smaller sideways offset) first, ties left first.
///
/// Only differences from the start enter, and "near" does not depend on handedness, so the list
/// is invariant under translation and transforms with a mirrored axis: mirroring maps each guess
/// to the mirror image of the guess at the same position, with "left" and "right" swapped (they
/// swap geometrically too). Only for an obstacle centred on the line (both sides equally near)
/// can the order of a pair of guesses differ between a problem and its mirror image.
pub fn detour_guesses(problem: &Problem) -> Vec<(String, Vec<f64>)> {
    let s = [problem.start[0], problem.start[1]];
    let g = [problem.goal[0], problem.goal[1]];
    let length = (g[0] - s[0]).hypot(g[1] - s[1]);
    let d = if length > 0.0 { [(g[0] - s[0]) / length, (g[1] - s[1]) / length] } else { [1.0, 0.0] };
    let left = [-d[1], d[0]];
    let along = |p: [f64; 2]| (p[0] - s[0]) * d[0] + (p[1] - s[1]) * d[1];
    let across = |p: [f64; 2]| (p[0] - s[0]) * left[0] + (p[1] - s[1]) * left[1];

    // Rank obstacles by how close the straight segment passes to them.
    let straight =
        crate::model::clearance::Segment { p0: s, v0: [g[0] - s[0], g[1] - s[1]], accel: [0.0; 2], duration: 1.0 };
    let mut ranked: Vec<(f64, usize)> = problem
        .obstacles
        .iter()
        .enumerate()
        .map(|(i, r)| (crate::model::clearance::segment_clearance(&straight, r).distance, i))
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    ranked.truncate(MAX_DETOUR_OBSTACLES);
    let mut chosen: Vec<usize> = ranked.iter().map(|&(_, i)| i).collect();
    let centre = |r: &Rect| [(r.min[0] + r.max[0]) / 2.0, (r.min[1] + r.max[1]) / 2.0];
    chosen.sort_by(|&a, &b| {
        along(centre(&problem.obstacles[a])).total_cmp(&along(centre(&problem.obstacles[b]))).then(a.cmp(&b))
    });

    // Per chosen obstacle: (waypoint along the line, left offset, right offset, near side first).
    let sides: Vec<(usize, f64, f64, f64, bool)> = chosen
        .iter()
        .map(|&o| {
            let r = &problem.obstacles[o];
            let corners = [r.min, [r.max[0], r.min[1]], r.max, [r.min[0], r.max[1]]];
            let left_offset = corners.iter().map(|&c| across(c)).fold(f64::NEG_INFINITY, f64::max) + DETOUR_MARGIN;
            let right_offset = corners.iter().map(|&c| across(c)).fold(f64::INFINITY, f64::min) - DETOUR_MARGIN;
            let left_first = left_offset.abs() <= right_offset.abs();
            (o, along(centre(r)), left_offset, right_offset, left_first)
        })
        .collect();

    let mut guesses = Vec::new();
    for mask in 0..(1usize << sides.len()) {
        let mut waypoints = Vec::new();
        let mut description = Vec::new();
        for (bit, &(o, a, left_offset, right_offset, left_first)) in sides.iter().enumerate() {
            let near = mask & (1 << bit) == 0;
            let go_left = near == left_first;
            let offset = if go_left { left_offset } else { right_offset };
            waypoints.push([s[0] + a * d[0] + offset * left[0], s[1] + a * d[1] + offset * left[1]]);
            description.push(format!("obstacle {o} {}", if go_left { "left" } else { "right" }));
        }
        guesses.push((format!("detour: {}", description.join(", ")), polyline_guess(problem, &waypoints)));
    }
    guesses
}

/// Selection rank of a start: converged first, then converged with both the margin and the goal
/// reached, then with the margin reached; the cost decides within a rank.
fn rank(s: &Start) -> (bool, bool, bool) {
    (s.converged(), s.converged() && s.clear && s.goal_reached, s.converged() && s.clear)
}

/// Plans: every start of the configured strategy (with `ensure_clearance` rounds), then the
/// best start by `rank` (converged; goal and margin reached; margin reached) and, within a rank,
/// the cheapest by the configured J; ties go to the earlier start, so the seed guess wins when it
/// is as good. With a deadline, no start or round begins once it has passed (`timed_out`).
pub fn plan(problem: &Problem, request: &SolveRequest<'_>) -> Result<Plan, IpoptError> {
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
        let start = solve_start(problem, description, z, request, starts.is_empty())?;
        let Some(start) = start else {
            timed_out = true;
            break;
        };
        let stopped = start.solution.outcome.stopped;
        // Only plan's budget counts: a max_cpu_time set in [solver.ipopt] is an ordinary failure.
        timed_out |= request.deadline.is_some()
            && (start.refinement == RefinementStop::TimeLimit
                || start.solution.outcome.status == SolveStatus::MaxCpuTime);
        starts.push(start);
        if stopped || timed_out {
            break;
        }
    }
    let mut chosen = 0;
    for (i, s) in starts.iter().enumerate().skip(1) {
        let best = &starts[chosen];
        let better = match (rank(s), rank(best)) {
            (a, b) if a != b => a > b,
            _ => s.converged() && s.cost.total() < best.cost.total() * (1.0 - SAME_OPTIMUM_RELATIVE_COST),
        };
        if better {
            chosen = i;
        }
    }
    let solve_seconds = starts.iter().flat_map(|s| &s.rounds).map(|r| r.solve_seconds).sum();
    Ok(Plan { starts, chosen, solve_seconds, timed_out })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The problem seen through x ↦ m ⊙ x + offset (m_i = ±1).
    fn transformed(p: &Problem, m: [f64; 2], offset: [f64; 2]) -> Problem {
        let point = |x: f64, i: usize| m[i] * x + offset[i];
        let state = |x: &[f64; 4]| [point(x[0], 0), point(x[1], 1), m[0] * x[2], m[1] * x[3]];
        let mut q = p.clone();
        q.start = state(&p.start);
        q.goal = state(&p.goal);
        q.obstacles = p
            .obstacles
            .iter()
            .map(|r| {
                let (a, b) = ([point(r.min[0], 0), point(r.min[1], 1)], [point(r.max[0], 0), point(r.max[1], 1)]);
                Rect { min: [a[0].min(b[0]), a[1].min(b[1])], max: [a[0].max(b[0]), a[1].max(b[1])] }
            })
            .collect();
        q
    }

    /// A stage-major z mapped through the same transform, entry by entry.
    fn transform_z(z: &[f64], n: usize, m: [f64; 2], offset: [f64; 2]) -> Vec<f64> {
        let mut out = z.to_vec();
        for k in 0..=n {
            let i = state_index(k);
            for c in 0..2 {
                out[i + c] = m[c] * z[i + c] + offset[c];
                out[i + 2 + c] = m[c] * z[i + 2 + c];
            }
            if k < n {
                let j = control_index(k);
                for c in 0..2 {
                    out[j + c] = m[c] * z[j + c];
                }
            }
        }
        out
    }

    fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
        assert_eq!(a.len(), b.len(), "{what}");
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= tol * (1.0 + x.abs()), "{what}: entry {i}: {x} vs {y}");
        }
    }

    #[test]
    fn bang_bang_guess_on_the_seed_is_x_zero_and_plus_then_minus_accel() {
        let p = Problem::seed();
        let z = bang_bang_guess(&p);
        for k in 0..=p.steps {
            assert_eq!(&z[state_index(k)..state_index(k) + 4], &[0.0; 4], "x_{k}");
        }
        for k in 0..p.steps {
            let want = if k < 10 { [1.5, 1.5] } else { [-1.5, -1.5] };
            assert_eq!(&z[control_index(k)..control_index(k) + 2], &want, "u_{k}");
        }
    }

    #[test]
    fn bang_bang_guess_is_invariant_under_translation_and_mirroring() {
        let mut p = Problem::seed();
        p.start = [1.0, -2.0, 0.5, -0.25];
        for (m, offset) in [
            ([1.0, 1.0], [100.0, -37.5]),
            ([-1.0, 1.0], [0.0, 0.0]),
            ([1.0, -1.0], [3.0, 4.0]),
            ([-1.0, -1.0], [-7.0, 2.0]),
        ] {
            let q = transformed(&p, m, offset);
            let want = transform_z(&bang_bang_guess(&p), p.steps, m, offset);
            assert_close(&bang_bang_guess(&q), &want, 1e-12, &format!("m = {m:?}, offset = {offset:?}"));
        }
        // Every state of the guess is the start state (velocity included).
        let z = bang_bang_guess(&p);
        assert_eq!(&z[state_index(p.steps)..state_index(p.steps) + 4], &p.start);
    }

    #[test]
    fn detour_guesses_transform_with_the_problem_and_swap_sides_when_mirrored() {
        let mut p = Problem::seed();
        p.obstacles.push(Rect { min: [6.5, 6.0], max: [8.0, 7.5] });
        p.obstacles.push(Rect { min: [1.0, 2.0], max: [2.0, 2.6] });
        let original = detour_guesses(&p);
        assert_eq!(original.len(), 8);
        let swap = |name: &str| name.replace("left", "L").replace("right", "left").replace('L', "right");
        for (m, offset) in [([1.0, 1.0], [100.0, -37.5]), ([-1.0, 1.0], [0.0, 0.0]), ([1.0, -1.0], [-20.0, 5.0])] {
            let q = transformed(&p, m, offset);
            let moved = detour_guesses(&q);
            let mirrored = m[0] * m[1] < 0.0;
            for (i, ((name, z), (moved_name, moved_z))) in original.iter().zip(&moved).enumerate() {
                let want_name = if mirrored { swap(name) } else { name.clone() };
                assert_eq!(moved_name, &want_name, "guess {i}, m = {m:?}");
                assert_close(moved_z, &transform_z(z, p.steps, m, offset), 1e-9, &format!("guess {i}, m = {m:?}"));
            }
        }
    }

    #[test]
    fn next_inflation_grows_only_violated_obstacles_by_their_shortfall() {
        let mut p = Problem::seed();
        p.start = [0.0, 0.0, 0.0, 0.0];
        p.goal = [20.0, 0.0, 0.0, 0.0];
        p.obstacles = vec![
            Rect { min: [0.0, 3.0], max: [20.0, 4.0] }, // 0: a wall 3 m from start and goal
            Rect { min: [5.0, -3.0], max: [6.0, 1.0] }, // 1: a post 5 m from the start
            Rect { min: [10.0, 0.5], max: [11.0, 2.0] }, // 2
            Rect { min: [19.0, 0.3], max: [21.0, 1.0] }, // 3: 0.3 m from the goal
        ];
        let margin = 0.1;
        // Round 1: violated obstacles are grown by the margin, the clear wall is not.
        let first = next_inflation(&p, margin, true, &[0.0; 4], &[3.0, -0.5, 0.04, 0.05]);
        assert_eq!(first, vec![0.0, 0.1, 0.1, 0.1]);
        // Later: by the shortfall plus the slack, at most margin + slack per round, never past
        // the start or goal; a now-clear obstacle keeps its inflation.
        let later = next_inflation(&p, margin, false, &first, &[2.9, -0.5, 0.04, 0.12]);
        let want = [0.0, 0.1 + 0.1 + INFLATION_SLACK, 0.1 + (0.1 - 0.04) + INFLATION_SLACK, 0.1];
        assert_close(&later, &want, 1e-12, "second refinement");
        let capped = next_inflation(&p, margin, false, &[0.0, 0.0, 0.0, 0.25], &[3.0, 1.0, 1.0, -0.2]);
        assert_close(&capped, &[0.0, 0.0, 0.0, 0.3], 1e-12, "capped at the goal's distance 0.3 m");
    }

    #[test]
    fn samples_stay_within_the_penalty_term_limit() {
        let mut p = Problem::seed();
        p.steps = 2000;
        p.obstacles = vec![Rect { min: [0.0, 0.0], max: [1.0, 1.0] }; 100];
        // 2000 × 100 × S ≤ 10^7 allows S = 50, not 64.
        assert_eq!(samples_within_limit(&p, 32, 64), 50);
        assert!(p.steps * p.obstacles.len() * samples_within_limit(&p, 32, 64) <= MAX_PENALTY_TERMS);
        assert_eq!(samples_within_limit(&p, 8, 16), 16);
        p.steps = 20;
        assert_eq!(samples_within_limit(&p, 32, 64), MAX_SAMPLES_PER_STEP);
    }

    #[test]
    fn margin_is_unreachable_when_the_start_or_goal_is_within_it() {
        let mut p = Problem::seed();
        assert_eq!(margin_unreachable(&p, 0.5), None);
        p.goal = [5.0, 5.75, 0.0, 0.0]; // 0.25 m above the block's top edge y = 5.5
        match margin_unreachable(&p, 0.5) {
            Some(RefinementStop::Unreachable { endpoint: Endpoint::Goal, obstacle: 0, distance }) => {
                assert_eq!(distance, 0.25)
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(margin_unreachable(&p, 0.25), None, "exactly at the margin is reachable");
    }
}
