//! The vehicle's body and the room it flies in, in any dimension `D`: `vehicle.radius` (the body
//! is the ball of radius r around the planned point) and `[workspace]` (an axis-aligned box the
//! whole body stays inside), and what is measured against them on the exact continuous path.
//!
//! - The body's clearance to the obstacles is the point's signed distance to their union minus r
//!   (exact: the distance from a ball to a set is the distance from its centre minus its radius).
//! - The penalty sees every box grown by r (`cost`), so it pushes the body, not the point, out.
//! - The body stays inside the workspace exactly when the centre stays inside the workspace
//!   shrunk by r on every side ([`Workspace::for_centre`]). Each step of the double integrator
//!   is a quadratic per axis whose Bézier control points are p_k, p_k + v_k·dt/2 and p_{k+1};
//!   by the convex hull property the piece stays in a box whenever its three control points do,
//!   which is what the transcriptions constrain (linear in the variables). The distance to the
//!   walls over the path ([`Problem::workspace_clearance`]) is measured exactly, per axis from
//!   the quadratic's extremes on each step.

use crate::model::aabb::Aabb;
use crate::model::problem::Problem;
pub use crate::model::room::Workspace;
use crate::model::trajectory::{control_index, state_index};

/// How far outside the (shrunk) workspace a path may reach and still count as inside it, m:
/// the transcriptions' bounds hold to Ipopt's bound relaxation (1e-8 relative) and the states
/// are re-rolled from the returned controls, which moves them by about as much.
pub const WORKSPACE_TOLERANCE: f64 = 1e-6;

/// The smallest range of the quadratic x(τ) = p + vτ + ½aτ² over τ ∈ [0, dt]: (lowest value and
/// where, highest value and where), the ends and the vertex τ = −v/a when it lies inside.
fn quadratic_range(p: f64, v: f64, a: f64, dt: f64) -> ((f64, f64), (f64, f64)) {
    let at = |t: f64| p + t * (v + 0.5 * a * t);
    let mut candidates = vec![(at(0.0), 0.0), (at(dt), dt)];
    if a != 0.0 {
        let t = -v / a;
        if t > 0.0 && t < dt {
            candidates.push((at(t), t));
        }
    }
    let low = candidates.iter().copied().fold((f64::INFINITY, 0.0), |b, c| if c.0 < b.0 { c } else { b });
    let high = candidates.iter().copied().fold((f64::NEG_INFINITY, 0.0), |b, c| if c.0 > b.0 { c } else { b });
    (low, high)
}

/// The body's closest approach to the workspace's walls over the exact path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallClearance<const D: usize> {
    /// The smallest distance from the body (the ball of radius `vehicle.radius`) to a wall, m:
    /// negative when the body leaves the workspace. Exact (closed form per step and axis).
    pub distance: f64,
    pub time: f64,
    pub position: [f64; D],
}

impl<const D: usize> WallClearance<D> {
    /// The body stays inside the workspace (to [`WORKSPACE_TOLERANCE`]).
    pub fn inside(&self) -> bool {
        self.distance >= -WORKSPACE_TOLERANCE
    }
}

impl<const D: usize> Problem<D> {
    /// The body's clearance from a distance measured from its centre: `d − vehicle.radius`.
    pub fn body(&self, centre_distance: f64) -> f64 {
        centre_distance - self.vehicle_radius
    }

    /// The box the centre stays in: the workspace shrunk by the radius (None without a workspace,
    /// or when nothing is left of it, which the config refuses).
    pub fn centre_bounds(&self) -> Option<Aabb<D>> {
        self.workspace.and_then(|w| w.for_centre(self.vehicle_radius))
    }

    /// The smallest distance from the body to the workspace's walls over the exact continuous
    /// path of the stage vector `z`, and where (None without a workspace).
    pub fn workspace_clearance(&self, z: &[f64]) -> Option<WallClearance<D>> {
        self.workspace_clearance_timed(z, &[])
    }

    /// [`Self::workspace_clearance`] with step k lasting `intervals[k]` (a free-time plan's
    /// allocated lengths; empty: every step `dt`).
    pub fn workspace_clearance_timed(&self, z: &[f64], intervals: &[f64]) -> Option<WallClearance<D>> {
        let w = self.workspace?;
        let length = |k: usize| if intervals.is_empty() { self.dt } else { intervals[k] };
        let knot_time = |k: usize| {
            if intervals.is_empty() { k as f64 * self.dt } else { intervals[..k].iter().fold(0.0, |t, h| t + h) }
        };
        let mut best = WallClearance { distance: f64::INFINITY, time: 0.0, position: self.start[0] };
        let mut consider = |d: f64, k: usize, tau: f64| {
            let d = d - self.vehicle_radius;
            if d < best.distance || d.is_nan() {
                best = WallClearance { distance: d, time: knot_time(k) + tau, position: self.motion_at(z, k, tau).0 };
            }
        };
        if self.steps == 0 {
            consider(w.wall_distance(self.start[0]), 0, 0.0);
        }
        let order = self.order();
        let chain = (order != 2).then(|| crate::model::trajectory::Trajectory {
            steps: self.steps,
            dt: self.dt,
            z: z.to_vec(),
            intervals: intervals.to_vec(),
        });
        for k in 0..self.steps {
            let (x, u) = (state_index::<D>(order, k), control_index::<D>(order, k));
            let piece = chain.as_ref().map(|t| t.polynomial::<D>(k));
            for i in 0..D {
                // The double integrator's closed form; a jerk or snap piece's exact extremes.
                let ((lo, t_lo), (hi, t_hi)) = match &piece {
                    None => quadratic_range(z[x + i], z[x + D + i], z[u + i], length(k)),
                    Some(q) => q.axis_range(i),
                };
                consider(lo - w.min[i], k, t_lo);
                consider(w.max[i] - hi, k, t_hi);
            }
        }
        Some(best)
    }

    /// Moves every knot position of a starting point `z` into [`Self::centre_bounds`] (a guess
    /// that leaves the room — a detour around a box near a wall — starts the solver inside it).
    pub fn keep_inside(&self, z: &mut [f64]) {
        let Some(b) = self.centre_bounds() else { return };
        let order = self.order();
        for k in 0..=self.steps {
            let x = state_index::<D>(order, k);
            for i in 0..D {
                z[x + i] = z[x + i].clamp(b.min[i], b.max[i]);
            }
        }
    }

    /// What the route search avoids: the obstacles, then (with a workspace) its walls as boxes,
    /// as thick as the workspace's longest side (so the search's padding stays outside them).
    pub fn route_boxes(&self) -> Vec<Aabb<D>> {
        let mut boxes = self.obstacles.clone();
        if let Some(w) = self.workspace {
            let longest = (0..D).map(|i| w.max[i] - w.min[i]).fold(0.0, f64::max);
            boxes.extend(w.walls(0.25 * longest));
        }
        boxes
    }

    /// The route search's margin for a body: the clearance it is asked to keep plus the radius.
    pub fn route_margin_for_body(&self, margin: f64) -> f64 {
        margin + self.vehicle_radius
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_centre_bounds_are_the_workspace_shrunk_by_the_radius() {
        let w = Workspace { min: [0.0, -1.0, 0.0], max: [4.0, 1.0, 2.5] };
        assert_eq!(w.for_centre(0.5), Some(Aabb { min: [0.5, -0.5, 0.5], max: [3.5, 0.5, 2.0] }));
        assert_eq!(w.for_centre(1.0).map(|b| b.min[1] == b.max[1]), Some(true), "a 2 m side holds a 1 m radius");
        assert_eq!(w.for_centre(1.01), None);
        assert_eq!(w.wall_distance([1.0, 0.2, 2.0]), 0.5);
        assert_eq!(w.wall_distance([5.0, 0.0, 1.0]), -1.0);
    }

    #[test]
    fn the_walls_enclose_the_workspace_and_leave_its_inside_free() {
        let w = Workspace { min: [0.0, 0.0], max: [4.0, 2.0] };
        let walls = w.walls(1.0);
        assert_eq!(walls.len(), 4);
        let inside = |p: [f64; 2]| walls.iter().any(|b| b.signed_distance(p) < 0.0);
        assert!(!inside([2.0, 1.0]) && !inside([0.01, 1.99]));
        for p in [[-0.5, 1.0], [4.5, 1.0], [2.0, -0.5], [2.0, 2.5], [-0.5, -0.5], [4.5, 2.5]] {
            assert!(inside(p), "{p:?} is in a wall");
        }
    }

    #[test]
    fn the_wall_clearance_finds_the_vertex_of_a_step_between_its_knots() {
        // One step of 2 s in 2D from (1, 1) at (0, 2) m/s with a = (0, −2): y(t) = 1 + 2t − t²
        // peaks at t = 1, y = 2, 0.5 m below the ceiling y = 2.5 while both knots are at y = 1.
        let mut p = Problem::at_rest(1, 2.0, [1.0, 1.0], [1.0, 1.0], 3.0);
        p.workspace = Some(Workspace { min: [0.0, 0.0], max: [10.0, 2.5] });
        let z = [1.0, 1.0, 0.0, 2.0, 0.0, -2.0, 1.0, 1.0, 0.0, -2.0];
        let c = p.workspace_clearance(&z).unwrap();
        assert_eq!((c.distance, c.time, c.position), (0.5, 1.0, [1.0, 2.0]));
        p.vehicle_radius = 0.6;
        let c = p.workspace_clearance(&z).unwrap();
        assert!((c.distance + 0.1).abs() < 1e-15 && !c.inside(), "the body's top is 0.1 m through: {c:?}");
        let mut guess = z;
        guess[1] = -3.0;
        p.keep_inside(&mut guess);
        assert_eq!(guess[1], 0.6, "a guess below the floor is lifted to the centre's lowest height");
    }
}
