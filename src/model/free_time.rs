//! Free time (`horizon.free_time`): the interval length as a variable h_s of each segment
//! between consecutive waypoints (one segment without waypoints), `weights.time`'s w_T·T, the
//! bounds on the total T = Σ_s n_s·h_s, and the cost J(z, h) with its exact first and second
//! derivatives in the trajectory z and the lengths h.
//!
//! J(z, h) is the cost of `model::cost` with each interval k at its own length h_k (the h of
//! its segment): w_u(h_k)|u_k|², w_s(h_k)|u_k − u_{k−1}|² (the pair's later interval), the
//! terminal term, the knot penalty of p_{k+1} at w_o(h_k)/S and the in-between samples at
//! τ_j = j·h_k/S, plus w_T·Σ_k h_k. The per-second factors are `Weights::on_grid(h)` and the
//! in-between positions are the Taylor chain Σ_m τ^m/m!·y_m over the links y_m of the state and
//! the input (m = 0..=order, the problem's runtime `Problem::order`: 2, 3 or 4), so their
//! derivatives in h are the same chain one and two orders down: nothing here is written for the
//! double integrator only (the tables are [`MAX_ORDER`] + 1 long, the loops run to the order).
//! At h_k = dt for every k, J(z, h) is the fixed-grid cost (up to the order of the sums).

#![allow(clippy::needless_range_loop)] // index loops over k, axes and links on purpose, as in `cost`

use crate::model::cost::{CostTerms, NearBoxes, PenaltyProbe};
use crate::model::kinematics::{MAX_ORDER, Point, link, stage_dim, state_dim, taylor};
use crate::model::problem::{CostScale, Problem};
use crate::model::trajectory::{Stages, Trajectory, control_index, state_index};

pub use crate::model::problem::FreeTime;

/// One segment of a free-time plan: knots `first..=last` (between two consecutive waypoints, or
/// the start, or the goal), all its `last − first` intervals of one length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimeSegment {
    pub first: usize,
    pub last: usize,
}

impl TimeSegment {
    /// Its number of intervals.
    pub fn steps(&self) -> usize {
        self.last - self.first
    }
}

impl<const D: usize> Problem<D> {
    /// The segments of the horizon between the start, the waypoints' knots and the goal, in order.
    pub fn time_segments(&self) -> Vec<TimeSegment> {
        let mut knots = vec![0];
        knots.extend(self.waypoints.iter().map(|w| w.step));
        knots.push(self.steps);
        knots.windows(2).map(|w| TimeSegment { first: w[0], last: w[1] }).collect()
    }

    /// The segment of each interval k = 0..N−1.
    pub fn segment_of_interval(&self) -> Vec<usize> {
        let mut of = Vec::with_capacity(self.steps);
        for (s, seg) in self.time_segments().iter().enumerate() {
            of.extend(std::iter::repeat_n(s, seg.steps()));
        }
        of
    }
}

/// The length of every interval from the segments' lengths `h`.
pub fn interval_lengths(segments: &[TimeSegment], h: &[f64]) -> Vec<f64> {
    segments.iter().zip(h).flat_map(|(s, &h)| std::iter::repeat_n(h, s.steps())).collect()
}

/// f(h), f'(h), f''(h) of one per-interval weight.
#[derive(Debug, Clone, Copy)]
struct Factor {
    v: f64,
    d1: f64,
    d2: f64,
}

/// The control, smoothness and obstacle weights at interval length h and their derivatives in h
/// (constants with `per-step`; w_u·h, w_s/h and w_o·h with `per-second`, as `Weights::on_grid`).
fn factors<const D: usize>(problem: &Problem<D>, h: f64) -> [Factor; 3] {
    let w = &problem.weights;
    match w.scale {
        CostScale::PerStep => [w.control, w.smoothness, w.obstacle].map(|v| Factor { v, d1: 0.0, d2: 0.0 }),
        CostScale::PerSecond => {
            let g = w.on_grid(h);
            [
                Factor { v: g.control, d1: w.control, d2: 0.0 },
                Factor { v: g.smoothness, d1: -w.smoothness / (h * h), d2: 2.0 * w.smoothness / (h * h * h) },
                Factor { v: g.obstacle, d1: w.obstacle, d2: 0.0 },
            ]
        }
    }
}

/// c, dc/dh and d²c/dh² of the in-between sample j of S at τ = j·h/S: c_m = τ^m/m!,
/// dc_m/dh = (j/S)·c_{m−1}, d²c_m/dh² = (j/S)²·c_{m−2}.
/// (m = 0..=MAX_ORDER; a chain of `order` links reads m ≤ order.)
fn sample_chain(h: f64, j: usize, samples: usize) -> [[f64; MAX_ORDER + 1]; 3] {
    let r = j as f64 / samples as f64;
    let c = taylor(r * h);
    let d1 = std::array::from_fn(|m| if m >= 1 { r * c[m - 1] } else { 0.0 });
    let d2 = std::array::from_fn(|m| if m >= 2 { r * r * c[m - 2] } else { 0.0 });
    [c, d1, d2]
}

/// Σ_m c_m·y_m (m = 0..=order) per axis over interval k's links and input (stage-major,
/// contiguous) in a stage vector of `order` links.
fn chain_position<const D: usize>(z: &[f64], order: usize, k: usize, c: &[f64; MAX_ORDER + 1]) -> Point<D> {
    let base = state_index::<D>(order, k);
    std::array::from_fn(|i| (0..=order).map(|m| c[m] * z[base + m * D + i]).sum())
}

/// What the free-time cost reads besides the problem: the trajectory, each interval's segment,
/// the segments' lengths and where the first of them sits in the variable vector.
#[derive(Clone, Copy)]
pub struct TimedPoint<'a, const D: usize> {
    pub z: Stages<'a, D>,
    /// The flat trajectory part of the iterate.
    pub flat: &'a [f64],
    pub segment_of: &'a [usize],
    pub h: &'a [f64],
    /// Index of h_0 in the variable vector (the lengths follow the trajectory).
    pub h_index: usize,
}

/// The cost terms of J(z, h); `time` is w_T·Σ_k h_k.
pub fn timed_cost_terms<const D: usize>(
    problem: &Problem<D>,
    near: Option<&NearBoxes<D>>,
    at: TimedPoint<'_, D>,
) -> CostTerms {
    let ft = problem.free_time.expect("a free-time problem");
    let (z, n, s, order) = (at.z, at.z.steps(), problem.samples_per_step, at.z.order());
    let mut probe = PenaltyProbe::new(near);
    let mut t = CostTerms::default();
    for k in 0..n {
        let h = at.h[at.segment_of[k]];
        let [fu, fs, fo] = factors(problem, h);
        let u = z.control(k);
        t.control += fu.v * u.iter().map(|c| c * c).sum::<f64>();
        if k > 0 {
            let p = z.control(k - 1);
            t.smoothness += fs.v * (0..D).map(|c| (u[c] - p[c]) * (u[c] - p[c])).sum::<f64>();
        }
        if !problem.obstacles.is_empty() {
            let wo = fo.v / s as f64;
            t.obstacle += wo * probe.at(problem, z.position(k + 1)).value;
            for j in 1..s {
                let [c, _, _] = sample_chain(h, j, s);
                t.obstacle += wo * probe.at(problem, chain_position::<D>(at.flat, order, k, &c)).value;
            }
        }
        t.time += ft.weight * h;
    }
    let (x_n, g) = (z.state(n), problem.goal);
    let (x_n, g) = (x_n.as_flattened(), g.as_flattened());
    t.terminal = problem.weights.terminal * x_n.iter().zip(g).map(|(x, g)| (x - g) * (x - g)).sum::<f64>();
    t.control += 0.0;
    t.smoothness += 0.0;
    t.terminal += 0.0;
    t.obstacle += 0.0;
    t
}

/// ∇J(z, h) into `grad` (the trajectory's entries, then the segments' lengths; all overwritten).
pub fn timed_gradient<const D: usize>(
    problem: &Problem<D>,
    near: Option<&NearBoxes<D>>,
    at: TimedPoint<'_, D>,
    grad: &mut [f64],
) {
    let ft = problem.free_time.expect("a free-time problem");
    let (z, n, s, order) = (at.z, at.z.steps(), problem.samples_per_step, at.z.order());
    let mut probe = PenaltyProbe::new(near);
    grad.fill(0.0);
    for k in 0..n {
        let hi = at.h_index + at.segment_of[k];
        let h = at.h[at.segment_of[k]];
        let [fu, fs, fo] = factors(problem, h);
        let (u, i) = (z.control(k), control_index::<D>(order, k));
        for c in 0..D {
            grad[i + c] += 2.0 * fu.v * u[c];
            grad[hi] += fu.d1 * u[c] * u[c];
        }
        if k > 0 {
            let (p, j) = (z.control(k - 1), control_index::<D>(order, k - 1));
            for c in 0..D {
                let d = u[c] - p[c];
                grad[i + c] += 2.0 * fs.v * d;
                grad[j + c] -= 2.0 * fs.v * d;
                grad[hi] += fs.d1 * d * d;
            }
        }
        if !problem.obstacles.is_empty() {
            let (wo, wo1) = (fo.v / s as f64, fo.d1 / s as f64);
            let pen = probe.at(problem, z.position(k + 1));
            let i = state_index::<D>(order, k + 1) + link(D, 0);
            for c in 0..D {
                grad[i + c] += wo * pen.gradient[c];
            }
            grad[hi] += wo1 * pen.value;
            for j in 1..s {
                let [c, c1, _] = sample_chain(h, j, s);
                let q = chain_position::<D>(at.flat, order, k, &c);
                let qh = chain_position::<D>(at.flat, order, k, &c1);
                let pen = probe.at(problem, q);
                let base = state_index::<D>(order, k);
                for a in 0..stage_dim(order, D) {
                    grad[base + a] += wo * c[a / D] * pen.gradient[a % D];
                }
                grad[hi] += wo1 * pen.value + wo * (0..D).map(|i| pen.gradient[i] * qh[i]).sum::<f64>();
            }
        }
        grad[hi] += ft.weight;
    }
    let (x_n, g) = (z.state(n), problem.goal);
    let i = state_index::<D>(order, n);
    for (c, (x, g)) in x_n.as_flattened().iter().zip(g.as_flattened()).enumerate() {
        grad[i + c] += 2.0 * problem.weights.terminal * (x - g);
    }
}

/// `scale`·∇²J(z, h), each entry (row ≥ column) handed to `add` (which sums repeated entries).
pub fn timed_hessian<const D: usize>(
    problem: &Problem<D>,
    near: Option<&NearBoxes<D>>,
    at: TimedPoint<'_, D>,
    scale: f64,
    mut add: impl FnMut(usize, usize, f64),
) {
    let (z, n, s, order) = (at.z, at.z.steps(), problem.samples_per_step, at.z.order());
    let mut probe = PenaltyProbe::new(near);
    for k in 0..n {
        let hi = at.h_index + at.segment_of[k];
        let h = at.h[at.segment_of[k]];
        let [fu, fs, fo] = factors(problem, h);
        let (u, i) = (z.control(k), control_index::<D>(order, k));
        for c in 0..D {
            add(i + c, i + c, scale * 2.0 * fu.v);
            add(hi, i + c, scale * 2.0 * fu.d1 * u[c]);
        }
        if k > 0 {
            let (p, j) = (z.control(k - 1), control_index::<D>(order, k - 1));
            for c in 0..D {
                let d = u[c] - p[c];
                add(i + c, i + c, scale * 2.0 * fs.v);
                add(j + c, j + c, scale * 2.0 * fs.v);
                add(i + c, j + c, -scale * 2.0 * fs.v);
                add(hi, i + c, scale * 2.0 * fs.d1 * d);
                add(hi, j + c, -scale * 2.0 * fs.d1 * d);
                add(hi, hi, scale * fs.d2 * d * d);
            }
        }
        if !problem.obstacles.is_empty() {
            let (wo, wo1, wo2) = (scale * fo.v / s as f64, scale * fo.d1 / s as f64, scale * fo.d2 / s as f64);
            let pen = probe.at(problem, z.position(k + 1));
            let i = state_index::<D>(order, k + 1) + link(D, 0);
            for a in 0..D {
                for b in 0..=a {
                    add(i + a, i + b, wo * pen.hessian[a][b]);
                }
                add(hi, i + a, wo1 * pen.gradient[a]);
            }
            add(hi, hi, wo2 * pen.value);
            for j in 1..s {
                let [c, c1, c2] = sample_chain(h, j, s);
                let q = chain_position::<D>(at.flat, order, k, &c);
                let qh = chain_position::<D>(at.flat, order, k, &c1);
                let qhh = chain_position::<D>(at.flat, order, k, &c2);
                let pen = probe.at(problem, q);
                let base = state_index::<D>(order, k);
                let hq: [f64; D] = std::array::from_fn(|a| (0..D).map(|b| pen.hessian[a][b] * qh[b]).sum());
                for a in 0..stage_dim(order, D) {
                    let (m, ax) = (a / D, a % D);
                    for b in 0..=a {
                        add(base + a, base + b, wo * c[m] * c[b / D] * pen.hessian[ax][b % D]);
                    }
                    add(hi, base + a, wo1 * c[m] * pen.gradient[ax] + wo * (c[m] * hq[ax] + c1[m] * pen.gradient[ax]));
                }
                let dot = |x: &[f64; D], y: &[f64; D]| (0..D).map(|i| x[i] * y[i]).sum::<f64>();
                add(hi, hi, 2.0 * wo1 * dot(&pen.gradient, &qh) + wo * (dot(&qh, &hq) + dot(&pen.gradient, &qhh)));
            }
        }
    }
    let terminal = scale * 2.0 * problem.weights.terminal;
    let i = state_index::<D>(order, n);
    for c in 0..state_dim(order, D) {
        add(i + c, i + c, terminal);
    }
}

/// `trajectory::roll_out` with interval k of length `lengths[k]`: x_0 = `start`, x_{k+1} =
/// A(h_k)x_k + B(h_k)u_k under the controls already in the stage vector `z`.
pub fn roll_out_timed<const D: usize>(lengths: &[f64], start: &crate::model::kinematics::State<D>, z: &mut [f64]) {
    let (steps, order) = (lengths.len(), start.order());
    assert_eq!(z.len(), crate::model::trajectory::variable_count::<D>(order, steps), "stage vector length");
    let n = state_dim(order, D);
    let mut x = *start;
    z[..n].copy_from_slice(x.as_flattened());
    for (k, &h) in lengths.iter().enumerate() {
        let j = control_index::<D>(order, k);
        let u: [f64; D] = std::array::from_fn(|c| z[j + c]);
        x = crate::model::dynamics::Dynamics::<D>::new(order, h).step(&x, &u);
        z[state_index::<D>(order, k + 1)..state_index::<D>(order, k + 1) + n].copy_from_slice(x.as_flattened());
    }
}

/// J's terms of a solved trajectory: on a free-time plan at its own interval lengths (the
/// segments' lengths read off `trajectory.intervals`), else `cost::cost_terms`.
pub fn trajectory_cost_terms<const D: usize>(problem: &Problem<D>, trajectory: &Trajectory) -> CostTerms {
    let z = trajectory.stages::<D>();
    if problem.free_time.is_none() || trajectory.intervals.is_empty() {
        return crate::model::cost::cost_terms(problem, z);
    }
    let segments = problem.time_segments();
    let h: Vec<f64> = segments.iter().map(|s| trajectory.intervals[s.first]).collect();
    let segment_of = problem.segment_of_interval();
    let near = NearBoxes::when_worth(problem);
    let at = TimedPoint { z, flat: &trajectory.z, segment_of: &segment_of, h: &h, h_index: trajectory.z.len() };
    timed_cost_terms(problem, near.as_ref(), at)
}

/// The solved trajectory of a stage vector `z`: on a free-time plan the trajectory's variables
/// with the segments' lengths after them (`z` as the transcription returns it), else `z` itself.
pub fn trajectory_of<const D: usize>(problem: &Problem<D>, mut z: Vec<f64>) -> Trajectory {
    let n = crate::model::trajectory::variable_count::<D>(problem.order(), problem.steps);
    if problem.free_time.is_none() || z.len() == n {
        return Trajectory { steps: problem.steps, dt: problem.dt, z, intervals: Vec::new() };
    }
    let intervals = interval_lengths(&problem.time_segments(), &z[n..]);
    z.truncate(n);
    Trajectory { steps: problem.steps, dt: problem.dt, z, intervals }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chain_coefficients_and_their_h_derivatives_match_finite_differences() {
        let (h, e) = (0.37, 1e-6);
        for j in 1..4 {
            let [c, c1, c2] = sample_chain(h, j, 4);
            let [p, p1, _] = sample_chain(h + e, j, 4);
            let [m, m1, _] = sample_chain(h - e, j, 4);
            for k in 0..=MAX_ORDER {
                assert!((c1[k] - (p[k] - m[k]) / (2.0 * e)).abs() < 1e-8, "dc_{k}");
                assert!((c2[k] - (p1[k] - m1[k]) / (2.0 * e)).abs() < 1e-8, "d2c_{k}");
            }
            let factorial: f64 = (1..=MAX_ORDER).map(|m| m as f64).product();
            assert!((c[MAX_ORDER] - (j as f64 / 4.0 * h).powi(MAX_ORDER as i32) / factorial).abs() < 1e-15);
        }
    }
}
