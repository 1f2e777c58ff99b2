//! Tours (issue 22): `[[waypoints]]` passed exactly at their knots, in order, in 2D and 3D and in
//! both formulations, read off the written CSV; the default knot rule against its statement in
//! docs/config.md, recomputed here; `goal.hard` reaching the goal with a zero terminal weight;
//! bad waypoints refused with exit 2 naming the key and nothing written; `--print-config` and
//! the plot; the new equality rows' derivatives against central differences and Ipopt's checker.

use crate::common::harness::Sandbox;
use crate::common::{
    Rng, assert_ipopt_derivative_checker_passes, derivative_checker_problem, lagrangian_derivative_failures,
};
use plan::model::problem::Problem;
use plan::model::trajectory::variable_count;
use plan::model::waypoints::Waypoint;
use plan::transcription::nlp::{MultipleShooting, Nlp};
use plan::transcription::single_shooting::SingleShooting;

const FORMULATIONS: [&str; 2] = ["multiple-shooting", "single-shooting"];

/// A config from (0,0[,0]) at rest to the goal at rest over `steps` × 0.25 s, |a| ≤ 3, the seed's
/// weights, one obstacle off the straight line, and `extra` TOML appended (waypoints, …).
fn tour_config(dimension: usize, steps: usize, formulation: &str, extra: &str) -> String {
    let (start, goal, obstacle) = if dimension == 2 {
        ("[0.0, 0.0]", "[10.0, 8.0]", "min = [3.5, 2.5]\nmax = [6.2, 5.5]")
    } else {
        ("[0.0, 0.0, 0.0]", "[10.0, 8.0, 3.0]", "min = [3.5, 2.5, -1.0]\nmax = [6.2, 5.5, 4.0]")
    };
    format!(
        "[horizon]\nsteps = {steps}\ndt = 0.25\n[start]\nposition = {start}\n[goal]\nposition = {goal}\n\
         [limits]\nmax_accel = 3.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n\
         [[obstacles]]\n{obstacle}\n[solver]\nformulation = \"{formulation}\"\n{extra}"
    )
}

/// The CSV's position (and velocity) columns at knot k, D of each.
fn knot(csv: &crate::common::harness::Csv, k: usize, dimension: usize) -> (Vec<f64>, Vec<f64>) {
    let axes = &["x", "y", "z"][..dimension];
    let row = |prefix: &str| axes.iter().map(|a| csv.get(k, csv.column(&format!("{prefix}{a}")))).collect();
    assert_eq!(csv.get(k, csv.column("k")), k as f64, "row {k} is knot {k}");
    (row("p"), row("v"))
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// Solves `config` and returns the CSV and the summary (asserting exit 0).
fn solve(sandbox: &Sandbox, config: &str) -> (crate::common::harness::Csv, serde_json::Value) {
    let path = sandbox.write("tour.toml", config);
    let run = sandbox.plan(&["--config", &path, "--out", "t.csv", "--summary", "s.json", "-q"]);
    run.expect_code(0);
    (sandbox.csv("t.csv"), sandbox.json("s.json"))
}

#[test]
fn waypoints_are_passed_exactly_at_their_knots_in_order_in_2d_and_3d_and_both_formulations() {
    let sandbox = Sandbox::new();
    for dimension in [2, 3] {
        // One waypoint on each side of the obstacle, the second with a velocity.
        let (w0, w1, v1) = if dimension == 2 {
            (vec![2.0, 6.0], vec![8.0, 1.0], vec![1.0, 0.0])
        } else {
            (vec![2.0, 6.0, 1.0], vec![8.0, 1.0, 2.5], vec![1.0, 0.0, -0.5])
        };
        let toml = |v: &[f64]| format!("{v:?}");
        let extra = format!(
            "[[waypoints]]\nposition = {}\nstep = 14\n[[waypoints]]\nposition = {}\nvelocity = {}\nstep = 32\n",
            toml(&w0),
            toml(&w1),
            toml(&v1)
        );
        for formulation in FORMULATIONS {
            let what = format!("{dimension}D, {formulation}");
            let (csv, summary) = solve(&sandbox, &tour_config(dimension, 48, formulation, &extra));
            let (p14, _) = knot(&csv, 14, dimension);
            let (p32, v32) = knot(&csv, 32, dimension);
            assert!(distance(&p14, &w0) < 1e-6, "{what}: p_14 = {p14:?}, waypoint 0 {w0:?}");
            assert!(distance(&p32, &w1) < 1e-6, "{what}: p_32 = {p32:?}, waypoint 1 {w1:?}");
            assert!(distance(&v32, &v1) < 1e-6, "{what}: v_32 = {v32:?}, waypoint 1's velocity {v1:?}");
            // Nowhere else is the path at a waypoint: the tour visits them in order, once.
            assert!(
                distance(&knot(&csv, 13, dimension).0, &w0) > 1e-3
                    && distance(&knot(&csv, 31, dimension).0, &w1) > 1e-3
            );
            let listed = summary["waypoints"].as_array().unwrap();
            assert_eq!(listed.len(), 2, "{what}");
            assert_eq!((listed[0]["step"].as_u64(), listed[1]["step"].as_u64()), (Some(14), Some(32)), "{what}");
            assert_eq!(listed[0]["time"].as_f64(), Some(14.0 * 0.25));
            let reached: Vec<f64> =
                listed[1]["reached"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            assert!(distance(&reached, &p32) < 1e-12, "{what}: the summary's reached is the CSV's knot");
            assert!(
                listed[1]["error"].as_f64().unwrap() < 1e-6 && listed[1]["velocity_error"].as_f64().unwrap() < 1e-6
            );
            assert!(summary["collision_free"].as_bool().unwrap(), "{what}");
        }
    }
}

/// The rule of docs/config.md, written out for waypoints without a `step` between the start (0)
/// and the goal (N): k_i = round(N·s_i/L), s_i the distance along start → w_0 → … → w_i.
fn distance_rule(points: &[Vec<f64>], steps: usize) -> Vec<usize> {
    let mut along = vec![0.0];
    for pair in points.windows(2) {
        along.push(along.last().unwrap() + distance(&pair[0], &pair[1]));
    }
    let total = *along.last().unwrap();
    along[1..along.len() - 1].iter().map(|s| (steps as f64 * s / total).round() as usize).collect()
}

#[test]
fn waypoints_without_a_step_are_spread_by_straight_line_distance() {
    let sandbox = Sandbox::new();
    for (dimension, waypoints) in [
        (2, vec![vec![1.0, 5.0], vec![7.0, 1.5]]),
        (3, vec![vec![1.0, 5.0, 0.5], vec![7.0, 1.5, 2.0], vec![9.0, 6.0, 3.5]]),
    ] {
        let extra: String =
            waypoints.iter().map(|w| format!("[[waypoints]]\nposition = {w:?}\n")).collect::<Vec<_>>().concat();
        let (start, goal) = if dimension == 2 {
            (vec![0.0, 0.0], vec![10.0, 8.0])
        } else {
            (vec![0.0, 0.0, 0.0], vec![10.0, 8.0, 3.0])
        };
        let mut points = vec![start];
        points.extend(waypoints.iter().cloned());
        points.push(goal);
        let expected = distance_rule(&points, 40);
        let (csv, summary) = solve(&sandbox, &tour_config(dimension, 40, "multiple-shooting", &extra));
        let steps: Vec<usize> =
            summary["waypoints"].as_array().unwrap().iter().map(|w| w["step"].as_u64().unwrap() as usize).collect();
        assert_eq!(steps, expected, "{dimension}D");
        for (w, &k) in waypoints.iter().zip(&expected) {
            let (p, _) = knot(&csv, k, dimension);
            assert!(distance(&p, w) < 1e-6, "{dimension}D: p_{k} = {p:?}, waypoint {w:?}");
        }
    }
}

#[test]
fn a_hard_goal_is_reached_exactly_with_a_zero_terminal_weight() {
    let sandbox = Sandbox::new();
    for dimension in [2, 3] {
        for formulation in FORMULATIONS {
            let what = format!("{dimension}D, {formulation}");
            let config = tour_config(dimension, 24, formulation, "")
                .replace("terminal = 600.0", "terminal = 0.0")
                .replace("[limits]", "hard = true\nvelocity = VELOCITY\n[limits]")
                .replace("VELOCITY", if dimension == 2 { "[0.5, -0.25]" } else { "[0.5, -0.25, 0.1]" });
            let (csv, summary) = solve(&sandbox, &config);
            let goal = if dimension == 2 { vec![10.0, 8.0] } else { vec![10.0, 8.0, 3.0] };
            let velocity = if dimension == 2 { vec![0.5, -0.25] } else { vec![0.5, -0.25, 0.1] };
            let (p, v) = knot(&csv, 24, dimension);
            assert!(distance(&p, &goal) < 1e-6, "{what}: p_N = {p:?}");
            assert!(distance(&v, &velocity) < 1e-6, "{what}: v_N = {v:?}");
            assert_eq!(summary["goal_hard"].as_bool(), Some(true), "{what}");
            assert_eq!(summary["cost_terms"]["terminal"].as_f64(), Some(0.0), "{what}");
            // Without it, a zero terminal weight leaves the goal far behind (the cost pulls nowhere).
            let soft = config.replace("hard = true\n", "");
            let (csv, _) = solve(&sandbox, &soft);
            assert!(distance(&knot(&csv, 24, dimension).0, &goal) > 1.0, "{what}: the control test");
        }
    }
}

#[test]
fn bad_waypoints_are_refused_naming_the_key_and_nothing_is_written() {
    let sandbox = Sandbox::new();
    let cases = [
        (2, "[[waypoints]]\nposition = [5.0, 4.0]\n", "waypoints.0.position", "inside obstacle 0"),
        (
            3,
            "[[waypoints]]\nposition = [1.0, 1.0, 1.0]\n[[waypoints]]\nposition = [5.0, 4.0, 0.0]\n",
            "waypoints.1.position",
            "inside obstacle 0",
        ),
        (2, "[[waypoints]]\nposition = [1.0, 1.0, 1.0]\n", "waypoints.0.position", "3 numbers"),
        (3, "[[waypoints]]\nposition = [1.0, 1.0]\n", "waypoints.0.position", "2 numbers"),
        (2, "[[waypoints]]\nposition = [1.0, 1.0]\nvelocity = [1.0]\n", "waypoints.0.velocity", "1 number"),
        (2, "[[waypoints]]\nposition = [1.0, 1.0]\nstep = 0\n", "waypoints.0.step", "out of range"),
        (2, "[[waypoints]]\nposition = [1.0, 1.0]\nstep = 20\n", "waypoints.0.step", "out of range"),
        (
            2,
            "[[waypoints]]\nposition = [1.0, 1.0]\nstep = 5\n[[waypoints]]\nposition = [2.0, 1.0]\nstep = 5\n",
            "waypoints.1.step",
            "strictly increasing",
        ),
        (
            3,
            "[[waypoints]]\nposition = [1.0, 1.0, 0.0]\nstep = 9\n[[waypoints]]\nposition = [2.0, 1.0, 0.0]\nstep = 4\n",
            "waypoints.1.step",
            "strictly increasing",
        ),
        (
            2,
            "[[waypoints]]\nposition = [1.0, 1.0]\nstep = 2\n[[waypoints]]\nposition = [2.0, 1.0]\n[[waypoints]]\nposition = [3.0, 1.0]\nstep = 3\n",
            "waypoints.1",
            "no knot",
        ),
        (2, "[[waypoints]]\nposition = [1.0, 1.0]\nstpe = 2\n", "stpe", "unknown field"),
        // The body at a waypoint: 0.1 m outside obstacle 0's face x = 3.5, with a 0.2 m radius.
        (
            2,
            "[vehicle]\nradius = 0.2\n[[waypoints]]\nposition = [3.4, 4.0]\n",
            "waypoints.0.position",
            "closer than vehicle.radius = 0.2 m to obstacle 0",
        ),
        // Outside the room, and inside it but within the body's radius of its wall.
        (
            2,
            "[workspace]\nmin = [-1.0, -1.0]\nmax = [12.0, 9.0]\n[[waypoints]]\nposition = [1.0, 9.5]\n",
            "waypoints.0.position",
            "is outside the workspace [-1.0, -1.0] to [12.0, 9.0]",
        ),
        (
            3,
            "[vehicle]\nradius = 0.3\n[workspace]\nmin = [-1.0, -1.0, -1.0]\nmax = [12.0, 9.0, 4.0]\n\
             [[waypoints]]\nposition = [1.0, 1.0, 3.8]\n",
            "waypoints.0.position",
            "less vehicle.radius = 0.3 m: the centre must stay in [-0.7, -0.7, -0.7] to [11.7, 8.7, 3.7]",
        ),
    ];
    for (dimension, extra, key, why) in cases {
        let path = sandbox.write("bad.toml", tour_config(dimension, 20, "multiple-shooting", extra));
        let run = sandbox.plan(&["--config", &path, "--out", "t.csv", "--summary", "s.json"]);
        run.expect_code(2).expect_stderr_contains(key).expect_stderr_contains(why).expect_no_panic();
        assert!(!sandbox.exists("t.csv") && !sandbox.exists("s.json"), "{extra}: nothing written");
    }
    // A velocity beyond the speed limit cannot be passed.
    let config =
        tour_config(2, 20, "multiple-shooting", "[[waypoints]]\nposition = [1.0, 1.0]\nvelocity = [3.0, 4.0]\n")
            .replace("max_accel = 3.0", "max_accel = 3.0\nmax_speed = 4.9");
    let path = sandbox.write("bad.toml", config);
    sandbox.plan(&["--config", &path]).expect_code(2).expect_stderr_contains("waypoints.0.velocity");
}

#[test]
fn print_config_writes_every_waypoint_with_its_knot_and_solves_the_same_problem() {
    let sandbox = Sandbox::new();
    let extra = "[[waypoints]]\nposition = [1.0, 5.0]\n[[waypoints]]\nposition = [7.0, 1.5]\nvelocity = [1.0, 0.5]\n";
    let config = tour_config(2, 40, "multiple-shooting", extra).replace("[limits]", "hard = true\n[limits]");
    let path = sandbox.write("tour.toml", &config);
    let run = sandbox.plan(&["--config", &path, "--print-config"]);
    run.expect_code(0);
    let printed = run.stdout_string();
    let table: toml::Table = printed.parse().unwrap();
    let waypoints = table["waypoints"].as_array().unwrap();
    let expected = distance_rule(&[vec![0.0, 0.0], vec![1.0, 5.0], vec![7.0, 1.5], vec![10.0, 8.0]], 40);
    for (w, k) in waypoints.iter().zip(&expected) {
        assert_eq!(w["step"].as_integer(), Some(*k as i64), "{printed}");
    }
    assert_eq!(waypoints[1]["velocity"].as_array().unwrap().len(), 2);
    assert_eq!(table["goal"]["hard"].as_bool(), Some(true));
    assert_eq!(table["weights"]["terminal"].as_float(), Some(0.0), "the unused terminal weight is written as 0");
    let again = sandbox.write("printed.toml", &printed);
    let hash = |config: &str| {
        let run = sandbox.plan(&["--config", config, "--summary", "h.json", "--out", "h.csv", "-q"]);
        run.expect_code(0);
        sandbox.json("h.json")["problem_hash"].as_str().unwrap().to_string()
    };
    assert_eq!(hash(&path), hash(&again));
}

#[test]
fn the_plot_draws_each_waypoint_with_its_label() {
    let sandbox = Sandbox::new();
    for dimension in [2, 3] {
        let extra = if dimension == 2 {
            "[[waypoints]]\nposition = [1.0, 5.0]\n[[waypoints]]\nposition = [7.0, 1.5]\n"
        } else {
            "[[waypoints]]\nposition = [1.0, 5.0, 1.0]\n[[waypoints]]\nposition = [7.0, 1.5, 2.0]\n"
        };
        let path = sandbox.write("tour.toml", tour_config(dimension, 40, "multiple-shooting", extra));
        sandbox.plan(&["--config", &path, "--out", "t.csv", "--plot", "p.svg", "-q"]).expect_code(0);
        let svg = sandbox.read_string("p.svg");
        assert!(svg.contains(">waypoints<") || svg.contains("waypoints\n"), "legend entry");
        // One label per waypoint in every plane panel (one in 2D, the top and side views in 3D).
        let panels = if dimension == 2 { 1 } else { 2 };
        for label in ["w0", "w1"] {
            let count = svg.lines().filter(|l| l.trim() == label || l.contains(&format!(">{label}<"))).count();
            assert_eq!(count, panels, "{dimension}D: `{label}` labels");
        }
    }
}

/// A random point and multipliers for the NLP of `problem` (all of its rows).
fn random_lagrangian_point<N: Nlp>(rng: &mut Rng, nlp: &N) -> (Vec<f64>, Vec<f64>) {
    let x: Vec<f64> = (0..nlp.variables()).map(|_| rng.uniform(-1.5, 1.5)).collect();
    let lambda: Vec<f64> = (0..nlp.constraints()).map(|_| rng.uniform(-2.0, 2.0)).collect();
    (x, lambda)
}

fn with_tour<const D: usize>(mut problem: Problem<D>, waypoints: Vec<Waypoint<D>>) -> Problem<D> {
    problem.waypoints = waypoints;
    problem.goal_hard = true;
    problem.weights.terminal = 0.0;
    problem
}

#[test]
fn the_tour_rows_derivatives_match_finite_differences_in_both_formulations() {
    let mut rng = Rng(0x7042_2022);
    let plane = with_tour(
        Problem { steps: 8, ..derivative_checker_problem() },
        vec![
            Waypoint { position: [0.3, 0.2], velocity: None, step: 2 },
            Waypoint { position: [0.6, 0.1], velocity: Some([0.2, -0.1]), step: 5 },
        ],
    );
    let mut space = Problem::<3>::at_rest(7, 0.3, [0.0; 3], [1.0, 0.5, 0.25], 2.0);
    space.obstacles = vec![plan::model::aabb::Aabb { min: [-0.1, -0.2, -0.3], max: [0.5, 0.4, 0.3] }];
    let space =
        with_tour(space, vec![Waypoint { position: [0.2, 0.1, 0.3], velocity: Some([0.1, 0.0, -0.2]), step: 3 }]);
    // Rows per formulation: 2 + 2 + 2 waypoint rows and 4 goal rows in the plane; 6 + 6 in space.
    let ms = MultipleShooting::new(&plane);
    assert_eq!(ms.constraints(), 4 * (plane.steps + 1) + 6 + 4);
    let ss = SingleShooting::new(&plane).unwrap();
    assert_eq!(ss.constraints(), 6 + 4);
    for _ in 0..3 {
        let (x, lambda) = random_lagrangian_point(&mut rng, &ms);
        let failures = lagrangian_derivative_failures(&ms, &x, 0.7, &lambda);
        assert!(failures.is_empty(), "2D multiple shooting: {failures:?}");
        let (x, lambda) = random_lagrangian_point(&mut rng, &ss);
        let failures = lagrangian_derivative_failures(&ss, &x, 0.7, &lambda);
        assert!(failures.is_empty(), "2D single shooting: {failures:?}");
        let ms3 = MultipleShooting::new(&space);
        let (x, lambda) = random_lagrangian_point(&mut rng, &ms3);
        let failures = lagrangian_derivative_failures(&ms3, &x, 0.7, &lambda);
        assert!(failures.is_empty(), "3D multiple shooting: {failures:?}");
        let ss3 = SingleShooting::new(&space).unwrap();
        assert_eq!(ss3.constraints(), 12);
        let (x, lambda) = random_lagrangian_point(&mut rng, &ss3);
        let failures = lagrangian_derivative_failures(&ss3, &x, 0.7, &lambda);
        assert!(failures.is_empty(), "3D single shooting: {failures:?}");
    }
    // The rows' values at a roll-out are the rolled-out state minus the target, computed here by
    // summing the kinematics by hand: single shooting's row for waypoint 0's px at knot 2.
    let u: Vec<f64> = (0..2 * plane.steps).map(|i| 0.1 * i as f64 - 0.4).collect();
    let mut g = vec![f64::NAN; ss.constraints()];
    ss.constraint_values(&u, &mut g);
    let dt = plane.dt;
    let px2 = 0.5 * u[0] * dt * dt + (u[0] * dt) * dt + 0.5 * u[2] * dt * dt;
    assert!((g[0] - (px2 - 0.3)).abs() < 1e-14, "{} vs {}", g[0], px2 - 0.3);
    assert_eq!(variable_count::<2>(2, plane.steps), ms.variables());
}

#[test]
fn ipopt_derivative_checker_accepts_the_tour_rows_in_both_formulations() {
    let plane = with_tour(
        Problem { steps: 10, ..derivative_checker_problem() },
        vec![
            Waypoint { position: [0.3, 0.2], velocity: None, step: 3 },
            Waypoint { position: [0.6, 0.1], velocity: Some([0.2, -0.1]), step: 6 },
        ],
    );
    let ms = MultipleShooting::new(&plane);
    let mut x = plan::model::tour::straight_tour_guess(&plane);
    assert_ipopt_derivative_checker_passes(&plane, &ms, &mut x);
    let ss = SingleShooting::new(&plane).unwrap();
    let mut u = ss.controls(&plan::model::tour::straight_tour_guess(&plane));
    assert_ipopt_derivative_checker_passes(&plane, &ss, &mut u);
}

#[test]
fn every_strategy_starts_through_the_waypoints_and_passes_them() {
    let sandbox = Sandbox::new();
    let extra = "[[waypoints]]\nposition = [2.0, 6.0]\n[[waypoints]]\nposition = [8.0, 1.0]\n";
    for strategy in ["multi-start", "global"] {
        let config = tour_config(2, 48, "multiple-shooting", extra)
            .replace("[solver]", &format!("[initial_guess]\nstrategy = \"{strategy}\"\n[solver]"));
        let (csv, summary) = solve(&sandbox, &config);
        let starts = summary["starts"].as_array().unwrap();
        assert!(starts.len() > 1, "{strategy}: more starts than the seed's");
        for (w, listed) in [[2.0, 6.0], [8.0, 1.0]].iter().zip(summary["waypoints"].as_array().unwrap()) {
            let k = listed["step"].as_u64().unwrap() as usize;
            assert!(distance(&knot(&csv, k, 2).0, w) < 1e-6, "{strategy}: waypoint {w:?} at knot {k}");
        }
        if strategy == "global" {
            // Each joined route goes start → … → waypoint 0 → … → waypoint 1 → … → goal.
            for route in summary["routes"].as_array().unwrap() {
                let points: Vec<Vec<f64>> = route["waypoints"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|p| p.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
                    .collect();
                let at = |w: &[f64]| points.iter().position(|p| distance(p, w) < 1e-9);
                let (a, b) = (at(&[2.0, 6.0]), at(&[8.0, 1.0]));
                assert!(a.is_some() && b.is_some() && a < b, "{points:?}");
            }
        }
    }
}
