//! The global route search through the real binary (issue 19, deliverable 4), in 2D and 3D: no
//! proposed route passes through the union of the grown boxes — a 0.2 m wall across a 40 m room
//! wherever it stands against the 3D lattice, the seam of two touching boxes at margin 0, a maze
//! of touching wall pieces — checked segment by segment by an oracle written here (an exact slab
//! clip per box, and for seams dense samples whose 2^D diagonal neighbours are all inside some
//! box); the default margin leaves open a gap the old one (a quarter of the shortest box side)
//! closed; and `--max-seconds` stops the route search, which the summary says.

use crate::common::harness::*;
use crate::common::scenarios::{scenario, touch};

use serde_json::Value;

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("`{key}` is not a number: {v:#}"))
}

fn point(v: &Value) -> Vec<f64> {
    v.as_array().expect("a point").iter().map(|c| c.as_f64().expect("a coordinate")).collect()
}

/// A box as (min, max), any dimension.
type Box_ = (Vec<f64>, Vec<f64>);

/// The boxes of a config text (its `[[obstacles]]` tables).
fn boxes_of(text: &str) -> Vec<Box_> {
    let value: toml::Table = toml::from_str(text).expect("TOML");
    value.get("obstacles").and_then(|o| o.as_array()).map_or_else(Vec::new, |list| {
        list.iter()
            .map(|o| {
                let v = |k: &str| -> Vec<f64> {
                    o[k].as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x.as_float().or(x.as_integer().map(|i| i as f64)).unwrap())
                        .collect()
                };
                (v("min"), v("max"))
            })
            .collect()
    })
}

/// Where the segment a → b passes through the interior of the union of `boxes` (each grown by
/// `margin`), if it does: inside one box for more than 1 nm (an exact slab clip), or at a
/// sample whose 2^D diagonal neighbours 1e-6 m away are each inside some box (a seam).
fn through_union(a: &[f64], b: &[f64], boxes: &[Box_], margin: f64) -> Option<String> {
    let d = a.len();
    let length = (0..d).map(|i| (b[i] - a[i]).powi(2)).sum::<f64>().sqrt();
    for (n, (min, max)) in boxes.iter().enumerate() {
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for i in 0..d {
            let (min, max) = (min[i] - margin, max[i] + margin);
            let step = b[i] - a[i];
            if step == 0.0 {
                if a[i] <= min || a[i] >= max {
                    lo = 1.0;
                    hi = 0.0;
                }
            } else {
                let (t0, t1) = ((min - a[i]) / step, (max - a[i]) / step);
                lo = lo.max(t0.min(t1));
                hi = hi.min(t0.max(t1));
            }
        }
        if (hi - lo) * length > 1e-9 {
            return Some(format!("inside box {n} for t in [{lo}, {hi}]"));
        }
    }
    let samples = 4000;
    for j in 1..samples {
        let t = j as f64 / samples as f64;
        let p: Vec<f64> = (0..d).map(|i| a[i] + t * (b[i] - a[i])).collect();
        let covered = (0..1usize << d).all(|o| {
            let q: Vec<f64> = (0..d).map(|i| p[i] + if (o >> i) & 1 == 1 { 1e-6 } else { -1e-6 }).collect();
            boxes.iter().any(|(min, max)| (0..d).all(|i| q[i] >= min[i] - margin && q[i] <= max[i] + margin))
        });
        if covered {
            return Some(format!("at {p:?}, inside the union (a seam)"));
        }
    }
    None
}

/// Every segment of every route in `summary` keeps out of the union of `boxes` grown by the
/// summary's margin; the number of routes.
fn assert_routes_clear(summary: &Value, boxes: &[Box_], what: &str) -> usize {
    let margin = num(&summary["route_search"], "margin");
    let routes = summary["routes"].as_array().expect("routes[]");
    for (i, r) in routes.iter().enumerate() {
        let points: Vec<Vec<f64>> = r["waypoints"].as_array().unwrap().iter().map(point).collect();
        for w in points.windows(2) {
            if let Some(why) = through_union(&w[0], &w[1], boxes, margin) {
                panic!("{what}: route {i} {:?}: the segment {:?} → {:?} passes {why}", points, w[0], w[1]);
            }
        }
    }
    routes.len()
}

/// Runs `text` with `"global"` and `extra` arguments: the exit code and the summary.
fn global(sandbox: &Sandbox, name: &str, text: &str, extra: &[&str]) -> (i32, Value) {
    let config = sandbox.write(&format!("{name}.toml"), text);
    let (out, summary) = (format!("{name}.csv"), format!("{name}.json"));
    let mut args = vec!["--config", &config, "--set", "initial_guess.strategy=\"global\"", "--out", &out];
    args.extend(["--summary", &summary, "-q"]);
    args.extend(extra);
    let r = sandbox.plan(&args);
    r.expect_no_panic();
    (r.code.expect("exited"), sandbox.json(&summary))
}

/// The knots' positions of a 2D trajectory CSV.
fn positions(sandbox: &Sandbox, name: &str) -> Vec<[f64; 2]> {
    sandbox.csv(name).trajectory().0.iter().map(|x| [x[0], x[1]]).collect()
}

fn assert_clear_success(s: &Value, what: &str) {
    assert_eq!(s["status"], "optimal", "{what}: {s:#}");
    assert_eq!(s["goal_reached"], true, "{what}");
    assert_eq!(s["collision_free"], true, "{what}");
    assert!(num(s, "path_clearance") >= 0.0, "{what}: {}", num(s, "path_clearance"));
}

#[test]
fn no_route_runs_along_the_seam_of_two_touching_boxes_at_margin_0() {
    // Two 2 x 4 m boxes sharing the edge y = 0 on the straight line; before, 4 of the 6 routes
    // at margin 0 ran along that edge.
    let sandbox = Sandbox::new();
    let text = touch(0.0);
    let boxes = boxes_of(&text);
    for (name, extra) in [("default", vec![]), ("zero", vec!["--set", "penalty.ensure_clearance=0.0"])] {
        let (code, s) = global(&sandbox, name, &text, &extra);
        assert_eq!(code, 0, "{name}: {s:#}");
        assert_eq!(num(&s["route_search"], "margin"), 0.0, "{name}");
        assert_eq!(assert_routes_clear(&s, &boxes, name), 2, "{name}: round either end only: {:#}", s["routes"]);
        assert_clear_success(&s, name);
    }
}

/// The start in a room of walls at least 2.5 m thick whose one way out is a 1 m gap towards
/// the goal: a quarter of the shortest wall side (0.625 m each side) closed it ("no route").
fn room_with_a_gap() -> String {
    scenario(
        [14.0, 0.0],
        &[
            ([-7.0, -7.0], [7.0, -3.0]),
            ([-7.0, 3.0], [7.0, 7.0]),
            ([-7.0, -3.0], [-3.0, 3.0]),
            ([3.0, -3.0], [7.0, -0.5]),
            ([3.0, 0.5], [7.0, 3.0]),
        ],
    )
}

#[test]
fn the_default_margin_leaves_open_a_gap_the_vehicle_can_fly_through() {
    let sandbox = Sandbox::new();
    let text = room_with_a_gap();
    let (code, s) = global(&sandbox, "room", &text, &[]);
    assert_eq!(code, 0, "{s:#}");
    assert_eq!(s["route_search"]["connected"], true);
    assert_eq!(s["route_search"]["margin_from"], "default");
    assert_eq!(num(&s["route_search"], "margin"), 0.0);
    assert_routes_clear(&s, &boxes_of(&text), "room");
    // Route 0 is the straight line out through the gap, and the plan flies it.
    let first: Vec<Vec<f64>> = s["routes"][0]["waypoints"].as_array().unwrap().iter().map(point).collect();
    assert_eq!(first, vec![vec![0.0, 0.0], vec![14.0, 0.0]]);
    assert_clear_success(&s, "room");
    assert!(positions(&sandbox, "room.csv").iter().filter(|p| (3.0..=7.0).contains(&p[0])).all(|p| p[1].abs() < 0.5));

    // A 1.5 m gap between two 4 m thick walls 8 m long (a 1 m margin closed it: the routes all
    // went round, and the seed's solve won): the straight route through it is route 0 and wins.
    let text = scenario([20.0, 0.0], &[([8.0, -8.75], [12.0, -0.75]), ([8.0, 0.75], [12.0, 8.75])]);
    let (code, s) = global(&sandbox, "walls", &text, &[]);
    assert_eq!(code, 0, "{s:#}");
    assert_routes_clear(&s, &boxes_of(&text), "walls");
    let first: Vec<Vec<f64>> = s["routes"][0]["waypoints"].as_array().unwrap().iter().map(point).collect();
    assert_eq!(first, vec![vec![0.0, 0.0], vec![20.0, 0.0]], "{:#}", s["routes"]);
    assert_clear_success(&s, "walls");
    assert!(num(&s, "cost") <= num(&s["starts"][0], "cost"), "no worse than the seed's solve");
    assert!(
        positions(&sandbox, "walls.csv").iter().filter(|p| (8.0..=12.0).contains(&p[0])).all(|p| p[1].abs() < 0.75)
    );
}

/// A serpentine maze in a 20 x 8 m box: four walls across it alternately from the bottom and the
/// top, each of two pieces touching end to end (seams across the walls), leaving 1.6 m gates.
fn maze() -> String {
    let mut obstacles = vec![([-2.0, -5.0], [22.0, -4.0]), ([-2.0, 4.0], [22.0, 5.0])];
    for (i, x) in [4.0, 8.0, 12.0, 16.0].into_iter().enumerate() {
        let (lo, hi) = if i % 2 == 0 { (-4.0, 2.4) } else { (-2.4, 4.0) };
        let mid = 0.5 * (lo + hi);
        obstacles.push(([x, lo], [x + 0.4, mid]));
        obstacles.push(([x, mid], [x + 0.4, hi]));
    }
    let mut text = scenario([20.0, 0.0], &obstacles);
    text = text.replace("steps = 40\ndt = 0.25", "steps = 60\ndt = 0.3");
    text
}

#[test]
#[ignore = "slow in a debug build: .ci/run runs it in its release stage (cargo test --release -- --ignored)"]
fn every_route_through_a_maze_of_touching_wall_pieces_keeps_out_of_the_walls() {
    let sandbox = Sandbox::new();
    let text = maze();
    let (code, s) = global(&sandbox, "maze", &text, &[]);
    assert_eq!(code, 0, "{s:#}");
    assert!(assert_routes_clear(&s, &boxes_of(&text), "maze") >= 1);
    assert_clear_success(&s, "maze");
    // With penalty.ensure_clearance the routes keep it; at 0 no route slips through a wall
    // along the seam between its two pieces (before, the pieces' shared corners were nodes and
    // the seam an edge).
    for margin in ["0.0", "0.2"] {
        let (_, s) = global(&sandbox, "maze-margin", &text, &["--set", &format!("penalty.ensure_clearance={margin}")]);
        assert_eq!(num(&s["route_search"], "margin"), margin.parse::<f64>().unwrap());
        assert!(assert_routes_clear(&s, &boxes_of(&text), &format!("maze, margin {margin}")) >= 1);
    }
}

/// A 40 m room 4 m high (floor, ceiling, side walls) crossed by a 0.2 m wall at x = 20 + offset
/// that leaves a 4 m way round at y ∈ [6, 10]; start and goal 36 m apart at mid-height.
fn thin_wall(offset: f64) -> String {
    let x = 20.0 + offset;
    let mut text = String::from(
        "[horizon]\nsteps = 40\ndt = 0.4\n[start]\nposition = [2.0, 0.0, 2.0]\n[goal]\nposition = [38.0, 0.0, 2.0]\n\
         [limits]\nmax_accel = 3.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n\
         [penalty]\nalpha = 10.0\n[initial_guess]\nroutes = 4\n",
    );
    for (min, max) in [
        ([-1.0, -11.0, -1.0], [41.0, 11.0, 0.0]),
        ([-1.0, -11.0, 4.0], [41.0, 11.0, 5.0]),
        ([-1.0, -11.0, 0.0], [41.0, -10.0, 4.0]),
        ([-1.0, 10.0, 0.0], [41.0, 11.0, 4.0]),
        ([x, -10.0, 0.0], [x + 0.2, 6.0, 4.0]),
    ] {
        text.push_str(&format!("[[obstacles]]\nmin = {min:?}\nmax = {max:?}\n"));
    }
    text
}

/// The wall at `offsets` against the lattice: every route keeps out of every box, is at least
/// as long as the way round the wall's end (2·√(18² + 6²)), and the plan is clear.
fn thin_wall_at(offsets: &[f64]) {
    let sandbox = Sandbox::new();
    let bound = 2.0 * 18f64.hypot(6.0);
    for &offset in offsets {
        let text = thin_wall(offset);
        let what = format!("wall at x = {}", 20.0 + offset);
        let (code, s) = global(&sandbox, &format!("wall{offset}"), &text, &[]);
        assert_eq!(code, 0, "{what}: {s:#}");
        assert!(assert_routes_clear(&s, &boxes_of(&text), &what) >= 1, "{what}");
        for r in s["routes"].as_array().unwrap() {
            assert!(num(r, "length") >= bound - 1e-9, "{what}: a route shorter than the way round: {r}");
        }
        assert_clear_success(&s, &what);
    }
}

#[test]
fn a_thin_wall_across_a_room_is_never_crossed_by_a_3d_route() {
    thin_wall_at(&[0.1]);
}

#[test]
#[ignore = "slow in debug: the release stage runs it (cargo test --release -- --ignored)"]
fn a_thin_wall_across_a_room_is_never_crossed_by_a_3d_route_wherever_it_stands_against_the_lattice() {
    thin_wall_at(&[0.0, 0.05, 0.2, 0.33, 0.41]);
}

/// A field of 15 x 15 posts 0.4 m wide on a 1.5 m grid between start and goal.
fn posts() -> String {
    let mut obstacles = Vec::new();
    for i in 0..15 {
        for j in 0..15 {
            let (x, y) = (1.0 + 1.5 * i as f64, -10.5 + 1.5 * j as f64);
            obstacles.push(([x, y], [x + 0.4, y + 0.4]));
        }
    }
    scenario([24.0, 0.3], &obstacles)
}

#[test]
fn max_seconds_stops_the_route_search_and_the_summary_says_so() {
    let sandbox = Sandbox::new();
    // A budget far below what the search takes (it sets up a lattice of about 10^5 cells in 3D
    // and a visibility graph over 900 corners in 2D): stopped, with the routes found so far.
    for (name, text) in [("3d", thin_wall(0.1)), ("2d", posts())] {
        let (code, s) = global(&sandbox, name, &text, &["--max-seconds", "0.001"]);
        assert_eq!(s["route_search"]["cut_short"], true, "{name}: {:#}", s["route_search"]);
        assert_ne!(code, 0, "{name}: a run the budget cut short is no success: {s:#}");
        assert_routes_clear(&s, &boxes_of(&text), name);
        if name == "2d" && s["routes"].as_array().unwrap().is_empty() {
            assert_eq!(s["requirements"]["route"]["held"], false, "{name}");
        }
    }
    // Without a budget the search ends on its own.
    let (_, s) = global(&sandbox, "open", &maze(), &[]);
    assert_eq!(s["route_search"]["cut_short"], false);
}
