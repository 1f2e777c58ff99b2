//! `solver.formulation = "single-shooting"` with `model.input = "jerk" | "snap"` (issue 21): the
//! controls the only variables, the chain rolled out from the start, the box limits of the
//! state's links (knots and interior Bézier control points) as rows linear in the controls.
//! Through the library: gradient, Hessian and the rows' Jacobian against central differences and
//! Ipopt's derivative checker. Through the binary: the same optimum as multiple shooting (cost and
//! path), and every limit and the room held on the continuous path of the written CSV, evaluated
//! here by the chain's Taylor series (never plan's own functions).

use crate::common::harness::{Csv, Sandbox};
use crate::common::{Rng, assert_ipopt_derivative_checker_passes, derivative_checker_problem};
use plan::model::kinematics::Input;
use plan::model::problem::Problem;
use plan::transcription::nlp::Nlp;
use plan::transcription::single_shooting::SingleShooting;

/// The derivative-checker problem with `input`, a per-axis velocity and jerk limit and a room.
fn chain_problem(input: Input, steps: usize) -> Problem {
    let mut p = derivative_checker_problem();
    p.input = input;
    p.steps = steps;
    p.start = p.start.with_order(input.order());
    p.goal = p.goal.with_order(input.order());
    p.limits.max_velocity = Some([2.0, 1.5]);
    p.limits.max_jerk = Some([4.0, 5.0]);
    p.workspace = Some(plan::model::room::Workspace { min: [-3.0, -3.0], max: [4.0, 4.0] });
    p
}

/// Rows: per limited link (the room's position, v, a, and with snap j) N knot rows per axis and
/// (order − r − 1)·N interior points per axis, then the goal's pinned acceleration (and jerk);
/// the objective's gradient and Hessian and the rows' Jacobian against central differences at
/// seeded random controls (with seeded multipliers: the rows are linear, so the Hessian of the
/// Lagrangian is the objective's); Ipopt's second-order checker at the starting point.
#[test]
fn chain_single_shooting_derivatives_match_finite_differences_and_ipopts_checker() {
    let mut rng = Rng(21_2026);
    for input in [Input::Jerk, Input::Snap] {
        let order = input.order();
        for samples in [1, 3] {
            let mut p = chain_problem(input, 4);
            p.samples_per_step = samples;
            let nlp = SingleShooting::new(&p).unwrap();
            assert_eq!(nlp.variables(), 2 * 4);
            // Links 0 (room), 1 (max_velocity), 2 (max_accel) and with snap 3 (max_jerk).
            let per_step: usize = (0..order.min(4)).filter(|&r| r < order).map(|r| order - r).sum();
            let pinned = 2 * (order - 2);
            assert_eq!(nlp.constraints(), 2 * 4 * per_step + pinned, "{input:?}");
            for trial in 0..3 {
                let u: Vec<f64> = (0..nlp.variables()).map(|_| rng.uniform(-1.0, 1.0)).collect();
                let lambda: Vec<f64> = (0..nlp.constraints()).map(|_| rng.uniform(-3.0, 3.0)).collect();
                let failures = crate::common::lagrangian_derivative_failures(&nlp, &u, 0.7, &lambda);
                assert!(
                    failures.is_empty(),
                    "{input:?} S = {samples} #{trial}: {} mismatch(es), the first:\n{}",
                    failures.len(),
                    failures[..failures.len().min(5)].join("\n")
                );
                crate::common::check_derivatives(&nlp, &u, &format!("{input:?} S = {samples} #{trial}"));
            }
        }
        let p = chain_problem(input, 12);
        let nlp = SingleShooting::new(&p).unwrap();
        assert_ipopt_derivative_checker_passes(&p, &nlp, &mut nlp.initial_guess());
    }
}

/// A 2D lab scene with jerk input, every box limit and a room; the velocity limit is active.
const LAB: &str = r#"
[model]
input = "jerk"

[horizon]
steps = 30
dt = 0.25

[start]
position = [0.0, 0.0]

[goal]
position = [6.0, 3.0]

[limits]
max_accel = 0.9
max_velocity = [1.6, 1.6]
max_jerk = 1.5

[weights]
control = 0.1
smoothness = 0.5
terminal = 600.0
obstacle = 500.0

[[obstacles]]
min = [2.4, 0.6]
max = [3.4, 1.6]

[workspace]
min = [-0.5, -0.5]
max = [6.5, 3.4]
"#;

/// n!.
fn factorial(n: usize) -> f64 {
    (1..=n).map(|i| i as f64).product()
}

/// Per knot and axis the chain (p, v, a[, j]) and per step the input, from the CSV's columns.
fn knots(csv: &Csv, order: usize) -> (Vec<[Vec<f64>; 2]>, Vec<[f64; 2]>) {
    let names: [[&str; 5]; 2] = [["px", "vx", "ax", "jx", "sx"], ["py", "vy", "ay", "jy", "sy"]];
    let column = |name: &str| csv.numbers(name);
    let links: Vec<[Vec<Option<f64>>; 2]> = (0..=order).map(|r| [column(names[0][r]), column(names[1][r])]).collect();
    let n = csv.rows.len() - 1;
    let states =
        (0..=n).map(|k| std::array::from_fn(|a| (0..order).map(|r| links[r][a][k].unwrap()).collect())).collect();
    let inputs = (0..n).map(|k| std::array::from_fn(|a| links[order][a][k].unwrap())).collect();
    (states, inputs)
}

/// Link r of one axis τ into a step from the chain `x` under the input `u` (Taylor series).
fn chain_at(x: &[f64], u: f64, r: usize, tau: f64) -> f64 {
    let n = x.len();
    (r..n).map(|m| x[m] * tau.powi((m - r) as i32) / factorial(m - r)).sum::<f64>()
        + u * tau.powi((n - r) as i32) / factorial(n - r)
}

/// With jerk and with snap input single shooting converges to multiple shooting's optimum (cost
/// to 1e-6, knot positions to 1e-3 m), its CSV is the exact roll-out of its inputs, and on its
/// continuous path (400 points per step) the velocity, acceleration and jerk limits and the room
/// hold, the velocity limit active. A 3D snap plan (`configs/pillar_3d.toml`) likewise agrees.
#[test]
fn chain_single_shooting_matches_multiple_shooting_and_holds_the_limits() {
    let sandbox = Sandbox::new();
    let config = sandbox.write("lab.toml", LAB);
    let dt = 0.25;
    for (input, order) in [("jerk", 3usize), ("snap", 4)] {
        let run = |formulation: &str| {
            let out = format!("{formulation}.csv");
            sandbox
                .plan(&[
                    "--config",
                    &config,
                    "--set",
                    &format!("model.input=\"{input}\""),
                    "--set",
                    &format!("solver.formulation=\"{formulation}\""),
                    "--out",
                    &out,
                    "--summary",
                    "s.json",
                    "-q",
                ])
                .expect_code(0)
                .expect_no_panic();
            (Csv::parse(&sandbox.read(&out)), sandbox.json("s.json"))
        };
        let (multiple, ms) = run("multiple-shooting");
        let (single, ss) = run("single-shooting");
        let (cost_ms, cost_ss) = (ms["cost"].as_f64().unwrap(), ss["cost"].as_f64().unwrap());
        assert!((cost_ss - cost_ms).abs() <= 1e-6 * cost_ms, "{input}: cost {cost_ss} vs {cost_ms}");
        let (states, inputs) = knots(&single, order);
        let (reference, _) = knots(&multiple, order);
        let n = inputs.len();
        for k in 0..=n {
            for a in 0..2 {
                let gap = (states[k][a][0] - reference[k][a][0]).abs();
                assert!(gap <= 1e-3, "{input}: knot {k} axis {a} is {gap} m from multiple shooting's");
            }
        }
        let mut fastest = 0.0f64;
        for k in 0..n {
            for a in 0..2 {
                for r in 0..order {
                    let (want, got) = (chain_at(&states[k][a], inputs[k][a], r, dt), states[k + 1][a][r]);
                    assert!((got - want).abs() <= 1e-9 * (1.0 + want.abs()), "{input}: x_{} link {r}", k + 1);
                }
                for i in 0..=400 {
                    let tau = dt * i as f64 / 400.0;
                    let (x, u) = (&states[k][a], inputs[k][a]);
                    let p = chain_at(x, u, 0, tau);
                    let room = [[-0.5, 6.5], [-0.5, 3.4]][a];
                    assert!(p >= room[0] - 1e-7 && p <= room[1] + 1e-7, "{input}: p = {p} leaves the room");
                    let v = chain_at(x, u, 1, tau).abs();
                    let acc = chain_at(x, u, 2, tau).abs();
                    let jerk = if order == 3 { u.abs() } else { chain_at(x, u, 3, tau).abs() };
                    assert!(v <= 1.6 * (1.0 + 1e-6), "{input}: |v| = {v} at step {k}");
                    assert!(acc <= 0.9 * (1.0 + 1e-6), "{input}: |a| = {acc} at step {k}");
                    assert!(jerk <= 1.5 * (1.0 + 1e-6), "{input}: |j| = {jerk} at step {k}");
                    fastest = fastest.max(v);
                }
            }
        }
        assert!(fastest > 0.95 * 1.6, "{input}: the velocity limit is active ({fastest})");
        assert_eq!(ss["converged"], true);
    }
    // Space, snap (a 12-number state): the same optimum in both formulations.
    let pillar = crate::common::scenarios::config("pillar_3d");
    let costs: Vec<f64> = ["multiple-shooting", "single-shooting"]
        .iter()
        .map(|formulation| {
            sandbox
                .plan(&[
                    "--config",
                    &pillar,
                    "--set",
                    "model.input=\"snap\"",
                    "--set",
                    &format!("solver.formulation=\"{formulation}\""),
                    "--summary",
                    "p.json",
                    "-q",
                ])
                .expect_code(0);
            sandbox.json("p.json")["cost"].as_f64().unwrap()
        })
        .collect();
    assert!((costs[1] - costs[0]).abs() <= 1e-6 * costs[0], "3D snap: {costs:?}");
}
