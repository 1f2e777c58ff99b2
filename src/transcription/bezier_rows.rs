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

use crate::model::problem::Problem;
use crate::model::trajectory::state_index;

/// The interior-control-point rows of a problem's box limits (none for the double integrator).
pub(crate) struct BezierRows {
    /// Per row: lower and upper bound.
    bounds: Vec<(f64, f64)>,
    /// (row, column, weight), rows in order.
    entries: Vec<(usize, usize, f64)>,
}

/// C(n, k).
fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The weights of b_i on the Taylor coefficients' links: w_m = C(i, m)/C(n, m) · dt^m/m!,
/// m = 0..=i (the coefficient of x_{r+m}).
pub(crate) fn control_point_weights(n: usize, i: usize, dt: f64) -> Vec<f64> {
    let mut power = 1.0;
    (0..=i)
        .map(|m| {
            if m > 0 {
                power *= dt / m as f64;
            }
            binomial(i, m) / binomial(n, m) * power
        })
        .collect()
}

impl BezierRows {
    pub(crate) fn new<const D: usize>(problem: &Problem<D>) -> BezierRows {
        let order = problem.order();
        let (mut bounds, mut entries) = (Vec::new(), Vec::new());
        if order == 2 {
            // The double integrator: its limits are exact at the knots, its workspace's middle
            // points are `workspace_rows`' (which single shooting shares).
            return BezierRows { bounds, entries };
        }
        for (r, lo, hi) in problem.link_boxes() {
            if r >= order || order - r < 2 {
                continue;
            }
            let n = order - r;
            for k in 0..problem.steps {
                let x = state_index::<D>(order, k);
                for i in 1..n {
                    let w = control_point_weights(n, i, problem.dt);
                    for c in 0..D {
                        let row = bounds.len();
                        bounds.push((lo[c], hi[c]));
                        for (m, &wm) in w.iter().enumerate() {
                            entries.push((row, x + (r + m) * D + c, wm));
                        }
                    }
                }
            }
        }
        BezierRows { bounds, entries }
    }

    pub(crate) fn rows(&self) -> usize {
        self.bounds.len()
    }

    pub(crate) fn jacobian_nonzeros(&self) -> usize {
        self.entries.len()
    }

    pub(crate) fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        for (row, &(lo, hi)) in self.bounds.iter().enumerate() {
            (lower[row], upper[row]) = (lo, hi);
        }
    }

    pub(crate) fn values(&self, z: &[f64], g: &mut [f64]) {
        g[..self.rows()].fill(0.0);
        for &(row, col, w) in &self.entries {
            g[row] += w * z[col];
        }
    }

    pub(crate) fn jacobian_structure(&self, first_row: usize, rows: &mut [i32], cols: &mut [i32]) {
        for (e, &(row, col, _)) in self.entries.iter().enumerate() {
            rows[e] = i32::try_from(first_row + row).expect("the config bounds N");
            cols[e] = i32::try_from(col).expect("the config bounds N");
        }
    }

    pub(crate) fn jacobian_values(&self, values: &mut [f64]) {
        for (v, &(_, _, w)) in values.iter_mut().zip(&self.entries) {
            *v = w;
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
}
