//! Helpers shared by the integration tests: a seeded generator, shared test problems and (in
//! `harness`) the one way to run the binary.
#![allow(dead_code)] // each test crate uses its own subset

pub mod harness;
pub mod scenarios;

use plan::model::clearance::Rect;
use plan::model::problem::Problem;

/// SplitMix64: a tiny seeded generator, so failures reproduce.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Signed distance from p to a rectangle, written independently of `plan::model::clearance`: the
/// distance to the nearest point of the (closed) rectangle outside it, minus the depth to the
/// nearest edge inside it.
pub fn plain_signed_distance(p: [f64; 2], r: &Rect) -> f64 {
    let nearest = [p[0].clamp(r.min[0], r.max[0]), p[1].clamp(r.min[1], r.max[1])];
    let outside = ((p[0] - nearest[0]).powi(2) + (p[1] - nearest[1]).powi(2)).sqrt();
    if outside > 0.0 {
        return outside;
    }
    let depths = [p[0] - r.min[0], r.max[0] - p[0], p[1] - r.min[1], r.max[1] - p[1]];
    -depths.iter().fold(f64::INFINITY, |m, &d| m.min(d))
}

/// The smallest signed distance to any rectangle over `per_step` + 1 evenly spaced samples of
/// every interval of the zero-order-hold path p(τ) = p_k + v_k τ + ½ u_k τ² (a lower bound on
/// how close the exact path comes is never larger than this).
pub fn plain_sampled_clearance(
    states: &[[f64; 4]],
    controls: &[[f64; 2]],
    dt: f64,
    rects: &[Rect],
    per_step: usize,
) -> f64 {
    let mut best = f64::INFINITY;
    for (k, u) in controls.iter().enumerate() {
        let x = states[k];
        for i in 0..=per_step {
            let tau = dt * i as f64 / per_step as f64;
            let p = [x[0] + x[2] * tau + 0.5 * u[0] * tau * tau, x[1] + x[3] * tau + 0.5 * u[1] * tau * tau];
            for r in rects {
                best = best.min(plain_signed_distance(p, r));
            }
        }
    }
    best
}

/// The four weighted terms of the README's J from states x_0..x_N and controls u_0..u_{N−1},
/// written independently of `plan::model::cost`. With S = `samples_per_step` > 1 the penalty is
/// sampled at t_k + j·dt/S (j = 1..S) on p_k + v_k τ + ½ u_k τ², the last sample at the knot
/// p_{k+1} itself, each weighted 1/S. With `weights.scale = "per-second"` the sums are the
/// README's integrals over time: ∫|u|² dt = Σ|u_k|²·dt, ∫|Δu/dt|² dt = Σ|u_{k+1} − u_k|²/dt² · dt
/// and the penalty samples each weighted dt/S; the terminal term is the same.
pub fn plain_cost(p: &Problem, states: &[[f64; 4]], controls: &[[f64; 2]]) -> [f64; 4] {
    let softplus = |z: f64| {
        let t = p.alpha * z;
        (t.max(0.0) + (-t.abs()).exp().ln_1p()) / p.alpha
    };
    let bump = |q: [f64; 2]| -> f64 {
        p.obstacles
            .iter()
            .map(|r| {
                softplus(q[0] - r.min[0])
                    * softplus(r.max[0] - q[0])
                    * softplus(q[1] - r.min[1])
                    * softplus(r.max[1] - q[1])
            })
            .sum()
    };
    let n = controls.len();
    let control: f64 = controls.iter().map(|u| u[0] * u[0] + u[1] * u[1]).sum();
    let smoothness: f64 = (1..n)
        .map(|k| (controls[k][0] - controls[k - 1][0]).powi(2) + (controls[k][1] - controls[k - 1][1]).powi(2))
        .sum();
    let terminal: f64 = (0..4).map(|c| (states[n][c] - p.goal.as_flattened()[c]).powi(2)).sum();
    let s = p.samples_per_step;
    let mut obstacle = 0.0;
    for k in 0..n {
        let (x, u) = (states[k], controls[k]);
        for j in 1..s {
            let tau = p.dt * j as f64 / s as f64;
            obstacle += bump([x[0] + x[2] * tau + 0.5 * u[0] * tau * tau, x[1] + x[3] * tau + 0.5 * u[1] * tau * tau])
                / s as f64;
        }
        obstacle += bump([states[k + 1][0], states[k + 1][1]]) / s as f64;
    }
    let w = &p.weights;
    let (control, smoothness, obstacle) = match w.scale {
        plan::model::problem::CostScale::PerStep => (control, smoothness, obstacle),
        plan::model::problem::CostScale::PerSecond => {
            let dt = p.dt;
            (control * dt, smoothness / (dt * dt) * dt, obstacle * dt)
        }
    };
    [w.control * control, w.smoothness * smoothness, w.terminal * terminal, w.obstacle * obstacle]
}

/// x_{k+1} = A x_k + B u_k with the README's A and B, written out (independent of
/// `plan::model::dynamics`).
pub fn plain_step(dt: f64, x: [f64; 4], u: [f64; 2]) -> [f64; 4] {
    let h = 0.5 * dt * dt;
    [x[0] + dt * x[2] + h * u[0], x[1] + dt * x[3] + h * u[1], x[2] + dt * u[0], x[3] + dt * u[1]]
}

/// The seed problem with a second rectangle, and a lighter obstacle weight so the penalty's
/// curvature and the quadratic terms are on similar scales for finite differences.
pub fn two_obstacles() -> Problem {
    let mut p = Problem::seed();
    p.obstacles.push(Rect { min: [6.5, 6.0], max: [8.0, 7.5] });
    p.weights.obstacle = 50.0;
    p
}

/// `problem` with the penalty sampled `samples_per_step` times per interval.
pub fn with_samples(mut problem: Problem, samples_per_step: usize) -> Problem {
    problem.samples_per_step = samples_per_step;
    problem
}

/// The full symmetric matrix `obj_factor`·∇²f (λ = 0) from an NLP's sparse lower triangle,
/// checking that every entry is in the lower triangle.
pub fn full_hessian<P: plan::transcription::nlp::Nlp>(nlp: &P, x: &[f64], obj_factor: f64) -> Vec<Vec<f64>> {
    let nnz = nlp.hessian_nonzeros();
    let (mut rows, mut cols, mut values) = (vec![-1; nnz], vec![-1; nnz], vec![f64::NAN; nnz]);
    nlp.hessian_structure(&mut rows, &mut cols);
    nlp.hessian_values(x, obj_factor, &vec![0.0; nlp.constraints()], &mut values);
    let n = x.len();
    let mut h = vec![vec![0.0; n]; n];
    for e in 0..nnz {
        let (r, c) = (rows[e] as usize, cols[e] as usize);
        assert!(r >= c, "entry {e} ({r},{c}) is not in the lower triangle");
        h[r][c] += values[e];
        if r != c {
            h[c][r] += values[e];
        }
    }
    h
}

/// Finite-difference step for a variable of magnitude |x|.
pub fn step(x: f64) -> f64 {
    1e-6 * x.abs().max(1.0)
}

/// ∇f of an NLP at x (every entry written by the NLP; NaN would show one it missed).
pub fn nlp_gradient<P: plan::transcription::nlp::Nlp>(nlp: &P, x: &[f64]) -> Vec<f64> {
    let mut g = vec![f64::NAN; x.len()];
    nlp.gradient(x, &mut g);
    g
}

/// Checks an NLP's gradient against central differences of its objective, and its Hessian
/// (λ = 0, as the constraints are linear) against central differences of its gradient.
/// Tolerance model: truncation O(h²) well below 1e-6 relative, plus rounding ≈ 8·eps·|f|/h.
pub fn check_derivatives<P: plan::transcription::nlp::Nlp>(nlp: &P, x: &[f64], what: &str) {
    let failures = derivative_failures(nlp, x);
    assert!(
        failures.is_empty(),
        "{what}: {} derivative mismatch(es), the first:\n{}",
        failures.len(),
        failures[..failures.len().min(5)].join("\n")
    );
}

/// The finite-difference check of `check_derivatives`, returning every mismatch instead of
/// panicking (so the negative controls can show that it rejects a broken NLP).
pub fn derivative_failures<P: plan::transcription::nlp::Nlp>(nlp: &P, x: &[f64]) -> Vec<String> {
    let mut failures = Vec::new();
    let g = nlp_gradient(nlp, x);
    let f = nlp.objective(x);
    if !f.is_finite() {
        return vec!["objective not finite".into()];
    }
    let g_scale = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let perturbed = |i: usize, h: f64| {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[i] += h;
        xm[i] -= h;
        (xp, xm)
    };
    for i in 0..x.len() {
        let h = step(x[i]);
        let (xp, xm) = perturbed(i, h);
        let fd = (nlp.objective(&xp) - nlp.objective(&xm)) / (2.0 * h);
        let allowed = 1e-6 * (1.0 + g[i].abs()) + 8.0 * f64::EPSILON * f.abs() / h;
        if !g[i].is_finite() || (fd - g[i]).abs() > allowed {
            failures.push(format!("gradient[{i}] = {} but finite difference {fd}", g[i]));
        }
    }
    let hess = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| full_hessian(nlp, x, 1.0))) {
        Ok(h) => h,
        Err(_) => {
            failures.push("Hessian structure has an entry outside the lower triangle".into());
            return failures;
        }
    };
    for j in 0..x.len() {
        let h = step(x[j]);
        let (xp, xm) = perturbed(j, h);
        let (gp, gm) = (nlp_gradient(nlp, &xp), nlp_gradient(nlp, &xm));
        for i in 0..x.len() {
            let fd = (gp[i] - gm[i]) / (2.0 * h);
            let allowed = 1e-5 * (1.0 + hess[i][j].abs()) + 8.0 * f64::EPSILON * g_scale / h;
            if !hess[i][j].is_finite() || (fd - hess[i][j]).abs() > allowed {
                failures.push(format!("Hessian ({i},{j}) = {} but finite difference {fd}", hess[i][j]));
            }
        }
    }
    failures
}

/// A problem for Ipopt's own derivative checker, which looks at the starting point only: the
/// knots start at (or, rolled out from small controls, near) the origin, so put the origin inside
/// one obstacle close to two of its edges (where the softplus curvature is largest) and next to a
/// second one, with the goal near. The checker uses one-sided differences with a 1e-8 step, so
/// |f| and f'' are kept moderate to stay below its 1e-4 relative tolerance.
pub fn derivative_checker_problem() -> Problem {
    let mut problem = Problem::seed();
    problem.goal = [[1.0, 0.5], [0.0, 0.0]].into();
    problem.obstacles =
        vec![Rect { min: [-0.08, -0.05], max: [0.9, 0.7] }, Rect { min: [-1.0, 0.03], max: [-0.02, 1.0] }];
    problem.weights.obstacle = 5.0;
    problem.weights.terminal = 6.0;
    problem.solver.max_iter = 0; // only the check at the starting point is needed
    problem
}

/// The seed's derivative-checker problem with the given input and every box limit and a room
/// (the rows of `bezier_rows` and the pinned terminal acceleration).
pub fn chain_problem(input: plan::model::kinematics::Input, steps: usize) -> Problem {
    let mut p = derivative_checker_problem();
    p.input = input;
    p.steps = steps;
    p.start = p.start.with_order(input.order());
    p.goal = p.goal.with_order(input.order());
    p.limits.max_velocity = Some([2.0, 1.5]);
    p.limits.max_jerk = Some([4.0, 5.0]);
    p.workspace = Some(plan::model::room::Workspace { min: [-3.0, -3.0], max: [4.0, 4.0] });
    p
}

/// Runs Ipopt's `derivative_test=second-order` on `nlp` from `x` and asserts it found no error.
pub fn assert_ipopt_derivative_checker_passes<P: plan::transcription::nlp::Nlp>(
    problem: &Problem,
    nlp: &P,
    x: &mut [f64],
) {
    if let Err(log) = ipopt_derivative_checker(problem, nlp, x) {
        panic!("derivative checker found errors:\n{log}");
    }
}

/// Ipopt's verdict on `nlp` at `x` (`derivative_test=second-order`): Ok when its log says
/// "No errors detected by derivative checker", otherwise the lines it flagged (or the log).
pub fn ipopt_derivative_checker<P: plan::transcription::nlp::Nlp>(
    problem: &Problem,
    nlp: &P,
    x: &mut [f64],
) -> Result<(), String> {
    use plan::solver::ipopt::OptionValue;
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("ipopt.log");
    let mut options = plan::solver::options::ipopt_options(problem, false, &[], None);
    options.extend([
        ("derivative_test".to_string(), OptionValue::Str("second-order".into())),
        ("output_file".to_string(), OptionValue::Str(log.to_string_lossy().into_owned())),
        ("file_print_level".to_string(), OptionValue::Int(5)),
    ]);
    plan::solver::ipopt::solve(nlp, &options, x, None).unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.contains("Starting derivative checker"), "checker did not run:\n{text}");
    if text.contains("No errors detected by derivative checker") {
        return Ok(());
    }
    // Ipopt marks each flagged entry with `*` in its table.
    let flagged: Vec<&str> = text.lines().filter(|l| l.starts_with('*')).collect();
    Err(if flagged.is_empty() { text.clone() } else { flagged.join("\n") })
}

/// The exact zero-order-hold position at time t, written out independently of
/// `plan::model::kinematics`: on interval k = ⌊t/dt⌋ (the last one for t = N·dt),
/// p_k + v_k τ + ½ u_k τ² with τ = t − k·dt.
pub fn plain_position_at(states: &[[f64; 4]], controls: &[[f64; 2]], dt: f64, t: f64) -> [f64; 2] {
    let k = ((t / dt).floor().max(0.0) as usize).min(controls.len() - 1);
    let (x, u, tau) = (states[k], controls[k], t - k as f64 * dt);
    [x[0] + x[2] * tau + 0.5 * u[0] * tau * tau, x[1] + x[3] * tau + 0.5 * u[1] * tau * tau]
}

/// The constraint values of an NLP at x.
pub fn nlp_constraints<P: plan::transcription::nlp::Nlp>(nlp: &P, x: &[f64]) -> Vec<f64> {
    let mut g = vec![f64::NAN; nlp.constraints()];
    nlp.constraint_values(x, &mut g);
    g
}

/// The constraint Jacobian of an NLP at x as a dense m×n matrix (duplicate entries summed).
pub fn full_jacobian<P: plan::transcription::nlp::Nlp>(nlp: &P, x: &[f64]) -> Vec<Vec<f64>> {
    let nnz = nlp.jacobian_nonzeros();
    let (mut rows, mut cols, mut values) = (vec![-1; nnz], vec![-1; nnz], vec![f64::NAN; nnz]);
    nlp.jacobian_structure(&mut rows, &mut cols);
    nlp.jacobian_values(x, &mut values);
    let mut j = vec![vec![0.0; x.len()]; nlp.constraints()];
    for e in 0..nnz {
        j[rows[e] as usize][cols[e] as usize] += values[e];
    }
    j
}

/// The Hessian of the Lagrangian σ∇²f + Σ λ_i ∇²g_i as a dense symmetric matrix.
pub fn full_lagrangian_hessian<P: plan::transcription::nlp::Nlp>(
    nlp: &P,
    x: &[f64],
    obj_factor: f64,
    lambda: &[f64],
) -> Vec<Vec<f64>> {
    let nnz = nlp.hessian_nonzeros();
    let (mut rows, mut cols, mut values) = (vec![-1; nnz], vec![-1; nnz], vec![f64::NAN; nnz]);
    nlp.hessian_structure(&mut rows, &mut cols);
    nlp.hessian_values(x, obj_factor, lambda, &mut values);
    let mut h = vec![vec![0.0; x.len()]; x.len()];
    for e in 0..nnz {
        let (r, c) = (rows[e] as usize, cols[e] as usize);
        assert!(r >= c, "entry {e} ({r},{c}) is not in the lower triangle");
        h[r][c] += values[e];
        if r != c {
            h[c][r] += values[e];
        }
    }
    h
}

/// Checks the constraint Jacobian against central differences of the constraints, and the
/// Hessian of the Lagrangian (σ = `obj_factor`, multipliers `lambda`) against central differences
/// of σ∇f + Jᵀλ; returns every mismatch. Same tolerance model as `derivative_failures`.
pub fn lagrangian_derivative_failures<P: plan::transcription::nlp::Nlp>(
    nlp: &P,
    x: &[f64],
    obj_factor: f64,
    lambda: &[f64],
) -> Vec<String> {
    let mut failures = Vec::new();
    let jac = full_jacobian(nlp, x);
    let g = nlp_constraints(nlp, x);
    let g_scale = g.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let lagrangian_gradient = |x: &[f64]| -> Vec<f64> {
        let mut out: Vec<f64> = nlp_gradient(nlp, x).iter().map(|v| obj_factor * v).collect();
        let j = full_jacobian(nlp, x);
        for (row, l) in j.iter().zip(lambda) {
            for (o, v) in out.iter_mut().zip(row) {
                *o += l * v;
            }
        }
        out
    };
    let grad = lagrangian_gradient(x);
    let grad_scale = grad.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let hess = full_lagrangian_hessian(nlp, x, obj_factor, lambda);
    for j in 0..x.len() {
        let h = step(x[j]);
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        let (gp, gm) = (nlp_constraints(nlp, &xp), nlp_constraints(nlp, &xm));
        for i in 0..g.len() {
            let fd = (gp[i] - gm[i]) / (2.0 * h);
            let allowed = 1e-6 * (1.0 + jac[i][j].abs()) + 8.0 * f64::EPSILON * g_scale / h;
            if !jac[i][j].is_finite() || (fd - jac[i][j]).abs() > allowed {
                failures.push(format!("Jacobian ({i},{j}) = {} but finite difference {fd}", jac[i][j]));
            }
        }
        let (lp, lm) = (lagrangian_gradient(&xp), lagrangian_gradient(&xm));
        for i in 0..x.len() {
            let fd = (lp[i] - lm[i]) / (2.0 * h);
            let allowed = 1e-5 * (1.0 + hess[i][j].abs()) + 8.0 * f64::EPSILON * grad_scale / h;
            if !hess[i][j].is_finite() || (fd - hess[i][j]).abs() > allowed {
                failures.push(format!("Lagrangian Hessian ({i},{j}) = {} but finite difference {fd}", hess[i][j]));
            }
        }
    }
    failures
}

/// One element of an SVG as plotters' SVG backend writes it: its attributes, parsed here
/// independently of the plot code.
pub struct SvgElement {
    pub attributes: std::collections::BTreeMap<String, String>,
}

impl SvgElement {
    /// An attribute's value ("" when absent).
    pub fn get(&self, name: &str) -> &str {
        self.attributes.get(name).map_or("", String::as_str)
    }

    /// A numeric attribute (`x`, `width`, …).
    pub fn number(&self, name: &str) -> f64 {
        self.get(name).parse().unwrap_or_else(|_| panic!("`{name}` = {:?} is not a number", self.get(name)))
    }

    /// The `points` of a `<polyline>` or `<polygon>`, in pixels.
    pub fn points(&self) -> Vec<(f64, f64)> {
        self.get("points")
            .split_whitespace()
            .map(|pair| {
                let (x, y) = pair.split_once(',').expect("x,y");
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    }
}

/// Every `<tag …>` element of `svg`, in document order.
pub fn svg_elements(svg: &str, tag: &str) -> Vec<SvgElement> {
    let open = format!("<{tag} ");
    svg.match_indices(&open)
        .map(|(at, _)| {
            let body = &svg[at + open.len()..];
            let body = &body[..body.find('>').expect("a closed tag")];
            let mut attributes = std::collections::BTreeMap::new();
            let mut rest = body;
            while let Some(eq) = rest.find("=\"") {
                let name = rest[..eq].trim().to_string();
                let value_and_more = &rest[eq + 2..];
                let end = value_and_more.find('"').expect("a closed value");
                attributes.insert(name, value_and_more[..end].to_string());
                rest = &value_and_more[end + 1..];
            }
            SvgElement { attributes }
        })
        .collect()
}
