//! The exact clearance of a path to the union of axis-aligned boxes in any dimension `D` (what
//! 3D problems are measured with; the plane has its own exact rectangle geometry in
//! `clearance`): the signed distance of a point to the union, the exact minimum along the path
//! box by box, and the certified branch and bound on the union distance. Waiting for the
//! generic exact union (`union`) to replace it.

use crate::model::aabb::Aabb;
use crate::model::problem::Problem;
use crate::model::trajectory::{control_index, state_index};

impl<const D: usize> Problem<D> {
    /// The signed distance from `p` to the union of the boxes (None without boxes): outside, the
    /// distance to the nearest box; inside, minus the depth in the union, the distance to the
    /// nearest point of free space (0 on the union's boundary). A point on the face two boxes
    /// share is inside the union, not on its boundary. The depth is exact for clusters (boxes
    /// touching or overlapping, transitively) of up to [`MAX_EXACT_UNION_CLUSTER`] boxes: the
    /// cluster's coordinates cut space into cells each inside some box or outside all, and the
    /// depth is the distance to the nearest free cell. In a larger cluster it is the depth in the
    /// deepest box holding `p`, a lower bound (the sign stays exact).
    pub fn knot_distance(&self, p: [f64; D]) -> Option<f64> {
        let per_box = self.obstacles.iter().map(|b| b.signed_distance(p)).reduce(f64::min)?;
        if per_box > 0.0 {
            return Some(per_box);
        }
        // In a closed box: the boxes touching it or overlapping it, transitively.
        let touch = |a: &Aabb<D>, b: &Aabb<D>| (0..D).all(|i| a.min[i] <= b.max[i] && b.min[i] <= a.max[i]);
        let mut cluster: Vec<usize> =
            (0..self.obstacles.len()).filter(|&i| self.obstacles[i].signed_distance(p) <= 0.0).collect();
        let mut next = 0;
        while next < cluster.len() {
            let a = self.obstacles[cluster[next]];
            for (j, b) in self.obstacles.iter().enumerate() {
                if !cluster.contains(&j) && touch(&a, b) {
                    cluster.push(j);
                }
            }
            next += 1;
        }
        if cluster.len() == 1 || cluster.len() > MAX_EXACT_UNION_CLUSTER {
            return Some(per_box);
        }
        let boxes: Vec<Aabb<D>> = cluster.iter().map(|&i| self.obstacles[i]).collect();
        let cuts: [Vec<f64>; D] = std::array::from_fn(|i| {
            let mut c: Vec<f64> = boxes.iter().flat_map(|b| [b.min[i], b.max[i]]).collect();
            c.sort_by(f64::total_cmp);
            c.dedup();
            c
        });
        // Interval j of axis i runs from cuts[j − 1] to cuts[j] (unbounded at both ends).
        let bounds = |i: usize, j: usize| {
            let lo = if j == 0 { f64::NEG_INFINITY } else { cuts[i][j - 1] };
            let hi = if j == cuts[i].len() { f64::INFINITY } else { cuts[i][j] };
            (lo, hi)
        };
        let counts: [usize; D] = std::array::from_fn(|i| cuts[i].len() + 1);
        let mut depth = f64::INFINITY;
        let mut index = [0usize; D];
        'cells: loop {
            let cell: [(f64, f64); D] = std::array::from_fn(|i| bounds(i, index[i]));
            let covered = boxes.iter().any(|b| (0..D).all(|i| b.min[i] <= cell[i].0 && cell[i].1 <= b.max[i]));
            if !covered {
                let gap = (0..D).map(|i| (cell[i].0 - p[i]).max(p[i] - cell[i].1).max(0.0).powi(2)).sum::<f64>();
                depth = depth.min(gap.sqrt());
            }
            for i in 0..D {
                index[i] += 1;
                if index[i] < counts[i] {
                    continue 'cells;
                }
                index[i] = 0;
            }
            break;
        }
        Some(if depth > 0.0 { -depth } else { 0.0 })
    }
}

/// The largest cluster of touching or overlapping boxes whose union depth
/// [`Problem::knot_distance`] computes exactly (its cells grow as (2·boxes + 1)^D).
pub const MAX_EXACT_UNION_CLUSTER: usize = 16;

/// Most union-distance evaluations [`Problem::exact_path_clearance`] spends on a path
/// that touches or enters a box.
pub const CONTACT_EVALUATIONS: usize = 20_000;

/// The certified gap [`Problem::path_clearance`] closes: its lower bound is within this of
/// the distance it found, unless it ran out of evaluations.
pub const PATH_CLEARANCE_TOLERANCE: f64 = 1e-9;
/// Most distance evaluations [`Problem::path_clearance`] spends on one trajectory.
pub const PATH_CLEARANCE_EVALUATIONS: usize = 2_000_000;

/// The closest approach of the exact continuous path to the boxes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathClearance<const D: usize> {
    /// The smallest signed distance found, at a point of the path: the true minimum is at most this.
    pub distance: f64,
    /// A certified lower bound on the true minimum over the whole path (≤ `distance`; within
    /// [`PATH_CLEARANCE_TOLERANCE`] of it unless `evaluations` reached the cap).
    pub lower_bound: f64,
    /// Where `distance` is reached: time (s) and position.
    pub time: f64,
    pub position: [f64; D],
    pub evaluations: usize,
}

/// An interval [a, b] of step k with the distances at its ends and a lower bound on the distance
/// over it; ordered so that a `BinaryHeap` pops the smallest bound first.
struct Piece {
    lower: f64,
    k: usize,
    a: f64,
    b: f64,
    fa: f64,
    fb: f64,
}

impl PartialEq for Piece {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == std::cmp::Ordering::Equal
    }
}
impl Eq for Piece {}
impl PartialOrd for Piece {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Piece {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other.lower.total_cmp(&self.lower).then(other.k.cmp(&self.k)).then(other.a.total_cmp(&self.a))
    }
}

impl<const D: usize> Problem<D> {
    /// The smallest signed distance to the union of the boxes ([`Self::knot_distance`]) over the
    /// exact continuous path and where it is reached (time, position). Per step and box
    /// [`Aabb::min_along`], the smallest over both: exact up to rounding while the path stays out
    /// of every box (then it is the distance to the union). When the path touches or enters a
    /// box, the depth in the union can exceed every single box's (boxes that touch or overlap),
    /// so the branch and bound of [`Self::path_clearance`] on the union distance takes over, with
    /// at most [`CONTACT_EVALUATIONS`] evaluations: a distance the path reaches, at least as deep
    /// as every single box's, and within [`PATH_CLEARANCE_TOLERANCE`] of the smallest unless the
    /// evaluations ran out (a path sliding at a constant depth, along a seam). None without boxes.
    pub fn exact_path_clearance(&self, z: &[f64]) -> Option<(f64, f64, [f64; D])> {
        let per_box = self.per_box_path_clearance(z)?;
        if per_box.0 > 0.0 {
            return Some(per_box);
        }
        let union = self.path_clearance_within(z, CONTACT_EVALUATIONS)?;
        Some(if union.distance < per_box.0 { (union.distance, union.time, union.position) } else { per_box })
    }

    /// [`Self::exact_path_clearance`] box by box: the smallest of the boxes' own signed distances.
    fn per_box_path_clearance(&self, z: &[f64]) -> Option<(f64, f64, [f64; D])> {
        if self.obstacles.is_empty() || self.steps == 0 {
            return None;
        }
        let mut best = (f64::INFINITY, 0.0, [0.0; D]);
        for k in 0..self.steps {
            let (x, u) = (state_index::<D>(k), control_index::<D>(k));
            let p: [f64; D] = std::array::from_fn(|i| z[x + i]);
            let v: [f64; D] = std::array::from_fn(|i| z[x + D + i]);
            let a: [f64; D] = std::array::from_fn(|i| z[u + i]);
            for b in &self.obstacles {
                let (d, tau) = b.min_along(p, v, a, self.dt);
                if d < best.0 {
                    best = (d, k as f64 * self.dt + tau, self.motion_at(z, k, tau).0);
                }
            }
        }
        Some(best)
    }
}

impl<const D: usize> Problem<D> {
    /// Position and velocity at time `tau` into step k of z (the exact quadratic motion,
    /// p + τ·(v + ½·a·τ) per axis as in `kinematics::position_after`).
    pub fn motion_at(&self, z: &[f64], k: usize, tau: f64) -> ([f64; D], [f64; D]) {
        let (x, u) = (state_index::<D>(k), control_index::<D>(k));
        let p = std::array::from_fn(|i| z[x + i] + tau * (z[x + D + i] + 0.5 * z[u + i] * tau));
        let v = std::array::from_fn(|i| z[x + D + i] + z[u + i] * tau);
        (p, v)
    }

    /// A bracket of the smallest signed distance (as [`Self::knot_distance`]) over the exact
    /// continuous path, found independently of [`Self::exact_path_clearance`] (which the outputs
    /// use; this slower one is its check in the tests), None without boxes, by branch and bound
    /// in time: that distance is 1-Lipschitz in the
    /// position, and the speed on [a, b] is at most max(|v(a)|, |v(b)|) (|v| is convex where v is
    /// linear), so with L that bound the distance on [a, b] is at least (f(a) + f(b) − L·(b − a))/2.
    /// The piece with the smallest bound is halved until every bound is within
    /// [`PATH_CLEARANCE_TOLERANCE`] of the best distance found, or [`PATH_CLEARANCE_EVALUATIONS`]
    /// are spent (a path sliding along a face at constant distance can need more): both numbers
    /// are returned, so the gap is never hidden.
    pub fn path_clearance(&self, z: &[f64]) -> Option<PathClearance<D>> {
        self.path_clearance_within(z, PATH_CLEARANCE_EVALUATIONS)
    }

    /// [`Self::path_clearance`] with at most `evaluations` distance evaluations.
    fn path_clearance_within(&self, z: &[f64], evaluations: usize) -> Option<PathClearance<D>> {
        if self.obstacles.is_empty() || self.steps == 0 {
            return None;
        }
        let norm = |v: [f64; D]| v.iter().map(|c| c * c).sum::<f64>().sqrt();
        let mut best = PathClearance {
            distance: f64::INFINITY,
            lower_bound: f64::NEG_INFINITY,
            time: 0.0,
            position: [0.0; D],
            evaluations: 0,
        };
        let eval = |k: usize, tau: f64, best: &mut PathClearance<D>| {
            best.evaluations += 1;
            let (p, v) = self.motion_at(z, k, tau);
            let f = self.knot_distance(p).unwrap_or(f64::INFINITY);
            if f < best.distance {
                best.distance = f;
                best.time = k as f64 * self.dt + tau;
                best.position = p;
            }
            (f, norm(v))
        };
        let mut heap = std::collections::BinaryHeap::new();
        for k in 0..self.steps {
            let ((fa, sa), (fb, sb)) = (eval(k, 0.0, &mut best), eval(k, self.dt, &mut best));
            let lower = 0.5 * (fa + fb - sa.max(sb) * self.dt);
            heap.push(Piece { lower, k, a: 0.0, b: self.dt, fa, fb });
        }
        while let Some(top) = heap.peek() {
            if top.lower >= best.distance - PATH_CLEARANCE_TOLERANCE || best.evaluations >= evaluations {
                break;
            }
            let Piece { k, a, b, fa, fb, .. } = heap.pop().expect("peeked");
            let m = 0.5 * (a + b);
            let (fm, sm) = eval(k, m, &mut best);
            let speed = |tau: f64| norm(self.motion_at(z, k, tau).1);
            let (sa, sb) = (speed(a), speed(b));
            heap.push(Piece { lower: 0.5 * (fa + fm - sa.max(sm) * (m - a)), k, a, b: m, fa, fb: fm });
            heap.push(Piece { lower: 0.5 * (fm + fb - sm.max(sb) * (b - m)), k, a: m, b, fa: fm, fb });
        }
        best.lower_bound = heap.peek().map_or(best.distance, |top| top.lower.min(best.distance));
        Some(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
            start: [[0.0; 3], [0.0; 3]],
            goal: [[0.0; 3], [0.0; 3]],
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
        assert_eq!(stacked.per_box_path_clearance(&z).unwrap().0, 0.0);
        let (d, t, q) = stacked.exact_path_clearance(&z).unwrap();
        // Along the seam the union's top and bottom are 1 m away; from (2, 2, 1) on, the sides too.
        assert!((d + 1.0).abs() <= PATH_CLEARANCE_TOLERANCE, "1 m deep along the seam: {d} at {t} s, {q:?}");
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
            start: [[0.0; 3], [0.0; 3]],
            goal: [[0.0; 3], [0.0; 3]],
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
        assert!(c.lower_bound <= c.distance && c.distance - c.lower_bound <= PATH_CLEARANCE_TOLERANCE, "{c:?}");
        assert!((c.time - 1.0).abs() < 1e-4, "{c:?}");
        assert!(p.knot_distance([-3.0, 0.0, 0.0]).unwrap() > 2.8);
        // Through the box: negative, found although both knots are outside.
        let mut through = z;
        through[5] = 5.0; // vz = 5: z(1) = 2.5, inside the box (depth 0.5 below its top)
        through[8] = -5.0;
        let c = p.path_clearance(&through).unwrap();
        assert!((c.distance + 0.5).abs() <= 1e-9, "{c:?}");
        assert!(p.path_clearance(&z).unwrap().evaluations < PATH_CLEARANCE_EVALUATIONS);
        assert!(Problem { obstacles: Vec::new(), ..p }.path_clearance(&z).is_none());
    }

    #[test]
    fn the_exact_path_clearance_lies_within_the_branch_and_bound_bracket() {
        // Random segments around, along and through two overlapping boxes: the exact minimum is
        // never above the distance branch and bound found and never below its certified bound.
        let mut p = one_box(3, 0.7);
        p.obstacles.push(Aabb { min: [0.5, -2.0, 2.5], max: [2.0, 0.5, 4.0] });
        let mut seed = 12345u64;
        let mut uniform = |lo: f64, hi: f64| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
        };
        for case in 0..60 {
            let mut z = vec![0.0; p.variables()];
            for (j, c) in z.iter_mut().enumerate() {
                *c = match j % 9 {
                    0..3 => uniform(-2.5, 3.5),
                    3..6 => uniform(-3.0, 3.0),
                    _ => uniform(-6.0, 6.0),
                };
            }
            p.start[0] = std::array::from_fn(|i| z[i]);
            p.roll_out(&mut z);
            let (exact, t, at) = p.exact_path_clearance(&z).unwrap();
            let bb = p.path_clearance(&z).unwrap();
            assert!(
                exact <= bb.distance + 1e-12 && exact >= bb.lower_bound - 1e-12,
                "case {case}: exact {exact} outside [{}, {}]",
                bb.lower_bound,
                bb.distance
            );
            let k = ((t / p.dt) as usize).min(p.steps - 1);
            let again = p.motion_at(&z, k, t - k as f64 * p.dt).0;
            assert!((0..3).all(|i| (again[i] - at[i]).abs() < 1e-9), "case {case}");
        }
    }
}
