//! The hard limits of `[limits]` beyond the acceleration box (per-axis velocity, speed, the
//! acceleration norm) and what a trajectory reaches against each limit on its exact continuous
//! path.
//!
//! Between knots the velocity is linear and the acceleration constant, so:
//! - a per-axis velocity |v_i(t)| is largest at a knot (a linear function's extremes are at the
//!   ends of the interval);
//! - the speed |v(t)| is convex on each interval (the norm of an affine function), so it too is
//!   largest at a knot;
//! - the acceleration, per axis or as a norm, takes the values of the controls.
//!
//! Hence the knot and control values below are the exact maxima over the continuous path, and the
//! transcription's constraints at the knots (`transcription::limit_rows`) bound the whole path.
//!
//! Everything here is generic over the dimension `D` (2 by default: the planar `Problem`; 3 for a
//! `Problem<3>`), so both dimensions share one definition of each limit, its measurement and
//! the projection of a control onto the acceleration limits.

use crate::model::kinematics::{Control, DIM};
use crate::model::trajectory::Trajectory;

/// Relative tolerance up to which a limit counts as held: reached ≤ limit·(1 + 1e-6). Ipopt
/// relaxes bounds by `bound_relax_factor` (1e-8) and ends within `tol` (1e-8 by default) of
/// feasibility, and the returned states are re-rolled from the start (`strategy::solve`), so a
/// limit that is active at the optimum is met to ~1e-8 relative; 1e-6 leaves a wide margin while
/// still catching any real violation.
pub const LIMIT_TOLERANCE: f64 = 1e-6;

/// The limits beyond the acceleration box (`Problem::max_accel`), each optional (`None`: not
/// configured), for a problem in `D` dimensions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits<const D: usize = DIM> {
    /// `limits.max_velocity`: box bound on |v_i| of the states x_1..x_N, m/s.
    pub max_velocity: Option<[f64; D]>,
    /// `limits.max_speed`: bound on the Euclidean norm |v_k| at x_1..x_N, m/s.
    pub max_speed: Option<f64>,
    /// `limits.max_accel_norm`: bound on the Euclidean norm |u_k|, k = 0..N−1, m/s².
    pub max_accel_norm: Option<f64>,
    /// `limits.max_jerk`: box bound on |j_i| (the input with `model.input = "jerk"`, the state's
    /// fourth link with snap), m/s³.
    pub max_jerk: Option<[f64; D]>,
}

impl<const D: usize> Default for Limits<D> {
    fn default() -> Self {
        Limits { max_velocity: None, max_speed: None, max_accel_norm: None, max_jerk: None }
    }
}

impl<const D: usize> Limits<D> {
    /// Whether any of these limits is configured.
    pub fn any(&self) -> bool {
        self.max_velocity.is_some()
            || self.max_speed.is_some()
            || self.max_accel_norm.is_some()
            || self.max_jerk.is_some()
    }

    /// The first limit a velocity breaks (config key, the value it reaches, the limit), if any:
    /// for the start velocity, which no solve can change.
    pub fn velocity_violation(&self, v: &[f64; D]) -> Option<(&'static str, f64, f64)> {
        if let Some(bound) = self.max_velocity {
            for i in 0..D {
                if v[i].abs() > bound[i] {
                    return Some(("limits.max_velocity", v[i].abs(), bound[i]));
                }
            }
        }
        if let Some(s) = self.max_speed {
            let speed = norm(v);
            if speed > s {
                return Some(("limits.max_speed", speed, s));
            }
        }
        None
    }
}

/// Projects a control `u` onto the acceleration limits: each component clamped onto the box
/// ±`max_accel`, then the vector scaled onto the `max_accel_norm` ball when it lies outside.
/// Ipopt meets the box to its bound relaxation and the ball to its tolerance; this makes both
/// hold exactly (to rounding) before the states are rolled out from the controls.
pub fn clip_control(u: &mut [f64], max_accel: &[f64], max_accel_norm: Option<f64>) {
    for (x, &a) in u.iter_mut().zip(max_accel) {
        *x = x.clamp(-a, a);
    }
    if let Some(a) = max_accel_norm {
        let n = norm(u);
        if n > a {
            u.iter_mut().for_each(|x| *x *= a / n);
        }
    }
}

/// The Euclidean norm, summed in axis order.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// A limit's value: one number per axis, or one bound on a norm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LimitValue<const D: usize = DIM> {
    PerAxis([f64; D]),
    Norm(f64),
}

/// What a trajectory reaches against one configured limit, over its exact continuous path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitReport<const D: usize = DIM> {
    /// The limit's key in `[limits]`: `max_accel`, `max_velocity`, `max_speed`, `max_accel_norm`.
    pub name: &'static str,
    pub limit: LimitValue<D>,
    /// The largest value reached (per axis: each axis's largest |value|).
    pub reached: LimitValue<D>,
    /// The largest reached / limit (over the axes for a per-axis limit).
    pub fraction: f64,
    /// When `fraction` is first reached: the knot's time, or the start of the control's interval.
    pub time: f64,
    /// The unit of limit and reached values.
    pub unit: &'static str,
}

impl<const D: usize> LimitReport<D> {
    /// reached ≤ limit·(1 + `LIMIT_TOLERANCE`); NaN never holds.
    pub fn held(&self) -> bool {
        self.fraction <= 1.0 + LIMIT_TOLERANCE
    }
}

/// The largest fraction of a per-axis bound used over `values`, and where; each axis's maximum.
fn per_axis<const D: usize>(bound: [f64; D], values: impl Iterator<Item = [f64; D]>) -> ([f64; D], f64, usize) {
    let (mut reached, mut fraction, mut at) = ([0.0; D], 0.0f64, 0usize);
    for (k, v) in values.enumerate() {
        for i in 0..D {
            reached[i] = f64::max(reached[i], v[i].abs());
            let f = v[i].abs() / bound[i];
            if f > fraction || f.is_nan() {
                (fraction, at) = (f, k);
            }
        }
    }
    (reached, fraction, at)
}

/// The largest norm over `values` and where.
fn largest_norm<const D: usize>(values: impl Iterator<Item = [f64; D]>) -> (f64, usize) {
    let (mut reached, mut at) = (0.0f64, 0usize);
    for (k, v) in values.enumerate() {
        let n = norm(&v);
        if n > reached || n.is_nan() {
            (reached, at) = (n, k);
        }
    }
    (reached, at)
}

/// One report per configured limit (`Problem::max_accel` and `Problem::limits`), in the order
/// `max_accel`, `max_velocity`, `max_speed`, `max_accel_norm`: velocities over the knots
/// x_0..x_N, accelerations over u_0..u_{N−1} (through [`limit_reports_of`]).
pub fn limit_reports<const D: usize>(
    max_accel: Control<D>,
    limits: &Limits<D>,
    trajectory: &Trajectory,
) -> Vec<LimitReport<D>> {
    let stages = trajectory.stages::<D>();
    if stages.order() != 2 {
        return chain_limit_reports(max_accel, limits, trajectory);
    }
    let time = |k| trajectory.time(k);
    limit_reports_timed(max_accel, limits, trajectory.steps, time, |k| stages.velocity(k), |k| stages.control(k))
}

/// The largest |link r| per axis over the exact continuous path of a jerk or snap trajectory:
/// per step, the extremes of the link's polynomial (the input itself where r is the order),
/// and the time of the largest fraction of `bound`.
fn link_maxima<const D: usize>(trajectory: &Trajectory, r: usize, bound: [f64; D]) -> ([f64; D], f64, f64) {
    let stages = trajectory.stages::<D>();
    let (mut reached, mut fraction, mut time) = ([0.0; D], 0.0f64, 0.0);
    for k in 0..trajectory.steps {
        let (x, u) = (stages.state(k), stages.control(k));
        let ranges: [((f64, f64), (f64, f64)); D] = if r == x.order() {
            std::array::from_fn(|i| ((u[i], 0.0), (u[i], 0.0)))
        } else {
            let piece = link_piece(&x, &u, r, trajectory.interval(k));
            std::array::from_fn(|i| piece.axis_range(i))
        };
        for i in 0..D {
            for (v, tau) in [ranges[i].0, ranges[i].1] {
                reached[i] = f64::max(reached[i], v.abs());
                let f = v.abs() / bound[i];
                if f > fraction || f.is_nan() {
                    (fraction, time) = (f, trajectory.time(k) + tau);
                }
            }
        }
    }
    (reached, fraction, time)
}

/// Link r of the chain `x` under `u` over one step as a polynomial piece (coefficients
/// x_{r+m}/m!, u/(order − r)!).
fn link_piece<const D: usize>(
    x: &crate::model::kinematics::State<D>,
    u: &[f64; D],
    r: usize,
    dt: f64,
) -> crate::model::union::Piece<D, 5> {
    let shifted = crate::model::kinematics::State::from_links(&x.links()[r..]);
    crate::model::trajectory::polynomial_piece(&shifted, u, dt)
}

/// [`limit_reports`] of a jerk or snap trajectory: every per-axis limit by its exact maximum
/// over the continuous path ([`link_maxima`]: the acceleration, the velocity and `max_jerk`'s
/// jerk are polynomials between knots) and the norm limits `max_speed`, `max_accel_norm` by the
/// exact maximum of the link's norm ([`norm_maximum`]).
fn chain_limit_reports<const D: usize>(max_accel: [f64; D], limits: &Limits<D>, t: &Trajectory) -> Vec<LimitReport<D>> {
    let mut out = Vec::new();
    let mut per_axis_report = |name: &'static str, r: usize, bound: [f64; D], unit: &'static str| {
        let (reached, fraction, time) = link_maxima(t, r, bound);
        out.push(LimitReport {
            name,
            limit: LimitValue::PerAxis(bound),
            reached: LimitValue::PerAxis(reached),
            fraction,
            time,
            unit,
        });
    };
    per_axis_report("max_accel", 2, max_accel, "m/s²");
    if let Some(bound) = limits.max_velocity {
        per_axis_report("max_velocity", 1, bound, "m/s");
    }
    if let Some(bound) = limits.max_jerk {
        per_axis_report("max_jerk", 3, bound, "m/s³");
    }
    let mut norm_report = |name: &'static str, r: usize, bound: f64, unit: &'static str| {
        let (reached, time) = norm_maximum::<D>(t, r);
        out.push(LimitReport {
            name,
            limit: LimitValue::Norm(bound),
            reached: LimitValue::Norm(reached),
            fraction: reached / bound,
            time,
            unit,
        });
    };
    if let Some(s) = limits.max_speed {
        norm_report("max_speed", 1, s, "m/s");
    }
    if let Some(a) = limits.max_accel_norm {
        norm_report("max_accel_norm", 2, a, "m/s²");
    }
    out
}

/// The largest Euclidean norm of link r over the exact continuous path of a jerk or snap
/// trajectory (per step, the maximum of the link's polynomial's norm) and when.
fn norm_maximum<const D: usize>(trajectory: &Trajectory, r: usize) -> (f64, f64) {
    let stages = trajectory.stages::<D>();
    let (mut reached, mut time) = (0.0f64, 0.0);
    for k in 0..trajectory.steps {
        let (v, tau) = link_piece(&stages.state(k), &stages.control(k), r, trajectory.interval(k)).norm_maximum();
        if v > reached || v.is_nan() {
            (reached, time) = (v, trajectory.time(k) + tau);
        }
    }
    (reached, time)
}

/// [`limit_reports`] in any dimension: a trajectory of `steps` intervals of `dt` seconds given by
/// its knot velocities `velocity(k)`, k = 0..N, and its controls `control(k)`, k = 0..N−1. The
/// time of a report is k·dt: the knot's, or the start of the control's interval.
pub fn limit_reports_of<const D: usize>(
    max_accel: [f64; D],
    limits: &Limits<D>,
    steps: usize,
    dt: f64,
    velocity: impl Fn(usize) -> [f64; D],
    control: impl Fn(usize) -> [f64; D],
) -> Vec<LimitReport<D>> {
    limit_reports_timed(max_accel, limits, steps, |k: usize| k as f64 * dt, velocity, control)
}

/// [`limit_reports_of`] with knot k at `time(k)` (a free-time plan's own knot times).
pub fn limit_reports_timed<const D: usize>(
    max_accel: [f64; D],
    limits: &Limits<D>,
    steps: usize,
    time: impl Fn(usize) -> f64,
    velocity: impl Fn(usize) -> [f64; D],
    control: impl Fn(usize) -> [f64; D],
) -> Vec<LimitReport<D>> {
    let controls = || (0..steps).map(&control);
    let velocities = || (0..=steps).map(&velocity);
    let mut out = Vec::new();
    let (reached, fraction, k) = per_axis::<D>(max_accel, controls());
    out.push(LimitReport {
        name: "max_accel",
        limit: LimitValue::PerAxis(max_accel),
        reached: LimitValue::PerAxis(reached),
        fraction,
        time: time(k),
        unit: "m/s²",
    });
    if let Some(bound) = limits.max_velocity {
        let (reached, fraction, k) = per_axis::<D>(bound, velocities());
        out.push(LimitReport {
            name: "max_velocity",
            limit: LimitValue::PerAxis(bound),
            reached: LimitValue::PerAxis(reached),
            fraction,
            time: time(k),
            unit: "m/s",
        });
    }
    if let Some(s) = limits.max_speed {
        let (reached, k) = largest_norm(velocities());
        out.push(LimitReport {
            name: "max_speed",
            limit: LimitValue::Norm(s),
            reached: LimitValue::Norm(reached),
            fraction: reached / s,
            time: time(k),
            unit: "m/s",
        });
    }
    if let Some(a) = limits.max_accel_norm {
        let (reached, k) = largest_norm(controls());
        out.push(LimitReport {
            name: "max_accel_norm",
            limit: LimitValue::Norm(a),
            reached: LimitValue::Norm(reached),
            fraction: reached / a,
            time: time(k),
            unit: "m/s²",
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::trajectory::{control_index, state_index, variable_count};

    /// A hand-made trajectory of 3 steps: velocities (0,0), (1,−2), (−3,0.5), (0.5,0.5) and
    /// controls (1,1), (−2,0.5), (0.1,−0.1) (not dynamically consistent: only the maxima matter).
    fn trajectory() -> Trajectory {
        let mut z = vec![0.0; variable_count::<2>(2, 3)];
        for (k, v) in [[0.0, 0.0], [1.0, -2.0], [-3.0, 0.5], [0.5, 0.5]].iter().enumerate() {
            z[state_index::<2>(2, k) + 2..state_index::<2>(2, k) + 4].copy_from_slice(v);
        }
        for (k, u) in [[1.0, 1.0], [-2.0, 0.5], [0.1, -0.1]].iter().enumerate() {
            z[control_index::<2>(2, k)..control_index::<2>(2, k) + 2].copy_from_slice(u);
        }
        Trajectory { steps: 3, dt: 0.5, z, intervals: Vec::new() }
    }

    #[test]
    fn reports_are_the_knot_and_control_maxima_for_each_configured_limit() {
        let max_accel = [2.5, 1.0];
        assert_eq!(limit_reports(max_accel, &Limits::default(), &trajectory()).len(), 1, "max_accel only");
        let limits =
            Limits { max_velocity: Some([4.0, 1.0]), max_speed: Some(3.0), max_accel_norm: Some(2.0), max_jerk: None };
        let r = limit_reports(max_accel, &limits, &trajectory());
        assert_eq!(
            r.iter().map(|r| r.name).collect::<Vec<_>>(),
            ["max_accel", "max_velocity", "max_speed", "max_accel_norm"]
        );
        // max_accel: |ax| ≤ 2 (k = 1), |ay| ≤ 1 (k = 0): fraction max(2/2.5, 1/1) = 1 at k = 0.
        assert_eq!((r[0].reached, r[0].fraction, r[0].time), (LimitValue::PerAxis([2.0, 1.0]), 1.0, 0.0));
        assert!(r[0].held());
        // max_velocity: |vx| ≤ 3, |vy| ≤ 2 (k = 1): fraction 2/1 at t = 0.5.
        assert_eq!((r[1].reached, r[1].fraction, r[1].time), (LimitValue::PerAxis([3.0, 2.0]), 2.0, 0.5));
        assert!(!r[1].held());
        // max_speed: |(−3, 0.5)| = √9.25 at k = 2.
        assert_eq!((r[2].reached, r[2].time), (LimitValue::Norm(9.25f64.sqrt()), 1.0));
        assert!(!r[2].held());
        // max_accel_norm: |(−2, 0.5)| = √4.25 at k = 1, fraction √4.25 / 2 > 1.
        assert_eq!((r[3].reached, r[3].time), (LimitValue::Norm(4.25f64.sqrt()), 0.5));
        assert_eq!(r[3].fraction, 4.25f64.sqrt() / 2.0);
        assert!(!r[3].held());
    }

    #[test]
    fn a_limit_holds_up_to_the_relative_tolerance_and_never_for_nan() {
        let r = |fraction| -> LimitReport {
            LimitReport {
                name: "max_speed",
                limit: LimitValue::Norm(1.0),
                reached: LimitValue::Norm(fraction),
                fraction,
                time: 0.0,
                unit: "m/s",
            }
        };
        assert!(r(1.0).held() && r(1.0 + 0.9e-6).held());
        assert!(!r(1.0 + 1.1e-6).held() && !r(f64::NAN).held());
    }

    #[test]
    fn the_start_velocity_check_names_the_first_limit_broken() {
        let l = Limits { max_velocity: Some([1.0, 2.0]), max_speed: Some(2.0), max_accel_norm: None, max_jerk: None };
        assert_eq!(l.velocity_violation(&[1.0, 2.0]), Some(("limits.max_speed", 5f64.sqrt(), 2.0)));
        assert_eq!(l.velocity_violation(&[-1.5, 0.0]), Some(("limits.max_velocity", 1.5, 1.0)));
        assert_eq!(l.velocity_violation(&[1.0, 1.0]), None);
        assert_eq!(Limits::default().velocity_violation(&[1e9, 1e9]), None);
    }

    #[test]
    fn in_3d_the_reports_and_the_start_check_use_all_three_axes() {
        // Knot velocities (0,0,0), (1,−2,2), (0.5,0,−2.5); controls (1,1,−1), (0,0,2.5).
        let v = [[0.0, 0.0, 0.0], [1.0, -2.0, 2.0], [0.5, 0.0, -2.5]];
        let u = [[1.0, 1.0, -1.0], [0.0, 0.0, 2.5]];
        let limits = Limits {
            max_velocity: Some([2.0, 2.0, 2.0]),
            max_speed: Some(3.0),
            max_accel_norm: Some(2.0),
            max_jerk: None,
        };
        let r = limit_reports_of([3.0, 3.0, 2.0], &limits, 2, 0.5, |k| v[k], |k| u[k]);
        assert_eq!(
            r.iter().map(|r| r.name).collect::<Vec<_>>(),
            ["max_accel", "max_velocity", "max_speed", "max_accel_norm"]
        );
        assert_eq!((r[0].reached, r[0].fraction, r[0].time), (LimitValue::PerAxis([1.0, 1.0, 2.5]), 1.25, 0.5));
        assert_eq!((r[1].reached, r[1].fraction, r[1].time), (LimitValue::PerAxis([1.0, 2.0, 2.5]), 1.25, 1.0));
        assert_eq!((r[2].reached, r[2].time), (LimitValue::Norm(3.0), 0.5), "|(1, −2, 2)| = 3");
        assert!(r[2].held() && !r[1].held() && !r[3].held());
        assert_eq!((r[3].reached, r[3].time), (LimitValue::Norm(2.5), 0.5));
        assert_eq!(limits.velocity_violation(&[1.0, 2.0, 2.0]), None, "on the limits is within them");
        assert_eq!(limits.velocity_violation(&[1.5, 2.0, 2.0]), Some(("limits.max_speed", 10.25f64.sqrt(), 3.0)));
        assert_eq!(limits.velocity_violation(&[0.0, 0.0, -2.5]), Some(("limits.max_velocity", 2.5, 2.0)));
    }

    #[test]
    fn clip_control_projects_onto_the_box_then_onto_the_norm_ball() {
        let mut u = [3.0, -4.0, 0.5];
        clip_control(&mut u, &[2.0, 5.0, 1.0], None);
        assert_eq!(u, [2.0, -4.0, 0.5], "the box alone");
        clip_control(&mut u, &[2.0, 5.0, 1.0], Some(4.5));
        assert_eq!(u, [2.0, -4.0, 0.5].map(|x| x * (4.5 / 20.25f64.sqrt())), "scaled along itself onto |u| = 4.5");
        assert!((norm(&u) - 4.5).abs() <= 4.5 * f64::EPSILON);
        let mut inside = [0.3, 0.4];
        clip_control(&mut inside, &[1.0, 1.0], Some(0.5));
        assert_eq!(inside, [0.3, 0.4], "on or inside both: untouched");
    }
}
