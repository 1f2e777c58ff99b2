//! The outputs of a 3D plan: the trajectory CSV rows (`k,t,px,py,pz,vx,vy,vz,ax,ay,az`, the
//! planar format with a z column per quantity; what is written is what `--compare` compares)
//! and the summary JSON (a subset of the planar summary's fields, with `dimension: 3`, the
//! starts, where the path comes closest, the `limits` object of the planar summary with
//! 3-vectors, and with `"global"` the routes).

use std::io::{self, Write};

use serde::Serialize;

use crate::human::fixed;
use crate::io::json::{lossy_path, number, numbers};
use crate::io::output::format_float;
use crate::io::summary::{LimitReports, RouteGeometry, RouteJson, RouteOutcome, RouteSearchJson, routes_json};
use crate::model::limits::limit_reports_of;
use crate::model::problem::Problem;
use crate::model::trajectory::{control_index, state_index, variable_count};
use crate::solver::ipopt::IPOPT_VERSION;
use crate::strategy::spatial::SpatialPlan;

/// The 3D CSV header, fixed by the interface.
pub const SPATIAL_CSV_HEADER: [&str; 11] = ["k", "t", "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az"];

/// Columns of a 3D CSV row.
pub const SPATIAL_CSV_COLUMNS: usize = SPATIAL_CSV_HEADER.len();

/// One 3D CSV row as numbers; `None` is an empty field (the last row's controls).
pub type SpatialRow = [Option<f64>; SPATIAL_CSV_COLUMNS];

/// A row: index k, time t, position and velocity, and the control in force (`None` on the last row).
fn spatial_row(k: usize, t: f64, p: &[f64], v: &[f64], u: Option<&[f64]>) -> SpatialRow {
    let mut row = [None; SPATIAL_CSV_COLUMNS];
    row[0] = Some(k as f64);
    row[1] = Some(t);
    for (cell, &x) in row[2..].iter_mut().zip(p.iter().chain(v).chain(u.into_iter().flatten())) {
        *cell = Some(x);
    }
    row
}

/// z as the rows of the 3D trajectory CSV: row k holds t_k = k·dt, x_k and the control applied
/// on [t_k, t_{k+1}) (empty on the last row).
pub fn spatial_rows(problem: &Problem<3>, z: &[f64]) -> Vec<SpatialRow> {
    (0..=problem.steps)
        .map(|k| {
            let x = state_index::<3>(k);
            let u = control_index::<3>(k);
            let control = (k < problem.steps).then(|| &z[u..u + 3]);
            spatial_row(k, k as f64 * problem.dt, &z[x..x + 3], &z[x + 3..x + 6], control)
        })
        .collect()
}

/// z sampled at t = i·`sample_dt` (and at T if the grid does not land on it) as 3D CSV rows,
/// exactly as 2D `--sample-dt` does (`io::dense`): `k` is the sample index, each row the exact
/// state at t and the control in force on the interval holding t, the row at T x_N with empty
/// controls.
pub fn spatial_dense_rows(
    problem: &Problem<3>,
    z: &[f64],
    sample_dt: f64,
) -> Result<Vec<SpatialRow>, crate::io::dense::DenseError> {
    let n = problem.steps;
    let horizon = n as f64 * problem.dt;
    let count = crate::io::dense::dense_row_count(horizon, sample_dt)?;
    Ok((0..count)
        .map(|i| {
            let t = if i == count - 1 { horizon } else { i as f64 * sample_dt };
            match crate::io::dense::interval_at(n, problem.dt, t) {
                Some((k, tau)) => {
                    let (p, v) = problem.motion_at(z, k, tau);
                    let u = control_index::<3>(k);
                    spatial_row(i, t, &p, &v, Some(&z[u..u + 3]))
                }
                None => {
                    let x = state_index::<3>(n);
                    spatial_row(i, t, &z[x..x + 3], &z[x + 3..x + 6], None)
                }
            }
        })
        .collect())
}

/// Writes rows as the 3D trajectory CSV (header [`SPATIAL_CSV_HEADER`]), as 2D rows are written.
pub fn write_spatial_rows(out: impl Write, rows: &[SpatialRow]) -> io::Result<()> {
    crate::io::output::write_rows_with_header(out, &SPATIAL_CSV_HEADER, rows)
}

/// Reads a 3D trajectory CSV as plan writes it (header exactly [`SPATIAL_CSV_HEADER`]) into the
/// variable layout of a problem of `steps` × `dt`: a starting trajectory (`--init`,
/// `initial_guess.from_csv`). Every row's k and t must be on the grid, every cell but the last
/// row's controls a finite number. The error says which line and cell, for the caller to name
/// its key.
pub fn read_spatial_trajectory(path: &std::path::Path, steps: usize, dt: f64) -> Result<Vec<f64>, String> {
    let shown = path.display();
    let limit = 64 * 1024 * 1024 + 4096 * steps as u64;
    let bytes = crate::io::output::read_bounded(path, limit)
        .map_err(|e| format!("cannot read {shown}: {e}"))?
        .ok_or_else(|| format!("{shown} is larger than {limit} bytes, more than a plan of {steps} steps"))?;
    let mut reader = csv::ReaderBuilder::new().has_headers(true).from_reader(bytes.as_slice());
    let header = reader.headers().map_err(|e| format!("{shown}: {e}"))?.clone();
    if !header.iter().eq(SPATIAL_CSV_HEADER.iter().copied()) {
        return Err(format!(
            "{shown}: the header is `{}`; a 3D problem starts from a 3D trajectory CSV with the header `{}`",
            header.iter().collect::<Vec<_>>().join(","),
            SPATIAL_CSV_HEADER.join(",")
        ));
    }
    let mut z = vec![0.0; variable_count::<3>(steps)];
    let mut rows = 0;
    for (k, record) in reader.records().enumerate() {
        let record = record.map_err(|e| format!("{shown}: {e}"))?;
        let line = record.position().map_or(k + 2, |p| p.line() as usize);
        if k > steps {
            return Err(format!(
                "{shown} has more than {} data rows; horizon.steps = {steps} needs k = 0..{steps}",
                steps + 1
            ));
        }
        let cell = |c: usize| -> Result<Option<f64>, String> {
            let text = record.get(c).unwrap_or("");
            if text.is_empty() {
                return Ok(None);
            }
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some(v)),
                _ => Err(format!("{shown}, line {line}: {} = `{text}` is not a finite number", SPATIAL_CSV_HEADER[c])),
            }
        };
        let (kk, t) = (cell(0)?, cell(1)?);
        let on_grid = t.is_some_and(|t| (t - k as f64 * dt).abs() <= 1e-9 * (1.0 + t.abs()));
        if kk != Some(k as f64) || !on_grid {
            return Err(format!(
                "{shown}, line {line}: expected k = {k}, t = {} (horizon.dt = {dt})",
                format_float(k as f64 * dt)
            ));
        }
        for c in 0..6 {
            z[state_index::<3>(k) + c] = cell(2 + c)?.ok_or_else(|| {
                format!("{shown}, line {line} (k = {k}): column {} is empty", SPATIAL_CSV_HEADER[2 + c])
            })?;
        }
        if k < steps {
            for c in 0..3 {
                z[control_index::<3>(k) + c] = cell(8 + c)?.ok_or_else(|| {
                    format!(
                        "{shown}, line {line} (k = {k}): column {} is empty; every row but the last (k = {steps}) needs a control",
                        SPATIAL_CSV_HEADER[8 + c]
                    )
                })?;
            }
        }
        rows += 1;
    }
    if rows != steps + 1 {
        return Err(format!(
            "{shown} has {rows} data rows; horizon.steps = {steps} needs {} (k = 0..{steps})",
            steps + 1
        ));
    }
    Ok(z)
}

/// One start of a 3D run in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct SpatialStartJson {
    pub guess: String,
    pub status: &'static str,
    pub converged: bool,
    pub iterations: u32,
    #[serde(serialize_with = "number")]
    pub cost: f64,
    /// This start's exact path clearance.
    #[serde(serialize_with = "number")]
    pub path_clearance: f64,
    pub goal_reached: bool,
}

/// The summary JSON of a 3D run.
#[derive(Debug, Clone, Serialize)]
pub struct SpatialSummary {
    pub schema_version: u32,
    pub dimension: usize,
    #[serde(serialize_with = "lossy_path")]
    pub config: std::path::PathBuf,
    pub set: Vec<String>,
    pub exit_code: u8,
    pub status: &'static str,
    pub converged: bool,
    pub iterations: u32,
    #[serde(serialize_with = "number")]
    pub cost: f64,
    #[serde(serialize_with = "number")]
    pub terminal_position_error: f64,
    #[serde(serialize_with = "number")]
    pub terminal_velocity_error: f64,
    pub goal_reached: bool,
    #[serde(serialize_with = "number")]
    pub goal_tolerance: f64,
    #[serde(serialize_with = "number")]
    pub goal_velocity_tolerance: f64,
    /// Whether the exact path stays out of every obstacle (path_clearance ≥ 0; true without).
    pub collision_free: bool,
    /// Smallest signed distance from a knot to an obstacle (m; 1.7976931348623157e308, ∞, without obstacles).
    #[serde(serialize_with = "number")]
    pub knot_clearance: f64,
    /// Smallest signed distance of the exact continuous path to an obstacle (m), reached at
    /// `path_clearance_time` (`Problem::exact_path_clearance`).
    #[serde(serialize_with = "number")]
    pub path_clearance: f64,
    #[serde(serialize_with = "number")]
    pub path_clearance_time: f64,
    #[serde(serialize_with = "numbers")]
    pub path_clearance_position: Vec<f64>,
    /// Each configured limit and the largest value the exact path reaches against it (as in 2D).
    pub limits: LimitReports<3>,
    pub trajectory_written: bool,
    /// `--compare`'s result, as in the 2D summary (absent without `--compare`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compare: Option<crate::io::compare::Comparison>,
    /// Every start solved (one without multi-start) and the index of the one returned.
    pub starts: Vec<SpatialStartJson>,
    pub chosen_start: usize,
    /// With `"global"` only: the front-end (as in 2D; `route_search.margin_from` is `"default"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub route_search: Option<RouteSearchJson>,
    /// With `"global"` only: every route, shortest first, and what its start's solve made of it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub routes: Option<Vec<RouteJson>>,
    pub warnings: Vec<String>,
    /// `vehicle_radius`, `workspace_clearance`, `workspace`, `unsafe_export` (`io::body`).
    #[serde(flatten)]
    pub body: crate::io::body::BodyJson,
    #[serde(serialize_with = "number")]
    pub solve_seconds: f64,
    pub plan_version: &'static str,
    pub ipopt_version: &'static str,
}

impl SpatialSummary {
    /// The summary of z (states rolled out from the start) after a solve with this status.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        config: std::path::PathBuf,
        problem: &Problem<3>,
        goal_tolerances: (f64, f64),
        z: &[f64],
        status: &'static str,
        converged: bool,
        iterations: u32,
        solve_seconds: f64,
    ) -> SpatialSummary {
        let n = problem.steps;
        let x = state_index::<3>(n);
        let error =
            |offset: usize, goal: &[f64; 3]| (0..3).map(|i| (z[x + offset + i] - goal[i]).powi(2)).sum::<f64>().sqrt();
        let terminal_position_error = error(0, &problem.goal[0]);
        let terminal_velocity_error = error(3, &problem.goal[1]);
        let union = problem.union();
        let knot_clearance = if problem.obstacles.is_empty() {
            f64::INFINITY
        } else {
            (0..=n)
                .map(|k| {
                    let s = state_index::<3>(k);
                    problem.body(union.signed_distance([z[s], z[s + 1], z[s + 2]]))
                })
                .fold(f64::INFINITY, f64::min)
        };
        let clearance = problem.path_clearance_in(&union, z);
        let (path_clearance, time, position) = match clearance {
            Some(c) => (c.distance, c.time, c.position.to_vec()),
            None => (f64::INFINITY, 0.0, Vec::new()),
        };
        let mut warnings = Vec::new();
        if let Some(c) = clearance.filter(|c| !c.exact) {
            warnings.push(format!(
                "path_clearance {} m is a certified lower bound, not the exact minimum (a point of the path is at {} m)",
                c.distance, c.attained
            ));
        }
        let limits = LimitReports(limit_reports_of(
            problem.max_accel,
            &problem.limits,
            n,
            problem.dt,
            |k| std::array::from_fn(|i| z[state_index::<3>(k) + 3 + i]),
            |k| std::array::from_fn(|i| z[control_index::<3>(k) + i]),
        ));
        SpatialSummary {
            schema_version: 1,
            dimension: 3,
            config,
            set: Vec::new(),
            exit_code: 0,
            status,
            converged,
            iterations,
            cost: problem.cost(z),
            terminal_position_error,
            terminal_velocity_error,
            goal_reached: terminal_position_error <= goal_tolerances.0 && terminal_velocity_error <= goal_tolerances.1,
            goal_tolerance: goal_tolerances.0,
            goal_velocity_tolerance: goal_tolerances.1,
            collision_free: path_clearance >= 0.0,
            knot_clearance,
            path_clearance,
            path_clearance_time: time,
            path_clearance_position: position,
            body: crate::io::body::BodyJson::of(problem, z),
            limits,
            trajectory_written: false,
            compare: None,
            starts: Vec::new(),
            chosen_start: 0,
            route_search: None,
            routes: None,
            warnings,
            solve_seconds,
            plan_version: env!("CARGO_PKG_VERSION"),
            ipopt_version: IPOPT_VERSION,
        }
    }

    /// The findings a converged 3D result must not keep silent: a collision, a missed goal.
    pub fn findings(&self) -> Vec<String> {
        let mut findings = Vec::new();
        if self.path_clearance < 0.0 {
            findings.push(format!(
                "the exact path enters an obstacle: {} m at t = {} s, {:?} (knots: {} m)",
                fixed(self.path_clearance, 6),
                fixed(self.path_clearance_time, 4),
                self.path_clearance_position,
                fixed(self.knot_clearance, 6)
            ));
        }
        if !self.goal_reached {
            findings.push(format!(
                "the goal is missed: terminal error {} m (goal.tolerance {} m), {} m/s (goal.velocity_tolerance {} m/s)",
                fixed(self.terminal_position_error, 6),
                fixed(self.goal_tolerance, 6),
                fixed(self.terminal_velocity_error, 6),
                fixed(self.goal_velocity_tolerance, 6)
            ));
        }
        findings
    }

    /// The two-line human report for stderr.
    pub fn human(&self) -> String {
        use crate::io::summary::{clearance_text, starts_text};
        let clearance = clearance_text(
            !self.path_clearance.is_infinite(),
            self.path_clearance,
            self.knot_clearance,
            self.collision_free,
        );
        let converged = self.starts.iter().filter(|s| s.converged).count();
        let guess = self.starts.get(self.chosen_start).map_or("", |s| s.guess.as_str());
        let starts = starts_text(self.starts.len(), converged, self.chosen_start, guess);
        let routes = crate::io::summary::routes_text(self.route_search.as_ref(), self.routes.as_deref());
        format!(
            "plan: 3D, {} after {} iterations; cost {}{starts}\nplan: terminal error {} m, {} m/s; {clearance}; solve {:.1} ms{routes}",
            self.status,
            self.iterations,
            fixed(self.cost, 6),
            fixed(self.terminal_position_error, 6),
            fixed(self.terminal_velocity_error, 6),
            self.solve_seconds * 1e3
        )
    }
}

/// The summary's `route_search` and `routes` of a 3D plan (both `None` without `"global"`).
pub fn spatial_routes_json(plan: &SpatialPlan) -> (Option<RouteSearchJson>, Option<Vec<RouteJson>>) {
    let Some(search) = &plan.routes else { return (None, None) };
    let geometry = search.routes.iter().map(|r| RouteGeometry {
        length: r.length,
        waypoints: r.waypoints.iter().map(|w| w.to_vec()).collect(),
        sides: r.sides.clone(),
    });
    let outcome = |index: usize| {
        plan.starts.get(index).map(|s| RouteOutcome {
            status: s.outcome.status.name(),
            converged: s.outcome.status.converged(),
            cost: s.cost,
            path_clearance: s.clearance,
            goal_reached: s.goal_reached,
        })
    };
    let (json, list) =
        routes_json(search.margin, "default", search.cut_short, search.first_start, plan.chosen, geometry, outcome);
    (Some(json), Some(list))
}
