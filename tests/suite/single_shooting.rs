//! The single-shooting NLP: its rollout against the dynamics, its gradient and full Hessian
//! against central finite differences (the tolerance model of tests/suite/derivatives.rs), Ipopt's own
//! derivative checker, and end-to-end solves against the multiple-shooting solution.

use crate::common::{
    Rng, assert_ipopt_derivative_checker_passes, check_derivatives, derivative_checker_problem, full_hessian,
    plain_cost, plain_step, two_obstacles, with_samples,
};
use std::time::Instant;

use plan::model::problem::Problem;
use plan::model::trajectory::{Stages, variable_count};
use plan::solver::ipopt::{self, SolveOutcome};
use plan::solver::options::ipopt_options;
use plan::solver::status::SolveStatus;
use plan::strategy::SolveRequest;
use plan::strategy::solve::{solve_once, solve_once_from};
use plan::transcription::nlp::Nlp;
use plan::transcription::single_shooting::{MAX_SINGLE_SHOOTING_STEPS, SingleShooting, SingleShootingError};

/// Where the rolled-out positions p_1..p_N lie relative to the first obstacle. The variables are
/// controls only, so a place is reached by choosing the start and the size of the controls.
#[derive(Clone, Copy, Debug)]
enum Place {
    /// Start at the obstacle's centre, |u| ≤ 0.1: every knot stays inside (for the seed's 5 s).
    Inside,
    /// Start on an edge, |u| ≤ 0.02: every knot within about 0.25 m (2.5/α) of it.
    OnEdge,
    /// Start at a corner, |u| ≤ 0.02.
    AtCorner,
    /// The bang-bang guess plus noise: a path straight through the obstacle.
    Through,
    /// Uniform controls within the bounds, from the seed start.
    Anywhere,
    /// |α z| > 700 for every softplus term: e^{αz} would overflow a naive formula.
    FarAway,
}

const PLACES: [Place; 6] =
    [Place::Inside, Place::OnEdge, Place::AtCorner, Place::Through, Place::Anywhere, Place::FarAway];

/// A problem whose start is moved for `place`, and a control vector for it.
fn random_point(rng: &mut Rng, problem: &Problem, place: Place) -> (Problem, Vec<f64>) {
    let mut p = problem.clone();
    let r = p.obstacles[0];
    let n = p.steps;
    let (start, amplitude) = match place {
        Place::Inside => ([(r.min[0] + r.max[0]) / 2.0, (r.min[1] + r.max[1]) / 2.0], 0.1),
        Place::OnEdge => ([r.min[0], rng.uniform(r.min[1] + 0.5, r.max[1] - 0.5)], 0.02),
        Place::AtCorner => (r.max, 0.02),
        Place::Through | Place::Anywhere => (p.start[0], p.max_accel[0]),
        Place::FarAway => ([1000.0, -1000.0], p.max_accel[0]),
    };
    p.start = [start, [0.0, 0.0]].into();
    let mut u: Vec<f64> = (0..2 * n).map(|_| rng.uniform(-amplitude, amplitude)).collect();
    if let Place::Through = place {
        let guess = SingleShooting::new(&p).unwrap().initial_guess();
        for (v, g) in u.iter_mut().zip(guess) {
            *v = g + 0.3 * *v / amplitude;
        }
    }
    (p, u)
}

/// Gradient against central differences of the objective, Hessian against central differences
/// of the gradient, with the error model of tests/suite/derivatives.rs (truncation plus rounding).
fn check_point(problem: &Problem, u: &[f64], what: &str) {
    check_derivatives(&SingleShooting::new(problem).unwrap(), u, what);
}

#[test]
fn gradient_and_hessian_match_finite_differences() {
    let mut rng = Rng(20261213);
    for problem in
        [Problem::seed(), two_obstacles(), with_samples(Problem::seed(), 4), with_samples(two_obstacles(), 3)]
    {
        for place in PLACES {
            for trial in 0..2 {
                let (p, u) = random_point(&mut rng, &problem, place);
                let what = format!(
                    "{place:?} #{trial}, {} obstacles, {} samples per step",
                    p.obstacles.len(),
                    p.samples_per_step
                );
                check_point(&p, &u, &what);
            }
        }
    }
}

#[test]
fn derivatives_hold_for_short_horizons_and_moving_starts() {
    // N = 1 has no smoothness term and no control-to-state reach-back; N = 2 has one pair.
    let mut rng = Rng(7);
    for steps in [1, 2, 3] {
        for samples in [1, 4] {
            let mut problem = with_samples(Problem::seed(), samples);
            problem.steps = steps;
            problem.dt = 1.0;
            for place in [Place::Inside, Place::OnEdge, Place::Anywhere] {
                let (mut p, u) = random_point(&mut rng, &problem, place);
                // A nonzero initial velocity exercises the A^k x_0 part of the rollout.
                p.start[1][0] = rng.uniform(-0.2, 0.2);
                p.start[1][1] = rng.uniform(-0.2, 0.2);
                check_point(&p, &u, &format!("steps = {steps}, samples = {samples}, {place:?}"));
            }
        }
    }
}

#[test]
fn hessian_scales_with_obj_factor() {
    let problem = two_obstacles();
    let mut rng = Rng(3);
    let (p, u) = random_point(&mut rng, &problem, Place::Through);
    let nlp = SingleShooting::new(&p).unwrap();
    let (one, half) = (full_hessian(&nlp, &u, 1.0), full_hessian(&nlp, &u, 0.5));
    for (r1, rh) in one.iter().zip(&half) {
        for (a, b) in r1.iter().zip(rh) {
            assert!((0.5 * a - b).abs() <= 1e-12 * (1.0 + a.abs()), "{a} vs {b}");
        }
    }
}

#[test]
fn hessian_pattern_is_the_full_lower_triangle() {
    for steps in [1, 2, 20] {
        let mut problem = Problem::seed();
        problem.steps = steps;
        let nlp = SingleShooting::new(&problem).unwrap();
        let n = nlp.variables();
        assert_eq!(n, 2 * steps);
        assert_eq!((nlp.constraints(), nlp.jacobian_nonzeros()), (0, 0));
        let nnz = nlp.hessian_nonzeros();
        assert_eq!(nnz, n * (n + 1) / 2);
        let (mut rows, mut cols) = (vec![-1; nnz], vec![-1; nnz]);
        nlp.hessian_structure(&mut rows, &mut cols);
        let mut seen = std::collections::HashSet::new();
        for e in 0..nnz {
            assert!(rows[e] >= cols[e] && cols[e] >= 0 && (rows[e] as usize) < n, "entry {e}");
            assert!(seen.insert((rows[e], cols[e])), "duplicate entry ({}, {})", rows[e], cols[e]);
        }
    }
}

#[test]
fn bounds_are_the_acceleration_box() {
    let mut problem = Problem::seed();
    problem.max_accel = [3.0, 2.0];
    let nlp = SingleShooting::new(&problem).unwrap();
    let (mut lower, mut upper) = (vec![0.0; nlp.variables()], vec![0.0; nlp.variables()]);
    nlp.variable_bounds(&mut lower, &mut upper);
    for k in 0..problem.steps {
        assert_eq!([lower[2 * k], lower[2 * k + 1]], [-3.0, -2.0]);
        assert_eq!([upper[2 * k], upper[2 * k + 1]], [3.0, 2.0]);
    }
}

#[test]
fn expand_satisfies_the_dynamics() {
    let mut rng = Rng(11);
    for samples in [1, 4] {
        let mut problem = with_samples(two_obstacles(), samples);
        problem.steps = 57;
        problem.dt = 0.13;
        problem.start =
            [[rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)], [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)]].into();
        let nlp = SingleShooting::new(&problem).unwrap();
        let u: Vec<f64> = (0..nlp.variables()).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let z = nlp.expand(&u);
        assert_eq!(z.len(), variable_count::<2>(2, problem.steps));
        let stages = Stages::<2>::new(problem.steps, &z);
        assert_eq!(stages.state(0), problem.start);
        for k in 0..problem.steps {
            assert_eq!(stages.control(k), [u[2 * k], u[2 * k + 1]], "u_{k}");
        }
        // The dynamics rolled out here with the README's A and B.
        let mut x: [f64; 4] = problem.start.as_flattened().try_into().unwrap();
        let mut states = vec![x];
        for k in 0..problem.steps {
            x = plain_step(problem.dt, x, [u[2 * k], u[2 * k + 1]]);
            states.push(x);
            let got = stages.state(k + 1);
            let got = got.as_flattened();
            for c in 0..4 {
                assert!(
                    (got[c] - x[c]).abs() <= 1e-12 * (1.0 + x[c].abs()),
                    "x_{}[{c}] = {} but A x + B u = {}",
                    k + 1,
                    got[c],
                    x[c]
                );
            }
        }
        // The objective is J on that trajectory by the README's formula, written in the test.
        let controls: Vec<[f64; 2]> = (0..problem.steps).map(|k| [u[2 * k], u[2 * k + 1]]).collect();
        let j: f64 = plain_cost(&problem, &states, &controls).iter().sum();
        let f = nlp.objective(&u);
        assert!(
            (f - j).abs() <= 1e-10 * (1.0 + j.abs()),
            "S = {samples}: objective {f} but J by the README formula {j}"
        );
    }
}

/// J of a stage-major trajectory z by the README's formula (`crate::common::plain_cost`, not plan's).
fn plain_j(problem: &Problem, z: &[f64]) -> f64 {
    let states: Vec<[f64; 4]> = (0..=problem.steps).map(|k| z[6 * k..6 * k + 4].try_into().unwrap()).collect();
    let controls: Vec<[f64; 2]> = (0..problem.steps).map(|k| z[6 * k + 4..6 * k + 6].try_into().unwrap()).collect();
    plain_cost(problem, &states, &controls).iter().sum()
}

/// ∂p_k/∂u_j = dt²(k − j − ½)·I and ∂v_k/∂u_j = dt·I for j < k (zero otherwise), per axis.
#[test]
fn rollout_sensitivities_match_the_closed_form() {
    for (steps, dt) in [(20, 0.25), (50, 0.1), (7, 1.3)] {
        let mut problem = Problem::seed();
        problem.steps = steps;
        problem.dt = dt;
        problem.start = [[0.0; 2]; 2].into(); // then z(U) is linear in U
        let nlp = SingleShooting::new(&problem).unwrap();
        for j in 0..steps {
            for axis in 0..2 {
                let mut u = vec![0.0; nlp.variables()];
                u[2 * j + axis] = 1.0;
                let z = nlp.expand(&u);
                let stages = Stages::<2>::new(steps, &z);
                for k in 0..=steps {
                    let x = stages.state(k);
                    let x = x.as_flattened();
                    let (p, v) = if k > j { (dt * dt * (k as f64 - j as f64 - 0.5), dt) } else { (0.0, 0.0) };
                    let other = 1 - axis;
                    let tol = 1e-12 * (1.0 + p.abs());
                    assert!((x[axis] - p).abs() <= tol, "N={steps} ∂p_{k}/∂u_{j}: {} vs {p}", x[axis]);
                    assert!((x[2 + axis] - v).abs() <= 1e-12, "N={steps} ∂v_{k}/∂u_{j}: {} vs {v}", x[2 + axis]);
                    assert_eq!((x[other], x[2 + other]), (0.0, 0.0), "axes are decoupled");
                }
            }
        }
    }
}

#[test]
fn initial_guess_is_the_bang_bang_controls() {
    for steps in [1, 7, 20] {
        let mut problem = Problem::seed();
        problem.steps = steps;
        let nlp = SingleShooting::new(&problem).unwrap();
        let u = nlp.initial_guess();
        let z = plan::model::guess::bang_bang_guess(&problem);
        let stages = Stages::<2>::new(steps, &z);
        assert_eq!(u.len(), 2 * steps);
        for k in 0..steps {
            assert_eq!([u[2 * k], u[2 * k + 1]], stages.control(k));
            let sign = if k < steps / 2 { 1.0 } else { -1.0 };
            assert_eq!([u[2 * k], u[2 * k + 1]], [sign * 1.5, sign * 1.5]);
        }
        assert_eq!(nlp.controls(&z), u);
    }
}

#[test]
fn long_horizons_are_refused_with_a_pointer_to_multiple_shooting() {
    let mut problem = Problem::seed();
    problem.steps = MAX_SINGLE_SHOOTING_STEPS;
    assert!(SingleShooting::new(&problem).is_ok());
    problem.steps = MAX_SINGLE_SHOOTING_STEPS + 1;
    let n = MAX_SINGLE_SHOOTING_STEPS + 1;
    let err = SingleShooting::new(&problem).err().expect("one step over the limit must be refused");
    assert_eq!(err, SingleShootingError::TooManySteps { steps: n, entries: 2 * n * (2 * n + 1) / 2 });
    let message = err.to_string();
    let (limit, over) = (MAX_SINGLE_SHOOTING_STEPS.to_string(), n.to_string());
    for needle in [limit.as_str(), over.as_str(), "dense", "solver.formulation = \"multiple-shooting\""] {
        assert!(message.contains(needle), "{needle:?} missing from: {message}");
    }
}

/// Solves `problem` by single shooting from the bang-bang controls; returns the expanded
/// trajectory and Ipopt's outcome.
fn solve_single(problem: &Problem) -> (Vec<f64>, SolveOutcome) {
    let nlp = SingleShooting::new(problem).unwrap();
    let mut u = nlp.initial_guess();
    let outcome = ipopt::solve(&nlp, &ipopt_options(problem, false, &[], None), &mut u, None).unwrap();
    (nlp.expand(&u), outcome)
}

fn max_position_difference(steps: usize, a: &[f64], b: &[f64]) -> f64 {
    let (a, b) = (Stages::<2>::new(steps, a), Stages::<2>::new(steps, b));
    (0..=steps)
        .flat_map(|k| {
            let (p, q) = (a.position(k), b.position(k));
            [(p[0] - q[0]).abs(), (p[1] - q[1]).abs()]
        })
        .fold(0.0, f64::max)
}

/// Ipopt's tolerance for the comparisons. At the default 1e-8 the multiple-shooting positions
/// are only within about 3e-6 of its own tightly converged solution (two obstacles: 2.8e-6), the
/// single-shooting ones within 7e-7, so 1e-6 agreement needs a tighter solve of both.
const COMPARISON_TOL: f64 = 1e-10;

fn tight(problem: &Problem) -> Problem {
    let mut p = problem.clone();
    p.solver.tol = COMPARISON_TOL;
    p
}

/// Asserts that the single-shooting result `z` (expanded) is the multiple-shooting result
/// `multiple`: positions within 1e-6, J within 1e-8 relative.
fn assert_same_trajectory(problem: &Problem, z: &[f64], multiple: &[f64], what: &str) {
    let dp = max_position_difference(problem.steps, z, multiple);
    assert!(dp <= 1e-6, "{what}: positions differ by {dp:e}");
    let j_single = plain_j(problem, z);
    let j_multiple = plain_j(problem, multiple);
    let rel = (j_single - j_multiple).abs() / j_multiple.abs();
    assert!(rel <= 1e-8, "{what}: J = {j_single} (single) vs {j_multiple} (multiple), relative {rel:e}");
}

#[test]
fn two_obstacle_solve_matches_multiple_shooting() {
    // From the same bang-bang controls both formulations reach the same local minimum.
    let problem = tight(&two_obstacles());
    let multiple = solve_once(&problem, &SolveRequest::default()).unwrap();
    assert!(multiple.outcome.status.converged(), "multiple shooting: {:?}", multiple.outcome);
    let (z, outcome) = solve_single(&problem);
    assert!(outcome.status.converged(), "single shooting: {outcome:?}");
    assert_same_trajectory(&problem, &z, &multiple.trajectory.z, "two obstacles");
    // Ipopt's objective is J at the expanded trajectory, up to its bound relaxation: it reports
    // J at its last iterate (|u| ≤ max_accel·(1 + 1e-8)) and then returns the controls projected
    // onto the original bounds, which `expand` rolls out.
    let j = plain_j(&problem, &z);
    assert!((outcome.objective - j).abs() <= 1e-8 * j, "{} vs {j}", outcome.objective);
}

/// On the seed (and with 4 samples per step) the two formulations leave the same bang-bang
/// controls for different local minima: multiple shooting, whose first iterate has every knot at
/// the origin, passes the obstacle below (J ≈ 12.38); single shooting, whose first iterate is the
/// rolled-out diagonal through the obstacle, passes above (J ≈ 13.33). Both minima are minima of
/// both formulations: each one, started in the other's basin, lands on the other's trajectory.
#[test]
fn seed_minima_are_shared_by_both_formulations() {
    for problem in [tight(&Problem::seed()), tight(&with_samples(Problem::seed(), 4))] {
        let what = format!("seed, {} samples per step", problem.samples_per_step);
        let nlp = SingleShooting::new(&problem).unwrap();
        let options = ipopt_options(&problem, false, &[], None);

        // Multiple shooting's minimum, found by single shooting from its controls.
        let multiple = solve_once(&problem, &SolveRequest::default()).unwrap();
        assert!(multiple.outcome.status.converged(), "{what}: multiple shooting: {:?}", multiple.outcome);
        let mut u = nlp.controls(&multiple.trajectory.z);
        let outcome = ipopt::solve(&nlp, &options, &mut u, None).unwrap();
        assert!(outcome.status.converged(), "{what}: single shooting, warm: {outcome:?}");
        assert_same_trajectory(&problem, &nlp.expand(&u), &multiple.trajectory.z, &format!("{what}, warm single"));

        // Single shooting's minimum from the bang-bang controls, found by multiple shooting from
        // its expanded trajectory.
        let (z, outcome) = solve_single(&problem);
        assert!(outcome.status.converged(), "{what}: single shooting: {outcome:?}");
        let warm = solve_once_from(&problem, z.clone(), &SolveRequest::default()).unwrap();
        assert!(warm.outcome.status.converged(), "{what}: multiple shooting, warm: {:?}", warm.outcome);
        assert_same_trajectory(&problem, &z, &warm.trajectory.z, &format!("{what}, warm multiple"));
    }
}

/// Ipopt's checker (`derivative_test=second-order`) on the single-shooting NLP reports no errors.
#[test]
fn ipopt_derivative_checker_reports_no_errors() {
    let mut problem = derivative_checker_problem();
    problem.guess_accel = [0.02, 0.01]; // small controls keep the rolled-out knots near the origin
    let nlp = SingleShooting::new(&problem).unwrap();
    assert_ipopt_derivative_checker_passes(&problem, &nlp, &mut nlp.initial_guess());
}

/// Iterations and solve times of both formulations at N = 20, 200, 500 over T = 5 s (printed:
/// a measurement), and what the README says of them (checked): both converge, each to Ipopt's
/// objective equal to J by the README's formula on its trajectory; from the seed's guess
/// single shooting lands on the other homotopy class at N = 20 (J 7.6 % higher, measured
/// 7.64e-2), and on the same optimum as multiple shooting at N = 200 and 500 (positions within
/// 5.2e-6 and 4.5e-6 m, J within 1.1e-7 and 2.9e-8 relative, measured). The release stage runs
/// it: `cargo test --release --test suite -- --ignored --nocapture single_shooting::`.
#[test]
#[ignore = "slow: ~30 s in a debug build (single shooting's dense Hessian at N = 500)"]
fn timing_single_vs_multiple_shooting() {
    println!(
        "{:>5} | {:>28} | {:>28} | {:>10} | {:>9}",
        "N", "multiple shooting", "single shooting", "max |Δp|", "ΔJ/J"
    );
    println!(
        "{:>5} | {:>9} {:>5} {:>12} | {:>9} {:>5} {:>12} |",
        "", "status", "iter", "seconds", "status", "iter", "seconds"
    );
    for steps in [20, 200, 500] {
        let mut problem = Problem::seed();
        problem.steps = steps;
        problem.dt = 5.0 / steps as f64;
        let started = Instant::now();
        let multiple = solve_once(&problem, &SolveRequest::default()).unwrap();
        let multiple_wall = started.elapsed().as_secs_f64();
        let started = Instant::now();
        let (z, single) = solve_single(&problem);
        let single_wall = started.elapsed().as_secs_f64();
        let dp = max_position_difference(steps, &z, &multiple.trajectory.z);
        let j_single = plain_j(&problem, &z);
        let j_multiple = multiple.cost_terms.total();
        println!(
            "{steps:>5} | {:>9} {:>5} {:>12.4} | {:>9} {:>5} {:>12.4} | {dp:>10.2e} | {:>9.2e}",
            multiple.outcome.status.name(),
            multiple.outcome.iterations,
            multiple.outcome.solve_seconds,
            single.status.name(),
            single.iterations,
            single.solve_seconds,
            (j_single - j_multiple) / j_multiple,
        );
        println!("      | wall {multiple_wall:.4} s (incl. setup)         | wall {single_wall:.4} s (incl. setup)");
        assert_eq!(multiple.outcome.status, SolveStatus::Optimal, "N = {steps}: multiple shooting");
        assert_eq!(single.status, SolveStatus::Optimal, "N = {steps}: single shooting");
        let j_multiple_plain = plain_j(&problem, &multiple.trajectory.z);
        for (what, objective, j) in
            [("multiple", multiple.outcome.objective, j_multiple_plain), ("single", single.objective, j_single)]
        {
            assert!((objective - j).abs() <= 1e-9 * j.abs(), "N = {steps}, {what}: objective {objective}, J {j}");
        }
        let relative = (j_single - j_multiple_plain) / j_multiple_plain;
        if steps == 20 {
            assert!(relative > 0.05 && dp > 1.0, "N = 20: the same class (ΔJ/J {relative:e}, max |Δp| {dp:e})");
        } else {
            assert!(relative.abs() < 1e-6 && dp < 2e-5, "N = {steps}: ΔJ/J {relative:e}, max |Δp| {dp:e}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The hard limits on the rolled-out states (linear velocity rows, nonlinear speed rows) and on
// the controls (norm rows).
// ---------------------------------------------------------------------------------------------

fn with_limits(mut problem: Problem) -> Problem {
    problem.limits = plan::model::limits::Limits {
        max_velocity: Some([2.5, 1.5]),
        max_speed: Some(1.75),
        max_accel_norm: Some(2.25),
        max_jerk: None,
    };
    problem
}

#[test]
fn limit_rows_jacobian_and_lagrangian_hessian_match_finite_differences() {
    let mut rng = Rng(20261216);
    let mut short = Problem::seed();
    short.steps = 3;
    short.start[1][0] = 0.5;
    for base in [Problem::seed(), short, with_samples(two_obstacles(), 3)] {
        let problem = with_limits(base);
        let n = problem.steps;
        let nlp = SingleShooting::new(&problem).unwrap();
        assert_eq!(nlp.constraints(), 2 * n + n + n);
        assert_eq!(nlp.jacobian_nonzeros(), 2 * n * (n + 1) / 2 * 2 + 2 * n);
        for place in [Place::Anywhere, Place::Through] {
            let (problem, u) = random_point(&mut rng, &problem, place);
            let nlp = SingleShooting::new(&problem).unwrap();
            let lambda: Vec<f64> = (0..nlp.constraints()).map(|_| rng.uniform(-3.0, 3.0)).collect();
            let failures = crate::common::lagrangian_derivative_failures(&nlp, &u, 0.6, &lambda);
            assert!(
                failures.is_empty(),
                "{place:?}, N = {n}: {} mismatch(es), the first:\n{}",
                failures.len(),
                failures[..failures.len().min(5)].join("\n")
            );
        }
    }
}

/// The rows are the rolled-out velocities, |v_k|²/s² and |u_k|²/a², with the bounds of each.
#[test]
fn limit_rows_are_the_rolled_out_velocities_and_the_squared_norms() {
    let mut problem = with_limits(Problem::seed());
    problem.start[1][0] = 0.3;
    let n = problem.steps;
    let nlp = SingleShooting::new(&problem).unwrap();
    let mut rng = Rng(5);
    let (_, u) = random_point(&mut rng, &problem, Place::Anywhere);
    let z = nlp.expand(&u);
    let mut g = vec![f64::NAN; nlp.constraints()];
    nlp.constraint_values(&u, &mut g);
    let (mut lower, mut upper) = (vec![0.0; g.len()], vec![0.0; g.len()]);
    nlp.constraint_bounds(&mut lower, &mut upper);
    let v = |k: usize| [z[6 * k + 2], z[6 * k + 3]];
    for k in 1..=n {
        for i in 0..2 {
            assert_eq!(g[2 * (k - 1) + i], v(k)[i], "velocity row of knot {k}, axis {i}");
            let b = [2.5, 1.5][i];
            assert_eq!((lower[2 * (k - 1) + i], upper[2 * (k - 1) + i]), (-b, b));
        }
        let want = (v(k)[0].powi(2) + v(k)[1].powi(2)) / 1.75f64.powi(2);
        assert!((g[2 * n + k - 1] - want).abs() <= 1e-14 * want.max(1.0), "speed row of knot {k}");
    }
    for k in 0..n {
        let want = (u[2 * k].powi(2) + u[2 * k + 1].powi(2)) / 2.25f64.powi(2);
        assert!((g[3 * n + k] - want).abs() <= 1e-14 * want.max(1.0), "accel row of control {k}");
    }
    assert!(lower[2 * n..].iter().all(|&l| l <= -1e19) && upper[2 * n..].iter().all(|&b| b == 1.0));
}

/// Ipopt's checker on the single-shooting NLP with every limit, at controls that leave the
/// velocity and norm rows' gradients nonzero.
#[test]
fn ipopt_derivative_checker_reports_no_errors_with_the_limits() {
    let mut problem = derivative_checker_problem();
    problem.limits = with_limits(Problem::seed()).limits;
    problem.start[1][0] = 0.2;
    problem.start[1][1] = -0.1;
    problem.guess_accel = [0.02, 0.01];
    let nlp = SingleShooting::new(&problem).unwrap();
    let mut rng = Rng(31);
    let mut u: Vec<f64> = (0..nlp.variables()).map(|_| rng.uniform(-0.05, 0.05)).collect();
    assert_ipopt_derivative_checker_passes(&problem, &nlp, &mut u);
}

/// Both formulations find the same limited optima: every limit at once from the bang-bang
/// guess; the speed limit alone from each other's solution (from the bang-bang guess single
/// shooting's iterates pass the block on its other side, into a worse local optimum, J = 19.59
/// against 16.05: a local method's start decides the homotopy class, see multi-start).
///
/// Ipopt relaxes constraint bounds by `bound_relax_factor` (1e-8) and, unlike variable bounds, does
/// not project back onto them: single shooting's velocity rows may end 1e-8 beyond their bounds,
/// where multiple shooting's are variable bounds it honours, and that moves J by λ·1e-8 (8.6e-8
/// relative here). Without the relaxation both meet the 1e-8 agreement of the other comparisons.
#[test]
fn limited_optima_are_shared_by_both_formulations() {
    let tight = |p: &Problem| {
        let mut p = tight(p);
        p.solver.ipopt.push(("bound_relax_factor".into(), plan::model::problem::OptionValue::Num(0.0)));
        p
    };
    let mut all = Problem::seed();
    all.dt = 0.3;
    all.limits = plan::model::limits::Limits {
        max_velocity: Some([3.0, 2.5]),
        max_speed: Some(3.2),
        max_accel_norm: Some(2.0),
        max_jerk: None,
    };
    let all = tight(&all);
    let multiple = solve_once(&all, &SolveRequest::default()).unwrap();
    assert!(multiple.outcome.status.converged(), "{:?}", multiple.outcome);
    let (z, outcome) = solve_single(&all);
    assert!(outcome.status.converged(), "{outcome:?}");
    assert_same_trajectory(&all, &z, &multiple.trajectory.z, "all limits, both from the bang-bang guess");

    let mut speed = Problem::seed();
    speed.limits.max_speed = Some(3.5);
    let speed = tight(&speed);
    let nlp = SingleShooting::new(&speed).unwrap();
    let multiple = solve_once(&speed, &SolveRequest::default()).unwrap();
    assert!(multiple.outcome.status.converged(), "{:?}", multiple.outcome);
    let mut u = nlp.controls(&multiple.trajectory.z);
    let outcome = ipopt::solve(&nlp, &ipopt_options(&speed, false, &[], None), &mut u, None).unwrap();
    assert!(outcome.status.converged(), "{outcome:?}");
    assert_same_trajectory(&speed, &nlp.expand(&u), &multiple.trajectory.z, "speed limit, single from multiple");
    let (z, outcome) = solve_single(&speed);
    assert!(outcome.status.converged(), "{outcome:?}");
    let warm = solve_once_from(&speed, z.clone(), &SolveRequest::default()).unwrap();
    assert!(warm.outcome.status.converged(), "{:?}", warm.outcome);
    assert_same_trajectory(&speed, &z, &warm.trajectory.z, "speed limit, multiple from single");
}
