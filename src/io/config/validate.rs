//! Validation of the raw schema into a `Problem`, one function per config section, in the order
//! the checks have always run (the first bad key is the one reported).

use crate::human::exact;
use crate::model::clearance::Rect;
use crate::model::problem::{
    Formulation, MAX_OBSTACLES, MAX_PENALTY_TERMS, MAX_SAMPLES_PER_STEP, MAX_STEPS, Problem, SolverSettings, Strategy,
    Weights,
};
use crate::transcription::single_shooting::MAX_SINGLE_SHOOTING_STEPS;

use super::Loaded;
use super::error::ConfigError;
use super::ipopt_options::ipopt_options;
use super::locate::Locator;
use super::raw::{RawConfig, RawGoal, RawInitialGuess, RawObstacle, RawSolver, RawWeights};
use super::warm_start::initial_trajectory;

/// `goal.velocity_tolerance` when the config does not set it, m/s. The terminal cost
/// w_t·|x_N − x*|² weighs position and velocity errors alike, so a converged solve leaves them of
/// the same order (configs/: 0.0002–0.005 m and 0.0013–0.0043 m/s); the same number as the
/// position default keeps the same margin, more than 10× on every shipped config.
pub const DEFAULT_GOAL_VELOCITY_TOLERANCE: f64 = 0.05;

pub(super) fn validate(raw: &RawConfig, loc: &Locator<'_>) -> Result<Loaded, ConfigError> {
    let (steps, dt) = horizon(raw, loc)?;
    let start = state(loc, "start", &raw.start.position, &raw.start.velocity)?;
    let goal = state(loc, "goal", &raw.goal.position, &raw.goal.velocity)?;
    let (goal_tolerance, goal_velocity_tolerance) = goal_tolerances(loc, &raw.goal)?;
    let max_accel = max_accel(loc, &raw.limits.max_accel)?;
    let weights = weights(loc, &raw.weights)?;
    let (samples_per_step, ensure_clearance) = penalty_sampling(raw, loc, steps)?;
    let obstacles = obstacles(loc, &raw.obstacles)?;
    let alpha = raw.penalty.alpha.unwrap_or(10.0);
    let alpha = number(loc, "penalty.alpha", alpha, alpha > 0.0, "it must be a number > 0")?;
    let (guess_accel, strategy) = initial_guess(loc, &raw.initial_guess)?;
    let formulation = formulation(loc, &raw.solver, steps)?;
    let mut warnings = Vec::new();
    let (initial_trajectory, from_csv) = match &raw.initial_guess.from_csv {
        Some(file) => {
            let (z, path) = initial_trajectory(loc, file, steps, dt, &mut warnings)?;
            (Some(z), Some(path))
        }
        None => (None, None),
    };
    let solver = solver_settings(loc, &raw.solver)?;

    warnings.extend(endpoints_in_obstacles(loc, &start, &goal, &obstacles));
    let sampling = crate::model::penalty_scale::Sampling {
        start: [start[0], start[1]],
        goal: [goal[0], goal[1]],
        steps,
        samples_per_step,
        ensure_clearance: ensure_clearance.is_some(),
    };
    for w in crate::model::penalty_scale::alpha_warnings(alpha, &obstacles, &sampling) {
        warnings.push(format!("{}: {w}", loc.path.display()));
    }

    let problem = Problem {
        steps,
        dt,
        start,
        goal,
        max_accel,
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
    };
    Ok(Loaded { problem, warnings, from_csv })
}

/// `[horizon]`: `steps` from 1 to `MAX_STEPS`, `dt` seconds > 0.
fn horizon(raw: &RawConfig, loc: &Locator<'_>) -> Result<(usize, f64), ConfigError> {
    let steps = raw.horizon.steps;
    if steps == 0 || steps > MAX_STEPS as u64 {
        return Err(loc.invalid(
            "horizon.steps",
            format!("{steps} is out of range; it must be an integer from 1 to {MAX_STEPS}"),
        ));
    }
    let dt = number(loc, "horizon.dt", raw.horizon.dt, raw.horizon.dt > 0.0, "it must be a number of seconds > 0")?;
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

/// `[weights]`: four numbers >= 0.
fn weights(loc: &Locator<'_>, w: &RawWeights) -> Result<Weights, ConfigError> {
    let weight = |key: &str, v: f64| number(loc, key, v, v >= 0.0, "weights must be numbers >= 0");
    Ok(Weights {
        control: weight("weights.control", w.control)?,
        smoothness: weight("weights.smoothness", w.smoothness)?,
        terminal: weight("weights.terminal", w.terminal)?,
        obstacle: weight("weights.obstacle", w.obstacle)?,
    })
}

/// The penalty's size: the obstacle count, `penalty.samples_per_step` (1 to
/// `MAX_SAMPLES_PER_STEP`), their product with the steps, and `penalty.ensure_clearance` >= 0.
fn penalty_sampling(raw: &RawConfig, loc: &Locator<'_>, steps: usize) -> Result<(usize, Option<f64>), ConfigError> {
    if raw.obstacles.len() > MAX_OBSTACLES {
        return Err(loc.invalid(
            "obstacles",
            format!("{} obstacles given; at most {MAX_OBSTACLES} are accepted", raw.obstacles.len()),
        ));
    }
    let samples = raw.penalty.samples_per_step.unwrap_or(1);
    if samples == 0 || samples > MAX_SAMPLES_PER_STEP as u64 {
        return Err(loc.invalid(
            "penalty.samples_per_step",
            format!("{samples} is out of range; it must be an integer from 1 to {MAX_SAMPLES_PER_STEP}"),
        ));
    }
    let samples_per_step = samples as usize;
    let terms = steps.saturating_mul(raw.obstacles.len()).saturating_mul(samples_per_step);
    if terms > MAX_PENALTY_TERMS {
        return Err(loc.invalid(
            "obstacles",
            format!(
                "horizon.steps × obstacles × penalty.samples_per_step = {steps} × {} × {samples_per_step} exceeds the limit of {MAX_PENALTY_TERMS} penalty terms",
                raw.obstacles.len()
            ),
        ));
    }
    let ensure_clearance = match raw.penalty.ensure_clearance {
        Some(m) => Some(number(loc, "penalty.ensure_clearance", m, m >= 0.0, "it must be a margin in metres >= 0")?),
        None => None,
    };
    Ok((samples_per_step, ensure_clearance))
}

/// `[[obstacles]]`: rectangles with `min` < `max` in both coordinates.
fn obstacles(loc: &Locator<'_>, raw: &[RawObstacle]) -> Result<Vec<Rect>, ConfigError> {
    let mut obstacles = Vec::with_capacity(raw.len());
    for (i, o) in raw.iter().enumerate() {
        let min: [f64; 2] = vector(loc, &format!("obstacles.{i}.min"), &o.min)?;
        let max: [f64; 2] = vector(loc, &format!("obstacles.{i}.max"), &o.max)?;
        if !(min[0] < max[0] && min[1] < max[1]) {
            return Err(loc.invalid(
                &format!("obstacles.{i}"),
                format!("min {min:?} must be below max {max:?} in both coordinates (min < max)"),
            ));
        }
        obstacles.push(Rect { min, max });
    }
    Ok(obstacles)
}

/// `[initial_guess]` but `from_csv`: the bang-bang acceleration and the strategy.
fn initial_guess(loc: &Locator<'_>, raw: &RawInitialGuess) -> Result<([f64; 2], Strategy), ConfigError> {
    let guess_accel = match &raw.accel {
        Some(a) => vector(loc, "initial_guess.accel", a)?,
        None => [1.5, 1.5],
    };
    let strategy = match raw.strategy.as_deref() {
        None | Some("bang-bang") => Strategy::BangBang,
        Some("multi-start") => Strategy::MultiStart,
        Some(other) => {
            return Err(loc.invalid(
                "initial_guess.strategy",
                format!("\"{other}\" is not a strategy; use \"bang-bang\" (the default) or \"multi-start\""),
            ));
        }
    };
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
        Some(table) => ipopt_options(loc, table)?,
        None => Vec::new(),
    };
    Ok(SolverSettings { max_iter: raw.max_iter.unwrap_or(1000), tol, print_level: print_level as u8, ipopt })
}

/// A warning for each obstacle the start or the goal lies in (a point on a face two obstacles
/// share is inside both).
fn endpoints_in_obstacles(loc: &Locator<'_>, start: &[f64; 4], goal: &[f64; 4], obstacles: &[Rect]) -> Vec<String> {
    let union = crate::model::clearance::Obstacles::new(obstacles);
    let mut warnings = Vec::new();
    for (name, s) in [("start", start), ("goal", goal)] {
        for (i, r) in obstacles.iter().enumerate() {
            if union.obstacle_distance([s[0], s[1]], i) < 0.0 {
                warnings.push(format!(
                    "{}: {name}.position {:?} is inside obstacle {i} ({:?} to {:?}); the path cannot be clear",
                    loc.path.display(),
                    [s[0], s[1]],
                    r.min,
                    r.max
                ));
            }
        }
    }
    warnings
}

/// Checks one number: finite, and within what `allowed` describes.
fn number(loc: &Locator<'_>, key: &str, value: f64, ok: bool, allowed: &str) -> Result<f64, ConfigError> {
    if !value.is_finite() {
        return Err(loc.invalid(key, format!("{value} is not a finite number; {allowed}")));
    }
    if !ok {
        return Err(loc.invalid(key, format!("{} is out of range; {allowed}", exact(value))));
    }
    Ok(value)
}

/// Checks a vector of `N` finite numbers.
fn vector<const N: usize>(loc: &Locator<'_>, key: &str, values: &[f64]) -> Result<[f64; N], ConfigError> {
    let names = if N == 2 { "[x, y]" } else { "[x, y, vx, vy]" };
    let array: [f64; N] = values.try_into().map_err(|_| {
        let count = match values.len() {
            1 => "1 number".to_string(),
            n => format!("{n} numbers"),
        };
        loc.invalid(key, format!("has {count}; it must be an array of {N} numbers {names}"))
    })?;
    for (i, &v) in array.iter().enumerate() {
        if !v.is_finite() {
            return Err(loc.invalid(&format!("{key}.{i}"), format!("{v} is not a finite number")));
        }
    }
    Ok(array)
}

fn state(
    loc: &Locator<'_>,
    name: &str,
    position: &[f64],
    velocity: &Option<Vec<f64>>,
) -> Result<[f64; 4], ConfigError> {
    let p: [f64; 2] = vector(loc, &format!("{name}.position"), position)?;
    let v: [f64; 2] = match velocity {
        Some(v) => vector(loc, &format!("{name}.velocity"), v)?,
        None => [0.0; 2],
    };
    Ok([p[0], p[1], v[0], v[1]])
}

fn max_accel(loc: &Locator<'_>, value: &toml::Value) -> Result<[f64; 2], ConfigError> {
    const KEY: &str = "limits.max_accel";
    const ALLOWED: &str = "it must be a number > 0 or an array [ax, ay] of two numbers > 0";
    let as_number = |v: &toml::Value| match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    let pair = match value {
        toml::Value::Array(items) if items.len() == 2 => match (as_number(&items[0]), as_number(&items[1])) {
            (Some(a), Some(b)) => [a, b],
            _ => return Err(loc.invalid(KEY, format!("holds a non-number; {ALLOWED}"))),
        },
        other => match as_number(other) {
            Some(a) => [a, a],
            None => return Err(loc.invalid(KEY, format!("is {}; {ALLOWED}", other.type_str()))),
        },
    };
    for a in pair {
        number(loc, KEY, a, a > 0.0, ALLOWED)?;
    }
    Ok(pair)
}
