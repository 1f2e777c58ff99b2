//! The newer features against CasADi references of their own (issue 13): between-knot samples
//! (S = 4), ensure_clearance's refined problems, multi-start's chosen start, single shooting,
//! a non-default α with asymmetric limits and moving endpoints. Every reference was made by
//! `bench/casadi_ref.py` (tests/reference/README.md says how); plan is run through the binary and
//! `--compare`d at a tolerance stated with the max difference measured (plan with Ipopt 3.11.9
//! against CasADi 3.8.2's Ipopt 3.14; the margin covers other Ipopt builds stopping elsewhere
//! within tol), and its cost is checked against the cost CasADi printed.

use crate::common::harness::*;
use crate::common::scenarios::*;

/// What one run compared and cost.
struct Checked {
    summary: serde_json::Value,
}

/// Runs plan on `config` (repository-relative, or a path) with `sets`, `--compare`s against
/// `tests/reference/REFERENCE.csv` at `tol` on every column, and returns the summary. Exit 0 is
/// required: a cell outside `tol` is exit 3.
fn compare(config: &str, sets: &[&str], reference: &str, tol: f64) -> Checked {
    let sandbox = Sandbox::new();
    let (out, summary) = (sandbox.file("traj.csv"), sandbox.file("summary.json"));
    let reference = format!("tests/reference/{reference}.csv");
    let tol = tol.to_string();
    let mut args = vec!["--config", config, "--quiet", "--out", &out, "--summary", &summary];
    args.extend(["--compare", &reference, "--tol", &tol]);
    for set in sets {
        args.extend(["--set", set]);
    }
    Invocation::new(&args).dir(repo()).run().expect_code(0);
    let summary = sandbox.json("summary.json");
    let compare = &summary["compare"];
    assert_eq!(compare["passed"], true, "{reference}: {compare}");
    assert_eq!(compare["failing_cells"], 0, "{reference}: {compare}");
    let rows = compare["reference_rows"].as_u64().unwrap();
    assert_eq!(compare["cells_compared"].as_u64(), Some(6 * rows), "{reference}: every px..ay cell compared");
    Checked { summary }
}

impl Checked {
    fn number(&self, pointer: &str) -> f64 {
        self.summary.pointer(pointer).and_then(serde_json::Value::as_f64).unwrap_or_else(|| panic!("{pointer}"))
    }

    /// `|value at pointer − casadi| ≤ rel·|casadi|`.
    fn cost_agrees(&self, pointer: &str, casadi: f64, rel: f64) {
        let ours = self.number(pointer);
        assert!((ours - casadi).abs() <= rel * casadi.abs(), "{pointer}: plan {ours} vs CasADi {casadi}");
    }
}

/// penalty.samples_per_step = 4 on corner_cut (tests/reference/configs/samples4.toml, solver.tol
/// 1e-10): measured max difference 2.1e-9 (px); at tol 1e-7 an error in the in-between positions
/// p_k + v_k τ + ½u_k τ² or in the weight w_o/S (the seed's corner_cut optimum is 0.7 m away)
/// cannot pass. Cost: plan 10.308018299182967, CasADi 10.30801829918296.
#[test]
fn between_knot_samples_match_the_casadi_reference() {
    let run = compare("tests/reference/configs/samples4.toml", &[], "samples4", 1e-7);
    run.cost_agrees("/cost", 10.30801829918296, 1e-12);
}

/// weights.scale = "per-second" (tests/reference/configs/per_second.toml: the seed's problem as
/// integrals over time, N = 40, S = 2, solver.tol 1e-10), modelled in CasADi as the integrals
/// themselves (w_u·dt·Σ|u|², w_s·dt·Σ|Δu/dt|², w_o·dt/S·ΣP): measured max difference 1.0e-7 (ax
/// at its bound; positions 2.9e-8), tolerance 1e-6; the same config per-step is 0.19 away.
/// Cost: plan 13.248878801770434, CasADi 13.248878784753282 (1.3e-9 relative), to 1e-8.
#[test]
fn per_second_cost_matches_the_casadi_reference() {
    let run = compare("tests/reference/configs/per_second.toml", &[], "per_second", 1e-6);
    run.cost_agrees("/cost", 13.248878784753282, 1e-8);
}

/// α = 4, max_accel = [2.5, 1.5] (both bounds active on both axes), start velocity (1, −0.5),
/// goal velocity (0.5, 1): measured max difference 1.2e-7 (ax; positions 1.5e-8), tolerance
/// 1e-6. Cost: plan 59.579169144776664, CasADi 59.57916913730046 (1.3e-10 relative, tol 1e-8's
/// stop), checked to 1e-9.
#[test]
fn alpha_asymmetric_limits_and_moving_endpoints_match_the_casadi_reference() {
    let run = compare("tests/reference/configs/alpha_asym_velocity.toml", &[], "alpha_asym_velocity", 1e-6);
    run.cost_agrees("/cost", 59.57916913730046, 1e-9);
}

/// Multi-start on homotopy chooses "detour: obstacle 0 right, obstacle 1 right"; CasADi started
/// from a hand-made polyline in that class (tests/reference/inits/homotopy_right_right.csv, not
/// plan's guess) converges to the same optimum: measured max difference 3.6e-8 (px), tolerance
/// 1e-6. Cost: plan 13.708649841626546, CasADi 13.708649820219598 (1.6e-9 relative), to 1e-8.
#[test]
fn multi_start_chosen_optimum_matches_the_casadi_reference() {
    let run = compare(&config("homotopy"), &["initial_guess.strategy=\"multi-start\""], "homotopy_multistart", 1e-6);
    assert_eq!(
        run.summary["starts"][run.number("/chosen_start") as usize]["guess"],
        "detour: obstacle 0 right, obstacle 1 right"
    );
    run.cost_agrees("/cost", 13.708649820219598, 1e-8);
}

/// ensure_clearance = 0 on corner_cut: round 1 solves the refined problem S = 4, no inflation
/// (= samples4.toml) from round 0's result; CasADi on that problem from its own round-0
/// optimum (tests/reference/corner_cut.csv) reaches the same local optimum — another one than
/// from the seed's guess (10.2349 against 10.3080). Measured max difference 1.4e-10 (px),
/// tolerance 1e-8. Round 1's objective: plan 10.234865748614352, CasADi 10.234865748614355.
#[test]
fn ensure_clearance_refined_problem_matches_the_casadi_reference() {
    let run = compare(&config("corner_cut"), &["penalty.ensure_clearance=0.0"], "corner_cut_clearance", 1e-8);
    let last = &run.summary["rounds"][1];
    assert_eq!(run.summary["rounds"].as_array().unwrap().len(), 2, "{}", run.summary["rounds"]);
    assert_eq!(last["samples_per_step"], 4, "the refined problem of samples4.toml");
    assert_eq!(last["inflated"], serde_json::json!([]), "the refined problem of samples4.toml");
    run.cost_agrees("/rounds/1/objective", 10.234865748614355, 1e-12);
}

/// ensure_clearance = 0.7 on corner_cut: round 1 grows the block by 0.7 m and samples 4 times
/// per step (tests/reference/configs/corner_cut_inflated.toml writes that refined problem out);
/// CasADi from its round-0 optimum agrees: measured max difference 5.1e-11 (px), tolerance 1e-8.
/// Round 1's objective: plan 10.46573921980813, CasADi 10.465739219808126.
#[test]
fn ensure_clearance_inflated_problem_matches_the_casadi_reference() {
    let run = compare(&config("corner_cut"), &["penalty.ensure_clearance=0.7"], "corner_cut_inflated", 1e-8);
    assert_eq!(run.summary["rounds"].as_array().unwrap().len(), 2, "{}", run.summary["rounds"]);
    let last = &run.summary["rounds"][1];
    assert_eq!(last["samples_per_step"], 4, "the refined problem of corner_cut_inflated.toml");
    assert_eq!(last["inflated"], serde_json::json!([{"obstacle": 0, "by": 0.7}]), "as corner_cut_inflated.toml");
    run.cost_agrees("/rounds/1/objective", 10.465739219808126, 1e-12);
}

/// solver.formulation = "single-shooting" lands in the CasADi multiple-shooting optimum:
/// other_goal measured max difference 1.5e-9 (py), tolerance 1e-7, cost 4.084480130562156 vs
/// 4.084480130562159; two_obstacles stops further away at tol 1e-8 (single shooting's
/// conditioning; tests/suite/single_shooting.rs), measured 1.3e-5 (ax; positions 6.9e-6), tolerance
/// 1e-4, cost 13.325697743103387 vs 13.325698571690666 (6.2e-8 relative), to 1e-6.
#[test]
fn single_shooting_matches_the_casadi_multiple_shooting_references() {
    let ss = "solver.formulation=\"single-shooting\"";
    let run = compare(&config("other_goal"), &[ss], "other_goal", 1e-7);
    run.cost_agrees("/cost", 4.084480130562159, 1e-12);
    let run = compare(&config("two_obstacles"), &[ss], "two_obstacles", 1e-4);
    run.cost_agrees("/cost", 13.325698571690666, 1e-6);
    // Per-second through single shooting's chain rule: measured 1.4e-7 (ax at its bound).
    let run = compare("tests/reference/configs/per_second.toml", &[ss], "per_second", 1e-6);
    run.cost_agrees("/cost", 13.248878784753282, 1e-8);
}

/// limits.max_speed = 3.5 on the seed (configs/speed_limit.toml; the unlimited optimum peaks at
/// 3.99 m/s, so the limit is active on 6 knots): CasADi writes the limit plainly as
/// |v_k|² ≤ 3.5² (plan scales its rows to |v_k|²/s² ≤ 1). Measured max difference 1.4e-10 (ay),
/// tolerance 1e-6. Cost: plan 16.050798839438084, CasADi 16.05079883938568, to 1e-10.
#[test]
fn the_speed_limit_matches_the_casadi_reference() {
    let run = compare(&config("speed_limit"), &[], "speed_limit", 1e-6);
    run.cost_agrees("/cost", 16.05079883938568, 1e-10);
    assert_eq!(run.summary["limits"]["max_speed"]["held"], true);
    assert!(run.number("/limits/max_speed/reached") >= 3.5 * (1.0 - 1e-7), "the limit is active");
}

/// Every limit at once, each active at the optimum (tests/reference/configs/all_limits.toml:
/// dt = 0.3, |v_x| ≤ 3, |v_y| ≤ 2.5, |v| ≤ 3.2, |a| ≤ 2): measured max difference 9.7e-9 (ax),
/// tolerance 1e-6. Cost: plan 9.912397516907362, CasADi 9.91239751708198, to 1e-9.
#[test]
fn every_limit_at_once_matches_the_casadi_reference() {
    let run = compare("tests/reference/configs/all_limits.toml", &[], "all_limits", 1e-6);
    run.cost_agrees("/cost", 9.91239751708198, 1e-9);
    for name in ["max_velocity", "max_speed", "max_accel_norm"] {
        assert_eq!(run.summary["limits"][name]["held"], true, "{name}");
        assert!(run.number(&format!("/limits/{name}/fraction")) >= 1.0 - 1e-7, "{name} is active");
    }
}

/// Single shooting with the limits as rows on the rolled-out states, against the same CasADi
/// (multiple-shooting) references: all_limits from the bang-bang guess, measured max difference
/// 1.8e-7 (ax), cost 9.912396779683673 (7.4e-8 below CasADi's: Ipopt's 1e-8 relaxation of the
/// velocity rows, which single shooting does not project back); speed_limit with multi-start
/// (from the bang-bang guess single shooting passes the block on its other side, J = 19.59; the
/// "obstacle 0 left" detour is chosen), measured 7.2e-8. Tolerance 1e-6, costs to 1e-6.
#[test]
fn single_shooting_with_limits_matches_the_casadi_references() {
    let run = compare(
        "tests/reference/configs/all_limits.toml",
        &["solver.formulation=\"single-shooting\""],
        "all_limits",
        1e-6,
    );
    run.cost_agrees("/cost", 9.91239751708198, 1e-6);
    let run = compare(
        &config("speed_limit"),
        &["solver.formulation=\"single-shooting\"", "initial_guess.strategy=\"multi-start\""],
        "speed_limit",
        1e-6,
    );
    run.cost_agrees("/cost", 16.05079883938568, 1e-6);
    assert_eq!(run.summary["starts"][run.number("/chosen_start") as usize]["guess"], "detour: obstacle 0 left");
}

/// A free-time tour through two waypoints (issue 22; tests/reference/configs/free_time_tour.toml,
/// solver.tol 1e-10): each segment's interval length a variable, w_T = 1, goal.hard, against
/// `bench/casadi_free_time.py`, CasADi's own model of the same formulation (its h-dependent
/// A(h), B(h) differentiated by CasADi). Measured max difference 2.4e-13 (ay) with the t column
/// (the allocated knot times) on the same grid; at 1e-7 a wrong derivative of the dynamics in h,
/// a misallocated segment or a wrong time weight cannot pass. Cost: plan 11.072856252007792,
/// CasADi 11.07285625200779; duration 9.219674912979674 s vs 9.21967491298049 s.
#[test]
fn a_free_time_tour_matches_the_casadi_reference() {
    let run = compare("tests/reference/configs/free_time_tour.toml", &[], "free_time_tour", 1e-7);
    run.cost_agrees("/cost", 11.07285625200779, 1e-10);
    run.cost_agrees("/duration", 9.21967491298049, 1e-10);
}

/// `model.input = "jerk"` on the seed scene with a jerk bound (tests/reference/configs/
/// jerk_seed.toml) against bench/casadi_jerk.py, an independent CasADi model of the triple
/// integrator (its own ZOH, bounds and lifted guess): measured max difference 1.6e-11 over every
/// column, the jerk included. `--compare` checks k, t, position, velocity and the state's
/// acceleration at 1e-8; the jerk columns are read here. Cost: plan 56.27742276965777, CasADi
/// 56.277422769645604.
#[test]
fn jerk_input_matches_the_casadi_triple_integrator() {
    let sandbox = Sandbox::new();
    let (out, summary) = (sandbox.file("traj.csv"), sandbox.file("summary.json"));
    let args = [
        "--config",
        "tests/reference/configs/jerk_seed.toml",
        "--quiet",
        "--out",
        &out,
        "--summary",
        &summary,
        "--compare",
        "tests/reference/jerk_seed.csv",
        "--tol",
        "1e-8",
    ];
    Invocation::new(&args).dir(repo()).run().expect_code(0);
    let summary = sandbox.json("summary.json");
    assert_eq!(summary["compare"]["passed"], true, "{}", summary["compare"]);
    assert_eq!(summary["compare"]["failing_cells"], 0);
    let cost = summary["cost"].as_f64().unwrap();
    assert!((cost - 56.277422769645604).abs() <= 1e-9 * cost, "plan {cost} vs CasADi 56.277422769645604");
    let ours = crate::common::harness::Csv::parse(&sandbox.read("traj.csv"));
    let theirs =
        crate::common::harness::Csv::parse(&std::fs::read(repo().join("tests/reference/jerk_seed.csv")).unwrap());
    assert_eq!(ours.header, theirs.header);
    for column in ["jx", "jy", "ax", "ay"] {
        for (k, (a, b)) in ours.numbers(column).iter().zip(theirs.numbers(column)).enumerate() {
            match (a, b) {
                (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-8, "{column} at k = {k}: {a} vs {b}"),
                (None, None) => {}
                other => panic!("{column} at k = {k}: {other:?}"),
            }
        }
    }
}
