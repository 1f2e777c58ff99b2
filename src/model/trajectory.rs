//! The trajectory: N+1 states and N controls stored stage by stage, and the metrics read off it.
//!
//! Layout (shared with the NLP's variable vector, so a solution *is* a trajectory):
//! `[x_0, u_0, x_1, u_1, …, x_{N-1}, u_{N-1}, x_N]`, x = (px, py, vx, vy), u = (ax, ay).
//! Each stage's variables are contiguous, which keeps the KKT matrix block-banded.

use crate::model::clearance::{ClearanceScratch, Obstacles, Rect, Segment, SegmentClearance};
pub use crate::model::kinematics::{CONTROL_DIM, DIM, STATE_DIM};
use crate::model::kinematics::{Control, POSITION, Point, State, position_of, velocity_of};

/// Variables of one stage: x_k then u_k.
pub const STAGE_DIM: usize = STATE_DIM + CONTROL_DIM;

/// Index of x_k's first component (px_k).
#[inline]
pub const fn state_index(k: usize) -> usize {
    STAGE_DIM * k
}

/// Index of u_k's first component (ax_k).
#[inline]
pub const fn control_index(k: usize) -> usize {
    STAGE_DIM * k + STATE_DIM
}

/// Number of variables for a horizon of `steps` intervals: 6N + 4 (`STAGE_DIM`·N + `STATE_DIM`).
#[inline]
pub const fn variable_count(steps: usize) -> usize {
    STAGE_DIM * steps + STATE_DIM
}

/// A borrowed stage-major vector of states and controls (the solver's iterate, or a trajectory).
#[derive(Debug, Clone, Copy)]
pub struct Stages<'a> {
    steps: usize,
    z: &'a [f64],
}

impl<'a> Stages<'a> {
    /// `z` must hold exactly `variable_count(steps)` numbers.
    pub fn new(steps: usize, z: &'a [f64]) -> Stages<'a> {
        assert_eq!(z.len(), variable_count(steps), "stage vector length");
        Stages { steps, z }
    }

    pub fn steps(&self) -> usize {
        self.steps
    }

    #[inline]
    pub fn state(&self, k: usize) -> State {
        let i = state_index(k);
        std::array::from_fn(|c| self.z[i + c])
    }

    #[inline]
    pub fn position(&self, k: usize) -> Point {
        let i = state_index(k) + POSITION;
        std::array::from_fn(|c| self.z[i + c])
    }

    #[inline]
    pub fn control(&self, k: usize) -> Control {
        let i = control_index(k);
        std::array::from_fn(|c| self.z[i + c])
    }
}

/// A solved (or failed) trajectory that owns its numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub steps: usize,
    pub dt: f64,
    /// Stage-major values, `variable_count(steps)` long.
    pub z: Vec<f64>,
}

impl Trajectory {
    pub fn stages(&self) -> Stages<'_> {
        Stages::new(self.steps, &self.z)
    }

    /// Time of knot k; k·dt exactly as the CSV's `t` column states it.
    pub fn time(&self, k: usize) -> f64 {
        k as f64 * self.dt
    }

    /// |p_N − p_goal| in metres.
    pub fn terminal_position_error(&self, goal: &State) -> f64 {
        let (p, g) = (position_of(&self.stages().state(self.steps)), position_of(goal));
        (p[0] - g[0]).hypot(p[1] - g[1])
    }

    /// |v_N − v_goal| in metres per second.
    pub fn terminal_velocity_error(&self, goal: &State) -> f64 {
        let (v, g) = (velocity_of(&self.stages().state(self.steps)), velocity_of(goal));
        (v[0] - g[0]).hypot(v[1] - g[1])
    }

    /// Smallest signed distance from any knot p_0..p_N to the union of the obstacles (negative =
    /// depth inside it, also on a face two obstacles share); `None` without obstacles.
    pub fn knot_clearance(&self, obstacles: &[Rect]) -> Option<f64> {
        self.knot_clearance_to(&Obstacles::new(obstacles))
    }

    /// [`Trajectory::knot_clearance`] for a prepared obstacle set.
    pub fn knot_clearance_to(&self, obstacles: &Obstacles) -> Option<f64> {
        if obstacles.is_empty() {
            return None;
        }
        let stages = self.stages();
        (0..=self.steps).map(|k| obstacles.signed_distance(stages.position(k))).reduce(f64::min)
    }
}

/// The closest approach of the exact continuous path to one obstacle.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ObstacleClearance {
    pub obstacle: usize,
    /// Minimum signed distance over the whole path, m (negative = penetration depth).
    pub distance: f64,
    /// The interval k in which it occurs (on [t_k, t_{k+1}]).
    pub segment: usize,
    /// The time at which it occurs, s.
    pub time: f64,
    /// Where it occurs.
    pub position: Point,
}

impl ObstacleClearance {
    /// The closest of a [`Trajectory::path_clearance`] list: the smallest distance (NaN never
    /// is), the first obstacle on ties; `None` for an empty list (no obstacles).
    pub fn closest(per_obstacle: &[ObstacleClearance]) -> Option<ObstacleClearance> {
        per_obstacle
            .iter()
            .copied()
            .reduce(|best, c| if c.distance < best.distance || best.distance.is_nan() { c } else { best })
    }
}

impl Trajectory {
    /// Interval k as an exact constant-acceleration segment.
    pub fn segment(&self, k: usize) -> Segment {
        let z = self.stages();
        let x = z.state(k);
        Segment { p0: position_of(&x), v0: velocity_of(&x), accel: z.control(k), duration: self.dt }
    }

    /// For every obstacle i, the exact minimum over all intervals of the continuous path
    /// p(t_k + τ) = p_k + v_k τ + ½ u_k τ² (not only at the knots) of its clearance c_i: the
    /// distance to obstacle i outside it, minus the depth below the boundary of the union of
    /// all obstacles inside it (`Obstacles::obstacle_distance`). The smallest of these is the
    /// exact signed distance of the path to the union.
    pub fn path_clearance(&self, obstacles: &[Rect]) -> Vec<ObstacleClearance> {
        self.path_clearance_to(&Obstacles::new(obstacles))
    }

    /// [`Trajectory::path_clearance`] for a prepared obstacle set.
    pub fn path_clearance_to(&self, obstacles: &Obstacles) -> Vec<ObstacleClearance> {
        let n = obstacles.len();
        let mut best: Vec<ObstacleClearance> = (0..n)
            .map(|o| ObstacleClearance {
                obstacle: o,
                distance: f64::INFINITY,
                segment: 0,
                time: 0.0,
                position: [0.0; DIM],
            })
            .collect();
        let mut per_segment = vec![SegmentClearance { distance: f64::INFINITY, tau: 0.0 }; n];
        let mut scratch = ClearanceScratch::default();
        for k in 0..self.steps {
            let seg = self.segment(k);
            obstacles.segment_clearances(&seg, &mut scratch, &mut per_segment);
            for (b, c) in best.iter_mut().zip(&per_segment) {
                if c.distance < b.distance {
                    *b = ObstacleClearance {
                        obstacle: b.obstacle,
                        distance: c.distance,
                        segment: k,
                        time: self.time(k) + c.tau,
                        position: seg.position(c.tau),
                    };
                }
            }
        }
        best
    }
}
