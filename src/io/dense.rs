//! Dense output: the trajectory of a plan in any dimension `D` sampled on a fine uniform time
//! grid, for tracking controllers.
//!
//! Between knots the motion is exact (piecewise-constant acceleration), so a sample at
//! `t = t_k + τ`, `τ ∈ [0, dt)`, is `p = p_k + v_k τ + ½ u_k τ²`, `v = v_k + u_k τ`, with the
//! control `u_k` that is in force on `[t_k, t_{k+1})`; with jerk or snap input every link of the
//! state by the chain's Taylor series (`kinematics::link_after`). Rows have the trajectory CSV's columns
//! (`k` is the sample index here) and are written by [`crate::io::output::write_rows_csv`] in the same format as
//! [`crate::io::output::write_csv`].

use crate::human::exact;
use crate::io::output::Row;
use crate::model::kinematics::{
    Control, State, link_after, position_after, position_of, state, velocity_after, velocity_of,
};
use crate::model::trajectory::Trajectory;

/// Largest number of dense rows produced (about 1 GB of CSV).
pub(crate) const MAX_DENSE_ROWS: usize = 10_000_000;

/// Relative tolerance (of the horizon T) within which a grid time counts as the final time.
const FINAL_TIME_TOLERANCE: f64 = 1e-9;

/// Units in the last place within which a sample time counts as a knot time t_k = k·dt, so that
/// a grid time that only rounding moved off a knot (`i·sample_dt` a few ulps below `k·dt`) is
/// evaluated from that knot (τ ≈ 0) and reproduces it; a time genuinely before t_k (by more than
/// rounding) keeps the control in force before it.
const KNOT_SNAP_ULPS: f64 = 4.0;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DenseError {
    #[error("the dense sample interval must be a positive finite number of seconds, got {}", exact(*.0))]
    InvalidSampleDt(f64),
    #[error(
        "a dense sample interval of {} s over a horizon of {} s gives more than {max} rows; choose a larger interval",
        exact(*sample_dt),
        exact(*horizon),
        max = MAX_DENSE_ROWS
    )]
    TooManyRows { sample_dt: f64, horizon: f64 },
}

/// The state (positions, velocities) and the control in force at time `t ∈ [0, T]`.
///
/// The interval is `k = floor(t/dt)` clamped to `N − 1`, except that a time within a few ulps
/// (rounding) of a knot time is evaluated from that knot; `t = T` (or beyond) gives x_N and no
/// control.
/// On a free-time plan (`trajectory.intervals`) the interval is the last whose knot time is at
/// or before t.
pub fn sample<const D: usize>(trajectory: &Trajectory, t: f64) -> (State<D>, Option<Control<D>>) {
    let knots = knot_times(trajectory);
    sample_at(trajectory, knots.as_deref(), t)
}

/// The knot times t_0..t_N of a free-time plan (None on the uniform grid).
fn knot_times(trajectory: &Trajectory) -> Option<Vec<f64>> {
    (!trajectory.intervals.is_empty()).then(|| (0..=trajectory.steps).map(|k| trajectory.time(k)).collect())
}

/// [`sample`] with a free-time plan's knot times prepared.
fn sample_at<const D: usize>(trajectory: &Trajectory, knots: Option<&[f64]>, t: f64) -> (State<D>, Option<Control<D>>) {
    let n = trajectory.steps;
    let stages = trajectory.stages::<D>();
    let at = match knots {
        None => interval_at(n, trajectory.dt, t),
        Some(knots) if n == 0 || t >= knots[n] => None,
        Some(knots) => {
            let k = knots.partition_point(|&tk| tk <= t).saturating_sub(1).min(n - 1);
            Some((k, t - knots[k]))
        }
    };
    let Some((k, tau)) = at else {
        return (stages.state(n), None);
    };
    let x = stages.state(k);
    let u = stages.control(k);
    if x.order() != 2 {
        // Jerk or snap: every link of the chain by its exact motion (`kinematics::link_after`).
        let links: Vec<[f64; D]> = (0..x.order()).map(|r| link_after(&x, &u, r, tau)).collect();
        return (State::from_links(&links), Some(u));
    }
    let (p, v) = (position_of(&x), velocity_of(&x));
    (state(position_after(p, v, u, tau), velocity_after(v, u, tau)), Some(u))
}

/// The interval k of a grid of `n` steps of `dt` and the time τ = t − k·dt into it for a time
/// `t` before T = n·dt, as [`sample`] describes; `None` at or beyond T (or for n = 0).
pub fn interval_at(n: usize, dt: f64, t: f64) -> Option<(usize, f64)> {
    let horizon = n as f64 * dt;
    if n == 0 || t >= horizon {
        return None;
    }
    let r = t / dt;
    let nearest = r.round();
    let knot = nearest * dt;
    let k = if (t - knot).abs() <= KNOT_SNAP_ULPS * f64::EPSILON * t.abs().max(knot.abs()) {
        nearest
    } else {
        // t/dt may round up onto an integer for a t just below a knot: decide on the product.
        let k = r.floor();
        if k * dt > t { k - 1.0 } else { k }
    };
    let k = (k.max(0.0) as usize).min(n - 1);
    Some((k, t - k as f64 * dt))
}

/// The number of rows [`dense_rows`] gives for a horizon `T = N·dt` (`trajectory.time(N)`), so a
/// caller can check `sample_dt` before solving. Errors as [`dense_rows`] does.
pub fn dense_row_count(horizon: f64, sample_dt: f64) -> Result<usize, DenseError> {
    if !(sample_dt > 0.0 && sample_dt.is_finite()) {
        return Err(DenseError::InvalidSampleDt(sample_dt));
    }
    let too_many = || DenseError::TooManyRows { sample_dt, horizon };
    let limit = horizon + FINAL_TIME_TOLERANCE * horizon;
    let ratio = limit / sample_dt;
    // Grid rows are i = 0..=last; the final row at T may add one more.
    if !ratio.is_finite() || ratio >= (MAX_DENSE_ROWS - 1) as f64 {
        return Err(too_many());
    }
    let mut last = ratio.floor() as usize;
    // The division may round either way; settle `last` on the products themselves.
    while (last + 1) as f64 * sample_dt <= limit {
        last += 1;
    }
    while last > 0 && last as f64 * sample_dt > limit {
        last -= 1;
    }
    let lands_on_final = (horizon - last as f64 * sample_dt).abs() <= FINAL_TIME_TOLERANCE * horizon;
    let count = last + 1 + usize::from(!lands_on_final);
    if count > MAX_DENSE_ROWS {
        return Err(too_many());
    }
    Ok(count)
}

/// Dense rows at `t = i·sample_dt`, `i = 0, 1, …` while `t ≤ T·(1 + 1e-9)` (T = N·dt), followed by
/// a row at exactly T if the grid does not land on it. A grid time within that tolerance of T is
/// reported as T itself. The row at T holds x_N and empty controls; every other row holds the
/// exact state at t and the control in force on the interval containing t.
///
/// `sample_dt` must be positive and finite (the CLI validates it; here it is an error too).
/// Fails with [`DenseError::TooManyRows`] when more than [`MAX_DENSE_ROWS`] rows would result,
/// before allocating anything.
pub fn dense_rows<const D: usize>(trajectory: &Trajectory, sample_dt: f64) -> Result<Vec<Row<D>>, DenseError> {
    let horizon = trajectory.time(trajectory.steps);
    let count = dense_row_count(horizon, sample_dt)?;
    let mut rows = Vec::with_capacity(count);
    let knots = knot_times(trajectory);
    for i in 0..count {
        let t = if i == count - 1 { horizon } else { i as f64 * sample_dt };
        let (x, u) = sample_at::<D>(trajectory, knots.as_deref(), t);
        rows.push(crate::io::output::row(i, t, x, u));
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::output::{csv_rows, write_csv};
    use crate::model::dynamics::Dynamics;
    use crate::model::trajectory::variable_count;

    /// A dynamically consistent trajectory (knots from the exact step) with varied controls.
    fn rollout(steps: usize, dt: f64) -> Trajectory {
        let dynamics = Dynamics::new(2, dt);
        let mut z = Vec::with_capacity(variable_count::<2>(2, steps));
        let mut x: State = [[0.5, -1.0], [2.0, -0.5]].into();
        for k in 0..steps {
            let u = [3.0 * (0.7 * k as f64).sin(), -2.0 + 0.3 * k as f64];
            z.extend_from_slice(x.as_flattened());
            z.extend_from_slice(&u);
            x = dynamics.step(&x, &u);
        }
        z.extend_from_slice(x.as_flattened());
        Trajectory { steps, dt, z, intervals: Vec::new() }
    }

    fn get(row: &Row<2>, i: usize) -> f64 {
        row[i].unwrap()
    }

    fn state_of(row: &Row<2>) -> [f64; 4] {
        [get(row, 2), get(row, 3), get(row, 4), get(row, 5)]
    }

    #[test]
    fn samples_reproduce_knots_at_knot_times() {
        // dt = 0.25, sample_dt = 0.05: every fifth sample is a knot time (up to rounding).
        let traj = rollout(20, 0.25);
        let rows = dense_rows::<2>(&traj, 0.05).unwrap();
        assert_eq!(rows.len(), 101);
        let stages = traj.stages::<2>();
        for k in 0..=traj.steps {
            let row = &rows[5 * k];
            assert!((get(row, 1) - traj.time(k)).abs() < 1e-12);
            let x = stages.state(k);
            for (a, b) in state_of(row).iter().zip(x.as_flattened()) {
                assert!((a - b).abs() <= 1e-12, "knot {k}: {a} vs {b}");
            }
            if k < traj.steps {
                assert_eq!([get(row, 6), get(row, 7)], stages.control(k), "knot {k}");
            }
        }
        // Also when the knots were not produced by the exact step (a solver's tolerance).
        let mut perturbed = traj.clone();
        for v in perturbed.z.iter_mut().step_by(7) {
            *v += 1e-6;
        }
        let rows = dense_rows::<2>(&perturbed, 0.05).unwrap();
        for k in 0..=perturbed.steps {
            let x = perturbed.stages::<2>().state(k);
            for (a, b) in state_of(&rows[5 * k]).iter().zip(x.as_flattened()) {
                assert!((a - b).abs() <= 1e-12, "perturbed knot {k}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn a_sample_strictly_before_a_knot_keeps_the_control_in_force() {
        let traj = rollout(4, 0.25);
        let stages = traj.stages::<2>();
        for k in 1..traj.steps {
            let knot = traj.time(k);
            for t in [knot - 1e-10, knot - 1e-9 * 0.25, knot * (1.0 - 1e-12)] {
                let (x, u) = sample::<2>(&traj, t);
                assert_eq!(u, Some(stages.control(k - 1)), "t = {t:e} before t_{k} = {knot}");
                // Evaluated from knot k − 1: the exact motion of u_{k−1} up to t.
                let before = stages.state(k - 1);
                let (px, vx) = (before[0][0], before[1][0]);
                let tau = t - traj.time(k - 1);
                let expected = px + tau * (vx + 0.5 * stages.control(k - 1)[0] * tau);
                assert!((x[0][0] - expected).abs() <= 1e-12, "t = {t:e}: {} vs {expected}", x[0][0]);
            }
            // Rounding of a knot (one ulp either side, i·sample_dt products) snaps to it.
            for t in
                [knot, f64::from_bits(knot.to_bits() - 1), f64::from_bits(knot.to_bits() + 1), (5 * k) as f64 * 0.05]
            {
                assert_eq!(sample::<2>(&traj, t).1, Some(stages.control(k)), "t = {t:e} at t_{k} = {knot}");
            }
        }
    }

    #[test]
    fn samples_follow_the_exact_dynamics_between_knots() {
        let traj = rollout(12, 0.4);
        let rows = dense_rows::<2>(&traj, 0.013).unwrap();
        let stages = traj.stages::<2>();
        for row in &rows[..rows.len() - 1] {
            let t = get(row, 1);
            let k = ((t / traj.dt).floor() as usize).min(traj.steps - 1);
            let tau = t - traj.time(k);
            let expected = Dynamics::new(2, tau).step(&stages.state(k), &stages.control(k));
            for (a, b) in state_of(row).iter().zip(expected.as_flattened()) {
                assert!((a - b).abs() <= 1e-12, "t = {t}: {a} vs {b}");
            }
            assert_eq!([get(row, 6), get(row, 7)], stages.control(k), "t = {t}");
        }
    }

    #[test]
    fn velocity_is_continuous_and_position_is_its_integral() {
        let traj = rollout(16, 0.25);
        let h = 1e-3;
        let rows = dense_rows::<2>(&traj, h).unwrap();
        let max_accel = (0..traj.steps).flat_map(|k| traj.stages::<2>().control(k)).fold(0.0f64, |m, a| m.max(a.abs()));
        for w in rows.windows(2) {
            let (a, b) = (state_of(&w[0]), state_of(&w[1]));
            let step = get(&w[1], 1) - get(&w[0], 1);
            for i in 2..4 {
                assert!((b[i] - a[i]).abs() <= max_accel * step + 1e-12, "velocity jump at {:?}", w[0][1]);
            }
            // Trapezoid rule is exact for a quadratic within one interval; across a knot the error
            // is O(Δu·h²).
            for i in 0..2 {
                let trapezoid = 0.5 * (a[i + 2] + b[i + 2]) * step;
                assert!((b[i] - a[i] - trapezoid).abs() <= max_accel * step * step, "position at {:?}", w[0][1]);
            }
        }
    }

    #[test]
    fn last_row_is_the_final_knot_at_t_equal_t_final() {
        let traj = rollout(20, 0.25);
        for sample_dt in [0.05, 0.1, 0.25, 1.0 / 3.0, 5.0] {
            let rows = dense_rows::<2>(&traj, sample_dt).unwrap();
            let last = rows.last().unwrap();
            assert_eq!(get(last, 1), 5.0, "sample_dt {sample_dt}");
            assert_eq!(&state_of(last)[..], traj.stages::<2>().state(20).as_flattened());
            assert_eq!((last[6], last[7]), (None, None));
            assert_eq!(get(last, 0), (rows.len() - 1) as f64);
            // Strictly increasing times, none after T, exactly one row at T.
            assert!(rows.windows(2).all(|w| get(&w[0], 1) < get(&w[1], 1)));
            assert_eq!(rows.iter().filter(|r| get(r, 1) >= 5.0 - 1e-9).count(), 1);
        }
        // 0.1 does not divide 5.0 exactly in floating point (50 · 0.1 = 5.000000000000001): the
        // grid point within tolerance is T itself, not an extra row.
        assert_eq!(dense_rows::<2>(&traj, 0.1).unwrap().len(), 51);
    }

    #[test]
    fn sample_dt_that_does_not_divide_the_horizon() {
        let traj = rollout(20, 0.25); // T = 5
        let rows = dense_rows::<2>(&traj, 0.3).unwrap();
        // 0, 0.3, …, 4.8 (17 grid points), then T = 5.
        assert_eq!(rows.len(), 18);
        for (i, row) in rows[..17].iter().enumerate() {
            assert_eq!(get(row, 1), i as f64 * 0.3);
            assert_eq!(get(row, 0), i as f64);
        }
        assert_eq!(get(&rows[17], 1), 5.0);
        assert_eq!(get(&rows[17], 0), 17.0);
        // A sample interval longer than the horizon: t = 0 and T.
        let rows = dense_rows::<2>(&traj, 7.0).unwrap();
        assert_eq!(rows.iter().map(|r| get(r, 1)).collect::<Vec<_>>(), vec![0.0, 5.0]);
    }

    #[test]
    fn row_cap_and_invalid_intervals_are_errors() {
        let traj = rollout(20, 0.25);
        assert!(matches!(dense_rows::<2>(&traj, 1e-7), Err(DenseError::TooManyRows { .. })));
        assert!(matches!(dense_rows::<2>(&traj, 5e-324), Err(DenseError::TooManyRows { .. })));
        // At the cap itself (counted without building the rows).
        let near_cap = dense_row_count(5.0, 5.0 / (MAX_DENSE_ROWS - 2) as f64).unwrap();
        assert!((MAX_DENSE_ROWS - 2..=MAX_DENSE_ROWS).contains(&near_cap), "{near_cap}");
        assert!(dense_row_count(5.0, 5.0 / MAX_DENSE_ROWS as f64).is_err());
        assert_eq!(dense_row_count(5.0, 0.3), Ok(18));
        for bad in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            assert!(matches!(dense_rows::<2>(&traj, bad), Err(DenseError::InvalidSampleDt(_))), "{bad}");
        }
    }

    #[test]
    fn zero_step_trajectory_is_one_row() {
        let traj = Trajectory { steps: 0, dt: 0.25, z: vec![1.0, 2.0, 3.0, 4.0], intervals: Vec::new() };
        let rows = dense_rows::<2>(&traj, 0.1).unwrap();
        let only = [Some(0.0), Some(0.0), Some(1.0), Some(2.0), Some(3.0), Some(4.0), None, None];
        assert_eq!(rows, vec![Row::from_cells(&only)]);
    }

    #[test]
    fn csv_matches_the_trajectory_csv_when_sampling_at_the_knots() {
        let traj = Trajectory {
            steps: 1,
            dt: 0.25,
            z: vec![0.0, 0.0, 0.0, 0.0, 1.5, -3.0, 0.046875, -0.09375, 0.375, -0.75],
            intervals: Vec::new(),
        };
        let rows = dense_rows::<2>(&traj, 0.25).unwrap();
        assert_eq!(rows, csv_rows::<2>(&traj));
        let (mut dense, mut knots) = (Vec::new(), Vec::new());
        crate::io::output::write_rows_csv(&mut dense, &rows).unwrap();
        write_csv(&mut knots, &traj).unwrap();
        assert_eq!(String::from_utf8(dense).unwrap(), String::from_utf8(knots).unwrap());
        let rows = dense_rows::<2>(&traj, 0.125).unwrap();
        let mut bytes = Vec::new();
        crate::io::output::write_rows_csv(&mut bytes, &rows).unwrap();
        assert_eq!(
            String::from_utf8(bytes).unwrap(),
            "k,t,px,py,vx,vy,ax,ay\n0,0.0,0.0,0.0,0.0,0.0,1.5,-3.0\n\
             1,0.125,0.01171875,-0.0234375,0.1875,-0.375,1.5,-3.0\n\
             2,0.25,0.046875,-0.09375,0.375,-0.75,,\n"
        );
    }
}
