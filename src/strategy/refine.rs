//! The `ensure_clearance` refinement of one start: solve, measure the exact path's clearance,
//! grow the violated obstacles and sample the penalty more finely, re-solve; and why it stopped.

use crate::model::dimension::{Dim, Geometry};
use crate::model::problem::{MAX_PENALTY_TERMS, MAX_SAMPLES_PER_STEP, Problem};
use crate::model::trajectory::ObstacleClearance;
use crate::model::union::Union;
use crate::solver::status::SolveStatus;
use crate::strategy::result::{Endpoint, Inflation, RefinementStop, Round, Start};
use crate::strategy::solve::solve_once_from;
use crate::strategy::{PlanError, SolveRequest};

/// Most solves one `ensure_clearance` run makes per start.
pub const MAX_CLEARANCE_ROUNDS: usize = 8;
/// Extra inflation added each refinement round beyond the measured shortfall, m.
pub(crate) const INFLATION_SLACK: f64 = 0.02;

/// The first obstacle (by index) that the start or goal position is closer than `margin` to,
/// measured as the path's clearance is (to the union: a point on a face two obstacles share is
/// inside both): then no path can keep the margin.
fn margin_unreachable<const D: usize>(
    problem: &Problem<D>,
    obstacles: &Union<D>,
    margin: f64,
) -> Option<RefinementStop> {
    for (endpoint, x) in [(Endpoint::Start, &problem.start), (Endpoint::Goal, &problem.goal)] {
        for obstacle in 0..problem.obstacles.len() {
            let distance = problem.body(obstacles.obstacle_distance(x[0], obstacle));
            if distance < margin {
                return Some(RefinementStop::Unreachable { endpoint, obstacle, distance });
            }
        }
    }
    None
}

/// The largest S ≤ `wanted` that keeps steps × obstacles × S within `MAX_PENALTY_TERMS` (and at
/// least the current S, which validation already allowed).
fn samples_within_limit<const D: usize>(problem: &Problem<D>, current: usize, wanted: usize) -> usize {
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
pub(crate) fn next_inflation<const D: usize>(
    problem: &Problem<D>,
    obstacles: &Union<D>,
    margin: f64,
    first: bool,
    current: &[f64],
    clearance: &[f64],
) -> Vec<f64> {
    problem
        .obstacles
        .iter()
        .enumerate()
        .map(|(i, _)| {
            let d = clearance[i];
            if d >= margin {
                return current[i];
            }
            let step = (margin - d + INFLATION_SLACK).min(margin + INFLATION_SLACK);
            let wanted = if first { margin.max(current[i]) } else { current[i] + step };
            let room = [&problem.start, &problem.goal]
                .iter()
                .map(|x| problem.body(obstacles.obstacle_distance(x[0], i)))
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
///
/// `obstacles` is the union of `problem.obstacles` (built once per plan): every round's exact
/// clearance is measured against it, and the final one is stored on the `Start`.
pub(crate) fn refine_start<const D: usize>(
    problem: &Problem<D>,
    obstacles: &Union<D>,
    guess: String,
    z: Vec<f64>,
    request: &SolveRequest<'_>,
    always: bool,
) -> Result<Option<Start<D>>, PlanError>
where
    Dim<D>: Geometry<D>,
{
    if !always && request.out_of_time() {
        return Ok(None);
    }
    let mut refined = problem.clone();
    let mut growth = vec![0.0; problem.obstacles.len()];
    let mut z = z;
    let mut rounds = Vec::new();
    // Known before any solve; reported in preference to what the rounds then do.
    let unreachable = problem.ensure_clearance.and_then(|margin| margin_unreachable(problem, obstacles, margin));
    loop {
        let solution = solve_once_from(&refined, z, request)?;
        // The obstacles within the report's reach (the margin's too): the others keep it.
        let mut per_obstacle = solution.trajectory.path_clearance_to::<D>(obstacles, problem.report_reach());
        // The body's clearances (`model::body`): the centre's minus `vehicle.radius`.
        per_obstacle.iter_mut().for_each(|c| c.distance = problem.body(c.distance));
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
            _ if status == SolveStatus::MaxCpuTime && request.out_of_time() => Some(RefinementStop::TimeLimit),
            _ if unreachable.is_some() => unreachable,
            _ if !status.converged() => Some(RefinementStop::NotConverged),
            _ if rounds.len() >= MAX_CLEARANCE_ROUNDS => Some(RefinementStop::RoundLimit),
            _ if request.out_of_time() => Some(RefinementStop::TimeLimit),
            _ => None,
        };
        if let Some(refinement) = stop {
            let clear = matches!(refinement, RefinementStop::NotRequested | RefinementStop::MarginReached);
            let cost = crate::model::free_time::trajectory_cost_terms(problem, &solution.trajectory);
            let t = &solution.trajectory;
            let goal_reached = problem.goal_reached(
                t.terminal_position_error::<D>(&problem.goal),
                t.terminal_velocity_error::<D>(&problem.goal),
            );
            let knot_clearance = solution.trajectory.knot_clearance_to::<D>(obstacles).map(|d| problem.body(d));
            return Ok(Some(Start {
                guess,
                solution,
                cost,
                obstacle_clearance: per_obstacle,
                path_clearance: clearance,
                knot_clearance,
                rounds,
                clear,
                goal_reached,
                refinement,
            }));
        }
        let margin = problem.ensure_clearance.unwrap_or(0.0);
        let mut distances = vec![f64::INFINITY; problem.obstacles.len()];
        for c in &per_obstacle {
            distances[c.obstacle] = c.distance;
        }
        growth = next_inflation(problem, obstacles, margin, rounds.len() == 1, &growth, &distances);
        let wanted = (refined.samples_per_step * 2).max(4);
        refined.samples_per_step = samples_within_limit(problem, refined.samples_per_step, wanted);
        refined.obstacles = problem.obstacles.iter().zip(&growth).map(|(r, &by)| r.grown(by)).collect();
        z = solution.trajectory.z;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::clearance::{Obstacles, Rect};
    use crate::model::guess::tests::assert_close;

    #[test]
    fn next_inflation_grows_only_violated_obstacles_by_their_shortfall() {
        let mut p = Problem::seed();
        p.start = [[0.0, 0.0], [0.0, 0.0]].into();
        p.goal = [[20.0, 0.0], [0.0, 0.0]].into();
        p.obstacles = vec![
            Rect { min: [0.0, 3.0], max: [20.0, 4.0] }, // 0: a wall 3 m from start and goal
            Rect { min: [5.0, -3.0], max: [6.0, 1.0] }, // 1: a post 5 m from the start
            Rect { min: [10.0, 0.5], max: [11.0, 2.0] }, // 2
            Rect { min: [19.0, 0.3], max: [21.0, 1.0] }, // 3: 0.3 m from the goal
        ];
        let margin = 0.1;
        let union = Obstacles::new(&p.obstacles);
        // Round 1: violated obstacles are grown by the margin, the clear wall is not.
        let first = next_inflation(&p, &union, margin, true, &[0.0; 4], &[3.0, -0.5, 0.04, 0.05]);
        assert_eq!(first, vec![0.0, 0.1, 0.1, 0.1]);
        // Later: by the shortfall plus the slack, at most margin + slack per round, never past
        // the start or goal; a now-clear obstacle keeps its inflation.
        let later = next_inflation(&p, &union, margin, false, &first, &[2.9, -0.5, 0.04, 0.12]);
        let want = [0.0, 0.1 + 0.1 + INFLATION_SLACK, 0.1 + (0.1 - 0.04) + INFLATION_SLACK, 0.1];
        assert_close(&later, &want, 1e-12, "second refinement");
        let capped = next_inflation(&p, &union, margin, false, &[0.0, 0.0, 0.0, 0.25], &[3.0, 1.0, 1.0, -0.2]);
        assert_close(&capped, &[0.0, 0.0, 0.0, 0.3], 1e-12, "capped at the goal's distance 0.3 m");
    }

    #[test]
    fn samples_stay_within_the_penalty_term_limit() {
        let mut p = Problem::seed();
        p.steps = 100_000;
        p.obstacles = vec![Rect { min: [0.0, 0.0], max: [1.0, 1.0] }; 200];
        // 100 000 × 200 × S ≤ 10^9 allows S = 50, not 64.
        assert_eq!(samples_within_limit(&p, 32, 64), 50);
        assert!(p.steps * p.obstacles.len() * samples_within_limit(&p, 32, 64) <= MAX_PENALTY_TERMS);
        assert_eq!(samples_within_limit(&p, 8, 16), 16);
        p.steps = 20;
        assert_eq!(samples_within_limit(&p, 32, 64), MAX_SAMPLES_PER_STEP);
    }

    #[test]
    fn margin_is_unreachable_when_the_start_or_goal_is_within_it() {
        let mut p = Problem::seed();
        let union = Obstacles::new(&p.obstacles);
        assert_eq!(margin_unreachable(&p, &union, 0.5), None);
        p.goal = [[5.0, 5.75], [0.0, 0.0]].into(); // 0.25 m above the block's top edge y = 5.5
        match margin_unreachable(&p, &union, 0.5) {
            Some(RefinementStop::Unreachable { endpoint: Endpoint::Goal, obstacle: 0, distance }) => {
                assert_eq!(distance, 0.25)
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(margin_unreachable(&p, &union, 0.25), None, "exactly at the margin is reachable");
    }
}
