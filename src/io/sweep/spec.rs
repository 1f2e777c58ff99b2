//! A sweep's SPEC.toml: the base config and the swept keys (`[grid]`, `[zip]`, `[random]`),
//! checked, and its expansion into numbered points, each a list of `--set KEY=VALUE` overrides.
//!
//! Points are numbered from 0 in expansion order, which depends only on the spec: the grid's
//! cartesian product (its last key varies fastest), then the zip index, then the random draw
//! (fastest). A random value is a function of `(seed, key, draw index)` alone (ChaCha8 keyed by
//! the seed and the key's name, stream = the draw index), so a point's values never depend on
//! which other points are computed, nor on the other keys of `[random]` or their order.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

use crate::io::overrides::{Override, printable};

/// Largest spec file read.
pub const MAX_SPEC_BYTES: u64 = 16 * 1024 * 1024;
/// Most points a spec may expand to.
pub const MAX_POINTS: u64 = 10_000_000;

#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("cannot read sweep spec {path}: {source}; give plan sweep a readable SPEC.toml")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("sweep spec {path} is larger than {MAX_SPEC_BYTES} bytes")]
    TooLarge { path: PathBuf },
    #[error("sweep spec {path} is not UTF-8 text")]
    NotUtf8 { path: PathBuf },
    #[error("{path}: TOML syntax error (line {line}, column {column}): {message}")]
    Syntax { path: PathBuf, line: usize, column: usize, message: String },
    #[error("{path}: {key}: {message}")]
    Invalid { path: PathBuf, key: String, message: String },
}

/// How a `[random]` key is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform on [low, high).
    Uniform(f64, f64),
    /// Normal with this mean and standard deviation (Box–Muller).
    Normal(f64, f64),
    /// One of these values, each equally likely.
    Choice(Vec<toml::Value>),
}

/// The `[random]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct Random {
    pub count: u64,
    pub seed: u64,
    pub keys: Vec<(String, Distribution)>,
}

/// A checked sweep spec.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// The spec file as given.
    pub path: PathBuf,
    /// `config` as written in the spec.
    pub config_as_written: String,
    /// `config` resolved against the spec file's directory.
    pub config: PathBuf,
    pub grid: Vec<(String, Vec<toml::Value>)>,
    pub zip: Vec<(String, Vec<toml::Value>)>,
    pub random: Option<Random>,
}

impl Spec {
    /// Reads and checks a spec file.
    pub fn load(path: &Path) -> Result<Spec, SpecError> {
        let read = |source| SpecError::Read { path: path.to_path_buf(), source };
        if std::fs::metadata(path).map_err(read)?.is_dir() {
            return Err(read(std::io::Error::other("it is a directory")));
        }
        let bytes = crate::io::output::read_bounded(path, MAX_SPEC_BYTES).map_err(read)?;
        let bytes = bytes.ok_or_else(|| SpecError::TooLarge { path: path.to_path_buf() })?;
        let text = String::from_utf8(bytes).map_err(|_| SpecError::NotUtf8 { path: path.to_path_buf() })?;
        Spec::parse(path, &text)
    }

    /// Checks spec text (`path` names it in messages; `config` is relative to its directory).
    pub fn parse(path: &Path, text: &str) -> Result<Spec, SpecError> {
        let invalid =
            |key: &str, message: String| SpecError::Invalid { path: path.to_path_buf(), key: printable(key), message };
        // toml_edit keeps the file's key order, which fixes the expansion order.
        let doc: toml_edit::DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
            let (line, column) = e.span().map_or((1, 1), |s| line_column(text, s.start));
            SpecError::Syntax { path: path.to_path_buf(), line, column, message: printable(e.message().trim()) }
        })?;
        let mut config = None;
        let mut grid = Vec::new();
        let mut zip = Vec::new();
        let mut random = None;
        for (name, item) in doc.iter() {
            match name {
                "config" => {
                    let Some(s) = item.as_str() else {
                        return Err(invalid(
                            "config",
                            "must be a string: the base config file, relative to the spec".into(),
                        ));
                    };
                    config = Some(s.to_string());
                }
                "grid" => grid = lists(item, "grid", &invalid)?,
                "zip" => zip = lists(item, "zip", &invalid)?,
                "random" => random = Some(random_table(item, &invalid)?),
                other => {
                    return Err(invalid(
                        other,
                        "unknown key; a spec has `config`, `[grid]`, `[zip]` and `[random]`".into(),
                    ));
                }
            }
        }
        let Some(config_as_written) = config else {
            return Err(invalid(
                "config",
                "missing: name the base config, e.g. config = \"configs/default.toml\"".into(),
            ));
        };
        if let Some(((k0, v0), (k, v))) =
            zip.first().and_then(|first| zip.iter().find(|(_, v)| v.len() != first.1.len()).map(|other| (first, other)))
        {
            return Err(invalid(
                &format!("zip.{k}"),
                format!(
                    "has {} values but zip.{k0} has {}; every [zip] list must have the same length",
                    v.len(),
                    v0.len()
                ),
            ));
        }
        let all: Vec<&String> = grid
            .iter()
            .map(|(k, _)| k)
            .chain(zip.iter().map(|(k, _)| k))
            .chain(random.iter().flat_map(|r: &Random| r.keys.iter().map(|(k, _)| k)))
            .collect();
        for a in &all {
            if let Some(b) = all.iter().find(|b| b.starts_with(&format!("{a}."))) {
                return Err(invalid(
                    b,
                    format!(
                        "is part of {a}, which is swept too; the later override would hide the other (sweep one of them)"
                    ),
                ));
            }
        }
        let mut seen = std::collections::BTreeSet::new();
        let random_keys = random.iter().flat_map(|r: &Random| r.keys.iter().map(|(k, _)| k));
        for key in grid.iter().map(|(k, _)| k).chain(zip.iter().map(|(k, _)| k)).chain(random_keys) {
            if !seen.insert(key.clone()) {
                return Err(invalid(
                    key,
                    "is swept twice; a key may appear in one of [grid], [zip], [random] once".into(),
                ));
            }
            // The key must be one `--set` accepts (the value is checked per point).
            if format!("{key}=0").parse::<Override>().is_err() {
                return Err(invalid(
                    key,
                    "is not a config key: a dotted key needs non-empty parts, e.g. weights.obstacle".into(),
                ));
            }
        }
        let base = path.parent().unwrap_or(Path::new(""));
        let spec = Spec {
            path: path.to_path_buf(),
            config: base.join(&config_as_written),
            config_as_written,
            grid,
            zip,
            random,
        };
        if spec.points_u128() > u128::from(MAX_POINTS) {
            return Err(invalid(
                "grid",
                format!("expands to {} points; at most {MAX_POINTS} are allowed", spec.points_u128()),
            ));
        }
        Ok(spec)
    }

    fn points_u128(&self) -> u128 {
        let grid: u128 = self.grid.iter().map(|(_, v)| v.len() as u128).product();
        let zip = self.zip.first().map_or(1, |(_, v)| v.len() as u128);
        let random = self.random.as_ref().map_or(1, |r| u128::from(r.count));
        grid * zip * random
    }

    /// The number of points.
    pub fn points(&self) -> usize {
        self.points_u128() as usize
    }

    /// The swept keys, in column order: grid, zip, random.
    pub fn keys(&self) -> Vec<&str> {
        let random = self.random.iter().flat_map(|r| r.keys.iter().map(|(k, _)| k.as_str()));
        self.grid.iter().chain(&self.zip).map(|(k, _)| k.as_str()).chain(random).collect()
    }

    /// Point `p`'s value of every swept key, in column order.
    pub fn values(&self, point: usize) -> Vec<toml::Value> {
        let random_count = self.random.as_ref().map_or(1, |r| r.count as usize);
        let zip_count = self.zip.first().map_or(1, |(_, v)| v.len());
        let draw = point % random_count;
        let rest = point / random_count;
        let zip_index = rest % zip_count;
        let mut grid_index = rest / zip_count;
        let mut grid: Vec<toml::Value> = Vec::with_capacity(self.grid.len());
        for (_, values) in self.grid.iter().rev() {
            grid.push(values[grid_index % values.len()].clone());
            grid_index /= values.len();
        }
        grid.reverse();
        let zip = self.zip.iter().map(|(_, v)| v[zip_index].clone());
        let mut out: Vec<toml::Value> = grid.into_iter().chain(zip).collect();
        if let Some(r) = &self.random {
            out.extend(r.keys.iter().map(|(key, d)| sample(&mut key_rng(r.seed, key, draw), d)));
        }
        out
    }

    /// Point `p` as `--set` overrides, named in messages as coming from this point of the spec.
    pub fn overrides(&self, point: usize) -> Vec<Override> {
        self.keys()
            .iter()
            .zip(self.values(point))
            .map(|(key, value)| {
                let argument = format!("{key}={}", render(&value));
                let set: Override = argument.parse().expect("checked keys and TOML values always parse");
                let origin = format!("point {point} of {}: {argument}", self.path.display());
                set.given_as(origin)
            })
            .collect()
    }

    /// The spec as canonical JSON (key order kept; values as TOML text): what the spec hash and
    /// `--resume`'s comparison see.
    pub fn canonical(&self) -> serde_json::Value {
        use serde_json::{Value, json};
        let lists = |l: &[(String, Vec<toml::Value>)]| {
            Value::Array(l.iter().map(|(k, v)| json!([k, v.iter().map(render).collect::<Vec<_>>()])).collect())
        };
        let random = self.random.as_ref().map_or(Value::Null, |r| {
            let keys: Vec<Value> = r
                .keys
                .iter()
                .map(|(k, d)| {
                    let d = match d {
                        Distribution::Uniform(a, b) => json!({"uniform": [render(&(*a).into()), render(&(*b).into())]}),
                        Distribution::Normal(m, s) => json!({"normal": [render(&(*m).into()), render(&(*s).into())]}),
                        Distribution::Choice(v) => json!({"choice": v.iter().map(render).collect::<Vec<_>>()}),
                    };
                    json!([k, d])
                })
                .collect();
            json!({"count": r.count, "seed": r.seed, "keys": keys})
        });
        json!({"config": self.config_as_written, "grid": lists(&self.grid), "zip": lists(&self.zip), "random": random})
    }
}

/// Points are handed out in chunks of this many consecutive points (`p / CHUNK` is the chunk):
/// a worker solves a chunk in order, a shard is a run of whole chunks (or of single points when
/// there are fewer chunks than shards), and a `--warm-start neighbour` chain never crosses a
/// chunk boundary, so the start of every point (and with it its result) depends only on the
/// spec, not on `--jobs` or `--shard` (a shard that starts inside a chunk solves the chain
/// before its first point again, without recording it).
pub const CHUNK: usize = 16;

/// The chunks (as a point range each) of `points` points.
pub fn chunks(points: usize) -> Vec<std::ops::Range<usize>> {
    (0..points.div_ceil(CHUNK)).map(|c| c * CHUNK..((c + 1) * CHUNK).min(points)).collect()
}

/// The points of shard `index` of `count`: the chunks `[index·C/count, (index+1)·C/count)` of
/// the C chunks; when C < count (a small spec on a large array), the points
/// `[index·P/count, (index+1)·P/count)` of the P points instead, so that every task gets some.
/// Consecutive and disjoint, together every point.
pub fn shard_points(points: usize, index: usize, count: usize) -> std::ops::Range<usize> {
    let c = points.div_ceil(CHUNK);
    if c < count {
        return index * points / count..(index + 1) * points / count;
    }
    let first = index * c / count;
    let end = (index + 1) * c / count;
    (first * CHUNK).min(points)..(end * CHUNK).min(points)
}

impl Spec {
    /// With `--warm-start neighbour`, the point whose solution point `p` starts from: `p − 1`,
    /// when it is in the same chunk and its swept values differ from `p`'s in exactly one key
    /// (the start is then cold anyway unless `p − 1` converged).
    pub fn neighbour(&self, point: usize) -> Option<usize> {
        if point.is_multiple_of(CHUNK) {
            return None;
        }
        let (a, b) = (self.values(point - 1), self.values(point));
        let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        (differing == 1).then_some(point - 1)
    }
}

/// A value as TOML text, the way results.csv and `--set` show it (`250`, `[10, 8]`, `"x"`).
pub fn render(value: &toml::Value) -> String {
    value.to_string()
}

/// A value as a results.csv cell: a string as itself (`bang-bang`, not `"bang-bang"`), any other
/// value as TOML text (`250`, `0.5`, `true`, `[9, 7]`); CSV quoting is the writer's.
pub fn cell(value: &toml::Value) -> String {
    match value {
        toml::Value::String(s) => s.clone(),
        other => render(other),
    }
}

/// The spec hash: 16 hex digits of SHA-256 over the canonical spec without the spelling of its
/// `config` path (the manifest compares the resolved path) and the base config's canonical text
/// (`config::Base::canonical`: a comment or a reformatting changes nothing).
pub fn spec_hash(canonical: &serde_json::Value, base_config: &str) -> String {
    use sha2::{Digest, Sha256};
    let mut hasher = Sha256::new();
    let mut swept = canonical.clone();
    if let Some(map) = swept.as_object_mut() {
        map.remove("config");
    }
    hasher.update(swept.to_string().as_bytes());
    hasher.update(b"\n");
    hasher.update(base_config.as_bytes());
    hasher.finalize().iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// What changed between the swept keys of two canonical specs, one line per difference (empty:
/// none). The spelling of `config` is not compared: the manifest compares the resolved path.
pub fn differences(was: &serde_json::Value, now: &serde_json::Value) -> Vec<String> {
    let mut out = Vec::new();
    for table in ["grid", "zip"] {
        let entries = |v: &serde_json::Value| -> Vec<(String, String)> {
            v[table]
                .as_array()
                .map(|a| a.iter().map(|e| (e[0].as_str().unwrap_or("").to_string(), e[1].to_string())).collect())
                .unwrap_or_default()
        };
        let (a, b) = (entries(was), entries(now));
        for (k, v) in &a {
            match b.iter().find(|(k2, _)| k2 == k) {
                None => out.push(format!("[{table}] {k}: removed (was {v})")),
                Some((_, v2)) if v2 != v => out.push(format!("[{table}] {k}: was {v}, now {v2}")),
                _ => {}
            }
        }
        for (k, v) in &b {
            if !a.iter().any(|(k1, _)| k1 == k) {
                out.push(format!("[{table}] {k}: added ({v})"));
            }
        }
        let order = |e: &[(String, String)]| e.iter().map(|(k, _)| k.clone()).collect::<Vec<_>>();
        if out.is_empty() && order(&a) != order(&b) {
            out.push(format!("[{table}]: the key order changed (it fixes the point numbering)"));
        }
    }
    if was["random"] != now["random"] {
        out.push(format!("[random]: was {}, now {}", was["random"], now["random"]));
    }
    out
}

fn lists(
    item: &toml_edit::Item,
    table: &str,
    invalid: &impl Fn(&str, String) -> SpecError,
) -> Result<Vec<(String, Vec<toml::Value>)>, SpecError> {
    if item.as_table_like().is_none() {
        return Err(invalid(table, format!("must be a table: [{table}] with \"KEY\" = [values…]")));
    }
    let mut out = Vec::new();
    for (key, value) in leaves(item, "", &|_| false) {
        let name = format!("{table}.{key}");
        let toml::Value::Array(values) = to_value(value, &name, invalid)? else {
            return Err(invalid(&name, "must be a list of values, e.g. [100, 250, 500]".into()));
        };
        if values.is_empty() {
            return Err(invalid(&name, "is an empty list; give at least one value".into()));
        }
        out.push((key, values));
    }
    Ok(out)
}

/// The leaves of a table in file order, by dotted key: `"weights.obstacle" = …` and
/// `weights.obstacle = …` (a dotted TOML key, i.e. a nested table) name the same key.
/// `is_leaf` stops the descent at tables that are values (a distribution).
fn leaves<'a>(
    item: &'a toml_edit::Item,
    prefix: &str,
    is_leaf: &dyn Fn(&toml_edit::Item) -> bool,
) -> Vec<(String, &'a toml_edit::Item)> {
    let mut out = Vec::new();
    if let Some(t) = item.as_table_like() {
        for (key, value) in t.iter() {
            let name = if prefix.is_empty() { key.to_string() } else { format!("{prefix}.{key}") };
            match value.as_table_like() {
                Some(_) if !is_leaf(value) => out.extend(leaves(value, &name, is_leaf)),
                _ => out.push((name, value)),
            }
        }
    }
    out
}

fn random_table(item: &toml_edit::Item, invalid: &impl Fn(&str, String) -> SpecError) -> Result<Random, SpecError> {
    let Some(t) = item.as_table_like() else {
        return Err(invalid(
            "random",
            "must be a table: [random] with count, seed and KEY = { uniform = [a, b] }".into(),
        ));
    };
    let integer = |key: &str, min: i64| -> Result<u64, SpecError> {
        let name = format!("random.{key}");
        match t.get(key).map(|i| to_value(i, &name, invalid)).transpose()? {
            Some(toml::Value::Integer(n)) if n >= min => Ok(n as u64),
            Some(other) => Err(invalid(&name, format!("{} is not an integer >= {min}", render(&other)))),
            None => {
                Err(invalid(&name, "missing: [random] needs count (an integer >= 1) and seed (an integer >= 0)".into()))
            }
        }
    };
    let count = integer("count", 1)?;
    let seed = integer("seed", 0)?;
    let mut keys = Vec::new();
    // `{ uniform = [a, b] }` is a value; a dotted key (`obstacles.0.min = …`) is a path.
    let is_distribution = |item: &toml_edit::Item| item.as_inline_table().is_some_and(|t| !t.is_dotted());
    for (key, value) in
        leaves(item, "", &is_distribution).into_iter().filter(|(k, _)| !matches!(k.as_str(), "count" | "seed"))
    {
        let name = format!("random.{key}");
        let shape = "must be { uniform = [low, high] }, { normal = [mean, sd] } or { choice = [values…] }";
        let toml::Value::Table(d) = to_value(value, &name, invalid)? else {
            return Err(invalid(&name, shape.into()));
        };
        if d.len() != 1 {
            return Err(invalid(&name, shape.into()));
        }
        let (kind, args) = d.into_iter().next().expect("one entry");
        let pair = |args: &toml::Value| -> Option<(f64, f64)> {
            let a = args.as_array()?;
            let num = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
            (a.len() == 2).then_some((num(&a[0])?, num(&a[1])?)).filter(|(x, y)| x.is_finite() && y.is_finite())
        };
        let distribution = match kind.as_str() {
            "uniform" => match pair(&args) {
                Some((a, b)) if a < b => Distribution::Uniform(a, b),
                _ => return Err(invalid(&name, "uniform needs [low, high], finite numbers with low < high".into())),
            },
            "normal" => match pair(&args) {
                Some((m, s)) if s > 0.0 => Distribution::Normal(m, s),
                _ => return Err(invalid(&name, "normal needs [mean, sd], finite numbers with sd > 0".into())),
            },
            "choice" => match args {
                toml::Value::Array(v) if !v.is_empty() => Distribution::Choice(v),
                _ => return Err(invalid(&name, "choice needs a non-empty list of values".into())),
            },
            other => return Err(invalid(&name, format!("unknown distribution `{}`; {shape}", printable(other)))),
        };
        keys.push((key, distribution));
    }
    if keys.is_empty() {
        return Err(invalid("random", "draws no key; add KEY = { uniform = [low, high] } (or normal, choice)".into()));
    }
    Ok(Random { count, seed, keys })
}

/// A toml_edit item as a plain TOML value.
fn to_value(
    item: &toml_edit::Item,
    name: &str,
    invalid: &impl Fn(&str, String) -> SpecError,
) -> Result<toml::Value, SpecError> {
    let text = match item {
        toml_edit::Item::Value(v) => v.to_string(),
        toml_edit::Item::Table(t) => t.clone().into_inline_table().to_string(),
        _ => return Err(invalid(name, "must be a value".into())),
    };
    format!("v = {}", text.trim())
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .ok_or_else(|| invalid(name, "is not a plain TOML value".into()))
}

/// The generator of one `[random]` key's draws: ChaCha8 keyed by SHA-256 of the seed and the
/// key's name, the draw index as its stream.
fn key_rng(seed: u64, key: &str, draw: usize) -> ChaCha8Rng {
    use sha2::{Digest, Sha256};
    let mut hasher = Sha256::new();
    hasher.update(seed.to_le_bytes());
    hasher.update(key.as_bytes());
    let mut rng = ChaCha8Rng::from_seed(hasher.finalize().into());
    rng.set_stream(draw as u64);
    rng
}

/// A uniform double in [0, 1) from 53 random bits.
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

fn sample(rng: &mut ChaCha8Rng, d: &Distribution) -> toml::Value {
    match d {
        Distribution::Uniform(a, b) => toml::Value::Float(a + (b - a) * unit(rng)),
        Distribution::Normal(mean, sd) => {
            let u1 = 1.0 - unit(rng); // (0, 1]: ln is finite
            let u2 = unit(rng);
            toml::Value::Float(mean + sd * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos())
        }
        Distribution::Choice(values) => {
            let i = ((unit(rng) * values.len() as f64) as usize).min(values.len() - 1);
            values[i].clone()
        }
    }
}

fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// The point's swept values as `KEY=VALUE, …` for messages.
pub fn describe(keys: &[&str], values: &[toml::Value]) -> String {
    let mut out = String::new();
    for (i, (k, v)) in keys.iter().zip(values).enumerate() {
        let _ = write!(out, "{}{k}={}", if i == 0 { "" } else { ", " }, render(v));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> Spec {
        Spec::parse(Path::new("s/spec.toml"), text).unwrap()
    }

    fn error(text: &str) -> String {
        Spec::parse(Path::new("spec.toml"), text).unwrap_err().to_string()
    }

    #[test]
    fn the_grid_is_a_product_with_its_last_key_fastest_then_zip_then_random() {
        let s = spec(
            "config = \"../c.toml\"\n[grid]\na = [1, 2]\nb = [10, 20, 30]\n[zip]\nc = [5, 6]\nd = [7, 8]\n\
             [random]\ncount = 2\nseed = 1\ne = { choice = [\"x\", \"y\"] }\n",
        );
        assert_eq!(s.config, Path::new("s/../c.toml"));
        assert_eq!(s.points(), 2 * 3 * 2 * 2);
        assert_eq!(s.keys(), ["a", "b", "c", "d", "e"]);
        let ints = |p| s.values(p)[..4].iter().map(|v| v.as_integer().unwrap()).collect::<Vec<_>>();
        assert_eq!(ints(0), [1, 10, 5, 7]);
        assert_eq!(ints(1), [1, 10, 5, 7], "the random draw varies fastest");
        assert_eq!(ints(2), [1, 10, 6, 8]);
        assert_eq!(ints(4), [1, 20, 5, 7]);
        assert_eq!(ints(12), [2, 10, 5, 7]);
        assert_eq!(ints(23), [2, 30, 6, 8]);
        // The same draw index gives the same random values at every grid point.
        assert_eq!(s.values(1)[4], s.values(23)[4]);
        assert_eq!(s.overrides(23).iter().map(|o| o.argument().to_string()).collect::<Vec<_>>()[..2], ["a=2", "b=30"]);
    }

    #[test]
    fn random_draws_depend_only_on_the_seed_and_the_draw_and_follow_their_distribution() {
        let s = spec(
            "config = \"c.toml\"\n[random]\ncount = 4000\nseed = 7\nu = { uniform = [3.0, 4.0] }\nn = { normal = [1, 2] }\n",
        );
        let draws: Vec<(f64, f64)> =
            (0..4000).map(|p| s.values(p)).map(|v| (v[0].as_float().unwrap(), v[1].as_float().unwrap())).collect();
        assert!(draws.iter().all(|(u, _)| (3.0..4.0).contains(u)));
        let mean = |f: &dyn Fn(&(f64, f64)) -> f64| draws.iter().map(f).sum::<f64>() / draws.len() as f64;
        assert!((mean(&|d| d.0) - 3.5).abs() < 0.02);
        let m = mean(&|d| d.1);
        let sd = (mean(&|d| (d.1 - m).powi(2))).sqrt();
        assert!((m - 1.0).abs() < 0.1 && (sd - 2.0).abs() < 0.1, "normal: mean {m}, sd {sd}");
        // Another key, or another order of the keys, leaves each key's draws as they were.
        let swapped = spec(
            "config = \"c.toml\"\n[random]\ncount = 4000\nseed = 7\nw = { choice = [1, 2] }\nn = { normal = [1, 2] }\nu = { uniform = [3.0, 4.0] }\n",
        );
        let (a, b) = (s.values(1234), swapped.values(1234));
        assert_eq!((&a[0], &a[1]), (&b[2], &b[1]));
        let other = spec(
            "config = \"c.toml\"\n[random]\ncount = 4000\nseed = 8\nu = { uniform = [3.0, 4.0] }\nn = { normal = [1, 2] }\n",
        );
        assert_ne!(s.values(0), other.values(0));
    }

    #[test]
    fn bad_specs_name_the_key_and_the_fix() {
        let overlap = error("config = \"c\"\n[grid]\n\"goal.position.1\" = [5, 6]\n\"goal.position\" = [[1, 2]]\n");
        assert!(overlap.contains("goal.position.1: is part of goal.position, which is swept too"), "{overlap}");
        assert!(error("config = \"c\"\n[grid]\n\"weights.\" = [1]\n").contains("weights.: is not a config key"));
        assert!(error("[grid]\na = [1]\n").contains("config: missing"));
        assert!(
            error("config = \"c\"\n[grid]\nweights.obstacle = 5\n").contains("grid.weights.obstacle: must be a list")
        );
        assert!(
            error("config = \"c\"\n[grid]\n\"weights.obstacle\" = []\n")
                .contains("grid.weights.obstacle: is an empty list")
        );
        assert!(error("config = \"c\"\n[zip]\na = [1, 2]\nb = [1]\n").contains("zip.b: has 1 values but zip.a has 2"));
        assert!(error("config = \"c\"\n[grid]\na = [1]\n[zip]\na = [2]\n").contains("a: is swept twice"));
        assert!(
            error("config = \"c\"\n[random]\nseed = 1\nx = { uniform = [0, 1] }\n").contains("random.count: missing")
        );
        assert!(
            error("config = \"c\"\n[random]\ncount = 3\nseed = 1\nx = { uniform = [1, 0] }\n").contains("low < high")
        );
        assert!(
            error("config = \"c\"\n[random]\ncount = 3\nseed = 1\nx = { gauss = [1, 0] }\n")
                .contains("unknown distribution `gauss`")
        );
        assert!(error("config = \"c\"\nextra = 1\n").contains("extra: unknown key"));
        assert!(error("config = \"c\"\n[grid\n").starts_with("spec.toml: TOML syntax error (line 2"));
        assert!(error("config = \"c\"\n[grid]\na = [1,2]\nb = [1,2]\nc = [1,2]\nd=[1,2]\ne=[1,2]\nf=[1,2]\ng=[1,2]\nh=[1,2]\ni=[1,2]\nj=[1,2]\nk=[1,2]\nl=[1,2]\nm=[1,2]\nn=[1,2]\no=[1,2]\np=[1,2]\nq=[1,2]\nr=[1,2]\ns=[1,2]\nt=[1,2]\nu=[1,2]\nv=[1,2]\nw=[1,2]\nx=[1,2]\ny=[1,2]\nz=[1,2]\nzz=[1,2]\n").contains("at most"));
    }

    #[test]
    fn shards_are_runs_of_whole_chunks_that_cover_every_point_once() {
        for points in [1, 15, 16, 17, 200, 1000] {
            for count in [1, 2, 3, 4, 7, 100] {
                let shards: Vec<_> = (0..count).map(|i| shard_points(points, i, count)).collect();
                assert_eq!(shards[0].start, 0);
                assert_eq!(shards[count - 1].end, points);
                for w in shards.windows(2) {
                    assert_eq!(w[0].end, w[1].start);
                }
                if points.div_ceil(CHUNK) >= count {
                    assert!(shards.iter().all(|s| s.start % CHUNK == 0 && !s.is_empty()), "{points}/{count}");
                } else {
                    // A small spec is spread over every task: none empty while there are points.
                    let sizes: Vec<usize> = shards.iter().map(|s| s.len()).collect();
                    let (min, max) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
                    assert!(max - min <= 1, "{points}/{count}: {sizes:?}");
                    assert_eq!(sizes.iter().filter(|&&n| n == 0).count(), count.saturating_sub(points));
                }
            }
        }
        assert_eq!(chunks(33), [0..16, 16..32, 32..33]);
    }

    #[test]
    fn a_neighbour_differs_in_one_key_and_shares_the_chunk() {
        let s = spec("config = \"c.toml\"\n[grid]\na = [1, 2, 3]\nb = [1, 2, 3, 4, 5, 6, 7]\n");
        assert_eq!(s.neighbour(0), None);
        assert_eq!(s.neighbour(1), Some(0));
        assert_eq!(s.neighbour(7), None, "a and b both change at the carry");
        assert_eq!(s.neighbour(8), Some(7));
        assert_eq!(s.neighbour(16), None, "a chunk starts cold");
    }

    #[test]
    fn the_canonical_form_ignores_formatting_and_the_differences_name_the_key() {
        let a = spec("config = \"c.toml\"\n[grid]\n\"weights.obstacle\" = [100, 250]\n");
        let b = spec("# a comment\nconfig = 'c.toml'\n[grid]\nweights.obstacle = [ 100,250 ]\n");
        assert_eq!(a.canonical(), b.canonical());
        assert_eq!(spec_hash(&a.canonical(), "x"), spec_hash(&b.canonical(), "x"));
        assert_ne!(spec_hash(&a.canonical(), "x"), spec_hash(&a.canonical(), "y"));
        let c = spec("config = \"c.toml\"\n[grid]\n\"weights.obstacle\" = [100, 300]\n\"goal.position\" = [[1, 2]]\n");
        let d = differences(&a.canonical(), &c.canonical());
        assert_eq!(
            d,
            [
                "[grid] weights.obstacle: was [\"100\",\"250\"], now [\"100\",\"300\"]",
                "[grid] goal.position: added ([\"[1, 2]\"])"
            ]
        );
    }
}
