//! `plan sweep` through the binary: points and columns, trajectories byte-identical to single
//! runs, every point validated before any solve, failing points recorded, SIGKILL and SIGINT
//! then `--resume`, a torn journal record, a changed spec refused, shards merged equal to one
//! machine, a missing shard named, Slurm's array variables, `--warm-start neighbour` and its
//! cold check (`--warm-start-check`), and the
//! single-run summary's `set` and `problem_hash`.

use std::time::{Duration, Instant};

use crate::common::harness::{Invocation, Sandbox, repo_file, send_signal};

/// A spec over the seed config: `points` values of weights.obstacle (the fastest key) under
/// two goals.
fn spec(sandbox: &Sandbox, name: &str, weights: usize) -> String {
    let base = repo_file("configs/default.toml");
    let values: Vec<String> = (0..weights).map(|i| (100 + 10 * i).to_string()).collect();
    sandbox.write(
        name,
        format!(
            "config = {:?}\n[grid]\n\"goal.position\" = [[10, 8], [9, 7]]\n\"weights.obstacle\" = [{}]\n",
            base.display().to_string(),
            values.join(", ")
        ),
    )
}

/// Two sweeps' results.csv are equal but for the time column.
fn assert_same_results(sandbox: &Sandbox, a: &str, b: &str) {
    let read = |dir: &str| without_time(&sandbox.read_string(&format!("{dir}/results.csv")));
    assert_eq!(read(a), read(b), "{a}/results.csv vs {b}/results.csv");
}

/// results.csv without its time column (the last).
fn without_time(text: &str) -> String {
    text.lines().map(|l| &l[..l.rfind(',').expect("a CSV row")]).collect::<Vec<_>>().join("\n")
}

fn rows(sandbox: &Sandbox, file: &str) -> Vec<Vec<String>> {
    let bytes = sandbox.read(file);
    let mut reader = csv::Reader::from_reader(bytes.as_slice());
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let mut out = vec![header];
    out.extend(reader.records().map(|r| r.unwrap().iter().map(String::from).collect()));
    out
}

fn column(rows: &[Vec<String>], name: &str) -> Vec<String> {
    let i = rows[0].iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {:?}", rows[0]));
    rows[1..].iter().map(|r| r[i].clone()).collect()
}

/// Lines of the journal (header included).
fn journal_lines(sandbox: &Sandbox, file: &str) -> usize {
    std::fs::read(sandbox.path().join(file)).map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count())
}

#[test]
fn a_grid_sweep_writes_every_point_as_a_single_run_would() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 3);
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--jobs", "2"]);
    run.expect_code(0).expect_no_panic();
    // Not a terminal: no progress bar, one summary line.
    assert_eq!(run.stderr_lines().len(), 1, "{}", run.stderr);
    run.expect_stderr_contains("plan sweep: 6 points: 6 converged, 0 not");
    let table = rows(&sandbox, "out/results.csv");
    let header = &table[0];
    assert_eq!(header[..3], ["point", "goal.position", "weights.obstacle"]);
    for name in [
        "status",
        "converged",
        "exit_code",
        "iterations",
        "cost",
        "cost_control",
        "cost_smoothness",
        "cost_terminal",
        "cost_obstacle",
        "cost_time",
        "terminal_position_error",
        "terminal_velocity_error",
        "knot_clearance",
        "path_clearance",
        "duration",
        "goal_reached",
        "solve_seconds",
    ] {
        assert!(header.iter().any(|h| h == name), "results.csv lacks {name}: {header:?}");
    }
    assert_eq!(column(&table, "point"), ["0", "1", "2", "3", "4", "5"]);
    assert_eq!(column(&table, "goal.position")[3], "[9, 7]");
    assert_eq!(column(&table, "weights.obstacle")[..3], ["100", "110", "120"]);
    assert!(column(&table, "status").iter().all(|s| s == "optimal"));
    // A fixed grid's duration is N·dt (20 × 0.25 s), and it has no time cost.
    assert!(column(&table, "duration").iter().all(|d| d == "5.0"), "{:?}", column(&table, "duration"));
    assert!(column(&table, "cost_time").iter().all(|c| c == "0.0"));
    // Each trajectory is byte for byte what `plan --config BASE --set …` writes; the summary
    // of that run has the same cost and problem hash as the row.
    for (p, goal, weight) in [(0, "[10, 8]", "100"), (5, "[9, 7]", "120")] {
        let base = repo_file("configs/default.toml");
        let goal_set = format!("goal.position={goal}");
        let weight_set = format!("weights.obstacle={weight}");
        let single = sandbox.plan(&[
            "--config",
            base.to_str().unwrap(),
            "--set",
            &goal_set,
            "--set",
            &weight_set,
            "--out",
            "single.csv",
            "--summary",
            "single.json",
            "-q",
        ]);
        single.expect_code(0);
        assert_eq!(sandbox.read(&format!("out/trajectories/000/{p:06}.csv")), sandbox.read("single.csv"), "point {p}");
        assert_eq!(column(&table, "trajectory")[p], format!("trajectories/000/{p:06}.csv"));
        let summary = sandbox.json("single.json");
        // `h` keeps the hash a string for a dataframe reader.
        assert_eq!(column(&table, "problem_hash")[p], format!("h{}", summary["problem_hash"].as_str().unwrap()));
        assert_eq!(column(&table, "cost")[p].parse::<f64>().unwrap(), summary["cost"].as_f64().unwrap());
        assert_eq!(column(&table, "iterations")[p], summary["iterations"].to_string());
        assert_eq!(summary["set"], serde_json::json!([goal_set, weight_set]));
    }
    let sweep = sandbox.json("out/sweep.json");
    assert_eq!(sweep["points"], 6);
    assert_eq!(sweep["counts"]["by_status"]["optimal"], 6);
    assert_eq!(sweep["exit_code"], 0);
    assert_eq!(sweep["spec_hash"].as_str().unwrap().len(), 16);
    // One worker or two: the same results (time aside), the same trajectories.
    sandbox.plan(&["sweep", &spec, "--out-dir", "one", "--jobs", "1", "-q"]).expect_code(0).expect_stderr_lacks("plan");
    assert_eq!(
        without_time(&sandbox.read_string("one/results.csv")),
        without_time(&sandbox.read_string("out/results.csv"))
    );
    for p in 0..6 {
        let name = format!("trajectories/000/{p:06}.csv");
        assert_eq!(sandbox.read(&format!("one/{name}")), sandbox.read(&format!("out/{name}")));
    }
}

#[test]
fn an_invalid_point_is_refused_before_any_solve_and_nothing_is_written() {
    let sandbox = Sandbox::new();
    let base = repo_file("configs/default.toml");
    let spec = sandbox.write(
        "bad.toml",
        format!("config = {:?}\n[grid]\n\"weights.obstacle\" = [100, -1, 250]\n", base.display().to_string()),
    );
    let trace = sandbox.file("solves.txt");
    let run = sandbox.plan_env(&["sweep", &spec, "--out-dir", "out"], &[("PLAN_TRACE_SOLVES", &trace)]);
    run.expect_code(2).expect_stderr_contains("1 of 3 points make the config invalid; nothing was solved or written");
    run.expect_stderr_contains("point 1 (weights.obstacle=-1)");
    run.expect_stderr_contains("weights.obstacle (from point 1 of");
    assert!(!sandbox.exists("out"), "the output directory was created");
    assert!(!sandbox.exists("solves.txt"), "a solve ran");
    // A bad spec names the file and the key.
    let spec = sandbox.write("zip.toml", "config = \"c.toml\"\n[zip]\na = [1, 2]\nb = [1]\n");
    sandbox
        .plan(&["sweep", &spec, "--out-dir", "out"])
        .expect_code(2)
        .expect_stderr_contains("zip.toml: zip.b: has 1 values");
    let spec = sandbox
        .write("key.toml", format!("config = {:?}\n[grid]\n\"weights.obstacel\" = [1]\n", base.display().to_string()));
    sandbox
        .plan(&["sweep", &spec, "--out-dir", "out"])
        .expect_code(2)
        .expect_stderr_contains("unknown field `obstacel`");
    assert!(!sandbox.exists("out"));
}

#[test]
fn a_failing_point_is_recorded_and_the_sweep_goes_on() {
    let sandbox = Sandbox::new();
    let base = repo_file("configs/default.toml");
    let spec = sandbox.write(
        "spec.toml",
        format!("config = {:?}\n[grid]\n\"solver.max_iter\" = [1000, 2, 1000]\n", base.display().to_string()),
    );
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "out"]);
    run.expect_code(1).expect_stderr_contains("3 points: 2 converged, 1 not (max_iterations 1)");
    let table = rows(&sandbox, "out/results.csv");
    assert_eq!(column(&table, "status"), ["optimal", "max_iterations", "optimal"]);
    assert_eq!(column(&table, "exit_code"), ["0", "1", "0"]);
    assert_eq!(column(&table, "trajectory"), ["trajectories/000/000000.csv", "", "trajectories/000/000002.csv"]);
    assert!(!sandbox.exists("out/trajectories/000/000001.csv"), "plan writes no trajectory for a failed solve");
    assert_eq!(sandbox.json("out/sweep.json")["counts"]["by_status"]["max_iterations"], 1);
    // A panic in a callback (debug-build fault injection, every point) is recorded too.
    let run = sandbox.plan_env(&["sweep", &spec, "--out-dir", "panic"], &[("PLAN_FAULT", "panic-gradient")]);
    run.expect_code(1).expect_no_panic();
    let table = rows(&sandbox, "panic/results.csv");
    assert!(column(&table, "status").iter().all(|s| s == "error"), "{table:?}");
    assert!(column(&table, "message").iter().all(|m| m.contains("panic")), "{table:?}");
}

/// Starts a sweep and SIGKILLs (or SIGINTs) it once its journal holds `after` records.
fn interrupt_after(sandbox: &Sandbox, spec: &str, after: usize, signal: i32) -> crate::common::harness::Run {
    let invocation = Invocation::new(&["sweep", spec, "--out-dir", "out", "--jobs", "2"]).dir(sandbox.path());
    let child = invocation.spawn();
    let started = Instant::now();
    while journal_lines(sandbox, "out/journal") < after + 1 {
        assert!(started.elapsed() < Duration::from_secs(120), "the sweep made no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    send_signal(&child, signal);
    invocation.wait(child, started)
}

/// Pids of live sweep workers whose working directory is the sandbox.
fn workers_in(sandbox: &Sandbox) -> Vec<String> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let cmdline = std::fs::read(entry.path().join("cmdline")).unwrap_or_default();
        let cwd = std::fs::read_link(entry.path().join("cwd")).ok();
        if cmdline.split(|&b| b == 0).any(|a| a == b"--worker") && cwd.as_deref() == Some(sandbox.path()) {
            out.push(entry.file_name().to_string_lossy().into_owned());
        }
    }
    out
}

#[test]
fn after_sigkill_resume_solves_only_the_missing_points_and_a_torn_record_is_redone() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 24);
    sandbox.plan(&["sweep", &spec, "--out-dir", "whole", "-q"]).expect_code(0);
    let killed = interrupt_after(&sandbox, &spec, 10, 9);
    assert_eq!(killed.signal, Some(9));
    assert!(!sandbox.exists("out/results.csv"));
    // The workers die with their coordinator.
    let started = Instant::now();
    while !workers_in(&sandbox).is_empty() {
        assert!(
            started.elapsed() < Duration::from_secs(10),
            "workers outlived the coordinator: {:?}",
            workers_in(&sandbox)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // A torn last record, as a power loss mid-write leaves it.
    let done_before = journal_lines(&sandbox, "out/journal") - 1;
    let mut journal = sandbox.read("out/journal");
    journal.extend_from_slice(b"0badc0de {\"point\": 4");
    std::fs::write(sandbox.path().join("out/journal"), journal).unwrap();
    // Without --resume the directory is refused.
    sandbox.plan(&["sweep", &spec, "--out-dir", "out"]).expect_code(2).expect_stderr_contains("add --resume");
    let trace = sandbox.file("solves.txt");
    let resumed = sandbox.plan_env(&["sweep", &spec, "--out-dir", "out", "--resume"], &[("PLAN_TRACE_SOLVES", &trace)]);
    resumed.expect_code(0).expect_stderr_contains("is torn or damaged");
    let solves = sandbox.read_string("solves.txt").lines().count();
    assert_eq!(solves, 48 - done_before, "resume solved {solves} points; {done_before} of 48 were done");
    assert_same_results(&sandbox, "out", "whole");
    assert_eq!(sandbox.tree_of("out/trajectories"), sandbox.tree_of("whole/trajectories"));
    assert!(!sandbox.entries_below().iter().any(|e| e.ends_with(".tmp")), "{:?}", sandbox.entries_below());
}

#[test]
fn after_sigint_the_finished_points_are_kept_and_resume_completes_the_sweep() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 24);
    let stopped = interrupt_after(&sandbox, &spec, 6, 2);
    stopped.expect_code(130).expect_stderr_contains("interrupted by SIGINT");
    stopped.expect_stderr_contains("with --resume solves only those");
    assert!(!sandbox.exists("out/results.csv"));
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--resume", "-q"]).expect_code(0);
    sandbox.plan(&["sweep", &spec, "--out-dir", "whole", "-q"]).expect_code(0);
    assert_same_results(&sandbox, "out", "whole");
}

#[test]
fn resume_against_a_changed_spec_is_refused_with_the_difference() {
    let sandbox = Sandbox::new();
    let spec_path = spec(&sandbox, "spec.toml", 2);
    sandbox.plan(&["sweep", &spec_path, "--out-dir", "out", "-q"]).expect_code(0);
    let before = sandbox.tree_of("out");
    let text = sandbox.read_string("spec.toml").replace("100, 110", "100, 120");
    sandbox.write("spec.toml", text);
    let run = sandbox.plan(&["sweep", &spec_path, "--out-dir", "out", "--resume"]);
    run.expect_code(2).expect_stderr_contains("holds another sweep").expect_stderr_contains("refusing to mix results");
    run.expect_stderr_contains("[grid] weights.obstacle: was [\"100\",\"110\"], now [\"100\",\"120\"]");
    let run = sandbox.plan(&["sweep", &spec_path, "--out-dir", "out", "--resume", "--warm-start", "neighbour"]);
    run.expect_code(2).expect_stderr_contains("--warm-start was none, now neighbour");
    assert_eq!(sandbox.tree_of("out"), before, "a refused resume changed the directory");
}

#[test]
fn shards_merge_into_the_one_machine_results_and_a_missing_shard_is_named() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 20);
    sandbox.plan(&["sweep", &spec, "--out-dir", "whole", "-q"]).expect_code(0);
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--shard", "0/3", "-q"]).expect_code(0);
    // Inside a Slurm array task the shard comes from its variables: task 6 of 4..6 is shard 2/3.
    let slurm = [("SLURM_ARRAY_TASK_ID", "6"), ("SLURM_ARRAY_TASK_MIN", "4"), ("SLURM_ARRAY_TASK_COUNT", "3")];
    sandbox.plan_env(&["sweep", &spec, "--out-dir", "out", "-q"], &slurm).expect_code(0);
    assert!(sandbox.exists("out/shards/2.csv") && sandbox.exists("out/shards/2.json"));
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--merge"]);
    run.expect_code(5).expect_stderr_contains("1 of 3 shards are missing").expect_stderr_contains(": 1 (none started)");
    assert!(!sandbox.exists("out/results.csv"));
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--shard", "1/3", "-q"]).expect_code(0);
    let shard1 = rows(&sandbox, "out/shards/1.csv");
    assert_eq!(column(&shard1, "point").first().map(String::as_str), Some("16"), "shards are whole chunks of 16");
    sandbox
        .plan(&["sweep", &spec, "--out-dir", "out", "--merge"])
        .expect_code(0)
        .expect_stderr_contains("merged from 3 shards");
    assert_same_results(&sandbox, "out", "whole");
    assert_eq!(sandbox.tree_of("out/trajectories"), sandbox.tree_of("whole/trajectories"));
    let merged = sandbox.json("out/sweep.json");
    assert_eq!(merged["counts"], sandbox.json("whole/sweep.json")["counts"]);
}

#[test]
fn warm_start_neighbour_starts_from_the_previous_point_as_plan_init_would() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 18);
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "warm", "--warm-start", "neighbour", "-q"]);
    run.expect_code(0);
    let table = rows(&sandbox, "warm/results.csv");
    let start = column(&table, "start");
    let from = column(&table, "warm_from");
    assert_eq!((start[0].as_str(), from[0].as_str()), ("cold", ""));
    assert_eq!((start[1].as_str(), from[1].as_str()), ("warm", "0"));
    assert_eq!(start[16], "cold", "a chunk starts cold");
    assert_eq!(start[18], "cold", "the goal changes with the weight at point 18: two keys differ");
    assert_eq!((start[19].as_str(), from[19].as_str()), ("warm", "18"));
    // Point 19 is `plan --set … --init` of point 18's trajectory, byte for byte.
    let base = repo_file("configs/default.toml");
    sandbox
        .plan(&[
            "--config",
            base.to_str().unwrap(),
            "--set",
            "goal.position=[9, 7]",
            "--set",
            "weights.obstacle=110",
            "--init",
            "warm/trajectories/000/000018.csv",
            "--out",
            "single.csv",
            "-q",
        ])
        .expect_code(0);
    assert_eq!(sandbox.read("warm/trajectories/000/000019.csv"), sandbox.read("single.csv"));
    // Fewer iterations than cold starts, over the whole sweep.
    sandbox.plan(&["sweep", &spec, "--out-dir", "cold", "-q"]).expect_code(0);
    let total = |t: &[Vec<String>]| column(t, "iterations").iter().map(|i| i.parse::<u64>().unwrap()).sum::<u64>();
    assert!(total(&table) < total(&rows(&sandbox, "cold/results.csv")));
    // A resumed warm sweep recomputes a missing point's neighbour and gets the same results.
    let journal = sandbox.read_string("warm/journal");
    let kept: Vec<&str> = journal.lines().take(6).collect();
    sandbox.write("warm/journal", kept.join("\n") + "\n");
    std::fs::remove_file(sandbox.path().join("warm/results.csv")).unwrap();
    let before = without_time(&rows_text(&table));
    sandbox.plan(&["sweep", &spec, "--out-dir", "warm", "--warm-start", "neighbour", "--resume", "-q"]).expect_code(0);
    assert_eq!(without_time(&sandbox.read_string("warm/results.csv")), before);
}

fn rows_text(table: &[Vec<String>]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in table {
        w.write_record(r).unwrap();
    }
    String::from_utf8(w.into_inner().unwrap()).unwrap()
}

#[test]
fn the_summary_records_the_overrides_and_a_hash_of_the_resolved_problem() {
    let sandbox = Sandbox::new();
    let base = repo_file("configs/default.toml");
    let base = base.to_str().unwrap();
    let hash = |extra: &[&str]| {
        let mut args = vec!["--config", base, "--out", "/dev/null", "--summary", "s.json", "-q"];
        args.extend_from_slice(extra);
        sandbox.plan(&args).expect_code(0);
        let s = sandbox.json("s.json");
        (s["problem_hash"].as_str().unwrap().to_string(), s["set"].clone())
    };
    let (plain, set) = hash(&[]);
    assert_eq!(set, serde_json::json!([]));
    // The seed's own value, spelt differently: the same problem.
    let (same, set) = hash(&["--set", "weights.obstacle=500.0"]);
    assert_eq!((same.as_str(), set), (plain.as_str(), serde_json::json!(["weights.obstacle=500.0"])));
    assert_ne!(hash(&["--set", "weights.obstacle=501"]).0, plain);
    // The same problem from another file name: the same hash.
    let copy = sandbox.write("copy.toml", std::fs::read(base).unwrap());
    sandbox.plan(&["--config", &copy, "--out", "/dev/null", "--summary", "c.json", "-q"]).expect_code(0);
    assert_eq!(sandbox.json("c.json")["problem_hash"], serde_json::json!(plain));
}

#[test]
fn on_a_terminal_progress_is_a_bar_and_quiet_means_nothing() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 8);
    // script(1) runs the sweep on a pseudo-terminal and copies what it drew to its stdout.
    let run = sandbox.sh(&format!("script -qec '\"$PLAN\" sweep {spec} --out-dir out --jobs 1' /dev/null"));
    let Some(0) = run.code else {
        panic!("script(1) could not run the sweep on a pseudo-terminal: {run:?}");
    };
    let drawn = run.stdout_string();
    assert!(drawn.contains("/16 points"), "no progress bar drawn on the terminal: {drawn:?}");
    assert!(drawn.contains("failed"), "the bar counts failures: {drawn:?}");
    assert!(drawn.contains("plan sweep: 16 points: 16 converged"), "{drawn:?}");
    let quiet = sandbox.plan(&["sweep", &spec, "--out-dir", "q", "-q"]);
    quiet.expect_code(0);
    assert_eq!(quiet.stderr, "", "-q printed something");
}

#[test]
fn one_directory_holds_one_sweep_whatever_the_unit() {
    let sandbox = Sandbox::new();
    let spec_a = spec(&sandbox, "a.toml", 20);
    let base = repo_file("configs/default.toml");
    let spec_b = sandbox.write(
        "b.toml",
        format!("config = {:?}\n[grid]\n\"weights.obstacle\" = [100, 200]\n", base.display().to_string()),
    );
    sandbox.plan(&["sweep", &spec_a, "--out-dir", "out", "--shard", "1/2", "-q"]).expect_code(0);
    let before = sandbox.tree_of("out");
    // Another spec, another split, the whole sweep, other options: all refused, nothing touched.
    for (args, says) in [
        (vec!["sweep", &spec_b, "--out-dir", "out", "--shard", "0/2"], "[grid] goal.position: removed"),
        (vec!["sweep", &spec_a, "--out-dir", "out", "--shard", "0/4"], "it was run in 2 shards, now in 4 shards"),
        (vec!["sweep", &spec_a, "--out-dir", "out"], "it was run in 2 shards, now whole (no shards)"),
        (vec!["sweep", &spec_a, "--out-dir", "out", "--shard", "0/2", "--max-seconds", "5"], "now --max-seconds 5"),
    ] {
        sandbox.plan(&args).expect_code(2).expect_stderr_contains("holds another sweep").expect_stderr_contains(says);
    }
    // Leftover array variables turn a whole-sweep --resume into a shard: refused, with the reason.
    sandbox.plan(&["sweep", &spec_b, "--out-dir", "whole", "-q"]).expect_code(0);
    let slurm = [("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_MIN", "0"), ("SLURM_ARRAY_TASK_COUNT", "2")];
    let run = sandbox.plan_env(&["sweep", &spec_b, "--out-dir", "whole", "--resume"], &slurm);
    run.expect_code(2).expect_stderr_contains("taken from SLURM_ARRAY_TASK_ID");
    assert_eq!(sandbox.tree_of("out"), before);
    // A stepped array is refused.
    let stepped = [
        ("SLURM_ARRAY_TASK_ID", "2"),
        ("SLURM_ARRAY_TASK_MIN", "0"),
        ("SLURM_ARRAY_TASK_MAX", "4"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ];
    sandbox
        .plan_env(&["sweep", &spec_a, "--out-dir", "o2"], &stepped)
        .expect_code(2)
        .expect_stderr_contains("not a contiguous array");
}

#[test]
fn merge_trusts_only_what_the_journals_and_files_still_say() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 20);
    sandbox.plan(&["sweep", &spec, "--out-dir", "whole", "-q"]).expect_code(0);
    for shard in ["0/2", "1/2"] {
        sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--shard", shard, "-q"]).expect_code(0);
    }
    // A shard CSV edited by hand changes nothing: the rows come from the CRC-checked journal.
    let edited = sandbox.read_string("out/shards/1.csv").replacen("optimal", "garbage", 1);
    sandbox.write("out/shards/1.csv", edited);
    // A trajectory replaced by hand is found.
    let other = sandbox.read("out/trajectories/000/000003.csv");
    sandbox.write("out/trajectories/000/000033.csv", &other);
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--merge"]);
    run.expect_code(2).expect_stderr_contains("trajectories of shard 1 are missing or no longer match its journal");
    run.expect_stderr_contains("000033.csv").expect_stderr_contains("--shard 1/2 --resume");
    assert!(!sandbox.exists("out/results.csv"));
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--shard", "1/2", "--resume", "-q"]).expect_code(0);
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--merge", "-q"]).expect_code(0);
    assert_same_results(&sandbox, "out", "whole");
    assert_eq!(sandbox.tree_of("out/trajectories"), sandbox.tree_of("whole/trajectories"));
}

#[test]
fn an_output_the_sweep_cannot_write_stops_it_once_and_resume_finishes() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 10);
    let killed = interrupt_after(&sandbox, &spec, 2, 9);
    assert_eq!(killed.signal, Some(9));
    // A directory where point 15's trajectory goes: its rename fails.
    std::fs::create_dir_all(sandbox.path().join("out/trajectories/000/000015.csv")).unwrap();
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--resume", "--jobs", "1"]);
    run.expect_code(2).expect_stderr_contains("cannot write").expect_stderr_contains("000015.csv");
    run.expect_stderr_contains("the sweep stopped").expect_stderr_contains("--resume");
    assert_eq!(run.stderr.matches("cannot write").count(), 1, "{}", run.stderr);
    assert!(!sandbox.exists("out/results.csv"));
    let journal = sandbox.read_string("out/journal");
    assert!(!journal.contains("worker_died"), "a write error is no crash: {journal}");
    std::fs::remove_dir(sandbox.path().join("out/trajectories/000/000015.csv")).unwrap();
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--resume", "-q"]).expect_code(0);
    sandbox.plan(&["sweep", &spec, "--out-dir", "whole", "-q"]).expect_code(0);
    assert_same_results(&sandbox, "out", "whole");
}

#[test]
fn sigint_while_validating_ends_the_sweep_with_nothing_written() {
    let sandbox = Sandbox::new();
    let base = repo_file("configs/default.toml");
    let spec = sandbox.write(
        "big.toml",
        format!(
            "config = {:?}\n[random]\ncount = 3000000\nseed = 1\n\"weights.obstacle\" = {{ uniform = [100, 500] }}\n",
            base.display().to_string()
        ),
    );
    let invocation = Invocation::new(&["sweep", spec.as_str(), "--out-dir", "out"]).dir(sandbox.path());
    let child = invocation.spawn();
    let started = Instant::now();
    std::thread::sleep(Duration::from_millis(700));
    send_signal(&child, 2);
    let run = invocation.wait(child, started);
    run.expect_code(130).expect_stderr_contains("validating 3000000 points");
    run.expect_stderr_contains("interrupted by SIGINT before any point was solved; nothing was written");
    assert!(!sandbox.exists("out"));
}

#[test]
fn an_option_ipopt_rejects_is_refused_before_solving() {
    let sandbox = Sandbox::new();
    let base = repo_file("configs/default.toml");
    let spec = sandbox.write(
        "spec.toml",
        format!(
            "config = {:?}\n[grid]\n\"solver.ipopt.linear_solver\" = [\"mumps\", \"ma27\"]\n",
            base.display().to_string()
        ),
    );
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "out"]);
    run.expect_code(2).expect_stderr_contains("point 1 (solver.ipopt.linear_solver=\"ma27\")");
    assert!(!sandbox.exists("out"));
}

#[test]
fn a_second_run_of_a_running_sweep_is_refused_without_touching_its_journal() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 24);
    let first = Invocation::new(&["sweep", &spec, "--out-dir", "out", "--jobs", "1", "-q"]).dir(sandbox.path());
    let child = first.spawn();
    let started = Instant::now();
    while journal_lines(&sandbox, "out/journal") < 4 {
        assert!(started.elapsed() < Duration::from_secs(120), "the sweep made no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    let second = sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--resume"]);
    second.expect_code(2).expect_stderr_contains("another plan sweep is running on it");
    // Started without --resume (as two sweeps started together into one directory): the same.
    let third = sandbox.plan(&["sweep", &spec, "--out-dir", "out"]);
    third.expect_code(2).expect_stderr_contains("another plan sweep is running on it (it holds the journal's lock)");
    third.expect_stderr_lacks("os error");
    first.wait(child, started).expect_code(0);
    sandbox.plan(&["sweep", &spec, "--out-dir", "whole", "-q"]).expect_code(0);
    assert_same_results(&sandbox, "out", "whole");
    assert_eq!(journal_lines(&sandbox, "out/journal"), 49, "a point lost or recorded twice");
}

/// The journal's records (header skipped) as JSON.
fn journal_records(sandbox: &Sandbox, file: &str) -> Vec<serde_json::Value> {
    let text = sandbox.read_string(file);
    text.lines().skip(1).map(|l| serde_json::from_str(l.split_once(' ').unwrap().1).unwrap()).collect()
}

#[test]
fn a_point_that_kills_its_worker_is_retried_is_no_result_and_resume_redoes_it() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 10);
    let abort = [("PLAN_SWEEP_ABORT_AT", "5")];
    sandbox.plan(&["sweep", &spec, "--out-dir", "whole", "-q"]).expect_code(0);
    sandbox.plan(&["sweep", &spec, "--out-dir", "whole-warm", "--warm-start", "neighbour", "-q"]).expect_code(0);
    for (dir, warm) in [("cold", false), ("warm", true)] {
        let mut args = vec!["sweep", spec.as_str(), "--out-dir", dir, "--jobs", "1"];
        if warm {
            args.extend(["--warm-start", "neighbour"]);
        }
        let run = sandbox.plan_env(&args, &abort);
        // Three workers die on point 5 (each retry on a new worker); then it is unfinished: exit 5.
        run.expect_code(5).expect_stderr_contains("unfinished: the worker process solving 1 of 20 points died 3 times");
        run.expect_stderr_contains("point 5;").expect_stderr_contains("--resume");
        assert_eq!(run.stderr.matches("point 5 goes to a new worker").count(), 2, "{}", run.stderr);
        // A crash is no result: nothing is published, the journal keeps it for --resume.
        assert!(!sandbox.exists(&format!("{dir}/results.csv")) && !sandbox.exists(&format!("{dir}/sweep.json")));
        let records = journal_records(&sandbox, &format!("{dir}/journal"));
        assert_eq!(records.len(), 20, "{dir}");
        let five = records.iter().find(|r| r["point"] == 5).unwrap();
        assert_eq!(five["status"], "worker_died", "{dir}");
        assert!(five["message"].as_str().unwrap().contains("ended 3 times"), "{dir}: {five}");
        if warm {
            // Point 6 started cold (its neighbour died), 7 from 6: the dead point is not re-solved.
            let start = |p: usize| records.iter().find(|r| r["point"] == p).unwrap()["start"].clone();
            assert_eq!((start(6), start(7)), (serde_json::json!("cold"), serde_json::json!({"warm": {"from": 6}})));
        }
        // --resume tries the dead point again (here without the fault); with --warm-start
        // neighbour the rest of its chunk too, so that every start is the uninterrupted run's.
        let mut args = vec!["sweep", spec.as_str(), "--out-dir", dir, "--resume"];
        if warm {
            args.extend(["--warm-start", "neighbour"]);
        }
        let resumed = sandbox.plan(&args);
        resumed.expect_code(0).expect_stderr_contains("1 points whose worker process died are solved again");
        if warm {
            resumed.expect_stderr_contains("10 points after them in their chunks");
            assert_same_results(&sandbox, dir, "whole-warm");
        } else {
            assert_same_results(&sandbox, dir, "whole");
        }
    }
}

#[test]
fn a_worker_killed_from_outside_is_replaced_and_its_point_solved_again() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 24);
    sandbox.plan(&["sweep", &spec, "--out-dir", "whole", "-q"]).expect_code(0);
    let invocation = Invocation::new(&["sweep", &spec, "--out-dir", "out", "--jobs", "1"]).dir(sandbox.path());
    let child = invocation.spawn();
    let started = Instant::now();
    while journal_lines(&sandbox, "out/journal") < 3 {
        assert!(started.elapsed() < Duration::from_secs(120), "the sweep made no progress");
        std::thread::sleep(Duration::from_millis(2));
    }
    // SIGKILL to the worker alone, as the OOM killer sends it.
    let worker = workers_in(&sandbox);
    assert_eq!(worker.len(), 1, "{worker:?}");
    let status = std::process::Command::new("kill").args(["-KILL", &worker[0]]).status().unwrap();
    assert!(status.success());
    let run = invocation.wait(child, started);
    run.expect_code(0).expect_stderr_contains("goes to a new worker (attempt 2 of 3)");
    assert_same_results(&sandbox, "out", "whole");
    assert_eq!(sandbox.json("out/sweep.json")["timing"]["worker_restarts"], 1);
    assert_eq!(journal_lines(&sandbox, "out/journal"), 49, "a point lost or recorded twice");
}

#[test]
fn an_edited_record_with_valid_json_fails_its_crc_and_is_redone() {
    // The journal's CRC is what makes --resume distrust an edited line: a record changed to other
    // valid JSON (a cost that was never computed) keeps its old CRC, fails the comparison, and
    // it and the records after it are solved again.
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 10);
    sandbox.plan(&["sweep", &spec, "--out-dir", "whole", "-q"]).expect_code(0);
    let killed = interrupt_after(&sandbox, &spec, 6, 9);
    assert_eq!(killed.signal, Some(9));
    let text = sandbox.read_string("out/journal");
    let lines: Vec<&str> = text.lines().collect();
    let victim = 2; // the second record
    let (crc, json) = lines[victim].split_once(' ').unwrap();
    let mut record: serde_json::Value = serde_json::from_str(json).unwrap();
    let point = record["point"].as_u64().unwrap();
    record["cost"] = serde_json::json!("12345.5");
    record["iterations"] = serde_json::json!(7);
    let edited_json = serde_json::to_string(&record).unwrap();
    assert_ne!(edited_json, json);
    let mut edited: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    edited[victim] = format!("{crc} {edited_json}");
    let records_after = lines.len() - victim;
    sandbox.write("out/journal", edited.join("\n") + "\n");
    let trace = sandbox.file("solves.txt");
    let resumed = sandbox.plan_env(&["sweep", &spec, "--out-dir", "out", "--resume"], &[("PLAN_TRACE_SOLVES", &trace)]);
    resumed.expect_code(0).expect_stderr_contains(&format!("line {} is torn or damaged", victim + 1));
    let solves = sandbox.read_string("solves.txt").lines().count();
    let done_before = lines.len() - 1;
    assert_eq!(
        solves,
        20 - done_before + records_after,
        "the edited record (point {point}) and those after it are redone"
    );
    assert_same_results(&sandbox, "out", "whole");
    let table = rows(&sandbox, "out/results.csv");
    assert_ne!(column(&table, "cost")[point as usize], "12345.5");
}

#[test]
fn without_a_terminal_a_progress_line_comes_every_few_seconds_and_quiet_silences_it() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 24);
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--jobs", "1", "--progress-every", "0.001"]);
    run.expect_code(0);
    let lines: Vec<&str> = run.stderr.lines().filter(|l| l.contains(" points (")).collect();
    assert!(lines.len() >= 2, "no progress lines: {}", run.stderr);
    assert!(lines.iter().any(|l| l.starts_with("plan sweep: 48/48 points (100.0 %)")), "{}", run.stderr);
    // `plan sweep: D/48 points (P %), R points/s, ETA T, F failed`
    for line in &lines {
        let rest = line.strip_prefix("plan sweep: ").unwrap_or_else(|| panic!("{line}"));
        let (done, rest) = rest.split_once("/48 points (").unwrap_or_else(|| panic!("{line}"));
        let done: usize = done.parse().unwrap();
        let (percent, rest) = rest.split_once(" %), ").unwrap();
        assert!((percent.parse::<f64>().unwrap() - 100.0 * done as f64 / 48.0).abs() < 0.06, "{line}");
        let (rate, rest) = rest.split_once(" points/s, ETA ").unwrap();
        assert!(rate.parse::<f64>().unwrap() >= 0.0, "{line}");
        assert!(rest.ends_with(", 0 failed"), "{line}");
    }
    let quiet = sandbox.plan(&["sweep", &spec, "--out-dir", "q", "--progress-every", "0.001", "-q"]);
    quiet.expect_code(0);
    assert_eq!(quiet.stderr, "", "-q printed something");
    // The default is a line every 30 s: none in a run this short, only the summary line.
    let default = sandbox.plan(&["sweep", &spec, "--out-dir", "d"]);
    default.expect_code(0);
    assert_eq!(default.stderr_lines().len(), 1, "{}", default.stderr);
}

#[test]
fn a_shard_validates_only_its_own_points() {
    // Point 20's overrides are invalid (a negative step count); shard 0/2 holds points 0..16 and
    // never looks at it, shard 1/2 refuses it.
    let sandbox = Sandbox::new();
    let base = repo_file("configs/default.toml");
    let values: Vec<String> = (0..40).map(|i| if i == 20 { "-5".into() } else { (20 + i % 2).to_string() }).collect();
    let spec = sandbox.write(
        "spec.toml",
        format!("config = {:?}\n[grid]\n\"horizon.steps\" = [{}]\n", base.display().to_string(), values.join(", ")),
    );
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--shard", "0/2", "-q"]).expect_code(0);
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--shard", "1/2"]);
    run.expect_code(2)
        .expect_stderr_contains("1 of 24 points make the config invalid")
        .expect_stderr_contains("point 20");
    // --merge names the unfinished shard before it validates anything.
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--merge"]);
    run.expect_code(5).expect_stderr_contains("1 of 2 shards are missing or unfinished").expect_stderr_lacks("invalid");
}

#[test]
fn a_small_spec_is_spread_over_every_array_task() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 5); // 10 points: one chunk, four tasks
    sandbox.plan(&["sweep", &spec, "--out-dir", "whole", "-q"]).expect_code(0);
    let mut firsts = Vec::new();
    for i in 0..4 {
        let shard = format!("{i}/4");
        sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--shard", &shard, "-q"]).expect_code(0);
        let table = rows(&sandbox, &format!("out/shards/{i}.csv"));
        assert!(table.len() >= 3, "shard {i} has {} rows", table.len() - 1);
        firsts.push(column(&table, "point")[0].clone());
    }
    assert_eq!(firsts, ["0", "2", "5", "7"]);
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--merge", "-q"]).expect_code(0);
    assert_same_results(&sandbox, "out", "whole");
    assert_eq!(sandbox.tree_of("out/trajectories"), sandbox.tree_of("whole/trajectories"));
}

#[test]
fn resume_compares_the_config_file_not_the_spelling_of_its_path() {
    let sandbox = Sandbox::new();
    std::fs::create_dir_all(sandbox.path().join("configs")).unwrap();
    let base = std::fs::read(repo_file("configs/default.toml")).unwrap();
    sandbox.write("configs/base.toml", &base);
    sandbox.write("configs/other.toml", &base);
    let grid = "[grid]\n\"weights.obstacle\" = [100, 200]\n";
    let spec = sandbox.write("spec.toml", format!("config = \"configs/base.toml\"\n{grid}"));
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "-q"]).expect_code(0);
    sandbox.write("spec.toml", format!("config = \"./configs/../configs/base.toml\"\n{grid}"));
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--resume", "-q"]).expect_code(0);
    // Another file with the same content is another config.
    sandbox.write("spec.toml", format!("config = \"configs/other.toml\"\n{grid}"));
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--resume"]);
    run.expect_code(2)
        .expect_stderr_contains("base.toml, now")
        .expect_stderr_contains("other.toml (another base config file)");
}

#[test]
fn sweep_json_is_versioned_and_has_no_null_shard() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 1);
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "-q"]).expect_code(0);
    let whole = sandbox.json("out/sweep.json");
    assert_eq!(whole["schema_version"], 2);
    assert!(whole.get("shard").is_none(), "{whole}");
    sandbox.plan(&["sweep", &spec, "--out-dir", "sharded", "--shard", "0/1", "-q"]).expect_code(0);
    let shard = sandbox.json("sharded/shards/0.json");
    assert_eq!(shard["shard"], serde_json::json!({"index": 0, "count": 1, "first_point": 0, "points": 2}));
    sandbox.plan(&["sweep", &spec, "--out-dir", "sharded", "--merge", "-q"]).expect_code(0);
    assert!(sandbox.json("sharded/sweep.json").get("shard").is_none());
}

#[test]
fn merge_refuses_shards_whose_problem_changed_since_they_were_solved() {
    let sandbox = Sandbox::new();
    let seed = repo_file("configs/default.toml");
    let seed = seed.to_str().unwrap();
    // A base config that starts from a trajectory file; the file changes between solve and merge.
    sandbox.plan(&["--config", seed, "--out", "guess.csv", "-q"]).expect_code(0);
    let base = std::fs::read_to_string(seed).unwrap();
    assert!(base.contains("[initial_guess]\n"));
    sandbox.write("base.toml", base.replace("[initial_guess]\n", "[initial_guess]\nfrom_csv = \"guess.csv\"\n"));
    let spec = sandbox.write("spec.toml", "config = \"base.toml\"\n[grid]\n\"weights.obstacle\" = [100, 200]\n");
    sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--shard", "0/1", "-q"]).expect_code(0);
    sandbox.plan(&["--config", seed, "--set", "weights.obstacle=300", "--out", "guess.csv", "-q"]).expect_code(0);
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "out", "--merge"]);
    run.expect_code(2).expect_stderr_contains("point 0's problem changed since shard 0 solved it");
    assert!(!sandbox.exists("out/results.csv"));
}

/// SIGTERM while a worker is inside Ipopt's first factorization of an N = 20000 point (seconds
/// without an iteration callback) ends the sweep at once: exit 143 with the counts, the
/// journal holding only its header (the points in flight are not recorded, so --resume solves
/// them), no results, no temporary file, no worker left.
#[test]
fn sigterm_during_the_workers_first_factorization_records_nothing_and_leaves_no_worker() {
    let sandbox = Sandbox::new();
    let base = repo_file("configs/default.toml");
    let spec = sandbox.write(
        "big.toml",
        format!(
            "config = {:?}\n[grid]\n\"horizon.steps\" = [20000, 20002]\n\"horizon.dt\" = [0.00025]\n",
            base.display().to_string()
        ),
    );
    let trace = sandbox.file("trace");
    let invocation = Invocation::new(&["sweep", &spec, "--out-dir", "out", "--jobs", "2"])
        .dir(sandbox.path())
        .envs(&[("PLAN_TRACE_SOLVES", &trace)]);
    let child = invocation.spawn();
    let started = Instant::now();
    while std::fs::read_to_string(&trace).map_or(0, |t| t.lines().count()) < 1 {
        assert!(started.elapsed() < Duration::from_secs(120), "the workers did not start solving");
        std::thread::sleep(Duration::from_millis(5));
    }
    send_signal(&child, 15);
    let run = invocation.wait(child, started);
    run.expect_code(143).expect_no_panic();
    run.expect_stderr_contains("interrupted by SIGTERM: 0 of 2 points done, 2 left; the same command with --resume");
    assert!(!sandbox.exists("out/results.csv") && !sandbox.exists("out/sweep.json"), "{:?}", sandbox.entries_below());
    assert_eq!(journal_lines(&sandbox, "out/journal"), 1, "a point in flight was recorded");
    assert!(!sandbox.entries_below().iter().any(|e| e.ends_with(".tmp")), "{:?}", sandbox.entries_below());
    let deadline = Instant::now() + Duration::from_secs(10);
    while !workers_in(&sandbox).is_empty() {
        assert!(Instant::now() < deadline, "workers outlived the sweep: {:?}", workers_in(&sandbox));
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A spec whose goal swings from the right of the seed config's obstacle over it to its top: a
/// cold start goes round the side nearer the goal, a warm chain keeps the side it started on
/// (measured: points 5–10 of these 11 leave the cold optimum, points 1–4 stay in it).
fn swinging_goal(sandbox: &Sandbox) -> String {
    let base = repo_file("configs/default.toml");
    sandbox.write(
        "swing.toml",
        format!(
            "config = {:?}\n[grid]\n\"goal.position\" = [[10, 0], [10, 2], [10, 4], [10, 6], [10, 8], [9, 9], [8, 10], \
             [6, 10], [4, 10], [2, 10], [0, 10]]\n",
            base.display().to_string()
        ),
    )
}

/// The knots' (px, py) of a trajectory file.
fn knot_positions(sandbox: &Sandbox, file: &str) -> Vec<(f64, f64)> {
    let table = rows(sandbox, file);
    let (x, y) = (column(&table, "px"), column(&table, "py"));
    x.iter().zip(&y).map(|(x, y)| (x.parse().unwrap(), y.parse().unwrap())).collect()
}

#[test]
fn warm_start_check_solves_points_cold_and_counts_those_that_left_the_cold_optimum() {
    let sandbox = Sandbox::new();
    let spec = swinging_goal(&sandbox);
    sandbox.plan(&["sweep", &spec, "--out-dir", "cold", "-q"]).expect_code(0);
    let run =
        sandbox.plan(&["sweep", &spec, "--out-dir", "warm", "--warm-start", "neighbour", "--warm-start-check", "1"]);
    run.expect_code(0);
    let cold = rows(&sandbox, "cold/results.csv");
    let warm = rows(&sandbox, "warm/results.csv");
    let cold_cost = column(&cold, "cost");
    let (warm_cost, start) = (column(&warm, "cost"), column(&warm, "start"));
    let (check_cost, check_distance, left) = (
        column(&warm, "cold_check_cost"),
        column(&warm, "cold_check_position_difference"),
        column(&warm, "left_cold_optimum"),
    );
    // Point 0 starts cold: not checked. Every other point is, against the cold sweep's solve.
    assert_eq!((start[0].as_str(), check_cost[0].as_str(), left[0].as_str()), ("cold", "", ""));
    let mut expect_left = 0;
    let mut increases = Vec::new();
    for p in 1..11 {
        assert_eq!(start[p], "warm");
        assert_eq!(check_cost[p], cold_cost[p], "point {p}: the check is the cold sweep's solve");
        // The largest knot distance, from the two sweeps' trajectory files.
        let name = format!("trajectories/000/{p:06}.csv");
        let (a, b) =
            (knot_positions(&sandbox, &format!("warm/{name}")), knot_positions(&sandbox, &format!("cold/{name}")));
        let distance = a.iter().zip(&b).map(|(a, b)| (a.0 - b.0).hypot(a.1 - b.1)).fold(0.0, f64::max);
        let recorded: f64 = check_distance[p].parse().unwrap();
        assert!((recorded - distance).abs() <= 1e-12 * (1.0 + distance), "point {p}: {recorded} vs {distance}");
        let (w, c): (f64, f64) = (warm_cost[p].parse().unwrap(), cold_cost[p].parse().unwrap());
        let changed = (w - c).abs() > 1e-6 * w.abs().max(c.abs()) || distance > 1e-3;
        assert_eq!(left[p], changed.to_string(), "point {p}: warm {w}, cold {c}, {distance} m apart");
        if changed {
            expect_left += 1;
            if w - c > 1e-6 * w.abs().max(c.abs()) {
                increases.push((w - c) / c.abs());
            }
        }
    }
    assert_eq!(left[1], "false", "a goal 2 m from the last one keeps the optimum");
    assert!(left[5..].iter().all(|l| l == "true"), "the chain kept the right-hand side: {left:?}");
    increases.sort_by(f64::total_cmp);
    let median = if increases.len() % 2 == 1 {
        increases[increases.len() / 2]
    } else {
        0.5 * (increases[increases.len() / 2 - 1] + increases[increases.len() / 2])
    };
    let check = &sandbox.json("warm/sweep.json")["warm_start_check"];
    assert_eq!(check["every"], 1);
    assert_eq!((check["warm_started"].as_u64(), check["checked"].as_u64()), (Some(10), Some(10)));
    assert_eq!(check["compared"], 10);
    assert_eq!(check["left_cold_optimum"], expect_left);
    assert_eq!(check["costlier"], increases.len());
    assert!((check["median_cost_increase"].as_f64().unwrap() - median).abs() <= 1e-12 * median);
    run.expect_stderr_contains(&format!(
        "warm starts: 10, 10 checked against a cold solve: warning: {expect_left} landed in another optimum than a \
         cold start ({} costlier, median +{:.0} %); --warm-start none solves every point cold",
        increases.len(),
        100.0 * median
    ));
    // The check changes nothing else: the warm sweep without it has the same other columns and
    // the same trajectories, and no check values.
    let run = sandbox.plan(&[
        "sweep",
        &spec,
        "--out-dir",
        "unchecked",
        "--warm-start",
        "neighbour",
        "--warm-start-check",
        "0",
    ]);
    run.expect_code(0)
        .expect_stderr_contains("warm starts: 10, none checked against a cold solve (--warm-start-check 0)");
    run.expect_stderr_lacks("warning");
    let unchecked = rows(&sandbox, "unchecked/results.csv");
    assert_eq!(unchecked[0], warm[0], "the same columns");
    let check_columns = ["cold_check_cost", "cold_check_position_difference", "left_cold_optimum", "solve_seconds"];
    let others = |table: &[Vec<String>]| -> Vec<Vec<String>> {
        let keep: Vec<usize> =
            (0..table[0].len()).filter(|&i| !check_columns.contains(&table[0][i].as_str())).collect();
        table.iter().map(|r| keep.iter().map(|&i| r[i].clone()).collect()).collect()
    };
    assert_eq!(others(&unchecked), others(&warm));
    for c in &check_columns[..3] {
        assert!(column(&unchecked, c).iter().all(String::is_empty), "{c} has values without checks");
    }
    assert_eq!(sandbox.tree_of("unchecked/trajectories"), sandbox.tree_of("warm/trajectories"));
    let json = sandbox.json("unchecked/sweep.json");
    assert_eq!(
        (json["warm_start_check"]["every"].as_u64(), json["warm_start_check"]["checked"].as_u64()),
        (Some(0), Some(0))
    );
    // No journal record of the unchecked sweep holds a check (no cold solve was made).
    assert!(journal_records(&sandbox, "unchecked/journal").iter().all(|r| r.get("cold_check").is_none()));
    // Shards check the same points, and --merge adds up their counts.
    for shard in ["0/2", "1/2"] {
        sandbox
            .plan(&[
                "sweep",
                &spec,
                "--out-dir",
                "sharded",
                "--warm-start",
                "neighbour",
                "--warm-start-check",
                "1",
                "--shard",
                shard,
                "-q",
            ])
            .expect_code(0);
    }
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "sharded", "--merge"]);
    run.expect_code(0).expect_stderr_contains(&format!("{expect_left} landed in another optimum"));
    assert_same_results(&sandbox, "sharded", "warm");
    assert_eq!(sandbox.json("sharded/sweep.json")["warm_start_check"], *check);
    // --resume refuses another K; a check without warm starts is refused.
    let before = sandbox.tree_of("warm");
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "warm", "--resume", "--warm-start", "neighbour"]);
    run.expect_code(2).expect_stderr_contains("--warm-start-check was 1, now 10");
    assert_eq!(sandbox.tree_of("warm"), before, "a refused resume changed the directory");
    let run = sandbox.plan(&["sweep", &spec, "--out-dir", "none", "--warm-start-check", "3"]);
    run.expect_code(2).expect_stderr_contains("add --warm-start neighbour");
    assert!(!sandbox.exists("none"));
}

#[test]
fn the_default_warm_start_check_solves_about_one_warm_point_in_ten_cold() {
    let sandbox = Sandbox::new();
    let spec = spec(&sandbox, "spec.toml", 30);
    sandbox.plan(&["sweep", &spec, "--out-dir", "warm", "--warm-start", "neighbour", "-q"]).expect_code(0);
    let table = rows(&sandbox, "warm/results.csv");
    let (start, left) = (column(&table, "start"), column(&table, "left_cold_optimum"));
    let checked: Vec<usize> = (0..start.len()).filter(|&p| !left[p].is_empty()).collect();
    assert!(checked.iter().all(|&p| start[p] == "warm"), "only warm starts are checked: {checked:?}");
    let warm = start.iter().filter(|s| *s == "warm").count();
    assert!((1..=warm / 3).contains(&checked.len()), "{} of {warm} warm points checked", checked.len());
    let json = sandbox.json("warm/sweep.json");
    assert_eq!(json["warm_start_check"]["every"], 10);
    assert_eq!(json["warm_start_check"]["checked"], checked.len());
    assert_eq!(sandbox.json("warm/manifest.json")["warm_start_check"], 10);
}
