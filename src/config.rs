//! Configuration: TOML text → raw serde structs (unknown keys rejected) → `--set` overrides →
//! validated `Problem`. Every check happens here, before any Ipopt call.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::clearance::{Rect, signed_distance};
use crate::human::exact;
use crate::ipopt::OptionValue;
use crate::overrides::{Override, OverrideError, printable};
use crate::problem::{
    Formulation, MAX_OBSTACLES, MAX_PENALTY_TERMS, MAX_SAMPLES_PER_STEP, MAX_STEPS, Problem, SolverSettings, Strategy,
    Weights,
};
use crate::single_shooting::MAX_SINGLE_SHOOTING_STEPS;
use crate::trajectory::{control_index, state_index, variable_count};

/// Largest config file read (a planner config is a few hundred bytes; 10 000 obstacles ~ 0.5 MB).
pub const MAX_CONFIG_BYTES: u64 = 16 * 1024 * 1024;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    pub horizon: RawHorizon,
    pub start: RawEndpoint,
    pub goal: RawGoal,
    pub limits: RawLimits,
    pub weights: RawWeights,
    #[serde(default)]
    pub obstacles: Vec<RawObstacle>,
    #[serde(default)]
    pub penalty: RawPenalty,
    #[serde(default)]
    pub initial_guess: RawInitialGuess,
    #[serde(default)]
    pub solver: RawSolver,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHorizon {
    pub steps: u64,
    pub dt: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEndpoint {
    pub position: Vec<f64>,
    pub velocity: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGoal {
    pub position: Vec<f64>,
    pub velocity: Option<Vec<f64>>,
    pub tolerance: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLimits {
    /// A number or an array [ax, ay]; interpreted in `validate`.
    pub max_accel: toml::Value,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWeights {
    pub control: f64,
    pub smoothness: f64,
    pub terminal: f64,
    pub obstacle: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawObstacle {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawPenalty {
    pub alpha: Option<f64>,
    pub samples_per_step: Option<u64>,
    pub ensure_clearance: Option<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawInitialGuess {
    pub accel: Option<Vec<f64>>,
    pub strategy: Option<String>,
    /// A trajectory CSV written by plan; relative paths are relative to the config file.
    pub from_csv: Option<PathBuf>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawSolver {
    pub max_iter: Option<u32>,
    pub tol: Option<f64>,
    pub print_level: Option<u32>,
    pub formulation: Option<String>,
    /// Any Ipopt option, passed through: `[solver.ipopt]` `mu_strategy = "adaptive"`.
    pub ipopt: Option<toml::Table>,
}

/// Options plan sets itself and that `[solver.ipopt]` therefore may not name.
const RESERVED_IPOPT_OPTIONS: [(&str, &str); 5] = [
    ("tol", "use solver.tol"),
    ("max_iter", "use solver.max_iter"),
    ("print_level", "use solver.print_level"),
    ("sb", "plan always sets sb = yes"),
    ("option_file_name", "plan always disables option files so ./ipopt.opt cannot change a result"),
];

fn ipopt_options(loc: &Locator<'_>, table: &toml::Table) -> Result<Vec<(String, OptionValue)>, ConfigError> {
    let mut options = Vec::with_capacity(table.len());
    for (name, value) in table {
        let key = format!("solver.ipopt.{name}");
        if let Some((_, why)) = RESERVED_IPOPT_OPTIONS.iter().find(|(n, _)| n == name) {
            return Err(loc.invalid(&key, format!("cannot be set here: {why}")));
        }
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(loc.invalid(&key, "is not an Ipopt option name (letters, digits and _)"));
        }
        let value = match value {
            toml::Value::String(s) if !s.contains('\0') => OptionValue::Str(s.clone()),
            toml::Value::Boolean(b) => OptionValue::Str(if *b { "yes" } else { "no" }.to_string()),
            toml::Value::Integer(i) => match i32::try_from(*i) {
                Ok(i) => OptionValue::Int(i),
                Err(_) => return Err(loc.invalid(&key, format!("{i} does not fit Ipopt's 32-bit integers"))),
            },
            toml::Value::Float(f) if f.is_finite() => OptionValue::Num(*f),
            other => {
                return Err(loc.invalid(
                    &key,
                    format!("is {}; Ipopt options take a string, an integer or a finite number", other.type_str()),
                ));
            }
        };
        options.push((name.clone(), value));
    }
    Ok(options)
}

/// Where in the input a key's value came from, for error messages.
#[derive(Debug, Clone, PartialEq)]
pub enum Origin {
    /// Line and column (1-based) in the config file.
    File { line: usize, column: usize },
    /// Set on the command line, by these words (`--set KEY=VALUE`, `--init FILE`).
    Set(String),
    Unknown,
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::File { line, column } => write!(f, " (line {line}, column {column})"),
            Origin::Set(words) => write!(f, " (from {words})"),
            Origin::Unknown => Ok(()),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config file {path}: {source}; give --config a readable TOML file")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("config file {path} is a directory; give --config a TOML file")]
    IsDirectory { path: PathBuf },
    #[error("config file {path} is larger than {MAX_CONFIG_BYTES} bytes")]
    TooLarge { path: PathBuf },
    #[error("config file {path} is not UTF-8 text")]
    NotUtf8 { path: PathBuf },
    #[error("{path}: TOML syntax error{origin}: {message}")]
    Syntax { path: PathBuf, origin: Origin, message: String },
    #[error("{path}: {key}{origin}: {message}")]
    Schema { path: PathBuf, key: String, origin: Origin, message: String },
    #[error("{path}: {key}{origin}: {message}")]
    Invalid { path: PathBuf, key: String, origin: Origin, message: String },
    #[error(transparent)]
    Override(#[from] OverrideError),
}

/// A validated problem and the warnings worth showing the user.
#[derive(Debug)]
pub struct Loaded {
    pub problem: Problem,
    pub warnings: Vec<String>,
}

/// Reads, overrides and validates a config file.
pub fn load(path: &Path, overrides: &[Override]) -> Result<Loaded, ConfigError> {
    let text = read_text(path)?;
    parse(path, &text, overrides)
}

fn read_text(path: &Path) -> Result<String, ConfigError> {
    let read_err = |source| ConfigError::Read { path: path.to_path_buf(), source };
    let meta = std::fs::metadata(path).map_err(read_err)?;
    if meta.is_dir() {
        return Err(ConfigError::IsDirectory { path: path.to_path_buf() });
    }
    // Bounded even where the size is unknown in advance (a FIFO, /dev/zero).
    let bytes = crate::output::read_bounded(path, MAX_CONFIG_BYTES).map_err(read_err)?;
    let Some(bytes) = bytes else {
        return Err(ConfigError::TooLarge { path: path.to_path_buf() });
    };
    String::from_utf8(bytes).map_err(|_| ConfigError::NotUtf8 { path: path.to_path_buf() })
}

/// Parses config text (`path` is only used in messages).
pub fn parse(path: &Path, text: &str, overrides: &[Override]) -> Result<Loaded, ConfigError> {
    let locator = Locator { path, text, overrides };
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| ConfigError::Syntax {
        path: path.to_path_buf(),
        origin: e.span().map_or(Origin::Unknown, |s| line_column(text, s.start)),
        message: printable(e.message().trim()),
    })?;
    for o in overrides {
        o.apply(&mut table)?;
    }
    let raw: RawConfig = serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let key = dotted(e.path());
        locator.schema(&key, readable(e.inner().message()))
    })?;
    validate(&raw, &locator)
}

/// A serde path as the dotted key users write: `obstacles.0.min.1`, not `obstacles[0].min[1]`.
fn dotted(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let parts: Vec<String> = path
        .iter()
        .filter_map(|segment| match segment {
            Segment::Seq { index } => Some(index.to_string()),
            Segment::Map { key } => Some(key.clone()),
            Segment::Enum { variant } => Some(variant.clone()),
            Segment::Unknown => None,
        })
        .collect();
    parts.join(".")
}

/// Serde's messages in the config's own terms (no internal type names).
fn readable(message: &str) -> String {
    let mut text = message.trim().to_string();
    if let Some(at) = text.find("expected struct Raw") {
        text.truncate(at);
        text.push_str("expected a table");
    }
    text.replace("expected a sequence", "expected an array")
        .replace("expected f64", "expected a number")
        .replace("expected u64", "expected a non-negative integer (0, 1, 2, ...)")
        .replace("expected u32", &format!("expected a non-negative integer from 0 to {}", u32::MAX))
}

/// 1-based line and column of a byte offset.
fn line_column(text: &str, offset: usize) -> Origin {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    Origin::File { line, column }
}

/// Finds where a dotted key (`obstacles.0.min`) was given: a `--set`, or a span in the file.
struct Locator<'a> {
    path: &'a Path,
    text: &'a str,
    overrides: &'a [Override],
}

impl Locator<'_> {
    fn origin(&self, key: &str) -> Origin {
        // The last override touching the key (or a parent or child of it) decided its value.
        if let Some(o) = self.overrides.iter().rev().find(|o| o.touches(key)) {
            return Origin::Set(o.origin());
        }
        let Ok(doc) = toml_edit::Document::parse(self.text) else { return Origin::Unknown };
        let mut item = doc.as_item();
        let mut span = None;
        for part in key.split('.').filter(|p| !p.is_empty() && *p != "?") {
            let next = match part.parse::<usize>() {
                Ok(i) => item.get(i),
                Err(_) => item.get(part),
            };
            match next {
                Some(found) => {
                    item = found;
                    span = item.span().or(span);
                }
                None => break,
            }
        }
        span.map_or(Origin::Unknown, |s| line_column(self.text, s.start))
    }

    fn schema(&self, key: &str, message: String) -> ConfigError {
        let origin = self.origin(key);
        let key = if key.is_empty() || key == "." { "(top level)".to_string() } else { printable(key) };
        ConfigError::Schema { path: self.path.to_path_buf(), origin, key, message: printable(&message) }
    }

    fn invalid(&self, key: &str, message: impl Into<String>) -> ConfigError {
        ConfigError::Invalid {
            path: self.path.to_path_buf(),
            key: printable(key),
            origin: self.origin(key),
            message: printable(&message.into()),
        }
    }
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

fn state(loc: &Locator<'_>, name: &str, position: &[f64], velocity: &Option<Vec<f64>>) -> Result<[f64; 4], ConfigError> {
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
        toml::Value::Array(items) if items.len() == 2 => {
            match (as_number(&items[0]), as_number(&items[1])) {
                (Some(a), Some(b)) => [a, b],
                _ => return Err(loc.invalid(KEY, format!("holds a non-number; {ALLOWED}"))),
            }
        }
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

/// Reads a starting trajectory from a plan CSV of the same horizon (`initial_guess.from_csv`).
fn initial_trajectory(loc: &Locator<'_>, file: &Path, steps: usize, dt: f64) -> Result<Vec<f64>, ConfigError> {
    const KEY: &str = "initial_guess.from_csv";
    // Relative to the config file, unless it came from --init (which makes it absolute).
    let path = match loc.path.parent() {
        Some(dir) if file.is_relative() => dir.join(file),
        _ => file.to_path_buf(),
    };
    let reference = crate::compare::read_reference(&path, steps + 1)
        .map_err(|e| loc.invalid(KEY, format!("{e}; it must be a plan CSV of this config's horizon")))?;
    let mut z = vec![0.0; variable_count(steps)];
    for (k, row) in reference.rows.iter().enumerate() {
        let t = row[1].unwrap_or(f64::NAN);
        if row[0] != Some(k as f64) || (t - k as f64 * dt).abs() > 1e-9 * (1.0 + t.abs()) {
            return Err(loc.invalid(
                KEY,
                format!("{}: row {k} has k = {:?}, t = {t}; expected k = {k}, t = {} (horizon.dt = {dt})", path.display(), row[0], k as f64 * dt),
            ));
        }
        for c in 0..4 {
            z[state_index(k) + c] = row[2 + c].ok_or_else(|| loc.invalid(KEY, format!("{}: row {k} lacks a state", path.display())))?;
        }
        if k < steps {
            for c in 0..2 {
                z[control_index(k) + c] =
                    row[6 + c].ok_or_else(|| loc.invalid(KEY, format!("{}: row {k} lacks a control", path.display())))?;
            }
        }
    }
    Ok(z)
}

fn validate(raw: &RawConfig, loc: &Locator<'_>) -> Result<Loaded, ConfigError> {
    let steps = raw.horizon.steps;
    if steps == 0 || steps > MAX_STEPS as u64 {
        return Err(loc.invalid(
            "horizon.steps",
            format!("{steps} is out of range; it must be an integer from 1 to {MAX_STEPS}"),
        ));
    }
    let steps = steps as usize;
    let dt = number(loc, "horizon.dt", raw.horizon.dt, raw.horizon.dt > 0.0, "it must be a number of seconds > 0")?;

    let start = state(loc, "start", &raw.start.position, &raw.start.velocity)?;
    let goal = state(loc, "goal", &raw.goal.position, &raw.goal.velocity)?;
    let goal_tolerance = raw.goal.tolerance.unwrap_or(0.05);
    let goal_tolerance =
        number(loc, "goal.tolerance", goal_tolerance, goal_tolerance >= 0.0, "it must be a distance in metres >= 0")?;
    let max_accel = max_accel(loc, &raw.limits.max_accel)?;

    let w = &raw.weights;
    let weight = |key: &str, v: f64| number(loc, key, v, v >= 0.0, "weights must be numbers >= 0");
    let weights = Weights {
        control: weight("weights.control", w.control)?,
        smoothness: weight("weights.smoothness", w.smoothness)?,
        terminal: weight("weights.terminal", w.terminal)?,
        obstacle: weight("weights.obstacle", w.obstacle)?,
    };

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
    let mut obstacles = Vec::with_capacity(raw.obstacles.len());
    for (i, o) in raw.obstacles.iter().enumerate() {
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

    let alpha = raw.penalty.alpha.unwrap_or(10.0);
    let alpha = number(loc, "penalty.alpha", alpha, alpha > 0.0, "it must be a number > 0")?;
    let guess_accel = match &raw.initial_guess.accel {
        Some(a) => vector(loc, "initial_guess.accel", a)?,
        None => [1.5, 1.5],
    };

    let strategy = match raw.initial_guess.strategy.as_deref() {
        None | Some("bang-bang") => Strategy::BangBang,
        Some("multi-start") => Strategy::MultiStart,
        Some(other) => {
            return Err(loc.invalid(
                "initial_guess.strategy",
                format!("\"{other}\" is not a strategy; use \"bang-bang\" (the default) or \"multi-start\""),
            ));
        }
    };
    let formulation = match raw.solver.formulation.as_deref() {
        None | Some("multiple-shooting") => Formulation::MultipleShooting,
        Some("single-shooting") => Formulation::SingleShooting,
        Some(other) => {
            return Err(loc.invalid(
                "solver.formulation",
                format!("\"{other}\" is not a formulation; use \"multiple-shooting\" (the default) or \"single-shooting\""),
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
    let initial_trajectory = match &raw.initial_guess.from_csv {
        Some(file) => Some(initial_trajectory(loc, file, steps, dt)?),
        None => None,
    };

    let tol = raw.solver.tol.unwrap_or(1e-8);
    let tol = number(loc, "solver.tol", tol, tol > 0.0, "it must be a number > 0")?;
    let print_level = raw.solver.print_level.unwrap_or(0);
    if print_level > 12 {
        return Err(loc.invalid("solver.print_level", format!("{print_level} is out of range; it must be 0..12")));
    }
    let ipopt = match &raw.solver.ipopt {
        Some(table) => ipopt_options(loc, table)?,
        None => Vec::new(),
    };
    let solver = SolverSettings { max_iter: raw.solver.max_iter.unwrap_or(1000), tol, print_level: print_level as u8, ipopt };

    let mut warnings = Vec::new();
    for (name, s) in [("start", &start), ("goal", &goal)] {
        for (i, r) in obstacles.iter().enumerate() {
            if signed_distance([s[0], s[1]], r) < 0.0 {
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
        formulation,
        solver,
    };
    Ok(Loaded { problem, warnings })
}
