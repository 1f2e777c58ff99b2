//! The tour of a problem with waypoints (start → waypoints → goal) in any dimension: its points
//! and knots, each leg between two of them as a problem of its own, and the starting point that
//! follows the legs in time (the seed guess routed through the waypoints in order).

use crate::model::kinematics::{Point, State, Vector};
use crate::model::problem::Problem;

impl<const D: usize> Problem<D> {
    /// The tour's fixed points and their knots: (knot, position, velocity if pinned) of the start,
    /// each waypoint, the goal (its velocity pinned: the goal's state is the target).
    pub fn tour_points(&self) -> Vec<(usize, Point<D>, Option<Vector<D>>)> {
        let mut points = vec![(0, self.start[0], Some(self.start[1]))];
        points.extend(self.waypoints.iter().map(|w| (w.step, w.position, w.velocity)));
        points.push((self.steps, self.goal[0], Some(self.goal[1])));
        points
    }

    /// Leg `i` of the tour (between tour point i and i + 1) as a problem of its own: from rest (or
    /// the pinned velocity) at the first point to the second over their knots, without waypoints or
    /// a starting trajectory. A waypoint without a velocity is entered and left at rest here.
    pub fn leg(&self, i: usize) -> Problem<D> {
        let points = self.tour_points();
        let ((k0, p0, v0), (k1, p1, v1)) = (points[i], points[i + 1]);
        Problem {
            steps: k1 - k0,
            start: State::from([p0, v0.unwrap_or([0.0; D])]).with_order(self.order()),
            goal: State::from([p1, v1.unwrap_or([0.0; D])]).with_order(self.order()),
            waypoints: Vec::new(),
            initial_trajectory: None,
            ..self.clone()
        }
    }
}

/// A starting trajectory through the tour's waypoints: the stage-major vectors `legs[i]` of the
/// leg problems ([`Problem::leg`]) give target positions q_k (leg i's knot j is the tour's knot
/// k_i + j, each waypoint's knot its exact position), which `guess::track` follows with controls
/// consistent with the dynamics from the start state.
pub fn tour_guess<const D: usize>(problem: &Problem<D>, legs: &[Vec<f64>]) -> Vec<f64> {
    use crate::model::trajectory::Stages;
    let points = problem.tour_points();
    assert_eq!(legs.len() + 1, points.len(), "one guess per leg");
    let mut q: Vec<Point<D>> = Vec::with_capacity(problem.steps + 1);
    let mut w: Vec<Vector<D>> = Vec::with_capacity(problem.steps + 1);
    for (i, z) in legs.iter().enumerate() {
        let (k0, k1) = (points[i].0, points[i + 1].0);
        let stages = Stages::<D>::new(k1 - k0, z);
        let first = if i == 0 { 0 } else { 1 };
        for j in first..=k1 - k0 {
            let mut p = stages.position(j);
            let mut v = stages.velocity(j);
            if j == k1 - k0 {
                p = points[i + 1].1;
                if let Some(pinned) = points[i + 1].2 {
                    v = pinned;
                }
            }
            q.push(p);
            w.push(v);
        }
    }
    crate::model::guess::track(problem, &q, |k| w[k])
}

/// The straight-line tour guess: each leg's seed guess replaced by the straight segment between
/// its points at constant speed (the seed guess routed through the waypoints in order).
pub fn straight_tour_guess<const D: usize>(problem: &Problem<D>) -> Vec<f64> {
    use crate::model::trajectory::{state_index, variable_count};
    // Guesses are in the double integrator's layout (`guess::lift` gives a higher order its own).
    let order = 2;
    let points = problem.tour_points();
    let legs: Vec<Vec<f64>> = points
        .windows(2)
        .map(|pair| {
            let ((k0, a, _), (k1, b, _)) = (pair[0], pair[1]);
            let n = k1 - k0;
            let mut z = vec![0.0; variable_count::<D>(order, n)];
            let leg_time = n as f64 * problem.dt;
            for j in 0..=n {
                let f = j as f64 / n as f64;
                let i = state_index::<D>(order, j);
                for c in 0..D {
                    z[i + c] = a[c] + f * (b[c] - a[c]);
                    z[i + D + c] = (b[c] - a[c]) / leg_time;
                }
            }
            z
        })
        .collect();
    tour_guess(problem, &legs)
}
