//! The seed's starting point, generalised to be invariant under translation and mirroring; used
//! by the strategies and by the transcriptions' `initial_guess`. Also the starting point that
//! follows a route of the global front-end (`route_guess`).

use crate::model::dynamics::Dynamics;
use crate::model::kinematics::{Point, distance, state_dim};
use crate::model::problem::Problem;
use crate::model::trajectory::{control_index, state_index, variable_count};

/// The bang-bang starting point: X_k = x_0 for every k, U_k = s ⊙ accel for k < N/2 and
/// −s ⊙ accel for k ≥ N/2, where s_i = +1 if goal_i ≥ start_i and −1 otherwise (positions).
///
/// It depends only on the start state and the direction of the goal, so translating the problem
/// or mirroring an axis transforms the guess (and hence the solution) the same way. For a start
/// at the origin at rest with the goal in the positive quadrant it is the seed's X = 0, +accel.
pub fn bang_bang_guess<const D: usize>(problem: &Problem<D>) -> Vec<f64> {
    let (n, order) = (problem.steps, 2);
    let start = problem.start.with_order(order);
    let mut z = vec![0.0; variable_count::<D>(order, n)];
    for k in 0..=n {
        z[state_index::<D>(order, k)..state_index::<D>(order, k) + state_dim(order, D)]
            .copy_from_slice(start.as_flattened());
    }
    let g = problem.guess_accel;
    let towards = |i: usize| if problem.goal[0][i] >= problem.start[0][i] { 1.0 } else { -1.0 };
    let s: [f64; D] = std::array::from_fn(towards);
    for k in 0..n {
        let sign = if k < n / 2 { 1.0 } else { -1.0 };
        let i = control_index::<D>(order, k);
        for c in 0..D {
            z[i + c] = sign * s[c] * g[c];
        }
    }
    z
}

/// A starting point of the double integrator's layout (every guess here, the detours, the
/// routes, `initial_guess.from_csv`) in the layout of `problem`'s chain: as it is when the
/// problem is the double integrator or `z` already has the problem's order; else per knot the
/// position and velocity, the acceleration u_k (the goal's at x_N), zero jerk, and as input the
/// acceleration's change over the step (jerk: (a_{k+1} − a_k)/dt within `limits.max_jerk`; snap:
/// 0). Multiple shooting starts from it with the dynamics' defects this leaves. Under free time
/// `z` may carry the segments' lengths after its stage vector (`initial_guess.from_csv`); they
/// stay after the lifted one, and each step's jerk is taken over its own length.
pub fn lift<const D: usize>(problem: &Problem<D>, mut z: Vec<f64>) -> Vec<f64> {
    let (n, order) = (problem.steps, problem.order());
    // A free-time start may carry its segments' lengths after the stage vector
    // (`initial_guess.from_csv` of a free-time plan): kept after it, and each step's jerk is
    // the change of its acceleration over the step's own length.
    let segments = problem.free_time.map_or(0, |_| problem.time_segments().len());
    let lifted = variable_count::<D>(order, n);
    if order == 2 || z.len() == lifted || (segments > 0 && z.len() == lifted + segments) {
        return z;
    }
    let lengths = if segments > 0 && z.len() == variable_count::<D>(2, n) + segments {
        z.split_off(variable_count::<D>(2, n))
    } else {
        Vec::new()
    };
    let step_length = match lengths.is_empty() {
        true => vec![problem.dt; n],
        false => crate::model::free_time::interval_lengths(&problem.time_segments(), &lengths),
    };
    let low = crate::model::trajectory::Stages::<D>::new(n, &z);
    let accel = |k: usize| if k < n { low.control(k) } else { problem.goal[2] };
    let mut out = vec![0.0; variable_count::<D>(order, n)];
    for k in 0..=n {
        let x = state_index::<D>(order, k);
        out[x..x + D].copy_from_slice(&low.position(k));
        out[x + D..x + 2 * D].copy_from_slice(&low.velocity(k));
        let a = if k == 0 { problem.start[2] } else { accel(k) };
        out[x + 2 * D..x + 3 * D].copy_from_slice(&a);
        if let Some(h) = step_length.get(k).filter(|_| order == 3) {
            let next = accel(k + 1);
            let u = control_index::<D>(order, k);
            for c in 0..D {
                let j = (next[c] - a[c]) / h;
                let bound = problem.limits.max_jerk.map_or(f64::INFINITY, |b| b[c]);
                out[u + c] = j.clamp(-bound, bound);
            }
        }
    }
    out.extend(lengths);
    out
}

impl<const D: usize> Problem<D> {
    /// Rolls the controls of `z` out from the x_0 already in `z` (`trajectory::roll_out`).
    pub fn roll_out(&self, z: &mut [f64]) {
        let order = self.order();
        let x0 = crate::model::kinematics::state_from_flat::<D>(&z[..state_dim(order, D)]);
        crate::model::trajectory::roll_out(&Dynamics::<D>::new(order, self.dt), &x0, self.steps, z);
    }
}

/// Of the acceleration limit, the share a route's speed profile plans with (the rest is left for
/// the turns at the corners).
pub const ROUTE_PROFILE_ACCEL_SHARE: f64 = 0.5;

/// Arc length along a route at time t of a horizon T: a trapezoidal speed profile (accelerate at
/// a, cruise, brake at a) that covers `length` in T, with a the smaller of
/// `ROUTE_PROFILE_ACCEL_SHARE` × the tightest acceleration limit and what covering `length` at
/// all needs (then the profile is a triangle at 4·length/T², beyond the limit: the solver has
/// to shorten the route or give up the goal).
pub(crate) fn trapezoid(length: f64, horizon: f64, accel_limit: f64) -> impl Fn(f64) -> f64 {
    let needed = 4.0 * length / (horizon * horizon);
    let a = (ROUTE_PROFILE_ACCEL_SHARE * accel_limit).max(needed);
    // Cruise speed v with accel time v/a: length = v·(T − v/a).
    let v = 0.5 * (a * horizon - ((a * horizon).powi(2) - 4.0 * a * length).max(0.0).sqrt());
    let ta = if a > 0.0 { v / a } else { 0.0 };
    move |t: f64| {
        let t = t.clamp(0.0, horizon);
        if t < ta {
            0.5 * a * t * t
        } else if t <= horizon - ta {
            0.5 * a * ta * ta + v * (t - ta)
        } else {
            let r = horizon - t;
            length - 0.5 * a * r * r
        }
    }
}

/// The point at arc length `s` along the polyline `points`.
fn along<const D: usize>(points: &[Point<D>], s: f64) -> Point<D> {
    let mut s = s.max(0.0);
    for w in points.windows(2) {
        let l = distance(w[1], w[0]);
        if s <= l && l > 0.0 {
            let f = s / l;
            return std::array::from_fn(|i| w[0][i] + f * (w[1][i] - w[0][i]));
        }
        s -= l;
    }
    points[points.len() - 1]
}

/// A starting trajectory along the polyline `waypoints` (start, corners, goal), consistent with
/// the dynamics: the targets q_k are the polyline at the arc length of a trapezoidal speed
/// profile (`trapezoid`) at t_k; the controls are chosen step by step to bring the rolled-out
/// state closest to (q_{k+1}, w_{k+1}) (w: the central-difference target velocity, the goal
/// velocity at the end), u_k = −(2·A + 4·dt·B)/(5·dt²) per axis with A = p_k + v_k·dt − q_{k+1},
/// B = v_k − w_{k+1} (the minimiser of |p_{k+1} − q_{k+1}|² + dt²·|v_{k+1} − w_{k+1}|²; the
/// tracking error then decays by 0.6 per step), clipped to `limits.max_accel` and
/// `limits.max_accel_norm`; the states are the exact roll-out of those controls from the start
/// state, so the multiple-shooting defects are zero and single shooting sees the same path.
pub fn route_guess<const D: usize>(problem: &Problem<D>, waypoints: &[Point<D>]) -> Vec<f64> {
    let n = problem.steps;
    let dt = problem.dt;
    let horizon = n as f64 * dt;
    let length: f64 = waypoints.windows(2).map(|w| distance(w[1], w[0])).sum();
    let mut accel_limit = problem.max_accel.iter().copied().fold(f64::INFINITY, f64::min);
    if let Some(a) = problem.limits.max_accel_norm {
        accel_limit = accel_limit.min(a);
    }
    let s = trapezoid(length, horizon, accel_limit);
    let q: Vec<Point<D>> = (0..=n).map(|k| along(waypoints, s(k as f64 * dt))).collect();
    let w = |k: usize| -> [f64; D] {
        if k >= n {
            return problem.goal[1];
        }
        std::array::from_fn(|i| (q[k + 1][i] - q[k - 1][i]) / (2.0 * dt))
    };
    track(problem, &q, w)
}

/// The controls of `route_guess` for given targets: step by step towards (q_{k+1}, w(k+1)),
/// clipped to the limits, and the exact roll-out of those controls from the start state.
pub(crate) fn track<const D: usize>(problem: &Problem<D>, q: &[Point<D>], w: impl Fn(usize) -> [f64; D]) -> Vec<f64> {
    let (n, dt, order) = (problem.steps, problem.dt, 2);
    let dynamics = Dynamics::<D>::new(order, dt);
    let mut z = vec![0.0; variable_count::<D>(order, n)];
    let mut x = problem.start.with_order(order);
    let sd = state_dim(order, D);
    z[state_index::<D>(order, 0)..state_index::<D>(order, 0) + sd].copy_from_slice(x.as_flattened());
    for k in 0..n {
        let target = w(k + 1);
        let mut u: [f64; D] = std::array::from_fn(|i| {
            let a = x[0][i] + x[1][i] * dt - q[k + 1][i];
            let b = x[1][i] - target[i];
            (-(2.0 * a + 4.0 * dt * b) / (5.0 * dt * dt)).clamp(-problem.max_accel[i], problem.max_accel[i])
        });
        if let Some(limit) = problem.limits.max_accel_norm {
            let norm = u.iter().map(|c| c * c).sum::<f64>().sqrt();
            if norm > limit {
                u = u.map(|c| c * limit / norm);
            }
        }
        z[control_index::<D>(order, k)..control_index::<D>(order, k) + D].copy_from_slice(&u);
        x = dynamics.step(&x, &u);
        z[state_index::<D>(order, k + 1)..state_index::<D>(order, k + 1) + sd].copy_from_slice(x.as_flattened());
    }
    z
}

#[cfg(test)]
pub(crate) mod tests {
    //! Also the translation and mirroring helpers the strategy's guess tests share.
    use super::*;
    use crate::model::clearance::Rect;
    use crate::model::kinematics::State;

    /// The problem seen through x ↦ m ⊙ x + offset (m_i = ±1).
    pub(crate) fn transformed(p: &Problem, m: [f64; 2], offset: [f64; 2]) -> Problem {
        let point = |x: f64, i: usize| m[i] * x + offset[i];
        let state = |x: &State| [[point(x[0][0], 0), point(x[0][1], 1)], [m[0] * x[1][0], m[1] * x[1][1]]];
        let mut q = p.clone();
        q.start = state(&p.start).into();
        q.goal = state(&p.goal).into();
        q.obstacles = p
            .obstacles
            .iter()
            .map(|r| {
                let (a, b) = ([point(r.min[0], 0), point(r.min[1], 1)], [point(r.max[0], 0), point(r.max[1], 1)]);
                Rect { min: [a[0].min(b[0]), a[1].min(b[1])], max: [a[0].max(b[0]), a[1].max(b[1])] }
            })
            .collect();
        q
    }

    /// A stage-major z mapped through the same transform, entry by entry.
    pub(crate) fn transform_z(z: &[f64], n: usize, m: [f64; 2], offset: [f64; 2]) -> Vec<f64> {
        let mut out = z.to_vec();
        for k in 0..=n {
            let i = state_index::<2>(2, k);
            for c in 0..2 {
                out[i + c] = m[c] * z[i + c] + offset[c];
                out[i + 2 + c] = m[c] * z[i + 2 + c];
            }
            if k < n {
                let j = control_index::<2>(2, k);
                for c in 0..2 {
                    out[j + c] = m[c] * z[j + c];
                }
            }
        }
        out
    }

    pub(crate) fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
        assert_eq!(a.len(), b.len(), "{what}");
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= tol * (1.0 + x.abs()), "{what}: entry {i}: {x} vs {y}");
        }
    }

    #[test]
    fn a_route_guess_rolls_out_exactly_within_the_limits_and_follows_the_route() {
        let mut p = Problem::seed();
        p.steps = 40;
        p.limits.max_accel_norm = Some(2.5);
        let route = [[0.0, 0.0], [6.5, 2.2], [10.0, 8.0]];
        let z = route_guess(&p, &route);
        let d = Dynamics::new(2, p.dt);
        for k in 0..p.steps {
            let x: State =
                crate::model::kinematics::state_from_flat(&z[state_index::<2>(2, k)..state_index::<2>(2, k) + 4]);
            let u: [f64; 2] = std::array::from_fn(|i| z[control_index::<2>(2, k) + i]);
            let next: State = crate::model::kinematics::state_from_flat(
                &z[state_index::<2>(2, k + 1)..state_index::<2>(2, k + 1) + 4],
            );
            assert_close(
                next.as_flattened(),
                d.step(&x, &u).as_flattened(),
                1e-12,
                &format!("the dynamics at step {k}"),
            );
            assert!(u.iter().all(|c| c.abs() <= 3.0) && u[0].hypot(u[1]) <= 2.5 + 1e-12, "u_{k} = {u:?}");
        }
        assert_eq!(&z[0..4], p.start.as_flattened());
        // It ends near the goal and at rest, having passed close to the corner (6.5, 2.2).
        let end = state_index::<2>(2, p.steps);
        assert!((z[end] - 10.0).hypot(z[end + 1] - 8.0) < 0.3, "{:?}", &z[end..end + 4]);
        assert!(z[end + 2].hypot(z[end + 3]) < 0.3, "{:?}", &z[end..end + 4]);
        let corner = (0..=p.steps)
            .map(|k| (z[state_index::<2>(2, k)] - 6.5).hypot(z[state_index::<2>(2, k) + 1] - 2.2))
            .fold(f64::INFINITY, f64::min);
        assert!(corner < 0.5, "closest to the corner: {corner}");
    }

    #[test]
    fn the_trapezoid_covers_the_length_within_the_share_of_the_limit() {
        let s = trapezoid(10.0, 10.0, 3.0);
        assert!((s(10.0) - 10.0).abs() < 1e-12 && s(0.0) == 0.0);
        // a = 1.5: cruise v = (15 − √(225 − 60))/2.
        let v = 0.5 * (15.0 - 165f64.sqrt());
        assert!(((s(5.0) - s(4.9)) / 0.1 - v).abs() < 1e-9);
        // Too long to cover at the limit: a triangle at 4·L/T².
        let s = trapezoid(100.0, 5.0, 3.0);
        assert!((s(2.5) - 50.0).abs() < 1e-9 && (s(5.0) - 100.0).abs() < 1e-9);
    }

    #[test]
    fn bang_bang_guess_on_the_seed_is_x_zero_and_plus_then_minus_accel() {
        let p = Problem::seed();
        let z = bang_bang_guess(&p);
        for k in 0..=p.steps {
            assert_eq!(&z[state_index::<2>(2, k)..state_index::<2>(2, k) + 4], &[0.0; 4], "x_{k}");
        }
        for k in 0..p.steps {
            let want = if k < 10 { [1.5, 1.5] } else { [-1.5, -1.5] };
            assert_eq!(&z[control_index::<2>(2, k)..control_index::<2>(2, k) + 2], &want, "u_{k}");
        }
    }

    #[test]
    fn bang_bang_guess_is_invariant_under_translation_and_mirroring() {
        let mut p = Problem::seed();
        p.start = [[1.0, -2.0], [0.5, -0.25]].into();
        for (m, offset) in [
            ([1.0, 1.0], [100.0, -37.5]),
            ([-1.0, 1.0], [0.0, 0.0]),
            ([1.0, -1.0], [3.0, 4.0]),
            ([-1.0, -1.0], [-7.0, 2.0]),
        ] {
            let q = transformed(&p, m, offset);
            let want = transform_z(&bang_bang_guess(&p), p.steps, m, offset);
            assert_close(&bang_bang_guess(&q), &want, 1e-12, &format!("m = {m:?}, offset = {offset:?}"));
        }
        // Every state of the guess is the start state (velocity included).
        let z = bang_bang_guess(&p);
        assert_eq!(&z[state_index::<2>(2, p.steps)..state_index::<2>(2, p.steps) + 4], p.start.as_flattened());
    }
}
