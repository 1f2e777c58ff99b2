//! README promises checked through the real binary against independent oracles: the summary's
//! cost, terminal errors and clearances recomputed from the CSV with the README's formulas
//! (plain code here, not plan's), an Ipopt-rejected option and single shooting above N = 500
//! (exit 2, nothing written, no solve started), `solver.print_level` output never on stdout, the
//! `--tol` default, and the version fields (with the link `--version` names).

use std::process::Command;

use crate::common::harness::{Csv, Run, Sandbox, json, plan_binary};
use crate::common::scenarios::config;
use crate::common::{plain_cost, plain_sampled_clearance, plain_signed_distance};
use plan::model::problem::Problem;
use serde_json::Value;

fn number(s: &Value, key: &str) -> f64 {
    s.pointer(key).and_then(Value::as_f64).unwrap_or_else(|| panic!("summary {key} is not a number:\n{s:#}"))
}

/// Runs `plan --config CONFIG ARGS --out t.csv --summary s.json`, expecting exit 0.
fn solve(sandbox: &Sandbox, config: &str, args: &[&str]) -> (Csv, Value, Problem) {
    let mut all = vec!["--config", config, "--out", "t.csv", "--summary", "s.json", "-q"];
    all.extend_from_slice(args);
    sandbox.plan(&all).expect_code(0);
    let sets: Vec<plan::io::overrides::Override> =
        args.chunks(2).filter(|c| c[0] == "--set").map(|c| c[1].parse().expect("a valid --set")).collect();
    let problem = plan::io::config::load(std::path::Path::new(config), &sets).unwrap().problem;
    (Csv::parse(&sandbox.read("t.csv")), json(&sandbox.read("s.json")), problem)
}

/// The summary's cost, its terms, the terminal errors and the clearances, against the README's
/// formulas evaluated on the CSV rows in this file (a moving goal and a light terminal weight, so
/// the velocity error is not ~0; a config whose path cuts a corner between knots).
#[test]
fn summary_numbers_match_the_readme_formulas_on_the_csv() {
    let sandbox = Sandbox::new();
    for (name, args) in [
        ("default", vec!["--set", "goal.velocity=[0.5, -0.3]", "--set", "weights.terminal=5.0"]),
        ("corner_cut", vec![]),
        ("two_obstacles", vec!["--set", "goal.position=[9.0, 8.5]"]),
        ("corner_cut", vec!["--set", "penalty.samples_per_step=4"]),
        ("corner_cut", vec!["--set", "weights.scale=per-second"]),
        ("two_obstacles", vec!["--set", "weights.scale=per-second", "--set", "penalty.samples_per_step=3"]),
    ] {
        let (csv, s, problem) = solve(&sandbox, &config(name), &args);
        let (states, controls) = csv.trajectory();
        assert_eq!(states.len(), problem.steps + 1);
        let terms = plain_cost(&problem, &states, &controls);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-10 * (1.0 + a.abs().max(b.abs()));
        for (key, oracle) in
            [("control", terms[0]), ("smoothness", terms[1]), ("terminal", terms[2]), ("obstacle", terms[3])]
        {
            let ours = number(&s, &format!("/cost_terms/{key}"));
            assert!(
                close(ours, oracle),
                "{name}: cost_terms.{key} = {ours} but the README formula on the CSV gives {oracle}"
            );
        }
        let j: f64 = terms.iter().sum();
        assert!(close(number(&s, "/cost"), j), "{name}: cost {} but J on the CSV is {j}", s["cost"]);

        let last = states[problem.steps];
        let goal = problem.goal.as_flattened();
        let position = ((last[0] - goal[0]).powi(2) + (last[1] - goal[1]).powi(2)).sqrt();
        let velocity = ((last[2] - goal[2]).powi(2) + (last[3] - goal[3]).powi(2)).sqrt();
        assert!(
            close(number(&s, "/terminal_position_error"), position),
            "{name}: {} vs {position}",
            s["terminal_position_error"]
        );
        assert!(
            close(number(&s, "/terminal_velocity_error"), velocity),
            "{name}: {} vs {velocity}",
            s["terminal_velocity_error"]
        );
        if name == "default" {
            assert!(velocity > 0.01, "the moving goal's velocity error is not exercised ({velocity})");
        }

        let knots =
            states.iter().flat_map(|x| problem.obstacles.iter().map(move |r| plain_signed_distance([x[0], x[1]], r)));
        let knot = knots.fold(f64::INFINITY, f64::min);
        assert!(
            (number(&s, "/knot_clearance") - knot).abs() <= 1e-12,
            "{name}: knot_clearance {} vs {knot}",
            s["knot_clearance"]
        );
        // Sampling the path 2000 times per interval can only see less penetration than the
        // exact minimum, and gets within 1e-3 of it.
        let sampled = plain_sampled_clearance(&states, &controls, problem.dt, &problem.obstacles, 2000);
        let path = number(&s, "/path_clearance");
        assert!(path <= sampled + 1e-12 && sampled - path < 1e-3, "{name}: path_clearance {path} vs sampled {sampled}");
        assert!(path <= knot + 1e-12, "{name}: the path includes the knots");
        eprintln!(
            "{name}: J = {j}, knot clearance {knot}, path clearance {path} (sampled {sampled}), |v_N − v_goal| = {velocity}"
        );
    }
}

/// Debug builds append a line per Ipopt solve started to `PLAN_TRACE_SOLVES`.
fn traced(sandbox: &Sandbox, args: &[&str]) -> (Run, usize) {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace");
    let run = sandbox.plan_env(args, &[("PLAN_TRACE_SOLVES", trace.to_str().unwrap())]);
    let solves = std::fs::read_to_string(&trace).map(|t| t.lines().count()).unwrap_or(0);
    (run, solves)
}

#[test]
fn the_solve_trace_counts_solves() {
    // The positive control of the "no solve started" checks below (debug builds only: release
    // builds have no trace, as tests/suite/reliability.rs checks).
    if !cfg!(debug_assertions) {
        eprintln!("skipped: the_solve_trace_counts_solves (release build: PLAN_TRACE_SOLVES is compiled out)");
        return;
    }
    let sandbox = Sandbox::new();
    let (run, solves) = traced(&sandbox, &["--config", &config("default"), "--out", "t.csv", "-q"]);
    run.expect_code(0);
    assert_eq!(solves, 1, "{run:?}");
    let (run, solves) = traced(
        &sandbox,
        &["--config", &config("default"), "--out", "t.csv", "-q", "--set", "initial_guess.strategy=\"multi-start\""],
    );
    run.expect_code(0);
    assert!(solves > 1, "multi-start left {solves} solves{run:?}");
}

#[test]
fn an_option_ipopt_rejects_exits_2_naming_it_and_writes_nothing() {
    let sandbox = Sandbox::new();
    sandbox.write("t.csv", "previous");
    let run = sandbox.plan(&[
        "--config",
        &config("default"),
        "--out",
        "t.csv",
        "--summary",
        "s.json",
        "--set",
        "solver.ipopt.mu_strategy=\"bogus\"",
    ]);
    run.expect_code(2).expect_no_panic().expect_stderr_contains("mu_strategy").expect_stderr_contains("bogus");
    assert_eq!(sandbox.read_string("t.csv"), "previous");
    assert_eq!(sandbox.entries(), ["t.csv"], "{run:?}");
}

#[test]
fn single_shooting_above_500_steps_is_refused_before_solving() {
    let sandbox = Sandbox::new();
    let cfg = config("default");
    let args = |steps: &'static str| {
        [
            "--config",
            cfg.as_str(),
            "--out",
            "t.csv",
            "--summary",
            "s.json",
            "--set",
            "solver.formulation=\"single-shooting\"",
            "--set",
            steps,
        ]
    };
    let (run, solves) = traced(&sandbox, &args("horizon.steps=501"));
    run.expect_code(2).expect_no_panic().expect_stderr_contains("500").expect_stderr_contains("solver.formulation");
    if cfg!(debug_assertions) {
        assert_eq!(solves, 0, "a solve was started{run:?}");
    }
    assert!(sandbox.entries().is_empty(), "{:?}", sandbox.entries());
    // The limit is 500: 40 steps (a quick solve) are accepted.
    let (run, solves) = traced(&sandbox, &args("horizon.steps=40"));
    run.expect_code(0);
    if cfg!(debug_assertions) {
        assert_eq!(solves, 1, "{run:?}");
    }
}

/// Ipopt's own output (`solver.print_level`, `--verbose`) goes to stderr: with `--out -` stdout
/// is exactly the CSV a quiet run writes to a file.
#[test]
fn print_level_output_never_reaches_stdout() {
    let sandbox = Sandbox::new();
    sandbox.plan(&["--config", &config("default"), "--out", "quiet.csv", "-q"]).expect_code(0);
    let quiet = sandbox.read("quiet.csv");
    for extra in [vec!["--set", "solver.print_level=5"], vec!["--set", "solver.print_level=12"], vec!["--verbose"]] {
        let cfg = config("default");
        let mut args = vec!["--config", cfg.as_str(), "--out", "-"];
        args.extend_from_slice(&extra);
        let run = sandbox.plan(&args);
        run.expect_code(0);
        assert!(
            run.stderr.contains("iter") && run.stderr.contains("objective"),
            "no Ipopt log on stderr with {extra:?}{run:?}"
        );
        assert!(run.stdout == quiet, "stdout is not exactly the CSV with {extra:?}{run:?}");
        Csv::parse(&run.stdout);
    }
}

/// `--tol` defaults to 1e-6: plan's own CSV with one value moved by 5e-7 passes, by 2e-6 fails.
#[test]
fn compare_tolerance_defaults_to_1e_6() {
    let sandbox = Sandbox::new();
    sandbox.plan(&["--config", &config("default"), "--out", "own.csv", "-q"]).expect_code(0);
    let own = Csv::parse(&sandbox.read("own.csv"));
    let px = own.column("px");
    for (delta, code) in [(5e-7, 0), (-5e-7, 0), (2e-6, 3), (-2e-6, 3)] {
        let mut lines: Vec<String> = vec![own.header.join(",")];
        for (k, row) in own.rows.iter().enumerate() {
            let mut row = row.clone();
            if k == 10 {
                row[px] = format!("{:?}", row[px].parse::<f64>().unwrap() + delta);
            }
            lines.push(row.join(","));
        }
        let reference = sandbox.write("ref.csv", lines.join("\n") + "\n");
        let run = sandbox.plan(&["--config", &config("default"), "--out", "t.csv", "-q", "--compare", &reference]);
        run.expect_code(code);
        if code == 3 {
            run.expect_stderr_contains("px");
        }
    }
}

#[test]
fn version_fields_are_the_cargo_version_and_the_ipopt_pkg_config_finds() {
    let sandbox = Sandbox::new();
    let (_, s, _) = solve(&sandbox, &config("default"), &[]);
    assert_eq!(s["plan_version"], env!("CARGO_PKG_VERSION"));
    let pkg =
        Command::new("pkg-config").args(["--modversion", "ipopt"]).output().expect("pkg-config (the build needs it)");
    assert!(pkg.status.success(), "pkg-config --modversion ipopt failed");
    let ipopt = String::from_utf8(pkg.stdout).unwrap().trim().to_string();
    assert_eq!(s["ipopt_version"], ipopt.as_str(), "summary vs pkg-config --modversion ipopt");
    let version = sandbox.plan(&["--version"]);
    version.expect_code(0);
    let text = version.stdout_string();
    assert!(text.contains(env!("CARGO_PKG_VERSION")) && text.contains(&ipopt), "--version: {text}");
    // The link it names is the binary's: libipopt.so among its shared objects iff "dynamic link".
    let ldd = Command::new("ldd").arg(plan_binary()).output().expect("ldd (glibc's, on every Debian)");
    assert!(ldd.status.success(), "ldd {}: {ldd:?}", plan_binary().display());
    let link =
        if String::from_utf8_lossy(&ldd.stdout).contains("libipopt.so") { "dynamic link" } else { "static link" };
    assert!(text.contains(link), "--version says {text:?} but ldd says {link}");
}
