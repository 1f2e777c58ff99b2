//! The model in 3D (`Problem<3>`, `MultipleShooting<3>`): exact derivatives (finite
//! differences and Ipopt's checker), and a solve around a pillar whose states follow the exact
//! zero-order-hold double integrator and whose path, sampled independently, stays clear; the hard
//! limits in 3D (their rows' derivatives, and through the binary: each active, kept by the exact
//! continuous path of the CSV, exit 4 beyond one, exit 2 for a start beyond one).

use crate::common::{Rng, assert_ipopt_derivative_checker_passes, check_derivatives, derivative_checker_problem};
use plan::model::aabb::Aabb;
use plan::model::guess::bang_bang_guess;
use plan::model::limits::Limits;
use plan::model::problem::Problem;
use plan::model::problem::{CostScale, SolverSettings, Weights};
use plan::model::trajectory::{control_index, state_index};
use plan::solver::options::settings_options;
use plan::transcription::nlp::MultipleShooting;
use plan::transcription::nlp::Nlp;

/// From (0, 0, 1) to (10, 1, 1.5) at rest in 5 s past a pillar 2 m × 2 m × 6 m in the way.
fn pillar(scale: CostScale) -> Problem<3> {
    Problem {
        max_accel: [3.0, 3.0, 2.0],
        weights: Weights { control: 0.1, smoothness: 0.5, terminal: 600.0, obstacle: 500.0, scale },
        obstacles: vec![Aabb { min: [4.0, -1.0, 0.0], max: [6.0, 1.0, 6.0] }],
        alpha: 10.0,
        guess_accel: [1.5, 1.5, 1.5],
        solver: SolverSettings { max_iter: 1000, tol: 1e-8, print_level: 0, ipopt: Vec::new() },
        ..Problem::at_rest(20, 0.25, [0.0, 0.0, 1.0], [10.0, 1.0, 1.5], 3.0)
    }
}

/// A random z whose positions are inside the pillar (`inside`) or anywhere around it.
fn random_point(rng: &mut Rng, p: &Problem<3>, inside: bool) -> Vec<f64> {
    let mut z: Vec<f64> = (0..p.variables()).map(|_| rng.uniform(-2.0, 2.0)).collect();
    let b = p.obstacles[0];
    for k in 0..=p.steps {
        for i in 0..3 {
            z[state_index::<3>(2, k) + i] =
                if inside { rng.uniform(b.min[i] + 0.05, b.max[i] - 0.05) } else { rng.uniform(-1.0, 11.0) };
        }
    }
    z
}

#[test]
fn the_3d_gradient_and_hessian_match_central_finite_differences() {
    let mut rng = Rng(11);
    for scale in [CostScale::PerStep, CostScale::PerSecond] {
        let p = pillar(scale);
        let nlp = MultipleShooting::new(&p);
        for inside in [true, false] {
            for _ in 0..3 {
                let z = random_point(&mut rng, &p, inside);
                check_derivatives(&nlp, &z, &format!("3D pillar, {scale:?}, inside {inside}"));
            }
        }
    }
}

/// Ipopt's checker looks at the starting point only, with one-sided 1e-8 differences: as for the
/// planar check (`derivative_checker_problem`), the knots start at the origin, inside one box
/// close to three of its faces and next to a second one, with moderate weights and the goal near.
#[test]
fn ipopts_derivative_checker_finds_no_error_in_3d() {
    for scale in [CostScale::PerStep, CostScale::PerSecond] {
        let mut p = pillar(scale);
        p.start[0] = [0.0; 3];
        p.goal[0] = [1.0, 0.5, 0.3];
        p.obstacles = vec![
            Aabb { min: [-0.08, -0.05, -0.06], max: [0.9, 0.7, 0.8] },
            Aabb { min: [-1.0, 0.03, -0.5], max: [-0.02, 1.0, 0.5] },
        ];
        p.weights.obstacle = 5.0;
        p.weights.terminal = 6.0;
        let nlp = MultipleShooting::new(&p);
        let mut z = bang_bang_guess(&p);
        assert_ipopt_derivative_checker_passes(&derivative_checker_problem(), &nlp, &mut z);
    }
}

#[test]
fn the_3d_pillar_solves_on_the_exact_double_integrator_and_its_path_stays_clear() {
    let p = pillar(CostScale::PerStep);
    let nlp = MultipleShooting::new(&p);
    let mut z = bang_bang_guess(&p);
    let outcome = plan::solver::solve_nlp(&nlp, &settings_options(&p.solver, false, &[], None), &mut z, None, None)
        .expect("Ipopt runs");
    assert!(outcome.status.converged(), "{outcome:?}");
    // The states are the exact ZOH roll-out of the controls from the start (to the solver's
    // feasibility tolerance), written out here independently of the model.
    let (n, dt) = (p.steps, p.dt);
    let (state, control) = (|k| state_index::<3>(2, k), |k| control_index::<3>(2, k));
    let mut x = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    for k in 0..n {
        for c in 0..6 {
            assert!((z[state(k) + c] - x[c]).abs() < 1e-8, "x_{k}[{c}] = {} vs {}", z[state(k) + c], x[c]);
        }
        let u = [z[control(k)], z[control(k) + 1], z[control(k) + 2]];
        for i in 0..3 {
            assert!(u[i].abs() <= p.max_accel[i] + 1e-8, "u_{k}[{i}] = {}", u[i]);
            x[i] += x[3 + i] * dt + 0.5 * u[i] * dt * dt;
            x[3 + i] += u[i] * dt;
        }
    }
    let goal = [10.0, 1.0, 1.5, 0.0, 0.0, 0.0];
    let error: f64 = (0..3).map(|i| (z[state(n) + i] - goal[i]).powi(2)).sum::<f64>().sqrt();
    assert!(error < 0.05, "terminal position error {error}");
    // The exact path, sampled 200 times per interval, keeps out of the pillar.
    let b = p.obstacles[0];
    let mut closest = f64::INFINITY;
    for k in 0..n {
        for j in 0..=200 {
            let tau = dt * j as f64 / 200.0;
            let q: [f64; 3] = std::array::from_fn(|i| {
                z[state(k) + i] + z[state(k) + 3 + i] * tau + 0.5 * z[control(k) + i] * tau * tau
            });
            let outside: f64 =
                (0..3).map(|i| (b.min[i] - q[i]).max(q[i] - b.max[i]).max(0.0).powi(2)).sum::<f64>().sqrt();
            closest = closest.min(outside);
        }
    }
    eprintln!(
        "3D pillar: cost {}, {} iterations, sampled path clearance {closest} m",
        outcome.objective, outcome.iterations
    );
    assert!(closest > 0.0, "the path enters the pillar");
    for k in 0..=n {
        let d = p.knot_distance([z[state(k)], z[state(k) + 1], z[state(k) + 2]]).unwrap();
        assert!(d > 0.0, "knot {k} is {d} m from the pillar");
    }
}

// ---------------------------------------------------------------------------------------------
// Through the binary: configs/pillar_3d.toml.
// ---------------------------------------------------------------------------------------------

use crate::common::harness::{Sandbox, repo_file};
use crate::common::scenarios::CONVERGE_AT_THE_START;

#[test]
fn the_pillar_config_plans_in_3d_and_writes_the_3d_csv_and_summary() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/pillar_3d.toml");
    let (out, summary) = (sandbox.file("p.csv"), sandbox.file("p.json"));
    let run = sandbox.plan(&["--config", config.to_str().unwrap(), "--out", &out, "--summary", &summary]);
    run.expect_code(0).expect_no_panic().expect_stderr_contains("plan: 3D, optimal");
    let text = sandbox.read_string("p.csv");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("k,t,px,py,pz,vx,vy,vz,ax,ay,az"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|c| if c.is_empty() { f64::NAN } else { c.parse().unwrap() }).collect())
        .collect();
    assert_eq!(rows.len(), 21);
    let dt = 0.25;
    // Each row's state is the exact ZOH motion of the previous row's state under its control.
    for k in 0..20 {
        let (x, next) = (&rows[k], &rows[k + 1]);
        assert_eq!((x[0], x[1]), (k as f64, k as f64 * dt));
        for i in 0..3 {
            let (p, v, a) = (x[2 + i], x[5 + i], x[8 + i]);
            assert!((next[2 + i] - (p + v * dt + 0.5 * a * dt * dt)).abs() < 1e-12, "row {k} axis {i}");
            assert!((next[5 + i] - (v + a * dt)).abs() < 1e-12, "row {k} axis {i}");
            assert!(a.abs() <= [3.0, 3.0, 2.0][i] + 1e-9);
        }
    }
    assert_eq!(&rows[0][2..8], &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    assert!(rows[20][8..].iter().all(|c| c.is_nan()), "the last row has no control");
    let s = sandbox.json("p.json");
    assert_eq!(s["dimension"], 3);
    assert_eq!(s["converged"], true);
    assert_eq!(s["goal_reached"], true);
    assert_eq!(s["collision_free"], true);
    let (path, knots) = (s["path_clearance"].as_f64().unwrap(), s["knot_clearance"].as_f64().unwrap());
    assert!(path <= knots && path > 0.5, "{s:#}");
    assert_eq!(s["path_clearance_position"].as_array().unwrap().len(), 3);
    // The exact minimum really is the path's: sampled independently, no point is closer, and the
    // closest sample is within what the sampling step can miss.
    let pillar = ([4.0, -1.0, 0.0], [6.0, 1.0, 6.0]);
    let mut sampled = f64::INFINITY;
    for row in &rows[..20] {
        for j in 0..=1000 {
            let tau = dt * j as f64 / 1000.0;
            let q: Vec<f64> = (0..3).map(|i| row[2 + i] + row[5 + i] * tau + 0.5 * row[8 + i] * tau * tau).collect();
            let d = (0..3).map(|i| (pillar.0[i] - q[i]).max(q[i] - pillar.1[i]).max(0.0).powi(2)).sum::<f64>().sqrt();
            sampled = sampled.min(d);
        }
    }
    assert!(sampled >= path - 1e-12 && sampled - path < 1e-4, "sampled {sampled}, exact {path}");
}

/// `--jobs N` in 3D as in 2D: the starts of multi-start and global solved on worker processes,
/// and every output byte for byte what `--jobs 1` writes (the summary but its `timing`).
#[test]
fn jobs_in_3d_give_the_same_bytes_for_every_n() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/pillar_3d.toml");
    let config = config.to_str().unwrap();
    for strategy in ["multi-start", "global"] {
        let set = format!("initial_guess.strategy=\"{strategy}\"");
        let mut outputs = Vec::new();
        for jobs in ["1", "2", "3"] {
            let (csv, json, svg) = (format!("{jobs}.csv"), format!("{jobs}.json"), format!("{jobs}.svg"));
            sandbox
                .plan(&[
                    "--config",
                    config,
                    "-q",
                    "--set",
                    &set,
                    "--jobs",
                    jobs,
                    "--out",
                    &csv,
                    "--summary",
                    &json,
                    "--plot",
                    &svg,
                ])
                .expect_code(0);
            let mut summary = sandbox.json(&json);
            assert_eq!(summary["timing"]["jobs"], jobs.parse::<u64>().unwrap());
            summary.as_object_mut().unwrap().remove("timing");
            outputs.push((sandbox.read(&csv), summary, sandbox.read(&svg)));
        }
        let starts = outputs[0].1["starts"].as_array().unwrap().len();
        assert!(starts > 1, "{strategy}: {starts} starts");
        assert!(
            outputs[1] == outputs[0] && outputs[2] == outputs[0],
            "{strategy}: --jobs 2 or 3 differs from --jobs 1"
        );
    }
}

#[test]
fn sample_dt_in_3d_samples_the_exact_motion_and_reproduces_the_knots() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/pillar_3d.toml");
    let config = config.to_str().unwrap();
    sandbox.plan(&["--config", config, "-q", "--out", "knots.csv"]).expect_code(0);
    sandbox.plan(&["--config", config, "-q", "--sample-dt", "0.1", "--out", "dense.csv"]).expect_code(0);
    let parse = |name: &str| -> Vec<Vec<String>> {
        let text = sandbox.read_string(name);
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("k,t,px,py,pz,vx,vy,vz,ax,ay,az"), "{name}");
        lines.map(|l| l.split(',').map(str::to_string).collect()).collect()
    };
    let (knots, dense) = (parse("knots.csv"), parse("dense.csv"));
    assert_eq!(dense.len(), 51, "t = 0, 0.1, …, 5.0");
    let number = |c: &str| c.parse::<f64>().unwrap();
    for (i, row) in dense.iter().enumerate() {
        assert_eq!(row[0], i.to_string());
        let t = number(&row[1]);
        // Every tenth of a second lands on a knot every 2.5 samples: those rows are the knot rows.
        if i % 5 == 0 {
            assert_eq!(row[2..], knots[i / 5 * 2][2..], "sample {i} at t = {t} is knot {}", i / 5 * 2);
            continue;
        }
        let k = (t / 0.25).floor() as usize;
        let tau = t - k as f64 * 0.25;
        let x: Vec<f64> = knots[k][2..11].iter().map(|c| number(c)).collect();
        for a in 0..3 {
            let p = x[a] + x[3 + a] * tau + 0.5 * x[6 + a] * tau * tau;
            assert!((number(&row[2 + a]) - p).abs() < 1e-12, "sample {i} axis {a}");
            assert!((number(&row[5 + a]) - (x[3 + a] + x[6 + a] * tau)).abs() < 1e-12, "sample {i} axis {a}");
            assert_eq!(row[8 + a], knots[k][8 + a], "sample {i}: the control in force");
        }
    }
}

#[test]
fn init_in_3d_starts_from_a_3d_plan_and_refuses_a_2d_one_naming_the_header() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/pillar_3d.toml");
    let config = config.to_str().unwrap();
    sandbox.plan(&["--config", config, "-q", "--out", "first.csv", "--summary", "first.json"]).expect_code(0);
    let run = sandbox.plan(&[
        "--config",
        config,
        "-q",
        "--init",
        "first.csv",
        "--out",
        "again.csv",
        "--summary",
        "again.json",
    ]);
    run.expect_code(0);
    let (first, again) = (sandbox.json("first.json"), sandbox.json("again.json"));
    assert!(
        again["iterations"].as_u64().unwrap() < first["iterations"].as_u64().unwrap(),
        "from its own optimum the solve is shorter: {} vs {}",
        again["iterations"],
        first["iterations"]
    );
    let (a, b) = (first["cost"].as_f64().unwrap(), again["cost"].as_f64().unwrap());
    assert!((a - b).abs() <= 1e-9 * a, "the same optimum: {a} vs {b}");
    // A 2D trajectory (or any other header) is refused by name, before solving, nothing written.
    sandbox.write("planar.csv", "k,t,px,py,vx,vy,ax,ay\n0,0,0,0,0,0,1,1\n");
    let run = sandbox.plan(&["--config", config, "--init", "planar.csv", "--out", "never.csv"]);
    run.expect_code(2)
        .expect_stderr_contains("initial_guess.from_csv")
        .expect_stderr_contains("k,t,px,py,pz,vx,vy,vz,ax,ay,az");
    assert!(!sandbox.exists("never.csv"));
    // A 3D file of another horizon names both row counts.
    let short: String = sandbox.read_string("first.csv").lines().take(5).map(|l| format!("{l}\n")).collect();
    sandbox.write("short.csv", short);
    let run = sandbox.plan(&["--config", config, "--init", "short.csv", "--out", "never.csv"]);
    run.expect_code(2).expect_stderr_contains("has 4 data rows; horizon.steps = 20 needs 21");
}

#[test]
fn multi_start_in_3d_tries_every_side_deterministically_and_keeps_the_cheapest_clear_start() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/pillar_3d.toml");
    let config = config.to_str().unwrap();
    let multi = "initial_guess.strategy=\"multi-start\"";
    for run in ["a", "b"] {
        let (out, summary) = (format!("{run}.csv"), format!("{run}.json"));
        sandbox.plan(&["--config", config, "-q", "--set", multi, "--out", &out, "--summary", &summary]).expect_code(0);
    }
    assert_eq!(sandbox.read("a.csv"), sandbox.read("b.csv"), "multi-start is deterministic");
    let s = sandbox.json("a.json");
    let starts = s["starts"].as_array().unwrap();
    let guesses: Vec<&str> = starts.iter().map(|g| g["guess"].as_str().unwrap()).collect();
    // The pillar stands on z = 0 below the start (z = 1): no room under it.
    assert_eq!(
        guesses,
        [
            "bang-bang (the seed guess)",
            "detour: obstacle 0 left",
            "detour: obstacle 0 right",
            "detour: obstacle 0 over"
        ]
    );
    let chosen = s["chosen_start"].as_u64().unwrap() as usize;
    let cost = |i: usize| starts[i]["cost"].as_f64().unwrap();
    for i in 0..starts.len() {
        assert!(cost(chosen) <= cost(i) * (1.0 + 1e-6), "start {i} is cheaper than the chosen {chosen}");
    }
    assert!(cost(2) > 1.2 * cost(0), "passing on the far side costs more: {} vs {}", cost(2), cost(0));
    assert_eq!(s["path_clearance"], starts[chosen]["path_clearance"]);
    // Without multi-start the same optimum (the seed guess is the first start).
    sandbox.plan(&["--config", config, "-q", "--out", "seed.csv"]).expect_code(0);
    assert_eq!(sandbox.read("seed.csv"), sandbox.read("a.csv"));
}

/// The `<polyline>`s in the path's colour with more than two points (the legend's samples
/// have two), in document order: the top view's path, the side view's, the speed.
fn path_polylines(svg: &str) -> Vec<Vec<(f64, f64)>> {
    let colour = plan::io::plot::PATH;
    let hex = format!("#{:02X}{:02X}{:02X}", colour.0, colour.1, colour.2);
    crate::common::svg_elements(svg, "polyline")
        .into_iter()
        .filter(|e| e.get("stroke") == hex)
        .map(|e| e.points())
        .filter(|p| p.len() > 2)
        .collect()
}

#[test]
fn the_3d_plot_has_a_top_view_a_side_view_and_the_speed_with_the_exact_path_projected() {
    use plan::io::plot::{LEGEND_SPEED, TITLE_SIDE, TITLE_SPEED, TITLE_TOP};
    let sandbox = Sandbox::new();
    let config = repo_file("configs/pillar_3d.toml");
    let run = sandbox.plan(&["--config", config.to_str().unwrap(), "-q", "--out", "p.csv", "--plot", "p.svg"]);
    run.expect_code(0).expect_no_panic();
    let svg = sandbox.read_string("p.svg");
    assert!(svg.trim_end().ends_with("</svg>"));
    for text in [TITLE_TOP, TITLE_SIDE, TITLE_SPEED, LEGEND_SPEED, "x [m]", "y [m]", "z [m]", "speed [m/s]"] {
        assert!(svg.contains(text), "the plot lacks `{text}`");
    }
    assert!(
        !svg.contains("NOT CONVERGED") && !svg.contains("max_speed"),
        "converged, and the pillar configures no speed limit"
    );
    let rows: Vec<Vec<f64>> = sandbox
        .read_string("p.csv")
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().unwrap_or(f64::NAN)).collect())
        .collect();
    let (n, dt, per) = (20, 0.25, 20);
    let paths = path_polylines(&svg);
    assert_eq!(paths.len(), 3, "top view, side view, speed");
    // The pillar [4, 6] × [-1, 1] × [0, 6] is drawn twice as a filled rectangle: its footprint
    // and its x–z side. Each fixes its view's map from metres to pixels; the path's projection
    // passes through every knot of the CSV under that map.
    let rects: Vec<_> =
        crate::common::svg_elements(&svg, "rect").into_iter().filter(|e| e.get("fill") == "#E8A27C").collect();
    assert_eq!(rects.len(), 2);
    for (view, (rect, path, (lo, hi), axis)) in
        [(&rects[0], &paths[0], (-1.0, 1.0), 1), (&rects[1], &paths[1], (0.0, 6.0), 2)].into_iter().enumerate()
    {
        let (x, y, w, h) = (rect.number("x"), rect.number("y"), rect.number("width"), rect.number("height"));
        let (sx, sy) = (w / 2.0, h / (hi - lo));
        assert!((sx - sy).abs() <= 1.0 / 2.0 + 1.0 / (hi - lo), "view {view}: equal scale, {sx} vs {sy} px/m");
        let pixel = |a: f64, b: f64| (x + sx * (a - 4.0), y + h - sy * (b - lo));
        assert_eq!(path.len(), n * per + 1, "view {view}: {per} points per interval and the last knot");
        for (k, row) in rows.iter().enumerate() {
            let (want, got) = (pixel(row[2], row[2 + axis]), path[k * per]);
            assert!(
                (want.0 - got.0).abs() <= 2.0 && (want.1 - got.1).abs() <= 2.0,
                "view {view}, knot {k}: pixel {got:?}, expected {want:?}"
            );
        }
    }
    // The speed: the same samples, plus each interval's lowest point where it is inside the
    // interval (found here from the CSV: v·u < 0 and |v·u| < |u|²·dt).
    let interior_minima = rows[..n]
        .iter()
        .filter(|r| {
            let (vu, uu) =
                ((0..3).map(|i| r[5 + i] * r[8 + i]).sum::<f64>(), (0..3).map(|i| r[8 + i].powi(2)).sum::<f64>());
            uu > 0.0 && -vu > 0.0 && -vu < uu * dt
        })
        .count();
    assert_eq!(paths[2].len(), n * per + 1 + interior_minima);
    assert!(paths[2].windows(2).all(|w| w[0].0 <= w[1].0), "the speed is drawn against time");
}

#[test]
fn the_3d_plot_is_staged_with_the_csv_and_refuses_to_overwrite_an_input() {
    let sandbox = Sandbox::new();
    let config = sandbox.write("pillar.toml", std::fs::read(repo_file("configs/pillar_3d.toml")).unwrap());
    // An output that is an input, or another output: exit 2 naming both, nothing written.
    for (plot, names) in [("pillar.toml", "--config"), ("p.csv", "--out")] {
        let run = sandbox.plan(&["--config", config.as_str(), "--out", "p.csv", "--plot", plot]);
        run.expect_code(2).expect_stderr_contains("--plot").expect_stderr_contains(names);
        assert_eq!(sandbox.entries(), ["pillar.toml"], "--plot {plot}");
    }
    // A plot that cannot be created fails before solving.
    let run = sandbox.plan(&["--config", config.as_str(), "--out", "p.csv", "--plot", "missing/p.svg"]);
    run.expect_code(2).expect_stderr_contains("the plot").expect_stderr_lacks("plan: 3D");
    assert_eq!(sandbox.entries(), ["pillar.toml"]);
    // A failed solve keeps the previous plot; with --write-failed it is drawn and says so.
    sandbox.write("fail.svg", "previous plot");
    let failing =
        ["--config", config.as_str(), "--set", "solver.max_iter=1", "--out", "fail.csv", "--plot", "fail.svg"];
    sandbox.plan(&failing).expect_code(1).expect_stderr_contains("nothing was written to fail.csv or fail.svg");
    assert_eq!(sandbox.read_string("fail.svg"), "previous plot");
    assert!(!sandbox.exists("fail.csv"));
    let mut anyway = failing.to_vec();
    anyway.push("--write-failed");
    sandbox.plan(&anyway).expect_code(1).expect_stderr_contains("the trajectory was written anyway (--write-failed)");
    assert!(sandbox.read_string("fail.svg").contains("NOT CONVERGED: MAX_ITERATIONS"));
    assert!(sandbox.exists("fail.csv"));
}

// ---------------------------------------------------------------------------------------------
// The hard limits in 3D (limits.max_velocity, max_speed, max_accel_norm): derivatives, then
// through the binary.
// ---------------------------------------------------------------------------------------------

/// The pillar with every limit configured.
fn pillar_with_limits() -> Problem<3> {
    let mut p = pillar(CostScale::PerStep);
    p.limits = Limits {
        max_velocity: Some([2.5, 1.5, 0.75]),
        max_speed: Some(1.75),
        max_accel_norm: Some(2.25),
        max_jerk: None,
    };
    p
}

#[test]
fn the_3d_limit_rows_jacobian_and_lagrangian_hessian_match_finite_differences() {
    let mut rng = Rng(20261218);
    let mut short = pillar_with_limits();
    short.steps = 2;
    for p in [pillar_with_limits(), short] {
        let nlp = MultipleShooting::new(&p);
        let (n, dynamics) = (p.steps, 6 * (p.steps + 1));
        assert_eq!(nlp.constraints(), dynamics + 2 * n, "a speed row per knot 1..N, an accel row per control");
        // The limits add only the diagonals of v_1..v_{N−1} to the cost's pattern (every u_k and
        // x_N have theirs), after it, with no duplicate entry.
        let layout = plan::model::cost::HessianLayout::new::<3>(2, p.steps, p.samples_per_step);
        assert_eq!(nlp.hessian_nonzeros(), layout.rows.len() + 3 * (n - 1));
        let nnz = nlp.hessian_nonzeros();
        let (mut rows, mut cols) = (vec![0; nnz], vec![0; nnz]);
        nlp.hessian_structure(&mut rows, &mut cols);
        let mut entries: Vec<(i32, i32)> = rows.into_iter().zip(cols).collect();
        let cost: Vec<(i32, i32)> = layout.rows.iter().copied().zip(layout.cols.iter().copied()).collect();
        assert_eq!(entries[..cost.len()], cost[..]);
        entries.sort_unstable();
        entries.dedup();
        assert_eq!(entries.len(), nnz, "no duplicate Hessian entries");
        for inside in [true, false] {
            let z = random_point(&mut rng, &p, inside);
            let lambda: Vec<f64> = (0..nlp.constraints()).map(|_| rng.uniform(-3.0, 3.0)).collect();
            let failures = crate::common::lagrangian_derivative_failures(&nlp, &z, 0.7, &lambda);
            assert!(
                failures.is_empty(),
                "N = {n}, inside {inside}: {} mismatch(es), the first:\n{}",
                failures.len(),
                failures[..failures.len().min(5)].join("\n")
            );
            check_derivatives(&nlp, &z, &format!("3D pillar with limits, N = {n}, inside {inside}"));
            // The rows are |v_k|²/s² and |u_k|²/a², written out here.
            let g = crate::common::nlp_constraints(&nlp, &z);
            let sq = |at: usize| (0..3).map(|i| z[at + i] * z[at + i]).sum::<f64>();
            for k in 1..=n {
                let want = sq(state_index::<3>(2, k) + 3) / (1.75 * 1.75);
                assert!((g[dynamics + k - 1] - want).abs() <= 1e-14 * want.max(1.0), "speed row of knot {k}");
            }
            for k in 0..n {
                let want = sq(control_index::<3>(2, k)) / (2.25 * 2.25);
                assert!((g[dynamics + n + k] - want).abs() <= 1e-14 * want.max(1.0), "accel row of control {k}");
            }
        }
        // The velocity box bounds v_1..v_N (not x_0, fixed by the initial condition), nothing else.
        let (mut lower, mut upper) = (vec![0.0; p.variables()], vec![0.0; p.variables()]);
        nlp.variable_bounds(&mut lower, &mut upper);
        for k in 0..=n {
            let x = state_index::<3>(2, k);
            for i in 0..3 {
                assert_eq!((lower[x + i], upper[x + i]), (-1e19, 1e19), "positions stay free");
                let want = if k == 0 { 1e19 } else { [2.5, 1.5, 0.75][i] };
                assert_eq!((lower[x + 3 + i], upper[x + 3 + i]), (-want, want), "v_{k}[{i}]");
            }
        }
        let (mut gl, mut gu) = (vec![0.0; nlp.constraints()], vec![0.0; nlp.constraints()]);
        nlp.constraint_bounds(&mut gl, &mut gu);
        assert!(gl[..dynamics].iter().chain(&gu[..dynamics]).all(|&b| b == 0.0));
        assert!(gl[dynamics..].iter().all(|&l| l <= -1e19) && gu[dynamics..].iter().all(|&u| u == 1.0));
    }
    // The limits' curvature, written out: H(λ) − H(0) is λ_k·2/s² on the diagonal of v_k and
    // λ·2/a² on that of u_k (the dynamics rows' multipliers add nothing: they are linear), so the
    // checks above are not passing on a Hessian that ignores λ.
    let p = pillar_with_limits();
    let nlp = MultipleShooting::new(&p);
    let z = random_point(&mut rng, &p, false);
    let lambda: Vec<f64> = (0..nlp.constraints()).map(|_| rng.uniform(-3.0, 3.0)).collect();
    let (with, without) = (
        crate::common::full_lagrangian_hessian(&nlp, &z, 0.7, &lambda),
        crate::common::full_lagrangian_hessian(&nlp, &z, 0.7, &vec![0.0; lambda.len()]),
    );
    let (n, dynamics) = (p.steps, 6 * (p.steps + 1));
    let mut want = vec![0.0; p.variables()];
    for k in 1..=n {
        for i in 0..3 {
            want[state_index::<3>(2, k) + 3 + i] = lambda[dynamics + k - 1] * 2.0 / (1.75 * 1.75);
        }
    }
    for k in 0..n {
        for i in 0..3 {
            want[control_index::<3>(2, k) + i] = lambda[dynamics + n + k] * 2.0 / (2.25 * 2.25);
        }
    }
    for r in 0..p.variables() {
        for c in 0..p.variables() {
            let expected = if r == c { want[r] } else { 0.0 };
            let got = with[r][c] - without[r][c];
            assert!((got - expected).abs() <= 1e-12 * (1.0 + without[r][c].abs()), "({r},{c}): {got} vs {expected}");
        }
    }
    // Without limits the NLP is the one 3D solved before: no rows, the cost's Hessian pattern.
    let plain = pillar(CostScale::PerStep);
    let nlp = MultipleShooting::new(&plain);
    assert_eq!(
        (nlp.constraints(), nlp.hessian_nonzeros()),
        (6 * 21, plan::model::cost::HessianLayout::new::<3>(2, 20, 1).rows.len())
    );
}

#[test]
fn ipopts_derivative_checker_finds_no_error_in_3d_with_the_limits() {
    // The checker's scene of `ipopts_derivative_checker_finds_no_error_in_3d`, from a point near
    // the origin with moderate, nonzero velocities and controls, so no limit row is flat.
    let mut p = pillar_with_limits();
    p.start[0] = [0.0; 3];
    p.goal[0] = [1.0, 0.5, 0.3];
    p.obstacles = vec![
        Aabb { min: [-0.08, -0.05, -0.06], max: [0.9, 0.7, 0.8] },
        Aabb { min: [-1.0, 0.03, -0.5], max: [-0.02, 1.0, 0.5] },
    ];
    p.weights.obstacle = 5.0;
    p.weights.terminal = 6.0;
    let nlp = MultipleShooting::new(&p);
    let mut rng = Rng(29);
    let mut z = vec![0.0; p.variables()];
    for k in 0..=p.steps {
        let x = state_index::<3>(2, k);
        for i in 0..3 {
            z[x + i] = rng.uniform(-0.1, 0.1);
            z[x + 3 + i] = rng.uniform(-1.0, 1.0);
            if k < p.steps {
                z[control_index::<3>(2, k) + i] = rng.uniform(-1.0, 1.0);
            }
        }
    }
    assert_ipopt_derivative_checker_passes(&derivative_checker_problem(), &nlp, &mut z);
}

/// Relative tolerance of a held limit (the README's, `plan::model::limits::LIMIT_TOLERANCE`).
const LIMIT_TOLERANCE: f64 = 1e-6;

/// The largest values over the exact path of a 3D trajectory CSV, measured here independently
/// of plan: per-axis |v| and the speed at the knots and at 200 points inside every interval
/// (v(τ) = v_k + u_k τ), per-axis |a| and |a| of the controls (constant on each interval).
struct PathMaxima {
    velocity: [f64; 3],
    knot_speed: f64,
    sampled_speed: f64,
    accel: [f64; 3],
    accel_norm: f64,
}

fn path_maxima(rows: &[Vec<f64>], dt: f64) -> PathMaxima {
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let mut m =
        PathMaxima { velocity: [0.0; 3], knot_speed: 0.0, sampled_speed: 0.0, accel: [0.0; 3], accel_norm: 0.0 };
    for (k, row) in rows.iter().enumerate() {
        let v = [row[5], row[6], row[7]];
        m.knot_speed = m.knot_speed.max(norm(v));
        for (most, c) in m.velocity.iter_mut().zip(v) {
            *most = most.max(c.abs());
        }
        if k + 1 == rows.len() {
            break;
        }
        let u = [row[8], row[9], row[10]];
        m.accel_norm = m.accel_norm.max(norm(u));
        for (most, c) in m.accel.iter_mut().zip(u) {
            *most = most.max(c.abs());
        }
        for j in 0..=200 {
            let tau = dt * j as f64 / 200.0;
            let w: [f64; 3] = std::array::from_fn(|i| v[i] + u[i] * tau);
            m.sampled_speed = m.sampled_speed.max(norm(w));
            for (most, c) in m.velocity.iter_mut().zip(w) {
                *most = most.max(c.abs());
            }
        }
    }
    m
}

fn read_rows(sandbox: &Sandbox, name: &str) -> Vec<Vec<f64>> {
    let text = sandbox.read_string(name);
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("k,t,px,py,pz,vx,vy,vz,ax,ay,az"));
    lines.map(|l| l.split(',').map(|c| if c.is_empty() { f64::NAN } else { c.parse().unwrap() }).collect()).collect()
}

fn json_number(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn json_triple(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    assert_eq!(a.len(), 3, "{v}");
    [json_number(&a[0]), json_number(&a[1]), json_number(&a[2])]
}

/// `a` equals `b` to 1e-12 relative (the CSV's numbers against the summary's).
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

/// Plans the pillar with `sets`, exit 0; the CSV rows and the summary.
fn pillar_run(sandbox: &Sandbox, sets: &[&str]) -> (Vec<Vec<f64>>, serde_json::Value) {
    let config = repo_file("configs/pillar_3d.toml");
    let mut args = vec!["--config", config.to_str().unwrap(), "-q", "--out", "t.csv", "--summary", "s.json"];
    for s in sets {
        args.extend(["--set", s]);
    }
    sandbox.plan(&args).expect_code(0).expect_no_panic();
    (read_rows(sandbox, "t.csv"), sandbox.json("s.json"))
}

#[test]
fn every_limit_is_active_in_3d_and_the_exact_path_keeps_it() {
    let dt = 0.25;
    // Unlimited, the pillar's optimum (in its room) peaks at 3.10, 1.21, 0.153 m/s per axis.
    let sandbox = Sandbox::new();
    let (rows, summary) = pillar_run(&sandbox, &[]);
    let free = path_maxima(&rows, dt);
    let names = |s: &serde_json::Value| s["limits"].as_object().unwrap().keys().cloned().collect::<Vec<_>>();
    assert_eq!(names(&summary), ["max_accel"], "only the configured limits are reported");
    let (speed, velocity, accel_norm) = (2.8, [2.8, 0.9, 0.12], 2.0);
    assert!(free.knot_speed > speed * 1.05, "{}", free.knot_speed);
    assert!((0..3).all(|i| free.velocity[i] > velocity[i] * 1.05), "{:?}", free.velocity);
    assert!(free.accel_norm > accel_norm * 1.05, "{}", free.accel_norm);
    let all = ["limits.max_speed=2.8", "limits.max_velocity=[2.8,0.9,0.12]", "limits.max_accel_norm=2"];
    // All three at once, over 5.4 s (at 5 s the three together leave the goal 0.09 m off).
    let together = [all[0], all[1], all[2], "horizon.dt=0.27"];
    for sets in [&all[0..1], &all[1..2], &all[2..3], &together[..]] {
        let sandbox = Sandbox::new();
        let (rows, summary) = pillar_run(&sandbox, sets);
        let what = format!("{sets:?}");
        let dt = rows[1][1];
        let m = path_maxima(&rows, dt);
        let limits = &summary["limits"];
        assert_eq!((&summary["converged"], &summary["goal_reached"]), (&true.into(), &true.into()), "{what}");
        assert_eq!(summary["collision_free"], true, "{what}");
        // |v(t)| is convex on each interval: no sample inside one beats the knots.
        assert!(m.sampled_speed <= m.knot_speed * (1.0 + 1e-12), "{what}: {} > {}", m.sampled_speed, m.knot_speed);
        let reached = json_triple(&limits["max_accel"]["reached_per_axis"]);
        assert!((0..3).all(|i| close(reached[i], m.accel[i])), "{what}: {reached:?} vs {:?}", m.accel);
        let mut configured = vec!["max_accel"];
        if sets.contains(&all[0]) {
            configured.push("max_speed");
            let entry = &limits["max_speed"];
            assert_eq!(json_number(&entry["limit"]), speed);
            assert!(close(json_number(&entry["reached"]), m.knot_speed), "{what}: {entry}");
            assert!(m.sampled_speed <= speed * (1.0 + LIMIT_TOLERANCE), "{what}: |v| = {}", m.sampled_speed);
            assert!(m.knot_speed >= speed * (1.0 - 1e-4), "{what}: max_speed is not active ({})", m.knot_speed);
        }
        if sets.contains(&all[1]) {
            configured.push("max_velocity");
            let entry = &limits["max_velocity"];
            assert_eq!(json_triple(&entry["limit_per_axis"]), velocity);
            let reached = json_triple(&entry["reached_per_axis"]);
            let mut fraction = 0.0f64;
            for i in 0..3 {
                // Linear between knots: the samples inside the intervals add nothing to the knots'.
                assert!(close(reached[i], m.velocity[i]), "{what}: axis {i}: {} vs {}", reached[i], m.velocity[i]);
                assert!(m.velocity[i] <= velocity[i] * (1.0 + LIMIT_TOLERANCE), "{what}: |v_{i}| = {}", m.velocity[i]);
                fraction = fraction.max(m.velocity[i] / velocity[i]);
            }
            assert!(fraction >= 1.0 - 1e-4, "{what}: max_velocity is not active ({fraction})");
            assert!(close(json_number(&entry["fraction"]), fraction), "{what}");
        }
        if sets.contains(&all[2]) {
            configured.push("max_accel_norm");
            let entry = &limits["max_accel_norm"];
            assert_eq!(json_number(&entry["limit"]), accel_norm);
            assert!(close(json_number(&entry["reached"]), m.accel_norm), "{what}: {entry}");
            // Constant on each interval: the controls are the whole path's accelerations.
            assert!(m.accel_norm <= accel_norm * (1.0 + LIMIT_TOLERANCE), "{what}: |a| = {}", m.accel_norm);
            assert!(m.accel_norm >= accel_norm * (1.0 - 1e-4), "{what}: max_accel_norm is not active");
        }
        configured.sort_unstable();
        assert_eq!(names(&summary), configured, "{what}");
        for name in &configured {
            assert_eq!(limits[name]["held"], true, "{what}: {name}");
            assert_eq!(json_number(&limits[name]["relative_tolerance"]), LIMIT_TOLERANCE);
        }
        // The CSV is still the exact motion of its controls from the start.
        for k in 0..rows.len() - 1 {
            for i in 0..3 {
                let (p, v, a) = (rows[k][2 + i], rows[k][5 + i], rows[k][8 + i]);
                assert!((rows[k + 1][2 + i] - (p + v * dt + 0.5 * a * dt * dt)).abs() < 1e-12, "{what}: row {k}");
                assert!((rows[k + 1][5 + i] - (v + a * dt)).abs() < 1e-12, "{what}: row {k}");
            }
        }
    }
}

/// Ipopt stopped at its starting point (tolerances loosened until the bang-bang guess counts as
/// optimal): a converged 3D result beyond limits.max_speed is exit 4, named on stderr, and the
/// summary's `limits` says it did not hold.
#[test]
fn a_converged_3d_result_beyond_a_limit_is_exit_4_and_says_so() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/pillar_3d.toml");
    let mut args = vec!["--config", config.to_str().unwrap(), "--set", "limits.max_speed=2.5"];
    args.extend(CONVERGE_AT_THE_START);
    args.extend(["--out", "t.csv", "--summary", "s.json"]);
    let run = sandbox.plan(&args);
    run.expect_code(4)
        .expect_no_panic()
        .expect_stderr_contains("plan: error: limits.max_speed: the exact path reaches ");
    let summary = sandbox.json("s.json");
    assert_eq!((&summary["converged"], &summary["exit_code"]), (&true.into(), &4.into()));
    assert_eq!(summary["limits"]["max_speed"]["held"], false);
    let m = path_maxima(&read_rows(&sandbox, "t.csv"), 0.25);
    assert!(m.knot_speed > 2.5 * 1.5, "the bang-bang guess is far beyond the limit: {}", m.knot_speed);
    assert!(close(json_number(&summary["limits"]["max_speed"]["reached"]), m.knot_speed));
}

#[test]
fn a_3d_start_velocity_beyond_a_limit_is_exit_2_naming_the_key_with_nothing_written() {
    let config = repo_file("configs/pillar_3d.toml");
    let cases: &[(&[&str], &str, &str)] = &[
        (
            &["start.velocity=[1,2,2]", "limits.max_speed=2.9"],
            "limits.max_speed",
            "start.velocity [1.0, 2.0, 2.0] already exceeds it (speed 3 m/s > 2.9 m/s)",
        ),
        (
            &["start.velocity=[0,0,-1]", "limits.max_velocity=[3,3,0.5]"],
            "limits.max_velocity",
            "(largest velocity component 1 m/s > 0.5 m/s)",
        ),
        (&["limits.max_velocity=[1,1]"], "limits.max_velocity", "an array [vx, vy, vz] of three numbers > 0"),
        (&["limits.max_accel_norm=0"], "limits.max_accel_norm", "0 is out of range"),
    ];
    for (sets, key, message) in cases {
        let sandbox = Sandbox::new();
        let mut args = vec!["--config", config.to_str().unwrap(), "--out", "t.csv", "--summary", "s.json"];
        for s in *sets {
            args.extend(["--set", s]);
        }
        sandbox
            .plan(&args)
            .expect_code(2)
            .expect_no_panic()
            .expect_stderr_contains(key)
            .expect_stderr_contains(message);
        assert!(sandbox.entries().is_empty(), "{sets:?} wrote {:?}", sandbox.entries());
    }
}

#[test]
fn the_3d_plot_draws_the_speed_limit() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/pillar_3d.toml");
    let args = ["--config", config.to_str().unwrap(), "-q", "--set", "limits.max_speed=2.8", "--out", "p.csv"];
    sandbox.plan(&[&args[..], &["--plot", "p.svg"]].concat()).expect_code(0);
    assert!(sandbox.read_string("p.svg").contains("max_speed = 2.800 m/s"), "the limit in the speed panel's legend");
}

/// The 3D CSV's rows as numbers (NaN for the last row's empty controls).
fn rows_3d(text: &str) -> Vec<Vec<f64>> {
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("k,t,px,py,pz,vx,vy,vz,ax,ay,az"));
    lines.map(|l| l.split(',').map(|c| if c.is_empty() { f64::NAN } else { c.parse().unwrap() }).collect()).collect()
}

/// J of the pillar (configs/pillar_3d.toml) on 3D CSV rows with S penalty samples per interval,
/// from the README's formula: the knots p_1..p_N and, between them, the exact motion at
/// τ = j·dt/S (j = 1..S−1), each sample weighted w_o/S; σ(z) = ln(1 + e^{αz})/α.
fn pillar_cost(rows: &[Vec<f64>], samples: usize) -> f64 {
    let (dt, alpha, n) = (0.25, 10.0, rows.len() - 1);
    // The pillar [4, 6] × [−1, 1] × [0, 6] stands on the room's floor z = 0 and goes through its
    // ceiling z = 4 (configs/pillar_3d.toml's [workspace]): the penalty sees it mirrored through
    // both, z from 0 − (6 − 0) = −6 to 4 + (4 − 0) = 8 (docs/formulation.md).
    let (lo, hi) = ([4.0, -1.0, -6.0], [6.0, 1.0, 8.0]);
    let sigma = |z: f64| (alpha * z).exp().ln_1p() / alpha;
    let penalty = |q: [f64; 3]| (0..3).map(|i| sigma(q[i] - lo[i]) * sigma(hi[i] - q[i])).product::<f64>();
    let u = |k: usize| [rows[k][8], rows[k][9], rows[k][10]];
    let control: f64 = (0..n).map(|k| u(k).iter().map(|a| a * a).sum::<f64>()).sum();
    let smoothness: f64 = (1..n).map(|k| (0..3).map(|i| (u(k)[i] - u(k - 1)[i]).powi(2)).sum::<f64>()).sum();
    let goal = [10.0, 1.0, 1.5, 0.0, 0.0, 0.0];
    let terminal: f64 = (0..6).map(|c| (rows[n][2 + c] - goal[c]).powi(2)).sum();
    let mut obstacle = 0.0;
    for r in &rows[..n] {
        for j in 1..=samples {
            let tau = j as f64 * dt / samples as f64;
            obstacle += penalty(std::array::from_fn(|i| r[2 + i] + r[5 + i] * tau + 0.5 * r[8 + i] * tau * tau));
        }
    }
    0.1 * control + 0.5 * smoothness + 600.0 * terminal + 500.0 / samples as f64 * obstacle
}

/// Each row's state is the exact motion of the previous row's under its control, within the bounds.
fn assert_exact_3d_motion(rows: &[Vec<f64>], dt: f64) {
    for k in 0..rows.len() - 1 {
        let (x, next) = (&rows[k], &rows[k + 1]);
        for i in 0..3 {
            let (p, v, a) = (x[2 + i], x[5 + i], x[8 + i]);
            assert!((next[2 + i] - (p + v * dt + 0.5 * a * dt * dt)).abs() < 1e-12, "row {k} axis {i}");
            assert!((next[5 + i] - (v + a * dt)).abs() < 1e-12, "row {k} axis {i}");
            assert!(a.abs() <= [3.0, 3.0, 2.0][i] + 1e-9, "row {k} axis {i}: |a| = {a}");
        }
    }
}

#[test]
fn penalty_samples_between_knots_work_in_3d_through_the_binary() {
    // penalty.samples_per_step = 4 on the pillar: the plan converges, its motion is exact, and the
    // summary's cost is J with the in-between samples (independent formula above), not the
    // knot-only J.
    let sandbox = Sandbox::new();
    let config = repo_file("configs/pillar_3d.toml");
    let (out, summary) = (sandbox.file("p.csv"), sandbox.file("p.json"));
    let args = ["--config", config.to_str().unwrap(), "--out", &out, "--summary", &summary];
    let run = sandbox.plan(&[&args[..], &["--set", "penalty.samples_per_step=4"]].concat());
    run.expect_code(0).expect_no_panic();
    let rows = rows_3d(&sandbox.read_string("p.csv"));
    assert_eq!(rows.len(), 21);
    assert_exact_3d_motion(&rows, 0.25);
    let s = sandbox.json("p.json");
    assert_eq!((s["dimension"].as_u64(), s["converged"].as_bool()), (Some(3), Some(true)), "{s:#}");
    let cost = s["cost"].as_f64().unwrap();
    let (sampled, knots) = (pillar_cost(&rows, 4), pillar_cost(&rows, 1));
    assert!((cost - sampled).abs() <= 1e-9 * sampled, "cost {cost}, J with 4 samples {sampled}");
    assert!((sampled - knots).abs() > 1e-6 * sampled, "the samples change J here: {sampled} vs {knots}");
    // S = 1 is the configured plan, bit for bit.
    let plain = sandbox.plan(&[&args[..], &["--set", "penalty.samples_per_step=1"]].concat());
    plain.expect_code(0);
    let again = sandbox.plan(&["--config", config.to_str().unwrap(), "--out", &sandbox.file("q.csv")]);
    again.expect_code(0);
    assert_eq!(sandbox.read("p.csv"), sandbox.read("q.csv"));
}

#[test]
fn single_shooting_works_in_3d_through_the_binary_and_finds_multiple_shootings_optimum() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/pillar_3d.toml");
    let base = ["--config", config.to_str().unwrap()];
    let (ms, ss) = (sandbox.file("ms.csv"), sandbox.file("ss.csv"));
    sandbox.plan(&[&base[..], &["--out", &ms]].concat()).expect_code(0);
    let run = sandbox.plan(
        &[
            &base[..],
            &["--out", &ss, "--summary", &sandbox.file("ss.json"), "--set", "solver.formulation=\"single-shooting\""],
        ]
        .concat(),
    );
    run.expect_code(0).expect_no_panic();
    let (a, b) = (rows_3d(&sandbox.read_string("ms.csv")), rows_3d(&sandbox.read_string("ss.csv")));
    assert_exact_3d_motion(&b, 0.25);
    let gap = a
        .iter()
        .zip(&b)
        .flat_map(|(x, y)| x[2..8].iter().zip(&y[2..8]).map(|(p, q)| (p - q).abs()))
        .fold(0.0f64, f64::max);
    assert!(gap < 1e-5, "single and multiple shooting differ by {gap} m (or m/s)");
    let s = sandbox.json("ss.json");
    let cost = s["cost"].as_f64().unwrap();
    assert!((cost - pillar_cost(&b, 1)).abs() <= 1e-9 * cost, "{s:#}");
    // More steps than single shooting's dense Hessian allows: exit 2 naming the key, as in 2D.
    let long = sandbox.plan(
        &[
            &base[..],
            &[
                "--out",
                &sandbox.file("l.csv"),
                "--set",
                "horizon.steps=501",
                "--set",
                "solver.formulation=\"single-shooting\"",
            ],
        ]
        .concat(),
    );
    long.expect_code(2).expect_stderr_contains("solver.formulation");
    assert!(!sandbox.exists("l.csv"));
}
