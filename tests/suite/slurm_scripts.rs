//! examples/slurm/sweep.sbatch and merge.sbatch outside Slurm: valid, executable bash that runs
//! `plan sweep`; run with the variables of array tasks they write one shard each, which
//! merge.sbatch merges into the one-machine results; a sweep with unconverged points still exits 0
//! (so the afterok merge runs); a requeued task resumes; bad arguments are exit 2. The real
//! cluster run is .ci/slurm.sh.

use crate::common::harness::{Invocation, Run, Sandbox, repo_file};

const SWEEP: &str = "examples/slurm/sweep.sbatch";
const MERGE: &str = "examples/slurm/merge.sbatch";

/// `bash SCRIPT ARGS...` in the sandbox with `env` added (`$PLAN` is the binary), as Slurm would
/// start the batch script.
fn script(sandbox: &Sandbox, name: &str, args: &str, env: &[(&str, &str)]) -> Run {
    let path = repo_file(name);
    Invocation::shell(&format!("bash '{}' {args}", path.display())).dir(sandbox.path()).envs(env).run()
}

/// The environment of array task `id` of `--array=0-(count-1)` with three CPUs per task (a
/// number that is not this machine's core count, plan's default for --jobs).
fn task(id: &str, count: &str) -> Vec<(&'static str, String)> {
    vec![
        ("SLURM_ARRAY_JOB_ID", "41".to_string()),
        ("SLURM_ARRAY_TASK_ID", id.to_string()),
        ("SLURM_ARRAY_TASK_MIN", "0".to_string()),
        ("SLURM_ARRAY_TASK_COUNT", count.to_string()),
        ("SLURM_ARRAY_TASK_STEP", "1".to_string()),
        ("SLURM_CPUS_PER_TASK", "3".to_string()),
    ]
}

fn borrowed<'a>(env: &'a [(&'static str, String)]) -> Vec<(&'static str, &'a str)> {
    env.iter().map(|(k, v)| (*k, v.as_str())).collect()
}

/// results.csv without its solve_seconds column, by name.
fn without_solve_seconds(sandbox: &Sandbox, file: &str) -> Vec<Vec<String>> {
    let bytes = sandbox.read(file);
    let mut reader = csv::Reader::from_reader(bytes.as_slice());
    let header: Vec<String> = reader.headers().expect("a header").iter().map(String::from).collect();
    let drop = header.iter().position(|h| h == "solve_seconds").expect("a solve_seconds column");
    let keep = |row: Vec<String>| row.into_iter().enumerate().filter(|(i, _)| *i != drop).map(|(_, f)| f).collect();
    let mut rows = vec![keep(header)];
    rows.extend(reader.records().map(|r| keep(r.expect("a CSV record").iter().map(String::from).collect())));
    rows
}

#[test]
fn the_slurm_scripts_are_executable_bash_that_run_plan_sweep() {
    for name in [SWEEP, MERGE] {
        let path = repo_file(name);
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("read {name}: {e}"));
        let syntax = std::process::Command::new("bash").arg("-n").arg(&path).output().expect("run bash -n");
        assert!(syntax.status.success(), "bash -n {name}: {}", String::from_utf8_lossy(&syntax.stderr));
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&path).expect("stat").permissions().mode();
        assert_eq!(mode & 0o111, 0o111, "{name} is not executable (mode {mode:o})");
        assert!(text.starts_with("#!/usr/bin/env bash\n"), "{name} lacks its bash shebang");
        assert!(text.contains("set -euo pipefail"), "{name}");
        assert!(text.contains("\"$plan\" sweep \"$"), "{name} does not run plan sweep");
        for option in ["--job-name=", "--output=", "--cpus-per-task=", "--time="] {
            assert!(text.contains(&format!("#SBATCH {option}")), "{name} sets no #SBATCH {option}");
        }
    }
    let sweep = std::fs::read_to_string(repo_file(SWEEP)).expect("read sweep.sbatch");
    assert!(sweep.contains("#SBATCH --output=plan-sweep-%A_%a.out"), "one output file per array task");
}

#[test]
fn array_tasks_write_one_shard_each_and_merge_sbatch_merges_them_as_one_machine_would() {
    let sandbox = Sandbox::new();
    // 20 points (two chunks of 16: both shards solve some); max_iter = 2 cannot converge, so
    // every other point fails and every plan sweep here exits 1.
    let base = repo_file("configs/default.toml");
    sandbox.write(
        "spec.toml",
        format!(
            "config = {:?}\n[grid]\n\"weights.obstacle\" = [{}]\n\"solver.max_iter\" = [2, 1000]\n",
            base.display().to_string(),
            (0..10).map(|i| (100 + 50 * i).to_string()).collect::<Vec<_>>().join(", ")
        ),
    );
    for id in ["0", "1"] {
        let env = task(id, "2");
        let run = script(&sandbox, SWEEP, "spec.toml out -q", &borrowed(&env));
        run.expect_code(0).expect_no_panic();
        let out = run.stdout_string();
        assert!(out.contains(&format!("array job 41 task {id} (shard {id}/2) on ")), "{out}");
        assert!(out.contains(", 3 workers"), "{out}");
        assert!(out.contains("some points did not converge"), "exit 1 is reported, then 0: {out}");
        assert!(sandbox.exists(&format!("out/shards/{id}.csv")), "task {id} wrote no shard");
        let summary = sandbox.json(&format!("out/shards/{id}.json"));
        assert_eq!(summary["timing"]["jobs"], 3, "SLURM_CPUS_PER_TASK=3 is --jobs 3: {summary}");
    }
    // Rerunning a task refuses its finished journal, unless Slurm requeued it (then --resume).
    let env = task("1", "2");
    script(&sandbox, SWEEP, "spec.toml out -q", &borrowed(&env)).expect_code(2).expect_stderr_contains("--resume");
    let mut requeued = task("1", "2");
    requeued.push(("SLURM_RESTART_COUNT", "1".to_string()));
    script(&sandbox, SWEEP, "spec.toml out -q", &borrowed(&requeued)).expect_code(0);

    // results.csv written, some points not converged: 0, so an afterok analysis job runs.
    let merged = script(&sandbox, MERGE, "spec.toml out", &[]);
    merged.expect_code(0).expect_stderr_contains("merged from 2 shards");
    assert!(merged.stdout_string().contains("some points did not converge"), "{}", merged.stdout_string());
    let whole = Invocation::shell("env -u SLURM_ARRAY_TASK_ID \"$PLAN\" sweep spec.toml --out-dir whole -q")
        .dir(sandbox.path())
        .run();
    whole.expect_code(1);
    let table = without_solve_seconds(&sandbox, "out/results.csv");
    assert_eq!(table.len(), 21, "20 points and the header");
    assert_eq!(table, without_solve_seconds(&sandbox, "whole/results.csv"));
    assert_eq!(sandbox.tree_of("out/trajectories"), sandbox.tree_of("whole/trajectories"));
    assert_eq!(sandbox.tree_of("out/trajectories").len(), 10, "the ten converged points");
}

#[test]
fn the_sweep_script_refuses_missing_arguments_a_missing_plan_and_a_stepped_array() {
    let sandbox = Sandbox::new();
    script(&sandbox, SWEEP, "", &[]).expect_code(2).expect_stderr_contains("missing arguments; usage: sbatch");
    script(&sandbox, SWEEP, "only-spec.toml", &[]).expect_code(2).expect_stderr_contains("missing arguments");
    script(&sandbox, SWEEP, "absent.toml out", &[])
        .expect_code(2)
        .expect_stderr_contains("SPEC 'absent.toml' is not a file");
    sandbox.write("spec.toml", "config = \"base.toml\"\n");
    script(&sandbox, SWEEP, "spec.toml out", &[("PLAN", "/nonexistent/plan")])
        .expect_code(2)
        .expect_stderr_contains("'/nonexistent/plan' not found; put plan on PATH or set PLAN=");
    let mut stepped = task("2", "2");
    stepped.push(("SLURM_ARRAY_TASK_STEP", "2".to_string()));
    script(&sandbox, SWEEP, "spec.toml out", &borrowed(&stepped))
        .expect_code(2)
        .expect_stderr_contains("contiguous range");
    script(&sandbox, MERGE, "spec.toml", &[]).expect_code(2).expect_stderr_contains("missing arguments");
    assert_eq!(sandbox.entries(), vec!["spec.toml".to_string()], "a refused script wrote something");
}

#[test]
fn a_task_whose_workers_die_is_unfinished_until_resumed_and_the_merge_names_it() {
    let sandbox = Sandbox::new();
    let base = repo_file("configs/default.toml");
    sandbox.write(
        "spec.toml",
        format!("config = {:?}\n[grid]\n\"weights.obstacle\" = [{}]\n", base.display().to_string(), {
            (0..40).map(|i| (100 + 10 * i).to_string()).collect::<Vec<_>>().join(", ")
        }),
    );
    let task0 = task("0", "2");
    let mut faulty = borrowed(&task0);
    faulty.push(("PLAN_SWEEP_ABORT_AT", "3")); // debug builds: solving point 3 kills the worker
    let run = script(&sandbox, SWEEP, "spec.toml out -q", &faulty);
    run.expect_code(5).expect_stderr_contains("unfinished").expect_stderr_contains("--resume");
    assert!(!sandbox.exists("out/shards/0.json"), "an unfinished shard publishes nothing");
    script(&sandbox, SWEEP, "spec.toml out -q", &borrowed(&task("1", "2"))).expect_code(0);
    // The merge names the shard to resume, with exit 5, and writes nothing.
    let merge = script(&sandbox, MERGE, "spec.toml out", &[]);
    merge.expect_code(5).expect_stderr_contains("1 of 2 shards are missing or unfinished");
    merge.expect_stderr_contains(": 0 (started, with a journal: 0;").expect_stderr_contains("--shard 0/2 --resume");
    assert!(!sandbox.exists("out/results.csv"));
    // The rerun of the task with --resume (here without the fault) finishes it; then the merge.
    script(&sandbox, SWEEP, "spec.toml out -q --shard 0/2 --resume", &[]).expect_code(0);
    script(&sandbox, MERGE, "spec.toml out", &[]).expect_code(0);
    let table = without_solve_seconds(&sandbox, "out/results.csv");
    assert_eq!(table.len(), 41);
    assert!(!sandbox.read_string("out/results.csv").contains("worker_died"));
}

#[test]
fn the_site_set_up_is_sourced_a_plan_that_cannot_start_is_named_and_a_non_array_output_is_renamed() {
    let sandbox = Sandbox::new();
    let base = repo_file("configs/default.toml");
    sandbox.write(
        "spec.toml",
        format!("config = {:?}\n[grid]\n\"weights.obstacle\" = [100]\n", base.display().to_string()),
    );
    // PLAN_SETUP runs before plan: here it names plan itself, as a module would put it on PATH.
    sandbox
        .write("setup.sh", "export PLAN_SETUP_RAN=yes\nexport PLAN=\"$REAL_PLAN\"\necho \"setup: $PLAN_SETUP_RAN\"\n");
    let plan = crate::common::harness::plan_binary().display().to_string();
    let setup = sandbox.path().join("setup.sh").display().to_string();
    let env =
        [("PLAN_SETUP", setup.as_str()), ("REAL_PLAN", plan.as_str()), ("PLAN", "/bin/false"), ("SLURM_JOB_ID", "8")];
    // Without --array, Slurm's %a is 4294967294: the script renames its output file.
    let path = repo_file(SWEEP);
    let run =
        Invocation::shell(&format!("bash '{}' spec.toml out -q > plan-sweep-8_4294967294.out 2>&1", path.display()))
            .dir(sandbox.path())
            .envs(&env)
            .run();
    run.expect_code(0);
    assert!(!sandbox.exists("plan-sweep-8_4294967294.out"));
    let out = sandbox.read_string("plan-sweep-8.out");
    assert!(out.contains("setup: yes"), "{out}");
    assert!(out.contains("output file renamed to") && out.contains("plan-sweep-8.out"), "{out}");
    assert!(sandbox.exists("out/results.csv"), "{out}");
    // A plan that does not start (a missing shared library) is named before anything runs.
    let run = script(&sandbox, SWEEP, "spec.toml other", &[("PLAN", "/bin/false")]);
    run.expect_code(2).expect_stderr_contains("'/bin/false' does not start").expect_stderr_contains("PLAN_SETUP");
    assert!(!sandbox.exists("other"));
}
