//! `--export-crazyflie` through the binary: the file is the Crazyswarm polynomial format (header,
//! 33 columns, one piece per interval) and, evaluated as the loader does (pieces found by their
//! summed durations, Horner's rule from the highest coefficient), reproduces the exact trajectory
//! of the `--out` CSV; the checks before solving (altitude, piece count), the rule that it is
//! written only with the trajectory, and its place among the other outputs; the same for a 3D
//! plan, whose z is the plan's own (a 3D config may not set export.altitude).

use crate::common::harness::{Csv, Sandbox};
use crate::common::plain_position_at;
use crate::common::scenarios::{config, seed_config};

/// The header `uploadTrajectory`'s CSV loader skips, spelled out.
const HEADER: &str = "Duration,x^0,x^1,x^2,x^3,x^4,x^5,x^6,x^7,y^0,y^1,y^2,y^3,y^4,y^5,y^6,y^7,\
z^0,z^1,z^2,z^3,z^4,z^5,z^6,z^7,yaw^0,yaw^1,yaw^2,yaw^3,yaw^4,yaw^5,yaw^6,yaw^7";

/// One piece as the loader reads a row: the duration and 8 coefficients per axis.
struct Piece {
    duration: f64,
    axes: [[f64; 8]; 4],
}

/// Horner's rule from the highest power, as the loader's `Polynomial.eval`.
fn horner(c: &[f64], t: f64) -> f64 {
    c.iter().rev().fold(0.0, |x, &a| x * t + a)
}

/// The coefficients of the derivative, ascending.
fn derivative(c: &[f64]) -> Vec<f64> {
    (1..c.len()).map(|i| i as f64 * c[i]).collect()
}

fn pieces(bytes: &[u8]) -> Vec<Piece> {
    let text = std::str::from_utf8(bytes).expect("UTF-8");
    assert_eq!(text.lines().next(), Some(HEADER), "header");
    let csv = Csv::parse(bytes);
    assert_eq!(csv.header.len(), 33);
    (0..csv.rows.len())
        .map(|r| {
            let row = csv.row(r);
            assert!(row.iter().all(|x| x.is_finite()), "row {r}: {row:?}");
            Piece { duration: row[0], axes: std::array::from_fn(|a| std::array::from_fn(|i| row[1 + 8 * a + i])) }
        })
        .collect()
}

/// The index of the piece in force at t and the time since it began, found as the loader finds
/// it: the first piece whose summed end lies beyond t.
fn locate(pieces: &[Piece], t: f64) -> (usize, f64) {
    let mut start = 0.0;
    for (k, p) in pieces.iter().enumerate() {
        if t < start + p.duration {
            return (k, t - start);
        }
        start += p.duration;
    }
    panic!("t = {t} is beyond the trajectory's {start} s")
}

/// Runs `plan ARGS --out t.csv --export-crazyflie cf.csv` in the sandbox.
fn export(sandbox: &Sandbox, config: &str, args: &[&str], code: i32) -> crate::common::harness::Run {
    let mut all = vec!["--config", config, "--out", "t.csv", "--export-crazyflie", "cf.csv", "-q"];
    all.extend_from_slice(args);
    let run = sandbox.plan(&all);
    run.expect_code(code).expect_no_panic();
    run
}

/// Position, velocity and acceleration of the exported polynomials at 20 001 times and every
/// knot match the exact motion of the CSV's states and controls to 1e-12; z and yaw are the
/// configured constants; the durations are dt and add up to the horizon.
#[test]
fn the_exported_polynomials_are_the_exact_trajectory() {
    let sandbox = Sandbox::new();
    for (name, args) in [
        ("default", vec!["--set", "export.altitude=1.25", "--set", "export.yaw=0.7"]),
        // corner_cut's exact path cuts the block's corner: only --write-failed exports it.
        ("corner_cut", vec!["--set", "export.altitude=0.5", "--write-failed"]),
        ("other_goal", vec!["--set", "export.altitude=2", "--set", "weights.scale=per-second"]),
    ] {
        export(&sandbox, &config(name), &args, 0);
        let (states, controls) = Csv::trajectory_csv(&sandbox.read("t.csv")).trajectory();
        let pieces = pieces(&sandbox.read("cf.csv"));
        let n = controls.len();
        assert_eq!(pieces.len(), n, "{name}: one piece per interval");
        let dt = pieces[0].duration;
        assert!(pieces[..n - 1].iter().all(|p| p.duration == dt), "{name}: every piece but the last lasts dt");
        assert!((pieces[n - 1].duration - dt).abs() <= 1e-12, "{name}: the last is dt up to the sum's rounding");
        // Summed in file order, as a loader sums them: exactly N·dt.
        let horizon: f64 = pieces.iter().fold(0.0, |s, p| s + p.duration);
        assert_eq!(horizon, n as f64 * dt, "{name}");
        let (altitude, yaw) = if name == "default" {
            (1.25, 0.7)
        } else if name == "corner_cut" {
            (0.5, 0.0)
        } else {
            (2.0, 0.0)
        };
        let mut times: Vec<f64> = (0..=20_000).map(|i| horizon * i as f64 / 20_001.0).collect();
        times.extend((0..n).map(|k| k as f64 * dt));
        let mut worst: f64 = 0.0;
        for t in times {
            // The exact motion on the piece the loader picks (at a knot, rounding may pick either
            // neighbour: position and velocity agree there, the acceleration jumps).
            let (k, tau) = locate(&pieces, t);
            let piece = &pieces[k];
            let tau_exact = t - k as f64 * dt;
            let exact = plain_position_at(&states[k..], &controls[k..], dt, tau_exact);
            let (v, u) = ([states[k][2], states[k][3]], controls[k]);
            for axis in 0..2 {
                let c = &piece.axes[axis];
                let dc = derivative(c);
                let errors = [
                    horner(c, tau) - exact[axis],
                    horner(&dc, tau) - (v[axis] + u[axis] * tau_exact),
                    horner(&derivative(&dc), tau) - u[axis],
                ];
                for e in errors {
                    worst = worst.max(e.abs());
                    assert!(e.abs() <= 1e-12, "{name}: axis {axis} at t = {t}: off by {e:e}");
                }
            }
            assert_eq!(horner(&piece.axes[2], tau), altitude, "{name}: z at t = {t}");
            assert_eq!(horner(&derivative(&piece.axes[2]), tau), 0.0);
            assert_eq!(horner(&piece.axes[3], tau), yaw, "{name}: yaw at t = {t}");
        }
        eprintln!("{name}: largest |exported − exact| over position, velocity, acceleration: {worst:e}");
        // Nothing is fitted: degrees 3..7 are zero, and the end of each piece is the next one's start.
        assert!(pieces.iter().all(|p| p.axes.iter().all(|c| c[3..].iter().all(|&x| x == 0.0))));
        for k in 0..n - 1 {
            for axis in 0..2 {
                let end = horner(&pieces[k].axes[axis], dt);
                assert!((end - pieces[k + 1].axes[axis][0]).abs() <= 1e-9, "{name}: piece {k} axis {axis}");
            }
        }
    }
}

/// A 2D plan needs export.altitude: exit 2 naming the key and the config, before solving, and
/// nothing is written.
#[test]
fn a_2d_export_without_altitude_is_refused_before_solving() {
    let sandbox = Sandbox::new();
    let seed = seed_config();
    let run = export(&sandbox, &seed, &[], 2);
    run.expect_stderr_contains("export.altitude is not set").expect_stderr_contains(&seed);
    assert!(sandbox.entries().is_empty(), "{:?}", sandbox.entries());
    // --check finds the same.
    sandbox.plan(&["--config", &seed, "--export-crazyflie", "cf.csv", "--check"]).expect_code(2);
    sandbox
        .plan(&["--config", &seed, "--set", "export.altitude=1", "--export-crazyflie", "cf.csv", "--check"])
        .expect_code(0);
    assert!(sandbox.entries().is_empty(), "{:?}", sandbox.entries());
}

/// More pieces than export.max_pieces (default 31, the firmware's memory): exit 2 before
/// solving, naming both numbers; a larger export.max_pieces lets it through; without the flag the
/// horizon is not limited.
#[test]
fn more_pieces_than_the_vehicle_holds_are_refused_before_solving() {
    let sandbox = Sandbox::new();
    let seed = seed_config();
    let run = export(&sandbox, &seed, &["--set", "export.altitude=1", "--set", "horizon.steps=32"], 2);
    run.expect_stderr_contains("32 pieces").expect_stderr_contains("export.max_pieces is 31");
    assert!(sandbox.entries().is_empty(), "{:?}", sandbox.entries());
    export(&sandbox, &seed, &["--set", "export.altitude=1", "--set", "horizon.steps=31"], 0);
    assert_eq!(pieces(&sandbox.read("cf.csv")).len(), 31);
    let run = export(
        &sandbox,
        &seed,
        &["--set", "export.altitude=1", "--set", "horizon.steps=40", "--set", "export.max_pieces=39"],
        2,
    );
    run.expect_stderr_contains("40 pieces").expect_stderr_contains("export.max_pieces is 39");
    export(
        &sandbox,
        &seed,
        &["--set", "export.altitude=1", "--set", "horizon.steps=40", "--set", "export.max_pieces=40"],
        0,
    );
    assert_eq!(pieces(&sandbox.read("cf.csv")).len(), 40);
    sandbox.plan(&["--config", &seed, "--set", "horizon.steps=40", "-q", "--out", "plain.csv"]).expect_code(0);
}

/// Written only when the trajectory is: not after a failed solve (an existing file stays as it
/// was), but with --write-failed.
#[test]
fn the_export_is_written_only_with_the_trajectory() {
    let sandbox = Sandbox::new();
    let seed = seed_config();
    sandbox.write("cf.csv", "old\n");
    let failing = ["--set", "export.altitude=1", "--set", "solver.max_iter=2"];
    export(&sandbox, &seed, &failing, 1).expect_stderr_contains("nothing was written to t.csv or cf.csv");
    assert_eq!(sandbox.read("cf.csv"), b"old\n");
    assert!(!sandbox.exists("t.csv"));
    let mut written = failing.to_vec();
    written.push("--write-failed");
    export(&sandbox, &seed, &written, 1);
    assert_eq!(pieces(&sandbox.read("cf.csv")).len(), 20);
    assert_eq!(sandbox.entries(), ["cf.csv", "t.csv"], "no temporary file is left");
}

/// The export may not name an input or another output (exit 2, nothing written), and
/// --print-config refuses it.
#[test]
fn the_export_may_not_name_an_input_or_another_output() {
    let sandbox = Sandbox::new();
    let config = sandbox.write("c.toml", std::fs::read(seed_config()).unwrap());
    let alt = ["--set", "export.altitude=1"];
    let with = |extra: &[&str]| {
        let mut args = vec!["--config", config.as_str(), "-q"];
        args.extend_from_slice(&alt);
        args.extend_from_slice(extra);
        sandbox.plan(&args)
    };
    with(&["--export-crazyflie", "c.toml"]).expect_code(2).expect_stderr_contains("--export-crazyflie");
    with(&["--out", "t.csv", "--export-crazyflie", "t.csv"])
        .expect_code(2)
        .expect_stderr_contains("--export-crazyflie");
    with(&["--out", "t.csv", "--summary", "s.json", "--export-crazyflie", "s.json"]).expect_code(2);
    with(&["--print-config", "--export-crazyflie", "cf.csv"])
        .expect_code(2)
        .expect_stderr_contains("--export-crazyflie");
    assert_eq!(sandbox.entries(), ["c.toml"]);
    assert_eq!(sandbox.read("c.toml"), std::fs::read(seed_config()).unwrap());
}

/// A 3D plan's exported polynomials, evaluated as the loader does at 20 001 times and every knot,
/// are the exact motion p_k + v_k τ + ½ a_k τ² of the 3D CSV on all three axes (position,
/// velocity, acceleration to 1e-12); yaw is export.yaw; nothing is fitted.
#[test]
fn a_3d_plan_exports_its_own_z_exactly() {
    let sandbox = Sandbox::new();
    let pillar = config("pillar_3d");
    for (args, yaw) in [(vec![], 0.0), (vec!["--set", "export.yaw=-0.3", "--set", "weights.scale=per-second"], -0.3)] {
        export(&sandbox, &pillar, &args, 0);
        let csv = Csv::parse(&sandbox.read("t.csv"));
        assert_eq!(csv.header.join(","), "k,t,px,py,pz,vx,vy,vz,ax,ay,az");
        let rows: Vec<Vec<f64>> = (0..csv.rows.len()).map(|k| csv.row(k)).collect();
        let pieces = pieces(&sandbox.read("cf.csv"));
        let n = rows.len() - 1;
        assert_eq!(pieces.len(), n, "one piece per interval");
        let dt = rows[1][1];
        assert!(pieces[..n - 1].iter().all(|p| p.duration == dt), "every piece but the last lasts dt");
        let horizon: f64 = pieces.iter().fold(0.0, |s, p| s + p.duration);
        assert_eq!(horizon, n as f64 * dt, "the durations sum to exactly N·dt");
        let mut times: Vec<f64> = (0..=20_000).map(|i| horizon * i as f64 / 20_001.0).collect();
        times.extend((0..n).map(|k| k as f64 * dt));
        let mut worst: f64 = 0.0;
        for t in times {
            let (k, tau) = locate(&pieces, t);
            let piece = &pieces[k];
            let tau_exact = t - k as f64 * dt;
            let row = &rows[k];
            for axis in 0..3 {
                let (p, v, a) = (row[2 + axis], row[5 + axis], row[8 + axis]);
                let c = &piece.axes[axis];
                let dc = derivative(c);
                let errors = [
                    horner(c, tau) - (p + v * tau_exact + 0.5 * a * tau_exact * tau_exact),
                    horner(&dc, tau) - (v + a * tau_exact),
                    horner(&derivative(&dc), tau) - a,
                ];
                for e in errors {
                    worst = worst.max(e.abs());
                    assert!(e.abs() <= 1e-12, "3D: axis {axis} at t = {t}: off by {e:e}");
                }
            }
            assert_eq!(horner(&piece.axes[3], tau), yaw, "yaw at t = {t}");
        }
        eprintln!("3D {args:?}: largest |exported − exact| over position, velocity, acceleration: {worst:e}");
        // z is flown, not held: the pillar plan climbs from 1 m to 1.5 m.
        assert_eq!(pieces[0].axes[2][0], 1.0);
        assert!(pieces.iter().any(|p| p.axes[2][1] != 0.0 && p.axes[2][2] != 0.0));
        assert!(pieces.iter().all(|p| p.axes.iter().all(|c| c[3..].iter().all(|&x| x == 0.0))));
        for k in 0..n - 1 {
            for axis in 0..3 {
                let end = horner(&pieces[k].axes[axis], dt);
                assert!((end - pieces[k + 1].axes[axis][0]).abs() <= 1e-9, "piece {k} axis {axis}");
            }
        }
    }
}

/// In 3D export.altitude has no effect, so it is refused (exit 2 naming the key) whether or not
/// the export is asked for; more pieces than export.max_pieces is exit 2 before solving naming
/// both numbers; a failed solve writes no export. Nothing is written on an exit 2.
#[test]
fn a_3d_export_refuses_an_altitude_and_too_many_pieces_before_solving() {
    let sandbox = Sandbox::new();
    let pillar = config("pillar_3d");
    let run = export(&sandbox, &pillar, &["--set", "export.altitude=1"], 2);
    run.expect_stderr_contains("export.altitude").expect_stderr_contains("has no effect on a 3D plan");
    sandbox.plan(&["--config", &pillar, "--set", "export.altitude=1", "-q", "--out", "t.csv"]).expect_code(2);
    let run = export(&sandbox, &pillar, &["--set", "horizon.steps=32", "--set", "horizon.dt=0.15625"], 2);
    run.expect_stderr_contains("32 pieces").expect_stderr_contains("export.max_pieces is 31");
    sandbox
        .plan(&["--config", &pillar, "--set", "horizon.steps=32", "--export-crazyflie", "cf.csv", "--check"])
        .expect_code(2);
    assert!(sandbox.entries().is_empty(), "{:?}", sandbox.entries());
    sandbox.write("cf.csv", "old\n");
    export(&sandbox, &pillar, &["--set", "solver.max_iter=2"], 1);
    assert_eq!(sandbox.read("cf.csv"), b"old\n");
    assert_eq!(sandbox.entries(), ["cf.csv"]);
    export(&sandbox, &pillar, &["--set", "horizon.steps=32", "--set", "export.max_pieces=32"], 0);
    assert_eq!(pieces(&sandbox.read("cf.csv")).len(), 32);
}
