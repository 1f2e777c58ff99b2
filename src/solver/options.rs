//! The Ipopt options plan sets, as data: its defaults (printed by `--print-config`, read from
//! there by the bare-C benchmark baseline), the assembly for one solve, and the options Ipopt may
//! accept by name but be unable to use.

use std::time::Duration;

use crate::model::problem::{OptionValue, Problem, SolverSettings};
use crate::solver::ipopt::{IpoptError, SolveOutcome};
use crate::solver::status::SolveStatus;

/// Ipopt's print level used for `--verbose` when the config leaves `solver.print_level` at 0.
pub(crate) const VERBOSE_PRINT_LEVEL: u8 = 5;

/// MUMPS settings plan uses by default, each overridable in `[solver.ipopt]`: a smaller initial
/// workspace (MUMPS grows it itself when short), no minimum iterative refinement, and no MUMPS
/// scaling or permuting scaling (the KKT matrices here are well scaled). Measured in
/// BENCHMARKS.md on every config in `configs/` and at N = 2000: identical iterations and the same
/// trajectories to ~1e-15, 13–21 % less time.
///
/// `mumps_pivot_order = 2` (AMF) makes every result reproducible byte for byte: MUMPS's automatic
/// choice (7) uses AMF below 10 000 KKT rows (N < 1000, so no config in `configs/` changes) and
/// METIS above, whose orderings and so the last digits of the trajectory vary from run to run.
/// Of the deterministic orderings AMF is the fastest at every N measured (BENCHMARKS.md: AMD 0,
/// PORD 4 and QAMD 6 are slower); `mumps_pivot_order = 7` in `[solver.ipopt]` restores the
/// automatic, non-deterministic choice.
pub const DEFAULT_IPOPT_OPTIONS: [(&str, i32); 5] = [
    ("mumps_mem_percent", 5),
    ("min_refinement_steps", 0),
    ("mumps_scaling", 0),
    ("mumps_permuting_scaling", 0),
    ("mumps_pivot_order", 2),
];

/// The Ipopt options plan sets for a problem (after the shim's fixed `sb` and `option_file_name`).
/// Later entries win, so `[solver.ipopt]` overrides the defaults, and `extra` (a caller's own)
/// overrides both; with `remaining` time, `max_cpu_time` is at most that.
pub fn ipopt_options<const D: usize>(
    problem: &Problem<D>,
    verbose: bool,
    extra: &[(String, OptionValue)],
    remaining: Option<Duration>,
) -> Vec<(String, OptionValue)> {
    settings_options(&problem.solver, verbose, extra, remaining)
}

/// [`ipopt_options`] from the `[solver]` settings alone (what a problem of any dimension has).
pub fn settings_options(
    solver: &SolverSettings,
    verbose: bool,
    extra: &[(String, OptionValue)],
    remaining: Option<Duration>,
) -> Vec<(String, OptionValue)> {
    let mut print_level = solver.print_level;
    if verbose && print_level == 0 {
        print_level = VERBOSE_PRINT_LEVEL;
    }
    let mut options = vec![
        ("tol".to_string(), OptionValue::Num(solver.tol)),
        ("max_iter".to_string(), OptionValue::Int(solver.max_iter.min(i32::MAX as u32) as i32)),
        ("print_level".to_string(), OptionValue::Int(i32::from(print_level))),
    ];
    options.extend(DEFAULT_IPOPT_OPTIONS.iter().map(|&(name, value)| (name.to_string(), OptionValue::Int(value))));
    options.extend_from_slice(&solver.ipopt);
    options.extend_from_slice(extra);
    if let Some(left) = remaining {
        // Ipopt wants max_cpu_time > 0; a stricter limit the user set in [solver.ipopt] stays.
        let mut limit = left.as_secs_f64().max(1e-3);
        for (name, value) in &options {
            match (name == "max_cpu_time", value) {
                (true, OptionValue::Num(v)) => limit = limit.min(*v),
                (true, OptionValue::Int(v)) => limit = limit.min(f64::from(*v)),
                _ => {}
            }
        }
        options.push(("max_cpu_time".to_string(), OptionValue::Num(limit)));
    }
    options
}

/// `[solver.ipopt]` options that Ipopt 3.11 accepts by name and value but may be unable to use
/// at solve time (status `invalid_option`): they select a linear solver, scaling or dependency
/// detector that must be compiled in or loaded from a library (HSL's libhsl.so, Pardiso).
pub(crate) const SOLVE_TIME_CHECKED_OPTIONS: [&str; 4] =
    ["linear_solver", "linear_system_scaling", "nlp_scaling_method", "dependency_detector"];

/// Turns Ipopt's `invalid_option` status (options accepted by name, unusable at solve time) into
/// an error naming the `[solver.ipopt]` options that can cause it: it is bad input, not a result.
pub(crate) fn check_options_usable<const D: usize>(
    problem: &Problem<D>,
    outcome: &SolveOutcome,
) -> Result<(), IpoptError> {
    check_settings_usable(&problem.solver, outcome)
}

/// [`check_options_usable`] from the `[solver]` settings alone.
pub(crate) fn check_settings_usable(solver: &SolverSettings, outcome: &SolveOutcome) -> Result<(), IpoptError> {
    if outcome.status != SolveStatus::InvalidOption {
        return Ok(());
    }
    let given = &solver.ipopt;
    let suspects: Vec<&(String, OptionValue)> =
        given.iter().filter(|(name, _)| SOLVE_TIME_CHECKED_OPTIONS.contains(&name.as_str())).collect();
    let listed = if suspects.is_empty() { given.iter().collect() } else { suspects };
    let options = if listed.is_empty() {
        "the options plan set (no [solver.ipopt] option was given)".to_string()
    } else {
        listed.iter().map(|(n, v)| format!("solver.ipopt.{n} = {v}")).collect::<Vec<_>>().join(", ")
    };
    Err(IpoptError::OptionUnusable { options })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn max_cpu_time(options: &[(String, OptionValue)]) -> Option<&OptionValue> {
        options.iter().rev().find(|(n, _)| n == "max_cpu_time").map(|(_, v)| v)
    }

    #[test]
    fn the_run_budget_never_loosens_a_stricter_max_cpu_time_integer_or_number() {
        let mut p = Problem::seed();
        let budget = Some(Duration::from_secs(100));
        assert_eq!(max_cpu_time(&ipopt_options(&p, false, &[], budget)), Some(&OptionValue::Num(100.0)));
        for own in [OptionValue::Int(1), OptionValue::Num(1.0)] {
            p.solver.ipopt = vec![("max_cpu_time".to_string(), own)];
            assert_eq!(max_cpu_time(&ipopt_options(&p, false, &[], budget)), Some(&OptionValue::Num(1.0)));
        }
        // Without a budget the user's own option is passed as given.
        p.solver.ipopt = vec![("max_cpu_time".to_string(), OptionValue::Int(1))];
        assert_eq!(max_cpu_time(&ipopt_options(&p, false, &[], None)), Some(&OptionValue::Int(1)));
    }
}
