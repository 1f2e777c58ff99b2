//! The checking logic shared by the libFuzzer target (`fuzz/fuzz_targets/config.rs`) and the
//! stable corpus replay (`tests/suite/fuzz_corpus.rs`); both take it in with `#[path] mod check;`.
//!
//! Input format: the bytes are split on 0xFF (a byte that never occurs in UTF-8). The first
//! piece is the config text, every further piece one `--set` argument (at most
//! `MAX_OVERRIDES`). Pieces that are not UTF-8 are decoded lossily (U+FFFD), so every input is
//! exercised. `--set` arguments that do not parse are checked (typed error, short message) and
//! then left out, so the rest of the input still reaches `config::parse`.
//!
//! What is asserted (any violation panics, which libFuzzer reports as a crash):
//! - nothing panics;
//! - every rejection is a typed `OverrideError` / `ConfigError` of a variant `parse` can
//!   produce, whose Display is non-empty and one or two lines, with 1-based file positions that
//!   lie inside the text;
//! - every accepted 2D config is a `Problem` that keeps the invariants the rest of plan relies on
//!   (steps in 1..=MAX_STEPS, dt > 0, everything finite, max_accel > 0, the other limits > 0 with
//!   the start velocity within them, obstacles min < max and
//!   within the limits, weights >= 0, alpha > 0, tol > 0, print_level <= 12, Ipopt pass-through
//!   options well formed), warnings are single non-empty lines, and parsing is deterministic;
//! - every accepted 3D config is a `Problem<3>` with the same invariants on its
//!   3-vectors and boxes (`check_spatial`), which `config::parse` (2D only) refuses naming
//!   `start.position`.

#![allow(dead_code)]

use std::path::Path;

use plan::io::config::{ConfigError, Loaded, Origin, Validated, parse, parse_any};
use plan::io::overrides::{Override, OverrideError};
use plan::model::problem::{MAX_OBSTACLES, MAX_PENALTY_TERMS, MAX_SAMPLES_PER_STEP, MAX_STEPS, Problem};
use plan::model::trajectory::variable_count;
use plan::solver::ipopt::OptionValue;

/// Separates the config text from the `--set` arguments, and the arguments from each other.
pub const SEPARATOR: u8 = 0xFF;
/// At most this many `--set` arguments are taken from one input (the rest is ignored).
pub const MAX_OVERRIDES: usize = 32;
/// The path the config is reported under.
pub const PATH: &str = "fuzz.toml";

/// What one input did, for statistics in the corpus replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Verdict {
    /// A 2D config, accepted.
    Accepted,
    /// A 3D config (`start.position = [x, y, z]`), accepted.
    Accepted3d,
    /// Rejected with a `ConfigError` of this variant (`Override:<variant>` for --set errors).
    Rejected(&'static str),
}

/// Splits raw fuzzer bytes into config text and `--set` arguments.
pub fn split_input(data: &[u8]) -> (String, Vec<String>) {
    let mut pieces = data.split(|&b| b == SEPARATOR);
    let text = String::from_utf8_lossy(pieces.next().unwrap_or(&[])).into_owned();
    let args = pieces.take(MAX_OVERRIDES).map(|p| String::from_utf8_lossy(p).into_owned()).collect();
    (text, args)
}

/// Builds fuzzer bytes from config text and `--set` arguments (the inverse of `split_input`).
pub fn join_input(text: &str, args: &[&str]) -> Vec<u8> {
    let mut out = text.as_bytes().to_vec();
    for a in args {
        out.push(SEPARATOR);
        out.extend_from_slice(a.as_bytes());
    }
    out
}

/// The fuzz entry point: panics on any violated property.
pub fn check_bytes(data: &[u8]) -> Verdict {
    let (text, args) = split_input(data);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    check_case(&text, &args)
}

/// Parses the `--set` arguments (checking the rejected ones) and then the config.
pub fn check_case(text: &str, args: &[&str]) -> Verdict {
    let mut overrides = Vec::with_capacity(args.len());
    for &arg in args {
        match arg.parse::<Override>() {
            Ok(o) => {
                assert_eq!(o.argument(), arg, "Override::argument must be the argument as given");
                assert!(!o.key().is_empty(), "an accepted override has an empty key: {arg:?}");
                assert!(o.touches(&o.key()), "an override must touch its own key: {arg:?}");
                overrides.push(o);
            }
            Err(e) => {
                check_override_error(&e, arg);
            }
        }
    }
    check_parsed(text, &overrides)
}

/// Runs `config::parse_any` (2D or 3D, as `start.position` says) on already parsed overrides
/// and checks the result; a 2D config must also be what `config::parse` returns.
pub fn check_parsed(text: &str, overrides: &[Override]) -> Verdict {
    let path = Path::new(PATH);
    match parse_any(path, text, overrides) {
        Ok(Validated::Plane(loaded)) => {
            check_loaded(&loaded);
            // Deterministic: the same input gives the same problem and warnings.
            let again = parse(path, text, overrides).expect("the second parse of an accepted config failed");
            assert_eq!(again.problem, loaded.problem, "parse is not deterministic");
            assert_eq!(again.warnings, loaded.warnings, "parse warnings are not deterministic");
            Verdict::Accepted
        }
        Ok(Validated::Space(loaded)) => {
            check_spatial(&loaded);
            let Ok(Validated::Space(again)) = parse_any(path, text, overrides) else {
                panic!("the second parse of an accepted 3D config did not give a 3D problem");
            };
            assert_eq!(again.problem, loaded.problem, "parse_any is not deterministic");
            assert_eq!(again.warnings, loaded.warnings, "parse_any warnings are not deterministic");
            // The 2D-only entry point refuses it, naming the key that made it 3D.
            match parse(path, text, overrides) {
                Err(ConfigError::Invalid { key, .. }) => assert_eq!(key, "start.position"),
                other => panic!("config::parse of a 3D config: {other:?}"),
            }
            Verdict::Accepted3d
        }
        Err(e) => Verdict::Rejected(check_config_error(&e, text)),
    }
}

/// The invariants of an accepted 3D config (`Loaded<3>`).
pub fn check_spatial(loaded: &Loaded<3>) {
    let p = &loaded.problem;
    assert!((1..=MAX_STEPS).contains(&p.steps), "steps {} outside 1..={MAX_STEPS}", p.steps);
    assert!(p.dt.is_finite() && p.dt > 0.0, "dt {} is not a finite number > 0", p.dt);
    for (what, v) in [
        ("start.position", &p.start[0]),
        ("start.velocity", &p.start[1]),
        ("goal.position", &p.goal[0]),
        ("goal.velocity", &p.goal[1]),
        ("initial_guess.accel", &p.guess_accel),
    ] {
        finite(v, what);
    }
    for a in p.max_accel {
        assert!(a.is_finite() && a > 0.0, "max_accel {a} is not a finite number > 0");
    }
    let l = &p.limits;
    for v in l.max_velocity.iter().flatten().chain(&l.max_speed).chain(&l.max_accel_norm) {
        assert!(v.is_finite() && *v > 0.0, "a limit {v} is not a finite number > 0: {l:?}");
    }
    assert_eq!(l.velocity_violation(&p.start[1]), None, "accepted a 3D start velocity beyond a limit");
    let w = &p.weights;
    for (name, v) in
        [("control", w.control), ("smoothness", w.smoothness), ("terminal", w.terminal), ("obstacle", w.obstacle)]
    {
        assert!(v.is_finite() && v >= 0.0, "weights.{name} = {v} is not a finite number >= 0");
    }
    assert!(p.obstacles.len() <= MAX_OBSTACLES, "{} obstacles", p.obstacles.len());
    assert!(p.steps * p.obstacles.len() <= MAX_PENALTY_TERMS, "too many penalty terms");
    for (i, b) in p.obstacles.iter().enumerate() {
        finite(&b.min, "obstacle min");
        finite(&b.max, "obstacle max");
        assert!((0..3).all(|a| b.min[a] < b.max[a]), "obstacle {i}: min {:?} not below max {:?}", b.min, b.max);
    }
    assert!(p.alpha.is_finite() && p.alpha > 0.0, "alpha {} is not a finite number > 0", p.alpha);
    for (name, t) in [("goal.tolerance", p.goal_tolerance), ("goal.velocity_tolerance", p.goal_velocity_tolerance)] {
        assert!(t.is_finite() && t >= 0.0, "{name} = {t}");
    }
    if let Some(z) = &p.initial_trajectory {
        assert_eq!(z.len(), p.variables(), "initial_trajectory length");
        finite(z, "initial_trajectory");
    }
    let s = &p.solver;
    assert!(s.tol.is_finite() && s.tol > 0.0, "solver.tol {} is not a finite number > 0", s.tol);
    assert!(s.print_level <= 12, "print_level {}", s.print_level);
    for w in &loaded.warnings {
        assert!(!w.trim().is_empty() && !w.contains('\n'), "warning {w:?}");
    }
}

/// A message is non-empty and one or two lines with no carriage return (the CLI prints it once
/// as `plan: error: …`), even where it quotes user text with control characters (plan escapes
/// them since the fix for the fuzzing finding; see fuzz/README.md). `echoes` names the user text
/// the message quotes, for the failure message only.
pub fn check_message(message: &str, what: &str, echoes: &[&str]) {
    assert!(!message.trim().is_empty(), "{what}: empty error message");
    let lines = message.split('\n').count();
    assert!(lines <= 2, "{what}: error message has {lines} lines: {message:?} (quoting {echoes:?})");
    assert!(!message.contains('\r'), "{what}: error message contains a carriage return: {message:?}");
}

fn override_variant(e: &OverrideError) -> &'static str {
    match e {
        OverrideError::MissingEquals { .. } => "Override:MissingEquals",
        OverrideError::BadKey { .. } => "Override:BadKey",
        OverrideError::BadValue { .. } => "Override:BadValue",
        OverrideError::NotContainer { .. } => "Override:NotContainer",
        OverrideError::IndexOutOfRange { .. } => "Override:IndexOutOfRange",
        OverrideError::BadIndex { .. } => "Override:BadIndex",
        OverrideError::TooDeep { .. } => "Override:TooDeep",
    }
}

fn check_override_error(e: &OverrideError, arg: &str) -> &'static str {
    let variant = override_variant(e);
    let argument = o_argument(e);
    let mut echoes = vec![argument];
    match e {
        OverrideError::NotContainer { at, part, .. } => echoes.extend([at.as_str(), part.as_str()]),
        OverrideError::IndexOutOfRange { at, .. } => echoes.push(at),
        OverrideError::BadIndex { at, part, .. } => echoes.extend([at.as_str(), part.as_str()]),
        // toml's message may quote part of VALUE.
        OverrideError::BadValue { message, .. } => echoes.push(message),
        _ => {}
    }
    check_message(&e.to_string(), variant, &echoes);
    assert_eq!(argument, plan::io::overrides::printable(arg), "{variant} names another argument");
    if let OverrideError::IndexOutOfRange { index, len, .. } = e {
        assert!(index >= len, "IndexOutOfRange with index {index} < len {len}");
    }
    if let OverrideError::BadIndex { part, .. } = e {
        assert!(part.parse::<usize>().is_err(), "BadIndex for the valid index `{part}`");
    }
    variant
}

fn check_origin(origin: &Origin, text: &str, what: &str) {
    if let Origin::File { line, column } = origin {
        let lines = text.split('\n').count();
        assert!(*line >= 1 && *line <= lines, "{what}: line {line} outside the text's {lines} lines");
        let width = text.split('\n').nth(line - 1).map_or(0, |l| l.chars().count());
        assert!(*column >= 1 && *column <= width + 1, "{what}: column {column} outside line {line} ({width} chars)");
    }
}

fn check_config_error(e: &ConfigError, text: &str) -> &'static str {
    let (variant, key, origin) = match e {
        ConfigError::Syntax { origin, message, .. } => {
            assert!(!message.is_empty(), "Syntax error without a message");
            ("Syntax", "", origin)
        }
        ConfigError::Schema { key, origin, message, .. } => {
            assert!(!key.is_empty() && !message.is_empty(), "Schema error without key or message");
            ("Schema", key.as_str(), origin)
        }
        ConfigError::Invalid { key, origin, message, .. } => {
            assert!(!key.is_empty() && !message.is_empty(), "Invalid error without key or message");
            ("Invalid", key.as_str(), origin)
        }
        ConfigError::Override(o) => {
            return check_override_error(o, o_argument(o));
        }
        other => panic!("config::parse returned a file-reading error: {other:?}"),
    };
    check_origin(origin, text, variant);
    // Echoed user text: the key, each of its parts, the --set argument.
    let mut echoes: Vec<&str> = vec![key];
    echoes.extend(key.split('.'));
    if let Origin::Set(arg) = origin {
        echoes.push(arg);
    }
    check_message(&e.to_string(), variant, &echoes);
    variant
}

fn o_argument(e: &OverrideError) -> &str {
    match e {
        OverrideError::MissingEquals { argument }
        | OverrideError::BadKey { argument }
        | OverrideError::TooDeep { argument }
        | OverrideError::BadValue { argument, .. }
        | OverrideError::NotContainer { argument, .. }
        | OverrideError::IndexOutOfRange { argument, .. }
        | OverrideError::BadIndex { argument, .. } => argument,
    }
}

fn finite(values: &[f64], what: &str) {
    for (i, v) in values.iter().enumerate() {
        assert!(v.is_finite(), "accepted config has a non-finite {what}[{i}] = {v}");
    }
}

/// The invariants of an accepted config.
pub fn check_loaded(loaded: &Loaded) {
    check_problem(&loaded.problem);
    for w in &loaded.warnings {
        assert!(!w.trim().is_empty(), "empty warning");
        assert!(!w.contains('\n'), "warning spans lines: {w:?}");
    }
}

/// The invariants of a validated `Problem`.
pub fn check_problem(p: &Problem) {
    assert!((1..=MAX_STEPS).contains(&p.steps), "steps {} outside 1..={MAX_STEPS}", p.steps);
    assert!(p.dt.is_finite() && p.dt > 0.0, "dt {} is not a finite number > 0", p.dt);
    finite(p.start.as_flattened(), "start");
    finite(p.goal.as_flattened(), "goal");
    for a in p.max_accel {
        assert!(a.is_finite() && a > 0.0, "max_accel {a} is not a finite number > 0");
    }
    let w = &p.weights;
    for (name, v) in
        [("control", w.control), ("smoothness", w.smoothness), ("terminal", w.terminal), ("obstacle", w.obstacle)]
    {
        assert!(v.is_finite() && v >= 0.0, "weights.{name} = {v} is not a finite number >= 0");
    }
    assert!(p.obstacles.len() <= MAX_OBSTACLES, "{} obstacles", p.obstacles.len());
    assert!(
        (1..=MAX_SAMPLES_PER_STEP).contains(&p.samples_per_step),
        "samples_per_step {} outside 1..={MAX_SAMPLES_PER_STEP}",
        p.samples_per_step
    );
    assert!(
        p.steps * p.obstacles.len() * p.samples_per_step <= MAX_PENALTY_TERMS,
        "too many penalty terms: {} × {} × {}",
        p.steps,
        p.obstacles.len(),
        p.samples_per_step
    );
    if let Some(m) = p.ensure_clearance {
        assert!(m.is_finite() && m >= 0.0, "ensure_clearance {m} is not a finite number >= 0");
    }
    assert!(p.goal_tolerance.is_finite() && p.goal_tolerance >= 0.0, "goal_tolerance {}", p.goal_tolerance);
    let l = &p.limits;
    for v in l.max_velocity.iter().flatten().chain(&l.max_speed).chain(&l.max_accel_norm) {
        assert!(v.is_finite() && *v > 0.0, "a limit {v} is not a finite number > 0: {l:?}");
    }
    assert_eq!(l.velocity_violation(&p.start[1]), None, "accepted a start velocity beyond a limit");
    if let Some(z) = &p.initial_trajectory {
        assert_eq!(z.len(), variable_count::<2>(2, p.steps), "initial_trajectory length");
        finite(z, "initial_trajectory");
    }
    for (i, r) in p.obstacles.iter().enumerate() {
        finite(&r.min, "obstacle min");
        finite(&r.max, "obstacle max");
        assert!(r.min[0] < r.max[0] && r.min[1] < r.max[1], "obstacle {i}: min {:?} not below max {:?}", r.min, r.max);
    }
    assert!(p.alpha.is_finite() && p.alpha > 0.0, "alpha {} is not a finite number > 0", p.alpha);
    finite(&p.guess_accel, "initial_guess.accel");
    let s = &p.solver;
    assert!(s.tol.is_finite() && s.tol > 0.0, "solver.tol {} is not a finite number > 0", s.tol);
    assert!(s.print_level <= 12, "print_level {}", s.print_level);
    for (name, value) in &s.ipopt {
        assert!(
            !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
            "ipopt option name {name:?}"
        );
        assert!(
            !["tol", "max_iter", "print_level", "sb", "option_file_name"].contains(&name.as_str()),
            "reserved ipopt option {name} accepted"
        );
        match value {
            OptionValue::Str(v) => assert!(!v.contains('\0'), "ipopt option {name} has a NUL"),
            OptionValue::Num(v) => assert!(v.is_finite(), "ipopt option {name} = {v}"),
            OptionValue::Int(_) => {}
        }
    }
}
