//! The config's error type, `ConfigError`, and `Origin`, where in the input a bad value came from.

use std::fmt;
use std::path::PathBuf;

use crate::io::overrides::OverrideError;

use super::MAX_CONFIG_BYTES;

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn origin_reads_as_a_parenthesised_suffix_or_nothing() {
        assert_eq!(Origin::File { line: 3, column: 7 }.to_string(), " (line 3, column 7)");
        assert_eq!(Origin::Set("--set horizon.dt=0".into()).to_string(), " (from --set horizon.dt=0)");
        assert_eq!(Origin::Unknown.to_string(), "");
    }

    #[test]
    fn errors_name_the_file_the_key_and_where_it_was_given() {
        let invalid = ConfigError::Invalid {
            path: "c.toml".into(),
            key: "horizon.dt".into(),
            origin: Origin::File { line: 2, column: 6 },
            message: "0 is out of range".into(),
        };
        assert_eq!(invalid.to_string(), "c.toml: horizon.dt (line 2, column 6): 0 is out of range");
        let schema = ConfigError::Schema {
            path: "c.toml".into(),
            key: "goal".into(),
            origin: Origin::Unknown,
            message: "missing field `position`".into(),
        };
        assert_eq!(schema.to_string(), "c.toml: goal: missing field `position`");
        let syntax = ConfigError::Syntax {
            path: "<stdin>".into(),
            origin: Origin::File { line: 1, column: 4 },
            message: "expected `=`".into(),
        };
        assert_eq!(syntax.to_string(), "<stdin>: TOML syntax error (line 1, column 4): expected `=`");
        let large = ConfigError::TooLarge { path: "big.toml".into() };
        assert_eq!(large.to_string(), format!("config file big.toml is larger than {} bytes", 16 * 1024 * 1024));
    }
}
