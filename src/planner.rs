//! The planner's library entry point: a validated `Problem` in, a solved `Trajectory` out.

use std::sync::atomic::AtomicBool;

use crate::cost::{CostTerms, cost_terms};
use crate::ipopt::{self, IpoptError, OptionValue, SolveOutcome};
use crate::nlp::MultipleShooting;
use crate::problem::Problem;
use crate::trajectory::Trajectory;

/// Ipopt's print level used for `--verbose` when the config leaves `solver.print_level` at 0.
pub const VERBOSE_PRINT_LEVEL: u8 = 5;

/// How to run a solve, beyond the problem itself.
#[derive(Debug, Clone, Copy, Default)]
pub struct SolveRequest<'a> {
    /// Show Ipopt's iteration log on standard error.
    pub verbose: bool,
    /// Raising this flag ends the solve at the next iteration.
    pub stop: Option<&'a AtomicBool>,
    /// Further Ipopt options, set after plan's own.
    pub extra_options: &'a [(String, OptionValue)],
}

/// The result of one solve: the final iterate (converged or not) and what Ipopt said about it.
#[derive(Debug, Clone)]
pub struct Solution {
    pub trajectory: Trajectory,
    pub outcome: SolveOutcome,
    pub cost_terms: CostTerms,
}

/// The Ipopt options plan sets for a problem (after the shim's fixed `sb` and `option_file_name`).
pub fn ipopt_options(problem: &Problem, request: &SolveRequest<'_>) -> Vec<(String, OptionValue)> {
    let mut print_level = problem.solver.print_level;
    if request.verbose && print_level == 0 {
        print_level = VERBOSE_PRINT_LEVEL;
    }
    let mut options = vec![
        ("tol".to_string(), OptionValue::Num(problem.solver.tol)),
        ("max_iter".to_string(), OptionValue::Int(problem.solver.max_iter.min(i32::MAX as u32) as i32)),
        ("print_level".to_string(), OptionValue::Int(i32::from(print_level))),
    ];
    options.extend_from_slice(&problem.solver.ipopt);
    options.extend_from_slice(request.extra_options);
    options
}

/// Solves the seed formulation of `problem` from the seed's initial guess.
pub fn solve(problem: &Problem, request: &SolveRequest<'_>) -> Result<Solution, IpoptError> {
    let nlp = MultipleShooting::new(problem);
    let mut z = nlp.initial_guess();
    let outcome = ipopt::solve(&nlp, &ipopt_options(problem, request), &mut z, request.stop)?;
    let trajectory = Trajectory { steps: problem.steps, dt: problem.dt, z };
    let cost_terms = cost_terms(problem, trajectory.stages());
    Ok(Solution { trajectory, outcome, cost_terms })
}
