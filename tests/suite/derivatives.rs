//! Derivative checks: the analytic gradient and Hessian of J against central finite differences
//! at seeded random points (inside, outside and on the edges of obstacles), against the closed
//! form far from them (where J is exactly quadratic), and Ipopt's own second-order derivative
//! checker; and the negative controls: an NLP with one gradient entry, one Hessian value or one
//! Hessian sparsity entry broken on purpose is rejected by both checks.

use crate::common::{
    Rng, assert_ipopt_derivative_checker_passes, check_derivatives, derivative_checker_problem, derivative_failures,
    full_hessian, ipopt_derivative_checker, nlp_gradient, two_obstacles, with_samples,
};
use plan::model::clearance::Rect;
use plan::model::cost::{penalty, softplus};
use plan::model::problem::{CostScale, Problem};
use plan::model::trajectory::{control_index, state_index, variable_count};
use plan::transcription::nlp::{MultipleShooting, Nlp};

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
    let mut z = vec![0.0; variable_count::<2>(2, n)];
    let r = problem.obstacles[0];
    for v in z.iter_mut() {
        *v = rng.uniform(-2.0, 2.0);
    }
    for k in 0..=n {
        let i = state_index::<2>(2, k);
        let (px, py) = match place {
            Place::Inside => {
                (rng.uniform(r.min[0] + 0.05, r.max[0] - 0.05), rng.uniform(r.min[1] + 0.05, r.max[1] - 0.05))
            }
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

/// The two-obstacle problem with the penalty between knots: 6×6 blocks per interval.
fn samples_3() -> Problem {
    with_samples(two_obstacles(), 3)
}

/// `problem` with `weights.scale = "per-second"` on a 0.1 s grid, where the factors dt and 1/dt
/// move the control, smoothness and obstacle weights far from their per-step values.
fn per_second(mut problem: Problem) -> Problem {
    problem.weights.scale = CostScale::PerSecond;
    problem.dt = 0.1;
    problem
}

#[test]
fn gradient_and_hessian_match_finite_differences() {
    let mut rng = Rng(20261213);
    for problem in [Problem::seed(), two_obstacles(), samples_3(), per_second(two_obstacles()), per_second(samples_3())]
    {
        for place in [Place::Inside, Place::Outside, Place::OnEdge] {
            for trial in 0..3 {
                let z = random_point(&mut rng, &problem, place);
                let what = format!(
                    "{place:?} #{trial}, {} obstacles, S = {}",
                    problem.obstacles.len(),
                    problem.samples_per_step
                );
                check_point(&problem, &z, &what);
            }
        }
    }
}

/// ∇J and ∇²J written out by hand for J without its penalty term (the quadratic terms of the
/// README's formula): far from every obstacle every softplus factor σ(z) with αz < −745
/// underflows to exactly 0, so the penalty, its gradient and its curvature are exactly 0 and
/// these are the true derivatives.
fn quadratic_derivatives(p: &Problem, z: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = p.steps;
    let nv = variable_count::<2>(2, n);
    let (mut wu, mut ws, wt) = (p.weights.control, p.weights.smoothness, p.weights.terminal);
    if p.weights.scale == CostScale::PerSecond {
        // ∫|u|² dt = Σ|u_k|² dt; ∫|Δu/dt|² dt = Σ|Δu_k|²/dt.
        (wu, ws) = (wu * p.dt, ws / p.dt);
    }
    let mut g = vec![0.0; nv];
    let mut h = vec![vec![0.0; nv]; nv];
    for k in 0..n {
        for c in 0..2 {
            let i = control_index::<2>(2, k) + c;
            g[i] += 2.0 * wu * z[i];
            h[i][i] += 2.0 * wu;
            if k + 1 < n {
                let j = control_index::<2>(2, k + 1) + c;
                let d = z[j] - z[i];
                g[j] += 2.0 * ws * d;
                g[i] -= 2.0 * ws * d;
                h[i][i] += 2.0 * ws;
                h[j][j] += 2.0 * ws;
                h[i][j] -= 2.0 * ws;
                h[j][i] -= 2.0 * ws;
            }
        }
    }
    for c in 0..4 {
        let i = state_index::<2>(2, n) + c;
        g[i] += 2.0 * wt * (z[i] - p.goal.as_flattened()[c]);
        h[i][i] += 2.0 * wt;
    }
    (g, h)
}

/// Far from the obstacles (|αz| > 700) central differences lose every digit to rounding (|J| is
/// ~1e9 there, so 8·eps·|J|/h is as large as the gradient itself): check against the closed
/// form instead, to 1e-12 relative to the largest entry.
#[test]
fn far_from_obstacles_gradient_and_hessian_match_the_closed_form() {
    let mut rng = Rng(20261213);
    for problem in [Problem::seed(), two_obstacles(), samples_3(), per_second(samples_3())] {
        let nlp = MultipleShooting::new(&problem);
        for trial in 0..3 {
            let z = random_point(&mut rng, &problem, Place::FarAway);
            let what =
                format!("far away #{trial}, {} obstacles, S = {}", problem.obstacles.len(), problem.samples_per_step);
            let (g, h) = quadratic_derivatives(&problem, &z);
            let ours = nlp_gradient(&nlp, &z);
            let g_scale = g.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for i in 0..g.len() {
                assert!(
                    (ours[i] - g[i]).abs() <= 1e-12 * g_scale,
                    "{what}: gradient[{i}] = {} but closed form {}",
                    ours[i],
                    g[i]
                );
            }
            // The control coordinates, where the true gradient is O(1): exact to 1e-12 of it.
            for k in 0..problem.steps {
                for c in 0..2 {
                    let i = control_index::<2>(2, k) + c;
                    assert!(
                        (ours[i] - g[i]).abs() <= 1e-12 * (1.0 + g[i].abs()),
                        "{what}: gradient[{i}] = {} vs {}",
                        ours[i],
                        g[i]
                    );
                }
            }
            let full = full_hessian(&nlp, &z, 1.0);
            for i in 0..g.len() {
                for j in 0..g.len() {
                    assert!(
                        (full[i][j] - h[i][j]).abs() <= 1e-12 * (1.0 + h[i][j].abs()),
                        "{what}: Hessian ({i},{j}) = {} vs {}",
                        full[i][j],
                        h[i][j]
                    );
                }
            }
            let j_value = nlp.objective(&z);
            assert!(j_value > 1e6, "{what}: the point is not far away (J = {j_value})");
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
        let i = control_index::<2>(2, k) as i32;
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

/// The same checker on the per-second cost (w_u·dt, w_s/dt, w_o·dt), also between knots.
#[test]
fn ipopt_derivative_checker_reports_no_errors_per_second() {
    let mut problem = derivative_checker_problem();
    problem.samples_per_step = 2;
    problem.weights.scale = CostScale::PerSecond;
    problem.dt = 0.1;
    let nlp = MultipleShooting::new(&problem);
    assert_ipopt_derivative_checker_passes(&problem, &nlp, &mut nlp.initial_guess());
}

// ---------------------------------------------------------------------------------------------
// Negative controls: the checks above must reject an NLP whose derivatives are wrong.
// ---------------------------------------------------------------------------------------------

/// What a `Broken` NLP gets wrong.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Breakage {
    /// Nothing: forwards every call (shows the wrapper itself is faithful).
    None,
    /// ∂J/∂(first control's a_x) is off by 1 % of its size plus 0.01.
    Gradient,
    /// The first control's a_x diagonal Hessian value is off by 1 % plus 0.01 (times obj_factor).
    HessianValue,
    /// The first control's a_x diagonal entry is declared at (a_y, a_x) instead: the values are
    /// right, the sparsity pattern is not.
    HessianSparsity,
}

/// The multiple-shooting NLP with one derivative broken on purpose.
struct Broken<'p> {
    inner: MultipleShooting<'p>,
    breakage: Breakage,
    /// The index of the first control's a_x diagonal in the Hessian structure.
    entry: usize,
}

impl<'p> Broken<'p> {
    fn new(problem: &'p Problem, breakage: Breakage) -> Broken<'p> {
        let inner = MultipleShooting::new(problem);
        let nnz = inner.hessian_nonzeros();
        let (mut rows, mut cols) = (vec![0; nnz], vec![0; nnz]);
        inner.hessian_structure(&mut rows, &mut cols);
        let i = control_index::<2>(2, 0) as i32;
        let entry = (0..nnz).find(|&e| rows[e] == i && cols[e] == i).expect("u_0 a_x diagonal in the pattern");
        assert!(!(0..nnz).any(|e| rows[e] == i + 1 && cols[e] == i), "(a_y, a_x) must not be in the real pattern");
        Broken { inner, breakage, entry }
    }
}

impl Nlp for Broken<'_> {
    fn variables(&self) -> usize {
        self.inner.variables()
    }
    fn constraints(&self) -> usize {
        self.inner.constraints()
    }
    fn jacobian_nonzeros(&self) -> usize {
        self.inner.jacobian_nonzeros()
    }
    fn hessian_nonzeros(&self) -> usize {
        self.inner.hessian_nonzeros()
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        self.inner.variable_bounds(lower, upper)
    }
    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        self.inner.constraint_bounds(lower, upper)
    }
    fn objective(&self, x: &[f64]) -> f64 {
        self.inner.objective(x)
    }
    fn gradient(&self, x: &[f64], grad: &mut [f64]) {
        self.inner.gradient(x, grad);
        if self.breakage == Breakage::Gradient {
            let i = control_index::<2>(2, 0);
            grad[i] += 0.01 * (1.0 + grad[i].abs());
        }
    }
    fn constraint_values(&self, x: &[f64], g: &mut [f64]) {
        self.inner.constraint_values(x, g)
    }
    fn jacobian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        self.inner.jacobian_structure(rows, cols)
    }
    fn jacobian_values(&self, x: &[f64], values: &mut [f64]) {
        self.inner.jacobian_values(x, values)
    }
    fn hessian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        self.inner.hessian_structure(rows, cols);
        if self.breakage == Breakage::HessianSparsity {
            rows[self.entry] += 1; // (a_x, a_x) → (a_y, a_x), still in the lower triangle
        }
    }
    fn hessian_values(&self, x: &[f64], obj_factor: f64, lambda: &[f64], values: &mut [f64]) {
        self.inner.hessian_values(x, obj_factor, lambda, values);
        if self.breakage == Breakage::HessianValue {
            // Scaled with obj_factor, so only the objective's Hessian is wrong.
            values[self.entry] += 0.01 * (obj_factor + values[self.entry].abs());
        }
    }
}

/// Whether Ipopt's checker flagged `entry` (e.g. `grad_f[4]`, `obj_hess[4,4]`; spaces ignored).
fn ipopt_flagged(verdict: &Result<(), String>, entry: &str) -> bool {
    verdict.as_ref().err().is_some_and(|log| log.lines().any(|l| l.replace(' ', "").contains(&format!("{entry}="))))
}

/// Both checks on one breakage: the finite-difference failures, and Ipopt's verdict.
fn both_checks(breakage: Breakage) -> (Vec<String>, Result<(), String>) {
    let problem = derivative_checker_problem();
    let nlp = Broken::new(&problem, breakage);
    let mut x = nlp.inner.initial_guess();
    let fd = derivative_failures(&nlp, &x);
    let ipopt = ipopt_derivative_checker(&problem, &nlp, &mut x);
    eprintln!(
        "{breakage:?}: finite differences found {} mismatch(es){}; Ipopt's checker: {}",
        fd.len(),
        fd.first().map(|f| format!(" (first: {f})")).unwrap_or_default(),
        match &ipopt {
            Ok(()) => "no errors".to_string(),
            Err(flagged) => format!("errors:\n{flagged}"),
        }
    );
    (fd, ipopt)
}

#[test]
fn the_real_nlp_passes_both_derivative_checks_through_the_wrapper() {
    let (fd, ipopt) = both_checks(Breakage::None);
    assert!(fd.is_empty(), "the faithful wrapper failed finite differences: {fd:?}");
    assert_eq!(ipopt, Ok(()), "the faithful wrapper failed Ipopt's checker");
}

#[test]
fn a_broken_gradient_entry_is_rejected_by_both_derivative_checks() {
    let (fd, ipopt) = both_checks(Breakage::Gradient);
    let i = control_index::<2>(2, 0);
    assert!(fd.iter().any(|f| f.starts_with(&format!("gradient[{i}] "))), "finite differences missed it: {fd:?}");
    assert!(
        ipopt_flagged(&ipopt, &format!("grad_f[{i}]")),
        "Ipopt's derivative checker missed a broken gradient: {ipopt:?}"
    );
}

#[test]
fn a_broken_hessian_value_is_rejected_by_both_derivative_checks() {
    let (fd, ipopt) = both_checks(Breakage::HessianValue);
    let i = control_index::<2>(2, 0);
    assert!(fd.iter().any(|f| f.starts_with(&format!("Hessian ({i},{i}) "))), "finite differences missed it: {fd:?}");
    assert!(
        ipopt_flagged(&ipopt, &format!("obj_hess[{i},{i}]")),
        "Ipopt's checker missed a broken Hessian value: {ipopt:?}"
    );
}

#[test]
fn a_broken_hessian_sparsity_entry_is_rejected_by_both_derivative_checks() {
    let (fd, ipopt) = both_checks(Breakage::HessianSparsity);
    let i = control_index::<2>(2, 0);
    assert!(fd.iter().any(|f| f.starts_with(&format!("Hessian ({i},{i}) "))), "missing diagonal not seen: {fd:?}");
    assert!(fd.iter().any(|f| f.starts_with(&format!("Hessian ({},{i}) ", i + 1))), "spurious entry not seen: {fd:?}");
    assert!(
        ipopt_flagged(&ipopt, &format!("obj_hess[{i},{i}]")),
        "Ipopt's checker missed a wrong sparsity pattern: {ipopt:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// The nonlinear limits (limits.max_speed, limits.max_accel_norm): a Jacobian that depends on z
// and curvature in the Hessian of the Lagrangian.
// ---------------------------------------------------------------------------------------------

/// `problem` with every limit configured.
fn with_limits(mut problem: Problem) -> Problem {
    problem.limits = plan::model::limits::Limits {
        max_velocity: Some([2.5, 1.5]),
        max_speed: Some(1.75),
        max_accel_norm: Some(2.25),
        max_jerk: None,
    };
    problem
}

/// Seeded multipliers of both signs for every constraint row.
fn random_multipliers(rng: &mut Rng, m: usize) -> Vec<f64> {
    (0..m).map(|_| rng.uniform(-3.0, 3.0)).collect()
}

#[test]
fn limit_jacobian_and_lagrangian_hessian_match_finite_differences() {
    let mut rng = Rng(20261215);
    let mut short = Problem::seed();
    short.steps = 2;
    for problem in [with_limits(Problem::seed()), with_limits(samples_3()), with_limits(short)] {
        let nlp = MultipleShooting::new(&problem);
        assert_eq!(nlp.constraints(), 4 * (problem.steps + 1) + 2 * problem.steps);
        for place in [Place::Inside, Place::Outside] {
            let z = random_point(&mut rng, &problem, place);
            let lambda = random_multipliers(&mut rng, nlp.constraints());
            let failures = crate::common::lagrangian_derivative_failures(&nlp, &z, 0.7, &lambda);
            assert!(
                failures.is_empty(),
                "{place:?}, N = {}, S = {}: {} mismatch(es), the first:\n{}",
                problem.steps,
                problem.samples_per_step,
                failures.len(),
                failures[..failures.len().min(5)].join("\n")
            );
            // The objective's own derivatives are unchanged by the limits.
            check_point(&problem, &z, &format!("{place:?} with limits"));
        }
    }
}

/// The limit rows are |v_k|²/s² and |u_k|²/a², written out here for comparison.
#[test]
fn limit_rows_are_the_squared_norms_over_the_squared_limits() {
    let problem = with_limits(Problem::seed());
    let nlp = MultipleShooting::new(&problem);
    let mut rng = Rng(3);
    let z = random_point(&mut rng, &problem, Place::Outside);
    let g = crate::common::nlp_constraints(&nlp, &z);
    let n = problem.steps;
    let dynamics = 4 * (n + 1);
    for k in 1..=n {
        let v = [z[state_index::<2>(2, k) + 2], z[state_index::<2>(2, k) + 3]];
        let want = (v[0] * v[0] + v[1] * v[1]) / (1.75 * 1.75);
        assert!((g[dynamics + k - 1] - want).abs() <= 1e-14 * want.max(1.0), "speed row of knot {k}");
    }
    for k in 0..n {
        let u = [z[control_index::<2>(2, k)], z[control_index::<2>(2, k) + 1]];
        let want = (u[0] * u[0] + u[1] * u[1]) / (2.25 * 2.25);
        assert!((g[dynamics + n + k] - want).abs() <= 1e-14 * want.max(1.0), "accel row of control {k}");
    }
    let (mut lower, mut upper) = (vec![0.0; nlp.constraints()], vec![0.0; nlp.constraints()]);
    nlp.constraint_bounds(&mut lower, &mut upper);
    assert!(lower[dynamics..].iter().all(|&l| l <= -1e19) && upper[dynamics..].iter().all(|&u| u == 1.0));
    assert!(lower[..dynamics].iter().chain(&upper[..dynamics]).all(|&b| b == 0.0));
    let (mut xl, mut xu) = (vec![0.0; z.len()], vec![0.0; z.len()]);
    nlp.variable_bounds(&mut xl, &mut xu);
    assert_eq!(
        (xl[state_index::<2>(2, 0) + 2], xu[state_index::<2>(2, 0) + 3]),
        (-1e19, 1e19),
        "x_0 is fixed by g_0, not bounded"
    );
    for k in 1..=n {
        assert_eq!((xl[state_index::<2>(2, k) + 2], xu[state_index::<2>(2, k) + 2]), (-2.5, 2.5));
        assert_eq!((xl[state_index::<2>(2, k) + 3], xu[state_index::<2>(2, k) + 3]), (-1.5, 1.5));
        assert_eq!((xl[state_index::<2>(2, k)], xu[state_index::<2>(2, k)]), (-1e19, 1e19), "positions stay free");
    }
}

/// The multiple-shooting NLP with the limits' curvature left out of the Hessian of the
/// Lagrangian (λ ignored), or one limit Jacobian entry off: both checks must reject it.
struct NoCurvature<'p> {
    inner: MultipleShooting<'p>,
    jacobian_off: bool,
}

impl Nlp for NoCurvature<'_> {
    fn variables(&self) -> usize {
        self.inner.variables()
    }
    fn constraints(&self) -> usize {
        self.inner.constraints()
    }
    fn jacobian_nonzeros(&self) -> usize {
        self.inner.jacobian_nonzeros()
    }
    fn hessian_nonzeros(&self) -> usize {
        self.inner.hessian_nonzeros()
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        self.inner.variable_bounds(lower, upper)
    }
    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        self.inner.constraint_bounds(lower, upper)
    }
    fn objective(&self, x: &[f64]) -> f64 {
        self.inner.objective(x)
    }
    fn gradient(&self, x: &[f64], grad: &mut [f64]) {
        self.inner.gradient(x, grad)
    }
    fn constraint_values(&self, x: &[f64], g: &mut [f64]) {
        self.inner.constraint_values(x, g)
    }
    fn jacobian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        self.inner.jacobian_structure(rows, cols)
    }
    fn jacobian_values(&self, x: &[f64], values: &mut [f64]) {
        self.inner.jacobian_values(x, values);
        if self.jacobian_off {
            // The last entry: a limit row's (the rows follow the dynamics).
            let last = values.len() - 1;
            values[last] *= 1.01;
            values[last] += 0.01;
        }
    }
    fn hessian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        self.inner.hessian_structure(rows, cols)
    }
    fn hessian_values(&self, x: &[f64], obj_factor: f64, lambda: &[f64], values: &mut [f64]) {
        if self.jacobian_off {
            self.inner.hessian_values(x, obj_factor, lambda, values)
        } else {
            self.inner.hessian_values(x, obj_factor, &vec![0.0; lambda.len()], values)
        }
    }
}

#[test]
fn the_limit_checks_reject_a_missing_curvature_and_a_wrong_jacobian_entry() {
    let problem = with_limits(Problem::seed());
    let mut rng = Rng(11);
    let z = random_point(&mut rng, &problem, Place::Outside);
    for jacobian_off in [false, true] {
        let broken = NoCurvature { inner: MultipleShooting::new(&problem), jacobian_off };
        let lambda = random_multipliers(&mut rng, broken.constraints());
        let failures = crate::common::lagrangian_derivative_failures(&broken, &z, 1.0, &lambda);
        let kind = if jacobian_off { "Jacobian (" } else { "Lagrangian Hessian (" };
        assert!(failures.iter().any(|f| f.starts_with(kind)), "jacobian_off = {jacobian_off}: {failures:?}");
    }
    // Ipopt's checker too, from a point where the limit rows are not flat.
    let mut checked = derivative_checker_problem();
    checked.limits = with_limits(Problem::seed()).limits;
    for jacobian_off in [false, true] {
        let broken = NoCurvature { inner: MultipleShooting::new(&checked), jacobian_off };
        let mut x = checker_point(&checked);
        assert!(ipopt_derivative_checker(&checked, &broken, &mut x).is_err(), "jacobian_off = {jacobian_off}");
    }
}

/// A point near the derivative checker problem's origin with moderate, nonzero velocities and
/// controls, so every limit row has a nonzero gradient.
fn checker_point(problem: &Problem) -> Vec<f64> {
    let mut rng = Rng(29);
    let mut z = vec![0.0; variable_count::<2>(2, problem.steps)];
    for k in 0..=problem.steps {
        let i = state_index::<2>(2, k);
        z[i] = rng.uniform(-0.1, 0.1);
        z[i + 1] = rng.uniform(-0.1, 0.1);
        z[i + 2] = rng.uniform(-1.0, 1.0);
        z[i + 3] = rng.uniform(-1.0, 1.0);
        if k < problem.steps {
            z[control_index::<2>(2, k)] = rng.uniform(-1.0, 1.0);
            z[control_index::<2>(2, k) + 1] = rng.uniform(-1.0, 1.0);
        }
    }
    z
}

/// Ipopt's own checker (`derivative_test=second-order`) with every limit configured.
#[test]
fn ipopt_derivative_checker_reports_no_errors_with_the_limits() {
    for samples in [1, 2] {
        let mut problem = derivative_checker_problem();
        problem.samples_per_step = samples;
        problem.limits = with_limits(Problem::seed()).limits;
        let nlp = MultipleShooting::new(&problem);
        assert_ipopt_derivative_checker_passes(&problem, &nlp, &mut checker_point(&problem));
    }
}
