//! Replays the `config` fuzz target's corpus on stable Rust, as part of `cargo test`: every file in
//! `fuzz/corpus/config/` (and in `fuzz/artifacts/config/`, where a local fuzz run left crash files)
//! goes through the same checks as the fuzz target (`fuzz/check.rs`). Any panic fails the test,
//! naming the file. The bugs fuzzing found are kept as regression cases below, with their
//! reproducers in `fuzz/regressions/` (see fuzz/README.md, "Findings"); a bug still open would be
//! an `#[ignore = "bug: …"]` case.

use crate::check;

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use crate::common::harness::{Invocation, repo_file};
use crate::common::scenarios::{seed_config, seed_text};
use check::Verdict;

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && !p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.')))
        .collect();
    files.sort();
    files
}

fn fuzz_dir() -> PathBuf {
    repo_file("fuzz")
}

/// Runs each file through `check_bytes`, returning the verdicts and the files that panicked.
fn replay(files: &[PathBuf]) -> (BTreeMap<String, Verdict>, Vec<String>) {
    let mut verdicts = BTreeMap::new();
    let mut failures = Vec::new();
    for file in files {
        let name = file.file_name().unwrap().to_string_lossy().into_owned();
        let data = std::fs::read(file).unwrap();
        match catch_unwind(AssertUnwindSafe(|| check::check_bytes(&data))) {
            Ok(v) => {
                verdicts.insert(name, v);
            }
            Err(panic) => {
                let message = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                failures.push(format!("{}: {message}", file.display()));
            }
        }
    }
    (verdicts, failures)
}

#[test]
fn every_corpus_entry_passes_the_fuzz_checks() {
    let files = files_in(&fuzz_dir().join("corpus/config"));
    assert!(files.len() >= 30, "the seed corpus has only {} files", files.len());
    let (verdicts, failures) = replay(&files);
    assert!(failures.is_empty(), "{} corpus entries failed:\n{}", failures.len(), failures.join("\n"));

    let mut counts: BTreeMap<Verdict, usize> = BTreeMap::new();
    for v in verdicts.values() {
        *counts.entry(*v).or_default() += 1;
    }
    eprintln!("fuzz corpus: {} files, verdicts {counts:?}", files.len());
    // The corpus reaches acceptance, validation, schema, syntax and --set errors.
    for needed in [
        Verdict::Accepted,
        Verdict::Accepted3d,
        Verdict::Rejected("Invalid"),
        Verdict::Rejected("Schema"),
        Verdict::Rejected("Syntax"),
        Verdict::Rejected("Override:IndexOutOfRange"),
        Verdict::Rejected("Override:NotContainer"),
    ] {
        assert!(counts.contains_key(&needed), "no corpus entry ends in {needed:?}");
    }
    // Entries named NNN-valid-* are valid configs and must stay accepted (NNN-valid-3d-* as 3D).
    for (name, v) in &verdicts {
        if let Some(rest) = name.get(3..).filter(|rest| rest.starts_with("-valid-")) {
            let want = if rest.starts_with("-valid-3d-") { Verdict::Accepted3d } else { Verdict::Accepted };
            assert_eq!(*v, want, "{name} is meant to be a valid config");
        }
    }
}

#[test]
fn crafted_cases_end_as_expected() {
    let dir = fuzz_dir().join("corpus/config");
    let (verdicts, failures) = replay(&files_in(&dir));
    assert!(failures.is_empty(), "{failures:?}");
    let by_suffix = |suffix: &str| {
        let hits: Vec<_> = verdicts.iter().filter(|(n, _)| n.get(3..) == Some(&format!("-{suffix}.in"))).collect();
        assert_eq!(hits.len(), 1, "corpus entry *-{suffix}.in");
        *hits[0].1
    };
    let expected = [
        ("nan-dt", Verdict::Rejected("Invalid")),
        ("inf-weight", Verdict::Rejected("Invalid")),
        ("huge-steps", Verdict::Rejected("Invalid")),
        ("zero-steps", Verdict::Rejected("Invalid")),
        ("negative-steps", Verdict::Rejected("Schema")),
        ("float-steps", Verdict::Rejected("Schema")),
        ("string-steps", Verdict::Rejected("Schema")),
        ("negative-weight", Verdict::Rejected("Invalid")),
        ("negative-zero-weight", Verdict::Accepted),
        ("obstacle-min-eq-max", Verdict::Rejected("Invalid")),
        ("unknown-top-key", Verdict::Rejected("Schema")),
        ("syntax-duplicate-key", Verdict::Rejected("Syntax")),
        ("set-from-nothing", Verdict::Accepted),
        ("set-from-nothing-obstacles", Verdict::Accepted),
        ("set-replace-obstacles", Verdict::Accepted),
        ("set-obstacle-index", Verdict::Accepted),
        ("set-obstacle-index-out-of-range", Verdict::Rejected("Override:IndexOutOfRange")),
        ("set-element-out-of-range", Verdict::Rejected("Override:IndexOutOfRange")),
        ("set-not-container", Verdict::Rejected("Override:NotContainer")),
        ("set-nan", Verdict::Rejected("Invalid")),
        ("set-huge-steps", Verdict::Rejected("Invalid")),
        ("set-too-many-penalty-terms", Verdict::Rejected("Invalid")),
        ("set-bare-word", Verdict::Accepted),
        ("set-bare-word-valid-key", Verdict::Rejected("Schema")),
        ("strategy-unknown", Verdict::Rejected("Invalid")),
        ("samples-zero", Verdict::Rejected("Invalid")),
        ("samples-times-obstacles", Verdict::Rejected("Invalid")),
        ("from-csv-missing", Verdict::Rejected("Invalid")),
        ("set-spaces", Verdict::Accepted),
        ("set-order-last-wins", Verdict::Accepted),
        ("ipopt-reserved", Verdict::Rejected("Invalid")),
        ("ipopt-nul-string", Verdict::Rejected("Invalid")),
        ("ipopt-warm-start-init-point", Verdict::Rejected("Invalid")),
        ("ipopt-ma97", Verdict::Rejected("Invalid")),
        ("valid-everything", Verdict::Accepted),
        // 3D: every vector must have start.position's three numbers, every box min < max.
        ("3d-velocity-two-numbers", Verdict::Rejected("Invalid")),
        ("3d-obstacle-flat-in-z", Verdict::Rejected("Invalid")),
        ("3d-goal-two-numbers", Verdict::Rejected("Invalid")),
        ("3d-accel-two-axes", Verdict::Rejected("Invalid")),
        ("3d-four-numbers", Verdict::Rejected("Invalid")),
        // The hard limits in 3D: accepted, a start beyond one refused, a 2-axis velocity box refused.
        ("valid-3d-limits", Verdict::Accepted3d),
        ("3d-start-beyond-speed", Verdict::Rejected("Invalid")),
        ("3d-velocity-limit-two-axes", Verdict::Rejected("Invalid")),
    ];
    for (suffix, want) in expected {
        assert_eq!(by_suffix(suffix), want, "corpus entry *-{suffix}.in");
    }
}

#[test]
fn local_fuzz_artifacts_pass_the_fuzz_checks() {
    // Crash files a local `cargo fuzz run config` left behind (fuzz/artifacts is not committed).
    let files = files_in(&fuzz_dir().join("artifacts/config"));
    if files.is_empty() {
        // The normal case in CI and in a fresh clone: there is nothing to replay.
        eprintln!("skipped: local_fuzz_artifacts_pass_the_fuzz_checks (fuzz/artifacts/config/ holds no crash files)");
        return;
    }
    eprintln!("replaying {} local fuzz artifacts", files.len());
    let (_, failures) = replay(&files);
    assert!(failures.is_empty(), "{} fuzz artifacts fail:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn split_and_join_round_trip() {
    let data = check::join_input("a = 1\n", &["x.y=1", "", "z=[1,2]"]);
    let (text, args) = check::split_input(&data);
    assert_eq!(text, "a = 1\n");
    assert_eq!(args, ["x.y=1", "", "z=[1,2]"]);
    let (text, args) = check::split_input(b"");
    assert_eq!((text.as_str(), args.len()), ("", 0));
}

// --- Regression cases for the bugs fuzzing found (fixed in d6243ae; see fuzz/README.md). ---

#[test]
fn regressions_pass_the_fuzz_checks() {
    // Control characters in keys and --set arguments once gave 3-20 line messages (or a bare
    // carriage return); the minimised fuzzer inputs are in fuzz/regressions/.
    let files = files_in(&fuzz_dir().join("regressions"));
    assert!(files.len() >= 4, "fuzz/regressions/ holds {} files", files.len());
    let (_, failures) = replay(&files);
    assert!(failures.is_empty(), "{} regressions fail:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn cli_error_for_a_key_with_a_line_break_is_one_line() {
    let run =
        Invocation::new(&["--config", &seed_config(), "--out", "/dev/null", "-q", "--set", "weights.ob\nstacle=1"])
            .run();
    run.expect_code(2);
    assert_eq!(run.stderr.lines().count(), 1, "stderr:\n{}", run.stderr);
}

/// `--set` with a key of this many dotted parts: deep enough to overflow the 8 MiB main-thread
/// stack in both debug (about 20 000 parts) and release (about 55 000) builds, and still one
/// command-line argument (131 071 bytes, under Linux's 128 KiB MAX_ARG_STRLEN).
const DEEP_SET_PARTS: usize = 65_535;

fn deep_set_argument() -> String {
    let mut arg = vec!["a"; DEEP_SET_PARTS].join(".");
    arg.push_str("=1");
    arg
}

#[test]
fn cli_deep_set_key_is_a_typed_error_not_a_stack_overflow() {
    let run =
        Invocation::new(&["--config", &seed_config(), "--out", "/dev/null", "-q", "--set", &deep_set_argument()]).run();
    let stderr = &run.stderr;
    assert_eq!(run.code, Some(2), "signal {:?}; stderr: {}", run.signal, &stderr[..stderr.len().min(300)]);
}

/// Runs plan under a 2 GiB address-space limit (so the test cannot take the machine's memory).
fn plan_with_memory_limit(args: &[&str]) -> crate::common::harness::Run {
    Invocation::new(args).memory_limit_kib(2_097_152).run()
}

#[test]
fn cli_config_from_an_endless_device_is_refused_as_too_large() {
    let run = plan_with_memory_limit(&["--config", "/dev/zero", "--out", "/dev/null", "-q"]);
    run.expect_code(2).expect_stderr_contains("larger than");
}

#[test]
fn from_csv_of_an_endless_device_is_refused_without_reading_it_all() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("c.toml");
    let base = seed_text();
    let text = base.replace("[initial_guess]\n", "[initial_guess]\nfrom_csv = \"/dev/zero\"\n");
    assert_ne!(text, base);
    std::fs::write(&config, text).unwrap();
    let run = plan_with_memory_limit(&["--config", config.to_str().unwrap(), "--out", "/dev/null", "-q"]);
    run.expect_code(2).expect_stderr_lacks("out of memory");
}

#[test]
fn deep_set_keys_within_the_fuzzers_reach_are_fine() {
    // 2 000 parts (what a 4 KiB fuzz input can hold): refused as too deep, before any nesting.
    let arg = format!("{}=1", vec!["a"; 2000].join("."));
    assert!(matches!(
        arg.parse::<plan::io::overrides::Override>(),
        Err(plan::io::overrides::OverrideError::TooDeep { .. })
    ));
    let base = seed_text();
    assert_eq!(check::check_case(&base, &[&arg]), Verdict::Accepted, "the config itself is valid");
}
