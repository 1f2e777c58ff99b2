//! Lab scenes at Crazyflie scale (issue 21) with a room (`[workspace]`) and a body
//! (`vehicle.radius`), through the binary, flown with docs/hardware.md's recipe (jerk input): a doorway in a
//! 0.2 m wall, a table on the floor, a 0.35 m gap under a low ceiling, a window high and a window
//! low in a 0.2 m wall, six pillars, a shelf's compartment and an S-shaped corridor, in a
//! 4.5 m × 4 m × 2.5 m room. Each is judged only from the
//! exported 33-column Crazyflie file, read as crazyflie_py's `uav_trajectory` reads it (8
//! coefficients per axis x, y, z, yaw in ascending powers and a duration; the piece of time t
//! found by summing the durations in file order; Horner from the highest power): at dense
//! samples the body keeps its radius off every box and stays inside the room, the acceleration
//! and the jerk keep their limits, the acceleration is continuous at every join and zero at both
//! ends, the durations sum
//! to exactly N·dt and the goal is reached. A colliding plan writes no export; `--write-failed`
//! writes it and marks it; bad radius and workspace values are exit 2 naming the key.

use crate::common::harness::{Sandbox, json};

const ROOM_MIN: [f64; 3] = [0.0, 0.0, 0.0];
const ROOM_MAX: [f64; 3] = [4.5, 4.0, 2.5];
/// What the exact path may reach past a hard bound: Ipopt's bound relaxation and the re-rolled
/// states (the summary's `workspace.inside` uses the same 1e-6 m).
const HARD: f64 = 1e-6;

struct Scene {
    name: &'static str,
    radius: f64,
    /// The step, s (30 steps; the S-shaped corridor, 8 m of flight, gets 7.2 s).
    dt: f64,
    start: [f64; 3],
    goal: [f64; 3],
    boxes: Vec<([f64; 3], [f64; 3])>,
}

fn scenes() -> Vec<Scene> {
    vec![
        // A 0.2 m wall across the whole room with a 0.8 m × 2 m door: the only way through.
        Scene {
            name: "doorway",
            radius: 0.1,
            dt: 0.2,
            start: [0.6, 0.8, 1.0],
            goal: [3.6, 3.2, 1.2],
            boxes: vec![
                ([1.9, 0.0, 0.0], [2.1, 1.6, 2.5]),
                ([1.9, 2.4, 0.0], [2.1, 4.0, 2.5]),
                ([1.9, 1.6, 2.0], [2.1, 2.4, 2.5]),
            ],
        },
        // A table standing on the floor between start and goal, both below its top.
        Scene {
            name: "table",
            radius: 0.1,
            dt: 0.2,
            start: [0.5, 2.0, 0.4],
            goal: [4.0, 2.0, 0.4],
            boxes: vec![([1.5, 1.0, 0.0], [2.5, 3.0, 0.75])],
        },
        // A low ceiling from wall to wall leaving 0.35 m above the floor, a Crazyflie's radius.
        Scene {
            name: "gap",
            radius: 0.065,
            dt: 0.2,
            start: [0.5, 2.0, 0.2],
            goal: [4.0, 2.0, 0.2],
            boxes: vec![([1.8, 0.0, 0.35], [2.6, 4.0, 2.5])],
        },
        // A 0.6 m × 0.6 m window in a 0.2 m wall, 2 m to the side of the straight line, and the
        // goal low behind the wall: the straight line crosses the wall near its floor corner.
        Scene {
            name: "window",
            radius: 0.1,
            dt: 0.2,
            start: [0.6, 0.5, 2.0],
            goal: [3.9, 0.5, 0.3],
            boxes: vec![
                ([1.9, 0.0, 0.0], [2.1, 2.4, 2.5]),
                ([1.9, 3.0, 0.0], [2.1, 4.0, 2.5]),
                ([1.9, 2.4, 0.0], [2.1, 3.0, 1.2]),
                ([1.9, 2.4, 1.8], [2.1, 3.0, 2.5]),
            ],
        },
        // The same wall with its window low on the other side, flown from low to high.
        Scene {
            name: "low window",
            radius: 0.1,
            dt: 0.2,
            start: [0.6, 3.5, 0.4],
            goal: [3.9, 0.5, 2.0],
            boxes: vec![
                ([1.9, 0.0, 0.0], [2.1, 1.5, 2.5]),
                ([1.9, 2.1, 0.0], [2.1, 4.0, 2.5]),
                ([1.9, 1.5, 0.0], [2.1, 2.1, 0.8]),
                ([1.9, 1.5, 1.4], [2.1, 2.1, 2.5]),
            ],
        },
        // Six 0.3 m pillars from floor to ceiling across the diagonal of the room.
        Scene {
            name: "pillars",
            radius: 0.1,
            dt: 0.2,
            start: [0.4, 0.4, 1.0],
            goal: [4.1, 3.6, 1.0],
            boxes: vec![
                ([1.0, 0.8, 0.0], [1.3, 1.1, 2.5]),
                ([1.8, 1.6, 0.0], [2.1, 1.9, 2.5]),
                ([2.6, 2.4, 0.0], [2.9, 2.7, 2.5]),
                ([1.4, 2.6, 0.0], [1.7, 2.9, 2.5]),
                ([3.0, 1.0, 0.0], [3.3, 1.3, 2.5]),
                ([2.2, 0.5, 0.0], [2.5, 0.8, 2.5]),
            ],
        },
        // Into a shelf's compartment (boards 5 cm thick, 0.55 m apart, sides and back), past a
        // cabinet standing in the way.
        Scene {
            name: "shelf",
            radius: 0.065,
            dt: 0.2,
            start: [0.5, 2.0, 1.2],
            goal: [3.5, 2.0, 0.92],
            boxes: vec![
                ([3.3, 0.5, 0.0], [3.7, 3.5, 0.05]),
                ([3.3, 0.5, 0.6], [3.7, 3.5, 0.65]),
                ([3.3, 0.5, 1.2], [3.7, 3.5, 1.25]),
                ([3.3, 0.5, 1.8], [3.7, 3.5, 1.85]),
                ([3.3, 0.45, 0.0], [3.7, 0.5, 1.85]),
                ([3.3, 3.5, 0.0], [3.7, 3.55, 1.85]),
                ([3.7, 0.5, 0.0], [3.75, 3.5, 1.85]),
                ([1.5, 1.4, 0.0], [1.8, 2.6, 1.6]),
            ],
        },
        // An S-shaped corridor: two 0.2 m walls from opposite sides of the room, the goal behind
        // both, the straight line through both.
        Scene {
            name: "corridor",
            radius: 0.1,
            dt: 0.24,
            start: [0.5, 0.5, 1.0],
            goal: [0.5, 3.5, 1.0],
            boxes: vec![([0.0, 1.6, 0.0], [3.2, 1.8, 2.5]), ([1.0, 2.8, 0.0], [4.5, 3.0, 2.5])],
        },
    ]
}

fn vector(v: [f64; 3]) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

/// The scene's config, docs/hardware.md's recipe: jerk input (`max_jerk` = 8 m/s³), N = 30 steps of
/// the scene's dt, α = 40 (the penalty falls off within a Crazyflie's size), the global strategy,
/// with or without the room.
fn config(scene: &Scene, room: bool) -> String {
    config_with(scene, room, "[model]\ninput = \"jerk\"\n", "max_jerk = 8.0\n")
}

/// The same scene with the seed's double integrator (acceleration input): what the tests of the
/// export gate and of the penalty at the walls were measured with.
fn acceleration_config(scene: &Scene, room: bool) -> String {
    config_with(scene, room, "", "")
}

fn config_with(scene: &Scene, room: bool, model: &str, limits: &str) -> String {
    let mut t = format!(
        "{model}[horizon]\nsteps = 30\ndt = {}\n[start]\nposition = {}\n[goal]\nposition = {}\n[limits]\n\
         max_accel = 2.0\n{limits}[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n\
         [vehicle]\nradius = {}\n[penalty]\nalpha = 40.0\n[initial_guess]\nstrategy = \"global\"\n",
        scene.dt,
        vector(scene.start),
        vector(scene.goal),
        scene.radius
    );
    if room {
        t += &format!("[workspace]\nmin = {}\nmax = {}\n", vector(ROOM_MIN), vector(ROOM_MAX));
    }
    for (min, max) in &scene.boxes {
        t += &format!("[[obstacles]]\nmin = {}\nmax = {}\n", vector(*min), vector(*max));
    }
    t
}

/// One row of the Crazyflie file: its duration and 8 coefficients for each of x, y, z, yaw.
struct Piece {
    duration: f64,
    coefficients: [[f64; 8]; 4],
}

/// The file as `uav_trajectory.Trajectory.loadcsv` reads it: a header, then 33 numbers a row.
fn read_export(bytes: &[u8]) -> Vec<Piece> {
    let text = String::from_utf8(bytes.to_vec()).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 33, "{header:?}");
    assert_eq!((header[0], header[1], header[32]), ("Duration", "x^0", "yaw^7"));
    lines
        .map(|line| {
            let row: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            assert_eq!(row.len(), 33, "{line}");
            Piece {
                duration: row[0],
                coefficients: std::array::from_fn(|a| std::array::from_fn(|i| row[1 + 8 * a + i])),
            }
        })
        .collect()
}

/// Position at time t: the piece whose summed durations hold t, Horner from the highest power.
fn position(pieces: &[Piece], t: f64) -> [f64; 3] {
    let mut begin = 0.0;
    for (k, p) in pieces.iter().enumerate() {
        if t <= begin + p.duration || k + 1 == pieces.len() {
            let tau = t - begin;
            return std::array::from_fn(|a| p.coefficients[a].iter().rev().fold(0.0, |acc, &c| acc * tau + c));
        }
        begin += p.duration;
    }
    panic!("no pieces")
}

/// The m-th time derivative on every axis at time t (m = 0: the position), from the piece
/// that holds t, or from `piece` itself at its own τ when given (the two sides of a join).
fn derivative(pieces: &[Piece], piece: Option<(usize, f64)>, t: f64, m: usize) -> [f64; 3] {
    let (k, tau) = piece.unwrap_or_else(|| {
        let mut begin = 0.0;
        for (k, p) in pieces.iter().enumerate() {
            if t <= begin + p.duration || k + 1 == pieces.len() {
                return (k, t - begin);
            }
            begin += p.duration;
        }
        panic!("no pieces")
    });
    std::array::from_fn(|a| {
        let c = &pieces[k].coefficients[a];
        (m..8).map(|i| c[i] * (i - m + 1..=i).map(|f| f as f64).product::<f64>() * tau.powi((i - m) as i32)).sum()
    })
}

/// Signed distance from p to the box: Euclidean outside, minus the depth inside.
fn box_distance(p: [f64; 3], min: [f64; 3], max: [f64; 3]) -> f64 {
    let gaps: Vec<f64> = (0..3).map(|i| (min[i] - p[i]).max(p[i] - max[i])).collect();
    let outside: f64 = gaps.iter().map(|g| g.max(0.0).powi(2)).sum::<f64>().sqrt();
    if outside > 0.0 { outside } else { gaps.iter().copied().fold(f64::NEG_INFINITY, f64::max) }
}

#[test]
fn lab_scenes_keep_the_body_off_every_box_and_inside_the_room_in_the_exported_file() {
    let sandbox = Sandbox::new();
    for scene in scenes() {
        let name = scene.name;
        let file = sandbox.write(&format!("{name}.toml"), config(&scene, true));
        let run = sandbox.plan(&[
            "--config",
            &file,
            "--out",
            "t.csv",
            "--summary",
            "s.json",
            "--export-crazyflie",
            "cf.csv",
            "-q",
        ]);
        run.expect_code(0).expect_no_panic();
        let pieces = read_export(&sandbox.read("cf.csv"));
        assert_eq!(pieces.len(), 30, "{name}");
        let total = pieces.iter().fold(0.0, |s, p| s + p.duration);
        assert_eq!(total, 30.0 * scene.dt, "{name}: the durations sum to exactly N·dt in file order");
        // Jerk input: the acceleration (the thrust the firmware feeds forward) is continuous at
        // every join and zero at both ends; it and the jerk keep their limits at every sample.
        for end in [derivative(&pieces, Some((0, 0.0)), 0.0, 2), derivative(&pieces, None, total, 2)] {
            assert!(end.iter().all(|a| a.abs() < 1e-9), "{name}: the acceleration at an end is {end:?}");
        }
        for k in 1..pieces.len() {
            let before = derivative(&pieces, Some((k - 1, pieces[k - 1].duration)), 0.0, 2);
            let after = derivative(&pieces, Some((k, 0.0)), 0.0, 2);
            for a in 0..3 {
                assert!(
                    (before[a] - after[a]).abs() < 1e-9,
                    "{name}: the acceleration steps at join {k}: {before:?} {after:?}"
                );
            }
        }
        let r = scene.radius;
        let (mut closest_box, mut closest_wall) = (f64::INFINITY, f64::INFINITY);
        let samples = 6000;
        for i in 0..=samples {
            let t = total * i as f64 / samples as f64;
            let p = position(&pieces, t);
            let (a, j) = (derivative(&pieces, None, t, 2), derivative(&pieces, None, t, 3));
            for c in 0..3 {
                assert!(a[c].abs() <= 2.0 + HARD && j[c].abs() <= 8.0 + HARD, "{name}: a {a:?}, jerk {j:?} at t = {t}");
            }
            for (b, (min, max)) in scene.boxes.iter().enumerate() {
                let d = box_distance(p, *min, *max) - r;
                closest_box = closest_box.min(d);
                assert!(d >= 0.0, "{name}: the body is {d} m into box {b} at t = {t} ({p:?})");
            }
            for a in 0..3 {
                let wall = (p[a] - ROOM_MIN[a]).min(ROOM_MAX[a] - p[a]) - r;
                closest_wall = closest_wall.min(wall);
                assert!(wall >= -HARD, "{name}: the body is {} m through a wall on axis {a} at t = {t}", -wall);
            }
        }
        let end = position(&pieces, total);
        let miss = (0..3).map(|a| (end[a] - scene.goal[a]).powi(2)).sum::<f64>().sqrt();
        assert!(miss <= 0.05, "{name}: ends {miss} m from the goal");
        // The summary's exact minima are never above what the samples saw, and close to it.
        let s = json(&sandbox.read("s.json"));
        assert_eq!(s["vehicle_radius"].as_f64(), Some(r));
        let (path, wall) = (s["path_clearance"].as_f64().unwrap(), s["workspace_clearance"].as_f64().unwrap());
        assert!(path <= closest_box + 1e-9 && path >= closest_box - 1e-3, "{name}: {path} vs sampled {closest_box}");
        assert!(wall <= closest_wall + 1e-9 && wall >= closest_wall - 1e-3, "{name}: {wall} vs sampled {closest_wall}");
        assert_eq!(s["workspace"]["inside"].as_bool(), Some(true), "{name}");
        assert!(s.get("unsafe_export").is_none(), "{name}");
    }
}

#[test]
fn boxes_standing_on_the_floor_push_at_the_floor_and_the_corridor_needs_the_global_start() {
    // The penalty's product of softplus factors vanishes at a box's faces; a box standing on the
    // floor is extended through it for the penalty (docs/formulation.md), so the straight
    // bang-bang start to the low goal behind the window's wall no longer slips through the
    // corner between the wall and the floor (it entered the wall by the body's whole 0.2 m;
    // with the shipped α = 10, the sharper recipe's α = 40 still needs the global start).
    let sandbox = Sandbox::new();
    let scenes = scenes();
    let clearance_with = |name: &str, strategy: &str| {
        let scene = scenes.iter().find(|s| s.name == name).unwrap();
        let file = sandbox.write("scene.toml", acceleration_config(scene, true));
        let set = format!("initial_guess.strategy=\"{strategy}\"");
        let args =
            ["--config", &file, "--set", &set, "--set", "penalty.alpha=10", "--summary", "s.json", "--out", "t.csv"];
        sandbox.plan(&args).expect_code(0);
        sandbox.json("s.json")["path_clearance"].as_f64().unwrap()
    };
    assert!(clearance_with("window", "bang-bang") > 0.0);
    assert!(clearance_with("low window", "bang-bang") > 0.0);
    // Two walls in an S: the straight start goes through both (reported, exit 0 without
    // --strict); the global strategy's route is what the recipe is for.
    assert!(clearance_with("corridor", "bang-bang") < 0.0);
    assert!(clearance_with("corridor", "global") > 0.0);
}

#[test]
fn in_the_plane_a_wall_on_the_floor_is_flown_over_and_a_gap_the_body_fits_is_kept_open() {
    // 2D: a 0.2 m wall across the way standing on the room's floor y = 0 (or 0.15 m above it:
    // no room for a 0.2 m body, so the penalty mirrors it through the floor as well), then 0.25 m
    // above it (the body fits under it, the box is not mirrored, and the plan takes the gap).
    let sandbox = Sandbox::new();
    let plan_with = |bottom: f64| {
        let config = format!(
            "[horizon]\nsteps = 30\ndt = 0.2\n[start]\nposition = [0.6, 0.5]\n[goal]\nposition = [3.9, 0.5]\n\
             [limits]\nmax_accel = 2.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n\
             [vehicle]\nradius = 0.1\n[workspace]\nmin = [0.0, 0.0]\nmax = [4.5, 4.0]\n\
             [[obstacles]]\nmin = [1.9, {bottom}]\nmax = [2.1, 2.4]\n"
        );
        let file = sandbox.write("wall.toml", config);
        let args = ["--config", &file, "--set", "initial_guess.strategy=\"bang-bang\"", "--summary", "s.json"];
        sandbox.plan(&[&args[..], &["--out", "t.csv", "-q"]].concat()).expect_code(0);
        let csv = sandbox.csv("t.csv");
        let ys: Vec<f64> = csv.numbers("py").into_iter().flatten().collect();
        (
            sandbox.json("s.json")["path_clearance"].as_f64().unwrap(),
            ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    for bottom in [0.0, 0.15] {
        let (clearance, highest) = plan_with(bottom);
        assert!(clearance > 0.0 && highest > 2.4 + 0.1, "bottom {bottom}: clearance {clearance}, highest y {highest}");
    }
    let (clearance, highest) = plan_with(0.25);
    assert!(clearance > 0.0 && highest < 1.0, "the gap: clearance {clearance}, highest y {highest}");
}

#[test]
fn without_the_room_the_gap_scene_flies_under_the_floor() {
    // What the workspace is for: the same scene without it dives below z = 0 under the ceiling.
    let sandbox = Sandbox::new();
    let gap = scenes().into_iter().find(|s| s.name == "gap").unwrap();
    let file = sandbox.write("gap.toml", acceleration_config(&gap, false));
    sandbox.plan(&["--config", &file, "--set", "penalty.alpha=10", "--out", "t.csv", "-q"]).expect_code(0);
    let csv = sandbox.csv("t.csv");
    let lowest = csv.numbers("pz").into_iter().flatten().fold(f64::INFINITY, f64::min);
    assert!(lowest < -0.1, "the unbounded plan stays above the floor ({lowest}): the scene tests nothing");
}

#[test]
fn a_colliding_plan_writes_no_export_and_write_failed_writes_it_marked() {
    // The doorway with a weak penalty and the straight guess to a goal behind the wall: through it.
    let sandbox = Sandbox::new();
    let door = scenes().into_iter().find(|s| s.name == "doorway").unwrap();
    let file = sandbox.write("door.toml", acceleration_config(&door, true));
    let through = [
        "--config",
        &file,
        "--set",
        "weights.obstacle=0.1",
        "--set",
        "initial_guess.strategy=\"bang-bang\"",
        "--set",
        "goal.position=[3.5, 0.5, 1.0]",
        "--out",
        "t.csv",
        "--summary",
        "s.json",
        "--export-crazyflie",
        "cf.csv",
    ];
    let run = sandbox.plan(&through);
    run.expect_code(0).expect_stderr_contains("the Crazyflie export cf.csv was not written");
    assert!(!sandbox.exists("cf.csv"), "a colliding plan was exported");
    let s = sandbox.json("s.json");
    assert_eq!(s["collision_free"].as_bool(), Some(false));
    assert!(s["path_clearance"].as_f64().unwrap() < 0.0 && s.get("unsafe_export").is_none());
    // --strict: exit 4, still no export.
    let strict: Vec<&str> = through.iter().copied().chain(["--strict"]).collect();
    sandbox.plan(&strict).expect_code(4);
    assert!(!sandbox.exists("cf.csv"));
    // --write-failed: written, named in the summary, warned about.
    let failed: Vec<&str> = through.iter().copied().chain(["--write-failed"]).collect();
    sandbox.plan(&failed).expect_code(0).expect_stderr_contains("do not fly it");
    assert_eq!(read_export(&sandbox.read("cf.csv")).len(), 30);
    assert_eq!(sandbox.json("s.json")["unsafe_export"].as_str(), Some("cf.csv"));
}

#[test]
fn bad_radius_and_workspace_values_are_exit_2_naming_the_key_and_write_nothing() {
    let sandbox = Sandbox::new();
    let door = scenes().into_iter().find(|s| s.name == "doorway").unwrap();
    let file = sandbox.write("door.toml", config(&door, true));
    for (set, key) in [
        ("vehicle.radius=-0.1", "vehicle.radius"),
        ("vehicle.radius=1.5", "vehicle.radius"), // the 2.5 m room's height holds no 3 m body
        ("vehicle.radius=\"big\"", "vehicle.radius"),
        ("workspace.min=[0, 0]", "workspace.min"),
        ("workspace.max=[0, 4, 2.5]", "workspace"),
        ("start.position=[0.05, 0.8, 1.0]", "start.position"), // the body would touch the wall
        ("goal.position=[3.6, 3.2, -0.5]", "goal.position"),
        ("start.velocity=[-6, 0, 0]", "start.velocity"), // out through x = 0 in the first step
        ("export.altitude=-1", "export.altitude"),
    ] {
        let run = sandbox.plan(&["--config", &file, "--set", set, "--out", "t.csv", "--summary", "s.json"]);
        run.expect_code(2).expect_stderr_contains(key);
        assert!(!sandbox.exists("t.csv") && !sandbox.exists("s.json"), "{set}: something was written");
    }
    // 2D: the seed's goal (10, 8) is outside a 5 m square room.
    let seed = crate::common::scenarios::config("default");
    let run = sandbox.plan(&[
        "--config",
        &seed,
        "--set",
        "workspace.min=[0, 0]",
        "--set",
        "workspace.max=[5, 5]",
        "--out",
        "t.csv",
    ]);
    run.expect_code(2).expect_stderr_contains("goal.position").expect_stderr_contains("outside the workspace");
}

#[test]
fn a_2d_room_holds_the_exact_path_between_the_knots_in_both_formulations() {
    // The seed with a 0.3 m body in a room whose floor y = −0.3 puts the start's centre on its
    // bound and whose far wall x = 10.3 the goal's: without the room the path dips to y = −0.006
    // and overshoots to x = 10.0007, so both walls bind. The dense CSV (the exact motion every
    // 5 ms) stays in the room shrunk by the radius, with either transcription.
    let sandbox = Sandbox::new();
    let seed = crate::common::scenarios::config("default");
    for formulation in ["multiple-shooting", "single-shooting"] {
        let run = sandbox.plan(&[
            "--config",
            &seed,
            "--set",
            "workspace.min=[-0.5, -0.3]",
            "--set",
            "workspace.max=[10.3, 8.5]",
            "--set",
            "vehicle.radius=0.3",
            "--set",
            &format!("solver.formulation=\"{formulation}\""),
            "--sample-dt",
            "0.005",
            "--out",
            "t.csv",
            "--summary",
            "s.json",
            "-q",
        ]);
        run.expect_code(0);
        let csv = sandbox.csv("t.csv");
        let (xs, ys) = (csv.numbers("px"), csv.numbers("py"));
        let mut closest = f64::INFINITY;
        for (x, y) in xs.into_iter().flatten().zip(ys.into_iter().flatten()) {
            let wall = (x + 0.5).min(10.3 - x).min(y + 0.3).min(8.5 - y) - 0.3;
            closest = closest.min(wall);
            assert!(wall >= -HARD, "{formulation}: the body crosses a wall at ({x}, {y}) by {}", -wall);
        }
        let s = sandbox.json("s.json");
        let exact = s["workspace_clearance"].as_f64().unwrap();
        assert!(exact <= closest + 1e-9 && exact >= closest - 1e-4, "{formulation}: {exact} vs sampled {closest}");
        assert!(s["path_clearance"].as_f64().unwrap() >= 0.0, "{formulation}: the body touches the block");
    }
}

#[test]
fn a_one_step_plan_is_exported_as_two_exact_halves() {
    // One row reads as a 1-D array in numpy.loadtxt without ndmin=2: two rows load everywhere.
    let sandbox = Sandbox::new();
    let scene =
        Scene { name: "one step", radius: 0.1, dt: 0.2, start: [1.0, 1.0, 1.0], goal: [2.0, 1.5, 1.0], boxes: vec![] };
    let file = sandbox.write("one.toml", acceleration_config(&scene, true));
    let run = sandbox.plan(&[
        "--config",
        &file,
        "--set",
        "horizon.steps=1",
        "--set",
        "horizon.dt=1.0",
        "--set",
        "initial_guess.strategy=\"bang-bang\"",
        "--out",
        "t.csv",
        "--export-crazyflie",
        "cf.csv",
        "-q",
    ]);
    run.expect_code(0);
    let pieces = read_export(&sandbox.read("cf.csv"));
    assert_eq!(pieces.len(), 2);
    assert_eq!((pieces[0].duration, pieces[1].duration), (0.5, 0.5));
    // The halves are one motion: the CSV's p_0 + v_0 τ + ½ a_0 τ² at every sample.
    let csv = sandbox.csv("t.csv");
    let (row, a) = (csv.row(0), csv.row(0));
    for i in 0..=100 {
        let t = i as f64 / 100.0;
        let p = position(&pieces, t);
        for axis in 0..3 {
            let exact = row[2 + axis] + row[5 + axis] * t + 0.5 * a[8 + axis] * t * t;
            assert!((p[axis] - exact).abs() < 1e-12, "axis {axis} at t = {t}: {} vs {exact}", p[axis]);
        }
    }
}

// The workspace constraints of both transcriptions (`transcription::workspace_rows`), through the
// library: affine rows whose Jacobian is exact, bounds that are the room less the radius.
mod transcription {
    use plan::model::body::Workspace;
    use plan::model::problem::{Formulation, Problem};
    use plan::transcription::nlp::{MultipleShooting, Nlp};
    use plan::transcription::single_shooting::SingleShooting;

    /// A 3D problem of `steps` with a room and a 0.2 m body.
    fn problem(steps: usize) -> Problem<3> {
        let mut p = Problem::at_rest(steps, 0.3, [1.0, 1.0, 1.0], [3.0, 2.0, 1.5], 2.0);
        p.workspace = Some(Workspace { min: [0.0, 0.0, 0.0], max: [4.0, 3.0, 2.5] });
        p.vehicle_radius = 0.2;
        p
    }

    /// The rows after the first `skip` are affine in x: g(x) − g(0) = J x for every x, which
    /// checks every entry and its place; and each (row, column) appears once.
    fn check_affine(nlp: &impl Nlp, skip: usize, x: &[f64]) {
        let (m, nnz) = (nlp.constraints(), nlp.jacobian_nonzeros());
        let (mut rows, mut cols, mut values) = (vec![0; nnz], vec![0; nnz], vec![0.0; nnz]);
        nlp.jacobian_structure(&mut rows, &mut cols);
        nlp.jacobian_values(x, &mut values);
        let (mut g, mut g0) = (vec![0.0; m], vec![0.0; m]);
        nlp.constraint_values(x, &mut g);
        nlp.constraint_values(&vec![0.0; x.len()], &mut g0);
        let mut jx = vec![0.0; m];
        for e in 0..nnz {
            jx[rows[e] as usize] += values[e] * x[cols[e] as usize];
        }
        for i in skip..m {
            assert!((g[i] - g0[i] - jx[i]).abs() < 1e-12, "row {i}: {} vs {}", g[i] - g0[i], jx[i]);
        }
        let mut seen: Vec<(i32, i32)> = rows.into_iter().zip(cols).collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), nnz);
    }

    #[test]
    fn multiple_shooting_bounds_the_knots_and_rows_the_middle_control_points() {
        let p = problem(5);
        let plain = Problem { workspace: None, ..p.clone() };
        let (a, b) = (MultipleShooting::new(&plain), MultipleShooting::new(&p));
        assert_eq!(b.constraints(), a.constraints() + 3 * 4, "q_1..q_4, three axes");
        assert_eq!(b.jacobian_nonzeros(), a.jacobian_nonzeros() + 2 * 3 * 4);
        let z: Vec<f64> = (0..b.variables()).map(|i| (0.37 * i as f64).sin() + 0.1 * i as f64).collect();
        check_affine(&b, a.constraints(), &z);
        // Row q_2,y is p_2,y + (dt/2)·v_2,y, bounded by the room less the radius.
        let mut g = vec![0.0; b.constraints()];
        b.constraint_values(&z, &mut g);
        let x2 = plan::model::trajectory::state_index::<3>(2, 2);
        assert_eq!(g[a.constraints() + 3 + 1], z[x2 + 1] + 0.15 * z[x2 + 4]);
        let (mut lower, mut upper) = (vec![0.0; b.constraints()], vec![0.0; b.constraints()]);
        b.constraint_bounds(&mut lower, &mut upper);
        assert_eq!((lower[a.constraints() + 5], upper[a.constraints() + 5]), (0.2, 2.3), "z of q_2");
        let (mut lower, mut upper) = (vec![0.0; b.variables()], vec![0.0; b.variables()]);
        b.variable_bounds(&mut lower, &mut upper);
        assert_eq!((lower[x2], upper[x2], lower[x2 + 2], upper[x2 + 2]), (0.2, 3.8, 0.2, 2.3));
        let x0 = plan::model::trajectory::state_index::<3>(2, 0);
        assert!(lower[x0] < -1e18, "p_0 is the start's, not bounded");
    }

    #[test]
    fn single_shooting_rows_are_the_rolled_out_knots_and_middle_points() {
        let mut p = problem(4);
        p.formulation = Formulation::SingleShooting;
        let plain = Problem { workspace: None, ..p.clone() };
        let (a, b) = (SingleShooting::new(&plain).unwrap(), SingleShooting::new(&p).unwrap());
        assert_eq!(b.constraints(), a.constraints() + 3 * (4 + 3));
        let u: Vec<f64> = (0..b.variables()).map(|i| (0.7 * i as f64).cos()).collect();
        check_affine(&b, a.constraints(), &u);
        // The rows against the roll-out by hand.
        let z = b.expand(&u);
        let mut g = vec![0.0; b.constraints()];
        b.constraint_values(&u, &mut g);
        for k in 1..=4 {
            let x = plan::model::trajectory::state_index::<3>(2, k);
            for i in 0..3 {
                assert!((g[3 * (k - 1) + i] - z[x + i]).abs() < 1e-14, "p_{k}");
                if k < 4 {
                    let q = z[x + i] + 0.15 * z[x + 3 + i];
                    assert!((g[12 + 3 * (k - 1) + i] - q).abs() < 1e-14, "q_{k}");
                }
            }
        }
    }
}
