//! The cost J and its exact derivatives: quadratic control, smoothness and terminal terms, and
//! the softplus obstacle penalty.
//!
//! J = w_u Σ_{k<N} |u_k|² + w_s Σ_{k<N-1} |u_{k+1}−u_k|² + w_t |x_N − x*|² + w_o Σ_{k=1..N} Σ_o P_o(p_k),
//! P_o(p) = σ(px−xmin)·σ(xmax−px)·σ(py−ymin)·σ(ymax−py), σ(z) = ln(1+e^{αz})/α.

use crate::clearance::Rect;
use crate::problem::Problem;
use crate::trajectory::{Stages, control_index, state_index};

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
    Penalty {
        value: x * y,
        gradient: [dx * y, x * dy],
        hessian: [[ddx * y, cross], [cross, x * ddy]],
    }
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
    let obstacle: f64 = if problem.obstacles.is_empty() {
        0.0
    } else {
        (1..=n).map(|k| penalty_sum(problem, z.position(k)).value).sum()
    };
    CostTerms {
        control: w.control * control,
        smoothness: w.smoothness * smoothness,
        terminal: w.terminal * terminal,
        obstacle: w.obstacle * obstacle,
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
        for k in 1..=n {
            let p = penalty_sum(problem, z.position(k));
            let i = state_index(k);
            grad[i] += w.obstacle * p.gradient[0];
            grad[i + 1] += w.obstacle * p.gradient[1];
        }
    }
}

/// The sparsity pattern of ∇²J (lower triangle, row ≥ column), in the order `hessian_values`
/// fills it. The constraints are linear, so this is also the pattern of the Lagrangian's Hessian.
///
/// Entries, for N steps (7N in all):
/// - k = 1..N: (px_k,px_k), (py_k,px_k), (py_k,py_k) — obstacle penalty, plus terminal at k = N;
/// - (vx_N,vx_N), (vy_N,vy_N) — terminal;
/// - k = 0..N−1: (ax_k,ax_k), (ay_k,ay_k) — control and smoothness;
/// - k = 1..N−1: (ax_k,ax_{k−1}), (ay_k,ay_{k−1}) — smoothness coupling.
pub fn hessian_structure(steps: usize, rows: &mut [i32], cols: &mut [i32]) {
    let mut e = 0;
    let mut push = |r: usize, c: usize| {
        rows[e] = r as i32;
        cols[e] = c as i32;
        e += 1;
    };
    for k in 1..=steps {
        let i = state_index(k);
        push(i, i);
        push(i + 1, i);
        push(i + 1, i + 1);
    }
    let i = state_index(steps);
    push(i + 2, i + 2);
    push(i + 3, i + 3);
    for k in 0..steps {
        let i = control_index(k);
        push(i, i);
        push(i + 1, i + 1);
    }
    for k in 1..steps {
        let (i, j) = (control_index(k), control_index(k - 1));
        push(i, j);
        push(i + 1, j + 1);
    }
}

/// Number of entries `hessian_structure` writes.
pub const fn hessian_nonzeros(steps: usize) -> usize {
    7 * steps
}

/// Writes `scale`·∇²J at `z` in the order of `hessian_structure`.
pub fn hessian_values(problem: &Problem, z: Stages<'_>, scale: f64, values: &mut [f64]) {
    let n = z.steps();
    let w = &problem.weights;
    let mut e = 0;
    let terminal = 2.0 * w.terminal * scale;
    for k in 1..=n {
        let h = if problem.obstacles.is_empty() {
            [[0.0; 2]; 2]
        } else {
            penalty_sum(problem, z.position(k)).hessian
        };
        let extra = if k == n { terminal } else { 0.0 };
        let s = w.obstacle * scale;
        values[e] = s * h[0][0] + extra;
        values[e + 1] = s * h[1][0];
        values[e + 2] = s * h[1][1] + extra;
        e += 3;
    }
    values[e] = terminal;
    values[e + 1] = terminal;
    e += 2;
    for k in 0..n {
        let neighbours = usize::from(k > 0) + usize::from(k + 1 < n);
        let d = (2.0 * w.control + 2.0 * w.smoothness * neighbours as f64) * scale;
        values[e] = d;
        values[e + 1] = d;
        e += 2;
    }
    let off = -2.0 * w.smoothness * scale;
    for _ in 1..n {
        values[e] = off;
        values[e + 1] = off;
        e += 2;
    }
    debug_assert_eq!(e, hessian_nonzeros(n));
}
