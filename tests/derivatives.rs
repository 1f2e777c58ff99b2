//! Derivative checks: the analytic gradient and Hessian of J against central finite differences
//! at seeded random points (inside, outside, on the edges of and far from obstacles), and
//! Ipopt's own second-order derivative checker.

mod common;
use common::{Rng, assert_ipopt_derivative_checker_passes, check_derivatives, derivative_checker_problem, two_obstacles};
use plan::clearance::Rect;
use plan::cost::{penalty, softplus};
use plan::nlp::{MultipleShooting, Nlp};
use plan::problem::Problem;
use plan::trajectory::{control_index, state_index, variable_count};


/// Where the positions p_1..p_N are placed relative to the first obstacle.
#[derive(Clone, Copy, Debug)]
enum Place {
    Inside,
    Outside,
    OnEdge,
    FarAway,
}

fn random_point(rng: &mut Rng, problem: &Problem, place: Place) -> Vec<f64> {
    let n = problem.steps;
    let mut z = vec![0.0; variable_count(n)];
    let r = problem.obstacles[0];
    for v in z.iter_mut() {
        *v = rng.uniform(-2.0, 2.0);
    }
    for k in 0..=n {
        let i = state_index(k);
        let (px, py) = match place {
            Place::Inside => (rng.uniform(r.min[0] + 0.05, r.max[0] - 0.05), rng.uniform(r.min[1] + 0.05, r.max[1] - 0.05)),
            Place::Outside => (rng.uniform(-1.0, 12.0), rng.uniform(-1.0, 10.0)),
            Place::OnEdge => {
                // Alternate between the four edges and the corners, exactly on the boundary.
                let t = rng.uniform(r.min[1], r.max[1]);
                match k % 5 {
                    0 => (r.min[0], t),
                    1 => (r.max[0], t),
                    2 => (rng.uniform(r.min[0], r.max[0]), r.min[1]),
                    3 => (rng.uniform(r.min[0], r.max[0]), r.max[1]),
                    _ => (r.max[0], r.max[1]),
                }
            }
            // |α z| > 700 for every softplus term: e^{αz} would overflow a naive formula.
            Place::FarAway => (rng.uniform(1000.0, 1100.0), rng.uniform(-1100.0, -1000.0)),
        };
        z[i] = px;
        z[i + 1] = py;
    }
    z
}

/// The multiple-shooting NLP's objective is J itself (cost::cost_terms), its gradient
/// cost::gradient and its Hessian cost::hessian_values.
fn check_point(problem: &Problem, z: &[f64], what: &str) {
    check_derivatives(&MultipleShooting::new(problem), z, what);
}

#[test]
fn gradient_and_hessian_match_finite_differences() {
    let mut rng = Rng(20261213);
    let mut sampled = two_obstacles();
    sampled.samples_per_step = 3; // penalty between knots: 6×6 blocks per interval
    for problem in [Problem::seed(), two_obstacles(), sampled] {
        for place in [Place::Inside, Place::Outside, Place::OnEdge, Place::FarAway] {
            for trial in 0..3 {
                let z = random_point(&mut rng, &problem, place);
                let what = format!("{place:?} #{trial}, {} obstacles, S = {}", problem.obstacles.len(), problem.samples_per_step);
                check_point(&problem, &z, &what);
            }
        }
    }
}

#[test]
fn derivatives_hold_for_short_horizons() {
    // N = 1 has no smoothness term; N = 2 has one pair.
    let mut rng = Rng(7);
    for steps in [1, 2, 3] {
        let mut problem = Problem::seed();
        problem.steps = steps;
        let z = random_point(&mut rng, &problem, Place::Inside);
        check_point(&problem, &z, &format!("steps = {steps}"));
    }
}

#[test]
fn softplus_is_exact_and_finite_for_any_argument() {
    for alpha in [0.1, 10.0, 1e3] {
        for z in [-1e300, -1e6, -800.0, -71.0, -1e-3, 0.0, 1e-3, 71.0, 800.0, 1e6, 1e300] {
            let s = softplus(alpha, z);
            assert!(s.value.is_finite() && s.slope.is_finite() && s.curvature.is_finite(), "α={alpha} z={z}: {s:?}");
            assert!(s.value >= 0.0 && (0.0..=1.0).contains(&s.slope) && s.curvature >= 0.0);
        }
        // Far on the positive side σ(z) = z exactly; far on the negative side it underflows to 0.
        assert_eq!(softplus(alpha, 1e6).value, 1e6);
        assert_eq!(softplus(alpha, -1e6).value, 0.0);
        assert_eq!(softplus(alpha, 0.0).value, std::f64::consts::LN_2 / alpha);
        assert_eq!(softplus(alpha, 0.0).slope, 0.5);
    }
    // Moderate arguments against the textbook formula.
    for z in [-3.0f64, -0.2, 0.0, 0.4, 2.5] {
        let alpha: f64 = 10.0;
        let naive = (1.0 + (alpha * z).exp()).ln() / alpha;
        assert!((softplus(alpha, z).value - naive).abs() < 1e-14, "z = {z}");
    }
}

#[test]
fn penalty_is_large_inside_and_vanishes_outside() {
    let r = Rect { min: [3.5, 2.5], max: [6.2, 5.5] };
    let centre = penalty(10.0, &r, [4.85, 4.0]);
    assert!((centre.value - 1.35 * 1.35 * 1.5 * 1.5).abs() < 1e-5, "{centre:?}");
    let far = penalty(10.0, &r, [1000.0, -1000.0]);
    assert_eq!(far.value, 0.0);
    assert!(far.gradient.iter().all(|g| g.is_finite()));
    let outside = penalty(10.0, &r, [2.0, 4.0]);
    assert!(outside.value < 1e-5, "{outside:?}");
}

#[test]
fn hessian_pattern_has_no_duplicates_and_covers_every_stage() {
    let mut problem = Problem::seed();
    let nlp = MultipleShooting::new(&problem);
    assert_eq!(nlp.hessian_nonzeros(), 7 * problem.steps, "the seed pattern is 7N entries");
    problem.samples_per_step = 4;
    let nlp = MultipleShooting::new(&problem);
    let nnz = nlp.hessian_nonzeros();
    let (mut rows, mut cols) = (vec![-1; nnz], vec![-1; nnz]);
    nlp.hessian_structure(&mut rows, &mut cols);
    let mut seen = std::collections::HashSet::new();
    for e in 0..nnz {
        assert!(rows[e] >= 0 && cols[e] >= 0, "entry {e} not written");
        assert!(seen.insert((rows[e], cols[e])), "duplicate entry ({}, {})", rows[e], cols[e]);
    }
    for k in 0..problem.steps {
        let i = control_index(k) as i32;
        assert!(seen.contains(&(i, i)) && seen.contains(&(i + 1, i + 1)), "u_{k} diagonal missing");
    }
}

/// Ipopt's own checker (`derivative_test=second-order`) on the seed problem reports no errors.
#[test]
fn ipopt_derivative_checker_reports_no_errors() {
    let mut problem = derivative_checker_problem();
    problem.samples_per_step = 2; // exercise the between-knot Hessian blocks too
    let nlp = MultipleShooting::new(&problem);
    assert_ipopt_derivative_checker_passes(&problem, &nlp, &mut nlp.initial_guess());
}
