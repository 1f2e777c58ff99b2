//! The exact clearance of a problem's path to the union of its boxes in any dimension `D`, as one
//! number with where it is reached: the signed distance of a point to the union and the certified
//! minimum along the exact path (the smallest of `Trajectory::path_clearance_to`'s per-box
//! minima, with the dimension's one-box minimum), both through the generic union
//! ([`crate::model::union`]).

use crate::model::aabb::{Aabb, Segment};
use crate::model::dimension::{Dim, Geometry};
use crate::model::problem::Problem;
use crate::model::trajectory::{ObstacleClearance, Trajectory, control_index, state_index};
use crate::model::union::{Piece, Union};

impl<const D: usize> Problem<D> {
    /// The signed distance from `p` to the union of the boxes (None without boxes): outside, the
    /// distance to the nearest box; inside, minus the depth in the union, the distance to the
    /// nearest point of free space (0 on the union's boundary). A point on the face two boxes
    /// share is inside the union, not on its boundary. Exact for any number of boxes
    /// ([`Union::signed_distance`]); prepare [`Self::union`] once for many points.
    pub fn knot_distance(&self, p: [f64; D]) -> Option<f64> {
        (!self.obstacles.is_empty()).then(|| self.union().signed_distance(p))
    }

    /// The boxes prepared for distances to their union.
    pub fn union(&self) -> Union<D> {
        Union::new(&self.obstacles)
    }
}

/// The closest approach of the exact continuous path to the union of the boxes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathClearance<const D: usize> {
    /// A certified lower bound on the smallest signed distance over the whole path (the
    /// reported value: never above the true minimum; its sign is exact).
    pub distance: f64,
    /// The signed distance at `time`, `position`, a point of the path: the minimum is at most
    /// this, and at least `distance`.
    pub attained: f64,
    pub time: f64,
    pub position: [f64; D],
    /// `attained − distance` is within `model::union::tolerance`: `distance` is the minimum,
    /// not only a bound on it.
    pub exact: bool,
}

impl<const D: usize> Problem<D>
where
    Dim<D>: Geometry<D>,
{
    /// The smallest signed distance to the union of the boxes ([`Self::knot_distance`]) over the
    /// exact continuous path and where it is reached (time, position): [`Self::path_clearance`]'s
    /// certified `distance` and the point of its `attained` value. None without boxes.
    pub fn exact_path_clearance(&self, z: &[f64]) -> Option<(f64, f64, [f64; D])> {
        self.path_clearance(z).map(|c| (c.distance, c.time, c.position))
    }

    /// The closest approach of the body (`vehicle.radius` around the exact continuous path) to
    /// the union of the boxes (None without boxes or steps): [`Union::path_clearances`] over the steps as constant-
    /// acceleration pieces with the dimension's one-box minimum ([`Geometry::box_minimum`]), the
    /// smallest over the boxes. Exact (to the union's tolerance) unless `exact` says it is a bound.
    pub fn path_clearance(&self, z: &[f64]) -> Option<PathClearance<D>> {
        self.path_clearance_in(&self.union(), z)
    }

    /// [`Self::path_clearance`] for the prepared [`Self::union`].
    pub fn path_clearance_in(&self, union: &Union<D>, z: &[f64]) -> Option<PathClearance<D>> {
        if self.obstacles.is_empty() || self.steps == 0 {
            return None;
        }
        let order = self.order();
        let per = if order == 2 {
            let motion = |k: usize| {
                let (x, u) = (state_index::<D>(order, k), control_index::<D>(order, k));
                let p: [f64; D] = std::array::from_fn(|i| z[x + i]);
                let v: [f64; D] = std::array::from_fn(|i| z[x + D + i]);
                let a: [f64; D] = std::array::from_fn(|i| z[u + i]);
                (p, v, a)
            };
            let pieces: Vec<Piece<D>> = (0..self.steps)
                .map(|k| {
                    let (p, v, a) = motion(k);
                    Piece::constant_acceleration(p, v, a, self.dt)
                })
                .collect();
            union.path_clearances_near(&pieces, self.report_reach(), |k, i| {
                let (p, v, a) = motion(k);
                <Dim<D> as Geometry<D>>::box_minimum(
                    &Segment { p0: p, v0: v, accel: a, duration: self.dt },
                    &self.obstacles[i],
                )
            })
        } else {
            // Jerk or snap: the pieces of degree 3 or 4 with the any-degree one-box minimum.
            let t = Trajectory { steps: self.steps, dt: self.dt, z: z.to_vec(), intervals: Vec::new() };
            let pieces: Vec<_> = (0..self.steps).map(|k| t.polynomial::<D>(k)).collect();
            union.path_clearances_near(&pieces, self.report_reach(), |k, i| {
                pieces[k].box_minimum(&self.obstacles[i].min, &self.obstacles[i].max)
            })
        };
        let per: Vec<_> = per.into_iter().map(|(_, c)| c).collect();
        let distance = per.iter().map(|c| c.distance).fold(f64::INFINITY, f64::min);
        let at = per.iter().reduce(|best, c| if c.attained < best.attained { c } else { best })?;
        let time = at.piece as f64 * self.dt + at.tau;
        // Each box's bound is within the tolerance of its attained value, so the smallest are too.
        let exact = per.iter().all(|c| c.exact);
        // The body's clearance: the centre's minus `vehicle.radius` (`model::body`).
        Some(PathClearance {
            distance: self.body(distance),
            attained: self.body(at.attained),
            time,
            position: self.motion_at(z, at.piece, at.tau).0,
            exact,
        })
    }
}

impl<const D: usize> Problem<D> {
    /// The centre's clearance within which the exact path's per-obstacle report
    /// ([`Trajectory::path_clearance_to`], the summary's `obstacle_clearance`) lists an obstacle:
    /// the body's clearance at most the penalty's reach (`model::box_index::penalty_reach`,
    /// 750/α: farther, a box adds exactly 0 to the cost and its derivatives) or the
    /// `ensure_clearance` margin if that is larger, plus `vehicle.radius`. A map's boxes far
    /// from the path are then neither measured nor reported; the closest obstacle always is.
    pub fn report_reach(&self) -> f64 {
        crate::model::box_index::penalty_reach(self.alpha).max(self.ensure_clearance.unwrap_or(0.0))
            + self.vehicle_radius
    }

    /// Position and velocity at time `tau` into step k of z (the exact quadratic motion,
    /// p + τ·(v + ½·a·τ) per axis as in `kinematics::position_after`; with jerk or snap input
    /// the chain's motion, `kinematics::link_after`).
    pub fn motion_at(&self, z: &[f64], k: usize, tau: f64) -> ([f64; D], [f64; D]) {
        let order = self.order();
        if order != 2 {
            let stages = crate::model::trajectory::Stages::<D>::new(self.steps, z);
            let (x, u) = (stages.state(k), stages.control(k));
            return (
                crate::model::kinematics::link_after(&x, &u, 0, tau),
                crate::model::kinematics::link_after(&x, &u, 1, tau),
            );
        }
        let (x, u) = (state_index::<D>(order, k), control_index::<D>(order, k));
        let p = std::array::from_fn(|i| z[x + i] + tau * (z[x + D + i] + 0.5 * z[u + i] * tau));
        let v = std::array::from_fn(|i| z[x + D + i] + z[u + i] * tau);
        (p, v)
    }
}

impl Trajectory {
    /// For every obstacle i, in index order, the exact minimum over all intervals of the continuous path
    /// p(t_k + τ) = p_k + v_k τ + ½ u_k τ² (not only at the knots) of its clearance c_i: the
    /// distance to obstacle i outside it, minus the depth below the boundary of the union of
    /// all obstacles inside it (`Union::obstacle_distance`). The smallest of these is the
    /// exact signed distance of the path to the union.
    pub fn path_clearance<const D: usize>(&self, obstacles: &[Aabb<D>]) -> Vec<ObstacleClearance<D>>
    where
        Dim<D>: Geometry<D>,
    {
        self.path_clearance_to(&Union::new(obstacles), f64::INFINITY)
    }

    /// [`Trajectory::path_clearance`] for a prepared obstacle set, of the obstacles whose
    /// clearance is at most `reach` (or the nearest few when none is:
    /// [`Union::path_clearances_near`]; +inf: every obstacle), in index order: `model::union`'s
    /// path clearances with the dimension's one-box minimum ([`Geometry::box_minimum`]). The
    /// closest obstacle is always among them.
    pub fn path_clearance_to<const D: usize>(&self, obstacles: &Union<D>, reach: f64) -> Vec<ObstacleClearance<D>>
    where
        Dim<D>: Geometry<D>,
    {
        if self.order::<D>() != 2 {
            return self.polynomial_clearance_to(obstacles, reach);
        }
        let segments: Vec<Segment<D>> = (0..self.steps).map(|k| self.segment::<D>(k)).collect();
        let pieces: Vec<Piece<D>> =
            segments.iter().map(|s| Piece::constant_acceleration(s.p0, s.v0, s.accel, s.duration)).collect();
        let per = obstacles.path_clearances_near(&pieces, reach, |k, i| {
            let (min, max) = obstacles.bounds(i);
            <Dim<D> as Geometry<D>>::box_minimum(&segments[k], &Aabb { min, max })
        });
        per.iter()
            .map(|&(o, c)| {
                let position = segments.get(c.piece).map_or([0.0; D], |s| s.position(c.tau));
                let time = if segments.is_empty() { 0.0 } else { self.time(c.piece) + c.tau };
                ObstacleClearance {
                    obstacle: o,
                    distance: c.distance,
                    segment: c.piece,
                    time,
                    position,
                    exact: c.exact,
                }
            })
            .collect()
    }
}

impl Trajectory {
    /// [`Trajectory::path_clearance_to`] for a chain of order 3 or 4: its pieces of degree 3 or 4
    /// ([`Trajectory::polynomial`]) with the any-degree one-box minimum
    /// ([`Piece::box_minimum`]), the union's certified depth inside clusters as for the double
    /// integrator.
    fn polynomial_clearance_to<const D: usize>(&self, obstacles: &Union<D>, reach: f64) -> Vec<ObstacleClearance<D>> {
        let pieces: Vec<_> = (0..self.steps).map(|k| self.polynomial::<D>(k)).collect();
        let per = obstacles.path_clearances_near(&pieces, reach, |k, i| {
            let (min, max) = obstacles.bounds(i);
            pieces[k].box_minimum(&min, &max)
        });
        per.iter()
            .map(|&(o, c)| ObstacleClearance {
                obstacle: o,
                distance: c.distance,
                segment: c.piece,
                time: if pieces.is_empty() { 0.0 } else { self.time(c.piece) + c.tau },
                position: pieces.get(c.piece).map_or([0.0; D], |q| q.position(c.tau)),
                exact: c.exact,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::aabb::Aabb;
    use crate::model::clearance::Rect;
    use crate::model::cost::{penalty, softplus};
    use crate::model::problem::{SolverSettings, Weights};

    fn softplus_value(alpha: f64, z: f64) -> f64 {
        softplus(alpha, z).value
    }

    #[test]
    fn the_planar_box_penalty_is_the_planar_product_written_out_bit_for_bit() {
        // The planar code's X·Y with (X'·Y, X·Y') and [[X''·Y, X'·Y'], [X'·Y', X·Y'']].
        let rect = Rect { min: [3.5, 2.5], max: [6.2, 5.5] };
        for (i, p) in [[4.0, 3.0], [-1.0, 0.5], [6.2, 2.5], [3.9, 7.1], [5.0, 4.0]].into_iter().enumerate() {
            let (x, dx, ddx) = crate::model::cost::axis_factor(10.0, p[0], rect.min[0], rect.max[0]);
            let (y, dy, ddy) = crate::model::cost::axis_factor(10.0, p[1], rect.min[1], rect.max[1]);
            let cross = dx * dy;
            let (value, gradient, hessian) = (x * y, [dx * y, x * dy], [[ddx * y, cross], [cross, x * ddy]]);
            let new = penalty(10.0, &rect, p);
            assert_eq!(value.to_bits(), new.value.to_bits(), "value at {i}");
            for a in 0..2 {
                assert_eq!(gradient[a].to_bits(), new.gradient[a].to_bits(), "gradient at {i}");
                for (want, got) in hessian[a].iter().zip(new.hessian[a]) {
                    assert_eq!(want.to_bits(), got.to_bits(), "hessian at {i}");
                }
            }
        }
    }

    /// A problem holding only `boxes` (what the distances read), N = 1, dt = 1.
    fn with_boxes(boxes: Vec<Aabb<3>>) -> Problem<3> {
        let p = crate::model::problem::Problem::seed();
        Problem {
            max_accel: [1.0; 3],
            limits: Default::default(),
            weights: p.weights,
            obstacles: boxes,
            alpha: 10.0,
            guess_accel: [1.0; 3],
            initial_trajectory: None,
            solver: p.solver,
            input: Default::default(),
            start: [[0.0; 3], [0.0; 3]].into(),
            goal: [[0.0; 3], [0.0; 3]].into(),
            ..Problem::at_rest(1, 1.0, [0.0; 3], [0.0; 3], 1.0)
        }
    }

    #[test]
    fn the_union_distance_sees_the_face_two_boxes_share_as_inside() {
        // Two boxes stacked: z in [0, 1] and [1, 2] over the same 4 m x 4 m footprint.
        let stacked = with_boxes(vec![
            Aabb { min: [0.0, 0.0, 0.0], max: [4.0, 4.0, 1.0] },
            Aabb { min: [0.0, 0.0, 1.0], max: [4.0, 4.0, 2.0] },
        ]);
        // On the shared face, 1 m from the nearest side: 1 m deep in the union (each box says 0).
        assert_eq!(stacked.knot_distance([1.0, 2.0, 1.0]), Some(-1.0));
        // In the lower box, 0.5 m from its bottom: the union's bottom is nearest.
        assert_eq!(stacked.knot_distance([2.0, 2.0, 0.5]), Some(-0.5));
        // On the union's outer face, and outside: as before.
        assert_eq!(stacked.knot_distance([0.0, 2.0, 1.0]), Some(0.0));
        assert_eq!(stacked.knot_distance([2.0, 2.0, 3.0]), Some(1.0));
        // A path along the seam: every box's own distance is 0 all the way, the union's is -1.
        let mut z = vec![0.0; stacked.variables()];
        z[..3].copy_from_slice(&[1.0, 1.0, 1.0]);
        z[3..6].copy_from_slice(&[2.0, 2.0, 0.0]);
        stacked.roll_out(&mut z);
        let per_box = stacked.obstacles.iter().map(|b| b.min_along([1.0, 1.0, 1.0], [2.0, 2.0, 0.0], [0.0; 3], 1.0).0);
        assert_eq!(per_box.fold(f64::INFINITY, f64::min), 0.0);
        let (d, t, q) = stacked.exact_path_clearance(&z).unwrap();
        // Along the seam the union's top and bottom are 1 m away; from (2, 2, 1) on, the sides too.
        assert!((d + 1.0).abs() <= 1e-9, "1 m deep along the seam: {d} at {t} s, {q:?}");
        // Overlapping boxes: the union is deeper than either.
        let overlapping = with_boxes(vec![
            Aabb { min: [0.0, 0.0, 0.0], max: [3.0, 2.0, 2.0] },
            Aabb { min: [1.0, 0.0, 0.0], max: [4.0, 2.0, 2.0] },
        ]);
        assert_eq!(overlapping.knot_distance([2.0, 1.0, 1.0]), Some(-1.0));
        assert!((overlapping.obstacles[0].signed_distance([2.9, 1.0, 0.5]) + 0.1).abs() < 1e-12);
        assert_eq!(overlapping.knot_distance([2.9, 1.0, 0.5]), Some(-0.5));
    }

    #[test]
    fn the_nearest_boundary_point_is_at_the_signed_distance_on_the_boundary() {
        let b = Aabb { min: [0.0, -1.0, 0.5], max: [2.0, 1.0, 3.0] };
        for p in [[3.0, 2.0, 0.0], [1.0, 0.0, 4.0], [0.3, 0.2, 1.0], [1.9, 0.0, 2.0], [1.0, 0.0, 0.6], [2.0, 1.0, 3.0]]
        {
            let q = b.nearest_boundary_point(p);
            let gap = (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>().sqrt();
            assert!((gap - b.signed_distance(p).abs()).abs() < 1e-15, "{p:?} -> {q:?}");
            assert_eq!(b.signed_distance(q), 0.0, "{q:?} is on the boundary");
        }
        assert_eq!(b.nearest_boundary_point([1.0, 0.0, 0.6]), [1.0, 0.0, 0.5]);
        assert_eq!(b.nearest_boundary_point([3.0, 2.0, 0.0]), [2.0, 1.0, 0.5]);
    }

    #[test]
    fn the_box_penalty_in_3d_is_the_product_of_six_softplus_factors_with_its_derivatives() {
        let b = Aabb { min: [0.0, -1.0, 0.5], max: [2.0, 1.0, 3.0] };
        let alpha = 4.0;
        let by_hand = |p: [f64; 3]| {
            (0..3)
                .map(|i| softplus_value(alpha, p[i] - b.min[i]) * softplus_value(alpha, b.max[i] - p[i]))
                .product::<f64>()
        };
        let p = [0.7, 0.3, 2.9];
        let got = penalty(alpha, &b, p);
        assert!((got.value - by_hand(p)).abs() <= 1e-14 * by_hand(p));
        let h = 1e-5;
        for i in 0..3 {
            let shifted = |d: f64| {
                let mut q = p;
                q[i] += d;
                q
            };
            let fd = (by_hand(shifted(h)) - by_hand(shifted(-h))) / (2.0 * h);
            assert!((got.gradient[i] - fd).abs() < 1e-7, "gradient {i}: {} vs {fd}", got.gradient[i]);
            for j in 0..3 {
                let g = |q: [f64; 3]| penalty(alpha, &b, q).gradient[j];
                let fd = (g(shifted(h)) - g(shifted(-h))) / (2.0 * h);
                assert!((got.hessian[i][j] - fd).abs() < 1e-6, "hessian {i}{j}: {} vs {fd}", got.hessian[i][j]);
                assert_eq!(got.hessian[i][j], got.hessian[j][i]);
            }
        }
    }

    #[test]
    fn signed_distance_to_a_box_is_euclidean_outside_and_the_depth_inside() {
        let b = Aabb { min: [0.0, 0.0, 0.0], max: [1.0, 2.0, 3.0] };
        assert_eq!(b.signed_distance([2.0, 2.0, 3.0]), 1.0);
        assert_eq!(b.signed_distance([4.0, 6.0, 3.0]), 5.0); // (3, 4, 0) off the edge corner
        assert_eq!(b.signed_distance([2.0, 4.0, 5.0]), 3.0); // (1, 2, 2) off the corner
        assert_eq!(b.signed_distance([0.5, 1.0, 2.75]), -0.25);
        assert_eq!(b.signed_distance([1.0, 1.0, 1.0]), 0.0);
    }

    fn one_box(steps: usize, dt: f64) -> Problem<3> {
        Problem {
            max_accel: [1.0; 3],
            limits: Default::default(),
            weights: Weights { control: 1.0, smoothness: 1.0, terminal: 1.0, obstacle: 1.0, scale: Default::default() },
            obstacles: vec![Aabb { min: [-1.0, -1.0, 2.0], max: [1.0, 1.0, 3.0] }],
            alpha: 10.0,
            guess_accel: [1.0; 3],
            initial_trajectory: None,
            solver: SolverSettings { max_iter: 10, tol: 1e-8, print_level: 0, ipopt: Vec::new() },
            input: Default::default(),
            start: [[0.0; 3], [0.0; 3]].into(),
            goal: [[0.0; 3], [0.0; 3]].into(),
            ..Problem::at_rest(steps, dt, [0.0; 3], [0.0; 3], 1.0)
        }
    }

    #[test]
    fn path_clearance_finds_the_dip_between_knots_to_within_its_tolerance() {
        // One step of 2 s from (-3, 0, 0) at (3, 0, 2.5) m/s with a = (0, 0, -2.5): z(t) = 2.5t − 1.25t²
        // peaks at t = 1 (z = 1.25, x = 0), straight under the box whose bottom is at z = 2: the
        // closest approach is 0.75 m at t = 1, while both knots are √(2² + 2²) = 2.83 m away.
        let mut p = one_box(1, 2.0);
        p.start[0] = [-3.0, 0.0, 0.0];
        let z = [-3.0, 0.0, 0.0, 3.0, 0.0, 2.5, 0.0, 0.0, -2.5, 3.0, 0.0, 0.0, 3.0, 0.0, -2.5];
        let c = p.path_clearance(&z).unwrap();
        assert!((c.distance - 0.75).abs() <= 1e-9, "{c:?}");
        assert!(c.distance <= c.attained && c.attained - c.distance <= 1e-9 && c.exact, "{c:?}");
        assert!((c.time - 1.0).abs() < 1e-4, "{c:?}");
        assert!(p.knot_distance([-3.0, 0.0, 0.0]).unwrap() > 2.8);
        // Through the box: negative, found although both knots are outside.
        let mut through = z;
        through[5] = 5.0; // vz = 5: z(1) = 2.5, inside the box (depth 0.5 below its top)
        through[8] = -5.0;
        let c = p.path_clearance(&through).unwrap();
        assert!((c.distance + 0.5).abs() <= 1e-9, "{c:?}");
        assert!(Problem { obstacles: Vec::new(), ..p }.path_clearance(&z).is_none());
    }
}
