//! The hard limits through the binary (`limits.max_velocity`, `max_speed`, `max_accel_norm`):
//! each is active on some scenario and the exact continuous path of the written CSV never exceeds
//! it (checked here from the CSV, sampling every interval, independently of plan's own report);
//! the summary's `limits` report the maxima the CSV shows; a violated limit of a converged result
//! is exit 4, never silent; bad values and a start velocity beyond a limit are exit 2 with nothing
//! written.

use crate::common::harness::{Csv, Sandbox, repo};
use crate::common::scenarios::{CONVERGE_AT_THE_START, config};

/// Relative tolerance of a held limit (the README's, `plan::model::limits::LIMIT_TOLERANCE`).
const TOLERANCE: f64 = 1e-6;

/// One scenario: the `--set` overrides on a shipped config and the limits it configures.
struct Scenario {
    config: &'static str,
    sets: &'static [&'static str],
    max_velocity: Option<[f64; 2]>,
    max_speed: Option<f64>,
    max_accel_norm: Option<f64>,
}

const SCENARIOS: &[Scenario] = &[
    Scenario { config: "speed_limit", sets: &[], max_velocity: None, max_speed: Some(3.5), max_accel_norm: None },
    Scenario {
        config: "default",
        sets: &["limits.max_velocity=[3.2,2.8]"],
        max_velocity: Some([3.2, 2.8]),
        max_speed: None,
        max_accel_norm: None,
    },
    Scenario {
        config: "default",
        sets: &["limits.max_accel_norm=2.5"],
        max_velocity: None,
        max_speed: None,
        max_accel_norm: Some(2.5),
    },
    Scenario {
        config: "default",
        sets: &["horizon.dt=0.3", "limits.max_speed=3.2", "limits.max_velocity=[3,2.5]", "limits.max_accel_norm=2"],
        max_velocity: Some([3.0, 2.5]),
        max_speed: Some(3.2),
        max_accel_norm: Some(2.0),
    },
    // The same with single shooting: the limits as rows on the rolled-out states.
    Scenario {
        config: "default",
        sets: &[
            "horizon.dt=0.3",
            "limits.max_speed=3.2",
            "limits.max_velocity=[3,2.5]",
            "limits.max_accel_norm=2",
            "solver.formulation=\"single-shooting\"",
        ],
        max_velocity: Some([3.0, 2.5]),
        max_speed: Some(3.2),
        max_accel_norm: Some(2.0),
    },
];

/// Largest values over the exact path of a trajectory CSV: per-axis |v| and |v| at the knots
/// and at 64 points inside every interval (v(τ) = v_k + u_k τ), per-axis |a| and |a| of the
/// controls. Returns (per-axis velocity, speed at knots, speed sampled, per-axis accel, accel norm).
fn exact_path_maxima(csv: &Csv, dt: f64) -> ([f64; 2], f64, f64, [f64; 2], f64) {
    let (states, controls) = csv.trajectory();
    let (mut velocity, mut knot_speed, mut sampled_speed) = ([0.0f64; 2], 0.0f64, 0.0f64);
    for x in &states {
        for i in 0..2 {
            velocity[i] = velocity[i].max(x[2 + i].abs());
        }
        knot_speed = knot_speed.max(x[2].hypot(x[3]));
    }
    let (mut accel, mut accel_norm) = ([0.0f64; 2], 0.0f64);
    for (k, u) in controls.iter().enumerate() {
        for i in 0..2 {
            accel[i] = accel[i].max(u[i].abs());
        }
        accel_norm = accel_norm.max(u[0].hypot(u[1]));
        for j in 0..=64 {
            let tau = dt * j as f64 / 64.0;
            let v = [states[k][2] + u[0] * tau, states[k][3] + u[1] * tau];
            sampled_speed = sampled_speed.max(v[0].hypot(v[1]));
            for i in 0..2 {
                velocity[i] = velocity[i].max(v[i].abs());
            }
        }
    }
    (velocity, knot_speed, sampled_speed, accel, accel_norm)
}

fn number(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn pair(v: &serde_json::Value) -> [f64; 2] {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    assert_eq!(a.len(), 2, "{v}");
    [number(&a[0]), number(&a[1])]
}

/// `a` equals `b` to 1e-12 relative (the CSV's numbers against the summary's).
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

fn run(scenario: &Scenario, sandbox: &Sandbox) -> (Csv, serde_json::Value) {
    let mut args = vec!["--config".to_string(), config(scenario.config), "--quiet".to_string()];
    for s in scenario.sets {
        args.extend(["--set".to_string(), s.to_string()]);
    }
    args.extend(["--out".into(), sandbox.file("t.csv"), "--summary".into(), sandbox.file("s.json")]);
    sandbox.plan(&args).expect_code(0).expect_no_panic();
    (Csv::trajectory_csv(&sandbox.read("t.csv")), sandbox.json("s.json"))
}

#[test]
fn every_limit_is_active_somewhere_and_the_exact_path_of_the_csv_keeps_it() {
    for scenario in SCENARIOS {
        let sandbox = Sandbox::new();
        let (csv, summary) = run(scenario, &sandbox);
        let what = format!("{} {:?}", scenario.config, scenario.sets);
        let dt = number(&summary["dt"]);
        let (velocity, knot_speed, sampled_speed, accel, accel_norm) = exact_path_maxima(&csv, dt);
        // Convexity of |v(t)| per interval: no sample inside an interval beats the knots.
        assert!(sampled_speed <= knot_speed * (1.0 + 1e-12), "{what}: {sampled_speed} > {knot_speed}");
        let limits = &summary["limits"];
        let requirements = &summary["requirements"];
        // max_accel is always reported, never a requirement.
        let reached = pair(&limits["max_accel"]["reached_per_axis"]);
        assert!(close(reached[0], accel[0]) && close(reached[1], accel[1]), "{what}: {reached:?} vs {accel:?}");
        assert!(requirements.get("max_accel").is_none(), "{what}");
        let mut configured = vec!["max_accel"];
        if let Some(bound) = scenario.max_velocity {
            configured.push("max_velocity");
            let entry = &limits["max_velocity"];
            assert_eq!(pair(&entry["limit_per_axis"]), bound, "{what}");
            let reached = pair(&entry["reached_per_axis"]);
            let mut fraction = 0.0f64;
            for i in 0..2 {
                assert!(
                    close(reached[i], velocity[i]),
                    "{what}: axis {i}: summary {} vs CSV {}",
                    reached[i],
                    velocity[i]
                );
                assert!(
                    velocity[i] <= bound[i] * (1.0 + TOLERANCE),
                    "{what}: |v_{i}| = {} > {}",
                    velocity[i],
                    bound[i]
                );
                fraction = fraction.max(velocity[i] / bound[i]);
            }
            assert!(fraction >= 1.0 - 1e-4, "{what}: max_velocity is not active ({fraction})");
            assert!(close(number(&entry["fraction"]), fraction), "{what}");
        }
        if let Some(s) = scenario.max_speed {
            configured.push("max_speed");
            let entry = &limits["max_speed"];
            assert_eq!(number(&entry["limit"]), s);
            assert!(close(number(&entry["reached"]), knot_speed), "{what}: {} vs {knot_speed}", entry["reached"]);
            assert!(sampled_speed <= s * (1.0 + TOLERANCE), "{what}: |v| = {sampled_speed} > {s}");
            assert!(knot_speed >= s * (1.0 - 1e-4), "{what}: max_speed is not active ({knot_speed})");
        }
        if let Some(a) = scenario.max_accel_norm {
            configured.push("max_accel_norm");
            let entry = &limits["max_accel_norm"];
            assert_eq!(number(&entry["limit"]), a);
            assert!(close(number(&entry["reached"]), accel_norm), "{what}: {} vs {accel_norm}", entry["reached"]);
            assert!(accel_norm <= a * (1.0 + TOLERANCE), "{what}: |a| = {accel_norm} > {a}");
            assert!(accel_norm >= a * (1.0 - 1e-4), "{what}: max_accel_norm is not active ({accel_norm})");
        }
        let names: Vec<&str> = limits.as_object().unwrap().keys().map(String::as_str).collect();
        let mut sorted = configured.clone();
        sorted.sort_unstable();
        assert_eq!(names, sorted, "{what}: exactly the configured limits are reported");
        for name in &configured {
            assert_eq!(limits[name]["held"], true, "{what}: {name}");
            assert_eq!(number(&limits[name]["relative_tolerance"]), TOLERANCE);
            if *name != "max_accel" {
                let r = &requirements[name];
                assert_eq!(r["asked_by"], format!("limits.{name}"), "{what}");
                assert_eq!((r["held"].as_bool(), r["bound"].as_str()), (Some(true), Some("<=")), "{what}");
                assert_eq!(number(&r["measured"]), number(&limits[name]["fraction"]), "{what}");
            }
        }
        assert_eq!(summary["goal_reached"], true, "{what}");
        assert_eq!(summary["collision_free"], true, "{what}");
    }
}

/// The speed limit changes the optimum: the unlimited seed peaks well above it.
#[test]
fn without_the_limit_the_seed_goes_faster() {
    let sandbox = Sandbox::new();
    let scenario = Scenario { config: "default", sets: &[], max_velocity: None, max_speed: None, max_accel_norm: None };
    let (csv, summary) = run(&scenario, &sandbox);
    let (_, knot_speed, ..) = exact_path_maxima(&csv, number(&summary["dt"]));
    assert!(knot_speed > 3.9, "{knot_speed}");
    assert_eq!(summary["limits"].as_object().unwrap().len(), 1, "max_accel only");
    assert_eq!(summary["requirements"], serde_json::json!({}));
}

/// Ipopt stopped at its starting point (tolerances loosened until the bang-bang guess counts as
/// optimal): a converged result beyond limits.max_speed is exit 4, named on stderr, in the summary.
#[test]
fn a_converged_result_beyond_a_limit_is_exit_4_and_says_so() {
    let sandbox = Sandbox::new();
    let default = config("default");
    let mut args = vec!["--config", &default, "--set", "limits.max_speed=2.5"];
    args.extend(CONVERGE_AT_THE_START);
    let (out, summary) = (sandbox.file("t.csv"), sandbox.file("s.json"));
    args.extend(["--out", &out, "--summary", &summary]);
    let run = sandbox.plan(&args);
    run.expect_code(4).expect_stderr_contains("plan: error: limits.max_speed: the exact path reaches ");
    let summary = sandbox.json("s.json");
    assert_eq!(summary["converged"], true);
    assert_eq!(summary["exit_code"], 4);
    assert_eq!(summary["limits"]["max_speed"]["held"], false);
    assert_eq!(summary["requirements"]["max_speed"]["held"], false);
    let (_, knot_speed, ..) = exact_path_maxima(&Csv::trajectory_csv(&sandbox.read("t.csv")), 0.25);
    assert!(knot_speed > 2.5 * 1.5, "the bang-bang guess is far beyond the limit: {knot_speed}");
    assert!(close(number(&summary["limits"]["max_speed"]["reached"]), knot_speed));
}

#[test]
fn bad_limit_values_and_a_start_beyond_a_limit_are_exit_2_with_nothing_written() {
    let cases: &[(&[&str], &str, &str)] = &[
        (&["limits.max_speed=0"], "limits.max_speed", "0 is out of range; it must be a number of m/s > 0"),
        (&["limits.max_speed=-1"], "limits.max_speed", "-1 is out of range"),
        (&["limits.max_accel_norm=0"], "limits.max_accel_norm", "0 is out of range; it must be a number of m/s² > 0"),
        (&["limits.max_accel_norm=-2.5"], "limits.max_accel_norm", "-2.5 is out of range"),
        (
            &["limits.max_velocity=[1,2,3]"],
            "limits.max_velocity",
            "has 3 values, but this is a 2D problem (start.position has 2 numbers); it must be a number > 0 or an array [vx, vy] of two numbers > 0",
        ),
        (&["limits.max_velocity=[1]"], "limits.max_velocity", "has 1 value, but this is a 2D problem"),
        (&["limits.max_velocity=[1,-1]"], "limits.max_velocity", "-1 is out of range"),
        (&["limits.max_velocity=0"], "limits.max_velocity", "0 is out of range"),
        (&["limits.max_velocity=\"fast\""], "limits.max_velocity", "is string;"),
        (&["limits.max_speed=\"fast\""], "limits.max_speed", ""),
        (
            &["start.velocity=[3,4]", "limits.max_speed=4.9"],
            "limits.max_speed",
            "start.velocity [3.0, 4.0] already exceeds it (speed 5 m/s > 4.9 m/s)",
        ),
        (
            &["start.velocity=[3,-4]", "limits.max_velocity=[5,3.5]"],
            "limits.max_velocity",
            "(largest velocity component 4 m/s > 3.5 m/s)",
        ),
        (&["limits.max_jerk=3"], "max_jerk", ""),
    ];
    for (sets, key, message) in cases {
        let sandbox = Sandbox::new();
        let mut args = vec!["--config".to_string(), config("default")];
        for s in *sets {
            args.extend(["--set".to_string(), s.to_string()]);
        }
        args.extend(["--out".into(), sandbox.file("t.csv"), "--summary".into(), sandbox.file("s.json")]);
        let run = sandbox.plan(&args);
        run.expect_code(2).expect_no_panic().expect_stderr_contains(key).expect_stderr_contains(message);
        assert!(sandbox.entries().is_empty(), "{sets:?} wrote {:?}", sandbox.entries());
    }
}

/// A limit in the config file (not `--set`) is located by line in the error.
#[test]
fn a_bad_limit_in_the_file_names_the_file_line_and_key() {
    let sandbox = Sandbox::new();
    let text = std::fs::read_to_string(repo().join("configs/speed_limit.toml"))
        .unwrap()
        .replace("max_speed = 3.5", "max_speed = -3.5");
    let path = sandbox.write("c.toml", text);
    let run = sandbox.plan(&["--config", &path, "--out", &sandbox.file("t.csv")]);
    run.expect_code(2).expect_stderr_contains("c.toml: limits.max_speed (line 17, column 13): -3.5 is out of range");
    assert!(!sandbox.exists("t.csv"));
}

/// `--print-config` writes the limits, and the printed file solves the same problem.
#[test]
fn print_config_writes_the_limits_back() {
    let sandbox = Sandbox::new();
    let run = sandbox.plan(&[
        "--config",
        &config("speed_limit"),
        "--set",
        "limits.max_velocity=[3,2.5]",
        "--set",
        "limits.max_accel_norm=2",
        "--print-config",
    ]);
    run.expect_code(0);
    let text = run.stdout_string();
    assert!(
        text.contains(
            "[limits]\nmax_accel = [3.0, 3.0]\nmax_velocity = [3.0, 2.5]\nmax_speed = 3.5\nmax_accel_norm = 2.0\n"
        ),
        "{text}"
    );
    let unset = sandbox.plan(&["--config", &config("default"), "--print-config"]);
    assert!(unset.stdout_string().contains("# max_speed: not set"), "{}", unset.stdout_string());
}
