//! Free time and minimum time (issue 22, points 3 and 4), through the binary: the minimum-time
//! rest-to-rest move against the closed-form bang-coast-bang time of its slowest axis in 2D and
//! 3D; with the duration pinned (min = max) the allocation never costs more than the uniform
//! grid; the CSV's `t` is the real time of each knot and the summary's `duration` and `segments`
//! agree with it; bad bounds refused with exit 2 naming the key and nothing written; and the
//! free-time transcription's derivatives against central differences and Ipopt's checker.

use crate::common::harness::Sandbox;
use crate::common::{Rng, ipopt_derivative_checker, lagrangian_derivative_failures};
use plan::model::free_time::FreeTime;
use plan::model::problem::{CostScale, Problem};
use plan::model::waypoints::Waypoint;
use plan::transcription::nlp::{MultipleShooting, Nlp};

/// The time-optimal rest-to-rest move of distance `d` on one axis under |v| ≤ `v`, |a| ≤ `a`,
/// derived here: accelerate at a to v (if reached), coast, brake at a (bang-coast-bang);
/// without the coast when d < v²/a (bang-bang, 2·√(d/a)).
fn bang_coast_bang(d: f64, v: f64, a: f64) -> f64 {
    let d = d.abs();
    if d >= v * v / a { d / v + v / a } else { 2.0 * (d / a).sqrt() }
}

/// start, goal, max_velocity, max_accel.
type Move = (&'static [f64], &'static [f64], &'static [f64], &'static [f64]);

fn vector(v: &[f64]) -> String {
    format!("{v:?}")
}

/// A minimum-time config: w_T = 1, every other weight 0, goal.hard, from `start` to `goal` at rest.
fn minimum_time_config(start: &[f64], goal: &[f64], v: &[f64], a: &[f64], steps: usize, dt: f64) -> String {
    format!(
        "[horizon]\nsteps = {steps}\ndt = {dt}\nfree_time = true\n[start]\nposition = {}\n[goal]\nposition = {}\nhard = true\n\
         [limits]\nmax_accel = {}\nmax_velocity = {}\n[weights]\ncontrol = 0.0\nsmoothness = 0.0\nterminal = 0.0\n\
         obstacle = 0.0\ntime = 1.0\n",
        vector(start),
        vector(goal),
        vector(a),
        vector(v)
    )
}

fn solve(sandbox: &Sandbox, config: &str) -> (crate::common::harness::Csv, serde_json::Value) {
    let path = sandbox.write("ft.toml", config);
    sandbox.plan(&["--config", &path, "--out", "t.csv", "--summary", "s.json", "-q"]).expect_code(0);
    (sandbox.csv("t.csv"), sandbox.json("s.json"))
}

#[test]
fn minimum_time_is_the_slowest_axis_bang_coast_bang_time_in_2d_and_3d() {
    let sandbox = Sandbox::new();
    // Moves not tuned to any grid: coasting and non-coasting axes, either axis the slowest.
    let moves: [Move; 5] = [
        (&[0.0, 0.0], &[10.0, 4.0], &[3.0, 3.0], &[2.0, 1.0]),
        (&[1.0, -2.0], &[-3.5, 6.0], &[1.5, 2.5], &[3.0, 0.7]),
        (&[0.0, 0.0], &[0.8, -0.3], &[2.0, 2.0], &[1.0, 1.0]),
        (&[0.0, 0.0, 0.0], &[7.0, -3.0, 2.0], &[2.0, 2.5, 1.0], &[1.5, 2.0, 0.8]),
        (&[2.0, 1.0, 0.5], &[-1.0, 4.0, 3.0], &[4.0, 1.2, 3.0], &[2.5, 3.0, 0.6]),
    ];
    for (i, (start, goal, v, a)) in moves.into_iter().enumerate() {
        let oracle = (0..start.len()).map(|c| bang_coast_bang(goal[c] - start[c], v[c], a[c])).fold(0.0, f64::max);
        let steps = 40;
        let (csv, summary) = solve(&sandbox, &minimum_time_config(start, goal, v, a, steps, 0.3));
        let duration = summary["duration"].as_f64().unwrap();
        let h = duration / steps as f64;
        assert!(duration >= oracle - 1e-6, "move {i}: {duration} s is below the closed form {oracle} s");
        // Switching on the grid costs at most about one interval at each of the two switches.
        assert!(duration <= oracle + 2.0 * h, "move {i}: {duration} s vs the closed form {oracle} s (h = {h})");
        assert_eq!(summary["goal_reached"], true, "move {i}");
        for limit in ["max_accel", "max_velocity"] {
            assert_eq!(summary["limits"][limit]["held"], true, "move {i}: {limit}");
        }
        // The CSV's last t is the duration, and every knot's velocity within the limits.
        let t = csv.column("t");
        assert!((csv.get(steps, t) - duration).abs() < 1e-9, "move {i}");
        let axes = &["x", "y", "z"][..start.len()];
        for k in 0..=steps {
            for (c, axis) in axes.iter().enumerate() {
                let vk = csv.get(k, csv.column(&format!("v{axis}")));
                assert!(vk.abs() <= v[c] * (1.0 + 1e-6), "move {i}: v{axis} at knot {k} = {vk}");
            }
        }
    }
}

/// A tour through two waypoints with the per-second weights (so the cost depends on the lengths).
fn tour_config(extra_horizon: &str) -> String {
    format!(
        "[horizon]\nsteps = 30\ndt = 0.2\n{extra_horizon}[start]\nposition = [0.0, 0.0]\n[goal]\nposition = [8.0, 2.0]\n\
         hard = true\n[limits]\nmax_accel = 3.0\n[weights]\ncontrol = 1.0\nsmoothness = 0.1\nterminal = 0.0\n\
         obstacle = 0.0\nscale = \"per-second\"\n[[waypoints]]\nposition = [1.0, 3.0]\nstep = 8\n\
         [[waypoints]]\nposition = [6.0, 3.5]\nstep = 20\n"
    )
}

#[test]
fn with_the_duration_pinned_the_allocation_never_costs_more_than_the_uniform_grid() {
    let sandbox = Sandbox::new();
    let (_, uniform) = solve(&sandbox, &tour_config(""));
    let (csv, free) = solve(&sandbox, &tour_config("free_time = true\nmin_duration = 6.0\nmax_duration = 6.0\n"));
    let (u, f) = (uniform["cost"].as_f64().unwrap(), free["cost"].as_f64().unwrap());
    assert!(f <= u * (1.0 + 1e-9), "allocated {f} vs uniform {u}");
    assert!((free["duration"].as_f64().unwrap() - 6.0).abs() < 1e-7, "{}", free["duration"]);
    // Three segments, each its knots, steps and one interval length; their durations sum to the
    // total, and the CSV's t steps by each segment's interval.
    let segments = free["segments"].as_array().unwrap();
    let knots: Vec<(u64, u64)> =
        segments.iter().map(|s| (s["first"].as_u64().unwrap(), s["last"].as_u64().unwrap())).collect();
    assert_eq!(knots, [(0, 8), (8, 20), (20, 30)]);
    let total: f64 = segments.iter().map(|s| s["duration"].as_f64().unwrap()).sum();
    assert!((total - 6.0).abs() < 1e-7);
    let t = csv.column("t");
    for s in segments {
        let (first, last, h) = (
            s["first"].as_u64().unwrap() as usize,
            s["last"].as_u64().unwrap() as usize,
            s["interval"].as_f64().unwrap(),
        );
        assert_eq!(s["steps"].as_u64().unwrap() as usize, last - first);
        for k in first..last {
            let step = csv.get(k + 1, t) - csv.get(k, t);
            assert!((step - h).abs() < 1e-12, "t_{} − t_{k} = {step}, the segment's interval {h}", k + 1);
        }
    }
    // Not the uniform grid: the lengths moved (the legs are of different lengths).
    let h: Vec<f64> = segments.iter().map(|s| s["interval"].as_f64().unwrap()).collect();
    assert!((h[0] - h[1]).abs() > 1e-3 || (h[1] - h[2]).abs() > 1e-3, "{h:?}");
    // The waypoints are still passed exactly, at their knots' real times.
    for w in free["waypoints"].as_array().unwrap() {
        assert!(w["error"].as_f64().unwrap() < 1e-6);
        let k = w["step"].as_u64().unwrap() as usize;
        assert_eq!(w["time"].as_f64().unwrap(), csv.get(k, t));
    }
    // A fixed-grid summary has none of the free-time fields.
    assert!(uniform.get("duration").is_none() && uniform.get("segments").is_none());
    assert!(uniform["cost_terms"].get("time").is_none());
}

#[test]
fn bad_free_time_settings_exit_2_naming_the_key_and_write_nothing() {
    let sandbox = Sandbox::new();
    let cases = [
        ("free_time = true\nmin_duration = 5.0\nmax_duration = 4.0\n", "", "horizon.min_duration"),
        ("free_time = true\nmin_duration = 7.0\n", "", "horizon.dt"),
        ("free_time = true\nmax_duration = 3.0\n", "", "horizon.dt"),
        ("free_time = true\nmax_duration = -1.0\n", "", "horizon.max_duration"),
        ("free_time = true\n", "[solver]\nformulation = \"single-shooting\"\n", "horizon.free_time"),
        ("max_duration = 9.0\n", "", "horizon.max_duration"),
    ];
    for (horizon, extra, key) in cases {
        let config = format!("{}{extra}", tour_config(horizon));
        let path = sandbox.write("bad.toml", config);
        let run = sandbox.plan(&["--config", &path, "--out", "never.csv", "--summary", "never.json"]);
        run.expect_code(2).expect_stderr_contains(key);
        assert!(!sandbox.exists("never.csv") && !sandbox.exists("never.json"), "{key}");
    }
    let negative = tour_config("free_time = true\n").replace("scale = ", "time = -0.5\nscale = ");
    let path = sandbox.write("bad.toml", negative);
    sandbox.plan(&["--config", &path, "--out", "never.csv"]).expect_code(2).expect_stderr_contains("weights.time");
    assert!(!sandbox.exists("never.csv"));
}

/// A random iterate of `nlp` (the trajectory in [−1, 1], its `segments` lengths in
/// [0.15, 0.45] s) and random multipliers, for the Lagrangian check.
fn random_point(rng: &mut Rng, nlp: &impl Nlp, segments: usize) -> (Vec<f64>, Vec<f64>) {
    let n = nlp.variables();
    let x = (0..n).map(|i| if i + segments < n { rng.uniform(-1.0, 1.0) } else { rng.uniform(0.15, 0.45) }).collect();
    let lambda = (0..nlp.constraints()).map(|_| rng.uniform(-1.0, 1.0)).collect();
    (x, lambda)
}

/// Three segments (two waypoints), in-between samples, the per-second weights and the nonlinear
/// limits: every place the lengths enter the Lagrangian.
fn free_time_problem() -> Problem {
    let mut p = crate::common::derivative_checker_problem();
    p.steps = 7;
    p.dt = 0.3;
    p.samples_per_step = 3;
    p.weights.scale = CostScale::PerSecond;
    p.weights.smoothness = 0.4;
    p.waypoints = vec![
        Waypoint { position: [0.3, 0.2], velocity: None, step: 2 },
        Waypoint { position: [0.6, 0.1], velocity: Some([0.2, -0.1]), step: 5 },
    ];
    p.free_time = Some(FreeTime { weight: 0.7, min_duration: 0.5, max_duration: 4.0 });
    // The nonlinear limits' rows and curvature beside the time's.
    p.limits = plan::model::limits::Limits {
        max_velocity: None,
        max_speed: Some(1.5),
        max_accel_norm: Some(2.5),
        max_jerk: None,
    };
    p
}

#[test]
fn the_free_time_transcription_derivatives_match_finite_differences_and_ipopt_s_checker() {
    let mut rng = Rng(0x22_f7ee);
    let plane = free_time_problem();
    let nlp = MultipleShooting::new(&plane);
    // Three lengths after the trajectory, one duration row after every other row.
    assert_eq!(nlp.variables(), 6 * plane.steps + 4 + 3);
    let mut space = Problem::<3>::at_rest(6, 0.3, [0.0; 3], [1.0, 0.5, 0.25], 2.0);
    space.obstacles = vec![plan::model::aabb::Aabb { min: [-0.1, -0.2, -0.3], max: [0.5, 0.4, 0.3] }];
    space.weights.obstacle = 5.0;
    space.samples_per_step = 2;
    space.waypoints = vec![Waypoint { position: [0.2, 0.1, 0.3], velocity: None, step: 4 }];
    space.free_time = Some(FreeTime { weight: 0.2, min_duration: 0.0, max_duration: f64::INFINITY });
    let nlp3 = MultipleShooting::new(&space);
    for trial in 0..3 {
        let (x, lambda) = random_point(&mut rng, &nlp, 3);
        let failures = lagrangian_derivative_failures(&nlp, &x, 0.7, &lambda);
        assert!(failures.is_empty(), "2D #{trial}: {failures:?}");
        let (x, lambda) = random_point(&mut rng, &nlp3, 2);
        let failures = lagrangian_derivative_failures(&nlp3, &x, 1.3, &lambda);
        assert!(failures.is_empty(), "3D #{trial}: {failures:?}");
    }
    let (mut x, _) = random_point(&mut rng, &nlp, 3);
    if let Err(log) = ipopt_derivative_checker(&plane, &nlp, &mut x) {
        panic!("Ipopt's derivative checker on the free-time NLP:\n{log}");
    }
}

/// `free_time_problem` with model.input = `input`, every box limit (velocity, acceleration, jerk)
/// and a `[workspace]`: the Bézier points' and the workspace's middle points' rows then depend on
/// the lengths too, and so do the norm limits' rows on the interior Bézier points (max_speed
/// with jerk and snap, max_accel_norm with snap; with jerk input max_accel_norm bounds the knots).
fn chain_free_time_problem(input: plan::model::kinematics::Input) -> Problem {
    use plan::model::kinematics::Input;
    let mut p = free_time_problem();
    p.input = input;
    p.start = p.start.with_order(input.order());
    p.goal = p.goal.with_order(input.order());
    p.limits = plan::model::limits::Limits {
        max_velocity: Some([1.2, 0.9]),
        max_speed: if input == Input::Acceleration { None } else { Some(1.4) },
        max_accel_norm: if input == Input::Acceleration { None } else { Some(2.5) },
        max_jerk: if input == Input::Acceleration { None } else { Some([4.0, 5.0]) },
    };
    p.workspace = Some(plan::model::room::Workspace { min: [-0.7, -0.6], max: [0.9, 0.8] });
    p
}

#[test]
fn with_jerk_snap_and_the_workspace_the_h_dependent_rows_have_exact_derivatives() {
    use plan::model::kinematics::Input;
    let mut rng = Rng(0x22_b3e2);
    for input in [Input::Acceleration, Input::Jerk, Input::Snap] {
        let p = chain_free_time_problem(input);
        let nlp = MultipleShooting::new(&p);
        let fixed = Problem { free_time: None, ..p.clone() };
        let grid = MultipleShooting::new(&fixed);
        // Three lengths; the duration row; under free time the workspace also bounds q_0.
        assert_eq!(nlp.variables(), grid.variables() + 3, "{input:?}");
        let extra_rows = if input == Input::Acceleration { 1 + 2 } else { 1 };
        assert_eq!(nlp.constraints(), grid.constraints() + extra_rows, "{input:?}");
        for trial in 0..2 {
            let (x, lambda) = random_point(&mut rng, &nlp, 3);
            let failures = lagrangian_derivative_failures(&nlp, &x, 0.9, &lambda);
            assert!(
                failures.is_empty(),
                "{input:?} #{trial}: {} mismatches, e.g. {:?}",
                failures.len(),
                &failures[..failures.len().min(4)]
            );
        }
        let (mut x, _) = random_point(&mut rng, &nlp, 3);
        if let Err(log) = ipopt_derivative_checker(&p, &nlp, &mut x) {
            panic!("Ipopt's derivative checker on the {input:?} free-time NLP:\n{log}");
        }
    }
}

/// A free-time tour around the seed's obstacle through one waypoint, w_T = 1, with a Crazyflie
/// altitude; `strategy` is the initial_guess strategy.
fn rest_of_plan_config(strategy: &str) -> String {
    format!(
        "[horizon]\nsteps = 24\ndt = 0.25\nfree_time = true\nmax_duration = 12.0\n[start]\nposition = [0.0, 0.0]\n\
         [goal]\nposition = [10.0, 8.0]\nhard = true\n[limits]\nmax_accel = 3.0\nmax_velocity = 2.5\n[weights]\n\
         control = 0.1\nsmoothness = 0.5\nterminal = 0.0\nobstacle = 500.0\ntime = 1.0\n[[obstacles]]\n\
         min = [3.5, 2.5]\nmax = [6.2, 5.5]\n[[waypoints]]\nposition = [2.0, 6.0]\n[penalty]\nensure_clearance = 0.1\n\
         [initial_guess]\nstrategy = \"{strategy}\"\n[export]\naltitude = 1.0\n"
    )
}

/// The exact position at time t of the knot rows of a plan CSV (piecewise-constant
/// acceleration between its own knot times), written out here.
fn position_at(csv: &crate::common::harness::Csv, t: f64) -> [f64; 2] {
    let (tc, n) = (csv.column("t"), csv.rows.len() - 1);
    let k = (0..n).rev().find(|&k| csv.get(k, tc) <= t).unwrap_or(0);
    let tau = t - csv.get(k, tc);
    let g = |name: &str| csv.get(k, csv.column(name));
    [g("px") + g("vx") * tau + 0.5 * g("ax") * tau * tau, g("py") + g("vy") * tau + 0.5 * g("ay") * tau * tau]
}

#[test]
fn multi_start_global_clearance_plot_export_dense_compare_print_config_and_check_work_with_free_time() {
    let sandbox = Sandbox::new();
    for strategy in ["multi-start", "global"] {
        let config = sandbox.write("tour.toml", rest_of_plan_config(strategy));
        let args = [
            "--config",
            &config,
            "--out",
            "t.csv",
            "--summary",
            "s.json",
            "--plot",
            "p.svg",
            "--export-crazyflie",
            "cf.csv",
            "-q",
        ];
        sandbox.plan(&args).expect_code(0);
        let (csv, s) = (sandbox.csv("t.csv"), sandbox.json("s.json"));
        assert!(s["starts"].as_array().unwrap().len() > 1, "{strategy}: several starts");
        assert_eq!(s["clearance_reached"], true, "{strategy}");
        assert!(s["path_clearance"].as_f64().unwrap() >= 0.1 - 1e-9, "{strategy}: {}", s["path_clearance"]);
        assert!(s["waypoints"][0]["error"].as_f64().unwrap() < 1e-6, "{strategy}");
        let duration = s["duration"].as_f64().unwrap();
        assert_eq!(csv.get(24, csv.column("t")), duration, "{strategy}: t_N is the duration");
        // The plot draws the waypoint (a diamond) and the path.
        let svg = sandbox.read_string("p.svg");
        assert!(svg.contains("<path") || svg.contains("<polyline"), "{strategy}: a path is drawn");
        // Crazyflie: one piece per interval lasting the allocated length, summing to the duration
        // exactly in file order, each piece's x polynomial the plan's motion.
        let cf = sandbox.read_string("cf.csv");
        let rows: Vec<Vec<f64>> =
            cf.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
        assert_eq!(rows.len(), 24);
        let tc = csv.column("t");
        let mut sum = 0.0;
        for (k, row) in rows.iter().enumerate() {
            let h = csv.get(k + 1, tc) - csv.get(k, tc);
            assert!((row[0] - h).abs() < 1e-12, "{strategy}: piece {k} lasts {} vs {h}", row[0]);
            sum += row[0];
        }
        assert_eq!(sum, duration, "{strategy}: the durations sum to the duration exactly");
        // Dense output at 50 ms: the exact motion between the plan's own knot times, ending at T.
        sandbox.plan(&["--config", &config, "--out", "d.csv", "--sample-dt", "0.05", "-q"]).expect_code(0);
        let dense = sandbox.csv("d.csv");
        let last = dense.rows.len() - 1;
        assert_eq!(dense.get(last, dense.column("t")), duration);
        for i in (0..last).step_by(7) {
            let t = dense.get(i, dense.column("t"));
            let want = position_at(&csv, t);
            let got = [dense.get(i, dense.column("px")), dense.get(i, dense.column("py"))];
            assert!((got[0] - want[0]).abs() < 1e-9 && (got[1] - want[1]).abs() < 1e-9, "t = {t}: {got:?} {want:?}");
        }
        // --compare against its own CSV passes; --print-config solves the same problem; --check is 0.
        sandbox.plan(&["--config", &config, "--out", "c.csv", "--compare", "t.csv", "-q"]).expect_code(0);
        let printed = sandbox.plan(&["--config", &config, "--print-config"]);
        printed.expect_code(0);
        let text = printed.stdout_string();
        for line in ["free_time = true", "max_duration = 12", "time = 1"] {
            assert!(text.contains(line), "{strategy}: --print-config lacks {line}:\n{text}");
        }
        let again = sandbox.write("printed.toml", text);
        sandbox.plan(&["--config", &again, "--out", "again.csv", "-q"]).expect_code(0);
        assert_eq!(sandbox.read("again.csv"), sandbox.read("t.csv"), "{strategy}: the printed config's plan");
        sandbox.plan(&["--config", &config, "--check", "-q"]).expect_code(0);
    }
}

#[test]
fn a_sweep_over_weights_time_and_the_waypoints_solves_each_point_with_free_time() {
    let sandbox = Sandbox::new();
    sandbox.write("tour.toml", rest_of_plan_config("bang-bang").replace("ensure_clearance = 0.1\n", ""));
    let spec = sandbox.write(
        "sweep.toml",
        "config = \"tour.toml\"\n[grid]\n\"weights.time\" = [0.2, 5.0]\n\
         waypoints = [[{position = [2.0, 6.0]}], [{position = [1.0, 5.0]}, {position = [8.0, 4.0]}]]\n",
    );
    let out = sandbox.file("out");
    sandbox.plan(&["sweep", &spec, "--out-dir", &out, "-q"]).expect_code(0);
    let results = sandbox.csv("out/results.csv");
    assert_eq!(results.rows.len(), 4);
    let mut durations = Vec::new();
    for i in 0..4 {
        let csv = sandbox.csv(&format!("out/{}", results.rows[i][results.column("trajectory")]));
        let t_n = csv.get(24, csv.column("t"));
        // results.csv's duration is the trajectory's last time, and its cost_time w_T·T.
        let duration: f64 = results.rows[i][results.column("duration")].parse().unwrap();
        let w_t: f64 = results.rows[i][results.column("weights.time")].parse().unwrap();
        let cost_time: f64 = results.rows[i][results.column("cost_time")].parse().unwrap();
        assert!((duration - t_n).abs() < 1e-12, "point {i}: duration {duration}, t_N {t_n}");
        assert!((cost_time - w_t * t_n).abs() < 1e-9 * cost_time.max(1.0), "point {i}: cost_time {cost_time}");
        durations.push(t_n);
    }
    // A heavier time weight flies the same tour faster (points 0/1: w_T = 0.2, 2/3: w_T = 5).
    assert!(durations[2] < durations[0] && durations[3] < durations[1], "{durations:?}");
}

/// Link r of one axis τ seconds into a step of the integrator chain whose knot links are `x`
/// (position first) under the constant input `u`: Σ_{m < n−r} x_{r+m} τ^m/m! + u τ^(n−r)/(n−r)!.
fn chain_link(x: &[f64], u: f64, r: usize, tau: f64) -> f64 {
    let (mut sum, mut weight) = (0.0, 1.0);
    for m in 0..x.len() - r {
        sum += x[r + m] * weight;
        weight *= tau / (m + 1) as f64;
    }
    sum + u * weight
}

/// A minimum-time tour (w_T = 1, every other weight 0, goal.hard) through one waypoint with
/// `input` ("jerk" or "snap") and every box limit.
fn chain_tour_config(input: &str, start: &[f64], waypoint: &[f64], goal: &[f64], limits: &str) -> String {
    format!(
        "[model]\ninput = \"{input}\"\n[horizon]\nsteps = 40\ndt = 0.3\nfree_time = true\n[start]\nposition = {}\n\
         [goal]\nposition = {}\nhard = true\n[limits]\n{limits}[weights]\ncontrol = 0.0\nsmoothness = 0.0\n\
         terminal = 0.0\nobstacle = 0.0\ntime = 1.0\n[[waypoints]]\nposition = {}\n",
        vector(start),
        vector(goal),
        vector(waypoint)
    )
}

/// A trajectory CSV's knots per axis: each row's time, its links (position first) per axis and
/// each step's input per axis (the last row has none).
struct ChainKnots {
    times: Vec<f64>,
    links: Vec<Vec<Vec<f64>>>,
    inputs: Vec<Vec<f64>>,
}

fn chain_knots(csv: &crate::common::harness::Csv, axes: &[&str], order: usize) -> ChainKnots {
    let prefix = ["p", "v", "a", "j", "s"];
    let t = csv.column("t");
    let times: Vec<f64> = (0..csv.rows.len()).map(|k| csv.get(k, t)).collect();
    let links = (0..csv.rows.len())
        .map(|k| {
            axes.iter()
                .map(|a| (0..order).map(|r| csv.get(k, csv.column(&format!("{}{a}", prefix[r])))).collect())
                .collect()
        })
        .collect();
    let inputs = (0..csv.rows.len() - 1)
        .map(|k| axes.iter().map(|a| csv.get(k, csv.column(&format!("{}{a}", prefix[order])))).collect())
        .collect();
    ChainKnots { times, links, inputs }
}

/// Jerk input in 2D and snap input in 3D, free time, through the binary: the CSV's knots are the
/// exact roll-out of its inputs over its own (non-uniform) intervals; the velocity, the
/// acceleration and the jerk, evaluated here from those knots at 200 points a step and at every
/// `--sample-dt` row, stay within max_velocity, max_accel and max_jerk (the Bézier rows under
/// free time), and the velocity limit is active; the waypoint is passed within 1e-6 m.
#[test]
fn jerk_and_snap_free_time_plans_hold_every_limit_between_the_knots_and_pass_the_waypoint() {
    let sandbox = Sandbox::new();
    // input, order, start, waypoint, goal, [max_velocity, max_accel, max_jerk].
    type Case = (&'static str, usize, &'static [f64], &'static [f64], &'static [f64], [&'static [f64]; 3]);
    let cases: [Case; 2] = [
        ("jerk", 3, &[0.0, 0.0], &[3.0, 3.0], &[6.0, 2.0], [&[1.5, 1.2], &[1.0, 0.8], &[2.0, 2.5]]),
        (
            "snap",
            4,
            &[0.0, 0.0, 0.0],
            &[2.0, 2.5, 1.5],
            &[5.0, 2.0, 1.0],
            [&[1.5, 1.2, 1.0], &[1.0, 1.0, 0.8], &[2.0; 3]],
        ),
    ];
    for (input, order, start, waypoint, goal, [v, a, j]) in cases {
        let limits = format!("max_velocity = {}\nmax_accel = {}\nmax_jerk = {}\n", vector(v), vector(a), vector(j));
        let path = sandbox.write("chain.toml", chain_tour_config(input, start, waypoint, goal, &limits));
        sandbox.plan(&["--config", &path, "--out", "k.csv", "--summary", "s.json", "-q"]).expect_code(0);
        sandbox.plan(&["--config", &path, "--out", "d.csv", "--sample-dt", "0.01", "-q"]).expect_code(0);
        let (csv, dense, summary) = (sandbox.csv("k.csv"), sandbox.csv("d.csv"), sandbox.json("s.json"));
        assert_eq!(summary["converged"], true, "{input}");
        let axes = &["x", "y", "z"][..start.len()];
        let ChainKnots { times, links, inputs } = chain_knots(&csv, axes, order);
        let n = inputs.len();
        assert!((times[n] - summary["duration"].as_f64().unwrap()).abs() < 1e-9, "{input}");
        let bounds = [v, a, j];
        let mut fastest = 0.0f64;
        // (step, τ) of every check point: 200 a step, then each dense row's time.
        let mut points: Vec<(usize, f64)> = Vec::new();
        for k in 0..n {
            let h = times[k + 1] - times[k];
            assert!(h > 0.0, "{input}: interval {k} is {h}");
            points.extend((0..=200).map(|i| (k, h * i as f64 / 200.0)));
            for c in 0..axes.len() {
                for r in 0..order {
                    let (want, got) = (chain_link(&links[k][c], inputs[k][c], r, h), links[k + 1][c][r]);
                    assert!(
                        (want - got).abs() <= 1e-8 * (1.0 + want.abs()),
                        "{input} x_{} link {r}: {got} vs {want}",
                        k + 1
                    );
                }
            }
        }
        for &(k, tau) in &points {
            for c in 0..axes.len() {
                for (r, bound) in bounds.iter().enumerate().map(|(i, b)| (i + 1, b)) {
                    let value = if r < order { chain_link(&links[k][c], inputs[k][c], r, tau) } else { inputs[k][c] };
                    assert!(
                        value.abs() <= bound[c] * (1.0 + 1e-6),
                        "{input}: link {r} axis {c} = {value} at t = {}",
                        times[k] + tau
                    );
                    if r == 1 {
                        fastest = fastest.max(value.abs() / bound[c]);
                    }
                }
            }
        }
        assert!(fastest > 0.999, "{input}: the velocity limit is active ({fastest})");
        // The dense rows are the same exact motion at their own times.
        let t = dense.column("t");
        for row in 0..dense.rows.len() {
            let time = dense.get(row, t);
            let k = times.partition_point(|&tk| tk <= time).saturating_sub(1).min(n - 1);
            for (c, axis) in axes.iter().enumerate() {
                for (r, link) in ["p", "v", "a"].iter().enumerate() {
                    let want = chain_link(&links[k][c], inputs[k][c], r, time - times[k]);
                    let got = dense.get(row, dense.column(&format!("{link}{axis}")));
                    assert!((want - got).abs() <= 1e-9 * (1.0 + want.abs()), "{input} dense row {row} {link}{axis}");
                    if r > 0 {
                        assert!(
                            got.abs() <= bounds[r - 1][c] * (1.0 + 1e-6),
                            "{input} dense row {row} {link}{axis} = {got}"
                        );
                    }
                }
            }
        }
        let w = &summary["waypoints"][0];
        let step = w["step"].as_u64().unwrap() as usize;
        for c in 0..axes.len() {
            assert!((links[step][c][0] - waypoint[c]).abs() <= 1e-6, "{input}: the waypoint's axis {c} at knot {step}");
        }
        assert_eq!(summary["goal_reached"], true, "{input}");
        for c in 0..axes.len() {
            assert!((links[n][c][0] - goal[c]).abs() <= 1e-6 && links[n][c][1].abs() <= 1e-6, "{input}: goal axis {c}");
        }
    }
}

/// Jerk input, free time, minimum time (w_T = 1, goal.hard) under limits.max_speed through the
/// binary: the speed, evaluated here from the CSV's knots and inputs over each allocated
/// interval at 200 points a step and read from every `--sample-dt` row, stays within max_speed
/// (the norm rows on the velocity's interior Bézier point at each step's h) and reaches 95 % of
/// it (the limit is active, not met by accident).
#[test]
fn a_jerk_free_time_plan_holds_max_speed_between_the_knots() {
    let sandbox = Sandbox::new();
    let (start, waypoint, goal, max_speed) = (&[0.0, 0.0][..], &[3.0, 2.5][..], &[6.0, 1.0][..], 1.3);
    let limits = format!("max_accel = [1.0, 0.8]\nmax_jerk = 2.0\nmax_speed = {max_speed}\n");
    // A first guess of the lengths well below the allocated ones (≈ 0.2 s): rows left at the
    // guess's weights would bound points nearer the knots than the real ones.
    let config = chain_tour_config("jerk", start, waypoint, goal, &limits).replace("dt = 0.3", "dt = 0.05");
    let path = sandbox.write("speed.toml", config);
    sandbox.plan(&["--config", &path, "--out", "k.csv", "--summary", "s.json", "-q"]).expect_code(0);
    sandbox.plan(&["--config", &path, "--out", "d.csv", "--sample-dt", "0.01", "-q"]).expect_code(0);
    let (csv, dense, summary) = (sandbox.csv("k.csv"), sandbox.csv("d.csv"), sandbox.json("s.json"));
    assert_eq!(summary["converged"], true);
    assert_eq!(summary["goal_reached"], true);
    let ChainKnots { times, links, inputs } = chain_knots(&csv, &["x", "y"], 3);
    let n = inputs.len();
    let mut fastest = 0.0f64;
    for k in 0..n {
        let h = times[k + 1] - times[k];
        assert!(h > 0.0, "interval {k} is {h}");
        for i in 0..=200 {
            let tau = h * i as f64 / 200.0;
            let speed = (0..2).map(|c| chain_link(&links[k][c], inputs[k][c], 1, tau).powi(2)).sum::<f64>().sqrt();
            assert!(speed <= max_speed + 1e-6, "|v| = {speed} at t = {}", times[k] + tau);
            fastest = fastest.max(speed);
        }
    }
    assert!(fastest >= 0.95 * max_speed, "max_speed is active: the fastest is {fastest}");
    let (t, vx, vy) = (dense.column("t"), dense.column("vx"), dense.column("vy"));
    assert!(dense.rows.len() > 10 * n, "dense rows");
    let mut dense_fastest = 0.0f64;
    for row in 0..dense.rows.len() {
        let speed = dense.get(row, vx).hypot(dense.get(row, vy));
        assert!(speed <= max_speed + 1e-6, "dense row {row} (t = {}): |v| = {speed}", dense.get(row, t));
        dense_fastest = dense_fastest.max(speed);
    }
    assert!(dense_fastest >= 0.95 * max_speed, "dense: the fastest is {dense_fastest}");
}

/// A free-time tour (per-second control and smoothness, w_T = 1) through two waypoints near the
/// ceiling y = 3.3 of a room: the smooth path bulges above them.
fn room_tour_config(input: &str, dimension: usize, room: bool) -> String {
    let point = |x: f64, y: f64, z: f64| vector(&[x, y, z][..dimension]);
    let mut config = format!(
        "[model]\ninput = \"{input}\"\n[horizon]\nsteps = 30\ndt = 0.2\nfree_time = true\n[start]\nposition = {}\n\
         [goal]\nposition = {}\nhard = true\n[limits]\nmax_accel = 3.0\n{}[weights]\ncontrol = 1.0\nsmoothness = 0.1\n\
         terminal = 0.0\nobstacle = 0.0\ntime = 1.0\nscale = \"per-second\"\n[[waypoints]]\nposition = {}\n\
         [[waypoints]]\nposition = {}\n",
        point(0.0, 0.0, 0.0),
        point(8.0, 0.0, 0.0),
        if input == "acceleration" { "" } else { "max_jerk = 6.0\n" },
        point(1.0, 3.0, 1.0),
        point(6.0, 3.0, 1.0)
    );
    if room {
        config += &format!("[workspace]\nmin = {}\nmax = {}\n", point(-0.5, -0.5, -0.2), point(8.5, 3.3, 1.2));
    }
    config
}

/// `[workspace]` with free time, through the binary, for every model input (and in 3D with
/// jerk): without the room the tour's exact path rises above its ceiling (so the check below can
/// fail); with it the path evaluated here from the CSV's knots at 200 points of each allocated
/// step, and every `--sample-dt` row, stays inside (the middle points p_k + v_k·h/2, and the
/// Bézier points of the chains, at the allocated lengths), the summary says inside and the
/// waypoints are passed.
#[test]
fn a_free_time_plan_in_a_room_stays_inside_on_the_exact_path() {
    let sandbox = Sandbox::new();
    let (lo, hi) = ([-0.5, -0.5, -0.2], [8.5, 3.3, 1.2]);
    for (input, order, dimension) in [("acceleration", 2, 2), ("jerk", 3, 2), ("snap", 4, 2), ("jerk", 3, 3)] {
        let axes = &["x", "y", "z"][..dimension];
        // The highest point of the exact path from the knots, and whether it stays in the room.
        let check = |csv: &crate::common::harness::Csv| -> (f64, bool) {
            let ChainKnots { times, links, inputs } = chain_knots(csv, axes, order);
            let (mut top, mut inside) = (f64::NEG_INFINITY, true);
            for k in 0..inputs.len() {
                let h = times[k + 1] - times[k];
                for i in 0..=200 {
                    for c in 0..dimension {
                        let p = chain_link(&links[k][c], inputs[k][c], 0, h * i as f64 / 200.0);
                        inside &= p >= lo[c] - 1e-7 && p <= hi[c] + 1e-7;
                        if c == 1 {
                            top = top.max(p);
                        }
                    }
                }
            }
            (top, inside)
        };
        let free = sandbox.write("free.toml", room_tour_config(input, dimension, false));
        sandbox.plan(&["--config", &free, "--out", "free.csv", "-q"]).expect_code(0);
        let (top, inside) = check(&sandbox.csv("free.csv"));
        assert!(!inside && top > hi[1] + 0.2, "{input} {dimension}D: without the room the tour rises to {top}");
        let room = sandbox.write("room.toml", room_tour_config(input, dimension, true));
        sandbox.plan(&["--config", &room, "--out", "room.csv", "--summary", "s.json", "-q"]).expect_code(0);
        sandbox.plan(&["--config", &room, "--out", "dense.csv", "--sample-dt", "0.005", "-q"]).expect_code(0);
        let (csv, summary, dense) = (sandbox.csv("room.csv"), sandbox.json("s.json"), sandbox.csv("dense.csv"));
        let (top, inside) = check(&csv);
        assert!(inside, "{input} {dimension}D: the exact path leaves the room (highest y {top})");
        assert!(top > hi[1] - 0.05, "{input} {dimension}D: the ceiling is active ({top})");
        for row in 0..dense.rows.len() {
            for (c, axis) in axes.iter().enumerate() {
                let p = dense.get(row, dense.column(&format!("p{axis}")));
                assert!(p >= lo[c] - 1e-7 && p <= hi[c] + 1e-7, "{input} {dimension}D: dense row {row} p{axis} = {p}");
            }
        }
        assert_eq!(summary["converged"], true, "{input} {dimension}D");
        assert_eq!(summary["workspace"]["inside"], true, "{input} {dimension}D");
        assert!(summary["workspace_clearance"].as_f64().unwrap() >= -1e-7, "{input} {dimension}D");
        for w in summary["waypoints"].as_array().unwrap() {
            assert!(w["error"].as_f64().unwrap() < 1e-6, "{input} {dimension}D: {w}");
        }
    }
}

/// The time-optimal rest-to-rest move of distance `d` on one axis under |v| ≤ `v`, |a| ≤ `a`,
/// |j| ≤ `j` when the velocity limit is reached, derived here: the acceleration to v takes
/// T_a = v/a + a/j when v·j ≥ a² (jerk up to a, hold, jerk down) else 2·√(v/j) (the
/// acceleration peaks at √(v·j) < a); its velocity curve is point-symmetric about (T_a/2, v/2),
/// so it covers v·T_a/2, as does the braking; the rest is coasting at v, so
/// T = 2·T_a + (d − v·T_a)/v = d/v + T_a, valid when d ≥ v·T_a. None when d < v·T_a (the
/// velocity limit is not reached and this formula does not apply).
fn jerk_limited_cruise_time(d: f64, v: f64, a: f64, j: f64) -> Option<f64> {
    let d = d.abs();
    let to_v = if v * j >= a * a { v / a + a / j } else { 2.0 * (v / j).sqrt() };
    (d >= v * to_v).then(|| d / v + to_v)
}

/// Minimum time with jerk input (w_T only, goal.hard) on rest-to-rest moves in 2D and 3D whose
/// every axis reaches its velocity limit, against the slowest axis's closed-form jerk-limited
/// time (the problem ruckig solves exactly, bench/min_time.py): never below it (that would break
/// a limit), and within 1 % above it at N = 40 (the grid and the conservative control points;
/// BENCHMARKS.md (xix) measures 0.01-0.26 % there against ruckig).
#[test]
fn jerk_minimum_time_is_the_slowest_axis_jerk_limited_time_in_2d_and_3d() {
    let sandbox = Sandbox::new();
    // start, goal, max_velocity, max_accel, max_jerk: the acceleration limit reached (v·j ≥ a²)
    // or not on some axis, either axis the slowest.
    type JerkMove = (&'static [f64], &'static [f64], &'static [f64], &'static [f64], &'static [f64]);
    let moves: [JerkMove; 4] = [
        (&[0.0, 0.0], &[6.0, -4.0], &[1.5, 1.2], &[1.0, 0.8], &[2.0, 2.5]),
        (&[0.0, 0.0], &[-5.0, 3.0], &[1.0, 1.2], &[2.0, 1.0], &[1.5, 3.0]),
        (&[0.0, 0.0, 0.0], &[7.0, -3.0, 2.0], &[2.0, 1.0, 0.8], &[1.5, 1.0, 1.0], &[3.0, 2.0, 1.0]),
        (&[1.0, 2.0, 0.5], &[-5.5, 6.0, 3.5], &[1.5, 0.9, 1.0], &[1.0, 1.2, 0.7], &[0.6, 2.0, 2.0]),
    ];
    for (i, (start, goal, v, a, j)) in moves.into_iter().enumerate() {
        let oracle = (0..start.len())
            .map(|c| jerk_limited_cruise_time(goal[c] - start[c], v[c], a[c], j[c]).expect("every axis cruises"))
            .fold(0.0, f64::max);
        let steps = 40;
        let config = minimum_time_config(start, goal, v, a, steps, 1.5 * oracle / steps as f64)
            .replace("[horizon]\n", "[model]\ninput = \"jerk\"\n[horizon]\n")
            .replace("[weights]", &format!("max_jerk = {}\n[weights]", vector(j)));
        let (csv, summary) = solve(&sandbox, &config);
        let duration = summary["duration"].as_f64().unwrap();
        assert!(duration >= oracle * (1.0 - 1e-6), "move {i}: {duration} s is below the closed form {oracle} s");
        assert!(duration <= oracle * 1.01, "move {i}: {duration} s vs the closed form {oracle} s");
        assert_eq!(summary["goal_reached"], true, "move {i}");
        for limit in ["max_accel", "max_velocity", "max_jerk"] {
            assert_eq!(summary["limits"][limit]["held"], true, "move {i}: {limit}");
        }
        let t = csv.column("t");
        assert!((csv.get(steps, t) - duration).abs() < 1e-9, "move {i}");
    }
}

/// `--init` from a free-time plan's CSV (its t non-uniform), through the binary, in 2D (the
/// acceleration model, three segments) and 3D (jerk input, whose CSV has more columns): with
/// `solver.max_iter = 0` the written trajectory is the starting point, whose t column is the
/// CSV's (the intervals' first guess: each segment's own length), where the cold start's is
/// k·dt (the negative control); solved from it, the plan has the cold solve's optimum. On the
/// fixed grid the same file is refused naming --init, and with free time a t that goes back.
#[test]
fn init_from_a_free_time_csv_is_the_first_guess_of_the_trajectory_and_of_the_intervals() {
    let sandbox = Sandbox::new();
    let tour = tour_config("free_time = true\nmin_duration = 6.0\nmax_duration = 6.0\n");
    let configs = [("tour", tour.clone(), 2), ("room", room_tour_config("jerk", 3, true), 3)];
    for (name, config, dimension) in configs {
        let path = sandbox.write(&format!("{name}.toml"), &config);
        sandbox.plan(&["--config", &path, "--out", "cold.csv", "--summary", "cold.json", "-q"]).expect_code(0);
        let (cold, cold_summary) = (sandbox.csv("cold.csv"), sandbox.json("cold.json"));
        let t = cold.column("t");
        let steps: Vec<f64> = (1..cold.rows.len()).map(|k| cold.get(k, t) - cold.get(k - 1, t)).collect();
        let spread = steps.iter().fold(0.0f64, |m, &h| m.max(h)) - steps.iter().fold(f64::INFINITY, |m, &h| m.min(h));
        assert!(spread > 1e-3, "{name}: the free-time CSV steps unevenly ({spread})");
        // The starting point itself (no iteration), written with --write-failed.
        let start = |init: bool| {
            let mut args = vec!["--config", path.as_str(), "--set", "solver.max_iter=0", "--write-failed", "-q"];
            args.extend(["--out", "start.csv"]);
            if init {
                args.extend(["--init", "cold.csv"]);
            }
            sandbox.plan(&args).expect_code(1);
            sandbox.csv("start.csv")
        };
        let warm = start(true);
        let axes = &["x", "y", "z"][..dimension];
        for k in 0..cold.rows.len() {
            let (want, got) = (cold.get(k, t), warm.get(k, t));
            assert!((want - got).abs() <= 1e-9 * (1.0 + want), "{name}: t_{k} = {got}, the CSV's {want}");
            // Ipopt pushes a start on a bound (a knot on the room's ceiling) inside by up to
            // 1 % of the bound: the positions are the CSV's to that.
            for axis in axes {
                let c = cold.column(&format!("p{axis}"));
                let (want, got) = (cold.get(k, c), warm.get(k, c));
                assert!(
                    (want - got).abs() <= 0.01 * (1.0 + want.abs()),
                    "{name}: p{axis}_{k} = {got}, the CSV's {want}"
                );
            }
        }
        let seed = start(false);
        let off = (0..cold.rows.len()).map(|k| (seed.get(k, t) - cold.get(k, t)).abs()).fold(0.0, f64::max);
        assert!(off > 0.05, "{name}: the cold start's t is the grid's, not the plan's ({off})");
        // Solved from it: the same optimum.
        sandbox
            .plan(&["--config", &path, "--init", "cold.csv", "--out", "w.csv", "--summary", "w.json", "-q"])
            .expect_code(0);
        let summary = sandbox.json("w.json");
        let (a, b) = (cold_summary["duration"].as_f64().unwrap(), summary["duration"].as_f64().unwrap());
        assert!((a - b).abs() <= 1e-6 * a, "{name}: duration {b} from the CSV, {a} cold");
        let (a, b) = (cold_summary["cost"].as_f64().unwrap(), summary["cost"].as_f64().unwrap());
        assert!((a - b).abs() <= 1e-6 * a.abs().max(1.0), "{name}: cost {b} from the CSV, {a} cold");
    }
    // The fixed grid reads t = k·dt only; free time only a t that moves forwards.
    let fixed = sandbox.write("fixed.toml", tour_config(""));
    sandbox.plan(&["--config", "tour.toml", "--out", "cold.csv", "-q"]).expect_code(0);
    let run = sandbox.plan(&["--config", &fixed, "--init", "cold.csv", "--out", "never.csv"]);
    run.expect_code(2)
        .expect_stderr_contains("initial_guess.from_csv (from --init cold.csv)")
        .expect_stderr_contains("line 3");
    let text = String::from_utf8(sandbox.read("cold.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut fields: Vec<String> = lines[4].split(',').map(String::from).collect();
    fields[1] = "0.01".into();
    lines[4] = fields.join(",");
    sandbox.write("back.csv", lines.join("\n") + "\n");
    let run = sandbox.plan(&["--config", "tour.toml", "--init", "back.csv", "--out", "never.csv"]);
    run.expect_code(2).expect_stderr_contains("line 5").expect_stderr_contains("only forwards");
    assert!(!sandbox.exists("never.csv"));
}

/// The summary's limits of a free-time jerk plan with `limits.max_accel_norm` (allowed: a jerk
/// chain's acceleration is linear on each step, so its norm is largest at a knot, whatever the
/// step's length), checked against the CSV: the reported norm is the largest knot norm |a_k| and
/// its time that knot's t, every norm on the path (200 points a step, evaluated here) is within
/// the limit, which is active, and each per-axis maximum is the sampled one.
#[test]
fn a_free_time_jerk_plan_s_summary_limits_are_the_csv_s_maxima_with_max_accel_norm() {
    let sandbox = Sandbox::new();
    let limits = "max_velocity = [1.5, 1.2]\nmax_accel = [1.0, 0.8]\nmax_jerk = [2.0, 2.5]\nmax_accel_norm = 0.9\n";
    let path = sandbox.write("norm.toml", chain_tour_config("jerk", &[0.0, 0.0], &[3.0, 3.0], &[6.0, 2.0], limits));
    sandbox.plan(&["--config", &path, "--out", "k.csv", "--summary", "s.json", "-q"]).expect_code(0);
    let (csv, summary) = (sandbox.csv("k.csv"), sandbox.json("s.json"));
    let ChainKnots { times, links, inputs } = chain_knots(&csv, &["x", "y"], 3);
    let norm = |a: [f64; 2]| a[0].hypot(a[1]);
    let (mut largest, mut at) = (0.0f64, 0.0);
    for (k, x) in links.iter().enumerate() {
        let n = norm([x[0][2], x[1][2]]);
        if n > largest {
            (largest, at) = (n, times[k]);
        }
    }
    let report = &summary["limits"]["max_accel_norm"];
    assert!((report["reached"].as_f64().unwrap() - largest).abs() <= 1e-12, "{report} vs the knots' {largest}");
    assert!((report["time"].as_f64().unwrap() - at).abs() <= 1e-12, "{report}: the largest knot is at t = {at}");
    assert!(largest > 0.9 * (1.0 - 1e-4) && largest <= 0.9 * (1.0 + 1e-6), "active and held: {largest}");
    assert_eq!(report["held"], true);
    let mut per_axis = [0.0f64; 2];
    for k in 0..inputs.len() {
        let h = times[k + 1] - times[k];
        for i in 0..=200 {
            let a: [f64; 2] = std::array::from_fn(|c| chain_link(&links[k][c], inputs[k][c], 2, h * i as f64 / 200.0));
            assert!(norm(a) <= 0.9 * (1.0 + 1e-6), "|a| = {} inside step {k}", norm(a));
            (0..2).for_each(|c| per_axis[c] = per_axis[c].max(a[c].abs()));
        }
    }
    let reached = &summary["limits"]["max_accel"]["reached_per_axis"];
    for c in 0..2 {
        let r = reached[c].as_f64().unwrap();
        assert!((r - per_axis[c]).abs() <= 1e-9, "max_accel axis {c}: reported {r}, sampled {}", per_axis[c]);
    }
}

/// A start whose first step's velocity control point v0 + a0·dt/2 lies beyond max_velocity at
/// `horizon.dt` (1.5 + 0.5·0.25 = 1.625 > 1.6) is refused on the fixed grid, which has no such
/// trajectory; under free time the first step may be shorter (the point tends to v0 as h → 0),
/// so the config runs and the limit holds. The continuous motion is feasible: braking the
/// acceleration at the jerk limit peaks at v0 + a0²/(2j) = 1.583 m/s.
#[test]
fn a_start_fixing_a_control_point_beyond_a_limit_at_dt_is_refused_on_the_grid_and_runs_with_free_time() {
    let sandbox = Sandbox::new();
    let scene = crate::common::scenarios::CHAIN_LAB
        .replacen(
            "position = [0.0, 0.0]\n",
            "position = [0.0, 0.0]\nvelocity = [1.5, 0.0]\nacceleration = [0.5, 0.0]\n",
            1,
        )
        .replacen("dt = 0.25\n", "dt = 0.5\n", 1);
    let config = sandbox.write("lab.toml", scene);
    sandbox
        .plan(&["--config", &config, "--out", "grid.csv"])
        .expect_code(2)
        .expect_stderr_contains("start.acceleration")
        .expect_stderr_contains("1.625 > 1.6");
    assert!(!sandbox.exists("grid.csv"));
    sandbox
        .plan(&[
            "--config",
            &config,
            "--set",
            "horizon.free_time=true",
            "--out",
            "free.csv",
            "--summary",
            "free.json",
            "-q",
        ])
        .expect_code(0);
    let summary = sandbox.json("free.json");
    assert_eq!(summary["limits"]["max_velocity"]["held"], true, "{}", summary["limits"]);
}
