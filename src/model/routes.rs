//! The global front-end over the free space in the plane (3D: `lattice_routes`): the obstacles
//! grown by a margin (`free_space::grown`), a visibility graph over the grown boxes' corners whose
//! edges keep out of the union of the grown boxes (`free_space::segment_crosses_union`: seams
//! included), and the shortest routes from start to goal that are pairwise homotopy-distinct (an
//! h-signature per obstacle). Pure geometry.
//!
//! The signature of a route counts, per obstacle, its signed crossings of the ray from the
//! obstacle's centre towards the *left* of the line start → goal: 1 when the route passes the
//! obstacle on its left, 0 when it passes on its right (or not at all: behind the start, beyond
//! the goal). Two routes with the same ends and the same signature differ by a loop of winding
//! number 0 around every centre, so distinct signatures are distinct homotopy classes.
//!
//! `routes` is a Dijkstra search over (graph node, signature) pairs: the k-th goal state it
//! settles is the shortest route of the k-th shortest signature class, so the first `k` goal
//! states are the k shortest routes that are pairwise distinct (with at most one winding per
//! obstacle, `MAX_WINDING`). Deterministic: ties are broken by insertion order.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use std::time::Instant;

use crate::model::box_index::BoxIndex;
use crate::model::clearance::Rect;
use crate::model::free_space::{Budget, Extent, Found, grown, inside_union, segment_crosses_union, tolerance};
use crate::model::kinematics::Point;

/// `initial_guess.routes` when not set.
pub const DEFAULT_ROUTES: usize = 8;
/// Largest `initial_guess.routes`.
pub const MAX_ROUTES: usize = 64;
/// Most obstacles the front-end accepts: the visibility graph has (4·obstacles)² candidate
/// edges, each tested against the boxes near it (the first trunk a blocked edge meets ends its
/// test). Measured (BENCHMARKS.md (xvi)): a forest of 300 boxes 0.55 s, 1 000 boxes 5.5 s,
/// 3 000 boxes 44 s for 8 routes; `--max-seconds` stops the build and the search.
pub const MAX_ROUTE_OBSTACLES: usize = 5_000;
/// Routes wind at most this many times around an obstacle (either way).
const MAX_WINDING: i8 = 1;
/// Most (node, signature) states the search settles before it gives up on further routes
/// ([`Found::capped`] then says so; the shortest route is found whatever the cap).
pub const MAX_SEARCH_STATES: usize = 200_000;
/// Most edges the class search follows (each copies a signature) before it stops the same way:
/// in a pocket packed with small boxes 200 000 states took 100 s, this stops it in about 5 s.
pub const MAX_SEARCH_EDGES: usize = 1_000_000;

/// Each obstacle grown by `margin`, but never so far that it contains the start or the goal
/// (`free_space::grown`).
pub fn grown_obstacles(obstacles: &[Rect], start: Point, goal: Point, margin: f64) -> Vec<Rect> {
    grown(&extents(obstacles), start, goal, margin).into_iter().map(|[min, max]| Rect { min, max }).collect()
}

fn extents(rects: &[Rect]) -> Vec<Extent<2>> {
    rects.iter().map(|r| [r.min, r.max]).collect()
}

/// One route: a polyline from start to goal through grown corners.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// Start, the corners it turns at, goal.
    pub waypoints: Vec<Point>,
    /// Its length, m.
    pub length: f64,
    /// Per obstacle (config order), its signed crossings of that obstacle's left ray (module note).
    pub signature: Vec<i8>,
}

impl Route {
    /// Per obstacle, which side the route passes it on: `"left"` (signature 1), `"right"` (0;
    /// also an obstacle it does not pass), `"winds -1"` otherwise.
    pub fn sides(&self) -> Vec<String> {
        self.signature
            .iter()
            .map(|&h| match h {
                1 => "left".to_string(),
                0 => "right".to_string(),
                h => format!("winds {h}"),
            })
            .collect()
    }
}

fn distance(a: Point, b: Point) -> f64 {
    (b[0] - a[0]).hypot(b[1] - a[1])
}

/// The visibility graph over the grown boxes' corners, with start (node 0) and goal (node 1).
#[derive(Debug, Clone)]
pub struct FreeSpace {
    /// The grown obstacles.
    pub grown: Vec<Rect>,
    /// Node positions: start, goal, then the corners not inside another grown box.
    pub nodes: Vec<Point>,
    /// Per node, the edges (other node, length, signature change: sparse (obstacle, ±1)).
    edges: Vec<Vec<Edge>>,
}

/// A corner node: its box and which corner, (sx, sy) = ±1: the box lies towards −sx, −sy.
type Corner = (usize, f64, f64);

#[derive(Debug, Clone)]
struct Edge {
    to: usize,
    length: f64,
    crossings: Vec<(usize, i8)>,
}

/// The left-ray crossings of the segment a → b (module note), given the centres and the unit
/// direction `d` of start → goal: (obstacle, +1 forward along d, −1 backward). A vertex exactly
/// on a ray's line counts as ahead of it (half-open), so consecutive segments never double-count.
fn ray_crossings(a: Point, b: Point, centres: &[Point], d: [f64; 2]) -> Vec<(usize, i8)> {
    let left = [-d[1], d[0]];
    let mut out = Vec::new();
    for (i, c) in centres.iter().enumerate() {
        let rel = |p: Point| [p[0] - c[0], p[1] - c[1]];
        let (ra, rb) = (rel(a), rel(b));
        let (ua, ub) = (ra[0] * d[0] + ra[1] * d[1], rb[0] * d[0] + rb[1] * d[1]);
        if (ua < 0.0) == (ub < 0.0) {
            continue;
        }
        let (wa, wb) = (ra[0] * left[0] + ra[1] * left[1], rb[0] * left[0] + rb[1] * left[1]);
        let t = ua / (ua - ub);
        if wa + t * (wb - wa) > 0.0 {
            out.push((i, if ua < 0.0 { 1 } else { -1 }));
        }
    }
    out
}

/// The boxes of a free space by a hierarchy, for the tests that only boxes within `eps` meet.
struct Near<'a> {
    boxes: &'a [Extent<2>],
    index: BoxIndex<2>,
    eps: f64,
}

impl<'a> Near<'a> {
    fn new(boxes: &'a [Extent<2>], eps: f64) -> Near<'a> {
        let (lo, hi): (Vec<[f64; 2]>, Vec<[f64; 2]>) = boxes.iter().map(|b| (b[0], b[1])).unzip();
        Near { boxes, index: BoxIndex::from_corners(&lo, &hi), eps }
    }

    /// The boxes that come within 2·eps of the region `lo..hi`, in index order.
    fn around<'s>(
        &'s self,
        lo: Point,
        hi: Point,
        near: &'s mut Vec<usize>,
    ) -> impl Iterator<Item = &'a Extent<2>> + 's {
        let grow = 2.0 * self.eps;
        self.index.overlapping(lo.map(|x| x - grow), hi.map(|x| x + grow), near);
        near.iter().map(|&i| &self.boxes[i])
    }
}

impl Near<'_> {
    /// [`segment_crosses_union`] of a → b against every box, from the boxes within 2·eps of the
    /// segment itself (not of its bounding box): a box whose interior it crosses ends the search
    /// at once (a long edge through a forest is blocked by the first trunk the hierarchy finds);
    /// otherwise the ones it touches go to the full test (seams), in index order.
    fn segment_crosses(&self, a: Point, b: Point, touched: &mut Vec<usize>) -> bool {
        touched.clear();
        let through_one = self.index.segment_any(a, b, 2.0 * self.eps, |i| {
            touched.push(i);
            segment_crosses_union(a, b, std::iter::once(&self.boxes[i]), self.eps)
        });
        if through_one {
            return true;
        }
        touched.sort_unstable();
        segment_crosses_union(a, b, touched.iter().map(|&i| &self.boxes[i]), self.eps)
    }
}

/// The obstacle centres sorted by their coordinate along start → goal, so the left rays a
/// segment may cross (a centre whose projection lies between the segment's ends', widened by
/// the rounding of [`ray_crossings`]'s differences) are found by bisection; the crossings are
/// then [`ray_crossings`]'s own test on those, in obstacle order: the same list as over all.
struct Rays {
    d: [f64; 2],
    /// (c·d, obstacle), ascending.
    along: Vec<(f64, usize)>,
    /// The widening: far above the rounding of (p − c)·d against p·d − c·d.
    slack: f64,
}

impl Rays {
    fn new(centres: &[Point], d: [f64; 2], points: &[Point]) -> Rays {
        let mut along: Vec<(f64, usize)> =
            centres.iter().enumerate().map(|(i, c)| (c[0] * d[0] + c[1] * d[1], i)).collect();
        along.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let scale = centres.iter().chain(points).flatten().map(|x| x.abs()).fold(0.0, f64::max);
        Rays { d, along, slack: 1e-9 * (1.0 + scale) }
    }

    fn crossings(&self, a: Point, b: Point, centres: &[Point], candidates: &mut Vec<usize>) -> Vec<(usize, i8)> {
        let (pa, pb) = (a[0] * self.d[0] + a[1] * self.d[1], b[0] * self.d[0] + b[1] * self.d[1]);
        let (lo, hi) = (pa.min(pb) - self.slack, pa.max(pb) + self.slack);
        if !(lo.is_finite() && hi.is_finite()) {
            return ray_crossings(a, b, centres, self.d);
        }
        let first = self.along.partition_point(|&(u, _)| u < lo);
        candidates.clear();
        candidates.extend(self.along[first..].iter().take_while(|&&(u, _)| u <= hi).map(|&(_, i)| i));
        candidates.sort_unstable();
        let mut out = Vec::new();
        for &i in candidates.iter() {
            out.extend(ray_crossings(a, b, &centres[i..=i], self.d).into_iter().map(|(_, s)| (i, s)));
        }
        out
    }
}

/// The unit direction start → goal (+x when they coincide).
fn direction(start: Point, goal: Point) -> [f64; 2] {
    let l = distance(start, goal);
    if l > 0.0 { [(goal[0] - start[0]) / l, (goal[1] - start[1]) / l] } else { [1.0, 0.0] }
}

impl FreeSpace {
    /// The visibility graph of the free space outside `grown`. A corner inside the union of the
    /// grown boxes is no node; an edge that passes through the union's interior (through a box or
    /// along a seam of touching boxes) is dropped, and so is one that leaves a corner into its
    /// own box's side (not tangent to it: no shortest route turns there; the brute-force tests
    /// keep those edges to check that claim). `None` when `budget` ran out while building it.
    pub fn new(
        grown: &[Rect],
        start: Point,
        goal: Point,
        obstacles: &[Rect],
        budget: &mut Budget,
    ) -> Option<FreeSpace> {
        Self::build(grown, start, goal, obstacles, false, budget)
    }

    fn build(
        grown: &[Rect],
        start: Point,
        goal: Point,
        obstacles: &[Rect],
        all_edges: bool,
        budget: &mut Budget,
    ) -> Option<FreeSpace> {
        let boxes = extents(grown);
        let eps = tolerance(&boxes, &[start, goal]);
        // The boxes near a point or a segment, from a hierarchy: every test below meets only
        // boxes within `eps` of what it tests, so the boxes farther than 2·eps are left out and
        // the answers are those over every box.
        let index = Near::new(&boxes, eps);
        let mut near = Vec::new();
        let mut nodes: Vec<(Point, Option<Corner>)> = vec![(start, None), (goal, None)];
        for (b, r) in grown.iter().enumerate() {
            for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let p = [if sx > 0.0 { r.max[0] } else { r.min[0] }, if sy > 0.0 { r.max[1] } else { r.min[1] }];
                if !inside_union(p, index.around(p, p, &mut near), eps) {
                    nodes.push((p, Some((b, sx, sy))));
                }
            }
        }
        let centres: Vec<Point> = obstacles.iter().map(Rect::centre).collect();
        let d = direction(start, goal);
        let rays = Rays::new(&centres, d, &nodes.iter().map(|n| n.0).collect::<Vec<_>>());
        let mut candidates = Vec::new();
        let tangent = |node: &(Point, Option<Corner>), e: [f64; 2]| match node.1 {
            None => true,
            Some((_, sx, sy)) => {
                // Cross products of e with the box's two edge directions at the corner.
                let c1 = e[1] * sx; // cross(e, (−sx, 0))
                let c2 = -e[0] * sy; // cross(e, (0, −sy))
                c1 * c2 >= 0.0
            }
        };
        let mut edges = vec![Vec::new(); nodes.len()];
        for i in 0..nodes.len() {
            if budget.spent() {
                return None;
            }
            for j in i + 1..nodes.len() {
                let (a, b) = (nodes[i].0, nodes[j].0);
                let e = [b[0] - a[0], b[1] - a[1]];
                let tangent_at_both = tangent(&nodes[i], e) && tangent(&nodes[j], [-e[0], -e[1]]);
                if !all_edges && !tangent_at_both {
                    continue;
                }
                if index.segment_crosses(a, b, &mut near) {
                    continue;
                }
                let length = distance(a, b);
                let forward = rays.crossings(a, b, &centres, &mut candidates);
                let backward = forward.iter().map(|&(o, s)| (o, -s)).collect();
                edges[i].push(Edge { to: j, length, crossings: forward });
                edges[j].push(Edge { to: i, length, crossings: backward });
            }
        }
        Some(FreeSpace { grown: grown.to_vec(), nodes: nodes.into_iter().map(|n| n.0).collect(), edges })
    }

    /// Up to `k` shortest routes from start to goal with pairwise distinct signatures, shortest
    /// first (module note); empty when the free space does not connect them. The search is over
    /// walks; a class whose shortest walk passes a node twice (it loops around something) is
    /// left out, so every route is a simple path, the shortest of its class. When `budget` runs
    /// out, the routes settled so far (the first of the full list). With the second value true
    /// the search stopped at [`MAX_SEARCH_STATES`] or [`MAX_SEARCH_EDGES`] with fewer than `k`: the routes are then the
    /// first of the full list, and at least the shortest route (a plain shortest path on the
    /// graph when the class search had settled none).
    ///
    /// The search is A*: a state's key is its length plus the straight distance from its node to
    /// the goal (shrunk by 1e-9 so that rounding keeps it below every walk's rest), so it settles
    /// only states that may lie on a route shorter than the k-th, and the goal states still come
    /// out shortest first.
    pub fn routes(&self, k: usize, obstacles: usize, budget: &mut Budget) -> (Vec<Route>, bool) {
        #[derive(PartialEq)]
        struct Queued(f64, usize);
        impl Eq for Queued {}
        impl Ord for Queued {
            fn cmp(&self, other: &Self) -> Ordering {
                // A min-heap on the length; the earlier state first on ties.
                other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
            }
        }
        impl PartialOrd for Queued {
            fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
                Some(self.cmp(other))
            }
        }
        struct State {
            node: usize,
            signature: Vec<(usize, i8)>,
            length: f64,
            parent: Option<usize>,
            settled: bool,
        }
        let simple = |states: &[State], s: usize| {
            let mut seen = vec![false; self.nodes.len()];
            let mut at = Some(s);
            while let Some(i) = at {
                if std::mem::replace(&mut seen[states[i].node], true) {
                    return false;
                }
                at = states[i].parent;
            }
            true
        };
        let mut states = vec![State { node: 0, signature: Vec::new(), length: 0.0, parent: None, settled: false }];
        let mut index: HashMap<(usize, Vec<(usize, i8)>), usize> = HashMap::new();
        index.insert((0, Vec::new()), 0);
        let goal = self.nodes[1];
        let rest: Vec<f64> = self.nodes.iter().map(|&p| distance(p, goal) * (1.0 - 1e-9)).collect();
        let mut heap = BinaryHeap::from([Queued(rest[0], 0)]);
        let mut found = Vec::new();
        let (mut settled, mut followed) = (0, 0);
        let mut capped = false;
        while let Some(Queued(_, s)) = heap.pop() {
            if found.len() >= k || budget.spent() {
                break;
            }
            if settled >= MAX_SEARCH_STATES || followed >= MAX_SEARCH_EDGES {
                capped = true;
                break;
            }
            if states[s].settled {
                continue;
            }
            states[s].settled = true;
            settled += 1;
            if states[s].node == 1 {
                // A walk that passes a node twice holds a loop around some obstacles: no route.
                if simple(&states, s) {
                    found.push(s);
                }
                continue;
            }
            followed += self.edges[states[s].node].len();
            for e in &self.edges[states[s].node] {
                if e.to == 0 {
                    continue;
                }
                let Some(signature) = add(&states[s].signature, &e.crossings) else { continue };
                let length = states[s].length + e.length;
                let key = (e.to, signature);
                match index.get(&key) {
                    Some(&t) if states[t].settled || states[t].length <= length => {}
                    Some(&t) => {
                        states[t].length = length;
                        states[t].parent = Some(s);
                        heap.push(Queued(length + rest[e.to], t));
                    }
                    None => {
                        let t = states.len();
                        states.push(State {
                            node: key.0,
                            signature: key.1.clone(),
                            length,
                            parent: Some(s),
                            settled: false,
                        });
                        index.insert(key, t);
                        heap.push(Queued(length + rest[e.to], t));
                    }
                }
            }
        }
        if capped && found.is_empty() {
            return (self.shortest_path(obstacles).into_iter().collect(), true);
        }
        let routes = found
            .into_iter()
            .map(|s| {
                let mut waypoints = Vec::new();
                let mut at = Some(s);
                while let Some(i) = at {
                    waypoints.push(self.nodes[states[i].node]);
                    at = states[i].parent;
                }
                waypoints.reverse();
                let mut signature = vec![0; obstacles];
                for &(o, h) in &states[s].signature {
                    signature[o] = h;
                }
                Route { waypoints, length: states[s].length, signature }
            })
            .collect();
        (routes, capped)
    }

    /// The shortest route on the graph whatever its class (Dijkstra over the nodes alone), with
    /// its signature; `None` when start and goal are not connected.
    fn shortest_path(&self, obstacles: usize) -> Option<Route> {
        let n = self.nodes.len();
        let mut dist = vec![f64::INFINITY; n];
        let mut parent: Vec<Option<(usize, usize)>> = vec![None; n];
        let mut done = vec![false; n];
        dist[0] = 0.0;
        let mut heap = BinaryHeap::from([std::cmp::Reverse((Length(0.0), 0usize))]);
        while let Some(std::cmp::Reverse((Length(d), u))) = heap.pop() {
            if std::mem::replace(&mut done[u], true) {
                continue;
            }
            if u == 1 {
                break;
            }
            for (j, e) in self.edges[u].iter().enumerate() {
                let l = d + e.length;
                if l < dist[e.to] {
                    dist[e.to] = l;
                    parent[e.to] = Some((u, j));
                    heap.push(std::cmp::Reverse((Length(l), e.to)));
                }
            }
        }
        if !done[1] {
            return None;
        }
        let (mut waypoints, mut signature) = (vec![self.nodes[1]], vec![0i8; obstacles]);
        let mut at = 1;
        while let Some((u, j)) = parent[at] {
            for &(o, h) in &self.edges[u][j].crossings {
                signature[o] += h;
            }
            waypoints.push(self.nodes[u]);
            at = u;
        }
        waypoints.reverse();
        Some(Route { waypoints, length: dist[1], signature })
    }
}

/// A length ordered by `total_cmp` (for the heap of [`FreeSpace::shortest_path`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Length(f64);
impl Eq for Length {}
impl PartialOrd for Length {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Length {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The sparse signature `a` plus the crossings `b`; `None` beyond `MAX_WINDING`.
fn add(a: &[(usize, i8)], b: &[(usize, i8)]) -> Option<Vec<(usize, i8)>> {
    let mut out = a.to_vec();
    for &(o, s) in b {
        match out.binary_search_by_key(&o, |e| e.0) {
            Ok(i) => {
                let h = out[i].1 + s;
                if h.abs() > MAX_WINDING {
                    return None;
                }
                if h == 0 {
                    out.remove(i);
                } else {
                    out[i].1 = h;
                }
            }
            Err(i) => out.insert(i, (o, s)),
        }
    }
    Some(out)
}

/// The front-end in one call: grow `obstacles` by `margin` (`grown_obstacles`), build the
/// visibility graph and return up to `k` homotopy-distinct shortest routes from start to goal,
/// stopping at `deadline`.
pub fn find_routes(
    obstacles: &[Rect],
    start: Point,
    goal: Point,
    margin: f64,
    k: usize,
    deadline: Option<Instant>,
) -> Found<Route> {
    let mut budget = Budget::new(deadline);
    let grown = grown_obstacles(obstacles, start, goal, margin);
    let (routes, capped) = match FreeSpace::new(&grown, start, goal, obstacles, &mut budget) {
        Some(space) => space.routes(k, obstacles.len(), &mut budget),
        None => (Vec::new(), false),
    };
    Found { routes, cut_short: budget.was_spent(), capped }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(min: [f64; 2], max: [f64; 2]) -> Rect {
        Rect { min, max }
    }

    /// Winding number of the closed polygon `loop_` around `c`, by summing angles.
    fn winding(loop_: &[Point], c: Point) -> i64 {
        let mut total = 0.0;
        for w in loop_.windows(2) {
            let a = (w[0][1] - c[1]).atan2(w[0][0] - c[0]);
            let b = (w[1][1] - c[1]).atan2(w[1][0] - c[0]);
            let mut delta = b - a;
            while delta > std::f64::consts::PI {
                delta -= 2.0 * std::f64::consts::PI;
            }
            while delta < -std::f64::consts::PI {
                delta += 2.0 * std::f64::consts::PI;
            }
            total += delta;
        }
        (total / (2.0 * std::f64::consts::PI)).round() as i64
    }

    /// The loop path `p` then `q` backwards.
    fn loop_of(p: &[Point], q: &[Point]) -> Vec<Point> {
        p.iter().chain(q.iter().rev().skip(1)).copied().collect()
    }

    /// Brute force: every simple path of the full visibility graph (no tangency filter), grouped
    /// by the winding numbers of (path, reference path reversed) around each centre, shortest per
    /// class, sorted by length.
    fn brute_force(obstacles: &[Rect], start: Point, goal: Point, margin: f64) -> Vec<(f64, Vec<i64>)> {
        let grown = grown_obstacles(obstacles, start, goal, margin);
        let full = FreeSpace::build(&grown, start, goal, obstacles, true, &mut Budget::new(None)).unwrap();
        let mut paths: Vec<(f64, Vec<Point>)> = Vec::new();
        fn dfs(
            g: &FreeSpace,
            at: usize,
            seen: &mut Vec<bool>,
            path: &mut Vec<usize>,
            len: f64,
            out: &mut Vec<(f64, Vec<Point>)>,
        ) {
            if at == 1 {
                out.push((len, path.iter().map(|&i| g.nodes[i]).collect()));
                return;
            }
            for e in &g.edges[at] {
                if !seen[e.to] {
                    seen[e.to] = true;
                    path.push(e.to);
                    dfs(g, e.to, seen, path, len + e.length, out);
                    path.pop();
                    seen[e.to] = false;
                }
            }
        }
        let mut seen = vec![false; full.nodes.len()];
        seen[0] = true;
        dfs(&full, 0, &mut seen, &mut vec![0], 0.0, &mut paths);
        paths.sort_by(|a, b| a.0.total_cmp(&b.0));
        let Some(reference) = paths.first().map(|p| p.1.clone()) else { return Vec::new() };
        let centres: Vec<Point> = obstacles.iter().map(Rect::centre).collect();
        let mut best: Vec<(f64, Vec<i64>)> = Vec::new();
        for (len, p) in &paths {
            let key: Vec<i64> = centres.iter().map(|&c| winding(&loop_of(p, &reference), c)).collect();
            if !best.iter().any(|b| b.1 == key) {
                best.push((*len, key));
            }
        }
        best
    }

    /// What `routes` promises, against brute force over the simple paths of the full graph.
    fn check_against_brute_force(obstacles: &[Rect], start: Point, goal: Point, margin: f64, k: usize) {
        let routes = find_routes(obstacles, start, goal, margin, k, None).routes;
        let brute = brute_force(obstacles, start, goal, margin);
        assert!(!routes.is_empty() && routes.len() <= k, "route count: {routes:?} vs {brute:?}");
        let centres: Vec<Point> = obstacles.iter().map(Rect::centre).collect();
        let reference = &routes[0].waypoints;
        // The shortest classes agree exactly (further down, a class whose shortest walk loops is
        // left out, so the lists may part).
        for (i, (r, b)) in routes.iter().zip(&brute).take(3).enumerate() {
            assert!((r.length - b.0).abs() < 1e-9, "route {i}: length {} vs brute force {}", r.length, b.0);
        }
        assert!(routes.windows(2).all(|w| w[0].length <= w[1].length), "shortest first");
        let grown = extents(&grown_obstacles(obstacles, start, goal, margin));
        let mut classes = Vec::new();
        for (i, r) in routes.iter().enumerate() {
            let mut nodes = r.waypoints.clone();
            nodes.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
            nodes.dedup();
            assert_eq!(nodes.len(), r.waypoints.len(), "route {i} is a simple path");
            let key: Vec<i64> = centres.iter().map(|&c| winding(&loop_of(&r.waypoints, reference), c)).collect();
            let class = brute.iter().find(|x| x.1 == key).expect("the route's class is one brute force found");
            assert!((class.0 - r.length).abs() < 1e-9, "route {i} is the shortest of its class");
            // The signature difference from route 0 is minus that winding (the h-signature's
            // promise): the loop passes the left ray forward on route i, so it turns clockwise.
            let diff: Vec<i64> =
                r.signature.iter().zip(&routes[0].signature).map(|(&a, &b)| i64::from(b) - i64::from(a)).collect();
            assert_eq!(diff, key, "route {i}: signature vs winding");
            assert!(!classes.contains(&key), "route {i}: a class already listed");
            classes.push(key);
            // Every leg keeps out of every grown box.
            for w in r.waypoints.windows(2) {
                assert!(!segment_crosses_union(w[0], w[1], &grown, 1e-9), "route {i} crosses {grown:?}");
            }
        }
    }

    #[test]
    fn one_box_has_two_routes_left_and_right_as_long_as_brute_force_says() {
        let obstacles = [rect([4.0, -1.0], [6.0, 2.0])];
        let routes = find_routes(&obstacles, [0.0, 0.0], [10.0, 0.0], 0.5, 8, None).routes;
        assert_eq!(routes.len(), 2);
        // Below (right, looking along +x): corners (3.5, −1.5), (6.5, −1.5).
        let below = 2.0 * 3.5f64.hypot(1.5) + 3.0;
        assert!((routes[0].length - below).abs() < 1e-12, "{routes:?}");
        assert_eq!(routes[0].sides(), vec!["right"]);
        assert_eq!(routes[0].waypoints, vec![[0.0, 0.0], [3.5, -1.5], [6.5, -1.5], [10.0, 0.0]]);
        assert_eq!(routes[1].sides(), vec!["left"]);
        assert!((routes[1].length - (2.0 * 3.5f64.hypot(2.5) + 3.0)).abs() < 1e-12);
        check_against_brute_force(&obstacles, [0.0, 0.0], [10.0, 0.0], 0.5, 8);
    }

    #[test]
    fn small_scenes_match_brute_force() {
        let scenes: Vec<(Vec<Rect>, Point, Point, f64)> = vec![
            (vec![rect([3.5, 2.5], [6.2, 5.5])], [0.0, 0.0], [10.0, 8.0], 0.3),
            (vec![rect([2.0, -1.3], [3.1, 1.7]), rect([6.0, -2.2], [7.4, 0.9])], [0.0, 0.1], [10.0, -0.3], 0.25),
            (vec![rect([2.0, 0.5], [3.0, 4.0]), rect([5.0, -4.0], [6.2, -0.4])], [0.0, 0.0], [9.0, 0.7], 0.4),
            // Overlapping when grown: one block.
            (vec![rect([3.0, -2.0], [4.0, 0.1]), rect([4.3, -0.5], [5.0, 2.4])], [0.0, 0.3], [8.0, 0.0], 0.2),
        ];
        for (obstacles, s, g, m) in &scenes {
            check_against_brute_force(obstacles, *s, *g, *m, 8);
            check_against_brute_force(obstacles, *s, *g, *m, 2);
        }
    }

    #[test]
    fn a_goal_inside_a_u_open_away_from_the_start_is_reached_through_the_opening() {
        // Three walls: left wall x ∈ [4, 4.4], floor and ceiling, open towards +x.
        let u = [rect([4.0, -3.0], [4.4, 3.0]), rect([4.0, -3.0], [9.0, -2.6]), rect([4.0, 2.6], [9.0, 3.0])];
        let routes = find_routes(&u, [0.0, 0.0], [6.0, 0.0], 0.5, 8, None).routes;
        assert!(!routes.is_empty());
        // The shortest goes round a corner of the U and back in through the opening at x = 9.5.
        assert!(routes[0].waypoints.iter().any(|p| p[0] >= 9.5 - 1e-12), "{:?}", routes[0]);
        let lengths: Vec<f64> = routes.iter().map(|r| r.length).collect();
        assert!(lengths.windows(2).all(|w| w[0] <= w[1]), "{lengths:?}");
        let mut signatures: Vec<&Vec<i8>> = routes.iter().map(|r| &r.signature).collect();
        signatures.dedup();
        assert_eq!(signatures.len(), routes.len(), "distinct signatures");
    }

    #[test]
    fn a_start_walled_in_at_the_margin_has_no_route() {
        // A ring of four boxes with 0.6 m gaps: open at margin 0.2, closed at margin 0.4.
        let ring = [
            rect([-3.0, -3.0], [3.0, -2.0]),
            rect([-3.0, 2.0], [3.0, 3.0]),
            rect([-3.0, -1.4], [-2.0, 1.4]),
            rect([2.0, -1.4], [3.0, 1.4]),
        ];
        // Gaps between the side boxes and the top and bottom: 0.6 m.
        assert!(!find_routes(&ring, [0.0, 0.0], [10.0, 0.0], 0.2, 8, None).routes.is_empty());
        assert!(find_routes(&ring, [0.0, 0.0], [10.0, 0.0], 0.31, 8, None).routes.is_empty());
    }

    #[test]
    fn obstacles_never_grow_over_the_start_or_goal() {
        let r = [rect([1.0, -1.0], [2.0, 1.0])];
        let grown = grown_obstacles(&r, [0.8, 0.0], [5.0, 0.0], 0.5);
        assert!((grown[0].min[0] - 0.8).abs() < 1e-12 && (grown[0].max[0] - 2.2).abs() < 1e-12, "{grown:?}");
        // A start on a grown box's face still has routes.
        assert_eq!(find_routes(&r, [0.8, 0.0], [5.0, 0.0], 0.5, 8, None).routes.len(), 2);
    }

    #[test]
    fn no_route_runs_along_the_seam_of_two_touching_boxes() {
        // A wall of two boxes touching along y = 0, start and goal level with the seam.
        let wall = [rect([4.0, -3.0], [5.0, 0.0]), rect([4.0, 0.0], [5.0, 3.0])];
        let routes = find_routes(&wall, [0.0, 0.0], [9.0, 0.0], 0.0, 8, None).routes;
        assert!(!routes.is_empty());
        // Round an end of the wall: corners (4, ±3) and (5, ±3).
        let around = 2.0 * 4.0f64.hypot(3.0) + 1.0;
        for r in &routes {
            assert!(r.length >= around - 1e-9, "{r:?}");
            for w in r.waypoints.windows(2) {
                let through = (0..=1000).any(|j| {
                    let t = j as f64 / 1000.0;
                    let p = [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
                    p[0] > 4.0 + 1e-9 && p[0] < 5.0 - 1e-9 && p[1].abs() < 3.0 - 1e-9
                });
                assert!(!through, "{r:?}");
            }
        }
        assert_eq!(routes.len(), 2, "round either end: {routes:?}");
    }
}
