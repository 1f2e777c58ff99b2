//! The outputs of a run in either dimension, through the binary: one summary schema (a 3D
//! summary has every field of a 2D one, a per-axis field D numbers), `--compare` against a 3D
//! reference (passing, and failing in one column), 3D dense output and the 3D plot. The numbers
//! are checked against the test's own arithmetic on the CSV plan wrote (the exact motion
//! p + vτ + ½aτ², the distance to a box), never plan's functions.

use std::collections::BTreeSet;

use crate::common::harness::{Sandbox, repo_file};
use crate::common::scenarios::config;
use serde_json::Value;

/// Every field path of a summary: `a.b` for objects, `a[]` for array elements; the keys of
/// `requirements`, `limits` and compare's per-column objects are names, written `NAME`.
fn paths(value: &Value, prefix: &str, out: &mut BTreeSet<String>) {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                let key = match prefix {
                    "requirements" | "limits" | "compare.tolerance" | "compare.max_difference" => "NAME",
                    _ => k.as_str(),
                };
                let here = if prefix.is_empty() { key.to_string() } else { format!("{prefix}.{key}") };
                out.insert(here.clone());
                paths(v, &here, out);
            }
        }
        Value::Array(items) => {
            let here = format!("{prefix}[]");
            for v in items.iter().filter(|v| v.is_object() || v.is_array()) {
                paths(v, &here, out);
            }
        }
        _ => {}
    }
}

/// A CSV plan wrote, as numbers (an empty field is NaN), with its header.
fn numbers(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines.next().expect("a header").split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|c| if c.is_empty() { f64::NAN } else { c.parse().unwrap() }).collect())
        .collect();
    (header, rows)
}

/// Euclidean distance from `p` to the box [lo, hi] (0 inside), the test's own.
fn box_distance(p: &[f64], lo: &[f64], hi: &[f64]) -> f64 {
    p.iter().zip(lo.iter().zip(hi)).map(|(x, (l, h))| (l - x).max(x - h).max(0.0).powi(2)).sum::<f64>().sqrt()
}

/// The exact position at time `t` of the knot CSV `rows` of a plan in `d` dimensions: from the
/// row of the interval holding t, p + v·τ + ½·a·τ² per axis.
fn position_at(rows: &[Vec<f64>], d: usize, t: f64) -> Vec<f64> {
    let dt = rows[1][1] - rows[0][1];
    let k = ((t / dt).floor() as usize).min(rows.len() - 2);
    let (row, tau) = (&rows[k], t - rows[k][1]);
    (0..d).map(|i| row[2 + i] + tau * (row[2 + d + i] + 0.5 * row[2 + 2 * d + i] * tau)).collect()
}

/// Runs `config` with `extra`, writing `NAME.csv` and `NAME.json`; returns the summary.
fn run(sandbox: &Sandbox, name: &str, config: &str, extra: &[&str]) -> Value {
    let (csv, json) = (format!("{name}.csv"), format!("{name}.json"));
    let mut args = vec!["--config", config, "--out", &csv, "--summary", &json, "-q"];
    args.extend_from_slice(extra);
    let run = sandbox.plan(&args);
    run.expect_no_panic();
    assert!(sandbox.exists(&json), "{run:?}");
    sandbox.json(&json)
}

#[test]
fn a_2d_and_a_3d_summary_have_the_same_fields_with_d_numbers_per_axis() {
    let sandbox = Sandbox::new();
    // Without its room: the plane has none (and there the global strategy's route wins).
    let text = std::fs::read_to_string(repo_file("configs/pillar_3d.toml")).unwrap();
    let pillar = sandbox.write("pillar.toml", crate::common::scenarios::without_room(&text));
    for strategy in ["bang-bang", "multi-start", "global"] {
        let set = format!("initial_guess.strategy=\"{strategy}\"");
        let extra = ["--set", &set, "--set", "limits.max_speed=20", "--strict"];
        let plane = run(&sandbox, "plane", &config("default"), &extra);
        let space = run(&sandbox, "space", &pillar, &extra);
        let (mut a, mut b) = (BTreeSet::new(), BTreeSet::new());
        paths(&plane, "", &mut a);
        paths(&space, "", &mut b);
        assert_eq!(a, b, "{strategy}: the 2D fields (left) and the 3D fields (right)");
        // The same order too (the schema is one struct): the top-level keys as the files have them.
        let keys = |file: &str| -> Vec<String> {
            let text = sandbox.read_string(file);
            text.lines().filter(|l| l.starts_with("  \"")).map(|l| l.split('"').nth(1).unwrap().to_string()).collect()
        };
        assert_eq!(keys("plane.json"), keys("space.json"), "{strategy}");
        assert_eq!(keys("plane.json").len(), plane.as_object().unwrap().len());
        for (s, d) in [(&plane, 2usize), (&space, 3)] {
            assert_eq!(
                (s["schema_version"].as_u64(), s["dimension"].as_u64()),
                (Some(4), Some(d as u64)),
                "{strategy}"
            );
            assert_eq!(s["strategy"], strategy);
            let len = |v: &Value| v.as_array().map(Vec::len);
            assert_eq!(len(&s["path_clearance_position"]), Some(d), "{strategy} {d}D");
            for c in s["obstacle_clearance"].as_array().unwrap() {
                assert_eq!(len(&c["position"]), Some(d), "{strategy} {d}D");
            }
            assert_eq!(len(&s["limits"]["max_accel"]["limit_per_axis"]), Some(d));
            assert_eq!(len(&s["limits"]["max_accel"]["reached_per_axis"]), Some(d));
            assert_eq!(s["path_clearance_exact"], true, "one box: the exact minimum");
            for w in s["routes"].as_array().into_iter().flatten().flat_map(|r| r["waypoints"].as_array().unwrap()) {
                assert_eq!(len(w), Some(d), "{strategy} {d}D route waypoint");
            }
            // Every number the schema promises, and what each must be: the cost is its terms'
            // sum, the timing adds up, the requirements asked for are there.
            let terms: f64 = ["control", "smoothness", "terminal", "obstacle"]
                .iter()
                .map(|t| s["cost_terms"][t].as_f64().unwrap())
                .sum();
            let cost = s["cost"].as_f64().unwrap();
            assert!((terms - cost).abs() <= 1e-12 * cost.abs().max(1.0), "{strategy} {d}D: {terms} vs {cost}");
            let starts = s["starts"].as_array().unwrap();
            assert_eq!(s["timing"]["starts"].as_array().unwrap().len(), starts.len());
            assert_eq!(s["ipopt_return_code"], 0, "{strategy} {d}D: Solve_Succeeded");
            assert_eq!((s["steps"].as_u64(), s["dt"].as_f64()), (Some(20), Some(0.25)));
            for name in ["clearance", "goal", "goal_velocity", "max_speed"] {
                assert_eq!(s["requirements"][name]["held"], true, "{strategy} {d}D: {name}");
            }
            assert_eq!(s["problem_hash"].as_str().map(str::len), Some(16), "{strategy} {d}D");
        }
    }
}

#[test]
fn the_closest_approach_a_summary_names_lies_on_the_written_path_at_its_distance() {
    let sandbox = Sandbox::new();
    let pillar = repo_file("configs/pillar_3d.toml").to_str().unwrap().to_string();
    for (name, config, d, lo, hi) in [
        ("plane", config("default"), 2, vec![3.5, 2.5], vec![6.2, 5.5]),
        ("space", pillar, 3, vec![4.0, -1.0, 0.0], vec![6.0, 1.0, 6.0]),
    ] {
        let s = run(&sandbox, name, &config, &[]);
        let (header, rows) = numbers(&sandbox.read_string(&format!("{name}.csv")));
        assert_eq!(header.len(), 2 + 3 * d);
        let t = s["path_clearance_time"].as_f64().unwrap();
        let at: Vec<f64> =
            s["path_clearance_position"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let on_path = position_at(&rows, d, t);
        for i in 0..d {
            assert!((on_path[i] - at[i]).abs() < 1e-9, "{name}: axis {i} {} vs {}", on_path[i], at[i]);
        }
        let clearance = s["path_clearance"].as_f64().unwrap();
        assert!((box_distance(&at, &lo, &hi) - clearance).abs() < 1e-9, "{name}: {clearance}");
        // No point of the path, sampled finely, is closer.
        let horizon = rows.last().unwrap()[1];
        let sampled = (0..=20_000)
            .map(|j| box_distance(&position_at(&rows, d, horizon * j as f64 / 20_000.0), &lo, &hi))
            .fold(f64::INFINITY, f64::min);
        assert!(sampled >= clearance - 1e-9 && sampled - clearance < 1e-4, "{name}: sampled {sampled}");
    }
}

#[test]
fn compare_takes_a_3d_reference_and_names_the_failing_column() {
    let sandbox = Sandbox::new();
    let pillar = repo_file("configs/pillar_3d.toml").to_str().unwrap().to_string();
    let first = run(&sandbox, "first", &pillar, &[]);
    assert_eq!(first["converged"], true);
    // Its own trajectory as the reference: every one of the 21 × 9 cells matches.
    let s = run(&sandbox, "again", &pillar, &["--compare", "first.csv"]);
    let c = &s["compare"];
    assert_eq!((c["passed"].as_bool(), c["cells_compared"].as_u64()), (Some(true), Some(189)), "{c:#}");
    let columns: BTreeSet<&str> = c["tolerance"].as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(columns, BTreeSet::from(["px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az"]));
    assert_eq!(s["exit_code"], 0);
    // pz of row k = 7 moved by 1e-3 m (the file's line 9): exit 3, that cell named, and its
    // report line; a tolerance for pz that allows it passes.
    let text = sandbox.read_string("first.csv");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[8].split(',').map(String::from).collect();
    let pz: f64 = cells[4].parse().unwrap();
    cells[4] = format!("{:?}", pz + 1e-3);
    lines[8] = cells.join(",");
    sandbox.write("moved.csv", lines.join("\n") + "\n");
    let args = ["--config", &pillar, "--out", "m.csv", "--summary", "m.json", "--compare", "moved.csv"];
    let run = sandbox.plan(&[&args[..], &["--compare-report", "r.csv"]].concat());
    run.expect_code(3).expect_stderr_contains("column pz at k = 7");
    let c = &sandbox.json("m.json")["compare"];
    assert_eq!((c["passed"].as_bool(), c["failing_cells"].as_u64()), (Some(false), Some(1)), "{c:#}");
    let worst = &c["worst_failure"];
    assert_eq!((worst["column"].as_str(), worst["k"].as_u64(), worst["line"].as_u64()), (Some("pz"), Some(7), Some(9)));
    assert!((worst["difference"].as_f64().unwrap() - 1e-3).abs() < 1e-12, "{worst}");
    let max_pz = c["max_difference"]["pz"].as_f64().unwrap();
    assert!((max_pz - 1e-3).abs() < 1e-12 && c["max_difference"]["px"] == 0.0, "{c:#}");
    let report = sandbox.read_string("r.csv");
    assert_eq!(report.lines().count(), 2, "{report}");
    assert!(report.lines().nth(1).unwrap().starts_with("7,1.75,pz,"), "{report}");
    sandbox.plan(&[&args[..], &["--tol", "pz=2e-3"]].concat()).expect_code(0);
    // A 2D reference for a 3D run is malformed input: exit 2, the missing columns named.
    let plane = repo_file("tests/reference/seed_default.csv").to_str().unwrap().to_string();
    let run = sandbox.plan(&["--config", &pillar, "--out", "n.csv", "--compare", &plane]);
    run.expect_code(2).expect_stderr_contains("lacks columns pz, vz, az");
    assert!(!sandbox.exists("n.csv"));
    // --tol names only columns the run has.
    let run = sandbox.plan(&["--config", &config("default"), "--compare", &plane, "--tol", "pz=1"]);
    run.expect_code(2).expect_stderr_contains("no column pz");
}

#[test]
fn dense_output_in_3d_is_the_exact_motion_between_the_knots() {
    let sandbox = Sandbox::new();
    let pillar = repo_file("configs/pillar_3d.toml").to_str().unwrap().to_string();
    run(&sandbox, "knots", &pillar, &[]);
    let s = run(&sandbox, "dense", &pillar, &["--sample-dt", "0.1"]);
    assert_eq!(s["trajectory_written"], true);
    let (_, knots) = numbers(&sandbox.read_string("knots.csv"));
    let (header, dense) = numbers(&sandbox.read_string("dense.csv"));
    assert_eq!(header.join(","), "k,t,px,py,pz,vx,vy,vz,ax,ay,az");
    // T = 5 s at 0.1 s: t = 0, 0.1, …, 5.0 (the grid lands on T within rounding).
    assert_eq!(dense.len(), 51);
    let dt = 0.25;
    for (i, row) in dense.iter().enumerate() {
        assert_eq!(row[0], i as f64);
        let t = row[1];
        assert!((t - (i as f64 * 0.1).min(5.0)).abs() < 1e-12, "row {i}: t = {t}");
        if i == dense.len() - 1 {
            assert_eq!(t, 5.0);
            assert_eq!(&row[2..8], &knots[20][2..8], "the last row is x_N");
            assert!(row[8..].iter().all(|c| c.is_nan()), "and has no control");
            continue;
        }
        // The interval holding t (a time a few ulps off a knot belongs to that knot).
        let k = (((t / dt) + 1e-9).floor() as usize).min(19);
        let (x, tau) = (&knots[k], t - k as f64 * dt);
        for a in 0..3 {
            let (p, v, u) = (x[2 + a], x[5 + a], x[8 + a]);
            assert!((row[2 + a] - (p + v * tau + 0.5 * u * tau * tau)).abs() < 1e-12, "row {i} p axis {a}");
            assert!((row[5 + a] - (v + u * tau)).abs() < 1e-12, "row {i} v axis {a}");
            assert_eq!(row[8 + a], u, "row {i}: the control in force");
        }
    }
    // --compare compares what is written: the dense rows against the dense file pass.
    let again = run(&sandbox, "again", &pillar, &["--sample-dt", "0.1", "--compare", "dense.csv"]);
    assert_eq!(again["compare"]["cells_compared"], 51 * 9);
    assert_eq!(again["compare"]["passed"], true);
}

#[test]
fn the_3d_plot_is_written_with_its_views_and_says_when_the_path_collides() {
    let sandbox = Sandbox::new();
    let pillar = repo_file("configs/pillar_3d.toml").to_str().unwrap().to_string();
    sandbox.plan(&["--config", &pillar, "-q", "--out", "p.csv", "--plot", "p.svg"]).expect_code(0);
    let svg = sandbox.read_string("p.svg");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "an SVG document");
    for text in ["top view (x–y)", "side view (x–z)", "speed against time", "x [m]", "y [m]", "z [m]", "#0"] {
        assert!(svg.contains(text), "the 3D plot lacks {text:?}");
    }
    assert!(!svg.contains("COLLIDES"));
    // Without the obstacle term the path goes through the pillar: the plot says so in red, as
    // the summary does.
    let args = ["--config", &pillar, "-q", "--out", "c.csv", "--plot", "c.svg", "--summary", "c.json"];
    sandbox.plan(&[&args[..], &["--set", "weights.obstacle=0"]].concat());
    let s = sandbox.json("c.json");
    assert_eq!(s["collision_free"], false, "{s:#}");
    assert!(sandbox.read_string("c.svg").contains("COLLIDES"));
}
