//! `--compare` as a CI gate on references made by plan and by other tools (issue 14): per-column
//! and relative tolerances, the failure report, numpy/pandas references, another grid, dense
//! output, k-and-line messages, the warm-start reader's own errors, and the shipped references.

use crate::common::harness::*;
use crate::common::scenarios::seed_config as seed;

const HEADER: &str = TRAJECTORY_HEADER;

/// Solves the seed config into `name` in the sandbox and returns the CSV text.
fn solve_seed(sandbox: &Sandbox, name: &str) -> String {
    sandbox.plan(&["--config", &seed(), "-q", "--out", name]).expect_code(0);
    sandbox.read_string(name)
}

/// The CSV's lines split into fields (header included, line i of the file is `lines[i - 1]`).
fn fields(text: &str) -> Vec<Vec<String>> {
    text.lines().map(|l| l.split(',').map(String::from).collect()).collect()
}

fn unfields(lines: &[Vec<String>]) -> String {
    lines.iter().map(|f| f.join(",")).collect::<Vec<_>>().join("\n") + "\n"
}

/// Column index in plan's header.
fn col(name: &str) -> usize {
    HEADER.split(',').position(|c| c == name).unwrap()
}

/// `text` with the cell (k, column) replaced by `value` (data row k is line k + 2).
fn with_cell(text: &str, k: usize, column: &str, value: &str) -> String {
    let mut lines = fields(text);
    assert_eq!(lines[k + 1][0], k.to_string());
    lines[k + 1][col(column)] = value.to_string();
    unfields(&lines)
}

fn cell(text: &str, k: usize, column: &str) -> f64 {
    Csv::parse(text.as_bytes()).numbers(column)[k].unwrap_or_else(|| panic!("row {k} `{column}` is empty"))
}

/// C's `%.18e`, as numpy.savetxt writes it: `1.500000000000000000e+00`, `nan`.
fn c_exp(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    let s = format!("{x:.18e}");
    let (mantissa, exponent) = s.split_once('e').unwrap();
    let e: i32 = exponent.parse().unwrap();
    format!("{mantissa}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
}

/// Python's float repr, as pandas.to_csv writes it (`1e-05`, `4.1e-32`, `0.25`).
fn py_repr(x: f64) -> String {
    let s = format!("{x:?}");
    match s.split_once('e') {
        Some((m, e)) => {
            let e: i32 = e.parse().unwrap();
            format!("{m}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
        }
        None => s,
    }
}

/// The rows of a plan CSV as numbers (NaN for empty fields).
fn numbers(text: &str) -> Vec<Vec<f64>> {
    let csv = Csv::parse(text.as_bytes());
    (0..csv.rows.len()).map(|k| csv.row(k)).collect()
}

/// What `np.savetxt(f, a, delimiter=",", header="k,t,px,py,vx,vy,ax,ay")` writes for the array.
fn numpy_savetxt(text: &str) -> String {
    let mut out = format!("# {HEADER}\n");
    for row in numbers(text) {
        out += &(row.iter().map(|&x| c_exp(x)).collect::<Vec<_>>().join(",") + "\n");
    }
    out
}

/// What `df[["t","k","py","px","vx","vy","ax","ay","cost"]].to_csv(f)` writes for a DataFrame
/// with a RangeIndex, integer k, NaN controls (written empty) and an extra column.
fn pandas_to_csv(text: &str) -> String {
    let order = ["t", "k", "py", "px", "vx", "vy", "ax", "ay"];
    let mut out = format!(",{},cost\n", order.join(","));
    for (i, row) in numbers(text).iter().enumerate() {
        let mut f = vec![i.to_string()];
        for name in order {
            let x = row[col(name)];
            f.push(match name {
                "k" => (x as usize).to_string(),
                _ if x.is_nan() => String::new(),
                _ => py_repr(x),
            });
        }
        f.push(py_repr(0.5 * i as f64));
        out += &(f.join(",") + "\n");
    }
    out
}

/// Every value of a JSON tree: no null, numbers finite (jq reads null as passing `<= 1e-6`).
fn assert_no_null(value: &serde_json::Value, at: &str) {
    match value {
        serde_json::Value::Null => panic!("null at {at}"),
        serde_json::Value::Number(n) => assert!(n.as_f64().unwrap().is_finite(), "{at} = {n}"),
        serde_json::Value::Array(a) => a.iter().enumerate().for_each(|(i, v)| assert_no_null(v, &format!("{at}[{i}]"))),
        serde_json::Value::Object(o) => o.iter().for_each(|(k, v)| assert_no_null(v, &format!("{at}.{k}"))),
        _ => {}
    }
}

// 1. Per-column and relative tolerances; bad values are exit 2 naming the flag.
#[test]
fn tolerances_per_column_and_relative_decide_the_gate() {
    let sandbox = Sandbox::new();
    let out = solve_seed(&sandbox, "out.csv");
    let py = cell(&out, 5, "py");
    sandbox.write("ref.csv", with_cell(&out, 5, "py", &format!("{:?}", py + 5e-6)));
    let seed = seed();
    let gate = |extra: &[&str]| {
        let mut args = vec!["--config", seed.as_str(), "-q", "--compare", "ref.csv", "--out", "again.csv"];
        args.extend_from_slice(extra);
        sandbox.plan(&args)
    };
    gate(&[]).expect_code(3).expect_stderr_contains("column py at k = 5");
    gate(&["--tol", "px=1e-5"]).expect_code(3);
    gate(&["--tol", "py=1e-5"]).expect_code(0);
    gate(&["--tol", "1e-9,py=1e-5"]).expect_code(0);
    gate(&["--tol", "px=1e-6,py=1e-6,ax=1e-5,ay=1e-5"]).expect_code(3);
    // 1e-6 + rtol·|py| covers 5e-6 once rtol·|py| >= 4e-6 (plus the solver's own 1e-12s).
    let rtol = format!("{:e}", 4.5e-6 / py.abs());
    gate(&["--rtol", &rtol]).expect_code(0);
    gate(&["--rtol", &format!("{:e}", 3.5e-6 / py.abs())]).expect_code(3);

    for (flag, value, says) in [
        ("--tol", "qx=1e-6", "`qx` is not a column"),
        ("--tol", "t=1e-6", "grid"),
        ("--tol", "px=-1", "-1"),
        ("--tol", "px=inf", "inf"),
        ("--tol", "px=1e-6,px=1e-5", "px is given twice"),
        ("--rtol", "-1", "-1"),
        ("--rtol", "nan", "nan"),
    ] {
        let before = sandbox.entries();
        gate(&[flag, value]).expect_code(2).expect_stderr_contains(flag).expect_stderr_contains(says).expect_no_panic();
        assert_eq!(sandbox.entries(), before, "{flag} {value}: nothing may be written");
    }
}

// 2. The summary's compare object and --compare-report.
#[test]
fn mismatch_report_names_every_failing_cell_and_the_summary_has_no_null() {
    let sandbox = Sandbox::new();
    let out = solve_seed(&sandbox, "out.csv");
    let (px5, vy9) = (cell(&out, 5, "px"), cell(&out, 9, "vy"));
    let mut reference = with_cell(&out, 5, "px", &format!("{:?}", px5 + 1e-3));
    reference = with_cell(&reference, 9, "vy", &format!("{:?}", vy9 - 2e-3));
    reference = with_cell(&reference, 3, "ax", "");
    sandbox.write("ref.csv", &reference);
    let run = sandbox.plan(&[
        "--config",
        &seed(),
        "--compare",
        "ref.csv",
        "--out",
        "again.csv",
        "--summary",
        "run.json",
        "--compare-report",
        "report.csv",
    ]);
    run.expect_code(3).expect_no_panic().expect_stderr_contains("3 of 126 cells fail (1 with one side empty)");
    let summary = json(&sandbox.read("run.json"));
    let c = &summary["compare"];
    assert_no_null(c, "compare");
    assert_eq!(c["passed"], false);
    assert_eq!(
        (c["failing_cells"].as_u64(), c["missing_cells"].as_u64(), c["cells_compared"].as_u64()),
        (Some(3), Some(1), Some(126))
    );
    assert_eq!((c["rows"].as_u64(), c["reference_rows"].as_u64()), (Some(21), Some(21)));
    assert_eq!(c["tolerance"]["px"], 1e-6);
    assert_eq!(c["rtol"], 0.0);
    assert!(c.get("grid_mismatch").is_none());
    let max = |name: &str| c["max_difference"][name].as_f64().unwrap();
    assert!((max("px") - 1e-3).abs() < 1e-9 && (max("vy") - 2e-3).abs() < 1e-9, "{c:#}");
    assert!(max("py") < 1e-6, "{c:#}");
    // First in file order: the missing ax at k = 3; worst: the largest difference (vy at k = 9).
    let first = &c["first_failure"];
    assert_eq!(
        (first["k"].as_u64(), first["column"].as_str(), first["missing"].as_str()),
        (Some(3), Some("ax"), Some("reference"))
    );
    assert!(first.get("reference").is_none() && first.get("difference").is_none(), "{first:#}");
    assert_eq!(first["computed"].as_f64(), Some(cell(&out, 3, "ax")));
    assert_eq!(first["line"], 5);
    let worst = &c["worst_failure"];
    assert_eq!((worst["k"].as_u64(), worst["column"].as_str()), (Some(9), Some("vy")));
    assert_eq!(worst["computed"].as_f64(), Some(vy9));
    assert_eq!(worst["reference"].as_f64(), Some(cell(&reference, 9, "vy")));
    assert_eq!(worst["allowed"], 1e-6);
    assert!(worst.get("missing").is_none());

    let report = Csv::parse(&sandbox.read("report.csv"));
    assert_eq!(report.header.join(","), "k,t,column,computed,reference,difference,allowed");
    let rows: Vec<String> = report.rows.iter().map(|r| format!("{},{},{}", r[0], r[2], r[4])).collect();
    assert_eq!(rows, ["3,ax,", &format!("5,px,{:?}", px5 + 1e-3), &format!("9,vy,{:?}", vy9 - 2e-3)]);
    assert_eq!(report.rows[1][3], format!("{px5:?}"));
    assert_eq!(report.rows[1][1], "1.25");
    assert!((report.rows[1][5].parse::<f64>().unwrap() - 1e-3).abs() < 1e-12);
    assert_eq!(report.rows[0][5], "", "a missing cell has no difference");
    assert_eq!(report.rows[0][6], "1e-6");

    // A passing comparison writes the header only; a run that stops before comparing (bad
    // input) leaves the previous report untouched and no temporary file behind.
    sandbox
        .plan(&[
            "--config",
            &seed(),
            "-q",
            "--compare",
            "out.csv",
            "--out",
            "again.csv",
            "--compare-report",
            "report.csv",
        ])
        .expect_code(0);
    assert_eq!(sandbox.read_string("report.csv"), "k,t,column,computed,reference,difference,allowed\n");
    sandbox.write("report.csv", "previous");
    let before = sandbox.entries();
    sandbox
        .plan(&[
            "--config",
            &seed(),
            "--set",
            "horizon.dt=-1",
            "--compare",
            "ref.csv",
            "--compare-report",
            "report.csv",
            "--out",
            "x.csv",
        ])
        .expect_code(2);
    assert_eq!(sandbox.entries(), before);
    assert_eq!(sandbox.read_string("report.csv"), "previous");
    // It is one more output: it may not share a file with --out.
    sandbox
        .plan(&["--config", &seed(), "--compare", "ref.csv", "--compare-report", "x.csv", "--out", "x.csv"])
        .expect_code(2)
        .expect_stderr_contains("--compare-report");
}

// 3. References written by numpy and pandas; anything else stays exit 2 with line and reason.
#[test]
fn numpy_and_pandas_references_are_read_by_header_name() {
    let sandbox = Sandbox::new();
    let out = solve_seed(&sandbox, "out.csv");
    sandbox.write("numpy.csv", numpy_savetxt(&out));
    sandbox.write("pandas.csv", pandas_to_csv(&out));
    assert!(sandbox.read_string("numpy.csv").contains(",nan,nan\n"));
    // %.18e and repr both round-trip: the gate passes at tolerance 0.
    for reference in ["numpy.csv", "pandas.csv"] {
        let run = sandbox.plan(&[
            "--config",
            &seed(),
            "--compare",
            reference,
            "--tol",
            "0",
            "--out",
            "again.csv",
            "--summary",
            "run.json",
        ]);
        run.expect_code(0).expect_stderr_contains("passed");
        let warnings = json(&sandbox.read("run.json"))["warnings"].to_string();
        if reference == "pandas.csv" {
            run.expect_stderr_contains("plan: warning: --compare pandas.csv: ignoring column `cost`");
            assert!(warnings.contains("ignoring column `cost`"), "{warnings}");
        } else {
            run.expect_stderr_lacks("warning");
        }
    }
    // A change is still found through the reordered columns (px is the 5th field in pandas.csv).
    let mut lines = fields(&pandas_to_csv(&out));
    lines[8][4] = py_repr(cell(&out, 7, "px") + 1e-3);
    sandbox.write("pandas_changed.csv", unfields(&lines));
    sandbox
        .plan(&["--config", &seed(), "-q", "--compare", "pandas_changed.csv", "--out", "again.csv"])
        .expect_code(3)
        .expect_stderr_contains("column px at k = 7 (t = 1.75, line 9 of pandas_changed.csv)");

    // Still refused (exit 2, before solving, naming the line and the reason).
    let numpy = numpy_savetxt(&out);
    let mut bad = fields(&numpy);
    bad[5][2] = "nan".into();
    let cases = [
        ("nan_state.csv", unfields(&bad), "line 6 (k = 4): column px is `nan`"),
        ("spaces.csv", numpy.replace(',', " "), "not comma-separated"),
        ("no_vy.csv", out.replacen(",vy,", ",qy,", 1), "lacks column vy"),
        (
            "short_row.csv",
            out.replacen("\n2,", "\n2,0.5\n", 1).lines().take(5).collect::<Vec<_>>().join("\n"),
            "line 4: has 2 fields",
        ),
    ];
    for (name, text, says) in cases {
        sandbox.write(name, text);
        sandbox
            .plan(&["--config", &seed(), "--compare", name, "--out", "x.csv"])
            .expect_code(2)
            .expect_stderr_contains(&format!("--compare: reference {name}"))
            .expect_stderr_contains(says)
            .expect_stderr_lacks("optimal");
        assert!(!sandbox.exists("x.csv"));
    }
}

// 4. Another N is a mismatch found after solving; the trajectory is still written.
#[test]
fn reference_with_another_horizon_is_a_mismatch_and_the_trajectory_is_written() {
    let sandbox = Sandbox::new();
    let reference = repo_file("tests/reference/seed_default.csv");
    let run = sandbox.plan(&[
        "--config",
        &seed(),
        "--set",
        "horizon.steps=10",
        "--compare",
        reference.to_str().unwrap(),
        "--out",
        "n10.csv",
        "--summary",
        "run.json",
    ]);
    run.expect_code(3)
        .expect_stderr_contains("the reference has 21 rows (k = 0..20), the trajectory written has 11 (k = 0..10)")
        .expect_stderr_contains("regenerate");
    assert_eq!(Csv::parse(&sandbox.read("n10.csv")).rows.len(), 11);
    let c = &json(&sandbox.read("run.json"))["compare"];
    assert_no_null(c, "compare");
    assert!(c["grid_mismatch"].as_str().unwrap().contains("21 rows"), "{c:#}");
    assert_eq!(
        (c["cells_compared"].as_u64(), c["rows"].as_u64(), c["reference_rows"].as_u64()),
        (Some(0), Some(11), Some(21))
    );
    // Regenerated from the written trajectory, the reference passes.
    sandbox
        .plan(&[
            "--config",
            &seed(),
            "-q",
            "--set",
            "horizon.steps=10",
            "--compare",
            "n10.csv",
            "--tol",
            "0",
            "--out",
            "x.csv",
        ])
        .expect_code(0);
}

// 5. With --sample-dt the dense rows written are compared, not the knots.
#[test]
fn compare_with_sample_dt_checks_the_dense_rows_written() {
    let sandbox = Sandbox::new();
    let knots = solve_seed(&sandbox, "knots.csv");
    sandbox.plan(&["--config", &seed(), "-q", "--sample-dt", "0.05", "--out", "dense.csv"]).expect_code(0);
    let dense = sandbox.read_string("dense.csv");
    assert_eq!(Csv::parse(dense.as_bytes()).rows.len(), 101);
    let with = |reference: &str| {
        sandbox.plan(&[
            "--config",
            &seed(),
            "--sample-dt",
            "0.05",
            "--compare",
            reference,
            "--tol",
            "0",
            "--out",
            "x.csv",
            "--summary",
            "run.json",
        ])
    };
    with("dense.csv").expect_code(0).expect_stderr_contains("passed (606 cells");
    with("knots.csv")
        .expect_code(3)
        .expect_stderr_contains("the reference has 21 rows (k = 0..20), the trajectory written has 101");
    assert_eq!(sandbox.read_string("x.csv"), dense, "the dense rows are still written");
    // A change between knots (sample 7, t = 0.35) is seen.
    sandbox.write("dense_changed.csv", with_cell(&dense, 7, "vx", &format!("{:?}", cell(&dense, 7, "vx") + 1e-4)));
    with("dense_changed.csv").expect_code(3).expect_stderr_contains("column vx at k = 7 (t = 0.35");
    assert_ne!(knots, dense);
}

// 6. Messages speak of k and of the file line, never of 0- or 1-based "rows".
#[test]
fn messages_use_k_and_the_file_line() {
    let sandbox = Sandbox::new();
    let out = solve_seed(&sandbox, "out.csv");
    sandbox.write("nan.csv", with_cell(&out, 5, "px", "nan"));
    sandbox
        .plan(&["--config", &seed(), "--compare", "nan.csv", "--out", "x.csv"])
        .expect_code(2)
        .expect_stderr_contains("nan.csv, line 7 (k = 5): column px is `nan`")
        .expect_stderr_lacks("row");
    sandbox.write("changed.csv", with_cell(&out, 5, "px", "99"));
    let run =
        sandbox.plan(&["--config", &seed(), "--compare", "changed.csv", "--out", "x.csv", "--summary", "run.json"]);
    run.expect_code(3)
        .expect_stderr_contains("column px at k = 5 (t = 1.25, line 7 of changed.csv)")
        .expect_stderr_lacks("row");
    let worst = &json(&sandbox.read("run.json"))["compare"]["worst_failure"];
    assert_eq!((worst["k"].as_u64(), worst["line"].as_u64()), (Some(5), Some(7)));
    assert!(worst.get("row").is_none(), "{worst:#}");
    // The warm start: a k out of place is named by its file line and the values as numbers.
    let mut lines = fields(&out);
    lines[2][0] = "5".into();
    sandbox.write("bad_k.csv", unfields(&lines));
    sandbox
        .plan(&["--config", &seed(), "--init", "bad_k.csv", "--out", "x.csv"])
        .expect_code(2)
        .expect_stderr_contains("bad_k.csv, line 3: k = 5, t = 0.25; expected k = 1, t = 0.25")
        .expect_stderr_lacks("Some(")
        .expect_stderr_lacks("row");
}

// 7. A bad warm-start file is reported as the init file, not as a reference.
#[test]
fn a_bad_init_file_is_named_as_the_init_file_not_a_reference() {
    let sandbox = Sandbox::new();
    let out = solve_seed(&sandbox, "out.csv");
    sandbox.write("bad.csv", with_cell(&out, 2, "vy", "abc"));
    let run = sandbox.plan(&["--config", &seed(), "--init", "bad.csv", "--out", "x.csv"]);
    run.expect_code(2)
        .expect_stderr_contains("initial_guess.from_csv (from --init bad.csv)")
        .expect_stderr_contains("bad.csv, line 4 (k = 2): column vy is `abc`")
        .expect_stderr_lacks("reference")
        .expect_stderr_lacks("--compare");
    // The same file through the config key.
    let config =
        crate::common::scenarios::seed_text().replace("[initial_guess]\n", "[initial_guess]\nfrom_csv = \"bad.csv\"\n");
    sandbox.write("warm.toml", config);
    sandbox
        .plan(&["--config", "warm.toml", "--out", "x.csv"])
        .expect_code(2)
        .expect_stderr_contains("warm.toml: initial_guess.from_csv (line ")
        .expect_stderr_contains("line 4 (k = 2): column vy is `abc`")
        .expect_stderr_lacks("reference");
    // numpy's and pandas' files warm-start as well as plan's own.
    sandbox.write("numpy.csv", numpy_savetxt(&out));
    sandbox.write("pandas.csv", pandas_to_csv(&out));
    for init in ["out.csv", "numpy.csv", "pandas.csv"] {
        sandbox.plan(&["--config", &seed(), "-q", "--init", init, "--out", &format!("warm_{init}")]).expect_code(0);
    }
    assert_eq!(sandbox.read("warm_numpy.csv"), sandbox.read("warm_out.csv"));
    assert_eq!(sandbox.read("warm_pandas.csv"), sandbox.read("warm_out.csv"));
    assert!(!sandbox.exists("x.csv"));
}

// 8. A sample strictly before a knot keeps the control in force; small costs stay readable.
#[test]
fn dense_sample_just_before_a_knot_keeps_the_control_in_force() {
    let sandbox = Sandbox::new();
    let knots = Csv::parse(solve_seed(&sandbox, "knots.csv").as_bytes());
    sandbox.plan(&["--config", &seed(), "-q", "--sample-dt", "0.2499999999", "--out", "dense.csv"]).expect_code(0);
    let dense = Csv::parse(&sandbox.read("dense.csv"));
    let (t, ax, ay) = (dense.numbers("t"), dense.numbers("ax"), dense.numbers("ay"));
    let (kx, ky) = (knots.numbers("ax"), knots.numbers("ay"));
    assert_eq!(t[1], Some(0.2499999999));
    assert_eq!((ax[1], ay[1]), (kx[0], ky[0]), "t = 0.2499999999 < t_1 = 0.25 is under u_0");
    assert_ne!(kx[0], kx[1], "the test needs u_0 != u_1");
    // Sample i is at i·0.2499999999, just before knot i (for i ≤ 20): always u_{i−1}.
    for i in 1..20 {
        assert_eq!((ax[i], ay[i]), (kx[i - 1], ky[i - 1]), "sample {i} at t = {:?}", t[i]);
    }
}

#[test]
fn a_tiny_cost_is_printed_with_its_digits() {
    let sandbox = Sandbox::new();
    // Start = goal at rest: the optimum only pays the far obstacle's softplus tail.
    let run = sandbox.plan(&[
        "--config",
        &seed(),
        "--set",
        "goal.position=[0,0]",
        "--set",
        "obstacles=[{min=[2,2],max=[3,3]}]",
        "--out",
        "x.csv",
        "--summary",
        "run.json",
    ]);
    run.expect_code(0);
    let cost = json(&sandbox.read("run.json"))["cost"].as_f64().unwrap();
    assert!(cost > 0.0 && cost < 1e-3, "the test needs a small positive cost, got {cost:e}");
    let printed = run.stderr.split("; cost ").nth(1).and_then(|s| s.split(' ').next()).unwrap();
    let value: f64 = printed.parse().unwrap_or_else(|_| panic!("`{printed}` is not a number\n{run:?}"));
    assert!((value - cost).abs() <= 1e-5 * cost, "printed {printed} for J = {cost:e}");
}

/// The shipped CasADi references pass the gate at 1e-5 (and need more than the default 1e-6).
/// Measured (Ipopt 3.14, debug build): homotopy max |difference| 5.2e-6 (ay; py 1.1e-6,
/// vy 1.5e-6), corner_cut 1.8e-6 (py); default, two_obstacles, other_goal stay below 1.7e-7.
#[test]
fn shipped_references_pass_the_gate_at_their_measured_tolerance() {
    let sandbox = Sandbox::new();
    for name in ["homotopy", "corner_cut"] {
        let config = repo_file(&format!("configs/{name}.toml"));
        let reference = repo_file(&format!("tests/reference/{name}.csv"));
        let summary = format!("{name}.json");
        sandbox
            .plan(&[
                "--config",
                config.to_str().unwrap(),
                "-q",
                "--compare",
                reference.to_str().unwrap(),
                "--tol",
                "1e-5",
                "--out",
                "x.csv",
                "--summary",
                &summary,
            ])
            .expect_code(0);
        let c = &json(&sandbox.read(&summary))["compare"];
        assert_eq!(c["failing_cells"], 0);
        let worst = c["max_difference"].as_object().unwrap().values().map(|v| v.as_f64().unwrap()).fold(0.0, f64::max);
        assert!(worst <= 1e-5, "{name}: {c:#}");
    }
}

/// The numbers of a human `--compare` line, written in exponent form (`3.69e0`) where plain is
/// readable, and the k of a grid mismatch as the file has it.
#[test]
fn compare_messages_print_ordinary_numbers_plainly_and_k_as_an_integer() {
    let sandbox = Sandbox::new();
    let out = solve_seed(&sandbox, "seed.csv");
    // One cell off by 2.5 exactly (plain: 2.5, exponent form: 2.5e0).
    let shifted = cell(&out, 7, "px") + 2.5;
    sandbox.write("off.csv", with_cell(&out, 7, "px", &format!("{shifted:?}")));
    let difference = (shifted - cell(&out, 7, "px")).abs();
    let run = sandbox.plan(&["--config", &seed(), "-q", "--compare", "off.csv", "--out", "x.csv"]);
    run.expect_code(3)
        .expect_stderr_contains(&format!("|difference| {difference} > allowed 1e-6"))
        .expect_stderr_lacks("e0 >");
    // A passing gate: the tolerances as the user gave them, not `3e0` and `5e-1`.
    let run =
        sandbox.plan(&["--config", &seed(), "--compare", "off.csv", "--tol", "3", "--rtol", "0.5", "--out", "y.csv"]);
    run.expect_code(0).expect_stderr_contains("tolerance 3 + 0.5·|reference|").expect_stderr_lacks("3e0");
    // k out of place: `k = 7`, as the file has it, not `k = 7.0`.
    let mut lines = fields(&out);
    lines[2][0] = "7".into();
    sandbox.write("bad_k.csv", unfields(&lines));
    let run = sandbox.plan(&["--config", &seed(), "-q", "--compare", "bad_k.csv", "--out", "z.csv"]);
    run.expect_code(3)
        .expect_stderr_contains("line 3 of the reference has k = 7; expected k = 1")
        .expect_stderr_lacks("7.0");
}

/// With `solver.max_iter = 2` nothing is written (exit 1); `--compare` still compares the iterate
/// the solver returned, and says so on stderr and in the summary.
#[test]
fn a_comparison_when_nothing_was_written_says_it_compared_the_unwritten_iterate() {
    let sandbox = Sandbox::new();
    let reference = repo_file("tests/reference/seed_default.csv");
    let args = ["--config", &seed(), "-q", "--set", "solver.max_iter=2", "--compare", reference.to_str().unwrap()];
    let mut args: Vec<&str> = args.to_vec();
    args.extend(["--out", "x.csv", "--summary", "run.json", "--compare-report", "r.csv"]);
    let run = sandbox.plan(&args);
    run.expect_code(1).expect_stderr_contains("of the returned iterate, which was not written");
    assert!(!sandbox.exists("x.csv"));
    let summary = json(&sandbox.read("run.json"));
    assert_eq!(summary["trajectory_written"], false);
    assert_eq!(summary["compare"]["trajectory"], "not written", "{:#}", summary["compare"]);
    // A converged run compared the trajectory it wrote.
    let run = sandbox.plan(&[
        "--config",
        &seed(),
        "-q",
        "--compare",
        reference.to_str().unwrap(),
        "--out",
        "y.csv",
        "--summary",
        "ok.json",
    ]);
    run.expect_code(0);
    assert_eq!(json(&sandbox.read("ok.json"))["compare"]["trajectory"], "written");
}

/// `--compare -` reads the reference from standard input (named `<stdin>`), as `--config -`
/// reads the config; both at once is exit 2 before anything is read or written.
#[test]
fn compare_dash_reads_the_reference_from_standard_input() {
    let sandbox = Sandbox::new();
    let reference = solve_seed(&sandbox, "ref.csv");
    let run = sandbox.plan_stdin(
        &["--config", &seed(), "--out", "new.csv", "--summary", "s.json", "--compare", "-"],
        reference.as_bytes(),
    );
    run.expect_code(0).expect_stderr_contains("--compare <stdin>: passed");
    assert_eq!(sandbox.json("s.json")["compare"]["reference_file"], "<stdin>");
    // A changed cell read from stdin fails as the file would, exit 3.
    let changed = with_cell(&reference, 4, "px", "9.5");
    let run = sandbox.plan_stdin(&["--config", &seed(), "--out", "changed.csv", "--compare", "-"], changed.as_bytes());
    run.expect_code(3).expect_stderr_contains("column px at k = 4 (t = 1.0, line 6 of <stdin>)");

    let config = std::fs::read(seed()).unwrap();
    let both = sandbox.plan_stdin(&["--config", "-", "--out", "both.csv", "--compare", "-"], &config);
    both.expect_code(2).expect_stderr_contains("--config - and --compare - would all read standard input");
    assert!(!sandbox.exists("both.csv"));
}

/// A reference saved with Windows line ends (CRLF) is reported with the file's own line numbers,
/// the same as the LF file: stderr, `first_failure.line`, the grid mismatch and `--init`'s errors.
#[test]
fn crlf_references_are_reported_with_their_own_line_numbers() {
    let sandbox = Sandbox::new();
    let reference = solve_seed(&sandbox, "ref.csv");
    let crlf = |text: &str| text.replace('\n', "\r\n");
    // k = 4 is line 6 in either file.
    let changed = with_cell(&reference, 4, "px", "9.5");
    for (name, text) in [("lf.csv", changed.clone()), ("crlf.csv", crlf(&changed))] {
        sandbox.write(name, &text);
        let summary = format!("{name}.json");
        let run = sandbox.plan(&["--config", &seed(), "--out", "o.csv", "--summary", &summary, "--compare", name]);
        run.expect_code(3).expect_stderr_contains(&format!("line 6 of {name}"));
        assert_eq!(sandbox.json(&summary)["compare"]["first_failure"]["line"], 6, "{name}");
    }
    let broken = with_cell(&reference, 4, "px", "zz");
    for (name, text) in [("lf_bad.csv", broken.clone()), ("crlf_bad.csv", crlf(&broken))] {
        sandbox.write(name, &text);
        let run = sandbox.plan(&["--config", &seed(), "--out", "o.csv", "--compare", name]);
        run.expect_code(2).expect_stderr_contains(&format!("{name}, line 6 (k = 4): column px is `zz`"));
        let run = sandbox.plan(&["--config", &seed(), "--out", "o.csv", "--init", name]);
        run.expect_code(2).expect_stderr_contains("line 6 (k = 4)");
    }
    // A skipped row (k = 3 missing): line 5 has k = 4 in either file.
    let mut lines: Vec<&str> = reference.lines().collect();
    lines.remove(4);
    let skipped = lines.join("\n") + "\n";
    for (name, text) in [("lf_skip.csv", skipped.clone()), ("crlf_skip.csv", crlf(&skipped))] {
        sandbox.write(name, &text);
        let run = sandbox.plan(&["--config", &seed(), "--out", "o.csv", "--compare", name]);
        run.expect_code(3).expect_stderr_contains("line 5 of the reference has k = 4; expected k = 3");
    }
}

/// A repeated row is named by its line and k, not described as a longer grid `k = 0..21`; a grid
/// mismatch compares no cell, so the summary has no `max_difference` (0 would claim agreement).
#[test]
fn a_repeated_row_is_named_and_a_grid_mismatch_reports_no_max_difference() {
    let sandbox = Sandbox::new();
    let reference = solve_seed(&sandbox, "ref.csv");
    let mut lines: Vec<&str> = reference.lines().collect();
    lines.insert(4, lines[3]);
    sandbox.write("repeated.csv", lines.join("\n") + "\n");
    let run =
        sandbox.plan(&["--config", &seed(), "--out", "o.csv", "--summary", "s.json", "--compare", "repeated.csv"]);
    run.expect_code(3)
        .expect_stderr_contains("line 5 of the reference has k = 2; expected k = 3")
        .expect_stderr_lacks("k = 0..21");
    let compare = &sandbox.json("s.json")["compare"];
    assert_eq!(compare["passed"], false);
    assert_eq!(compare["cells_compared"], 0);
    assert!(compare.get("max_difference").is_none(), "{compare}");
    // Where cells were compared, it is there.
    let run = sandbox.plan(&["--config", &seed(), "--out", "o2.csv", "--summary", "s2.json", "--compare", "ref.csv"]);
    run.expect_code(0);
    assert!(sandbox.json("s2.json")["compare"]["max_difference"]["px"].is_number());
}

/// `compare.passed` is true only for a trajectory that was written: a run that did not converge
/// and wrote nothing fails the gate even when its returned iterate matches the reference cell
/// for cell (the reference here is that very iterate, written with --write-failed).
#[test]
fn compare_does_not_pass_when_nothing_was_written() {
    let sandbox = Sandbox::new();
    let stop_early = ["--set", "solver.max_iter=5"];
    let config = seed();
    let mut first = vec!["--config", &config[..], "--out", "iterate.csv", "--write-failed", "-q"];
    first.extend(stop_early);
    sandbox.plan(&first).expect_code(1);
    let mut again = vec!["--config", &config[..], "--out", "o.csv", "--summary", "s.json", "--compare", "iterate.csv"];
    again.extend(stop_early);
    let run = sandbox.plan(&again);
    run.expect_code(1).expect_stderr_contains("but nothing was written, so the comparison does not pass");
    assert!(!sandbox.exists("o.csv"));
    let compare = &sandbox.json("s.json")["compare"];
    assert_eq!(compare["trajectory"], "not written");
    assert_eq!(compare["failing_cells"], 0);
    assert_eq!(compare["passed"], false, "{compare}");
}

// Each data column on its own: a reference differing from the run in one cell of one column
// only (its last value, 1e-3 away) fails the gate, for every column of a 2D and a 3D
// trajectory, the last one included.
#[test]
fn a_reference_differing_in_only_one_column_fails_for_every_column() {
    let sandbox = Sandbox::new();
    for config in [seed(), crate::common::scenarios::config("climb_3d")] {
        sandbox.plan(&["--config", &config, "-q", "--out", "out.csv"]).expect_code(0);
        let lines = fields(&sandbox.read_string("out.csv"));
        let header = lines[0].clone();
        assert_eq!(header[..2], ["k", "t"], "{config}");
        let data_columns = header.len() - 2;
        let rows = lines.len() - 1;
        let gate = |sandbox: &Sandbox| {
            sandbox.plan(&[
                "--config",
                &config,
                "-q",
                "--compare",
                "ref.csv",
                "--out",
                "again.csv",
                "--summary",
                "s.json",
            ])
        };
        // The control: the run's own output as the reference passes.
        sandbox.write("ref.csv", unfields(&lines));
        gate(&sandbox).expect_code(0);
        for (c, name) in header.iter().enumerate().skip(2) {
            // The last row with a value in this column (the controls have none at k = N).
            let line = (1..=rows).rev().find(|&l| !lines[l][c].is_empty()).unwrap();
            let k = line - 1;
            let mut edited = lines.clone();
            let value: f64 = edited[line][c].parse().unwrap();
            edited[line][c] = format!("{:?}", value + 1e-3);
            sandbox.write("ref.csv", unfields(&edited));
            let run = gate(&sandbox);
            run.expect_code(3).expect_stderr_contains(&format!("column {name} at k = {k}"));
            let compare = &sandbox.json("s.json")["compare"];
            assert_eq!(compare["passed"], false, "{name}: {compare:#}");
            assert_eq!(compare["failing_cells"], 1, "{name}: {compare:#}");
            assert_eq!(compare["cells_compared"].as_u64(), Some((rows * data_columns) as u64), "{compare:#}");
            assert_eq!(compare["first_failure"]["column"].as_str(), Some(name.as_str()), "{compare:#}");
            for other in &header[2..] {
                let max = compare["max_difference"][other.as_str()].as_f64().unwrap();
                let expected = if other == name { 1e-3 } else { 0.0 };
                assert!((max - expected).abs() < 1e-9, "{name} edited: max_difference {other} = {max}");
            }
        }
    }
}
