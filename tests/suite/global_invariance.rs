//! `"global"` does not depend on where the map is or which way round it is drawn (issue 12 on
//! issue "Never silent"'s invariance): the scene translated, or mirrored in y, gives the same
//! routes in the same order, the same winning route and the same cost, through the real binary.

use crate::common::harness::*;
use crate::common::scenarios::trap;

use serde_json::Value;

/// `text` with every `[x, y]` array mapped by `f` (positions, obstacle corners); an obstacle's
/// `min`/`max` pair is re-sorted per axis afterwards, so a mirror keeps min < max.
fn mapped(text: &str, f: impl Fn(f64, f64) -> (f64, f64)) -> String {
    let pair = |line: &str| -> Option<(String, f64, f64)> {
        let (key, rest) = line.split_once(" = [")?;
        let (x, y) = rest.strip_suffix(']')?.split_once(", ")?;
        Some((key.to_string(), x.parse().ok()?, y.parse().ok()?))
    };
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        match (pair(lines[i]), lines.get(i + 1).and_then(|l| pair(l))) {
            (Some((k1, x1, y1)), Some((k2, x2, y2))) if k1 == "min" && k2 == "max" => {
                let (a, b) = (f(x1, y1), f(x2, y2));
                out.push(format!("min = [{:?}, {:?}]", a.0.min(b.0), a.1.min(b.1)));
                out.push(format!("max = [{:?}, {:?}]", a.0.max(b.0), a.1.max(b.1)));
                i += 2;
            }
            (Some((k, x, y)), _) => {
                let (x, y) = f(x, y);
                out.push(format!("{k} = [{x:?}, {y:?}]"));
                i += 1;
            }
            _ => {
                out.push(lines[i].to_string());
                i += 1;
            }
        }
    }
    out.join("\n") + "\n"
}

fn global(sandbox: &Sandbox, name: &str, text: &str, extra: &[&str]) -> Value {
    let file = sandbox.write(&format!("{name}.toml"), text);
    let summary = format!("{name}.json");
    let mut args = vec!["--config", &file, "--set", "initial_guess.strategy=\"global\"", "--out", "x.csv"];
    args.extend(["--summary", &summary, "-q"]);
    for e in extra {
        args.extend(["--set", e]);
    }
    sandbox.plan(&args).expect_code(0).expect_no_panic();
    sandbox.json(&summary)
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

/// A route's length and the side of each obstacle it passes (flipped when `mirrored`; a winding
/// count `winds ±n` is left out, its sign being a matter of orientation).
fn signature(route: &Value, mirrored: bool) -> (f64, Vec<String>) {
    let sides =
        route["sides"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).filter(|s| !s.starts_with("winds"));
    let sides = sides
        .map(|s| match s {
            "left" if mirrored => "right".to_string(),
            "right" if mirrored => "left".to_string(),
            other => other.to_string(),
        })
        .collect();
    (route["length"].as_f64().unwrap(), sides)
}

/// `moved` found `base`'s routes (lengths in the same order; translated, each route's sides
/// found among the routes of its length, as equal lengths may come in either order) and the same
/// winning route, at the same cost to `1e-9` relative.
fn assert_same_search(base: &Value, moved: &Value, mirrored: bool, what: &str) {
    let routes = |v: &Value, m: bool| -> Vec<(f64, Vec<String>)> {
        v["routes"].as_array().unwrap().iter().map(|r| signature(r, m)).collect()
    };
    let (r0, r1) = (routes(base, mirrored), routes(moved, false));
    assert_eq!(r0.len(), r1.len(), "{what}: route count");
    for (i, (length, sides)) in r0.iter().enumerate() {
        assert!(close(*length, r1[i].0, 1e-12), "{what}: route {i} is {} m, was {length} m", r1[i].0);
        // Mirrored, an obstacle's side flips, and in a symmetric scene the mirror image of an
        // obstacle is another index: there only the lengths are compared.
        assert!(
            mirrored || r1.iter().any(|(l, s)| close(*l, *length, 1e-12) && s == sides),
            "{what}: no route passes {sides:?} ({length} m) in {r1:?}"
        );
    }
    let winner =
        |v: &Value, m: bool| v["route_search"]["chosen_route"].as_u64().map(|i| signature(&v["routes"][i as usize], m));
    match (winner(base, mirrored), winner(moved, false)) {
        (Some((l0, s0)), Some((l1, s1))) => {
            assert!(close(l0, l1, 1e-12) && (mirrored || s0 == s1), "{what}: winner {s0:?} vs {s1:?}")
        }
        (a, b) => assert_eq!(a.is_none(), b.is_none(), "{what}: the seed won in one and not the other"),
    }
    let (c0, c1) = (base["cost"].as_f64().unwrap(), moved["cost"].as_f64().unwrap());
    assert!(close(c0, c1, 1e-9), "{what}: cost {c0} vs {c1}");
}

#[test]
#[ignore = "slow in a debug build: .ci/run runs it in its release stage (cargo test --release -- --ignored)"]
fn a_translated_or_mirrored_map_gives_the_same_routes_winner_and_cost() {
    let sandbox = Sandbox::new();
    let random12 = std::fs::read_to_string(repo_file("tests/fixtures/global/random12.toml")).unwrap();
    for (name, text, extra) in
        [("trap", trap(), &["penalty.ensure_clearance=0.1"][..]), ("random12", random12, &[][..])]
    {
        let base = global(&sandbox, name, &text, extra);
        // Powers of two keep every coordinate exact, so only the solver's rounding differs.
        let shifted = global(&sandbox, &format!("{name}-shifted"), &mapped(&text, |x, y| (x + 64.0, y - 32.0)), extra);
        assert_same_search(&base, &shifted, false, &format!("{name} translated by (64, -32)"));
        let mirrored = global(&sandbox, &format!("{name}-mirrored"), &mapped(&text, |x, y| (x, -y)), extra);
        assert_same_search(&base, &mirrored, true, &format!("{name} mirrored in y"));
    }
}
