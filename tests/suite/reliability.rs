//! Reliability tests of the real `plan` binary: faults, interruption, hostile environments, limits.
//!
//! Covered: solver faults (max_iter, PLAN_FAULT injections, --max-seconds); goals out of reach;
//! SIGINT/SIGTERM; ipopt.opt, locale, read-only and full disks; determinism; concurrent runs and
//! the in-process solve lock; obstacle and horizon limits.
//!
//! Every test runs the built executable through tests/suite/common/harness.rs (one environment policy)
//! with its own temporary working directory, or calls the library in-process where that is the natural level (the solve lock).
//!
//! - Fault injection (`PLAN_FAULT=…`) exists only in debug builds; in a release build
//!   (`cargo test --release`) those tests check instead that `PLAN_FAULT` has no effect.
//! - Tests that need root-only facilities (tmpfs mounts, `setpriv` to drop to `nobody`) detect
//!   what is available and skip the part they cannot do, with a note on stderr
//!   (`cargo test -- --nocapture` shows the notes and the measured figures).
//! - Slow tests (more than ~5 s in a debug build) are `#[ignore]`d; each stays under ~60 s in a
//!   debug build.

use std::collections::BTreeSet;
use std::fs;
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::thread;
use std::time::{Duration, Instant};

use tempfile::TempDir;

use crate::common::harness::{Invocation, OtherUser, Run, json, plan_binary, running_as_root, send_signal};
use crate::common::scenarios::{config, seed_config, seed_text};
use crate::common::{plain_sampled_clearance, plain_step};
use plan::model::clearance::Rect;

/// Timing-sensitive tests (the interrupt latency) take this exclusively, every other test that
/// runs the solver takes it shared: the latency is then measured without this suite's own
/// parallel solves competing for the (possibly two) cores.
static MACHINE: std::sync::RwLock<()> = std::sync::RwLock::new(());

fn machine_shared() -> std::sync::RwLockReadGuard<'static, ()> {
    MACHINE.read().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn machine_exclusive() -> std::sync::RwLockWriteGuard<'static, ()> {
    MACHINE.write().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// A note for the test log (visible with `--nocapture`), e.g. why a check was skipped.
macro_rules! note {
    ($($arg:tt)*) => { eprintln!("[reliability] {}", format!($($arg)*)) };
}

// ------------------------------------------------------------------------------------------------
// Paths, fixtures and runs
// ------------------------------------------------------------------------------------------------

const SENTINEL: &[u8] = b"previous contents of the output, must survive byte for byte\n";
/// Any single run here that is not meant to be slow must end within this (debug build, loaded
/// machine); a hang fails the test instead of blocking CI.
const RUN_TIMEOUT: Duration = Duration::from_secs(120);
/// The long problem of the brief: N = 20000 (about 1 s per Ipopt iteration in a debug build).
const LONG: [&str; 4] = ["--set", "horizon.steps=20000", "--set", "horizon.dt=0.00025"];

/// Fault injection is compiled into debug builds only; the test crate and the binary share the
/// profile, so this says whether the binary under test understands `PLAN_FAULT`.
const FAULTS_COMPILED_IN: bool = cfg!(debug_assertions);

fn seed_with(from: &str, to: &str) -> String {
    crate::common::scenarios::seed_with(&[(from, to)])
}

fn tempdir() -> TempDir {
    tempfile::tempdir().expect("create a temporary directory")
}

/// Temporary files plan leaves next to its targets (`.NAME.XXXXXX.tmp`).
fn temp_files(dir: &Path) -> Vec<String> {
    let mut found: Vec<String> = fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("read_dir {}: {e}", dir.display()))
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && n.ends_with(".tmp"))
        .collect();
    found.sort();
    found
}

fn entries(dir: &Path) -> BTreeSet<String> {
    fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("read_dir {}: {e}", dir.display()))
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect()
}

/// What one run of the binary did.
/// `plan ARGS` in `dir` under the harness's environment policy and this file's timeout, started
/// but not waited for (see [`Invocation::wait`]).
fn invocation(dir: &Path, args: &[&str]) -> Invocation {
    Invocation::new(args).dir(dir).timeout(RUN_TIMEOUT)
}

fn plan(dir: &Path, args: &[&str]) -> Run {
    invocation(dir, args).run()
}

fn plan_env(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Run {
    invocation(dir, args).envs(env).run()
}

fn raw_json_number(path: &Path, key: &str) -> f64 {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    let marker = format!("\n  \"{key}\": ");
    let at = text.find(&marker).unwrap_or_else(|| panic!("no top-level `{key}` in {}", path.display())) + marker.len();
    let end = text[at..].find([',', '\n']).map_or(text.len(), |e| at + e);
    text[at..end].trim().parse().unwrap_or_else(|e| panic!("`{key}`: {e}: {}", &text[at..end]))
}

fn read_json(path: &Path) -> serde_json::Value {
    json(&fs::read(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display())))
}

/// The summary without the wall-clock fields, which are the only nondeterministic ones.
fn without_times(mut v: serde_json::Value) -> serde_json::Value {
    let obj = v.as_object_mut().expect("the summary is an object");
    assert!(obj.remove("timing").is_some(), "summary has timing");
    v
}

/// Every status name plan documents (README, `status.rs`), except `unknown`.
const KNOWN_STATUSES: [&str; 19] = [
    "optimal",
    "solved_to_acceptable_level",
    "infeasible_problem_detected",
    "search_direction_too_small",
    "diverging_iterates",
    "user_requested_stop",
    "feasible_point_found",
    "max_iterations",
    "restoration_failed",
    "error_in_step_computation",
    "max_cpu_time",
    "not_enough_degrees_of_freedom",
    "invalid_problem_definition",
    "invalid_option",
    "invalid_number_detected",
    "unrecoverable_exception",
    "non_ipopt_exception",
    "insufficient_memory",
    "internal_error",
];

/// The seed's CSV, solved once per test binary run.
fn seed_csv() -> &'static [u8] {
    static CSV: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    CSV.get_or_init(|| {
        let dir = tempdir();
        plan(dir.path(), &["--config", &seed_config(), "--out", "seed.csv", "-q"]).expect_code(0);
        fs::read(dir.path().join("seed.csv")).unwrap()
    })
}

// ------------------------------------------------------------------------------------------------
// 1. Solver faults: a named status, exit 1, a message, no CSV, the old --out untouched
// ------------------------------------------------------------------------------------------------

/// Runs the seed (plus `extra`) into a directory where `out.csv` already holds the sentinel and
/// expects a non-converged run: exit 1, the summary written with `status`, no CSV.
fn expect_failed_solve(extra: &[&str], env: &[(&str, &str)], status: Option<&str>) -> (Run, serde_json::Value) {
    let dir = tempdir();
    let out = dir.path().join("out.csv");
    fs::write(&out, SENTINEL).unwrap();
    let seed = seed_config();
    let mut args = vec!["--config", seed.as_str(), "--out", "out.csv", "--summary", "sum.json"];
    args.extend_from_slice(extra);
    let run = plan_env(dir.path(), &args, env);
    run.expect_code(1).expect_no_panic();
    assert_eq!(run.signal, None);
    assert_eq!(fs::read(&out).unwrap(), SENTINEL, "the existing --out was modified{run:?}");
    assert_eq!(temp_files(dir.path()), Vec::<String>::new(), "temporary files left{run:?}");
    let summary = read_json(&dir.path().join("sum.json"));
    let got = summary["status"].as_str().expect("status is a string").to_string();
    if let Some(want) = status {
        assert_eq!(got, want, "summary status{run:?}");
    }
    assert!(KNOWN_STATUSES.contains(&got.as_str()) && got != "optimal", "status `{got}` is not a known failure status");
    assert_eq!(summary["converged"], false);
    assert_eq!(summary["trajectory_written"], false);
    assert!(summary["ipopt_return_code"].as_i64().is_some());
    // The stderr message names the status and says nothing was written to out.csv.
    run.expect_stderr_contains("plan: error: the solver did not converge")
        .expect_stderr_contains(&got)
        .expect_stderr_contains("nothing was written to out.csv");
    (run, summary)
}

#[test]
fn max_iter_reached_is_max_iterations_exit_1_nothing_written() {
    let _machine = machine_shared();
    let (_, summary) = expect_failed_solve(&["--set", "solver.max_iter=2"], &[], Some("max_iterations"));
    assert_eq!(summary["ipopt_return_code"], -1);
    assert_eq!(summary["iterations"], 2);
}

/// In a release build `PLAN_FAULT` must do nothing: the seed converges to its usual CSV.
fn check_fault_is_inert_in_release(fault: &str) {
    let dir = tempdir();
    let run = plan_env(dir.path(), &["--config", &seed_config(), "--out", "out.csv", "-q"], &[("PLAN_FAULT", fault)]);
    run.expect_code(0);
    assert_eq!(fs::read(dir.path().join("out.csv")).unwrap(), seed_csv(), "PLAN_FAULT={fault} changed a release build");
    note!("release build: PLAN_FAULT={fault} is compiled out (checked: no effect)");
}

/// The debug-only hooks (`PLAN_FAULT`, `PLAN_TRACE_SOLVES`) exist in debug builds and are
/// compiled out of release builds: .ci/run runs this with `--release` too.
#[test]
fn debug_hooks_are_compiled_out_of_release_builds() {
    let _machine = machine_shared();
    let dir = tempdir();
    let trace = dir.path().join("trace");
    let args = ["--config", &seed_config(), "--out", "out.csv", "-q"];
    let run = plan_env(dir.path(), &args, &[("PLAN_TRACE_SOLVES", trace.to_str().unwrap())]);
    run.expect_code(0);
    if FAULTS_COMPILED_IN {
        assert_eq!(fs::read_to_string(&trace).unwrap().lines().count(), 1, "debug build: one solve traced{run:?}");
        note!("debug build: PLAN_TRACE_SOLVES traced the solve");
        return;
    }
    assert!(!trace.exists(), "release build wrote the PLAN_TRACE_SOLVES file{run:?}");
    for fault in ["nan-objective", "nan-after-3", "inf-gradient", "panic-gradient", "panic-hessian"] {
        check_fault_is_inert_in_release(fault);
    }
    note!("release build: PLAN_TRACE_SOLVES and every PLAN_FAULT are compiled out (checked: no effect)");
}

#[test]
fn nan_objective_is_invalid_number_detected() {
    let _machine = machine_shared();
    if !FAULTS_COMPILED_IN {
        return check_fault_is_inert_in_release("nan-objective");
    }
    let (_, summary) = expect_failed_solve(&[], &[("PLAN_FAULT", "nan-objective")], Some("invalid_number_detected"));
    assert_eq!(summary["ipopt_return_code"], -13);
}

#[test]
fn inf_gradient_is_invalid_number_detected() {
    let _machine = machine_shared();
    if !FAULTS_COMPILED_IN {
        return check_fault_is_inert_in_release("inf-gradient");
    }
    let (_, summary) = expect_failed_solve(&[], &[("PLAN_FAULT", "inf-gradient")], Some("invalid_number_detected"));
    assert_eq!(summary["ipopt_return_code"], -13);
}

#[test]
fn nan_after_3_gives_a_named_non_optimal_status() {
    let _machine = machine_shared();
    if !FAULTS_COMPILED_IN {
        return check_fault_is_inert_in_release("nan-after-3");
    }
    let (_, summary) = expect_failed_solve(&[], &[("PLAN_FAULT", "nan-after-3")], None);
    note!(
        "PLAN_FAULT=nan-after-3: status {} (Ipopt code {}), {} iterations",
        summary["status"],
        summary["ipopt_return_code"],
        summary["iterations"]
    );
    assert_ne!(summary["status"], "unknown");
}

fn expect_caught_panic(fault: &str, callback: &str) {
    let dir = tempdir();
    let out = dir.path().join("out.csv");
    fs::write(&out, SENTINEL).unwrap();
    // RUST_BACKTRACE=1 would make an uncaught panic print a backtrace: make sure none appears.
    let run = plan_env(
        dir.path(),
        &["--config", &seed_config(), "--out", "out.csv", "--summary", "sum.json"],
        &[("PLAN_FAULT", fault), ("RUST_BACKTRACE", "1")],
    );
    assert_eq!(run.signal, None, "the process was killed by a signal (abort?){run:?}");
    run.expect_code(1)
        .expect_no_panic()
        .expect_stderr_contains("panicked")
        .expect_stderr_contains(&format!("the {callback} callback"));
    assert_eq!(run.stderr.matches("plan: error:").count(), 1, "exactly one error line{run:?}");
    assert_eq!(fs::read(&out).unwrap(), SENTINEL, "the existing --out was modified{run:?}");
    assert!(!dir.path().join("sum.json").exists(), "a summary was written after a caught panic{run:?}");
    assert_eq!(entries(dir.path()), BTreeSet::from(["out.csv".to_string()]), "files left{run:?}");
}

#[test]
fn panic_in_gradient_is_caught_exit_1_without_backtrace() {
    let _machine = machine_shared();
    if !FAULTS_COMPILED_IN {
        return check_fault_is_inert_in_release("panic-gradient");
    }
    expect_caught_panic("panic-gradient", "gradient");
}

#[test]
fn panic_in_hessian_is_caught_exit_1_without_backtrace() {
    let _machine = machine_shared();
    if !FAULTS_COMPILED_IN {
        return check_fault_is_inert_in_release("panic-hessian");
    }
    expect_caught_panic("panic-hessian", "Hessian");
}

#[test]
fn max_seconds_on_a_long_problem_is_max_cpu_time() {
    let _machine = machine_shared();
    let mut extra = LONG.to_vec();
    extra.extend_from_slice(&["--max-seconds", "0.05"]);
    let (run, summary) = expect_failed_solve(&extra, &[], Some("max_cpu_time"));
    assert_eq!(summary["ipopt_return_code"], -4);
    assert_eq!(summary["steps"], 20000);
    note!("--max-seconds 0.05 on N = 20000: stopped after {:.2} s wall", run.elapsed.as_secs_f64());
}

// ------------------------------------------------------------------------------------------------
// 2. Goals out of reach
// ------------------------------------------------------------------------------------------------

const WEAK: [&str; 2] = ["--set", "limits.max_accel=0.05"];

#[test]
fn unreachable_goal_converges_with_a_warning_and_goal_reached_false() {
    let _machine = machine_shared();
    let dir = tempdir();
    let mut args = vec!["--config".to_string(), seed_config()];
    args.extend(WEAK.iter().map(|s| s.to_string()));
    args.extend(["--out", "out.csv", "--summary", "sum.json"].map(String::from));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let run = plan(dir.path(), &args);
    run.expect_code(0).expect_no_panic();
    let summary = read_json(&dir.path().join("sum.json"));
    assert_eq!(summary["status"], "optimal");
    assert_eq!(summary["goal_reached"], false);
    assert_eq!(summary["goal_tolerance"], 0.05);
    let error = summary["terminal_position_error"].as_f64().unwrap();
    assert!(error > 1.0, "with |a| <= 0.05 the goal 12.8 m away cannot be reached, error {error}");
    // The warning on stderr names the achieved error (4 decimals) and the tolerance.
    let shown = format!("missed by {error:.6} m");
    run.expect_stderr_contains("plan: warning: the goal was missed")
        .expect_stderr_contains(&shown)
        .expect_stderr_contains("goal.tolerance = 0.05 m");
    let warnings = summary["warnings"].as_array().unwrap();
    assert!(warnings.iter().any(|w| w.as_str().unwrap().contains(&shown)), "summary warnings: {warnings:?}");
    assert!(dir.path().join("out.csv").exists(), "a converged run writes its CSV");
    // --quiet drops the warning.
    let mut quiet = args.clone();
    quiet.push("-q");
    let q = plan(dir.path(), &quiet);
    q.expect_code(0);
    assert_eq!(q.stderr, "", "--quiet prints nothing on success{q:?}");
}

#[test]
fn require_goal_exits_4_when_out_of_reach() {
    let _machine = machine_shared();
    let dir = tempdir();
    let seed = seed_config();
    let mut args = vec!["--config", seed.as_str()];
    args.extend_from_slice(&WEAK);
    args.extend_from_slice(&["--out", "out.csv", "--summary", "sum.json", "--require-goal"]);
    let run = plan(dir.path(), &args);
    run.expect_code(4).expect_no_panic().expect_stderr_contains("plan: error: --require-goal: the goal was missed by");
    let summary = read_json(&dir.path().join("sum.json"));
    assert_eq!(summary["status"], "optimal");
    assert_eq!(summary["goal_reached"], false);
    // Exit 4 is "converged, requirement not met": what the summary says about the CSV must match.
    assert_eq!(summary["trajectory_written"].as_bool().unwrap(), dir.path().join("out.csv").exists());
}

#[test]
fn goal_tolerance_is_respected_at_its_boundary() {
    let _machine = machine_shared();
    let dir = tempdir();
    let seed = seed_config();
    // The terminal velocity is missed too with |a| <= 0.05; lift its tolerance so the position
    // boundary alone decides goal_reached.
    let base = [
        "--config",
        seed.as_str(),
        "--out",
        "out.csv",
        "--summary",
        "sum.json",
        "-q",
        "--set",
        "goal.velocity_tolerance=100",
    ];
    let mut args = base.to_vec();
    args.extend_from_slice(&WEAK);
    plan(dir.path(), &args).expect_code(0);
    let sum = dir.path().join("sum.json");
    let error = raw_json_number(&sum, "terminal_position_error");
    // goal_reached is error <= tolerance: exactly the error reaches it, the next float below
    // does not, a bit above does.
    let below = f64::from_bits(error.to_bits() - 1);
    for (tolerance, reached) in [(error, true), (below, false), (error * 1.01, true), (error * 0.99, false)] {
        let set = format!("goal.tolerance={tolerance:?}");
        let mut args = base.to_vec();
        args.extend_from_slice(&WEAK);
        args.extend_from_slice(&["--set", &set, "--require-goal"]);
        let run = plan(dir.path(), &args);
        run.expect_code(if reached { 0 } else { 4 });
        let summary = read_json(&sum);
        assert_eq!(raw_json_number(&sum, "goal_tolerance"), tolerance, "{set}");
        assert_eq!(summary["goal_reached"], reached, "{set}: error {error:?}{run:?}");
        assert_eq!(raw_json_number(&sum, "terminal_position_error"), error, "tolerance changed the solve");
    }
    // The seed itself reaches the default tolerance 0.05 m.
    plan(dir.path(), &["--config", &seed, "--out", "s.csv", "--require-goal", "-q"]).expect_code(0);
}

// ------------------------------------------------------------------------------------------------
// 3. Interruption: SIGINT → 130, SIGTERM → 143, quickly, nothing written, no temp files
// ------------------------------------------------------------------------------------------------

/// Starts the long problem, waits until it is solving, sends `signal` and checks the outcome.
/// Returns the latency from the signal to the process's exit.
fn interrupt_long_solve(signal: i32, expected_code: i32, name: &str) -> Duration {
    let dir = tempdir();
    let out = dir.path().join("out.csv");
    fs::write(&out, SENTINEL).unwrap();
    let seed = seed_config();
    let mut args = vec!["--config", seed.as_str()];
    args.extend_from_slice(&LONG);
    args.extend_from_slice(&["--out", "out.csv", "--summary", "sum.json"]);
    let started = Instant::now();
    let run_of = invocation(dir.path(), &args);
    let child = run_of.spawn();

    // The temporary files are created after validation and before solving.
    let deadline = started + Duration::from_secs(60);
    loop {
        if temp_files(dir.path()).iter().any(|n| n.starts_with(".out.csv.")) {
            break;
        }
        assert!(Instant::now() < deadline, "no temporary file appeared within 60 s");
        thread::sleep(Duration::from_millis(5));
    }
    let temp_seen = started.elapsed();
    // Let the solve get under way, so the latency measured is that of stopping a solve (a
    // signal right at start-up is covered by signal_right_after_temp_files_is_still_handled_and_cleans_up).
    thread::sleep(Duration::from_millis(300));
    let sent = Instant::now();
    send_signal(&child, signal);
    let run = run_of.wait(child, started);
    let latency = sent.elapsed();
    note!(
        "{name}: temp file after {:.3} s, signal at {:.3} s, exit after {:.3} s (latency)",
        temp_seen.as_secs_f64(),
        (sent - started).as_secs_f64(),
        latency.as_secs_f64()
    );
    assert_eq!(run.signal, None, "killed by the signal instead of handling it{run:?}");
    run.expect_code(expected_code)
        .expect_no_panic()
        .expect_stderr_contains(&format!("interrupted by {name}"))
        .expect_stderr_contains("nothing was written");
    assert_eq!(fs::read(&out).unwrap(), SENTINEL, "--out changed{run:?}");
    assert_eq!(temp_files(dir.path()), Vec::<String>::new(), "temporary files left{run:?}");
    assert!(!dir.path().join("sum.json").exists(), "the summary was created{run:?}");
    assert_eq!(entries(dir.path()), BTreeSet::from(["out.csv".to_string()]));
    // Exit 130/143 already says the signal, not the end of the solve, ended the run (a run
    // that ignored it would finish and exit 0). How fast it stops is a measurement (the note
    // above; BENCHMARKS.md (xiii), bench/signal_latency.py: the signal thread ends the process
    // without waiting for Ipopt), not a check, which would fail with the machine's load; the
    // bound here only catches a stop that hangs.
    assert!(latency < Duration::from_secs(60), "{name}: the run went on for {latency:?} after the signal{run:?}");
    latency
}

#[test]
fn sigint_stops_a_long_solve_quickly_exit_130_nothing_written() {
    let _machine = machine_exclusive();
    let latency = interrupt_long_solve(signal_hook::consts::SIGINT, 130, "SIGINT");
    note!("SIGINT latency {:.3} s", latency.as_secs_f64());
}

#[test]
fn sigterm_stops_a_long_solve_quickly_exit_143_nothing_written() {
    let _machine = machine_exclusive();
    let latency = interrupt_long_solve(signal_hook::consts::SIGTERM, 143, "SIGTERM");
    note!("SIGTERM latency {:.3} s", latency.as_secs_f64());
}

/// Of the 150 early signals, at least this many must really interrupt (exit 130) rather than
/// arrive after the run ended. Measured: 150 of 150 in a debug build on the 2-core CI machine
/// (a debug solve of the seed takes ~0.1 s, far longer than the signal's way); half leaves room.
const MIN_EARLY_INTERRUPTS: usize = 75;

/// A signal that arrives as soon as the temporary files exist (the earliest moment a watcher
/// can tell the run is under way) must still be handled: exit 130, no temporary file left.
#[test]
fn signal_right_after_temp_files_is_still_handled_and_cleans_up() {
    let _machine = machine_shared();
    let seed = seed_config();
    let args = ["--config", seed.as_str(), "--out", "out.csv", "--summary", "sum.json", "-q"];
    let mut failures = Vec::new();
    let mut interrupted = 0;
    let attempts = 150;
    for attempt in 0..attempts {
        let dir = tempdir();
        fs::write(dir.path().join("out.csv"), SENTINEL).unwrap();
        let started = Instant::now();
        let run_of = invocation(dir.path(), &args);
        let mut child = run_of.spawn();
        // Busy-poll: react within microseconds of the temporary file appearing.
        loop {
            let seen = fs::read_dir(dir.path())
                .unwrap()
                .filter_map(|e| e.ok())
                .any(|e| e.file_name().to_string_lossy().starts_with(".out.csv."));
            if seen || child.try_wait().unwrap().is_some() {
                break;
            }
        }
        if child.try_wait().unwrap().is_none() {
            send_signal(&child, signal_hook::consts::SIGINT);
        }
        let run = run_of.wait(child, started);
        let left = temp_files(dir.path());
        // Exit 0 is fine too (the solve ended before the signal was looked at).
        let handled = matches!(run.code, Some(130) | Some(0));
        if !handled || !left.is_empty() {
            failures.push(format!("attempt {attempt}: exit {:?}, signal {:?}, left {left:?}", run.code, run.signal));
        }
        if run.code == Some(130) {
            interrupted += 1;
            assert_eq!(fs::read(dir.path().join("out.csv")).unwrap(), SENTINEL);
        }
    }
    note!("early SIGINT: {interrupted} of {attempts} runs exited 130, the rest finished first (exit 0)");
    assert!(
        failures.is_empty(),
        "{} of {attempts} early signals were not handled:\n{}",
        failures.len(),
        failures.join("\n")
    );
    // Exit 0 is allowed per attempt, but a loop of nothing but 0s would test nothing.
    assert!(
        interrupted >= MIN_EARLY_INTERRUPTS,
        "only {interrupted} of {attempts} early signals arrived before the run ended (need {MIN_EARLY_INTERRUPTS})"
    );
}

/// When, in a long run, a test sends its signal.
#[derive(Debug, Clone, Copy)]
enum Moment {
    /// As soon as the temporary output files exist: inputs checked, before the first solve.
    BeforeTheSolve,
    /// As soon as Ipopt's solve of the N = 20000 problem has begun (PLAN_TRACE_SOLVES): its
    /// first factorization, seconds in a debug build, with no iteration callback meanwhile.
    FirstFactorization,
    /// Once Ipopt has printed iteration 2 (`--verbose`): between iterations or inside one.
    MidIterations,
}

/// Live processes of the binary under test whose working directory is `dir` (the run and any
/// worker it started, which inherit it).
fn plan_processes_in(dir: &Path) -> Vec<String> {
    let binary = fs::canonicalize(plan_binary()).unwrap();
    let mut found = Vec::new();
    for entry in fs::read_dir("/proc").unwrap().flatten() {
        let exe = fs::read_link(entry.path().join("exe")).ok();
        let cwd = fs::read_link(entry.path().join("cwd")).ok();
        let zombie = fs::read_to_string(entry.path().join("stat")).is_ok_and(|s| s.contains(") Z "));
        if exe.as_deref() == Some(&binary) && cwd.as_deref() == Some(dir) && !zombie {
            found.push(entry.file_name().to_string_lossy().into_owned());
        }
    }
    found
}

/// Waits (at most 30 s: a hang bound, not a timing) until no process of the run in `dir` is left.
fn assert_no_process_left(dir: &Path, what: &str) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while !plan_processes_in(dir).is_empty() {
        assert!(Instant::now() < deadline, "{what}: processes left: {:?}", plan_processes_in(dir));
        thread::sleep(Duration::from_millis(20));
    }
}

/// Runs the N = 20000 problem (with `extra` arguments) in a fresh directory holding an old
/// out.csv and s.json, sends `signal` at `moment`, and checks that the run ended with 128 + the
/// signal's number, said so, left both files byte for byte and nothing else, and no process.
fn signal_a_long_run_at(moment: Moment, signal: i32, extra: &[&str]) {
    use std::io::{BufRead, BufReader};
    let name = if signal == libc::SIGINT { "SIGINT" } else { "SIGTERM" };
    let what = format!("{name} at {moment:?} {extra:?}");
    let dir = tempdir();
    let (out, sum, trace) = (dir.path().join("out.csv"), dir.path().join("s.json"), dir.path().join("trace"));
    fs::write(&out, SENTINEL).unwrap();
    fs::write(&sum, SENTINEL).unwrap();
    let seed = seed_config();
    let mut args = vec!["--config", seed.as_str()];
    args.extend_from_slice(&LONG);
    args.extend_from_slice(&["--out", "out.csv", "--summary", "s.json", "-v"]);
    args.extend_from_slice(extra);
    let trace_env = trace.to_string_lossy().into_owned();
    let run_of = invocation(dir.path(), &args).envs(&[("PLAN_TRACE_SOLVES", &trace_env)]);
    let started = Instant::now();
    let mut child = run_of.spawn();
    // Ipopt's iteration lines, as they come (the whole of stderr is kept for the checks).
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let lines = thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(stderr).lines() {
            let line = line.unwrap_or_default();
            if line.trim_start().starts_with("2 ") {
                let _ = tx.send(());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    let deadline = started + RUN_TIMEOUT;
    let reached = |ready: &dyn Fn() -> bool| loop {
        if ready() {
            break true;
        }
        if Instant::now() > deadline {
            break false;
        }
        thread::sleep(Duration::from_millis(2));
    };
    let ok = match moment {
        Moment::BeforeTheSolve => reached(&|| temp_files(dir.path()).iter().any(|n| n.starts_with(".out.csv."))),
        Moment::FirstFactorization => reached(&|| fs::read_to_string(&trace).is_ok_and(|t| !t.is_empty())),
        Moment::MidIterations => rx.recv_timeout(RUN_TIMEOUT).is_ok(),
    };
    if ok {
        send_signal(&child, signal);
    } else {
        let _ = child.kill();
    }
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("{what}: the run went on for {RUN_TIMEOUT:?}");
        }
        thread::sleep(Duration::from_millis(2));
    };
    assert!(ok, "{what}: the moment never came");
    assert_no_process_left(dir.path(), &what);
    let stderr = lines.join().unwrap();
    let expected = 128 + signal;
    assert_eq!(status.code(), Some(expected), "{what}: {status:?}\n{stderr}");
    assert!(stderr.contains(&format!("interrupted by {name}; nothing was written")), "{what}\n{stderr}");
    assert!(!stderr.contains("panicked"), "{what}\n{stderr}");
    assert_eq!(fs::read(&out).unwrap(), SENTINEL, "{what}: --out changed");
    assert_eq!(fs::read(&sum).unwrap(), SENTINEL, "{what}: --summary changed");
    let mut left = entries(dir.path());
    left.remove("trace");
    assert_eq!(left, BTreeSet::from(["out.csv".to_string(), "s.json".to_string()]), "{what}");
}

/// SIGINT and SIGTERM end the N = 20000 run at every moment of it: before the solve, inside
/// Ipopt's first factorization (where no callback runs for seconds), between iterations. How fast
/// is measured (BENCHMARKS.md, bench/signal_latency.py), not asserted.
#[test]
fn a_signal_at_any_moment_of_a_long_run_ends_it_with_nothing_written() {
    let _machine = machine_shared();
    for (moment, signal) in [
        (Moment::BeforeTheSolve, libc::SIGTERM),
        (Moment::FirstFactorization, libc::SIGINT),
        (Moment::FirstFactorization, libc::SIGTERM),
        (Moment::MidIterations, libc::SIGINT),
    ] {
        signal_a_long_run_at(moment, signal, &[]);
    }
}

/// The same with `--jobs 2` and a multi-start: the workers, each in its first factorization of
/// its start, end with the run.
#[test]
fn a_signal_to_a_jobs_run_in_its_workers_first_factorization_ends_them_all() {
    let _machine = machine_shared();
    let multi = ["--set", "initial_guess.strategy=\"multi-start\"", "--jobs", "2"];
    signal_a_long_run_at(Moment::FirstFactorization, libc::SIGINT, &multi);
}

/// A signal while the outputs are being renamed into place (one renamed, the others not yet:
/// `PLAN_PAUSE=mid-publish`) waits for the renames: every output is the new one, whole, the run
/// ends as it would have (exit 0), and no temporary file is left.
#[test]
fn a_signal_while_publishing_leaves_every_output_published_whole() {
    use std::io::{BufRead, BufReader};
    if !FAULTS_COMPILED_IN {
        note!("skipped: PLAN_PAUSE is compiled into debug builds only");
        return;
    }
    let _machine = machine_shared();
    for signal in [libc::SIGINT, libc::SIGTERM] {
        let dir = tempdir();
        for name in ["out.csv", "s.json", "p.svg"] {
            fs::write(dir.path().join(name), SENTINEL).unwrap();
        }
        let seed = seed_config();
        let args = ["--config", seed.as_str(), "--out", "out.csv", "--summary", "s.json", "--plot", "p.svg", "-q"];
        let run_of = invocation(dir.path(), &args).envs(&[("PLAN_PAUSE", "mid-publish")]);
        let mut child = run_of.spawn();
        let stderr = child.stderr.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let lines = thread::spawn(move || {
            let mut all = String::new();
            for line in BufReader::new(stderr).lines() {
                let line = line.unwrap_or_default();
                if line.contains("paused at PLAN_PAUSE=mid-publish") {
                    let _ = tx.send(());
                }
                all.push_str(&line);
                all.push('\n');
            }
            all
        });
        let paused = rx.recv_timeout(RUN_TIMEOUT).is_ok();
        // One output renamed already: the mixture a signal must never leave behind.
        let renamed = ["out.csv", "s.json", "p.svg"]
            .iter()
            .filter(|n| fs::read(dir.path().join(n)).is_ok_and(|b| b != SENTINEL))
            .count();
        if paused {
            send_signal(&child, signal);
        } else {
            let _ = child.kill();
        }
        let status = child.wait().unwrap();
        let stderr = lines.join().unwrap();
        assert!(paused, "the run never reached PLAN_PAUSE=mid-publish\n{stderr}");
        assert_eq!(renamed, 1, "at the pause exactly one output is renamed\n{stderr}");
        assert_eq!(status.code(), Some(0), "signal {signal} while publishing: {status:?}\n{stderr}");
        assert!(!stderr.contains("interrupted"), "{stderr}");
        assert_eq!(fs::read(dir.path().join("out.csv")).unwrap(), seed_csv(), "the trajectory is not the new one");
        assert_eq!(read_json(&dir.path().join("s.json"))["status"], "optimal");
        assert!(fs::read_to_string(dir.path().join("p.svg")).unwrap().contains("<svg"), "the plot is not the new one");
        assert_eq!(temp_files(dir.path()), Vec::<String>::new(), "temporary files left");
        assert_no_process_left(dir.path(), "mid-publish");
    }
}

// ------------------------------------------------------------------------------------------------
// 4. Environment: ipopt.opt, locale, read-only directory, full disks
// ------------------------------------------------------------------------------------------------

#[test]
fn ipopt_opt_in_working_directory_has_no_effect() {
    let _machine = machine_shared();
    let dir = tempdir();
    fs::write(dir.path().join("ipopt.opt"), "max_iter 1\nprint_level 12\n").unwrap();
    let run = plan(dir.path(), &["--config", &seed_config(), "--out", "out.csv", "--summary", "sum.json", "-q"]);
    run.expect_code(0);
    assert_eq!(run.stderr, "", "Ipopt printed something (print_level 12 from ipopt.opt?){run:?}");
    assert_eq!(fs::read(dir.path().join("out.csv")).unwrap(), seed_csv(), "ipopt.opt changed the CSV");
    let summary = read_json(&dir.path().join("sum.json"));
    assert_eq!(summary["status"], "optimal");
    assert!(summary["iterations"].as_u64().unwrap() > 1, "max_iter 1 from ipopt.opt was applied");
    assert_eq!(entries(dir.path()), BTreeSet::from(["ipopt.opt", "out.csv", "sum.json"].map(String::from)));
}

/// A German locale (decimal comma) that C code calling `setlocale(LC_ALL, "")` would really get:
/// the installed `de_DE.UTF-8` if `locale -a` lists it, otherwise one compiled with `localedef`
/// into a temporary directory (`LOCPATH`). Checked by asking `locale` for its decimal point.
/// `None` (the tests print "skipped") when neither is possible.
fn german_locale() -> Option<&'static [(&'static str, String)]> {
    /// The temporary LOCPATH directory (kept alive) and the variables that select it.
    type Found = Option<(Option<TempDir>, Vec<(&'static str, String)>)>;
    static LOCALE: std::sync::OnceLock<Found> = std::sync::OnceLock::new();
    let found = LOCALE.get_or_init(|| {
        let decimal_comma = |env: &[(&str, String)]| {
            let mut cmd = Command::new("locale");
            cmd.args(["-k", "decimal_point"]).env("LC_ALL", "de_DE.UTF-8");
            for (k, v) in env {
                cmd.env(k, v);
            }
            cmd.output().is_ok_and(|o| String::from_utf8_lossy(&o.stdout).contains("decimal_point=\",\""))
        };
        if decimal_comma(&[]) {
            return Some((None, Vec::new()));
        }
        let dir = tempdir();
        let target = dir.path().join("de_DE.UTF-8");
        let built = Command::new("localedef")
            .args(["-i", "de_DE", "-f", "UTF-8"])
            .arg(&target)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        let env = vec![("LOCPATH", dir.path().to_str().unwrap().to_string())];
        (built && decimal_comma(&env)).then_some((Some(dir), env))
    });
    found.as_ref().map(|(_, env)| env.as_slice())
}

#[test]
fn german_locale_gives_identical_csv_and_json() {
    let _machine = machine_shared();
    let Some(locale) = german_locale() else {
        note!(
            "skipped: german_locale_gives_identical_csv_and_json (de_DE.UTF-8 is not installed and localedef cannot build it)"
        );
        return;
    };
    note!(
        "de_DE.UTF-8 with a decimal comma: {}",
        if locale.is_empty() { "installed" } else { "built with localedef (LOCPATH)" }
    );
    let dir = tempdir();
    let seed = seed_config();
    let args = ["--config", seed.as_str(), "--out", "c.csv", "--summary", "c.json", "-q"];
    plan(dir.path(), &args).expect_code(0);
    let reference_csv = fs::read(dir.path().join("c.csv")).unwrap();
    let reference_json = without_times(read_json(&dir.path().join("c.json")));
    for vars in [
        vec![("LC_ALL", "de_DE.UTF-8")],
        vec![("LC_NUMERIC", "de_DE.UTF-8")],
        vec![("LANG", "de_DE.UTF-8"), ("LC_NUMERIC", "de_DE.UTF-8")],
    ] {
        let mut env: Vec<(&str, &str)> = locale.iter().map(|(k, v)| (*k, v.as_str())).collect();
        env.extend(vars);
        let args = ["--config", seed.as_str(), "--out", "l.csv", "--summary", "l.json", "-q"];
        let run = plan_env(dir.path(), &args, &env);
        run.expect_code(0);
        let csv = fs::read(dir.path().join("l.csv")).unwrap();
        assert_eq!(csv, reference_csv, "CSV differs under {env:?}");
        let text = String::from_utf8(csv).unwrap();
        for line in text.lines().skip(1) {
            assert_eq!(line.split(',').count(), 8, "a decimal comma split a field under {env:?}: {line}");
        }
        let json_text = fs::read_to_string(dir.path().join("l.json")).unwrap();
        assert!(json_text.contains("\"cost\": 12.") && !json_text.contains("12,3"), "JSON numbers under {env:?}");
        assert_eq!(without_times(json(json_text.as_bytes())), reference_json, "JSON differs under {env:?}");
    }
}

#[test]
fn german_locale_verbose_log_keeps_stdout_csv_identical() {
    let _machine = machine_shared();
    let Some(locale) = german_locale() else {
        note!(
            "skipped: german_locale_verbose_log_keeps_stdout_csv_identical (no de_DE.UTF-8 locale, see german_locale)"
        );
        return;
    };
    let dir = tempdir();
    let seed = seed_config();
    let plain = plan(dir.path(), &["--config", &seed, "-q"]);
    plain.expect_code(0);
    let mut env: Vec<(&str, &str)> = locale.iter().map(|(k, v)| (*k, v.as_str())).collect();
    env.push(("LC_ALL", "de_DE.UTF-8"));
    let verbose = plan_env(dir.path(), &["--config", &seed, "--verbose"], &env);
    verbose.expect_code(0);
    assert_eq!(verbose.stdout, plain.stdout, "the CSV on stdout changed with --verbose under LC_ALL=de_DE");
    assert_eq!(plain.stdout, seed_csv());
}

/// A directory whose mode is r-x for everyone, inside a world-traversable parent, with a file
/// `out.csv` holding the sentinel; restores write permission on drop so the tempdir can go.
struct ReadOnlyDir {
    base: TempDir,
}

impl ReadOnlyDir {
    /// In a directory `other` can reach when given (the config is a copy inside it).
    fn new(other: Option<&OtherUser>) -> ReadOnlyDir {
        let base = other.map_or_else(tempdir, |o| o.tempdir(0o755));
        fs::set_permissions(base.path(), fs::Permissions::from_mode(0o755)).unwrap();
        let ro = base.path().join("ro");
        fs::create_dir(&ro).unwrap();
        fs::write(ro.join("out.csv"), SENTINEL).unwrap();
        fs::set_permissions(ro.join("out.csv"), fs::Permissions::from_mode(0o644)).unwrap();
        fs::set_permissions(&ro, fs::Permissions::from_mode(0o555)).unwrap();
        let cfg = base.path().join("seed.toml");
        fs::write(&cfg, seed_text()).unwrap();
        fs::set_permissions(&cfg, fs::Permissions::from_mode(0o644)).unwrap();
        ReadOnlyDir { base }
    }
    fn ro(&self) -> PathBuf {
        self.base.path().join("ro")
    }
    fn config(&self) -> String {
        self.base.path().join("seed.toml").to_str().unwrap().to_string()
    }
    /// Whether this process can create files in `ro` anyway (root ignores the mode).
    fn writable_by_us(&self) -> bool {
        let probe = self.ro().join("probe");
        let ok = fs::write(&probe, b"").is_ok();
        let _ = fs::remove_file(&probe);
        ok
    }
    fn check_untouched(&self, run: &Run) {
        assert_eq!(fs::read(self.ro().join("out.csv")).unwrap(), SENTINEL, "out.csv changed{run:?}");
        assert_eq!(entries(&self.ro()), BTreeSet::from(["out.csv".to_string()]), "files created{run:?}");
    }
}

impl Drop for ReadOnlyDir {
    fn drop(&mut self) {
        let _ = fs::set_permissions(self.ro(), fs::Permissions::from_mode(0o755));
    }
}

/// The file `PLAN_TRACE_SOLVES` appends a line to per Ipopt solve started (debug builds): created
/// world-writable so a run as `nobody` can append too.
fn solve_trace(dir: &Path) -> PathBuf {
    let trace = dir.join("solves.trace");
    fs::write(&trace, b"").unwrap();
    fs::set_permissions(&trace, fs::Permissions::from_mode(0o666)).unwrap();
    trace
}

/// Ipopt solves a run started, from its `PLAN_TRACE_SOLVES` file (emptied for the next run).
fn solves_started(trace: &Path) -> usize {
    let lines = fs::read_to_string(trace).unwrap().lines().count();
    fs::write(trace, b"").unwrap();
    lines
}

fn check_read_only_refusal(run: &Run, ro: &ReadOnlyDir, trace: &Path) {
    run.expect_code(2)
        .expect_no_panic()
        .expect_stderr_contains("Permission denied")
        .expect_stderr_contains("ro/out.csv");
    if FAULTS_COMPILED_IN {
        assert_eq!(solves_started(trace), 0, "refused only after solving{run:?}");
    }
    ro.check_untouched(run);
}

/// Runs `plan ARGS` in `dir`, as `nobody` via setpriv when `other` is given.
fn run_maybe_as_nobody(dir: &Path, args: &[&str], trace: &Path, other: Option<&OtherUser>) -> Run {
    let env = [("PLAN_TRACE_SOLVES", trace.to_str().unwrap())];
    match other {
        None => plan_env(dir, args, &env),
        Some(other) => other.invocation(args).dir(dir).timeout(RUN_TIMEOUT).envs(&env).run(),
    }
}

/// As root (who ignores the mode) the run drops to `nobody`, on a copy of the binary and the
/// config it can reach ([`OtherUser`]: the checkout may be in a 0700 directory).
#[test]
fn read_only_output_directory_exits_2_before_solving() {
    let _machine = machine_shared();
    // As root, chmod 555 does not stop our writes: drop to nobody with setpriv so that the
    // permission check is real.
    let other = if running_as_root() {
        match OtherUser::new() {
            Ok(other) => Some(other),
            Err(reason) => {
                note!("skipped: read_only_output_directory (running as root and {reason})");
                return;
            }
        }
    } else {
        None
    };
    let ro = ReadOnlyDir::new(other.as_ref());
    if ro.writable_by_us() && other.is_none() {
        note!("skipped: read_only_output_directory (a mode-555 directory is writable here though not root)");
        return;
    }
    if other.is_some() {
        note!("read-only directory checked as nobody via setpriv");
    }
    let out = ro.ro().join("out.csv").to_str().unwrap().to_string();
    let summary = ro.ro().join("sum.json").to_str().unwrap().to_string();
    let args = ["--config", &ro.config(), "--out", &out, "--summary", &summary];
    let trace = solve_trace(ro.base.path());
    let run = run_maybe_as_nobody(ro.base.path(), &args, &trace, other.as_ref());
    run.expect_stderr_lacks(&ro.config());
    check_read_only_refusal(&run, &ro, &trace);
    // The positive control: the same run with a writable output solves, and the trace shows it
    // (so an empty trace above means "refused before solving", not "trace not written").
    let writable = ro.base.path().join("w");
    fs::create_dir(&writable).unwrap();
    fs::set_permissions(&writable, fs::Permissions::from_mode(0o777)).unwrap();
    let out_ok = writable.join("out.csv").to_str().unwrap().to_string();
    let run = run_maybe_as_nobody(
        ro.base.path(),
        &["--config", &ro.config(), "--out", &out_ok, "-q"],
        &trace,
        other.as_ref(),
    );
    run.expect_code(0);
    if FAULTS_COMPILED_IN {
        assert_eq!(solves_started(&trace), 1, "a successful run left no solve in the trace{run:?}");
    }
}

#[test]
fn out_dev_full_is_a_clear_error_not_a_panic() {
    let _machine = machine_shared();
    let full = Path::new("/dev/full");
    if !full.exists() {
        note!("skipped: out_dev_full_is_a_clear_error_not_a_panic (/dev/full does not exist)");
        return;
    }
    let dir = tempdir();
    let run = plan(dir.path(), &["--config", &seed_config(), "--out", "/dev/full", "--summary", "sum.json", "-q"]);
    assert_eq!(run.signal, None);
    run.expect_code(2)
        .expect_no_panic()
        .expect_stderr_contains("plan: error: cannot write the trajectory to /dev/full")
        .expect_stderr_contains("No space left");
    assert_eq!(run.stderr.lines().count(), 1, "one error line{run:?}");
    assert!(fs::metadata(full).unwrap().file_type().is_char_device(), "/dev/full was replaced");
    // The failed trajectory write stops the run: no summary, no temporary file.
    assert_eq!(entries(dir.path()), BTreeSet::new(), "files left{run:?}");
}

#[test]
fn summary_dev_full_is_a_clear_error() {
    let _machine = machine_shared();
    if !Path::new("/dev/full").exists() {
        note!("skipped: summary_dev_full_is_a_clear_error (/dev/full does not exist)");
        return;
    }
    let dir = tempdir();
    let run = plan(dir.path(), &["--config", &seed_config(), "--out", "-", "--summary", "/dev/full", "-q"]);
    run.expect_code(2)
        .expect_no_panic()
        .expect_stderr_contains("cannot write the summary to /dev/full")
        .expect_stderr_contains("No space left");
    assert_eq!(temp_files(dir.path()), Vec::<String>::new());
}

/// README: exit 2 means "nothing is written". A summary that cannot be written must not leave a
/// freshly replaced trajectory behind an exit-2 run.
#[test]
fn failed_summary_write_leaves_the_old_trajectory_in_place() {
    let _machine = machine_shared();
    if !Path::new("/dev/full").exists() {
        note!("skipped: failed_summary_write_leaves_the_old_trajectory_in_place (/dev/full does not exist)");
        return;
    }
    let dir = tempdir();
    fs::write(dir.path().join("out.csv"), SENTINEL).unwrap();
    let run = plan(dir.path(), &["--config", &seed_config(), "--out", "out.csv", "--summary", "/dev/full", "-q"]);
    run.expect_code(2);
    assert_eq!(fs::read(dir.path().join("out.csv")).unwrap(), SENTINEL, "exit 2 but out.csv was replaced{run:?}");
}

/// A tiny tmpfs mounted on a temporary directory, unmounted on drop.
struct TinyTmpfs {
    dir: TempDir,
}

impl TinyTmpfs {
    fn mount(size: &str) -> Result<TinyTmpfs, String> {
        let dir = tempdir();
        let output = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir.path())
            .output()
            .map_err(|e| format!("cannot run mount: {e}"))?;
        if !output.status.success() {
            return Err(format!("mount refused: {}", String::from_utf8_lossy(&output.stderr).trim()));
        }
        Ok(TinyTmpfs { dir })
    }
    fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for TinyTmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.dir.path()).status();
    }
}

#[test]
fn full_tmpfs_with_dense_output_is_a_clear_error_existing_file_intact() {
    let _machine = machine_shared();
    let fs_ = match TinyTmpfs::mount("12k") {
        Ok(t) => t,
        Err(why) => {
            note!("skipped: full_tmpfs_with_dense_output_is_a_clear_error_existing_file_intact ({why})");
            return;
        }
    };
    let dir = fs_.path();
    fs::write(dir.join("out.csv"), SENTINEL).unwrap();
    // 50 000 dense rows (~6.5 MB) cannot fit in 12 KiB.
    let args = ["--config", &seed_config(), "--out", "out.csv", "--summary", "sum.json", "--sample-dt", "0.0001", "-q"];
    let run = plan(dir, &args);
    assert_eq!(run.signal, None);
    run.expect_code(2)
        .expect_no_panic()
        .expect_stderr_contains("cannot write the trajectory to out.csv")
        .expect_stderr_contains("No space left")
        .expect_stderr_contains("the previous file (if any) is unchanged");
    assert_eq!(fs::read(dir.join("out.csv")).unwrap(), SENTINEL, "out.csv damaged{run:?}");
    assert_eq!(entries(dir), BTreeSet::from(["out.csv".to_string()]), "partial or temporary files{run:?}");
    // Control: the knot CSV (~2.5 KB) and the summary do fit, so the failure was the size.
    let small = plan(dir, &["--config", &seed_config(), "--out", "out.csv", "--summary", "sum.json", "-q"]);
    small.expect_code(0);
    assert_eq!(fs::read(dir.join("out.csv")).unwrap(), seed_csv());
    assert_eq!(entries(dir), BTreeSet::from(["out.csv".to_string(), "sum.json".to_string()]));
}

// ------------------------------------------------------------------------------------------------
// 5. Determinism
// ------------------------------------------------------------------------------------------------

#[test]
fn twenty_runs_give_identical_csv_and_summaries() {
    let _machine = machine_shared();
    let dir = tempdir();
    let seed = seed_config();
    let mut first: Option<(Vec<u8>, serde_json::Value)> = None;
    for i in 0..20 {
        let (out, sum) = (format!("out{i}.csv"), format!("sum{i}.json"));
        plan(dir.path(), &["--config", &seed, "--out", &out, "--summary", &sum, "-q"]).expect_code(0);
        let csv = fs::read(dir.path().join(&out)).unwrap();
        let summary = without_times(read_json(&dir.path().join(&sum)));
        match &first {
            None => first = Some((csv, summary)),
            Some((c, s)) => {
                assert!(csv == *c, "run {i}: CSV differs from run 0");
                assert_eq!(&summary, s, "run {i}: summary differs from run 0 (timings removed)");
            }
        }
    }
    assert_eq!(first.unwrap().0, seed_csv());
}

#[test]
fn set_override_equals_edited_file() {
    let _machine = machine_shared();
    let dir = tempdir();
    fs::write(dir.path().join("w250.toml"), seed_with("obstacle = 500.0", "obstacle = 250.0")).unwrap();
    let seed = seed_config();
    plan(
        dir.path(),
        &["--config", &seed, "--set", "weights.obstacle=250", "--out", "set.csv", "--summary", "set.json", "-q"],
    )
    .expect_code(0);
    plan(dir.path(), &["--config", "w250.toml", "--out", "file.csv", "--summary", "file.json", "-q"]).expect_code(0);
    let (a, b) = (fs::read(dir.path().join("set.csv")).unwrap(), fs::read(dir.path().join("file.csv")).unwrap());
    assert!(a == b, "--set weights.obstacle=250 and an edited file give different CSVs");
    assert_ne!(a, seed_csv(), "the weight had no effect");
    let strip = |v: serde_json::Value| {
        let mut v = without_times(v);
        v.as_object_mut().unwrap().remove("config");
        // `set` records how the problem was given; `problem_hash` (kept) says it is the same one.
        v.as_object_mut().unwrap().remove("set");
        v
    };
    assert_eq!(strip(read_json(&dir.path().join("set.json"))), strip(read_json(&dir.path().join("file.json"))));
}

/// Spawns `n` runs of the seed at once, `out{i}.csv`/`sum{i}.json`, and waits for all.
fn concurrent_seed_runs(dir: &Path, n: usize) -> Vec<Run> {
    let seed = seed_config();
    let started = Instant::now();
    let mut children = Vec::new();
    for i in 0..n {
        let args: Vec<String> =
            ["--config", &seed, "--out", &format!("out{i}.csv"), "--summary", &format!("sum{i}.json"), "-q"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let run_of = invocation(dir, &refs);
        children.push((run_of.spawn(), run_of));
    }
    children.into_iter().map(|(child, run_of)| run_of.wait(child, started)).collect()
}

#[test]
fn eight_concurrent_processes_give_identical_outputs() {
    let _machine = machine_shared();
    let dir = tempdir();
    let runs = concurrent_seed_runs(dir.path(), 8);
    for run in &runs {
        run.expect_code(0);
    }
    let reference_summary = without_times(read_json(&dir.path().join("sum0.json")));
    for i in 0..8 {
        assert!(fs::read(dir.path().join(format!("out{i}.csv"))).unwrap() == seed_csv(), "process {i}: CSV differs");
        assert_eq!(
            without_times(read_json(&dir.path().join(format!("sum{i}.json")))),
            reference_summary,
            "process {i}"
        );
    }
    assert_eq!(temp_files(dir.path()), Vec::<String>::new());
}

// ------------------------------------------------------------------------------------------------
// 6. Concurrent runs
// ------------------------------------------------------------------------------------------------

#[test]
fn eight_processes_writing_different_files_all_succeed() {
    let _machine = machine_shared();
    let dir = tempdir();
    let runs = concurrent_seed_runs(dir.path(), 8);
    for (i, run) in runs.iter().enumerate() {
        run.expect_code(0);
        let summary = read_json(&dir.path().join(format!("sum{i}.json")));
        assert_eq!(summary["status"], "optimal");
        assert_eq!(summary["trajectory_written"], true);
    }
    let expected: BTreeSet<String> = (0..8).flat_map(|i| [format!("out{i}.csv"), format!("sum{i}.json")]).collect();
    assert_eq!(entries(dir.path()), expected);
}

#[test]
fn two_writers_to_the_same_out_never_mix() {
    let _machine = machine_shared();
    let dir = tempdir();
    let configs = [seed_config(), config("two_obstacles")];
    // What each writes alone.
    let mut expected = Vec::new();
    for (i, c) in configs.iter().enumerate() {
        let name = format!("alone{i}.csv");
        plan(dir.path(), &["--config", c, "--out", &name, "-q"]).expect_code(0);
        expected.push(fs::read(dir.path().join(&name)).unwrap());
        fs::remove_file(dir.path().join(&name)).unwrap();
    }
    assert_ne!(expected[0], expected[1], "the two configs must give different trajectories");
    let mut winners = [0usize; 2];
    for round in 0..10 {
        let started = Instant::now();
        // Alternate who starts first.
        let order = if round % 2 == 0 { [0, 1] } else { [1, 0] };
        let children: Vec<_> = order
            .iter()
            .map(|&i| {
                let run_of = invocation(dir.path(), &["--config", configs[i].as_str(), "--out", "same.csv", "-q"]);
                (run_of.spawn(), run_of)
            })
            .collect();
        for (child, run_of) in children {
            run_of.wait(child, started).expect_code(0);
        }
        let got = fs::read(dir.path().join("same.csv")).unwrap();
        let which = expected.iter().position(|e| *e == got);
        assert!(
            which.is_some(),
            "round {round}: same.csv is neither output (a mix?):\n{}",
            String::from_utf8_lossy(&got)
        );
        winners[which.unwrap()] += 1;
        assert_eq!(temp_files(dir.path()), Vec::<String>::new(), "round {round}: temporary files left");
        assert_eq!(entries(dir.path()), BTreeSet::from(["same.csv".to_string()]));
    }
    note!("same --out, 10 rounds: default won {} times, two_obstacles {} times", winners[0], winners[1]);
}

#[test]
fn in_process_concurrent_solves_are_serialised_and_identical() {
    let _machine = machine_shared();
    let problem = plan::model::problem::Problem::seed();
    let reference = plan::strategy::solve::solve_once(&problem, &Default::default()).expect("the seed solves");
    assert!(reference.outcome.status.converged());
    let bits = |z: &[f64]| z.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
    let expected = bits(&reference.trajectory.z);
    let results: Vec<_> = thread::scope(|scope| {
        let handles: Vec<_> = (0..4)
            .map(|_| {
                scope.spawn(|| {
                    (0..4)
                        .map(|_| {
                            let s = plan::strategy::solve::solve_once(&problem, &Default::default()).expect("solve");
                            (s.outcome.status, s.outcome.iterations, bits(&s.trajectory.z))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("a solver thread panicked")).collect()
    });
    assert_eq!(results.len(), 16);
    for (i, (status, iterations, z)) in results.iter().enumerate() {
        assert_eq!(*status, reference.outcome.status, "solve {i}");
        assert_eq!(*iterations, reference.outcome.iterations, "solve {i}");
        assert!(*z == expected, "solve {i}: trajectory differs bitwise");
    }
    // And the library's CSV is the binary's.
    let mut csv = Vec::new();
    plan::io::output::write_csv(&mut csv, &reference.trajectory).unwrap();
    assert_eq!(csv, seed_csv(), "library and binary disagree");
}

// ------------------------------------------------------------------------------------------------
// 7. Long inputs
// ------------------------------------------------------------------------------------------------

/// The seed config plus `extra` tiny rectangles ~1 km away (their penalty is exactly 0.0).
fn config_with_far_obstacles(extra: usize) -> String {
    let mut text = seed_text();
    text.reserve(extra * 60);
    for i in 0..extra {
        let (x, y) = (1000.0 + (i % 100) as f64 * 10.0, 1000.0 + (i / 100) as f64 * 10.0);
        text.push_str(&format!("[[obstacles]]\nmin = [{x:?}, {y:?}]\nmax = [{:?}, {:?}]\n", x + 0.1, y + 0.1));
    }
    text
}

/// What a written 2D trajectory does, measured by the test's own code (the README's A and B in
/// `plain_step`, not plan's dynamics): the states and controls, the largest one-step residual
/// |x_{k+1} − (A x_k + B u_k)| (relative to 1 + |x|), and how far the last knot is from `goal`.
/// Fails the test when the grid (t = k·dt) or the start state is not the one asked for.
struct Flight {
    states: Vec<[f64; 4]>,
    controls: Vec<[f64; 2]>,
    dynamics_residual: f64,
    terminal_error: f64,
}

fn flight(csv: &[u8], dt: f64, start: [f64; 4], goal: [f64; 2]) -> Flight {
    let csv = crate::common::harness::Csv::trajectory_csv(csv);
    let (states, controls) = csv.trajectory();
    for (k, t) in csv.numbers("t").iter().enumerate() {
        let t = t.unwrap_or_else(|| panic!("row {k} has no t"));
        assert!((t - k as f64 * dt).abs() <= 1e-9 * (1.0 + t), "row {k}: t = {t}, not k·dt");
    }
    for (i, (x, x0)) in states[0].iter().zip(start).enumerate() {
        assert!((x - x0).abs() <= 1e-12, "x_0[{i}] = {x}, the start is {x0}");
    }
    let dynamics_residual = controls
        .iter()
        .enumerate()
        .map(|(k, &u)| {
            let next = plain_step(dt, states[k], u);
            (0..4).map(|i| (states[k + 1][i] - next[i]).abs() / (1.0 + next[i].abs())).fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    let last = states[states.len() - 1];
    let terminal_error = (last[0] - goal[0]).hypot(last[1] - goal[1]);
    Flight { states, controls, dynamics_residual, terminal_error }
}

/// The seed config's obstacle, written out (configs/default.toml).
const SEED_BOX: ([f64; 2], [f64; 2]) = ([3.5, 2.5], [6.2, 5.5]);

fn rect((min, max): ([f64; 2], [f64; 2])) -> Rect {
    Rect { min, max }
}

/// A forest around the seed's route: 0.25 m boxes on a 0.75 m grid over the scene, each at
/// least 0.5 m from the seed's reference path (tests/reference/seed_default.csv, sampled 50
/// times per interval by the test), so the optimum threads between them.
fn forest_around_the_seed_route() -> Vec<([f64; 2], [f64; 2])> {
    let reference = fs::read(crate::common::harness::repo_file("tests/reference/seed_default.csv")).unwrap();
    let (states, controls) = crate::common::harness::Csv::trajectory_csv(&reference).trajectory();
    let mut boxes = Vec::new();
    for i in 0..23 {
        for j in 0..17 {
            let min = [-2.0 + 0.75 * i as f64, -2.0 + 0.75 * j as f64];
            let b = (min, [min[0] + 0.25, min[1] + 0.25]);
            if plain_sampled_clearance(&states, &controls, 0.25, &[rect(b)], 50) >= 0.5 {
                boxes.push(b);
            }
        }
    }
    boxes
}

/// Runs `plan ARGS` under `/usr/bin/time -v` when available, else polls `/proc/PID/status`;
/// returns the run and the peak RSS in KiB. A run outliving `timeout` fails the test (a hang).
fn plan_measured(dir: &Path, args: &[&str], timeout: Duration) -> (Run, Option<u64>) {
    let time = Path::new("/usr/bin/time");
    if time.exists() {
        let mut run = invocation(dir, args).timeout(timeout).wrapped(&["/usr/bin/time", "-v"]).run();
        let marker = "Maximum resident set size (kbytes):";
        let rss = run.stderr.lines().find_map(|l| l.trim().strip_prefix(marker)).and_then(|v| v.trim().parse().ok());
        // Keep plan's own stderr only.
        if let Some(at) = run.stderr.find("\tCommand being timed:") {
            run.stderr.truncate(at);
        }
        return (run, rss);
    }
    let started = Instant::now();
    let run_of = invocation(dir, args).timeout(timeout);
    let mut child = run_of.spawn();
    let status_file = format!("/proc/{}/status", child.id());
    let mut peak = None;
    // Poll VmHWM (the kernel's own peak) until the process exits; then collect it.
    while child.try_wait().unwrap().is_none() {
        let status = fs::read_to_string(&status_file).unwrap_or_default();
        if let Some(v) = status.lines().find_map(|l| l.strip_prefix("VmHWM:")) {
            peak = v.trim().trim_end_matches("kB").trim().parse().ok().or(peak);
        }
        thread::sleep(Duration::from_millis(10));
    }
    (run_of.wait(child, started), peak)
}

/// 10 000 obstacles: the seed's box, a forest of small boxes around its route (none on it) and
/// far ones. The trajectory is checked by the test's own code: the dynamics rolled out, the
/// goal reached, the exact path (sampled 200 times per interval) clear of the seed's box by the
/// margin the summary reports and of the forest by at least 0.5 m, nowhere near a far box; the
/// far boxes change nothing (the same bytes as without them).
#[test]
#[ignore = "slow: ~5 s in a debug build (10000 obstacles × 20 steps = 200 000 penalty terms per evaluation)"]
fn ten_thousand_obstacles_are_accepted_within_bounded_time_and_memory() {
    let _machine = machine_shared();
    let dir = tempdir();
    let forest = forest_around_the_seed_route();
    let with_boxes = |boxes: &[([f64; 2], [f64; 2])]| {
        let mut text = String::new();
        for (min, max) in boxes {
            text.push_str(&format!(
                "[[obstacles]]\nmin = [{:?}, {:?}]\nmax = [{:?}, {:?}]\n",
                min[0], min[1], max[0], max[1]
            ));
        }
        text
    };
    let forest_text = with_boxes(&forest);
    fs::write(dir.path().join("forest.toml"), seed_text() + &forest_text).unwrap();
    let far = config_with_far_obstacles(9999 - forest.len());
    fs::write(dir.path().join("many.toml"), far.replacen(&seed_text(), &(seed_text() + &forest_text), 1)).unwrap();
    let (run, rss) = plan_measured(
        dir.path(),
        &["--config", "many.toml", "--out", "out.csv", "--summary", "sum.json", "-q"],
        RUN_TIMEOUT,
    );
    note!(
        "10000 obstacles ({} near the route, N = 20): exit {:?} in {:.2} s, peak RSS {}",
        forest.len(),
        run.code,
        run.elapsed.as_secs_f64(),
        rss.map_or("unknown".into(), |k| format!("{:.1} MiB", k as f64 / 1024.0))
    );
    run.expect_code(0).expect_no_panic();
    let summary = read_json(&dir.path().join("sum.json"));
    assert_eq!(summary["status"], "optimal");
    // obstacle_clearance lists the obstacles the path comes within the penalty's reach of
    // (750/α = 75 m at the seed's α = 10): the seed's box and the forest (within 20 m of the
    // route, first in the file), none of the far boxes (1000 m away).
    let listed: Vec<u64> =
        summary["obstacle_clearance"].as_array().unwrap().iter().map(|c| c["obstacle"].as_u64().unwrap()).collect();
    assert_eq!(listed, (0..=forest.len() as u64).collect::<Vec<_>>());
    let out = fs::read(dir.path().join("out.csv")).unwrap();
    // Far rectangles contribute exactly 0 to J and its derivatives: the forest's optimum, bit for bit.
    plan(dir.path(), &["--config", "forest.toml", "--out", "forest.csv", "-q"]).expect_code(0);
    assert!(out == fs::read(dir.path().join("forest.csv")).unwrap(), "far-away obstacles changed the trajectory");

    let f = flight(&out, 0.25, [0.0; 4], [10.0, 8.0]);
    // Measured: residual 0, 0.002076 m from the goal (the seed alone: 0.00203 m).
    assert!(f.dynamics_residual < 1e-12, "x_(k+1) = A x_k + B u_k off by {:e}", f.dynamics_residual);
    assert!(f.terminal_error < 0.0025, "the last knot is {} m from the goal", f.terminal_error);
    let seed_box = plain_sampled_clearance(&f.states, &f.controls, 0.25, &[rect(SEED_BOX)], 200);
    let forest_rects: Vec<Rect> = forest.iter().copied().map(rect).collect();
    let in_forest = plain_sampled_clearance(&f.states, &f.controls, 0.25, &forest_rects, 200);
    // Measured: 0.352409 m from the seed's box (the summary: 0.352405 m), 0.50203 m from the
    // nearest forest box.
    let reported = summary["path_clearance"].as_f64().unwrap();
    note!(
        "10000 obstacles: dynamics residual {:e}, {} m from the goal, {seed_box} m from the seed's box (summary {reported} m), {in_forest} m from the forest",
        f.dynamics_residual,
        f.terminal_error
    );
    assert!((seed_box - 0.3524).abs() < 1e-3, "{seed_box} m from the seed's box");
    assert!(seed_box >= reported && seed_box - reported < 1e-5, "sampled {seed_box} m, the summary {reported} m");
    assert!(in_forest >= 0.5, "the path comes within {in_forest} m of a forest box");
    // The far boxes start at 1000 m: the whole path stays within 20 m of the origin.
    let reach = f.states.iter().map(|x| x[0].abs().max(x[1].abs())).fold(0.0, f64::max);
    assert!(reach < 20.0, "a knot {reach} m out");
    assert!(run.elapsed < Duration::from_secs(60), "took {:?}", run.elapsed);
    if let Some(kib) = rss {
        assert!(kib < 1024 * 1024, "peak RSS {kib} KiB for 10000 obstacles");
    }
}

#[test]
fn more_obstacles_than_the_limit_are_refused_with_the_limit() {
    let _machine = machine_shared();
    let dir = tempdir();
    // An occupancy grid whose occupied cells touch only at corners (a checkerboard of 0.1 m
    // cells): no two merge, so 1415² / 2 rounded up = 1 001 113 boxes, one more than the
    // 10⁶ obstacles accepted once the seed's own box is counted.
    let side = 1415usize;
    let mut pgm = format!("P5 {side} {side} 255\n").into_bytes();
    pgm.extend((0..side * side).map(|n| if (n / side + n % side).is_multiple_of(2) { 0u8 } else { 254 }));
    fs::write(dir.path().join("board.pgm"), pgm).unwrap();
    fs::write(dir.path().join("board.yaml"), "image: board.pgm\nresolution: 0.1\norigin: [100.0, 100.0, 0.0]\n")
        .unwrap();
    fs::write(dir.path().join("toomany.toml"), seed_text() + "\n[map]\nfile = \"board.yaml\"\n").unwrap();
    fs::write(dir.path().join("out.csv"), SENTINEL).unwrap();
    let run = plan(dir.path(), &["--config", "toomany.toml", "--out", "out.csv", "--summary", "sum.json"]);
    run.expect_code(2)
        .expect_no_panic()
        .expect_stderr_contains("1001113 boxes")
        .expect_stderr_contains("more than the 999999 the problem can still take");
    assert_eq!(fs::read(dir.path().join("out.csv")).unwrap(), SENTINEL);
    let names = ["board.pgm", "board.yaml", "out.csv", "toomany.toml"];
    assert_eq!(entries(dir.path()), names.iter().map(|s| s.to_string()).collect::<BTreeSet<_>>());
}

#[test]
fn penalty_term_limit_is_enforced_before_solving() {
    let _machine = machine_shared();
    // 10000 obstacles × 100 000 steps × 2 samples = 2·10⁹ > MAX_PENALTY_TERMS = 10⁹.
    let dir = tempdir();
    fs::write(dir.path().join("many.toml"), config_with_far_obstacles(9999)).unwrap();
    let sets = ["--set", "horizon.steps=100000", "--set", "penalty.samples_per_step=2"];
    let run = plan(dir.path(), &[&["--config", "many.toml", "--out", "out.csv"][..], &sets].concat());
    run.expect_code(2)
        .expect_no_panic()
        .expect_stderr_contains("100000 × 10000 × 2")
        .expect_stderr_contains("1000000000");
    assert!(run.elapsed < Duration::from_secs(30), "the refusal took {:?}", run.elapsed);
    assert!(!dir.path().join("out.csv").exists());
    assert_eq!(plan::model::problem::MAX_PENALTY_TERMS, 1_000_000_000);
    assert_eq!(plan::model::problem::MAX_OBSTACLES, 1_000_000);
}

#[test]
fn steps_above_the_limit_are_refused_with_the_limit() {
    let _machine = machine_shared();
    let dir = tempdir();
    let seed = seed_config();
    for steps in ["100001", "1000000000"] {
        let set = format!("horizon.steps={steps}");
        let run = plan(dir.path(), &["--config", &seed, "--set", &set, "--set", "horizon.dt=5e-5", "--out", "out.csv"]);
        run.expect_code(2).expect_no_panic().expect_stderr_contains(steps).expect_stderr_contains("100000");
        assert!(run.elapsed < Duration::from_secs(10), "refused only after {:?}", run.elapsed);
    }
    assert_eq!(plan::model::problem::MAX_STEPS, 100_000);
    assert_eq!(entries(dir.path()), BTreeSet::new());
}

/// How far the full N = 100 000 solve's last knot may be from the goal (measured 0.00287 m; the
/// seed at N = 20: 0.00203 m).
const TERMINAL_100000: f64 = 0.0035;

/// N = 100 000 is accepted and Ipopt iterates on it with bounded memory. A full solve takes
/// ~100 s (debug and release alike: the time is in MUMPS), beyond this suite's 60 s budget, so
/// the run stops after 2 iterations (status max_iterations); set PLAN_RELIABILITY_FULL=1 for
/// the complete solve (measured in a debug build: 17 iterations, a 644 MiB peak, 0.00287 m
/// from the goal, path clearance 0.17565 m, the dynamics residual 0), whose trajectory the
/// test checks with its own code.
#[test]
#[ignore = "slow: ~20 s (debug) for 2 Ipopt iterations at N = 100000"]
fn horizon_of_100000_steps_runs_with_bounded_memory() {
    let _machine = machine_shared();
    let dir = tempdir();
    let seed = seed_config();
    let full = std::env::var_os("PLAN_RELIABILITY_FULL").is_some();
    // Per-second weights make it the seed's problem over the same 5 s (with per-step weights the
    // 100 000 control terms outweigh the terminal one: measured 2.93 m short of the goal).
    let mut args = vec![
        "--config",
        seed.as_str(),
        "--set",
        "horizon.steps=100000",
        "--set",
        "horizon.dt=5e-5",
        "--set",
        "weights.scale=\"per-second\"",
    ];
    if !full {
        args.extend_from_slice(&["--set", "solver.max_iter=2"]);
    }
    args.extend_from_slice(&["--out", "out.csv", "--summary", "sum.json", "-q"]);
    // The full solve took 38–114 s in release builds and 7 min in a debug build at load 13, the
    // two iterations over 120 s in a debug build at load 16: a hang guard longer than a single
    // run's.
    let timeout = Duration::from_secs(900);
    let (run, rss) = plan_measured(dir.path(), &args, timeout);
    let summary = read_json(&dir.path().join("sum.json"));
    note!(
        "N = 100000 ({}): exit {:?}, status {}, {} iterations, {:.1} s wall (solve {:.1} s), peak RSS {}",
        if full { "full solve" } else { "max_iter = 2" },
        run.code,
        summary["status"],
        summary["iterations"],
        run.elapsed.as_secs_f64(),
        summary["timing"]["solve_seconds"].as_f64().unwrap_or(f64::NAN),
        rss.map_or("unknown".into(), |k| format!("{:.0} MiB", k as f64 / 1024.0))
    );
    assert_eq!(run.signal, None);
    assert_eq!(summary["steps"], 100000);
    if full {
        run.expect_code(0);
        assert_eq!(summary["status"], "optimal");
        assert_eq!(summary["goal_reached"], true);
        let csv = fs::read(dir.path().join("out.csv")).unwrap();
        let f = flight(&csv, 5e-5, [0.0; 4], [10.0, 8.0]);
        assert_eq!(f.states.len(), 100_001);
        // The trajectory, checked by the test's own code: the dynamics rolled out, the goal
        // reached, the exact path (sampled 4 times per interval) clear of the seed's box by the
        // margin the summary reports (measured: the sampled minimum 5.7e-10 m above it).
        let clearance = plain_sampled_clearance(&f.states, &f.controls, 5e-5, &[rect(SEED_BOX)], 4);
        let reported = summary["path_clearance"].as_f64().unwrap();
        note!(
            "N = 100000: dynamics residual {:e}, {} m from the goal, path clearance {clearance} m (summary {reported} m)",
            f.dynamics_residual,
            f.terminal_error
        );
        assert!(f.dynamics_residual < 1e-12, "x_(k+1) = A x_k + B u_k off by {:e}", f.dynamics_residual);
        assert!(f.terminal_error < TERMINAL_100000, "the last knot is {} m from the goal", f.terminal_error);
        assert!(
            clearance > 0.0 && clearance >= reported && clearance - reported < 1e-6,
            "sampled {clearance} m, the summary {reported} m"
        );
    } else {
        run.expect_code(1);
        assert_eq!(summary["status"], "max_iterations");
        assert_eq!(summary["iterations"], 2);
    }
    if let Some(kib) = rss {
        assert!(kib < 4 * 1024 * 1024, "peak RSS {kib} KiB at N = 100000");
    }
}
