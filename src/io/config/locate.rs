//! Where a key's value came from (a `--set`, or a line and column found through toml_edit's
//! spans), and serde's paths and messages rewritten in the config's own terms.

use std::path::Path;

use crate::io::overrides::{Override, printable};

use super::error::{ConfigError, Origin};

/// A serde path as the dotted key users write: `obstacles.0.min.1`, not `obstacles[0].min[1]`.
pub(super) fn dotted(path: &serde_path_to_error::Path) -> String {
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
pub(super) fn readable(message: &str) -> String {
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
pub(super) fn line_column(text: &str, offset: usize) -> Origin {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    Origin::File { line, column }
}

/// Finds where a dotted key (`obstacles.0.min`) was given: a `--set`, or a span in the file.
pub(super) struct Locator<'a> {
    pub(super) path: &'a Path,
    /// The directory relative paths in the config are relative to.
    pub(super) base: &'a Path,
    pub(super) text: &'a str,
    pub(super) overrides: &'a [Override],
}

impl Locator<'_> {
    pub(super) fn origin(&self, key: &str) -> Origin {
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

    pub(super) fn schema(&self, key: &str, message: String) -> ConfigError {
        let origin = self.origin(key);
        let key = if key.is_empty() || key == "." { "(top level)".to_string() } else { printable(key) };
        ConfigError::Schema { path: self.path.to_path_buf(), origin, key, message: printable(&message) }
    }

    pub(super) fn invalid(&self, key: &str, message: impl Into<String>) -> ConfigError {
        ConfigError::Invalid {
            path: self.path.to_path_buf(),
            key: printable(key),
            origin: self.origin(key),
            message: printable(&message.into()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "\
[horizon]
steps = 40
dt = 0.25

[goal]
position = [9.0, 7.0]

[[obstacles]]
min = [1, 1]
max = [2, 2]

[[obstacles]]
min = [3, 3]
max =   [4, 5]
";

    fn locator<'a>(text: &'a str, overrides: &'a [Override]) -> Locator<'a> {
        Locator { path: Path::new("c.toml"), base: Path::new(""), text, overrides }
    }

    #[test]
    fn readable_rewrites_serde_types_in_the_configs_terms() {
        assert_eq!(
            readable("invalid type: string \"ten\", expected u64 "),
            "invalid type: string \"ten\", expected a non-negative integer (0, 1, 2, ...)"
        );
        assert_eq!(
            readable("invalid value: integer `-1`, expected u32"),
            "invalid value: integer `-1`, expected a non-negative integer from 0 to 4294967295"
        );
        assert_eq!(
            readable("invalid type: integer `3`, expected struct RawHorizon"),
            "invalid type: integer `3`, expected a table"
        );
        assert_eq!(
            readable("invalid type: string \"x\", expected a sequence"),
            "invalid type: string \"x\", expected an array"
        );
        assert_eq!(
            readable("invalid type: boolean `true`, expected f64"),
            "invalid type: boolean `true`, expected a number"
        );
        assert_eq!(readable("missing field `dt`"), "missing field `dt`");
    }

    #[test]
    fn dotted_writes_serde_paths_as_config_keys() {
        let text = TEXT.replace("min = [3, 3]", "min = [3, \"three\"]");
        let table: toml::Table = text.parse().unwrap();
        let err =
            serde_path_to_error::deserialize::<_, Vec<super::super::raw::RawObstacle>>(table["obstacles"].clone())
                .unwrap_err();
        assert_eq!(dotted(err.path()), "1.min.1");
        let err = serde_path_to_error::deserialize::<_, super::super::raw::RawHorizon>(toml::Value::Table(
            "steps = 1\ndt = \"fast\"".parse().unwrap(),
        ))
        .unwrap_err();
        assert_eq!(dotted(err.path()), "dt");
    }

    #[test]
    fn line_column_counts_lines_and_characters_from_one() {
        assert_eq!(line_column("a = 1\nb = 2", 0), Origin::File { line: 1, column: 1 });
        assert_eq!(line_column("a = 1\nb = 2", 6), Origin::File { line: 2, column: 1 });
        assert_eq!(line_column("a = 1\nb = 2", 10), Origin::File { line: 2, column: 5 });
        // Columns count characters, not bytes.
        assert_eq!(line_column("s = \"ééé\" x", 12), Origin::File { line: 1, column: 10 });
        // An offset past the end is the end.
        assert_eq!(line_column("a\nb", 99), Origin::File { line: 2, column: 2 });
    }

    #[test]
    fn locator_finds_nested_keys_and_array_elements_in_the_file() {
        let loc = locator(TEXT, &[]);
        assert_eq!(loc.origin("horizon.dt"), Origin::File { line: 3, column: 6 });
        assert_eq!(loc.origin("goal.position"), Origin::File { line: 6, column: 12 });
        assert_eq!(loc.origin("goal.position.1"), Origin::File { line: 6, column: 18 });
        // An element of an array of tables, and an element inside it.
        assert_eq!(loc.origin("obstacles.1.max"), Origin::File { line: 14, column: 9 });
        assert_eq!(loc.origin("obstacles.1.max.1"), Origin::File { line: 14, column: 13 });
        assert_eq!(loc.origin("obstacles.0.min.0"), Origin::File { line: 9, column: 8 });
        // A key that is not in the file points at the deepest part that is, or nowhere.
        assert_eq!(loc.origin("goal.position.7"), Origin::File { line: 6, column: 12 });
        assert_eq!(loc.origin("solver.tol"), Origin::Unknown);
        assert_eq!(locator("not toml [", &[]).origin("horizon"), Origin::Unknown);
    }

    #[test]
    fn the_last_set_touching_a_key_is_its_origin() {
        let sets: Vec<Override> =
            ["horizon.dt=0.5", "goal.position=[1,2]", "horizon.dt=0.75"].iter().map(|s| s.parse().unwrap()).collect();
        let loc = locator(TEXT, &sets);
        assert_eq!(loc.origin("horizon.dt"), Origin::Set(sets[2].origin()));
        assert_eq!(loc.origin("goal.position.0"), Origin::Set(sets[1].origin()));
        assert_eq!(loc.origin("horizon.steps"), Origin::File { line: 2, column: 9 });
    }

    #[test]
    fn errors_carry_the_key_and_its_origin() {
        let loc = locator(TEXT, &[]);
        let ConfigError::Invalid { path, key, origin, message } = loc.invalid("horizon.steps", "too many") else {
            panic!("not Invalid")
        };
        assert_eq!(
            (path, key, origin, message.as_str()),
            ("c.toml".into(), "horizon.steps".to_string(), Origin::File { line: 2, column: 9 }, "too many")
        );
        let ConfigError::Schema { key, origin, .. } = loc.schema("", "unknown field".into()) else {
            panic!("not Schema")
        };
        assert_eq!((key.as_str(), origin), ("(top level)", Origin::Unknown));
    }
}
