//! `initial_guess.strategy = "global"` through the real binary (issue 12): the front-end's routes
//! as starts on the scenes a detour per rectangle cannot solve (a goal inside a U, a corridor
//! with alternating posts, a slalom of gates), the seed kept when it is already best, the
//! summary's route list, "no route" as exit 4 naming the margin, the routes in `--plot`, and the
//! cost global reaches against the best of 64 random starts of the independent CasADi model
//! (tests/reference/global/).

use crate::common::harness::*;
use crate::common::scenarios::{config, corridor, ring, slalom, trap};
use crate::common::svg_elements;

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
#[ignore = "slow in a debug build: .ci/run runs it in its release stage (cargo test --release -- --ignored)"]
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
    assert_eq!(global["route_search"]["margin"], 0.0, "what a collision-free path keeps clear");
}

#[test]
#[ignore = "slow in debug: the release stage runs it (cargo test --release -- --ignored)"]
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
#[ignore = "slow in a debug build: .ci/run runs it in its release stage (cargo test --release -- --ignored)"]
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

/// Relative tolerance on "reaches the best known cost": two Ipopt builds stop within `tol` of one
/// optimum, a difference far below this; another local optimum differs by more than this.
const BEST_KNOWN_REL: f64 = 1e-4;

/// One row of tests/reference/README.md's "best of many random starts" table: the CasADi best
/// trajectory (`tests/reference/global/NAME.csv`), its config and cost.
struct Best {
    reference: String,
    config: String,
    cost: f64,
}

/// The table's rows, keyed by the reference's name; it must list exactly the CSVs of
/// tests/reference/global/, so the table, the files and this test are one set.
fn best_known() -> std::collections::BTreeMap<String, Best> {
    let text = std::fs::read_to_string(repo_file("tests/reference/README.md")).expect("tests/reference/README.md");
    let heading = "### Best of many random starts";
    let start = text.find(heading).unwrap_or_else(|| panic!("tests/reference/README.md lacks `{heading}`"));
    let mut rows = std::collections::BTreeMap::new();
    for line in text[start..].lines().skip_while(|l| !l.starts_with('|')).take_while(|l| l.starts_with('|')).skip(2) {
        let cells: Vec<&str> = line.split('|').map(|c| c.trim().trim_matches('`')).collect();
        let reference = cells[1].to_string();
        let name = reference.trim_start_matches("global/").trim_end_matches(".csv").to_string();
        let cost = cells[3].parse().unwrap_or_else(|e| panic!("{line}: cost `{}`: {e}", cells[3]));
        rows.insert(
            name,
            Best { reference: format!("tests/reference/{reference}"), config: cells[2].to_string(), cost },
        );
    }
    let mut files: Vec<String> = std::fs::read_dir(repo_file("tests/reference/global"))
        .expect("tests/reference/global/")
        .map(|e| e.unwrap().file_name().to_string_lossy().trim_end_matches(".csv").to_string())
        .collect();
    files.sort();
    assert_eq!(rows.keys().cloned().collect::<Vec<_>>(), files, "the table lists exactly tests/reference/global/");
    rows
}

/// plan solved from a CasADi best trajectory (`--init`, the seed strategy): the optimum it
/// converges to, whose cost must be the table's (so the reference is a local optimum of plan's
/// problem too, not of another model), and whose exact path clearance says whether the best
/// known trajectory enters an obstacle between (or at) the knots.
fn from_reference(sandbox: &Sandbox, name: &str, best: &Best) -> Value {
    let summary = format!("{name}-reference.json");
    let path = |relative: &str| repo_file(relative).to_str().expect("UTF-8 path").to_string();
    let out = format!("{name}-reference.csv");
    let (config, init) = (path(&best.config), path(&best.reference));
    let r = sandbox.plan(&["--config", &config, "--init", &init, "--out", &out, "--summary", &summary]);
    r.expect_no_panic();
    let s = sandbox.json(&summary);
    assert_eq!(s["status"], "optimal", "{name}: plan from the CasADi best: {s:#}");
    let cost = num(&s, "cost");
    assert!(
        (cost - best.cost).abs() <= 1e-6 * best.cost,
        "{name}: plan from the CasADi best costs {cost}, the table says {}",
        best.cost
    );
    s
}

/// Issue 12's check against an independent model: on every scene and shipped 2D config,
/// `bench/casadi_ref.py --random-starts 64` found a best cost (tests/reference/README.md);
/// "global" (no margin, the problem as configured) returns a converged, clear path that reaches
/// it within `BEST_KNOWN_REL`, where that best path is itself clear.
#[test]
#[ignore = "slow in debug: the release stage runs it (cargo test --release -- --ignored)"]
fn global_reaches_the_best_cost_of_64_random_casadi_starts() {
    let sandbox = Sandbox::new();
    let best = best_known();
    let clear =
        ["trap", "corridor", "slalom", "random12", "random20", "default", "two_obstacles", "other_goal", "homotopy"];
    for name in clear {
        let b = &best[name];
        let reference = from_reference(&sandbox, name, b);
        assert!(num(&reference, "path_clearance") >= 0.0, "{name}: the CasADi best is clear: {reference:#}");
        let (code, global) = run(&sandbox, repo_file(&b.config).to_str().unwrap(), "global", &[]);
        assert_eq!(code, 0, "{name}: {global:#}");
        assert_clear_success(&global, 0.0, name);
        let cost = num(&global, "cost");
        assert!(
            cost <= b.cost * (1.0 + BEST_KNOWN_REL),
            "{name}: global {cost} vs the CasADi best of 64 random starts {} ({:+.2e} relative)",
            b.cost,
            cost / b.cost - 1.0
        );
    }
}

/// corner_cut: every one of CasADi's 65 starts reaches the seed formulation's one optimum,
/// which cuts the block between knots; global returns it too (no clear start exists). With
/// `ensure_clearance = 0` global's path is clear and its refined round (S = 4, nothing inflated:
/// tests/reference/configs/samples4.toml's problem) reaches that problem's CasADi best.
#[test]
#[ignore = "slow in debug: the release stage runs it (cargo test --release -- --ignored)"]
fn on_corner_cut_the_best_known_optimum_collides_and_global_with_a_zero_margin_reaches_the_refined_best() {
    let sandbox = Sandbox::new();
    let best = best_known();
    let b = &best["corner_cut"];
    let reference = from_reference(&sandbox, "corner_cut", b);
    assert!(num(&reference, "path_clearance") < 0.0, "the seed formulation's best cuts the corner: {reference:#}");
    let (code, global) = run(&sandbox, &config("corner_cut"), "global", &[]);
    assert_eq!(code, 0, "{global:#}");
    assert!((num(&global, "cost") - b.cost).abs() <= BEST_KNOWN_REL * b.cost, "{global:#}");
    assert!(num(&global, "path_clearance") < 0.0);

    let refined = &best["corner_cut_samples4"];
    assert_eq!(refined.config, "tests/reference/configs/samples4.toml");
    let (code, global) = run(&sandbox, &config("corner_cut"), "global", &["penalty.ensure_clearance=0.0"]);
    assert_eq!(code, 0, "{global:#}");
    assert_clear_success(&global, 0.0, "corner_cut, margin 0");
    let last = global["rounds"].as_array().unwrap().last().unwrap();
    assert_eq!(last["samples_per_step"], 4, "{last:#}");
    assert_eq!(last["inflated"], serde_json::json!([]), "{last:#}");
    let objective = num(last, "objective");
    assert!(
        objective <= refined.cost * (1.0 + BEST_KNOWN_REL),
        "refined round {objective} vs the CasADi best of samples4.toml {}",
        refined.cost
    );
}

/// The ring is where global does not reach the best known cost (the README says so): CasADi's
/// best path (backing off first to line up with a corner gap) is clear and 3.2 % cheaper than
/// global's, which keeps the seed's. When this fails global has learned the ring: move it into
/// `global_reaches_the_best_cost_of_64_random_casadi_starts` and correct the README.
#[test]
#[ignore = "slow in debug: the release stage runs it (cargo test --release -- --ignored)"]
fn on_the_ring_global_misses_the_best_known_cost_as_the_readme_says() {
    let sandbox = Sandbox::new();
    let best = best_known();
    let b = &best["ring"];
    let reference = from_reference(&sandbox, "ring", b);
    assert!(num(&reference, "path_clearance") >= 0.0, "{reference:#}");
    let (code, global) = run(&sandbox, repo_file(&b.config).to_str().unwrap(), "global", &[]);
    assert_eq!(code, 0, "{global:#}");
    assert_clear_success(&global, 0.0, "ring");
    let cost = num(&global, "cost");
    assert!(cost > b.cost * (1.0 + BEST_KNOWN_REL), "global {cost} now reaches the CasADi best {}", b.cost);
}

#[test]
#[ignore = "slow in a debug build: .ci/run runs it in its release stage (cargo test --release -- --ignored)"]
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
