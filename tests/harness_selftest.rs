//! Checks that the shared harness applies its environment policy and reads outputs.

mod common;

use common::harness::{Csv, Sandbox, json, repo_file};

#[test]
fn harness_clears_fault_injection_and_reads_outputs() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/default.toml");
    let run = sandbox.plan(&["--config", config.to_str().unwrap(), "--out", "t.csv", "--summary", "s.json", "-q"]);
    run.expect_code(0).expect_no_panic();
    let csv = Csv::parse(&sandbox.read("t.csv"));
    assert_eq!(csv.header.join(","), "k,t,px,py,vx,vy,ax,ay");
    assert_eq!(csv.rows.len(), 21);
    assert_eq!(csv.numbers("ax")[20], None);
    let summary = json(&sandbox.read("s.json"));
    assert_eq!(summary["status"], "optimal");
    // An explicit variable does reach it (the policy removes only what the test does not ask for).
    let faulty = sandbox
        .plan_env(&["--config", config.to_str().unwrap(), "--out", "f.csv", "-q"], &[("PLAN_FAULT", "nan-objective")]);
    assert_ne!(faulty.code, Some(0), "PLAN_FAULT passed explicitly was ignored\n{faulty:?}");
}
