//! Multi-start selection: which of the starts a plan returns.

use crate::strategy::result::Start;

/// Two converged starts whose costs differ by less than this (relative) reached the same local
/// optimum up to Ipopt's tolerance; the earlier start is kept, so the seed guess wins ties.
/// Distinct homotopy classes differ by percents.
pub(crate) const SAME_OPTIMUM_RELATIVE_COST: f64 = 1e-6;

/// Selection rank of a start: converged first, then converged with both the margin and the goal
/// reached, then with the margin reached; the cost decides within a rank.
fn rank<const D: usize>(s: &Start<D>) -> (bool, bool, bool) {
    (s.converged(), s.converged() && s.clear && s.goal_reached, s.converged() && s.clear)
}

/// `rank` for `"global"`: the exact path must also be collision-free (path clearance ≥ 0) to
/// count as clear.
fn rank_collision_free<const D: usize>(s: &Start<D>) -> (bool, bool, bool) {
    let free = s.path_clearance.is_none_or(|d| d >= 0.0);
    (s.converged(), s.converged() && s.clear && free && s.goal_reached, s.converged() && s.clear && free)
}

/// The index of the best start by `rank` (converged; goal and margin reached; margin reached)
/// and, within a rank, the cheapest by the configured J (`Start::cost`); ties, and costs within
/// `SAME_OPTIMUM_RELATIVE_COST`, go to the earlier start. 0 for an empty list.
pub(crate) fn choose<const D: usize>(starts: &[Start<D>]) -> usize {
    choose_by(starts, rank)
}

/// `choose` with `rank_collision_free`: `"global"`'s winner is the cheapest converged start
/// whose exact path is clear of every obstacle (and keeps the margin and reaches the goal).
pub(crate) fn choose_collision_free<const D: usize>(starts: &[Start<D>]) -> usize {
    choose_by(starts, rank_collision_free)
}

fn choose_by<const D: usize>(starts: &[Start<D>], rank: fn(&Start<D>) -> (bool, bool, bool)) -> usize {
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
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::cost::CostTerms;
    use crate::model::trajectory::Trajectory;
    use crate::solver::ipopt::SolveOutcome;
    use crate::solver::status::SolveStatus;
    use crate::strategy::result::{RefinementStop, Solution};

    fn start(converged: bool, clear: bool, goal_reached: bool, cost: f64) -> Start {
        let status = if converged { SolveStatus::Optimal } else { SolveStatus::MaxIterations };
        let outcome = SolveOutcome { status, iterations: 1, objective: cost, solve_seconds: 0.0, stopped: false };
        let terms = CostTerms { control: cost, smoothness: 0.0, terminal: 0.0, obstacle: 0.0, time: 0.0 };
        Start {
            guess: String::new(),
            solution: Solution {
                trajectory: Trajectory { steps: 0, dt: 0.1, z: vec![0.0; 4], intervals: Vec::new() },
                outcome,
                cost_terms: terms,
            },
            cost: terms,
            obstacle_clearance: Vec::new(),
            path_clearance: None,
            knot_clearance: None,
            rounds: Vec::new(),
            clear,
            goal_reached,
            refinement: RefinementStop::NotRequested,
        }
    }

    #[test]
    fn rank_beats_cost_and_the_earlier_start_wins_a_tie() {
        // A cheaper start that did not converge, or missed the margin or the goal, loses.
        assert_eq!(choose(&[start(true, true, true, 10.0), start(false, true, true, 1.0)]), 0);
        assert_eq!(choose(&[start(false, true, true, 1.0), start(true, true, true, 10.0)]), 1);
        assert_eq!(choose(&[start(true, false, true, 1.0), start(true, true, true, 10.0)]), 1);
        assert_eq!(choose(&[start(true, true, false, 1.0), start(true, true, true, 10.0)]), 1);
        // Margin kept but goal missed still beats neither kept.
        assert_eq!(choose(&[start(true, false, false, 1.0), start(true, true, false, 10.0)]), 1);
        // Within a rank the cheapest wins; within SAME_OPTIMUM_RELATIVE_COST the earlier one.
        assert_eq!(
            choose(&[start(true, true, true, 10.0), start(true, true, true, 9.0), start(true, true, true, 9.5)]),
            1
        );
        assert_eq!(choose(&[start(true, true, true, 10.0), start(true, true, true, 10.0 * (1.0 - 0.5e-6))]), 0);
        assert_eq!(choose(&[start(true, true, true, 10.0), start(true, true, true, 10.0 * (1.0 - 2e-6))]), 1);
        // Among starts that all failed, the first is kept whatever the cost.
        assert_eq!(choose(&[start(false, false, false, 10.0), start(false, false, false, 1.0)]), 0);
        assert_eq!(choose::<2>(&[]), 0);
    }

    #[test]
    fn global_prefers_a_collision_free_path_to_a_cheaper_colliding_one() {
        let colliding = || {
            let mut s = start(true, true, true, 1.0);
            s.path_clearance = Some(-0.2);
            s
        };
        let mut free = start(true, true, true, 5.0);
        free.path_clearance = Some(0.0);
        assert_eq!(choose(&[colliding(), free.clone()]), 0, "multi-start keeps its rule");
        assert_eq!(choose_collision_free(&[colliding(), free.clone()]), 1);
        assert_eq!(choose_collision_free(&[free.clone(), colliding()]), 0);
        // Among clear ones the cheapest; without obstacles every path is free.
        let mut cheaper = start(true, true, true, 4.0);
        cheaper.path_clearance = None;
        assert_eq!(choose_collision_free(&[colliding(), free, cheaper]), 2);
    }

    /// Any depth inside counts, however small: a cheaper start whose exact path is 1e-9 m or
    /// 1 cm inside an obstacle loses to a dearer clear one (a tolerance of 5 cm on the sign of
    /// the path clearance would let both through; the 0.2 m case above would not see it).
    #[test]
    fn global_counts_a_path_barely_inside_an_obstacle_as_colliding() {
        for depth in [1e-9, 0.01] {
            let mut inside = start(true, true, true, 1.0);
            inside.path_clearance = Some(-depth);
            let mut free = start(true, true, true, 5.0);
            free.path_clearance = Some(0.0);
            assert_eq!(choose_collision_free(&[inside.clone(), free.clone()]), 1, "{depth} m inside won");
            assert_eq!(choose_collision_free(&[free, inside]), 0, "{depth} m inside won");
        }
    }
}
