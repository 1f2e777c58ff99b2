//! End-to-end tests of the `plan` binary: exit codes, stderr messages and output files for bad and good runs.
//!
//! Covered: bad configs, `--set`, outputs and `--compare` references (exit 2, nothing written);
//! obstacle warnings; `--compare`; `--set` vs edited files; `--write-failed`; `./ipopt.opt`;
//! stdout output; the JSON summary; determinism; `--verbose`.
//!
//! Every test runs the real executable (through tests/suite/common/harness.rs) with its own temporary directory as
//! the working directory, so relative output paths, `ipopt.opt` and leftovers stay contained.
//! Bad configs are built by text substitution into `configs/default.toml` (each substituted text
//! must occur exactly once, so a change to the seed config fails loudly instead of silently
//! testing nothing) or with `--set`.

use std::fs;
use std::path::Path;
use std::time::Duration;

use crate::common::harness::{Csv, OtherUser, Sandbox, json, repo_file};
use crate::common::scenarios::{find, line_column, seed_config, seed_with};
use tempfile::TempDir;

// ------------------------------------------------------------------------------------------------
// Paths and fixtures
// ------------------------------------------------------------------------------------------------

/// Number of control intervals in the seed config; the CSV has `SEED_STEPS + 1` data rows.
const SEED_STEPS: usize = 20;
const CSV_HEADER: &str = "k,t,px,py,vx,vy,ax,ay";
/// Contents of the pre-existing output files that failed runs must leave untouched.
const SENTINEL_CSV: &[u8] = b"previous trajectory, must survive\n";
const SENTINEL_JSON: &[u8] = b"{\"previous\": \"summary, must survive\"}\n";
/// Any bad-input run is refused before solving, so it must be quick even in a debug build.
const BAD_INPUT_TIME_LIMIT: Duration = Duration::from_secs(10);

fn seed_reference() -> String {
    repo_file("tests/reference/seed_default.csv").display().to_string()
}

fn fixture(name: &str) -> std::path::PathBuf {
    repo_file("tests/fixtures").join(name)
}

/// Writes the seed config with `edits` applied as `name` in the sandbox and returns `name`
/// (relative to the sandbox, which is the working directory of every run).
fn edited_seed(sandbox: &Sandbox, name: &str, edits: &[(&str, &str)]) -> String {
    sandbox.write(name, seed_with(edits));
    name.to_string()
}

/// Runs the seed config (plus `extra`) quietly into `out` in the sandbox; expects exit 0.
fn solve_seed_to(sandbox: &Sandbox, out: &str, extra: &[&str]) -> Vec<u8> {
    let config = seed_config();
    let mut args = vec!["--config", config.as_str(), "--out", out, "-q"];
    args.extend_from_slice(extra);
    sandbox.plan(&args).expect_code(0).expect_no_panic();
    sandbox.read(out)
}

/// Checks the shape of a trajectory CSV for `steps` intervals.
fn assert_trajectory_csv(bytes: &[u8], steps: usize) {
    let text = std::str::from_utf8(bytes).expect("CSV is UTF-8");
    assert_eq!(text.lines().next(), Some(CSV_HEADER), "CSV header line:\n{text}");
    let csv = Csv::parse(bytes);
    assert_eq!(csv.header.join(","), CSV_HEADER);
    assert_eq!(csv.rows.len(), steps + 1, "data rows:\n{text}");
    for (k, row) in csv.rows.iter().enumerate() {
        assert_eq!(row[0], k.to_string(), "k column of row {k}");
        let numeric = if k == steps { 6 } else { 8 };
        for (c, field) in row.iter().enumerate().take(numeric) {
            let v: f64 = field.parse().unwrap_or_else(|_| panic!("row {k} column {c} `{field}` is not a number"));
            assert!(v.is_finite(), "row {k} column {c} is {v}");
        }
    }
    let last = csv.rows.last().unwrap();
    assert_eq!((last[6].as_str(), last[7].as_str()), ("", ""), "the last row's ax, ay must be empty");
}

/// Text that would show Ipopt talking on its own (banner, iteration log, final report).
const IPOPT_MARKERS: [&str; 5] = ["Ipopt", "EXIT:", "iter    objective", "******", "Number of Iterations"];

// ------------------------------------------------------------------------------------------------
// 1. Bad input: exit 2, a short message naming the file and key, nothing written
// ------------------------------------------------------------------------------------------------

/// Which `--config` a bad-input case passes.
enum Cfg {
    /// `configs/default.toml` itself (for `--set`, output and reference problems).
    Seed,
    /// The seed with text substitutions, written to `bad.toml` in the sandbox.
    Edit(&'static [(&'static str, &'static str)]),
    /// A path that does not exist.
    Missing,
    /// A directory.
    Directory,
    /// No `--config` at all.
    Absent,
}

/// Where in `bad.toml` the message must point, as `(line L, column C)`.
enum At {
    /// No file location expected (the file is not the source, or there is no key).
    Nowhere,
    /// Where this text starts.
    Start(&'static str),
    /// Right after this text.
    After(&'static str),
    /// Only the line that holds this text (any column).
    Line(&'static str),
}

/// How outputs are given.
enum Outputs {
    /// The harness runs twice: `--out existing.csv --summary new.json`, then
    /// `--out new.csv --summary existing.json`.
    Standard,
    /// The case's `args` name the outputs; the harness adds none.
    Custom,
}

struct BadCase {
    name: &'static str,
    cfg: Cfg,
    args: Vec<String>,
    outputs: Outputs,
    /// Extra files written into the sandbox first (e.g. malformed references).
    files: Vec<(&'static str, String)>,
    /// The message must name the config file (as it was given to --config).
    names_config: bool,
    at: At,
    /// Further text the message must contain (the key, the offending value, a limit ...).
    expect: Vec<String>,
    /// Most non-blank stderr lines allowed: 2, except clap's own argument-structure errors,
    /// which add a `Usage:` line (and may list the missing argument on its own line).
    max_lines: usize,
}

impl BadCase {
    fn edit(name: &'static str, edits: &'static [(&'static str, &'static str)], at: At, expect: &[&str]) -> BadCase {
        BadCase {
            name,
            cfg: Cfg::Edit(edits),
            args: vec![],
            outputs: Outputs::Standard,
            files: vec![],
            names_config: true,
            max_lines: 2,
            at,
            expect: expect.iter().map(|s| s.to_string()).collect(),
        }
    }

    /// `--set ARG` on the seed config; the message must name the key and the argument.
    fn set(name: &'static str, arg: &str, expect: &[&str]) -> BadCase {
        let mut expect: Vec<String> = expect.iter().map(|s| s.to_string()).collect();
        expect.push(format!("(from --set {arg})"));
        BadCase {
            name,
            cfg: Cfg::Seed,
            args: vec!["--set".into(), arg.into()],
            outputs: Outputs::Standard,
            files: vec![],
            names_config: true,
            max_lines: 2,
            at: At::Nowhere,
            expect,
        }
    }

    /// Seed config plus arbitrary arguments.
    fn args(name: &'static str, args: &[&str], outputs: Outputs, expect: &[&str]) -> BadCase {
        BadCase {
            name,
            cfg: Cfg::Seed,
            args: args.iter().map(|s| s.to_string()).collect(),
            outputs,
            files: vec![],
            names_config: false,
            max_lines: 2,
            at: At::Nowhere,
            expect: expect.iter().map(|s| s.to_string()).collect(),
        }
    }

    /// For clap's usage errors (unknown flag, missing or conflicting arguments).
    fn clap_usage(mut self) -> BadCase {
        self.max_lines = 4;
        self
    }

    fn with_file(mut self, name: &'static str, contents: String) -> BadCase {
        self.files.push((name, contents));
        self
    }
}

/// Runs one bad-input case; returns every violated expectation.
fn check_bad_case(case: &BadCase) -> Vec<String> {
    let sandbox = Sandbox::new();
    sandbox.write("existing.csv", SENTINEL_CSV);
    sandbox.write("existing.json", SENTINEL_JSON);
    for (name, contents) in &case.files {
        sandbox.write(name, contents);
    }
    let seed = seed_config();
    let (config_arg, bad_text): (Option<String>, Option<String>) = match &case.cfg {
        Cfg::Seed => (Some(seed), None),
        Cfg::Edit(edits) => {
            let text = seed_with(edits);
            sandbox.write("bad.toml", &text);
            (Some("bad.toml".into()), Some(text))
        }
        Cfg::Missing => (Some("missing.toml".into()), None),
        Cfg::Directory => {
            fs::create_dir(sandbox.path().join("confdir")).unwrap();
            (Some("confdir".into()), None)
        }
        Cfg::Absent => (None, None),
    };

    let mut expect = case.expect.clone();
    if case.names_config {
        expect.push(config_arg.clone().expect("a case that names the config passes one"));
    }
    let location = |needle: &str, after: bool| {
        let text = bad_text.as_deref().expect("a file location needs an edited config");
        let offset = find(text, needle) + if after { needle.len() } else { 0 };
        line_column(text, offset)
    };
    match case.at {
        At::Nowhere => {}
        At::Start(needle) => {
            let (l, c) = location(needle, false);
            expect.push(format!("(line {l}, column {c})"));
        }
        At::After(needle) => {
            let (l, c) = location(needle, true);
            expect.push(format!("(line {l}, column {c})"));
        }
        At::Line(needle) => {
            let (l, _) = location(needle, false);
            expect.push(format!("(line {l}, column "));
        }
    }

    let output_sets: Vec<Vec<&str>> = match case.outputs {
        Outputs::Standard => vec![
            vec!["--out", "existing.csv", "--summary", "new.json"],
            vec!["--out", "new.csv", "--summary", "existing.json"],
        ],
        Outputs::Custom => vec![vec![]],
    };

    let mut failures = Vec::new();
    for outputs in output_sets {
        let before = sandbox.tree();
        let mut args: Vec<&str> = Vec::new();
        if let Some(c) = &config_arg {
            args.extend(["--config", c.as_str()]);
        }
        args.extend(case.args.iter().map(String::as_str));
        args.extend(outputs);
        // Debug builds append a line per Ipopt solve started to PLAN_TRACE_SOLVES (kept outside
        // the sandbox, whose snapshot must not change).
        let trace_dir = TempDir::new().unwrap();
        let trace = trace_dir.path().join("solves.trace");
        let run = sandbox.plan_env(&args, &[("PLAN_TRACE_SOLVES", trace.to_str().unwrap())]);
        let solves = fs::read_to_string(&trace).map(|t| t.lines().count()).unwrap_or(0);
        let mut fail = |what: String| failures.push(format!("[{}] {what}\n{run:?}", case.name));
        if solves != 0 {
            fail(format!("{solves} Ipopt solve(s) started; bad input must be refused before solving"));
        }

        if run.code != Some(2) {
            fail(format!("exit code {:?}, expected 2", run.code));
        }
        if !run.stdout.is_empty() {
            fail("wrote to stdout".into());
        }
        let lines = run.stderr_lines();
        if lines.is_empty() || lines.len() > case.max_lines {
            fail(format!("stderr has {} non-blank lines, expected 1 to {}", lines.len(), case.max_lines));
        }
        if let Some(first) = lines.first()
            && !(first.starts_with("plan: error: ") || first.starts_with("error: "))
        {
            fail("stderr does not start with `plan: error: ` (or clap's `error: `)".into());
        }
        for marker in ["panicked", "RUST_BACKTRACE"] {
            if run.stderr.contains(marker) {
                fail(format!("stderr shows a panic (`{marker}`)"));
            }
        }
        for marker in IPOPT_MARKERS {
            if run.stderr.contains(marker) {
                fail(format!("stderr has Ipopt output (`{marker}`)"));
            }
        }
        for text in &expect {
            if !run.stderr.contains(text.as_str()) {
                fail(format!("stderr does not contain `{text}`"));
            }
        }
        if run.elapsed > BAD_INPUT_TIME_LIMIT {
            fail(format!("took {:?}; bad input must be refused before solving", run.elapsed));
        }
        let after = sandbox.tree();
        if after != before {
            let changed: std::collections::BTreeSet<String> = after
                .keys()
                .chain(before.keys())
                .filter(|k| after.get(*k) != before.get(*k))
                .map(|k| k.display().to_string())
                .collect();
            fail(format!("files were created, changed or removed: {changed:?}"));
        }
    }
    failures
}

fn run_bad_cases(cases: &[BadCase]) {
    let mut names = std::collections::HashSet::new();
    for case in cases {
        assert!(names.insert(case.name), "duplicate case name {}", case.name);
    }
    let failures: Vec<String> = cases.iter().flat_map(check_bad_case).collect();
    assert!(failures.is_empty(), "{} bad-input expectation(s) failed:\n\n{}", failures.len(), failures.join("\n\n"));
}

#[test]
fn bad_config_files_exit_2_with_file_key_and_location() {
    use At::*;
    let cases = vec![
        BadCase {
            name: "config_file_missing",
            cfg: Cfg::Missing,
            args: vec![],
            outputs: Outputs::Standard,
            files: vec![],
            names_config: true,
            max_lines: 2,
            at: Nowhere,
            expect: vec!["--config".into()],
        },
        BadCase {
            name: "config_is_a_directory",
            cfg: Cfg::Directory,
            args: vec![],
            outputs: Outputs::Standard,
            files: vec![],
            names_config: true,
            max_lines: 2,
            at: Nowhere,
            expect: vec!["directory".into()],
        },
        BadCase::edit(
            "toml_syntax_error",
            &[("steps = 20", "steps = = 20")],
            After("steps = "),
            &["TOML syntax error"],
        ),
        BadCase::edit(
            "unknown_section_wieghts",
            &[("[weights]", "[wieghts]")],
            Start("[wieghts]"),
            &["wieghts", "unknown field"],
        ),
        BadCase::edit(
            "unknown_key_in_section",
            &[("max_accel = 3.0", "max_accel = 3.0\nmass = 1.0")],
            Line("mass = 1.0"),
            &["limits.mass", "unknown field"],
        ),
        BadCase::edit(
            "steps_wrong_type_string",
            &[("steps = 20", "steps = \"20\"")],
            After("steps = "),
            &["horizon.steps"],
        ),
        BadCase::edit("steps_zero", &[("steps = 20", "steps = 0")], After("steps = "), &["horizon.steps"]),
        BadCase::edit(
            "steps_one_billion_refused_with_limit",
            &[("steps = 20", "steps = 1000000000")],
            After("steps = "),
            &["horizon.steps", "1000000000", "100000"],
        ),
        BadCase::edit("dt_zero", &[("dt = 0.25", "dt = 0.0")], After("dt = "), &["horizon.dt"]),
        BadCase::edit("dt_negative", &[("dt = 0.25", "dt = -0.25")], After("dt = "), &["horizon.dt"]),
        BadCase::edit("dt_nan", &[("dt = 0.25", "dt = nan")], After("dt = "), &["horizon.dt"]),
        BadCase::edit(
            "weight_control_inf",
            &[("control = 0.1", "control = inf")],
            After("control = "),
            &["weights.control"],
        ),
        BadCase::edit(
            "start_position_component_nan",
            &[("position = [0.0, 0.0]", "position = [nan, 0.0]")],
            Start("nan, 0.0]"),
            &["start.position.0"],
        ),
        BadCase::edit(
            "goal_position_component_minus_inf",
            &[("position = [10.0, 8.0]", "position = [10.0, -inf]")],
            Start("-inf"),
            &["goal.position.1"],
        ),
        BadCase::edit(
            "obstacle_min_equals_max",
            &[("max = [6.2, 5.5]", "max = [3.5, 5.5]")],
            Start("[[obstacles]]"),
            &["obstacles.0", "min"],
        ),
        BadCase::edit(
            "obstacle_min_above_max",
            &[("min = [3.5, 2.5]", "min = [3.5, 6.0]")],
            Start("[[obstacles]]"),
            &["obstacles.0", "min"],
        ),
        BadCase::edit(
            "max_accel_zero_scalar",
            &[("max_accel = 3.0", "max_accel = 0.0")],
            After("max_accel = "),
            &["limits.max_accel"],
        ),
        BadCase::edit(
            "max_accel_negative_scalar",
            &[("max_accel = 3.0", "max_accel = -3.0")],
            After("max_accel = "),
            &["limits.max_accel"],
        ),
        BadCase::edit(
            "max_accel_array_negative_component",
            &[("max_accel = 3.0", "max_accel = [3.0, -1.0]")],
            After("max_accel = "),
            &["limits.max_accel"],
        ),
        BadCase::edit(
            "max_accel_array_zero_component",
            &[("max_accel = 3.0", "max_accel = [0.0, 3.0]")],
            After("max_accel = "),
            &["limits.max_accel"],
        ),
        BadCase::edit("alpha_zero", &[("alpha = 10.0", "alpha = 0.0")], After("alpha = "), &["penalty.alpha"]),
        BadCase::edit("alpha_negative", &[("alpha = 10.0", "alpha = -1.0")], After("alpha = "), &["penalty.alpha"]),
        BadCase::edit(
            "negative_weight",
            &[("smoothness = 0.5", "smoothness = -0.5")],
            After("smoothness = "),
            &["weights.smoothness"],
        ),
        // start.position's length sets the dimension: three numbers make the config 3D, so the
        // first 2D vector after it (start.velocity) is the one at fault.
        BadCase::edit(
            "start_position_three_numbers_velocity_two",
            &[("position = [0.0, 0.0]\nvelocity = [0.0, 0.0]", "position = [0.0, 0.0, 1.0]\nvelocity = [0.0, 0.5]")],
            Start("[0.0, 0.5]"),
            &["start.velocity", "has 2 numbers", "3 numbers [x, y, z]", "start.position has 3"],
        ),
        BadCase::edit(
            "start_position_four_numbers",
            &[("position = [0.0, 0.0]", "position = [0.0, 0.0, 1.0, 2.0]")],
            Start("[0.0, 0.0, 1.0, 2.0]"),
            &["start.position", "has 4 numbers", "2 numbers [x, y]", "3 numbers [x, y, z]"],
        ),
        BadCase::edit(
            "goal_position_two_numbers_in_3d",
            &[(
                "position = [0.0, 0.0]\nvelocity = [0.0, 0.0]",
                "position = [0.0, 0.0, 0.0]\nvelocity = [0.0, 0.0, 0.0]",
            )],
            Start("[10.0, 8.0]"),
            &["goal.position", "has 2 numbers", "start.position has 3"],
        ),
        BadCase::edit(
            "obstacle_max_two_numbers_in_3d",
            &[
                (
                    "position = [0.0, 0.0]\nvelocity = [0.0, 0.0]",
                    "position = [0.0, 0.0, 0.0]\nvelocity = [0.0, 0.0, 0.0]",
                ),
                (
                    "position = [10.0, 8.0]\nvelocity = [0.0, 0.0]",
                    "position = [10.0, 8.0, 1.0]\nvelocity = [0.0, 0.0, 0.0]",
                ),
                ("min = [3.5, 2.5]", "min = [3.5, 2.5, 0.0]"),
            ],
            Start("[6.2, 5.5]"),
            &["obstacles.0.max", "has 2 numbers", "start.position has 3"],
        ),
        BadCase::edit(
            "initial_guess_accel_two_numbers_in_3d",
            &[
                (
                    "position = [0.0, 0.0]\nvelocity = [0.0, 0.0]",
                    "position = [0.0, 0.0, 0.0]\nvelocity = [0.0, 0.0, 0.0]",
                ),
                (
                    "position = [10.0, 8.0]\nvelocity = [0.0, 0.0]",
                    "position = [10.0, 8.0, 1.0]\nvelocity = [0.0, 0.0, 0.0]",
                ),
                ("min = [3.5, 2.5]\nmax = [6.2, 5.5]", "min = [3.5, 2.5, 0.0]\nmax = [6.2, 5.5, 3.0]"),
            ],
            Start("[1.5, 1.5]"),
            &["initial_guess.accel", "has 2 numbers", "start.position has 3"],
        ),
        BadCase::edit(
            "max_accel_pair_in_3d",
            &[
                (
                    "position = [0.0, 0.0]\nvelocity = [0.0, 0.0]",
                    "position = [0.0, 0.0, 0.0]\nvelocity = [0.0, 0.0, 0.0]",
                ),
                (
                    "position = [10.0, 8.0]\nvelocity = [0.0, 0.0]",
                    "position = [10.0, 8.0, 1.0]\nvelocity = [0.0, 0.0, 0.0]",
                ),
                ("max_accel = 3.0", "max_accel = [3.0, 3.0]"),
            ],
            After("max_accel = "),
            &["limits.max_accel", "[ax, ay, az] of three numbers"],
        ),
        BadCase::edit(
            "obstacle_box_flat_in_z",
            &[
                (
                    "position = [0.0, 0.0]\nvelocity = [0.0, 0.0]",
                    "position = [0.0, 0.0, 0.0]\nvelocity = [0.0, 0.0, 0.0]",
                ),
                (
                    "position = [10.0, 8.0]\nvelocity = [0.0, 0.0]",
                    "position = [10.0, 8.0, 1.0]\nvelocity = [0.0, 0.0, 0.0]",
                ),
                ("min = [3.5, 2.5]\nmax = [6.2, 5.5]", "min = [3.5, 2.5, 2.0]\nmax = [6.2, 5.5, 2.0]"),
            ],
            Start("[[obstacles]]"),
            &["obstacles.0", "in all three coordinates"],
        ),
        // penalty.ensure_clearance is checked in 3D as in 2D: a bad margin refused by name.
        BadCase::edit(
            "negative_ensure_clearance_in_3d",
            &[
                (
                    "position = [0.0, 0.0]\nvelocity = [0.0, 0.0]",
                    "position = [0.0, 0.0, 0.5]\nvelocity = [0.0, 0.0, 0.0]",
                ),
                (
                    "position = [10.0, 8.0]\nvelocity = [0.0, 0.0]",
                    "position = [10.0, 8.0, 1.0]\nvelocity = [0.0, 0.0, 0.0]",
                ),
                ("min = [3.5, 2.5]\nmax = [6.2, 5.5]", "min = [3.5, 2.5, 0.0]\nmax = [6.2, 5.5, 3.0]"),
                ("accel = [1.5, 1.5]", "accel = [1.5, 1.5, 0.5]"),
                ("alpha = 10.0", "alpha = 10.0\nensure_clearance = -0.2"),
            ],
            After("ensure_clearance = "),
            &["penalty.ensure_clearance", "it must be a margin in metres >= 0"],
        ),
        // The limits are 3D limits: a start beyond one is refused as in 2D, with |v| in 3D.
        BadCase::edit(
            "start_beyond_max_speed_in_3d",
            &[
                (
                    "position = [0.0, 0.0]\nvelocity = [0.0, 0.0]",
                    "position = [0.0, 0.0, 0.5]\nvelocity = [1.0, 1.0, 1.0]",
                ),
                (
                    "position = [10.0, 8.0]\nvelocity = [0.0, 0.0]",
                    "position = [10.0, 8.0, 1.0]\nvelocity = [0.0, 0.0, 0.0]",
                ),
                ("min = [3.5, 2.5]\nmax = [6.2, 5.5]", "min = [3.5, 2.5, 0.0]\nmax = [6.2, 5.5, 3.0]"),
                ("accel = [1.5, 1.5]", "accel = [1.5, 1.5, 0.5]"),
                ("max_accel = 3.0", "max_accel = 3.0\nmax_speed = 1.5"),
            ],
            After("max_speed = "),
            &["limits.max_speed", "start.velocity [1.0, 1.0, 1.0] already exceeds it (speed 1.7320508075688772 m/s"],
        ),
        BadCase::edit(
            "goal_position_one_number",
            &[("position = [10.0, 8.0]", "position = [10.0]")],
            Start("[10.0]"),
            &["goal.position", "1"],
        ),
        BadCase::edit(
            "obstacle_min_one_number",
            &[("min = [3.5, 2.5]", "min = [3.5]")],
            Start("[3.5]"),
            &["obstacles.0.min", "1"],
        ),
    ];
    run_bad_cases(&cases);
}

#[test]
fn bad_set_arguments_exit_2_naming_key_and_argument() {
    let cases = vec![
        BadCase::set("set_unknown_key", "weights.obstacel=1", &["weights.obstacel", "unknown field"]),
        BadCase::set("set_unknown_section", "wieghts.obstacle=1", &["wieghts", "unknown field"]),
        BadCase::set("set_wrong_type_string_for_integer", "horizon.steps=\"20\"", &["horizon.steps"]),
        BadCase::set("set_wrong_type_float_for_integer", "horizon.steps=2.5", &["horizon.steps"]),
        BadCase::set("set_wrong_type_array_for_number", "weights.obstacle=[1,2]", &["weights.obstacle"]),
        BadCase::set("set_wrong_type_bare_word", "horizon.dt=fast", &["horizon.dt"]),
        BadCase::set("set_nan", "horizon.dt=nan", &["horizon.dt"]),
        BadCase::set("set_max_accel_negative_array", "limits.max_accel=[3,-3]", &["limits.max_accel"]),
        BadCase::set("set_obstacle_min_above_max", "obstacles=[{min=[4,7],max=[2,3]}]", &["obstacles.0"]),
        BadCase::args(
            "set_without_equals",
            &["--set", "weights.obstacle"],
            Outputs::Standard,
            &["--set", "weights.obstacle", "KEY=VALUE"],
        ),
        BadCase::args(
            "set_value_not_toml",
            &["--set", "goal.position=[9,7"],
            Outputs::Standard,
            &["goal.position=[9,7"],
        ),
        BadCase::args(
            "set_empty_key_part",
            &["--set", "weights..obstacle=1"],
            Outputs::Standard,
            &["weights..obstacle"],
        ),
        BadCase::args(
            "set_index_out_of_range",
            &["--set", "obstacles.3.min=[0,0]"],
            Outputs::Standard,
            &["obstacles.3.min", "out of range"],
        ),
    ];
    run_bad_cases(&cases);
}

#[test]
fn bad_command_lines_and_outputs_exit_2() {
    let cases = vec![
        BadCase {
            name: "no_config_flag",
            cfg: Cfg::Absent,
            args: vec![],
            outputs: Outputs::Standard,
            files: vec![],
            names_config: false,
            max_lines: 2,
            at: At::Nowhere,
            expect: vec!["--config".into()],
        }
        .clap_usage(),
        BadCase::args("unknown_flag", &["--frobnicate"], Outputs::Standard, &["--frobnicate"]).clap_usage(),
        BadCase::args("tol_without_compare", &["--tol", "1e-3"], Outputs::Standard, &["--compare"]).clap_usage(),
        BadCase::args("quiet_and_verbose", &["--quiet", "--verbose"], Outputs::Standard, &["--quiet", "--verbose"])
            .clap_usage(),
        BadCase::args(
            "out_in_missing_directory",
            &["--out", "nodir/out.csv", "--summary", "new.json"],
            Outputs::Custom,
            &["nodir/out.csv", "does not exist"],
        ),
        BadCase::args(
            "summary_in_missing_directory",
            &["--out", "existing.csv", "--summary", "nodir/run.json"],
            Outputs::Custom,
            &["nodir/run.json", "does not exist"],
        ),
        BadCase::args("out_is_a_directory", &["--out", ".", "--summary", "new.json"], Outputs::Custom, &["directory"]),
        BadCase::args("summary_stdout_without_out", &["--summary", "-"], Outputs::Custom, &["--summary -", "--out"]),
        BadCase::args(
            "out_and_summary_same_file",
            &["--out", "existing.csv", "--summary", "existing.csv"],
            Outputs::Custom,
            &["existing.csv", "same file"],
        ),
    ];
    run_bad_cases(&cases);
}

/// The seed reference's lines, for building malformed copies.
fn reference_lines() -> Vec<String> {
    fs::read_to_string(seed_reference()).unwrap().lines().map(String::from).collect()
}

#[test]
fn bad_compare_references_exit_2_naming_the_reference() {
    let lines = reference_lines();
    let join = |lines: &[String]| lines.join("\n") + "\n";

    let mut wrong_header = lines.clone();
    wrong_header[0] = wrong_header[0].replace("px", "qx");
    let mut non_numeric = lines.clone();
    let mut fields: Vec<String> = non_numeric[4].split(',').map(String::from).collect();
    fields[2] = "abc".into();
    non_numeric[4] = fields.join(",");

    let reference_case = |name, file: &'static str, contents: String, expect: &[&str]| {
        let mut e = vec![file];
        e.extend_from_slice(expect);
        BadCase::args(name, &["--compare", file], Outputs::Standard, &e).with_file(file, contents)
    };
    let cases = vec![
        reference_case("compare_wrong_header", "wrong_header.csv", join(&wrong_header), &["header", "qx"]),
        reference_case("compare_non_numeric_field", "non_numeric.csv", join(&non_numeric), &["px", "abc"]),
        BadCase::args("compare_missing_file", &["--compare", "nope.csv"], Outputs::Standard, &["nope.csv"]),
        BadCase::args(
            "compare_negative_tol",
            &["--compare", seed_reference().as_str(), "--tol=-1"],
            Outputs::Standard,
            &["--tol", "-1"],
        ),
        BadCase::args(
            "compare_nan_tol",
            &["--compare", seed_reference().as_str(), "--tol", "nan"],
            Outputs::Standard,
            &["--tol", "nan"],
        ),
    ];
    run_bad_cases(&cases);
}

/// `chmod 0555` stops writes for ordinary users only: as root the run drops to `nobody` with
/// `setpriv`, so the refusal is tested either way (skipped, and said so, only as root where
/// `nobody` cannot run plan). As `nobody`, the run reads a copy of the config in a directory it
/// can reach ([`OtherUser`]): the checkout may be in a 0700 directory, and then the refusal
/// seen would be the config's, not the output's.
#[test]
fn out_in_read_only_directory_exits_2_and_leaves_existing_file() {
    use std::os::unix::fs::PermissionsExt;
    let other = if crate::common::harness::running_as_root() {
        match OtherUser::new() {
            Ok(other) => Some(other),
            Err(reason) => {
                eprintln!("skipped: out_in_read_only_directory (running as root, and {reason})");
                return;
            }
        }
    } else {
        None
    };
    // As nobody: it must be able to enter the sandbox and write new.json next to ro/.
    let sandbox = other.as_ref().map_or_else(Sandbox::new, |o| o.sandbox(0o777));
    let ro = sandbox.path().join("ro");
    fs::create_dir(&ro).unwrap();
    fs::write(ro.join("existing.csv"), SENTINEL_CSV).unwrap();
    fs::set_permissions(&ro, fs::Permissions::from_mode(0o555)).unwrap();
    struct Restore<'a>(&'a Path);
    impl Drop for Restore<'_> {
        fn drop(&mut self) {
            let _ = fs::set_permissions(self.0, fs::Permissions::from_mode(0o755));
        }
    }
    let _restore = Restore(&ro);
    let config = match &other {
        Some(other) => {
            eprintln!("note: running as root; out_in_read_only_directory runs plan as nobody via setpriv");
            other.share(Path::new(&seed_config()), "seed.toml")
        }
        None => seed_config(),
    };
    for out in ["ro/existing.csv", "ro/new.csv"] {
        let before = sandbox.tree();
        let args = ["--config", config.as_str(), "--out", out, "--summary", "new.json"];
        let run = match &other {
            Some(other) => other.invocation(&args).dir(sandbox.path()).run(),
            None => sandbox.plan(&args),
        };
        run.expect_no_panic().expect_code(2).expect_stderr_contains(out).expect_stderr_contains("Permission denied");
        run.expect_stderr_lacks(&config);
        assert!(run.stderr_lines().len() <= 2, "{run:?}");
        for marker in IPOPT_MARKERS {
            assert!(!run.stderr.contains(marker), "Ipopt output on stderr\n{run:?}");
        }
        assert_eq!(sandbox.tree(), before, "files changed\n{run:?}");
    }
}

// --- Regressions: error locations inside arrays, and one file named two ways. ---

#[test]
fn wrong_type_inside_obstacle_names_dotted_key_and_location() {
    run_bad_cases(&[BadCase::edit(
        "obstacle_min_element_string",
        &[("min = [3.5, 2.5]", "min = [3.5, \"x\"]")],
        At::Start("\"x\""),
        &["obstacles.0.min.1"],
    )]);
}

#[test]
fn unknown_key_inside_obstacle_names_dotted_key_and_location() {
    run_bad_cases(&[BadCase::edit(
        "obstacle_unknown_key",
        &[("min = [3.5, 2.5]", "min = [3.5, 2.5]\ncolor = 1")],
        At::Line("color = 1"),
        &["obstacles.0.color", "unknown field"],
    )]);
}

#[test]
fn wrong_type_position_element_is_located_at_the_element() {
    run_bad_cases(&[BadCase::edit(
        "start_position_element_string",
        &[("position = [0.0, 0.0]", "position = [0.0, \"a\"]")],
        At::Start("\"a\""),
        &["start.position.1"],
    )]);
}

#[test]
fn set_unknown_key_inside_obstacle_names_the_argument() {
    run_bad_cases(&[BadCase::set("set_obstacle_unknown_key", "obstacles.0.color=1", &["obstacles.0.color"])]);
}

#[test]
fn out_and_summary_same_file_spelled_differently_is_refused() {
    run_bad_cases(&[BadCase::args(
        "out_and_summary_same_file_dot_slash",
        &["--out", "existing.csv", "--summary", "./existing.csv"],
        Outputs::Custom,
        &["same file"],
    )]);
}

// ------------------------------------------------------------------------------------------------
// 2. Start or goal inside an obstacle: allowed, with a warning unless --quiet
// ------------------------------------------------------------------------------------------------

#[test]
fn start_inside_obstacle_warns_but_succeeds() {
    let sandbox = Sandbox::new();
    let config = edited_seed(&sandbox, "inside.toml", &[("position = [0.0, 0.0]", "position = [4.0, 3.0]")]);
    let run = sandbox.plan(&["--config", &config, "--out", "out.csv", "--summary", "run.json"]);
    run.expect_code(0)
        .expect_no_panic()
        .expect_stderr_contains("warning")
        .expect_stderr_contains("inside.toml")
        .expect_stderr_contains("start.position")
        .expect_stderr_contains("obstacle 0");
    assert_trajectory_csv(&sandbox.read("out.csv"), SEED_STEPS);
    let summary = json(&sandbox.read("run.json"));
    let warnings = summary["warnings"].as_array().expect("warnings array");
    // The config's warning, then the result's: a path that starts inside an obstacle collides.
    assert_eq!(warnings.len(), 2, "{summary:#}");
    assert!(warnings[0].as_str().unwrap().contains("start.position"), "{summary:#}");
    assert!(warnings[1].as_str().unwrap().contains("enters obstacle 0"), "{summary:#}");

    let quiet = sandbox.plan(&["--config", &config, "--out", "quiet.csv", "--quiet"]);
    quiet.expect_code(0);
    assert_eq!(quiet.stderr, "", "--quiet must print nothing on stderr\n{quiet:?}");
    assert_eq!(sandbox.read("quiet.csv"), sandbox.read("out.csv"));
}

#[test]
fn goal_inside_obstacle_warns_but_succeeds() {
    let sandbox = Sandbox::new();
    let config = seed_config();
    let config = config.as_str();
    let args = ["--config", config, "--set", "goal.position=[5,4]", "--out", "out.csv"];
    sandbox
        .plan(&args)
        .expect_code(0)
        .expect_no_panic()
        .expect_stderr_contains("warning")
        .expect_stderr_contains("goal.position")
        .expect_stderr_contains("obstacle 0");
    let mut quiet_args = args.to_vec();
    quiet_args.push("-q");
    let quiet = sandbox.plan(&quiet_args);
    quiet.expect_code(0);
    assert!(!quiet.stderr.contains("warning"), "{quiet:?}");
    assert_eq!(quiet.stderr, "", "{quiet:?}");
}

// ------------------------------------------------------------------------------------------------
// 3. --compare against the seed reference
// ------------------------------------------------------------------------------------------------

#[test]
fn compare_with_seed_reference_passes() {
    let sandbox = Sandbox::new();
    let (config, reference) = (seed_config(), seed_reference());
    sandbox
        .plan(&["--config", config.as_str(), "--compare", reference.as_str(), "--out", "out.csv"])
        .expect_code(0)
        .expect_no_panic()
        .expect_stderr_contains("passed");
    assert_trajectory_csv(&sandbox.read("out.csv"), SEED_STEPS);
}

/// Writes the seed reference with px at row `k` shifted by `delta`; returns the new value's text.
fn perturbed_reference(sandbox: &Sandbox, name: &str, k: usize, delta: f64) -> String {
    let mut lines = reference_lines();
    let mut fields: Vec<String> = lines[k + 1].split(',').map(String::from).collect();
    assert_eq!(fields[0], k.to_string());
    let value: f64 = fields[2].parse().unwrap();
    let changed = format!("{:?}", value + delta);
    fields[2] = changed.clone();
    lines[k + 1] = fields.join(",");
    sandbox.write(name, lines.join("\n") + "\n");
    changed
}

#[test]
fn compare_with_perturbed_reference_fails_naming_column_row_and_values() {
    let sandbox = Sandbox::new();
    let k = 5;
    let changed = perturbed_reference(&sandbox, "perturbed.csv", k, 1e-3);
    let config = seed_config();
    let run = sandbox.plan(&[
        "--config",
        config.as_str(),
        "--compare",
        "perturbed.csv",
        "--out",
        "out.csv",
        "--summary",
        "run.json",
    ]);
    run.expect_code(3).expect_no_panic();
    // The computed value as plan writes it (same shortest round-trip formatting).
    let csv = Csv::parse(&sandbox.read("out.csv"));
    let computed = &csv.rows[k][2];
    let line =
        run.stderr.lines().find(|l| l.contains("mismatch")).unwrap_or_else(|| panic!("no mismatch line\n{run:?}"));
    for text in ["perturbed.csv", "column px", &format!("k = {k}"), computed.as_str(), changed.as_str()] {
        assert!(line.contains(text), "mismatch line `{line}` does not contain `{text}`");
    }
    let summary = json(&sandbox.read("run.json"));
    assert_eq!(summary["compare"]["passed"], false, "{summary:#}");
    assert_eq!(summary["compare"]["worst_failure"]["column"], "px", "{summary:#}");
    assert_eq!(summary["compare"]["worst_failure"]["k"], k, "{summary:#}");
}

#[test]
fn compare_with_tolerance_above_perturbation_passes() {
    let sandbox = Sandbox::new();
    perturbed_reference(&sandbox, "perturbed.csv", 5, 1e-3);
    let config = seed_config();
    sandbox
        .plan(&["--config", config.as_str(), "--compare", "perturbed.csv", "--tol", "2e-3", "--out", "out.csv"])
        .expect_code(0)
        .expect_stderr_contains("passed");
}

// ------------------------------------------------------------------------------------------------
// 4. --set gives the same bytes as editing the file
// ------------------------------------------------------------------------------------------------

#[test]
fn set_gives_byte_identical_csv_to_an_edited_file() {
    struct Case {
        name: &'static str,
        set: &'static str,
        edits: &'static [(&'static str, &'static str)],
    }
    let cases = [
        Case {
            name: "weight_obstacle_250",
            set: "weights.obstacle=250",
            edits: &[("obstacle = 500.0", "obstacle = 250.0")],
        },
        Case {
            name: "goal_position_9_7",
            set: "goal.position=[9,7]",
            edits: &[("position = [10.0, 8.0]", "position = [9.0, 7.0]")],
        },
        Case {
            name: "replace_obstacle_list",
            set: "obstacles=[{min=[2,3],max=[4,7]}]",
            edits: &[("min = [3.5, 2.5]", "min = [2.0, 3.0]"), ("max = [6.2, 5.5]", "max = [4.0, 7.0]")],
        },
        Case {
            name: "obstacle_0_min",
            set: "obstacles.0.min=[3.0,2.0]",
            edits: &[("min = [3.5, 2.5]", "min = [3.0, 2.0]")],
        },
    ];
    let sandbox = Sandbox::new();
    let seed_csv = solve_seed_to(&sandbox, "seed.csv", &[]);
    for case in &cases {
        let config = edited_seed(&sandbox, &format!("{}.toml", case.name), case.edits);
        let edited_out = format!("{}.edited.csv", case.name);
        let set_out = format!("{}.set.csv", case.name);
        sandbox.plan(&["--config", &config, "--out", &edited_out, "-q"]).expect_code(0);
        let set_csv = solve_seed_to(&sandbox, &set_out, &["--set", case.set]);
        let edited_csv = sandbox.read(&edited_out);
        assert_trajectory_csv(&set_csv, SEED_STEPS);
        assert!(set_csv == edited_csv, "[{}] --set {} and the edited file give different CSV", case.name, case.set);
        assert!(set_csv != seed_csv, "[{}] --set {} did not change the trajectory", case.name, case.set);
    }
}

// ------------------------------------------------------------------------------------------------
// 5. Not converged: exit 1, no trajectory unless --write-failed, summary says why
// ------------------------------------------------------------------------------------------------

#[test]
fn not_converged_writes_summary_but_no_trajectory() {
    let sandbox = Sandbox::new();
    sandbox.write("existing.csv", SENTINEL_CSV);
    let config = seed_config();
    let config = config.as_str();
    for out in ["existing.csv", "new.csv"] {
        let run =
            sandbox.plan(&["--config", config, "--set", "solver.max_iter=2", "--out", out, "--summary", "run.json"]);
        run.expect_code(1)
            .expect_no_panic()
            .expect_stderr_contains("did not converge")
            .expect_stderr_contains("max_iterations");
        assert!(run.stdout.is_empty(), "{run:?}");
        let summary = json(&sandbox.read("run.json"));
        assert_eq!(summary["converged"], false, "{summary:#}");
        assert_eq!(summary["status"], "max_iterations", "{summary:#}");
        assert_eq!(summary["trajectory_written"], false, "{summary:#}");
        assert_eq!(summary["ipopt_return_code"], -1, "{summary:#}");
    }
    assert_eq!(sandbox.read("existing.csv"), SENTINEL_CSV, "the existing --out file was modified");
    assert!(!sandbox.exists("new.csv"), "a CSV was written for an unconverged solve");
    let mut names: Vec<String> =
        fs::read_dir(sandbox.path()).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    assert_eq!(names, ["existing.csv", "run.json"], "unexpected files (temporary files left behind?)");
}

#[test]
fn write_failed_writes_the_unconverged_trajectory() {
    let sandbox = Sandbox::new();
    sandbox.write("out.csv", SENTINEL_CSV);
    let config = seed_config();
    let run = sandbox.plan(&[
        "--config",
        config.as_str(),
        "--set",
        "solver.max_iter=2",
        "--write-failed",
        "--out",
        "out.csv",
        "--summary",
        "run.json",
    ]);
    run.expect_code(1)
        .expect_no_panic()
        .expect_stderr_contains("did not converge")
        .expect_stderr_contains("max_iterations");
    assert_trajectory_csv(&sandbox.read("out.csv"), SEED_STEPS);
    let summary = json(&sandbox.read("run.json"));
    assert_eq!(summary["converged"], false);
    assert_eq!(summary["trajectory_written"], true);
}

// ------------------------------------------------------------------------------------------------
// 6. An ipopt.opt in the working directory is ignored
// ------------------------------------------------------------------------------------------------

#[test]
fn ipopt_opt_in_working_directory_has_no_effect() {
    let sandbox = Sandbox::new();
    let config = seed_config();
    let config = config.as_str();
    let without = sandbox.plan(&["--config", config, "--out", "without.csv"]);
    without.expect_code(0);

    fs::copy(fixture("hostile_ipopt.opt"), sandbox.path().join("ipopt.opt")).unwrap();
    let with = sandbox.plan(&["--config", config, "--out", "with.csv"]);
    with.expect_code(0).expect_no_panic();
    assert!(sandbox.read("with.csv") == sandbox.read("without.csv"), "ipopt.opt changed the CSV");
    assert!(with.stdout.is_empty(), "stdout is not empty\n{with:?}");
    for line in with.stderr.lines() {
        assert!(line.starts_with("plan: "), "stderr line not from plan: `{line}`\n{with:?}");
    }
    assert_eq!(with.stderr.lines().count(), without.stderr.lines().count(), "{with:?}\n{without:?}");
    assert!(!sandbox.exists("ipopt_leak.out"), "Ipopt honoured output_file from ipopt.opt");

    // Also with the CSV on stdout: nothing but the CSV there.
    let to_stdout = sandbox.plan(&["--config", config, "-q"]);
    to_stdout.expect_code(0);
    assert!(to_stdout.stdout == sandbox.read("without.csv"), "stdout differs from the CSV file\n{to_stdout:?}");
    assert_eq!(to_stdout.stderr, "", "{to_stdout:?}");
}

// ------------------------------------------------------------------------------------------------
// 7. Standard output
// ------------------------------------------------------------------------------------------------

#[test]
fn csv_goes_to_stdout_without_out() {
    let sandbox = Sandbox::new();
    let config = seed_config();
    let run = sandbox.plan(&["--config", config.as_str()]);
    run.expect_code(0).expect_no_panic();
    assert_trajectory_csv(&run.stdout, SEED_STEPS);
    assert!(run.stdout_string().starts_with(&format!("{CSV_HEADER}\n")));
    assert_eq!(fs::read_dir(sandbox.path()).unwrap().count(), 0, "files were written to the working directory");

    let dash = sandbox.plan(&["--config", config.as_str(), "--out", "-", "-q"]);
    dash.expect_code(0);
    assert!(dash.stdout == run.stdout, "--out - differs from no --out");
}

#[test]
fn summary_dash_with_out_puts_json_on_stdout() {
    let sandbox = Sandbox::new();
    let config = seed_config();
    let run = sandbox.plan(&["--config", config.as_str(), "--out", "out.csv", "--summary", "-", "-q"]);
    run.expect_code(0).expect_no_panic();
    let summary = json(&run.stdout);
    assert_eq!(summary["status"], "optimal");
    assert_eq!(summary["trajectory_written"], true);
    assert_trajectory_csv(&sandbox.read("out.csv"), SEED_STEPS);
}

#[test]
fn summary_dash_without_out_is_a_usage_error() {
    let sandbox = Sandbox::new();
    let config = seed_config();
    let run = sandbox.plan(&["--config", config.as_str(), "--summary", "-"]);
    run.expect_code(2).expect_no_panic().expect_stderr_contains("--out");
    assert!(run.stdout.is_empty(), "{run:?}");
}

// ------------------------------------------------------------------------------------------------
// 8. The JSON summary
// ------------------------------------------------------------------------------------------------

fn summary_of(sandbox: &Sandbox, extra: &[&str]) -> serde_json::Value {
    let config = seed_config();
    let mut args = vec!["--config", config.as_str(), "--out", "out.csv", "--summary", "run.json", "-q"];
    args.extend_from_slice(extra);
    sandbox.plan(&args).expect_code(0);
    json(&sandbox.read("run.json"))
}

/// What a converged run's summary says about the run itself (the field list is
/// tests/suite/docs.rs's; the numbers are checked against the CSV in tests/suite/promises.rs).
#[test]
fn summary_of_a_converged_run_reports_it() {
    let sandbox = Sandbox::new();
    let s = summary_of(&sandbox, &[]);
    assert_eq!(s["status"], "optimal");
    assert_eq!(s["converged"], true);
    assert_eq!(s["ipopt_return_code"], 0);
    // The count Ipopt printed itself in the same run with --verbose (20 for the seed, measured).
    let verbose = sandbox.plan(&["--config", &seed_config(), "--out", "v.csv", "--summary", "v.json", "--verbose"]);
    verbose.expect_code(0);
    assert_eq!(crate::common::harness::ipopt_logged_iterations(&verbose.stderr), [s["iterations"].as_u64().unwrap()]);
    assert_eq!(sandbox.json("v.json")["iterations"], s["iterations"], "--verbose changed the solve");
    assert_eq!(s["config"], seed_config().as_str());
    let timing = &s["timing"];
    assert!(timing["solve_seconds"].as_f64() <= timing["total_seconds"].as_f64(), "{s:#}");
}

#[test]
fn summary_knot_clearance_is_infinite_without_obstacles() {
    let sandbox = Sandbox::new();
    let s = summary_of(&sandbox, &["--set", "obstacles=[]"]);
    assert_eq!(s["knot_clearance"].as_f64(), Some(f64::MAX), "{s:#}");
    assert_eq!(s["cost_terms"]["obstacle"], 0.0, "{s:#}");
}

// ------------------------------------------------------------------------------------------------
// 9. Determinism
// ------------------------------------------------------------------------------------------------

#[test]
fn two_runs_give_byte_identical_csv() {
    let sandbox = Sandbox::new();
    let first = solve_seed_to(&sandbox, "first.csv", &[]);
    let second = solve_seed_to(&sandbox, "second.csv", &[]);
    assert_trajectory_csv(&first, SEED_STEPS);
    assert!(first == second, "two runs of the seed config gave different CSV bytes");
}

// ------------------------------------------------------------------------------------------------
// 10. --version and --help
// ------------------------------------------------------------------------------------------------

// `--version` is checked against Cargo and pkg-config in tests/suite/promises.rs, and `--help`
// against the README's flag and exit-code tables in tests/suite/docs.rs.

// ------------------------------------------------------------------------------------------------
// 11. --verbose
// ------------------------------------------------------------------------------------------------

#[test]
fn verbose_logs_ipopt_on_stderr_and_keeps_stdout_clean() {
    let sandbox = Sandbox::new();
    let config = seed_config();
    let run = sandbox.plan(&["--config", config.as_str(), "--verbose"]);
    run.expect_code(0).expect_no_panic();
    assert!(
        (run.stderr.contains("iter") && run.stderr.contains("objective"))
            || run.stderr.contains("Number of Iterations"),
        "no Ipopt iteration log on stderr\n{run:?}"
    );
    assert_trajectory_csv(&run.stdout, SEED_STEPS);
    let quiet_csv = solve_seed_to(&sandbox, "quiet.csv", &[]);
    assert!(run.stdout == quiet_csv, "--verbose changed the CSV on stdout");
}

#[test]
fn an_unwritable_standard_error_changes_no_exit_code() {
    // 2>/dev/full: every write to stderr fails with ENOSPC; plan must still exit with its code,
    // not panic (101).
    let sandbox = Sandbox::new();
    let seed = repo_file("configs/default.toml");
    let seed = seed.display();
    for (script, code) in [
        ("\"$PLAN\" --config missing.toml 2>/dev/full".to_string(), 2),
        ("\"$PLAN\" --bogus 2>/dev/full".to_string(), 2),
        ("\"$PLAN\" sweep missing.toml --out-dir o 2>/dev/full".to_string(), 2),
        (format!("\"$PLAN\" --config {seed} --set solver.max_iter=2 --out /dev/null 2>/dev/full"), 1),
        (format!("\"$PLAN\" --config {seed} --out /dev/null 2>/dev/full"), 0),
    ] {
        let run = sandbox.sh(&script);
        assert_eq!(run.code, Some(code), "{script}: {run:?}");
    }
}

/// New-user messages (issue 20): a tiny `--sample-dt` echoed as given, not as 300 digits; a
/// per-axis limit with the other dimension's length says which dimension the problem is; a yaw
/// given in degrees is warned about; a goal inside an obstacle says the goal is what cannot be
/// reached, a start inside that the path cannot be clear.
#[test]
fn new_user_messages_name_the_number_the_dimension_and_the_consequence() {
    let sandbox = Sandbox::new();
    let config = seed_config();
    let run = sandbox.plan(&["--config", &config, "--out", "o.csv", "--sample-dt", "1e-300"]);
    run.expect_code(2).expect_stderr_contains("a dense sample interval of 1e-300 s over a horizon of 5 s");
    assert!(run.stderr.len() < 400, "{}", run.stderr);
    assert!(!sandbox.exists("o.csv"));

    let run = sandbox.plan(&["--config", &config, "--out", "o.csv", "--set", "limits.max_accel=[1,2,3]"]);
    run.expect_code(2)
        .expect_stderr_contains("limits.max_accel")
        .expect_stderr_contains("has 3 values, but this is a 2D problem (start.position has 2 numbers)")
        .expect_stderr_lacks("is array");

    let yaw = ["--config", &config, "--out", "o.csv", "--set", "export.altitude=1", "--export-crazyflie", "cf.csv"];
    let mut degrees = yaw.to_vec();
    degrees.extend(["--set", "export.yaw=90"]);
    sandbox.plan(&degrees).expect_code(0).expect_stderr_contains("warning: ").expect_stderr_contains(
        "export.yaw = 90 is more than 2π: it is in radians (90 rad is 5156.6°); for 90° write export.yaw = 1.570796",
    );
    let mut radians = yaw.to_vec();
    radians.extend(["--set", "export.yaw=-6.2"]);
    sandbox.plan(&radians).expect_code(0).expect_stderr_lacks("export.yaw");

    // The goal in a box: the result here is clear and misses the goal, and the warning says so.
    let goal_inside = [
        "--config",
        &config,
        "--out",
        "g.csv",
        "--summary",
        "g.json",
        "--set",
        "goal.position=[10,1]",
        "--set",
        "obstacles=[{min=[9,0],max=[11,2]}]",
        "--set",
        "weights.obstacle=5000",
    ];
    let run = sandbox.plan(&goal_inside);
    run.expect_stderr_contains("goal.position [10.0, 1.0] is inside obstacle 0")
        .expect_stderr_contains(
            "a path that reaches it cannot be clear: expect the goal to be missed, or the path to collide",
        )
        .expect_stderr_lacks("the path cannot be clear");
    let summary = sandbox.json("g.json");
    assert_eq!(summary["collision_free"], true, "the result is clear: {summary}");
    assert_eq!(summary["goal_reached"], false, "and misses the goal: {summary}");
    let run = sandbox.plan(&["--config", &config, "--out", "s.csv", "--set", "start.position=[5,3]"]);
    run.expect_stderr_contains("start.position [5.0, 3.0] is inside obstacle")
        .expect_stderr_contains("the path starts inside it, so it cannot be clear");
}
