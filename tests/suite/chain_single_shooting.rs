//! `solver.formulation = "single-shooting"` with `model.input = "jerk" | "snap"` (issue 21): the
//! controls the only variables, the chain rolled out from the start, the box limits of the
//! state's links (knots and interior Bézier control points) as rows linear in the controls.
//! Through the library: gradient, Hessian and the rows' Jacobian against central differences and
//! Ipopt's derivative checker. Through the binary: the same optimum as multiple shooting (cost and
//! path), and every limit and the room held on the continuous path of the written CSV, evaluated
//! here by the chain's Taylor series (never plan's own functions).

use crate::common::harness::{Csv, Sandbox};
use crate::common::scenarios::CHAIN_LAB as LAB;
use crate::common::{Rng, assert_ipopt_derivative_checker_passes, chain_problem};
use plan::model::kinematics::Input;
use plan::transcription::nlp::Nlp;
use plan::transcription::single_shooting::SingleShooting;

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

/// The norm limits on the chain: `limits.max_speed` (N knot rows and 1 (jerk) or 2 (snap)
/// interior points per step) and `limits.max_accel_norm` (N knot rows, and 1 interior point per
/// step with snap), quadratic in the inputs. Their values against the Bézier points written out
/// on the rolled-out knots (b_1 = v + a·dt/2 for jerk's quadratic velocity), Jacobian and Hessian
/// of the Lagrangian against central differences, Ipopt's second-order checker.
#[test]
fn chain_single_shooting_norm_rows_match_finite_differences_and_ipopts_checker() {
    let mut rng = Rng(21_0625);
    for (input, extra) in [(Input::Jerk, 1), (Input::Snap, 3)] {
        let mut p = chain_problem(input, 4);
        // The box rows come first, the goal's pinned acceleration (and jerk) last.
        let pinned = 2 * (input.order() - 2);
        let box_rows = SingleShooting::new(&p).unwrap().constraints() - pinned;
        (p.limits.max_speed, p.limits.max_accel_norm) = (Some(1.25), Some(0.8));
        let nlp = SingleShooting::new(&p).unwrap();
        assert_eq!(nlp.constraints(), box_rows + 2 * 4 + extra * 4 + pinned, "{input:?}");
        for trial in 0..3 {
            let u: Vec<f64> = (0..nlp.variables()).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let lambda: Vec<f64> = (0..nlp.constraints()).map(|_| rng.uniform(-3.0, 3.0)).collect();
            let failures = crate::common::lagrangian_derivative_failures(&nlp, &u, 0.7, &lambda);
            assert!(
                failures.is_empty(),
                "{input:?} #{trial}: {} mismatch(es), the first:\n{}",
                failures.len(),
                failures[..failures.len().min(5)].join("\n")
            );
        }
        if input == Input::Jerk {
            // The rows written out on the knots of an exact roll-out (x_{k+1} from x_k, u_k).
            let u: Vec<f64> = (0..8).map(|i| (0.9 * i as f64).sin()).collect();
            let g = crate::common::nlp_constraints(&nlp, &u);
            let dt = p.dt;
            let mut x: [[f64; 3]; 2] = std::array::from_fn(|a| [p.start[0][a], p.start[1][a], p.start[2][a]]);
            let (mut knots, mut middles) = (Vec::new(), Vec::new());
            for k in 0..4 {
                let b: [f64; 2] = std::array::from_fn(|a| x[a][1] + x[a][2] * dt / 2.0);
                middles.push((b[0] * b[0] + b[1] * b[1]) / (1.25 * 1.25));
                for a in 0..2 {
                    let (pos, v, acc, j) = (x[a][0], x[a][1], x[a][2], u[2 * k + a]);
                    x[a] = [
                        pos + v * dt + acc * dt * dt / 2.0 + j * dt.powi(3) / 6.0,
                        v + acc * dt + j * dt * dt / 2.0,
                        acc + j * dt,
                    ];
                }
                knots.push((
                    (x[0][1].powi(2) + x[1][1].powi(2)) / (1.25 * 1.25),
                    (x[0][2].powi(2) + x[1][2].powi(2)) / 0.64,
                ));
            }
            let speed = &g[box_rows..box_rows + 8];
            let accel = &g[box_rows + 8..box_rows + 12];
            for k in 0..4 {
                assert!((speed[k] - knots[k].0).abs() <= 1e-12, "speed knot {}: {} vs {}", k + 1, speed[k], knots[k].0);
                assert!((speed[4 + k] - middles[k]).abs() <= 1e-12, "speed point of step {k}");
                assert!((accel[k] - knots[k].1).abs() <= 1e-12, "accel knot {}", k + 1);
            }
        }
        let mut p = chain_problem(input, 12);
        (p.limits.max_speed, p.limits.max_accel_norm) = (Some(1.25), Some(0.8));
        let nlp = SingleShooting::new(&p).unwrap();
        assert_ipopt_derivative_checker_passes(&p, &nlp, &mut nlp.initial_guess());
    }
}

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
/// hold, the velocity limit active. The same with `limits.max_speed = 1.4` (and with snap
/// `limits.max_accel_norm = 0.75`) in place of the per-axis velocity limit, both active, their
/// norms held on the path. A 3D snap plan (`configs/pillar_3d.toml`) likewise agrees.
#[test]
fn chain_single_shooting_matches_multiple_shooting_and_holds_the_limits() {
    let sandbox = Sandbox::new();
    let dt = 0.25;
    for (input, order) in [("jerk", 3usize), ("snap", 4)] {
        for norms in [false, true] {
            let text = if !norms {
                LAB.to_string()
            } else if order == 3 {
                LAB.replace("max_velocity = [1.6, 1.6]\n", "max_speed = 1.4\n")
            } else {
                LAB.replace("max_velocity = [1.6, 1.6]\n", "max_speed = 1.4\nmax_accel_norm = 0.75\n")
            };
            let config = sandbox.write("lab.toml", text);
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
            let what = format!("{input}, norms {norms}");
            let (multiple, ms) = run("multiple-shooting");
            let (single, ss) = run("single-shooting");
            let (cost_ms, cost_ss) = (ms["cost"].as_f64().unwrap(), ss["cost"].as_f64().unwrap());
            assert!((cost_ss - cost_ms).abs() <= 1e-6 * cost_ms, "{what}: cost {cost_ss} vs {cost_ms}");
            assert_eq!(ss["converged"], true, "{what}");
            let (states, inputs) = knots(&single, order);
            let (reference, _) = knots(&multiple, order);
            let n = inputs.len();
            for k in 0..=n {
                for a in 0..2 {
                    let gap = (states[k][a][0] - reference[k][a][0]).abs();
                    assert!(gap <= 1e-3, "{what}: knot {k} axis {a} is {gap} m from multiple shooting's");
                }
            }
            let (mut fastest, mut speed, mut accel) = (0.0f64, 0.0f64, 0.0f64);
            for k in 0..n {
                for a in 0..2 {
                    for r in 0..order {
                        let (want, got) = (chain_at(&states[k][a], inputs[k][a], r, dt), states[k + 1][a][r]);
                        assert!((got - want).abs() <= 1e-9 * (1.0 + want.abs()), "{what}: x_{} link {r}", k + 1);
                    }
                }
                for i in 0..=400 {
                    let tau = dt * i as f64 / 400.0;
                    let at = |a: usize, r: usize| chain_at(&states[k][a], inputs[k][a], r, tau);
                    for a in 0..2 {
                        let p = at(a, 0);
                        let room = [[-0.5, 6.5], [-0.5, 3.4]][a];
                        assert!(p >= room[0] - 1e-7 && p <= room[1] + 1e-7, "{what}: p = {p} leaves the room");
                        let jerk = if order == 3 { inputs[k][a].abs() } else { at(a, 3).abs() };
                        assert!(at(a, 2).abs() <= 0.9 * (1.0 + 1e-6), "{what}: |a| = {} at step {k}", at(a, 2));
                        assert!(jerk <= 1.5 * (1.0 + 1e-6), "{what}: |j| = {jerk} at step {k}");
                        fastest = fastest.max(at(a, 1).abs());
                    }
                    speed = speed.max(at(0, 1).hypot(at(1, 1)));
                    accel = accel.max(at(0, 2).hypot(at(1, 2)));
                }
            }
            if norms {
                assert!((0.97 * 1.4..=1.4 + 1e-6).contains(&speed), "{what}: max |v| = {speed}");
                if order == 4 {
                    assert!((0.97 * 0.75..=0.75 + 1e-6).contains(&accel), "{what}: max |a| = {accel}");
                }
            } else {
                assert!(fastest <= 1.6 * (1.0 + 1e-6) && fastest > 0.95 * 1.6, "{what}: max |v_i| = {fastest}");
            }
        }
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
