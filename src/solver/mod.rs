//! The Ipopt boundary: the only code that talks to Ipopt (all of its `unsafe` is in `ipopt`), the
//! options plan hands it, the named statuses it returns, and debug-build fault injection.

#[cfg(debug_assertions)]
pub mod fault;
pub mod ipopt;
pub mod options;
pub mod status;

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::model::problem::{OptionValue, Problem, SolverSettings};
use crate::solver::ipopt::{IpoptError, SolveOutcome};
use crate::transcription::INFINITE_BOUND;
use crate::transcription::nlp::Nlp;

/// One Ipopt solve of `nlp` from `x`, until `stop` is raised or `deadline` passes; in a debug build
/// through the fault injector when `PLAN_FAULT` asks for one.
pub fn solve_nlp<P: Nlp>(
    nlp: &P,
    options: &[(String, OptionValue)],
    x: &mut [f64],
    stop: Option<&AtomicBool>,
    deadline: Option<Instant>,
) -> Result<SolveOutcome, IpoptError> {
    #[cfg(debug_assertions)]
    if let Some(fault) = fault::from_env() {
        return ipopt::solve_until(&fault::Faulty::new(nlp, fault), options, x, stop, deadline);
    }
    ipopt::solve_until(nlp, options, x, stop, deadline)
}

/// Checks, without solving `problem`, that Ipopt accepts and can use the options a run of it
/// would set (`--check`): exactly those options (`options::ipopt_options`, as a run without
/// `--verbose` or a time budget builds them) handed to Ipopt on a one-variable NLP, followed by
/// `max_iter = 0`, `print_level = 0` and `output_file = ""` so that the probe iterates, prints and
/// writes nothing. Returns the errors a run would give: `OptionRejected` (an unknown name, a wrong
/// type, a value out of range), `OptionNul`, and `OptionUnusable` through
/// [`options::check_options_usable`] (accepted by name, unusable in this build, e.g.
/// `linear_solver = "ma27"`). Takes a few milliseconds; in debug builds it is not traced as a solve.
pub fn probe_options<const D: usize>(problem: &Problem<D>) -> Result<(), IpoptError> {
    probe_settings(&problem.solver)
}

/// [`probe_options`] from the `[solver]` settings alone (what a problem of any dimension has):
/// `--check` of a 3D run.
pub fn probe_settings(solver: &SolverSettings) -> Result<(), IpoptError> {
    let mut options = options::settings_options(solver, false, &[], None);
    options.extend([
        ("max_iter".to_string(), OptionValue::Int(0)),
        ("print_level".to_string(), OptionValue::Int(0)),
        ("output_file".to_string(), OptionValue::Str(String::new())),
    ]);
    let mut x = [0.5];
    let outcome = ipopt::probe(&Probe, &options, &mut x)?;
    options::check_settings_usable(solver, &outcome)
}

/// min (x − 1)² over one free variable: the smallest NLP Ipopt takes, for [`probe_options`].
struct Probe;

impl Nlp for Probe {
    fn variables(&self) -> usize {
        1
    }
    fn constraints(&self) -> usize {
        0
    }
    fn jacobian_nonzeros(&self) -> usize {
        0
    }
    fn hessian_nonzeros(&self) -> usize {
        1
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower[0] = -INFINITE_BOUND;
        upper[0] = INFINITE_BOUND;
    }
    fn constraint_bounds(&self, _lower: &mut [f64], _upper: &mut [f64]) {}
    fn objective(&self, x: &[f64]) -> f64 {
        (x[0] - 1.0).powi(2)
    }
    fn gradient(&self, x: &[f64], grad: &mut [f64]) {
        grad[0] = 2.0 * (x[0] - 1.0);
    }
    fn constraint_values(&self, _x: &[f64], _g: &mut [f64]) {}
    fn jacobian_structure(&self, _rows: &mut [i32], _cols: &mut [i32]) {}
    fn jacobian_values(&self, _x: &[f64], _values: &mut [f64]) {}
    fn hessian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        rows[0] = 0;
        cols[0] = 0;
    }
    fn hessian_values(&self, _x: &[f64], obj_factor: f64, _lambda: &[f64], values: &mut [f64]) {
        values[0] = 2.0 * obj_factor;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(option: (&str, OptionValue)) -> Problem {
        let mut problem = Problem::seed();
        problem.solver.ipopt.push((option.0.to_string(), option.1));
        problem
    }

    #[test]
    fn the_probe_refuses_what_a_run_refuses_and_passes_the_defaults() {
        probe_options(&Problem::seed()).unwrap();
        probe_options(&with(("mu_strategy", OptionValue::Str("adaptive".into())))).unwrap();
        let unusable = probe_options(&with(("linear_solver", OptionValue::Str("ma27".into())))).unwrap_err();
        assert!(
            matches!(&unusable, IpoptError::OptionUnusable { options } if options.contains("linear_solver")),
            "{unusable}"
        );
        let negative = probe_options(&with(("mu_init", OptionValue::Int(-1)))).unwrap_err();
        assert!(matches!(&negative, IpoptError::OptionRejected { name, .. } if name == "mu_init"), "{negative}");
        let unknown = probe_options(&with(("bogus", OptionValue::Int(1)))).unwrap_err();
        assert!(matches!(&unknown, IpoptError::OptionRejected { name, .. } if name == "bogus"), "{unknown}");
    }

    /// The oracle: a real solve of the problem (what a run does) gives the same verdict.
    #[test]
    fn the_probe_agrees_with_a_real_solve() {
        use crate::transcription::nlp::MultipleShooting;
        for option in [
            ("linear_solver", OptionValue::Str("ma27".into())),
            ("mu_init", OptionValue::Num(-1.0)),
            ("bogus", OptionValue::Int(1)),
            ("tol", OptionValue::Num(1e-9)),
        ] {
            let problem = with(option.clone());
            let nlp = MultipleShooting::new(&problem);
            let mut z = nlp.initial_guess();
            let run = ipopt::solve(&nlp, &options::ipopt_options(&problem, false, &[], None), &mut z, None)
                .and_then(|outcome| options::check_options_usable(&problem, &outcome));
            let probe = probe_options(&problem);
            assert_eq!(
                probe.as_ref().map_err(|e| e.to_string()),
                run.as_ref().map_err(|e| e.to_string()),
                "{option:?}"
            );
        }
    }

    #[test]
    fn the_probe_writes_no_output_file() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("ipopt.log");
        probe_options(&with(("output_file", OptionValue::Str(log.to_string_lossy().into_owned())))).unwrap();
        assert!(!log.exists(), "the probe wrote Ipopt's output file");
    }
}
