//! The hard limits of `model::limits` as parts of a multiple-shooting NLP, in any dimension `D`
//! (`nlp::MultipleShooting<D>` uses these in either dimension):
//! the `limits.max_velocity` box as variable bounds on the velocities of x_1..x_N, and the two
//! norm limits as nonlinear rows after the dynamics rows, in this order:
//! - `limits.max_speed` = s: one row per knot k = 1..N, c_k = |v_k|²/s² ≤ 1;
//! - `limits.max_accel_norm` = a: one row per control k = 0..N−1, c_k = |u_k|²/a² ≤ 1.
//!
//! Dividing by the limit's square makes each row dimensionless (its multiplier, the violation
//! Ipopt measures and its bound relaxation are all relative to the limit). Their Jacobian rows
//! are 2v_k/s² and 2u_k/a² (D entries each, after the dynamics' constant entries, which stay
//! exactly as without limits), their Hessians 2/s² and 2/a² on the diagonal of v_k and u_k, times
//! the row's multiplier λ in the Hessian of the Lagrangian. Diagonal entries the cost's pattern
//! already has are shared; the others (v_1..v_{N−1} with one penalty sample per interval) follow
//! the cost's entries, so a problem without these limits keeps exactly the cost's pattern.

use crate::model::limits::Limits;
use crate::transcription::INFINITE_BOUND;

/// Rows of one norm limit, c_k = |w_k|²/bound² ≤ 1 for the D-vector w_k at `first(k)`.
struct NormRows<const D: usize> {
    /// 1 / bound².
    scale: f64,
    /// Index in z of each row's first vector component, in row order.
    first: Vec<usize>,
    /// Each row's Hessian slots (the diagonal of its vector), in row order.
    slots: Vec<[usize; D]>,
}

/// The nonlinear limit rows of a problem and the Hessian pattern they need: the cost's pattern
/// followed by the diagonal entries only the limits add.
pub(crate) struct LimitRows<const D: usize> {
    /// `limits.max_speed` then `limits.max_accel_norm`, when configured.
    norms: Vec<NormRows<D>>,
    /// Entries of the cost's own pattern (the first `cost_nonzeros` of `hessian_rows`).
    cost_nonzeros: usize,
    hessian_rows: Vec<i32>,
    hessian_cols: Vec<i32>,
}

impl<const D: usize> LimitRows<D> {
    /// The rows of `limits` over `steps` intervals, where v_k starts at `velocity(k)` and u_k at
    /// `control(k)` in z, after the cost's Hessian pattern `cost` (lower-triangle (row, column)).
    pub(crate) fn new(
        limits: &Limits<D>,
        steps: usize,
        velocity: impl Fn(usize) -> usize,
        control: impl Fn(usize) -> usize,
        cost: impl Iterator<Item = (i32, i32)>,
    ) -> LimitRows<D> {
        let (mut hessian_rows, mut hessian_cols): (Vec<i32>, Vec<i32>) = cost.unzip();
        let cost_nonzeros = hessian_rows.len();
        let mut slot_of: std::collections::HashMap<(i32, i32), usize> =
            hessian_rows.iter().zip(&hessian_cols).enumerate().map(|(e, (&r, &c))| ((r, c), e)).collect();
        let mut norm_rows = |bound: f64, first: Vec<usize>| {
            let slots = first
                .iter()
                .map(|&i| {
                    std::array::from_fn(|c| {
                        let at = i32::try_from(i + c).expect("an index Ipopt's int can hold (the config bounds N)");
                        *slot_of.entry((at, at)).or_insert_with(|| {
                            hessian_rows.push(at);
                            hessian_cols.push(at);
                            hessian_rows.len() - 1
                        })
                    })
                })
                .collect();
            NormRows { scale: 1.0 / (bound * bound), first, slots }
        };
        let mut norms = Vec::new();
        if let Some(s) = limits.max_speed {
            norms.push(norm_rows(s, (1..=steps).map(velocity).collect()));
        }
        if let Some(a) = limits.max_accel_norm {
            norms.push(norm_rows(a, (0..steps).map(control).collect()));
        }
        LimitRows { norms, cost_nonzeros, hessian_rows, hessian_cols }
    }

    /// Number of nonlinear rows.
    pub(crate) fn rows(&self) -> usize {
        self.norms.iter().map(|r| r.first.len()).sum()
    }

    /// Number of their Jacobian entries (D per row).
    pub(crate) fn jacobian_nonzeros(&self) -> usize {
        D * self.rows()
    }

    /// The Hessian of the Lagrangian's pattern: the cost's, then the limits' extra diagonals.
    pub(crate) fn hessian_pattern(&self) -> (&[i32], &[i32]) {
        (&self.hessian_rows, &self.hessian_cols)
    }

    /// Each row's bounds, (−∞, 1].
    pub(crate) fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(-INFINITE_BOUND);
        upper.fill(1.0);
    }

    /// The rows' values at z into `g` (one per row).
    pub(crate) fn values(&self, z: &[f64], g: &mut [f64]) {
        let mut row = 0;
        for rows in &self.norms {
            for &i in &rows.first {
                g[row] = rows.scale * z[i..i + D].iter().map(|w| w * w).sum::<f64>();
                row += 1;
            }
        }
    }

    /// The rows' Jacobian pattern into `rows`/`cols` (D entries per row), the first row numbered
    /// `first_row` in the NLP.
    pub(crate) fn jacobian_structure(&self, first_row: usize, rows: &mut [i32], cols: &mut [i32]) {
        let index = |i: usize| i32::try_from(i).expect("an index Ipopt's int can hold (the config bounds N)");
        let (mut e, mut row) = (0, first_row);
        for norm in &self.norms {
            for &i in &norm.first {
                for c in 0..D {
                    rows[e] = index(row);
                    cols[e] = index(i + c);
                    e += 1;
                }
                row += 1;
            }
        }
    }

    /// The rows' Jacobian values at z, in [`Self::jacobian_structure`]'s order.
    pub(crate) fn jacobian_values(&self, z: &[f64], values: &mut [f64]) {
        let mut e = 0;
        for norm in &self.norms {
            for &i in &norm.first {
                for c in 0..D {
                    values[e] = 2.0 * norm.scale * z[i + c];
                    e += 1;
                }
            }
        }
    }

    /// Adds the rows' curvature, weighted by their multipliers `lambda` (one per row), to the
    /// Hessian `values` whose first `cost_nonzeros` entries the cost has written (the entries
    /// only the limits have are set here).
    pub(crate) fn add_curvature(&self, lambda: &[f64], values: &mut [f64]) {
        values[self.cost_nonzeros..].fill(0.0);
        let mut row = 0;
        for norm in &self.norms {
            for slots in &norm.slots {
                let curvature = 2.0 * norm.scale * lambda[row];
                for &slot in slots {
                    values[slot] += curvature;
                }
                row += 1;
            }
        }
    }
}

/// The `limits.max_velocity` box as variable bounds on the velocities v_1..v_N (starting at
/// `velocity(k)` in z); x_0 is fixed by the initial condition (and its velocity checked against
/// the limit by the config).
pub(crate) fn velocity_bounds<const D: usize>(
    limits: &Limits<D>,
    steps: usize,
    velocity: impl Fn(usize) -> usize,
    lower: &mut [f64],
    upper: &mut [f64],
) {
    if let Some(bound) = limits.max_velocity {
        for k in 1..=steps {
            let i = velocity(k);
            for c in 0..D {
                lower[i + c] = -bound[c];
                upper[i + c] = bound[c];
            }
        }
    }
}
