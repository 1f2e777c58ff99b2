//! The cost J and its exact derivatives: quadratic control, smoothness and terminal terms, and
//! the softplus obstacle penalty.
//!
//! J = w_u Σ_{k<N} |u_k|² + w_s Σ_{k<N-1} |u_{k+1}−u_k|² + w_t |x_N − x*|² + w_o Σ_{k=1..N} Σ_o P_o(p_k),
//! P_o(p) = σ(px−xmin)·σ(xmax−px)·σ(py−ymin)·σ(ymax−py), σ(z) = ln(1+e^{αz})/α.

use crate::model::clearance::Rect;
use crate::model::problem::Problem;
use crate::model::trajectory::{Stages, control_index, state_index};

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
    pub gradient: [f64; 2],
    /// Symmetric: [[∂²/∂px², ∂²/∂px∂py], [∂²/∂py∂px, ∂²/∂py²]].
    pub hessian: [[f64; 2]; 2],
}

/// One axis's factor σ(s−lo)·σ(hi−s) with its first two derivatives in s.
#[inline]
fn axis_factor(alpha: f64, s: f64, lo: f64, hi: f64) -> (f64, f64, f64) {
    let a = softplus(alpha, s - lo);
    let b = softplus(alpha, hi - s);
    let value = a.value * b.value;
    let d1 = a.slope * b.value - a.value * b.slope;
    let d2 = a.curvature * b.value - 2.0 * a.slope * b.slope + a.value * b.curvature;
    (value, d1, d2)
}

/// P(p) = X(px)·Y(py) for one rectangle, with exact first and second derivatives.
#[inline]
pub fn penalty(alpha: f64, rect: &Rect, p: [f64; 2]) -> Penalty {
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

#[inline]
fn squared_norm<const D: usize>(v: [f64; D]) -> f64 {
    v.iter().map(|c| c * c).sum()
}

/// Sum of every obstacle's penalty at point p (unweighted).
#[inline]
fn penalty_sum(problem: &Problem, p: [f64; 2]) -> Penalty {
    let mut total = Penalty { value: 0.0, gradient: [0.0; 2], hessian: [[0.0; 2]; 2] };
    for rect in &problem.obstacles {
        let one = penalty(problem.alpha, rect, p);
        total.value += one.value;
        for i in 0..2 {
            total.gradient[i] += one.gradient[i];
            for j in 0..2 {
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
/// (px_k, py_k, vx_k, vy_k, ax_k, ay_k). Every sample has weight w_o/S.
#[inline]
fn sample_coefficients(dt: f64, samples: usize, j: usize) -> [f64; 3] {
    let tau = j as f64 * dt / samples as f64;
    [1.0, tau, 0.5 * tau * tau]
}

/// Position of an in-between sample from interval k's variables.
#[inline]
fn sample_position(z: &Stages<'_>, k: usize, c: &[f64; 3]) -> [f64; 2] {
    let x = z.state(k);
    let u = z.control(k);
    [c[0] * x[0] + c[1] * x[2] + c[2] * u[0], c[0] * x[1] + c[1] * x[3] + c[2] * u[1]]
}

/// Evaluates the four cost terms at a stage vector.
pub fn cost_terms(problem: &Problem, z: Stages<'_>) -> CostTerms {
    let n = z.steps();
    let w = &problem.weights;
    let control: f64 = (0..n).map(|k| squared_norm(z.control(k))).sum();
    let smoothness: f64 = (1..n)
        .map(|k| {
            let (a, b) = (z.control(k), z.control(k - 1));
            squared_norm([a[0] - b[0], a[1] - b[1]])
        })
        .sum();
    let x_n = z.state(n);
    let g = &problem.goal;
    let terminal = squared_norm([x_n[0] - g[0], x_n[1] - g[1], x_n[2] - g[2], x_n[3] - g[3]]);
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
    let w = &problem.weights;
    grad.fill(0.0);
    for k in 0..n {
        let u = z.control(k);
        let i = control_index(k);
        grad[i] += 2.0 * w.control * u[0];
        grad[i + 1] += 2.0 * w.control * u[1];
        if k + 1 < n {
            let next = z.control(k + 1);
            let j = control_index(k + 1);
            for c in 0..2 {
                let d = 2.0 * w.smoothness * (next[c] - u[c]);
                grad[j + c] += d;
                grad[i + c] -= d;
            }
        }
    }
    let x_n = z.state(n);
    let i = state_index(n);
    for c in 0..4 {
        grad[i + c] += 2.0 * w.terminal * (x_n[c] - problem.goal[c]);
    }
    if !problem.obstacles.is_empty() {
        let s = problem.samples_per_step;
        let wo = w.obstacle / s as f64;
        for k in 1..=n {
            let p = penalty_sum(problem, z.position(k));
            let i = state_index(k);
            grad[i] += wo * p.gradient[0];
            grad[i + 1] += wo * p.gradient[1];
        }
        for j in 1..s {
            let c = sample_coefficients(problem.dt, s, j);
            for k in 0..n {
                let p = penalty_sum(problem, sample_position(&z, k, &c));
                let i = state_index(k);
                // Local variables (px, py, vx, vy, ax, ay) of interval k are contiguous.
                for a in 0..6 {
                    grad[i + a] += wo * c[a / 2] * p.gradient[a % 2];
                }
            }
        }
    }
}

/// Position of (row, column) a ≥ b in a packed 6×6 lower triangle.
const fn packed(a: usize, b: usize) -> usize {
    a * (a + 1) / 2 + b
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
    /// Slots of (px_k,px_k), (py_k,px_k), (py_k,py_k), index k − 1.
    knot: Vec<[usize; 3]>,
    terminal_velocity: [usize; 2],
    control_diagonal: Vec<[usize; 2]>,
    /// Slots of (ax_k,ax_{k−1}), (ay_k,ay_{k−1}), index k − 1.
    smoothness: Vec<[usize; 2]>,
    /// Per interval k, the slot of each packed 6×6 entry; empty when S = 1.
    interval: Vec<[usize; 21]>,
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
        let knot = (1..=steps)
            .map(|k| {
                let i = state_index(k);
                [slot(i, i), slot(i + 1, i), slot(i + 1, i + 1)]
            })
            .collect();
        let i = state_index(steps);
        let terminal_velocity = [slot(i + 2, i + 2), slot(i + 3, i + 3)];
        let control_diagonal = (0..steps)
            .map(|k| {
                let i = control_index(k);
                [slot(i, i), slot(i + 1, i + 1)]
            })
            .collect();
        let smoothness = (1..steps)
            .map(|k| {
                let (i, j) = (control_index(k), control_index(k - 1));
                [slot(i, j), slot(i + 1, j + 1)]
            })
            .collect();
        let interval = if samples_per_step > 1 {
            (0..steps)
                .map(|k| {
                    let base = state_index(k);
                    let mut block = [0; 21];
                    for a in 0..6 {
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

    pub fn nonzeros(&self) -> usize {
        self.rows.len()
    }
}

/// Writes `scale`·∇²J at `z` into `values`, in the order of `layout`.
pub fn hessian_values(problem: &Problem, layout: &HessianLayout, z: Stages<'_>, scale: f64, values: &mut [f64]) {
    let n = z.steps();
    let w = &problem.weights;
    let s = problem.samples_per_step;
    values.fill(0.0);
    let terminal = 2.0 * w.terminal * scale;
    let wo = w.obstacle / s as f64 * scale;
    let has_obstacles = !problem.obstacles.is_empty();
    for k in 1..=n {
        let slots = layout.knot[k - 1];
        if has_obstacles {
            let h = penalty_sum(problem, z.position(k)).hessian;
            values[slots[0]] += wo * h[0][0];
            values[slots[1]] += wo * h[1][0];
            values[slots[2]] += wo * h[1][1];
        }
        if k == n {
            values[slots[0]] += terminal;
            values[slots[2]] += terminal;
        }
    }
    values[layout.terminal_velocity[0]] += terminal;
    values[layout.terminal_velocity[1]] += terminal;
    for (k, slots) in layout.control_diagonal.iter().enumerate() {
        let neighbours = usize::from(k > 0) + usize::from(k + 1 < n);
        let d = (2.0 * w.control + 2.0 * w.smoothness * neighbours as f64) * scale;
        values[slots[0]] += d;
        values[slots[1]] += d;
    }
    let off = -2.0 * w.smoothness * scale;
    for slots in &layout.smoothness {
        values[slots[0]] += off;
        values[slots[1]] += off;
    }
    if has_obstacles {
        for j in 1..s {
            let c = sample_coefficients(problem.dt, s, j);
            for (k, block) in layout.interval.iter().enumerate() {
                let h = penalty_sum(problem, sample_position(&z, k, &c)).hessian;
                for a in 0..6 {
                    for b in 0..=a {
                        values[block[packed(a, b)]] += wo * c[a / 2] * c[b / 2] * h[a % 2][b % 2];
                    }
                }
            }
        }
    }
}
