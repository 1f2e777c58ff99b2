//! The global front-end on a lattice, in any dimension (`const D`; used in 3D, where the plane's
//! visibility graph and h-signatures (`model::routes`) do not carry over): the boxes grown by a
//! margin (`free_space::grown`), an A* search over a (3^D − 1)-connected lattice of cells whose
//! every step is tested exactly against the union of the grown boxes
//! (`free_space::segment_crosses_union`: thin walls between two cell centres and seams of
//! touching boxes block it, whatever the lattice's alignment), the path pulled taut with the same
//! exact test, and up to k routes with pairwise different side signatures, each found after the
//! cells near the routes before it were made dearer. Every segment of every route returned is
//! checked against the union once more. Pure geometry, deterministic (ties broken by cell
//! index); the search stops at the run's deadline with the routes found so far.
//!
//! A route's signature names, per box, the side of the box it passes on: the axis and sign of
//! the offset of the route's closest approach from the box's centre, per axis relative to the
//! box's half-size (`-x`, `+x`, `-y`, `+y`, `under`, `over`).
//! Two routes with different signatures go around some box differently, so they are different
//! starts for the solver; unlike the planar h-signature (`model::routes`) this does not
//! classify homotopy in general (3D homotopy around boxes is not a side per box), which is why
//! the search is a lattice with penalties rather than an exhaustive class enumeration.
//!
//! The lattice finds passages at least about a cell wide (the cell is 1/`CELLS_ALONG_LONGEST` of
//! the scene's longest side); a narrower gap may be missed, never crossed wrongly.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::time::Instant;

use crate::model::aabb::Aabb;
use crate::model::free_space::{Budget, Extent, Found, grown, inside_union, segment_crosses_union, tolerance};

/// Most cells of the search lattice; the cell size grows to keep within it.
pub const MAX_LATTICE_CELLS: usize = 1_500_000;
/// Cells along the longest side of the search domain, at most.
const CELLS_ALONG_LONGEST: f64 = 48.0;
/// Searches made per route asked for before giving up on further distinct routes.
const ATTEMPTS_PER_ROUTE: usize = 4;
/// The search gives up on further routes after this many searches in a row found none new.
const FRUITLESS_ATTEMPTS: usize = 3;
/// How much dearer a cell near an earlier route becomes (a factor on its step cost, added).
const NEAR_ROUTE_PENALTY: f64 = 16.0;
/// How near, in cells, a cell must be to an earlier route to become dearer.
const NEAR_ROUTE_CELLS: i64 = 3;

/// One route: a polyline from start to goal through free space.
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeRoute<const D: usize> {
    pub waypoints: Vec<[f64; D]>,
    pub length: f64,
    /// Per box, the side it is passed on (see the module note).
    pub sides: Vec<String>,
}

fn extent<const D: usize>(b: &Aabb<D>) -> Extent<D> {
    [b.min, b.max]
}

/// Each box grown by `margin`, but never so far that it contains the start or the goal
/// (`free_space::grown`).
pub fn grown_boxes<const D: usize>(boxes: &[Aabb<D>], start: [f64; D], goal: [f64; D], margin: f64) -> Vec<Aabb<D>> {
    let boxes: Vec<Extent<D>> = boxes.iter().map(extent).collect();
    grown(&boxes, start, goal, margin).into_iter().map(|[min, max]| Aabb { min, max }).collect()
}

fn distance<const D: usize>(a: [f64; D], b: [f64; D]) -> f64 {
    (0..D).map(|i| (b[i] - a[i]).powi(2)).sum::<f64>().sqrt()
}

/// The lattice: cell c at coordinates (i₀, …) has its centre at origin + (i + ½)·h. Node
/// `cells` is the start, node `cells + 1` the goal.
struct Lattice<'a, const D: usize> {
    grown: &'a [Extent<D>],
    eps: f64,
    origin: [f64; D],
    h: f64,
    n: [usize; D],
    cells: usize,
    /// Whether a cell's centre is inside the union of the grown boxes.
    blocked: Vec<bool>,
    /// Per cell, the grown boxes meeting the cube of side 2h around its centre (which holds
    /// every step from it): `near_ids[near_at[c]..near_at[c + 1]]`.
    near_at: Vec<u32>,
    near_ids: Vec<u32>,
    /// The steps to the 3^D − 1 neighbours: coordinate offsets and lengths.
    offsets: Vec<([i64; D], f64)>,
    /// Per cell, which steps are clear (bit s) once bit 63 says they were worked out.
    moves: Vec<u64>,
    start: [f64; D],
    goal: [f64; D],
    /// The cells the start steps to, and per cell whether it steps to the goal.
    from_start: Vec<usize>,
    to_goal: Vec<bool>,
}

const WORKED_OUT: u64 = 1 << 63;

impl<'a, const D: usize> Lattice<'a, D> {
    /// `None` when `budget` ran out while building it.
    fn new(
        grown: &'a [Extent<D>],
        start: [f64; D],
        goal: [f64; D],
        margin: f64,
        budget: &mut Budget,
    ) -> Option<Lattice<'a, D>> {
        assert!(D <= 3, "a step set per cell is a u64 bit set: 3^D − 1 < 63");
        let eps = tolerance(grown, &[start, goal]);
        let mut lo = start.map(|_| f64::INFINITY);
        let mut hi = start.map(|_| f64::NEG_INFINITY);
        for p in grown.iter().flat_map(|b| [b[0], b[1]]).chain([start, goal]) {
            for i in 0..D {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        let longest = (0..D).map(|i| hi[i] - lo[i]).fold(0.0, f64::max).max(1e-9);
        // Room to go around the outside of every box.
        let pad = (0.1 * longest).max(2.0 * margin).max(1e-6);
        let lo = lo.map(|x| x - pad);
        let hi = hi.map(|x| x + pad);
        let extent: [f64; D] = std::array::from_fn(|i| hi[i] - lo[i]);
        let volume: f64 = extent.iter().product();
        let h = (extent.iter().copied().fold(0.0, f64::max) / CELLS_ALONG_LONGEST)
            .max((volume / MAX_LATTICE_CELLS as f64).powf(1.0 / D as f64) * 1.0001);
        let n = extent.map(|e| ((e / h).ceil() as usize).max(1));
        let cells: usize = n.iter().product();
        let mut offsets = Vec::new();
        for code in 0..3usize.pow(D as u32) {
            let mut rest = code;
            let o: [i64; D] = std::array::from_fn(|_| {
                let d = (rest % 3) as i64 - 1;
                rest /= 3;
                d
            });
            if o.iter().any(|&d| d != 0) {
                let length = h * (o.iter().map(|&d| (d * d) as f64).sum::<f64>()).sqrt();
                offsets.push((o, length));
            }
        }
        let mut lattice = Lattice {
            grown,
            eps,
            origin: lo,
            h,
            n,
            cells,
            blocked: vec![false; cells],
            near_at: Vec::new(),
            near_ids: Vec::new(),
            offsets,
            moves: vec![0; cells],
            start,
            goal,
            from_start: Vec::new(),
            to_goal: vec![false; cells],
        };
        // The boxes near each cell, in two passes (count, then fill).
        let ranges: Vec<([usize; D], [usize; D])> = grown.iter().map(|b| lattice.cells_near(b)).collect();
        let mut count = vec![0u32; cells + 1];
        for r in &ranges {
            if budget.spent() {
                return None;
            }
            lattice.for_each_in(r, |c| count[c + 1] += 1);
        }
        for c in 0..cells {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        let mut ids = vec![0u32; count[cells] as usize];
        for (b, r) in ranges.iter().enumerate() {
            if budget.spent() {
                return None;
            }
            lattice.for_each_in(r, |c| {
                ids[fill[c] as usize] = b as u32;
                fill[c] += 1;
            });
        }
        lattice.near_at = count;
        lattice.near_ids = ids;
        for c in 0..cells {
            if lattice.near_at[c] != lattice.near_at[c + 1] {
                if budget.spent() {
                    return None;
                }
                lattice.blocked[c] = inside_union(lattice.centre(c), lattice.near(c), eps);
            }
        }
        // The start's and the goal's links: the cells around theirs whose centre they see.
        for (end, is_start) in [(start, true), (goal, false)] {
            let at = lattice.coords(lattice.cell_of(end));
            for &(o, _) in lattice.offsets.iter().chain(&[([0; D], 0.0)]) {
                let Some(m) = lattice.step(at, o) else { continue };
                if lattice.blocked[m] || lattice.crosses(end, lattice.centre(m), lattice.grown.iter()) {
                    continue;
                }
                if is_start {
                    lattice.from_start.push(m);
                } else {
                    lattice.to_goal[m] = true;
                }
            }
        }
        lattice.from_start.sort_unstable();
        Some(lattice)
    }

    /// The cells (a coordinate range, inclusive) whose step cube (side 2h around the centre)
    /// meets box `b`, one cell more on each side for rounding; empty ranges have lo > hi.
    fn cells_near(&self, b: &Extent<D>) -> ([usize; D], [usize; D]) {
        let mut lo = [0usize; D];
        let mut hi = [0usize; D];
        for i in 0..D {
            let first = ((b[0][i] - self.origin[i]) / self.h - 1.5).floor() - 1.0;
            let last = ((b[1][i] - self.origin[i]) / self.h + 0.5).ceil() + 1.0;
            let top = self.n[i] as f64 - 1.0;
            if last < 0.0 || first > top {
                return ([1; D], [0; D]);
            }
            lo[i] = first.clamp(0.0, top) as usize;
            hi[i] = last.clamp(0.0, top) as usize;
        }
        (lo, hi)
    }

    fn for_each_in(&self, (lo, hi): &([usize; D], [usize; D]), mut f: impl FnMut(usize)) {
        if (0..D).any(|i| lo[i] > hi[i]) {
            return;
        }
        let mut at = *lo;
        loop {
            f(self.index(at));
            let mut i = 0;
            loop {
                if i == D {
                    return;
                }
                if at[i] < hi[i] {
                    at[i] += 1;
                    break;
                }
                at[i] = lo[i];
                i += 1;
            }
        }
    }

    fn near(&self, c: usize) -> impl Iterator<Item = &'a Extent<D>> + '_ {
        let grown = self.grown;
        self.near_ids[self.near_at[c] as usize..self.near_at[c + 1] as usize].iter().map(move |&b| &grown[b as usize])
    }

    fn crosses<'b>(&self, a: [f64; D], b: [f64; D], boxes: impl IntoIterator<Item = &'b Extent<D>>) -> bool {
        segment_crosses_union(a, b, boxes, self.eps)
    }

    fn index(&self, i: [usize; D]) -> usize {
        (0..D).rev().fold(0, |acc, a| acc * self.n[a] + i[a])
    }

    fn coords(&self, c: usize) -> [usize; D] {
        let mut rest = c;
        std::array::from_fn(|a| {
            let x = rest % self.n[a];
            rest /= self.n[a];
            x
        })
    }

    fn centre(&self, c: usize) -> [f64; D] {
        let i = self.coords(c);
        std::array::from_fn(|a| self.origin[a] + (i[a] as f64 + 0.5) * self.h)
    }

    /// A node's position: a cell's centre, the start or the goal.
    fn point(&self, node: usize) -> [f64; D] {
        match node - node.min(self.cells) {
            0 if node < self.cells => self.centre(node),
            0 => self.start,
            _ => self.goal,
        }
    }

    fn cell_of(&self, p: [f64; D]) -> usize {
        let i: [usize; D] =
            std::array::from_fn(|a| (((p[a] - self.origin[a]) / self.h).floor().max(0.0) as usize).min(self.n[a] - 1));
        self.index(i)
    }

    /// The cell at `at` + `o`, if inside the lattice.
    fn step(&self, at: [usize; D], o: [i64; D]) -> Option<usize> {
        let mut next = [0usize; D];
        for a in 0..D {
            let x = at[a] as i64 + o[a];
            if x < 0 || x >= self.n[a] as i64 {
                return None;
            }
            next[a] = x as usize;
        }
        Some(self.index(next))
    }

    /// The clear steps from cell `c` (bit s for `offsets[s]`), worked out once.
    fn moves(&mut self, c: usize) -> u64 {
        if self.moves[c] & WORKED_OUT == 0 {
            let at = self.coords(c);
            let from = self.centre(c);
            let mut bits = WORKED_OUT;
            let quiet = self.near_at[c] == self.near_at[c + 1];
            for (s, &(o, _)) in self.offsets.iter().enumerate() {
                let Some(m) = self.step(at, o) else { continue };
                if self.blocked[m] || (!quiet && self.crosses(from, self.centre(m), self.near(c))) {
                    continue;
                }
                bits |= 1 << s;
            }
            self.moves[c] = bits;
        }
        self.moves[c]
    }

    /// A* from the start to the goal with step cost length·(1 + penalty[cell entered]) (and the
    /// straight segment from start to goal when `direct` and it is clear); the nodes of the
    /// cheapest path (start and goal included), `None` when the lattice does not connect them
    /// or `budget` ran out.
    fn search(&mut self, penalty: &[f64], direct: bool, budget: &mut Budget) -> Option<Vec<usize>> {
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
        let (start, goal) = (self.cells, self.cells + 1);
        let heuristic = |l: &Self, node: usize| distance(l.point(node), l.goal);
        let mut cost = vec![f64::INFINITY; self.cells + 2];
        let mut parent = vec![usize::MAX; self.cells + 2];
        let mut open = BinaryHeap::new();
        cost[start] = 0.0;
        open.push(Open(heuristic(self, start), start));
        while let Some(Open(f, c)) = open.pop() {
            if budget.spent() {
                return None;
            }
            if c == goal {
                let mut path = vec![goal];
                while *path.last().unwrap() != start {
                    path.push(parent[*path.last().unwrap()]);
                }
                path.reverse();
                return Some(path);
            }
            if f > cost[c] + heuristic(self, c) + 1e-12 {
                continue;
            }
            let base = cost[c];
            let mut relax = |open: &mut BinaryHeap<Open>, m: usize, through: f64, l: &Self| {
                if through < cost[m] {
                    cost[m] = through;
                    parent[m] = c;
                    open.push(Open(through + heuristic(l, m), m));
                }
            };
            let here = self.point(c);
            if c == start {
                if direct && !self.crosses(self.start, self.goal, self.grown.iter()) {
                    relax(&mut open, goal, distance(self.start, self.goal), self);
                }
                for i in 0..self.from_start.len() {
                    let m = self.from_start[i];
                    let step = distance(here, self.centre(m)) * (1.0 + penalty[m]);
                    relax(&mut open, m, step, self);
                }
                continue;
            }
            if self.to_goal[c] {
                relax(&mut open, goal, base + distance(here, self.goal), self);
            }
            let moves = self.moves(c);
            let at = self.coords(c);
            for s in 0..self.offsets.len() {
                if moves & (1 << s) == 0 {
                    continue;
                }
                let (o, length) = self.offsets[s];
                let m = self.step(at, o).expect("a clear step stays in the lattice");
                relax(&mut open, m, base + length * (1.0 + penalty[m]), self);
            }
        }
        None
    }

    /// Whether a segment is clear of the union of every grown box.
    fn clear(&self, a: [f64; D], b: [f64; D]) -> bool {
        !self.crosses(a, b, self.grown.iter())
    }
}

/// The polyline start → cell centres → goal pulled taut: from each kept point, on along the
/// path while the segment to the next point is clear of the union (exact). (Not to the
/// farthest visible point: that could jump to another corridor, through a window the route went
/// around.)
fn shortcut<const D: usize>(points: &[[f64; D]], clear: impl Fn([f64; D], [f64; D]) -> bool) -> Vec<[f64; D]> {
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
fn side<const D: usize>(b: &Aabb<D>, waypoints: &[[f64; D]]) -> String {
    let mut best = (f64::INFINITY, [0.0; D]);
    for w in waypoints.windows(2) {
        let v: [f64; D] = std::array::from_fn(|i| w[1][i] - w[0][i]);
        let (d, t) = b.min_along(w[0], v, [0.0; D], 1.0);
        if d < best.0 {
            best = (d, std::array::from_fn(|i| w[0][i] + t * v[i]));
        }
    }
    let q = best.1;
    // The offset from the box's nearest point, per axis relative to the box's half-size, so that
    // a point beside a thin tall box counts as beside, not over.
    let offset: [f64; D] = std::array::from_fn(|i| {
        let half = 0.5 * (b.max[i] - b.min[i]);
        let centre = 0.5 * (b.max[i] + b.min[i]);
        (q[i] - centre) / half.max(1e-12)
    });
    let axis = (0..D).max_by(|&a, &c| offset[a].abs().total_cmp(&offset[c].abs()).then(c.cmp(&a))).unwrap_or(0);
    let names = [["-x", "+x"], ["-y", "+y"], ["under", "over"]];
    names[axis.min(2)][usize::from(offset[axis] > 0.0)].to_string()
}

/// Up to `k` routes from `start` to `goal` around `boxes` grown by `margin`, with pairwise
/// different signatures, shortest first; none when the lattice over the grown free space does
/// not connect them. At `deadline` the search stops with the routes found so far (`cut_short`).
pub fn find_lattice_routes<const D: usize>(
    boxes: &[Aabb<D>],
    start: [f64; D],
    goal: [f64; D],
    margin: f64,
    k: usize,
    deadline: Option<Instant>,
) -> Found<LatticeRoute<D>> {
    let mut budget = Budget::new(deadline);
    let extents: Vec<Extent<D>> = boxes.iter().map(extent).collect();
    let grown = grown(&extents, start, goal, margin);
    let Some(mut lattice) = Lattice::new(&grown, start, goal, margin, &mut budget) else {
        return Found { routes: Vec::new(), cut_short: true, capped: false };
    };
    let mut penalty = vec![0.0; lattice.cells];
    let mut routes: Vec<LatticeRoute<D>> = Vec::new();
    let mut fruitless = 0;
    for attempt in 0..k.saturating_mul(ATTEMPTS_PER_ROUTE) {
        if routes.len() >= k || fruitless >= FRUITLESS_ATTEMPTS {
            break;
        }
        // The straight segment, when clear, is the first route and no later one.
        let Some(nodes) = lattice.search(&penalty, attempt == 0, &mut budget) else { break };
        let points: Vec<[f64; D]> = nodes.iter().map(|&c| lattice.point(c)).collect();
        let waypoints = shortcut(&points, |a, b| lattice.clear(a, b));
        // Every segment once more against the union (a route that failed would be a defect of
        // the search; it is dropped rather than proposed).
        let clear = waypoints.windows(2).all(|w| lattice.clear(w[0], w[1]));
        let sides: Vec<String> = boxes.iter().map(|b| side(b, &waypoints)).collect();
        if clear && !routes.iter().any(|r| r.sides == sides) {
            let length = waypoints.windows(2).map(|w| distance(w[0], w[1])).sum();
            routes.push(LatticeRoute { waypoints, length, sides });
            fruitless = 0;
        } else {
            fruitless += 1;
        }
        for &c in nodes.iter().filter(|&&c| c < lattice.cells) {
            let at = lattice.coords(c);
            let r = NEAR_ROUTE_CELLS as usize;
            let lo: [usize; D] = std::array::from_fn(|i| at[i].saturating_sub(r));
            let hi: [usize; D] = std::array::from_fn(|i| (at[i] + r).min(lattice.n[i] - 1));
            lattice.for_each_in(&(lo, hi), |m| penalty[m] += NEAR_ROUTE_PENALTY);
        }
    }
    routes.sort_by(|a, b| a.length.total_cmp(&b.length));
    Found { routes, cut_short: budget.was_spent(), capped: false }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(min: [f64; 3], max: [f64; 3]) -> Aabb<3> {
        Aabb { min, max }
    }

    /// The route keeps the margin: no segment enters a grown box, so every point of it is at least
    /// the margin from every box.
    fn assert_clear(route: &LatticeRoute<3>, boxes: &[Aabb<3>], margin: f64) {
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
        let routes = find_lattice_routes(&wall, s, g, margin, 4, None).routes;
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
        let found = find_lattice_routes(&shell, [0.0; 3], [8.0, 0.0, 0.0], 0.1, 4, None);
        assert!(found.routes.is_empty() && !found.cut_short);
    }

    #[test]
    fn routes_move_with_the_scene_and_a_box_passed_over_is_named_so() {
        let pillar = vec![b([4.0, -1.0, 0.0], [6.0, 1.0, 3.0])];
        let (s, g) = ([0.0, 0.0, 1.0], [10.0, 0.0, 1.0]);
        // No floor in the model: under the pillar is free space too.
        let routes = find_lattice_routes(&pillar, s, g, 0.5, 4, None).routes;
        let mut sides: Vec<&str> = routes.iter().map(|r| r.sides[0].as_str()).collect();
        sides.sort();
        assert_eq!(sides, ["+y", "-y", "over", "under"], "{routes:?}");
        let offset = [64.0, -32.0, 16.0];
        let shift = |p: [f64; 3]| -> [f64; 3] { std::array::from_fn(|i| p[i] + offset[i]) };
        let moved: Vec<Aabb<3>> = pillar.iter().map(|x| b(shift(x.min), shift(x.max))).collect();
        let again = find_lattice_routes(&moved, shift(s), shift(g), 0.5, 4, None).routes;
        let lengths = |r: &[LatticeRoute<3>]| r.iter().map(|x| x.length).collect::<Vec<_>>();
        for (a, b) in lengths(&routes).iter().zip(lengths(&again)) {
            assert!((a - b).abs() < 1e-6 * a, "{a} vs {b}");
        }
    }

    /// Whether the segment a → b runs inside the open box `g` for more than 1e-9 m (an
    /// independent slab clip; a segment through an edge exactly is a touch).
    fn enters(g: &Aabb<3>, a: [f64; 3], b: [f64; 3]) -> bool {
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for i in 0..3 {
            let d = b[i] - a[i];
            if d == 0.0 {
                if a[i] <= g.min[i] || a[i] >= g.max[i] {
                    return false;
                }
            } else {
                let (t1, t2) = ((g.min[i] - a[i]) / d, (g.max[i] - a[i]) / d);
                lo = lo.max(t1.min(t2));
                hi = hi.min(t1.max(t2));
            }
        }
        (hi - lo) * distance(a, b) > 1e-9
    }

    #[test]
    fn a_wall_thinner_than_a_cell_is_never_crossed_wherever_it_stands_against_the_lattice() {
        // A 0.2 m wall across a 40 m room (floor and ceiling), open at one end.
        for offset in [0.0, 0.1, 0.17] {
            let x = 20.0 + offset;
            let room = vec![
                b([-1.0, -11.0, -1.0], [41.0, 11.0, 0.0]),
                b([-1.0, -11.0, 4.0], [41.0, 11.0, 5.0]),
                b([x, -11.0, 0.0], [x + 0.2, 6.0, 4.0]),
            ];
            let (s, g) = ([2.0, 0.0, 2.0], [38.0, 0.0, 2.0]);
            let found = find_lattice_routes(&room, s, g, 0.0, 3, None);
            assert!(!found.routes.is_empty() && !found.cut_short, "offset {offset}");
            for r in &found.routes {
                for w in r.waypoints.windows(2) {
                    for bx in &room {
                        assert!(!enters(bx, w[0], w[1]), "offset {offset}: {:?} enters {bx:?}", r.waypoints);
                    }
                }
            }
            // Round the wall's open end at y = 6: at least 2·√(18² + 6²).
            assert!(found.routes[0].length >= 2.0 * 18f64.hypot(6.0) - 1e-9, "offset {offset}: {:?}", found.routes[0]);
        }
    }

    #[test]
    fn a_past_deadline_stops_the_search_and_says_so() {
        let pillar = vec![b([4.0, -1.0, 0.0], [6.0, 1.0, 3.0])];
        let found = find_lattice_routes(&pillar, [0.0, 0.0, 1.0], [10.0, 0.0, 1.0], 0.0, 4, Some(Instant::now()));
        assert!(found.cut_short && found.routes.is_empty(), "{found:?}");
    }

    #[test]
    fn the_lattice_works_in_the_plane_too_and_keeps_off_a_seam() {
        // Two touching squares with the goal straight across their shared edge.
        let pair = vec![Aabb { min: [4.0, -2.0], max: [5.0, 0.0] }, Aabb { min: [4.0, 0.0], max: [5.0, 2.0] }];
        let found = find_lattice_routes(&pair, [0.0, 0.0], [9.0, 0.0], 0.0, 4, None);
        assert!(!found.routes.is_empty());
        for r in &found.routes {
            for w in r.waypoints.windows(2) {
                // The seam at y = 0 across x ∈ [4, 5]: a route may not cross it.
                let crosses_seam = (w[0][0] - 4.5) * (w[1][0] - 4.5) <= 0.0 && {
                    let t = if w[1][0] == w[0][0] { 0.0 } else { (4.5 - w[0][0]) / (w[1][0] - w[0][0]) };
                    (w[0][1] + t * (w[1][1] - w[0][1])).abs() < 2.0
                };
                assert!(!crosses_seam, "{:?}", r.waypoints);
            }
            assert!(r.length >= 2.0 * 4.5f64.hypot(2.0) - 1e-9, "{r:?}");
        }
    }
}
