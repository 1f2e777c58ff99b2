//! The trajectory: N+1 states and N controls stored stage by stage, and the metrics read off it.
//!
//! Layout (shared with the NLP's variable vector, so a solution *is* a trajectory):
//! `[x_0, u_0, x_1, u_1, …, x_{N-1}, u_{N-1}, x_N]`, x = (px, py, vx, vy), u = (ax, ay).
//! Each stage's variables are contiguous, which keeps the KKT matrix block-banded.

use crate::clearance::{Rect, signed_distance};

pub const STATE_DIM: usize = 4;
pub const CONTROL_DIM: usize = 2;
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

/// Number of variables for a horizon of `steps` intervals: 6N + 4.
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
    pub fn state(&self, k: usize) -> [f64; 4] {
        let i = state_index(k);
        [self.z[i], self.z[i + 1], self.z[i + 2], self.z[i + 3]]
    }

    #[inline]
    pub fn position(&self, k: usize) -> [f64; 2] {
        let i = state_index(k);
        [self.z[i], self.z[i + 1]]
    }

    #[inline]
    pub fn control(&self, k: usize) -> [f64; 2] {
        let i = control_index(k);
        [self.z[i], self.z[i + 1]]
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
    pub fn terminal_position_error(&self, goal: &[f64; 4]) -> f64 {
        let x = self.stages().state(self.steps);
        (x[0] - goal[0]).hypot(x[1] - goal[1])
    }

    /// |v_N − v_goal| in metres per second.
    pub fn terminal_velocity_error(&self, goal: &[f64; 4]) -> f64 {
        let x = self.stages().state(self.steps);
        (x[2] - goal[2]).hypot(x[3] - goal[3])
    }

    /// Smallest signed distance from any knot p_0..p_N to any obstacle (negative = inside);
    /// `None` without obstacles.
    pub fn knot_clearance(&self, obstacles: &[Rect]) -> Option<f64> {
        let stages = self.stages();
        (0..=self.steps)
            .flat_map(|k| obstacles.iter().map(move |r| signed_distance(stages.position(k), r)))
            .reduce(f64::min)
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
    pub position: [f64; 2],
}

impl Trajectory {
    /// Interval k as an exact constant-acceleration segment.
    pub fn segment(&self, k: usize) -> crate::clearance::Segment {
        let z = self.stages();
        let x = z.state(k);
        crate::clearance::Segment { p0: [x[0], x[1]], v0: [x[2], x[3]], accel: z.control(k), duration: self.dt }
    }

    /// For every obstacle, the exact minimum signed distance of the continuous path
    /// p(t_k + τ) = p_k + v_k τ + ½ u_k τ² over all intervals (not only at the knots).
    pub fn path_clearance(&self, obstacles: &[Rect]) -> Vec<ObstacleClearance> {
        obstacles
            .iter()
            .enumerate()
            .map(|(o, rect)| {
                let mut best = ObstacleClearance { obstacle: o, distance: f64::INFINITY, segment: 0, time: 0.0, position: [0.0; 2] };
                for k in 0..self.steps {
                    let seg = self.segment(k);
                    let c = crate::clearance::segment_clearance(&seg, rect);
                    if c.distance < best.distance {
                        best = ObstacleClearance {
                            obstacle: o,
                            distance: c.distance,
                            segment: k,
                            time: self.time(k) + c.tau,
                            position: seg.position(c.tau),
                        };
                    }
                }
                best
            })
            .collect()
    }
}

/// The smallest distance in a `path_clearance` list; `None` without obstacles.
pub fn min_clearance(per_obstacle: &[ObstacleClearance]) -> Option<f64> {
    per_obstacle.iter().map(|c| c.distance).reduce(f64::min)
}
