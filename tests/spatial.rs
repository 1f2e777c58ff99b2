//! The model in 3D (`model::spatial`, `transcription::spatial`): exact derivatives (finite
//! differences and Ipopt's checker), and a solve around a pillar whose states follow the exact
//! zero-order-hold double integrator and whose path, sampled independently, stays clear.

mod common;
use common::{Rng, assert_ipopt_derivative_checker_passes, check_derivatives, derivative_checker_problem};
use plan::model::problem::{CostScale, SolverSettings, Weights};
use plan::model::spatial::{Aabb, SpatialProblem};
use plan::solver::options::settings_options;
use plan::transcription::spatial::SpatialShooting;

/// From (0, 0, 1) to (10, 1, 1.5) at rest in 5 s past a pillar 2 m × 2 m × 6 m in the way.
fn pillar(scale: CostScale) -> SpatialProblem<3> {
    SpatialProblem {
        steps: 20,
        dt: 0.25,
        start_position: [0.0, 0.0, 1.0],
        start_velocity: [0.0; 3],
        goal_position: [10.0, 1.0, 1.5],
        goal_velocity: [0.0; 3],
        max_accel: [3.0, 3.0, 2.0],
        weights: Weights { control: 0.1, smoothness: 0.5, terminal: 600.0, obstacle: 500.0, scale },
        obstacles: vec![Aabb { min: [4.0, -1.0, 0.0], max: [6.0, 1.0, 6.0] }],
        alpha: 10.0,
        guess_accel: [1.5, 1.5, 1.5],
        solver: SolverSettings { max_iter: 1000, tol: 1e-8, print_level: 0, ipopt: Vec::new() },
    }
}

/// A random z whose positions are inside the pillar (`inside`) or anywhere around it.
fn random_point(rng: &mut Rng, p: &SpatialProblem<3>, inside: bool) -> Vec<f64> {
    let mut z: Vec<f64> = (0..p.variables()).map(|_| rng.uniform(-2.0, 2.0)).collect();
    let b = p.obstacles[0];
    for k in 0..=p.steps {
        for i in 0..3 {
            z[SpatialProblem::<3>::state_index(k) + i] =
                if inside { rng.uniform(b.min[i] + 0.05, b.max[i] - 0.05) } else { rng.uniform(-1.0, 11.0) };
        }
    }
    z
}

#[test]
fn the_3d_gradient_and_hessian_match_central_finite_differences() {
    let mut rng = Rng(11);
    for scale in [CostScale::PerStep, CostScale::PerSecond] {
        let p = pillar(scale);
        let nlp = SpatialShooting::new(&p);
        for inside in [true, false] {
            for _ in 0..3 {
                let z = random_point(&mut rng, &p, inside);
                check_derivatives(&nlp, &z, &format!("3D pillar, {scale:?}, inside {inside}"));
            }
        }
    }
}

/// Ipopt's checker looks at the starting point only, with one-sided 1e-8 differences: as for the
/// planar check (`derivative_checker_problem`), the knots start at the origin, inside one box
/// close to three of its faces and next to a second one, with moderate weights and the goal near.
#[test]
fn ipopts_derivative_checker_finds_no_error_in_3d() {
    for scale in [CostScale::PerStep, CostScale::PerSecond] {
        let mut p = pillar(scale);
        p.start_position = [0.0; 3];
        p.goal_position = [1.0, 0.5, 0.3];
        p.obstacles = vec![
            Aabb { min: [-0.08, -0.05, -0.06], max: [0.9, 0.7, 0.8] },
            Aabb { min: [-1.0, 0.03, -0.5], max: [-0.02, 1.0, 0.5] },
        ];
        p.weights.obstacle = 5.0;
        p.weights.terminal = 6.0;
        let nlp = SpatialShooting::new(&p);
        let mut z = p.bang_bang_guess();
        assert_ipopt_derivative_checker_passes(&derivative_checker_problem(), &nlp, &mut z);
    }
}

#[test]
fn the_3d_pillar_solves_on_the_exact_double_integrator_and_its_path_stays_clear() {
    let p = pillar(CostScale::PerStep);
    let nlp = SpatialShooting::new(&p);
    let mut z = p.bang_bang_guess();
    let outcome = plan::solver::solve_nlp(&nlp, &settings_options(&p.solver, false, &[], None), &mut z, None, None)
        .expect("Ipopt runs");
    assert!(outcome.status.converged(), "{outcome:?}");
    // The states are the exact ZOH roll-out of the controls from the start (to the solver's
    // feasibility tolerance), written out here independently of the model.
    let (n, dt) = (p.steps, p.dt);
    let (state, control) = (SpatialProblem::<3>::state_index, SpatialProblem::<3>::control_index);
    let mut x = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    for k in 0..n {
        for c in 0..6 {
            assert!((z[state(k) + c] - x[c]).abs() < 1e-8, "x_{k}[{c}] = {} vs {}", z[state(k) + c], x[c]);
        }
        let u = [z[control(k)], z[control(k) + 1], z[control(k) + 2]];
        for i in 0..3 {
            assert!(u[i].abs() <= p.max_accel[i] + 1e-8, "u_{k}[{i}] = {}", u[i]);
            x[i] += x[3 + i] * dt + 0.5 * u[i] * dt * dt;
            x[3 + i] += u[i] * dt;
        }
    }
    let goal = [10.0, 1.0, 1.5, 0.0, 0.0, 0.0];
    let error: f64 = (0..3).map(|i| (z[state(n) + i] - goal[i]).powi(2)).sum::<f64>().sqrt();
    assert!(error < 0.05, "terminal position error {error}");
    // The exact path, sampled 200 times per interval, keeps out of the pillar.
    let b = p.obstacles[0];
    let mut closest = f64::INFINITY;
    for k in 0..n {
        for j in 0..=200 {
            let tau = dt * j as f64 / 200.0;
            let q: [f64; 3] = std::array::from_fn(|i| {
                z[state(k) + i] + z[state(k) + 3 + i] * tau + 0.5 * z[control(k) + i] * tau * tau
            });
            let outside: f64 =
                (0..3).map(|i| (b.min[i] - q[i]).max(q[i] - b.max[i]).max(0.0).powi(2)).sum::<f64>().sqrt();
            closest = closest.min(outside);
        }
    }
    eprintln!(
        "3D pillar: cost {}, {} iterations, sampled path clearance {closest} m",
        outcome.objective, outcome.iterations
    );
    assert!(closest > 0.0, "the path enters the pillar");
    for k in 0..=n {
        let d = p.knot_distance([z[state(k)], z[state(k) + 1], z[state(k) + 2]]).unwrap();
        assert!(d > 0.0, "knot {k} is {d} m from the pillar");
    }
}
