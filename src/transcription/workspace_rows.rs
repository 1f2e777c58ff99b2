//! `[workspace]` as linear constraints of either transcription, in any dimension `D`: the centre
//! stays in the workspace shrunk by `vehicle.radius` (`Problem::centre_bounds`) over the whole
//! exact path, not only at the knots. Step k's motion is, per axis, the quadratic Bézier curve
//! with control points p_k, p_k + v_k·dt/2 and p_{k+1}; by the convex hull property the step
//! stays in the box when these three do. So the constraints are
//! - every knot position p_1..p_N in the box (p_0 is the start, checked by the config);
//! - every middle control point q_k = p_k + (dt/2)·v_k, k = 1..N−1, in the box (q_0 is fixed by
//!   the start state, checked by the config: `start.velocity`).
//!
//! Multiple shooting bounds the knot positions as variables and adds the q_k as rows (two
//! Jacobian entries each, 1 and dt/2). Single shooting has only the controls: its rows are p_k
//! (k = 1..N) then q_k (k = 1..N−1) on the rolled-out states, with the constant Jacobian
//! ∂p_k,i/∂u_j,i = dt²(k − j − ½) and ∂q_k,i/∂u_j,i = dt²(k − j) for j < k. All rows are linear:
//! no curvature. Without a workspace there are no rows and no bounds (the problem is as before).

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
}

/// The stage layout these rows index: the double integrator's (a higher order only uses
/// [`WorkspaceRows::position_bounds`], with its own order).
const ORDER: usize = 2;

impl<const D: usize> WorkspaceRows<D> {
    pub(crate) fn new(problem: &Problem<D>) -> WorkspaceRows<D> {
        WorkspaceRows {
            bounds: problem.centre_bounds(),
            steps: problem.steps,
            dt: problem.dt,
            middle_rows: problem.order() == ORDER,
        }
    }

    /// Middle control points constrained: q_1..q_{N−1}.
    fn middles(&self) -> usize {
        if self.bounds.is_some() && self.middle_rows { self.steps.saturating_sub(1) } else { 0 }
    }

    /// Multiple shooting's rows: one per axis of each q_k.
    pub(crate) fn rows(&self) -> usize {
        D * self.middles()
    }

    pub(crate) fn jacobian_nonzeros(&self) -> usize {
        2 * self.rows()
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

    /// q_k,i = p_k,i + (dt/2)·v_k,i at the stage vector z.
    pub(crate) fn values(&self, z: &[f64], g: &mut [f64]) {
        for k in 1..=self.middles() {
            let x = state_index::<D>(ORDER, k);
            for c in 0..D {
                g[D * (k - 1) + c] = z[x + c] + 0.5 * self.dt * z[x + D + c];
            }
        }
    }

    /// (row, p_k,i) then (row, v_k,i) per row, the first row numbered `first_row`.
    pub(crate) fn jacobian_structure(&self, first_row: usize, rows: &mut [i32], cols: &mut [i32]) {
        let mut e = 0;
        for k in 1..=self.middles() {
            let x = state_index::<D>(ORDER, k);
            for c in 0..D {
                let row = i32::try_from(first_row + D * (k - 1) + c).expect("the config bounds N");
                for col in [x + c, x + D + c] {
                    rows[e] = row;
                    cols[e] = i32::try_from(col).expect("the config bounds N");
                    e += 1;
                }
            }
        }
    }

    /// 1 and dt/2, in [`Self::jacobian_structure`]'s order.
    pub(crate) fn jacobian_values(&self, values: &mut [f64]) {
        for pair in values.chunks_exact_mut(2) {
            (pair[0], pair[1]) = (1.0, 0.5 * self.dt);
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
