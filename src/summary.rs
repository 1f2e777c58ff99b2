//! The run summary: the JSON object written by `--summary` and the short human report on stderr.

use std::path::PathBuf;

use serde::Serialize;

use crate::compare::Comparison;
use crate::cost::CostTerms;
use crate::ipopt::IPOPT_VERSION;
use crate::planner::Solution;
use crate::problem::Problem;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CostTermsJson {
    pub control: f64,
    pub smoothness: f64,
    pub terminal: f64,
    pub obstacle: f64,
}

impl From<CostTerms> for CostTermsJson {
    fn from(t: CostTerms) -> Self {
        CostTermsJson { control: t.control, smoothness: t.smoothness, terminal: t.terminal, obstacle: t.obstacle }
    }
}

/// Everything a sweep script or CI check needs about one run. Field order is the JSON order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub config: PathBuf,
    pub status: &'static str,
    pub converged: bool,
    pub ipopt_return_code: i32,
    pub iterations: u32,
    /// J at the returned trajectory (= the sum of `cost_terms`).
    pub cost: f64,
    pub cost_terms: CostTermsJson,
    /// |p_N − p_goal| in metres.
    pub terminal_position_error: f64,
    /// |v_N − v_goal| in metres per second.
    pub terminal_velocity_error: f64,
    /// Smallest signed distance from the knots to an obstacle (m); negative = inside; null
    /// without obstacles.
    pub knot_clearance: Option<f64>,
    pub steps: usize,
    pub dt: f64,
    /// Whether the trajectory CSV was written (not when the solve failed, unless --write-failed).
    pub trajectory_written: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compare: Option<Comparison>,
    pub warnings: Vec<String>,
    pub plan_version: &'static str,
    pub ipopt_version: &'static str,
    /// Wall time of the Ipopt solve.
    pub solve_seconds: f64,
    /// Wall time of the whole run, from start-up to writing the outputs.
    pub total_seconds: f64,
}

impl Summary {
    pub fn new(config: PathBuf, problem: &Problem, solution: &Solution, warnings: Vec<String>) -> Summary {
        let t = &solution.trajectory;
        Summary {
            config,
            status: solution.outcome.status.name(),
            converged: solution.outcome.status.converged(),
            ipopt_return_code: solution.outcome.status.ipopt_code(),
            iterations: solution.outcome.iterations,
            cost: solution.cost_terms.total(),
            cost_terms: solution.cost_terms.into(),
            terminal_position_error: t.terminal_position_error(&problem.goal),
            terminal_velocity_error: t.terminal_velocity_error(&problem.goal),
            knot_clearance: t.knot_clearance(&problem.obstacles),
            steps: problem.steps,
            dt: problem.dt,
            trajectory_written: false,
            compare: None,
            warnings,
            plan_version: env!("CARGO_PKG_VERSION"),
            ipopt_version: IPOPT_VERSION,
            solve_seconds: solution.outcome.solve_seconds,
            total_seconds: 0.0,
        }
    }

    /// The two-line human report for stderr.
    pub fn human(&self) -> String {
        let c = &self.cost_terms;
        let clearance = match self.knot_clearance {
            Some(d) => format!("knot clearance {d:.4} m"),
            None => "no obstacles".to_string(),
        };
        format!(
            "plan: {} after {} iterations; cost {:.6} (control {:.4}, smoothness {:.4}, terminal {:.4}, obstacle {:.4})\n\
             plan: terminal error {:.5} m, {:.5} m/s; {clearance}; solve {:.1} ms, total {:.1} ms",
            self.status,
            self.iterations,
            self.cost,
            c.control,
            c.smoothness,
            c.terminal,
            c.obstacle,
            self.terminal_position_error,
            self.terminal_velocity_error,
            self.solve_seconds * 1e3,
            self.total_seconds * 1e3,
        )
    }
}
