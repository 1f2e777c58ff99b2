//! The README's tables follow the program: the flag table lists exactly the flags of
//! `plan --help`, the exit-code table lists exactly the codes `--help` and `verdict` define, and
//! the summary schema table lists exactly the JSON fields plan writes.

mod common;

use std::collections::BTreeSet;

use common::harness::{Sandbox, json, repo_file};
use common::scenarios::config;
use serde_json::Value;

fn readme() -> String {
    std::fs::read_to_string(repo_file("README.md")).expect("README.md is readable")
}

/// The rows of the first Markdown table after the heading `heading` (the header and the
/// separator skipped), as lists of trimmed cells.
fn table_after(text: &str, heading: &str) -> Vec<Vec<String>> {
    let start = text.find(heading).unwrap_or_else(|| panic!("README has no heading `{heading}`"));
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
    let rows = table_after(&readme(), "## Command line");
    let documented: BTreeSet<String> = rows.iter().flat_map(|r| long_flags(&r[0])).collect();
    let help = help();
    let options =
        &help[help.find("Options:").expect("--help lists options")..help.find("Exit codes:").unwrap_or(help.len())];
    // One option per line (clap does not wrap when stdout is not a terminal); its first `--word`.
    let offered: BTreeSet<String> = options
        .lines()
        .filter_map(|l| l.split_whitespace().find(|w| w.starts_with("--")).map(|w| w.trim_end_matches(',').to_string()))
        .collect();
    assert_eq!(documented, offered, "README flag table (left) vs plan --help (right)");
}

#[test]
fn exit_code_table_matches_help_and_the_program() {
    let rows = table_after(&readme(), "### Exit codes");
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
    assert_eq!(documented, defined, "README exit codes vs src/cli/verdict.rs");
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
    let rows = table_after(&readme(), "### Summary JSON schema");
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
    let cases: Vec<Vec<String>> = vec![
        vec!["--config".into(), config("default"), "--compare".into(), emptied],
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
    assert!(undocumented.is_empty(), "fields plan writes that the README schema table lacks: {undocumented:?}");
    assert!(unseen.is_empty(), "README schema rows that no test run wrote (stale, or add a case here): {unseen:?}");
}

#[test]
fn sweep_flag_table_lists_exactly_the_flags_of_plan_sweep_help() {
    let rows = table_after(&readme(), "### `plan sweep` flags");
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
    assert_eq!(documented, offered, "README sweep flag table (left) vs plan sweep --help (right)");
    // The results.csv column table names every column a sweep writes.
    let columns: BTreeSet<String> = table_after(&readme(), "results.csv columns, in order:")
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
        assert!(columns.contains(c), "README's results.csv table lacks `{c}`: {columns:?}");
    }
}
