//! `--jobs N` through the real binary (issue 12, "Starts in parallel"): the starts of
//! `"global"` and `"multi-start"` solved on worker processes give the same bytes as `--jobs 1`
//! (configs from files and from standard input), a solve that fails on a worker is reported as
//! `--jobs 1` reports it, a SIGTERM to the run stops its workers, a worker killed mid-solve is
//! an error naming the start, and `--jobs` is checked like every flag.

use crate::common::harness::*;
use crate::common::scenarios::{config, trap};

use std::time::{Duration, Instant};

use serde_json::Value;

/// The summary without `timing`: the only part that may differ between identical runs.
fn untimed(summary: &Value) -> Value {
    let mut v = summary.clone();
    v.as_object_mut().unwrap().remove("timing");
    v
}

/// Runs `args` with `--jobs jobs`, writing `NAME.csv` and `NAME.json`; returns the run.
fn run_jobs(sandbox: &Sandbox, args: &[&str], jobs: u32, name: &str) -> Run {
    let (out, summary) = (format!("{name}.csv"), format!("{name}.json"));
    let mut all: Vec<String> = args.iter().map(|a| a.to_string()).collect();
    all.extend(["--jobs".into(), jobs.to_string(), "--out".into(), out, "--summary".into(), summary, "-q".into()]);
    let run = sandbox.plan(&all);
    run.expect_no_panic();
    run
}

#[test]
#[ignore = "slow in a debug build: .ci/run runs it in its release stage (cargo test --release -- --ignored)"]
fn the_plan_is_the_same_bytes_for_one_two_and_three_workers() {
    let sandbox = Sandbox::new();
    let trap = sandbox.write("trap.toml", trap());
    let random12 = repo_file("tests/fixtures/global/random12.toml");
    let random12 = random12.to_str().unwrap();
    let homotopy = config("homotopy");
    let cases: [(&str, Vec<&str>); 3] = [
        (
            "trap",
            vec![
                "--config",
                &trap,
                "--set",
                "initial_guess.strategy=\"global\"",
                "--set",
                "penalty.ensure_clearance=0.1",
            ],
        ),
        ("random12", vec!["--config", random12, "--set", "initial_guess.strategy=\"global\""]),
        ("homotopy", vec!["--config", &homotopy, "--set", "initial_guess.strategy=\"multi-start\""]),
    ];
    for (name, args) in &cases {
        let one = run_jobs(&sandbox, args, 1, &format!("{name}-1"));
        let code = one.code.expect("exited");
        let reference = sandbox.read(&format!("{name}-1.csv"));
        let summary = sandbox.json(&format!("{name}-1.json"));
        let starts = summary["starts"].as_array().unwrap().len();
        assert!(starts >= 3, "{name}: {starts} starts is too few to spread over workers");
        assert_eq!(summary["timing"]["jobs"], 1);
        for jobs in [2, 3] {
            let tag = format!("{name}-{jobs}");
            let run = run_jobs(&sandbox, args, jobs, &tag);
            assert_eq!(run.code, Some(code), "{tag}: {run:?}");
            assert_eq!(run.stderr, one.stderr, "{tag}: stderr");
            assert!(sandbox.read(&format!("{tag}.csv")) == reference, "{tag}: the trajectory differs from --jobs 1");
            let parallel = sandbox.json(&format!("{tag}.json"));
            assert_eq!(untimed(&parallel), untimed(&summary), "{tag}: the summary differs from --jobs 1");
            assert_eq!(parallel["timing"]["jobs"], jobs);
            assert_eq!(parallel["timing"]["starts"].as_array().unwrap().len(), starts);
        }
    }
    // A config on standard input reaches the workers too (they cannot read it again).
    let text = std::fs::read(random12).unwrap();
    let mut args = vec!["--config", "-", "--set", "initial_guess.strategy=\"global\"", "--jobs", "2"];
    args.extend(["--out", "stdin.csv", "--summary", "stdin.json", "-q"]);
    sandbox.plan_stdin(&args, &text).expect_code(0).expect_no_panic();
    assert!(sandbox.read("stdin.csv") == sandbox.read("random12-1.csv"), "--config - with --jobs 2");
    assert_eq!(untimed(&sandbox.json("stdin.json"))["starts"], untimed(&sandbox.json("random12-1.json"))["starts"]);
}

#[test]
fn a_solve_that_fails_on_a_worker_is_reported_as_with_one_job() {
    let sandbox = Sandbox::new();
    let trap = sandbox.write("trap.toml", trap());
    for fault in ["panic-gradient", "nan-objective"] {
        let mut runs = Vec::new();
        for jobs in ["1", "2"] {
            let args = [
                "--config",
                &trap,
                "--set",
                "initial_guess.strategy=\"global\"",
                "--jobs",
                jobs,
                "--out",
                "out.csv",
                "--summary",
                "s.json",
            ];
            let run = sandbox.plan_env(&args, &[("PLAN_FAULT", fault)]);
            run.expect_no_panic();
            // The human report's times (`solve 7.6 ms, total 13.7 ms`) are the only difference.
            let stderr: Vec<&str> = run.stderr.lines().map(|l| l.split("; solve ").next().unwrap()).collect();
            let summary = sandbox.exists("s.json").then(|| untimed(&sandbox.json("s.json")));
            runs.push((run.code, stderr.join("\n"), summary));
            let _ = std::fs::remove_file(sandbox.path().join("s.json"));
            let _ = std::fs::remove_file(sandbox.path().join("out.csv"));
        }
        assert_eq!(runs[0], runs[1], "{fault}: --jobs 2 must end as --jobs 1 does");
        assert_ne!(runs[0].0, Some(0), "{fault}: the fault must make the run fail");
    }
}

/// The live `plan --start-worker` processes of the run with process id `run`.
fn workers_of(run: u32) -> Vec<u32> {
    let marker = format!("--start-worker {run}:");
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else { continue };
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        // A zombie's cmdline is empty; only live workers count.
        if cmdline.contains(&marker) {
            found.push(pid);
        }
    }
    found
}

/// Starts a long global run with `--jobs 2` and waits until both workers are solving (two
/// solves in the trace); returns the invocation, the child and when it started.
fn long_parallel_run(sandbox: &Sandbox, trace: &str) -> (Invocation, std::process::Child, Instant) {
    let seed = config("default");
    let args = [
        "--config",
        &seed,
        "--set",
        "initial_guess.strategy=\"global\"",
        "--set",
        "horizon.steps=20000",
        "--set",
        "horizon.dt=0.0005",
        "--set",
        "solver.max_iter=3000",
        "--jobs",
        "2",
        "--out",
        "out.csv",
        "--summary",
        "s.json",
        "-q",
    ];
    let invocation = Invocation::new(&args).dir(sandbox.path()).envs(&[("PLAN_TRACE_SOLVES", trace)]);
    let started = Instant::now();
    let child = invocation.spawn();
    loop {
        let solves = std::fs::read_to_string(trace).map_or(0, |t| t.lines().count());
        if solves >= 2 && workers_of(child.id()).len() == 2 {
            break;
        }
        assert!(started.elapsed() < Duration::from_secs(120), "the workers did not start solving within 120 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    (invocation, child, started)
}

#[test]
fn sigterm_to_the_run_stops_its_workers_and_writes_nothing() {
    let sandbox = Sandbox::new();
    let trace = sandbox.file("trace");
    let (invocation, child, started) = long_parallel_run(&sandbox, &trace);
    let pid = child.id();
    // To the run alone, as `kill PID` or Slurm's scancel sends it: the run passes it on.
    send_signal(&child, libc::SIGTERM);
    let run = invocation.wait(child, started);
    run.expect_code(143).expect_no_panic().expect_stderr_contains("interrupted by SIGTERM; nothing was written");
    assert!(!sandbox.exists("out.csv") && !sandbox.exists("s.json"), "{:?}", sandbox.entries());
    let deadline = Instant::now() + Duration::from_secs(10);
    while !workers_of(pid).is_empty() {
        assert!(Instant::now() < deadline, "workers outlived their run");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_worker_killed_mid_solve_is_an_error_naming_its_start() {
    let sandbox = Sandbox::new();
    let trace = sandbox.file("trace");
    let (invocation, child, started) = long_parallel_run(&sandbox, &trace);
    let pid = child.id();
    let workers = workers_of(pid);
    let status = std::process::Command::new("kill").arg("-9").arg(workers[0].to_string()).status().unwrap();
    assert!(status.success());
    let run = invocation.wait(child, started);
    run.expect_code(1).expect_no_panic();
    let line =
        run.stderr.lines().find(|l| l.contains("--jobs: the worker process solving start")).unwrap_or_else(|| {
            panic!("no message naming the start: {run:?}");
        });
    assert!(
        line.contains("died (signal: 9") && line.ends_with("--jobs 1 solves every start in this process"),
        "{line}"
    );
    assert!(!sandbox.exists("out.csv") && !sandbox.exists("s.json"), "{:?}", sandbox.entries());
    let deadline = Instant::now() + Duration::from_secs(10);
    while !workers_of(pid).is_empty() {
        assert!(Instant::now() < deadline, "the other worker outlived the run");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn jobs_is_checked_like_every_flag() {
    let sandbox = Sandbox::new();
    let seed = config("default");
    for bad in ["0", "two", "4097"] {
        let run = sandbox.plan(&["--config", &seed, "--jobs", bad, "--out", "out.csv"]);
        run.expect_code(2).expect_stderr_contains("--jobs <N>");
        assert!(!sandbox.exists("out.csv"));
    }
    // A 3D plan's starts are solved on the workers too, and give the bytes of one job.
    let pillar = config("pillar_3d");
    let multi = "initial_guess.strategy=\"multi-start\"";
    for jobs in ["1", "2"] {
        let out = format!("space{jobs}.csv");
        sandbox.plan(&["--config", &pillar, "--set", multi, "--jobs", jobs, "--out", &out, "-q"]).expect_code(0);
    }
    assert!(sandbox.read("space1.csv") == sandbox.read("space2.csv"), "3D --jobs 2 wrote other bytes");
    // One start (the seed's bang-bang guess): no worker is started, the plan is as ever.
    let run = sandbox.plan_env(&["--config", &seed, "--jobs", "2", "--out", "two.csv", "-q"], &[]);
    run.expect_code(0);
    sandbox.plan(&["--config", &seed, "--out", "one.csv", "-q"]).expect_code(0);
    assert!(sandbox.read("one.csv") == sandbox.read("two.csv"));
}
