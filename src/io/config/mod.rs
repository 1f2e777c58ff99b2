//! Configuration: TOML text → raw serde structs (unknown keys rejected) → `--set` overrides →
//! validated `Problem`. Every check happens here, before any Ipopt call. This module reads the
//! text and holds the entry points; the schema (`raw`), the error type (`error`), key locations
//! (`locate`), the checks (`validate`, `ipopt_options`, `warm_start`) and `--print-config`
//! (`print`) live in its submodules.

mod error;
mod ipopt_options;
mod locate;
mod print;
mod raw;
mod validate;
mod warm_start;

use std::path::{Path, PathBuf};

use crate::io::overrides::{Override, printable};
use crate::model::problem::Problem;

pub use error::{ConfigError, Origin};
use locate::{Locator, dotted, line_column, readable};
pub use print::to_toml;
pub use raw::{
    RawConfig, RawEndpoint, RawGoal, RawHorizon, RawInitialGuess, RawLimits, RawObstacle, RawPenalty, RawSolver,
    RawWeights,
};
pub use validate::DEFAULT_GOAL_VELOCITY_TOLERANCE;
use validate::validate;

/// Largest config file read (a planner config is a few hundred bytes; 10 000 obstacles ~ 0.5 MB).
pub const MAX_CONFIG_BYTES: u64 = 16 * 1024 * 1024;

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
