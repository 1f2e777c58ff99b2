//! Regression tests for the planner fixes of issue 8, through the real binary: ensure_clearance
//! never succeeds by giving up the goal (A3), the answer does not depend on the origin or the
//! handedness of the axes (A4), Ipopt options this build cannot use are bad input (C9), and
//! `--max-seconds` is one budget for the whole run (C10).

use crate::common::harness::*;
use crate::common::scenarios::{config, corridor, scenario, trap};

use serde_json::Value;

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("`{key}` is not a number: {v:#}"))
}

fn list<'a>(v: &'a Value, key: &str) -> &'a Vec<Value> {
    v[key].as_array().unwrap_or_else(|| panic!("`{key}` is not an array: {v:#}"))
}

const MULTI_START: [&str; 2] = ["--set", "initial_guess.strategy=\"multi-start\""];
const MARGIN: [&str; 2] = ["--set", "penalty.ensure_clearance=0.1"];

fn run_config(sandbox: &Sandbox, toml: &str, extra: &[&str]) -> (Run, Value) {
    let config = sandbox.write("case.toml", toml);
    let mut args = vec!["--config", config.as_str(), "--out", "out.csv", "--summary", "run.json", "-q"];
    args.extend_from_slice(extra);
    let run = sandbox.plan(&args);
    run.expect_no_panic();
    let summary = json(&sandbox.read("run.json"));
    (run, summary)
}

/// What `ensure_clearance` promises: exit 0 only when the margin and the goal are both reached,
/// and every start reports both facts and why its refinement stopped.
fn assert_no_false_success(run: &Run, s: &Value) {
    let (clear, goal) = (s["clearance_reached"] == true, s["goal_reached"] == true);
    if run.code == Some(0) {
        assert!(clear && goal, "exit 0 with clearance_reached = {clear}, goal_reached = {goal}\n{run:?}\n{s:#}");
    } else {
        assert_eq!(run.code, Some(4), "{run:?}");
    }
    for (i, start) in list(s, "starts").iter().enumerate() {
        assert!(start["clearance_reached"].is_boolean(), "start {i}: {start:#}");
        assert!(start["goal_reached"].is_boolean(), "start {i}: {start:#}");
        assert!(start["refinement_stop"]["reason"].is_string(), "start {i}: {start:#}");
    }
}

// ------------------------------------------------------------------------------------------------
// A3. ensure_clearance
// ------------------------------------------------------------------------------------------------

#[test]
fn ensure_clearance_grows_only_violated_obstacles_and_never_trades_the_goal_for_the_margin() {
    let sandbox = Sandbox::new();
    let (run, s) = run_config(&sandbox, &corridor(), &MARGIN);
    assert_no_false_success(&run, &s);
    // The walls are 3 m from the straight path: they never grow, so the corridor stays open.
    let rounds = list(&s, "rounds");
    assert!(rounds.len() > 1, "{s:#}");
    for (i, r) in rounds.iter().enumerate() {
        for grown in list(r, "inflated") {
            let o = grown["obstacle"].as_u64().unwrap();
            assert!(o >= 2, "round {i} grows wall {o}: {r:#}");
            assert!(num(grown, "by") <= num(r, "inflation") + 1e-15);
        }
        // Never more than one margin (+ slack) per refinement round.
        assert!(num(r, "inflation") <= 0.12 * i as f64 + 1e-9, "round {i}: {r:#}");
    }
    // Before the fix: 7 rounds grew every obstacle by up to 3.2 m, the path fled backwards and
    // ended 24.8 m from the goal, and the run exited 0 with clearance_reached = true. Now the
    // last knot is 0.0310 m from the goal (measured; the goal tolerance is 0.05 m), computed
    // here from the CSV, and the summary says the same.
    assert!(corridor().contains("[goal]\nposition = [20.0, 0.0]"), "the corridor's goal moved");
    let out = sandbox.csv("out.csv");
    let last = |column: &str| out.numbers(column).last().copied().flatten().unwrap();
    let error = (last("px") - 20.0).hypot(last("py"));
    assert!(error < 0.035, "the last knot is {error} m from the goal\n{s:#}");
    assert!((num(&s, "terminal_position_error") - error).abs() < 1e-12, "{s:#}");
}

#[test]
#[ignore = "slow in a debug build: .ci/run runs it in its release stage (cargo test --release -- --ignored)"]
fn trap_multi_start_with_ensure_clearance_does_not_report_a_missed_goal_as_success() {
    let sandbox = Sandbox::new();
    let (run, s) = run_config(&sandbox, &trap(), &[&MARGIN[..], &MULTI_START[..]].concat());
    // Before the fix: exit 0, clearance 3.57 m for a 0.1 m request, the goal missed by 5.9 m.
    assert_no_false_success(&run, &s);
    assert!(num(&s, "path_clearance") < 1.0, "no obstacle was grown to 3 m: {s:#}");
}

#[test]
#[ignore = "slow in a debug build: .ci/run runs it in its release stage (cargo test --release -- --ignored)"]
fn multi_start_prefers_the_start_that_reaches_goal_and_margin() {
    let sandbox = Sandbox::new();
    let (run, s) = run_config(&sandbox, &corridor(), &[&MARGIN[..], &MULTI_START[..]].concat());
    run.expect_code(0);
    assert_eq!(s["clearance_reached"], true);
    assert_eq!(s["goal_reached"], true);
    assert!(num(&s, "path_clearance") >= 0.1, "{s:#}");
    let chosen = &list(&s, "starts")[s["chosen_start"].as_u64().unwrap() as usize];
    assert_eq!(chosen["refinement_stop"]["reason"], "margin_reached");
    for start in list(&s, "starts") {
        if start["goal_reached"] == true && start["clearance_reached"] == true && start["converged"] == true {
            assert!(num(chosen, "cost") <= num(start, "cost") * (1.0 + 1e-6), "{start:#}");
        }
    }
}

#[test]
fn ensure_clearance_stops_at_once_when_the_start_is_within_the_margin() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/corner_cut.toml");
    let args = ["--config", config.to_str().unwrap(), "--out", "out.csv", "--summary", "run.json", "-q"];
    let run = sandbox
        .plan(&[&args[..], &["--set", "start.position=[29,5]", "--set", "penalty.ensure_clearance=0.0"]].concat());
    run.expect_code(4).expect_no_panic();
    let s = json(&sandbox.read("run.json"));
    // Before the fix all 8 rounds were run although no path can start outside the block.
    assert_eq!(list(&s, "rounds").len(), 1, "{s:#}");
    let stop = &list(&s, "starts")[0]["refinement_stop"];
    assert_eq!(stop["reason"], "unreachable", "{s:#}");
    assert_eq!(stop["endpoint"], "start");
    assert_eq!(stop["obstacle"], 0);
    assert!(num(stop, "distance") < 0.0);
}

// ------------------------------------------------------------------------------------------------
// A4. Invariance
// ------------------------------------------------------------------------------------------------

/// The seed config with every point mapped through p ↦ m ⊙ p + offset.
fn seed_transformed(m: [f64; 2], offset: [f64; 2]) -> Vec<String> {
    let p = |x: f64, y: f64| [m[0] * x + offset[0], m[1] * y + offset[1]];
    let (a, b) = (p(3.5, 2.5), p(6.2, 5.5));
    let (min, max) = ([a[0].min(b[0]), a[1].min(b[1])], [a[0].max(b[0]), a[1].max(b[1])]);
    let (start, goal) = (p(0.0, 0.0), p(10.0, 8.0));
    [
        format!("start.position=[{:?},{:?}]", start[0], start[1]),
        format!("goal.position=[{:?},{:?}]", goal[0], goal[1]),
        format!("obstacles.0.min=[{:?},{:?}]", min[0], min[1]),
        format!("obstacles.0.max=[{:?},{:?}]", max[0], max[1]),
    ]
    .into_iter()
    .flat_map(|set| ["--set".to_string(), set])
    .collect()
}

#[test]
fn seed_translated_or_mirrored_gives_the_same_cost_and_the_transformed_trajectory() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/default.toml");
    let solve = |name: &str, sets: &[String]| {
        let (out, summary) = (format!("{name}.csv"), format!("{name}.json"));
        let mut args = vec!["--config".to_string(), config.to_str().unwrap().to_string(), "--out".into(), out.clone()];
        args.extend(["--summary".into(), summary.clone(), "-q".into()]);
        args.extend_from_slice(sets);
        sandbox.plan(&args).expect_code(0);
        (Csv::parse(&sandbox.read(&out)), json(&sandbox.read(&summary)))
    };
    let (base, base_summary) = solve("base", &[]);
    let cost = num(&base_summary, "cost");
    for (name, m, offset) in [
        ("translated", [1.0, 1.0], [100.0, 100.0]),
        ("shifted", [1.0, 1.0], [-37.25, 12.5]),
        ("mirrored_x", [-1.0, 1.0], [0.0, 0.0]),
        ("mirrored_y", [1.0, -1.0], [0.0, 0.0]),
        ("both", [-1.0, -1.0], [5.0, -3.0]),
    ] {
        let (moved, summary) = solve(name, &seed_transformed(m, offset));
        let c = num(&summary, "cost");
        // Before the fix: 13.325 instead of 12.379 translated by +100 m or mirrored in x.
        assert!((c - cost).abs() <= 1e-7 * cost, "{name}: cost {c} vs {cost}");
        for column in ["px", "py", "vx", "vy", "ax", "ay"] {
            let axis = if column.ends_with('x') { 0 } else { 1 };
            let shift = if column.starts_with('p') { offset[axis] } else { 0.0 };
            let (want, got) = (base.numbers(column), moved.numbers(column));
            for (k, (w, g)) in want.iter().zip(&got).enumerate() {
                let (Some(w), Some(g)) = (w, g) else {
                    assert_eq!(w.is_none(), g.is_none(), "{name}: {column} at k = {k}");
                    continue;
                };
                let expected = m[axis] * w + shift;
                assert!(
                    (g - expected).abs() <= 1e-6 * (1.0 + expected.abs()),
                    "{name}: {column}[{k}] = {g}, expected {expected}"
                );
            }
        }
    }
}

// ------------------------------------------------------------------------------------------------
// C9. Ipopt options this build cannot use
// ------------------------------------------------------------------------------------------------

#[test]
fn ipopt_options_this_build_cannot_use_are_exit_2_and_write_nothing() {
    let config = repo_file("configs/default.toml");
    for (set, says) in [
        ("solver.ipopt.linear_solver=\"ma27\"", "solver.ipopt.linear_solver = \"ma27\""),
        ("solver.ipopt.linear_solver=\"pardiso\"", "solver.ipopt.linear_solver = \"pardiso\""),
        ("solver.ipopt.linear_system_scaling=\"mc19\"", "solver.ipopt.linear_system_scaling = \"mc19\""),
        ("solver.ipopt.linear_solver=\"ma97\"", "solver.ipopt.linear_solver"),
        ("solver.ipopt.nlp_scaling_method=\"equilibration-based\"", "solver.ipopt.nlp_scaling_method"),
        ("solver.ipopt.warm_start_init_point=true", "plan hands Ipopt no multipliers"),
    ] {
        let sandbox = Sandbox::new();
        let args = ["--config", config.to_str().unwrap(), "--out", "out.csv", "--summary", "run.json", "--set", set];
        // Before the fix: exit 1 with status invalid_option (or unrecoverable_exception) and a
        // summary; ma97 and equilibration-based ended the process from inside Ipopt.
        sandbox.plan(&args).expect_code(2).expect_stderr_contains(says).expect_no_panic();
        assert!(sandbox.entries().is_empty(), "{set}: left {:?}", sandbox.entries());
    }
    // Options this build can use still work, and warm_start_init_point = no is harmless.
    let sandbox = Sandbox::new();
    for set in ["solver.ipopt.linear_solver=\"mumps\"", "solver.ipopt.warm_start_init_point=false"] {
        sandbox.plan(&["--config", config.to_str().unwrap(), "--out", "out.csv", "-q", "--set", set]).expect_code(0);
    }
}

// ------------------------------------------------------------------------------------------------
// C10. One time budget for the run
// ------------------------------------------------------------------------------------------------

#[test]
fn max_seconds_is_one_budget_for_the_whole_run() {
    let sandbox = Sandbox::new();
    let (run, s) =
        run_config(&sandbox, &corridor(), &[&MARGIN[..], &MULTI_START[..], &["--max-seconds", "0.5"][..]].concat());
    // Before the fix every solve got 0.5 s of CPU time: 17 starts of up to 8 rounds ran 6–19 s
    // and exited 0. What shows the one budget is what the run did, not how long the test
    // waited: it stopped with max_cpu_time, before its last start, and wrote nothing.
    run.expect_code(1);
    assert_eq!(s["status"], "max_cpu_time", "{s:#}");
    assert_eq!(s["converged"], false);
    assert!(num(&s["timing"], "solve_seconds") < 1.0, "{s:#}");
    assert!(list(&s, "starts").len() < 17, "the run stopped starting new starts");
    assert!(!sandbox.exists("out.csv"));
}

#[test]
fn an_endpoint_on_a_shared_face_makes_the_margin_unreachable_at_once() {
    // The start (0, 0) lies on the face two boxes share: inside their union, so no path keeps
    // any margin; refinement must stop after the first solve and say why.
    let sandbox = Sandbox::new();
    let cfg =
        sandbox.write("face.toml", scenario([3.0, 3.0], &[([-1.0, -1.0], [0.0, 1.0]), ([0.0, -1.0], [1.0, 1.0])]));
    let run = sandbox.plan(&[
        "--config",
        &cfg,
        "--set",
        "penalty.ensure_clearance=0.0",
        "--out",
        "o.csv",
        "--summary",
        "s.json",
    ]);
    run.expect_code(4).expect_stderr_contains("it cannot be reached: start.position is inside obstacle");
    let s = json(&sandbox.read("s.json"));
    assert_eq!(s["rounds"].as_array().unwrap().len(), 1, "{s:#}");
    assert_eq!(s["starts"][0]["refinement_stop"]["reason"], "unreachable");
}

#[test]
fn a_max_cpu_time_of_the_users_own_is_not_the_run_budget() {
    // [solver.ipopt] max_cpu_time stops each solve early; with a generous --max-seconds the run
    // still tries every start (a per-solve failure, not the run's time limit).
    let sandbox = Sandbox::new();
    let args = |extra: &[&str]| {
        let mut a = vec![
            "--config".to_string(),
            config("two_obstacles"),
            "--set".into(),
            "initial_guess.strategy=\"multi-start\"".into(),
            "--set".into(),
            "solver.ipopt.max_cpu_time=0.001".into(),
            "--out".into(),
            "o.csv".into(),
            "--summary".into(),
            "s.json".into(),
            "-q".into(),
        ];
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    sandbox.plan(&args(&[]));
    let without = json(&sandbox.read("s.json"))["starts"].as_array().unwrap().len();
    sandbox.plan(&args(&["--max-seconds", "100"]));
    let with = json(&sandbox.read("s.json"))["starts"].as_array().unwrap().len();
    assert!(without > 1, "multi-start on two_obstacles has several starts");
    assert_eq!(with, without, "--max-seconds 100 must not turn the user's max_cpu_time into the run budget");
}
