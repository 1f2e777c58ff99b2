//! The repository stands alone: no tracked text file points at the `shared` directory beside it
//! (`..` + `/shared`, the workspace the project started in), so a fresh clone builds, tests and
//! regenerates its references by itself; the benchmark scripts read plan's defaults correctly; and CI
//! runs every test that runs plan as another user from a checkout that user cannot enter.

use crate::common::harness::*;

use std::path::{Path, PathBuf};

/// Tracked files by `git ls-files` when git and a work tree are there; otherwise every file
/// under the repository root but `target/` and `.git/`.
fn repository_files() -> Vec<PathBuf> {
    let root = repo();
    let listed = std::process::Command::new("git").arg("-C").arg(root).args(["ls-files", "-z"]).output();
    if let Ok(out) = listed
        && out.status.success()
        && !out.stdout.is_empty()
    {
        return out
            .stdout
            .split(|&b| b == 0)
            .filter(|name| !name.is_empty())
            .map(|name| root.join(String::from_utf8_lossy(name).as_ref()))
            .filter(|path| path.is_file()) // a tracked file deleted in the work tree
            .collect();
    }
    let mut files = Vec::new();
    walk(root, &mut files);
    files
}

fn walk(dir: &Path, files: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("list {}: {e}", dir.display())) {
        let path = entry.expect("directory entry").path();
        let name = path.file_name().unwrap_or_default();
        if path.is_dir() {
            if name != "target" && name != ".git" {
                walk(&path, files);
            }
        } else {
            files.push(path);
        }
    }
}

/// Issue 8 D17: tests/reference/README.md and configs/default.toml named files in that directory.
#[test]
fn no_tracked_file_mentions_the_shared_directory_outside_the_repository() {
    let files = repository_files();
    assert!(files.iter().any(|f| f.ends_with("Cargo.toml")), "the file list misses Cargo.toml: {files:?}");
    let needle = ["..", "shared"].join("/"); // spelled apart so this file does not match itself
    let mut offenders = Vec::new();
    for file in &files {
        let Ok(bytes) = std::fs::read(file) else { continue };
        if bytes.contains(&0) {
            continue; // binary
        }
        let text = String::from_utf8_lossy(&bytes);
        for (n, line) in text.lines().enumerate() {
            if line.contains(&needle) {
                offenders.push(format!(
                    "{}:{}: {}",
                    file.strip_prefix(repo()).unwrap_or(file).display(),
                    n + 1,
                    line.trim()
                ));
            }
        }
    }
    assert!(offenders.is_empty(), "files refer to {needle}, outside the repository:\n{}", offenders.join("\n"));
}

/// bench/run.sh hands the bare-C baseline the Ipopt options plan sets, as plan itself prints them
/// (`--print-config`, read by bench/default_opts.py): every default, in order, then the config's
/// own `[solver.ipopt]` entries; a change to either must not make the baseline silently run with
/// other options than plan.
#[test]
fn bench_default_opts_script_reads_the_options_plan_prints() {
    let sandbox = crate::common::harness::Sandbox::new();
    let config = crate::common::scenarios::seed_text();
    let with_own = sandbox.write("own.toml", format!("{config}\n[solver.ipopt]\nmu_strategy = \"adaptive\"\n"));
    let defaults: Vec<String> = plan::solver::options::DEFAULT_IPOPT_OPTIONS
        .iter()
        .map(|(name, value)| format!("--opt {name}={value}"))
        .collect();
    for (config, extra) in [(crate::common::scenarios::seed_config(), ""), (with_own, " --opt mu_strategy=adaptive")] {
        let out = std::process::Command::new("python3")
            .arg(repo_file("bench/default_opts.py"))
            .arg(plan_binary())
            .arg(&config)
            .output()
            .expect("python3 runs bench/default_opts.py (it is needed by bench/run.sh)");
        assert!(out.status.success(), "default_opts.py failed: {}", String::from_utf8_lossy(&out.stderr));
        assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), format!("{}{extra}", defaults.join(" ")), "{config}");
    }
}

/// Every test that runs plan as another user goes through `OtherUser` (which copies what that
/// user must read to where it can reach it) and is listed in .ci/unreachable_checkout.sh, which
/// .ci/run calls: there each runs from a clone inside a 0700 directory (issue 25), so one that
/// reads from the checkout as `nobody` cannot come back unseen.
#[test]
fn every_test_run_as_another_user_is_run_by_ci_from_a_checkout_nobody_can_enter() {
    let mut found = std::collections::BTreeSet::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(repo().join("tests/suite"))
        .expect("list tests/suite/")
        .map(|e| e.expect("tests/suite/ entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "rs") && !p.ends_with("repository.rs")) // not this check
        .collect();
    entries.sort();
    for path in &entries {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
        let krate = path.file_stem().unwrap().to_string_lossy().into_owned();
        for (at, _) in text.match_indices("OtherUser::new(") {
            let start = text[..at].rfind("\nfn ").unwrap_or_else(|| panic!("{krate}: OtherUser::new outside a fn"));
            let name: String = text[start + 4..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            assert!(
                text[..start].trim_end().ends_with("#[test]"),
                "tests/suite/{krate}.rs: OtherUser::new in fn {name}, which is not a #[test]: call it in the test itself"
            );
            found.insert(format!("{krate}::{name}"));
        }
        for line in text.lines().filter(|l| !l.trim_start().starts_with("//")) {
            assert!(
                !line.contains("wrapped(&NOBODY)"),
                "tests/suite/{krate}.rs runs plan as nobody without OtherUser (the binary and inputs in the \
                 checkout may be out of its reach): {line}"
            );
        }
    }
    assert!(found.len() >= 4, "the as-nobody tests were not found: {found:?}");
    let script_path = repo_file(".ci/unreachable_checkout.sh");
    let script = std::fs::read_to_string(&script_path).expect("read .ci/unreachable_checkout.sh");
    let list = script.split_once("AS_NOBODY=\"").and_then(|(_, rest)| rest.split_once('"')).map(|(list, _)| list);
    let listed: std::collections::BTreeSet<String> =
        list.expect("AS_NOBODY=\"...\" in .ci/unreachable_checkout.sh").split_whitespace().map(String::from).collect();
    assert_eq!(listed, found, "AS_NOBODY in .ci/unreachable_checkout.sh against the tests calling OtherUser::new");
    let ci = std::fs::read_to_string(repo_file(".ci/run")).expect("read .ci/run");
    assert!(
        ci.lines().any(|l| !l.trim_start().starts_with('#') && l.contains("bash .ci/unreachable_checkout.sh")),
        ".ci/run does not run .ci/unreachable_checkout.sh"
    );
}

/// Issue 25: stage 5 runs munged as the munge user, who cannot reach a checkout inside a 0700
/// directory (root's home, `mktemp -d`); .ci/slurm.sh keeps every file munged opens (key, socket,
/// log, pid, seed) in a directory of its own under /tmp, never under the checkout's target/.
/// (Measured: from a clone in a 0700 directory the old script failed with munged's "Failed to
/// check logfile …: Permission denied"; the new one passes.)
#[test]
fn munged_never_needs_the_checkout() {
    let script = std::fs::read_to_string(repo_file(".ci/slurm.sh")).expect("read .ci/slurm.sh");
    let code: Vec<&str> = script.lines().filter(|l| !l.trim_start().starts_with('#')).collect();
    assert!(
        code.iter().any(|l| l.contains("munge_dir=$(mktemp -d \"${TMPDIR:-/tmp}/")),
        ".ci/slurm.sh must make munged's directory under /tmp"
    );
    let munged: String = code.iter().skip_while(|l| !l.contains("munged --socket")).take(3).copied().collect();
    for option in ["--socket=\"$socket\"", "--key-file=\"$key\"", "$munge_dir/munged.pid", "$munge_dir/munged.log"] {
        assert!(munged.contains(option), "munged's {option} must be in $munge_dir: {munged}");
    }
    for line in &code {
        if line.contains("key=") || line.contains("socket=") {
            assert!(!line.contains("$state"), "munged's files must not be in the checkout: {line}");
        }
    }
}

/// The integration tests are one crate (tests/suite, as ripgrep has): a `tests/*.rs` file would be
/// another test binary that links Ipopt and compiles the harness again (issue 20), and a module file
/// not declared in tests/suite/main.rs would never run.
#[test]
fn the_integration_tests_are_one_crate_with_every_module_declared() {
    let top: Vec<String> = std::fs::read_dir(repo().join("tests"))
        .expect("list tests/")
        .map(|e| e.expect("tests/ entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "rs"))
        .map(|p| p.display().to_string())
        .collect();
    assert!(top.is_empty(), "integration tests outside tests/suite (make each a module of tests/suite): {top:?}");
    let main = std::fs::read_to_string(repo().join("tests/suite/main.rs")).expect("read tests/suite/main.rs");
    let declared: std::collections::BTreeSet<&str> =
        main.lines().filter_map(|l| l.trim().strip_prefix("mod ")?.strip_suffix(';')).collect();
    let mut missing = Vec::new();
    for entry in std::fs::read_dir(repo().join("tests/suite")).expect("list tests/suite/") {
        let path = entry.expect("tests/suite/ entry").path();
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let is_module = path.extension().is_some_and(|e| e == "rs") && name != "main" || path.join("mod.rs").is_file();
        if is_module && !declared.contains(name.as_str()) {
            missing.push(name);
        }
    }
    assert!(missing.is_empty(), "tests/suite modules not declared in tests/suite/main.rs: {missing:?}");
}
