//! What the run was asked to meet and what the user must hear about the result: the requirement
//! list from the flags and the config, the findings (collisions of the exact path, a missed
//! goal) and the message for each requirement that did not hold. Pure: no printing.

use plan::human::{exact, fixed};
use plan::io::summary::{Summary, WAYPOINT_TOLERANCE};
use plan::model::limits::{LIMIT_TOLERANCE, LimitReport, LimitValue};
use plan::model::problem::Problem;
use plan::model::requirement::{Bound, Requirement};
use plan::strategy::result::{Endpoint, RefinementStop};

use crate::cli::args::Cli;

/// The requirement flags of a run (`plan sweep` has none: its points are judged as
/// `plan --config BASE --set …` would judge them).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Asks {
    pub(crate) require_clearance: Option<f64>,
    pub(crate) strict: bool,
    pub(crate) require_goal: bool,
}

impl Asks {
    pub(crate) fn of(cli: &Cli) -> Asks {
        Asks { require_clearance: cli.require_clearance, strict: cli.strict, require_goal: cli.require_goal }
    }

    /// The clearance the flags ask the exact path to keep, and the flag that asks: with
    /// `--strict` a negative `--require-clearance` margin is raised to 0, and then `--strict` asks.
    pub(crate) fn clearance(&self) -> Option<(f64, &'static str)> {
        match (self.require_clearance, self.strict) {
            (Some(margin), true) if margin < 0.0 => Some((0.0, "--strict")),
            (Some(margin), _) => Some((margin, "--require-clearance")),
            (None, true) => Some((0.0, "--strict")),
            (None, false) => None,
        }
    }

    /// The flag that asks for the goal to be reached, if one does.
    pub(crate) fn goal(&self) -> Option<&'static str> {
        if self.require_goal {
            Some("--require-goal")
        } else if self.strict {
            Some("--strict")
        } else {
            None
        }
    }
}

/// Every requirement the run was asked to meet, from the flags and the config.
pub(crate) fn requirements<const D: usize>(cli: Asks, problem: &Problem<D>, summary: &Summary<D>) -> Vec<Requirement> {
    let mut out = Vec::new();
    if let Some((threshold, asked_by)) = cli.clearance() {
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
    // "global" promises a route around the obstacles; where the grown free space has none, the
    // trajectory returned (the seed guess's) is no such route, which must not pass as a success.
    if let Some(routes) = &summary.routes {
        out.push(Requirement {
            name: "route",
            asked_by: "initial_guess.strategy",
            threshold: 1.0,
            measured: routes.len() as f64,
            bound: Bound::AtLeast,
            unit: "routes",
        });
    }
    // ensure_clearance buys clearance with cost; a result that gave up the goal for it is not a
    // success, so it implies the goal requirement.
    let goal_asked_by = cli.goal().or(problem.ensure_clearance.map(|_| "penalty.ensure_clearance"));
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
    // `[workspace]` too: a hard constraint of every run, so a body that leaves the room is no success.
    if let Some(distance) = summary.body.workspace_clearance {
        out.push(Requirement {
            name: "workspace",
            asked_by: "workspace",
            threshold: -plan::model::body::WORKSPACE_TOLERANCE,
            measured: distance,
            bound: Bound::AtLeast,
            unit: "m",
        });
    }
    // A configured hard limit is a requirement of every run: the transcription enforces it, and a
    // converged result that still exceeds it must not pass as a success.
    for r in summary.limits.0.iter().filter(|r| r.name != "max_accel") {
        out.push(Requirement {
            name: r.name,
            asked_by: limit_key(r.name),
            threshold: 1.0 + LIMIT_TOLERANCE,
            measured: r.fraction,
            bound: Bound::AtMost,
            unit: "fraction of the limit",
        });
    }
    out
}

/// The config key of a limit reported under `name`.
pub(crate) fn limit_key(name: &str) -> &'static str {
    match name {
        "max_velocity" => "limits.max_velocity",
        "max_speed" => "limits.max_speed",
        "max_accel_norm" => "limits.max_accel_norm",
        _ => "limits.max_accel",
    }
}

/// What the exact path reached against a limit, for messages: "2.0100 m/s at t = 1.250 s,
/// above the limit of 2 m/s (1.005 times it)".
pub(crate) fn limit_excess<const D: usize>(r: &LimitReport<D>) -> String {
    let show = |v: LimitValue<D>, f: &dyn Fn(f64) -> String| match v {
        LimitValue::Norm(x) => f(x),
        LimitValue::PerAxis(a) => format!("[{}] per axis", a.iter().map(|&x| f(x)).collect::<Vec<_>>().join(", ")),
    };
    format!(
        "the exact path reaches {} {} at t = {:.3} s, above the limit of {} {} ({} times it)",
        show(r.reached, &|x| fixed(x, 6)),
        r.unit,
        r.time,
        show(r.limit, &|x| exact(x)),
        r.unit,
        fixed(r.fraction, 6)
    )
}

/// Something about the result the user must hear even when the run succeeds: a collision of the
/// exact path, a missed goal not covered by a failed requirement (whose own error says it).
/// Printed as a warning and listed in the summary's `warnings`.
pub(crate) struct Finding {
    pub(crate) text: String,
}

/// Most penetrated obstacles named one by one; the rest are counted.
const MAX_NAMED_PENETRATIONS: usize = 5;

pub(crate) fn findings<const D: usize>(summary: &Summary<D>, requirements: &[Requirement]) -> Vec<Finding> {
    let covered = |name: &str| requirements.iter().any(|r| r.name == name && !r.held());
    let mut out = Vec::new();
    let inside = summary.penetrations();
    for c in inside.iter().take(MAX_NAMED_PENETRATIONS) {
        out.push(Finding {
            text: format!(
                "the exact path enters obstacle {} by {} m (segment {}, t = {:.3} s, at ({})); it collides",
                c.obstacle,
                fixed(-c.distance, 4),
                c.segment,
                c.time,
                c.position.iter().map(|&x| fixed(x, 4)).collect::<Vec<_>>().join(", ")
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
    // max_accel is a variable bound Ipopt keeps exactly; a converged result beyond it is a bug
    // to hear about, not a requirement (the other limits are requirements, see `requirements`).
    for r in summary.limits.0.iter().filter(|r| !r.held() && !covered(r.name)) {
        if summary.converged {
            out.push(Finding { text: format!("{}: {}", limit_key(r.name), limit_excess(r)) });
        }
    }
    // A waypoint is an equality constraint: a converged result that misses one is a bug to hear about.
    for (i, w) in summary.waypoints.iter().enumerate() {
        let speed = w.velocity_error.filter(|&e| e > WAYPOINT_TOLERANCE);
        if summary.converged && (w.error > WAYPOINT_TOLERANCE || speed.is_some()) {
            out.push(Finding {
                text: format!(
                    "waypoint {i} is missed at its knot {}: {} m from {:?}{}",
                    w.step,
                    fixed(w.error, 6),
                    w.position.to_vec(),
                    speed.map_or(String::new(), |e| format!(", {} m/s from its velocity", fixed(e, 6)))
                ),
            });
        }
    }
    if summary.converged && !summary.goal_reached && !covered("goal") && !covered("goal_velocity") {
        out.push(Finding { text: goal_missed_message(summary) });
    }
    out
}

/// Why the chosen start's margin could never be reached, when that is why refinement stopped.
fn unreachable_reason<const D: usize>(summary: &Summary<D>) -> String {
    let Some(start) = summary.starts.get(summary.chosen_start) else { return String::new() };
    match start.refinement_stop {
        RefinementStop::Unreachable { endpoint, obstacle, distance } => {
            let which = match endpoint {
                Endpoint::Start => "start.position",
                Endpoint::Goal => "goal.position",
            };
            let place = if distance < 0.0 {
                format!("is inside obstacle {obstacle} by {} m", fixed(-distance, 4))
            } else {
                format!("is only {} m from obstacle {obstacle}", fixed(distance, 4))
            };
            format!("; it cannot be reached: {which} {place}, closer than the margin, so no path keeps it")
        }
        _ => String::new(),
    }
}

/// The stderr line for a requirement that did not hold.
pub(crate) fn requirement_failure<const D: usize>(r: &Requirement, summary: &Summary<D>) -> String {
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
                let rounds = summary.rounds.len();
                format!(
                    "{} = {} m not reached after {rounds} round{}: the exact path {how}{at}{}",
                    r.asked_by,
                    r.threshold,
                    if rounds == 1 { "" } else { "s" },
                    unreachable_reason(summary)
                )
            } else {
                format!("{}: the exact path {how}{at}; required clearance >= {} m", r.asked_by, r.threshold)
            }
        }
        "max_velocity" | "max_speed" | "max_accel_norm" => match summary.limits.get(r.name) {
            Some(report) => format!("{}: {}", r.asked_by, limit_excess(report)),
            None => format!("{}: the limit was exceeded ({} times it)", r.asked_by, fixed(r.measured, 6)),
        },
        "route" => {
            let (margin, from, cut_short) = summary
                .route_search
                .as_ref()
                .map_or((0.0, "default", false), |r| (r.margin, r.margin_from, r.cut_short));
            no_route_text(r.asked_by, margin, from, cut_short)
        }
        "workspace" => {
            summary.body.outside_text().unwrap_or_else(|| format!("{}: the body leaves the workspace", r.asked_by))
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
fn goal_missed_message<const D: usize>(s: &Summary<D>) -> String {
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

/// "No route" as one line, for 2D and 3D runs: the margin and where it came from, or that the
/// time budget stopped the search before it found one.
pub(crate) fn no_route_text(asked_by: &str, margin: f64, from: &str, cut_short: bool) -> String {
    if cut_short {
        return format!(
            "{asked_by} = \"global\": no route: --max-seconds stopped the route search before it found one; \
             the trajectory returned is the seed guess's solve, not a route around the obstacles"
        );
    }
    let from = if from == "default" {
        "the default: the clearance a collision-free path keeps, 0 m; penalty.ensure_clearance sets it".to_string()
    } else {
        from.to_string()
    };
    format!(
        "{asked_by} = \"global\": no route: with the obstacles grown by {} m ({from}) the free space does not \
         connect start.position and goal.position; the trajectory returned is the seed guess's solve, \
         not a route around the obstacles",
        exact(margin)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::OnceLock;

    use clap::Parser;
    use plan::io::summary::ObstacleJson;
    use plan::strategy::SolveRequest;

    fn cli(flags: &[&str]) -> Cli {
        Cli::try_parse_from(["plan", "--config", "c.toml"].iter().chain(flags)).unwrap()
    }

    /// The seed problem with tolerances no default has, so a test sees which one a
    /// requirement took.
    fn problem(ensure_clearance: Option<f64>) -> Problem {
        Problem { goal_tolerance: 0.07, goal_velocity_tolerance: 0.03, ensure_clearance, ..Problem::seed() }
    }

    /// The summary of a real solve of the seed problem, with distinct measured values.
    fn summary() -> Summary {
        static SOLVED: OnceLock<Summary> = OnceLock::new();
        let mut s = SOLVED
            .get_or_init(|| {
                let p = problem(None);
                let request = SolveRequest { verbose: false, stop: None, extra_options: &[], deadline: None };
                let plan = plan::strategy::plan(&p, &request).expect("the seed problem solves");
                Summary::new("c.toml".into(), &p, &plan, Vec::new())
            })
            .clone();
        s.path_clearance = 0.25;
        s.terminal_position_error = 0.01;
        s.terminal_velocity_error = 0.02;
        s
    }

    /// (name, asked_by, threshold, measured, bound, unit) of each requirement, in order.
    type Row = (&'static str, &'static str, f64, f64, Bound, &'static str);

    fn list(flags: &[&str], ensure_clearance: Option<f64>) -> Vec<Row> {
        requirements(Asks::of(&cli(flags)), &problem(ensure_clearance), &summary())
            .into_iter()
            .map(|r| (r.name, r.asked_by, r.threshold, r.measured, r.bound, r.unit))
            .collect()
    }

    const GOAL_BY: fn(&'static str) -> [Row; 2] =
        |by| [("goal", by, 0.07, 0.01, Bound::AtMost, "m"), ("goal_velocity", by, 0.03, 0.02, Bound::AtMost, "m/s")];

    #[test]
    fn no_flag_and_no_ensure_clearance_ask_for_nothing() {
        assert_eq!(list(&[], None), Vec::<Row>::new());
    }

    #[test]
    fn strict_asks_for_clearance_zero_and_the_goal() {
        let mut want = vec![("clearance", "--strict", 0.0, 0.25, Bound::AtLeast, "m")];
        want.extend(GOAL_BY("--strict"));
        assert_eq!(list(&["--strict"], None), want);
    }

    #[test]
    fn require_clearance_alone_asks_for_that_margin_only() {
        assert_eq!(
            list(&["--require-clearance", "0.3"], None),
            [("clearance", "--require-clearance", 0.3, 0.25, Bound::AtLeast, "m")]
        );
        // A negative margin tolerates that much penetration.
        assert_eq!(list(&["--require-clearance", "-0.1"], None)[0].2, -0.1);
    }

    #[test]
    fn require_clearance_with_strict_keeps_the_margin_but_never_below_zero() {
        let mut want = vec![("clearance", "--require-clearance", 0.3, 0.25, Bound::AtLeast, "m")];
        want.extend(GOAL_BY("--strict"));
        assert_eq!(list(&["--require-clearance", "0.3", "--strict"], None), want);
        want[0].1 = "--strict";
        want[0].2 = 0.0;
        assert_eq!(list(&["--strict", "--require-clearance", "-0.1"], None), want);
    }

    #[test]
    fn require_goal_asks_for_position_and_velocity_and_names_itself_before_strict() {
        assert_eq!(list(&["--require-goal"], None), GOAL_BY("--require-goal"));
        let mut want = vec![("clearance", "--strict", 0.0, 0.25, Bound::AtLeast, "m")];
        want.extend(GOAL_BY("--require-goal"));
        assert_eq!(list(&["--require-goal", "--strict"], None), want);
    }

    #[test]
    fn ensure_clearance_implies_the_goal_and_its_velocity() {
        let mut want = vec![("ensure_clearance", "penalty.ensure_clearance", 0.1, 0.25, Bound::AtLeast, "m")];
        want.extend(GOAL_BY("penalty.ensure_clearance"));
        assert_eq!(list(&[], Some(0.1)), want);
        // A flag asking for the goal names itself; the clearance requirements stay apart.
        let mut want = vec![
            ("clearance", "--require-clearance", 0.2, 0.25, Bound::AtLeast, "m"),
            ("ensure_clearance", "penalty.ensure_clearance", 0.1, 0.25, Bound::AtLeast, "m"),
        ];
        want.extend(GOAL_BY("--require-goal"));
        assert_eq!(list(&["--require-goal", "--require-clearance", "0.2"], Some(0.1)), want);
    }

    fn obstacle(obstacle: usize, distance: f64) -> ObstacleJson {
        ObstacleJson { obstacle, distance, segment: 7, time: 1.8751, position: [4.0, 3.25] }
    }

    fn texts(summary: &Summary, requirements: &[Requirement]) -> Vec<String> {
        findings(summary, requirements).into_iter().map(|f| f.text).collect()
    }

    #[test]
    fn a_collision_names_obstacle_depth_segment_time_and_position() {
        let mut s = summary();
        s.obstacle_clearance = vec![obstacle(0, 0.5), obstacle(1, -0.125)];
        assert_eq!(
            texts(&s, &[]),
            ["the exact path enters obstacle 1 by 0.1250 m (segment 7, t = 1.875 s, at (4.0000, 3.2500)); it collides"]
        );
        s.obstacle_clearance = vec![obstacle(0, 0.0)];
        assert_eq!(texts(&s, &[]), Vec::<String>::new(), "touching is not entering");
    }

    #[test]
    fn more_than_five_penetrations_name_the_five_deepest_and_count_the_rest() {
        let mut s = summary();
        s.obstacle_clearance = (0..8).map(|i| obstacle(i, -0.01 * (i + 1) as f64)).collect();
        s.obstacle_clearance.push(obstacle(8, 1.0));
        let found = texts(&s, &[]);
        assert_eq!(found.len(), 6, "{found:#?}");
        for (text, (index, depth)) in
            found.iter().zip([(7, "0.0800"), (6, "0.0700"), (5, "0.0600"), (4, "0.0500"), (3, "0.0400")])
        {
            assert!(text.starts_with(&format!("the exact path enters obstacle {index} by {depth} m (")), "{text}");
        }
        assert_eq!(found[5], "the exact path enters 3 more obstacles (see obstacle_clearance in the summary)");
        s.obstacle_clearance.truncate(5);
        assert_eq!(texts(&s, &[]).len(), 5, "exactly five are all named");
    }

    const PENALTY: &str = ": the terminal cost is a penalty, so a goal out of reach still converges";

    #[test]
    fn a_missed_goal_of_a_converged_run_says_which_part_with_the_numbers() {
        let mut s = summary();
        s.obstacle_clearance.clear();
        s.converged = true;
        s.goal_reached = false;
        (s.goal_tolerance, s.goal_velocity_tolerance) = (0.05, 0.05);
        (s.terminal_position_error, s.terminal_velocity_error) = (0.2, 0.01);
        assert_eq!(texts(&s, &[]), [format!("the goal was missed by 0.200000 m (goal.tolerance = 0.05 m){PENALTY}")]);
        (s.terminal_position_error, s.terminal_velocity_error) = (0.01, 0.125);
        assert_eq!(
            texts(&s, &[]),
            [format!("the goal velocity was missed by 0.125000 m/s (goal.velocity_tolerance = 0.05 m/s){PENALTY}")]
        );
        (s.terminal_position_error, s.terminal_velocity_error) = (0.2, 0.125);
        assert_eq!(
            texts(&s, &[]),
            [format!(
                "the goal was missed by 0.200000 m (goal.tolerance = 0.05 m) and its velocity by 0.125000 m/s \
                 (goal.velocity_tolerance = 0.05 m/s){PENALTY}"
            )]
        );
    }

    #[test]
    fn a_missed_goal_is_no_finding_when_a_failed_requirement_says_it_or_the_run_did_not_converge() {
        let mut s = summary();
        s.obstacle_clearance.clear();
        (s.converged, s.goal_reached, s.terminal_position_error) = (true, false, 0.2);
        let goal = |name, measured| Requirement {
            name,
            asked_by: "--require-goal",
            threshold: 0.05,
            measured,
            bound: Bound::AtMost,
            unit: "m",
        };
        assert_eq!(texts(&s, &[goal("goal", 0.2)]), Vec::<String>::new());
        assert_eq!(texts(&s, &[goal("goal_velocity", 0.2)]), Vec::<String>::new());
        assert_eq!(texts(&s, &[goal("goal", 0.01)]).len(), 1, "a requirement that held covers nothing");
        s.converged = false;
        assert_eq!(texts(&s, &[]), Vec::<String>::new());
    }

    #[test]
    fn failed_requirements_say_what_was_measured_against_what() {
        let mut s = summary();
        s.obstacle_clearance = vec![obstacle(0, 0.5), obstacle(2, -0.125)];
        let r = |name, asked_by, threshold, measured| Requirement {
            name,
            asked_by,
            threshold,
            measured,
            bound: Bound::AtLeast,
            unit: "m",
        };
        assert_eq!(
            requirement_failure(&r("clearance", "--strict", 0.0, -0.125), &s),
            "--strict: the exact path enters an obstacle by 0.1250 m (obstacle 2, t = 1.875 s); required clearance >= 0 m"
        );
        assert_eq!(
            requirement_failure(&r("clearance", "--require-clearance", 0.3, 0.125), &s),
            "--require-clearance: the exact path comes within 0.1250 m of an obstacle (obstacle 2, t = 1.875 s); \
             required clearance >= 0.3 m"
        );
        assert_eq!(
            requirement_failure(&r("ensure_clearance", "penalty.ensure_clearance", 0.1, 0.05), &s),
            format!(
                "penalty.ensure_clearance = 0.1 m not reached after {} round{}: the exact path comes within 0.0500 m \
                 of an obstacle (obstacle 2, t = 1.875 s)",
                s.rounds.len(),
                if s.rounds.len() == 1 { "" } else { "s" }
            )
        );
        assert_eq!(
            requirement_failure(&r("goal", "--require-goal", 0.05, 0.2), &s),
            "--require-goal: the goal was missed by 0.200000 m (goal.tolerance = 0.05 m)"
        );
        assert_eq!(
            requirement_failure(&r("goal_velocity", "--strict", 0.05, 0.125), &s),
            "--strict: the goal velocity was missed by 0.125000 m/s (goal.velocity_tolerance = 0.05 m/s)"
        );
    }
}
