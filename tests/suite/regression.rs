//! Regression against the independent CasADi reference, and the physics of the written CSV:
//! dynamics x_{k+1} = A x_k + B u_k and the acceleration bounds to 1e-9.

use crate::common::harness::{Csv, Invocation, Sandbox, repo};
use crate::common::{plain_signed_distance, plain_step};
use plan::model::problem::Problem;

const REFERENCE: &str = "tests/reference/seed_default.csv";

/// Parses a plan CSV (header checked) into rows of 8 optional numbers.
fn read_csv(bytes: &[u8]) -> Vec<Vec<Option<f64>>> {
    let rows = Csv::trajectory_csv(bytes).optional_rows();
    assert!(rows.iter().all(|r| r.len() == 8), "every row has 8 fields");
    rows
}

fn solve_default() -> (Vec<u8>, serde_json::Value) {
    let sandbox = Sandbox::new();
    let (out, summary) = (sandbox.file("traj.csv"), sandbox.file("summary.json"));
    Invocation::new(&["--config", "configs/default.toml", "--quiet", "--out", &out, "--summary", &summary])
        .dir(repo())
        .run()
        .expect_code(0);
    (sandbox.read("traj.csv"), sandbox.json("summary.json"))
}

#[test]
fn default_config_matches_the_casadi_reference() {
    let (csv, summary) = solve_default();
    let ours = read_csv(&csv);
    let reference = read_csv(&std::fs::read(REFERENCE).unwrap());
    assert_eq!(ours.len(), 21);
    assert_eq!(ours.len(), reference.len());
    let (mut worst_position, mut worst_velocity, mut worst_accel) = (0.0f64, 0.0f64, 0.0f64);
    for (a, b) in ours.iter().zip(&reference) {
        assert_eq!(a[0], b[0], "k");
        assert!((a[1].unwrap() - b[1].unwrap()).abs() < 1e-12, "t");
        for c in 2..4 {
            worst_position = worst_position.max((a[c].unwrap() - b[c].unwrap()).abs());
        }
        for c in 4..6 {
            worst_velocity = worst_velocity.max((a[c].unwrap() - b[c].unwrap()).abs());
        }
        for c in 6..8 {
            match (a[c], b[c]) {
                (Some(x), Some(y)) => worst_accel = worst_accel.max((x - y).abs()),
                (None, None) => {}
                other => panic!("control presence differs: {other:?}"),
            }
        }
    }
    eprintln!("max |diff|: position {worst_position:e} m, velocity {worst_velocity:e} m/s, accel {worst_accel:e} m/s²");
    assert!(worst_position <= 1e-6, "positions differ by {worst_position:e} m");
    assert!(worst_velocity <= 1e-5, "velocities differ by {worst_velocity:e} m/s");
    assert!(worst_accel <= 1e-5, "accelerations differ by {worst_accel:e} m/s²");

    // The seed's published result.
    assert_eq!(summary["status"], "optimal");
    assert_eq!(summary["converged"], true);
    let terminal = summary["terminal_position_error"].as_f64().unwrap();
    assert!(terminal < 0.012, "terminal position error {terminal}");
    assert!(summary["knot_clearance"].as_f64().unwrap() > 0.0, "a knot is inside the obstacle");
    // The reference's cost, 12.378874 (CasADi 3.8.2 with Ipopt 3.14).
    let cost = summary["cost"].as_f64().unwrap();
    assert!((cost - 12.378874).abs() < 1e-6, "cost {cost}");
}

#[test]
fn written_csv_satisfies_dynamics_and_bounds() {
    let (csv, _) = solve_default();
    let rows = read_csv(&csv);
    let problem = Problem::seed();
    let state = |r: &[Option<f64>]| [r[2].unwrap(), r[3].unwrap(), r[4].unwrap(), r[5].unwrap()];
    assert_eq!(state(&rows[0]), <[f64; 4]>::try_from(problem.start.as_flattened()).unwrap().map(|v| v + 0.0));
    for k in 0..problem.steps {
        let u = [rows[k][6].unwrap(), rows[k][7].unwrap()];
        for (c, &a) in u.iter().enumerate() {
            assert!(a.abs() <= problem.max_accel[c] + 1e-9, "k = {k}: |u| = {a} exceeds the bound");
        }
        // A and B written out in the test (plan re-rolls its states with its own, so comparing
        // with plan::model::dynamics could not fail).
        let predicted = plain_step(problem.dt, state(&rows[k]), u);
        let next = state(&rows[k + 1]);
        for i in 0..4 {
            assert!((predicted[i] - next[i]).abs() <= 1e-9, "k = {k}, component {i}: {} vs {}", predicted[i], next[i]);
        }
        assert_eq!(rows[k][1].unwrap(), k as f64 * problem.dt);
    }
    assert!(rows[problem.steps][6].is_none() && rows[problem.steps][7].is_none());
    for row in &rows {
        let d = plain_signed_distance([row[2].unwrap(), row[3].unwrap()], &problem.obstacles[0]);
        assert!(d > 0.0, "knot inside the obstacle: {row:?}");
    }
}

#[test]
fn library_solve_agrees_with_the_binary() {
    let solution = plan::strategy::solve::solve_once(&Problem::seed(), &Default::default()).unwrap();
    assert!(solution.outcome.status.converged());
    let mut bytes = Vec::new();
    plan::io::output::write_csv(&mut bytes, &solution.trajectory).unwrap();
    let (csv, summary) = solve_default();
    assert_eq!(String::from_utf8(bytes).unwrap(), String::from_utf8(csv).unwrap());
    assert_eq!(summary["iterations"].as_u64().unwrap(), u64::from(solution.outcome.iterations));
    // Ipopt's objective and plan's recomputed cost terms agree.
    let diff = (solution.outcome.objective - solution.cost_terms.total()).abs();
    assert!(
        diff <= 1e-12 * solution.outcome.objective.abs(),
        "objective {} vs cost {}",
        solution.outcome.objective,
        solution.cost_terms.total()
    );
}

/// Every scenario config with a CasADi reference in tests/reference/ reproduces it: positions
/// within 1e-6 m (1e-5 m for the 60 m corner_cut flight and homotopy's bound-hugging path, where
/// Ipopt 3.11 and 3.14 stop 2–5e-6 apart at tol 1e-8), everything else within 1e-5.
#[test]
fn scenario_configs_match_their_references() {
    for (name, position_tol) in
        [("default", 1e-6), ("two_obstacles", 1e-6), ("other_goal", 1e-6), ("homotopy", 1e-5), ("corner_cut", 1e-5)]
    {
        let reference = if name == "default" { REFERENCE.to_string() } else { format!("tests/reference/{name}.csv") };
        let sandbox = Sandbox::new();
        let config = format!("configs/{name}.toml");
        let out = sandbox.file("traj.csv");
        Invocation::new(&["--config", &config, "--quiet", "--tol", "1e-5", "--compare", &reference, "--out", &out])
            .dir(repo())
            .run()
            .expect_code(0);
        let ours = read_csv(&sandbox.read("traj.csv"));
        let theirs = read_csv(&std::fs::read(&reference).unwrap());
        for (a, b) in ours.iter().zip(&theirs) {
            for c in 2..4 {
                let d = (a[c].unwrap() - b[c].unwrap()).abs();
                assert!(d <= position_tol, "{name}: position differs by {d:e} at k = {:?}", a[0]);
            }
        }
    }
}
