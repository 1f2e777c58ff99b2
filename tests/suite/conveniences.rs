//! The conveniences (`--check`, `--print-config`, `--config -`), `-q` against `solver.print_level`,
//! plain messages for common mistakes, usage errors in plan's own form, and
//! `goal.velocity_tolerance`.

use crate::common::harness::*;
use crate::common::scenarios::config;

const CONFIGS: [&str; 5] = ["default", "two_obstacles", "other_goal", "corner_cut", "homotopy"];

/// A config without obstacles (the seed otherwise).
const NO_OBSTACLES: &str = "[horizon]\nsteps = 20\ndt = 0.25\n[start]\nposition = [0.0, 0.0]\n[goal]\nposition = [10.0, 8.0]\n\
[limits]\nmax_accel = 3.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n";

/// A usage error: exit 2, nothing on stdout, the first stderr line `plan: error: …` naming
/// `names`, at most a `Usage:` line and a `--help` pointer after it.
fn assert_usage_error(run: &Run, names: &[&str]) {
    run.expect_code(2).expect_no_panic();
    assert!(run.stdout.is_empty(), "usage errors write nothing on stdout\n{run:?}");
    let lines = run.stderr_lines();
    assert!(!lines.is_empty() && lines.len() <= 4, "one message line, then at most a tip, Usage and a hint\n{run:?}");
    assert!(lines[0].starts_with("plan: error: "), "first line is not `plan: error: …`\n{run:?}");
    for name in names {
        assert!(lines[0].contains(name), "the message line does not name `{name}`\n{run:?}");
    }
    for later in &lines[1..] {
        assert!(
            later.starts_with("Usage: ") || later.starts_with("For more information") || later.starts_with("tip: "),
            "unexpected extra line `{later}`\n{run:?}"
        );
    }
}

/// The longest run of consecutive ASCII digits in `text`.
fn longest_digit_run(text: &str) -> usize {
    text.split(|c: char| !c.is_ascii_digit()).map(str::len).max().unwrap_or(0)
}

// ------------------------------------------------------------------------------------------------
// --check
// ------------------------------------------------------------------------------------------------

#[test]
fn check_validates_everything_and_writes_nothing() {
    let sandbox = Sandbox::new();
    let args = ["--config", &config("default"), "--check", "--out", "t.csv", "--summary", "s.json", "--plot", "p.svg"];
    let run = sandbox.plan(&args);
    run.expect_code(0).expect_no_panic();
    assert_eq!(run.stderr, format!("plan: {}: OK (N = 20, 1 obstacle)\n", config("default")), "{run:?}");
    assert!(run.stdout.is_empty(), "{run:?}");
    assert!(sandbox.entries().is_empty(), "--check left files behind: {:?}", sandbox.entries());
    assert!(run.elapsed.as_secs_f64() < 30.0, "--check must not solve");
    // Plural, and -q prints nothing.
    let two = sandbox.plan(&["--config", &config("two_obstacles"), "--check"]);
    two.expect_code(0).expect_stderr_contains("OK (N = 20, 2 obstacles)");
    let quiet = sandbox.plan(&["--config", &config("default"), "--check", "-q", "--out", "t.csv"]);
    quiet.expect_code(0);
    assert_eq!(quiet.stderr, "", "{quiet:?}");
    assert!(sandbox.entries().is_empty(), "{:?}", sandbox.entries());
}

#[test]
fn check_exits_2_on_whatever_a_run_would_refuse() {
    let sandbox = Sandbox::new();
    sandbox.write("bad_ref.csv", "k,t\n0,0\n");
    let seed = config("default");
    let cases: [(&[&str], &str); 6] = [
        (&["--out", "nodir/t.csv"], "nodir/t.csv"),
        (&["--summary", "nodir/s.json"], "nodir/s.json"),
        (&["--compare", "bad_ref.csv"], "bad_ref.csv"),
        (&["--init", "missing.csv"], "missing.csv"),
        (&["--set", "horizon.dt=-1"], "horizon.dt"),
        (&["--sample-dt", "1e-9"], "--sample-dt"),
    ];
    for (extra, named) in cases {
        let mut args = vec!["--config", seed.as_str(), "--check"];
        args.extend_from_slice(extra);
        let run = sandbox.plan(&args);
        run.expect_code(2).expect_no_panic().expect_stderr_contains("plan: error: ").expect_stderr_contains(named);
        run.expect_stderr_lacks(": OK (");
    }
    let entries = sandbox.entries();
    assert_eq!(entries, vec!["bad_ref.csv".to_string()], "nothing else may be created");
}

/// `--check` refuses the Ipopt options a run refuses (exit 2, the same message), and says OK to
/// the ones a run accepts, without a solve (no trace line) and without writing anything.
#[test]
fn check_refuses_the_ipopt_options_a_run_refuses() {
    let sandbox = Sandbox::new();
    let seed = config("default");
    for (set, named) in [
        ("solver.ipopt.linear_solver=\"ma27\"", "linear_solver"),
        ("solver.ipopt.mu_init=-1", "mu_init"),
        ("solver.ipopt.bogus=1", "bogus"),
    ] {
        let run = sandbox.plan(&["--config", &seed, "-q", "--set", set, "--out", "t.csv"]);
        run.expect_code(2).expect_stderr_contains(named);
        let trace = tempfile::tempdir().unwrap();
        let trace_file = trace.path().join("solves");
        let check = sandbox.plan_env(
            &["--config", &seed, "--check", "--set", set, "--out", "t.csv"],
            &[("PLAN_TRACE_SOLVES", trace_file.to_str().unwrap())],
        );
        check.expect_code(2).expect_no_panic().expect_stderr_lacks(": OK (");
        assert_eq!(check.stderr, run.stderr, "--check and a run give the same error for {set}");
        assert!(!trace_file.exists(), "--check started a solve");
    }
    let ok = sandbox.plan(&["--config", &seed, "--check", "--set", "solver.ipopt.mu_strategy=adaptive"]);
    ok.expect_code(0).expect_stderr_contains(": OK (");
    assert_eq!(ok.stderr.lines().count(), 1, "the probe prints nothing of Ipopt's\n{ok:?}");
    assert!(sandbox.entries().is_empty(), "{:?}", sandbox.entries());
}

// ------------------------------------------------------------------------------------------------
// --print-config
// ------------------------------------------------------------------------------------------------

/// `plan --print-config > r.toml; plan --config r.toml` gives the original CSV byte for byte.
fn assert_round_trip(sandbox: &Sandbox, name: &str, extra: &[&str]) {
    let mut print = vec!["--config".to_string(), config(name), "--print-config".into()];
    print.extend(extra.iter().map(|s| s.to_string()));
    let printed = sandbox.plan(&print);
    printed.expect_code(0).expect_no_panic();
    let text = printed.stdout_string();
    // A different directory from the original: nothing may depend on where the file is.
    let resolved = sandbox.write(&format!("printed/{name}.toml"), &text);

    let mut original =
        vec!["--config".to_string(), config(name), "--out".into(), sandbox.file("original.csv"), "-q".into()];
    original.extend(extra.iter().map(|s| s.to_string()));
    sandbox.plan(&original).expect_code(0);
    sandbox.plan(&["--config", &resolved, "--out", &sandbox.file("again.csv"), "-q"]).expect_code(0);
    assert_eq!(
        sandbox.read("again.csv"),
        sandbox.read("original.csv"),
        "{name} {extra:?}: the printed config solves a different problem\n{text}"
    );
    // Printing the printed config again gives the same text (but for the line naming the source).
    let again = sandbox.plan(&["--config", &resolved, "--print-config"]);
    again.expect_code(0);
    let body = |t: &str| t.lines().skip(1).map(String::from).collect::<Vec<_>>();
    assert_eq!(body(&again.stdout_string()), body(&text), "{name} {extra:?}: --print-config is not idempotent");
}

#[test]
fn print_config_round_trips_every_shipped_config() {
    let sandbox = Sandbox::new();
    for name in CONFIGS {
        assert_round_trip(&sandbox, name, &[]);
    }
}

#[test]
fn print_config_round_trips_overrides_ipopt_options_and_a_warm_start() {
    let sandbox = Sandbox::new();
    sandbox.plan(&["--config", &config("default"), "--out", &sandbox.file("warm.csv"), "-q"]).expect_code(0);
    let warm = sandbox.file("warm.csv");
    assert_round_trip(
        &sandbox,
        "default",
        &[
            "--set",
            "weights.obstacle=250",
            "--set",
            "goal.position=[9,7]",
            "--set",
            "limits.max_accel=[2.5,3]",
            "--set",
            "solver.ipopt.mu_strategy=adaptive",
            "--set",
            "solver.ipopt.mumps_scaling=2",
            "--set",
            "solver.ipopt.bound_push=0.001",
            "--set",
            "penalty.samples_per_step=2",
        ],
    );
    assert_round_trip(&sandbox, "default", &["--init", &warm, "--set", "initial_guess.strategy=multi-start"]);
    assert_round_trip(
        &sandbox,
        "other_goal",
        &["--set", "solver.formulation=single-shooting", "--set", "penalty.ensure_clearance=0.05"],
    );
}

#[test]
fn print_config_fills_in_defaults_and_lists_plans_ipopt_options() {
    let sandbox = Sandbox::new();
    sandbox.write("sub/init.csv", sandbox_csv(&sandbox));
    // A relative from_csv in a config in sub/ is printed as the absolute path it resolved to.
    let cfg = sandbox.write("sub/c.toml", format!("{NO_OBSTACLES}[initial_guess]\nfrom_csv = \"init.csv\"\n"));
    let run = sandbox.plan(&["--config", &cfg, "--print-config"]);
    run.expect_code(0);
    assert_eq!(run.stderr, "", "{run:?}");
    let text = run.stdout_string();
    let absolute = std::fs::canonicalize(sandbox.path().join("sub/init.csv")).unwrap();
    let line_of = |key: &str| {
        let line = text.lines().find(|l| l.starts_with(key)).unwrap_or_else(|| panic!("no `{key}` in\n{text}"));
        line.to_string()
    };
    let from_csv = line_of("from_csv = ");
    let printed_path: String = toml::from_str::<toml::Table>(&from_csv).unwrap()["from_csv"].as_str().unwrap().into();
    assert!(std::path::Path::new(&printed_path).is_absolute(), "{from_csv}");
    assert_eq!(std::fs::canonicalize(&printed_path).unwrap(), absolute);
    let parsed: toml::Table = toml::from_str(&text).unwrap_or_else(|e| panic!("not TOML ({e}):\n{text}"));
    assert_eq!(parsed["goal"]["velocity"].as_array().unwrap().len(), 2, "{text}");
    assert_eq!(parsed["goal"]["tolerance"].as_float(), Some(0.05));
    assert_eq!(parsed["goal"]["velocity_tolerance"].as_float(), Some(0.05));
    assert_eq!(parsed["penalty"]["alpha"].as_float(), Some(10.0));
    assert_eq!(parsed["penalty"]["samples_per_step"].as_integer(), Some(1));
    assert_eq!(parsed["initial_guess"]["strategy"].as_str(), Some("bang-bang"));
    assert_eq!(parsed["solver"]["max_iter"].as_integer(), Some(1000));
    assert_eq!(parsed["solver"]["tol"].as_float(), Some(1e-8));
    assert_eq!(parsed["solver"]["print_level"].as_integer(), Some(0));
    assert_eq!(parsed["solver"]["formulation"].as_str(), Some("multiple-shooting"));
    assert!(parsed.get("obstacles").is_none(), "{text}");
    for (name, value) in plan::solver::options::DEFAULT_IPOPT_OPTIONS {
        assert!(
            text.contains(&format!("# {name} = {value}\n")),
            "plan's default `{name} = {value}` is not listed\n{text}"
        );
    }
    // Each listed default, uncommented, is accepted in [solver.ipopt].
    let pinned = text.replace("# mumps_mem_percent = 5\n", "mumps_mem_percent = 5\n");
    let pinned = sandbox.write("pinned.toml", pinned);
    sandbox.plan(&["--config", &pinned, "--check", "-q"]).expect_code(0);
}

/// A valid plan CSV for the no-obstacle config's horizon (N = 20, dt = 0.25).
fn sandbox_csv(sandbox: &Sandbox) -> Vec<u8> {
    let cfg = sandbox.write("seed_no_obstacles.toml", NO_OBSTACLES);
    let run = sandbox.plan(&["--config", &cfg, "-q"]);
    run.expect_code(0);
    run.stdout
}

#[test]
fn print_config_solves_and_writes_nothing_and_refuses_output_flags() {
    let sandbox = Sandbox::new();
    let run = sandbox.plan(&["--config", &config("default"), "--print-config", "--summary-less-typo"]);
    assert_usage_error(&run, &["--summary-less-typo"]);
    for flag in ["--out", "--summary", "--plot", "--compare"] {
        let run = sandbox.plan(&["--config", &config("default"), "--print-config", flag, "x"]);
        assert_usage_error(&run, &["--print-config", flag]);
    }
    let run = sandbox.plan(&["--config", &config("default"), "--print-config", "--check"]);
    assert_usage_error(&run, &["--print-config", "--check"]);
    // A bad config is still an error.
    let run = sandbox.plan(&["--config", &config("default"), "--print-config", "--set", "horizon.steps=0"]);
    run.expect_code(2).expect_stderr_contains("horizon.steps");
    assert!(run.stdout.is_empty());
    assert!(sandbox.entries().is_empty(), "{:?}", sandbox.entries());
}

// ------------------------------------------------------------------------------------------------
// --config -
// ------------------------------------------------------------------------------------------------

#[test]
fn config_from_standard_input_solves_the_same_problem() {
    let sandbox = Sandbox::new();
    let text = std::fs::read(config("default")).unwrap();
    let from_file = sandbox.plan(&["--config", &config("default"), "-q"]);
    let from_stdin = sandbox.plan_stdin(&["--config", "-", "-q"], &text);
    from_stdin.expect_code(0);
    assert_eq!(from_stdin.stdout, from_file.stdout, "{from_stdin:?}");
    let check = sandbox.plan_stdin(&["--config", "-", "--check"], &text);
    check.expect_code(0);
    assert_eq!(check.stderr, "plan: <stdin>: OK (N = 20, 1 obstacle)\n");
}

#[test]
fn config_from_standard_input_names_it_stdin_and_resolves_paths_against_the_working_directory() {
    let sandbox = Sandbox::new();
    let bad = sandbox.plan_stdin(&["--config", "-"], b"[horizon]\nsteps = -3\n");
    bad.expect_code(2).expect_stderr_contains("plan: error: <stdin>: horizon.steps (line 2, column 9)");
    let not_toml = sandbox.plan_stdin(&["--config", "-"], b"[horizon\n");
    not_toml.expect_code(2).expect_stderr_contains("plan: error: <stdin>: TOML syntax error");
    let empty = sandbox.plan_stdin(&["--config", "-"], b"");
    empty.expect_code(2).expect_stderr_contains("plan: error: <stdin>");
    let binary = sandbox.plan_stdin(&["--config", "-"], &[0xff, 0xfe, 0x00]);
    binary.expect_code(2).expect_stderr_contains("<stdin> is not UTF-8");

    // initial_guess.from_csv = "init.csv" in a config on stdin is ./init.csv.
    sandbox.write("init.csv", sandbox_csv(&sandbox));
    let text = format!("{NO_OBSTACLES}[initial_guess]\nfrom_csv = \"init.csv\"\n");
    let run = sandbox.plan_stdin(&["--config", "-", "--print-config"], text.as_bytes());
    run.expect_code(0);
    let want = toml::Value::String(sandbox.path().join("init.csv").display().to_string()).to_string();
    assert!(run.stdout_string().contains(&format!("from_csv = {want}\n")), "{run:?}");
    let inside = format!("{NO_OBSTACLES}[initial_guess]\nfrom_csv = \"missing.csv\"\n");
    let missing = sandbox.plan_stdin(&["--config", "-"], inside.as_bytes());
    missing
        .expect_code(2)
        .expect_stderr_contains("<stdin>: initial_guess.from_csv")
        .expect_stderr_contains("missing.csv");
}

// ------------------------------------------------------------------------------------------------
// -q against solver.print_level; usage errors in plan's form
// ------------------------------------------------------------------------------------------------

#[test]
fn quiet_silences_ipopt_even_when_print_level_is_set() {
    let sandbox = Sandbox::new();
    let loud = sandbox.plan(&["--config", &config("default"), "--set", "solver.print_level=5", "--out", "a.csv"]);
    loud.expect_code(0).expect_stderr_contains("Ipopt");
    let quiet =
        sandbox.plan(&["--config", &config("default"), "--set", "solver.print_level=5", "-q", "--out", "b.csv"]);
    quiet.expect_code(0);
    assert_eq!(quiet.stderr, "", "-q promises nothing on stderr but errors{quiet:?}");
    assert_eq!(sandbox.read("a.csv"), sandbox.read("b.csv"), "the print level must not change the result");
}

#[test]
fn usage_errors_print_as_plan_error_and_exit_2() {
    let sandbox = Sandbox::new();
    let seed = config("default");
    let s = seed.as_str();
    assert_usage_error(&sandbox.plan(&["--config", s, "-q", "-v"]), &["--quiet", "--verbose"]);
    assert_usage_error(&sandbox.plan(&["--config", s, "--compare", "r.csv", "--tol", "-1"]), &["--tol", "-1"]);
    assert_usage_error(
        &sandbox.plan(&["--config", s, "--set", "weights.obstacle"]),
        &["--set", "weights.obstacle", "KEY=VALUE"],
    );
    assert_usage_error(&sandbox.plan(&["--config", s, "--set", "a..b=1"]), &["--set", "a..b=1"]);
    assert_usage_error(&sandbox.plan(&["--config", s, "--frobnicate"]), &["--frobnicate"]);
    assert_usage_error(&sandbox.plan::<&str>(&[]), &["--config"]);
    assert_usage_error(&sandbox.plan(&["--config", s, "--sample-dt", "0"]), &["--sample-dt"]);
    // The flag's own message is not repeated by clap's.
    let set = sandbox.plan(&["--config", s, "--set", "weights.obstacle"]);
    set.expect_stderr_lacks("--set weights.obstacle:");
    for flag in ["--help", "--version"] {
        let run = sandbox.plan(&[flag]);
        run.expect_code(0);
        assert!(!run.stdout.is_empty() && run.stderr.is_empty(), "{run:?}");
    }
}

// ------------------------------------------------------------------------------------------------
// Messages
// ------------------------------------------------------------------------------------------------

#[test]
fn integer_type_errors_say_non_negative_integer_not_u64() {
    let sandbox = Sandbox::new();
    for (set, key) in [
        ("horizon.steps=-1", "horizon.steps"),
        ("solver.max_iter=1.5", "solver.max_iter"),
        ("solver.print_level=-2", "solver.print_level"),
        ("penalty.samples_per_step=\"two\"", "penalty.samples_per_step"),
    ] {
        let run = sandbox.plan(&["--config", &config("default"), "--set", set]);
        run.expect_code(2).expect_stderr_contains(key).expect_stderr_contains("expected a non-negative integer");
        for internal in ["u64", "u32", "usize"] {
            run.expect_stderr_lacks(internal);
        }
    }
}

#[test]
fn a_bad_set_index_says_what_an_index_is() {
    let sandbox = Sandbox::new();
    let run = sandbox.plan(&["--config", &config("default"), "--set", "goal.position.-1=7"]);
    run.expect_code(2)
        .expect_stderr_contains("--set goal.position.-1=7: `-1` is not an index of the array goal.position")
        .expect_stderr_contains("a non-negative integer below its length")
        .expect_stderr_contains("it has 2 elements, goal.position.0 to goal.position.1")
        .expect_stderr_lacks("is not a table or an array");
    let run = sandbox.plan(&["--config", &config("default"), "--set", "obstacles.first.min=[1,2]"]);
    run.expect_code(2).expect_stderr_contains("`first` is not an index of the array obstacles");
}

#[test]
fn setting_an_obstacle_that_does_not_exist_says_how_to_add_one() {
    let sandbox = Sandbox::new();
    let cfg = sandbox.write("none.toml", NO_OBSTACLES);
    let run = sandbox.plan(&["--config", &cfg, "--set", "obstacles.0.min=[1,2]"]);
    run.expect_code(2)
        .expect_stderr_contains("--set obstacles.0.min=[1,2]: obstacles has no element 0")
        .expect_stderr_contains("it has 0 elements")
        .expect_stderr_contains("--set 'obstacles=[{min=[x,y],max=[x,y]}")
        .expect_stderr_lacks("invalid type: map");
    // A list that exists but is too short says the same, with its length.
    let run = sandbox.plan(&["--config", &config("default"), "--set", "obstacles.1.max=[1,2]"]);
    run.expect_code(2)
        .expect_stderr_contains("obstacles has no element 1")
        .expect_stderr_contains("it has 1 element, obstacles.0");
    // Suggested fix works.
    let fixed = sandbox.plan(&["--config", &cfg, "--set", "obstacles=[{min=[3.5,2.5],max=[6.2,5.5]}]", "--check"]);
    fixed.expect_code(0).expect_stderr_contains("1 obstacle");
}

#[test]
fn huge_numbers_print_in_exponent_form_in_human_lines() {
    let sandbox = Sandbox::new();
    let run = sandbox.plan(&["--config", &config("default"), "--set", "weights.obstacle=1e200", "--out", "o.csv"]);
    run.expect_no_panic();
    assert!(run.stderr.contains("plan: ") && run.stderr.contains("cost "), "{run:?}");
    assert!(longest_digit_run(&run.stderr) < 20, "a number is spelled out digit by digit\n{run:?}");
    let run = sandbox.plan(&["--config", &config("default"), "--set", "horizon.dt=-1e200"]);
    run.expect_code(2).expect_stderr_contains("horizon.dt").expect_stderr_contains("-1e200 is out of range");
    assert!(longest_digit_run(&run.stderr) < 20, "{run:?}");
    // A goal far away: the goal-missed warning and the summary lines stay short.
    let run = sandbox.plan(&[
        "--config",
        &config("default"),
        "--set",
        "goal.position=[1e12,0]",
        "--set",
        "obstacles=[]",
        "--out",
        "o.csv",
    ]);
    run.expect_no_panic();
    assert!(longest_digit_run(&run.stderr) < 20, "{run:?}");
}

#[test]
fn cost_terms_are_never_negative_zero() {
    let sandbox = Sandbox::new();
    // N = 1 has no smoothness pairs: the term is an empty sum.
    let run =
        sandbox.plan(&["--config", &config("default"), "--set", "horizon.steps=1", "--summary", "-", "--out", "o.csv"]);
    run.expect_code(0);
    let text = run.stdout_string();
    assert!(!text.contains("-0.0,") && !text.contains("-0.0\n"), "negative zero in the summary\n{text}");
    let summary = json(&run.stdout);
    let smoothness = summary["cost_terms"]["smoothness"].as_f64().unwrap();
    assert!(smoothness == 0.0 && smoothness.is_sign_positive(), "{smoothness:?}");
    run.expect_stderr_contains("smoothness 0.0000").expect_stderr_lacks("-0.0000");
}

// ------------------------------------------------------------------------------------------------
// goal.velocity_tolerance
// ------------------------------------------------------------------------------------------------

/// |v_N − v_goal| from the CSV's last row and the config's goal velocity (an oracle independent
/// of the summary's own computation).
fn velocity_error_from_csv(csv: &[u8], config_text: &str) -> f64 {
    let csv = Csv::parse(csv);
    let last = csv.rows.len() - 1;
    let (vx, vy) = (csv.numbers("vx")[last].unwrap(), csv.numbers("vy")[last].unwrap());
    let table: toml::Table = toml::from_str(config_text).unwrap();
    let goal_v = table["goal"].get("velocity").and_then(|v| v.as_array()).map_or([0.0, 0.0], |a| {
        let n = |i: usize| a[i].as_float().or(a[i].as_integer().map(|x| x as f64)).unwrap();
        [n(0), n(1)]
    });
    (vx - goal_v[0]).hypot(vy - goal_v[1])
}

#[test]
fn every_shipped_config_reaches_the_goal_velocity_under_the_default_tolerance() {
    let sandbox = Sandbox::new();
    for name in CONFIGS {
        let run =
            sandbox.plan(&["--config", &config(name), "--summary", &sandbox.file("s.json"), "--require-goal", "-q"]);
        run.expect_code(0);
        let summary = json(&sandbox.read("s.json"));
        let tolerance = summary["goal_velocity_tolerance"].as_f64().unwrap();
        assert_eq!(tolerance, 0.05, "{name}: the default");
        let error = velocity_error_from_csv(&run.stdout, &std::fs::read_to_string(config(name)).unwrap());
        let reported = summary["terminal_velocity_error"].as_f64().unwrap();
        assert!((error - reported).abs() <= 1e-12, "{name}: summary says {reported}, the CSV gives {error}");
        assert!(error <= tolerance / 10.0, "{name}: terminal velocity error {error} m/s is within 10x of the default");
        assert_eq!(summary["goal_reached"], true, "{name}");
    }
}

#[test]
fn goal_reached_requires_the_terminal_velocity_too() {
    let sandbox = Sandbox::new();
    // |a| <= 0.05 cannot reach the goal: with a huge position tolerance only the velocity decides.
    let weak = ["--set", "limits.max_accel=0.05", "--set", "goal.tolerance=100"];
    let mut args = vec!["--config".to_string(), config("default"), "--summary".into(), sandbox.file("s.json")];
    args.extend(weak.iter().map(|s| s.to_string()));
    let run = sandbox.plan(&args);
    run.expect_code(0);
    let s = json(&sandbox.read("s.json"));
    let error = s["terminal_velocity_error"].as_f64().unwrap();
    assert!(error > 0.05, "velocity error {error}");
    assert_eq!(s["goal_reached"], false);
    assert_eq!(s["goal_velocity_tolerance"].as_f64(), Some(0.05));
    let expected =
        format!("plan: warning: the goal velocity was missed by {error:.6} m/s (goal.velocity_tolerance = 0.05 m/s)");
    run.expect_stderr_contains(&expected).expect_stderr_lacks("goal was missed by");
    assert!(s["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("goal velocity was missed")));

    // --require-goal follows.
    let mut require = args.clone();
    require.push("--require-goal".into());
    sandbox
        .plan(&require)
        .expect_code(4)
        .expect_stderr_contains("plan: error: --require-goal: the goal velocity was missed by")
        .expect_stderr_lacks("the goal was missed by");
    let s = json(&sandbox.read("s.json"));
    let r = &s["requirements"]["goal_velocity"];
    assert_eq!(r["asked_by"], "--require-goal", "{s:#}");
    assert_eq!(
        (r["threshold"].as_f64(), r["measured"].as_f64(), r["unit"].as_str()),
        (Some(0.05), Some(error), Some("m/s"))
    );
    assert_eq!(r["held"], false);
    assert_eq!(s["requirements"]["goal"]["held"], true, "the position is within goal.tolerance = 100 m");

    // At exactly the achieved error the goal counts as reached.
    let mut at = require.clone();
    at.extend(["--set".to_string(), format!("goal.velocity_tolerance={error:?}")]);
    sandbox.plan(&at).expect_code(0).expect_stderr_lacks("missed");
    let below = f64::from_bits(error.to_bits() - 1);
    let mut under = require.clone();
    under.extend(["--set".to_string(), format!("goal.velocity_tolerance={below:?}")]);
    sandbox.plan(&under).expect_code(4);

    // Both missed: one message with both numbers.
    let both = sandbox.plan(&["--config", &config("default"), "--set", "limits.max_accel=0.05", "--out", "o.csv"]);
    both.expect_code(0)
        .expect_stderr_contains("plan: warning: the goal was missed by ")
        .expect_stderr_contains(" m (goal.tolerance = 0.05 m) and its velocity by ")
        .expect_stderr_contains(" m/s (goal.velocity_tolerance = 0.05 m/s)");
}

#[test]
fn goal_velocity_tolerance_must_be_a_non_negative_number() {
    let sandbox = Sandbox::new();
    for bad in ["-0.1", "nan", "\"fast\""] {
        let run = sandbox.plan(&["--config", &config("default"), "--set", &format!("goal.velocity_tolerance={bad}")]);
        run.expect_code(2).expect_stderr_contains("goal.velocity_tolerance");
    }
    let run = sandbox.plan(&["--config", &config("default"), "--set", "goal.velocity_tolerance=-0.1"]);
    run.expect_stderr_contains("it must be a speed in metres per second >= 0");
}
