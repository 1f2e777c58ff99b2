//! `initial_guess.strategy = "global"` in 3D through the real binary (issue 12 after issue 11):
//! the lattice front-end's routes as starts on a wall with a window off the straight line (with a
//! floor, so no way under), the seed's result kept byte for byte where it is already best
//! (`configs/pillar_3d.toml`), "no route" out of a sealed box as exit 4 naming the margin, and
//! a result that does not depend on where the scene is.

use crate::common::harness::*;
use crate::common::scenarios::config;

use crate::common::svg_elements;
use serde_json::Value;

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("`{key}` is not a number: {v:#}"))
}

/// Runs `config` with `strategy`; the exit code and the summary.
fn run(sandbox: &Sandbox, config: &str, strategy: &str, tag: &str) -> (i32, Value) {
    let (out, summary) = (format!("{tag}.csv"), format!("{tag}.json"));
    let set = format!("initial_guess.strategy=\"{strategy}\"");
    let r = sandbox.plan(&["--config", config, "--set", &set, "--out", &out, "--summary", &summary, "-q"]);
    r.expect_no_panic();
    (r.code.expect("exited"), sandbox.json(&summary))
}

fn wall() -> String {
    repo_file("tests/fixtures/global/wall_3d.toml").to_str().unwrap().to_string()
}

#[test]
#[ignore = "slow in debug: the release stage runs it (cargo test --release -- --ignored)"]
fn a_wall_with_a_window_gets_routes_through_the_window_over_and_around() {
    let sandbox = Sandbox::new();
    let (code, global) = run(&sandbox, &wall(), "global", "global");
    assert_eq!(code, 0, "{global:#}");
    assert_eq!(global["status"], "optimal");
    assert_eq!(global["collision_free"], true);
    let search = &global["route_search"];
    assert_eq!(search["connected"], true);
    assert_eq!(search["margin_from"], "default");
    assert_eq!(num(search, "margin"), 0.0, "what a collision-free path keeps clear: {search}");
    assert_eq!(search["cut_short"], false);
    let routes = global["routes"].as_array().expect("routes[]");
    assert!(routes.len() >= 3, "{routes:?}");
    let mut last = 0.0;
    for (i, r) in routes.iter().enumerate() {
        assert_eq!(r["route"], i);
        assert_eq!(r["start"], i + 1, "route i is start i + 1, after the seed");
        assert_eq!(r["sides"].as_array().unwrap().len(), 5, "a side per box");
        assert!(num(r, "length") >= last, "shortest first");
        last = num(r, "length");
        let start = &global["starts"][i + 1];
        assert_eq!(r["cost"], start["cost"]);
        assert_eq!(r["status"], start["status"]);
        let points = r["waypoints"].as_array().unwrap();
        assert_eq!(points[0], serde_json::json!([0.0, 0.0, 1.0]));
        assert_eq!(points[points.len() - 1], serde_json::json!([10.0, 0.0, 1.0]));
    }
    // The shortest route goes through the window: it crosses the wall's slab x ∈ [4, 5] inside
    // the window's y ∈ [1.5, 3.1], z ∈ [2.5, 4.1].
    let through_window = |r: &Value| {
        r["waypoints"].as_array().unwrap().windows(2).any(|w| {
            let p = |v: &Value| -> Vec<f64> { v.as_array().unwrap().iter().map(|c| c.as_f64().unwrap()).collect() };
            let (a, b) = (p(&w[0]), p(&w[1]));
            if (a[0] - b[0]).abs() < 1e-12 || a[0].max(b[0]) < 4.5 || a[0].min(b[0]) > 4.5 {
                return false;
            }
            let t = (4.5 - a[0]) / (b[0] - a[0]);
            let (y, z) = (a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]));
            (1.5..=3.1).contains(&y) && (2.5..=4.1).contains(&z)
        })
    };
    assert!(through_window(&routes[0]), "route 0 does not pass the window: {}", routes[0]);
    assert!(routes.iter().skip(1).any(|r| !through_window(r)), "every route goes through the window");
    // Global is never worse than the seed guess or multi-start (its starts include the seed's).
    for strategy in ["bang-bang", "multi-start"] {
        let (_, other) = run(&sandbox, &wall(), strategy, strategy);
        assert!(num(&global, "cost") <= num(&other, "cost") * (1.0 + 1e-6), "{strategy}: {}", num(&other, "cost"));
    }
    // And deterministic: the same bytes again.
    run(&sandbox, &wall(), "global", "again");
    assert!(sandbox.read("again.csv") == sandbox.read("global.csv"));
}

#[test]
fn where_the_seed_is_best_global_returns_its_result_byte_for_byte() {
    let sandbox = Sandbox::new();
    let pillar = config("pillar_3d");
    let (code, bang) = run(&sandbox, &pillar, "bang-bang", "bang");
    assert_eq!(code, 0);
    let (code, global) = run(&sandbox, &pillar, "global", "global");
    assert_eq!(code, 0);
    assert!(global["routes"].as_array().unwrap().len() >= 2, "{global:#}");
    assert_eq!(global["chosen_start"], 0, "the seed's optimum is already the best");
    assert!(global["route_search"].get("chosen_route").is_none());
    assert_eq!(global["cost"], bang["cost"]);
    assert!(sandbox.read("global.csv") == sandbox.read("bang.csv"));
}

#[test]
fn a_start_sealed_in_boxes_has_no_route_exit_4_naming_the_margin() {
    let sandbox = Sandbox::new();
    let mut text = String::from(
        "[horizon]\nsteps = 20\ndt = 0.25\n[start]\nposition = [0.0, 0.0, 0.0]\n[goal]\nposition = [8.0, 0.0, 0.0]\n\
         [limits]\nmax_accel = 3.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n\
         [initial_guess]\nstrategy = \"global\"\n",
    );
    // Six slabs closing the cube [-1, 1]³ around the start.
    for (min, max) in [
        ([-2.0, -2.0, -2.0], [2.0, 2.0, -1.0]),
        ([-2.0, -2.0, 1.0], [2.0, 2.0, 2.0]),
        ([-2.0, -2.0, -1.0], [-1.0, 2.0, 1.0]),
        ([1.0, -2.0, -1.0], [2.0, 2.0, 1.0]),
        ([-1.0, -2.0, -1.0], [1.0, -1.0, 1.0]),
        ([-1.0, 1.0, -1.0], [1.0, 2.0, 1.0]),
    ] {
        text.push_str(&format!("[[obstacles]]\nmin = {min:?}\nmax = {max:?}\n"));
    }
    let file = sandbox.write("sealed.toml", text);
    let r = sandbox.plan(&["--config", &file, "--out", "out.csv", "--summary", "s.json"]);
    r.expect_code(4).expect_no_panic().expect_stderr_contains(
        "initial_guess.strategy = \"global\": no route: with the obstacles grown by 0 m (the default: the clearance a \
         collision-free path keeps, 0 m; penalty.ensure_clearance sets it) the free space does not connect \
         start.position and goal.position",
    );
    let s = sandbox.json("s.json");
    assert_eq!(s["route_search"]["connected"], false);
    assert_eq!(s["routes"], serde_json::json!([]));
    assert_eq!(s["exit_code"], 4);
    assert!(sandbox.exists("out.csv"), "the seed's solve is still written");
}

#[test]
#[ignore = "slow in debug: the release stage runs it (cargo test --release -- --ignored)"]
fn routes_move_with_the_scene() {
    let sandbox = Sandbox::new();
    let text = std::fs::read_to_string(wall()).unwrap();
    // Every [x, y, z] shifted by (64, -32, 16): powers of two keep the numbers exact.
    let shifted: String = text
        .lines()
        .map(|line| match line.split_once(" = [") {
            Some((key, rest)) if key == "min" || key == "max" || key == "position" => {
                let v: Vec<f64> = rest.trim_end_matches(']').split(", ").map(|c| c.parse().unwrap()).collect();
                format!("{key} = [{:?}, {:?}, {:?}]\n", v[0] + 64.0, v[1] - 32.0, v[2] + 16.0)
            }
            _ => format!("{line}\n"),
        })
        .collect();
    let file = sandbox.write("shifted.toml", shifted);
    let (_, base) = run(&sandbox, &wall(), "global", "base");
    let (_, moved) = run(&sandbox, &file, "global", "moved");
    // The lattice moves with the scene, but a cell centre within rounding of a grown box's face
    // may fall on the other side after the shift: route lengths agree to a cell (here about 0.4 m)
    // per corner, not to the bit; the solves end in the same optimum.
    let (a, b) = (base["routes"].as_array().unwrap(), moved["routes"].as_array().unwrap());
    assert!(!a.is_empty() && !b.is_empty());
    assert!((num(&a[0], "length") - num(&b[0], "length")).abs() <= 0.5, "{} vs {}", a[0], b[0]);
    assert!((num(&base, "cost") - num(&moved, "cost")).abs() <= 1e-6 * num(&base, "cost"));
}

#[test]
fn the_3d_plot_of_a_global_run_draws_every_route_faintly_in_both_views() {
    use plan::io::plot::{ROUTE, ROUTE_OPACITY, ROUTE_WIDTH};
    let sandbox = Sandbox::new();
    let hex = |c: plotters::style::RGBColor| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
    let faint = |svg: &str| {
        svg_elements(svg, "polyline")
            .into_iter()
            .filter(|e| {
                e.get("stroke") == hex(ROUTE)
                    && e.get("opacity") == ROUTE_OPACITY.to_string()
                    && e.get("stroke-width") == ROUTE_WIDTH.to_string()
            })
            .map(|e| e.points().len())
            .collect::<Vec<_>>()
    };
    for (strategy, tag) in [("global", "g"), ("bang-bang", "b")] {
        let set = format!("initial_guess.strategy=\"{strategy}\"");
        let (svg, summary) = (format!("{tag}.svg"), format!("{tag}.json"));
        sandbox
            .plan(&["--config", &wall(), "--set", &set, "--out", "x.csv", "--plot", &svg, "--summary", &summary, "-q"])
            .expect_code(0);
        let lines = faint(&sandbox.read_string(&svg));
        if strategy == "bang-bang" {
            assert!(lines.is_empty(), "no routes without global: {lines:?}");
            continue;
        }
        let routes = sandbox.json(&summary)["routes"].as_array().unwrap().clone();
        // Per view (top, side): one polyline per route with its waypoints, and the legend's sample.
        let mut want: Vec<usize> = routes.iter().map(|r| r["waypoints"].as_array().unwrap().len()).collect();
        want.push(2);
        let mut want = [want.clone(), want].concat();
        let mut got = lines;
        want.sort();
        got.sort();
        assert_eq!(got, want, "faint polylines (points each) in the two views");
    }
}
