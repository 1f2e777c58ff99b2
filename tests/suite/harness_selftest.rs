//! Checks that the shared harness applies its environment policy and reads outputs.

use std::time::Instant;

use crate::common::harness::{Csv, Invocation, Sandbox, json, repo_file};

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

/// A run that outlives its timeout fails the test (it is a hang, not a result), both when run
/// to completion and when spawned and waited for.
#[test]
fn a_run_past_its_timeout_fails_the_test() {
    let short = std::time::Duration::from_millis(300);
    let hung = std::panic::catch_unwind(|| Invocation::shell("exec sleep 5").timeout(short).run());
    assert!(hung.is_err(), "a 5 s run under a 0.3 s timeout passed");
    let spawned = Invocation::shell("exec sleep 5").timeout(short);
    let child = spawned.spawn();
    let waited = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| spawned.wait(child, Instant::now())));
    assert!(waited.is_err(), "a spawned 5 s run under a 0.3 s timeout passed");
    // The positive control: a quick run under the same timeout is a result.
    Invocation::shell("exit 3").timeout(short).run().expect_code(3);
}

/// A signal that ends the run is reported as such (no exit code).
#[test]
fn a_run_ended_by_a_signal_has_no_exit_code_and_names_the_signal() {
    let run = Invocation::shell("kill -9 $$").run();
    assert_eq!((run.code, run.signal), (None, Some(9)), "{run:?}");
    let spawned = Invocation::shell("kill -15 $$");
    let run = spawned.wait(spawned.spawn(), Instant::now());
    assert_eq!((run.code, run.signal), (None, Some(15)), "{run:?}");
}

/// `memory_limit_kib` really limits the run: in 1 MiB of address space plan cannot even load its libraries
/// (or allocate its stacks), without the limit the same command succeeds.
#[test]
fn the_memory_limit_is_applied() {
    Invocation::new(&["--version"]).run().expect_code(0);
    let limited = Invocation::new(&["--version"]).memory_limit_kib(1024).run();
    assert_ne!(limited.code, Some(0), "plan --version ran in 1 MiB of address space\n{limited:?}");
}

/// The tree snapshot sees files in subdirectories; `entries_below` lists directories too.
#[test]
fn snapshots_see_below_the_top_level() {
    let sandbox = Sandbox::new();
    sandbox.write("a/b/c.txt", "one");
    let before = sandbox.tree();
    assert_eq!(sandbox.entries_below(), ["a", "a/b", "a/b/c.txt"]);
    sandbox.write("a/b/c.txt", "two");
    assert_ne!(sandbox.tree(), before, "a changed file two levels down went unseen");
    std::fs::create_dir(sandbox.path().join("a/empty")).unwrap();
    assert!(sandbox.entries_below().contains(&"a/empty".to_string()));
}

/// The trajectory readers: states and controls by column name, the finite-number rule, and
/// max_difference (which must see a one-field change and an empty field meeting a number).
#[test]
fn csv_trajectory_readers() {
    let text = "k,t,px,py,vx,vy,ax,ay\n0,0,1,2,3,4,5,6\n1,0.5,7,8,9,10,,\n";
    let csv = Csv::trajectory_csv(text.as_bytes());
    let (states, controls) = csv.trajectory();
    assert_eq!(states, [[1.0, 2.0, 3.0, 4.0], [7.0, 8.0, 9.0, 10.0]]);
    assert_eq!(controls, [[5.0, 6.0]]);
    assert_eq!(csv.get(1, 1), 0.5);
    assert_eq!(csv.field(1, 6), None);
    let trajectory = csv.plan_trajectory(0.5);
    assert_eq!((trajectory.steps, trajectory.z.len()), (1, 10));
    assert_eq!(csv.max_difference(&csv), 0.0);
    let moved = Csv::parse(text.replace("0,0,1,2", "0,0,1.25,2").as_bytes());
    assert_eq!(csv.max_difference(&moved), 0.25);
    let emptied = Csv::parse(text.replace(",5,6\n", ",5,\n").as_bytes());
    assert_eq!(csv.max_difference(&emptied), f64::INFINITY);
    let infinite = Csv::parse(text.replace(",7,8,", ",inf,8,").as_bytes());
    assert!(std::panic::catch_unwind(|| infinite.get(1, 2)).is_err(), "a non-finite field was accepted");
    assert!(
        std::panic::catch_unwind(|| Csv::trajectory_csv(b"k,t,x,y,vx,vy,ax,ay\n")).is_err(),
        "a wrong trajectory header was accepted"
    );
}
