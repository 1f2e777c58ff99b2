//! `"global"` does not depend on where the map is or which way round it is drawn (issue 12 on
//! issue "Never silent"'s invariance): the scene translated, or mirrored in y, gives the same
//! routes in the same order, the same winning route and the same cost, through the real binary.

mod common;
use common::harness::*;
use common::scenarios::trap;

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

/// The routes (length, sides) and the winner of `moved` are `base`'s, the sides mirrored when
/// `mirrored`; the costs agree to `rel`.
fn assert_same_search(base: &Value, moved: &Value, mirrored: bool, what: &str) {
    let (r0, r1) = (base["routes"].as_array().unwrap(), moved["routes"].as_array().unwrap());
    assert_eq!(r0.len(), r1.len(), "{what}: route count");
    let flip = |s: &Value| match s.as_str().unwrap() {
        "left" if mirrored => "right".to_string(),
        "right" if mirrored => "left".to_string(),
        other => other.to_string(),
    };
    for (a, b) in r0.iter().zip(r1) {
        assert!(close(a["length"].as_f64().unwrap(), b["length"].as_f64().unwrap(), 1e-12), "{what}: {a} vs {b}");
        let sides: Vec<String> = a["sides"].as_array().unwrap().iter().map(flip).collect();
        let moved_sides: Vec<String> = b["sides"].as_array().unwrap().iter().map(|s| s.as_str().unwrap().to_string()).collect();
        // A winding count (`winds ±n`) changes sign under a mirror; compare the sides only.
        let plain = |v: &[String]| v.iter().filter(|s| !s.starts_with("winds")).cloned().collect::<Vec<_>>();
        assert_eq!(plain(&sides), plain(&moved_sides), "{what}: route {}", a["route"]);
    }
    assert_eq!(base["route_search"]["chosen_route"], moved["route_search"]["chosen_route"], "{what}: winner");
    let (c0, c1) = (base["cost"].as_f64().unwrap(), moved["cost"].as_f64().unwrap());
    assert!(close(c0, c1, 1e-9), "{what}: cost {c0} vs {c1}");
}

#[test]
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
