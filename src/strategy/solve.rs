//! One solve of a problem: the configured transcription (multiple or single shooting) from a
//! starting point, and the exact-feasibility repair of a converged multiple-shooting solution.

use crate::model::dynamics::Dynamics;
use crate::model::free_time::{trajectory_cost_terms, trajectory_of};
use crate::model::guess::bang_bang_guess;
use crate::model::limits::clip_control;
use crate::model::problem::{Formulation, Problem};
use crate::model::trajectory::{control_index, roll_out, variable_count};
use crate::solver::options::{check_options_usable, ipopt_options};
use crate::strategy::result::Solution;
use crate::strategy::{PlanError, SolveRequest};
use crate::transcription::nlp::MultipleShooting;
use crate::transcription::single_shooting::SingleShooting;

/// Solves `problem` once from the starting point `z` (stage-major), with the configured
/// transcription. Single shooting uses only the controls of `z`; its states are rolled out.
pub fn solve_once_from<const D: usize>(
    problem: &Problem<D>,
    z: Vec<f64>,
    request: &SolveRequest<'_>,
) -> Result<Solution, PlanError> {
    let options = ipopt_options(problem, request.verbose, request.extra_options, request.remaining());
    let (z, outcome) = solve_with(problem, z, &options, request.stop, request.deadline)?;
    let trajectory = trajectory_of(problem, z);
    let cost_terms = trajectory_cost_terms(problem, &trajectory);
    Ok(Solution { trajectory, outcome, cost_terms })
}

/// One solve of `problem` from `z` with the Ipopt `options`, in the configured transcription:
/// the returned stage vector, made exactly feasible when multiple shooting converged (single
/// shooting's is rolled out from its controls), and Ipopt's outcome. With `horizon.free_time`
/// the segments' lengths follow the trajectory's variables (a `z` without them starts them at
/// `horizon.dt`; `free_time::trajectory_of` splits the result).
pub fn solve_with<const D: usize>(
    problem: &Problem<D>,
    z: Vec<f64>,
    options: &[(String, crate::model::problem::OptionValue)],
    stop: Option<&std::sync::atomic::AtomicBool>,
    deadline: Option<std::time::Instant>,
) -> Result<(Vec<f64>, crate::solver::ipopt::SolveOutcome), PlanError> {
    Ok(match problem.formulation {
        Formulation::MultipleShooting => {
            let nlp = MultipleShooting::new(problem);
            let mut z = z;
            nlp.extend_guess(&mut z);
            let outcome = crate::solver::solve_nlp(&nlp, options, &mut z, stop, deadline)?;
            check_options_usable(problem, &outcome)?;
            if outcome.status.converged() {
                make_exactly_feasible(problem, &mut z);
            }
            (z, outcome)
        }
        Formulation::SingleShooting => {
            let nlp = SingleShooting::new(problem)?;
            let mut u = nlp.controls(&z);
            let outcome = crate::solver::solve_nlp(&nlp, options, &mut u, stop, deadline)?;
            check_options_usable(problem, &outcome)?;
            (nlp.expand(&u), outcome)
        }
    })
}

/// Solves `problem` once from its configured starting point (`initial_guess.from_csv`, else the
/// seed guess), without refinement or further starts.
pub fn solve_once<const D: usize>(problem: &Problem<D>, request: &SolveRequest<'_>) -> Result<Solution, PlanError> {
    let z = problem.initial_trajectory.clone().unwrap_or_else(|| {
        if problem.waypoints.is_empty() {
            bang_bang_guess(problem)
        } else {
            crate::model::tour::straight_tour_guess(problem)
        }
    });
    solve_once_from(problem, crate::model::guess::lift(problem, z), request)
}

/// Re-rolls the states of a converged multiple-shooting solution from the start with its
/// (bound-clipped, and with `limits.max_accel_norm` norm-clipped) controls (`trajectory::roll_out`), so the returned trajectory satisfies
/// x_0 = start and x_{k+1} = A x_k + B u_k to rounding and the bounds exactly.
///
/// Ipopt relaxes bounds by `bound_relax_factor` (1e-8) while iterating and clips the final
/// controls back onto them, which leaves the states of a control on its bound inconsistent with
/// the dynamics by up to ~1e-8; the rollout moves the states by that much and no more.
pub(crate) fn make_exactly_feasible<const D: usize>(problem: &Problem<D>, z: &mut [f64]) {
    let order = problem.order();
    for k in 0..problem.steps {
        // Onto the box and the acceleration-norm ball, which Ipopt meets only to its tolerance
        // (with jerk input onto `limits.max_jerk`, the bound on the input).
        let j = control_index::<D>(order, k);
        match problem.input_bound() {
            Some(bound) if order == 2 => clip_control(&mut z[j..j + D], bound, problem.limits.max_accel_norm),
            Some(bound) => clip_control(&mut z[j..j + D], bound, None),
            None => {}
        }
    }
    let n = variable_count::<D>(order, problem.steps);
    if problem.free_time.is_some() && z.len() > n {
        // Each segment rolled out at its own length (the lengths after the trajectory).
        let (z, h) = z.split_at_mut(n);
        let lengths = crate::model::free_time::interval_lengths(&problem.time_segments(), h);
        crate::model::free_time::roll_out_timed(&lengths, &problem.start, z);
        return;
    }
    roll_out(&Dynamics::<D>::new(order, problem.dt), &problem.start, problem.steps, z);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::limits::norm;
    use crate::model::trajectory::{state_index, variable_count};
    use crate::transcription::single_shooting::{MAX_SINGLE_SHOOTING_STEPS, SingleShootingError};

    #[test]
    fn a_horizon_single_shooting_refuses_is_its_own_typed_error() {
        let mut problem = Problem::seed();
        problem.formulation = Formulation::SingleShooting;
        problem.steps = MAX_SINGLE_SHOOTING_STEPS + 1;
        let z = vec![0.0; variable_count::<2>(2, problem.steps)];
        match solve_once_from(&problem, z, &SolveRequest::default()) {
            Err(PlanError::SingleShooting(SingleShootingError::TooManySteps { steps, .. })) => {
                assert_eq!(steps, MAX_SINGLE_SHOOTING_STEPS + 1)
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn make_exactly_feasible_scales_a_control_beyond_the_norm_limit_onto_it() {
        let mut problem = Problem::seed();
        problem.steps = 2;
        problem.limits.max_accel_norm = Some(2.0);
        let mut z = vec![0.0; variable_count::<2>(2, 2)];
        z[control_index::<2>(2, 0)..control_index::<2>(2, 0) + 2]
            .copy_from_slice(&[1.6 * (1.0 + 1e-8), 1.2 * (1.0 + 1e-8)]);
        z[control_index::<2>(2, 1)..control_index::<2>(2, 1) + 2].copy_from_slice(&[1.0, -1.0]);
        make_exactly_feasible(&problem, &mut z);
        let u0 = &z[control_index::<2>(2, 0)..control_index::<2>(2, 0) + 2];
        assert!((u0[0] - 1.6).abs() < 1e-15 && (u0[1] - 1.2).abs() < 1e-15, "{u0:?}");
        assert!(norm(u0) <= 2.0 * (1.0 + f64::EPSILON));
        assert_eq!(
            &z[control_index::<2>(2, 1)..control_index::<2>(2, 1) + 2],
            &[1.0, -1.0],
            "inside the limit: untouched"
        );
    }

    /// Against the kinematics summed by hand from the clipped controls.
    #[test]
    fn make_exactly_feasible_clips_the_controls_and_re_rolls_every_state_from_the_start() {
        let mut problem = Problem::seed();
        problem.steps = 5;
        problem.start = [[1.0, 2.0], [-0.5, 0.25]].into();
        let a = problem.max_accel;
        let mut z = vec![7.0; variable_count::<2>(2, problem.steps)];
        let raw = [[a[0] + 1e-8, -a[1] - 1e-8], [0.3, 0.1], [-a[0] * 2.0, a[1]], [0.0, -0.2], [a[0], 9.0]];
        for (k, u) in raw.iter().enumerate() {
            z[control_index::<2>(2, k)..control_index::<2>(2, k) + 2].copy_from_slice(u);
        }
        make_exactly_feasible(&problem, &mut z);
        let (dt, mut p, mut v) = (problem.dt, [1.0, 2.0], [-0.5, 0.25]);
        for k in 0..=problem.steps {
            let x = &z[state_index::<2>(2, k)..state_index::<2>(2, k) + 4];
            for (i, want) in [p[0], p[1], v[0], v[1]].iter().enumerate() {
                assert!((x[i] - want).abs() < 1e-12, "x_{k}[{i}] = {} vs {want}", x[i]);
            }
            if k < problem.steps {
                let u = &z[control_index::<2>(2, k)..control_index::<2>(2, k) + 2];
                for c in 0..2 {
                    assert_eq!(u[c], raw[k][c].clamp(-a[c], a[c]), "u_{k}[{c}] clipped onto its bound");
                    p[c] += v[c] * dt + 0.5 * u[c] * dt * dt;
                    v[c] += u[c] * dt;
                }
            }
        }
    }
}
