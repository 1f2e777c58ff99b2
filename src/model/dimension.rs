//! What the planner does differently in the plane and in space, and nothing else: the exact
//! minimum of one box's signed distance along a constant-acceleration piece, the global route
//! search and the multi-start detours. Everything generic over `const D: usize` that needs one of
//! these asks for `Dim<D>: Geometry<D>` (implemented for D = 2 and D = 3), so there is one code
//! path for both dimensions and these three hooks are the only per-dimension code.

use std::time::Instant;

use crate::model::aabb::{Aabb, Segment};
use crate::model::free_space::Found;
use crate::model::lattice_routes::{LatticeRoute, find_lattice_routes};
use crate::model::problem::Problem;

/// A dimension the planner supports (`Dim<2>`, `Dim<3>`).
#[derive(Debug, Clone, Copy)]
pub struct Dim<const D: usize>;

/// A route of the global front-end in `D` dimensions: start, the points it turns at, goal; its
/// length and, per obstacle in config order, the side it passes it on.
pub type Route<const D: usize> = LatticeRoute<D>;

/// The per-dimension parts of the planner (see the module note).
pub trait Geometry<const D: usize> {
    /// The smallest signed distance to `b` along `segment` and the local time where it is
    /// reached (exact up to rounding).
    fn box_minimum(segment: &Segment<D>, b: &Aabb<D>) -> (f64, f64);

    /// Up to `k` homotopy-distinct routes from `start` to `goal` around `obstacles` grown by
    /// `margin`, shortest first, stopping at `deadline` (then `cut_short`).
    fn routes(
        obstacles: &[Aabb<D>],
        start: [f64; D],
        goal: [f64; D],
        margin: f64,
        k: usize,
        deadline: Option<Instant>,
    ) -> Found<Route<D>>;

    /// The multi-start guesses after the seed's, in a deterministic order.
    fn detours(problem: &Problem<D>) -> Vec<(String, Vec<f64>)>;
}

impl Geometry<2> for Dim<2> {
    /// The planar closed form (`clearance::segment_clearance`: four edge lines, four corners).
    fn box_minimum(segment: &Segment<2>, b: &Aabb<2>) -> (f64, f64) {
        let c = crate::model::clearance::segment_clearance(segment, b);
        (c.distance, c.tau)
    }

    /// The visibility graph over the grown corners (`model::routes`).
    fn routes(
        obstacles: &[Aabb<2>],
        start: [f64; 2],
        goal: [f64; 2],
        margin: f64,
        k: usize,
        deadline: Option<Instant>,
    ) -> Found<Route<2>> {
        let found = crate::model::routes::find_routes(obstacles, start, goal, margin, k, deadline);
        let routes = found
            .routes
            .into_iter()
            .map(|r| LatticeRoute { sides: r.sides(), waypoints: r.waypoints, length: r.length })
            .collect();
        Found { routes, cut_short: found.cut_short, capped: found.capped }
    }

    /// Left or right of the straight line (`detours::plane_detours`).
    fn detours(problem: &Problem<2>) -> Vec<(String, Vec<f64>)> {
        crate::model::detours::plane_detours(problem)
    }
}

impl Geometry<3> for Dim<3> {
    /// [`Aabb::min_along`].
    fn box_minimum(segment: &Segment<3>, b: &Aabb<3>) -> (f64, f64) {
        b.min_along(segment.p0, segment.v0, segment.accel, segment.duration)
    }

    /// The lattice search (`model::lattice_routes`).
    fn routes(
        obstacles: &[Aabb<3>],
        start: [f64; 3],
        goal: [f64; 3],
        margin: f64,
        k: usize,
        deadline: Option<Instant>,
    ) -> Found<Route<3>> {
        find_lattice_routes(obstacles, start, goal, margin, k, deadline)
    }

    /// Left, right, over or under (`detours::space_detours`).
    fn detours(problem: &Problem<3>) -> Vec<(String, Vec<f64>)> {
        crate::model::detours::space_detours(problem)
    }
}
