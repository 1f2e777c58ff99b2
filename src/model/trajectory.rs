//! The trajectory: N+1 states and N controls stored stage by stage, and the metrics read off it.
//!
//! Layout (shared with the NLP's variable vector, so a solution *is* a trajectory):
//! `[x_0, u_0, x_1, u_1, …, x_{N-1}, u_{N-1}, x_N]`, x = (px, py, vx, vy), u = (ax, ay).
//! Each stage's variables are contiguous, which keeps the KKT matrix block-banded.

use crate::model::clearance::{ClearanceScratch, Obstacles, Rect, SegmentClearance};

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
    pub position: [f64; 2],
}

impl Trajectory {
    /// Interval k as an exact constant-acceleration segment.
    pub fn segment(&self, k: usize) -> crate::model::clearance::Segment {
        let z = self.stages();
        let x = z.state(k);
        crate::model::clearance::Segment { p0: [x[0], x[1]], v0: [x[2], x[3]], accel: z.control(k), duration: self.dt }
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
                position: [0.0; 2],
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

/// The smallest distance in a `path_clearance` list; `None` without obstacles.
pub fn min_clearance(per_obstacle: &[ObstacleClearance]) -> Option<f64> {
    per_obstacle.iter().map(|c| c.distance).reduce(f64::min)
}
