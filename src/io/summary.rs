//! The run summary of either dimension: the JSON object written by `--summary` (one schema for
//! 2D and 3D runs, documented in docs/output.md and versioned by `SCHEMA_VERSION`; a per-axis
//! field has D numbers) and the short human report on stderr.
//!
//! JSON rules, so that jq and other scripts cannot misread a result (`io::json`): every number
//! field is a JSON number (±∞ written as ±1.7976931348623157e308, the largest double; NaN, a
//! value that could not be computed, as `null`); each field name has one type wherever it
//! appears; every wall-clock time is under `timing`, so `del(.timing)` leaves a document that
//! depends only on the inputs.

use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};

use crate::human::fixed;
use crate::io::compare::Comparison;
use crate::io::json::{lossy_path, number, numbers};
use crate::model::cost::CostTerms;
use crate::model::kinematics::DIM;
use crate::model::limits::{LIMIT_TOLERANCE, LimitReport, LimitValue, limit_reports};
use crate::model::problem::{Problem, Strategy};
use crate::model::requirement::Requirement;
use crate::model::trajectory::ObstacleClearance;
use crate::solver::ipopt::IPOPT_VERSION;
use crate::strategy::result::{Inflation, Plan, RefinementStop, Round};

/// Version of the summary's JSON schema; raised whenever a field changes meaning or type.
/// 1 was the unversioned schema of plan 0.1 (no `timing`, `requirements`, `exit_code`, and a
/// `compare` with one tolerance and a `worst` cell); 2 wrote ±∞ and NaN as the strings `"inf"`,
/// `"-inf"`, `"nan"` and `compare.max_difference` as 0 on a grid mismatch; 3 writes them as
/// numbers (±`f64::MAX`) and `null`, and leaves `max_difference` out when no cell was compared;
/// 4 is one schema for both dimensions: `dimension`, `path_clearance_exact`,
/// `path_clearance_time` and `path_clearance_position` added to the 2D summary, and the 3D
/// summary (which said 1) given every field of the 2D one.
pub const SCHEMA_VERSION: u32 = 4;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CostTermsJson {
    #[serde(serialize_with = "number")]
    pub control: f64,
    #[serde(serialize_with = "number")]
    pub smoothness: f64,
    #[serde(serialize_with = "number")]
    pub terminal: f64,
    #[serde(serialize_with = "number")]
    pub obstacle: f64,
    /// w_T·T, with `horizon.free_time` only.
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_number")]
    pub time: Option<f64>,
}

impl From<CostTerms> for CostTermsJson {
    fn from(t: CostTerms) -> Self {
        CostTermsJson {
            control: t.control,
            smoothness: t.smoothness,
            terminal: t.terminal,
            obstacle: t.obstacle,
            time: None,
        }
    }
}

/// One segment of a free-time plan: its first and last knot, its steps, the interval length the
/// solver chose for it and its duration (steps × interval), s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SegmentJson {
    pub first: usize,
    pub last: usize,
    pub steps: usize,
    #[serde(serialize_with = "number")]
    pub interval: f64,
    #[serde(serialize_with = "number")]
    pub duration: f64,
}

/// The segments of a free-time plan as the trajectory `t` allocated them (None on a fixed grid).
fn segments_json<const D: usize>(
    problem: &Problem<D>,
    t: &crate::model::trajectory::Trajectory,
) -> Option<Vec<SegmentJson>> {
    problem.free_time?;
    let json = problem.time_segments().into_iter().map(|s| {
        let interval = t.interval(s.first);
        SegmentJson {
            first: s.first,
            last: s.last,
            steps: s.steps(),
            interval,
            duration: t.time(s.last) - t.time(s.first),
        }
    });
    Some(json.collect())
}

/// How far a waypoint may be missed at its knot before the summary reports it, m (the equality
/// rows hold to Ipopt's `tol`, 1e-8 by default).
pub const WAYPOINT_TOLERANCE: f64 = 1e-6;

/// One `[[waypoints]]` entry and how the trajectory passed it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WaypointJson<const D: usize = DIM> {
    /// The knot it is passed at, and that knot's time (step × dt).
    pub step: usize,
    #[serde(serialize_with = "number")]
    pub time: f64,
    #[serde(serialize_with = "numbers")]
    pub position: [f64; D],
    /// The trajectory's position at the knot, and its distance from `position`, m.
    #[serde(serialize_with = "numbers")]
    pub reached: [f64; D],
    #[serde(serialize_with = "number")]
    pub error: f64,
    /// With a `velocity`: it, the velocity at the knot and their distance, m/s.
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_numbers")]
    pub velocity: Option<[f64; D]>,
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_numbers")]
    pub velocity_reached: Option<[f64; D]>,
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_number")]
    pub velocity_error: Option<f64>,
}

/// The waypoints of `problem` as the trajectory `t` passes them.
fn waypoints_json<const D: usize>(
    problem: &Problem<D>,
    t: &crate::model::trajectory::Trajectory,
) -> Vec<WaypointJson<D>> {
    use crate::model::kinematics::distance;
    let stages = t.stages::<D>();
    problem
        .waypoints
        .iter()
        .map(|w| {
            let (reached, velocity) = (stages.position(w.step), stages.velocity(w.step));
            WaypointJson {
                step: w.step,
                time: t.time(w.step),
                position: w.position,
                reached,
                error: distance(reached, w.position),
                velocity: w.velocity,
                velocity_reached: w.velocity.map(|_| velocity),
                velocity_error: w.velocity.map(|v| distance(velocity, v)),
            }
        })
        .collect()
}

/// The closest approach of the exact path to one obstacle, as the summary lists it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ObstacleJson<const D: usize = DIM> {
    pub obstacle: usize,
    /// Minimum signed distance over the whole path, m (negative: inside, by that depth).
    #[serde(serialize_with = "number")]
    pub distance: f64,
    pub segment: usize,
    #[serde(serialize_with = "number")]
    pub time: f64,
    #[serde(serialize_with = "numbers")]
    pub position: [f64; D],
}

impl<const D: usize> From<&ObstacleClearance<D>> for ObstacleJson<D> {
    fn from(c: &ObstacleClearance<D>) -> Self {
        ObstacleJson {
            obstacle: c.obstacle,
            distance: c.distance,
            segment: c.segment,
            time: c.time,
            position: c.position,
        }
    }
}

/// One solve of a start (one unless `ensure_clearance` refined it), without its time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoundJson {
    pub round: usize,
    pub samples_per_step: usize,
    /// The largest inflation of any obstacle in this round, m.
    #[serde(serialize_with = "number")]
    pub inflation: f64,
    /// The obstacles grown in this round and by how much (only those whose margin was violated).
    pub inflated: Vec<Inflation>,
    pub status: &'static str,
    pub iterations: u32,
    #[serde(serialize_with = "number")]
    pub objective: f64,
    #[serde(serialize_with = "number")]
    pub path_clearance: f64,
}

impl From<&Round> for RoundJson {
    fn from(r: &Round) -> Self {
        RoundJson {
            round: r.round,
            samples_per_step: r.samples_per_step,
            inflation: r.inflation,
            inflated: r.inflated.clone(),
            status: r.status,
            iterations: r.iterations,
            objective: r.objective,
            path_clearance: r.path_clearance.unwrap_or(f64::INFINITY),
        }
    }
}

/// One start of the strategy, as listed in the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StartJson {
    pub guess: String,
    pub status: &'static str,
    pub converged: bool,
    pub iterations: u32,
    /// J of the configured problem at this start's trajectory.
    #[serde(serialize_with = "number")]
    pub cost: f64,
    #[serde(serialize_with = "number")]
    pub path_clearance: f64,
    /// Whether this start's trajectory keeps `penalty.ensure_clearance` (absent without it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clearance_reached: Option<bool>,
    /// Whether its terminal position error is within `goal.tolerance`.
    pub goal_reached: bool,
    /// Why its refinement stopped: `{"reason": "margin_reached"}`, `"unreachable"` (with
    /// `endpoint`, `obstacle`, `distance`), `"round_limit"`, `"not_converged"`, `"time_limit"`,
    /// `"interrupted"`, or `"not_requested"` without ensure_clearance.
    pub refinement_stop: RefinementStop,
    pub rounds: Vec<RoundJson>,
}

/// `"global"`'s front-end, as listed in the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RouteSearchJson {
    /// How far the obstacles were grown, m.
    #[serde(serialize_with = "number")]
    pub margin: f64,
    /// `"penalty.ensure_clearance"` or `"default"`.
    pub margin_from: &'static str,
    /// Whether the grown free space connects start and goal (some route was found; false with
    /// `cut_short` and no route says nothing).
    pub connected: bool,
    /// The run's time budget (`--max-seconds`) stopped the search before it ended: the routes
    /// are those it had found by then.
    pub cut_short: bool,
    /// The search stopped at its own limit of work (in 2D: 200 000 settled states of the class
    /// search) with fewer routes than asked: the routes are the shortest ones, at least one when
    /// start and goal are connected. Absent when false.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub capped: bool,
    /// The route whose start was chosen (absent when the seed guess won or there is no route).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chosen_route: Option<usize>,
}

/// One route of `"global"` and what its start's solve made of it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RouteJson {
    pub route: usize,
    /// Index into `starts` of its start (absent when the budget ran out before it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start: Option<usize>,
    #[serde(serialize_with = "number")]
    pub length: f64,
    /// The polyline's points, [x, y] in 2D, [x, y, z] in 3D.
    pub waypoints: Vec<Vec<f64>>,
    /// Per obstacle in config order: `"left"`, `"right"` (`model::routes::Route::sides`); in
    /// 3D `"-x"`, `"+x"`, `"-y"`, `"+y"`, `"under"`, `"over"` (`model::lattice_routes`).
    pub sides: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub status: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub converged: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_number")]
    pub cost: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_number")]
    pub path_clearance: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_reached: Option<bool>,
}

/// Every wall-clock time of the run (the only fields that differ between identical runs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Timing {
    /// Wall time inside Ipopt, over every solve.
    #[serde(serialize_with = "number")]
    pub solve_seconds: f64,
    /// Wall time of the whole run, from start-up to writing the outputs.
    #[serde(serialize_with = "number")]
    pub total_seconds: f64,
    /// Per start, in the order of `starts`: its solve time and each round's.
    pub starts: Vec<StartTiming>,
    /// `--jobs`: the worker processes the starts could be solved on (1: in this process). Under
    /// `timing` because it changes how fast the plan is found, never the plan.
    pub jobs: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StartTiming {
    #[serde(serialize_with = "number")]
    pub solve_seconds: f64,
    #[serde(serialize_with = "numbers")]
    pub rounds: Vec<f64>,
}

/// The requirements, serialised as an object keyed by requirement name.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Requirements(pub Vec<Requirement>);

impl Serialize for Requirements {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Entry<'a> {
            asked_by: &'a str,
            bound: &'a str,
            #[serde(serialize_with = "number")]
            threshold: f64,
            #[serde(serialize_with = "number")]
            measured: f64,
            unit: &'a str,
            held: bool,
        }
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for r in &self.0 {
            let entry = Entry {
                asked_by: r.asked_by,
                bound: r.bound.symbol(),
                threshold: r.threshold,
                measured: r.measured,
                unit: r.unit,
                held: r.held(),
            };
            map.serialize_entry(r.name, &entry)?;
        }
        map.end()
    }
}

/// Each configured limit with what the exact path reaches against it, serialised as an object
/// keyed by the limit's name (`max_accel` always; `max_velocity`, `max_speed`, `max_accel_norm`
/// when configured). Per-axis limits write `limit_per_axis` and `reached_per_axis` (arrays),
/// norm limits `limit` and `reached` (numbers), so each field name keeps one type. The same
/// object in 2D and 3D (`D` = 3: the per-axis arrays have three numbers).
#[derive(Debug, Clone, PartialEq)]
pub struct LimitReports<const D: usize = DIM>(pub Vec<LimitReport<D>>);

impl<const D: usize> Default for LimitReports<D> {
    fn default() -> Self {
        LimitReports(Vec::new())
    }
}

impl<const D: usize> LimitReports<D> {
    /// The report of the limit named `name`, if configured.
    pub fn get(&self, name: &str) -> Option<&LimitReport<D>> {
        self.0.iter().find(|r| r.name == name)
    }
}

impl<const D: usize> Serialize for LimitReports<D> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Entry<'a, const D: usize> {
            #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_number")]
            limit: Option<f64>,
            #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_numbers")]
            limit_per_axis: Option<[f64; D]>,
            #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_number")]
            reached: Option<f64>,
            #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_numbers")]
            reached_per_axis: Option<[f64; D]>,
            #[serde(serialize_with = "number")]
            fraction: f64,
            #[serde(serialize_with = "number")]
            time: f64,
            unit: &'a str,
            #[serde(serialize_with = "number")]
            relative_tolerance: f64,
            held: bool,
        }
        let split = |v: LimitValue<D>| match v {
            LimitValue::Norm(x) => (Some(x), None),
            LimitValue::PerAxis(a) => (None, Some(a)),
        };
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for r in &self.0 {
            let ((limit, limit_per_axis), (reached, reached_per_axis)) = (split(r.limit), split(r.reached));
            let entry = Entry {
                limit,
                limit_per_axis,
                reached,
                reached_per_axis,
                fraction: r.fraction,
                time: r.time,
                unit: r.unit,
                relative_tolerance: LIMIT_TOLERANCE,
                held: r.held(),
            };
            map.serialize_entry(r.name, &entry)?;
        }
        map.end()
    }
}

fn optional_number<S: Serializer>(x: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    number(&x.expect("skipped when None"), s)
}

fn optional_numbers<S: Serializer, const D: usize>(x: &Option<[f64; D]>, s: S) -> Result<S::Ok, S::Error> {
    numbers(&x.expect("skipped when None"), s)
}

/// The human report's clearance part: both clearances and a collision mark, or "no obstacles"
/// (the one wording for 2D and 3D runs).
pub(crate) fn clearance_text(has_obstacles: bool, path: f64, knots: f64, collision_free: bool) -> String {
    if !has_obstacles {
        return "no obstacles".to_string();
    }
    let verdict = if collision_free { "" } else { " — COLLIDES" };
    format!("clearance {} m (path), {} m (knots){verdict}", fixed(path, 4), fixed(knots, 4))
}

/// A route as the summary lists it, whatever the dimension.
pub(crate) struct RouteGeometry {
    pub length: f64,
    pub waypoints: Vec<Vec<f64>>,
    pub sides: Vec<String>,
}

/// What a route's start's solve made of it.
pub(crate) struct RouteOutcome {
    pub status: &'static str,
    pub converged: bool,
    pub cost: f64,
    pub path_clearance: f64,
    pub goal_reached: bool,
}

/// The summary's `route_search` and `routes` (2D and 3D): route i is start `first_start + i`,
/// whose outcome `outcome` gives when that start was run; `chosen` is the plan's chosen start.
pub(crate) fn routes_json(
    margin: f64,
    margin_from: &'static str,
    (cut_short, capped): (bool, bool),
    first_start: usize,
    chosen: usize,
    geometry: impl Iterator<Item = RouteGeometry>,
    outcome: impl Fn(usize) -> Option<RouteOutcome>,
) -> (RouteSearchJson, Vec<RouteJson>) {
    let list: Vec<RouteJson> = geometry
        .enumerate()
        .map(|(i, g)| {
            let index = first_start + i;
            let o = outcome(index);
            RouteJson {
                route: i,
                start: o.as_ref().map(|_| index),
                length: g.length,
                waypoints: g.waypoints,
                sides: g.sides,
                status: o.as_ref().map(|o| o.status),
                converged: o.as_ref().map(|o| o.converged),
                cost: o.as_ref().map(|o| o.cost),
                path_clearance: o.as_ref().map(|o| o.path_clearance),
                goal_reached: o.as_ref().map(|o| o.goal_reached),
            }
        })
        .collect();
    let chosen_route = chosen.checked_sub(first_start).filter(|&r| r < list.len());
    (RouteSearchJson { margin, margin_from, connected: !list.is_empty(), cut_short, capped, chosen_route }, list)
}

/// The human report's `global` line (empty without `"global"`), in 2D and 3D alike.
pub(crate) fn routes_text(search: Option<&RouteSearchJson>, routes: Option<&[RouteJson]>) -> String {
    match (search, routes) {
        (Some(r), Some(list)) => format!(
            "\nplan: global: {} route{} with the obstacles grown by {} m ({}){}{}{}",
            list.len(),
            if list.len() == 1 { "" } else { "s" },
            fixed(r.margin, 4),
            r.margin_from,
            if r.cut_short { " (the search was stopped by --max-seconds)" } else { "" },
            if r.capped {
                " (the search stopped at its limit of work: the shortest routes, not every class asked for)"
            } else {
                ""
            },
            match r.chosen_route {
                Some(i) => format!("; route {i} won"),
                None if list.is_empty() && r.cut_short => "; no route found before then".to_string(),
                None if list.is_empty() => "; no route: start and goal are not connected".to_string(),
                None => "; the seed guess won".to_string(),
            }
        ),
        _ => String::new(),
    }
}

/// The human report's multi-start part ("" for a single start).
pub(crate) fn starts_text(starts: usize, converged: usize, chosen: usize, guess: &str) -> String {
    if starts > 1 {
        format!("; start {} of {starts} chosen ({converged} converged): {guess}", chosen + 1)
    } else {
        String::new()
    }
}

/// Everything a sweep script or CI check needs about one run, in 2D (`D` = 2) or 3D: one
/// schema, the same fields in both, a per-axis field with `D` numbers. Field order is the JSON
/// order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary<const D: usize = DIM> {
    pub schema_version: u32,
    /// D: 2 for a plan in the plane, 3 in space.
    pub dimension: usize,
    /// `model.input`: "acceleration", "jerk" or "snap".
    pub model_input: &'static str,
    #[serde(serialize_with = "lossy_path")]
    pub config: std::path::PathBuf,
    /// The `--set` overrides as given (`KEY=VALUE`).
    pub set: Vec<String>,
    /// `io::config::problem_hash` of the resolved problem.
    pub problem_hash: String,
    /// The code plan exits with (see docs/cli.md's exit-code table).
    pub exit_code: u8,
    pub status: &'static str,
    pub converged: bool,
    pub ipopt_return_code: i32,
    pub iterations: u32,
    /// J at the returned trajectory (= the sum of `cost_terms`).
    #[serde(serialize_with = "number")]
    pub cost: f64,
    pub cost_terms: CostTermsJson,
    /// |p_N − p_goal| in metres.
    #[serde(serialize_with = "number")]
    pub terminal_position_error: f64,
    /// |v_N − v_goal| in metres per second.
    #[serde(serialize_with = "number")]
    pub terminal_velocity_error: f64,
    /// Whether terminal_position_error ≤ goal.tolerance and
    /// terminal_velocity_error ≤ goal.velocity_tolerance.
    pub goal_reached: bool,
    #[serde(serialize_with = "number")]
    pub goal_tolerance: f64,
    #[serde(serialize_with = "number")]
    pub goal_velocity_tolerance: f64,
    /// `goal.hard` (written only when true): the terminal state was an equality constraint.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub goal_hard: bool,
    /// `[[waypoints]]` in order, each with its knot and what was reached there (absent without).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub waypoints: Vec<WaypointJson<D>>,
    /// Whether the exact continuous path stays out of every obstacle (path_clearance ≥ 0).
    pub collision_free: bool,
    /// Smallest signed distance from the knots to an obstacle (m); negative = inside;
    /// 1.7976931348623157e308 (∞) without obstacles.
    #[serde(serialize_with = "number")]
    pub knot_clearance: f64,
    /// Smallest signed distance of the exact continuous path to the union of the obstacles (m),
    /// a certified lower bound whose sign is exact; 1.7976931348623157e308 (∞) without obstacles.
    #[serde(serialize_with = "number")]
    pub path_clearance: f64,
    /// Whether `path_clearance` is the minimum itself (to `model::union::tolerance`), not only a
    /// lower bound on it (true without obstacles).
    pub path_clearance_exact: bool,
    /// When and where the path comes closest to the obstacles (absent without obstacles).
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_number")]
    pub path_clearance_time: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_numbers")]
    pub path_clearance_position: Option<[f64; D]>,
    /// Per obstacle: the closest approach of the exact path and where it happens.
    pub obstacle_clearance: Vec<ObstacleJson<D>>,
    /// Each configured limit and the largest value the exact path reaches against it.
    pub limits: LimitReports<D>,
    /// Every requirement the run was asked to meet, by name.
    pub requirements: Requirements,
    /// With `penalty.ensure_clearance`: whether the margin was reached (absent without it; the
    /// margin itself is `requirements.ensure_clearance.threshold`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clearance_reached: Option<bool>,
    /// Every solve of the chosen start (one unless ensure_clearance refined it).
    pub rounds: Vec<RoundJson>,
    pub strategy: &'static str,
    /// Index into `starts` of the start whose trajectory was returned.
    pub chosen_start: usize,
    pub starts: Vec<StartJson>,
    /// With `"global"` only: the front-end's margin and outcome.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub route_search: Option<RouteSearchJson>,
    /// With `"global"` only: every route, shortest first (empty when there is none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub routes: Option<Vec<RouteJson>>,
    /// With `[map]` only: the map file read and the boxes made of it (`io::map::MapInfo`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub map: Option<crate::io::map::MapInfo>,
    pub steps: usize,
    #[serde(serialize_with = "number")]
    pub dt: f64,
    /// With `horizon.free_time` only: the total duration t_N, s, and each segment's allocation.
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "optional_number")]
    pub duration: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub segments: Option<Vec<SegmentJson>>,
    /// Whether the trajectory CSV was written (not when the solve failed, unless --write-failed).
    pub trajectory_written: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compare: Option<Comparison>,
    pub warnings: Vec<String>,
    /// `vehicle_radius`, `workspace_clearance`, `workspace`, `unsafe_export` (`io::body`).
    #[serde(flatten)]
    pub body: crate::io::body::BodyJson,
    pub plan_version: &'static str,
    pub ipopt_version: &'static str,
    pub timing: Timing,
}

/// The summary's name of a strategy.
fn strategy_name(strategy: Strategy) -> &'static str {
    match strategy {
        Strategy::BangBang => "bang-bang",
        Strategy::MultiStart => "multi-start",
        Strategy::Global { .. } => "global",
    }
}

/// The warning a path clearance that is only a bound gets (the summary's `path_clearance_exact`
/// says so too).
fn bound_warning(distance: f64, attained: Option<f64>) -> String {
    let at = attained.map_or(String::new(), |a| format!(" (a point of the path is at {a} m)"));
    format!("path_clearance {distance} m is a certified lower bound, not the exact minimum{at}")
}

impl<const D: usize> Summary<D> {
    /// The summary of a solved run in either dimension; `set`, `problem_hash`, `exit_code`,
    /// `requirements`, `compare`, `trajectory_written` and `timing.total_seconds` are filled in by
    /// the caller once they are decided.
    pub fn new(config: std::path::PathBuf, problem: &Problem<D>, plan: &Plan<D>, warnings: Vec<String>) -> Summary<D> {
        let best = plan.best();
        let solution = &best.solution;
        let t = &solution.trajectory;
        // The clearances the strategy measured on this very trajectory (once per start).
        let path_clearance = best.path_clearance.unwrap_or(f64::INFINITY);
        let terminal_position_error = t.terminal_position_error::<D>(&problem.goal);
        let terminal_velocity_error = t.terminal_velocity_error::<D>(&problem.goal);
        let rounds = |rounds: &[Round]| rounds.iter().map(RoundJson::from).collect::<Vec<_>>();
        let starts = plan
            .starts
            .iter()
            .map(|s| StartJson {
                guess: s.guess.clone(),
                status: s.solution.outcome.status.name(),
                converged: s.converged(),
                iterations: s.iterations(),
                cost: s.cost.total(),
                path_clearance: s.path_clearance.unwrap_or(f64::INFINITY),
                clearance_reached: problem.ensure_clearance.map(|_| s.clear),
                goal_reached: s.goal_reached,
                refinement_stop: s.refinement,
                rounds: rounds(&s.rounds),
            })
            .collect();
        let (route_search, routes) = match &plan.routes {
            None => (None, None),
            Some(search) => {
                let geometry = search.routes.iter().map(|r| RouteGeometry {
                    length: r.length,
                    waypoints: r.waypoints.iter().map(|w| w.to_vec()).collect(),
                    sides: r.sides.clone(),
                });
                let outcome = |index: usize| {
                    plan.starts.get(index).map(|s| RouteOutcome {
                        status: s.solution.outcome.status.name(),
                        converged: s.converged(),
                        cost: s.cost.total(),
                        path_clearance: s.path_clearance.unwrap_or(f64::INFINITY),
                        goal_reached: s.goal_reached,
                    })
                };
                let (json, list) = routes_json(
                    search.margin,
                    search.margin_from,
                    (search.cut_short, search.capped),
                    search.first_start,
                    plan.chosen,
                    geometry,
                    outcome,
                );
                (Some(json), Some(list))
            }
        };
        let timing = Timing {
            solve_seconds: plan.solve_seconds,
            total_seconds: 0.0,
            starts: plan
                .starts
                .iter()
                .map(|s| StartTiming {
                    solve_seconds: s.rounds.iter().map(|r| r.solve_seconds).sum(),
                    rounds: s.rounds.iter().map(|r| r.solve_seconds).collect(),
                })
                .collect(),
            jobs: 1,
        };
        let closest = ObstacleClearance::closest(&best.obstacle_clearance);
        let path_clearance_exact = best.obstacle_clearance.iter().all(|c| c.exact);
        let mut warnings = warnings;
        if closest.is_some() && !path_clearance_exact {
            warnings.push(bound_warning(path_clearance, None));
        }
        Summary {
            schema_version: SCHEMA_VERSION,
            dimension: D,
            model_input: problem.input.name(),
            config,
            set: Vec::new(),
            problem_hash: String::new(),
            exit_code: 0,
            status: plan.status().name(),
            converged: plan.status().converged(),
            ipopt_return_code: plan.status().ipopt_code(),
            iterations: best.iterations(),
            cost: best.cost.total(),
            cost_terms: CostTermsJson { time: problem.free_time.map(|_| best.cost.time), ..best.cost.into() },
            terminal_position_error,
            terminal_velocity_error,
            goal_reached: problem.goal_reached(terminal_position_error, terminal_velocity_error),
            goal_tolerance: problem.goal_tolerance,
            goal_velocity_tolerance: problem.goal_velocity_tolerance,
            goal_hard: problem.goal_hard,
            waypoints: waypoints_json(problem, t),
            collision_free: path_clearance >= 0.0,
            knot_clearance: best.knot_clearance.unwrap_or(f64::INFINITY),
            path_clearance,
            path_clearance_exact,
            path_clearance_time: closest.map(|c| c.time),
            path_clearance_position: closest.map(|c| c.position),
            obstacle_clearance: best.obstacle_clearance.iter().map(ObstacleJson::from).collect(),
            limits: LimitReports(limit_reports(problem.max_accel, &problem.limits, t)),
            requirements: Requirements::default(),
            clearance_reached: problem.ensure_clearance.map(|_| best.clear),
            rounds: rounds(&best.rounds),
            strategy: strategy_name(problem.strategy),
            chosen_start: plan.chosen,
            starts,
            route_search,
            routes,
            map: None,
            steps: problem.steps,
            dt: problem.dt,
            duration: problem.free_time.map(|_| t.duration()),
            segments: segments_json(problem, t),
            trajectory_written: false,
            compare: None,
            warnings,
            body: crate::io::body::BodyJson::of(problem, &t.z, &t.intervals),
            plan_version: env!("CARGO_PKG_VERSION"),
            ipopt_version: IPOPT_VERSION,
            timing,
        }
    }
}

impl<const D: usize> Summary<D> {
    /// The obstacles the exact path enters (distance < 0), deepest first.
    pub fn penetrations(&self) -> Vec<&ObstacleJson<D>> {
        let mut inside: Vec<&ObstacleJson<D>> = self.obstacle_clearance.iter().filter(|c| c.distance < 0.0).collect();
        inside.sort_by(|a, b| a.distance.total_cmp(&b.distance).then(a.obstacle.cmp(&b.obstacle)));
        inside
    }

    /// The two-line human report for stderr (a 3D run's begins `plan: 3D, `).
    pub fn human(&self) -> String {
        let c = &self.cost_terms;
        let clearance = clearance_text(
            !self.obstacle_clearance.is_empty(),
            self.path_clearance,
            self.knot_clearance,
            self.collision_free,
        );
        let converged = self.starts.iter().filter(|s| s.converged).count();
        let guess = self.starts.get(self.chosen_start).map_or("", |s| s.guess.as_str());
        let starts = starts_text(self.starts.len(), converged, self.chosen_start, guess);
        let rounds = if self.rounds.len() > 1 { format!(" in {} rounds", self.rounds.len()) } else { String::new() };
        let routes = routes_text(self.route_search.as_ref(), self.routes.as_deref());
        let dimension = if D == 2 { String::new() } else { format!("{D}D, ") };
        let time = match (c.time, self.duration) {
            (Some(t), Some(d)) => format!(", time {}; duration {} s", fixed(t, 4), fixed(d, 4)),
            _ => String::new(),
        };
        format!(
            "plan: {dimension}{} after {} iterations{rounds}; cost {} (control {}, smoothness {}, terminal {}, obstacle {}{time}){starts}\n\
             plan: terminal error {} m, {} m/s; {clearance}; solve {:.1} ms, total {:.1} ms{routes}",
            self.status,
            self.iterations,
            fixed(self.cost, 6),
            fixed(c.control, 4),
            fixed(c.smoothness, 4),
            fixed(c.terminal, 4),
            fixed(c.obstacle, 4),
            fixed(self.terminal_position_error, 5),
            fixed(self.terminal_velocity_error, 5),
            self.timing.solve_seconds * 1e3,
            self.timing.total_seconds * 1e3,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::requirement::Bound;
    use crate::strategy::{SolveRequest, plan};

    /// The summary of a real solve of `problem`.
    fn summary_of(problem: &Problem) -> Summary {
        let plan = plan(problem, &SolveRequest::default()).unwrap();
        Summary::new("c.toml".into(), problem, &plan, Vec::new())
    }

    fn obstacle(obstacle: usize, distance: f64) -> ObstacleJson {
        ObstacleJson { obstacle, distance, segment: 0, time: 0.0, position: [0.0; 2] }
    }

    #[test]
    fn penetrations_are_the_obstacles_entered_deepest_first_ties_by_index() {
        let mut s = summary_of(&Problem::seed());
        s.obstacle_clearance =
            vec![obstacle(0, 0.3), obstacle(1, -0.2), obstacle(2, 0.0), obstacle(3, -0.5), obstacle(4, -0.2)];
        let order: Vec<usize> = s.penetrations().iter().map(|c| c.obstacle).collect();
        assert_eq!(order, [3, 1, 4], "touching (0.0) is not entering");
    }

    #[test]
    fn requirements_serialise_as_an_object_keyed_by_name_with_their_verdict() {
        let r = |name, measured| Requirement {
            name,
            asked_by: "--strict",
            threshold: 0.0,
            measured,
            bound: Bound::AtLeast,
            unit: "m",
        };
        let json =
            serde_json::to_value(Requirements(vec![r("clearance", -0.25), r("ensure_clearance", f64::INFINITY)]))
                .unwrap();
        assert_eq!(
            json,
            serde_json::json!({
                "clearance": {"asked_by": "--strict", "bound": ">=", "threshold": 0.0, "measured": -0.25, "unit": "m", "held": false},
                "ensure_clearance": {"asked_by": "--strict", "bound": ">=", "threshold": 0.0, "measured": 1.7976931348623157e308, "unit": "m", "held": true},
            })
        );
    }

    #[test]
    fn the_summary_of_a_solve_reads_the_strategys_measurements() {
        let problem = Problem::seed();
        let s = summary_of(&problem);
        assert_eq!((s.status, s.converged, s.schema_version, s.steps), ("optimal", true, SCHEMA_VERSION, 20));
        assert!(s.collision_free && s.path_clearance > 0.3 && s.knot_clearance >= s.path_clearance);
        assert_eq!(s.obstacle_clearance.len(), 1);
        assert_eq!(s.obstacle_clearance[0].distance, s.path_clearance);
        assert!(s.goal_reached && s.terminal_position_error < problem.goal_tolerance);
        assert_eq!(s.timing.starts.len(), s.starts.len());
        // Without obstacles the clearances are infinite, not missing, and the line says so.
        let mut free = problem.clone();
        free.obstacles.clear();
        let s = summary_of(&free);
        assert_eq!((s.path_clearance, s.knot_clearance), (f64::INFINITY, f64::INFINITY));
        assert!(s.collision_free && s.human().contains("no obstacles"));
    }

    #[test]
    fn the_human_report_marks_a_collision() {
        let mut problem = Problem::seed();
        problem.weights.obstacle = 0.0;
        let s = summary_of(&problem);
        assert!(!s.collision_free);
        let text = s.human();
        assert!(text.contains("— COLLIDES"), "{text}");
        assert_eq!(text.lines().count(), 2, "{text}");
    }
}
