//! 3D configs against independent CasADi optima (issue 11): each `configs/*_3d.toml` run through
//! the binary lands on the optimum `bench/casadi_ref.py` finds for the same problem in 3D, every
//! position within 1e-5 m and the cost to 1e-6 relative. The references, their costs and how
//! they were made are the "3D" table of tests/reference/README.md, which these tests read. The
//! CSVs are compared here, column by column, not by `--compare`.

use std::collections::BTreeMap;

use crate::common::harness::*;

/// plan's 3D trajectory CSV header, which the references share.
const HEADER_3D: &str = "k,t,px,py,pz,vx,vy,vz,ax,ay,az";

/// Largest |plan − CasADi| allowed on a position (the bound), m.
const POSITION_TOL: f64 = 1e-5;

/// Largest |plan − CasADi| allowed on a velocity (m/s) or control (m/s²): the same bound; the
/// largest measured is 1.5e-7 (pillar's ax), so another Ipopt build stopping elsewhere within
/// tol 1e-8 has room and another local optimum (centimetres away) has none.
const DERIVATIVE_TOL: f64 = 1e-5;

/// plan's cost against CasADi's, relative (the table rounds to 6 decimals: ≤ 1e-7 relative here).
const COST_REL: f64 = 1e-6;

/// One row of the table: the reference (`tests/reference/FILE`), its config and CasADi's cost.
struct Reference {
    file: String,
    config: String,
    cost: f64,
}

/// The "3D" table of tests/reference/README.md by reference name; it must list exactly the
/// `*_3d.csv` files of tests/reference/, so the table, the files and these tests are one set.
fn references() -> BTreeMap<String, Reference> {
    let text = std::fs::read_to_string(repo_file("tests/reference/README.md")).expect("tests/reference/README.md");
    let heading = "### 3D (issue 11)";
    let start = text.find(heading).unwrap_or_else(|| panic!("tests/reference/README.md lacks `{heading}`"));
    let mut rows = BTreeMap::new();
    for line in text[start..].lines().skip_while(|l| !l.starts_with('|')).take_while(|l| l.starts_with('|')).skip(2) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let file = cells[1].trim_matches('`').to_string();
        // The config cell is the path in backquotes, perhaps followed by a note.
        let config = cells[2].split('`').nth(1).unwrap_or_else(|| panic!("{line}: config cell")).to_string();
        let cost = cells[3].parse().unwrap_or_else(|e| panic!("{line}: cost `{}`: {e}", cells[3]));
        rows.insert(file.trim_end_matches(".csv").to_string(), Reference { file, config, cost });
    }
    let mut files: Vec<String> = std::fs::read_dir(repo_file("tests/reference"))
        .expect("tests/reference/")
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.ends_with("_3d.csv"))
        .map(|name| name.trim_end_matches(".csv").to_string())
        .collect();
    files.sort();
    assert_eq!(rows.keys().cloned().collect::<Vec<_>>(), files, "the 3D table lists exactly tests/reference/*_3d.csv");
    rows
}

/// A 3D trajectory CSV (plan's or a reference) with its header checked.
fn csv_3d(bytes: &[u8], what: &str) -> Csv {
    let csv = Csv::parse(bytes);
    assert_eq!(csv.header.join(","), HEADER_3D, "{what}: the 3D header");
    csv
}

/// Per column (t, px, …, az) the largest |plan − reference| over every row; k must agree
/// exactly, and the last row's controls must be empty in both.
fn column_differences(plan: &Csv, reference: &Csv) -> Vec<(String, f64)> {
    assert_eq!(plan.rows.len(), reference.rows.len(), "row counts (N + 1)");
    let (mine, theirs) = (plan.optional_rows(), reference.optional_rows());
    let last = mine.len() - 1;
    (1..plan.header.len())
        .map(|c| {
            let mut worst = 0.0f64;
            for (k, (a, b)) in mine.iter().zip(&theirs).enumerate() {
                assert_eq!(a[0], b[0], "row {k}: k");
                match (a[c], b[c]) {
                    (Some(x), Some(y)) => worst = worst.max((x - y).abs()),
                    (None, None) => assert!(k == last && c >= 8, "row {k}: {} empty in both", plan.header[c]),
                    (x, y) => panic!("row {k} column {}: plan {x:?}, reference {y:?}", plan.header[c]),
                }
            }
            (plan.header[c].clone(), worst)
        })
        .collect()
}

/// Runs plan on the reference's config and checks it against the reference: positions within
/// `POSITION_TOL`, velocities and controls within `DERIVATIVE_TOL`, t on the same grid, the cost
/// to `COST_REL`; every column's largest difference is in the message (and on stderr).
fn matches_its_reference(name: &str) {
    let references = references();
    let reference = references.get(name).unwrap_or_else(|| panic!("no `{name}` row in the 3D table"));
    let sandbox = Sandbox::new();
    let (out, summary) = (sandbox.file("plan.csv"), sandbox.file("summary.json"));
    Invocation::new(&["--config", &reference.config, "--quiet", "--out", &out, "--summary", &summary])
        .dir(repo())
        .run()
        .expect_code(0);
    let summary = sandbox.json("summary.json");
    assert_eq!(summary["dimension"], 3, "{name}: {summary:#}");
    assert_eq!(summary["converged"], true, "{name}: {summary:#}");
    let plan = csv_3d(&sandbox.read("plan.csv"), "plan's CSV");
    let casadi_csv = std::fs::read(repo_file(&format!("tests/reference/{}", reference.file))).expect("reference CSV");
    let casadi = csv_3d(&casadi_csv, &reference.file);

    let differences = column_differences(&plan, &casadi);
    let report = differences.iter().map(|(c, d)| format!("{c} {d:.1e}")).collect::<Vec<_>>().join(", ");
    eprintln!("{name}: max |plan - CasADi| per column: {report}; {} iterations", summary["iterations"]);
    for (column, difference) in &differences {
        let tol = match column.as_str() {
            "t" => 1e-9,
            "px" | "py" | "pz" => POSITION_TOL,
            _ => DERIVATIVE_TOL,
        };
        assert!(*difference <= tol, "{name}: {column} differs by {difference:e} > {tol:e} (every column: {report})");
    }
    let cost = summary["cost"].as_f64().expect("cost");
    assert!(
        (cost - reference.cost).abs() <= COST_REL * reference.cost.abs(),
        "{name}: plan's cost {cost} vs CasADi's {} ({:+.1e} relative)",
        reference.cost,
        cost / reference.cost - 1.0
    );
}

/// The pillar (configs/pillar_3d.toml, in its room): measured 8.1e-8 (pz); plan 19 iterations,
/// cost 7.076161551648446 against CasADi's 7.0761615516490375.
#[test]
fn the_pillar_matches_its_casadi_reference() {
    matches_its_reference("pillar_3d");
}

/// The wall with a window (configs/window_3d.toml, four boxes around the opening, standing on
/// the room's floor): measured 5.9e-7 (px); plan 28 iterations, cost 10.662136276403734 against
/// CasADi's 10.662136276404.
#[test]
fn the_window_matches_its_casadi_reference() {
    matches_its_reference("window_3d");
}

/// The climb with speed limits (configs/climb_3d.toml, both active, tol 1e-10): measured 4.5e-8
/// (pz); plan 29 iterations, cost 9.99733032917915 against CasADi's 9.997329897096087 (4.3e-8
/// relative). At tol 1e-8 both stop where the barrier still holds the
/// path off the limits, differently: positions 8.8e-7 apart, ax 2.9e-6, cost 5.0e-7 relative.
#[test]
fn the_climb_with_speed_limits_matches_its_casadi_reference() {
    matches_its_reference("climb_3d");
}

/// The climb's reference itself: the exact double integrator on every row, the start, and both
/// limits active and kept (|v_z| ≤ 1.5, |v| ≤ 2.5 at every knot, so on the whole path), so the
/// plan-vs-CasADi test checks the limits and not an unconstrained optimum.
#[test]
fn the_climb_reference_flies_the_exact_dynamics_with_both_speed_limits_active() {
    let references = references();
    let reference = &references["climb_3d"];
    let csv = csv_3d(&std::fs::read(repo_file(&format!("tests/reference/{}", reference.file))).unwrap(), "climb_3d");
    let rows = csv.optional_rows();
    let value = |k: usize, c: usize| rows[k][c].unwrap_or_else(|| panic!("row {k} column {c} is empty"));
    let dt = 0.2;
    assert_eq!(rows.len(), 31, "N = 30");
    for i in 0..3 {
        assert!((value(0, 2 + i) - [0.0, 0.0, 0.5][i]).abs() < 1e-9 && value(0, 5 + i).abs() < 1e-9, "the start");
    }
    let (mut climb, mut speed) = (0.0f64, 0.0f64);
    for k in 0..30 {
        for i in 0..3 {
            let (p, v, a) = (value(k, 2 + i), value(k, 5 + i), value(k, 8 + i));
            // 12 significant digits in the file: the roll-out agrees to their rounding.
            assert!((value(k + 1, 2 + i) - (p + dt * v + 0.5 * dt * dt * a)).abs() < 1e-9, "row {k} axis {i}: p");
            assert!((value(k + 1, 5 + i) - (v + dt * a)).abs() < 1e-9, "row {k} axis {i}: v");
        }
        let v: Vec<f64> = (0..3).map(|i| value(k + 1, 5 + i)).collect();
        climb = climb.max(v[2].abs());
        speed = speed.max(v.iter().map(|x| x * x).sum::<f64>().sqrt());
    }
    assert!((climb - 1.5).abs() < 1e-6, "the climb-rate limit is reached and kept: max |v_z| = {climb}");
    assert!((speed - 2.5).abs() < 1e-6, "the speed limit is reached and kept: max |v| = {speed}");
}
