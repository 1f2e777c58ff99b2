//! The repository stands alone: no tracked text file points at the `shared` directory beside it
//! (`..` + `/shared`, the workspace the project started in), so a fresh clone builds, tests and
//! regenerates its references by itself; and the benchmark scripts read plan's defaults correctly.

mod common;
use common::harness::*;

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
    let sandbox = common::harness::Sandbox::new();
    let config = common::scenarios::seed_text();
    let with_own = sandbox.write("own.toml", format!("{config}\n[solver.ipopt]\nmu_strategy = \"adaptive\"\n"));
    let defaults: Vec<String> = plan::solver::options::DEFAULT_IPOPT_OPTIONS
        .iter()
        .map(|(name, value)| format!("--opt {name}={value}"))
        .collect();
    for (config, extra) in [(common::scenarios::seed_config(), ""), (with_own, " --opt mu_strategy=adaptive")] {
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
