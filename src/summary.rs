//! The run summary: the JSON object written by `--summary` and the short human report on stderr.

use std::path::PathBuf;

use serde::Serialize;

use crate::compare::Comparison;
use crate::cost::CostTerms;
use crate::ipopt::IPOPT_VERSION;
use crate::planner::{Plan, Round};
use crate::problem::Problem;
use crate::trajectory::{ObstacleClearance, min_clearance};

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
    /// Whether terminal_position_error ≤ goal.tolerance.
    pub goal_reached: bool,
    pub goal_tolerance: f64,
    /// Smallest signed distance from the knots to an obstacle (m); negative = inside; null
    /// without obstacles.
    pub knot_clearance: Option<f64>,
    /// Smallest signed distance of the exact continuous path to an obstacle (m); null without
    /// obstacles.
    pub path_clearance: Option<f64>,
    /// Per obstacle: the closest approach of the exact path and where it happens.
    pub obstacle_clearance: Vec<ObstacleClearance>,
    /// `penalty.ensure_clearance` and whether it was reached (null without the option).
    pub ensure_clearance: Option<f64>,
    pub clearance_reached: Option<bool>,
    /// Every solve of the chosen start (one unless ensure_clearance refined it).
    pub rounds: Vec<Round>,
    /// Every start of the strategy, in order; `chosen` indexes it.
    pub strategy: &'static str,
    pub chosen_start: usize,
    pub starts: Vec<StartJson>,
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

/// One start of the strategy, as listed in the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StartJson {
    pub guess: String,
    pub status: &'static str,
    pub converged: bool,
    pub iterations: u32,
    pub rounds: usize,
    /// J of the configured problem at this start's trajectory.
    pub cost: f64,
    pub path_clearance: Option<f64>,
    pub solve_seconds: f64,
}

impl Summary {
    pub fn new(config: PathBuf, problem: &Problem, plan: &Plan, warnings: Vec<String>) -> Summary {
        let best = plan.best();
        let solution = &best.solution;
        let t = &solution.trajectory;
        let obstacle_clearance = t.path_clearance(&problem.obstacles);
        let terminal_position_error = t.terminal_position_error(&problem.goal);
        let starts = plan
            .starts
            .iter()
            .map(|s| StartJson {
                guess: s.guess.clone(),
                status: s.solution.outcome.status.name(),
                converged: s.converged(),
                iterations: s.iterations(),
                rounds: s.rounds.len(),
                cost: s.cost.total(),
                path_clearance: s.path_clearance,
                solve_seconds: s.rounds.iter().map(|r| r.solve_seconds).sum(),
            })
            .collect();
        Summary {
            config,
            status: solution.outcome.status.name(),
            converged: solution.outcome.status.converged(),
            ipopt_return_code: solution.outcome.status.ipopt_code(),
            iterations: best.iterations(),
            cost: best.cost.total(),
            cost_terms: best.cost.into(),
            terminal_position_error,
            terminal_velocity_error: t.terminal_velocity_error(&problem.goal),
            goal_reached: terminal_position_error <= problem.goal_tolerance,
            goal_tolerance: problem.goal_tolerance,
            knot_clearance: t.knot_clearance(&problem.obstacles),
            path_clearance: min_clearance(&obstacle_clearance),
            obstacle_clearance,
            ensure_clearance: problem.ensure_clearance,
            clearance_reached: problem.ensure_clearance.map(|_| best.clear),
            rounds: best.rounds.clone(),
            strategy: match problem.strategy {
                crate::problem::Strategy::BangBang => "bang-bang",
                crate::problem::Strategy::MultiStart => "multi-start",
            },
            chosen_start: plan.chosen,
            starts,
            steps: problem.steps,
            dt: problem.dt,
            trajectory_written: false,
            compare: None,
            warnings,
            plan_version: env!("CARGO_PKG_VERSION"),
            ipopt_version: IPOPT_VERSION,
            solve_seconds: plan.solve_seconds,
            total_seconds: 0.0,
        }
    }

    /// The two-line human report for stderr.
    pub fn human(&self) -> String {
        let c = &self.cost_terms;
        let clearance = match (self.knot_clearance, self.path_clearance) {
            (Some(k), Some(p)) => format!("clearance {p:.4} m (path), {k:.4} m (knots)"),
            _ => "no obstacles".to_string(),
        };
        let starts = if self.starts.len() > 1 {
            let converged = self.starts.iter().filter(|s| s.converged).count();
            format!(
                "; start {} of {} chosen ({converged} converged): {}",
                self.chosen_start + 1,
                self.starts.len(),
                self.starts[self.chosen_start].guess
            )
        } else {
            String::new()
        };
        let rounds = if self.rounds.len() > 1 { format!(" in {} rounds", self.rounds.len()) } else { String::new() };
        format!(
            "plan: {} after {} iterations{rounds}; cost {:.6} (control {:.4}, smoothness {:.4}, terminal {:.4}, obstacle {:.4}){starts}\n\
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
