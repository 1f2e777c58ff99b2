//! `limits.max_speed` with jerk and snap input and `limits.max_accel_norm` with snap (issue 21):
//! the norm limits held on the continuous path through the Bézier control points of each step.
//! Through the binary, the plans are read from the written Crazyflie export (the polynomial per
//! piece, evaluated here by Horner's rule as the Crazyflie loader does) and from the
//! `--sample-dt` rows, never from plan's own functions: the limit holds at every sample, it is
//! active (the same scene without it exceeds it, and the plan reaches it within a few per cent),
//! and the summary reports the sampled maximum. Through the library: the rows' Jacobian and the
//! Hessian of the Lagrangian against central differences and Ipopt's derivative checker.

use crate::common::harness::{Csv, Sandbox};
use crate::common::scenarios::CHAIN_LAB;
use crate::common::{Rng, assert_ipopt_derivative_checker_passes, derivative_checker_problem};
use plan::model::kinematics::Input;
use plan::model::problem::Problem;
use plan::transcription::nlp::{MultipleShooting, Nlp};

/// A 2D scene with jerk input: a box beside the straight line, no per-axis velocity limit (the
/// unlimited plan reaches 1.72 m/s with jerk, 2.02 m/s with snap, and 0.96 m/s² with snap).
fn scene() -> String {
    let room = CHAIN_LAB.find("[workspace]").expect("the lab scene's room");
    format!("{}[export]\naltitude = 1.0\n", CHAIN_LAB[..room].replace("max_velocity = [1.6, 1.6]\n", ""))
}

const MAX_SPEED: f64 = 1.4;
const MAX_ACCEL_NORM: f64 = 0.75;

/// The m-th derivative of the ascending polynomial `c` at t (Horner's rule from the highest).
fn derivative_at(c: &[f64], m: usize, t: f64) -> f64 {
    let mut d = c.to_vec();
    for _ in 0..m {
        d = (1..d.len()).map(|i| i as f64 * d[i]).collect();
    }
    d.iter().rev().fold(0.0, |x, &a| x * t + a)
}

/// The largest |velocity| and |acceleration| (Euclidean, x and y) of a 33-column Crazyflie file
/// at 1000 points of every piece.
fn export_maxima(bytes: &[u8]) -> (f64, f64) {
    let csv = Csv::parse(bytes);
    assert_eq!((csv.header.len(), csv.header[0].as_str()), (33, "Duration"));
    let (mut speed, mut accel) = (0.0f64, 0.0f64);
    for r in 0..csv.rows.len() {
        let row = csv.row(r);
        let (duration, x, y) = (row[0], &row[1..9], &row[9..17]);
        for i in 0..=1000 {
            let t = duration * i as f64 / 1000.0;
            speed = speed.max(derivative_at(x, 1, t).hypot(derivative_at(y, 1, t)));
            accel = accel.max(derivative_at(x, 2, t).hypot(derivative_at(y, 2, t)));
        }
    }
    (speed, accel)
}

/// The largest |v| and |a| over the `--sample-dt` rows.
fn sampled_maxima(csv: &Csv) -> (f64, f64) {
    let column = |name: &str| csv.numbers(name).into_iter().map(|v| v.expect("a sample"));
    let norm = |x: &str, y: &str| column(x).zip(column(y)).fold(0.0f64, |m, (x, y)| m.max(x.hypot(y)));
    (norm("vx", "vy"), norm("ax", "ay"))
}

/// Plans `SCENE` with `input` and the extra `--set`s, writing the export and 0.01 s samples;
/// returns the export's maxima, the samples' maxima, the number of samples and the summary.
fn plan(sandbox: &Sandbox, input: &str, sets: &[String]) -> ((f64, f64), (f64, f64), usize, serde_json::Value) {
    let config = sandbox.write("scene.toml", scene());
    let mut args: Vec<String> =
        ["--config", &config, "--set", &format!("model.input=\"{input}\"")].iter().map(|s| s.to_string()).collect();
    for set in sets {
        args.extend(["--set".to_string(), set.clone()]);
    }
    args.extend(
        ["--out", "d.csv", "--sample-dt", "0.01", "--export-crazyflie", "cf.csv", "--summary", "s.json", "-q"]
            .map(String::from),
    );
    sandbox.plan(&args).expect_code(0).expect_no_panic();
    let samples = Csv::parse(&sandbox.read("d.csv"));
    (export_maxima(&sandbox.read("cf.csv")), sampled_maxima(&samples), samples.rows.len(), sandbox.json("s.json"))
}

/// With jerk and with snap input `limits.max_speed` holds at every point of the exported
/// polynomials and of the dense samples, and is active: the same scene without the limit exceeds
/// it by over 20 %, the limited plan comes within 3 % of it. With snap `limits.max_accel_norm`
/// likewise (the unlimited snap plan reaches 0.96 m/s²). The summary reports each limit held at
/// the sampled maximum.
#[test]
fn the_norm_limits_hold_between_knots_and_are_active() {
    let sandbox = Sandbox::new();
    for input in ["jerk", "snap"] {
        let ((free_speed, free_accel), _, _, _) = plan(&sandbox, input, &[]);
        assert!(free_speed > 1.2 * MAX_SPEED, "{input}: the unlimited plan reaches only {free_speed} m/s");
        let mut sets = vec![format!("limits.max_speed={MAX_SPEED}")];
        if input == "snap" {
            assert!(free_accel > 1.2 * MAX_ACCEL_NORM, "snap: the unlimited plan reaches only {free_accel} m/s²");
            sets.push(format!("limits.max_accel_norm={MAX_ACCEL_NORM}"));
        }
        let ((speed, accel), (sampled_speed, sampled_accel), samples, summary) = plan(&sandbox, input, &sets);
        assert!(samples > 700, "{input}: {samples} samples of a 7.5 s plan");
        for (reached, what) in [(speed, "export"), (sampled_speed, "samples")] {
            assert!(reached <= MAX_SPEED + 1e-6, "{input} {what}: |v| reaches {reached} > {MAX_SPEED}");
        }
        assert!(speed >= 0.97 * MAX_SPEED, "{input}: the speed limit is not active ({speed})");
        let report = &summary["limits"]["max_speed"];
        assert_eq!(report["held"], true, "{input}: {report}");
        let reported = report["reached"].as_f64().unwrap();
        assert!((reported - speed).abs() <= 1e-4, "{input}: reported {reported}, sampled {speed}");
        if input == "snap" {
            for (reached, what) in [(accel, "export"), (sampled_accel, "samples")] {
                assert!(reached <= MAX_ACCEL_NORM + 1e-6, "snap {what}: |a| reaches {reached} > {MAX_ACCEL_NORM}");
            }
            assert!(accel >= 0.97 * MAX_ACCEL_NORM, "snap: the acceleration limit is not active ({accel})");
            let report = &summary["limits"]["max_accel_norm"];
            assert_eq!(report["held"], true, "snap: {report}");
            let reported = report["reached"].as_f64().unwrap();
            assert!((reported - accel).abs() <= 1e-4, "snap: reported {reported}, sampled {accel}");
        }
    }
}

/// The derivative-checker problem with `input`, both norm limits and a per-axis jerk limit.
fn limited(input: Input, steps: usize) -> Problem {
    let mut p = derivative_checker_problem();
    p.input = input;
    p.steps = steps;
    p.start = p.start.with_order(input.order());
    p.goal = p.goal.with_order(input.order());
    p.limits.max_speed = Some(1.25);
    p.limits.max_accel_norm = Some(0.8);
    p.limits.max_jerk = Some([4.0, 5.0]);
    p
}

/// The rows per step the Bézier points add: `max_speed` 1 (jerk) or 2 (snap), `max_accel_norm`
/// 1 with snap; the Jacobian and the Hessian of the Lagrangian (objective and every row, seeded
/// multipliers of both signs) against central differences at seeded random points; Ipopt's
/// second-order derivative checker at the starting point.
#[test]
fn the_norm_rows_derivatives_match_finite_differences_and_ipopts_checker() {
    let mut rng = Rng(2_026_122_521);
    for (input, extra_per_step) in [(Input::Jerk, 1), (Input::Snap, 3)] {
        for samples in [1, 3] {
            let mut p = limited(input, 3);
            p.samples_per_step = samples;
            let mut unlimited = p.clone();
            (unlimited.limits.max_speed, unlimited.limits.max_accel_norm) = (None, None);
            let nlp = MultipleShooting::new(&p);
            let knot_rows = 2 * p.steps;
            assert_eq!(
                nlp.constraints(),
                MultipleShooting::new(&unlimited).constraints() + knot_rows + extra_per_step * p.steps,
                "{input:?}"
            );
            for trial in 0..2 {
                let z: Vec<f64> = (0..nlp.variables()).map(|_| rng.uniform(-1.5, 1.5)).collect();
                let lambda: Vec<f64> = (0..nlp.constraints()).map(|_| rng.uniform(-3.0, 3.0)).collect();
                let failures = crate::common::lagrangian_derivative_failures(&nlp, &z, 0.7, &lambda);
                assert!(
                    failures.is_empty(),
                    "{input:?} S = {samples} #{trial}: {} mismatch(es), the first:\n{}",
                    failures.len(),
                    failures[..failures.len().min(5)].join("\n")
                );
            }
        }
        let p = limited(input, 12);
        let nlp = MultipleShooting::new(&p);
        assert_ipopt_derivative_checker_passes(&p, &nlp, &mut nlp.initial_guess());
    }
}
