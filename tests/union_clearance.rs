//! Clearance to the union of the obstacles through the real binary (issue 8, A2): touching or
//! overlapping rectangles (and, in 3D, boxes) are one solid block, so a path along a shared face or through an
//! overlap is reported at its true depth, and `--require-clearance` sees it.

mod common;
use common::harness::*;
use common::scenarios::touch;

use plan::model::clearance::{Rect, Segment, segment_clearance};
use serde_json::Value;

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("`{key}` is not a number in {v:#}"))
}

/// Runs `plan` on `config` (written into a fresh sandbox) with `extra` arguments; returns the
/// sandbox, the run and the summary.
fn run(config: &str, extra: &[&str]) -> (Sandbox, Run, Value) {
    let sandbox = Sandbox::new();
    let path = sandbox.write("problem.toml", config);
    let mut args = vec!["--config", &path, "--out", "out.csv", "--summary", "summary.json", "--quiet"];
    args.extend_from_slice(extra);
    let run = sandbox.plan(&args);
    run.expect_no_panic();
    let summary = json(&sandbox.read("summary.json"));
    (sandbox, run, summary)
}

/// The per-obstacle entries, checked for consistency with `path_clearance`.
fn per_obstacle(s: &Value) -> Vec<f64> {
    let per: Vec<f64> = s["obstacle_clearance"]
        .as_array()
        .expect("obstacle_clearance is a list")
        .iter()
        .map(|c| num(c, "distance"))
        .collect();
    let min = per.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(min, num(s, "path_clearance"), "path_clearance is the minimum of obstacle_clearance: {s:#}");
    per
}

/// The old per-rectangle minimum over the written trajectory (knots of the CSV, exact segments).
fn per_rectangle_minimum(sandbox: &Sandbox, obstacles: &[Rect], dt: f64) -> f64 {
    let csv = Csv::parse(&sandbox.read("out.csv"));
    let col = |name: &str| csv.column(name);
    let (px, py, vx, vy, ax, ay) = (col("px"), col("py"), col("vx"), col("vy"), col("ax"), col("ay"));
    let mut best = f64::INFINITY;
    for k in 0..csv.rows.len() - 1 {
        let r = csv.row(k);
        let seg = Segment { p0: [r[px], r[py]], v0: [r[vx], r[vy]], accel: [r[ax], r[ay]], duration: dt };
        for o in obstacles {
            best = best.min(segment_clearance(&seg, o).distance);
        }
    }
    best
}

#[test]
fn touching_boxes_path_along_the_shared_face_is_one_metre_deep() {
    let (sandbox, run, s) = run(&touch(0.0), &[]);
    run.expect_code(0);
    assert_eq!(s["status"], "optimal");
    // The planner runs along y = 0, the shared face; at (10, 0) the block is 1 m deep (x).
    let path = num(&s, "path_clearance");
    assert!((path + 1.0).abs() < 1e-6, "path clearance {path}, want -1 (per rectangle it was ~0)");
    let per = per_obstacle(&s);
    assert_eq!(per.len(), 2);
    assert!(per.iter().all(|&d| d < -0.5), "both boxes are entered deeply: {per:?}");
    let worst = s["obstacle_clearance"]
        .as_array()
        .unwrap()
        .iter()
        .min_by(|a, b| num(a, "distance").total_cmp(&num(b, "distance")))
        .unwrap();
    let at = worst["position"].as_array().unwrap();
    let (x, y) = (at[0].as_f64().unwrap(), at[1].as_f64().unwrap());
    assert!((x - 10.0).abs() < 1e-3 && y.abs() < 1e-6, "deepest at ({x}, {y}), want (10, 0)");
    // The holes this closes: per rectangle, the same trajectory is at ~0 clearance.
    let boxes = [Rect { min: [9.0, -4.0], max: [11.0, 0.0] }, Rect { min: [9.0, 0.0], max: [11.0, 4.0] }];
    let old = per_rectangle_minimum(&sandbox, &boxes, 0.25);
    assert!(old.abs() < 1e-9, "the per-rectangle minimum of this path is {old}");
}

#[test]
fn touching_boxes_fail_require_clearance_below_zero() {
    let (_sandbox, run, s) = run(&touch(0.0), &["--require-clearance", "-0.01"]);
    run.expect_code(4);
    assert!((num(&s, "path_clearance") + 1.0).abs() < 1e-6, "{s:#}");
    // The message names the flag and the 1 m depth.
    let again = Sandbox::new();
    let path = again.write("problem.toml", touch(0.0));
    again
        .plan(&["--config", &path, "--out", "out.csv", "--require-clearance", "-0.01"])
        .expect_code(4)
        .expect_stderr_contains("error: --require-clearance")
        .expect_stderr_contains("1.0000 m");
}

#[test]
fn overlapping_boxes_point_one_metre_deep_is_reported_one_metre_deep() {
    // Overlap 0.4 m (lower box up to y = 0.4); without the penalty the path runs straight along
    // y = 0.2 through the combined block: at (10, 0.2) it is 1 m deep, per rectangle only 0.2.
    let extra = ["--set", "weights.obstacle=0", "--set", "start.position=[0, 0.2]", "--set", "goal.position=[20, 0.2]"];
    let (sandbox, run, s) = run(&touch(0.4), &extra);
    run.expect_code(0);
    let path = num(&s, "path_clearance");
    assert!((path + 1.0).abs() < 1e-6, "path clearance {path}, want -1");
    let per = per_obstacle(&s);
    assert!(per.iter().all(|&d| (d + 1.0).abs() < 1e-6), "both boxes cover (10, 0.2): {per:?}");
    let knots = num(&s, "knot_clearance");
    assert!(knots < -0.99, "a knot near x = 10 is ~1 m deep, got {knots}");
    let boxes = [Rect { min: [9.0, -4.0], max: [11.0, 0.4] }, Rect { min: [9.0, 0.0], max: [11.0, 4.0] }];
    let old = per_rectangle_minimum(&sandbox, &boxes, 0.25);
    assert!((old + 0.2).abs() < 1e-6, "the per-rectangle minimum of this path is {old}");
}

#[test]
fn apart_obstacles_keep_their_per_rectangle_path_clearance() {
    // configs/two_obstacles.toml: two boxes that do not touch; the union changes nothing.
    let sandbox = Sandbox::new();
    let config = repo_file("configs/two_obstacles.toml");
    let run = sandbox.plan(&[
        "--config",
        config.to_str().unwrap(),
        "--out",
        "out.csv",
        "--summary",
        "summary.json",
        "--quiet",
    ]);
    run.expect_code(0);
    let s = json(&sandbox.read("summary.json"));
    let boxes = [Rect { min: [3.5, 2.5], max: [6.2, 5.5] }, Rect { min: [6.8, 4.6], max: [8.6, 6.4] }];
    let old = per_rectangle_minimum(&sandbox, &boxes, num(&s, "dt"));
    assert_eq!(num(&s, "path_clearance"), old, "bit for bit the per-rectangle minimum");
    // The figure main printed before this change.
    assert!((old - 0.347_019_680_354_890_84).abs() < 1e-9, "{old}");
    per_obstacle(&s);
}

#[test]
fn a_start_on_the_shared_face_is_warned_as_inside() {
    // (10, 0) is on the face the two boxes share: inside the solid block, 1 m from free space.
    let config = touch(0.0).replace("[start]\nposition = [0.0, 0.0]", "[start]\nposition = [10.0, 0.0]");
    assert!(config.contains("position = [10.0, 0.0]"), "the start was not moved:\n{config}");
    let (_sandbox, _run, summary) = run(&config, &[]);
    let warnings: Vec<&str> = summary["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap()).collect();
    assert!(
        warnings.iter().any(|w| w.contains("start.position [10.0, 0.0] is inside obstacle")),
        "no start-inside warning for a point on a shared face: {warnings:?}"
    );
}

/// In 3D as in 2D: two boxes stacked (z in [0, 1] and [1, 2] over a 4 m x 4 m footprint) and a
/// straight path along the face they share (z = 1, the seed guess from start to goal at that
/// height) is inside the union, 1 m deep (its top and bottom), though each box alone says 0:
/// reported as a collision, and `--require-clearance 0` fails.
#[test]
fn a_3d_path_along_the_face_two_stacked_boxes_share_collides_one_metre_deep() {
    let config = "[horizon]\nsteps = 8\ndt = 0.5\n[start]\nposition = [-1.0, 2.0, 1.0]\nvelocity = [1.5, 0.0, 0.0]\n\
                  [goal]\nposition = [5.0, 2.0, 1.0]\nvelocity = [1.5, 0.0, 0.0]\n[limits]\nmax_accel = 3.0\n\
                  [weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 0.0\n\
                  [initial_guess]\naccel = [0.0, 0.0, 0.0]\n\
                  [[obstacles]]\nmin = [0.0, 0.0, 0.0]\nmax = [4.0, 4.0, 1.0]\n\
                  [[obstacles]]\nmin = [0.0, 0.0, 1.0]\nmax = [4.0, 4.0, 2.0]\n";
    // With no obstacle weight the optimum is the straight line at 1.5 m/s: along the seam.
    let (_, run, s) = run(config, &["--require-clearance", "0"]);
    run.expect_code(4).expect_no_panic();
    assert_eq!(s["collision_free"], false, "{s:#}");
    assert!((num(&s, "path_clearance") + 1.0).abs() < 1e-6, "path clearance {}", num(&s, "path_clearance"));
    assert!((num(&s, "knot_clearance") + 1.0).abs() < 1e-9, "knot clearance {}", num(&s, "knot_clearance"));
    let z = s["path_clearance_position"][2].as_f64().unwrap();
    assert!((z - 1.0).abs() < 1e-6, "on the seam: {}", s["path_clearance_position"]);
}
