//! The box limits of a chain of order 3 or 4 (`model.input = "jerk" | "snap"`) as linear rows of
//! multiple shooting, exact in continuous time: link r of the state (0 the position for
//! `[workspace]`, 1 `limits.max_velocity`, 2 `limits.max_accel`, 3 `limits.max_jerk`) is, over
//! step k, the polynomial of degree n = order − r with Taylor coefficients x_{k,r+m}/m! (and the
//! input's u_k/n!). Its Bernstein (Bézier) control points over [0, dt] are
//!
//!   b_i = Σ_{m ≤ i} [C(i, m)/C(n, m)] · dt^m · x_{k,r+m}/m!,  i = 0..n,
//!
//! with b_0 the knot value x_{k,r} and b_n the next knot's x_{k+1,r}. By the convex hull property
//! the whole step stays in the box when its control points do, so the limit holds on the
//! continuous path when the knot values (variable bounds, set by the transcription) and the
//! interior points b_1..b_{n−1} (these rows, one per axis) are inside. The bound is
//! **conservative**: sufficient, not necessary (a polynomial can stay inside while a control
//! point lies outside; the gap shrinks as dt²). With the double integrator every limited link
//! below the input has degree ≤ 1 (its limits are exact at the knots) and the position's middle
//! points are `workspace_rows`', so it has no rows here. The rows are linear in the state: no
//! curvature.
//!
//! Under free time (`horizon.free_time`) step k lasts its segment's variable length h, and the
//! weights become w_m(h) = C(i, m)/C(n, m)·h^m/m!: each row is bilinear in (x_k, h), with the
//! h-column Σ_m w_m'(h)·x_{k,r+m} (w_m' = C(i, m)/C(n, m)·h^(m−1)/(m−1)!) in the Jacobian and
//! the curvature (h, x_{k,r+m}) = λ·w_m'(h), (h, h) = λ·Σ_m w_m''(h)·x_{k,r+m}, which
//! [`BezierRows::add_curvature`] hands to the time's Hessian pattern (`time_rows`).

use crate::model::kinematics::MAX_ORDER;
use crate::model::problem::Problem;
use crate::model::trajectory::{state_index, variable_count};

/// One interior control point b_i of link r of step k, on one axis.
#[derive(Debug, Clone, Copy)]
struct Row {
    lower: f64,
    upper: f64,
    /// The link's degree over the step (order − r) and the point's index, 0 < i < n.
    n: usize,
    i: usize,
    /// Index of x_{k,r} on the row's axis; x_{k,r+m} is `first + m·D`.
    first: usize,
    /// Index of the step's length h in the iterate under free time (unused on the fixed grid).
    length: usize,
}

/// The interior-control-point rows of a problem's box limits (none for the double integrator).
pub(crate) struct BezierRows {
    rows: Vec<Row>,
    /// Axes (the stride between the links of one axis in a stage).
    dimension: usize,
    /// `horizon.dt` on the fixed grid; None under free time (each row reads its step's h).
    dt: Option<f64>,
    /// On the fixed grid the weights of b_i of a link of degree n, [n][i], computed once.
    fixed: [[[f64; MAX_ORDER + 1]; MAX_ORDER + 1]; MAX_ORDER + 1],
}

/// The fixed grid's weights for every (n, i), 0 < i < n ≤ MAX_ORDER (zero elsewhere).
fn fixed_weights(dt: Option<f64>) -> [[[f64; MAX_ORDER + 1]; MAX_ORDER + 1]; MAX_ORDER + 1] {
    let mut table = [[[0.0; MAX_ORDER + 1]; MAX_ORDER + 1]; MAX_ORDER + 1];
    if let Some(dt) = dt {
        for (n, per_n) in table.iter_mut().enumerate().skip(2) {
            for (i, w) in per_n.iter_mut().enumerate().take(n).skip(1) {
                *w = weights_and_derivatives(n, i, dt)[0];
            }
        }
    }
    table
}

/// C(n, k).
fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The weights of b_i on the Taylor coefficients' links at step length h and their first and
/// second derivatives in h: w_m = C(i, m)/C(n, m)·h^m/m!, w_m' = C(i, m)/C(n, m)·h^(m−1)/(m−1)!,
/// w_m'' = C(i, m)/C(n, m)·h^(m−2)/(m−2)!, for m = 0..=i (the coefficient of x_{r+m}; 0 past i).
pub(crate) fn weights_and_derivatives(n: usize, i: usize, h: f64) -> [[f64; MAX_ORDER + 1]; 3] {
    let mut power = [1.0; MAX_ORDER + 1];
    for m in 1..=i {
        power[m] = power[m - 1] * (h / m as f64);
    }
    let mut out = [[0.0; MAX_ORDER + 1]; 3];
    for m in 0..=i {
        let ratio = binomial(i, m) / binomial(n, m);
        out[0][m] = ratio * power[m];
        if m >= 1 {
            out[1][m] = ratio * power[m - 1];
        }
        if m >= 2 {
            out[2][m] = ratio * power[m - 2];
        }
    }
    out
}

/// The weights w_0..w_i of b_i at a fixed step length `dt` (the norm rows of `limit_rows`).
pub(crate) fn control_point_weights(n: usize, i: usize, dt: f64) -> Vec<f64> {
    weights_and_derivatives(n, i, dt)[0][..=i].to_vec()
}

impl BezierRows {
    pub(crate) fn new<const D: usize>(problem: &Problem<D>) -> BezierRows {
        let order = problem.order();
        let dt = if problem.free_time.is_some() { None } else { Some(problem.dt) };
        let mut rows = Vec::new();
        if order == 2 {
            // The double integrator: its limits are exact at the knots, its workspace's middle
            // points are `workspace_rows`' (which single shooting shares).
            return BezierRows { rows, dimension: D, dt, fixed: fixed_weights(dt) };
        }
        // Under free time the lengths follow the trajectory's variables, one per segment.
        let (h_index, segment_of) = (variable_count::<D>(order, problem.steps), problem.segment_of_interval());
        for (r, lo, hi) in problem.link_boxes() {
            if r >= order || order - r < 2 {
                continue;
            }
            let n = order - r;
            for (k, &segment) in segment_of.iter().enumerate() {
                let x = state_index::<D>(order, k);
                for i in 1..n {
                    for c in 0..D {
                        rows.push(Row {
                            lower: lo[c],
                            upper: hi[c],
                            n,
                            i,
                            first: x + r * D + c,
                            length: h_index + segment,
                        });
                    }
                }
            }
        }
        BezierRows { rows, dimension: D, dt, fixed: fixed_weights(dt) }
    }

    pub(crate) fn rows(&self) -> usize {
        self.rows.len()
    }

    /// The trajectory's entries (i + 1 per row), then under free time one h-column per row.
    pub(crate) fn jacobian_nonzeros(&self) -> usize {
        let links: usize = self.rows.iter().map(|row| row.i + 1).sum();
        links + if self.dt.is_none() { self.rows.len() } else { 0 }
    }

    pub(crate) fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        for (e, row) in self.rows.iter().enumerate() {
            (lower[e], upper[e]) = (row.lower, row.upper);
        }
    }

    /// A row's weights w_0..w_i at its step's length: the fixed grid's table, else at the h
    /// of the iterate `x`.
    fn weights(&self, row: &Row, x: &[f64]) -> [f64; MAX_ORDER + 1] {
        match self.dt {
            Some(_) => self.fixed[row.n][row.i],
            None => weights_and_derivatives(row.n, row.i, x[row.length])[0],
        }
    }

    /// x_{k,r+m}, m = 0..=i, of a row.
    fn columns(&self, row: &Row) -> impl Iterator<Item = usize> {
        let (first, stride) = (row.first, self.dimension);
        (0..=row.i).map(move |m| first + m * stride)
    }

    pub(crate) fn values(&self, x: &[f64], g: &mut [f64]) {
        for (e, row) in self.rows.iter().enumerate() {
            let w = self.weights(row, x);
            g[e] = self.columns(row).enumerate().fold(0.0, |s, (m, col)| s + w[m] * x[col]);
        }
    }

    pub(crate) fn jacobian_structure(&self, first_row: usize, rows: &mut [i32], cols: &mut [i32]) {
        let index = |i: usize| i32::try_from(i).expect("the config bounds N");
        let mut e = 0;
        for (r, row) in self.rows.iter().enumerate() {
            for col in self.columns(row) {
                (rows[e], cols[e]) = (index(first_row + r), index(col));
                e += 1;
            }
        }
        if self.dt.is_none() {
            for (r, row) in self.rows.iter().enumerate() {
                (rows[e], cols[e]) = (index(first_row + r), index(row.length));
                e += 1;
            }
        }
    }

    pub(crate) fn jacobian_values(&self, x: &[f64], values: &mut [f64]) {
        let mut e = 0;
        for row in &self.rows {
            let w = self.weights(row, x);
            values[e..=e + row.i].copy_from_slice(&w[..=row.i]);
            e += row.i + 1;
        }
        if self.dt.is_none() {
            for row in &self.rows {
                let [_, w1, _] = weights_and_derivatives(row.n, row.i, x[row.length]);
                values[e] = self.columns(row).enumerate().fold(0.0, |s, (m, col)| s + w1[m] * x[col]);
                e += 1;
            }
        }
    }

    /// Under free time, Σ λ_row ∇²b_row: (h, x_{k,r+m}) = λ·w_m'(h) and (h, h) = λ·Σ_m
    /// w_m''(h)·x_{k,r+m}, each handed to `add`; nothing on the fixed grid (the rows are linear).
    pub(crate) fn add_curvature(&self, x: &[f64], lambda: &[f64], add: &mut dyn FnMut(usize, usize, f64)) {
        if self.dt.is_some() {
            return;
        }
        for (row, &l) in self.rows.iter().zip(lambda) {
            if l == 0.0 {
                continue;
            }
            let [_, w1, w2] = weights_and_derivatives(row.n, row.i, x[row.length]);
            let mut hh = 0.0;
            for (m, col) in self.columns(row).enumerate() {
                if m >= 1 {
                    add(row.length, col, l * w1[m]);
                }
                hh += w2[m] * x[col];
            }
            add(row.length, row.length, l * hh);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The control points of a cubic written out: for q(τ) = c0 + c1 τ + c2 τ² + c3 τ³ on [0, T],
    /// b1 = c0 + c1 T/3, b2 = c0 + 2 c1 T/3 + c2 T²/3 (with c_m = x_m/m!).
    #[test]
    fn the_weights_are_the_bernstein_coefficients() {
        let t = 0.6;
        let w1 = control_point_weights(3, 1, t);
        let w2 = control_point_weights(3, 2, t);
        assert!((w1[0] - 1.0).abs() < 1e-15 && (w1[1] - t / 3.0).abs() < 1e-15);
        // x_2/2! · T²/3 = x_2 · T²/6.
        assert!((w2[1] - 2.0 * t / 3.0).abs() < 1e-15 && (w2[2] - t * t / 6.0).abs() < 1e-15);
        assert_eq!(control_point_weights(2, 1, t), vec![1.0, 0.5 * t]);
    }

    #[test]
    fn the_weights_derivatives_in_h_match_central_differences() {
        let (h, e) = (0.41, 1e-6);
        for n in 2..=4 {
            for i in 1..n {
                let [_, w1, w2] = weights_and_derivatives(n, i, h);
                let [p, p1, _] = weights_and_derivatives(n, i, h + e);
                let [q, q1, _] = weights_and_derivatives(n, i, h - e);
                for m in 0..=MAX_ORDER {
                    assert!((w1[m] - (p[m] - q[m]) / (2.0 * e)).abs() < 1e-8, "n {n} i {i} w'_{m}");
                    assert!((w2[m] - (p1[m] - q1[m]) / (2.0 * e)).abs() < 1e-8, "n {n} i {i} w''_{m}");
                }
            }
        }
    }
}
