//! Multi-start selection: which of the starts a plan returns.

use crate::strategy::result::Start;

/// Two converged starts whose costs differ by less than this (relative) reached the same local
/// optimum up to Ipopt's tolerance; the earlier start is kept, so the seed guess wins ties.
/// Distinct homotopy classes differ by percents.
pub const SAME_OPTIMUM_RELATIVE_COST: f64 = 1e-6;

/// Selection rank of a start: converged first, then converged with both the margin and the goal
/// reached, then with the margin reached; the cost decides within a rank.
fn rank(s: &Start) -> (bool, bool, bool) {
    (s.converged(), s.converged() && s.clear && s.goal_reached, s.converged() && s.clear)
}

/// The index of the best start by `rank` (converged; goal and margin reached; margin reached)
/// and, within a rank, the cheapest by the configured J (`Start::cost`); ties, and costs within
/// `SAME_OPTIMUM_RELATIVE_COST`, go to the earlier start. 0 for an empty list.
pub fn choose(starts: &[Start]) -> usize {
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
