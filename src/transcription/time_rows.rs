//! Free time in multiple shooting (`horizon.free_time`): the segments' interval lengths h_s as
//! variables after the trajectory's, the dynamics' dependence on them, the row bounding the total
//! duration T = Σ_s n_s·h_s, and the Lagrangian Hessian's pattern with their entries.
//!
//! The dynamics rows x_{k+1} − A(h)x_k − B(h)u_k have the h-derivative −A'(h)x_k − B'(h)u_k and
//! the curvature (h, x_k) = −A', (h, u_k) = −B', (h, h) = −A''x_k − B''u_k. A's and B's entries
//! are the Taylor coefficients h^m/m! (`model::dynamics`), whose derivatives are the same
//! coefficients one and two orders down: written for the integrator chain of the problem's
//! runtime order (2, 3 or 4; the tables are `MAX_ORDER` + 1 long, the loops run to the order).
//!
//! With jerk or snap input the interior Bézier points of the box limits (`bezier_rows`) depend
//! on h too: their h-column is in the Jacobian there, and their curvature (h, x_k) and (h, h),
//! times the rows' multipliers, lands in this pattern (which already holds every (h, x_k) and
//! (h, h) entry) through [`TimeRows::curvature`]'s `extra` hook.

#![allow(clippy::needless_range_loop)] // index loops over k, axes and links on purpose, as in `cost`

use std::collections::HashMap;

use crate::model::cost::NearBoxes;
use crate::model::free_time::{TimeSegment, TimedPoint, timed_hessian};
use crate::model::kinematics::{MAX_ORDER, stage_dim, state_dim};
use crate::model::problem::Problem;
use crate::model::trajectory::{Stages, control_index, state_index, variable_count};
use crate::transcription::INFINITE_BOUND;

/// Smallest interval length a free-time plan may take, s (the lengths stay positive).
pub(crate) const MIN_INTERVAL: f64 = 1e-6;

/// The free-time variables, rows and Hessian entries of one problem.
#[derive(Debug, Clone)]
pub(crate) struct TimeRows<const D: usize> {
    segments: Vec<TimeSegment>,
    segment_of: Vec<usize>,
    /// Index of h_0: the lengths follow the trajectory's variables.
    h_index: usize,
    steps: usize,
    /// Links of the state chain (`Problem::order`).
    order: usize,
    first_guess: f64,
    duration: (f64, f64),
    /// Row and column of every Hessian entry (the limits' pattern first, then the time's).
    pattern: (Vec<i32>, Vec<i32>),
    slot: HashMap<(usize, usize), usize>,
}

/// h^m/m! (m = 0..=MAX_ORDER) and the same shifted one and two orders down: the coefficients of
/// A, B and their first and second derivatives in h.
fn coefficients(h: f64) -> [[f64; MAX_ORDER + 1]; 3] {
    let mut t = [1.0; MAX_ORDER + 1];
    for m in 1..=MAX_ORDER {
        t[m] = t[m - 1] * h / m as f64;
    }
    let d1 = std::array::from_fn(|m| if m >= 1 { t[m - 1] } else { 0.0 });
    let d2 = std::array::from_fn(|m| if m >= 2 { t[m - 2] } else { 0.0 });
    [t, d1, d2]
}

/// Row i = r·D + axis of (d A x_k + d B u_k) for the coefficient table `d` (A's link c → r:
/// d[c − r]; B's into link r: d[order − r]) of a chain of `z.order()` links.
fn chain_row<const D: usize>(z: &Stages<'_, D>, k: usize, d: &[f64; MAX_ORDER + 1], i: usize) -> f64 {
    let (r, ax, order) = (i / D, i % D, z.order());
    let (x, u) = (z.state(k), z.control(k));
    (r..order).map(|c| d[c - r] * x[c][ax]).sum::<f64>() + d[order - r] * u[ax]
}

impl<const D: usize> TimeRows<D> {
    /// The rows of `problem` with `base` the Hessian pattern before the time's (cost and limits).
    pub(crate) fn new(problem: &Problem<D>, base: (&[i32], &[i32])) -> TimeRows<D> {
        let ft = problem.free_time.expect("a free-time problem");
        let segments = problem.time_segments();
        let segment_of = problem.segment_of_interval();
        let order = problem.order();
        let h_index = variable_count::<D>(order, problem.steps);
        let (mut rows, mut cols) = (base.0.to_vec(), base.1.to_vec());
        let mut slot: HashMap<(usize, usize), usize> =
            rows.iter().zip(&cols).enumerate().map(|(e, (&r, &c))| ((r as usize, c as usize), e)).collect();
        let mut entry = |r: usize, c: usize| {
            let (r, c) = if r >= c { (r, c) } else { (c, r) };
            slot.entry((r, c)).or_insert_with(|| {
                rows.push(r as i32);
                cols.push(c as i32);
                rows.len() - 1
            });
        };
        for k in 0..problem.steps {
            let hi = h_index + segment_of[k];
            let base = state_index::<D>(order, k);
            (0..stage_dim(order, D)).for_each(|a| entry(hi, base + a));
            (0..D).for_each(|a| entry(hi, state_index::<D>(order, k + 1) + a));
            if k > 0 {
                (0..D).for_each(|a| entry(hi, control_index::<D>(order, k - 1) + a));
            }
            entry(hi, hi);
        }
        TimeRows {
            segments,
            segment_of,
            h_index,
            steps: problem.steps,
            order,
            first_guess: problem.dt,
            duration: (ft.min_duration, ft.max_duration),
            pattern: (rows, cols),
            slot,
        }
    }

    pub(crate) fn variables(&self) -> usize {
        self.segments.len()
    }

    /// The segments' lengths in the iterate `x`.
    pub(crate) fn lengths<'x>(&self, x: &'x [f64]) -> &'x [f64] {
        &x[self.h_index..]
    }

    /// Length of interval k in the iterate `x`.
    pub(crate) fn interval(&self, x: &[f64], k: usize) -> f64 {
        x[self.h_index + self.segment_of[k]]
    }

    /// The point the free-time cost is evaluated at.
    pub(crate) fn point<'x>(&'x self, x: &'x [f64]) -> TimedPoint<'x, D> {
        let flat = &x[..self.h_index];
        TimedPoint {
            z: Stages::new(self.steps, flat),
            flat,
            segment_of: &self.segment_of,
            h: self.lengths(x),
            h_index: self.h_index,
        }
    }

    /// The first guess of the lengths: those `z` carries after its trajectory (a start read
    /// from a free-time plan's CSV), else `horizon.dt` for every segment.
    pub(crate) fn extend_guess(&self, z: &mut Vec<f64>) {
        if z.len() == self.h_index + self.segments.len() {
            return;
        }
        z.truncate(self.h_index);
        z.resize(self.h_index + self.segments.len(), self.first_guess);
    }

    /// Bounds on the lengths: positive, and none alone beyond the longest total.
    pub(crate) fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        for (s, seg) in self.segments.iter().enumerate() {
            lower[self.h_index + s] = MIN_INTERVAL;
            upper[self.h_index + s] =
                if self.duration.1.is_finite() { self.duration.1 / seg.steps() as f64 } else { INFINITE_BOUND };
        }
    }

    /// The one row of the total duration, after every other row.
    pub(crate) fn rows(&self) -> usize {
        1
    }

    pub(crate) fn row_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower[0] = self.duration.0;
        upper[0] = if self.duration.1.is_finite() { self.duration.1 } else { INFINITE_BOUND };
    }

    pub(crate) fn row_value(&self, x: &[f64]) -> f64 {
        self.segments.iter().zip(self.lengths(x)).map(|(s, h)| s.steps() as f64 * h).sum()
    }

    /// Jacobian entries: the h-column of each dynamics row (state_dim(order, D) per step), then the
    /// duration row's one per segment.
    pub(crate) fn jacobian_nonzeros(&self) -> usize {
        state_dim(self.order, D) * self.steps + self.segments.len()
    }

    /// The structure of [`TimeRows::jacobian_nonzeros`]' entries; `row` is the duration row.
    pub(crate) fn jacobian_structure(&self, row: usize, rows: &mut [i32], cols: &mut [i32]) {
        let n = state_dim(self.order, D);
        let mut e = 0;
        for k in 0..self.steps {
            for i in 0..n {
                rows[e] = (n * (k + 1) + i) as i32;
                cols[e] = (self.h_index + self.segment_of[k]) as i32;
                e += 1;
            }
        }
        for s in 0..self.segments.len() {
            rows[e] = row as i32;
            cols[e] = (self.h_index + s) as i32;
            e += 1;
        }
    }

    pub(crate) fn jacobian_values(&self, x: &[f64], values: &mut [f64]) {
        let n = state_dim(self.order, D);
        let z = Stages::<D>::new(self.steps, &x[..self.h_index]);
        let mut e = 0;
        for k in 0..self.steps {
            let [_, d1, _] = coefficients(self.interval(x, k));
            for i in 0..n {
                values[e] = -chain_row(&z, k, &d1, i);
                e += 1;
            }
        }
        for seg in &self.segments {
            values[e] = seg.steps() as f64;
            e += 1;
        }
    }

    pub(crate) fn hessian_pattern(&self) -> (&[i32], &[i32]) {
        (&self.pattern.0, &self.pattern.1)
    }

    /// The cost's and the dynamics' curvature, overwriting `values` (the limits' is added after).
    /// `dynamics_lambda` holds the multipliers of the initial-condition and dynamics rows;
    /// `more` adds the other h-dependent rows' curvature (the workspace's and the Bézier
    /// points': entries (h, x_k) and (h, h), all in this pattern) through the adder it is given.
    #[allow(clippy::too_many_arguments)] // the NLP's Hessian callback's arguments, passed through
    pub(crate) fn curvature(
        &self,
        problem: &Problem<D>,
        near: Option<&NearBoxes<D>>,
        x: &[f64],
        obj_factor: f64,
        dynamics_lambda: &[f64],
        values: &mut [f64],
        more: impl FnOnce(&mut dyn FnMut(usize, usize, f64)),
    ) {
        values.fill(0.0);
        let slot = &self.slot;
        let mut add = |r: usize, c: usize, v: f64| {
            let key = if r >= c { (r, c) } else { (c, r) };
            values[slot[&key]] += v;
        };
        timed_hessian(problem, near, self.point(x), obj_factor, &mut add);
        let n = state_dim(self.order, D);
        let z = Stages::<D>::new(self.steps, &x[..self.h_index]);
        for k in 0..self.steps {
            let hi = self.h_index + self.segment_of[k];
            let [_, d1, d2] = coefficients(self.interval(x, k));
            let (xs, us) = (state_index::<D>(self.order, k), control_index::<D>(self.order, k));
            for i in 0..n {
                let lambda = dynamics_lambda[n * (k + 1) + i];
                if lambda == 0.0 {
                    continue;
                }
                let (r, ax) = (i / D, i % D);
                for c in r + 1..self.order {
                    add(hi, xs + c * D + ax, -lambda * d1[c - r]);
                }
                add(hi, us + ax, -lambda * d1[self.order - r]);
                add(hi, hi, -lambda * chain_row(&z, k, &d2, i));
            }
        }
        more(&mut add);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_coefficients_are_the_taylor_terms_and_their_derivatives() {
        let h = 0.3;
        let [t, d1, d2] = coefficients(h);
        for m in 0..=MAX_ORDER {
            let factorial: f64 = (1..=m).map(|i| i as f64).product();
            assert!((t[m] - h.powi(m as i32) / factorial).abs() < 1e-15);
            let e = 1e-6;
            let [p, p1, _] = coefficients(h + e);
            let [q, q1, _] = coefficients(h - e);
            assert!((d1[m] - (p[m] - q[m]) / (2.0 * e)).abs() < 1e-8, "d1[{m}]");
            assert!((d2[m] - (p1[m] - q1[m]) / (2.0 * e)).abs() < 1e-8, "d2[{m}]");
        }
    }
}
