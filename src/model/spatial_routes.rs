//! The global front-end in 3D: the boxes grown by a margin, a lattice search over the free
//! space (A* on a 26-connected grid of cells), the path shortened to the corners it needs
//! (exact segment–box tests), and up to k routes with pairwise different side signatures, each
//! found after the cells near the routes before it were made dearer. Pure geometry,
//! deterministic (ties broken by cell index).
//!
//! A route's signature names, per box, the side of the box it passes on: the axis and sign of
//! the offset of the route's closest approach from the box's centre, per axis relative to the
//! box's half-size (`-x`, `+x`, `-y`, `+y`, `under`, `over`).
//! Two routes with different signatures go around some box differently, so they are different
//! starts for the solver; unlike the planar h-signature (`model::routes`) this does not
//! classify homotopy in general (3D homotopy around boxes is not a side per box), which is why
//! the search is a lattice with penalties rather than an exhaustive class enumeration.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::model::guess::trapezoid;
use crate::model::limits::clip_control;
use crate::model::routes::DEFAULT_MARGIN_FRACTION;
use crate::model::spatial::{Aabb, SpatialProblem};

/// Most cells of the search lattice; the cell size grows to keep within it.
pub const MAX_LATTICE_CELLS: usize = 1_500_000;
/// Cells along the longest side of the search domain, at most.
const CELLS_ALONG_LONGEST: f64 = 64.0;
/// Searches made per route asked for before giving up on further distinct routes.
const ATTEMPTS_PER_ROUTE: usize = 4;
/// How much dearer a cell near an earlier route becomes (a factor on its step cost, added).
const NEAR_ROUTE_PENALTY: f64 = 16.0;
/// How near, in cells, a cell must be to an earlier route to become dearer.
const NEAR_ROUTE_CELLS: i64 = 3;

/// One route: a polyline from start to goal through free space.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialRoute {
    pub waypoints: Vec<[f64; 3]>,
    pub length: f64,
    /// Per box, the side it is passed on (see the module note).
    pub sides: Vec<String>,
}

/// The margin the boxes are grown by: `DEFAULT_MARGIN_FRACTION` × the shortest side of any box
/// (0 without boxes), as the planar front-end's default.
pub fn spatial_route_margin(boxes: &[Aabb<3>]) -> f64 {
    let shortest = boxes.iter().flat_map(|b| (0..3).map(move |i| b.max[i] - b.min[i])).fold(f64::INFINITY, f64::min);
    if shortest.is_finite() { DEFAULT_MARGIN_FRACTION * shortest } else { 0.0 }
}

/// Each box grown by `margin`, but never so far that it contains the start or the goal.
pub fn grown_boxes(boxes: &[Aabb<3>], start: [f64; 3], goal: [f64; 3], margin: f64) -> Vec<Aabb<3>> {
    boxes
        .iter()
        .map(|b| {
            let room = b.signed_distance(start).min(b.signed_distance(goal)).max(0.0);
            let by = margin.min(room);
            Aabb { min: b.min.map(|x| x - by), max: b.max.map(|x| x + by) }
        })
        .collect()
}

/// Whether the segment a → b enters the interior of box `g` (touching its boundary does not).
fn segment_enters(g: &Aabb<3>, a: [f64; 3], b: [f64; 3]) -> bool {
    // Slab method on the open box: the parameter interval where every coordinate is strictly
    // inside its slab.
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for i in 0..3 {
        let d = b[i] - a[i];
        if d == 0.0 {
            if a[i] <= g.min[i] || a[i] >= g.max[i] {
                return false;
            }
            continue;
        }
        let (t1, t2) = ((g.min[i] - a[i]) / d, (g.max[i] - a[i]) / d);
        let (t1, t2) = if t1 < t2 { (t1, t2) } else { (t2, t1) };
        lo = lo.max(t1);
        hi = hi.min(t2);
        if lo >= hi {
            return false;
        }
    }
    lo < hi
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (b[i] - a[i]).powi(2)).sum::<f64>().sqrt()
}

/// The lattice: cell (i, j, l) has its centre at origin + (i + ½, j + ½, l + ½)·h.
struct Lattice {
    origin: [f64; 3],
    h: f64,
    n: [usize; 3],
    blocked: Vec<bool>,
}

impl Lattice {
    fn new(grown: &[Aabb<3>], start: [f64; 3], goal: [f64; 3], margin: f64) -> Lattice {
        let mut lo = start.map(|_| f64::INFINITY);
        let mut hi = start.map(|_| f64::NEG_INFINITY);
        for p in grown.iter().flat_map(|b| [b.min, b.max]).chain([start, goal]) {
            for i in 0..3 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        let longest = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max).max(1e-9);
        // Room to go around the outside of every box.
        let pad = (0.1 * longest).max(2.0 * margin).max(1e-6);
        let lo = lo.map(|x| x - pad);
        let hi = hi.map(|x| x + pad);
        let extent: [f64; 3] = std::array::from_fn(|i| hi[i] - lo[i]);
        let volume: f64 = extent.iter().product();
        let h = (extent.iter().copied().fold(0.0, f64::max) / CELLS_ALONG_LONGEST)
            .max((volume / MAX_LATTICE_CELLS as f64).cbrt() * 1.0001);
        let n = extent.map(|e| ((e / h).ceil() as usize).max(1));
        let mut lattice = Lattice { origin: lo, h, n, blocked: vec![false; n[0] * n[1] * n[2]] };
        for c in 0..lattice.blocked.len() {
            let p = lattice.centre(c);
            lattice.blocked[c] = grown.iter().any(|g| (0..3).all(|i| p[i] > g.min[i] && p[i] < g.max[i]));
        }
        for p in [start, goal] {
            let c = lattice.cell_of(p);
            lattice.blocked[c] = false;
        }
        lattice
    }

    fn index(&self, i: [usize; 3]) -> usize {
        (i[2] * self.n[1] + i[1]) * self.n[0] + i[0]
    }

    fn coords(&self, c: usize) -> [usize; 3] {
        [c % self.n[0], (c / self.n[0]) % self.n[1], c / (self.n[0] * self.n[1])]
    }

    fn centre(&self, c: usize) -> [f64; 3] {
        let i = self.coords(c);
        std::array::from_fn(|a| self.origin[a] + (i[a] as f64 + 0.5) * self.h)
    }

    fn cell_of(&self, p: [f64; 3]) -> usize {
        let i: [usize; 3] =
            std::array::from_fn(|a| (((p[a] - self.origin[a]) / self.h).floor().max(0.0) as usize).min(self.n[a] - 1));
        self.index(i)
    }

    /// A* from `from` to `to` with step cost h·|offset|·(1 + penalty[cell entered]); the cells
    /// of the cheapest path, or `None` when the free cells do not connect them.
    fn search(&self, from: usize, to: usize, penalty: &[f64]) -> Option<Vec<usize>> {
        #[derive(PartialEq)]
        struct Open(f64, usize);
        impl Eq for Open {}
        impl PartialOrd for Open {
            fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
                Some(self.cmp(o))
            }
        }
        impl Ord for Open {
            fn cmp(&self, o: &Self) -> Ordering {
                o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
            }
        }
        let goal = self.centre(to);
        let heuristic = |c: usize| distance(self.centre(c), goal);
        let mut cost = vec![f64::INFINITY; self.blocked.len()];
        let mut parent = vec![usize::MAX; self.blocked.len()];
        let mut open = BinaryHeap::new();
        cost[from] = 0.0;
        open.push(Open(heuristic(from), from));
        while let Some(Open(f, c)) = open.pop() {
            if c == to {
                let mut path = vec![to];
                while *path.last().unwrap() != from {
                    path.push(parent[*path.last().unwrap()]);
                }
                path.reverse();
                return Some(path);
            }
            if f > cost[c] + heuristic(c) + 1e-12 {
                continue;
            }
            let at = self.coords(c);
            for dz in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        if dx == 0 && dy == 0 && dz == 0 {
                            continue;
                        }
                        let next = [at[0] as i64 + dx, at[1] as i64 + dy, at[2] as i64 + dz];
                        if (0..3).any(|a| next[a] < 0 || next[a] >= self.n[a] as i64) {
                            continue;
                        }
                        let m = self.index(next.map(|x| x as usize));
                        if self.blocked[m] {
                            continue;
                        }
                        let step = self.h * ((dx * dx + dy * dy + dz * dz) as f64).sqrt() * (1.0 + penalty[m]);
                        let through = cost[c] + step;
                        if through < cost[m] {
                            cost[m] = through;
                            parent[m] = c;
                            open.push(Open(through + heuristic(m), m));
                        }
                    }
                }
            }
        }
        None
    }
}

/// The polyline start → cell centres → goal pulled taut: from each kept point, on along the
/// path while the segment to the next point enters no grown box. (Not to the farthest visible
/// point: that could jump to another corridor, through a window the route went around.)
fn shortcut(points: &[[f64; 3]], grown: &[Aabb<3>]) -> Vec<[f64; 3]> {
    let clear = |a: [f64; 3], b: [f64; 3]| grown.iter().all(|g| !segment_enters(g, a, b));
    let mut out = vec![points[0]];
    let mut i = 0;
    while i + 1 < points.len() {
        let mut j = i + 1;
        while j + 1 < points.len() && clear(points[i], points[j + 1]) {
            j += 1;
        }
        out.push(points[j]);
        i = j;
    }
    out
}

/// The side of box `b` a polyline passes on: the axis and sign of its closest approach's offset
/// from the box's centre, per axis relative to the box's half-size.
fn side(b: &Aabb<3>, waypoints: &[[f64; 3]]) -> String {
    let mut best = (f64::INFINITY, [0.0; 3]);
    for w in waypoints.windows(2) {
        let v: [f64; 3] = std::array::from_fn(|i| w[1][i] - w[0][i]);
        let (d, t) = b.min_along(w[0], v, [0.0; 3], 1.0);
        if d < best.0 {
            best = (d, std::array::from_fn(|i| w[0][i] + t * v[i]));
        }
    }
    let q = best.1;
    // The offset from the box's nearest point, per axis relative to the box's half-size, so that
    // a point beside a thin tall box counts as beside, not over.
    let offset: [f64; 3] = std::array::from_fn(|i| {
        let half = 0.5 * (b.max[i] - b.min[i]);
        let centre = 0.5 * (b.max[i] + b.min[i]);
        (q[i] - centre) / half.max(1e-12)
    });
    let axis = (0..3).max_by(|&a, &c| offset[a].abs().total_cmp(&offset[c].abs()).then(c.cmp(&a))).unwrap_or(0);
    let names = [["-x", "+x"], ["-y", "+y"], ["under", "over"]];
    names[axis][usize::from(offset[axis] > 0.0)].to_string()
}

/// Up to `k` routes from `start` to `goal` around `boxes` grown by `margin`, with pairwise
/// different signatures, shortest first; empty when the grown free space does not connect them.
pub fn find_spatial_routes(
    boxes: &[Aabb<3>],
    start: [f64; 3],
    goal: [f64; 3],
    margin: f64,
    k: usize,
) -> Vec<SpatialRoute> {
    let grown = grown_boxes(boxes, start, goal, margin);
    let lattice = Lattice::new(&grown, start, goal, margin);
    let (from, to) = (lattice.cell_of(start), lattice.cell_of(goal));
    let mut penalty = vec![0.0; lattice.blocked.len()];
    let mut routes: Vec<SpatialRoute> = Vec::new();
    for _ in 0..k.saturating_mul(ATTEMPTS_PER_ROUTE) {
        if routes.len() >= k {
            break;
        }
        let Some(cells) = lattice.search(from, to, &penalty) else { break };
        let mut points = vec![start];
        points.extend(cells[1..cells.len().saturating_sub(1)].iter().map(|&c| lattice.centre(c)));
        points.push(goal);
        let waypoints = shortcut(&points, &grown);
        let sides: Vec<String> = boxes.iter().map(|b| side(b, &waypoints)).collect();
        if !routes.iter().any(|r| r.sides == sides) {
            let length = waypoints.windows(2).map(|w| distance(w[0], w[1])).sum();
            routes.push(SpatialRoute { waypoints, length, sides });
        }
        for &c in &cells {
            let at = lattice.coords(c);
            for dz in -NEAR_ROUTE_CELLS..=NEAR_ROUTE_CELLS {
                for dy in -NEAR_ROUTE_CELLS..=NEAR_ROUTE_CELLS {
                    for dx in -NEAR_ROUTE_CELLS..=NEAR_ROUTE_CELLS {
                        let m = [at[0] as i64 + dx, at[1] as i64 + dy, at[2] as i64 + dz];
                        if (0..3).all(|a| m[a] >= 0 && m[a] < lattice.n[a] as i64) {
                            penalty[lattice.index(m.map(|x| x as usize))] += NEAR_ROUTE_PENALTY;
                        }
                    }
                }
            }
        }
    }
    routes.sort_by(|a, b| a.length.total_cmp(&b.length));
    routes
}

/// The point at arc length `s` along the polyline `points`.
fn along(points: &[[f64; 3]], s: f64) -> [f64; 3] {
    let mut s = s.max(0.0);
    for w in points.windows(2) {
        let l = distance(w[0], w[1]);
        if s <= l && l > 0.0 {
            let f = s / l;
            return std::array::from_fn(|i| w[0][i] + f * (w[1][i] - w[0][i]));
        }
        s -= l;
    }
    points[points.len() - 1]
}

/// A starting trajectory along `waypoints` for a 3D problem, made as the planar
/// `guess::route_guess` makes it: targets on the polyline at the arc length of the trapezoidal
/// speed profile (`guess::trapezoid`), controls tracking them step by step (the minimiser of
/// |p_{k+1} − q_{k+1}|² + dt²·|v_{k+1} − w_{k+1}|² per axis, clipped to `limits.max_accel` and
/// `limits.max_accel_norm`, `limits::clip_control`), and
/// the states the exact roll-out of those controls from the start.
pub fn spatial_route_guess(problem: &SpatialProblem<3>, waypoints: &[[f64; 3]]) -> Vec<f64> {
    type P = SpatialProblem<3>;
    let (n, dt) = (problem.steps, problem.dt);
    let horizon = n as f64 * dt;
    let length: f64 = waypoints.windows(2).map(|w| distance(w[0], w[1])).sum();
    let mut accel_limit = problem.max_accel.iter().copied().fold(f64::INFINITY, f64::min);
    if let Some(a) = problem.limits.max_accel_norm {
        accel_limit = accel_limit.min(a);
    }
    let s = trapezoid(length, horizon, accel_limit);
    let q: Vec<[f64; 3]> = (0..=n).map(|k| along(waypoints, s(k as f64 * dt))).collect();
    let w = |k: usize| -> [f64; 3] {
        if k >= n {
            return problem.goal_velocity;
        }
        std::array::from_fn(|i| (q[k + 1][i] - q[k - 1][i]) / (2.0 * dt))
    };
    let mut z = vec![0.0; problem.variables()];
    z[..6].copy_from_slice(&problem.start_state());
    let (mut p, mut v) = (problem.start_position, problem.start_velocity);
    for k in 0..n {
        let target = w(k + 1);
        let mut u: [f64; 3] = std::array::from_fn(|i| {
            let a = p[i] + v[i] * dt - q[k + 1][i];
            let b = v[i] - target[i];
            -(2.0 * a + 4.0 * dt * b) / (5.0 * dt * dt)
        });
        clip_control(&mut u, &problem.max_accel, problem.limits.max_accel_norm);
        z[P::control_index(k)..P::control_index(k) + 3].copy_from_slice(&u);
        for i in 0..3 {
            p[i] += dt * (v[i] + 0.5 * u[i] * dt);
            v[i] += u[i] * dt;
        }
    }
    problem.roll_out(&mut z);
    z
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(min: [f64; 3], max: [f64; 3]) -> Aabb<3> {
        Aabb { min, max }
    }

    /// The route keeps the margin: no segment enters a grown box, so every point of it is at least
    /// the margin from every box.
    fn assert_clear(route: &SpatialRoute, boxes: &[Aabb<3>], margin: f64) {
        for w in route.waypoints.windows(2) {
            let v: [f64; 3] = std::array::from_fn(|i| w[1][i] - w[0][i]);
            for (i, bx) in boxes.iter().enumerate() {
                let (d, _) = bx.min_along(w[0], v, [0.0; 3], 1.0);
                assert!(d >= margin - 1e-9, "box {i}: {d} < margin {margin} on {:?}", route.waypoints);
            }
        }
    }

    #[test]
    fn a_wall_with_a_window_is_passed_through_the_window_first_then_around() {
        // A wall x in [4, 5] over y in [-6, 6], z in [0, 6], with a 2 m × 2 m window at y ∈ [-1, 1],
        // z ∈ [2, 4]; start and goal level with the window's centre.
        let wall = vec![
            b([4.0, -6.0, 0.0], [5.0, -1.0, 6.0]),
            b([4.0, 1.0, 0.0], [5.0, 6.0, 6.0]),
            b([4.0, -1.0, 0.0], [5.0, 1.0, 2.0]),
            b([4.0, -1.0, 4.0], [5.0, 1.0, 6.0]),
        ];
        let (s, g) = ([0.0, 0.0, 3.0], [10.0, 0.0, 3.0]);
        let margin = 0.25;
        let routes = find_spatial_routes(&wall, s, g, margin, 4);
        assert!(routes.len() >= 2, "{routes:?}");
        let first = &routes[0];
        assert!((first.length - 10.0).abs() < 1e-9, "straight through the window: {first:?}");
        assert_eq!(first.waypoints, vec![s, g]);
        for r in &routes {
            assert_clear(r, &wall, margin);
            assert_eq!((r.waypoints[0], *r.waypoints.last().unwrap()), (s, g));
        }
        for w in routes.windows(2) {
            assert!(w[0].length <= w[1].length && w[0].sides != w[1].sides);
        }
        // The next ones go around the wall, over it or through another side of the window frame.
        assert!(routes[1].length > 10.5, "{:?}", routes[1]);
    }

    #[test]
    fn a_start_sealed_in_a_closed_box_has_no_route() {
        let shell = vec![
            b([-2.0, -2.0, -2.0], [2.0, 2.0, -1.0]),
            b([-2.0, -2.0, 1.0], [2.0, 2.0, 2.0]),
            b([-2.0, -2.0, -1.0], [-1.0, 2.0, 1.0]),
            b([1.0, -2.0, -1.0], [2.0, 2.0, 1.0]),
            b([-1.0, -2.0, -1.0], [1.0, -1.0, 1.0]),
            b([-1.0, 1.0, -1.0], [1.0, 2.0, 1.0]),
        ];
        assert!(find_spatial_routes(&shell, [0.0; 3], [8.0, 0.0, 0.0], 0.1, 4).is_empty());
    }

    #[test]
    fn routes_move_with_the_scene_and_a_box_passed_over_is_named_so() {
        let pillar = vec![b([4.0, -1.0, 0.0], [6.0, 1.0, 3.0])];
        let (s, g) = ([0.0, 0.0, 1.0], [10.0, 0.0, 1.0]);
        // No floor in the model: under the pillar is free space too.
        let routes = find_spatial_routes(&pillar, s, g, 0.5, 4);
        let mut sides: Vec<&str> = routes.iter().map(|r| r.sides[0].as_str()).collect();
        sides.sort();
        assert_eq!(sides, ["+y", "-y", "over", "under"], "{routes:?}");
        let offset = [64.0, -32.0, 16.0];
        let shift = |p: [f64; 3]| -> [f64; 3] { std::array::from_fn(|i| p[i] + offset[i]) };
        let moved: Vec<Aabb<3>> = pillar.iter().map(|x| b(shift(x.min), shift(x.max))).collect();
        let again = find_spatial_routes(&moved, shift(s), shift(g), 0.5, 4);
        let lengths = |r: &[SpatialRoute]| r.iter().map(|x| x.length).collect::<Vec<_>>();
        for (a, b) in lengths(&routes).iter().zip(lengths(&again)) {
            assert!((a - b).abs() < 1e-6 * a, "{a} vs {b}");
        }
    }
}
