//! The hard limits of `model::limits` as parts of a multiple-shooting NLP, in any dimension `D`
//! (`nlp::MultipleShooting<D>` uses these in either dimension):
//! the `limits.max_velocity` box as variable bounds on the velocities of x_1..x_N, and the two
//! norm limits as nonlinear rows after the dynamics rows, in this order:
//! - `limits.max_speed` = s: one row per knot k = 1..N, c_k = |v_k|²/s² ≤ 1, then (jerk and snap
//!   input) one per interior control point of each step's velocity (below);
//! - `limits.max_accel_norm` = a: one row per control k = 0..N−1, c_k = |u_k|²/a² ≤ 1 (with jerk
//!   or snap input per knot k = 1..N on the state's a_k), then (snap input) one per interior
//!   control point of each step's acceleration.
//!
//! Dividing by the limit's square makes each row dimensionless (its multiplier, the violation
//! Ipopt measures and its bound relaxation are all relative to the limit). A knot row's Jacobian
//! is 2v_k/s² (or 2u_k/a²: D entries, after the dynamics' constant entries, which stay exactly as
//! without limits), its Hessian 2/s² (2/a²) on the diagonal of v_k (u_k), times the row's
//! multiplier λ in the Hessian of the Lagrangian. Diagonal entries the cost's pattern already has
//! are shared; the others (v_1..v_{N−1} with one penalty sample per interval) follow the cost's
//! entries, so a problem without these limits keeps exactly the cost's pattern.
//!
//! # Between the knots (jerk and snap input)
//!
//! With the double integrator the velocity is affine and the acceleration constant on each step,
//! so a norm is largest at a knot and the knot rows are exact. With a chain of order 3 or 4 link r
//! (1 the velocity, 2 the acceleration) is on step k a polynomial of degree n = order − r, whose
//! Bézier control points over [0, dt] are
//!
//!   b_i = Σ_{m ≤ i} [C(i, m)/C(n, m)] · dt^m/m! · x_{k,r+m},  i = 0..n
//!
//! (`bezier_rows::control_point_weights`), b_0 the knot value x_{k,r} and b_n the next knot's. The
//! polynomial is a convex combination of its control points at every τ and the ball |w| ≤ s is
//! convex, so the continuous link stays inside when its control points do: the knot rows and one
//! row per interior point b_1..b_{n−1} of every step, |b_i|²/s² ≤ 1, quadratic in z. Its Jacobian
//! is 2 b_i w_m/s² on each x_{k,r+m} (D entries per term), its Hessian 2 w_m w_l/s² between the
//! components c of x_{k,r+m} and x_{k,r+l} (the off-diagonal pairs are entries only these rows
//! add). Rows per step: 1 for `max_speed` with jerk, 2 with snap, 1 for `max_accel_norm` with
//! snap. The bound is **conservative**, sufficient, not necessary: a curve can stay inside while a
//! control point lies outside (the gap shrinks as dt²; docs/config.md gives a measurement).
//! `max_accel_norm` with jerk input has a linear acceleration: its knot rows are exact.
//!
//! # Under free time
//!
//! With `horizon.free_time` step k lasts its segment's variable length h (`Layout::lengths`) and
//! an interior point's weights are w_m(h) (`bezier_rows::weights_and_derivatives`, with w_m' and
//! w_m''). A row c = |b|²/s², b = Σ_m w_m(h) y_m, then has the extra Jacobian entry ∂c/∂h =
//! 2 b·b'/s² with b' = Σ_m w_m' y_m (one per interior row, after every other entry), its
//! (y_m, y_l) curvature 2 w_m(h) w_l(h)/s² read at the iterate's h, and the curvature (h, y_m) =
//! 2 (w_m' b + w_m b')/s² per component and (h, h) = 2 (b'·b' + b·b'')/s² with b'' = Σ_m w_m'' y_m,
//! each times the row's multiplier, handed to the time's Hessian pattern (`time_rows`, which
//! holds every (h, x_k) entry) by [`LimitRows::add_time_curvature`]. The knot rows do not
//! depend on h. On the fixed grid nothing of this exists: the rows are as above, bit for bit.

use crate::model::kinematics::MAX_ORDER;
use crate::model::limits::Limits;
use crate::transcription::INFINITE_BOUND;
use crate::transcription::bezier_rows::{control_point_weights, weights_and_derivatives};

/// One row, |Σ_m w_m z[first_m..first_m + D]|²/bound² ≤ 1: the vector as a weighted sum of
/// D-vectors of z (one term at weight 1 for a knot row, i + 1 for a control point b_i).
struct NormRow<const D: usize> {
    /// (index in z of the term's first component, weight), in increasing index.
    terms: Vec<(usize, f64)>,
    /// Hessian (slot, w_m·w_l) per component c and pair of terms l ≥ m, in that order.
    slots: Vec<(usize, f64)>,
    /// Under free time an interior point's (n, i, index of its step's h in z): its weights are
    /// then read at the iterate's h, and `pairs` holds each slot's (m, l).
    timed: Option<Timed>,
    pairs: Vec<(usize, usize)>,
}

/// An interior point's (n, i, index in z of its step's h) under free time.
type Timed = (usize, usize, usize);

impl<const D: usize> NormRow<D> {
    /// Under free time, the weights w, w', w'' of an interior row at the iterate's h.
    fn timed_weights(&self, z: &[f64]) -> Option<[[f64; MAX_ORDER + 1]; 3]> {
        self.timed.map(|(n, i, length)| weights_and_derivatives(n, i, z[length]))
    }

    /// Σ_m w[m] z[first_m..] for weights `w` by term.
    fn combination(&self, w: &[f64], z: &[f64]) -> [f64; D] {
        std::array::from_fn(|c| self.terms.iter().zip(w).map(|(&(i, _), w)| w * z[i + c]).sum())
    }
}

/// Rows of one norm limit.
struct NormRows<const D: usize> {
    /// 1 / bound².
    scale: f64,
    rows: Vec<NormRow<D>>,
}

impl<const D: usize> NormRows<D> {
    /// The row's vector Σ_m w_m z[first_m..] (under free time at the iterate's h).
    fn vector(row: &NormRow<D>, z: &[f64]) -> [f64; D] {
        if let Some([w, _, _]) = row.timed_weights(z) {
            return row.combination(&w, z);
        }
        // From the first term's product (not 0 + it): a knot row's vector is z's, bit for bit.
        std::array::from_fn(|c| {
            let (first, rest) = row.terms.split_first().expect("a row has a term");
            rest.iter().fold(first.1 * z[first.0 + c], |b, &(i, w)| b + w * z[i + c])
        })
    }
}

/// Where the norm limits sit in z, for a chain of `order` links over `steps` steps of `dt`.
pub(crate) struct Layout<V, C, L> {
    pub(crate) order: usize,
    pub(crate) steps: usize,
    pub(crate) dt: f64,
    /// Index of v_k in z.
    pub(crate) velocity: V,
    /// Index of the vector `limits.max_accel_norm` bounds in row k = 0..N−1: u_k for the double
    /// integrator, the state's a_{k+1} otherwise.
    pub(crate) accel: C,
    /// Index of link r of x_k in z: `link(k, r)`.
    pub(crate) link: L,
    /// Under free time, the index in z of each step's length h (`dt` is then unused by the
    /// rows); None on the fixed grid.
    pub(crate) lengths: Option<Vec<usize>>,
}

/// The nonlinear limit rows of a problem and the Hessian pattern they need: the cost's pattern
/// followed by the entries only the limits add.
pub(crate) struct LimitRows<const D: usize> {
    /// `limits.max_speed` then `limits.max_accel_norm`, when configured.
    norms: Vec<NormRows<D>>,
    /// Entries of the cost's own pattern (the first `cost_nonzeros` of `hessian_rows`).
    cost_nonzeros: usize,
    /// Rows whose weights follow h (free time's interior points): one h-column entry each.
    timed_rows: usize,
    hessian_rows: Vec<i32>,
    hessian_cols: Vec<i32>,
}

impl<const D: usize> LimitRows<D> {
    /// The rows of `limits` laid out by `layout`, after the cost's Hessian pattern `cost`
    /// (lower-triangle (row, column)).
    pub(crate) fn new<V, C, L>(
        limits: &Limits<D>,
        layout: Layout<V, C, L>,
        cost: impl Iterator<Item = (i32, i32)>,
    ) -> LimitRows<D>
    where
        V: Fn(usize) -> usize,
        C: Fn(usize) -> usize,
        L: Fn(usize, usize) -> usize,
    {
        let (mut hessian_rows, mut hessian_cols): (Vec<i32>, Vec<i32>) = cost.unzip();
        let cost_nonzeros = hessian_rows.len();
        let mut slot_of: std::collections::HashMap<(i32, i32), usize> =
            hessian_rows.iter().zip(&hessian_cols).enumerate().map(|(e, (&r, &c))| ((r, c), e)).collect();
        let mut row = |(terms, timed): (Vec<(usize, f64)>, Option<Timed>)| {
            let index = |i: usize| i32::try_from(i).expect("an index Ipopt's int can hold (the config bounds N)");
            let (mut slots, mut pairs) = (Vec::new(), Vec::new());
            for c in 0..D {
                for (l, &(il, wl)) in terms.iter().enumerate() {
                    for (m, &(im, wm)) in terms[..=l].iter().enumerate() {
                        // Lower triangle: the later link's component is the row.
                        let at = (index(il + c), index(im + c));
                        let slot = *slot_of.entry(at).or_insert_with(|| {
                            hessian_rows.push(at.0);
                            hessian_cols.push(at.1);
                            hessian_rows.len() - 1
                        });
                        slots.push((slot, wm * wl));
                        if timed.is_some() {
                            pairs.push((m, l));
                        }
                    }
                }
            }
            NormRow { terms, slots, timed, pairs }
        };
        // Link r's interior control points b_1..b_{n−1} over every step (none below degree 2).
        // Under free time the weights stored are the first guess's (unused: read at h).
        let interior = |r: usize| {
            let n = layout.order.saturating_sub(r);
            let mut rows = Vec::new();
            for k in 0..layout.steps {
                let timed = |i: usize| layout.lengths.as_ref().map(|lengths| (n, i, lengths[k]));
                for i in 1..n.max(1) {
                    let weights = control_point_weights(n, i, layout.dt);
                    let terms = weights.iter().enumerate().map(|(m, &w)| ((layout.link)(k, r + m), w)).collect();
                    rows.push((terms, timed(i)));
                }
            }
            rows
        };
        let chain = layout.order > 2;
        let mut norms = Vec::new();
        if let Some(s) = limits.max_speed {
            let mut terms: Vec<(Vec<(usize, f64)>, _)> =
                (1..=layout.steps).map(|k| (vec![((layout.velocity)(k), 1.0)], None)).collect();
            if chain {
                terms.extend(interior(1));
            }
            norms.push(NormRows { scale: 1.0 / (s * s), rows: terms.into_iter().map(&mut row).collect() });
        }
        if let Some(a) = limits.max_accel_norm {
            let mut terms: Vec<(Vec<(usize, f64)>, _)> =
                (0..layout.steps).map(|k| (vec![((layout.accel)(k), 1.0)], None)).collect();
            if chain {
                terms.extend(interior(2));
            }
            norms.push(NormRows { scale: 1.0 / (a * a), rows: terms.into_iter().map(&mut row).collect() });
        }
        let timed_rows = norms.iter().flat_map(|n| &n.rows).filter(|r| r.timed.is_some()).count();
        LimitRows { norms, cost_nonzeros, timed_rows, hessian_rows, hessian_cols }
    }

    /// Number of nonlinear rows.
    pub(crate) fn rows(&self) -> usize {
        self.norms.iter().map(|r| r.rows.len()).sum()
    }

    /// Number of their Jacobian entries (D per row and term, then under free time one h-column
    /// entry per interior row).
    pub(crate) fn jacobian_nonzeros(&self) -> usize {
        D * self.norms.iter().flat_map(|n| &n.rows).map(|r| r.terms.len()).sum::<usize>() + self.timed_rows
    }

    /// The Hessian of the Lagrangian's pattern: the cost's, then the limits' extra entries.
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
        let mut at = 0;
        for norm in &self.norms {
            for row in &norm.rows {
                g[at] = norm.scale * NormRows::vector(row, z).iter().map(|w| w * w).sum::<f64>();
                at += 1;
            }
        }
    }

    /// The rows' Jacobian pattern into `rows`/`cols` (per row, per term, D entries), the first
    /// row numbered `first_row` in the NLP.
    pub(crate) fn jacobian_structure(&self, first_row: usize, rows: &mut [i32], cols: &mut [i32]) {
        let index = |i: usize| i32::try_from(i).expect("an index Ipopt's int can hold (the config bounds N)");
        let (mut e, mut at) = (0, first_row);
        for norm in &self.norms {
            for row in &norm.rows {
                for &(i, _) in &row.terms {
                    for c in 0..D {
                        rows[e] = index(at);
                        cols[e] = index(i + c);
                        e += 1;
                    }
                }
                at += 1;
            }
        }
        let mut at = first_row;
        for norm in &self.norms {
            for row in &norm.rows {
                if let Some((_, _, length)) = row.timed {
                    rows[e] = index(at);
                    cols[e] = index(length);
                    e += 1;
                }
                at += 1;
            }
        }
    }

    /// The rows' Jacobian values at z, in [`Self::jacobian_structure`]'s order: 2 b_c w_m/bound²
    /// (under free time w_m at the iterate's h), then 2 b·b'/bound² in the h-columns.
    pub(crate) fn jacobian_values(&self, z: &[f64], values: &mut [f64]) {
        let mut e = 0;
        for norm in &self.norms {
            for row in &norm.rows {
                let b = NormRows::vector(row, z);
                let timed = row.timed_weights(z);
                for (m, &(_, w)) in row.terms.iter().enumerate() {
                    let w = timed.map_or(w, |[w, _, _]| w[m]);
                    for bc in b {
                        values[e] = 2.0 * norm.scale * bc * w;
                        e += 1;
                    }
                }
            }
        }
        for norm in &self.norms {
            for row in &norm.rows {
                if let Some([w, w1, _]) = row.timed_weights(z) {
                    let (b, b1) = (row.combination(&w, z), row.combination(&w1, z));
                    values[e] = 2.0 * norm.scale * dot(&b, &b1);
                    e += 1;
                }
            }
        }
    }

    /// Adds the rows' curvature, weighted by their multipliers `lambda` (one per row), to the
    /// Hessian `values` whose first `cost_nonzeros` entries the cost has written (the entries
    /// only the limits have are set here).
    /// Under free time an interior row's w_m·w_l are read at the iterate `z`'s h.
    pub(crate) fn add_curvature(&self, z: &[f64], lambda: &[f64], values: &mut [f64]) {
        values[self.cost_nonzeros..].fill(0.0);
        let mut at = 0;
        for norm in &self.norms {
            for row in &norm.rows {
                let curvature = 2.0 * norm.scale * lambda[at];
                match row.timed_weights(z) {
                    None => {
                        for &(slot, w) in &row.slots {
                            values[slot] += curvature * w;
                        }
                    }
                    Some([w, _, _]) => {
                        for (&(slot, _), &(m, l)) in row.slots.iter().zip(&row.pairs) {
                            values[slot] += curvature * w[m] * w[l];
                        }
                    }
                }
                at += 1;
            }
        }
    }

    /// Under free time, the interior rows' curvature in their step's h, weighted by their
    /// multipliers `lambda`: (h, y_m) = 2λ(w_m' b + w_m b')/bound² per component and (h, h) =
    /// 2λ(b'·b' + b·b'')/bound², each handed to `add` (row, column in z); nothing on the grid.
    pub(crate) fn add_time_curvature(&self, z: &[f64], lambda: &[f64], add: &mut dyn FnMut(usize, usize, f64)) {
        let mut at = 0;
        for norm in &self.norms {
            for row in &norm.rows {
                let l = lambda[at];
                at += 1;
                let (Some((_, _, length)), Some([w, w1, w2])) = (row.timed, row.timed_weights(z)) else { continue };
                if l == 0.0 {
                    continue;
                }
                let (b, b1, b2) = (row.combination(&w, z), row.combination(&w1, z), row.combination(&w2, z));
                let curvature = 2.0 * norm.scale * l;
                for (m, &(i, _)) in row.terms.iter().enumerate() {
                    for c in 0..D {
                        add(length, i + c, curvature * (w1[m] * b[c] + w[m] * b1[c]));
                    }
                }
                add(length, length, curvature * (dot(&b1, &b1) + dot(&b, &b2)));
            }
        }
    }
}

fn dot<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A snap chain in space (links p, v, a, j per knot, then the input) over 3 steps of 0.4 s:
    /// z's index of link r of x_k, with 15 entries per stage.
    const ORDER: usize = 4;
    const STAGE: usize = 3 * ORDER + 3;
    const DT: f64 = 0.4;

    fn link(k: usize, r: usize) -> usize {
        k * STAGE + 3 * r
    }

    fn rows(cost: Vec<(i32, i32)>) -> LimitRows<3> {
        timed_rows(cost, None)
    }

    /// Under free time: steps 0, 1 on segment 0 and step 2 on segment 1, the lengths after the
    /// trajectory (z's last two entries, `point()` with two more).
    fn timed_rows(cost: Vec<(i32, i32)>, lengths: Option<Vec<usize>>) -> LimitRows<3> {
        let limits = Limits { max_velocity: None, max_speed: Some(1.3), max_accel_norm: Some(0.7), max_jerk: None };
        let layout = Layout {
            order: ORDER,
            steps: 3,
            dt: DT,
            velocity: |k| link(k, 1),
            accel: |k| link(k + 1, 2),
            link,
            lengths,
        };
        LimitRows::new(&limits, layout, cost.into_iter())
    }

    fn point() -> Vec<f64> {
        (0..3 * STAGE + 3 * ORDER).map(|i| (0.7 * i as f64).sin() * (1.0 + 0.1 * i as f64)).collect()
    }

    /// The free-time layout of `timed_rows` and its point: lengths 0.35 and 0.52 s at the end.
    fn timed_point() -> (Vec<usize>, Vec<f64>) {
        let mut z = point();
        let h = z.len();
        z.extend([0.35, 0.52]);
        (vec![h, h, h + 1], z)
    }

    /// Under free time the rows are the same squared norms with each step's own h for dt.
    #[test]
    fn under_free_time_the_control_points_use_each_steps_length() {
        let (lengths, z) = timed_point();
        let nlp = timed_rows(Vec::new(), Some(lengths));
        let at = |k: usize, r: usize| -> [f64; 3] { std::array::from_fn(|c| z[link(k, r) + c]) };
        let squared = |w: [f64; 3], bound: f64| w.iter().map(|x| x * x).sum::<f64>() / (bound * bound);
        let mut g = vec![f64::NAN; nlp.rows()];
        nlp.values(&z, &mut g);
        for k in 0..3 {
            let h = if k < 2 { 0.35 } else { 0.52 };
            let (v, a, j) = (at(k, 1), at(k, 2), at(k, 3));
            let b2 = squared(std::array::from_fn(|c| v[c] + 2.0 * a[c] * h / 3.0 + j[c] * h * h / 6.0), 1.3);
            let row = 3 + 2 * k + 1;
            assert!((g[row] - b2).abs() <= 1e-13 * b2.max(1.0), "step {k}: {} vs {b2}", g[row]);
            let accel = squared(std::array::from_fn(|c| a[c] + j[c] * h / 2.0), 0.7);
            assert!((g[9 + 3 + k] - accel).abs() <= 1e-13 * accel.max(1.0), "step {k}");
        }
    }

    /// The rows written out: per knot |v_k|²/s², per step the cubic velocity's b_1 = v + a·dt/3
    /// and b_2 = v + 2a·dt/3 + j·dt²/6, then per knot |a_k|²/a², per step the quadratic
    /// acceleration's b_1 = a + j·dt/2.
    #[test]
    fn the_rows_are_the_squared_norms_of_the_knots_and_control_points() {
        let nlp = rows(Vec::new());
        let z = point();
        let at = |k: usize, r: usize| -> [f64; 3] { std::array::from_fn(|c| z[link(k, r) + c]) };
        let squared = |w: [f64; 3], bound: f64| w.iter().map(|x| x * x).sum::<f64>() / (bound * bound);
        let mut want = Vec::new();
        want.extend((1..=3).map(|k| squared(at(k, 1), 1.3)));
        for k in 0..3 {
            let (v, a, j) = (at(k, 1), at(k, 2), at(k, 3));
            want.push(squared(std::array::from_fn(|c| v[c] + a[c] * DT / 3.0), 1.3));
            want.push(squared(std::array::from_fn(|c| v[c] + 2.0 * a[c] * DT / 3.0 + j[c] * DT * DT / 6.0), 1.3));
        }
        want.extend((1..=3).map(|k| squared(at(k, 2), 0.7)));
        for k in 0..3 {
            let (a, j) = (at(k, 2), at(k, 3));
            want.push(squared(std::array::from_fn(|c| a[c] + j[c] * DT / 2.0), 0.7));
        }
        assert_eq!(nlp.rows(), want.len());
        let mut g = vec![f64::NAN; nlp.rows()];
        nlp.values(&z, &mut g);
        for (i, (g, w)) in g.iter().zip(&want).enumerate() {
            assert!((g - w).abs() <= 1e-13 * w.max(1.0), "row {i}: {g} vs {w}");
        }
    }

    /// Jacobian and curvature against central differences of the values and of the Jacobian, as
    /// dense matrices from the sparse entries (each (row, column) once, the Hessian in the lower
    /// triangle), with one cost entry already in the pattern that a row shares.
    #[test]
    fn the_jacobian_and_hessian_match_finite_differences() {
        let shared = i32::try_from(link(1, 1)).unwrap();
        derivatives_match_finite_differences(rows(vec![(shared, shared), (5, 0)]), point(), shared);
        // Under free time, with the h columns and the (h, ·) curvature of `add_time_curvature`.
        let (lengths, z) = timed_point();
        derivatives_match_finite_differences(timed_rows(vec![(shared, shared), (5, 0)], Some(lengths)), z, shared);
    }

    fn derivatives_match_finite_differences(nlp: LimitRows<3>, z: Vec<f64>, shared: i32) {
        let (m, n) = (nlp.rows(), z.len());
        let jacobian = |z: &[f64]| {
            let nnz = nlp.jacobian_nonzeros();
            let (mut r, mut c, mut v) = (vec![0; nnz], vec![0; nnz], vec![0.0; nnz]);
            nlp.jacobian_structure(0, &mut r, &mut c);
            nlp.jacobian_values(z, &mut v);
            let mut dense = vec![vec![0.0; n]; m];
            let mut seen = std::collections::HashSet::new();
            for e in 0..nnz {
                assert!(seen.insert((r[e], c[e])), "entry ({}, {}) twice", r[e], c[e]);
                dense[r[e] as usize][c[e] as usize] = v[e];
            }
            dense
        };
        let h = 1e-6;
        let j0 = jacobian(&z);
        for col in 0..n {
            let (mut zp, mut zm) = (z.clone(), z.clone());
            zp[col] += h;
            zm[col] -= h;
            let (mut gp, mut gm) = (vec![0.0; m], vec![0.0; m]);
            nlp.values(&zp, &mut gp);
            nlp.values(&zm, &mut gm);
            for row in 0..m {
                let fd = (gp[row] - gm[row]) / (2.0 * h);
                assert!(
                    (fd - j0[row][col]).abs() <= 1e-7 * (1.0 + fd.abs()),
                    "J({row}, {col}): {} vs {fd}",
                    j0[row][col]
                );
            }
        }
        // Σ λ_i ∇²g_i against the differences of Σ λ_i ∇g_i.
        let lambda: Vec<f64> = (0..m).map(|i| (1.3 * i as f64).cos() * 2.0).collect();
        let (rows, cols) = nlp.hessian_pattern();
        assert_eq!((rows[..2].to_vec(), cols[..2].to_vec()), (vec![shared, 5], vec![shared, 0]), "the cost's first");
        let mut values = vec![0.0; rows.len()];
        values[0] = 10.0; // the cost's own value of the shared entry
        nlp.add_curvature(&z, &lambda, &mut values);
        values[0] -= 10.0;
        let mut hessian = vec![vec![0.0; n]; n];
        let mut seen = std::collections::HashSet::new();
        for e in 0..rows.len() {
            let (r, c) = (rows[e] as usize, cols[e] as usize);
            assert!(r >= c && seen.insert((r, c)), "({r}, {c}): lower triangle, once");
            hessian[r][c] = values[e];
            hessian[c][r] = values[e];
        }
        // The (h, ·) entries, each (row, column) pair once (they land in the time's pattern).
        nlp.add_time_curvature(&z, &lambda, &mut |r, c, v| {
            let (r, c) = (r.max(c), r.min(c));
            assert!(!seen.contains(&(r, c)), "({r}, {c}) is not the limits' own");
            hessian[r][c] += v;
            if r != c {
                hessian[c][r] += v;
            }
        });
        let gradient = |z: &[f64]| -> Vec<f64> {
            let j = jacobian(z);
            (0..n).map(|col| (0..m).map(|row| lambda[row] * j[row][col]).sum()).collect()
        };
        for col in 0..n {
            let (mut zp, mut zm) = (z.clone(), z.clone());
            zp[col] += h;
            zm[col] -= h;
            let (gp, gm) = (gradient(&zp), gradient(&zm));
            for row in 0..n {
                let fd = (gp[row] - gm[row]) / (2.0 * h);
                assert!(
                    (fd - hessian[row][col]).abs() <= 1e-6 * (1.0 + fd.abs()),
                    "H({row}, {col}): {} vs {fd}",
                    hessian[row][col]
                );
            }
        }
    }

    /// The double integrator's rows are the knot rows only, one term each (no Bézier rows, no
    /// off-diagonal curvature): the pattern adds only diagonals.
    #[test]
    fn the_double_integrator_has_knot_rows_only() {
        let limits = Limits { max_velocity: None, max_speed: Some(2.0), max_accel_norm: Some(1.0), max_jerk: None };
        let layout = Layout {
            order: 2,
            steps: 4,
            dt: 0.5,
            velocity: |k| 6 * k + 2,
            accel: |k| 6 * k + 4,
            link: |k, r| 6 * k + 2 * r,
            lengths: None,
        };
        let nlp = LimitRows::<2>::new(&limits, layout, std::iter::empty());
        assert_eq!((nlp.rows(), nlp.jacobian_nonzeros()), (8, 16));
        let (rows, cols) = nlp.hessian_pattern();
        assert!(rows.iter().zip(cols).all(|(r, c)| r == c) && rows.len() == 16);
    }
}
