//! What the run was asked to meet and what the user must hear about the result: the requirement
//! list from the flags and the config, the findings (collisions of the exact path, a missed
//! goal) and the message for each requirement that did not hold. Pure: no printing.

use plan::human::{exact, fixed};
use plan::io::summary::Summary;
use plan::model::problem::Problem;
use plan::model::requirement::{Bound, Requirement};

use crate::cli::args::Cli;

/// Every requirement the run was asked to meet, from the flags and the config.
pub(crate) fn requirements(cli: &Cli, problem: &Problem, summary: &Summary) -> Vec<Requirement> {
    let mut out = Vec::new();
    let clearance = match (cli.require_clearance, cli.strict) {
        (Some(margin), strict) => Some((if strict { margin.max(0.0) } else { margin }, "--require-clearance")),
        (None, true) => Some((0.0, "--strict")),
        (None, false) => None,
    };
    if let Some((threshold, asked_by)) = clearance {
        out.push(Requirement {
            name: "clearance",
            asked_by,
            threshold,
            measured: summary.path_clearance,
            bound: Bound::AtLeast,
            unit: "m",
        });
    }
    if let Some(margin) = problem.ensure_clearance {
        out.push(Requirement {
            name: "ensure_clearance",
            asked_by: "penalty.ensure_clearance",
            threshold: margin,
            measured: summary.path_clearance,
            bound: Bound::AtLeast,
            unit: "m",
        });
    }
    // ensure_clearance buys clearance with cost; a result that gave up the goal for it is not a
    // success, so it implies the goal requirement.
    let goal_asked_by = if cli.require_goal {
        Some("--require-goal")
    } else if cli.strict {
        Some("--strict")
    } else {
        problem.ensure_clearance.map(|_| "penalty.ensure_clearance")
    };
    if let Some(asked_by) = goal_asked_by {
        out.push(Requirement {
            name: "goal",
            asked_by,
            threshold: problem.goal_tolerance,
            measured: summary.terminal_position_error,
            bound: Bound::AtMost,
            unit: "m",
        });
        out.push(Requirement {
            name: "goal_velocity",
            asked_by,
            threshold: problem.goal_velocity_tolerance,
            measured: summary.terminal_velocity_error,
            bound: Bound::AtMost,
            unit: "m/s",
        });
    }
    out
}

/// Something about the result the user must hear even when the run succeeds: a collision of the
/// exact path, a missed goal not covered by a failed requirement (whose own error says it).
/// Printed as a warning and listed in the summary's `warnings`.
pub(crate) struct Finding {
    pub(crate) text: String,
}

/// Most penetrated obstacles named one by one; the rest are counted.
const MAX_NAMED_PENETRATIONS: usize = 5;

pub(crate) fn findings(summary: &Summary, requirements: &[Requirement]) -> Vec<Finding> {
    let covered = |name: &str| requirements.iter().any(|r| r.name == name && !r.held());
    let mut out = Vec::new();
    let inside = summary.penetrations();
    for c in inside.iter().take(MAX_NAMED_PENETRATIONS) {
        out.push(Finding {
            text: format!(
                "the exact path enters obstacle {} by {} m (segment {}, t = {:.3} s, at ({}, {})); it collides",
                c.obstacle,
                fixed(-c.distance, 4),
                c.segment,
                c.time,
                fixed(c.position[0], 4),
                fixed(c.position[1], 4)
            ),
        });
    }
    if inside.len() > MAX_NAMED_PENETRATIONS {
        out.push(Finding {
            text: format!(
                "the exact path enters {} more obstacles (see obstacle_clearance in the summary)",
                inside.len() - MAX_NAMED_PENETRATIONS
            ),
        });
    }
    if summary.converged && !summary.goal_reached && !covered("goal") && !covered("goal_velocity") {
        out.push(Finding { text: goal_missed_message(summary) });
    }
    out
}

/// The stderr line for a requirement that did not hold.
pub(crate) fn requirement_failure(r: &Requirement, summary: &Summary) -> String {
    match r.name {
        "clearance" | "ensure_clearance" => {
            let worst = summary.obstacle_clearance.iter().min_by(|a, b| a.distance.total_cmp(&b.distance));
            let at = worst.map_or(String::new(), |c| format!(" (obstacle {}, t = {:.3} s)", c.obstacle, c.time));
            let how = if r.measured < 0.0 {
                format!("enters an obstacle by {} m", fixed(-r.measured, 4))
            } else {
                format!("comes within {} m of an obstacle", fixed(r.measured, 4))
            };
            if r.name == "ensure_clearance" {
                format!(
                    "{} = {} m not reached after {} rounds: the exact path {how}{at}",
                    r.asked_by,
                    r.threshold,
                    summary.rounds.len()
                )
            } else {
                format!("{}: the exact path {how}{at}; required clearance >= {} m", r.asked_by, r.threshold)
            }
        }
        "goal_velocity" => format!(
            "{}: the goal velocity was missed by {} m/s (goal.velocity_tolerance = {} m/s)",
            r.asked_by,
            fixed(r.measured, 6),
            exact(r.threshold)
        ),
        _ => format!(
            "{}: the goal was missed by {} m (goal.tolerance = {} m)",
            r.asked_by,
            fixed(r.measured, 6),
            exact(r.threshold)
        ),
    }
}

/// Which part of the goal a converged run missed (position, velocity or both), with the numbers.
fn goal_missed_message(s: &Summary) -> String {
    let position = (s.terminal_position_error > s.goal_tolerance).then(|| {
        format!("by {} m (goal.tolerance = {} m)", fixed(s.terminal_position_error, 6), exact(s.goal_tolerance))
    });
    let velocity = (s.terminal_velocity_error > s.goal_velocity_tolerance).then(|| {
        format!(
            "{} m/s (goal.velocity_tolerance = {} m/s)",
            fixed(s.terminal_velocity_error, 6),
            exact(s.goal_velocity_tolerance)
        )
    });
    let missed = match (position, velocity) {
        (Some(p), Some(v)) => format!("the goal was missed {p} and its velocity by {v}"),
        (Some(p), None) => format!("the goal was missed {p}"),
        (None, Some(v)) => format!("the goal velocity was missed by {v}"),
        (None, None) => "the goal was missed".to_string(),
    };
    format!("{missed}: the terminal cost is a penalty, so a goal out of reach still converges")
}
