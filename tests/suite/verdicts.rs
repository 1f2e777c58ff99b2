//! Verdicts through the binary: collisions are never silent, `--strict`, the `requirements`
//! object and `exit_code` in the summary, combined failures, the plot of a failed solve, and the
//! JSON rules (no null, no non-finite number, one type per field name, timings under `timing`).

use std::collections::BTreeMap;

use crate::common::harness::{Run, Sandbox, json, repo_file};
use crate::common::scenarios::{config, corridor};
use serde_json::Value;

fn run_with_summary(sandbox: &Sandbox, cfg: &str, extra: &[&str]) -> (Run, Value) {
    let mut args = vec!["--config", cfg, "--out", "t.csv", "--summary", "s.json"];
    args.extend_from_slice(extra);
    let run = sandbox.plan(&args);
    run.expect_no_panic();
    let summary = json(&sandbox.read("s.json"));
    (run, summary)
}

fn assert_collision_reported(run: &Run, summary: &Value) {
    assert_eq!(summary["collision_free"], false, "{summary:#}");
    let depth = -summary["path_clearance"].as_f64().unwrap();
    assert!(depth > 0.0, "{summary:#}");
    let warnings: Vec<&str> = summary["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap()).collect();
    let warning = warnings
        .iter()
        .find(|w| w.contains("enters obstacle"))
        .unwrap_or_else(|| panic!("no collision warning in {warnings:?}"));
    for part in ["segment ", "t = ", " by "] {
        assert!(warning.contains(part), "the warning must name the {part:?}: {warning}");
    }
    assert!(run.stderr.contains(&format!("plan: warning: {warning}")), "the warning is not on stderr\n{run:?}");
    // The deepest obstacle's depth is the one named first.
    let deepest = summary["obstacle_clearance"]
        .as_array()
        .unwrap()
        .iter()
        .min_by(|a, b| a["distance"].as_f64().unwrap().total_cmp(&b["distance"].as_f64().unwrap()))
        .unwrap();
    let named = format!("enters obstacle {} by {:.4} m", deepest["obstacle"], depth);
    assert!(warning.contains(&named), "`{warning}` should say `{named}`");
}

#[test]
fn colliding_corner_cut_warns_and_is_not_collision_free() {
    let sandbox = Sandbox::new();
    let (run, summary) = run_with_summary(&sandbox, &config("corner_cut"), &[]);
    run.expect_code(0);
    assert_collision_reported(&run, &summary);
    assert_eq!(summary["exit_code"], 0);
}

#[test]
fn colliding_corridor_between_knots_warns() {
    let sandbox = Sandbox::new();
    let cfg = sandbox.write("corridor.toml", corridor());
    let (run, summary) = run_with_summary(&sandbox, &cfg, &[]);
    run.expect_code(0);
    assert_collision_reported(&run, &summary);
    // Between the knots: the knots themselves are outside every obstacle.
    assert!(summary["knot_clearance"].as_f64().unwrap() > 0.0, "{summary:#}");
}

#[test]
fn seed_without_obstacle_weight_warns_of_collision() {
    let sandbox = Sandbox::new();
    let (run, summary) = run_with_summary(&sandbox, &config("default"), &["--set", "weights.obstacle=0"]);
    run.expect_code(0);
    assert_collision_reported(&run, &summary);
}

#[test]
fn strict_fails_a_colliding_path_and_the_summary_explains_the_exit() {
    let sandbox = Sandbox::new();
    let (run, summary) = run_with_summary(&sandbox, &config("corner_cut"), &["--strict"]);
    run.expect_code(4).expect_stderr_contains("plan: error: --strict: the exact path enters an obstacle by");
    assert_eq!(summary["exit_code"], 4);
    let clearance = &summary["requirements"]["clearance"];
    assert_eq!(clearance["asked_by"], "--strict");
    assert_eq!(clearance["threshold"], 0.0);
    assert_eq!(clearance["held"], false);
    assert_eq!(clearance["measured"], summary["path_clearance"]);
    let goal = &summary["requirements"]["goal"];
    assert_eq!(goal["asked_by"], "--strict");
    assert_eq!(goal["held"], true);
    assert_eq!(goal["measured"], summary["terminal_position_error"]);
    // The trajectory is still written, so a CI gate can show it.
    assert!(sandbox.exists("t.csv"));
}

#[test]
fn strict_passes_a_clear_path() {
    let sandbox = Sandbox::new();
    let (run, summary) = run_with_summary(&sandbox, &config("default"), &["--strict"]);
    run.expect_code(0);
    assert_eq!(summary["exit_code"], 0);
    assert_eq!(summary["collision_free"], true);
    assert_eq!(summary["requirements"]["clearance"]["held"], true);
    assert_eq!(summary["requirements"]["goal"]["held"], true);
}

#[test]
fn failed_requirements_are_all_in_the_summary_with_thresholds_and_values() {
    let sandbox = Sandbox::new();
    let (run, summary) = run_with_summary(
        &sandbox,
        &config("default"),
        &["--require-clearance", "0.5", "--require-goal", "--set", "goal.tolerance=0.001"],
    );
    run.expect_code(4);
    assert_eq!(summary["exit_code"], 4);
    let c = &summary["requirements"]["clearance"];
    assert_eq!(
        (c["asked_by"].as_str(), c["threshold"].as_f64(), c["held"].as_bool()),
        (Some("--require-clearance"), Some(0.5), Some(false))
    );
    let g = &summary["requirements"]["goal"];
    assert_eq!(
        (g["asked_by"].as_str(), g["threshold"].as_f64(), g["held"].as_bool()),
        (Some("--require-goal"), Some(0.001), Some(false))
    );
    run.expect_stderr_contains("plan: error: --require-clearance: the exact path comes within")
        .expect_stderr_contains("plan: error: --require-goal: the goal was missed by");
}

#[test]
fn compare_mismatch_and_failed_requirement_are_both_reported() {
    let sandbox = Sandbox::new();
    let reference = repo_file("tests/reference/seed_default.csv");
    let (run, summary) = run_with_summary(
        &sandbox,
        &config("default"),
        &["--compare", reference.to_str().unwrap(), "--set", "weights.obstacle=250", "--require-clearance", "0.5"],
    );
    // 3 wins over 4, but both verdicts are in the summary and on stderr.
    run.expect_code(3).expect_stderr_contains("--compare").expect_stderr_contains("plan: error: --require-clearance");
    assert_eq!(summary["exit_code"], 3);
    assert_eq!(summary["compare"]["passed"], false);
    assert_eq!(summary["requirements"]["clearance"]["held"], false);
}

#[test]
fn not_converged_wins_over_compare_and_requirements() {
    let sandbox = Sandbox::new();
    let reference = repo_file("tests/reference/seed_default.csv");
    let (run, summary) = run_with_summary(
        &sandbox,
        &config("default"),
        &["--compare", reference.to_str().unwrap(), "--set", "solver.max_iter=3", "--strict"],
    );
    run.expect_code(1).expect_stderr_contains("did not converge");
    assert_eq!(summary["exit_code"], 1);
}

#[test]
fn failed_solve_writes_no_plot_unless_write_failed_and_then_marks_it() {
    let sandbox = Sandbox::new();
    sandbox.write("fail.svg", "previous plot");
    let run = sandbox.plan(&[
        "--config",
        &config("default"),
        "--set",
        "solver.max_iter=3",
        "--plot",
        "fail.svg",
        "--out",
        "fail.csv",
    ]);
    run.expect_code(1).expect_stderr_contains("nothing was written to fail.csv or fail.svg");
    assert_eq!(sandbox.read_string("fail.svg"), "previous plot");
    assert!(!sandbox.exists("fail.csv"));

    let run = sandbox.plan(&[
        "--config",
        &config("default"),
        "--set",
        "solver.max_iter=3",
        "--plot",
        "fail.svg",
        "--out",
        "fail.csv",
        "--write-failed",
    ]);
    run.expect_code(1);
    let svg = sandbox.read_string("fail.svg");
    assert!(svg.contains("NOT CONVERGED: MAX_ITERATIONS"), "the plot of a failed solve must say so");
    // Three iterations leave the path through the obstacle: the banner says that too.
    assert!(svg.contains("COLLIDES: THE PATH ENTERS AN OBSTACLE BY 1.350 M"), "{}", heading_lines(&svg).join("\n"));
    heading_fits(&svg);
    // A converged plot carries no such banner.
    sandbox.plan(&["--config", &config("default"), "--plot", "ok.svg", "--out", "ok.csv", "-q"]).expect_code(0);
    let ok = sandbox.read_string("ok.svg");
    assert!(!ok.contains("NOT CONVERGED") && !ok.contains("COLLIDES"));
    heading_fits(&ok);

    // A converged path that collides (no obstacle weight) is drawn with the collision said.
    let run = sandbox.plan(&[
        "--config",
        &config("default"),
        "--set",
        "weights.obstacle=0",
        "--plot",
        "through.svg",
        "--out",
        "through.csv",
        "-q",
    ]);
    run.expect_code(0);
    let through = sandbox.read_string("through.svg");
    assert!(!through.contains("NOT CONVERGED") && through.contains("COLLIDES: THE PATH ENTERS AN OBSTACLE BY"));
    heading_fits(&through);
}

/// The text lines of an SVG's heading (the `<text>` elements in its top 100 pixels at the
/// heading's font size, 26 pt as plotters writes it).
fn heading_lines(svg: &str) -> Vec<String> {
    let mut lines = Vec::new();
    for element in svg.split("<text ").skip(1) {
        let (attributes, rest) = element.split_once('>').expect("a <text> element has a '>'");
        let y: f64 = attributes
            .split("y=\"")
            .nth(1)
            .and_then(|v| v.split('"').next())
            .and_then(|v| v.parse().ok())
            .expect("a <text> has a numeric y");
        if y < 100.0 && attributes.contains("font-size=\"20.96") {
            lines.push(rest.split("</text>").next().unwrap_or_default().trim().to_string());
        }
    }
    lines
}

/// Every heading line fits the 1000-pixel canvas at its 21-pixel sans-serif size: even at 0.7 of
/// the font size per capital and 0.6 per other character (wider than DejaVu Sans's glyphs), the
/// centred text stays inside, so no word (the "NOT" of "NOT CONVERGED") is cut off at either side.
fn heading_fits(svg: &str) {
    let lines = heading_lines(svg);
    assert!(!lines.is_empty(), "the picture has a heading");
    for line in lines {
        let em: f64 = line.chars().map(|c| if c.is_uppercase() { 0.7 } else { 0.6 }).sum();
        let width = em * 20.97;
        assert!(width <= 1000.0, "heading line {line:?} is about {width:.0} px wide, the canvas 1000 px");
    }
}

/// Every (field name → JSON type) in a document, failing on a null or on a name used with two
/// types.
fn field_types(value: &Value, path: &str, types: &mut BTreeMap<String, (String, String)>) {
    let kind = |v: &Value| match v {
        Value::Null => "null",
        Value::Bool(_) => "bool",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    };
    match value {
        Value::Null => panic!("null at {path}"),
        Value::Object(map) => {
            for (k, v) in map {
                let here = format!("{path}.{k}");
                // A non-finite number is a number too (±f64::MAX): no string stands in for one.
                let t = kind(v);
                // `requirements` and `limits` are keyed by a name (docs/output.md's NAME), not a
                // field: `requirements.route` is the route requirement, not a field `route`.
                if path == ".requirements" || path == ".limits" {
                    field_types(v, &here, types);
                    continue;
                }
                if let Some((t0, p0)) = types.get(k) {
                    assert_eq!(t0, t, "field `{k}` is {t0} at {p0} but {t} at {here}");
                } else {
                    types.insert(k.clone(), (t.to_string(), here.clone()));
                }
                field_types(v, &here, types);
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                field_types(v, &format!("{path}[{i}]"), types);
            }
        }
        _ => {}
    }
}

#[test]
fn summaries_have_no_null_and_one_type_per_field_name() {
    let sandbox = Sandbox::new();
    let reference = repo_file("tests/reference/seed_default.csv");
    let cases: Vec<(&str, Vec<&str>)> = vec![
        ("default", vec!["--set", "initial_guess.strategy=\"multi-start\""]),
        ("corner_cut", vec!["--set", "penalty.ensure_clearance=0.0", "--strict"]),
        ("default", vec!["--set", "obstacles=[]"]),
        ("default", vec!["--set", "solver.max_iter=3"]),
        ("default", vec!["--set", "weights.terminal=1.7e308"]),
        ("default", vec!["--compare", reference.to_str().unwrap(), "--set", "weights.obstacle=250"]),
        // A 3D run writes the same schema: each field name keeps its type in both dimensions.
        ("pillar_3d", vec!["--set", "initial_guess.strategy=\"global\""]),
    ];
    let mut types = BTreeMap::new();
    for (cfg, extra) in &cases {
        let (run, summary) = run_with_summary(&sandbox, &config(cfg), extra);
        assert!(run.code.is_some_and(|c| c <= 4), "{run:?}");
        assert_eq!(summary["schema_version"], 4);
        assert_eq!(summary["exit_code"].as_i64(), run.code.map(i64::from), "exit_code must be what plan exits with");
        field_types(&summary, "", &mut types);
    }
}

/// A Python reader (what a notebook or a CI script uses) reads the summary of a run without
/// obstacles and compares its clearances with a threshold without a TypeError: every field the
/// README lists as a number is a float or int there, infinite clearance included.
#[test]
fn python_compares_the_summary_numbers_without_a_type_error() {
    if std::process::Command::new("python3").arg("--version").output().is_err() {
        eprintln!("skipped: python_compares_the_summary_numbers_without_a_type_error (no python3)");
        return;
    }
    let sandbox = Sandbox::new();
    let (run, _) = run_with_summary(&sandbox, &config("default"), &["--set", "obstacles=[]"]);
    run.expect_code(0);
    let script = r#"
import json, math, sys
s = json.load(open(sys.argv[1]))
for key in ("path_clearance", "knot_clearance", "cost", "terminal_position_error"):
    v = s[key]
    assert isinstance(v, (int, float)) and not isinstance(v, bool), (key, v)
assert s["path_clearance"] >= 0.1 and s["knot_clearance"] > 1e300
assert s["requirements"] == {} or all(isinstance(r["measured"], (int, float)) for r in s["requirements"].values())
print("ok", s["path_clearance"])
"#;
    let out = std::process::Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(sandbox.path().join("s.json"))
        .output()
        .expect("python3 runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "python: {}{}", text, String::from_utf8_lossy(&out.stderr));
    assert_eq!(text.trim(), "ok 1.7976931348623157e+308");
}

#[test]
fn no_obstacles_means_infinite_clearance_not_null() {
    let sandbox = Sandbox::new();
    let (run, summary) = run_with_summary(&sandbox, &config("default"), &["--set", "obstacles=[]", "--strict"]);
    run.expect_code(0);
    assert_eq!(summary["path_clearance"].as_f64(), Some(f64::MAX));
    assert_eq!(summary["knot_clearance"].as_f64(), Some(f64::MAX));
    assert_eq!(summary["requirements"]["clearance"]["measured"].as_f64(), Some(f64::MAX));
    assert_eq!(summary["collision_free"], true);
    assert_eq!(summary["requirements"]["clearance"]["held"], true);
}

/// Removes `timing` everywhere; what is left must depend only on the inputs.
fn without_timing(mut v: Value) -> Value {
    if let Value::Object(map) = &mut v {
        map.remove("timing");
        for (k, inner) in map.iter_mut() {
            assert!(!k.ends_with("_seconds"), "a time outside `timing`: {k}");
            *inner = without_timing(inner.take());
        }
    } else if let Value::Array(items) = &mut v {
        for inner in items.iter_mut() {
            *inner = without_timing(inner.take());
        }
    }
    v
}

#[test]
fn everything_but_timing_is_deterministic() {
    let sandbox = Sandbox::new();
    let extra = ["--set", "initial_guess.strategy=\"multi-start\"", "--set", "penalty.ensure_clearance=0.3"];
    let (_, first) = run_with_summary(&sandbox, &config("two_obstacles"), &extra);
    let (_, second) = run_with_summary(&sandbox, &config("two_obstacles"), &extra);
    assert!(first["timing"]["total_seconds"].as_f64().unwrap() > 0.0);
    assert_eq!(first["timing"]["starts"].as_array().unwrap().len(), first["starts"].as_array().unwrap().len());
    assert_eq!(without_timing(first), without_timing(second));
}

#[test]
fn every_goal_reached_in_the_summary_includes_the_velocity() {
    let sandbox = Sandbox::new();
    let (run, summary) =
        run_with_summary(&sandbox, &config("default"), &["--set", "goal.velocity_tolerance=0.001", "--require-goal"]);
    run.expect_code(4).expect_stderr_contains("the goal velocity was missed by");
    assert_eq!(summary["goal_reached"], false);
    for (i, start) in summary["starts"].as_array().unwrap().iter().enumerate() {
        assert_eq!(start["goal_reached"], false, "start {i} disagrees with the top-level goal_reached");
    }
}

#[test]
fn an_unreachable_margin_is_explained_on_stderr() {
    let sandbox = Sandbox::new();
    let cfg = sandbox.write("corridor.toml", corridor());
    // 0.05 m below the upper wall: no path from there can keep 0.1 m.
    let (run, summary) = run_with_summary(
        &sandbox,
        &cfg,
        &["--set", "penalty.ensure_clearance=0.1", "--set", "start.position=[0,2.95]"],
    );
    run.expect_code(4)
        .expect_stderr_contains("not reached after 1 round:")
        .expect_stderr_contains("it cannot be reached: start.position is only 0.0500 m from obstacle 0");
    assert_eq!(summary["starts"][0]["refinement_stop"]["reason"], "unreachable");
}
