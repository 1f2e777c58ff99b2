//! Trust features end to end: exact path clearance, `ensure_clearance`, between-knot penalty samples, multi-start, warm start, dense output, the SVG plot, their bad inputs and `--require-goal`.
//!
//! Every command-line test runs the real `plan` binary (tests/suite/common/harness.rs) with its own temporary
//! directory as the working directory; configs are read from `configs/` in the repository, so
//! each sandbox starts empty and "nothing was written" means "the sandbox is still empty"
//! (`Sandbox::entries_below`, subdirectories included).
//! Library-level tests load the independent CasADi references (`tests/reference/*.csv`) into a
//! `plan::model::trajectory::Trajectory` to show that what the summaries report about the seed
//! formulation is a property of the formulation, not of plan's solve.

use std::fs;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::common::harness::{Invocation, Sandbox, ipopt_logged_iterations, repo_file, trajectory_from_rows};
use crate::common::scenarios::config;
use crate::common::{plain_sampled_clearance, plain_signed_distance};
use plan::io::compare::read_reference;
use plan::model::trajectory::{ObstacleClearance, Trajectory};

// ------------------------------------------------------------------------------------------------
// Fixtures and helpers
// ------------------------------------------------------------------------------------------------

const CSV_HEADER: &str = "k,t,px,py,vx,vy,ax,ay";
/// Most solves one `ensure_clearance` run makes (strategy::refine::MAX_CLEARANCE_ROUNDS).
const MAX_ROUNDS: usize = plan::strategy::refine::MAX_CLEARANCE_ROUNDS;

fn reference(name: &str) -> PathBuf {
    repo_file(&format!("tests/reference/{name}.csv"))
}

fn f(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("`{key}` is not a number in {v:#}"))
}

fn u(v: &Value, key: &str) -> u64 {
    v[key].as_u64().unwrap_or_else(|| panic!("`{key}` is not an unsigned integer in {v:#}"))
}

fn arr<'a>(v: &'a Value, key: &str) -> &'a Vec<Value> {
    v[key].as_array().unwrap_or_else(|| panic!("`{key}` is not an array in {v:#}"))
}

/// Runs `plan --config CONFIG --out out.csv --summary run.json -q EXTRA` in a new sandbox.
fn solve(config_name: &str, extra: &[&str], code: i32) -> (Sandbox, Value) {
    let sandbox = Sandbox::new();
    let cfg = config(config_name);
    let mut args = vec!["--config", cfg.as_str(), "--out", "out.csv", "--summary", "run.json", "-q"];
    args.extend_from_slice(extra);
    sandbox.plan(&args).expect_code(code).expect_no_panic();
    let summary = sandbox.json("run.json");
    (sandbox, summary)
}

// ------------------------------------------------------------------------------------------------
// 1. corner_cut: the seed formulation cuts the block between knots; ensure_clearance fixes it
// ------------------------------------------------------------------------------------------------

#[test]
fn corner_cut_seed_formulation_is_clear_at_knots_but_cuts_through_between_them() {
    let (sandbox, s) = solve("corner_cut", &[], 0);
    assert_eq!(s["status"], "optimal");
    let knot = f(&s, "knot_clearance");
    let path = f(&s, "path_clearance");
    assert!(knot > 0.0, "knot clearance {knot}");
    assert!((knot - 0.95).abs() < 0.05, "the config documents ≈ +0.95 m, got {knot}");
    assert!(path < -0.5, "path clearance {path}");
    assert!((path + 0.72).abs() < 0.01, "the config documents ≈ −0.72 m, got {path}");
    assert_eq!(s["requirements"]["ensure_clearance"], Value::Null);
    assert_eq!(s["clearance_reached"], Value::Null);

    // obstacle_clearance[0]: the segment and a time inside it, and the point is on the path.
    let per = arr(&s, "obstacle_clearance");
    assert_eq!(per.len(), 1);
    let c = &per[0];
    assert_eq!(u(c, "obstacle"), 0);
    assert_eq!(f(c, "distance"), path, "the summary's path_clearance is the minimum over obstacles");
    let dt = f(&s, "dt");
    let k = u(c, "segment") as usize;
    let t = f(c, "time");
    assert!(k < 20, "segment {k}");
    assert!(
        k as f64 * dt <= t && t <= (k + 1) as f64 * dt,
        "time {t} is not inside segment {k} ({}..{})",
        k as f64 * dt,
        (k + 1) as f64 * dt
    );
    let traj = sandbox.csv("out.csv").plan_trajectory(dt);
    let at = traj.segment(k).position(t - k as f64 * dt);
    let reported: Vec<f64> = arr(c, "position").iter().map(|v| v.as_f64().unwrap()).collect();
    assert!((at[0] - reported[0]).abs() < 1e-9 && (at[1] - reported[1]).abs() < 1e-9, "{at:?} vs {reported:?}");
    let block = &plan::io::config::load(Path::new(&config("corner_cut")), &[]).unwrap().problem.obstacles[0];
    assert!((plain_signed_distance(at, block) - path).abs() < 1e-9);
    // The knots on either side are outside the block: the cut happens strictly between them.
    assert!(plain_signed_distance(traj.stages::<2>().position(k), block) > 0.0);
    assert!(plain_signed_distance(traj.stages::<2>().position(k + 1), block) > 0.0);

    // And the human summary says so.
    let run = sandbox.plan(&["--config", &config("corner_cut"), "--out", "again.csv"]);
    run.expect_code(0)
        .expect_no_panic()
        .expect_stderr_contains(&format!("clearance {path:.4} m (path), {knot:.4} m (knots)"));
}

/// A trajectory's states x_0..x_N and controls u_0..u_{N−1}, for the plain oracles.
fn states_and_controls(traj: &Trajectory, steps: usize) -> (Vec<[f64; 4]>, Vec<[f64; 2]>) {
    let st = traj.stages::<2>();
    (
        (0..=steps).map(|k| st.state(k).as_flattened().try_into().unwrap()).collect(),
        (0..steps).map(|k| st.control(k)).collect(),
    )
}

/// The CasADi reference of the same formulation has the same weakness: it is the formulation's,
/// not plan's.
#[test]
fn corner_cut_casadi_reference_has_the_same_weakness() {
    let loaded = plan::io::config::load(Path::new(&config("corner_cut")), &[]).unwrap();
    let problem = loaded.problem;
    let reference = read_reference(&reference("corner_cut")).unwrap();
    let rows: Vec<&[Option<f64>]> = reference.rows.iter().map(|r| r.as_slice()).collect();
    let traj = trajectory_from_rows(&rows, problem.dt);

    let knot = traj.knot_clearance(&problem.obstacles).unwrap();
    let per = traj.path_clearance(&problem.obstacles);
    let path = ObstacleClearance::closest(&per).unwrap().distance;
    assert!(knot > 0.0, "reference knot clearance {knot}");
    assert!(path < -0.5, "reference path clearance {path}");
    let c = per[0];
    assert!(c.segment < problem.steps);
    assert!(traj.time(c.segment) <= c.time && c.time <= traj.time(c.segment + 1), "{c:?}");

    // Independent of the exact-clearance code: sampling the reference's piecewise-quadratic path
    // finely (plain code in tests/suite/common) finds the same penetration (sampling can only see less
    // of it, and gets close).
    let (states, controls) = states_and_controls(&traj, problem.steps);
    let sampled = plain_sampled_clearance(&states, &controls, problem.dt, &problem.obstacles[..1], 2000);
    assert!(path <= sampled + 1e-12 && sampled - path < 1e-3, "exact {path} vs sampled {sampled}");

    // plan's own solve lands on the same trajectory, so the same numbers.
    let (sandbox, s) = solve("corner_cut", &[], 0);
    let mine = sandbox.csv("out.csv").plan_trajectory(problem.dt);
    assert!((f(&s, "path_clearance") - path).abs() < 1e-4, "plan {} vs reference {path}", s["path_clearance"]);
    assert!((f(&s, "knot_clearance") - knot).abs() < 1e-4, "plan {} vs reference {knot}", s["knot_clearance"]);
    let (states, controls) = states_and_controls(&mine, problem.steps);
    let sampled = plain_sampled_clearance(&states, &controls, problem.dt, &problem.obstacles, 2000);
    let reported = f(&s, "path_clearance");
    assert!(reported <= sampled + 1e-12 && sampled - reported < 1e-3, "summary {reported} vs sampled {sampled}");
}

#[test]
fn corner_cut_require_clearance_zero_exits_4_naming_the_clearance() {
    let sandbox = Sandbox::new();
    let run = sandbox.plan(&[
        "--config",
        &config("corner_cut"),
        "--out",
        "out.csv",
        "--summary",
        "run.json",
        "--require-clearance",
        "0",
    ]);
    let s = sandbox.json("run.json");
    let path = f(&s, "path_clearance");
    run.expect_code(4)
        .expect_no_panic()
        .expect_stderr_contains("plan: error: --require-clearance: the exact path")
        .expect_stderr_contains(&format!("enters an obstacle by {:.4} m", -path))
        .expect_stderr_contains("obstacle 0");
    assert_eq!(s["converged"], true);
    assert_eq!(s["trajectory_written"], true, "a converged trajectory is still written");
    assert!(sandbox.path().join("out.csv").exists());
    // --quiet does not hide a failed requirement.
    let quiet = sandbox.plan(&["--config", &config("corner_cut"), "--out", "q.csv", "-q", "--require-clearance", "0"]);
    quiet.expect_code(4).expect_no_panic().expect_stderr_contains("--require-clearance: the exact path");
}

#[test]
fn corner_cut_ensure_clearance_refines_until_the_path_is_clear() {
    let (_sandbox, s) = solve("corner_cut", &["--set", "penalty.ensure_clearance=0.0"], 0);
    assert_eq!(s["status"], "optimal");
    assert_eq!(f(&s["requirements"]["ensure_clearance"], "threshold"), 0.0);
    assert_eq!(s["clearance_reached"], true);
    let path = f(&s, "path_clearance");
    assert!(path >= 0.0, "path clearance {path}");
    let per = arr(&s, "obstacle_clearance");
    assert!(f(&per[0], "distance") >= 0.0);

    let rounds = arr(&s, "rounds");
    assert!(rounds.len() >= 2 && rounds.len() <= MAX_ROUNDS, "{} rounds", rounds.len());
    for (i, r) in rounds.iter().enumerate() {
        assert_eq!(u(r, "round") as usize, i);
        assert_eq!(r["status"], "optimal");
    }
    let samples: Vec<u64> = rounds.iter().map(|r| u(r, "samples_per_step")).collect();
    assert!(samples.windows(2).all(|w| w[1] > w[0]), "samples_per_step must increase: {samples:?}");
    assert_eq!(samples[0], 1, "round 0 is the configured (seed) formulation");
    assert!(f(&rounds[0], "path_clearance") < 0.0, "the first round is the corner-cutting solve");
    assert_eq!(f(rounds.last().unwrap(), "path_clearance"), path, "the last round is the result");
    let iterations: u64 = rounds.iter().map(|r| u(r, "iterations")).sum();
    assert_eq!(u(&s, "iterations"), iterations, "iterations count every round");
    let starts = arr(&s, "starts");
    assert_eq!(arr(&starts[0], "rounds").len(), rounds.len());
}

#[test]
fn corner_cut_ensure_clearance_then_passes_require_clearance_zero() {
    let sandbox = Sandbox::new();
    let run = sandbox.plan(&[
        "--config",
        &config("corner_cut"),
        "--out",
        "out.csv",
        "--summary",
        "run.json",
        "--set",
        "penalty.ensure_clearance=0.0",
        "--require-clearance",
        "0",
    ]);
    run.expect_code(0).expect_no_panic().expect_stderr_lacks("plan: error").expect_stderr_contains("in 2 rounds");
    let s = sandbox.json("run.json");
    assert!(f(&s, "path_clearance") >= 0.0);
    // Independently (plain sampling in tests/suite/common, not plan's clearance code): the written
    // CSV's path is clear.
    let problem = plan::io::config::load(Path::new(&config("corner_cut")), &[]).unwrap().problem;
    let traj = sandbox.csv("out.csv").plan_trajectory(problem.dt);
    let (states, controls) = states_and_controls(&traj, problem.steps);
    let sampled = plain_sampled_clearance(&states, &controls, problem.dt, &problem.obstacles, 2000);
    assert!(sampled >= 0.0, "sampled clearance {sampled}");
}

// ------------------------------------------------------------------------------------------------
// 2. ensure_clearance that cannot be reached
// ------------------------------------------------------------------------------------------------

#[test]
fn unreachable_ensure_clearance_exits_4_and_lists_every_round() {
    let sandbox = Sandbox::new();
    let cfg = config("corner_cut");
    let args = [
        "--config",
        cfg.as_str(),
        "--out",
        "out.csv",
        "--summary",
        "run.json",
        "--set",
        "start.position=[29,5]",
        "--set",
        "penalty.ensure_clearance=0.0",
    ];
    let run = sandbox.plan(&args);
    let s = sandbox.json("run.json");
    let rounds = arr(&s, "rounds");
    run.expect_code(4)
        .expect_no_panic()
        .expect_stderr_contains("plan: warning:")
        .expect_stderr_contains("start.position [29.0, 5.0] is inside obstacle 0")
        .expect_stderr_contains("plan: error: penalty.ensure_clearance = 0 m not reached")
        .expect_stderr_contains(&format!("after {} round{}:", rounds.len(), if rounds.len() == 1 { "" } else { "s" }));
    assert_eq!(s["converged"], true, "every round converges; the margin is what is missed");
    assert_eq!(s["clearance_reached"], false);
    assert_eq!(f(&s["requirements"]["ensure_clearance"], "threshold"), 0.0);
    assert!(f(&s, "path_clearance") < 0.0);
    assert!(!rounds.is_empty() && rounds.len() <= MAX_ROUNDS, "{} rounds", rounds.len());
    // A start inside the block can never be cleared: refinement stops after the first solve.
    assert_eq!(rounds.len(), 1, "the margin is provably unreachable, so no refinement round is run");
    assert_eq!(arr(&s, "starts")[0]["refinement_stop"]["reason"], "unreachable");
    for (i, r) in rounds.iter().enumerate() {
        assert_eq!(u(r, "round") as usize, i);
        assert!(f(r, "path_clearance") < 0.0, "round {i}");
    }
    let samples: Vec<u64> = rounds.iter().map(|r| u(r, "samples_per_step")).collect();
    assert!(samples.windows(2).all(|w| w[1] >= w[0]), "{samples:?}");
    assert!(*samples.last().unwrap() as usize <= plan::model::problem::MAX_SAMPLES_PER_STEP);
    let inflation: Vec<f64> = rounds.iter().map(|r| f(r, "inflation")).collect();
    assert!(inflation.windows(2).all(|w| w[1] >= w[0]), "{inflation:?}");
    assert_eq!(arr(&arr(&s, "starts")[0], "rounds").len(), rounds.len());
    // The start-inside warning is recorded in the summary too.
    assert!(arr(&s, "warnings").iter().any(|w| w.as_str().unwrap().contains("start.position")), "{s:#}");

    // Not silent: --quiet drops the human summary and warnings, but never this error.
    let mut quiet_args = args;
    quiet_args[3] = "quiet.csv";
    quiet_args[5] = "quiet.json";
    let quiet = sandbox.plan(&[&quiet_args[..], &["-q"]].concat());
    quiet
        .expect_code(4)
        .expect_no_panic()
        .expect_stderr_contains("penalty.ensure_clearance = 0 m not reached")
        .expect_stderr_lacks("plan: warning")
        .expect_stderr_lacks("plan: optimal");
    assert_eq!(sandbox.json("quiet.json")["clearance_reached"], false);
}

/// Without ensure_clearance the same start-inside problem is an ordinary success (exit 0) with a
/// warning: the refinement is what makes it a requirement.
#[test]
fn start_inside_without_ensure_clearance_only_warns() {
    let (_sandbox, s) = solve("corner_cut", &["--set", "start.position=[29,5]"], 0);
    assert_eq!(s["clearance_reached"], Value::Null);
    assert_eq!(arr(&s, "rounds").len(), 1);
    assert!(f(&s, "path_clearance") < 0.0);
}

// ------------------------------------------------------------------------------------------------
// 3. Between-knot penalty samples
// ------------------------------------------------------------------------------------------------

#[test]
fn four_penalty_samples_per_step_improve_corner_cut_path_clearance() {
    let (_a, one) = solve("corner_cut", &["--set", "penalty.samples_per_step=1"], 0);
    let (_b, four) = solve("corner_cut", &["--set", "penalty.samples_per_step=4"], 0);
    let (p1, p4) = (f(&one, "path_clearance"), f(&four, "path_clearance"));
    assert!(p4 > p1, "S = 4 gives {p4}, S = 1 gives {p1}");
    assert!(p4 > 0.0, "with S = 4 the penalty sees the block between knots: {p4}");
    assert_eq!(u(&arr(&four, "rounds")[0], "samples_per_step"), 4);
}

#[test]
fn one_penalty_sample_per_step_is_byte_identical_to_the_default() {
    for name in ["corner_cut", "default"] {
        let (omitted, s0) = solve(name, &[], 0);
        let (explicit, s1) = solve(name, &["--set", "penalty.samples_per_step=1"], 0);
        assert_eq!(omitted.read("out.csv"), explicit.read("out.csv"), "{name}: S = 1 must be the seed formulation");
        assert_eq!(s0["cost"], s1["cost"]);
        assert_eq!(s0["iterations"], s1["iterations"]);
    }
}

// ------------------------------------------------------------------------------------------------
// 4. Multi-start
// ------------------------------------------------------------------------------------------------

#[test]
fn multi_start_on_homotopy_finds_the_cheaper_class() {
    let (sandbox, s) = solve("homotopy", &["--set", "initial_guess.strategy=multi-start"], 0);
    assert_eq!(s["strategy"], "multi-start");
    let starts = arr(&s, "starts");
    assert!(starts.len() >= 2, "{} starts", starts.len());
    // 2 obstacles → the seed guess plus 2^2 detours.
    assert_eq!(starts.len(), 1 + 4);
    for (i, st) in starts.iter().enumerate() {
        let guess = st["guess"].as_str().unwrap_or_else(|| panic!("start {i} has no guess text"));
        assert!(!guess.is_empty());
        assert!(st["status"].is_string(), "start {i}");
        assert!(st["converged"].is_boolean(), "start {i}");
        assert!(f(st, "cost").is_finite(), "start {i}");
        assert!(f(st, "path_clearance").is_finite(), "start {i}");
        assert!(f(&s["timing"]["starts"][i], "solve_seconds") >= 0.0, "start {i}");
        if i > 0 {
            assert!(guess.starts_with("detour: "), "start {i}: {guess}");
        }
    }
    // Each start's iteration count is the one Ipopt printed itself for that solve (--verbose,
    // starts solved in order; measured 25, 12, 13, 21, 25).
    let verbose = sandbox.plan(&[
        "--config",
        &config("homotopy"),
        "--set",
        "initial_guess.strategy=multi-start",
        "--out",
        "v.csv",
        "--verbose",
    ]);
    verbose.expect_code(0);
    let counted: Vec<u64> = starts.iter().map(|st| u(st, "iterations")).collect();
    assert_eq!(ipopt_logged_iterations(&verbose.stderr), counted);
    assert!(starts[0]["guess"].as_str().unwrap().starts_with("bang-bang"));
    let bang_bang = f(&starts[0], "cost");
    assert!((bang_bang - 22.75).abs() < 0.01, "the config documents 22.75 for the bang-bang start, got {bang_bang}");

    let chosen = u(&s, "chosen_start") as usize;
    assert!(chosen < starts.len());
    let best = &starts[chosen];
    assert_eq!(best["converged"], true);
    let cost = f(&s, "cost");
    assert_eq!(cost, f(best, "cost"));
    assert!(cost < 0.7 * bang_bang, "chosen {cost} vs bang-bang {bang_bang}");
    assert!((cost - 13.71).abs() < 0.01, "the config documents 13.71, got {cost}");
    for (i, st) in starts.iter().enumerate() {
        if st["converged"] == true {
            assert!(cost <= f(st, "cost"), "start {i} is cheaper ({}) than the chosen {cost}", st["cost"]);
        }
    }
    assert_eq!(s["iterations"], best["iterations"], "the summary's iterations are the chosen start's");
    assert_eq!(s["path_clearance"], best["path_clearance"]);
    let sum: f64 = arr(&s["timing"], "starts").iter().map(|st| f(st, "solve_seconds")).sum();
    assert!((sum - f(&s["timing"], "solve_seconds")).abs() < 1e-9, "sum of starts {sum} vs {}", s["timing"]);

    // The written trajectory is the chosen one: its cost in the configured problem is `cost`.
    let loaded = plan::io::config::load(Path::new(&config("homotopy")), &[]).unwrap();
    let traj = sandbox.csv("out.csv").plan_trajectory(loaded.problem.dt);
    let j = plan::model::cost::cost_terms(&loaded.problem, traj.stages::<2>()).total();
    assert!((j - cost).abs() < 1e-9 * cost, "CSV cost {j} vs summary {cost}");

    // The human summary names the chosen start.
    let run = sandbox.plan(&[
        "--config",
        &config("homotopy"),
        "--out",
        "h.csv",
        "--set",
        "initial_guess.strategy=multi-start",
    ]);
    run.expect_code(0)
        .expect_no_panic()
        .expect_stderr_contains(&format!("start {} of {} chosen", chosen + 1, starts.len()))
        .expect_stderr_contains(best["guess"].as_str().unwrap());
}

#[test]
fn bang_bang_on_homotopy_lands_in_the_worse_class() {
    let (_sandbox, s) = solve("homotopy", &[], 0);
    assert_eq!(s["strategy"], "bang-bang");
    assert_eq!(arr(&s, "starts").len(), 1);
    assert_eq!(u(&s, "chosen_start"), 0);
    assert!((f(&s, "cost") - 22.75).abs() < 0.01, "{}", s["cost"]);
}

#[test]
fn multi_start_on_default_returns_the_default_result() {
    let (single, s1) = solve("default", &[], 0);
    let (multi, sm) = solve("default", &["--set", "initial_guess.strategy=multi-start"], 0);
    let (a, b) = (single.csv("out.csv"), multi.csv("out.csv"));
    assert!(
        single.read("out.csv") == multi.read("out.csv") || a.max_difference(&b) <= 1e-6,
        "multi-start differs from the default by {}",
        a.max_difference(&b)
    );
    assert_eq!(u(&sm, "chosen_start"), 0, "ties go to the seed guess");
    let starts = arr(&sm, "starts");
    assert_eq!(starts.len(), 1 + 2, "one obstacle: the seed guess and a detour on each side");
    let total = f(&sm["timing"], "solve_seconds");
    assert!(total > 0.0);
    let sum: f64 = arr(&sm["timing"], "starts").iter().map(|st| f(st, "solve_seconds")).sum();
    assert!((sum - total).abs() < 1e-9, "sum of starts {sum} vs solve_seconds {total}");
    // A sanity bound on consistency, not a benchmark: the multi-start solve time is of the order
    // of starts × one solve (either run's single solve is a fair unit).
    let unit = f(&s1["timing"], "solve_seconds").max(f(&sm["timing"]["starts"][0], "solve_seconds"));
    assert!(total <= 10.0 * starts.len() as f64 * unit, "{total} s for {} starts of ~{unit} s", starts.len());
    assert!(f(&sm["timing"], "total_seconds") >= total);
}

// ------------------------------------------------------------------------------------------------
// 5. Warm start
// ------------------------------------------------------------------------------------------------

#[test]
fn warm_start_from_the_solution_converges_faster_to_the_same_trajectory() {
    let sandbox = Sandbox::new();
    let cfg = config("default");
    sandbox
        .plan(&["--config", &cfg, "--out", "cold.csv", "--summary", "cold.json", "-q"])
        .expect_code(0)
        .expect_no_panic();
    sandbox
        .plan(&["--config", &cfg, "--out", "warm.csv", "--summary", "warm.json", "-q", "--init", "cold.csv"])
        .expect_code(0)
        .expect_no_panic();
    let (cold, warm) = (sandbox.json("cold.json"), sandbox.json("warm.json"));
    assert_eq!(warm["status"], "optimal");
    assert_eq!(arr(&warm, "starts")[0]["guess"], "initial_guess.from_csv");
    assert!(
        u(&warm, "iterations") < u(&cold, "iterations"),
        "warm {} vs cold {}",
        warm["iterations"],
        cold["iterations"]
    );
    // At the default tol = 1e-8 both are optimal but Ipopt's stopping point is only ~5e-6 accurate
    // in the controls at the active bound |a_x| = 3 (the cold start stops 8e-7 inside it, the warm
    // start on it), so the two agree to 1e-5 here and to 1e-6 once the solves are tight (below).
    let diff = sandbox.csv("warm.csv").max_difference(&sandbox.csv("cold.csv"));
    assert!(diff < 1e-5, "warm vs cold differ by {diff}");
    assert!((f(&warm, "cost") - f(&cold, "cost")).abs() < 1e-6 * f(&cold, "cost"));
}

#[test]
fn warm_start_reproduces_the_trajectory_within_1e_6_at_a_tight_tolerance() {
    let sandbox = Sandbox::new();
    let cfg = config("default");
    let tol = ["--set", "solver.tol=1e-10"];
    sandbox
        .plan(&[&["--config", cfg.as_str(), "--out", "cold.csv", "--summary", "cold.json", "-q"][..], &tol].concat())
        .expect_code(0)
        .expect_no_panic();
    sandbox
        .plan(
            &[
                &["--config", cfg.as_str(), "--out", "warm.csv", "--summary", "warm.json", "-q", "--init", "cold.csv"]
                    [..],
                &tol,
            ]
            .concat(),
        )
        .expect_code(0)
        .expect_no_panic();
    let (cold, warm) = (sandbox.json("cold.json"), sandbox.json("warm.json"));
    assert!(
        u(&warm, "iterations") < u(&cold, "iterations"),
        "warm {} vs cold {}",
        warm["iterations"],
        cold["iterations"]
    );
    let diff = sandbox.csv("warm.csv").max_difference(&sandbox.csv("cold.csv"));
    assert!(diff <= 1e-6, "warm vs cold differ by {diff}");
}

#[test]
fn from_csv_in_a_config_is_relative_to_the_config_file() {
    let sandbox = Sandbox::new();
    let seed = config("default");
    sandbox.plan(&["--config", &seed, "--out", "cold.csv", "-q"]).expect_code(0).expect_no_panic();
    sandbox
        .plan(&["--config", &seed, "--out", "init.csv", "--summary", "init.json", "-q", "--init", "cold.csv"])
        .expect_code(0)
        .expect_no_panic();

    // cfg/warm.toml names guesses/start.csv, relative to cfg/; the run's working directory is
    // elsewhere (run/), where that relative path does not exist.
    fs::create_dir_all(sandbox.path().join("cfg/guesses")).unwrap();
    fs::create_dir_all(sandbox.path().join("run")).unwrap();
    fs::copy(sandbox.path().join("cold.csv"), sandbox.path().join("cfg/guesses/start.csv")).unwrap();
    let text = fs::read_to_string(&seed).unwrap();
    assert_eq!(text.matches("[initial_guess]\n").count(), 1);
    let text = text.replace("[initial_guess]\n", "[initial_guess]\nfrom_csv = \"guesses/start.csv\"\n");
    fs::write(sandbox.path().join("cfg/warm.toml"), text).unwrap();
    let run = Invocation::new(&["--config", "../cfg/warm.toml", "--out", "warm.csv", "--summary", "warm.json", "-q"])
        .dir(&sandbox.path().join("run"))
        .run();
    run.expect_code(0).expect_no_panic();
    assert_eq!(sandbox.read("run/warm.csv"), sandbox.read("init.csv"), "from_csv and --init give the same result");
    let (warm, init) = (sandbox.json("run/warm.json"), sandbox.json("init.json"));
    assert_eq!(warm["iterations"], init["iterations"]);
    assert_eq!(arr(&warm, "starts")[0]["guess"], "initial_guess.from_csv");
}

#[test]
fn warm_start_from_another_horizon_exits_2_naming_the_key_and_row_count() {
    let sandbox = Sandbox::new();
    let cfg = config("default");
    sandbox
        .plan(&["--config", &cfg, "--out", "n10.csv", "-q", "--set", "horizon.steps=10"])
        .expect_code(0)
        .expect_no_panic();
    let before = sandbox.entries_below();
    let run = sandbox.plan(&["--config", &cfg, "--out", "out.csv", "--summary", "run.json", "--init", "n10.csv"]);
    run.expect_code(2)
        .expect_no_panic()
        .expect_stderr_contains("plan: error:")
        .expect_stderr_contains("initial_guess.from_csv")
        .expect_stderr_contains("11 data rows")
        .expect_stderr_contains("21")
        .expect_stderr_lacks("optimal");
    assert_eq!(sandbox.entries_below(), before, "nothing may be written");

    // The same through the config key.
    fs::create_dir_all(sandbox.path().join("cfg")).unwrap();
    fs::copy(sandbox.path().join("n10.csv"), sandbox.path().join("cfg/n10.csv")).unwrap();
    let text =
        fs::read_to_string(&cfg).unwrap().replace("[initial_guess]\n", "[initial_guess]\nfrom_csv = \"n10.csv\"\n");
    fs::write(sandbox.path().join("cfg/warm.toml"), text).unwrap();
    let before = sandbox.entries_below();
    sandbox
        .plan(&["--config", "cfg/warm.toml", "--out", "out.csv", "--summary", "run.json"])
        .expect_code(2)
        .expect_no_panic()
        .expect_stderr_contains("initial_guess.from_csv")
        .expect_stderr_contains("11 data rows");
    assert_eq!(sandbox.entries_below(), before, "nothing may be written");
}

#[test]
fn warm_start_with_a_wrong_header_exits_2() {
    let sandbox = Sandbox::new();
    let cfg = config("default");
    sandbox.plan(&["--config", &cfg, "--out", "good.csv", "-q"]).expect_code(0).expect_no_panic();
    let text = sandbox.read_string("good.csv");
    assert!(text.starts_with(CSV_HEADER));
    fs::write(sandbox.path().join("bad.csv"), text.replacen("k,t,px,py", "k,t,x,y", 1)).unwrap();
    let before = sandbox.entries_below();
    sandbox
        .plan(&["--config", &cfg, "--out", "out.csv", "--summary", "run.json", "--init", "bad.csv"])
        .expect_code(2)
        .expect_no_panic()
        .expect_stderr_contains("initial_guess.from_csv")
        .expect_stderr_contains("header `k,t,x,y,vx,vy,ax,ay`")
        .expect_stderr_contains(CSV_HEADER);
    assert_eq!(sandbox.entries_below(), before, "nothing may be written");
    // A missing file is exit 2 too.
    sandbox
        .plan(&["--config", &cfg, "--out", "out.csv", "--init", "absent.csv"])
        .expect_code(2)
        .expect_no_panic()
        .expect_stderr_contains("absent.csv");
    assert_eq!(sandbox.entries_below(), before);
}

// ------------------------------------------------------------------------------------------------
// 6. Dense output
// ------------------------------------------------------------------------------------------------

#[test]
fn dense_output_samples_the_exact_motion() {
    let sandbox = Sandbox::new();
    let cfg = config("default");
    sandbox.plan(&["--config", &cfg, "--out", "knots.csv", "-q"]).expect_code(0).expect_no_panic();
    sandbox
        .plan(&["--config", &cfg, "--out", "dense.csv", "--summary", "dense.json", "-q", "--sample-dt", "0.01"])
        .expect_code(0)
        .expect_no_panic();
    let knots = sandbox.csv("knots.csv");
    let dense = sandbox.csv("dense.csv");
    assert_eq!(dense.header.join(","), CSV_HEADER);
    assert_eq!(knots.header.join(","), CSV_HEADER);
    assert_eq!(dense.rows.len(), 501);
    assert_eq!(sandbox.json("dense.json")["trajectory_written"], true);
    let (dt, sample) = (0.25, 0.01);
    let last = dense.rows.len() - 1;
    for (i, row) in dense.optional_rows().iter().enumerate() {
        assert_eq!(row[0], Some(i as f64), "k is the sample index");
        let t = dense.get(i, 1);
        assert!((t - i as f64 * sample).abs() < 1e-12, "row {i}: t = {t}");
    }
    assert_eq!(dense.get(last, 1), 5.0);
    assert_eq!((dense.field(last, 6), dense.field(last, 7)), (None, None), "the last row's ax, ay are empty");
    for i in 0..last {
        assert!(dense.field(i, 6).is_some() && dense.field(i, 7).is_some(), "row {i} lacks a control");
    }

    // Knot times (every 25th row) reproduce the knot CSV.
    for k in 0..=20 {
        let i = 25 * k;
        for c in 1..8 {
            match (dense.field(i, c), knots.field(k, c)) {
                (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-9, "knot {k} column {c}: dense {a} vs knot {b}"),
                (a, b) => assert_eq!(a, b, "knot {k} column {c}"),
            }
        }
    }

    // Between knots: p = p_k + v_k τ + ½ u_k τ², v = v_k + u_k τ, with u_k in force.
    for i in 0..last {
        let k = i / 25;
        let tau = dense.get(i, 1) - k as f64 * dt;
        assert!((-1e-12..dt).contains(&tau), "row {i}: τ = {tau}");
        for axis in 0..2 {
            let (p, v, a) = (knots.get(k, 2 + axis), knots.get(k, 4 + axis), knots.get(k, 6 + axis));
            assert!(
                (dense.get(i, 2 + axis) - (p + v * tau + 0.5 * a * tau * tau)).abs() <= 1e-9,
                "row {i} position {axis}"
            );
            assert!((dense.get(i, 4 + axis) - (v + a * tau)).abs() <= 1e-9, "row {i} velocity {axis}");
            assert_eq!(dense.get(i, 6 + axis), a, "row {i}: the control in force is u_{k}");
        }
    }

    // Velocities are continuous: no jump bigger than |a|max · sample (+ rounding), also across knots.
    let a_max = 3.0;
    for i in 0..last {
        for axis in 0..2 {
            let jump = (dense.get(i + 1, 4 + axis) - dense.get(i, 4 + axis)).abs();
            assert!(jump <= a_max * sample + 1e-9, "velocity jump {jump} between rows {i} and {}", i + 1);
        }
    }
}

#[test]
fn dense_output_with_a_non_positive_interval_exits_2() {
    let sandbox = Sandbox::new();
    let cfg = config("default");
    for value in ["--sample-dt=0", "--sample-dt=-1", "--sample-dt=nan", "--sample-dt=inf"] {
        sandbox
            .plan(&["--config", &cfg, "--out", "out.csv", "--summary", "run.json", value])
            .expect_code(2)
            .expect_no_panic()
            .expect_stderr_contains("--sample-dt")
            .expect_stderr_contains("is not a finite number > 0");
        assert!(sandbox.entries_below().is_empty(), "{value}: {:?}", sandbox.entries_below());
    }
    // With a space, `-1` is not taken as the value; still a usage error.
    for value in ["0", "-1"] {
        sandbox.plan(&["--config", &cfg, "--out", "out.csv", "--sample-dt", value]).expect_code(2).expect_no_panic();
        assert!(sandbox.entries_below().is_empty());
    }
}

// ------------------------------------------------------------------------------------------------
// 7. Plot
// ------------------------------------------------------------------------------------------------

#[test]
fn plot_draws_one_filled_rect_per_obstacle_and_the_legend() {
    let sandbox = Sandbox::new();
    sandbox
        .plan(&["--config", &config("two_obstacles"), "--out", "out.csv", "--plot", "out.svg", "-q"])
        .expect_code(0)
        .expect_no_panic();
    let svg = sandbox.read_string("out.svg");
    let head = svg.trim_start();
    assert!(head.starts_with("<svg") || head.starts_with("<?xml"), "{}", &svg[..svg.len().min(200)]);
    assert!(svg.trim_end().ends_with("</svg>"));
    let fill = plan::io::plot::OBSTACLE_FILL;
    let fill = format!("fill=\"#{:02X}{:02X}{:02X}\"", fill.0, fill.1, fill.2);
    assert_eq!(fill, "fill=\"#E8A27C\"", "plot.rs documents #E8A27C");
    let rects = svg.lines().filter(|l| l.trim_start().starts_with("<rect") && l.contains(&fill)).count();
    assert_eq!(rects, 2, "two_obstacles.toml has 2 obstacles");
    for label in [
        plan::io::plot::LEGEND_PATH,
        plan::io::plot::LEGEND_KNOTS,
        plan::io::plot::LEGEND_START,
        plan::io::plot::LEGEND_GOAL,
        plan::io::plot::LEGEND_OBSTACLE,
        plan::io::plot::LEGEND_CLEARANCE,
        plan::io::plot::LEGEND_AX,
        plan::io::plot::LEGEND_AY,
        "±max_accel",
        "#0",
        "#1",
    ] {
        assert!(svg.contains(label), "the plot lacks `{label}`");
    }
    assert_eq!(svg.matches("<text").count(), svg.matches("</text>").count());

    // One obstacle → one rect; the plot does not change the trajectory.
    sandbox
        .plan(&["--config", &config("default"), "--out", "seed.csv", "--plot", "seed.svg", "-q"])
        .expect_code(0)
        .expect_no_panic();
    let seed = sandbox.read_string("seed.svg");
    assert_eq!(seed.lines().filter(|l| l.trim_start().starts_with("<rect") && l.contains(&fill)).count(), 1);
    sandbox.plan(&["--config", &config("default"), "--out", "plain.csv", "-q"]).expect_code(0).expect_no_panic();
    assert_eq!(sandbox.read("seed.csv"), sandbox.read("plain.csv"));
}

#[test]
fn plot_into_a_missing_directory_exits_2_before_solving() {
    let sandbox = Sandbox::new();
    let run = sandbox.plan(&[
        "--config",
        &config("default"),
        "--out",
        "out.csv",
        "--summary",
        "run.json",
        "--plot",
        "missing/out.svg",
    ]);
    run.expect_code(2)
        .expect_no_panic()
        .expect_stderr_contains("plan: error:")
        .expect_stderr_contains("the plot")
        .expect_stderr_contains("missing")
        .expect_stderr_lacks("optimal after");
    assert!(sandbox.entries_below().is_empty(), "nothing may be created: {:?}", sandbox.entries_below());
}

// ------------------------------------------------------------------------------------------------
// 8. Bad inputs of the trust features
// ------------------------------------------------------------------------------------------------

#[test]
fn bad_trust_keys_exit_2_naming_the_key_and_write_nothing() {
    let cases: [(&str, &str, &str); 7] = [
        ("penalty.samples_per_step=0", "penalty.samples_per_step", "from 1 to 64"),
        ("penalty.samples_per_step=1000", "penalty.samples_per_step", "from 1 to 64"),
        ("initial_guess.strategy=\"random\"", "initial_guess.strategy", "\"random\" is not a strategy"),
        ("penalty.ensure_clearance=-1", "penalty.ensure_clearance", "-1 is out of range"),
        ("goal.tolerance=-0.1", "goal.tolerance", "-0.1 is out of range"),
        ("solver.formulation=\"direct\"", "solver.formulation", "\"direct\" is not a formulation"),
        ("penalty.samples_per_step=1.5", "penalty.samples_per_step", ""),
    ];
    for (set, key, message) in cases {
        let sandbox = Sandbox::new();
        let run = sandbox.plan(&[
            "--config",
            &config("default"),
            "--out",
            "out.csv",
            "--summary",
            "run.json",
            "--plot",
            "out.svg",
            "--set",
            set,
        ]);
        run.expect_code(2)
            .expect_no_panic()
            .expect_stderr_contains("plan: error:")
            .expect_stderr_contains(key)
            .expect_stderr_contains(&format!("--set {set}"))
            .expect_stderr_contains(message)
            .expect_stderr_lacks("optimal after");
        assert_eq!(run.stderr.lines().filter(|l| !l.trim().is_empty()).count(), 1, "one error line{run:?}");
        assert!(sandbox.entries_below().is_empty(), "{set}: {:?}", sandbox.entries_below());
    }
}

#[test]
fn bad_trust_keys_in_a_file_name_the_line() {
    let seed = fs::read_to_string(config("default")).unwrap();
    let cases = [
        ("[penalty]\n", "[penalty]\nsamples_per_step = 0\n", "penalty.samples_per_step"),
        ("[initial_guess]\n", "[initial_guess]\nstrategy = \"random\"\n", "initial_guess.strategy"),
        ("[penalty]\n", "[penalty]\nensure_clearance = -1\n", "penalty.ensure_clearance"),
        ("[solver]\n", "[solver]\nformulation = \"direct\"\n", "solver.formulation"),
    ];
    for (from, to, key) in cases {
        assert_eq!(seed.matches(from).count(), 1, "{from:?}");
        let text = seed.replace(from, to);
        let sandbox = Sandbox::new();
        fs::write(sandbox.path().join("bad.toml"), &text).unwrap();
        let line = text[..text.find(to).unwrap()].matches('\n').count() + 2;
        sandbox
            .plan(&["--config", "bad.toml", "--out", "out.csv", "--summary", "run.json"])
            .expect_code(2)
            .expect_no_panic()
            .expect_stderr_contains(&format!("bad.toml: {key} (line {line}, column"));
        assert_eq!(sandbox.entries_below(), ["bad.toml"], "{key}");
    }
}

// ------------------------------------------------------------------------------------------------
// 9. --require-goal
// ------------------------------------------------------------------------------------------------

#[test]
fn a_goal_out_of_reach_converges_with_a_warning() {
    let sandbox = Sandbox::new();
    let run = sandbox.plan(&[
        "--config",
        &config("default"),
        "--out",
        "out.csv",
        "--summary",
        "run.json",
        "--set",
        "limits.max_accel=0.05",
    ]);
    let s = sandbox.json("run.json");
    assert_eq!(s["status"], "optimal");
    let error = f(&s, "terminal_position_error");
    assert!(error > 0.05, "terminal error {error}");
    assert_eq!(s["goal_reached"], false);
    assert_eq!(f(&s, "goal_tolerance"), 0.05);
    run.expect_code(0)
        .expect_no_panic()
        .expect_stderr_contains("plan: warning: the goal was missed by")
        .expect_stderr_contains(&format!("{error:.6} m"))
        .expect_stderr_contains("goal.tolerance = 0.05 m");
    assert!(sandbox.path().join("out.csv").exists());
    // --quiet silences the warning (it is not an error without --require-goal).
    sandbox
        .plan(&["--config", &config("default"), "--out", "q.csv", "-q", "--set", "limits.max_accel=0.05"])
        .expect_code(0)
        .expect_no_panic()
        .expect_stderr_lacks("warning");
}

/// README: the summary's `warnings` are "the warnings printed on stderr".
#[test]

fn the_goal_missed_warning_is_in_the_summary() {
    let (_sandbox, s) = solve("default", &["--set", "limits.max_accel=0.05"], 0);
    assert!(
        arr(&s, "warnings").iter().any(|w| w.as_str().unwrap().contains("goal was missed")),
        "warnings: {}",
        s["warnings"]
    );
}

#[test]
fn require_goal_exits_4_when_the_goal_is_missed() {
    let sandbox = Sandbox::new();
    let run = sandbox.plan(&[
        "--config",
        &config("default"),
        "--out",
        "out.csv",
        "--summary",
        "run.json",
        "--set",
        "limits.max_accel=0.05",
        "--require-goal",
    ]);
    let s = sandbox.json("run.json");
    run.expect_code(4)
        .expect_no_panic()
        .expect_stderr_contains("plan: error: --require-goal: the goal was missed by")
        .expect_stderr_contains(&format!("{:.6} m", f(&s, "terminal_position_error")))
        .expect_stderr_contains("goal.tolerance = 0.05 m");
    assert_eq!(s["converged"], true);
    assert_eq!(s["goal_reached"], false);
    // Not hidden by --quiet.
    sandbox
        .plan(&[
            "--config",
            &config("default"),
            "--out",
            "q.csv",
            "-q",
            "--set",
            "limits.max_accel=0.05",
            "--require-goal",
        ])
        .expect_code(4)
        .expect_no_panic()
        .expect_stderr_contains("--require-goal");
}

#[test]
fn require_goal_passes_with_a_large_tolerance_and_on_the_seed() {
    let (_a, s) = solve(
        "default",
        &[
            "--set",
            "limits.max_accel=0.05",
            "--set",
            "goal.tolerance=100",
            "--set",
            "goal.velocity_tolerance=100",
            "--require-goal",
        ],
        0,
    );
    assert_eq!(s["goal_reached"], true);
    assert_eq!(f(&s, "goal_tolerance"), 100.0);
    assert!(f(&s, "terminal_position_error") > 0.05);
    let (_b, seed) = solve("default", &["--require-goal"], 0);
    assert_eq!(seed["goal_reached"], true);
    assert!(f(&seed, "terminal_position_error") <= 0.05);
}
