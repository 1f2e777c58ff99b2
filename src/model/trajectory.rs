//! The trajectory in `D` dimensions: N+1 states and N controls stored stage by stage, and the
//! metrics read off it.
//!
//! Layout (shared with the NLP's variable vector, so a solution *is* a trajectory):
//! `[x_0, u_0, x_1, u_1, …, x_{N-1}, u_{N-1}, x_N]`, x the state chain of `order` links ((p, v),
//! (p, v, a) or (p, v, a, j): `state_dim(order, D)` numbers, link by link), u the input (D
//! numbers). The vector's length is (order + 1)·D·N + order·D, so it tells its order
//! ([`order_of`]): a [`Trajectory`] and a [`Stages`] carry no separate model field. Each stage's variables are contiguous, which keeps the KKT
//! matrix block-banded. A [`Trajectory`] holds plain numbers; its readers take the dimension as a
//! parameter (inferred from what they are compared with).

use crate::model::aabb::{Aabb, Segment};
use crate::model::dynamics::Dynamics;
pub use crate::model::kinematics::{CONTROL_DIM, DIM, STATE_DIM};
use crate::model::kinematics::{
    Control, MAX_ORDER, Point, State, distance, position_of, stage_dim, state_dim, state_from_flat, velocity_of,
};
use crate::model::union::Union;

/// Index of x_k's first component (its position's first axis) for a chain of `order` links.
#[inline]
pub const fn state_index<const D: usize>(order: usize, k: usize) -> usize {
    stage_dim(order, D) * k
}

/// Index of u_k's first component.
#[inline]
pub const fn control_index<const D: usize>(order: usize, k: usize) -> usize {
    stage_dim(order, D) * k + state_dim(order, D)
}

/// Number of variables for a horizon of `steps` intervals: `stage_dim`·N + `state_dim` (with
/// the double integrator 6N + 4 in the plane, 9N + 6 in space).
#[inline]
pub const fn variable_count<const D: usize>(order: usize, steps: usize) -> usize {
    stage_dim(order, D) * steps + state_dim(order, D)
}

/// The order of the chain a stage vector of `len` numbers over `steps` intervals lays out
/// (None when no order from 1 to `MAX_ORDER` gives that length).
pub const fn order_of<const D: usize>(steps: usize, len: usize) -> Option<usize> {
    let mut order = 1;
    while order <= MAX_ORDER {
        if variable_count::<D>(order, steps) == len {
            return Some(order);
        }
        order += 1;
    }
    None
}

/// A borrowed stage-major vector of states and controls (the solver's iterate, or a trajectory).
#[derive(Debug, Clone, Copy)]
pub struct Stages<'a, const D: usize = DIM> {
    steps: usize,
    order: usize,
    z: &'a [f64],
}

impl<'a, const D: usize> Stages<'a, D> {
    /// `z` must hold exactly `variable_count::<D>(order, steps)` numbers for some order.
    pub fn new(steps: usize, z: &'a [f64]) -> Stages<'a, D> {
        let order = order_of::<D>(steps, z.len()).expect("stage vector length");
        Stages { steps, order, z }
    }

    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Links of the state chain.
    pub fn order(&self) -> usize {
        self.order
    }

    #[inline]
    pub fn state(&self, k: usize) -> State<D> {
        let i = state_index::<D>(self.order, k);
        state_from_flat(&self.z[i..i + state_dim(self.order, D)])
    }

    #[inline]
    pub fn position(&self, k: usize) -> Point<D> {
        self.link(k, 0)
    }

    #[inline]
    pub fn velocity(&self, k: usize) -> Point<D> {
        self.link(k, 1)
    }

    /// Link r of x_k (0: position, 1: velocity, 2: acceleration, 3: jerk).
    #[inline]
    pub fn link(&self, k: usize, r: usize) -> [f64; D] {
        debug_assert!(r < self.order);
        let i = state_index::<D>(self.order, k) + r * D;
        std::array::from_fn(|c| self.z[i + c])
    }

    #[inline]
    pub fn control(&self, k: usize) -> Control<D> {
        let i = control_index::<D>(self.order, k);
        std::array::from_fn(|c| self.z[i + c])
    }
}

/// A solved (or failed) trajectory that owns its numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub steps: usize,
    pub dt: f64,
    /// Stage-major values, `variable_count::<D>(order, steps)` long for a D-dimensional problem
    /// (its length tells the order: [`order_of`]).
    pub z: Vec<f64>,
    /// The length of each interval of a free-time plan (`horizon.free_time`, N numbers); empty
    /// on the fixed grid, where every interval is `dt` long.
    pub intervals: Vec<f64>,
}

impl Trajectory {
    pub fn stages<const D: usize>(&self) -> Stages<'_, D> {
        Stages::new(self.steps, &self.z)
    }

    /// Links of the state chain (2: the double integrator).
    pub fn order<const D: usize>(&self) -> usize {
        self.stages::<D>().order()
    }

    /// Link r (0 position, 1 velocity, …) at time `tau` into interval k, by the chain's exact
    /// motion (`kinematics::link_after`; the double integrator's closed forms for it).
    pub fn link_at<const D: usize>(&self, k: usize, r: usize, tau: f64) -> [f64; D] {
        let z = self.stages::<D>();
        let (x, u) = (z.state(k), z.control(k));
        match (x.order(), r) {
            (2, 0) => crate::model::kinematics::position_after(x[0], x[1], u, tau),
            (2, 1) => crate::model::kinematics::velocity_after(x[1], u, tau),
            _ => crate::model::kinematics::link_after(&x, &u, r, tau),
        }
    }

    /// Interval k as a polynomial piece of the union's path type: position coefficients
    /// p_k, v_k, a_k/2, … (x_{k,r}/r! and u_k/order!) for τ ∈ [0, h_k] (the interval's length), in any order (the
    /// double integrator's pieces are [`crate::model::union::Piece::constant_acceleration`]'s
    /// with zero higher coefficients).
    pub fn polynomial<const D: usize>(&self, k: usize) -> crate::model::union::Piece<D, { MAX_ORDER + 1 }> {
        let z = self.stages::<D>();
        polynomial_piece(&z.state(k), &z.control(k), self.interval(k))
    }

    /// Time of knot k; k·dt exactly as the CSV's `t` column states it (on a free-time plan the
    /// sum of the lengths of the intervals before it, from +0.0: an empty f64 sum is −0.0,
    /// which the CSV would write as t = -0.0 at k = 0).
    pub fn time(&self, k: usize) -> f64 {
        if self.intervals.is_empty() { k as f64 * self.dt } else { self.intervals[..k].iter().fold(0.0, |t, h| t + h) }
    }

    /// Length of interval k, s.
    #[inline]
    pub fn interval(&self, k: usize) -> f64 {
        if self.intervals.is_empty() { self.dt } else { self.intervals[k] }
    }

    /// The total duration t_N, s.
    pub fn duration(&self) -> f64 {
        self.time(self.steps)
    }

    /// |p_N − p_goal| in metres.
    pub fn terminal_position_error<const D: usize>(&self, goal: &State<D>) -> f64 {
        distance(position_of(&self.stages::<D>().state(self.steps)), position_of(goal))
    }

    /// |v_N − v_goal| in metres per second.
    pub fn terminal_velocity_error<const D: usize>(&self, goal: &State<D>) -> f64 {
        distance(velocity_of(&self.stages::<D>().state(self.steps)), velocity_of(goal))
    }

    /// Smallest signed distance from any knot p_0..p_N to the union of the obstacles (negative =
    /// depth inside it, also on a face two obstacles share); `None` without obstacles.
    pub fn knot_clearance<const D: usize>(&self, obstacles: &[Aabb<D>]) -> Option<f64> {
        self.knot_clearance_to(&Union::new(obstacles))
    }

    /// [`Trajectory::knot_clearance`] for a prepared obstacle set.
    pub fn knot_clearance_to<const D: usize>(&self, obstacles: &Union<D>) -> Option<f64> {
        if obstacles.is_empty() {
            return None;
        }
        let stages = self.stages::<D>();
        (0..=self.steps).map(|k| obstacles.signed_distance(stages.position(k))).reduce(f64::min)
    }
}

/// The closest approach of the exact continuous path to one obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleClearance<const D: usize = DIM> {
    pub obstacle: usize,
    /// Minimum signed distance over the whole path, m (negative = penetration depth).
    pub distance: f64,
    /// The interval k in which it occurs (on [t_k, t_{k+1}]).
    pub segment: usize,
    /// The time at which it occurs, s.
    pub time: f64,
    /// Where it occurs.
    pub position: Point<D>,
    /// `distance` is the minimum to the union's tolerance (`model::union::tolerance`), not only a
    /// certified lower bound on it.
    pub exact: bool,
}

impl<const D: usize> ObstacleClearance<D> {
    /// The closest of a [`Trajectory::path_clearance`] list: the smallest distance (NaN never
    /// is), the first obstacle on ties; `None` for an empty list (no obstacles).
    pub fn closest(per_obstacle: &[ObstacleClearance<D>]) -> Option<ObstacleClearance<D>> {
        per_obstacle
            .iter()
            .copied()
            .reduce(|best, c| if c.distance < best.distance || best.distance.is_nan() { c } else { best })
    }
}

impl Trajectory {
    /// Interval k as an exact constant-acceleration segment.
    pub fn segment<const D: usize>(&self, k: usize) -> Segment<D> {
        let z = self.stages::<D>();
        let x = z.state(k);
        debug_assert_eq!(z.order(), 2, "a constant-acceleration segment of the double integrator");
        Segment { p0: position_of(&x), v0: velocity_of(&x), accel: z.control(k), duration: self.interval(k) }
    }
}

/// The piece of the chain `x` under the constant input `u` for `dt` seconds: position
/// coefficients x_r/r! (r < order), u/order!, zero above.
pub fn polynomial_piece<const D: usize>(
    x: &State<D>,
    u: &Control<D>,
    dt: f64,
) -> crate::model::union::Piece<D, { MAX_ORDER + 1 }> {
    let order = x.order();
    let factorial = |m: usize| (1..=m).map(|i| i as f64).product::<f64>();
    let coefficients = std::array::from_fn(|m| {
        if m < order {
            std::array::from_fn(|i| x[m][i] / factorial(m))
        } else if m == order {
            std::array::from_fn(|i| u[i] / factorial(m))
        } else {
            [0.0; D]
        }
    });
    crate::model::union::Piece { coefficients, duration: dt }
}

/// The roll-out: overwrites the states of the stage-major `z` (`variable_count::<D>(order, steps)`
/// long) with x_0 = `start` and x_{k+1} = A x_k + B u_k (`dynamics`) under the controls u_k
/// already in `z`, which it leaves as they are. The one definition of a dynamically feasible
/// trajectory from its controls (single shooting's objective, the re-roll of a converged
/// multiple-shooting solution); allocates nothing, so Ipopt's callbacks may call it.
pub fn roll_out<const D: usize>(dynamics: &Dynamics<D>, start: &State<D>, steps: usize, z: &mut [f64]) {
    let order = dynamics.order();
    assert_eq!(z.len(), variable_count::<D>(order, steps), "stage vector length");
    let n = state_dim(order, D);
    let mut x = start.with_order(order);
    z[state_index::<D>(order, 0)..state_index::<D>(order, 0) + n].copy_from_slice(x.as_flattened());
    for k in 0..steps {
        let j = control_index::<D>(order, k);
        let u: Control<D> = std::array::from_fn(|c| z[j + c]);
        x = dynamics.step(&x, &u);
        z[state_index::<D>(order, k + 1)..state_index::<D>(order, k + 1) + n].copy_from_slice(x.as_flattened());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_helpers_lay_out_x0_u0_x1_u1_and_end_with_x_n() {
        // Hand-written layout for N = 2: x_0 = 0..4, u_0 = 4..6, x_1 = 6..10, u_1 = 10..12, x_2 = 12..16.
        assert_eq!(
            [
                state_index::<2>(2, 0),
                control_index::<2>(2, 0),
                state_index::<2>(2, 1),
                control_index::<2>(2, 1),
                state_index::<2>(2, 2)
            ],
            [0, 4, 6, 10, 12]
        );
        assert_eq!([variable_count::<2>(2, 0), variable_count::<2>(2, 1), variable_count::<2>(2, 2)], [4, 10, 16]);
        // Every variable belongs to exactly one state or control, for several horizons.
        for n in 0..5 {
            let mut owner = vec![0; variable_count::<2>(2, n)];
            for k in 0..=n {
                (0..STATE_DIM).for_each(|c| owner[state_index::<2>(2, k) + c] += 1);
            }
            for k in 0..n {
                (0..CONTROL_DIM).for_each(|c| owner[control_index::<2>(2, k) + c] += 1);
            }
            assert!(owner.iter().all(|&o| o == 1), "N = {n}: {owner:?}");
        }
    }

    #[test]
    fn stages_read_states_positions_and_controls() {
        let z: Vec<f64> = (0..variable_count::<2>(2, 2)).map(|i| i as f64).collect();
        let stages = Stages::<2>::new(2, &z);
        assert_eq!(stages.steps(), 2);
        assert_eq!(stages.state(1), [[6.0, 7.0], [8.0, 9.0]].into());
        assert_eq!(stages.position(2), [12.0, 13.0]);
        assert_eq!(stages.control(1), [10.0, 11.0]);
        assert_eq!(stages.control(0), [4.0, 5.0]);
    }

    #[test]
    #[should_panic(expected = "stage vector length")]
    fn stages_refuse_a_vector_of_the_wrong_length() {
        Stages::<2>::new(2, &[0.0; 15]);
    }

    #[test]
    fn terminal_errors_are_distances_of_position_and_velocity() {
        // x_1 = (3, 4, 6, 8) against the goal (0, 0, 0, 0): 3-4-5 and 6-8-10 triangles.
        let t = Trajectory {
            steps: 1,
            dt: 0.5,
            z: vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 3.0, 4.0, 6.0, 8.0],
            intervals: Vec::new(),
        };
        assert_eq!(t.terminal_position_error(&State::from([[0.0; 2]; 2])), 5.0);
        assert_eq!(t.terminal_velocity_error(&State::from([[0.0; 2]; 2])), 10.0);
        assert_eq!(t.terminal_position_error(&State::from([[3.0, 4.0], [0.0, 0.0]])), 0.0);
        assert_eq!(t.terminal_velocity_error(&State::from([[9.0, 9.0], [6.0, 8.0]])), 0.0);
        assert_eq!(t.time(1), 0.5);
    }

    #[test]
    fn a_segment_ends_at_the_next_knot_of_an_exact_rollout() {
        let dt = 0.3;
        let dynamics = Dynamics::new(2, dt);
        let (x0, u0): (State, _) = ([[1.0, -2.0], [0.5, 3.0]].into(), [2.0, -1.0]);
        let x1 = dynamics.step(&x0, &u0);
        let z: Vec<f64> = x0.as_flattened().iter().chain(&u0).chain(x1.as_flattened()).copied().collect();
        let t = Trajectory { steps: 1, dt, z, intervals: Vec::new() };
        let seg = t.segment(0);
        assert_eq!((seg.p0, seg.v0, seg.accel, seg.duration), ([1.0, -2.0], [0.5, 3.0], u0, dt));
        let end = seg.position(dt);
        assert!((end[0] - x1[0][0]).abs() < 1e-15 && (end[1] - x1[0][1]).abs() < 1e-15, "{end:?} vs {x1:?}");
    }

    #[test]
    fn closest_is_the_smallest_distance_first_obstacle_on_ties_and_never_nan() {
        let c = |obstacle: usize, distance: f64| ObstacleClearance {
            obstacle,
            distance,
            segment: obstacle,
            time: 0.0,
            position: [0.0; DIM],
            exact: true,
        };
        assert_eq!(ObstacleClearance::<2>::closest(&[]), None);
        assert_eq!(ObstacleClearance::closest(&[c(0, 2.0), c(1, -1.0), c(2, 0.5)]).unwrap().obstacle, 1);
        assert_eq!(ObstacleClearance::closest(&[c(0, 1.0), c(1, 0.5), c(2, 0.5)]).unwrap().obstacle, 1);
        assert_eq!(ObstacleClearance::closest(&[c(0, f64::NAN), c(1, 3.0), c(2, f64::NAN)]).unwrap().obstacle, 1);
        assert!(ObstacleClearance::closest(&[c(0, f64::NAN)]).unwrap().distance.is_nan());
    }

    #[test]
    fn path_clearance_sees_between_knots_what_knot_clearance_misses() {
        // Knots at x = 0 and x = 2, the thin box straddles x = 1 between them: the path
        // x(τ) = ½·4·τ² (dt = 1) crosses its centre x = 1 at τ = √½.
        let obstacles = [crate::model::clearance::Rect { min: [0.9, -0.5], max: [1.1, 0.5] }];
        let t = Trajectory {
            steps: 1,
            dt: 1.0,
            z: vec![0.0, 0.0, 0.0, 0.0, 4.0, 0.0, 2.0, 0.0, 4.0, 0.0],
            intervals: Vec::new(),
        };
        assert!((t.knot_clearance(&obstacles).unwrap() - 0.9).abs() < 1e-15);
        let per = t.path_clearance(&obstacles);
        assert_eq!(per.len(), 1);
        // Deepest inside: the box's half-height 0.5 against its half-width 0.1 → depth 0.1 at x = 1.
        assert!((per[0].distance + 0.1).abs() < 1e-12, "{per:?}");
        assert!((per[0].position[0] - 1.0).abs() < 1e-9 && per[0].position[1] == 0.0, "{per:?}");
        assert!((per[0].time - 0.5f64.sqrt()).abs() < 1e-9, "{per:?}");
        assert_eq!(t.knot_clearance::<2>(&[]), None);
        assert!(t.path_clearance::<2>(&[]).is_empty());
    }

    /// Against the kinematics summed by hand (p += v dt + ½ u dt², v += u dt), not through A and B.
    #[test]
    fn roll_out_follows_the_kinematics_from_the_start_and_keeps_the_controls() {
        let (dt, steps) = (0.3, 7);
        let start: State = [[1.0, -2.0], [0.5, 3.0]].into();
        let mut z = vec![f64::NAN; variable_count::<2>(2, steps)];
        let controls: Vec<Control> = (0..steps).map(|k| [k as f64 - 3.0, 0.5 * (k % 3) as f64 - 0.4]).collect();
        for (k, u) in controls.iter().enumerate() {
            z[control_index::<2>(2, k)..control_index::<2>(2, k) + CONTROL_DIM].copy_from_slice(u);
        }
        roll_out(&Dynamics::new(2, dt), &start, steps, &mut z);
        let (mut p, mut v) = (start[0], start[1]);
        for k in 0..=steps {
            let want = [p[0], p[1], v[0], v[1]];
            for (i, w) in want.iter().enumerate() {
                assert!(
                    (z[state_index::<2>(2, k) + i] - w).abs() < 1e-12,
                    "x_{k}[{i}]: {} vs {w}",
                    z[state_index::<2>(2, k) + i]
                );
            }
            if k < steps {
                assert_eq!(
                    &z[control_index::<2>(2, k)..control_index::<2>(2, k) + CONTROL_DIM],
                    &controls[k],
                    "u_{k} unchanged"
                );
                for c in 0..2 {
                    p[c] += v[c] * dt + 0.5 * controls[k][c] * dt * dt;
                    v[c] += controls[k][c] * dt;
                }
            }
        }
    }
}
