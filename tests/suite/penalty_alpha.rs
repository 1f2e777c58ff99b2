//! The `penalty.alpha` guard rail through the real binary (issue 8 C12): a config warning when α
//! makes the softplus penalty leak far outside the obstacles or vanish between samples, with the
//! numbers, on stderr and in the summary; none for the seed's α = 10.

use crate::common::harness::*;

/// Runs the seed config with `--set` overrides; returns the run and the summary's warnings.
fn seed_with(sets: &[&str]) -> (Run, Vec<String>) {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/default.toml");
    let mut args = vec!["--config".to_string(), config.to_str().unwrap().to_string()];
    for s in sets {
        args.extend(["--set".to_string(), s.to_string()]);
    }
    args.extend(["--out".into(), sandbox.file("out.csv"), "--summary".into(), sandbox.file("run.json")]);
    let run = sandbox.plan(&args);
    let summary = json(&sandbox.read("run.json"));
    let warnings = summary["warnings"]
        .as_array()
        .expect("warnings array")
        .iter()
        .map(|w| w.as_str().expect("warning string").to_string())
        .collect();
    (run, warnings)
}

fn alpha_warnings(warnings: &[String]) -> Vec<&String> {
    warnings.iter().filter(|w| w.contains("penalty.alpha")).collect()
}

/// An independent evaluation of the leak figure for the seed block at α = 0.1: the softplus
/// written directly as ln(1 + e^{αz})/α, 1.35 m (its smaller half-size) right of the block.
fn seed_leak_percent(alpha: f64) -> f64 {
    let s = |z: f64| (1.0 + (alpha * z).exp()).ln() / alpha;
    100.0 * s(6.2 + 1.35 - 3.5) * s(-1.35) / (s(1.35) * s(1.35))
}

#[test]
fn alpha_0_1_warns_that_the_penalty_leaks_with_the_numbers() {
    let (run, warnings) = seed_with(&["penalty.alpha=0.1"]);
    run.expect_code(0).expect_no_panic();
    let alpha = alpha_warnings(&warnings);
    assert_eq!(alpha.len(), 1, "{warnings:#?}");
    let w = alpha[0];
    let percent = format!("{:.3} %", seed_leak_percent(0.1));
    for needed in [
        "penalty.alpha = 0.1",
        "too soft",
        "obstacle 0",
        "L = 1.350 m",
        percent.as_str(),
        "α·L = 0.135",
        "4.24",
        "3.144",
    ] {
        assert!(w.contains(needed), "warning lacks `{needed}`: {w}");
    }
    assert!(w.starts_with(repo_file("configs/default.toml").to_str().unwrap()), "names the file: {w}");
    run.expect_stderr_contains(&format!("plan: warning: {w}"));
}

#[test]
fn alpha_100_warns_that_the_penalty_vanishes_between_samples() {
    let (run, warnings) = seed_with(&["penalty.alpha=100"]);
    run.expect_code(0).expect_no_panic();
    let alpha = alpha_warnings(&warnings);
    assert_eq!(alpha.len(), 1, "{warnings:#?}");
    let w = alpha[0];
    // |(10, 8)| / 20 steps = 0.6403 m between samples; 100 × 0.6403 = 64.03.
    let spacing = (10f64.hypot(8.0)) / 20.0;
    for needed in [
        "penalty.alpha = 100".to_string(),
        "too sharp".into(),
        "1/α = 0.0100 m".into(),
        format!("{spacing:.4} m apart"),
        format!("α × spacing = {:.3} > 10", 100.0 * spacing),
        format!("at most {:.3}", 10.0 / spacing),
        "penalty.samples_per_step to at least 7".into(),
        "penalty.ensure_clearance".into(),
    ] {
        assert!(w.contains(&needed), "warning lacks `{needed}`: {w}");
    }
    run.expect_stderr_contains(&format!("plan: warning: {w}"));
}

/// The warning is about the real danger: at α = 100 the seed's path does cut into the block.
#[test]
fn alpha_100_path_really_enters_the_block() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/default.toml");
    sandbox
        .plan(&[
            "--config",
            config.to_str().unwrap(),
            "--set",
            "penalty.alpha=100",
            "-q",
            "--out",
            "o.csv",
            "--summary",
            "s.json",
        ])
        .expect_code(0);
    let summary = json(&sandbox.read("s.json"));
    let clearance = summary["path_clearance"].as_f64().expect("path_clearance");
    assert!(clearance < -0.1, "path clearance {clearance}");
}

#[test]
fn seed_alpha_10_does_not_warn() {
    let (run, warnings) = seed_with(&[]);
    run.expect_code(0).expect_stderr_lacks("penalty.alpha");
    assert!(warnings.is_empty(), "{warnings:#?}");
}

/// With penalty.ensure_clearance the exact path is checked and refined, so the vanish warning
/// would only be noise; the leak warning stays (refinement cannot undo a blurred penalty).
#[test]
fn ensure_clearance_silences_only_the_vanish_warning() {
    let (run, warnings) = seed_with(&["penalty.alpha=100", "penalty.ensure_clearance=0.05"]);
    run.expect_stderr_lacks("too sharp");
    assert!(alpha_warnings(&warnings).is_empty(), "{warnings:#?}");
    let (_, warnings) = seed_with(&["penalty.alpha=0.1", "penalty.ensure_clearance=0.05"]);
    assert_eq!(alpha_warnings(&warnings).len(), 1, "{warnings:#?}");
}

/// More samples per step shrink the spacing: α = 20 warns with 1 sample, not with 2.
#[test]
fn samples_per_step_enter_the_vanish_criterion() {
    let (_, one) = seed_with(&["penalty.alpha=20"]);
    assert_eq!(alpha_warnings(&one).len(), 1, "{one:#?}");
    let (_, two) = seed_with(&["penalty.alpha=20", "penalty.samples_per_step=2"]);
    assert!(alpha_warnings(&two).is_empty(), "{two:#?}");
}

#[test]
fn a_huge_goal_reports_the_true_sample_spacing_not_inf() {
    let sandbox = Sandbox::new();
    let config = repo_file("configs/default.toml");
    let run = sandbox.plan(&["--config", config.to_str().unwrap(), "--set", "goal.position=[1e200,0]", "--check"]);
    run.expect_code(0).expect_no_panic();
    // |goal − start| / (steps × samples) = 1e200 / 20, computed here in plain arithmetic.
    let spacing = 1e200 / 20.0;
    run.expect_stderr_contains(&format!("about {spacing:.4e} m apart")).expect_stderr_lacks("inf m apart");
}
