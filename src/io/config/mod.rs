//! Configuration: TOML text → raw serde structs (unknown keys rejected) → `--set` overrides →
//! validated `Problem`. Every check happens here, before any Ipopt call. This module reads the
//! text and holds the entry points; the schema (`raw`), the error type (`error`), key locations
//! (`locate`), the checks (`validate`, `pass_through` for `[solver.ipopt]`, `warm_start`) and
//! `--print-config` (`print`) live in its submodules.

mod body;
mod error;
mod locate;
mod pass_through;
mod plain_obstacles;
mod print;
mod raw;
mod validate;
mod warm_start;

use std::path::{Path, PathBuf};

use crate::io::overrides::{Override, printable};
use crate::model::kinematics::DIM;
use crate::model::problem::Problem;

pub use error::{ConfigError, Origin};
use locate::{Locator, dotted, line_column, readable};
pub use print::{problem_hash, to_toml};
pub use raw::{
    RawConfig, RawEndpoint, RawExport, RawGoal, RawHorizon, RawInitialGuess, RawLimits, RawObstacle, RawPenalty,
    RawSolver, RawWeights,
};
pub use validate::DEFAULT_GOAL_VELOCITY_TOLERANCE;
use validate::validate;

/// Largest config file read (a planner config is a few hundred bytes; 10 000 obstacles ~ 0.5 MB).
pub const MAX_CONFIG_BYTES: u64 = 16 * 1024 * 1024;

/// A validated problem in `D` dimensions (2 or 3: the length of `start.position`) and the
/// warnings worth showing the user.
#[derive(Debug)]
pub struct Loaded<const D: usize = DIM> {
    pub problem: Problem<D>,
    pub warnings: Vec<String>,
    /// `initial_guess.from_csv` as the absolute path that was read (`problem.initial_trajectory`
    /// holds its contents).
    pub from_csv: Option<PathBuf>,
    /// `[export]`: how `--export-crazyflie` writes the plan (not part of the problem solved; a 3D
    /// config has no `export.altitude`, the plan has its own z).
    pub export: crate::io::crazyflie::ExportSettings,
    /// `[map]`: what was read from the map file (its boxes are in `problem.obstacles`).
    pub map: Option<crate::io::map::MapInfo>,
}

/// A validated config of either dimension: what `start.position`'s length made it.
#[derive(Debug)]
pub enum Validated {
    /// `start.position = [x, y]`.
    Plane(Loaded<2>),
    /// `start.position = [x, y, z]`.
    Space(Loaded<3>),
}

impl Validated {
    /// The 2D problem, or, for a 3D config, the error of a caller that plans 2D problems only
    /// (the library's `load`/`parse`), naming `start.position`.
    fn planar(self, path: &Path, text: &str, overrides: &[Override]) -> Result<Loaded, ConfigError> {
        match self {
            Validated::Plane(loaded) => Ok(loaded),
            Validated::Space(_) => Err(Locator { path, base: Path::new(""), text, overrides }.invalid(
                "start.position",
                "has 3 numbers, which makes this a 3D problem; this caller plans 2D problems (use load_any)",
            )),
        }
    }

    /// The config's warnings, whatever its dimension.
    pub fn warnings(&self) -> &[String] {
        match self {
            Validated::Plane(l) => &l.warnings,
            Validated::Space(l) => &l.warnings,
        }
    }

    /// The problem's solver settings, whatever its dimension.
    pub fn solver(&self) -> &crate::model::problem::SolverSettings {
        match self {
            Validated::Plane(l) => &l.problem.solver,
            Validated::Space(l) => &l.problem.solver,
        }
    }

    /// `problem_hash` of the problem, whatever its dimension.
    pub fn problem_hash(&self) -> String {
        match self {
            Validated::Plane(l) => problem_hash(l),
            Validated::Space(l) => problem_hash(l),
        }
    }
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
    let (name, text) = read_config(path)?;
    parse_any_in(&name, base_of(path), &text, overrides)?.planar(&name, &text, overrides)
}

/// [`load`] for a config of either dimension (a 3D one is a [`Validated::Space`]).
pub fn load_any(path: &Path, overrides: &[Override]) -> Result<Validated, ConfigError> {
    Source::read(path)?.load(overrides)
}

/// A config's text, read once (`-`: standard input), so that it can be validated here and,
/// unchanged, in another process (a `plan --jobs` worker, which cannot read standard input again).
#[derive(Debug, Clone)]
pub struct Source {
    /// The path as given (`-` for standard input): relative paths in the config are relative to
    /// its directory.
    path: PathBuf,
    text: String,
}

impl Source {
    /// Reads `path` (`-`: standard input), bounded as every config read is.
    pub fn read(path: &Path) -> Result<Source, ConfigError> {
        let (_, text) = read_config(path)?;
        Ok(Source { path: path.to_path_buf(), text })
    }

    /// The text another process read from `path`.
    pub fn of_text(path: &Path, text: String) -> Source {
        Source { path: path.to_path_buf(), text }
    }

    pub fn text(&self) -> &str {
        &self.text
    }

    /// The config with `overrides` applied, validated: what [`load_any`] of the path gives.
    pub fn load(&self, overrides: &[Override]) -> Result<Validated, ConfigError> {
        parse_any_in(&display_name(&self.path), base_of(&self.path), &self.text, overrides)
    }
}

/// The config's name in messages and its text (`-`: standard input).
fn read_config(path: &Path) -> Result<(PathBuf, String), ConfigError> {
    if path.as_os_str() == STDIN_ARG {
        let name = Path::new(STDIN_NAME);
        return Ok((name.to_path_buf(), read_stdin(name)?));
    }
    Ok((path.to_path_buf(), read_text(path)?))
}

/// What relative paths in the config are relative to: its directory, or the working directory
/// for standard input.
fn base_of(path: &Path) -> &Path {
    if path.as_os_str() == STDIN_ARG { Path::new("") } else { path.parent().unwrap_or(Path::new("")) }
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
    parse_any_in(path, path.parent().unwrap_or(Path::new("")), text, overrides)?.planar(path, text, overrides)
}

/// [`parse`] for config text of either dimension (a 3D one is a [`Validated::Space`]).
pub fn parse_any(path: &Path, text: &str, overrides: &[Override]) -> Result<Validated, ConfigError> {
    parse_any_in(path, path.parent().unwrap_or(Path::new("")), text, overrides)
}

/// Parses config text of either dimension whose relative paths are relative to `base` (`""`: the
/// working directory).
fn parse_any_in(path: &Path, base: &Path, text: &str, overrides: &[Override]) -> Result<Validated, ConfigError> {
    let locator = Locator { path, base, text, overrides };
    // A map's thousands of plain `[[obstacles]]` tables are read by hand (`plain_obstacles`)
    // unless an override reaches into them; the TOML parser then sees only their headers.
    let plain = if overrides.iter().any(|o| o.key().starts_with("obstacles")) {
        None
    } else {
        plain_obstacles::plain_obstacles(text)
    };
    if let Some(plain) = plain {
        let mut table = parse_table(path, &plain.text)?;
        // Each run of plain tables must have become one empty table, in an array of them:
        // otherwise (a header TOML reads otherwise than the scan did) the general path reads
        // the file.
        let headers = table.remove("obstacles");
        let all_empty = |a: &toml::value::Array| a.iter().all(|t| t.as_table().is_some_and(|t| t.is_empty()));
        if let Some(toml::Value::Array(a)) = &headers
            && a.len() == plain.runs
            && all_empty(a)
        {
            return finish_with(&locator, table, Some(plain.obstacles));
        }
    }
    let table = parse_table(path, text)?;
    finish(&locator, table)
}

/// The TOML table of config text, or its syntax error.
fn parse_table(path: &Path, text: &str) -> Result<toml::Table, ConfigError> {
    text.parse().map_err(|e: toml::de::Error| ConfigError::Syntax {
        path: path.to_path_buf(),
        origin: e.span().map_or(Origin::Unknown, |s| line_column(text, s.start)),
        message: printable(e.message().trim()),
    })
}

/// A config file read and parsed once, then overridden and validated many times: the base
/// config of a sweep, whose every point is `plan --config BASE --set …`.
#[derive(Debug, Clone)]
pub struct Base {
    path: PathBuf,
    text: String,
    table: toml::Table,
}

impl Base {
    /// Reads and parses (but does not validate) a config file.
    pub fn load(path: &Path) -> Result<Base, ConfigError> {
        let text = read_text(path)?;
        let table = parse_table(path, &text)?;
        Ok(Base { path: path.to_path_buf(), text, table })
    }

    /// The file's text, as read.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The parsed file written back as TOML (keys sorted, comments and formatting dropped):
    /// equal for two files that say the same.
    pub fn canonical(&self) -> String {
        self.table.to_string()
    }

    /// The config with these overrides applied, validated: exactly what `load_any(path,
    /// overrides)` gives, without reading and parsing the file again.
    pub fn with(&self, overrides: &[Override]) -> Result<Validated, ConfigError> {
        let base = self.path.parent().unwrap_or(Path::new(""));
        finish(&Locator { path: &self.path, base, text: &self.text, overrides }, self.table.clone())
    }
}

/// Applies the overrides to the parsed table, then deserialises and validates it.
fn finish(locator: &Locator<'_>, table: toml::Table) -> Result<Validated, ConfigError> {
    finish_with(locator, table, None)
}

/// [`finish`] with `obstacles` (read by `plain_obstacles`, and not in `table`) as the config's
/// `[[obstacles]]` when given.
fn finish_with(
    locator: &Locator<'_>,
    mut table: toml::Table,
    obstacles: Option<Vec<RawObstacle>>,
) -> Result<Validated, ConfigError> {
    let overrides = locator.overrides;
    for o in overrides {
        o.apply(&mut table)?;
    }
    let mut raw: RawConfig = serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let key = dotted(e.path());
        locator.schema(&key, readable(e.inner().message()))
    })?;
    if let Some(obstacles) = obstacles {
        raw.obstacles = obstacles;
    }
    validate(&raw, locator)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SEED: &str = include_str!("../../../configs/default.toml");

    #[test]
    fn standard_input_is_named_stdin_in_messages() {
        assert_eq!(display_name(Path::new("-")), PathBuf::from("<stdin>"));
        assert_eq!(display_name(Path::new("./-")), PathBuf::from("./-"));
        assert_eq!(display_name(Path::new("configs/a.toml")), PathBuf::from("configs/a.toml"));
    }

    #[test]
    fn unreadable_files_are_told_apart() {
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(load(dir.path(), &[]), Err(ConfigError::IsDirectory { .. })));
        let missing = dir.path().join("missing.toml");
        assert!(matches!(load(&missing, &[]), Err(ConfigError::Read { path, .. }) if path == missing));
        let latin1 = dir.path().join("latin1.toml");
        std::fs::write(&latin1, b"# caf\xe9\n").unwrap();
        assert!(matches!(load(&latin1, &[]), Err(ConfigError::NotUtf8 { path }) if path == latin1));
    }

    #[test]
    fn syntax_and_schema_errors_carry_their_place() {
        let Err(ConfigError::Syntax { origin, .. }) = parse(Path::new("c.toml"), "[horizon]\nsteps = = 3\n", &[])
        else {
            panic!("not a syntax error")
        };
        assert_eq!(origin, Origin::File { line: 2, column: 9 });
        let text = SEED.replacen("steps = ", "steps = -", 1);
        let Err(ConfigError::Schema { key, origin, message, .. }) = parse(Path::new("c.toml"), &text, &[]) else {
            panic!("not a schema error")
        };
        assert_eq!(key, "horizon.steps");
        assert!(matches!(origin, Origin::File { .. }), "{origin:?}");
        assert!(message.ends_with("expected a non-negative integer (0, 1, 2, ...)"), "{message}");
    }

    #[test]
    fn overrides_apply_before_validation_and_are_the_origin_of_what_they_break() {
        let sets: [Override; 1] = ["horizon.dt=-1".parse().unwrap()];
        let Err(ConfigError::Invalid { key, origin, .. }) = parse(Path::new("c.toml"), SEED, &sets) else {
            panic!("the override was not validated")
        };
        assert_eq!((key.as_str(), origin), ("horizon.dt", Origin::Set(sets[0].origin())));
        let ok: [Override; 1] = ["horizon.dt=0.2".parse().unwrap()];
        assert_eq!(parse(Path::new("c.toml"), SEED, &ok).unwrap().problem.dt, 0.2);
    }
}
