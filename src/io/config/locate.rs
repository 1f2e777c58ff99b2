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
