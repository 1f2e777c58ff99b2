//! `--set KEY=VALUE`: one config key overridden from the command line before validation.
//!
//! KEY is a dotted path (`weights.obstacle`, `obstacles.0.min`, `goal.position.1`); numeric parts
//! index arrays. VALUE is TOML (`250`, `[9, 7]`, `[{min=[2,3],max=[4,7]}]`, `"text"`); a bare
//! word such as `multi-start` is taken as a string.

use std::str::FromStr;

/// Most parts a `--set` key may have (the deepest real key, `obstacles.0.min.1`, has 4).
pub(crate) const MAX_KEY_PARTS: usize = 16;

/// `text` with control characters (line breaks, tabs, escapes) shown as `\n`, `\t`, `\u{1b}`,
/// so every message stays on its line.
pub fn printable(text: &str) -> String {
    text.chars().flat_map(|c| if c.is_control() { c.escape_default().collect::<Vec<_>>() } else { vec![c] }).collect()
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum OverrideError {
    #[error("--set {argument}: expected KEY=VALUE, e.g. --set weights.obstacle=250")]
    MissingEquals { argument: String },
    #[error("--set {argument}: the key is empty or has an empty part; write it as section.key, e.g. horizon.steps")]
    BadKey { argument: String },
    #[error(
        "--set {argument}: the key has more than {MAX_KEY_PARTS} parts; config keys are at most 4 deep (obstacles.0.min.1)"
    )]
    TooDeep { argument: String },
    #[error(
        "--set {argument}: VALUE is not TOML ({message}); numbers as 250 or 1e-6, arrays as [9, 7], strings as \"text\""
    )]
    BadValue { argument: String, message: String },
    #[error("--set {argument}: {at} is not a table or an array, so it has no key `{part}`")]
    NotContainer { argument: String, at: String, part: String },
    #[error("--set {argument}: {at} has no element {index}: the index is out of range ({}); {}", elements(*len, at), add_hint(at))]
    IndexOutOfRange { argument: String, at: String, index: usize, len: usize },
    #[error("--set {argument}: `{part}` is not an index of the array {at}: an index is a non-negative integer below its length ({}); {}", elements(*len, at), add_hint(at))]
    BadIndex { argument: String, at: String, part: String, len: usize },
}

/// "it has 2 elements, goal.position.0 to goal.position.1", for index errors.
fn elements(len: usize, at: &str) -> String {
    match len {
        0 => "it has 0 elements".to_string(),
        1 => format!("it has 1 element, {at}.0"),
        n => format!("it has {n} elements, {at}.0 to {at}.{}", n - 1),
    }
}

/// How to grow or replace an array (`--set` changes existing elements only).
fn add_hint(at: &str) -> String {
    if at == "obstacles" {
        "to add obstacles, give the whole list: --set 'obstacles=[{min=[x,y],max=[x,y]}, ...]'".to_string()
    } else {
        format!("or set the whole array: --set '{at}=[...]'")
    }
}

/// One parsed `--set` argument.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    argument: String,
    path: Vec<String>,
    value: toml::Value,
    /// How the user gave it, for messages: `--set KEY=VALUE`, or another flag it stands for.
    flag: Option<String>,
}

impl FromStr for Override {
    type Err = OverrideError;

    fn from_str(argument: &str) -> Result<Override, OverrideError> {
        let owned = || printable(argument);
        let (key, raw_value) =
            argument.split_once('=').ok_or_else(|| OverrideError::MissingEquals { argument: owned() })?;
        let path: Vec<String> = key.trim().split('.').map(|p| p.trim().to_string()).collect();
        if path.len() > MAX_KEY_PARTS {
            return Err(OverrideError::TooDeep { argument: owned() });
        }
        if path.iter().any(|p| p.is_empty()) {
            return Err(OverrideError::BadKey { argument: owned() });
        }
        let value =
            parse_value(raw_value.trim()).map_err(|message| OverrideError::BadValue { argument: owned(), message })?;
        Ok(Override { argument: argument.to_string(), path, value, flag: None })
    }
}

/// Parses VALUE as a TOML value; a bare word of letters, digits, `-`, `_`, `.`, `/` is a string.
fn parse_value(text: &str) -> Result<toml::Value, String> {
    let document = format!("value = {text}");
    match document.parse::<toml::Table>() {
        Ok(mut table) => table.remove("value").ok_or_else(|| "no value".to_string()),
        Err(e) => {
            let bare = !text.is_empty() && text.chars().all(|c| c.is_ascii_alphanumeric() || "-_./".contains(c));
            if bare { Ok(toml::Value::String(text.to_string())) } else { Err(printable(e.message().trim())) }
        }
    }
}

impl Override {
    /// The argument as the user wrote it.
    pub fn argument(&self) -> &str {
        &self.argument
    }

    /// Marks an override made on behalf of another flag (`--init FILE`), so messages name it.
    pub fn given_as(mut self, flag: impl Into<String>) -> Override {
        self.flag = Some(flag.into());
        self
    }

    /// The command-line words that produced this override.
    pub fn origin(&self) -> String {
        printable(&self.flag.clone().unwrap_or_else(|| format!("--set {}", self.argument)))
    }

    /// The dotted key.
    pub fn key(&self) -> String {
        self.path.join(".")
    }

    /// Whether this override set `key`, one of its parents or one of its children.
    pub fn touches(&self, key: &str) -> bool {
        let mine = self.key();
        key == mine || key.starts_with(&format!("{mine}.")) || mine.starts_with(&format!("{key}."))
    }

    /// Writes the value into the document, creating missing tables on the way.
    pub fn apply(&self, root: &mut toml::Table) -> Result<(), OverrideError> {
        // Walk a Value that owns the table, then hand the table back.
        let mut document = toml::Value::Table(std::mem::take(root));
        let result = self.apply_to(&mut document);
        if let toml::Value::Table(table) = document {
            *root = table;
        }
        result
    }

    fn apply_to(&self, document: &mut toml::Value) -> Result<(), OverrideError> {
        let (last, parents) = self.path.split_last().expect("a key has at least one part");
        let mut node = document;
        let mut at = String::new();
        for (i, part) in parents.iter().enumerate() {
            // A missing key followed by an index (`obstacles.0.min` without obstacles) is an
            // empty array, so the index is reported as out of range rather than becoming a table.
            let next_is_index = self.path[i + 1].parse::<usize>().is_ok();
            node = self.child(node, part, &at, Some(next_is_index))?;
            at = if at.is_empty() { part.clone() } else { format!("{at}.{part}") };
        }
        match node {
            toml::Value::Table(t) => {
                t.insert(last.clone(), self.value.clone());
            }
            toml::Value::Array(_) => {
                *self.child(node, last, &at, None)? = self.value.clone();
            }
            _ => return Err(self.not_container(&at, last)),
        }
        Ok(())
    }

    fn not_container(&self, at: &str, part: &str) -> OverrideError {
        OverrideError::NotContainer {
            argument: printable(&self.argument),
            at: if at.is_empty() { "the config".into() } else { printable(at) },
            part: printable(part),
        }
    }

    /// The entry `part` of `node`; `create` inserts it when missing, as an empty array
    /// (`Some(true)`) or an empty table (`Some(false)`).
    fn child<'v>(
        &self,
        node: &'v mut toml::Value,
        part: &str,
        at: &str,
        create: Option<bool>,
    ) -> Result<&'v mut toml::Value, OverrideError> {
        match node {
            toml::Value::Table(t) => {
                if let Some(as_array) = create
                    && !t.contains_key(part)
                {
                    let empty =
                        if as_array { toml::Value::Array(Vec::new()) } else { toml::Value::Table(toml::Table::new()) };
                    t.insert(part.to_string(), empty);
                }
                t.get_mut(part).ok_or_else(|| self.not_container(at, part))
            }
            toml::Value::Array(items) => {
                let len = items.len();
                let index: usize = part.parse().map_err(|_| OverrideError::BadIndex {
                    argument: printable(&self.argument),
                    at: printable(at),
                    part: printable(part),
                    len,
                })?;
                items.get_mut(index).ok_or_else(|| OverrideError::IndexOutOfRange {
                    argument: printable(&self.argument),
                    at: printable(at),
                    index,
                    len,
                })
            }
            _ => Err(self.not_container(at, part)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn applied(text: &str, args: &[&str]) -> Result<toml::Table, OverrideError> {
        let mut table: toml::Table = text.parse().unwrap();
        for a in args {
            a.parse::<Override>()?.apply(&mut table)?;
        }
        Ok(table)
    }

    #[test]
    fn sets_scalars_arrays_and_elements() {
        let t = applied(
            "[weights]\nobstacle = 500.0\n[goal]\nposition = [10.0, 8.0]\n[[obstacles]]\nmin = [1, 1]\nmax = [2, 2]\n",
            &["weights.obstacle=250", "goal.position=[9,7]", "obstacles.0.min=[0.5, 0.5]", "goal.position.1=6.5"],
        )
        .unwrap();
        assert_eq!(t["weights"]["obstacle"].as_integer(), Some(250));
        assert_eq!(t["goal"]["position"][0].as_integer(), Some(9));
        assert_eq!(t["goal"]["position"][1].as_float(), Some(6.5));
        assert_eq!(t["obstacles"][0]["min"][0].as_float(), Some(0.5));
    }

    #[test]
    fn creates_missing_tables_and_replaces_lists() {
        let t = applied("", &["penalty.alpha=5", "obstacles=[{min=[2,3],max=[4,7]}]"]).unwrap();
        assert_eq!(t["penalty"]["alpha"].as_integer(), Some(5));
        assert_eq!(t["obstacles"].as_array().unwrap().len(), 1);
        assert_eq!(t["obstacles"][0]["max"][1].as_integer(), Some(7));
    }

    #[test]
    fn bare_words_are_strings_but_broken_toml_is_an_error() {
        let t = applied("", &["initial_guess.strategy=multi-start"]).unwrap();
        assert_eq!(t["initial_guess"]["strategy"].as_str(), Some("multi-start"));
        assert!(matches!(applied("", &["goal.position=[9,7"]), Err(OverrideError::BadValue { .. })));
    }

    #[test]
    fn malformed_arguments_are_typed_errors() {
        assert!(matches!("weights.obstacle".parse::<Override>(), Err(OverrideError::MissingEquals { .. })));
        assert!(matches!("weights..obstacle=1".parse::<Override>(), Err(OverrideError::BadKey { .. })));
        assert!(matches!(
            applied("[[obstacles]]\nmin=[1,1]\nmax=[2,2]\n", &["obstacles.3.min=[0,0]"]),
            Err(OverrideError::IndexOutOfRange { index: 3, len: 1, .. })
        ));
        assert!(matches!(
            applied("[horizon]\nsteps = 20\n", &["horizon.steps.x=1"]),
            Err(OverrideError::NotContainer { .. })
        ));
    }

    #[test]
    fn deep_keys_and_control_characters_stay_harmless() {
        let deep = format!("{}=1", vec!["a"; 10_000].join("."));
        assert!(matches!(deep.parse::<Override>(), Err(OverrideError::TooDeep { .. })));
        let err = "weights.ob\nstacle".parse::<Override>().unwrap_err();
        assert!(!err.to_string().contains('\n'), "{err}");
        assert_eq!(printable("a\nb\tc"), "a\\nb\\tc");
    }

    #[test]
    fn touches_matches_parents_and_children() {
        let o: Override = "obstacles.0.min=[1,2]".parse().unwrap();
        assert!(o.touches("obstacles.0.min"));
        assert!(o.touches("obstacles"));
        assert!(o.touches("obstacles.0.min.1"));
        assert!(!o.touches("obstacles.1.min"));
    }
}
