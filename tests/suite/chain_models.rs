//! `model.input = "jerk" | "snap"` (issue 21): the chain of integrators with the named
//! derivative as the control. Through the binary, every check reads the written files with an
//! evaluator written here (the chain's Taylor series per axis, the box's signed distance, the
//! Crazyflie loader's Horner rule), never plan's own functions: the CSV is the exact roll-out,
//! the limits and the workspace hold on the continuous path, the reported clearance is the
//! sampled one (and a certified bound on it), the export is C² (jerk) / C³ (snap) and starts
//! and ends at zero acceleration, dense output, plot, compare and the strategies run, and bad
//! keys exit 2 naming them. Through the library: the NLP's derivatives against finite
//! differences and Ipopt's derivative checker.

use crate::common::harness::{Csv, Sandbox};
use crate::common::scenarios::{CHAIN_LAB, seed_config};
use crate::common::{Rng, assert_ipopt_derivative_checker_passes, chain_problem, check_derivatives};
use plan::model::clearance::Rect;
use plan::model::kinematics::{Input, State};
use plan::transcription::nlp::{MultipleShooting, Nlp};

/// A 2D lab scene: one box beside the straight line, a room, every box limit, an export altitude.
fn lab() -> String {
    format!("{CHAIN_LAB}\n[export]\naltitude = 1.0\n")
}

const BOX: Rect = Rect { min: [2.4, 0.6], max: [3.4, 1.6] };
const ROOM: ([f64; 2], [f64; 2]) = ([-0.5, -0.5], [6.5, 3.4]);

/// n!.
fn factorial(n: usize) -> f64 {
    (1..=n).map(|i| i as f64).product()
}

/// Link r (0 position, 1 velocity, …) of one axis after τ of a step that starts at the chain
/// `x` (position first) under the constant input `u`: Σ_m x_{r+m} τ^m/m! + u τ^(n−r)/(n−r)!.
fn chain_at(x: &[f64], u: f64, r: usize, tau: f64) -> f64 {
    let n = x.len();
    (r..n).map(|m| x[m] * tau.powi((m - r) as i32) / factorial(m - r)).sum::<f64>()
        + u * tau.powi((n - r) as i32) / factorial(n - r)
}

/// The knots of a written trajectory CSV: per row and axis the chain (p, v, a[, j]) and the
/// input (None on the last row), by column name.
struct Knots {
    dt: f64,
    /// states[k][axis] = links, position first.
    states: Vec<[Vec<f64>; 2]>,
    inputs: Vec<[f64; 2]>,
}

fn knots(csv: &Csv, order: usize) -> Knots {
    let names: [&[&str]; 2] = [&["px", "vx", "ax", "jx", "sx"], &["py", "vy", "ay", "jy", "sy"]];
    let number = |name: &str| csv.numbers(name);
    let links: Vec<[Vec<Option<f64>>; 2]> = (0..=order).map(|r| [number(names[0][r]), number(names[1][r])]).collect();
    let n = csv.rows.len() - 1;
    let states = (0..=n)
        .map(|k| std::array::from_fn(|a| (0..order).map(|r| links[r][a][k].expect("a state field")).collect()))
        .collect();
    for input in &links[order] {
        assert!(input[n].is_none(), "the last row has no input");
    }
    let inputs = (0..n).map(|k| std::array::from_fn(|a| links[order][a][k].expect("an input"))).collect();
    let t = csv.numbers("t");
    Knots { dt: t[1].unwrap() - t[0].unwrap(), states, inputs }
}

/// The box's signed distance, written out: outside the Euclidean distance, inside minus the
/// depth to the nearest face.
fn signed_distance(p: [f64; 2], r: &Rect) -> f64 {
    let gap = [(r.min[0] - p[0]).max(p[0] - r.max[0]), (r.min[1] - p[1]).max(p[1] - r.max[1])];
    if gap[0] > 0.0 || gap[1] > 0.0 { gap[0].max(0.0).hypot(gap[1].max(0.0)) } else { gap[0].max(gap[1]) }
}

fn solve(sandbox: &Sandbox, input: &str, extra: &[&str]) -> (Csv, serde_json::Value) {
    // The double integrator has no jerk to bound.
    let text = if input == "acceleration" { lab().replace("max_jerk = 1.5\n", "") } else { lab() };
    let config = sandbox.write("lab.toml", text);
    let set = format!("model.input=\"{input}\"");
    let mut args = vec!["--config", &config, "--set", &set, "--out", "t.csv", "--summary", "s.json", "-q"];
    args.extend_from_slice(extra);
    sandbox.plan(&args).expect_code(0).expect_no_panic();
    (Csv::parse(&sandbox.read("t.csv")), sandbox.json("s.json"))
}

/// The CSV's columns, its states the exact roll-out of its inputs from the start, the chain
/// starting and ending at zero acceleration, and every limit and the room held at 400 points
/// of every step (one of them active, so the check can fail).
#[test]
fn the_csv_is_the_exact_chain_and_the_limits_hold_between_knots() {
    let sandbox = Sandbox::new();
    for (input, order, header) in
        [("jerk", 3, "k,t,px,py,vx,vy,ax,ay,jx,jy"), ("snap", 4, "k,t,px,py,vx,vy,ax,ay,jx,jy,sx,sy")]
    {
        let (csv, summary) = solve(&sandbox, input, &[]);
        assert_eq!(csv.header.join(","), header, "{input}");
        assert_eq!(summary["model_input"], input);
        let knots = knots(&csv, order);
        let (n, dt) = (knots.inputs.len(), knots.dt);
        assert_eq!((n, dt), (30, 0.25));
        for k in 0..n {
            for a in 0..2 {
                for r in 0..order {
                    let want = chain_at(&knots.states[k][a], knots.inputs[k][a], r, dt);
                    let got = knots.states[k + 1][a][r];
                    assert!(
                        (got - want).abs() <= 1e-9 * (1.0 + want.abs()),
                        "{input} x_{} link {r}: {got} vs {want}",
                        k + 1
                    );
                }
            }
        }
        for a in 0..2 {
            assert_eq!(knots.states[0][a][2], 0.0, "{input}: start.acceleration defaults to 0");
            assert!(knots.states[n][a][2].abs() <= 1e-7, "{input}: a_N = {}", knots.states[n][a][2]);
        }
        let (mut fastest, mut hardest, mut sharpest) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..n {
            for i in 0..=400 {
                let tau = dt * i as f64 / 400.0;
                for a in 0..2 {
                    let (x, u) = (&knots.states[k][a], knots.inputs[k][a]);
                    let p = chain_at(x, u, 0, tau);
                    assert!(p >= ROOM.0[a] - 1e-9 && p <= ROOM.1[a] + 1e-9, "{input}: p = {p} leaves the room");
                    fastest = fastest.max(chain_at(x, u, 1, tau).abs());
                    hardest = hardest.max(chain_at(x, u, 2, tau).abs());
                    sharpest = sharpest.max(if order == 3 { u.abs() } else { chain_at(x, u, 3, tau).abs() });
                }
            }
        }
        let held = |reached: f64, limit: f64| reached <= limit * (1.0 + 1e-6);
        assert!(
            held(fastest, 1.6) && held(hardest, 0.9) && held(sharpest, 1.5),
            "{input}: {fastest} {hardest} {sharpest}"
        );
        assert!(fastest > 0.95 * 1.6, "{input}: the velocity limit is active ({fastest})");
        let limits = &summary["limits"];
        for name in ["max_accel", "max_velocity", "max_jerk"] {
            assert_eq!(limits[name]["held"], true, "{input} {name}: {limits}");
        }
        let per_axis = &limits["max_velocity"]["reached_per_axis"];
        let reached = per_axis[0].as_f64().unwrap().max(per_axis[1].as_f64().unwrap());
        assert!((reached - fastest).abs() <= 1e-4, "{input}: the report's {reached} is the sampled maximum {fastest}");
    }
}

/// The summary's path clearance is the minimum of the box's signed distance over the sampled
/// continuous path (to the sampling's resolution) and never above it (a certified bound); the
/// workspace clearance likewise for the room's walls.
#[test]
fn the_clearance_is_the_sampled_minimum_of_the_chain() {
    let sandbox = Sandbox::new();
    for (input, order) in [("jerk", 3), ("snap", 4)] {
        let (csv, summary) = solve(&sandbox, input, &[]);
        let knots = knots(&csv, order);
        let (n, dt) = (knots.inputs.len(), knots.dt);
        let (mut nearest, mut walls) = (f64::INFINITY, f64::INFINITY);
        for k in 0..n {
            for i in 0..=2000 {
                let tau = dt * i as f64 / 2000.0;
                let p: [f64; 2] = std::array::from_fn(|a| chain_at(&knots.states[k][a], knots.inputs[k][a], 0, tau));
                nearest = nearest.min(signed_distance(p, &BOX));
                for (a, x) in p.iter().enumerate() {
                    walls = walls.min(x - ROOM.0[a]).min(ROOM.1[a] - x);
                }
            }
        }
        let reported = summary["path_clearance"].as_f64().unwrap();
        assert!(reported <= nearest + 1e-9, "{input}: {reported} above the sampled {nearest}");
        assert!(nearest - reported <= 1e-3, "{input}: {reported} vs sampled {nearest}");
        assert_eq!(summary["path_clearance_exact"], true);
        let wall = summary["workspace_clearance"].as_f64().unwrap();
        assert!(wall <= walls + 1e-9 && walls - wall <= 1e-3, "{input}: walls {wall} vs sampled {walls}");
    }
}

/// One piece of the 33-column file as crazyflie_py reads it.
struct Piece {
    duration: f64,
    axes: [[f64; 8]; 4],
}

fn pieces(bytes: &[u8]) -> Vec<Piece> {
    let csv = Csv::parse(bytes);
    assert_eq!(csv.header.len(), 33);
    assert_eq!(csv.header[0], "Duration");
    (0..csv.rows.len())
        .map(|r| {
            let row = csv.row(r);
            Piece { duration: row[0], axes: std::array::from_fn(|a| std::array::from_fn(|i| row[1 + 8 * a + i])) }
        })
        .collect()
}

/// The m-th derivative of the polynomial `c` (ascending) at t, by Horner's rule from the highest.
fn derivative_at(c: &[f64; 8], m: usize, t: f64) -> f64 {
    let mut d: Vec<f64> = c.to_vec();
    for _ in 0..m {
        d = (1..d.len()).map(|i| i as f64 * d[i]).collect();
    }
    d.iter().rev().fold(0.0, |x, &a| x * t + a)
}

/// The largest jump of the m-th derivative of x or y at a join of the pieces.
fn largest_jump(pieces: &[Piece], m: usize) -> f64 {
    largest_jump_on(pieces, m, 2)
}

/// The largest jump of the m-th derivative of the first `axes` axes at a join of the pieces.
fn largest_jump_on(pieces: &[Piece], m: usize, axes: usize) -> f64 {
    let mut worst = 0.0f64;
    for w in pieces.windows(2) {
        for a in 0..axes {
            let end = derivative_at(&w[0].axes[a], m, w[0].duration);
            let start = derivative_at(&w[1].axes[a], m, 0.0);
            worst = worst.max((end - start).abs());
        }
    }
    worst
}

/// With jerk input the export is C² (position, velocity and acceleration meet at every join),
/// with snap C³; both start at zero acceleration exactly and end at it to the solver's
/// tolerance, reproduce the CSV's knots and have degree 3 / 4. The acceleration model's export on
/// the same scene jumps in acceleration: the check can fail.
#[test]
fn the_export_is_c2_with_jerk_and_c3_with_snap() {
    let sandbox = Sandbox::new();
    for (input, order) in [("jerk", 3usize), ("snap", 4), ("acceleration", 2)] {
        let (csv, _) = solve(&sandbox, input, &["--export-crazyflie", "cf.csv"]);
        let pieces = pieces(&sandbox.read("cf.csv"));
        let knots = knots(&csv, order);
        let n = knots.inputs.len();
        assert_eq!(pieces.len(), n);
        assert_eq!(
            pieces.iter().fold(0.0, |s, p| s + p.duration),
            n as f64 * knots.dt,
            "{input}: the durations sum to N·dt"
        );
        for (k, piece) in pieces.iter().enumerate() {
            for a in 0..2 {
                assert!(
                    piece.axes[a][order + 1..].iter().all(|&c| c == 0.0),
                    "{input}: piece {k} has degree ≤ {order}"
                );
                for r in 0..order {
                    let (want, got) = (knots.states[k][a][r], derivative_at(&piece.axes[a], r, 0.0));
                    assert!((got - want).abs() <= 1e-12 * (1.0 + want.abs()), "{input} piece {k} axis {a} link {r}");
                }
            }
        }
        let jumps: Vec<f64> = (0..4).map(|m| largest_jump(&pieces, m)).collect();
        assert!(jumps[0] <= 1e-9 && jumps[1] <= 1e-9, "{input}: C¹ {jumps:?}");
        let last = &pieces[n - 1];
        match order {
            2 => assert!(jumps[2] > 0.01, "the double integrator's acceleration steps: {jumps:?}"),
            _ => {
                assert!(jumps[2] <= 1e-9, "{input}: C² {jumps:?}");
                for a in 0..2 {
                    assert_eq!(derivative_at(&pieces[0].axes[a], 2, 0.0), 0.0, "{input}: starts at zero acceleration");
                    let end = derivative_at(&last.axes[a], 2, last.duration);
                    assert!(end.abs() <= 1e-7, "{input}: ends at acceleration {end}");
                }
                if order == 4 {
                    assert!(jumps[3] <= 1e-9, "snap: C³ {jumps:?}");
                } else {
                    assert!(jumps[3] > 1e-3, "jerk input steps in jerk: {jumps:?}");
                }
            }
        }
    }
}

/// A 3D plan (`configs/pillar_3d.toml`) with jerk input: its export is C² on x, y and z, starts
/// at zero acceleration and is collision-free; with snap C³.
#[test]
fn a_3d_jerk_export_is_c2_on_every_axis() {
    let sandbox = Sandbox::new();
    let config = crate::common::scenarios::config("pillar_3d");
    for (input, smooth) in [("jerk", 2), ("snap", 3)] {
        let set = format!("model.input=\"{input}\"");
        sandbox
            .plan(&["--config", &config, "--set", &set, "--export-crazyflie", "cf.csv", "--summary", "s.json", "-q"])
            .expect_code(0);
        let pieces = pieces(&sandbox.read("cf.csv"));
        for m in 0..=smooth {
            let jump = largest_jump_on(&pieces, m, 3);
            assert!(jump <= 1e-9, "{input}: derivative {m} jumps by {jump}");
        }
        for a in 0..3 {
            assert_eq!(derivative_at(&pieces[0].axes[a], 2, 0.0), 0.0, "{input}: axis {a} starts at rest");
        }
        let s = sandbox.json("s.json");
        assert_eq!((s["dimension"].as_u64(), s["collision_free"].as_bool()), (Some(3), Some(true)), "{input}");
    }
}

/// Dense output evaluates the chain between knots (the in-test series from the knot rows), the
/// plot and `--compare` against the run's own CSV succeed, and multi-start, global and
/// ensure_clearance solve a jerk plan that stays clear.
#[test]
fn dense_output_plot_compare_and_the_strategies_work_with_jerk() {
    let sandbox = Sandbox::new();
    let (csv, _) = solve(&sandbox, "jerk", &["--plot", "p.svg"]);
    assert!(sandbox.read_string("p.svg").starts_with("<svg"), "the plot is written");
    let knots = knots(&csv, 3);
    let config = sandbox.file("lab.toml");
    sandbox.plan(&["--config", &config, "--sample-dt", "0.05", "--out", "d.csv", "-q"]).expect_code(0);
    let dense = Csv::parse(&sandbox.read("d.csv"));
    assert_eq!(dense.header.join(","), "k,t,px,py,vx,vy,ax,ay,jx,jy");
    let t = dense.numbers("t");
    let columns = [["px", "vx", "ax"], ["py", "vy", "ay"]];
    for (row, time) in t.iter().enumerate() {
        let time = time.unwrap();
        let k = ((time / knots.dt + 1e-9).floor() as usize).min(knots.inputs.len() - 1);
        let tau = time - k as f64 * knots.dt;
        for (a, names) in columns.iter().enumerate() {
            for (r, name) in names.iter().enumerate() {
                let want = chain_at(&knots.states[k][a], knots.inputs[k][a], r, tau);
                let got = dense.numbers(name)[row].unwrap();
                assert!((got - want).abs() <= 1e-9, "t = {time}: {name} {got} vs {want}");
            }
        }
    }
    sandbox.plan(&["--config", &config, "--out", "again.csv", "--compare", "t.csv", "-q"]).expect_code(0);
    for extra in [
        vec!["--set", "initial_guess.strategy=\"multi-start\""],
        vec!["--set", "initial_guess.strategy=\"global\""],
        vec!["--set", "penalty.ensure_clearance=0.3"],
    ] {
        let mut args = vec!["--config", config.as_str(), "--summary", "g.json", "-q"];
        args.extend_from_slice(&extra);
        sandbox.plan(&args).expect_code(0).expect_no_panic();
        let s = sandbox.json("g.json");
        assert_eq!(s["model_input"], "jerk", "{extra:?}");
        assert_eq!(s["collision_free"], true, "{extra:?}");
        assert_eq!(s["converged"], true, "{extra:?}");
    }
    let s = sandbox.json("g.json");
    assert!(s["path_clearance"].as_f64().unwrap() >= 0.3 - 1e-6, "ensure_clearance reached: {}", s["path_clearance"]);
}

/// Keys the model has no state for, an unknown input, a limit it cannot have, an end state a
/// norm limit cannot keep (at its knot or at a Bézier point it fixes): exit 2 naming the key,
/// before solving.
#[test]
fn bad_model_keys_exit_2_naming_the_key() {
    let sandbox = Sandbox::new();
    let seed = seed_config();
    for (sets, key) in [
        (vec!["model.input=\"crackle\""], "model.input"),
        (vec!["start.acceleration=[1.0, 0.0]"], "start.acceleration"),
        (vec!["goal.acceleration=[0.0, 1.0]"], "goal.acceleration"),
        (vec!["model.input=\"jerk\"", "start.jerk=[1.0, 0.0]"], "start.jerk"),
        (vec!["model.input=\"jerk\"", "goal.jerk=[1.0, 0.0]"], "goal.jerk"),
        (vec!["limits.max_jerk=2.0"], "limits.max_jerk"),
        (vec!["model.input=\"jerk\"", "start.acceleration=[5.0, 0.0]"], "start.acceleration"),
        (vec!["model.input=\"snap\"", "limits.max_jerk=2.0", "start.jerk=[0.0, 3.0]"], "start.jerk"),
        (vec!["model.input=\"jerk\"", "start.acceleration=[1.0]"], "start.acceleration"),
        // A first-step Bézier point the start fixes beyond a limit its knots keep (dt = 0.25):
        // v0 + a0·dt/2 = 1.0125 > max_velocity; |v0 + a0·dt/3| = 1.07 > max_speed; and the last
        // step's a_N − j_N·dt/2 = 3.275 > max_accel, fixed by the goal's pinned links.
        (
            vec![
                "model.input=\"jerk\"",
                "limits.max_velocity=1.0",
                "start.velocity=[0.9, 0.0]",
                "start.acceleration=[0.9, 0.0]",
            ],
            "start.acceleration",
        ),
        (
            vec![
                "model.input=\"snap\"",
                "limits.max_speed=1.0",
                "start.velocity=[0.7, 0.7]",
                "start.acceleration=[1.0, 1.0]",
            ],
            "start.acceleration",
        ),
        (
            vec![
                "model.input=\"snap\"",
                "limits.max_jerk=4.0",
                "goal.acceleration=[2.9, 0.0]",
                "goal.jerk=[-3.0, 0.0]",
            ],
            "goal.jerk",
        ),
        (
            vec!["model.input=\"snap\"", "limits.max_accel_norm=1.0", "goal.acceleration=[0.8, 0.8]"],
            "goal.acceleration",
        ),
        (vec!["model.input=\"jerk\"", "limits.max_jerk=-1.0"], "limits.max_jerk"),
    ] {
        let mut args = vec!["--config".to_string(), seed.clone(), "--out".into(), "t.csv".into()];
        for s in &sets {
            args.extend(["--set".to_string(), s.to_string()]);
        }
        let run = sandbox.plan(&args);
        run.expect_code(2).expect_stderr_contains(key).expect_no_panic();
        assert!(!sandbox.exists("t.csv"), "{sets:?}: nothing written");
    }
    // The same keys where the model has them are accepted.
    sandbox
        .plan(&[
            "--config",
            &seed,
            "--set",
            "model.input=\"snap\"",
            "--set",
            "start.acceleration=[0.5, 0.0]",
            "--set",
            "start.jerk=[0.0, 0.5]",
            "--set",
            "limits.max_jerk=4.0",
            "--set",
            "limits.max_speed=5.0",
            "--set",
            "limits.max_accel_norm=4.0",
            "--check",
        ])
        .expect_code(0);
}

/// ∇J and ∇²J of the jerk and snap NLPs against central differences at seeded random points
/// (with the penalty between knots too), the constraints' constant Jacobian against g(z) − g(0)
/// (they are affine), and Ipopt's second-order derivative checker at the starting point.
#[test]
fn jerk_and_snap_derivatives_match_finite_differences_and_ipopts_checker() {
    let mut rng = Rng(20261225);
    for input in [Input::Jerk, Input::Snap] {
        for samples in [1, 3] {
            let mut p = chain_problem(input, 4);
            p.samples_per_step = samples;
            let nlp = MultipleShooting::new(&p);
            assert_eq!(nlp.variables(), (input.order() + 1) * 2 * 4 + input.order() * 2);
            for trial in 0..3 {
                let z: Vec<f64> = (0..nlp.variables()).map(|_| rng.uniform(-1.0, 1.0)).collect();
                check_derivatives(&nlp, &z, &format!("{input:?} S = {samples} #{trial}"));
                let (m, nnz) = (nlp.constraints(), nlp.jacobian_nonzeros());
                let (mut rows, mut cols, mut values) = (vec![0; nnz], vec![0; nnz], vec![0.0; nnz]);
                nlp.jacobian_structure(&mut rows, &mut cols);
                nlp.jacobian_values(&z, &mut values);
                let (mut g, mut g0) = (vec![0.0; m], vec![0.0; m]);
                nlp.constraint_values(&z, &mut g);
                nlp.constraint_values(&vec![0.0; z.len()], &mut g0);
                let mut jz = vec![0.0; m];
                for e in 0..nnz {
                    jz[rows[e] as usize] += values[e] * z[cols[e] as usize];
                }
                for i in 0..m {
                    assert!((g[i] - g0[i] - jz[i]).abs() < 1e-12, "{input:?} row {i}: {} vs {}", g[i] - g0[i], jz[i]);
                }
            }
        }
        let p = chain_problem(input, 20);
        let nlp = MultipleShooting::new(&p);
        assert_ipopt_derivative_checker_passes(&p, &nlp, &mut nlp.initial_guess());
    }
    // The chain's own start state: (p, v, a[, j]) of the problem's order.
    assert_eq!(State::<2>::from([[1.0, 2.0], [3.0, 4.0]]).with_order(3).as_flattened().len(), 6);
}
