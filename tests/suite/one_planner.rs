//! One planner in both dimensions, through the binary: what a 2D run does a 3D run does too —
//! `penalty.ensure_clearance` refinement (checked against the test's own sampling of the exact
//! path), `plan sweep` over a 3D base config (each trajectory byte for byte its single run),
//! `--max-seconds` for a whole global run, the `penalty.alpha` warnings, and a summary with
//! every field of a 2D one.

use std::collections::BTreeSet;

use serde_json::Value;

use crate::common::harness::{Sandbox, repo_file};

/// A 3D scene whose straight solve crosses a 0.1 m wall between two knots 1 m apart (α = 50: the
/// penalty at the knots, 0.3 and 0.6 m from the wall, is nothing), off centre so that a detour
/// has a side to take.
const THIN_WALL_3D: &str = "[horizon]\nsteps = 10\ndt = 0.5\n[start]\nposition = [0.0, 0.0, 1.0]\n\
    [goal]\nposition = [10.0, 0.0, 1.0]\n[limits]\nmax_accel = 6.0\n[weights]\ncontrol = 0.1\n\
    smoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n[penalty]\nalpha = 50.0\n\
    [[obstacles]]\nmin = [5.3, -1.5, 0.0]\nmax = [5.4, 0.7, 2.0]\n";

/// The wall of [`THIN_WALL_3D`].
const WALL: ([f64; 3], [f64; 3]) = ([5.3, -1.5, 0.0], [5.4, 0.7, 2.0]);

/// The signed distance of `p` to the box: Euclidean outside, minus the depth inside.
fn signed_distance(p: [f64; 3], (min, max): ([f64; 3], [f64; 3])) -> f64 {
    let d: Vec<f64> = (0..3).map(|i| (min[i] - p[i]).max(p[i] - max[i])).collect();
    let outside: f64 = d.iter().map(|x| x.max(0.0).powi(2)).sum::<f64>().sqrt();
    if outside > 0.0 { outside } else { d.iter().copied().fold(f64::NEG_INFINITY, f64::max) }
}

/// The smallest signed distance to `wall` over the exact path of a 3D trajectory CSV
/// (p + v·τ + ½·a·τ² on each interval), sampled 2 000 times per interval: an upper bound on the
/// true minimum, within a few mm of it here.
fn sampled_clearance(csv: &str, wall: ([f64; 3], [f64; 3])) -> f64 {
    let rows: Vec<Vec<f64>> =
        csv.lines().skip(1).map(|l| l.split(',').map(|c| c.parse().unwrap_or(f64::NAN)).collect()).collect();
    let mut best = f64::INFINITY;
    for w in rows.windows(2) {
        let (r, dt) = (&w[0], w[1][1] - w[0][1]);
        for s in 0..=2000 {
            let tau = dt * s as f64 / 2000.0;
            let p = std::array::from_fn(|i| r[2 + i] + tau * (r[5 + i] + 0.5 * r[8 + i] * tau));
            best = best.min(signed_distance(p, wall));
        }
    }
    best
}

#[test]
fn ensure_clearance_in_3d_takes_the_path_out_of_a_thin_wall_it_crossed_between_knots() {
    let sandbox = Sandbox::new();
    let config = sandbox.write("wall.toml", THIN_WALL_3D);
    let run = sandbox.plan(&["--config", &config, "--out", "plain.csv", "--summary", "plain.json"]);
    // The penalty vanishing between the knots is warned about, and the collision named.
    run.expect_code(0)
        .expect_stderr_contains("too sharp for the sample spacing")
        .expect_stderr_contains("the exact path enters obstacle 0 by 0.0500 m (segment 5");
    let crossing = sampled_clearance(&sandbox.read_string("plain.csv"), WALL);
    assert!(crossing < -0.04, "the plain solve goes through the wall: {crossing}");
    assert_eq!(sandbox.json("plain.json")["collision_free"], false);

    let margin = 0.05;
    let set = format!("penalty.ensure_clearance={margin}");
    let args = ["--config", &config, "--set", &set, "--strict", "--out", "clear.csv", "--summary", "clear.json"];
    sandbox.plan(&args).expect_code(0);
    let s = sandbox.json("clear.json");
    assert_eq!(s["clearance_reached"], true, "{s:#}");
    assert!(s["rounds"].as_array().unwrap().len() >= 2, "refined: {:#}", s["rounds"]);
    assert!(s["rounds"][1]["samples_per_step"].as_u64().unwrap() > 1, "sampled between knots: {:#}", s["rounds"]);
    let clear = sampled_clearance(&sandbox.read_string("clear.csv"), WALL);
    assert!(clear >= margin - 1e-9, "the exact path keeps {clear} m from the wall, the margin is {margin}");
    // The summary's clearance is a lower bound of the sampled one (which only bounds from above).
    let reported = s["path_clearance"].as_f64().unwrap();
    assert!(reported <= clear + 1e-12 && reported >= margin, "{reported} vs sampled {clear}");
    assert_eq!(s["requirements"]["ensure_clearance"]["held"], true);
}

/// A sweep spec over `configs/pillar_3d.toml`.
fn pillar_spec(sandbox: &Sandbox) -> String {
    let base = repo_file("configs/pillar_3d.toml");
    sandbox.write(
        "spec.toml",
        format!(
            "config = {:?}\n[grid]\n\"goal.position\" = [[10, 0, 1], [9, 1, 1.5]]\n\"weights.obstacle\" = [200, 400]\n",
            base.display().to_string()
        ),
    )
}

#[test]
fn a_sweep_over_a_3d_base_config_writes_each_point_as_its_single_run() {
    let sandbox = Sandbox::new();
    let spec = pillar_spec(&sandbox);
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--jobs", "2"]).expect_code(0).expect_no_panic();
    let table = sandbox.read("out/results.csv");
    let mut reader = csv::Reader::from_reader(table.as_slice());
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<Vec<String>> = reader.records().map(|r| r.unwrap().iter().map(String::from).collect()).collect();
    assert_eq!(rows.len(), 4);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("{name}: {header:?}"));
    let base = repo_file("configs/pillar_3d.toml");
    for (p, (goal, weight)) in
        [("[10, 0, 1]", "200"), ("[10, 0, 1]", "400"), ("[9, 1, 1.5]", "200"), ("[9, 1, 1.5]", "400")]
            .into_iter()
            .enumerate()
    {
        let (goal_set, weight_set) = (format!("goal.position={goal}"), format!("weights.obstacle={weight}"));
        let args = [base.to_str().unwrap(), "--set", &goal_set, "--set", &weight_set];
        let single = sandbox
            .plan(&[&["--config"][..], &args, &["--out", "single.csv", "--summary", "single.json", "-q"]].concat());
        single.expect_code(0);
        let written = sandbox.read(&format!("out/trajectories/000/{p:06}.csv"));
        assert_eq!(
            written,
            sandbox.read("single.csv"),
            "point {p}: the sweep's trajectory differs from its single run"
        );
        assert!(sandbox.read_string("single.csv").starts_with("k,t,px,py,pz,"), "a 3D trajectory");
        let summary = sandbox.json("single.json");
        assert_eq!(rows[p][col("problem_hash")], format!("h{}", summary["problem_hash"].as_str().unwrap()));
        assert_eq!(rows[p][col("cost")].parse::<f64>().unwrap(), summary["cost"].as_f64().unwrap(), "point {p}");
        assert_eq!(rows[p][col("exit_code")], summary["exit_code"].to_string(), "point {p}");
    }
}

#[test]
fn max_seconds_ends_a_3d_global_run_route_search_and_starts_alike() {
    let sandbox = Sandbox::new();
    // A room with a wall: the lattice route search alone takes longer than a millisecond.
    let mut text = String::from(
        "[horizon]\nsteps = 40\ndt = 0.4\n[start]\nposition = [2.0, 0.0, 2.0]\n[goal]\nposition = [38.0, 0.0, 2.0]\n\
         [limits]\nmax_accel = 3.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n\
         [initial_guess]\nstrategy = \"global\"\nroutes = 4\n",
    );
    for (min, max) in [
        ([-1.0, -11.0, -1.0], [41.0, 11.0, 0.0]),
        ([-1.0, -11.0, 4.0], [41.0, 11.0, 5.0]),
        ([-1.0, -11.0, 0.0], [41.0, -10.0, 4.0]),
        ([-1.0, 10.0, 0.0], [41.0, 11.0, 4.0]),
        ([20.1, -10.0, 0.0], [20.3, 6.0, 4.0]),
    ] {
        text.push_str(&format!("[[obstacles]]\nmin = {min:?}\nmax = {max:?}\n"));
    }
    let config = sandbox.write("room.toml", text);
    let unbounded = sandbox.plan(&["--config", &config, "-q", "--out", "all.csv", "--summary", "all.json"]);
    unbounded.expect_code(0);
    let all = sandbox.json("all.json");
    assert!(all["starts"].as_array().unwrap().len() > 2, "{:#}", all["starts"]);
    let run = sandbox.plan(&[
        "--config",
        &config,
        "-q",
        "--max-seconds",
        "0.001",
        "--out",
        "cut.csv",
        "--summary",
        "cut.json",
    ]);
    run.expect_no_panic();
    let s = sandbox.json("cut.json");
    assert_ne!(run.code, Some(0), "a run the budget cut short is no success: {s:#}");
    assert_eq!(s["route_search"]["cut_short"], true, "{:#}", s["route_search"]);
    assert_eq!(s["status"], "max_cpu_time");
    // No start begins once the budget is spent: only the seed's (which always runs).
    assert_eq!(s["starts"].as_array().unwrap().len(), 1, "{:#}", s["starts"]);
}

#[test]
fn the_alpha_warnings_fire_in_3d_as_in_2d() {
    let sandbox = Sandbox::new();
    let pillar = repo_file("configs/pillar_3d.toml");
    let pillar = pillar.to_str().unwrap();
    // The pillar is 2 m wide: α = 1 gives α·L = 1, far below the ≈ 4.24 at which the penalty
    // stops leaking; 1 m outside it the penalty is ln(1 + e^−1)·ln(1 + e^3) / ln(1 + e)² of its
    // value at the centre (only the factor of the axis stepped along changes), 55.374 %.
    let ratio = (1.0 + (-1f64).exp()).ln() * (1.0 + 3f64.exp()).ln() / (1.0 + 1f64.exp()).ln().powi(2);
    let soft = sandbox.plan(&["--config", pillar, "--set", "penalty.alpha=1", "--check"]);
    soft.expect_code(0).expect_stderr_contains(&format!(
        "penalty.alpha = 1 is too soft for obstacle 0 (smallest half-size L = 1.000 m): 1.000 m outside it the \
         penalty is still {:.3} % of its value at the centre",
        100.0 * ratio
    ));
    // α = 100 on 20 samples over 10 m: α × spacing = 50 > 10.
    let sharp = sandbox.plan(&["--config", pillar, "--set", "penalty.alpha=100", "--check"]);
    sharp.expect_code(0).expect_stderr_contains("penalty.alpha = 100 is too sharp for the sample spacing");
    // ensure_clearance checks the exact path, so the sharp one is not warned about with it.
    let checked = sandbox.plan(&[
        "--config",
        pillar,
        "--set",
        "penalty.alpha=100",
        "--set",
        "penalty.ensure_clearance=0.1",
        "--check",
    ]);
    checked.expect_code(0);
    assert!(!checked.stderr.contains("too sharp"), "{}", checked.stderr);
    let plain = sandbox.plan(&["--config", pillar, "--check"]);
    assert!(!plain.stderr.contains("penalty.alpha"), "the shipped α suits the pillar: {}", plain.stderr);
}

/// Every key path of a JSON value (objects recursed; of an array, its first element's keys).
fn key_paths(v: &Value, prefix: &str, out: &mut BTreeSet<String>) {
    match v {
        Value::Object(map) => {
            for (k, child) in map {
                let path = format!("{prefix}.{k}");
                out.insert(path.clone());
                key_paths(child, &path, out);
            }
        }
        Value::Array(items) => {
            if let Some(first) = items.first() {
                key_paths(first, &format!("{prefix}[]"), out);
            }
        }
        _ => {}
    }
}

#[test]
fn a_3d_summary_has_every_field_of_a_2d_one() {
    let sandbox = Sandbox::new();
    let flags = [
        "--set",
        "initial_guess.strategy=\"global\"",
        "--set",
        "penalty.ensure_clearance=0.05",
        "--strict",
        "-q",
        "--out",
    ];
    // The pillar without its room, as the plane has none (and there the global route wins).
    let text = std::fs::read_to_string(repo_file("configs/pillar_3d.toml")).unwrap();
    let space = std::path::PathBuf::from(sandbox.write("pillar.toml", crate::common::scenarios::without_room(&text)));
    let plane = repo_file("configs/default.toml");
    for (config, name) in [(&plane, "2d"), (&space, "3d")] {
        let csv = format!("{name}.csv");
        let json = format!("{name}.json");
        let mut args = vec!["--config", config.to_str().unwrap()];
        args.extend(flags);
        args.extend([csv.as_str(), "--summary", json.as_str()]);
        sandbox.plan(&args).expect_no_panic();
    }
    let keys = |name: &str| {
        let mut out = BTreeSet::new();
        key_paths(&sandbox.json(&format!("{name}.json")), "", &mut out);
        out
    };
    let (two, three) = (keys("2d"), keys("3d"));
    let missing: Vec<&String> = two.difference(&three).collect();
    assert!(missing.is_empty(), "fields of a 2D summary a 3D one lacks: {missing:?}");
    let extra: Vec<&String> = three.difference(&two).collect();
    assert!(extra.is_empty(), "fields of a 3D summary a 2D one lacks: {extra:?}");
    for field in [".requirements", ".timing", ".cost_terms", ".obstacle_clearance", ".problem_hash", ".rounds"] {
        assert!(three.contains(field), "{field}");
    }
    let (a, b) = (sandbox.json("2d.json"), sandbox.json("3d.json"));
    assert_eq!(a["schema_version"], b["schema_version"]);
    // Per-axis fields carry the third axis.
    assert_eq!(b["limits"]["max_accel"]["limit_per_axis"].as_array().unwrap().len(), 3);
    assert_eq!(a["limits"]["max_accel"]["limit_per_axis"].as_array().unwrap().len(), 2);
    assert_eq!(b["obstacle_clearance"][0]["position"].as_array().unwrap().len(), 3);
}
