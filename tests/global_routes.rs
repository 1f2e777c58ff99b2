//! `initial_guess.strategy = "global"` through the real binary (issue 12): the front-end's routes
//! as starts on the scenes a detour per rectangle cannot solve (a goal inside a U, a corridor
//! with alternating posts, a slalom of gates), the seed kept when it is already best, the
//! summary's route list, "no route" as exit 4 naming the margin, and the routes in `--plot`.

mod common;
use common::harness::*;
use common::scenarios::{config, corridor, ring, slalom, trap};
use common::svg_elements;

use serde_json::Value;

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("`{key}` is not a number: {v:#}"))
}

/// Runs `config` (a file in the sandbox or a repository path) with `strategy` and `extra`
/// settings; returns the exit code and the summary.
fn run(sandbox: &Sandbox, config: &str, strategy: &str, extra: &[&str]) -> (i32, Value) {
    let summary = format!("{strategy}.json");
    let mut args = vec![
        "--config".to_string(),
        config.to_string(),
        "--set".to_string(),
        format!("initial_guess.strategy=\"{strategy}\""),
        "--out".to_string(),
        format!("{strategy}.csv"),
        "--summary".to_string(),
        summary.clone(),
    ];
    for e in extra {
        args.extend(["--set".to_string(), e.to_string()]);
    }
    let r = sandbox.plan(&args);
    r.expect_no_panic();
    (r.code.expect("exited"), sandbox.json(&summary))
}

/// A success: converged, goal reached, and an exact path at least `margin` from every obstacle.
fn assert_clear_success(s: &Value, margin: f64, what: &str) {
    assert_eq!(s["status"], "optimal", "{what}: {s:#}");
    assert_eq!(s["goal_reached"], true, "{what}");
    assert!(num(s, "path_clearance") >= margin, "{what}: path clearance {}", num(s, "path_clearance"));
}

/// Every route is listed with its start, and the chosen start's route is `chosen_route`.
fn assert_routes_listed(s: &Value, obstacles: usize) {
    let routes = s["routes"].as_array().expect("routes[]");
    assert!(!routes.is_empty());
    let mut last = 0.0;
    for (i, r) in routes.iter().enumerate() {
        assert_eq!(r["route"], i);
        let start = r["start"].as_u64().expect("solved") as usize;
        assert_eq!(start, i + 1, "route i is start i + 1 (after the seed)");
        assert_eq!(r["sides"].as_array().unwrap().len(), obstacles);
        assert!(num(r, "length") >= last, "shortest first");
        last = num(r, "length");
        assert_eq!(r["cost"], s["starts"][start]["cost"]);
        assert_eq!(r["path_clearance"], s["starts"][start]["path_clearance"]);
        assert_eq!(r["status"], s["starts"][start]["status"]);
    }
    let chosen = s["chosen_start"].as_u64().unwrap() as usize;
    match s["route_search"]["chosen_route"].as_u64() {
        Some(r) => assert_eq!(r as usize + 1, chosen),
        None => assert_eq!(chosen, 0),
    }
    assert_eq!(s["route_search"]["connected"], true);
    assert_eq!(s["requirements"]["route"]["held"], true);
}

#[test]
fn a_goal_inside_a_u_is_reached_through_the_opening_where_multi_start_fails() {
    let sandbox = Sandbox::new();
    let trap = sandbox.write("trap.toml", trap());
    let (code, multi) = run(&sandbox, &trap, "multi-start", &["penalty.ensure_clearance=0.1"]);
    let (global_code, global) = run(&sandbox, &trap, "global", &["penalty.ensure_clearance=0.1"]);
    assert_eq!(global_code, 0, "{global:#}");
    assert_clear_success(&global, 0.1, "global");
    assert_routes_listed(&global, 3);
    assert!(global["route_search"]["chosen_route"].is_u64(), "a route wins, not the seed");
    assert_eq!(global["route_search"]["margin"], 0.1);
    assert_eq!(global["route_search"]["margin_from"], "penalty.ensure_clearance");
    // Multi-start's detours never leave the U's outside: it misses the margin (exit 4), or if it
    // ever succeeds it may not be cheaper.
    let multi_ok = code == 0 && multi["goal_reached"] == true && num(&multi, "path_clearance") >= 0.1;
    assert!(!multi_ok || num(&multi, "cost") >= num(&global, "cost") * (1.0 - 1e-6), "{multi:#}");
    assert_eq!(code, 4, "multi-start on the U (issue 12): {multi:#}");
    // Without the margin multi-start's best collides; global's path is clear.
    let (_, multi) = run(&sandbox, &trap, "multi-start", &[]);
    let (code, global) = run(&sandbox, &trap, "global", &[]);
    assert_eq!(code, 0);
    assert_clear_success(&global, 0.0, "global, no margin");
    assert!(num(&multi, "path_clearance") < 0.0, "multi-start collides: {}", num(&multi, "path_clearance"));
    assert_eq!(global["route_search"]["margin_from"], "default");
    assert_eq!(global["route_search"]["margin"], 0.25, "a quarter of the shortest side, 1 m");
}

#[test]
fn a_corridor_with_alternating_posts_and_a_slalom_are_solved_no_worse_than_multi_start() {
    let sandbox = Sandbox::new();
    for (name, text, obstacles) in [("corridor", corridor(), 5), ("slalom", slalom(), 6)] {
        let file = sandbox.write(&format!("{name}.toml"), text);
        let (code, multi) = run(&sandbox, &file, "multi-start", &["penalty.ensure_clearance=0.1"]);
        assert_eq!(code, 0, "{name}: multi-start");
        let (code, global) = run(&sandbox, &file, "global", &["penalty.ensure_clearance=0.1"]);
        assert_eq!(code, 0, "{name}: global {global:#}");
        assert_clear_success(&global, 0.1, name);
        assert_routes_listed(&global, obstacles);
        assert!(
            num(&global, "cost") <= num(&multi, "cost") * (1.0 + 1e-6),
            "{name}: global {} vs multi-start {}",
            num(&global, "cost"),
            num(&multi, "cost")
        );
        // Fewer starts than multi-start's 17: the routes are distinct classes, not 2^4 guesses.
        assert!(global["starts"].as_array().unwrap().len() < multi["starts"].as_array().unwrap().len());
    }
}

#[test]
fn on_the_seed_global_returns_the_seed_result_byte_for_byte_and_is_deterministic() {
    let sandbox = Sandbox::new();
    let (code, bang) = run(&sandbox, &config("default"), "bang-bang", &[]);
    assert_eq!(code, 0);
    let (code, global) = run(&sandbox, &config("default"), "global", &[]);
    assert_eq!(code, 0);
    assert_eq!(sandbox.read("global.csv"), sandbox.read("bang-bang.csv"), "the seed's guess is already best");
    assert_eq!(global["chosen_start"], 0);
    assert_eq!(global["cost"], bang["cost"]);
    assert!(global["route_search"].get("chosen_route").is_none());
    assert_routes_listed(&global, 1);
    // Both sides of the one block, the nearer (right, below) first.
    let sides: Vec<&Value> = global["routes"].as_array().unwrap().iter().map(|r| &r["sides"][0]).collect();
    assert_eq!(sides, ["right", "left"]);
    let first = sandbox.read("global.json");
    run(&sandbox, &config("default"), "global", &[]);
    let strip = |bytes: &[u8]| {
        let mut v: Value = serde_json::from_slice(bytes).unwrap();
        v.as_object_mut().unwrap().remove("timing");
        v
    };
    assert_eq!(strip(&first), strip(&sandbox.read("global.json")), "two runs, one answer");
}

#[test]
fn no_route_through_the_grown_free_space_is_exit_4_naming_the_margin() {
    let sandbox = Sandbox::new();
    let ring = sandbox.write("ring.toml", ring());
    // 0.6 m gaps: closed at a margin of 0.35 m.
    let args = [
        "--config",
        ring.as_str(),
        "--set",
        "initial_guess.strategy=\"global\"",
        "--set",
        "penalty.ensure_clearance=0.35",
        "--out",
        "t.csv",
        "--summary",
        "s.json",
    ];
    let r = sandbox.plan(&args);
    r.expect_code(4).expect_stderr_contains(
        "initial_guess.strategy = \"global\": no route: with the obstacles grown by 0.35 m (penalty.ensure_clearance)",
    );
    let s = sandbox.json("s.json");
    assert_eq!(s["routes"], serde_json::json!([]));
    assert_eq!(s["route_search"]["connected"], false);
    assert_eq!(s["requirements"]["route"]["held"], false);
    assert_eq!(s["requirements"]["route"]["measured"], 0.0);
    assert_eq!(s["exit_code"], 4);
    // Open at 0.2 m: routes, and the route requirement holds.
    let (_, s) = run(&sandbox, &ring, "global", &["penalty.ensure_clearance=0.2"]);
    assert_eq!(s["route_search"]["connected"], true);
    assert_eq!(s["requirements"]["route"]["held"], true);
}

#[test]
fn routes_is_checked_like_every_key() {
    let sandbox = Sandbox::new();
    let seed = config("default");
    for (set, message) in [
        (vec!["initial_guess.strategy=\"global\"", "initial_guess.routes=0"], "initial_guess.routes"),
        (vec!["initial_guess.strategy=\"global\"", "initial_guess.routes=65"], "from 1 to 64"),
        (vec!["initial_guess.routes=3"], "only \"global\" tries routes"),
    ] {
        let mut args = vec!["--config", seed.as_str(), "--check"];
        for s in &set {
            args.extend(["--set", s]);
        }
        sandbox.plan(&args).expect_code(2).expect_stderr_contains(message);
    }
    // Fewer routes: one here, so seed plus one start.
    let (_, s) = run(&sandbox, &seed, "global", &["initial_guess.routes=1"]);
    assert_eq!(s["routes"].as_array().unwrap().len(), 1);
    assert_eq!(s["starts"].as_array().unwrap().len(), 2);
    // print-config keeps the strategy and the count.
    let printed = sandbox.plan(&[
        "--config",
        seed.as_str(),
        "--set",
        "initial_guess.strategy=\"global\"",
        "--set",
        "initial_guess.routes=3",
        "--print-config",
    ]);
    printed.expect_code(0);
    assert!(printed.stdout_string().contains("strategy = \"global\"\nroutes = 3\n"), "{}", printed.stdout_string());
}

#[test]
fn the_plot_of_a_global_run_draws_each_route_and_the_grown_obstacles_faintly_and_multi_start_none() {
    use plan::io::plot::{GROWN_OPACITY, OBSTACLE_FILL, ROUTE, ROUTE_OPACITY, ROUTE_WIDTH};
    let sandbox = Sandbox::new();
    let trap = sandbox.write("trap.toml", trap());
    // scenarios::trap: start (0, 0), goal (12, 0), a U of three boxes.
    let obstacles = [([8.0, -4.0], [9.0, 4.0]), ([9.0, 3.0], [16.0, 4.0]), ([9.0, -4.0], [16.0, -3.0])];
    let hex = |c: plotters::style::RGBColor| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
    let faint_lines = |svg: &str| -> Vec<Vec<(f64, f64)>> {
        svg_elements(svg, "polyline")
            .into_iter()
            .filter(|e| {
                e.get("stroke") == hex(ROUTE)
                    && e.get("opacity") == ROUTE_OPACITY.to_string()
                    && e.get("stroke-width") == ROUTE_WIDTH.to_string()
            })
            .map(|e| e.points())
            .collect()
    };
    let bands = |svg: &str| -> Vec<Vec<(f64, f64)>> {
        svg_elements(svg, "polygon")
            .into_iter()
            .filter(|e| e.get("fill") == hex(OBSTACLE_FILL) && e.get("opacity") == GROWN_OPACITY.to_string())
            .map(|e| e.points())
            .collect()
    };
    let plot = |strategy: &str| {
        let strategy_set = format!("initial_guess.strategy=\"{strategy}\"");
        let (csv, svg, json) = (format!("{strategy}.csv"), format!("{strategy}.svg"), format!("{strategy}.json"));
        let args = [
            "--config",
            &trap,
            "--set",
            &strategy_set,
            "--set",
            "penalty.ensure_clearance=0.1",
            "--out",
            &csv,
            "--plot",
            &svg,
            "--summary",
            &json,
            "-q",
        ];
        sandbox.plan(&args).expect_no_panic();
        (sandbox.read_string(&svg), sandbox.json(&json))
    };

    let (svg, s) = plot("global");
    let routes = s["routes"].as_array().expect("routes[]");
    assert!(routes.len() >= 2, "{s:#}");
    let lines = faint_lines(&svg);
    assert_eq!(lines.len(), routes.len() + 1, "one faint polyline per route, and the legend's sample");
    // The legend comes first: a 28 px horizontal sample.
    let (sample, lines) = lines.split_first().unwrap();
    assert!(sample.len() == 2 && sample[0].1 == sample[1].1 && sample[1].0 - sample[0].0 == 28.0, "{sample:?}");
    // Metres to pixels from the first route's ends (start (0, 0) and goal (12, 0)): the same
    // scale on both axes (the plane is drawn at equal scale), y up.
    let (origin, end) = (lines[0][0], *lines[0].last().unwrap());
    let scale = (end.0 - origin.0) / 12.0;
    assert!(scale > 10.0 && (end.1 - origin.1).abs() <= 1.0, "{origin:?} {end:?}");
    let pixel = |x: f64, y: f64| (origin.0 + scale * x, origin.1 - scale * y);
    let near = |got: (f64, f64), want: (f64, f64), what: &str| {
        assert!(
            (got.0 - want.0).abs() <= 2.0 && (got.1 - want.1).abs() <= 2.0,
            "{what}: pixel {got:?}, expected {want:?}"
        );
    };
    for (i, (route, line)) in routes.iter().zip(lines).enumerate() {
        let waypoints = route["waypoints"].as_array().unwrap();
        assert_eq!(line.len(), waypoints.len(), "route {i}: one point per waypoint");
        for (w, &p) in waypoints.iter().zip(line) {
            near(p, pixel(w[0].as_f64().unwrap(), w[1].as_f64().unwrap()), &format!("route {i} at {w}"));
        }
    }
    // The same map puts the obstacles where they are, and the grown ones 0.1 m further out.
    let fill = hex(OBSTACLE_FILL);
    let rects: Vec<_> = svg_elements(&svg, "rect").into_iter().filter(|e| e.get("fill") == fill).collect();
    assert_eq!(rects.len(), obstacles.len());
    for (r, (min, max)) in rects.iter().zip(obstacles) {
        let (x, y, w, h) = (r.number("x"), r.number("y"), r.number("width"), r.number("height"));
        near((x, y + h), pixel(min[0], min[1]), "an obstacle's lower left");
        near((x + w, y), pixel(max[0], max[1]), "an obstacle's upper right");
    }
    let grown = bands(&svg);
    assert_eq!(grown.len(), obstacles.len() + 1, "one band per obstacle, and the legend's swatch");
    for (band, (min, max)) in grown[1..].iter().zip(obstacles) {
        near(band[0], pixel(min[0] - 0.1, min[1] - 0.1), "a grown obstacle's corner");
        near(band[2], pixel(max[0] + 0.1, max[1] + 0.1), "a grown obstacle's opposite corner");
    }
    assert!(svg.contains(&format!("routes ({})", routes.len())) && svg.contains("obstacles grown by 0.100 m"));

    // Other strategies draw no routes.
    let (svg, _) = plot("multi-start");
    assert!(faint_lines(&svg).is_empty() && bands(&svg).is_empty());
    assert!(!svg.contains("routes (") && !svg.contains("obstacles grown by"));
}
