//! Clearance to the union of the obstacles through the real binary (issue 8, A2): touching or
//! overlapping rectangles (and, in 3D, boxes) are one solid block, so a path along a shared face or through an
//! overlap is reported at its true depth, and `--require-clearance` sees it. The 2D figures are
//! checked against an oracle written here (the signed distance to the union over a densely
//! sampled exact path), not against plan's own clearance functions.

use crate::common::harness::*;
use crate::common::scenarios::touch;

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

// ---- The oracle: written here, independent of plan::model::clearance --------------------------

/// A closed axis-aligned rectangle [min, max].
#[derive(Clone, Copy)]
struct Box2 {
    min: [f64; 2],
    max: [f64; 2],
}

const fn b(min: [f64; 2], max: [f64; 2]) -> Box2 {
    Box2 { min, max }
}

/// Euclidean distance from p to the closed box (0 inside or on it).
fn outside_distance(p: [f64; 2], r: &Box2) -> f64 {
    let dx = (r.min[0] - p[0]).max(p[0] - r.max[0]).max(0.0);
    let dy = (r.min[1] - p[1]).max(p[1] - r.max[1]).max(0.0);
    dx.hypot(dy)
}

/// Signed distance from p to one box alone: outside, the distance to it; inside, minus the
/// distance to its nearest edge.
fn box_signed_distance(p: [f64; 2], r: &Box2) -> f64 {
    let out = outside_distance(p, r);
    if out > 0.0 {
        return out;
    }
    -[p[0] - r.min[0], r.max[0] - p[0], p[1] - r.min[1], r.max[1] - p[1]].into_iter().fold(f64::INFINITY, f64::min)
}

/// The union's boundary as closed axis-aligned segments: each edge of each box, less the parts
/// where the union goes on past it (a box B covers the points of an edge at a = c with outward
/// normal +a whose tangential coordinate is in [B.min_t, B.max_t] when B.min_a <= c < B.max_a;
/// -a: B.min_a < c <= B.max_a). What remains has free space right beyond it.
fn union_boundary(boxes: &[Box2]) -> Vec<([f64; 2], [f64; 2])> {
    let mut pieces = Vec::new();
    for r in boxes {
        for axis in 0..2 {
            let t = 1 - axis;
            for (c, outward_plus) in [(r.max[axis], true), (r.min[axis], false)] {
                let mut covered: Vec<(f64, f64)> = boxes
                    .iter()
                    .filter(|o| {
                        if outward_plus {
                            o.min[axis] <= c && c < o.max[axis]
                        } else {
                            o.min[axis] < c && c <= o.max[axis]
                        }
                    })
                    .map(|o| (o.min[t], o.max[t]))
                    .collect();
                covered.sort_by(|x, y| x.0.total_cmp(&y.0));
                let mut from = r.min[t];
                for (lo, hi) in covered {
                    if lo > from {
                        pieces.push((axis, c, from, lo.min(r.max[t])));
                    }
                    from = from.max(hi);
                    if from >= r.max[t] {
                        break;
                    }
                }
                if from < r.max[t] {
                    pieces.push((axis, c, from, r.max[t]));
                }
            }
        }
    }
    pieces
        .into_iter()
        .filter(|(_, _, lo, hi)| lo < hi)
        .map(|(axis, c, lo, hi)| {
            let point = |s: f64| if axis == 0 { [c, s] } else { [s, c] };
            (point(lo), point(hi))
        })
        .collect()
}

fn segment_distance(p: [f64; 2], (a, e): ([f64; 2], [f64; 2])) -> f64 {
    let (dx, dy) = (e[0] - a[0], e[1] - a[1]);
    let s = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
    (p[0] - a[0] - s * dx).hypot(p[1] - a[1] - s * dy)
}

/// Signed distance from p to the union of the boxes as one solid: outside, the distance to the
/// nearest box; inside (on a shared face too), minus the distance to the union's boundary.
fn union_signed_distance(p: [f64; 2], boxes: &[Box2], boundary: &[([f64; 2], [f64; 2])]) -> f64 {
    let out = boxes.iter().map(|r| outside_distance(p, r)).fold(f64::INFINITY, f64::min);
    if out > 0.0 {
        return out;
    }
    -boundary.iter().map(|&piece| segment_distance(p, piece)).fold(f64::INFINITY, f64::min)
}

/// The exact zero-order-hold path of the written trajectory, p_k + v_k τ + ½ a_k τ², sampled
/// `per_step` + 1 times per interval, and how far from the nearest sample any point of the
/// path can be: half the largest step, |v_k| + |a_k|·dt bounding the speed on interval k.
fn path_samples(sandbox: &Sandbox, dt: f64, per_step: usize) -> (Vec<[f64; 2]>, f64) {
    let (states, controls) = Csv::parse(&sandbox.read("out.csv")).trajectory();
    let mut samples = Vec::new();
    let mut speed = 0.0f64;
    for (x, u) in states.iter().zip(&controls) {
        speed = speed.max(x[2].hypot(x[3]) + u[0].hypot(u[1]) * dt);
        for i in 0..=per_step {
            let tau = dt * i as f64 / per_step as f64;
            samples.push([x[0] + x[2] * tau + 0.5 * u[0] * tau * tau, x[1] + x[3] * tau + 0.5 * u[1] * tau * tau]);
        }
    }
    (samples, 0.5 * speed * dt / per_step as f64)
}

/// The oracle's figures for the written path: the smallest signed distance over the sampled path
/// to the union of `boxes` and the old per-rectangle minimum (each box alone), and the sampling
/// gap. The signed distance changes at most 1 m per metre flown, so each sampled minimum lies
/// between the exact one and the exact one plus the gap.
struct Oracle {
    union: f64,
    per_box: f64,
    gap: f64,
}

fn oracle(sandbox: &Sandbox, boxes: &[Box2], dt: f64) -> Oracle {
    let boundary = union_boundary(boxes);
    let (samples, gap) = path_samples(sandbox, dt, 2000);
    let union = samples.iter().map(|&p| union_signed_distance(p, boxes, &boundary)).fold(f64::INFINITY, f64::min);
    let per_box = samples
        .iter()
        .flat_map(|&p| boxes.iter().map(move |r| box_signed_distance(p, r)))
        .fold(f64::INFINITY, f64::min);
    Oracle { union, per_box, gap }
}

/// `reported` (plan's exact minimum) against the oracle's sampled one (measured differences:
/// 4.5e-8 m for apart boxes, 1.8e-5 and 1.3e-4 m through the touching and overlapping blocks,
/// each below its gap).
fn assert_matches_oracle(what: &str, reported: f64, sampled: f64, gap: f64) {
    assert!(
        sampled >= reported - 1e-9 && sampled - reported <= gap + 1e-9,
        "{what}: plan reports {reported}, the sampled oracle {sampled} (sampling gap {gap:e})"
    );
}

/// The oracle on boxes the test knows the answer for (its negative control): a point on the
/// face two touching boxes share is inside their union 1 m from free space, though on the
/// edge of each; overlapping and apart boxes; a corner pocket.
#[test]
fn the_union_oracle_knows_shared_faces_overlaps_and_corners() {
    let touching = [b([9.0, -4.0], [11.0, 0.0]), b([9.0, 0.0], [11.0, 4.0])];
    let edge = union_boundary(&touching);
    let at = |p: [f64; 2], boxes: &[Box2], edge: &[([f64; 2], [f64; 2])]| union_signed_distance(p, boxes, edge);
    assert_eq!(at([10.0, 0.0], &touching, &edge), -1.0);
    assert_eq!(at([9.5, 0.0], &touching, &edge), -0.5);
    assert_eq!(at([10.0, 3.5], &touching, &edge), -0.5);
    assert_eq!(at([12.0, 0.0], &touching, &edge), 1.0);
    assert_eq!(at([11.0, 0.0], &touching, &edge), 0.0);
    assert_eq!(
        (box_signed_distance([10.0, 0.0], &touching[0]), box_signed_distance([10.0, 0.0], &touching[1])),
        (0.0, 0.0)
    );
    let overlapping = [b([9.0, -4.0], [11.0, 0.4]), b([9.0, 0.0], [11.0, 4.0])];
    let edge = union_boundary(&overlapping);
    assert_eq!(at([10.0, 0.2], &overlapping, &edge), -1.0);
    assert!((box_signed_distance([10.0, 0.2], &overlapping[0]) + 0.2).abs() < 1e-15);
    // An L: the inner corner (1, 1) is on the boundary; (0.5, 1.5) is 0.5 from the left edge.
    let l_shape = [b([0.0, 0.0], [2.0, 1.0]), b([0.0, 0.0], [1.0, 2.0])];
    let edge = union_boundary(&l_shape);
    assert_eq!(at([1.0, 1.0], &l_shape, &edge), 0.0);
    assert_eq!(at([0.5, 1.5], &l_shape, &edge), -0.5);
    assert_eq!(at([1.5, 1.5], &l_shape, &edge), 0.5);
    assert_eq!(at([2.0, 2.0], &l_shape, &edge), 1.0);
    assert_eq!(at([2.5, 1.5], &l_shape, &edge), 0.5f64.hypot(0.5));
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
    // The test's own union distance over the sampled path agrees; per rectangle (the hole this
    // closes) the same path is at ~0 clearance.
    let boxes = [b([9.0, -4.0], [11.0, 0.0]), b([9.0, 0.0], [11.0, 4.0])];
    let o = oracle(&sandbox, &boxes, 0.25);
    assert_matches_oracle("union", path, o.union, o.gap);
    assert!(o.per_box.abs() < 1e-6, "the per-rectangle minimum of this path is {}", o.per_box);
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
    let boxes = [b([9.0, -4.0], [11.0, 0.4]), b([9.0, 0.0], [11.0, 4.0])];
    let o = oracle(&sandbox, &boxes, 0.25);
    assert_matches_oracle("union", path, o.union, o.gap);
    assert!((o.per_box + 0.2).abs() < 1e-6, "the per-rectangle minimum of this path is {}", o.per_box);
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
    let boxes = [b([3.5, 2.5], [6.2, 5.5]), b([6.8, 4.6], [8.6, 6.4])];
    let o = oracle(&sandbox, &boxes, num(&s, "dt"));
    let path = num(&s, "path_clearance");
    assert_eq!(o.union, o.per_box, "apart boxes: the union is each box alone");
    assert_matches_oracle("per rectangle", path, o.per_box, o.gap);
    // The figure main printed before the union (per rectangle, exact segments).
    assert!((path - 0.347_019_680_354_890_84).abs() < 1e-9, "{path}");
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

/// Issue 19: 20 unit cubes making a 5 × 2 × 2 m block (a voxel map) and a straight path along
/// its axis 1 m deep (y = z = 1). Before, a cluster of more than 16 boxes fell back to the
/// deepest single box: clearance 0.0, collision-free, exit 0 under `--strict`. The truth is
/// −1 m (the oracle: depth min(x, 5 − x, y, 2 − y, z, 2 − z) = 1 for x in [1, 4]).
#[test]
fn a_3d_path_through_a_block_of_twenty_unit_cubes_collides_one_metre_deep() {
    let mut config = String::from(
        "[horizon]\nsteps = 20\ndt = 0.5\n[start]\nposition = [-2.0, 1.0, 1.0]\nvelocity = [0.8, 0.0, 0.0]\n\
         [goal]\nposition = [7.0, 1.0, 1.0]\nvelocity = [0.8, 0.0, 0.0]\n[limits]\nmax_accel = 3.0\n\
         [weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 0.0\n\
         [initial_guess]\naccel = [0.0, 0.0, 0.0]\n",
    );
    for x in 0..5 {
        for y in 0..2 {
            for z in 0..2 {
                config.push_str(&format!(
                    "[[obstacles]]\nmin = [{x}.0, {y}.0, {z}.0]\nmax = [{}.0, {}.0, {}.0]\n",
                    x + 1,
                    y + 1,
                    z + 1
                ));
            }
        }
    }
    let (_, run, s) = run(&config, &["--strict"]);
    run.expect_code(4).expect_no_panic().expect_stderr_contains("--strict");
    assert_eq!(s["collision_free"], false, "{s:#}");
    let path = num(&s, "path_clearance");
    assert!((path + 1.0).abs() < 1e-9, "path clearance {path}, want -1");
    let y = s["path_clearance_position"][1].as_f64().unwrap();
    assert!((y - 1.0).abs() < 1e-9, "on the block's axis: {}", s["path_clearance_position"]);
}
