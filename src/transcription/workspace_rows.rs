//! `[workspace]` as linear constraints of either transcription, in any dimension `D`: the centre
//! stays in the workspace shrunk by `vehicle.radius` (`Problem::centre_bounds`) over the whole
//! exact path, not only at the knots. Step k's motion is, per axis, the quadratic Bézier curve
//! with control points p_k, p_k + v_k·dt/2 and p_{k+1}; by the convex hull property the step
//! stays in the box when these three do. So the constraints are
//! - every knot position p_1..p_N in the box (p_0 is the start, checked by the config);
//! - every middle control point q_k = p_k + (dt/2)·v_k, k = 1..N−1, in the box (q_0 is fixed by
//!   the start state, checked by the config: `start.velocity`; under free time a row too).
//!
//! Multiple shooting bounds the knot positions as variables and adds the q_k as rows (two
//! Jacobian entries each, 1 and dt/2). Single shooting has only the controls: its rows are p_k
//! (k = 1..N) then q_k (k = 1..N−1) on the rolled-out states, with the constant Jacobian
//! ∂p_k,i/∂u_j,i = dt²(k − j − ½) and ∂q_k,i/∂u_j,i = dt²(k − j) for j < k. All rows are linear:
//! no curvature. Without a workspace there are no rows and no bounds (the problem is as before).
//!
//! Under free time (`horizon.free_time`, multiple shooting only) step k lasts its segment's
//! variable length h, and q_k = p_k + (h/2)·v_k is bilinear: a third Jacobian entry per row,
//! ∂q/∂h = v_k/2, and the curvature (h, v_k) = λ/2 ([`WorkspaceRows::add_curvature`], into the
//! time's Hessian pattern).

use crate::model::aabb::Aabb;
use crate::model::problem::Problem;
use crate::model::trajectory::state_index;

/// The workspace constraints of a problem (empty without a workspace).
pub(crate) struct WorkspaceRows<const D: usize> {
    bounds: Option<Aabb<D>>,
    steps: usize,
    dt: f64,
    /// The double integrator's middle points are rows here; a chain of order 3 or 4 bounds its
    /// knot positions here and its interior Bézier points in `bezier_rows`.
    middle_rows: bool,
    /// Under free time: the index of step k's length in the iterate, k = 0..N−1 (empty on the
    /// fixed grid, where every step is `dt` long).
    lengths: Vec<usize>,
}

/// The stage layout these rows index: the double integrator's (a higher order only uses
/// [`WorkspaceRows::position_bounds`], with its own order).
const ORDER: usize = 2;

impl<const D: usize> WorkspaceRows<D> {
    pub(crate) fn new(problem: &Problem<D>) -> WorkspaceRows<D> {
        let lengths = match problem.free_time {
            Some(_) => {
                let h_index = crate::model::trajectory::variable_count::<D>(problem.order(), problem.steps);
                problem.segment_of_interval().into_iter().map(|s| h_index + s).collect()
            }
            None => Vec::new(),
        };
        WorkspaceRows {
            bounds: problem.centre_bounds(),
            steps: problem.steps,
            dt: problem.dt,
            middle_rows: problem.order() == ORDER,
            lengths,
        }
    }

    /// Length of step k in the iterate `x`: its variable under free time, else `dt`.
    fn length(&self, x: &[f64], k: usize) -> f64 {
        if self.lengths.is_empty() { self.dt } else { x[self.lengths[k]] }
    }

    /// The first step whose middle point is a row: 1 on the fixed grid (q_0 is the start's),
    /// 0 under free time (q_0 = p_0 + v_0·h_0/2 moves with h_0).
    fn first(&self) -> usize {
        if self.lengths.is_empty() { 1 } else { 0 }
    }

    /// Middle control points constrained: q_1..q_{N−1} (q_0..q_{N−1} under free time).
    fn middles(&self) -> usize {
        if self.bounds.is_some() && self.middle_rows { self.steps.saturating_sub(self.first()) } else { 0 }
    }

    /// The steps k with a middle-point row, in row order (row D·(k − first) + axis).
    fn middle_steps(&self) -> std::ops::Range<usize> {
        self.first()..self.first() + self.middles()
    }

    /// Multiple shooting's rows: one per axis of each q_k.
    pub(crate) fn rows(&self) -> usize {
        D * self.middles()
    }

    /// Two per row (p and v), three under free time (and h).
    pub(crate) fn jacobian_nonzeros(&self) -> usize {
        if self.lengths.is_empty() { 2 * self.rows() } else { 3 * self.rows() }
    }

    /// Bounds on the knot positions p_1..p_N (multiple shooting's variables) of a stage vector
    /// of `order` links.
    pub(crate) fn position_bounds(&self, order: usize, lower: &mut [f64], upper: &mut [f64]) {
        let Some(b) = self.bounds else { return };
        for k in 1..=self.steps {
            let i = state_index::<D>(order, k);
            for c in 0..D {
                lower[i + c] = lower[i + c].max(b.min[c]);
                upper[i + c] = upper[i + c].min(b.max[c]);
            }
        }
    }

    /// Each row's bounds: the box, axis by axis (rows are q_k,i in order k, then i).
    pub(crate) fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        let Some(b) = self.bounds else { return };
        for (row, (l, u)) in lower.iter_mut().zip(upper.iter_mut()).enumerate() {
            (*l, *u) = (b.min[row % D], b.max[row % D]);
        }
    }

    /// q_k,i = p_k,i + (h_k/2)·v_k,i at the stage vector z (h_k = dt on the fixed grid).
    pub(crate) fn values(&self, z: &[f64], g: &mut [f64]) {
        let first = self.first();
        for k in self.middle_steps() {
            let (x, h) = (state_index::<D>(ORDER, k), self.length(z, k));
            for c in 0..D {
                g[D * (k - first) + c] = z[x + c] + 0.5 * h * z[x + D + c];
            }
        }
    }

    /// (row, p_k,i) then (row, v_k,i) per row, the first row numbered `first_row`; under free
    /// time then (row, h_k) per row.
    pub(crate) fn jacobian_structure(&self, first_row: usize, rows: &mut [i32], cols: &mut [i32]) {
        let (mut e, first) = (0, self.first());
        for k in self.middle_steps() {
            let x = state_index::<D>(ORDER, k);
            for c in 0..D {
                let row = i32::try_from(first_row + D * (k - first) + c).expect("the config bounds N");
                for col in [x + c, x + D + c] {
                    rows[e] = row;
                    cols[e] = i32::try_from(col).expect("the config bounds N");
                    e += 1;
                }
            }
        }
        if !self.lengths.is_empty() {
            for k in self.middle_steps() {
                for c in 0..D {
                    rows[e] = i32::try_from(first_row + D * (k - first) + c).expect("the config bounds N");
                    cols[e] = i32::try_from(self.lengths[k]).expect("the config bounds N");
                    e += 1;
                }
            }
        }
    }

    /// 1 and h_k/2 (then v_k,i/2 under free time), in [`Self::jacobian_structure`]'s order.
    pub(crate) fn jacobian_values(&self, z: &[f64], values: &mut [f64]) {
        let (rows, first) = (self.rows(), self.first());
        let (pairs, columns) = values[..self.jacobian_nonzeros()].split_at_mut(2 * rows);
        for (row, pair) in pairs.chunks_exact_mut(2).enumerate() {
            (pair[0], pair[1]) = (1.0, 0.5 * self.length(z, row / D + first));
        }
        for (row, v) in columns.iter_mut().enumerate() {
            let (k, c) = (row / D + first, row % D);
            *v = 0.5 * z[state_index::<D>(ORDER, k) + D + c];
        }
    }

    /// Under free time, Σ λ_row ∇²q_row: (h_k, v_k,i) = λ/2, handed to `add`; nothing on the
    /// fixed grid (the rows are linear).
    pub(crate) fn add_curvature(&self, lambda: &[f64], add: &mut dyn FnMut(usize, usize, f64)) {
        if self.lengths.is_empty() {
            return;
        }
        for (row, &l) in lambda[..self.rows()].iter().enumerate() {
            let (k, c) = (row / D + self.first(), row % D);
            if l != 0.0 {
                add(self.lengths[k], state_index::<D>(ORDER, k) + D + c, 0.5 * l);
            }
        }
    }

    /// Single shooting's rows: p_k (k = 1..N) then q_k (k = 1..N−1), D each.
    pub(crate) fn single_shooting_rows(&self) -> usize {
        if self.bounds.is_some() { D * (self.steps + self.middles()) } else { 0 }
    }

    /// Their Jacobian entries: row (k, i) depends on u_j,i for j < k.
    pub(crate) fn single_shooting_nonzeros(&self) -> usize {
        if self.bounds.is_none() {
            return 0;
        }
        let triangle = |n: usize| n * (n + 1) / 2;
        D * (triangle(self.steps) + triangle(self.middles()))
    }

    /// Single shooting's row bounds (the box per axis, both row blocks).
    pub(crate) fn single_shooting_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        self.bounds(lower, upper);
    }

    /// Single shooting's rows at the rolled-out stage vector z.
    pub(crate) fn single_shooting_values(&self, z: &[f64], g: &mut [f64]) {
        if self.bounds.is_none() {
            return;
        }
        for k in 1..=self.steps {
            let x = state_index::<D>(ORDER, k);
            g[D * (k - 1)..D * k].copy_from_slice(&z[x..x + D]);
        }
        self.values(z, &mut g[D * self.steps..]);
    }

    /// The walk of single shooting's Jacobian: (row, u_j,i, value) for every entry, in order.
    fn single_shooting_entries(&self, first_row: usize, mut visit: impl FnMut(usize, usize, f64)) {
        if self.bounds.is_none() {
            return;
        }
        let dt2 = self.dt * self.dt;
        for k in 1..=self.steps {
            for i in 0..D {
                for j in 0..k {
                    visit(first_row + D * (k - 1) + i, D * j + i, dt2 * ((k - j) as f64 - 0.5));
                }
            }
        }
        let first_row = first_row + D * self.steps;
        for k in 1..=self.middles() {
            for i in 0..D {
                for j in 0..k {
                    visit(first_row + D * (k - 1) + i, D * j + i, dt2 * (k - j) as f64);
                }
            }
        }
    }

    pub(crate) fn single_shooting_structure(&self, first_row: usize, rows: &mut [i32], cols: &mut [i32]) {
        let mut e = 0;
        self.single_shooting_entries(first_row, |r, c, _| {
            rows[e] = i32::try_from(r).expect("the config bounds N");
            cols[e] = i32::try_from(c).expect("the config bounds N");
            e += 1;
        });
    }

    pub(crate) fn single_shooting_jacobian(&self, values: &mut [f64]) {
        let mut e = 0;
        self.single_shooting_entries(0, |_, _, v| {
            values[e] = v;
            e += 1;
        });
    }
}
