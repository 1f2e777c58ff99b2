//! The cost J and its exact derivatives: quadratic control, smoothness and terminal terms, and
//! the softplus obstacle penalty.
//!
//! J = w_u Σ_{k<N} |u_k|² + w_s Σ_{k<N-1} |u_{k+1}−u_k|² + w_t |x_N − x*|² + w_o Σ_{k=1..N} Σ_o P_o(p_k),
//! P_o(p) = σ(px−xmin)·σ(xmax−px)·σ(py−ymin)·σ(ymax−py), σ(z) = ln(1+e^{αz})/α.
//!
//! With `weights.scale = "per-second"` the sums become integrals over time: w_u and w_o are
//! multiplied by dt and w_s divided by it (∫|Δu/dt|² dt over each step is |Δu|²/dt); every
//! function here reads the weights through [`Weights::on_grid`], so the derivatives follow.

use crate::model::clearance::Rect;
use crate::model::kinematics::{
    CONTROL_DIM, DIM, POSITION, Point, STATE_DIM, VELOCITY, Vector, basis_position, position_basis, position_of,
    velocity_of,
};
use crate::model::problem::{Problem, Weights};
use crate::model::trajectory::{STAGE_DIM, Stages, control_index, state_index};

/// An interval's local variables (px, py, vx, vy, ax, ay) are p, v and a, `DIM` each, in the
/// order of [`position_basis`]'s coefficients: local variable `a` is coefficient `a / DIM` of
/// axis `a % DIM`.
const _: () = assert!(STAGE_DIM == 3 * DIM && VELOCITY == DIM && POSITION == 0);

/// Entries in the lower triangle of an n×n symmetric matrix.
const fn triangle(n: usize) -> usize {
    n * (n + 1) / 2
}

/// σ(z) = ln(1+e^{αz})/α and its first two derivatives, at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Softplus {
    pub value: f64,
    /// σ'(z) = 1/(1+e^{−αz}) (the logistic function of αz).
    pub slope: f64,
    /// σ''(z) = α·σ'(z)·(1−σ'(z)).
    pub curvature: f64,
}

/// Evaluates σ and its derivatives without overflow for any finite z: with t = αz,
/// ln(1+e^t) = max(t, 0) + ln(1+e^{−|t|}), and the logistic terms use e^{−|t|} ≤ 1 only.
#[inline]
pub fn softplus(alpha: f64, z: f64) -> Softplus {
    let t = alpha * z;
    let e = (-t.abs()).exp(); // in (0, 1]
    let value = (t.max(0.0) + e.ln_1p()) / alpha;
    let one_plus_e = 1.0 + e;
    let slope = if t >= 0.0 { 1.0 / one_plus_e } else { e / one_plus_e };
    let curvature = alpha * e / (one_plus_e * one_plus_e);
    Softplus { value, slope, curvature }
}

/// The obstacle penalty P at a point, with its gradient and Hessian in (px, py).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Penalty {
    pub value: f64,
    pub gradient: Vector,
    /// Symmetric: [[∂²/∂px², ∂²/∂px∂py], [∂²/∂py∂px, ∂²/∂py²]].
    pub hessian: [[f64; DIM]; DIM],
}

/// One axis's factor σ(s−lo)·σ(hi−s) with its first two derivatives in s.
#[inline]
pub(crate) fn axis_factor(alpha: f64, s: f64, lo: f64, hi: f64) -> (f64, f64, f64) {
    let a = softplus(alpha, s - lo);
    let b = softplus(alpha, hi - s);
    let value = a.value * b.value;
    let d1 = a.slope * b.value - a.value * b.slope;
    let d2 = a.curvature * b.value - 2.0 * a.slope * b.slope + a.value * b.curvature;
    (value, d1, d2)
}

/// P(p) = X(px)·Y(py) for one rectangle, with exact first and second derivatives (written out
/// for the plane, `DIM` = 2).
#[inline]
pub fn penalty(alpha: f64, rect: &Rect, p: Point) -> Penalty {
    let (x, dx, ddx) = axis_factor(alpha, p[0], rect.min[0], rect.max[0]);
    let (y, dy, ddy) = axis_factor(alpha, p[1], rect.min[1], rect.max[1]);
    let cross = dx * dy;
    Penalty { value: x * y, gradient: [dx * y, x * dy], hessian: [[ddx * y, cross], [cross, x * ddy]] }
}

/// The four weighted terms of J.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CostTerms {
    pub control: f64,
    pub smoothness: f64,
    pub terminal: f64,
    pub obstacle: f64,
}

impl CostTerms {
    /// J, summed in a fixed order so the reported cost is reproducible to the last bit.
    pub fn total(&self) -> f64 {
        self.control + self.smoothness + self.terminal + self.obstacle
    }
}

/// The weights the sums over the grid are multiplied by (`weights.scale` applied).
#[inline]
fn grid_weights(problem: &Problem) -> Weights {
    problem.weights.on_grid(problem.dt)
}

#[inline]
fn squared_norm<const D: usize>(v: [f64; D]) -> f64 {
    v.iter().map(|c| c * c).sum()
}

/// Sum of every obstacle's penalty at point p (unweighted).
#[inline]
fn penalty_sum(problem: &Problem, p: Point) -> Penalty {
    let mut total = Penalty { value: 0.0, gradient: [0.0; DIM], hessian: [[0.0; DIM]; DIM] };
    for rect in &problem.obstacles {
        let one = penalty(problem.alpha, rect, p);
        total.value += one.value;
        for i in 0..DIM {
            total.gradient[i] += one.gradient[i];
            for j in 0..DIM {
                total.hessian[i][j] += one.hessian[i][j];
            }
        }
    }
    total
}

/// The positions at which the obstacle penalty is sampled, and their derivatives.
///
/// With S = `samples_per_step`, interval k contributes samples at τ_j = j·dt/S, j = 1..S: the
/// last is the knot p_{k+1} itself (the seed's term when S = 1); the others are the exact
/// position p_k + v_k τ + ½ u_k τ² between knots, linear in interval k's own variables
/// (px_k, py_k, vx_k, vy_k, ax_k, ay_k) with the coefficients of [`position_basis`]. Every
/// sample has weight w_o/S.
#[inline]
fn sample_coefficients(dt: f64, samples: usize, j: usize) -> [f64; 3] {
    position_basis(j as f64 * dt / samples as f64)
}

/// Position of an in-between sample from interval k's variables.
#[inline]
fn sample_position(z: &Stages<'_>, k: usize, c: &[f64; 3]) -> Point {
    let x = z.state(k);
    basis_position(c, position_of(&x), velocity_of(&x), z.control(k))
}

/// Evaluates the four cost terms at a stage vector.
pub fn cost_terms(problem: &Problem, z: Stages<'_>) -> CostTerms {
    let n = z.steps();
    let w = &grid_weights(problem);
    let control: f64 = (0..n).map(|k| squared_norm(z.control(k))).sum();
    let smoothness: f64 = (1..n)
        .map(|k| {
            let (a, b) = (z.control(k), z.control(k - 1));
            squared_norm::<CONTROL_DIM>(std::array::from_fn(|c| a[c] - b[c]))
        })
        .sum();
    let x_n = z.state(n);
    let g = &problem.goal;
    let terminal = squared_norm::<STATE_DIM>(std::array::from_fn(|c| x_n[c] - g[c]));
    let mut obstacle = 0.0;
    if !problem.obstacles.is_empty() {
        obstacle = (1..=n).map(|k| penalty_sum(problem, z.position(k)).value).sum();
        let s = problem.samples_per_step;
        for j in 1..s {
            let c = sample_coefficients(problem.dt, s, j);
            for k in 0..n {
                obstacle += penalty_sum(problem, sample_position(&z, k, &c)).value;
            }
        }
    }
    // `+ 0.0` turns −0.0 (an empty f64 sum, e.g. smoothness at N = 1, times a weight) into 0.0,
    // so no reported term is ever negative zero; it leaves every other value bit for bit as is.
    CostTerms {
        control: w.control * control + 0.0,
        smoothness: w.smoothness * smoothness + 0.0,
        terminal: w.terminal * terminal + 0.0,
        obstacle: w.obstacle / problem.samples_per_step as f64 * obstacle + 0.0,
    }
}

/// Writes ∇J at `z` into `grad` (every entry is overwritten).
pub fn gradient(problem: &Problem, z: Stages<'_>, grad: &mut [f64]) {
    let n = z.steps();
    let w = &grid_weights(problem);
    grad.fill(0.0);
    for k in 0..n {
        let u = z.control(k);
        let i = control_index(k);
        for c in 0..CONTROL_DIM {
            grad[i + c] += 2.0 * w.control * u[c];
        }
        if k + 1 < n {
            let next = z.control(k + 1);
            let j = control_index(k + 1);
            for c in 0..CONTROL_DIM {
                let d = 2.0 * w.smoothness * (next[c] - u[c]);
                grad[j + c] += d;
                grad[i + c] -= d;
            }
        }
    }
    let x_n = z.state(n);
    let i = state_index(n);
    for c in 0..STATE_DIM {
        grad[i + c] += 2.0 * w.terminal * (x_n[c] - problem.goal[c]);
    }
    if !problem.obstacles.is_empty() {
        let s = problem.samples_per_step;
        let wo = w.obstacle / s as f64;
        for k in 1..=n {
            let p = penalty_sum(problem, z.position(k));
            let i = state_index(k) + POSITION;
            for c in 0..DIM {
                grad[i + c] += wo * p.gradient[c];
            }
        }
        for j in 1..s {
            let c = sample_coefficients(problem.dt, s, j);
            for k in 0..n {
                let p = penalty_sum(problem, sample_position(&z, k, &c));
                let i = state_index(k);
                // Local variables (px, py, vx, vy, ax, ay) of interval k are contiguous.
                for a in 0..STAGE_DIM {
                    grad[i + a] += wo * c[a / DIM] * p.gradient[a % DIM];
                }
            }
        }
    }
}

/// Position of (row, column) a ≥ b in a packed lower triangle (row by row).
const fn packed(a: usize, b: usize) -> usize {
    triangle(a) + b
}

/// The sparsity pattern of ∇²J (lower triangle, row ≥ column) and where each term's entries go.
/// The constraints are linear, so this is also the pattern of the Lagrangian's Hessian.
///
/// Entries, for N steps (7N in all with S = 1):
/// - k = 1..N: (px_k,px_k), (py_k,px_k), (py_k,py_k) — knot penalty, plus terminal at k = N;
/// - (vx_N,vx_N), (vy_N,vy_N) — terminal;
/// - k = 0..N−1: (ax_k,ax_k), (ay_k,ay_k) — control and smoothness;
/// - k = 1..N−1: (ax_k,ax_{k−1}), (ay_k,ay_{k−1}) — smoothness coupling;
/// - with S > 1, the rest of each interval's 6×6 lower triangle — in-between penalty samples.
#[derive(Debug, Clone)]
pub struct HessianLayout {
    pub rows: Vec<i32>,
    pub cols: Vec<i32>,
    /// Slots of the packed position block (px_k,px_k), (py_k,px_k), (py_k,py_k), index k − 1.
    knot: Vec<[usize; triangle(DIM)]>,
    terminal_velocity: [usize; DIM],
    control_diagonal: Vec<[usize; CONTROL_DIM]>,
    /// Slots of (ax_k,ax_{k−1}), (ay_k,ay_{k−1}), index k − 1.
    smoothness: Vec<[usize; CONTROL_DIM]>,
    /// Per interval k, the slot of each packed `STAGE_DIM`² lower-triangle entry; empty when S = 1.
    interval: Vec<[usize; triangle(STAGE_DIM)]>,
}

impl HessianLayout {
    pub fn new(steps: usize, samples_per_step: usize) -> HessianLayout {
        let mut rows = Vec::new();
        let mut cols = Vec::new();
        let mut slots = std::collections::HashMap::new();
        let mut slot = |r: usize, c: usize| -> usize {
            debug_assert!(r >= c);
            *slots.entry((r, c)).or_insert_with(|| {
                rows.push(r as i32);
                cols.push(c as i32);
                rows.len() - 1
            })
        };
        // The order of the `slot` calls is the order of the pattern Ipopt sees: keep it.
        let knot = (1..=steps)
            .map(|k| {
                let i = state_index(k) + POSITION;
                let mut block = [0; triangle(DIM)];
                for a in 0..DIM {
                    for b in 0..=a {
                        block[packed(a, b)] = slot(i + a, i + b);
                    }
                }
                block
            })
            .collect();
        let i = state_index(steps) + VELOCITY;
        let terminal_velocity = std::array::from_fn(|c| slot(i + c, i + c));
        let control_diagonal = (0..steps)
            .map(|k| {
                let i = control_index(k);
                std::array::from_fn(|c| slot(i + c, i + c))
            })
            .collect();
        let smoothness = (1..steps)
            .map(|k| {
                let (i, j) = (control_index(k), control_index(k - 1));
                std::array::from_fn(|c| slot(i + c, j + c))
            })
            .collect();
        let interval = if samples_per_step > 1 {
            (0..steps)
                .map(|k| {
                    let base = state_index(k);
                    let mut block = [0; triangle(STAGE_DIM)];
                    for a in 0..STAGE_DIM {
                        for b in 0..=a {
                            block[packed(a, b)] = slot(base + a, base + b);
                        }
                    }
                    block
                })
                .collect()
        } else {
            Vec::new()
        };
        HessianLayout { rows, cols, knot, terminal_velocity, control_diagonal, smoothness, interval }
    }

    pub(crate) fn nonzeros(&self) -> usize {
        self.rows.len()
    }
}

/// Writes `scale`·∇²J at `z` into `values`, in the order of `layout`.
pub fn hessian_values(problem: &Problem, layout: &HessianLayout, z: Stages<'_>, scale: f64, values: &mut [f64]) {
    let n = z.steps();
    let w = &grid_weights(problem);
    let s = problem.samples_per_step;
    values.fill(0.0);
    let terminal = 2.0 * w.terminal * scale;
    let wo = w.obstacle / s as f64 * scale;
    let has_obstacles = !problem.obstacles.is_empty();
    for k in 1..=n {
        let slots = layout.knot[k - 1];
        if has_obstacles {
            let h = penalty_sum(problem, z.position(k)).hessian;
            for a in 0..DIM {
                for b in 0..=a {
                    values[slots[packed(a, b)]] += wo * h[a][b];
                }
            }
        }
        if k == n {
            for a in 0..DIM {
                values[slots[packed(a, a)]] += terminal;
            }
        }
    }
    for &slot in &layout.terminal_velocity {
        values[slot] += terminal;
    }
    for (k, slots) in layout.control_diagonal.iter().enumerate() {
        let neighbours = usize::from(k > 0) + usize::from(k + 1 < n);
        let d = (2.0 * w.control + 2.0 * w.smoothness * neighbours as f64) * scale;
        for &slot in slots {
            values[slot] += d;
        }
    }
    let off = -2.0 * w.smoothness * scale;
    for slots in &layout.smoothness {
        for &slot in slots {
            values[slot] += off;
        }
    }
    if has_obstacles {
        for j in 1..s {
            let c = sample_coefficients(problem.dt, s, j);
            for (k, block) in layout.interval.iter().enumerate() {
                let h = penalty_sum(problem, sample_position(&z, k, &c)).hessian;
                for a in 0..STAGE_DIM {
                    for b in 0..=a {
                        values[block[packed(a, b)]] += wo * c[a / DIM] * c[b / DIM] * h[a % DIM][b % DIM];
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::trajectory::variable_count;

    /// σ(z) = ln(1 + e^{αz})/α written plainly (no overflow guard: the tests keep αz small).
    fn plain_softplus(alpha: f64, z: f64) -> f64 {
        (alpha * z).exp().ln_1p() / alpha
    }

    fn plain_penalty(alpha: f64, r: &Rect, p: [f64; 2]) -> f64 {
        let s = |z: f64| plain_softplus(alpha, z);
        s(p[0] - r.min[0]) * s(r.max[0] - p[0]) * s(p[1] - r.min[1]) * s(r.max[1] - p[1])
    }

    /// One step of 1 s from rest at the origin under u_0 = (1, 2): x_1 = (0.5, 1, 1, 2).
    fn one_step_problem() -> (Problem, Vec<f64>) {
        let mut problem = Problem::seed();
        problem.steps = 1;
        problem.dt = 1.0;
        problem.start = [0.0; 4];
        problem.goal = [1.0, 1.0, 0.0, 0.0];
        problem.weights.control = 2.0;
        problem.weights.smoothness = 3.0;
        problem.weights.terminal = 4.0;
        problem.weights.obstacle = 5.0;
        problem.alpha = 2.0;
        problem.obstacles = vec![Rect { min: [0.0, 0.5], max: [1.0, 1.5] }];
        let z = vec![0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 0.5, 1.0, 1.0, 2.0];
        assert_eq!(z.len(), variable_count(1));
        (problem, z)
    }

    #[test]
    fn j_of_a_one_step_problem_by_hand() {
        let (problem, z) = one_step_problem();
        let terms = cost_terms(&problem, Stages::new(1, &z));
        // w_u |u_0|² = 2·(1 + 4); no smoothness pair at N = 1 (and +0.0, not −0.0);
        // w_t |x_1 − x*|² = 4·(0.25 + 0 + 1 + 4).
        assert_eq!(terms.control, 10.0);
        assert_eq!(terms.smoothness.to_bits(), 0.0f64.to_bits());
        assert_eq!(terms.terminal, 21.0);
        // w_o P(p_1), p_1 = (0.5, 1) at the obstacle's centre: σ(0.5)⁴.
        let expected = 5.0 * plain_penalty(2.0, &problem.obstacles[0], [0.5, 1.0]);
        assert!((terms.obstacle - expected).abs() <= 1e-14 * expected, "{} vs {expected}", terms.obstacle);
        assert!((terms.obstacle - 5.0 * plain_softplus(2.0, 0.5).powi(4)).abs() < 1e-14);
        assert_eq!(terms.total(), terms.control + terms.smoothness + terms.terminal + terms.obstacle);
    }

    #[test]
    fn per_second_terms_of_a_two_step_problem_by_hand() {
        // Two steps of 0.5 s from rest under u_0 = (1, 2), u_1 = (3, −2); x_1, x_2 rolled out by hand.
        let (mut problem, _) = one_step_problem();
        problem.steps = 2;
        problem.dt = 0.5;
        problem.weights.scale = crate::model::problem::CostScale::PerSecond;
        // x_1 = (0.125, 0.25, 0.5, 1), x_2 = (0.125 + 0.25 + 0.375, 0.25 + 0.5 − 0.25, 2, 0).
        let z = vec![0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 0.125, 0.25, 0.5, 1.0, 3.0, -2.0, 0.75, 0.5, 2.0, 0.0];
        let terms = cost_terms(&problem, Stages::new(2, &z));
        // ∫|u|² dt = (5 + 13)·0.5 = 9, ×w_u = 2 → 18; ∫|Δu/dt|² dt = |(2, −4)|²/0.5 = 40, ×3 → 120;
        // terminal |x_2 − (1, 1, 0, 0)|² = 0.0625 + 0.25 + 4 = 4.3125, ×4 → 17.25 (no dt).
        assert_eq!((terms.control, terms.smoothness, terms.terminal), (18.0, 120.0, 17.25));
        // The penalty at p_1 and p_2, each for 0.5 s, × w_o = 5.
        let r = &problem.obstacles[0];
        let expected = 5.0 * 0.5 * (plain_penalty(2.0, r, [0.125, 0.25]) + plain_penalty(2.0, r, [0.75, 0.5]));
        assert!((terms.obstacle - expected).abs() <= 1e-14 * expected, "{} vs {expected}", terms.obstacle);
        // Per-step, the same point: the plain sums.
        problem.weights.scale = crate::model::problem::CostScale::PerStep;
        let plain = cost_terms(&problem, Stages::new(2, &z));
        assert_eq!((plain.control, plain.smoothness, plain.terminal), (36.0, 60.0, 17.25));
    }

    #[test]
    fn in_between_samples_lie_on_the_exact_path_with_weight_w_o_over_s() {
        let (mut problem, z) = one_step_problem();
        problem.samples_per_step = 2;
        let terms = cost_terms(&problem, Stages::new(1, &z));
        // S = 2: the knot p_1 and p(½) = ½·u_0·(½)² = (0.125, 0.25), each weighted w_o/2.
        let r = &problem.obstacles[0];
        let expected = 2.5 * (plain_penalty(2.0, r, [0.5, 1.0]) + plain_penalty(2.0, r, [0.125, 0.25]));
        assert!((terms.obstacle - expected).abs() <= 1e-14 * expected, "{} vs {expected}", terms.obstacle);
        assert_eq!((terms.control, terms.terminal), (10.0, 21.0));
    }

    #[test]
    fn hessian_layout_at_s_1_has_7n_entries_and_at_s_2_every_interval_block() {
        for n in 1..6 {
            assert_eq!(HessianLayout::new(n, 1).nonzeros(), 7 * n, "N = {n}");
            // S > 1: each interval's 21-entry block (stage k's 6 variables; blocks share none),
            // plus what couples or lies outside them: p_N's 3 and v_N's 2 entries and the
            // 2(N − 1) smoothness entries between u_k and u_{k−1}.
            assert_eq!(HessianLayout::new(n, 2).nonzeros(), 21 * n + 5 + 2 * (n - 1), "N = {n}");
        }
    }
}
