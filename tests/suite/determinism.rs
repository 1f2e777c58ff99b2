//! Reproducibility through the real binary: the same config gives the same bytes in separate
//! processes at every N (MUMPS's automatic ordering picks METIS above ~10 000 KKT rows, whose
//! result varies between runs), and the repository refers to nothing outside itself.

use crate::common::harness::*;

use serde_json::Value;

/// The summary without its wall-clock fields: every key ending in `_seconds` and any `timing`
/// object are removed at every depth (top level, `rounds`, `starts`, …).
fn without_timing(value: &Value) -> Value {
    match value {
        Value::Object(map) => Value::Object(
            map.iter()
                .filter(|(k, _)| !k.ends_with("_seconds") && k.as_str() != "timing")
                .map(|(k, v)| (k.clone(), without_timing(v)))
                .collect(),
        ),
        Value::Array(items) => Value::Array(items.iter().map(without_timing).collect()),
        other => other.clone(),
    }
}

#[test]
fn timing_fields_are_stripped_at_every_depth() {
    let summary = serde_json::json!({
        "cost": 1.5, "solve_seconds": 0.1, "timing": {"solve": 0.1},
        "rounds": [{"k": 1, "solve_seconds": 0.2}], "starts": [{"guess": "seed", "x_seconds": 3}]
    });
    assert_eq!(
        without_timing(&summary),
        serde_json::json!({"cost": 1.5, "rounds": [{"k": 1}], "starts": [{"guess": "seed"}]})
    );
}

/// Runs `plan` `runs` times in separate processes on the same arguments and asserts that the
/// CSV is byte-identical and the summary identical but for its timings.
fn assert_reproducible(args: &[&str], runs: usize) {
    let sandbox = Sandbox::new();
    let mut first: Option<(Vec<u8>, Value)> = None;
    for run in 0..runs {
        let (csv, summary) = (format!("run{run}.csv"), format!("run{run}.json"));
        let mut full: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        full.extend(["-q".into(), "--out".into(), sandbox.file(&csv), "--summary".into(), sandbox.file(&summary)]);
        sandbox.plan(&full).expect_code(0);
        let (bytes, json) = (sandbox.read(&csv), without_timing(&json(&sandbox.read(&summary))));
        match &first {
            None => first = Some((bytes, json)),
            Some((bytes0, json0)) => {
                if let Some(row) = (0..)
                    .zip(bytes0.split(|&b| b == b'\n').zip(bytes.split(|&b| b == b'\n')))
                    .find(|(_, (a, b))| a != b)
                {
                    panic!(
                        "run {run} wrote a different CSV than run 0 (first difference on line {}):\n  run 0: {}\n  run {run}: {}",
                        row.0 + 1,
                        String::from_utf8_lossy(row.1.0),
                        String::from_utf8_lossy(row.1.1)
                    );
                }
                assert_eq!(bytes0.len(), bytes.len(), "run {run} wrote a CSV of another length than run 0");
                assert_eq!(json0, &json, "run {run} wrote another summary (timings removed) than run 0");
            }
        }
    }
}

/// Issue 14 item 2: at N = 2000 four runs gave four CSV hashes under MUMPS's automatic ordering.
#[test]
#[ignore = "slow in a debug build: .ci/run runs it in its release stage (cargo test --release -- --ignored)"]
fn same_config_gives_same_bytes_at_n2000_in_separate_processes() {
    let config = repo_file("configs/default.toml");
    let config = config.to_str().unwrap();
    assert_reproducible(&["--config", config, "--set", "horizon.steps=2000", "--set", "horizon.dt=0.0025"], 4);
}

/// Every shipped config (small N, where MUMPS's automatic choice was already AMF).
#[test]
fn every_shipped_config_gives_same_bytes_in_separate_processes() {
    for entry in std::fs::read_dir(repo_file("configs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            assert_reproducible(&["--config", path.to_str().unwrap()], 3);
        }
    }
}
