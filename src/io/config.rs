//! Configuration: TOML text → raw serde structs (unknown keys rejected) → `--set` overrides →
//! validated `Problem`. Every check happens here, before any Ipopt call.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::human::exact;
use crate::io::output::CSV_HEADER;
use crate::io::overrides::{Override, OverrideError, printable};
use crate::model::clearance::Rect;
use crate::model::problem::{
    Formulation, MAX_OBSTACLES, MAX_PENALTY_TERMS, MAX_SAMPLES_PER_STEP, MAX_STEPS, Problem, SolverSettings, Strategy,
    Weights,
};
use crate::model::trajectory::{control_index, state_index, variable_count};
use crate::solver::ipopt::OptionValue;
use crate::transcription::single_shooting::MAX_SINGLE_SHOOTING_STEPS;

/// `goal.velocity_tolerance` when the config does not set it, m/s. The terminal cost
/// w_t·|x_N − x*|² weighs position and velocity errors alike, so a converged solve leaves them of
/// the same order (configs/: 0.0002–0.005 m and 0.0013–0.0043 m/s); the same number as the
/// position default keeps the same margin, more than 10× on every shipped config.
pub const DEFAULT_GOAL_VELOCITY_TOLERANCE: f64 = 0.05;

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
    pub velocity_tolerance: Option<f64>,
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

/// `[solver.ipopt]` values that Debian's Ipopt 3.11.9 accepts by name but cannot use, refused
/// here because the failure cannot be caught later: without HSL's libhsl.so this build ends the
/// whole process (it calls exit after "Abort...") for these, leaving no summary. Other unusable
/// linear solvers (ma27, ma57, ma77, ma86, pardiso, wsmp, custom) end the solve with
/// `invalid_option`, which the planner reports as `IpoptError::OptionUnusable` (exit 2 as well).
const PROCESS_ENDING_IPOPT_VALUES: [(&str, &str, &str); 2] = [
    (
        "linear_solver",
        "ma97",
        "this Ipopt build has no MA97 (HSL) and ends the whole process when it cannot load libhsl.so for it; use \"mumps\" (the default)",
    ),
    (
        "nlp_scaling_method",
        "equilibration-based",
        "this Ipopt build has no MC19 (HSL) and ends the whole process when it cannot load libhsl.so for it; use \"gradient-based\" (the default)",
    ),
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
        if let OptionValue::Str(v) = &value {
            if let Some((_, _, why)) = PROCESS_ENDING_IPOPT_VALUES.iter().find(|(n, bad, _)| n == name && v == bad) {
                return Err(loc.invalid(&key, format!("\"{v}\" cannot be used: {why}")));
            }
            if name == "warm_start_init_point" && v == "yes" {
                return Err(loc.invalid(
                    &key,
                    "cannot be \"yes\": plan hands Ipopt no multipliers to warm-start from (Ipopt would stop with \
                     unrecoverable_exception); to warm-start the primal point use --init FILE.csv or initial_guess.from_csv",
                ));
            }
        }
        options.push((name.clone(), value));
    }
    Ok(options)
}

/// Where in the input a key's value came from, for error messages.
#[derive(Debug, Clone, PartialEq)]
pub enum Origin {
    /// Line and column (1-based) in the config file.
    File {
        line: usize,
        column: usize,
    },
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
    #[error(
        "--print-config: initial_guess.from_csv {path} is not valid UTF-8, so it cannot be written in a TOML config; rename the file or its directory"
    )]
    NotPrintable { path: PathBuf },
}

/// A validated problem and the warnings worth showing the user.
#[derive(Debug)]
pub struct Loaded {
    pub problem: Problem,
    pub warnings: Vec<String>,
    /// `initial_guess.from_csv` as the absolute path that was read (`problem.initial_trajectory`
    /// holds its contents).
    pub from_csv: Option<PathBuf>,
}

/// `--config -`: the config is read from standard input.
pub const STDIN_ARG: &str = "-";
/// How messages name a config read from standard input.
pub const STDIN_NAME: &str = "<stdin>";

/// The config's name in messages: the path as given, or `<stdin>` for `-`.
pub fn display_name(path: &Path) -> PathBuf {
    if path.as_os_str() == STDIN_ARG { PathBuf::from(STDIN_NAME) } else { path.to_path_buf() }
}

/// Reads, overrides and validates a config file; `-` reads standard input (relative paths in it
/// are then relative to the working directory).
pub fn load(path: &Path, overrides: &[Override]) -> Result<Loaded, ConfigError> {
    if path.as_os_str() == STDIN_ARG {
        let name = Path::new(STDIN_NAME);
        let text = read_stdin(name)?;
        return parse_in(name, Path::new(""), &text, overrides);
    }
    let text = read_text(path)?;
    parse(path, &text, overrides)
}

fn read_stdin(name: &Path) -> Result<String, ConfigError> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::io::stdin()
        .lock()
        .take(MAX_CONFIG_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|source| ConfigError::Read { path: name.to_path_buf(), source })?;
    if bytes.len() as u64 > MAX_CONFIG_BYTES {
        return Err(ConfigError::TooLarge { path: name.to_path_buf() });
    }
    String::from_utf8(bytes).map_err(|_| ConfigError::NotUtf8 { path: name.to_path_buf() })
}

fn read_text(path: &Path) -> Result<String, ConfigError> {
    let read_err = |source| ConfigError::Read { path: path.to_path_buf(), source };
    let meta = std::fs::metadata(path).map_err(read_err)?;
    if meta.is_dir() {
        return Err(ConfigError::IsDirectory { path: path.to_path_buf() });
    }
    // Bounded even where the size is unknown in advance (a FIFO, /dev/zero).
    let bytes = crate::io::output::read_bounded(path, MAX_CONFIG_BYTES).map_err(read_err)?;
    let Some(bytes) = bytes else {
        return Err(ConfigError::TooLarge { path: path.to_path_buf() });
    };
    String::from_utf8(bytes).map_err(|_| ConfigError::NotUtf8 { path: path.to_path_buf() })
}

/// Parses config text (`path` names it in messages; relative paths in it are relative to its
/// directory).
pub fn parse(path: &Path, text: &str, overrides: &[Override]) -> Result<Loaded, ConfigError> {
    parse_in(path, path.parent().unwrap_or(Path::new("")), text, overrides)
}

/// Parses config text whose relative paths are relative to `base` (`""`: the working directory).
fn parse_in(path: &Path, base: &Path, text: &str, overrides: &[Override]) -> Result<Loaded, ConfigError> {
    let locator = Locator { path, base, text, overrides };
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
    /// The directory relative paths in the config are relative to.
    base: &'a Path,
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

/// Reads a starting trajectory from a trajectory CSV of the same horizon
/// (`initial_guess.from_csv`, or `--init`, which the error's origin then names); warnings
/// (ignored columns) go to `warnings`. Returns the trajectory and the absolute path it was read
/// from.
fn initial_trajectory(
    loc: &Locator<'_>,
    file: &Path,
    steps: usize,
    dt: f64,
    warnings: &mut Vec<String>,
) -> Result<(Vec<f64>, PathBuf), ConfigError> {
    const KEY: &str = "initial_guess.from_csv";
    // Relative to the config file (standard input: the working directory), unless it came from
    // --init (which makes it absolute).
    let path = if file.is_relative() { loc.base.join(file) } else { file.to_path_buf() };
    let shown = path.display();
    let csv = crate::io::compare::read_trajectory_csv(&path).map_err(|e| loc.invalid(KEY, e.to_string()))?;
    if csv.rows.len() != steps + 1 {
        return Err(loc.invalid(
            KEY,
            format!(
                "{shown} has {} data rows; horizon.steps = {steps} needs {} (k = 0..{steps})",
                csv.rows.len(),
                steps + 1
            ),
        ));
    }
    warnings.extend(csv.ignored_warning(KEY));
    let show = |v: Option<f64>| v.map_or_else(String::new, crate::io::output::format_float);
    let mut z = vec![0.0; variable_count(steps)];
    for (k, (row, line)) in csv.rows.iter().zip(&csv.lines).enumerate() {
        let on_grid = row[1].is_some_and(|t| (t - k as f64 * dt).abs() <= 1e-9 * (1.0 + t.abs()));
        if row[0] != Some(k as f64) || !on_grid {
            return Err(loc.invalid(
                KEY,
                format!(
                    "{shown}, line {line}: k = {}, t = {}; expected k = {k}, t = {} (horizon.dt = {dt})",
                    show(row[0]),
                    show(row[1]),
                    crate::io::output::format_float(k as f64 * dt)
                ),
            ));
        }
        for c in 0..4 {
            // The reader refuses empty states; kept as an error, not a panic.
            z[state_index(k) + c] = row[2 + c].ok_or_else(|| {
                loc.invalid(KEY, format!("{shown}, line {line} (k = {k}): column {} is empty", CSV_HEADER[2 + c]))
            })?;
        }
        if k < steps {
            for c in 0..2 {
                z[control_index(k) + c] = row[6 + c].ok_or_else(|| {
                    loc.invalid(
                        KEY,
                        format!(
                            "{shown}, line {line} (k = {k}): column {} is empty; every row but the last (k = {steps}) needs a control",
                            CSV_HEADER[6 + c]
                        ),
                    )
                })?;
            }
        }
    }
    let absolute = std::path::absolute(&path).map_err(|e| loc.invalid(KEY, format!("{}: {e}", path.display())))?;
    Ok((z, absolute))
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
    let goal_velocity_tolerance = raw.goal.velocity_tolerance.unwrap_or(DEFAULT_GOAL_VELOCITY_TOLERANCE);
    let goal_velocity_tolerance = number(
        loc,
        "goal.velocity_tolerance",
        goal_velocity_tolerance,
        goal_velocity_tolerance >= 0.0,
        "it must be a speed in metres per second >= 0",
    )?;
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
    let mut warnings = Vec::new();
    let (initial_trajectory, from_csv) = match &raw.initial_guess.from_csv {
        Some(file) => {
            let (z, path) = initial_trajectory(loc, file, steps, dt, &mut warnings)?;
            (Some(z), Some(path))
        }
        None => (None, None),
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
    let solver =
        SolverSettings { max_iter: raw.solver.max_iter.unwrap_or(1000), tol, print_level: print_level as u8, ipopt };

    // Inside the union: a point on a face two obstacles share is inside both.
    let union = crate::model::clearance::Obstacles::new(&obstacles);
    for (name, s) in [("start", &start), ("goal", &goal)] {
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

/// The fully resolved problem as config TOML (`--print-config`): every key written out with its
/// effective value (defaults filled in, `--set`/`--init` applied, `initial_guess.from_csv` as an
/// absolute path), so that `parse` of the text gives back the same `Problem`. plan's own Ipopt
/// options are listed as comments in `[solver.ipopt]`, where uncommenting one pins it.
pub fn to_toml(loaded: &Loaded, source: &Path) -> Result<String, ConfigError> {
    // Every field by name, so a new `Problem` field cannot be forgotten here.
    let Problem {
        steps,
        dt,
        start,
        goal,
        max_accel,
        weights: Weights { control, smoothness, terminal, obstacle },
        obstacles,
        alpha,
        guess_accel,
        initial_trajectory: _, // written as `from_csv`, the file it was read from
        strategy,
        samples_per_step,
        ensure_clearance,
        goal_tolerance,
        goal_velocity_tolerance,
        formulation,
        solver: SolverSettings { max_iter, tol, print_level, ipopt },
    } = &loaded.problem;
    let num = |x: f64| crate::io::output::format_float(x);
    let pair = |a: f64, b: f64| format!("[{}, {}]", num(a), num(b));
    let quoted = |s: &str| toml::Value::String(s.to_string()).to_string();
    let mut t = String::new();
    let mut line = |text: String| {
        t.push_str(&text);
        t.push('\n');
    };
    line(format!("# plan --print-config of {}:", printable(&source.display().to_string())));
    line("# the fully resolved problem, every default filled in, --set and --init applied;".into());
    line("# plan --config with this file solves the same problem.".into());
    line(String::new());
    line(format!("[horizon]\nsteps = {steps}\ndt = {}\n", num(*dt)));
    line(format!("[start]\nposition = {}\nvelocity = {}\n", pair(start[0], start[1]), pair(start[2], start[3])));
    line(format!(
        "[goal]\nposition = {}\nvelocity = {}\ntolerance = {}\nvelocity_tolerance = {}\n",
        pair(goal[0], goal[1]),
        pair(goal[2], goal[3]),
        num(*goal_tolerance),
        num(*goal_velocity_tolerance)
    ));
    line(format!("[limits]\nmax_accel = {}\n", pair(max_accel[0], max_accel[1])));
    line(format!(
        "[weights]\ncontrol = {}\nsmoothness = {}\nterminal = {}\nobstacle = {}\n",
        num(*control),
        num(*smoothness),
        num(*terminal),
        num(*obstacle)
    ));
    if obstacles.is_empty() {
        line("# no obstacles\n".into());
    }
    for o in obstacles {
        line(format!("[[obstacles]]\nmin = {}\nmax = {}\n", pair(o.min[0], o.min[1]), pair(o.max[0], o.max[1])));
    }
    line(format!("[penalty]\nalpha = {}\nsamples_per_step = {samples_per_step}", num(*alpha)));
    line(match ensure_clearance {
        Some(m) => format!("ensure_clearance = {}\n", num(*m)),
        None => "# ensure_clearance: not set (no refinement)\n".into(),
    });
    let strategy = match strategy {
        Strategy::BangBang => "bang-bang",
        Strategy::MultiStart => "multi-start",
    };
    line(format!("[initial_guess]\naccel = {}\nstrategy = {}", pair(guess_accel[0], guess_accel[1]), quoted(strategy)));
    line(match &loaded.from_csv {
        Some(path) => {
            let text = path.to_str().ok_or_else(|| ConfigError::NotPrintable { path: path.clone() })?;
            format!("from_csv = {}\n", quoted(text))
        }
        None => "# from_csv: not set (the bang-bang guess)\n".into(),
    });
    let formulation = match formulation {
        Formulation::MultipleShooting => "multiple-shooting",
        Formulation::SingleShooting => "single-shooting",
    };
    line(format!(
        "[solver]\nmax_iter = {max_iter}\ntol = {}\nprint_level = {print_level}\nformulation = {}\n",
        num(*tol),
        quoted(formulation)
    ));
    line("[solver.ipopt]".into());
    line("# Ipopt options plan sets, in this order: tol, max_iter and print_level from [solver]".into());
    line("# (print_level 0 under -q; 5 under -v when it is 0), then these defaults, then this".into());
    line("# table (later settings win; uncomment a default to pin it):".into());
    for (name, value) in crate::solver::options::DEFAULT_IPOPT_OPTIONS {
        if ipopt.iter().any(|(n, _)| n == name) {
            line(format!("# ({name}: plan's default {value}, set below)"));
        } else {
            line(format!("# {name} = {value}"));
        }
    }
    line("# and always sb = \"yes\" and option_file_name = \"\" (no ipopt.opt file is read).".into());
    for (name, value) in ipopt {
        let value = match value {
            OptionValue::Str(s) => quoted(s),
            OptionValue::Int(i) => i.to_string(),
            OptionValue::Num(x) => num(*x),
        };
        line(format!("{name} = {value}"));
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SEED: &str = include_str!("../../configs/default.toml");

    fn loaded(sets: &[&str]) -> Loaded {
        let overrides: Vec<Override> = sets.iter().map(|s| s.parse().unwrap()).collect();
        parse(Path::new("configs/default.toml"), SEED, &overrides).unwrap()
    }

    /// `to_toml` then `parse` gives back an equal `Problem`, for every key set away from its default.
    #[test]
    fn printed_config_parses_to_the_same_problem() {
        let variants: [&[&str]; 4] = [
            &[],
            &[
                "horizon.dt=0.1",
                "start.velocity=[0.5,-1e-9]",
                "goal.velocity=[1,2]",
                "goal.tolerance=1e-300",
                "goal.velocity_tolerance=0.3",
                "limits.max_accel=[2.5,1e200]",
                "weights.smoothness=0",
                "penalty.alpha=7.25",
                "penalty.samples_per_step=3",
                "penalty.ensure_clearance=0.05",
                "initial_guess.accel=[-1,0.1]",
                "initial_guess.strategy=multi-start",
                "solver.max_iter=0",
                "solver.tol=3e-7",
                "solver.print_level=12",
                "solver.formulation=single-shooting",
            ],
            &[
                "obstacles=[]",
                "solver.ipopt.mu_strategy=\"adaptive\"",
                "solver.ipopt.mumps_scaling=2",
                "solver.ipopt.bound_push=1.0",
            ],
            &["obstacles=[{min=[0,0],max=[1,1]},{min=[-3,2],max=[5,2.5]}]", "solver.ipopt.warm_start_init_point=false"],
        ];
        for sets in variants {
            let original = loaded(sets);
            let text = to_toml(&original, Path::new("configs/default.toml")).unwrap();
            let again =
                parse(Path::new("printed.toml"), &text, &[]).unwrap_or_else(|e| panic!("{sets:?}: {e}\n{text}"));
            assert_eq!(again.problem, original.problem, "{sets:?}\n{text}");
            assert_eq!(to_toml(&again, Path::new("configs/default.toml")).unwrap(), text, "{sets:?}: not idempotent");
        }
    }
}
