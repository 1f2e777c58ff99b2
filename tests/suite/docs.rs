//! The documentation's tables follow the program: docs/cli.md's flag table lists exactly the
//! flags of `plan --help` and its exit-code table exactly the codes `--help` and `verdict` define;
//! docs/config.md's key table lists exactly the keys `--print-config` writes; docs/output.md's
//! schema table lists exactly the JSON fields plan writes; docs/sweeps.md's tables list exactly
//! the flags of `plan sweep --help` and the columns of results.csv.

use std::collections::BTreeSet;

use crate::common::harness::{Sandbox, json, repo_file};
use crate::common::scenarios::{config, seed_text};
use serde_json::Value;

/// A documentation file, by its path in the repository (`docs/cli.md`, `README.md`).
fn doc(path: &str) -> String {
    std::fs::read_to_string(repo_file(path)).unwrap_or_else(|e| panic!("{path} is readable: {e}"))
}

/// The rows of the first Markdown table after the heading `heading` (the header and the
/// separator skipped), as lists of trimmed cells.
fn table_after(text: &str, heading: &str) -> Vec<Vec<String>> {
    let start = text.find(heading).unwrap_or_else(|| panic!("no heading `{heading}`"));
    let lines: Vec<&str> =
        text[start..].lines().skip(1).skip_while(|l| !l.starts_with('|')).take_while(|l| l.starts_with('|')).collect();
    assert!(lines.len() > 2, "no table after `{heading}`");
    lines[2..]
        .iter()
        .map(|l| {
            // Split on cell bars, not on `\|` inside a cell.
            let cells = l.trim().trim_matches('|').replace("\\|", "\u{0}");
            cells.split('|').map(|c| c.replace('\u{0}', "|").trim().to_string()).collect()
        })
        .collect()
}

/// Every `--long-flag` named in a text.
fn long_flags(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let bytes = text.as_bytes();
    let mut i = 0;
    while let Some(at) = text[i..].find("--") {
        let s = i + at;
        let mut e = s + 2;
        while e < bytes.len() && (bytes[e].is_ascii_lowercase() || bytes[e] == b'-') {
            e += 1;
        }
        if e > s + 2 && (s == 0 || !bytes[s - 1].is_ascii_alphanumeric()) {
            out.insert(text[s..e].trim_end_matches('-').to_string());
        }
        i = e.max(s + 2);
    }
    out
}

fn help() -> String {
    let sandbox = Sandbox::new();
    let run = sandbox.plan(&["--help"]);
    run.expect_code(0);
    run.stdout_string()
}

#[test]
fn flag_table_lists_exactly_the_flags_of_help() {
    let rows = table_after(&doc("docs/cli.md"), "## Command line");
    let documented: BTreeSet<String> = rows.iter().flat_map(|r| long_flags(&r[0])).collect();
    let help = help();
    let options =
        &help[help.find("Options:").expect("--help lists options")..help.find("Exit codes:").unwrap_or(help.len())];
    // One option per line (clap does not wrap when stdout is not a terminal); its first `--word`.
    let offered: BTreeSet<String> = options
        .lines()
        .filter_map(|l| l.split_whitespace().find(|w| w.starts_with("--")).map(|w| w.trim_end_matches(',').to_string()))
        .collect();
    assert_eq!(documented, offered, "docs/cli.md flag table (left) vs plan --help (right)");
}

#[test]
fn exit_code_table_matches_help_and_the_program() {
    let rows = table_after(&doc("docs/cli.md"), "### Exit codes");
    let documented: BTreeSet<u8> = rows
        .iter()
        .flat_map(|r| r[0].split(',').map(|c| c.trim().parse::<u8>().expect("exit code cell")).collect::<Vec<_>>())
        .collect();
    // The exit codes are the binary's (src/cli/verdict.rs, private to it): read their definitions.
    let source = std::fs::read_to_string(repo_file("src/cli/verdict.rs")).expect("src/cli/verdict.rs is readable");
    let defined: BTreeSet<u8> = source
        .lines()
        .filter_map(|l| l.strip_prefix("pub const EXIT_")?.split_once(": u8 = ")?.1.strip_suffix(';')?.parse().ok())
        .collect();
    assert_eq!(defined.len(), 7, "src/cli/verdict.rs defines the exit codes as `pub const EXIT_…: u8 = N;`");
    assert_eq!(documented, defined, "docs/cli.md exit codes vs src/cli/verdict.rs");
    let help = help();
    let section = &help[help.find("Exit codes:").expect("--help lists exit codes")..];
    for code in &defined {
        let listed = section.lines().any(|l| l.trim_start().split([' ', ',']).next() == Some(&code.to_string()))
            || section.contains(&format!(", {code} "));
        assert!(listed, "--help does not explain exit code {code}:\n{section}");
    }
}

/// Every field path of a JSON document: `a.b` for objects, `a[]` for array elements;
/// requirement names under `requirements` and limit names under `limits` become `NAME`, the columns of `compare.tolerance` and
/// `compare.max_difference` `COLUMN`; a start's rounds are documented once, as `rounds[]`, and
/// `compare.worst_failure`'s fields once, as `compare.first_failure`'s.
fn paths(value: &Value, prefix: &str, out: &mut BTreeSet<String>) {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                let key = match prefix {
                    "requirements" | "limits" => "NAME",
                    "compare.tolerance" | "compare.max_difference" => "COLUMN",
                    _ => k.as_str(),
                };
                let here = if prefix.is_empty() { key.to_string() } else { format!("{prefix}.{key}") };
                out.insert(here.clone());
                let inner = match here.as_str() {
                    "starts[].rounds" => "rounds".to_string(),
                    "compare.worst_failure" => "compare.first_failure".to_string(),
                    _ => here,
                };
                paths(v, &inner, out);
            }
        }
        Value::Array(items) => {
            let here = format!("{prefix}[]");
            for v in items {
                if v.is_object() || v.is_array() {
                    paths(v, &here, out);
                }
            }
        }
        _ => {}
    }
}

#[test]
fn summary_schema_table_lists_exactly_the_fields_plan_writes() {
    let rows = table_after(&doc("docs/output.md"), "## Summary JSON schema");
    let documented: BTreeSet<String> = rows
        .iter()
        .map(|r| r[0].trim_matches('`').to_string())
        .inspect(|p| assert!(!p.contains(' '), "schema row `{p}`: one field path per row"))
        .collect();
    for row in &rows {
        assert!(
            row.len() >= 4 && !row[1].is_empty() && !row[3].is_empty(),
            "schema row {row:?} needs a type and a meaning"
        );
    }
    let sandbox = Sandbox::new();
    let reference = repo_file("tests/reference/seed_default.csv").to_str().unwrap().to_string();
    // A reference with one control emptied: a failure with a missing side.
    let text = std::fs::read_to_string(&reference).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut fields: Vec<&str> = lines[3].split(',').collect();
    fields[6] = "";
    lines[3] = fields.join(",");
    let emptied = sandbox.path().join("emptied.csv");
    std::fs::write(&emptied, lines.join("\n") + "\n").unwrap();
    let emptied = emptied.to_str().unwrap().to_string();
    sandbox.write("m.pgm", b"P5 2 2 255\n\x00\xfe\xcd\xfe");
    sandbox.write("m.yaml", "image: m.pgm\nresolution: 0.5\norigin: [20.0, 20.0, 0.0]\n");
    sandbox.write("map.toml", seed_text() + "\n[map]\nfile = \"m.yaml\"\n");
    let cases: Vec<Vec<String>> = vec![
        vec!["--config".into(), config("default"), "--compare".into(), emptied],
        // route_search.capped: the class search stops at its limit of work.
        vec!["--config".into(), crate::common::scenarios::fixture_path("pocket")],
        vec![
            "--config".into(),
            config("default"),
            "--compare".into(),
            reference.clone(),
            "--set".into(),
            "horizon.steps=10".into(),
        ],
        vec!["--config".into(), config("default"), "--compare".into(), reference.clone()],
        vec![
            "--config".into(),
            config("default"),
            "--compare".into(),
            reference,
            "--set".into(),
            "weights.obstacle=250".into(),
        ],
        vec![
            "--config".into(),
            config("corner_cut"),
            "--set".into(),
            "penalty.ensure_clearance=0.0".into(),
            "--set".into(),
            "initial_guess.strategy=\"multi-start\"".into(),
            "--strict".into(),
        ],
        vec!["--config".into(), config("default"), "--set".into(), "solver.max_iter=3".into()],
        // "global", where a route wins (route_search.chosen_route, routes[]).
        vec!["--config".into(), config("homotopy"), "--set".into(), "initial_guess.strategy=\"global\"".into()],
        // A norm limit (limits.NAME.limit, .reached) besides the per-axis max_accel.
        vec!["--config".into(), config("speed_limit")],
        // A map (the summary's map object): a 2 × 2 occupancy grid of one black and one grey cell.
        vec!["--config".into(), sandbox.file("map.toml")],
        // A 3D run writes the same schema (every path it writes is in the table too).
        vec![
            "--config".into(),
            config("pillar_3d"),
            "--set".into(),
            "initial_guess.strategy=\"global\"".into(),
            "--strict".into(),
        ],
        // A refinement that grows an obstacle (rounds[].inflated[]), and one that stops at once
        // because the goal is within the margin (refinement_stop's endpoint, obstacle, distance).
        vec!["--config".into(), config("default"), "--set".into(), "penalty.ensure_clearance=0.5".into()],
        vec![
            "--config".into(),
            config("default"),
            "--set".into(),
            "goal.position=[5,5.6]".into(),
            "--set".into(),
            "penalty.ensure_clearance=0.5".into(),
        ],
    ];
    // A tour with a hard goal (goal_hard, waypoints[] with a velocity).
    let mut cases = cases;
    cases.push(
        ["--config", &config("default"), "--set", "goal.hard=true", "--set", "horizon.steps=40"]
            .into_iter()
            .map(String::from)
            .chain(["--set".into(), "waypoints=[{position=[1,6]},{position=[8,1],velocity=[1,0]}]".into()])
            .collect(),
    );
    // Free time through a waypoint (duration, segments[], cost_terms.time).
    cases.push(
        ["--config", &config("default"), "--set", "goal.hard=true", "--set", "horizon.free_time=true"]
            .into_iter()
            .map(String::from)
            .chain(["--set".into(), "weights.time=1".into(), "--set".into(), "waypoints=[{position=[1,6]}]".into()])
            .collect(),
    );
    // The body and the room (vehicle_radius, workspace_clearance, workspace.*), and an export
    // of a colliding plan that only --write-failed writes (unsafe_export).
    cases.push(
        [
            "--config",
            &config("corner_cut"),
            "--set",
            "vehicle.radius=0.05",
            "--set",
            "workspace.min=[-5,-5]",
            "--set",
            "workspace.max=[65,20]",
            "--set",
            "export.altitude=1",
            "--export-crazyflie",
            "cf.csv",
            "--write-failed",
        ]
        .map(String::from)
        .to_vec(),
    );
    let mut written = BTreeSet::new();
    for extra in cases {
        let mut args: Vec<String> = vec!["--out".into(), "t.csv".into(), "--summary".into(), "s.json".into()];
        args.extend(extra);
        let run = sandbox.plan(&args);
        assert!(sandbox.exists("s.json"), "{run:?}");
        paths(&json(&sandbox.read("s.json")), "", &mut written);
        std::fs::remove_file(sandbox.path().join("s.json")).unwrap();
    }
    let undocumented: Vec<&String> = written.difference(&documented).collect();
    let unseen: Vec<&String> = documented.difference(&written).collect();
    assert!(undocumented.is_empty(), "fields plan writes that docs/output.md's schema table lacks: {undocumented:?}");
    assert!(
        unseen.is_empty(),
        "docs/output.md schema rows that no test run wrote (stale, or add a case here): {unseen:?}"
    );
}

#[test]
fn sweep_flag_table_lists_exactly_the_flags_of_plan_sweep_help() {
    let rows = table_after(&doc("docs/sweeps.md"), "## `plan sweep` flags");
    let documented: BTreeSet<String> = rows.iter().flat_map(|r| long_flags(&r[0])).collect();
    let sandbox = Sandbox::new();
    let run = sandbox.plan(&["sweep", "--help"]);
    run.expect_code(0);
    let help = run.stdout_string();
    let options = &help[help.find("Options:").expect("lists options")..help.find("Exit codes:").unwrap_or(help.len())];
    let offered: BTreeSet<String> = options
        .lines()
        .filter_map(|l| l.split_whitespace().find(|w| w.starts_with("--")).map(|w| w.trim_end_matches(',').to_string()))
        .collect();
    assert_eq!(documented, offered, "docs/sweeps.md flag table (left) vs plan sweep --help (right)");
    // The results.csv column table names every column a sweep writes.
    let columns: BTreeSet<String> = table_after(&doc("docs/sweeps.md"), "results.csv columns, in order:")
        .iter()
        .flat_map(|r| r[0].split(", ").map(|c| c.trim_matches('`').to_string()).collect::<Vec<_>>())
        .collect();
    let base = repo_file("configs/default.toml");
    let spec = sandbox.write(
        "s.toml",
        format!("config = {:?}\n[grid]\n\"weights.obstacle\" = [100, 200]\n", base.display().to_string()),
    );
    sandbox.plan(&["sweep", &spec, "--out-dir", "o", "--warm-start", "neighbour", "-q"]).expect_code(0);
    let text = sandbox.read_string("o/results.csv");
    let header = text.lines().next().unwrap();
    for c in header.split(',').filter(|c| *c != "weights.obstacle") {
        assert!(columns.contains(c), "docs/sweeps.md's results.csv table lacks `{c}`: {columns:?}");
    }
}

/// The config keys of a `--print-config` text: `section.key` for every key of every table,
/// `obstacles.min` and `obstacles.max` for the array of obstacle tables, and `solver.ipopt` for
/// the pass-through table itself (its entries are Ipopt's names, not plan's keys).
fn printed_keys(text: &str) -> BTreeSet<String> {
    let table: toml::Table = text.parse().unwrap_or_else(|e| panic!("--print-config is TOML: {e}\n{text}"));
    let mut keys = BTreeSet::new();
    for (section, value) in &table {
        match value {
            toml::Value::Table(entries) => {
                for (key, inner) in entries {
                    let path = format!("{section}.{key}");
                    if path != "solver.ipopt" {
                        assert!(!inner.is_table(), "{path}: a nested table the key table cannot name");
                    }
                    keys.insert(path);
                }
            }
            toml::Value::Array(items) => {
                for item in items {
                    let entries = item.as_table().unwrap_or_else(|| panic!("{section}: an array of tables"));
                    keys.extend(entries.keys().map(|key| format!("{section}.{key}")));
                }
            }
            _ => panic!("--print-config: `{section}` outside a table"),
        }
    }
    keys
}

/// The keys a docs/config.md row names: `` `horizon.steps` ``, `` `[solver.ipopt]` ``, or
/// `` `[[obstacles]]` `min`, `max` `` (both fields of the array of tables).
fn row_keys(cell: &str) -> Vec<String> {
    let names: Vec<&str> = cell.split('`').skip(1).step_by(2).collect();
    match names.first() {
        Some(first) if first.starts_with("[[") => {
            let table = first.trim_matches(|c| c == '[' || c == ']');
            names[1..].iter().map(|field| format!("{table}.{field}")).collect()
        }
        Some(first) if names.len() == 1 => vec![first.trim_matches(|c| c == '[' || c == ']').to_string()],
        _ => panic!("config key row `{cell}`: one `key` per row, or `[[table]]` `field`, `field`"),
    }
}

#[test]
fn config_key_table_lists_exactly_the_keys_plan_knows() {
    let rows = table_after(&doc("docs/config.md"), "## Every key");
    let mut documented = BTreeSet::new();
    for row in &rows {
        assert!(
            row.len() == 4 && row.iter().all(|c| !c.is_empty()),
            "config key row {row:?} needs a type, a default and a meaning"
        );
        for key in row_keys(&row[0]) {
            assert!(documented.insert(key.clone()), "docs/config.md documents `{key}` twice");
        }
    }
    // Every key set, so that --print-config writes every key plan knows (its defaults filled in).
    let sandbox = Sandbox::new();
    let mut args: Vec<String> = vec!["--config".into(), config("default")];
    for set in [
        "limits.max_velocity=5",
        "limits.max_speed=5",
        "limits.max_accel_norm=5",
        "penalty.ensure_clearance=0.1",
        "penalty.normalize=true",
        "initial_guess.strategy=\"global\"",
        "initial_guess.routes=4",
        "export.altitude=1",
        "vehicle.radius=0.1",
        "workspace.min=[-1,-1]",
        "workspace.max=[11,9]",
        "solver.ipopt.mu_init=0.1",
        "goal.hard=true",
        "waypoints=[{position=[1,6],velocity=[1,0],step=5}]",
    ] {
        args.extend(["--set".to_string(), set.to_string()]);
    }
    args.extend(["--init".to_string(), repo_file("tests/reference/seed_default.csv").to_str().unwrap().to_string()]);
    args.push("--print-config".into());
    let run = sandbox.plan(&args);
    run.expect_code(0);
    let mut known = printed_keys(&run.stdout_string());
    // Free time excludes [workspace]: its keys printed by a run of their own.
    let sets = ["horizon.free_time=true", "horizon.max_duration=20", "weights.time=1"];
    let mut free: Vec<&str> = vec!["--config", &args[1]];
    for set in sets {
        free.extend(["--set", set]);
    }
    free.push("--print-config");
    let run = sandbox.plan(&free);
    run.expect_code(0);
    known.extend(printed_keys(&run.stdout_string()));
    // The keys only a snap model has (written only when set, so an acceleration config keeps its
    // problem_hash).
    let mut snap_args = vec!["--config".to_string(), config("default")];
    for set in [
        "model.input=\"snap\"",
        "start.acceleration=[0.1,0]",
        "start.jerk=[0,0.1]",
        "goal.acceleration=[0,0]",
        "goal.jerk=[0,0]",
        "limits.max_jerk=5",
    ] {
        snap_args.extend(["--set".to_string(), set.to_string()]);
    }
    snap_args.push("--print-config".into());
    let run = sandbox.plan(&snap_args);
    run.expect_code(0);
    known.extend(printed_keys(&run.stdout_string()));
    // `[map]` is read, not printed (--print-config writes its boxes as [[obstacles]]): its keys
    // are those the program lists when refusing an unknown one.
    let (map_documented, documented): (BTreeSet<String>, BTreeSet<String>) =
        documented.into_iter().partition(|k| k.starts_with("map."));
    let run =
        sandbox.plan(&["--config", &config("default"), "--set", "map={file=\"m.yaml\",no_such_key=1}", "--check"]);
    run.expect_code(2);
    let stderr = &run.stderr;
    let listed = stderr.split("expected one of").nth(1).unwrap_or_else(|| panic!("no key list: {stderr}"));
    let map_known: BTreeSet<String> = listed.split('`').skip(1).step_by(2).map(|k| format!("map.{k}")).collect();
    assert_eq!(map_documented, map_known, "docs/config.md [map] rows (left) vs the keys plan reads (right)");
    assert_eq!(documented, known, "docs/config.md key table (left) vs plan --print-config with every key set (right)");
    // A 3D config knows no key the table lacks.
    let run = sandbox.plan(&["--config", &config("pillar_3d"), "--set", "limits.max_speed=5", "--print-config"]);
    run.expect_code(0);
    let spatial = printed_keys(&run.stdout_string());
    let undocumented: Vec<&String> = spatial.difference(&documented).collect();
    assert!(undocumented.is_empty(), "3D keys docs/config.md lacks: {undocumented:?}");
    // The limits table of docs/formulation.md names config keys.
    for row in table_after(&doc("docs/formulation.md"), "### Limits that hold in continuous time") {
        let key = row[0].trim_matches('`');
        assert!(known.contains(key), "docs/formulation.md's limits table names `{key}`, which is no config key");
    }
}

/// A heading's GitHub anchor: lower case, spaces as `-`, punctuation but `-` and `_` dropped.
fn anchor(heading: &str) -> String {
    heading
        .trim_start_matches('#')
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

#[test]
fn readme_is_a_short_front_door_whose_links_resolve() {
    let readme = doc("README.md");
    let lines = readme.lines().count();
    assert!(lines <= 250, "README.md has {lines} lines: the reference belongs in docs/");
    // The README's test command is the one .ci/run's stage 1 runs.
    let after = &readme[readme.find("Run the tests").expect("README says how to run the tests")..];
    let block = after.split("```sh\n").nth(1).and_then(|b| b.split("```").next()).expect("a sh block after it");
    assert_eq!(block.trim(), "cargo test", "README's test command");
    let ci = doc(".ci/run");
    assert!(ci.lines().any(|l| l.trim() == "cargo test"), ".ci/run no longer runs `cargo test` on a line of its own");
    // Every relative link of README.md and docs/*.md names a file, and its #anchor a heading there.
    let mut files = vec!["README.md".to_string()];
    let mut docs: Vec<String> = std::fs::read_dir(repo_file("docs"))
        .expect("docs/ is readable")
        .map(|e| format!("docs/{}", e.unwrap().file_name().to_str().unwrap()))
        .filter(|p| p.ends_with(".md"))
        .collect();
    docs.sort();
    files.extend(docs);
    for file in &files {
        let text = doc(file);
        let dir = std::path::Path::new(file).parent().unwrap();
        for (at, _) in text.match_indices("](") {
            let target = &text[at + 2..];
            let target = &target[..target.find(')').expect("a closed link")];
            if target.contains("://") {
                continue;
            }
            let (path, fragment) = target.split_once('#').unwrap_or((target, ""));
            let linked = if path.is_empty() { file.clone() } else { dir.join(path).to_str().unwrap().to_string() };
            let linked_text = std::fs::read_to_string(repo_file(&linked))
                .unwrap_or_else(|e| panic!("{file}: link `{target}`: {linked}: {e}"));
            if !fragment.is_empty() {
                let headings: Vec<String> = linked_text.lines().filter(|l| l.starts_with('#')).map(anchor).collect();
                assert!(
                    headings.iter().any(|h| h == fragment),
                    "{file}: link `{target}`: {linked} has no heading #{fragment}: {headings:?}"
                );
            }
        }
    }
}

/// The Python that reads results.csv as the README says: the `csv` module and the dtype column
/// of the results.csv table (argv: the CSV, the dtypes as JSON). It prints the typed rows as
/// JSON (non-finite floats as strings), and with pandas installed checks pandas' dtypes too.
const READ_RESULTS_PY: &str = r#"
import csv, json, math, sys
path, dtypes = sys.argv[1], json.loads(sys.argv[2])
def boolean(s):
    return {"true": True, "false": False}[s]
def or_empty(f):
    return lambda s: None if s == "" else f(s)
convert = {"int": int, "float": float, "bool": boolean, "str": str, "int or empty": or_empty(int),
           "float or empty": or_empty(float), "bool or empty": or_empty(boolean)}
def plain(x):
    return x if not isinstance(x, float) or math.isfinite(x) else repr(x)
with open(path, newline="") as f:
    rows = [{k: plain(convert[dtypes[k]](v)) for k, v in r.items()} for r in csv.DictReader(f)]
out = {"rows": rows}
try:
    import pandas
except ImportError:
    print("skipped: pandas check (pandas not installed; the csv module check ran)", file=sys.stderr)
else:
    frame = pandas.read_csv(path, dtype={"warm_from": "Int64", "left_cold_optimum": "boolean"})
    out["pandas"] = {c: str(t) for c, t in frame.dtypes.items()}
print(json.dumps(out))
"#;

#[test]
fn results_csv_loads_in_python_with_the_documented_dtypes() {
    let python = std::process::Command::new("python3").arg("--version").output();
    assert!(python.is_ok_and(|o| o.status.success()), "python3 is needed for this test (and by bench/)");
    // dtype per column from the docs/sweeps.md table; a swept key's is "the value's".
    let dtypes: BTreeSet<(String, String)> = table_after(&doc("docs/sweeps.md"), "results.csv columns, in order:")
        .iter()
        .flat_map(|r| r[0].split(", ").map(|c| (c.trim_matches('`').to_string(), r[1].clone())).collect::<Vec<_>>())
        .collect();
    let mut map: serde_json::Map<String, Value> = dtypes
        .iter()
        .filter(|(c, _)| !c.starts_with("one per"))
        .map(|(c, t)| (c.clone(), Value::from(t.as_str())))
        .collect();
    // The swept keys of this spec: a string, an integer, an array (TOML text, a str).
    for (key, dtype) in [("initial_guess.strategy", "str"), ("solver.max_iter", "int"), ("goal.position", "str")] {
        map.insert(key.to_string(), Value::from(dtype));
    }
    let sandbox = Sandbox::new();
    let base = repo_file("configs/default.toml");
    let spec = sandbox.write(
        "s.toml",
        format!(
            "config = {:?}\n[grid]\n\"initial_guess.strategy\" = [\"bang-bang\", \"multi-start\"]\n\
             \"goal.position\" = [[10, 8]]\n\"solver.max_iter\" = [1000, 2]\n",
            base.display().to_string()
        ),
    );
    let run =
        sandbox.plan(&["sweep", &spec, "--out-dir", "o", "--warm-start", "neighbour", "--warm-start-check", "1", "-q"]);
    run.expect_code(1); // max_iter = 2 does not converge (and points 1 and 3 start warm, checked cold)
    let csv = sandbox.path().join("o/results.csv");
    let out = std::process::Command::new("python3")
        .args(["-c", READ_RESULTS_PY])
        .arg(&csv)
        .arg(Value::Object(map).to_string())
        .output()
        .expect("run python3");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "python could not read results.csv with the documented dtypes: {stderr}");
    if !stderr.is_empty() {
        eprintln!("{}", stderr.trim_end());
    }
    let read: Value = serde_json::from_slice(&out.stdout).expect("python printed JSON");
    let rows = read["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    let strategies: Vec<&str> = rows.iter().map(|r| r["initial_guess.strategy"].as_str().unwrap()).collect();
    assert_eq!(strategies, ["bang-bang", "bang-bang", "multi-start", "multi-start"], "strings bare, no TOML quotes");
    assert_eq!(rows[0]["goal.position"], "[10, 8]");
    assert_eq!(rows.iter().map(|r| r["solver.max_iter"].as_i64().unwrap()).collect::<Vec<_>>(), [1000, 2, 1000, 2]);
    for r in rows {
        let hash = r["problem_hash"].as_str().unwrap();
        assert!(hash.len() == 17 && hash.starts_with('h'), "{hash}");
        assert!(hash[1..].chars().all(|c| c.is_ascii_hexdigit()), "{hash}");
        assert_eq!(r["converged"], r["solver.max_iter"] == 1000, "{r}");
        assert!(r["cost"].is_number() || r["cost"] == "nan", "{r}");
        assert!(r["warm_from"].is_null() || r["warm_from"].is_i64(), "{r}");
        assert!(r["left_cold_optimum"].is_null() || r["left_cold_optimum"].is_boolean(), "{r}");
        let warm = r["start"] == "warm";
        assert_eq!(r["cold_check_cost"].is_null(), !warm, "{r}");
    }
    assert!(rows.iter().any(|r| r["start"] == "warm"), "a warm start, checked cold: {rows:?}");
    // With pandas: the hash stays a string (object), the strings unquoted, the numbers numbers.
    if let Some(types) = read.get("pandas") {
        // (`object` before pandas 3, `str` since)
        assert!(types["problem_hash"] == "object" || types["problem_hash"] == "str", "{types}");
        assert!(types["initial_guess.strategy"] == "object" || types["initial_guess.strategy"] == "str", "{types}");
        assert_eq!(types["solver.max_iter"], "int64", "{types}");
        assert_eq!(types["cost"], "float64", "{types}");
        assert_eq!(types["converged"], "bool", "{types}");
        assert_eq!(types["point"], "int64", "{types}");
    }
    // The raw text: a string value is no TOML string in CSV quotes.
    assert!(!sandbox.read_string("o/results.csv").contains("\"\"\"bang-bang\"\"\""));
}
