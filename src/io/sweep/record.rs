//! One sweep point's result: the row of `results.csv` (its columns are the interface scripts
//! read) and the record a worker sends and the journal keeps (the same fields as JSON, plus the
//! size and CRC-32 of the point's trajectory file, so that `--resume` can check it).

use std::cmp::Ordering;
use std::io::{self, Write};

use serde::{Deserialize, Serialize};

use crate::io::summary::Summary;

/// How a point's solve started.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// From the config's own guess, as `plan --config BASE --set …` starts.
    Cold,
    /// From the solution of point `from` (`--warm-start neighbour`), as
    /// `plan --config BASE --set … --init trajectories/FROM.csv` starts.
    Warm { from: usize },
}

/// A trajectory file as written: its size and CRC-32.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileCheck {
    pub bytes: u64,
    pub crc32: u32,
}

impl FileCheck {
    pub fn of(content: &[u8]) -> FileCheck {
        FileCheck { bytes: content.len() as u64, crc32: crc32fast::hash(content) }
    }
}

/// Statuses of points that have no solver status of their own.
pub mod status {
    /// The worker process solving the point died (a crash, the OOM killer).
    pub const WORKER_DIED: &str = "worker_died";
    /// The planner returned an error instead of a result (an Ipopt problem that could not be
    /// created, a panic caught in a callback is a solver status instead).
    pub const ERROR: &str = "error";
}

/// One point's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    pub point: usize,
    /// The swept values as results.csv shows them (`spec::cell`: a string bare, anything else as
    /// TOML text), in column order.
    pub values: Vec<String>,
    pub status: String,
    pub converged: bool,
    /// What `plan --config BASE --set …` of this point exits with.
    pub exit_code: u8,
    pub iterations: u32,
    #[serde(with = "float_text")]
    pub cost: f64,
    #[serde(with = "float_text")]
    pub cost_control: f64,
    #[serde(with = "float_text")]
    pub cost_smoothness: f64,
    #[serde(with = "float_text")]
    pub cost_terminal: f64,
    #[serde(with = "float_text")]
    pub cost_obstacle: f64,
    /// `weights.time`'s w_T·T (0 on a fixed grid).
    #[serde(with = "float_text", default = "not_recorded")]
    pub cost_time: f64,
    #[serde(with = "float_text")]
    pub terminal_position_error: f64,
    #[serde(with = "float_text")]
    pub terminal_velocity_error: f64,
    #[serde(with = "float_text")]
    pub knot_clearance: f64,
    #[serde(with = "float_text")]
    pub path_clearance: f64,
    /// The plan's duration t_N, s: the solver's allocation with `horizon.free_time`, N·dt on a
    /// fixed grid.
    #[serde(with = "float_text", default = "not_recorded")]
    pub duration: f64,
    pub collision_free: bool,
    pub goal_reached: bool,
    /// How many warnings a single run of the point prints (collisions, a missed goal, config
    /// warnings).
    pub warnings: usize,
    pub start: Start,
    pub problem_hash: String,
    /// The trajectory file, when one was written.
    pub trajectory: Option<FileCheck>,
    /// A message for points without a solver result (`worker_died`, `error`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    #[serde(with = "float_text")]
    pub solve_seconds: f64,
    /// The cold solve of a warm-started point chosen by `--warm-start-check` (absent for the
    /// others); it never changes the fields above.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cold_check: Option<ColdCheck>,
}

/// A warm-started point solved once more from a cold start, and how the two compare.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ColdCheck {
    /// The cold solve's cost (NaN when it failed).
    #[serde(with = "float_text")]
    pub cost: f64,
    /// The largest distance between the warm and the cold trajectory's positions at one knot, m
    /// (NaN unless both converged).
    #[serde(with = "float_text")]
    pub position_difference: f64,
    /// Whether the warm start landed in another optimum than the cold one: the costs differ by
    /// more than [`CHANGED_COST`] relative or the positions by more than [`CHANGED_POSITION`] at
    /// some knot. `None` unless both converged.
    pub left_cold_optimum: Option<bool>,
}

/// Relative cost difference above which a warm and a cold solve are different optima.
pub const CHANGED_COST: f64 = 1e-6;
/// Position difference at one knot, m, above which a warm and a cold solve are different optima:
/// 1 mm. Two solves of one optimum differ by the solver's tolerance (measured on the goal-fastest
/// grid: up to 3.2e-5 m, costs within 1.4e-7), another side of an obstacle by metres (4.3–5 m).
pub const CHANGED_POSITION: f64 = 1e-3;

impl ColdCheck {
    /// Compares a warm solve (`warm_cost`, its knots' positions) with the cold solve of the same
    /// point; positions are `None` for a solve that did not converge.
    pub fn compare<const D: usize>(
        (warm_cost, warm): (f64, Option<&[[f64; D]]>),
        (cold_cost, cold): (f64, Option<&[[f64; D]]>),
    ) -> ColdCheck {
        let (position_difference, left_cold_optimum) = match (warm, cold) {
            (Some(w), Some(c)) if w.len() == c.len() => {
                let distance =
                    |a: &[f64; D], b: &[f64; D]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
                let d = w.iter().zip(c).map(|(a, b)| distance(a, b)).fold(0.0, f64::max);
                let scale = warm_cost.abs().max(cold_cost.abs()).max(f64::MIN_POSITIVE);
                // NaN is beyond any limit.
                let beyond =
                    |x: f64, limit: f64| !matches!(x.partial_cmp(&limit), Some(Ordering::Less | Ordering::Equal));
                (d, Some(beyond((warm_cost - cold_cost).abs(), CHANGED_COST * scale) || beyond(d, CHANGED_POSITION)))
            }
            _ => (f64::NAN, None),
        };
        ColdCheck { cost: cold_cost, position_difference, left_cold_optimum }
    }
}

impl PointResult {
    /// The result of a solved point, from the summary a single run of it would write.
    pub fn from_summary<const D: usize>(
        point: usize,
        values: Vec<String>,
        summary: &Summary<D>,
        start: Start,
    ) -> PointResult {
        let t = &summary.cost_terms;
        PointResult {
            point,
            values,
            status: summary.status.to_string(),
            converged: summary.converged,
            exit_code: summary.exit_code,
            iterations: summary.iterations,
            cost: summary.cost,
            cost_control: t.control,
            cost_smoothness: t.smoothness,
            cost_terminal: t.terminal,
            cost_obstacle: t.obstacle,
            cost_time: t.time.unwrap_or(0.0),
            terminal_position_error: summary.terminal_position_error,
            terminal_velocity_error: summary.terminal_velocity_error,
            knot_clearance: summary.knot_clearance,
            path_clearance: summary.path_clearance,
            duration: summary.duration.unwrap_or(summary.steps as f64 * summary.dt),
            collision_free: summary.collision_free,
            goal_reached: summary.goal_reached,
            warnings: summary.warnings.len(),
            start,
            problem_hash: summary.problem_hash.clone(),
            trajectory: None,
            message: None,
            solve_seconds: summary.timing.solve_seconds,
            cold_check: None,
        }
    }

    /// A point that has no solver result: every number NaN, exit code 1.
    pub fn failed(
        point: usize,
        values: Vec<String>,
        status: &str,
        message: String,
        problem_hash: String,
    ) -> PointResult {
        let nan = f64::NAN;
        PointResult {
            point,
            values,
            status: status.to_string(),
            converged: false,
            exit_code: 1,
            iterations: 0,
            cost: nan,
            cost_control: nan,
            cost_smoothness: nan,
            cost_terminal: nan,
            cost_obstacle: nan,
            cost_time: nan,
            terminal_position_error: nan,
            terminal_velocity_error: nan,
            knot_clearance: nan,
            path_clearance: nan,
            duration: nan,
            collision_free: false,
            goal_reached: false,
            warnings: 0,
            start: Start::Cold,
            problem_hash,
            trajectory: None,
            message: Some(message),
            solve_seconds: 0.0,
            cold_check: None,
        }
    }
}

/// A column an older journal's record lacks (`cost_time`, `duration`): NaN, never a made-up 0.
fn not_recorded() -> f64 {
    f64::NAN
}

/// The time columns: they differ between identical sweeps.
pub const TIME_COLUMNS: [&str; 1] = ["solve_seconds"];

/// The results.csv header: `point`, the swept keys, the result columns (`start`, `warm_from`
/// and the cold check's `cold_check_cost`, `cold_check_position_difference`,
/// `left_cold_optimum` with `--warm-start neighbour`), `message` (why a point has no solver
/// result), `solve_seconds` last.
pub fn header(keys: &[&str], warm: bool) -> Vec<String> {
    let mut h = vec!["point".to_string()];
    h.extend(keys.iter().map(|k| k.to_string()));
    h.extend(
        [
            "status",
            "converged",
            "exit_code",
            "iterations",
            "cost",
            "cost_control",
            "cost_smoothness",
            "cost_terminal",
            "cost_obstacle",
            "cost_time",
            "terminal_position_error",
            "terminal_velocity_error",
            "knot_clearance",
            "path_clearance",
            "duration",
            "collision_free",
            "goal_reached",
            "warnings",
        ]
        .map(String::from),
    );
    if warm {
        h.extend(
            ["start", "warm_from", "cold_check_cost", "cold_check_position_difference", "left_cold_optimum"]
                .map(String::from),
        );
    }
    h.extend(["message", "problem_hash", "trajectory", "solve_seconds"].map(String::from));
    h
}

/// Trajectory files per subdirectory of `trajectories/`: a parallel file system (Lustre, GPFS)
/// slows down on directories of millions of entries.
pub const TRAJECTORIES_PER_DIRECTORY: usize = 1000;

/// Point `p`'s trajectory file inside `trajectories/`: `KKK/NNNNNN.csv`, the point number
/// zero-padded to 6 digits in the subdirectory `p / 1000` zero-padded to 3.
pub fn trajectory_name(point: usize) -> String {
    format!("{:03}/{point:06}.csv", point / TRAJECTORIES_PER_DIRECTORY)
}

/// The prefix of results.csv's `problem_hash` cells: `h` and the 16 hex digits of the summary's
/// `problem_hash`, so that a dataframe reader keeps it a string (`0431757891177239` would be an
/// integer, `129061266e471550` a float).
pub const HASH_PREFIX: &str = "h";

fn fields(r: &PointResult, warm: bool) -> Vec<String> {
    let f = float_text::format;
    let mut row = vec![r.point.to_string()];
    row.extend(r.values.iter().cloned());
    row.extend([
        r.status.clone(),
        r.converged.to_string(),
        r.exit_code.to_string(),
        r.iterations.to_string(),
        f(r.cost),
        f(r.cost_control),
        f(r.cost_smoothness),
        f(r.cost_terminal),
        f(r.cost_obstacle),
        f(r.cost_time),
        f(r.terminal_position_error),
        f(r.terminal_velocity_error),
        f(r.knot_clearance),
        f(r.path_clearance),
        f(r.duration),
        r.collision_free.to_string(),
        r.goal_reached.to_string(),
        r.warnings.to_string(),
    ]);
    if warm {
        match r.start {
            Start::Cold => row.extend(["cold".to_string(), String::new()]),
            Start::Warm { from } => row.extend(["warm".to_string(), from.to_string()]),
        }
        match r.cold_check {
            None => row.extend([String::new(), String::new(), String::new()]),
            Some(c) => row.extend([
                f(c.cost),
                f(c.position_difference),
                c.left_cold_optimum.map_or_else(String::new, |b| b.to_string()),
            ]),
        }
    }
    let trajectory = r.trajectory.map_or_else(String::new, |_| format!("trajectories/{}", trajectory_name(r.point)));
    let hash = format!("{HASH_PREFIX}{}", r.problem_hash);
    row.extend([r.message.clone().unwrap_or_default(), hash, trajectory, f(r.solve_seconds)]);
    row
}

/// Writes results.csv (or a shard's CSV): the header, then the rows in the order given.
pub fn write_results(out: impl Write, keys: &[&str], warm: bool, rows: &[PointResult]) -> io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    let err = crate::io::output::csv_io_error;
    w.write_record(header(keys, warm)).map_err(err)?;
    for r in rows {
        w.write_record(fields(r, warm)).map_err(err)?;
    }
    w.flush()
}

/// Floats as text that parses back to the same value: shortest round trip, `inf`, `-inf`,
/// `nan` (the summary's spelling).
pub mod float_text {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn format(x: f64) -> String {
        if x.is_nan() { "nan".to_string() } else { crate::io::output::format_float(x) }
    }

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&format(*x))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(|_| serde::de::Error::custom(format!("`{text}` is not a number")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_survive_the_journal_exactly() {
        for x in [0.1, -0.0, 1e-300, f64::INFINITY, f64::NEG_INFINITY, 12.378_874_123_456_79] {
            assert_eq!(float_text::format(x).parse::<f64>().unwrap().to_bits(), x.to_bits());
        }
        assert!(float_text::format(f64::NAN).parse::<f64>().unwrap().is_nan());
        let r = PointResult::failed(3, vec!["1".into()], status::WORKER_DIED, "killed".into(), "ab".into());
        let back: PointResult = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(back.point, 3);
        assert!(back.cost.is_nan());
    }

    #[test]
    fn a_cold_check_tells_another_optimum_from_the_same_one() {
        let warm = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]];
        // 3.2e-5 m apart is one optimum solved twice (the largest such gap measured); 5 mm is not.
        let near = [[0.0, 0.0], [1.0, 1.0 + 3.2e-5], [2.0, 2.0]];
        let far = [[0.0, 0.0], [1.0 + 3e-3, 1.0 - 4e-3], [2.0, 2.0]];
        let same = ColdCheck::compare((10.0, Some(&warm[..])), (10.0 + 9e-6, Some(&near[..])));
        assert_eq!(same.left_cold_optimum, Some(false));
        assert!((same.position_difference - 3.2e-5).abs() < 1e-15);
        let moved = ColdCheck::compare((10.0, Some(&warm[..])), (10.0, Some(&far[..])));
        assert_eq!(moved.left_cold_optimum, Some(true));
        assert!((moved.position_difference - 5e-3).abs() < 1e-15, "{}", moved.position_difference);
        let costlier = ColdCheck::compare((10.0, Some(&warm[..])), (10.0 - 2e-5, Some(&warm[..])));
        assert_eq!((costlier.left_cold_optimum, costlier.position_difference), (Some(true), 0.0));
        let failed = ColdCheck::compare((10.0, Some(&warm[..])), (f64::NAN, None));
        assert_eq!(failed.left_cold_optimum, None);
        assert!(failed.cost.is_nan() && failed.position_difference.is_nan());
    }

    #[test]
    fn the_header_and_a_row_line_up() {
        let r = PointResult::failed(7, vec!["250".into(), "[9, 7]".into()], status::ERROR, "x".into(), "ab".into());
        for warm in [false, true] {
            assert_eq!(header(&["a", "b"], warm).len(), fields(&r, warm).len());
        }
        let mut out = Vec::new();
        write_results(&mut out, &["weights.obstacle", "goal.position"], false, &[r]).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.starts_with("point,weights.obstacle,goal.position,status,converged,exit_code,"), "{text}");
        assert!(text.contains("\n7,250,\"[9, 7]\",error,false,1,0,nan,"), "{text}");
        assert!(text.trim_end().ends_with(",x,hab,,0.0"), "{text}");
        assert_eq!(trajectory_name(7), "000/000007.csv");
        assert_eq!(trajectory_name(1_234_567), "1234/1234567.csv");
    }
}
