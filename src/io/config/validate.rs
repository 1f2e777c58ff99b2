//! Validation of the raw schema into a `Problem`, one function per config section, in the order
//! the checks have always run (the first bad key is the one reported).

use crate::human::exact;
use crate::io::crazyflie::{DEFAULT_MAX_PIECES, ExportSettings};
use crate::model::kinematics::{Input, State};
use crate::model::limits::{Limits, norm};
use crate::model::problem::{
    CostScale, Formulation, MAX_OBSTACLES, MAX_PENALTY_TERMS, MAX_SAMPLES_PER_STEP, MAX_STEPS, Problem, SolverSettings,
    Strategy, Weights,
};
use crate::model::routes::{DEFAULT_ROUTES, MAX_ROUTE_OBSTACLES, MAX_ROUTES};
use crate::transcription::single_shooting::MAX_SINGLE_SHOOTING_STEPS;

use super::error::ConfigError;
use super::locate::Locator;
use super::pass_through::pass_through_options;
use super::raw::{
    RawConfig, RawExport, RawGoal, RawHorizon, RawInitialGuess, RawLimits, RawObstacle, RawPenalty, RawSolver,
    RawWeights,
};
use super::warm_start;
use super::{Loaded, Validated};
use crate::model::aabb::Aabb;
use crate::model::waypoints::{StepError, Waypoint, resolve_steps};

/// `goal.velocity_tolerance` when the config does not set it, m/s. The terminal cost
/// w_t·|x_N − x*|² weighs position and velocity errors alike, so a converged solve leaves them of
/// the same order (configs/: 0.0002–0.005 m and 0.0013–0.0043 m/s); the same number as the
/// position default keeps the same margin, more than 10× on every shipped config.
pub const DEFAULT_GOAL_VELOCITY_TOLERANCE: f64 = 0.05;

/// The dimension of a problem, set by the length of `start.position`; every other position,
/// velocity and per-axis vector of the config must have as many components.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Dimension {
    /// `start.position = [x, y]`: the planner's plane.
    Plane,
    /// `start.position = [x, y, z]`: validated into a `Problem<3>` (see [`validated`]).
    Space,
}

/// "1 number", "3 numbers".
fn count(n: usize) -> String {
    match n {
        1 => "1 number".to_string(),
        n => format!("{n} numbers"),
    }
}

/// The dimension `start.position` gives the problem: 2 or 3 numbers.
fn dimension(loc: &Locator<'_>, position: &[f64]) -> Result<Dimension, ConfigError> {
    match position.len() {
        2 => Ok(Dimension::Plane),
        3 => Ok(Dimension::Space),
        n => Err(loc.invalid(
            "start.position",
            format!(
                "has {}; it must be an array of 2 numbers [x, y] (a 2D problem) or 3 numbers [x, y, z] (a 3D one): \
                 its length sets the dimension of the problem",
                count(n)
            ),
        )),
    }
}

pub(super) fn validate(raw: &RawConfig, loc: &Locator<'_>) -> Result<Validated, ConfigError> {
    let (steps, dt) = horizon(loc, &raw.horizon)?;
    match dimension(loc, &raw.start.position)? {
        Dimension::Plane => validated::<2>(raw, loc, steps, dt).map(Validated::Plane),
        Dimension::Space => validated::<3>(raw, loc, steps, dt).map(Validated::Space),
    }
}

/// A config of `D` dimensions (the length of `start.position`): every key checked in one order
/// for both, with `D` components to every position, velocity and per-axis vector (obstacles as
/// boxes, `min < max` on each axis), and the same warnings (an endpoint inside an obstacle,
/// `penalty.alpha`, `export.yaw`). What only one dimension has: the 2D route search's obstacle
/// limit, and the refusal of `export.altitude` in 3D (a 3D plan flies its own z).
fn validated<const D: usize>(
    raw: &RawConfig,
    loc: &Locator<'_>,
    steps: usize,
    dt: f64,
) -> Result<Loaded<D>, ConfigError> {
    let start = endpoint::<D>(loc, "start", &raw.start.position, &raw.start.velocity)?;
    let goal = endpoint::<D>(loc, "goal", &raw.goal.position, &raw.goal.velocity)?;
    let (goal_tolerance, goal_velocity_tolerance) = goal_tolerances(loc, &raw.goal)?;
    let max_accel = per_axis_limit::<D>(loc, "limits.max_accel", &raw.limits.max_accel, "a")?;
    let mut limits = other_limits::<D>(loc, &raw.limits, &start.1)?;
    let input = model_input(loc, raw)?;
    limits.max_jerk = max_jerk::<D>(loc, &raw.limits, input)?;
    let start_links = (&raw.start.acceleration, &raw.start.jerk, "start");
    let start_chain = chain::<D>(loc, input, start_links, (start.0, start.1), &max_accel, &limits)?;
    let goal_links = (&raw.goal.acceleration, &raw.goal.jerk, "goal");
    let goal_chain = chain::<D>(loc, input, goal_links, (goal.0, goal.1), &max_accel, &limits)?;
    let hard = raw.goal.hard == Some(true);
    fixed_control_points(
        loc,
        input,
        (raw.horizon.free_time != Some(true)).then_some(dt),
        (&start_chain, &goal_chain, hard),
        &max_accel,
        &limits,
    )?;
    let weights = weights(loc, &raw.weights)?;
    let (map_boxes, map) = map::<D>(loc, raw)?;
    let (samples_per_step, ensure_clearance) =
        penalty_sampling(loc, &raw.penalty, raw.obstacles.len() + map_boxes.len(), steps)?;
    let mut obstacles: Vec<Aabb<D>> =
        boxes::<D>(loc, &raw.obstacles)?.into_iter().map(|(min, max)| Aabb { min, max }).collect();
    obstacles.extend(map_boxes);
    let alpha = raw.penalty.alpha.unwrap_or(10.0);
    let alpha = number(loc, "penalty.alpha", alpha, alpha > 0.0, "it must be a number > 0")?;
    let (guess_accel, strategy) = initial_guess::<D>(loc, &raw.initial_guess)?;
    // The plane's visibility graph grows with the square of the corners; the lattice does not.
    if D == 2 && matches!(strategy, Strategy::Global { .. }) && obstacles.len() > MAX_ROUTE_OBSTACLES {
        return Err(loc.invalid(
            "initial_guess.strategy",
            format!(
                "\"global\" searches the free space of at most {MAX_ROUTE_OBSTACLES} obstacles, not {}; use \"multi-start\"",
                obstacles.len()
            ),
        ));
    }
    let formulation = formulation(loc, &raw.solver, steps)?;
    let mut warnings = Vec::new();
    let free = raw.horizon.free_time == Some(true);
    let (warm_start, from_csv) = match &raw.initial_guess.from_csv {
        Some(file) => {
            let (start, path) = initial_trajectory::<D>(loc, file, steps, dt, free, &mut warnings)?;
            (Some(start), Some(path))
        }
        None => (None, None),
    };
    let solver = solver_settings(loc, &raw.solver)?;
    let export = export_settings(loc, &raw.export)?;
    if D == 3 && export.altitude.is_some() {
        return Err(loc.invalid(
            "export.altitude",
            "has no effect on a 3D plan (start.position has 3 numbers): --export-crazyflie flies the plan's \
             own z; remove the key",
        ));
    }
    warnings.extend(yaw_warning(loc, &export));
    let mut body = super::body::body::<D>(loc, raw, &start_chain, &goal_chain, dt)?;
    warnings.append(&mut body.warnings);

    warnings.extend(endpoints_in_obstacles(loc, start.0, goal.0, &obstacles));
    let waypoints = waypoints::<D>(loc, raw, [start.0, goal.0], steps, &obstacles, &limits, &body)?;
    let sampling = crate::model::penalty_scale::Sampling {
        start: start.0,
        goal: goal.0,
        steps,
        samples_per_step,
        ensure_clearance: ensure_clearance.is_some(),
    };
    let through: Vec<[f64; D]> = waypoints.iter().map(|w| w.position).collect();
    for w in crate::model::penalty_scale::alpha_warnings(alpha, &obstacles, &sampling, &through) {
        warnings.push(format!("{}: {w}", loc.path.display()));
    }
    let (weights, goal_hard) = goal_hard(&raw.goal, weights);
    let free_time = free_time(loc, raw, steps, dt, formulation)?;
    // With free time a starting trajectory carries its segments' lengths after its stage vector
    // (each segment's mean interval of the CSV's t): the first guess of the lengths.
    let initial_trajectory = warm_start.map(|w| {
        let mut z = w.z;
        if free_time.is_some() {
            let mut knots = vec![0];
            knots.extend(waypoints.iter().map(|p| p.step));
            knots.push(steps);
            z.extend(knots.windows(2).map(|s| (w.times[s[1]] - w.times[s[0]]) / (s[1] - s[0]) as f64));
        }
        z
    });

    let problem = Problem {
        steps,
        dt,
        input,
        start: start_chain,
        goal: goal_chain,
        max_accel,
        limits,
        weights,
        obstacles,
        alpha,
        guess_accel,
        initial_trajectory,
        strategy,
        samples_per_step,
        ensure_clearance,
        goal_tolerance,
        goal_velocity_tolerance,
        formulation,
        solver,
        waypoints,
        goal_hard,
        vehicle_radius: body.radius,
        workspace: body.workspace,
        free_time,
        // A map's boxes are cells and their merges, small against the penalty's scale.
        normalize_penalty: raw.penalty.normalize.unwrap_or(map.is_some()),
    };
    Ok(Loaded { problem, warnings, from_csv, export, map })
}

/// `[map]` (`io::map`): the map's boxes, to append to `[[obstacles]]`, and what the summary
/// reports of it; a bad map file is the error of the key it is wrong in (`map.file` mostly).
fn map<const D: usize>(
    loc: &Locator<'_>,
    raw: &RawConfig,
) -> Result<(Vec<Aabb<D>>, Option<crate::io::map::MapInfo>), ConfigError> {
    let Some(m) = &raw.map else { return Ok((Vec::new(), None)) };
    let room = MAX_OBSTACLES.saturating_sub(raw.obstacles.len());
    let map = crate::io::map::load::<D>(loc.base, m, room).map_err(|e| loc.invalid(&e.key, e.message))?;
    Ok((map.boxes, Some(map.info)))
}

/// `horizon.free_time` with `horizon.min_duration`, `horizon.max_duration` and `weights.time`:
/// 0 ≤ min ≤ N·dt ≤ max (dt is the first guess), w_T ≥ 0; the bounds and the weight are refused
/// without free time (they would do nothing), and free time with single shooting (not built
/// for it).
fn free_time(
    loc: &Locator<'_>,
    raw: &RawConfig,
    steps: usize,
    dt: f64,
    formulation: Formulation,
) -> Result<Option<crate::model::free_time::FreeTime>, ConfigError> {
    let h = &raw.horizon;
    if h.free_time != Some(true) {
        for (key, given) in [
            ("horizon.min_duration", h.min_duration.is_some()),
            ("horizon.max_duration", h.max_duration.is_some()),
            ("weights.time", raw.weights.time.is_some_and(|w| w != 0.0)),
        ] {
            if given {
                return Err(
                    loc.invalid(key, "has no effect on a fixed grid: set horizon.free_time = true (or remove the key)")
                );
            }
        }
        return Ok(None);
    }
    if formulation == Formulation::SingleShooting {
        return Err(loc.invalid(
            "horizon.free_time",
            "is built for the multiple-shooting transcription only: remove solver.formulation = \"single-shooting\"",
        ));
    }
    let weight = raw.weights.time.unwrap_or(0.0);
    let weight = number(loc, "weights.time", weight, weight >= 0.0 && weight.is_finite(), "it must be a number >= 0")?;
    let first = steps as f64 * dt;
    let min = h.min_duration.unwrap_or(0.0);
    let min = number(loc, "horizon.min_duration", min, min >= 0.0 && min.is_finite(), "it must be a number >= 0")?;
    let max = match h.max_duration {
        Some(max) => number(loc, "horizon.max_duration", max, max > 0.0, "it must be a number > 0")?,
        None => f64::INFINITY,
    };
    if min > max {
        return Err(loc.invalid(
            "horizon.min_duration",
            format!("{} is above horizon.max_duration = {}", exact(min), exact(max)),
        ));
    }
    if first < min || first > max {
        return Err(loc.invalid(
            "horizon.dt",
            format!(
                "the first guess of the duration, horizon.steps × horizon.dt = {}, must lie within \
                 [horizon.min_duration, horizon.max_duration] = [{}, {}]",
                exact(first),
                exact(min),
                exact(max)
            ),
        ));
    }
    Ok(Some(crate::model::free_time::FreeTime { weight, min_duration: min, max_duration: max }))
}

/// `goal.hard` (default false), and the weights it leaves: with it the terminal state is held by
/// equality constraints and the terminal term is dropped (its weight set to 0).
fn goal_hard(goal: &RawGoal, weights: Weights) -> (Weights, bool) {
    match goal.hard {
        Some(true) => (Weights { terminal: 0.0, ..weights }, true),
        _ => (weights, false),
    }
}

/// `[[waypoints]]` in `D` dimensions: `position` (D numbers, outside every obstacle), `velocity`
/// (D numbers within `limits.max_velocity` and `limits.max_speed`) and `step`, the knots laid
/// out by `waypoints::resolve_steps` (strictly increasing in 1..N−1).
fn waypoints<const D: usize>(
    loc: &Locator<'_>,
    raw: &RawConfig,
    [start, goal]: [[f64; D]; 2],
    steps: usize,
    obstacles: &[Aabb<D>],
    limits: &Limits<D>,
    body: &super::body::Body<D>,
) -> Result<Vec<Waypoint<D>>, ConfigError> {
    let (mut positions, mut velocities, mut given) = (Vec::new(), Vec::new(), Vec::new());
    for (i, w) in raw.waypoints.iter().enumerate() {
        let key = |name: &str| format!("waypoints.{i}.{name}");
        let p: [f64; D] = vector(loc, &key("position"), &w.position)?;
        let r = body.radius;
        if let Some((o, b)) = obstacles.iter().enumerate().find(|(_, b)| b.signed_distance(p) < r) {
            let what = if b.signed_distance(p) < 0.0 {
                "is inside".to_string()
            } else {
                format!("is closer than vehicle.radius = {} m to", crate::human::exact(r))
            };
            return Err(loc.invalid(
                &key("position"),
                format!(
                    "{p:?} {what} obstacle {o} ({:?} to {:?}); a waypoint is passed exactly, so the body there \
                     must be in free space",
                    b.min, b.max
                ),
            ));
        }
        if let Some(w) = &body.workspace {
            // for_centre is Some: body::body refused a workspace with no room for the centre.
            if let Some(room) = w.for_centre(r).filter(|c| (0..D).any(|i| p[i] < c.min[i] || p[i] > c.max[i])) {
                return Err(loc.invalid(
                    &key("position"),
                    format!(
                        "{p:?} is outside the workspace {:?} to {:?}{}: the centre must stay in {:?} to {:?}; \
                         move the waypoint or widen [workspace]",
                        w.min,
                        w.max,
                        if r > 0.0 {
                            format!(" less vehicle.radius = {} m", crate::human::exact(r))
                        } else {
                            String::new()
                        },
                        room.min,
                        room.max
                    ),
                ));
            }
        }
        let v: Option<[f64; D]> = match &w.velocity {
            Some(v) => Some(vector(loc, &key("velocity"), v)?),
            None => None,
        };
        if let Some(v) = v {
            let over_axis = limits.max_velocity.is_some_and(|m| (0..D).any(|c| v[c].abs() > m[c]));
            let over_speed = limits.max_speed.is_some_and(|s| crate::model::kinematics::length(v) > s);
            if over_axis || over_speed {
                let limit = if over_axis { "limits.max_velocity" } else { "limits.max_speed" };
                return Err(
                    loc.invalid(&key("velocity"), format!("{v:?} exceeds {limit}; no trajectory could pass it"))
                );
            }
        }
        let step = w.step.map(|k| usize::try_from(k).unwrap_or(usize::MAX));
        positions.push(p);
        velocities.push(v);
        given.push(step);
    }
    let knots = resolve_steps(start, goal, &positions, &given, steps).map_err(|e| {
        let key = match e {
            StepError::NoRoom { index, .. } => format!("waypoints.{index}"),
            _ => format!("waypoints.{}.step", e.index()),
        };
        loc.invalid(&key, e.to_string())
    })?;
    Ok((0..positions.len())
        .map(|i| Waypoint { position: positions[i], velocity: velocities[i], step: knots[i] })
        .collect())
}

/// `initial_guess.from_csv` (or `--init`) of a `D`-dimensional plan: the trajectory and the
/// absolute path it was read from; ignored columns are a warning. The plane's reader
/// (`warm_start`) and the generic one (`compare::read_warm_start`, used in 3D) check the same.
fn initial_trajectory<const D: usize>(
    loc: &Locator<'_>,
    file: &std::path::Path,
    steps: usize,
    dt: f64,
    free_time: bool,
    warnings: &mut Vec<String>,
) -> Result<(crate::io::compare::WarmStart, std::path::PathBuf), ConfigError> {
    if D == 2 {
        return warm_start::initial_trajectory(loc, file, steps, dt, free_time, warnings);
    }
    const KEY: &str = "initial_guess.from_csv";
    let path = if file.is_relative() { loc.base.join(file) } else { file.to_path_buf() };
    let (start, ignored) =
        crate::io::compare::read_warm_start::<D>(&path, steps, dt, free_time, KEY).map_err(|e| loc.invalid(KEY, e))?;
    warnings.extend(ignored);
    let absolute = std::path::absolute(&path).map_err(|e| loc.invalid(KEY, format!("{}: {e}", path.display())))?;
    Ok((start, absolute))
}

/// `[horizon]`: `steps` from 1 to `MAX_STEPS`, `dt` seconds > 0.
fn horizon(loc: &Locator<'_>, raw: &RawHorizon) -> Result<(usize, f64), ConfigError> {
    let steps = raw.steps;
    if steps == 0 || steps > MAX_STEPS as u64 {
        return Err(loc.invalid(
            "horizon.steps",
            format!("{steps} is out of range; it must be an integer from 1 to {MAX_STEPS}"),
        ));
    }
    let dt = number(loc, "horizon.dt", raw.dt, raw.dt > 0.0, "it must be a number of seconds > 0")?;
    Ok((steps as usize, dt))
}

/// `goal.tolerance` and `goal.velocity_tolerance`, defaults filled in, both >= 0.
fn goal_tolerances(loc: &Locator<'_>, goal: &RawGoal) -> Result<(f64, f64), ConfigError> {
    let tolerance = goal.tolerance.unwrap_or(0.05);
    let tolerance = number(loc, "goal.tolerance", tolerance, tolerance >= 0.0, "it must be a distance in metres >= 0")?;
    let velocity_tolerance = goal.velocity_tolerance.unwrap_or(DEFAULT_GOAL_VELOCITY_TOLERANCE);
    let velocity_tolerance = number(
        loc,
        "goal.velocity_tolerance",
        velocity_tolerance,
        velocity_tolerance >= 0.0,
        "it must be a speed in metres per second >= 0",
    )?;
    Ok((tolerance, velocity_tolerance))
}

/// `[weights]`: four numbers >= 0 and the scale, `"per-step"` (the default) or `"per-second"`.
fn weights(loc: &Locator<'_>, w: &RawWeights) -> Result<Weights, ConfigError> {
    let weight = |key: &str, v: f64| number(loc, key, v, v >= 0.0, "weights must be numbers >= 0");
    let scale = match w.scale.as_deref() {
        None | Some("per-step") => CostScale::PerStep,
        Some("per-second") => CostScale::PerSecond,
        Some(other) => {
            return Err(loc.invalid(
                "weights.scale",
                format!("\"{other}\" is not a scale; use \"per-step\" (the default) or \"per-second\""),
            ));
        }
    };
    Ok(Weights {
        control: weight("weights.control", w.control)?,
        smoothness: weight("weights.smoothness", w.smoothness)?,
        terminal: weight("weights.terminal", w.terminal)?,
        obstacle: weight("weights.obstacle", w.obstacle)?,
        scale,
    })
}

/// `[export]`: `altitude` and `yaw` finite, `max_pieces` at least 1 (whether the export can be
/// written is decided with `--export-crazyflie`, by `crazyflie::Export::new`).
fn export_settings(loc: &Locator<'_>, raw: &RawExport) -> Result<ExportSettings, ConfigError> {
    let altitude = match raw.altitude {
        // Below z = 0 is under the floor of a lab's frame: refused rather than flown.
        Some(a) => Some(number(
            loc,
            "export.altitude",
            a,
            a >= 0.0,
            "it must be a height in metres >= 0 (z = 0 is the floor)",
        )?),
        None => None,
    };
    let yaw = raw.yaw.unwrap_or(0.0);
    let yaw = number(loc, "export.yaw", yaw, true, "it must be an angle in radians")?;
    let max_pieces = raw.max_pieces.unwrap_or(DEFAULT_MAX_PIECES as u64);
    if max_pieces == 0 || max_pieces > usize::MAX as u64 {
        return Err(
            loc.invalid("export.max_pieces", format!("{max_pieces} is out of range; it must be an integer >= 1"))
        );
    }
    Ok(ExportSettings { altitude, yaw, max_pieces: max_pieces as usize })
}

/// The penalty's size: the obstacle count, `penalty.samples_per_step` (1 to
/// `MAX_SAMPLES_PER_STEP`), their product with the steps, and `penalty.ensure_clearance` >= 0.
fn penalty_sampling(
    loc: &Locator<'_>,
    raw: &RawPenalty,
    obstacle_count: usize,
    steps: usize,
) -> Result<(usize, Option<f64>), ConfigError> {
    if obstacle_count > MAX_OBSTACLES {
        return Err(
            loc.invalid("obstacles", format!("{obstacle_count} obstacles given; at most {MAX_OBSTACLES} are accepted"))
        );
    }
    let samples = raw.samples_per_step.unwrap_or(1);
    if samples == 0 || samples > MAX_SAMPLES_PER_STEP as u64 {
        return Err(loc.invalid(
            "penalty.samples_per_step",
            format!("{samples} is out of range; it must be an integer from 1 to {MAX_SAMPLES_PER_STEP}"),
        ));
    }
    let samples_per_step = samples as usize;
    let terms = steps.saturating_mul(obstacle_count).saturating_mul(samples_per_step);
    if terms > MAX_PENALTY_TERMS {
        return Err(loc.invalid(
            "obstacles",
            format!(
                "horizon.steps × obstacles × penalty.samples_per_step = {steps} × {obstacle_count} × {samples_per_step} exceeds the limit of {MAX_PENALTY_TERMS} penalty terms"
            ),
        ));
    }
    let ensure_clearance = match raw.ensure_clearance {
        Some(m) => Some(number(loc, "penalty.ensure_clearance", m, m >= 0.0, "it must be a margin in metres >= 0")?),
        None => None,
    };
    Ok((samples_per_step, ensure_clearance))
}

/// An obstacle's `min` and `max` corners in `D` dimensions.
type Corners<const D: usize> = ([f64; D], [f64; D]);

/// `[[obstacles]]` in `D` dimensions: axis-aligned boxes, `min` < `max` in every coordinate.
fn boxes<const D: usize>(loc: &Locator<'_>, raw: &[RawObstacle]) -> Result<Vec<Corners<D>>, ConfigError> {
    let mut boxes = Vec::with_capacity(raw.len());
    // D finite numbers each, checked without building the keys (a map's 10⁵ boxes); `vector`
    // names what is wrong otherwise.
    let plain =
        |v: &[f64]| -> Option<[f64; D]> { v.try_into().ok().filter(|a: &[f64; D]| a.iter().all(|x| x.is_finite())) };
    for (i, o) in raw.iter().enumerate() {
        let min: [f64; D] = match plain(&o.min) {
            Some(min) => min,
            None => vector(loc, &format!("obstacles.{i}.min"), &o.min)?,
        };
        let max: [f64; D] = match plain(&o.max) {
            Some(max) => max,
            None => vector(loc, &format!("obstacles.{i}.max"), &o.max)?,
        };
        if !(0..D).all(|axis| min[axis] < max[axis]) {
            let every = if D == 2 { "both coordinates" } else { "all three coordinates" };
            return Err(loc.invalid(
                &format!("obstacles.{i}"),
                format!("min {min:?} must be below max {max:?} in {every} (min < max)"),
            ));
        }
        boxes.push((min, max));
    }
    Ok(boxes)
}

/// `[initial_guess]` but `from_csv`: the bang-bang acceleration and the strategy.
fn initial_guess<const D: usize>(
    loc: &Locator<'_>,
    raw: &RawInitialGuess,
) -> Result<([f64; D], Strategy), ConfigError> {
    let guess_accel = match &raw.accel {
        Some(a) => vector(loc, "initial_guess.accel", a)?,
        None => [1.5; D],
    };
    let strategy = match raw.strategy.as_deref() {
        None | Some("bang-bang") => Strategy::BangBang,
        Some("multi-start") => Strategy::MultiStart,
        Some("global") => {
            let routes = raw.routes.unwrap_or(DEFAULT_ROUTES as i64);
            if !(1..=MAX_ROUTES as i64).contains(&routes) {
                return Err(loc.invalid(
                    "initial_guess.routes",
                    format!("{routes} routes: it must be an integer from 1 to {MAX_ROUTES}"),
                ));
            }
            Strategy::Global { routes: routes as usize }
        }
        Some(other) => {
            return Err(loc.invalid(
                "initial_guess.strategy",
                format!(
                    "\"{other}\" is not a strategy; use \"bang-bang\" (the default), \"multi-start\" or \"global\""
                ),
            ));
        }
    };
    if raw.routes.is_some() && !matches!(strategy, Strategy::Global { .. }) {
        return Err(loc.invalid(
            "initial_guess.routes",
            "only \"global\" tries routes; set initial_guess.strategy = \"global\" or remove the key".to_string(),
        ));
    }
    Ok((guess_accel, strategy))
}

/// `solver.formulation`, and single shooting's horizon limit.
fn formulation(loc: &Locator<'_>, raw: &RawSolver, steps: usize) -> Result<Formulation, ConfigError> {
    let formulation = match raw.formulation.as_deref() {
        None | Some("multiple-shooting") => Formulation::MultipleShooting,
        Some("single-shooting") => Formulation::SingleShooting,
        Some(other) => {
            return Err(loc.invalid(
                "solver.formulation",
                format!(
                    "\"{other}\" is not a formulation; use \"multiple-shooting\" (the default) or \"single-shooting\""
                ),
            ));
        }
    };
    if formulation == Formulation::SingleShooting && steps > MAX_SINGLE_SHOOTING_STEPS {
        return Err(loc.invalid(
            "solver.formulation",
            format!(
                "\"single-shooting\" is limited to horizon.steps <= {MAX_SINGLE_SHOOTING_STEPS} (its Hessian is dense); \
                 this config has {steps}: use \"multiple-shooting\""
            ),
        ));
    }
    Ok(formulation)
}

/// `[solver]` but `formulation`: `tol` > 0, `print_level` 0..12, and the `[solver.ipopt]` table.
fn solver_settings(loc: &Locator<'_>, raw: &RawSolver) -> Result<SolverSettings, ConfigError> {
    let tol = raw.tol.unwrap_or(1e-8);
    let tol = number(loc, "solver.tol", tol, tol > 0.0, "it must be a number > 0")?;
    let print_level = raw.print_level.unwrap_or(0);
    if print_level > 12 {
        return Err(loc.invalid("solver.print_level", format!("{print_level} is out of range; it must be 0..12")));
    }
    let ipopt = match &raw.ipopt {
        Some(table) => pass_through_options(loc, table)?,
        None => Vec::new(),
    };
    Ok(SolverSettings { max_iter: raw.max_iter.unwrap_or(1000), tol, print_level: print_level as u8, ipopt })
}

/// A warning for each obstacle the start or the goal lies in (a point on a face two obstacles
/// share is inside both).
fn endpoints_in_obstacles<const D: usize>(
    loc: &Locator<'_>,
    start: [f64; D],
    goal: [f64; D],
    obstacles: &[Aabb<D>],
) -> Vec<String> {
    use crate::model::union::{Union, box_signed_distance};
    // Only the boxes that hold the point (closed) can have it inside or on a face: those the
    // boxes' hierarchy finds (shared with the solve's), or all of a few.
    let holding = |p: [f64; D]| -> Vec<usize> {
        if obstacles.len() < 64 {
            return (0..obstacles.len()).collect();
        }
        let (lo, hi): (Vec<_>, Vec<_>) = obstacles.iter().map(|r| (r.min, r.max)).unzip();
        let mut out = Vec::new();
        crate::model::box_index::BoxIndex::shared(&lo, &hi).overlapping(p, p, &mut out);
        out
    };
    let candidates = [holding(start), holding(goal)];
    // Inside box i is distance < 0 to it, or on its face (distance 0) with the union's depth
    // > 0 there: the union's k-d tree (linear in the map, and built again for the solve) is
    // needed only for an endpoint on some face.
    let on_a_face = |p: [f64; D], near: &[usize]| {
        near.iter().any(|&i| box_signed_distance(p, &obstacles[i].min, &obstacles[i].max) == 0.0)
    };
    let union = (on_a_face(start, &candidates[0]) || on_a_face(goal, &candidates[1])).then(|| Union::new(obstacles));
    let inside = |p: [f64; D], i: usize, r: &Aabb<D>| match &union {
        Some(u) => u.obstacle_distance(p, i) < 0.0,
        None => box_signed_distance(p, &r.min, &r.max) < 0.0,
    };
    let mut warnings = Vec::new();
    for ((name, p), near) in [("start", start), ("goal", goal)].into_iter().zip(&candidates) {
        for (i, r) in near.iter().map(|&i| (i, &obstacles[i])) {
            if inside(p, i, r) {
                warnings.push(format!(
                    "{}: {name}.position {p:?} is inside obstacle {i} ({:?} to {:?}); {}",
                    loc.path.display(),
                    r.min,
                    r.max,
                    endpoint_inside(name)
                ));
            }
        }
    }
    warnings
}

/// What an endpoint inside an obstacle means, for its warning: a start inside makes every path
/// collide; a goal inside cannot be reached by a clear path, so the plan trades the two (the
/// result may be clear and miss the goal, or reach it and collide).
fn endpoint_inside(name: &str) -> &'static str {
    if name == "start" {
        "the path starts inside it, so it cannot be clear"
    } else {
        "a path that reaches it cannot be clear: expect the goal to be missed, or the path to collide"
    }
}

/// A warning for an `export.yaw` that looks like degrees: the heading is in radians, and a
/// magnitude above 2π is a full turn or more.
fn yaw_warning(loc: &Locator<'_>, export: &ExportSettings) -> Option<String> {
    let yaw = export.yaw;
    (yaw.abs() > std::f64::consts::TAU).then(|| {
        format!(
            "{}: export.yaw = {} is more than 2π: it is in radians ({} rad is {}°); for {}° write export.yaw = {}",
            loc.path.display(),
            exact(yaw),
            exact(yaw),
            crate::human::fixed(yaw.to_degrees(), 1),
            exact(yaw),
            crate::human::fixed(yaw.to_radians(), 6)
        )
    })
}

/// Checks one number: finite, and within what `allowed` describes.
pub(super) fn number(loc: &Locator<'_>, key: &str, value: f64, ok: bool, allowed: &str) -> Result<f64, ConfigError> {
    if !value.is_finite() {
        return Err(loc.invalid(key, format!("{value} is not a finite number; {allowed}")));
    }
    if !ok {
        return Err(loc.invalid(key, format!("{} is out of range; {allowed}", exact(value))));
    }
    Ok(value)
}

/// Checks a vector of `D` finite numbers, `D` the problem's dimension (the length of
/// `start.position`, which the message names when the lengths disagree).
pub(super) fn vector<const D: usize>(loc: &Locator<'_>, key: &str, values: &[f64]) -> Result<[f64; D], ConfigError> {
    let names = ["x", "y", "z"].iter().take(D).copied().collect::<Vec<_>>().join(", ");
    let array: [f64; D] = values.try_into().map_err(|_| {
        loc.invalid(
            key,
            format!(
                "has {}; it must be an array of {D} numbers [{names}], as start.position has {D} \
                 (its length sets the dimension of the problem)",
                count(values.len())
            ),
        )
    })?;
    for (i, &v) in array.iter().enumerate() {
        if !v.is_finite() {
            return Err(loc.invalid(&format!("{key}.{i}"), format!("{v} is not a finite number")));
        }
    }
    Ok(array)
}

/// `NAME.position` and `NAME.velocity` (default at rest) in `D` dimensions.
fn endpoint<const D: usize>(
    loc: &Locator<'_>,
    name: &str,
    position: &[f64],
    velocity: &Option<Vec<f64>>,
) -> Result<([f64; D], [f64; D]), ConfigError> {
    let p: [f64; D] = vector(loc, &format!("{name}.position"), position)?;
    let v: [f64; D] = match velocity {
        Some(v) => vector(loc, &format!("{name}.velocity"), v)?,
        None => [0.0; D],
    };
    Ok((p, v))
}

/// `model.input` (default `"acceleration"`, the seed's double integrator).
fn model_input(loc: &Locator<'_>, raw: &RawConfig) -> Result<Input, ConfigError> {
    match raw.model.input.as_deref() {
        None | Some("acceleration") => Ok(Input::Acceleration),
        Some("jerk") => Ok(Input::Jerk),
        Some("snap") => Ok(Input::Snap),
        Some(other) => Err(loc.invalid(
            "model.input",
            format!("\"{other}\" is not a model input; use \"acceleration\" (the default), \"jerk\" or \"snap\""),
        )),
    }
}

/// `limits.max_jerk` (a number or one per axis, > 0): the input's box with jerk input, the
/// state's jerk with snap; refused with acceleration input (its jerk is not defined: the
/// acceleration steps).
fn max_jerk<const D: usize>(loc: &Locator<'_>, raw: &RawLimits, input: Input) -> Result<Option<[f64; D]>, ConfigError> {
    let Some(value) = &raw.max_jerk else { return Ok(None) };
    if input == Input::Acceleration {
        return Err(loc.invalid(
            "limits.max_jerk",
            "needs model.input = \"jerk\" or \"snap\": with acceleration input the acceleration steps between \
             knots and has no jerk to bound",
        ));
    }
    Ok(Some(per_axis_limit(loc, "limits.max_jerk", value, "j")?))
}

/// The full state chain of `start` or `goal` for `input`: position and velocity, then
/// `<name>.acceleration` (jerk and snap, default 0) and `<name>.jerk` (snap, default 0), each D
/// numbers within its limit; either key where the model has no such state is refused.
fn chain<const D: usize>(
    loc: &Locator<'_>,
    input: Input,
    (acceleration, jerk, name): (&Option<Vec<f64>>, &Option<Vec<f64>>, &str),
    (p, v): ([f64; D], [f64; D]),
    max_accel: &[f64; D],
    limits: &Limits<D>,
) -> Result<State<D>, ConfigError> {
    let order = input.order();
    let mut links = vec![p, v];
    for (r, value, key, bound) in
        [(2, acceleration, "acceleration", Some(*max_accel)), (3, jerk, "jerk", limits.max_jerk)]
    {
        let full = format!("{name}.{key}");
        match value {
            Some(_) if r >= order => {
                let needs = if r == 2 { "\"jerk\" or \"snap\"" } else { "\"snap\"" };
                return Err(loc.invalid(
                    &full,
                    format!(
                        "is a state of the model only with model.input = {needs}; with \"{}\" input the {key} \
                         is {}: remove the key",
                        input.name(),
                        if r == order { "the control the planner chooses" } else { "not defined" }
                    ),
                ));
            }
            None if r >= order => {}
            _ => {
                let x: [f64; D] = match value {
                    Some(x) => vector(loc, &full, x)?,
                    None => [0.0; D],
                };
                if let Some(b) = bound
                    && let Some(i) = (0..D).find(|&i| x[i].abs() > b[i])
                {
                    let limit = if r == 2 { "limits.max_accel" } else { "limits.max_jerk" };
                    return Err(loc.invalid(
                        &full,
                        format!(
                            "{x:?} exceeds {limit} on axis {i} ({} > {}): no trajectory can keep it",
                            exact(x[i].abs()),
                            exact(b[i])
                        ),
                    ));
                }
                let norm = crate::model::kinematics::length(x);
                if r == 2
                    && let Some(a) = limits.max_accel_norm
                    && norm > a
                {
                    return Err(loc.invalid(
                        &full,
                        format!(
                            "{x:?} exceeds limits.max_accel_norm (|a| = {} > {}): no trajectory can keep it",
                            exact(norm),
                            exact(a)
                        ),
                    ));
                }
                links.push(x);
            }
        }
    }
    Ok(State::from_links(&links))
}

/// The interior Bézier control points a jerk or snap chain's limits bound (`bezier_rows`,
/// `limit_rows`) that the end states fix: every point of the first step's velocity (and with
/// snap acceleration) polynomial is a combination of the start's links, and the last step's
/// points near its end are combinations of the goal's links that are pinned (`goal.acceleration`,
/// `goal.jerk`; all of them with `goal.hard`). A fixed point beyond `limits.max_velocity`,
/// `limits.max_accel`, `limits.max_speed` or `limits.max_accel_norm` makes the NLP infeasible
/// although the knots are within the limits: refused, naming the highest link the point uses.
/// Not with `horizon.free_time`: there the points move with the first step's length h, and as h
/// shrinks they tend to the knot values, which are within the limits, so a feasible h exists.
fn fixed_control_points<const D: usize>(
    loc: &Locator<'_>,
    input: Input,
    dt: Option<f64>,
    (start, goal, hard): (&State<D>, &State<D>, bool),
    max_accel: &[f64; D],
    limits: &Limits<D>,
) -> Result<(), ConfigError> {
    let order = input.order();
    let Some(dt) = dt.filter(|_| order >= 3) else {
        return Ok(());
    };
    // Per limited link r: the key, the per-axis box, the norm bound.
    let links = [
        (1, "limits.max_velocity", limits.max_velocity, limits.max_speed.map(|s| ("limits.max_speed", s))),
        (2, "limits.max_accel", Some(*max_accel), limits.max_accel_norm.map(|a| ("limits.max_accel_norm", a))),
    ];
    for (r, box_key, bound, norm) in links {
        let n = order - r;
        for (end, x) in [("start", start), ("goal", goal)] {
            for i in 1..n {
                // From the start b_i = Σ_{m ≤ i} w_m x_{r+m}; from the end b_{n−i} the same with
                // (−1)^m, fixed by the goal when its links r..r+i are pinned.
                if end == "goal" && !hard && r < 2 {
                    continue;
                }
                let weights = crate::transcription::bezier_rows::control_point_weights(n, i, dt);
                let sign = |m: usize| if end == "goal" && m % 2 == 1 { -1.0 } else { 1.0 };
                let b: [f64; D] =
                    std::array::from_fn(|c| weights.iter().enumerate().map(|(m, w)| sign(m) * w * x[r + m][c]).sum());
                let key = format!("{end}.{}", if r + i >= 3 { "jerk" } else { "acceleration" });
                let step = if end == "start" { "first" } else { "last" };
                let link_name = if r == 1 { "velocity" } else { "acceleration" };
                let over =
                    bound.and_then(|bound| (0..D).find(|&c| b[c].abs() > bound[c]).map(|c| (box_key, c, bound[c])));
                if let Some((limit, c, value)) = over {
                    return Err(loc.invalid(
                        &key,
                        format!(
                            "fixes a Bézier control point of the {step} step's {link_name} at {b:?}, beyond {limit} on \
                             axis {c} ({} > {}): the limit holds on those points, so no trajectory can keep it",
                            exact(b[c].abs()),
                            exact(value)
                        ),
                    ));
                }
                if let Some((limit, bound)) = norm {
                    let length = crate::model::kinematics::length(b);
                    if length > bound {
                        return Err(loc.invalid(
                            &key,
                            format!(
                                "fixes a Bézier control point of the {step} step's {link_name} at {b:?}, beyond {limit} \
                                 (norm {} > {}): the limit holds on those points, so no trajectory can keep it",
                                exact(length),
                                exact(bound)
                            ),
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// The number of axes in words, for messages.
fn axes_in_words(d: usize) -> &'static str {
    ["no", "one", "two", "three"].get(d).copied().unwrap_or("DIM")
}

/// A per-axis limit: a number > 0 (the same on every axis) or an array of `D` numbers > 0,
/// `prefix` naming its components (`a` gives [ax, ay] in 2D, [ax, ay, az] in 3D).
fn per_axis_limit<const D: usize>(
    loc: &Locator<'_>,
    key: &str,
    value: &toml::Value,
    prefix: &str,
) -> Result<[f64; D], ConfigError> {
    let names: Vec<String> = ["x", "y", "z"].iter().take(D).map(|axis| format!("{prefix}{axis}")).collect();
    let allowed =
        format!("it must be a number > 0 or an array [{}] of {} numbers > 0", names.join(", "), axes_in_words(D));
    let as_number = |v: &toml::Value| match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    let bound: [f64; D] = match value {
        toml::Value::Array(items) if items.len() == D => {
            let numbers: Option<Vec<f64>> = items.iter().map(as_number).collect();
            match numbers {
                Some(numbers) => std::array::from_fn(|i| numbers[i]),
                None => return Err(loc.invalid(key, format!("holds a non-number; {allowed}"))),
            }
        }
        toml::Value::Array(items) => {
            let count = items.len();
            let what = if count == 1 { "1 value".to_string() } else { format!("{count} values") };
            return Err(loc.invalid(
                key,
                format!("has {what}, but this is a {D}D problem (start.position has {D} numbers); {allowed}"),
            ));
        }
        other => match as_number(other) {
            Some(a) => [a; D],
            None => return Err(loc.invalid(key, format!("is {}; {allowed}", other.type_str()))),
        },
    };
    for a in bound {
        number(loc, key, a, a > 0.0, &allowed)?;
    }
    Ok(bound)
}

/// `limits.max_velocity` (per axis, `D` of them), `limits.max_speed` and
/// `limits.max_accel_norm`, checked as [`limits`] describes against the start velocity `v`.
fn other_limits<const D: usize>(loc: &Locator<'_>, raw: &RawLimits, v: &[f64; D]) -> Result<Limits<D>, ConfigError> {
    let max_velocity = match &raw.max_velocity {
        Some(value) => Some(per_axis_limit(loc, "limits.max_velocity", value, "v")?),
        None => None,
    };
    let positive = |key: &str, value: Option<f64>, unit: &str| -> Result<Option<f64>, ConfigError> {
        match value {
            Some(v) => Ok(Some(number(loc, key, v, v > 0.0, &format!("it must be a number of {unit} > 0"))?)),
            None => Ok(None),
        }
    };
    let max_speed = positive("limits.max_speed", raw.max_speed, "m/s")?;
    let max_accel_norm = positive("limits.max_accel_norm", raw.max_accel_norm, "m/s²")?;
    let limits = Limits { max_velocity, max_speed, max_accel_norm, max_jerk: None };
    if let Some((key, reached, limit)) = limits.velocity_violation(v) {
        let what = if key == "limits.max_speed" { "speed" } else { "largest velocity component" };
        return Err(loc.invalid(
            key,
            format!(
                "start.velocity {v:?} already exceeds it ({what} {} m/s > {} m/s), so no trajectory can keep it; \
                 raise the limit or lower start.velocity (|start.velocity| = {} m/s)",
                exact(reached),
                exact(limit),
                exact(norm(v))
            ),
        ));
    }
    Ok(limits)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use crate::model::clearance::Rect;

    // The 2D checks as the tests below have always called them, through the generic ones.

    /// A 2D start or goal state (px, py, vx, vy).
    fn state(
        loc: &Locator<'_>,
        name: &str,
        position: &[f64],
        velocity: &Option<Vec<f64>>,
    ) -> Result<[f64; 4], ConfigError> {
        let (p, v) = endpoint::<2>(loc, name, position, velocity)?;
        Ok([p[0], p[1], v[0], v[1]])
    }

    fn max_accel(loc: &Locator<'_>, value: &toml::Value) -> Result<[f64; 2], ConfigError> {
        per_axis_limit(loc, "limits.max_accel", value, "a")
    }

    fn limits(loc: &Locator<'_>, raw: &RawLimits, start: &[f64; 4]) -> Result<Limits, ConfigError> {
        other_limits(loc, raw, &[start[2], start[3]])
    }

    fn obstacles(loc: &Locator<'_>, raw: &[RawObstacle]) -> Result<Vec<Rect>, ConfigError> {
        Ok(boxes::<2>(loc, raw)?.into_iter().map(|(min, max)| Rect { min, max }).collect())
    }

    use super::*;

    /// A locator for a config without text: every origin is unknown.
    fn no_file() -> Locator<'static> {
        Locator { path: Path::new("c.toml"), base: Path::new(""), text: "", overrides: &[] }
    }

    /// The key and message of an `Invalid` error.
    fn refused<T: std::fmt::Debug>(result: Result<T, ConfigError>) -> (String, String) {
        match result {
            Err(ConfigError::Invalid { key, message, .. }) => (key, message),
            other => panic!("not an Invalid error: {other:?}"),
        }
    }

    /// Free time with each model input: allowed with the box limits, the norm limits and
    /// `[workspace]`.
    #[test]
    fn free_time_takes_every_input_and_the_workspace() {
        let raw = |limits: &str| -> RawConfig {
            toml::from_str(&format!(
                "[horizon]\nsteps = 10\ndt = 0.2\nfree_time = true\n[start]\nposition = [0, 0]\n\
                 [goal]\nposition = [1, 1]\n[weights]\ncontrol = 1\nsmoothness = 0\nterminal = 1\nobstacle = 0\n\
                 [limits]\nmax_accel = 2\n{limits}[workspace]\nmin = [-1, -1]\nmax = [2, 2]\n"
            ))
            .unwrap()
        };
        let ms = Formulation::MultipleShooting;
        for limits in ["max_velocity = 1\n", "max_accel_norm = 1\n", "max_speed = 1\n"] {
            assert!(free_time(&no_file(), &raw(limits), 10, 0.2, ms).unwrap().is_some(), "{limits}");
        }
    }

    fn horizon_of(steps: u64, dt: f64) -> Result<(usize, f64), ConfigError> {
        horizon(&no_file(), &RawHorizon { steps, dt, free_time: None, min_duration: None, max_duration: None })
    }

    #[test]
    fn horizon_steps_run_from_1_to_the_maximum() {
        let out_of_range = |n: u64| format!("{n} is out of range; it must be an integer from 1 to 100000");
        assert_eq!(refused(horizon_of(0, 0.1)), ("horizon.steps".into(), out_of_range(0)));
        assert_eq!(horizon_of(1, 0.1).unwrap(), (1, 0.1));
        assert_eq!(horizon_of(100_000, 0.1).unwrap(), (100_000, 0.1));
        assert_eq!(refused(horizon_of(100_001, 0.1)), ("horizon.steps".into(), out_of_range(100_001)));
        assert_eq!(refused(horizon_of(u64::MAX, 0.1)).0, "horizon.steps");
    }

    #[test]
    fn horizon_dt_is_a_finite_number_above_zero() {
        let allowed = "it must be a number of seconds > 0";
        assert_eq!(refused(horizon_of(10, 0.0)), ("horizon.dt".into(), format!("0 is out of range; {allowed}")));
        assert_eq!(refused(horizon_of(10, -0.5)).1, format!("-0.5 is out of range; {allowed}"));
        assert_eq!(refused(horizon_of(10, -1e-300)).1, format!("-1e-300 is out of range; {allowed}"));
        assert_eq!(refused(horizon_of(10, f64::NAN)).1, format!("NaN is not a finite number; {allowed}"));
        assert_eq!(refused(horizon_of(10, f64::INFINITY)).1, format!("inf is not a finite number; {allowed}"));
        assert_eq!(horizon_of(10, 1e-300).unwrap(), (10, 1e-300));
    }

    fn goal(tolerance: Option<f64>, velocity_tolerance: Option<f64>) -> RawGoal {
        RawGoal {
            position: vec![0.0, 0.0],
            velocity: None,
            acceleration: None,
            jerk: None,
            tolerance,
            velocity_tolerance,
            hard: None,
        }
    }

    #[test]
    fn goal_tolerances_default_and_are_at_least_zero() {
        assert_eq!(goal_tolerances(&no_file(), &goal(None, None)).unwrap(), (0.05, DEFAULT_GOAL_VELOCITY_TOLERANCE));
        assert_eq!(goal_tolerances(&no_file(), &goal(Some(0.0), Some(0.0))).unwrap(), (0.0, 0.0));
        assert_eq!(
            refused(goal_tolerances(&no_file(), &goal(Some(-1e-9), None))),
            ("goal.tolerance".into(), "-1e-9 is out of range; it must be a distance in metres >= 0".into())
        );
        assert_eq!(
            refused(goal_tolerances(&no_file(), &goal(None, Some(-0.25)))),
            (
                "goal.velocity_tolerance".into(),
                "-0.25 is out of range; it must be a speed in metres per second >= 0".into()
            )
        );
        assert_eq!(refused(goal_tolerances(&no_file(), &goal(Some(f64::NAN), None))).0, "goal.tolerance");
    }

    #[test]
    fn endpoints_are_two_finite_numbers_and_an_optional_velocity() {
        assert_eq!(state(&no_file(), "start", &[1.0, 2.0], &None).unwrap(), [1.0, 2.0, 0.0, 0.0]);
        assert_eq!(state(&no_file(), "goal", &[1.0, 2.0], &Some(vec![3.0, 4.0])).unwrap(), [1.0, 2.0, 3.0, 4.0]);
        let as_start = "as start.position has 2 (its length sets the dimension of the problem)";
        assert_eq!(
            refused(state(&no_file(), "goal", &[1.0], &None)),
            ("goal.position".into(), format!("has 1 number; it must be an array of 2 numbers [x, y], {as_start}"))
        );
        assert_eq!(
            refused(state(&no_file(), "goal", &[1.0, 2.0], &Some(vec![0.0, 0.0, 0.0]))),
            ("goal.velocity".into(), format!("has 3 numbers; it must be an array of 2 numbers [x, y], {as_start}"))
        );
        assert_eq!(
            refused(state(&no_file(), "goal", &[1.0, f64::INFINITY], &None)),
            ("goal.position.1".into(), "inf is not a finite number".into())
        );
    }

    /// A valid 3D config with `extra` appended (a key given twice is a TOML error, so the
    /// variations replace whole lines instead).
    fn spatial_text(replace: &[(&str, &str)]) -> String {
        let mut text = "[horizon]\nsteps = 10\ndt = 0.1\n[start]\nposition = [0, 0, 0]\nvelocity = [0, 0, 0.5]\n\
                        [goal]\nposition = [1, 2, 3]\n[limits]\nmax_accel = [1, 2, 3]\n[weights]\ncontrol = 1\nsmoothness = 1\nterminal = 1\nobstacle = 1\n\
                        [[obstacles]]\nmin = [0, 0, 1]\nmax = [1, 1, 2]\n[initial_guess]\naccel = [1, 1, 1]\n"
            .to_string();
        for (from, to) in replace {
            assert!(text.contains(from), "{from}");
            text = text.replacen(from, to, 1);
        }
        text
    }

    fn parsed(text: &str) -> (String, String) {
        refused(crate::io::config::parse(Path::new("c.toml"), text, &[]))
    }

    fn spatial_of(text: &str) -> Result<Loaded<3>, ConfigError> {
        let table: toml::Table = text.parse().unwrap();
        let raw: RawConfig = toml::Value::Table(table).try_into().unwrap();
        let loc = Locator { path: Path::new("c.toml"), base: Path::new(""), text, overrides: &[] };
        match validate(&raw, &loc)? {
            Validated::Space(s) => Ok(s),
            Validated::Plane(_) => panic!("a 3D config validated as 2D"),
        }
    }

    #[test]
    fn a_3d_config_becomes_a_3d_problem_with_every_key_of_a_2d_one() {
        let s = spatial_of(&spatial_text(&[])).unwrap();
        let p = &s.problem;
        assert_eq!((p.start[0], p.start[1], p.goal[0]), ([0.0; 3], [0.0, 0.0, 0.5], [1.0, 2.0, 3.0]));
        assert_eq!((p.max_accel, p.guess_accel, p.steps, p.dt), ([1.0, 2.0, 3.0], [1.0; 3], 10, 0.1));
        assert_eq!(p.obstacles, [Aabb { min: [0.0, 0.0, 1.0], max: [1.0, 1.0, 2.0] }]);
        assert_eq!((p.goal_tolerance, p.goal_velocity_tolerance), (0.05, DEFAULT_GOAL_VELOCITY_TOLERANCE));
        assert!(s.warnings.is_empty());
        let inside = spatial_of(&spatial_text(&[("position = [1, 2, 3]", "position = [0.5, 0.5, 1.5]")])).unwrap();
        assert!(
            inside.warnings[0].contains("goal.position [0.5, 0.5, 1.5] is inside obstacle 0"),
            "{:?}",
            inside.warnings
        );
        // penalty.ensure_clearance is the 2D key, checked as in 2D.
        let margin = format!("{}[penalty]\nensure_clearance = 0.1\n", spatial_text(&[]));
        assert_eq!(spatial_of(&margin).unwrap().problem.ensure_clearance, Some(0.1));
        let (got, message) = refused(spatial_of(&format!("{}[penalty]\nensure_clearance = -1\n", spatial_text(&[]))));
        assert_eq!(got, "penalty.ensure_clearance");
        assert!(message.contains("it must be a margin in metres >= 0"), "{message}");

        // What is supported in 3D passes with its default spelled out, and the global strategy.
        let spelled = format!(
            "{}[penalty]\nsamples_per_step = 1\n[solver]\nformulation = \"multiple-shooting\"\n",
            spatial_text(&[])
        );
        assert!(spatial_of(&spelled).is_ok());
        // Penalty samples between knots and single shooting are the generic model's, as in 2D.
        let sampled = format!(
            "{}[penalty]\nsamples_per_step = 4\n[solver]\nformulation = \"single-shooting\"\n",
            spatial_text(&[])
        );
        let sampled = spatial_of(&sampled).unwrap().problem;
        assert_eq!((sampled.samples_per_step, sampled.formulation), (4, Formulation::SingleShooting));
        let global = spatial_text(&[("[initial_guess]\n", "[initial_guess]\nstrategy = \"global\"\nroutes = 3\n")]);
        assert_eq!(spatial_of(&global).unwrap().problem.strategy, Strategy::Global { routes: 3 });
        // The hard limits are 3D limits, a number meaning the same bound on all three axes.
        let limited = spatial_of(&spatial_text(&[(
            "max_accel = [1, 2, 3]",
            "max_accel = [1, 2, 3]\nmax_velocity = 2\nmax_speed = 2.5\nmax_accel_norm = 1.5",
        )]))
        .unwrap();
        assert_eq!(
            limited.problem.limits,
            Limits { max_velocity: Some([2.0; 3]), max_speed: Some(2.5), max_accel_norm: Some(1.5), max_jerk: None }
        );
        assert_eq!(s.problem.limits, Limits::default());
    }

    #[test]
    fn a_3d_config_keeps_its_export_settings_and_refuses_an_altitude_it_would_not_use() {
        let text = format!("{}[export]\nyaw = 0.5\nmax_pieces = 40\n", spatial_text(&[]));
        let s = spatial_of(&text).unwrap();
        assert_eq!(s.export, ExportSettings { altitude: None, yaw: 0.5, max_pieces: 40 });
        let (key, message) = refused(spatial_of(&format!("{}[export]\naltitude = 1.0\n", spatial_text(&[]))));
        assert_eq!(key, "export.altitude");
        assert!(message.starts_with("has no effect on a 3D plan"), "{message}");
    }

    #[test]
    fn the_length_of_start_position_sets_the_dimension_and_every_vector_follows_it() {
        // The library's 2D entry points name start.position for a 3D config.
        let (key, message) = parsed(&spatial_text(&[]));
        assert_eq!(key, "start.position");
        assert!(message.contains("3D problem") && message.contains("use load_any"), "{message}");
        let as_start = "as start.position has 3 (its length sets the dimension of the problem)";
        for (from, to, key, message) in [
            ("velocity = [0, 0, 0.5]", "velocity = [0, 0]", "start.velocity", "has 2 numbers"),
            ("position = [1, 2, 3]", "position = [1, 2]", "goal.position", "has 2 numbers"),
            ("[goal]\n", "[goal]\nvelocity = [0, 0, 0, 0]\n", "goal.velocity", "has 4 numbers"),
            ("min = [0, 0, 1]", "min = [0, 0]", "obstacles.0.min", "has 2 numbers"),
            ("max = [1, 1, 2]", "max = [1, 1]", "obstacles.0.max", "has 2 numbers"),
            ("accel = [1, 1, 1]", "accel = [1, 1]", "initial_guess.accel", "has 2 numbers"),
        ] {
            let (got_key, got) = parsed(&spatial_text(&[(from, to)]));
            assert_eq!(got_key, key);
            assert_eq!(got, format!("{message}; it must be an array of 3 numbers [x, y, z], {as_start}"));
        }
        let per_axis = |v: &str| {
            format!(
                "has 2 values, but this is a 3D problem (start.position has 3 numbers); it must be a number > 0 or an array [{v}] of three numbers > 0"
            )
        };
        assert_eq!(
            parsed(&spatial_text(&[("max_accel = [1, 2, 3]", "max_accel = [1, 2]")])),
            ("limits.max_accel".into(), per_axis("ax, ay, az"))
        );
        assert_eq!(
            parsed(&spatial_text(&[("max_accel = [1, 2, 3]", "max_accel = 3\nmax_velocity = [1, 1]")])),
            ("limits.max_velocity".into(), per_axis("vx, vy, vz"))
        );
        // Each check runs in 3D as in 2D: a box flat in z, a start beyond the speed limit (|v| in 3D).
        let (key, message) = parsed(&spatial_text(&[("max = [1, 1, 2]", "max = [1, 1, 1]")]));
        assert_eq!(key, "obstacles.0");
        assert_eq!(
            message,
            "min [0.0, 0.0, 1.0] must be below max [1.0, 1.0, 1.0] in all three coordinates (min < max)"
        );
        let (key, message) = parsed(&spatial_text(&[
            ("velocity = [0, 0, 0.5]", "velocity = [0.6, 0, 0.9]"),
            ("max_accel = [1, 2, 3]", "max_accel = 3\nmax_speed = 1"),
        ]));
        assert_eq!(key, "limits.max_speed");
        assert!(message.starts_with("start.velocity [0.6, 0.0, 0.9] already exceeds it"), "{message}");
        assert_eq!(parsed(&spatial_text(&[("steps = 10", "steps = 0")])).0, "horizon.steps");
        // Neither 2 nor 3: the message offers both.
        let (key, message) = parsed(&spatial_text(&[("position = [0, 0, 0]", "position = [0, 0, 0, 0]")]));
        assert_eq!(key, "start.position");
        assert!(message.starts_with("has 4 numbers; it must be an array of 2 numbers [x, y] (a 2D problem) or 3"));
        assert!(parsed(&spatial_text(&[("position = [0, 0, 0]", "position = [0]")])).1.starts_with("has 1 number;"));
    }

    #[test]
    fn max_accel_is_one_positive_number_or_a_pair() {
        let accel = |v: &str| max_accel(&no_file(), &v.parse::<toml::Table>().unwrap()["a"]);
        assert_eq!(accel("a = 2").unwrap(), [2.0, 2.0]);
        assert_eq!(accel("a = [1.5, 3]").unwrap(), [1.5, 3.0]);
        let allowed = "it must be a number > 0 or an array [ax, ay] of two numbers > 0";
        assert_eq!(refused(accel("a = 0")), ("limits.max_accel".into(), format!("0 is out of range; {allowed}")));
        assert_eq!(refused(accel("a = [1, -1]")).1, format!("-1 is out of range; {allowed}"));
        assert_eq!(refused(accel("a = [1, \"x\"]")).1, format!("holds a non-number; {allowed}"));
        let two_d = "but this is a 2D problem (start.position has 2 numbers)";
        assert_eq!(refused(accel("a = [1, 2, 3]")).1, format!("has 3 values, {two_d}; {allowed}"));
        assert_eq!(refused(accel("a = \"fast\"")).1, format!("is string; {allowed}"));
        assert_eq!(refused(accel("a = nan")).1, format!("NaN is not a finite number; {allowed}"));
    }

    fn raw_limits(text: &str) -> RawLimits {
        toml::from_str(&format!("max_accel = 3\n{text}")).unwrap()
    }

    #[test]
    fn the_other_limits_are_optional_positive_numbers_or_a_pair() {
        let at_rest = [0.0; 4];
        let l = |text: &str| limits(&no_file(), &raw_limits(text), &at_rest);
        assert_eq!(l("").unwrap(), Limits::default());
        assert_eq!(
            l("max_velocity = 2\nmax_speed = 2.5\nmax_accel_norm = 1").unwrap(),
            Limits { max_velocity: Some([2.0, 2.0]), max_speed: Some(2.5), max_accel_norm: Some(1.0), max_jerk: None }
        );
        assert_eq!(l("max_velocity = [1, 0.5]").unwrap().max_velocity, Some([1.0, 0.5]));
        let per_axis = "it must be a number > 0 or an array [vx, vy] of two numbers > 0";
        assert_eq!(
            refused(l("max_velocity = [1, 0]")),
            ("limits.max_velocity".into(), format!("0 is out of range; {per_axis}"))
        );
        assert_eq!(
            refused(l("max_velocity = [1, 2, 3]")).1,
            format!("has 3 values, but this is a 2D problem (start.position has 2 numbers); {per_axis}")
        );
        assert_eq!(refused(l("max_velocity = -1")).1, format!("-1 is out of range; {per_axis}"));
        assert_eq!(
            refused(l("max_speed = 0")),
            ("limits.max_speed".into(), "0 is out of range; it must be a number of m/s > 0".into())
        );
        assert_eq!(
            refused(l("max_accel_norm = -2")),
            ("limits.max_accel_norm".into(), "-2 is out of range; it must be a number of m/s² > 0".into())
        );
        assert_eq!(refused(l("max_speed = nan")).0, "limits.max_speed");
    }

    #[test]
    fn a_start_velocity_beyond_a_limit_is_refused_naming_the_limit() {
        let moving = [0.0, 0.0, 3.0, -4.0];
        let l = |text: &str| limits(&no_file(), &raw_limits(text), &moving);
        let (key, message) = refused(l("max_speed = 4.5"));
        assert_eq!(key, "limits.max_speed");
        assert!(
            message.starts_with("start.velocity [3.0, -4.0] already exceeds it (speed 5 m/s > 4.5 m/s)"),
            "{message}"
        );
        let (key, message) = refused(l("max_velocity = [3, 3.5]"));
        assert_eq!(key, "limits.max_velocity");
        assert!(message.contains("(largest velocity component 4 m/s > 3.5 m/s)"), "{message}");
        assert!(l("max_velocity = [3, 4]\nmax_speed = 5").is_ok(), "on the limit is within it");
    }

    #[test]
    fn export_settings_default_to_no_altitude_yaw_0_and_31_pieces() {
        let export = |altitude, yaw, max_pieces| export_settings(&no_file(), &RawExport { altitude, yaw, max_pieces });
        assert_eq!(export(None, None, None).unwrap(), ExportSettings { altitude: None, yaw: 0.0, max_pieces: 31 });
        assert_eq!(
            export(Some(0.5), Some(1.5), Some(100)).unwrap(),
            ExportSettings { altitude: Some(0.5), yaw: 1.5, max_pieces: 100 }
        );
        // Below the floor is refused, not flown.
        assert_eq!(refused(export(Some(-0.5), None, None)).0, "export.altitude");
        assert_eq!(
            refused(export(None, None, Some(0))),
            ("export.max_pieces".into(), "0 is out of range; it must be an integer >= 1".into())
        );
        assert_eq!(refused(export(Some(f64::INFINITY), None, None)).0, "export.altitude");
        assert_eq!(refused(export(None, Some(f64::NAN), None)).0, "export.yaw");
    }

    fn penalty(samples_per_step: Option<u64>, ensure_clearance: Option<f64>) -> RawPenalty {
        RawPenalty { alpha: None, samples_per_step, ensure_clearance, normalize: None }
    }

    #[test]
    fn samples_per_step_run_from_1_to_64() {
        let sampling = |s: Option<u64>| penalty_sampling(&no_file(), &penalty(s, None), 1, 10);
        let out_of_range = |n: u64| format!("{n} is out of range; it must be an integer from 1 to 64");
        assert_eq!(sampling(None).unwrap(), (1, None));
        assert_eq!(refused(sampling(Some(0))), ("penalty.samples_per_step".into(), out_of_range(0)));
        assert_eq!(sampling(Some(1)).unwrap(), (1, None));
        assert_eq!(sampling(Some(64)).unwrap(), (64, None));
        assert_eq!(refused(sampling(Some(65))), ("penalty.samples_per_step".into(), out_of_range(65)));
    }

    #[test]
    fn the_penalty_term_count_and_obstacle_count_are_bounded() {
        // 100000 steps × 10000 obstacles × 1 sample is exactly the limit of 10⁹ terms.
        assert!(penalty_sampling(&no_file(), &penalty(None, None), 10_000, 100_000).is_ok());
        assert_eq!(
            refused(penalty_sampling(&no_file(), &penalty(None, None), 10_001, 100_000)),
            (
                "obstacles".into(),
                "horizon.steps × obstacles × penalty.samples_per_step = 100000 × 10001 × 1 exceeds the limit of 1000000000 penalty terms".into()
            )
        );
        assert!(
            refused(penalty_sampling(&no_file(), &penalty(Some(2), None), 5000, 100_001))
                .1
                .contains("100001 × 5000 × 2")
        );
        assert!(penalty_sampling(&no_file(), &penalty(None, None), 1_000_000, 1).is_ok());
        assert_eq!(
            refused(penalty_sampling(&no_file(), &penalty(None, None), 1_000_001, 1)),
            ("obstacles".into(), "1000001 obstacles given; at most 1000000 are accepted".into())
        );
    }

    #[test]
    fn ensure_clearance_is_a_margin_of_at_least_zero() {
        assert_eq!(penalty_sampling(&no_file(), &penalty(None, Some(0.0)), 1, 10).unwrap(), (1, Some(0.0)));
        assert_eq!(
            refused(penalty_sampling(&no_file(), &penalty(None, Some(-0.01)), 1, 10)),
            ("penalty.ensure_clearance".into(), "-0.01 is out of range; it must be a margin in metres >= 0".into())
        );
    }

    fn rect(min: [f64; 2], max: [f64; 2]) -> RawObstacle {
        RawObstacle { min: min.to_vec(), max: max.to_vec() }
    }

    #[test]
    fn obstacles_need_min_below_max_in_both_coordinates() {
        let ok = obstacles(&no_file(), &[rect([0.0, 0.0], [1.0, 2.0])]).unwrap();
        assert_eq!(ok, [Rect { min: [0.0, 0.0], max: [1.0, 2.0] }]);
        let message = |min: [f64; 2], max: [f64; 2]| {
            format!("min {min:?} must be below max {max:?} in both coordinates (min < max)")
        };
        for (min, max) in [([1.0, 0.0], [1.0, 2.0]), ([0.0, 2.0], [1.0, 2.0]), ([0.0, 3.0], [1.0, 2.0])] {
            let (key, got) = refused(obstacles(&no_file(), &[rect([0.0, 0.0], [1.0, 1.0]), rect(min, max)]));
            assert_eq!((key.as_str(), got), ("obstacles.1", message(min, max)));
        }
        let short = RawObstacle { min: vec![0.0], max: vec![1.0, 1.0] };
        assert_eq!(refused(obstacles(&no_file(), &[short])).0, "obstacles.0.min");
        assert_eq!(refused(obstacles(&no_file(), &[rect([0.0, 0.0], [1.0, f64::NAN])])).0, "obstacles.0.max.1");
    }

    #[test]
    fn the_initial_guess_defaults_to_bang_bang_at_1_5() {
        let guess = |accel: Option<Vec<f64>>, strategy: Option<&str>| {
            initial_guess(
                &no_file(),
                &RawInitialGuess { accel, strategy: strategy.map(str::to_string), routes: None, from_csv: None },
            )
        };
        assert_eq!(guess(None, None).unwrap(), ([1.5, 1.5], Strategy::BangBang));
        assert_eq!(guess(Some(vec![-1.0, 0.5]), Some("multi-start")).unwrap(), ([-1.0, 0.5], Strategy::MultiStart));
        assert_eq!(guess(None, Some("bang-bang")).unwrap().1, Strategy::BangBang);
        assert_eq!(
            refused(guess(None, Some("random"))),
            (
                "initial_guess.strategy".into(),
                "\"random\" is not a strategy; use \"bang-bang\" (the default), \"multi-start\" or \"global\"".into()
            )
        );
        assert_eq!(refused(guess(Some(vec![1.0, 2.0, 3.0]), None)).0, "initial_guess.accel");
    }

    fn solver(formulation: Option<&str>, tol: Option<f64>, print_level: Option<u32>) -> RawSolver {
        RawSolver { max_iter: None, tol, print_level, formulation: formulation.map(str::to_string), ipopt: None }
    }

    #[test]
    fn single_shooting_is_limited_to_500_steps() {
        let f = |name: Option<&str>, steps| formulation(&no_file(), &solver(name, None, None), steps);
        assert_eq!(f(None, 100_000).unwrap(), Formulation::MultipleShooting);
        assert_eq!(f(Some("multiple-shooting"), 100_000).unwrap(), Formulation::MultipleShooting);
        assert_eq!(f(Some("single-shooting"), 500).unwrap(), Formulation::SingleShooting);
        let (key, message) = refused(f(Some("single-shooting"), 501));
        assert_eq!(key, "solver.formulation");
        assert!(
            message.starts_with("\"single-shooting\" is limited to horizon.steps <= 500")
                && message.contains("this config has 501"),
            "{message}"
        );
        assert_eq!(
            refused(f(Some("collocation"), 10)).1,
            "\"collocation\" is not a formulation; use \"multiple-shooting\" (the default) or \"single-shooting\""
        );
    }

    #[test]
    fn solver_settings_default_and_check_tol_and_print_level() {
        let s = |tol, print_level| solver_settings(&no_file(), &solver(None, tol, print_level));
        let defaults = s(None, None).unwrap();
        assert_eq!((defaults.max_iter, defaults.tol, defaults.print_level, defaults.ipopt.len()), (1000, 1e-8, 0, 0));
        assert_eq!(s(None, Some(12)).unwrap().print_level, 12);
        assert_eq!(
            refused(s(None, Some(13))),
            ("solver.print_level".into(), "13 is out of range; it must be 0..12".into())
        );
        assert_eq!(
            refused(s(Some(0.0), None)),
            ("solver.tol".into(), "0 is out of range; it must be a number > 0".into())
        );
        assert_eq!(refused(s(Some(f64::NAN), None)).0, "solver.tol");
    }

    #[test]
    fn an_endpoint_inside_an_obstacle_is_a_warning_per_obstacle() {
        let at = |x: f64, y: f64| [x, y];
        let two = [Rect { min: [0.0, 0.0], max: [1.0, 1.0] }, Rect { min: [1.0, 0.0], max: [2.0, 1.0] }];
        assert!(endpoints_in_obstacles(&no_file(), at(-1.0, 0.5), at(3.0, 0.5), &two).is_empty());
        let inside = endpoints_in_obstacles(&no_file(), at(0.5, 0.5), at(3.0, 0.5), &two);
        assert_eq!(
            inside,
            [
                "c.toml: start.position [0.5, 0.5] is inside obstacle 0 ([0.0, 0.0] to [1.0, 1.0]); the path starts inside it, so it cannot be clear"
            ]
        );
        // On the face the two share, the goal is inside both.
        let shared = endpoints_in_obstacles(&no_file(), at(-1.0, 0.5), at(1.0, 0.5), &two);
        assert_eq!(shared.len(), 2, "{shared:?}");
        assert!(
            shared[0].contains("goal.position [1.0, 0.5] is inside obstacle 0")
                && shared[1].contains("inside obstacle 1")
        );
    }
}
