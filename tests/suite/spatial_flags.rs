//! The 2D flags a 3D run takes as a 2D run does, through the binary: `--print-config` (whose
//! output solves the identical problem, byte for byte), `--check` (every check of a run, nothing
//! written), `--compare` with the 3D columns (`--tol` per column, `--compare-report`, exit 3 on a
//! mismatch, exit 2 for a reference without the 3D columns) and `--strict`.

use crate::common::harness::{Sandbox, json};
use crate::common::scenarios::config;

/// `plan --config pillar_3d.toml ARGS` in the sandbox.
fn pillar(sandbox: &Sandbox, args: &[&str]) -> crate::common::harness::Run {
    let pillar = config("pillar_3d");
    let mut all = vec!["--config", pillar.as_str()];
    all.extend_from_slice(args);
    let run = sandbox.plan(&all);
    run.expect_no_panic();
    run
}

/// The printed config, moved to another directory, solves the same problem: the CSV is the same
/// byte for byte and the summary's numbers are the same, with and without a warm start (printed
/// as its absolute path) and settings away from their defaults.
#[test]
fn a_printed_3d_config_solves_the_identical_problem() {
    let sandbox = Sandbox::new();
    sandbox.plan(&["--config", &config("pillar_3d"), "-q", "--out", "seed.csv"]).expect_code(0);
    for sets in [
        vec![],
        vec!["--set", "weights.scale=per-second", "--set", "initial_guess.strategy=multi-start"],
        vec!["--init", "seed.csv", "--set", "goal.tolerance=0.01", "--set", "export.yaw=0.5"],
    ] {
        let mut print = sets.clone();
        print.push("--print-config");
        let run = pillar(&sandbox, &print);
        run.expect_code(0);
        let text = run.stdout_string();
        assert!(text.contains("\n[start]\nposition = [0.0, 0.0, 1.0]\n"), "{text}");
        std::fs::create_dir_all(sandbox.path().join("elsewhere")).unwrap();
        sandbox.write("elsewhere/r.toml", &text);
        let mut direct = sets.clone();
        direct.extend(["-q", "--out", "a.csv", "--summary", "a.json"]);
        pillar(&sandbox, &direct).expect_code(0);
        sandbox
            .plan(&["--config", "elsewhere/r.toml", "-q", "--out", "b.csv", "--summary", "b.json"])
            .expect_code(0)
            .expect_no_panic();
        assert_eq!(sandbox.read("a.csv"), sandbox.read("b.csv"), "{sets:?}: the same CSV byte for byte");
        let (a, b) = (sandbox.json("a.json"), sandbox.json("b.json"));
        for key in ["cost", "iterations", "path_clearance", "terminal_position_error", "goal_tolerance", "starts"] {
            assert_eq!(a[key], b[key], "{sets:?}: {key}");
        }
        // Printing the printed config gives it back (but for the name in its first line).
        let again = sandbox.plan(&["--config", "elsewhere/r.toml", "--print-config"]);
        again.expect_code(0);
        let body = |t: &str| t.lines().skip(1).map(str::to_string).collect::<Vec<_>>();
        assert_eq!(body(&again.stdout_string()), body(&text), "{sets:?}");
    }
    // As in 2D, --print-config takes no output flags: exit 2, nothing written.
    let before = sandbox.entries();
    pillar(&sandbox, &["--print-config", "--out", "never.csv"]).expect_code(2);
    assert_eq!(sandbox.entries(), before);
}

/// --check runs every check a 3D run makes before solving and writes nothing: exit 0 with the
/// OK line, or exit 2 for an unwritable output, an option Ipopt rejects, a reference without the
/// 3D columns, a --tol column the trajectory lacks, an output that is an input.
#[test]
fn check_in_3d_finds_what_a_run_would_and_writes_nothing() {
    let sandbox = Sandbox::new();
    sandbox.write("planar.csv", "k,t,px,py,vx,vy,ax,ay\n0,0,0,0,0,0,1,1\n");
    let run = pillar(&sandbox, &["--check", "--out", "p.csv", "--summary", "s.json", "--plot", "p.svg"]);
    run.expect_code(0).expect_stderr_contains("pillar_3d.toml: OK (N = 20, 1 obstacle)");
    pillar(&sandbox, &["--check", "-q"]).expect_code(0);
    for (args, says) in [
        (&["--out", "missing/p.csv"][..], "the trajectory"),
        (&["--set", "solver.ipopt.bogus_option=1"], "bogus_option"),
        (&["--compare", "planar.csv"], "lacks columns pz, vz, az"),
        (&["--compare", "missing.csv"], "--compare"),
        (&["--compare", "planar.csv", "--tol", "qz=1"], "`qz` is not a column"),
        (&["--out", "planar.csv", "--compare", "planar.csv"], "--out"),
        (&["--sample-dt", "1e-9"], "--sample-dt"),
    ] {
        let mut all = vec!["--check"];
        all.extend_from_slice(args);
        pillar(&sandbox, &all).expect_code(2).expect_stderr_contains(says).expect_stderr_lacks("OK");
        assert_eq!(sandbox.entries(), ["planar.csv"], "{args:?}");
    }
}

/// --compare in 3D compares every px..az cell of what is written: its own output passes (exit 0,
/// the summary's `compare` with the nine columns), a cell off by more than --tol is exit 3 with
/// the outputs still written and the cell in --compare-report, a per-column --tol lets it pass,
/// another grid is a mismatch (exit 3), and a 2D reference or a 3D --tol column in a 2D run is
/// exit 2 with nothing written.
#[test]
fn compare_in_3d_checks_every_cell_of_the_3d_csv() {
    let sandbox = Sandbox::new();
    pillar(&sandbox, &["-q", "--out", "ref.csv"]).expect_code(0);
    let run = pillar(&sandbox, &["--compare", "ref.csv", "--out", "t.csv", "--summary", "s.json", "--strict"]);
    run.expect_code(0).expect_stderr_contains("--compare ref.csv: passed (189 cells;");
    let c = &sandbox.json("s.json")["compare"];
    assert_eq!(
        (c["passed"].as_bool(), c["cells_compared"].as_u64(), c["rows"].as_u64()),
        (Some(true), Some(189), Some(21))
    );
    let columns: Vec<&String> = c["tolerance"].as_object().unwrap().keys().collect();
    assert_eq!(columns.len(), 9);
    assert!(columns.iter().any(|c| *c == "pz") && columns.iter().any(|c| *c == "az"), "{columns:?}");

    // pz at k = 4 moved by 1e-3: one failing cell, named in stderr, the summary and the report.
    let text = sandbox.read_string("ref.csv");
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[5].split(',').map(str::to_string).collect();
    let pz: f64 = cells[4].parse().unwrap();
    cells[4] = format!("{:?}", pz + 1e-3);
    lines[5] = cells.join(",");
    sandbox.write("moved.csv", lines.join("\n") + "\n");
    let args = ["--compare", "moved.csv", "--out", "t.csv", "--summary", "s.json", "--compare-report", "r.csv", "-q"];
    let run = pillar(&sandbox, &args);
    run.expect_code(3).expect_stderr_contains("1 of 189 cells fail").expect_stderr_contains("column pz at k = 4");
    let s = sandbox.json("s.json");
    assert_eq!((s["exit_code"].as_u64(), s["compare"]["worst_failure"]["column"].as_str()), (Some(3), Some("pz")));
    assert_eq!(sandbox.read("t.csv"), sandbox.read("ref.csv"), "the trajectory is still written");
    let report = sandbox.read_string("r.csv");
    let report: Vec<&str> = report.lines().collect();
    assert_eq!(report[0], "k,t,column,computed,reference,difference,allowed");
    assert_eq!(report.len(), 2);
    assert!(report[1].starts_with("4,1.0,pz,"), "{report:?}");
    let mut loose = args.to_vec();
    loose.extend(["--tol", "pz=2e-3"]);
    pillar(&sandbox, &loose).expect_code(0);
    assert_eq!(sandbox.read_string("r.csv"), "k,t,column,computed,reference,difference,allowed\n");

    // The dense rows are what is compared with --sample-dt: the knots are another grid.
    pillar(&sandbox, &["-q", "--sample-dt", "0.1", "--out", "dense.csv"]).expect_code(0);
    pillar(&sandbox, &["-q", "--sample-dt", "0.1", "--compare", "dense.csv", "--out", "t.csv"]).expect_code(0);
    pillar(&sandbox, &["--compare", "dense.csv", "--out", "t.csv"])
        .expect_code(3)
        .expect_stderr_contains("the reference has 51 rows");

    // A 2D reference lacks the 3D columns: malformed, exit 2, nothing new written.
    sandbox.plan(&["--config", &config("default"), "-q", "--out", "planar.csv"]).expect_code(0);
    let before = sandbox.snapshot();
    let run = pillar(&sandbox, &["--compare", "planar.csv", "--out", "t.csv", "--compare-report", "r2.csv"]);
    run.expect_code(2)
        .expect_stderr_contains("--compare: reference")
        .expect_stderr_contains("lacks columns pz, vz, az");
    // A 2D run has no pz to give a tolerance.
    let run = sandbox.plan(&[
        "--config",
        &config("default"),
        "--compare",
        "planar.csv",
        "--tol",
        "pz=1e-3",
        "--out",
        "t2.csv",
    ]);
    run.expect_code(2).expect_stderr_contains("no column pz");
    assert_eq!(sandbox.snapshot(), before, "nothing written on exit 2");
}

/// --strict in 3D is --require-clearance 0 and --require-goal: a path through the pillar or a
/// missed goal is exit 4 naming --strict (the outputs written, the summary's exit_code 4), a
/// negative --require-clearance does not loosen it, and a clean plan passes.
#[test]
fn strict_in_3d_requires_a_clear_path_and_the_goal() {
    let sandbox = Sandbox::new();
    pillar(&sandbox, &["--strict", "-q", "--out", "t.csv"]).expect_code(0);
    // Without the obstacle weight the path goes through the pillar.
    let through = ["--set", "weights.obstacle=0", "--out", "t.csv", "--summary", "s.json"];
    // As in 2D: the collision is named with its obstacle, depth, segment, time and position.
    pillar(&sandbox, &through)
        .expect_code(0)
        .expect_stderr_contains("the exact path enters obstacle 0 by 0.5455 m (segment 9, t = 2.352 s, at (4.5455, 0.4545, 1.2273)); it collides");
    let mut strict = through.to_vec();
    strict.push("--strict");
    pillar(&sandbox, &strict)
        .expect_code(4)
        .expect_stderr_contains("--strict: the exact path enters an obstacle by 0.5455 m (obstacle 0, t = 2.352 s)");
    assert_eq!(sandbox.json("s.json")["exit_code"], 4);
    assert!(sandbox.exists("t.csv"));
    strict.extend(["--require-clearance", "-100"]);
    pillar(&sandbox, &strict).expect_code(4).expect_stderr_contains("--strict:");
    // A tiny terminal weight leaves the goal missed.
    let missed = ["--set", "weights.terminal=0.01", "--strict", "-q", "--out", "t.csv", "--summary", "s.json"];
    // With the numbers, as in 2D: the summary's terminal errors (over 6 m and 1 m/s).
    let run = pillar(&sandbox, &missed);
    let s = json(&sandbox.read("s.json"));
    let (p, v) = (s["terminal_position_error"].as_f64().unwrap(), s["terminal_velocity_error"].as_f64().unwrap());
    assert!(p > 6.0 && v > 1.0, "{p} m, {v} m/s");
    run.expect_code(4)
        .expect_stderr_contains(&format!("--strict: the goal was missed by {p:.6} m (goal.tolerance = 0.05 m)"))
        .expect_stderr_contains(&format!("--strict: the goal velocity was missed by {v:.6} m/s"));
    assert_eq!((s["goal_reached"].as_bool(), s["exit_code"].as_u64()), (Some(false), Some(4)));
}
