//! Exact continuous-time clearance (minimum signed distance) between one constant-acceleration
//! trajectory segment and one axis-aligned rectangular obstacle, and ([`Obstacles`]) to the
//! union of a set of them, where touching or overlapping rectangles form one solid block.
//!
//! # Method
//!
//! Along a segment `p(tau) = p0 + v0*tau + a*tau^2/2`, `tau in [0, dt]`, the signed distance
//! `sd(p(tau), R)` is continuous and piecewise smooth. Its pieces change only where the path
//! crosses one of the four lines `x = xmin`, `x = xmax`, `y = ymin`, `y = ymax` (region changes)
//! or, strictly inside, where two of the four depths `x - xmin`, `xmax - x`, `y - ymin`,
//! `ymax - y` are equal (a "kink" of their minimum). Within a piece, `sd` is
//!
//! * edge region: `xmin - x(tau)` (or a sibling) -> stationary where `x'(tau) = 0` (resp. `y'`);
//! * corner region: `|p(tau) - c|` -> stationary where `(p - c) . p' = 0`, a cubic in `tau`;
//! * inside: minus one depth (a quadratic) -> stationary where `x' = 0` or `y' = 0`.
//!
//! So the minimiser over `[0, dt]` is always one of: the endpoints; a root of one of the ten
//! quadratics (4 line crossings + 6 pairwise depth equalities); a zero of `x'` or `y'`; or a
//! root of one of the four corner cubics. [`segment_clearance`] collects all of these times
//! (at most ~40, in a fixed-size array, no allocation), evaluates the exact signed distance at
//! each and returns the smallest. Extra candidates are harmless (every candidate is a genuine
//! point of the path), so the set is deliberately a superset, e.g. the vertex of a quadratic with
//! a slightly negative discriminant is added to make grazing contacts robust to rounding.
//!
//! Quadratics use the cancellation-free formula `q = -(b + sign(b) sqrt(D))/2`, roots `q/a`,
//! `c/q`, after normalising the coefficients. Cubics are never solved by Cardano: the roots of
//! the derivative (a quadratic) split `[0, dt]` into monotone pieces, each piece with a sign
//! change holds exactly one root, found by bracketed Newton with bisection fallback; this cannot
//! miss a simple root and converges to ~machine precision.
//!
//! # Union of obstacles
//!
//! Outside the union `U` the signed distance is the distance to the nearest rectangle, so the
//! per-rectangle minimum above is exact there. Inside, it is minus the distance to the union's
//! boundary, which [`Obstacles::new`] cuts into straight [`BoundaryPiece`]s once per obstacle
//! set (per edge line: the part in `U` but not in its interior; only the boxes of the point's
//! cluster matter, since reaching another cluster means leaving `U` first). Along a segment the
//! depth is the minimum over pieces of the distance to a piece, each continuously
//! differentiable off its piece and, in a given region, either `|offset from its line|` or
//! `|p - end|`. The maximum of that minimum over an interval where the path is inside a box
//! is at an end of the interval, at a stationary point of one distance (`x' = 0`, `y' = 0`;
//! the end cubic above), or where two distances are equal: two lines, `s1 = +-s2` (quadratics);
//! two ends, a quadratic; a line and an end, `s^2 = |p - e|^2`, a quartic whose real roots are
//! bracketed between the roots of its derivative (the cubic method again). A piece farther
//! from the segment's bounding box than some piece's farthest corner distance is never the
//! nearest and is skipped. Every candidate is evaluated exactly; extra ones are harmless.
//!
//! Accuracy: distances are exact up to rounding of the inputs, i.e. an absolute error of a few
//! `f64::EPSILON * max|coordinate|` (about 1e-10 m at 1e6 m). Inputs must be finite;
//! non-finite inputs never panic but give an unspecified (possibly NaN) result.
//!
//! The method is planar (four edge lines, four corners): [`Point`] names a position of the
//! plane, but the algorithm itself is written for `DIM` = 2.

use crate::model::aabb::Aabb;
pub use crate::model::aabb::Segment;
use crate::model::kinematics::{Point, Vector};

/// Axis-aligned rectangle `[min[0], max[0]] x [min[1], max[1]]`; requires `min < max` per axis:
/// the box of the plane.
pub type Rect = Aabb<2>;

/// Signed distance of a point to a rectangle (negative inside = minus penetration depth).
///
/// Outside or on the boundary: Euclidean distance to the rectangle (`>= 0`, exactly `0.0` on
/// the boundary). Strictly inside: `-min(x - xmin, xmax - x, y - ymin, ymax - y)`.
pub(crate) fn signed_distance(p: Point, r: &Rect) -> f64 {
    let dx = (r.min[0] - p[0]).max(p[0] - r.max[0]);
    let dy = (r.min[1] - p[1]).max(p[1] - r.max[1]);
    if dx > 0.0 || dy > 0.0 {
        dx.max(0.0).hypot(dy.max(0.0))
    } else {
        // dx, dy <= 0: both are minus the smaller depth along their axis.
        0.0 - (-dx).min(-dy)
    }
}

/// Result of [`segment_clearance`]: the minimum signed distance and the local time where the
/// minimum is attained (earliest candidate on exact ties).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentClearance {
    pub distance: f64,
    pub tau: f64,
}

/// Fixed-capacity list of times in `[0, hi]`; out-of-range or non-finite times are dropped.
struct Times<const N: usize> {
    t: [f64; N],
    n: usize,
    hi: f64,
}

impl<const N: usize> Times<N> {
    fn new(hi: f64) -> Self {
        Times { t: [0.0; N], n: 0, hi }
    }
    fn push(&mut self, t: f64) {
        if t >= 0.0 && t <= self.hi && self.n < N {
            self.t[self.n] = t;
            self.n += 1;
        }
    }
    fn as_slice(&self) -> &[f64] {
        &self.t[..self.n]
    }
}

/// Push the real roots of `c2 t^2 + c1 t + c0` lying in `[0, out.hi]`. An identically zero
/// polynomial contributes nothing (it carries no information about where `sd` changes).
fn push_quadratic_roots<const N: usize>(out: &mut Times<N>, c2: f64, c1: f64, c0: f64) {
    let m = c2.abs().max(c1.abs()).max(c0.abs());
    if m == 0.0 || !m.is_finite() {
        return;
    }
    let (c2, c1, c0) = (c2 / m, c1 / m, c0 / m);
    if c2 == 0.0 {
        if c1 != 0.0 {
            out.push(-c0 / c1);
        }
        return;
    }
    let disc = c1 * c1 - 4.0 * c2 * c0;
    if disc < 0.0 {
        // Complex pair; if only barely so (grazing within rounding), keep the double root.
        if disc >= -1e-9 * (c1 * c1 + (4.0 * c2 * c0).abs()) {
            out.push(-c1 / (2.0 * c2));
        }
        return;
    }
    let q = -0.5 * (c1 + disc.sqrt().copysign(c1));
    if q == 0.0 {
        out.push(0.0); // c1 == c0 == 0: double root at 0
        return;
    }
    out.push(q / c2);
    out.push(c0 / q);
}

/// Cubic `c[3] t^3 + c[2] t^2 + c[1] t + c[0]` and its derivative at `t`.
fn cubic(c: &[f64; 4], t: f64) -> (f64, f64) {
    let f = ((c[3] * t + c[2]) * t + c[1]) * t + c[0];
    let df = (3.0 * c[3] * t + 2.0 * c[2]) * t + c[1];
    (f, df)
}

/// The unique root in `[lo, hi]` of a polynomial `f` (value and derivative at `t`), given
/// `f(lo)` and `f(hi)` of strictly opposite sign and `f` monotone there. Newton steps are taken
/// while they stay inside the shrinking bracket and make good progress; otherwise the bracket is
/// bisected.
fn bracketed_root(f: impl Fn(f64) -> (f64, f64), mut lo: f64, mut hi: f64, lo_negative: bool) -> f64 {
    let tol = 4.0 * f64::EPSILON * hi.abs().max(lo.abs());
    let mut t = 0.5 * (lo + hi);
    let mut last_step = hi - lo;
    for _ in 0..200 {
        let (f, df) = f(t);
        if f == 0.0 {
            return t;
        }
        if (f < 0.0) == lo_negative {
            lo = t;
        } else {
            hi = t;
        }
        let newton = t - f / df;
        let next =
            if newton > lo && newton < hi && (t - newton).abs() < 0.5 * last_step { newton } else { 0.5 * (lo + hi) };
        last_step = (next - t).abs();
        t = next;
        if last_step <= tol || hi - lo <= tol {
            return t;
        }
    }
    t
}

/// Push every root in `[0, out.hi]` of the cubic with coefficients `c` (ascending powers).
fn push_cubic_roots<const N: usize>(out: &mut Times<N>, c: &[f64; 4]) {
    let mut crit = Times::<4>::new(out.hi);
    push_quadratic_roots(&mut crit, 3.0 * c[3], 2.0 * c[2], c[1]);
    push_monotone_roots(out, crit.as_slice(), |t| cubic(c, t));
}

/// Push the roots in `[0, out.hi]` where `f` (value and derivative) changes sign, given the
/// critical points `crit` of `f` (the roots of its derivative): they split `[0, hi]` into pieces
/// on which `f` is monotone, so each piece with a sign change holds exactly one root, found by
/// [`bracketed_root`]. Shared by the cubics and the quartics.
fn push_monotone_roots<const N: usize>(out: &mut Times<N>, crit: &[f64], f: impl Fn(f64) -> (f64, f64)) {
    let hi = out.hi;
    let mut knots = [0.0; 10];
    let mut n = 1;
    for &t in crit {
        if t > 0.0 && t < hi && n < knots.len() - 1 {
            knots[n] = t;
            n += 1;
        }
    }
    knots[n] = hi;
    n += 1;
    knots[..n].sort_unstable_by(f64::total_cmp);
    for w in knots[..n].windows(2) {
        let (a, b) = (w[0], w[1]);
        if b <= a {
            continue;
        }
        let (fa, _) = f(a);
        let (fb, _) = f(b);
        if fa == 0.0 {
            out.push(a);
        } else if fb == 0.0 {
            out.push(b);
        } else if (fa < 0.0) != (fb < 0.0) {
            out.push(bracketed_root(&f, a, b, fa < 0.0));
        }
    }
}

/// Exact minimum of signed_distance(seg.position(tau), r) over tau in [0, seg.duration].
///
/// See the module documentation for the candidate-time construction. Allocation-free; the
/// result is exact up to root-finding accuracy (a few ulps of the times involved), with no
/// sampling. On exact ties the earliest candidate time is reported.
pub fn segment_clearance(seg: &Segment, r: &Rect) -> SegmentClearance {
    let dt = seg.duration.max(0.0); // also maps NaN to 0
    let at = |tau: f64| signed_distance(seg.position(tau), r);
    let mut best = SegmentClearance { distance: at(0.0), tau: 0.0 };
    if dt == 0.0 {
        return best;
    }
    for &tau in candidate_times(seg, r, dt).as_slice() {
        let d = at(tau);
        if d < best.distance || (d == best.distance && tau < best.tau) {
            best = SegmentClearance { distance: d, tau };
        }
    }
    best
}

/// The candidate times of [`segment_clearance`] other than 0 (see the module documentation):
/// every time in `(0, dt]` where `signed_distance(seg.position(tau), r)` can have its minimum,
/// including every time the path enters or leaves `r`.
fn candidate_times(seg: &Segment, r: &Rect, dt: f64) -> Times<48> {
    let [px, py] = seg.p0;
    let [vx, vy] = seg.v0;
    let [ax, ay] = seg.accel;
    let mut cand = Times::<48>::new(dt);
    cand.push(dt); // tau = 0 is already in `best`
    // Stationary points of x(tau), y(tau): edge-region and inside-depth extrema.
    if ax != 0.0 {
        cand.push(-vx / ax);
    }
    if ay != 0.0 {
        cand.push(-vy / ay);
    }
    // The four depths d_i(tau) = k0 + k1 tau + k2 tau^2 (all positive strictly inside).
    let depth: [[f64; 3]; 4] = [
        [px - r.min[0], vx, 0.5 * ax],
        [r.max[0] - px, -vx, -0.5 * ax],
        [py - r.min[1], vy, 0.5 * ay],
        [r.max[1] - py, -vy, -0.5 * ay],
    ];
    // Line crossings d_i = 0 (region changes).
    for d in &depth {
        push_quadratic_roots(&mut cand, d[2], d[1], d[0]);
    }
    // Kinks of min(d_i) inside: d_i = d_j.
    for i in 0..4 {
        for j in i + 1..4 {
            let (di, dj) = (depth[i], depth[j]);
            push_quadratic_roots(&mut cand, di[2] - dj[2], di[1] - dj[1], di[0] - dj[0]);
        }
    }
    // Corner regions: d/dtau |p - c|^2 / 2 = (e + v tau + a tau^2/2) . (v + a tau), e = p0 - c.
    for cx in [r.min[0], r.max[0]] {
        for cy in [r.min[1], r.max[1]] {
            push_cubic_roots(&mut cand, &vertex_cubic(seg, [cx, cy]));
        }
    }
    cand
}

/// Coefficients (ascending) of `(p(tau) - e) . p'(tau)`, half the derivative of `|p - e|^2`.
fn vertex_cubic(seg: &Segment, e: Point) -> [f64; 4] {
    let [vx, vy] = seg.v0;
    let [ax, ay] = seg.accel;
    let (ex, ey) = (seg.p0[0] - e[0], seg.p0[1] - e[1]);
    [ex * vx + ey * vy, ex * ax + ey * ay + (vx * vx + vy * vy), 1.5 * (ax * vx + ay * vy), 0.5 * (ax * ax + ay * ay)]
}

/// Push every root in `[0, out.hi]` of the quartic with coefficients `c` (ascending powers) where
/// it changes sign (roots of even multiplicity may be missed; they are not crossings). Same
/// method as [`push_cubic_roots`]: the derivative's roots split `[0, hi]` into monotone pieces.
fn push_quartic_roots<const N: usize>(out: &mut Times<N>, c: &[f64; 5]) {
    if c[4] == 0.0 {
        return push_cubic_roots(out, &[c[0], c[1], c[2], c[3]]);
    }
    let quartic = |t: f64| {
        let f = (((c[4] * t + c[3]) * t + c[2]) * t + c[1]) * t + c[0];
        let df = ((4.0 * c[4] * t + 3.0 * c[3]) * t + 2.0 * c[2]) * t + c[1];
        (f, df)
    };
    let mut crit = Times::<8>::new(out.hi);
    push_cubic_roots(&mut crit, &[c[1], 2.0 * c[2], 3.0 * c[3], 4.0 * c[4]]);
    push_monotone_roots(out, crit.as_slice(), quartic);
}

/// One straight piece of the boundary of a union of rectangles: the closed segment of points
/// `q` with `q[axis] == at` and `lo <= q[1 - axis] <= hi` (`axis` 1: horizontal, 0: vertical).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BoundaryPiece {
    pub axis: usize,
    pub at: f64,
    pub lo: f64,
    pub hi: f64,
}

impl BoundaryPiece {
    /// Euclidean distance from `p` to the piece.
    pub fn distance(&self, p: Point) -> f64 {
        let (a, b) = (self.axis, 1 - self.axis);
        let along = (self.lo - p[b]).max(p[b] - self.hi).max(0.0);
        (p[a] - self.at).hypot(along)
    }

    /// The point of the piece nearest to `p`.
    pub fn nearest(&self, p: Point) -> Point {
        let mut q = p;
        q[self.axis] = self.at;
        q[1 - self.axis] = p[1 - self.axis].clamp(self.lo, self.hi);
        q
    }

    fn ends(&self) -> [Point; 2] {
        let mut e = [[0.0; 2]; 2];
        for (k, s) in [self.lo, self.hi].into_iter().enumerate() {
            e[k][self.axis] = self.at;
            e[k][1 - self.axis] = s;
        }
        e
    }
}

/// Boxes that touch or overlap (transitively) and the boundary of their union.
#[derive(Debug, Clone)]
struct Cluster {
    pieces: Vec<BoundaryPiece>,
}

/// Marks an obstacle that touches no other one (its union boundary is its own boundary).
const ISOLATED: usize = usize::MAX;

/// A set of rectangular obstacles prepared for clearance to their **union** `U`.
///
/// `sd_U(p)` is `dist(p, U)` outside `U` and minus the depth `dist(p, closure(complement U))`
/// inside (on a face two boxes share, too); on the union's true boundary it is 0. Boxes that
/// touch or overlap, transitively, form a cluster; only a cluster's own boxes shape the boundary
/// near a point inside it. Built once per obstacle set: clusters by a sort-and-sweep over `x`
/// (`O(B log B + pairs overlapping in x)`), then each cluster's boundary as straight pieces
/// (per edge line, the part of the line that lies in `U` but not in its interior). An obstacle
/// in no cluster (the common case) costs exactly what the per-rectangle computation costs.
#[derive(Debug, Clone)]
pub struct Obstacles {
    rects: Vec<Rect>,
    cluster: Vec<usize>,
    clusters: Vec<Cluster>,
}

/// Reusable buffers for [`Obstacles::segment_clearances`], so the per-segment work allocates
/// nothing once they have grown.
#[derive(Debug, Default, Clone)]
pub(crate) struct ClearanceScratch {
    entered: Vec<usize>,
    pieces: Vec<BoundaryPiece>,
    lines: Vec<(usize, f64)>,
    vertices: Vec<Point>,
    times: Vec<f64>,
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Sorts the closed intervals in `v` and merges them in place (touching ones merge:
/// `[a, b] u [b, c] = [a, c]`).
fn merge(v: &mut Vec<(f64, f64)>) {
    v.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let mut n = 0;
    for k in 0..v.len() {
        let (lo, hi) = v[k];
        if n > 0 && lo <= v[n - 1].1 {
            v[n - 1].1 = v[n - 1].1.max(hi);
        } else {
            v[n] = (lo, hi);
            n += 1;
        }
    }
    v.truncate(n);
}

/// The boundary of the union of `rects[members]` as straight pieces.
///
/// On the line `q[axis] = c`, let `A` be the union of the `1 - axis` extents of the members that
/// continue beyond `c` (min <= c < max) and `B` of those that continue below it
/// (min < c <= max). A point of the line is in the union iff it is in `A u B`, and in its
/// interior iff it is in `int A n int B`; the boundary on the line is the difference. Only
/// lines carrying a member's edge can hold boundary. Zero-length pieces are dropped: such a
/// point is an end of a piece on the perpendicular line through it.
fn union_boundary(rects: &[Rect], members: &[usize]) -> Vec<BoundaryPiece> {
    let mut pieces = Vec::new();
    for axis in 0..2 {
        let b = 1 - axis;
        let mut values: Vec<f64> = members.iter().flat_map(|&i| [rects[i].min[axis], rects[i].max[axis]]).collect();
        values.sort_by(f64::total_cmp);
        values.dedup();
        let mut by_min = members.to_vec();
        by_min.sort_by(|&i, &j| rects[i].min[axis].total_cmp(&rects[j].min[axis]));
        let (mut next, mut active) = (0, Vec::new());
        let (mut above, mut below, mut all, mut inner) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for &c in &values {
            while next < by_min.len() && rects[by_min[next]].min[axis] <= c {
                active.push(by_min[next]);
                next += 1;
            }
            active.retain(|&i| rects[i].max[axis] >= c);
            let extent = |i: usize| (rects[i].min[b], rects[i].max[b]);
            above.clear();
            above.extend(active.iter().filter(|&&i| rects[i].max[axis] > c).map(|&i| extent(i)));
            merge(&mut above);
            below.clear();
            below.extend(active.iter().filter(|&&i| rects[i].min[axis] < c).map(|&i| extent(i)));
            merge(&mut below);
            all.clear();
            all.extend(above.iter().chain(below.iter()).copied());
            merge(&mut all);
            // Open intervals int A n int B, sorted and disjoint.
            inner.clear();
            let (mut i, mut j) = (0, 0);
            while i < above.len() && j < below.len() {
                let (lo, hi) = (above[i].0.max(below[j].0), above[i].1.min(below[j].1));
                if lo < hi {
                    inner.push((lo, hi));
                }
                if above[i].1 < below[j].1 {
                    i += 1;
                } else {
                    j += 1;
                }
            }
            let mut k = 0;
            for &(lo, hi) in &all {
                let mut s = lo;
                while k < inner.len() && inner[k].1 <= hi {
                    if inner[k].0 > s {
                        pieces.push(BoundaryPiece { axis, at: c, lo: s, hi: inner[k].0 });
                    }
                    s = s.max(inner[k].1);
                    k += 1;
                }
                if hi > s {
                    pieces.push(BoundaryPiece { axis, at: c, lo: s, hi });
                }
            }
        }
    }
    pieces
}

/// Lower and upper corner of the axis-aligned box holding the whole segment.
fn segment_bounds(seg: &Segment, dt: f64) -> (Point, Point) {
    let (a, b) = (seg.position(0.0), seg.position(dt));
    let mut lo = [a[0].min(b[0]), a[1].min(b[1])];
    let mut hi = [a[0].max(b[0]), a[1].max(b[1])];
    for k in 0..2 {
        if seg.accel[k] != 0.0 {
            let t = -seg.v0[k] / seg.accel[k];
            if t > 0.0 && t < dt {
                let v = seg.position(t)[k];
                lo[k] = lo[k].min(v);
                hi[k] = hi[k].max(v);
            }
        }
    }
    (lo, hi)
}

/// Move the roots collected in `tmp` into `times` and empty `tmp`.
fn drain<const N: usize>(tmp: &mut Times<N>, times: &mut Vec<f64>) {
    times.extend_from_slice(tmp.as_slice());
    tmp.n = 0;
}

impl Obstacles {
    /// Prepares `rects` (each with `min < max`, finite): clusters and their union boundaries.
    pub fn new(rects: &[Rect]) -> Obstacles {
        let n = rects.len();
        // Sweep along the axis where the boxes are spread most relative to their size, so the
        // active set (boxes overlapping the sweep position) stays small.
        let spread = |k: usize| {
            let lo = rects.iter().map(|r| r.min[k]).fold(f64::INFINITY, f64::min);
            let hi = rects.iter().map(|r| r.max[k]).fold(f64::NEG_INFINITY, f64::max);
            let size: f64 = rects.iter().map(|r| r.max[k] - r.min[k]).sum();
            (hi - lo) / size
        };
        let a = if spread(1) > spread(0) { 1 } else { 0 };
        let b = 1 - a;
        let mut parent: Vec<usize> = (0..n).collect();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&i, &j| rects[i].min[a].total_cmp(&rects[j].min[a]).then(i.cmp(&j)));
        let mut active: Vec<usize> = Vec::new();
        for &i in &order {
            let r = rects[i];
            active.retain(|&j| rects[j].max[a] >= r.min[a]);
            for &j in &active {
                let q = rects[j];
                if q.min[b] <= r.max[b] && r.min[b] <= q.max[b] {
                    let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                    parent[ri.max(rj)] = ri.min(rj);
                }
            }
            active.push(i);
        }
        let mut size = vec![0usize; n];
        for i in 0..n {
            let root = find(&mut parent, i);
            size[root] += 1;
        }
        let mut cluster = vec![ISOLATED; n];
        let mut members: Vec<Vec<usize>> = Vec::new();
        let mut id_of_root = vec![ISOLATED; n];
        for i in 0..n {
            let root = find(&mut parent, i);
            if size[root] < 2 {
                continue;
            }
            if id_of_root[root] == ISOLATED {
                id_of_root[root] = members.len();
                members.push(Vec::new());
            }
            cluster[i] = id_of_root[root];
            members[cluster[i]].push(i);
        }
        let clusters = members.iter().map(|m| Cluster { pieces: union_boundary(rects, m) }).collect();
        Obstacles { rects: rects.to_vec(), cluster, clusters }
    }

    pub fn len(&self) -> usize {
        self.rects.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rects.is_empty()
    }

    /// The union boundary pieces near obstacle `i`: those of its cluster, or `None` for an
    /// obstacle that touches no other one (its boundary is its own four edges).
    pub(crate) fn cluster_boundary(&self, i: usize) -> Option<&[BoundaryPiece]> {
        let c = self.cluster[i];
        (c != ISOLATED).then(|| self.clusters[c].pieces.as_slice())
    }

    /// Depth of a point inside obstacle `i` below the union's boundary (`>= 0`).
    fn depth_in(&self, p: Point, i: usize) -> f64 {
        match self.cluster_boundary(i) {
            None => -signed_distance(p, &self.rects[i]),
            Some(pieces) => pieces.iter().map(|q| q.distance(p)).fold(f64::INFINITY, f64::min),
        }
    }

    /// Signed distance to the union (`+inf` without obstacles, NaN for a NaN point): the
    /// distance to the nearest obstacle outside, minus the depth below the union's boundary
    /// inside.
    pub(crate) fn signed_distance(&self, p: Point) -> f64 {
        let mut best = (f64::INFINITY, 0);
        for (i, r) in self.rects.iter().enumerate() {
            let d = signed_distance(p, r);
            if d < best.0 {
                best = (d, i);
            }
        }
        if best.0 <= 0.0 {
            best.0.min(-self.depth_in(p, best.1))
        } else if best.0 == f64::INFINITY && !self.rects.is_empty() {
            signed_distance(p, &self.rects[0]) // a non-finite point: NaN stays NaN
        } else {
            best.0
        }
    }

    /// The per-obstacle clearance `c_i(p)`: `dist(p, R_i)` outside obstacle `i`, minus the
    /// union depth inside it. The minimum over `i` is [`Obstacles::signed_distance`].
    pub(crate) fn obstacle_distance(&self, p: Point, i: usize) -> f64 {
        let d = signed_distance(p, &self.rects[i]);
        if d <= 0.0 { d.min(-self.depth_in(p, i)) } else { d }
    }

    /// The nearest point of the union's boundary (outside: of the union) to `p`; `p` itself
    /// without obstacles.
    pub(crate) fn nearest_boundary_point(&self, p: Point) -> Point {
        let mut best = (f64::INFINITY, 0);
        for (i, r) in self.rects.iter().enumerate() {
            let d = signed_distance(p, r);
            if d < best.0 {
                best = (d, i);
            }
        }
        let Some(r) = self.rects.get(best.1) else {
            return p;
        };
        if best.0 > 0.0 {
            return [p[0].clamp(r.min[0], r.max[0]), p[1].clamp(r.min[1], r.max[1])];
        }
        match self.cluster_boundary(best.1) {
            None => nearest_edge_point(p, r),
            Some(pieces) => {
                pieces.iter().min_by(|a, b| a.distance(p).total_cmp(&b.distance(p))).map_or(p, |q| q.nearest(p))
            }
        }
    }

    /// For every obstacle `i`, the exact minimum over the segment of `c_i(seg.position(tau))`
    /// (see [`Obstacles::obstacle_distance`]) into `out[i]` (`out.len()` must be `len()`).
    ///
    /// An obstacle the segment does not enter, or an isolated one, gets exactly
    /// [`segment_clearance`]. For the obstacles of a cluster that the segment enters, the
    /// maximum depth is found among: the times it enters or leaves the obstacle (the
    /// rectangle's own candidates), the stationary times of the distance to one boundary
    /// line (`x' = 0`, `y' = 0`) or piece end (a cubic), and the times two of these distances
    /// are equal (line-line and end-end: quadratics; line-end: a quartic). Pieces that cannot
    /// be nearest anywhere on the segment's bounding box are skipped first.
    pub(crate) fn segment_clearances(
        &self,
        seg: &Segment,
        scratch: &mut ClearanceScratch,
        out: &mut [SegmentClearance],
    ) {
        assert_eq!(out.len(), self.rects.len(), "one output per obstacle");
        scratch.entered.clear();
        for (i, r) in self.rects.iter().enumerate() {
            out[i] = segment_clearance(seg, r);
            if out[i].distance <= 0.0 && self.cluster[i] != ISOLATED {
                scratch.entered.push(i);
            }
        }
        if scratch.entered.is_empty() {
            return;
        }
        let mut entered = std::mem::take(&mut scratch.entered);
        entered.sort_by_key(|&i| (self.cluster[i], i));
        for group in entered.chunk_by(|&a, &b| self.cluster[a] == self.cluster[b]) {
            self.deepen(seg, &self.clusters[self.cluster[group[0]]].pieces, group, scratch, out);
        }
        scratch.entered = entered;
    }

    /// Lower `out[i]` for the cluster members `group` that the segment enters to the exact
    /// minimum of `-depth_U` while inside them (see [`Obstacles::segment_clearances`]).
    fn deepen(
        &self,
        seg: &Segment,
        all: &[BoundaryPiece],
        group: &[usize],
        scratch: &mut ClearanceScratch,
        out: &mut [SegmentClearance],
    ) {
        let dt = seg.duration.max(0.0);
        let (lo, hi) = segment_bounds(seg, dt);
        let scale = 1.0 + lo[0].abs().max(lo[1].abs()).max(hi[0].abs()).max(hi[1].abs());
        let slack = 1e-9 * scale;
        // Every point of the box is within `bound` of some piece, so a piece farther than that
        // from the whole box is never the nearest one.
        let corners = [lo, [hi[0], lo[1]], [lo[0], hi[1]], hi];
        let bound = all
            .iter()
            .map(|q| corners.iter().map(|&c| q.distance(c)).fold(0.0, f64::max))
            .fold(f64::INFINITY, f64::min);
        let gap = |q: &BoundaryPiece| {
            let (a, b) = (q.axis, 1 - q.axis);
            let ga = (lo[a] - q.at).max(q.at - hi[a]).max(0.0);
            let gb = (lo[b] - q.hi).max(q.lo - hi[b]).max(0.0);
            ga.hypot(gb)
        };
        let ClearanceScratch { pieces, lines, vertices, times, .. } = scratch;
        pieces.clear();
        pieces.extend(all.iter().filter(|q| gap(q) <= bound + slack));
        lines.clear();
        lines.extend(pieces.iter().map(|q| (q.axis, q.at)));
        lines.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        lines.dedup();
        vertices.clear();
        vertices.extend(pieces.iter().flat_map(|q| q.ends()));
        vertices.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        vertices.dedup();

        times.clear();
        times.push(0.0);
        for &i in group {
            times.extend_from_slice(candidate_times(seg, &self.rects[i], dt).as_slice());
        }
        let mut tmp = Times::<8>::new(dt);
        // Distance to one line: stationary where the perpendicular coordinate is.
        for k in 0..2 {
            if seg.accel[k] != 0.0 {
                tmp.push(-seg.v0[k] / seg.accel[k]);
            }
        }
        drain(&mut tmp, times);
        // Signed offset from a line as a quadratic (ascending).
        let offset = |(axis, at): (usize, f64)| [seg.p0[axis] - at, seg.v0[axis], 0.5 * seg.accel[axis]];
        for (n, &l1) in lines.iter().enumerate() {
            let s1 = offset(l1);
            for &l2 in &lines[n + 1..] {
                let s2 = offset(l2);
                push_quadratic_roots(&mut tmp, s1[2] - s2[2], s1[1] - s2[1], s1[0] - s2[0]);
                push_quadratic_roots(&mut tmp, s1[2] + s2[2], s1[1] + s2[1], s1[0] + s2[0]);
                drain(&mut tmp, times);
            }
            let (a, b) = (l1.0, 1 - l1.0);
            for e in vertices.iter() {
                let h = e[a] - l1.1;
                if h == 0.0 {
                    continue; // the line's distance never exceeds the end's: no crossing
                }
                let wa0 = seg.p0[a] - e[a];
                let (b0, b1, b2) = (seg.p0[b] - e[b], seg.v0[b], 0.5 * seg.accel[b]);
                let c = [
                    2.0 * h * wa0 + h * h - b0 * b0,
                    2.0 * h * seg.v0[a] - 2.0 * b0 * b1,
                    h * seg.accel[a] - (b1 * b1 + 2.0 * b0 * b2),
                    -2.0 * b1 * b2,
                    -b2 * b2,
                ];
                push_quartic_roots(&mut tmp, &c);
                drain(&mut tmp, times);
            }
        }
        for (n, e1) in vertices.iter().enumerate() {
            push_cubic_roots(&mut tmp, &vertex_cubic(seg, *e1));
            drain(&mut tmp, times);
            let w0 = [seg.p0[0] - e1[0], seg.p0[1] - e1[1]];
            for e2 in &vertices[n + 1..] {
                let d = [e2[0] - e1[0], e2[1] - e1[1]];
                let dot = |u: Vector| u[0] * d[0] + u[1] * d[1];
                push_quadratic_roots(&mut tmp, dot(seg.accel), 2.0 * dot(seg.v0), 2.0 * dot(w0) - dot(d));
                drain(&mut tmp, times);
            }
        }

        let depth = |p: Point| pieces.iter().map(|q| q.distance(p)).fold(f64::INFINITY, f64::min);
        for &tau in times.iter() {
            let p = seg.position(tau);
            let mut depth_here: Option<(Point, f64)> = None;
            for &i in group {
                let r = &self.rects[i];
                let d = signed_distance(p, r);
                let (tau, p, d) = if d <= 0.0 {
                    (tau, p, d)
                } else if d <= slack {
                    // A time where the path enters or leaves the rectangle, rounded to just
                    // outside it: the nearest time inside, if the path really goes in there.
                    match inside_near(seg, r, tau, dt) {
                        Some(t) => (t, seg.position(t), signed_distance(seg.position(t), r)),
                        None => continue,
                    }
                } else {
                    continue;
                };
                let e = match depth_here {
                    Some((q, e)) if q == p => e,
                    _ => depth(p),
                };
                depth_here = Some((p, e));
                let v = d.min(-e);
                if v < out[i].distance || (v == out[i].distance && tau < out[i].tau) {
                    out[i] = SegmentClearance { distance: v, tau };
                }
            }
        }
    }
}

/// The time nearest `tau` (within about `1e-7 dt`) at which the path is inside `r`, if any.
fn inside_near(seg: &Segment, r: &Rect, tau: f64, dt: f64) -> Option<f64> {
    let mut step = 4.0 * f64::EPSILON * dt.max(tau.abs());
    for _ in 0..30 {
        for t in [tau - step, tau + step] {
            let t = t.clamp(0.0, dt);
            if signed_distance(seg.position(t), r) <= 0.0 {
                return Some(t);
            }
        }
        step *= 2.0;
    }
    None
}

/// The nearest point of a rectangle's boundary to a point `p` inside it.
fn nearest_edge_point(p: Point, r: &Rect) -> Point {
    let d = [p[0] - r.min[0], r.max[0] - p[0], p[1] - r.min[1], r.max[1] - p[1]];
    let i = (0..4).min_by(|&a, &b| d[a].total_cmp(&d[b])).unwrap_or(0);
    match i {
        0 => [r.min[0], p[1]],
        1 => [r.max[0], p[1]],
        2 => [p[0], r.min[1]],
        _ => [p[0], r.max[1]],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const UNIT: Rect = rect(0.0, 0.0, 1.0, 1.0);

    const fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Rect {
        Rect { min: [x0, y0], max: [x1, y1] }
    }

    /// Assert distance and tau of `c` against expectations with separate tolerances.
    fn expect(c: SegmentClearance, d: f64, d_tol: f64, tau: f64, tau_tol: f64) {
        assert!((c.distance - d).abs() <= d_tol, "distance: {c:?}, want {d}");
        assert!((c.tau - tau).abs() <= tau_tol, "tau: {c:?}, want {tau}");
    }

    fn seg(p0: [f64; 2], v0: [f64; 2], accel: [f64; 2], duration: f64) -> Segment {
        Segment { p0, v0, accel, duration }
    }

    #[test]
    fn rect_centre_and_half_extent() {
        let r = Rect { min: [3.5, 2.5], max: [6.2, 5.5] };
        assert_eq!(r.centre(), [(3.5 + 6.2) / 2.0, 4.0]);
        assert_eq!(r.half_extent(), [(6.2 - 3.5) / 2.0, 1.5]);
        assert!((signed_distance(r.centre(), &r) + 1.35).abs() < 1e-15);
    }

    #[test]
    fn segment_position_is_p_plus_v_tau_plus_half_a_tau_squared() {
        // Hand-computed at τ = 2: (1 + 0.5·2 + ½·2·4, −2 + 3·2 − ½·1·4) = (6, 2).
        let s = seg([1.0, -2.0], [0.5, 3.0], [2.0, -1.0], 3.0);
        assert_eq!(s.position(2.0), [6.0, 2.0]);
        assert_eq!(s.position(0.0), s.p0);
    }

    /// SplitMix64: tiny deterministic generator for reproducible random cases.
    struct Rng(u64);
    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        fn unit(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.unit()
        }
        /// Multiple of 0.25 in [lo, hi]: provokes exact ties, tangencies and edge alignment.
        fn grid(&mut self, lo: f64, hi: f64) -> f64 {
            (self.range(lo, hi) * 4.0).round() / 4.0
        }
    }

    /// Golden-section minimisation of `f` on `[a, b]`; returns the best value seen.
    fn golden(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
        let (mut fc, mut fd) = (f(c), f(d));
        let mut best = f(a).min(f(b));
        for _ in 0..200 {
            if b - a <= 1e-15 * (1.0 + a.abs()) {
                break;
            }
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = f(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = f(d);
            }
            best = best.min(fc).min(fd);
        }
        best
    }

    /// Brute force: `n` uniform samples, then golden-section refinement around every discrete
    /// local minimum that could still beat the best sample (Lipschitz bound `vmax * h`).
    fn brute(s: &Segment, r: &Rect, n: usize) -> f64 {
        let f = |t: f64| signed_distance(s.position(t), r);
        if s.duration <= 0.0 {
            return f(0.0);
        }
        let h = s.duration / n as f64;
        let vals: Vec<f64> = (0..=n).map(|i| f(i as f64 * h)).collect();
        let sampled = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let vmax = s.v0[0].hypot(s.v0[1]) + s.accel[0].hypot(s.accel[1]) * s.duration;
        let mut best = sampled;
        for i in 0..=n {
            let left_ok = i == 0 || vals[i] < vals[i - 1];
            let right_ok = i == n || vals[i] <= vals[i + 1];
            if left_ok && right_ok && vals[i] <= sampled + 2.0 * vmax * h + 1e-12 {
                let a = if i == 0 { 0.0 } else { (i - 1) as f64 * h };
                let b = if i == n { s.duration } else { (i + 1) as f64 * h };
                best = best.min(golden(&f, a, b.min(s.duration)));
            }
        }
        best
    }

    fn random_case(rng: &mut Rng, kind: usize) -> (Segment, Rect) {
        let g = kind == 3;
        let mut v = |lo: f64, hi: f64| {
            if g { rng.grid(lo, hi) } else { rng.range(lo, hi) }
        };
        let (cx, cy, w, h) = (v(-5.0, 5.0), v(-5.0, 5.0), v(0.25, 6.0), v(0.25, 6.0));
        let mut r = rect(cx - 0.5 * w, cy - 0.5 * h, cx + 0.5 * w, cy + 0.5 * h);
        let mut s =
            seg([v(-9.0, 9.0), v(-9.0, 9.0)], [v(-8.0, 8.0), v(-8.0, 8.0)], [v(-8.0, 8.0), v(-8.0, 8.0)], v(0.0, 3.0));
        match kind {
            1 => s.accel = [0.0, 0.0],
            2 => {
                s.accel = [0.0, 0.0];
                s.v0 = [0.0, 0.0];
            }
            4 => {
                s.p0[1] = r.max[1];
                s.v0[1] = 0.0;
                s.accel[1] = 0.0;
            } // along an edge line
            5 => {
                s.p0 = [r.min[0], r.min[1]];
            } // start on a corner
            6 => {
                let off = [rng.range(1e3, 1e6), -rng.range(1e3, 1e6)];
                for (k, o) in off.iter().enumerate() {
                    r.min[k] += o;
                    r.max[k] += o;
                    s.p0[k] += o;
                }
            }
            _ => {}
        }
        (s, r)
    }

    #[test]
    fn matches_brute_force_on_random_segments() {
        let mut rng = Rng(0x5EED_C1EA_2A4C_E001);
        let mut worst = 0.0f64;
        for case in 0..2100 {
            let (s, r) = random_case(&mut rng, case % 7);
            let exact = segment_clearance(&s, &r);
            let bf = brute(&s, &r, if case % 14 == 0 { 200_000 } else { 20_000 });
            let coords = [s.p0[0], s.p0[1], r.max[0], r.min[1]];
            let scale = 1.0 + coords.iter().fold(0.0, |m: f64, x| m.max(x.abs()));
            assert!(exact.distance.is_finite() && exact.tau >= 0.0 && exact.tau <= s.duration);
            assert_eq!(exact.distance, signed_distance(s.position(exact.tau), &r));
            assert!(exact.distance <= bf + 1e-9 * scale, "case {case}: {exact:?} vs brute {bf}, {s:?} {r:?}");
            assert!((exact.distance - bf).abs() <= 1e-7 * scale, "case {case}: {exact:?} vs {bf}");
            worst = worst.max((exact.distance - bf).abs() / scale);
        }
        assert!(worst < 1e-10, "worst relative deviation {worst:e}"); // observed ~3e-16
    }

    #[test]
    fn straight_line_passing_corner_at_0_3() {
        // Unit speed along u = (2, -1)/sqrt 5; closest approach to corner (1, 1) at tau = 1 is
        // (1, 1) + 0.3 n, n = (1, 2)/sqrt 5 (asymmetric, so only the corner cubic finds it).
        let k = 5f64.sqrt().recip();
        let (u, n) = ([2.0 * k, -k], [k, 2.0 * k]);
        let p0 = [1.0 + 0.3 * n[0] - u[0], 1.0 + 0.3 * n[1] - u[1]];
        let sg = seg(p0, u, [0.0, 0.0], 2.0);
        expect(segment_clearance(&sg, &UNIT), 0.3, 1e-12, 1.0, 1e-9);
    }

    #[test]
    fn parabola_tangent_to_edge() {
        // y(tau) = 1 + (tau - 1)^2 touches the top edge y = 1 at tau = 1, x = 0.5.
        let sg = seg([0.2, 2.0], [0.3, -2.0], [0.0, 2.0], 2.0);
        expect(segment_clearance(&sg, &UNIT), 0.0, 1e-12, 1.0, 1e-6);
        // Lifted by 0.01 it must clear by exactly 0.01.
        let sg = seg([0.2, 2.01], [0.3, -2.0], [0.0, 2.0], 2.0);
        expect(segment_clearance(&sg, &UNIT), 0.01, 1e-12, 1.0, 1e-9);
    }

    #[test]
    fn parabola_grazing_corner() {
        // p = (1,1) + (1,-1) u + (1,1) u^2 / 2, u = tau - 1: passes through corner (1, 1) at
        // tau = 1 tangentially to the diagonal, staying outside (top region, then right region).
        let sg = seg([0.5, 2.5], [0.0, -2.0], [1.0, 1.0], 2.0);
        expect(segment_clearance(&sg, &UNIT), 0.0, 1e-12, 1.0, 1e-6);
    }

    #[test]
    fn path_through_centre_reaches_half_smaller_side() {
        // x = y = -1 + tau/2 + tau^2/4 passes the centre (1, 1) of [0,2]^2 at tau = 2.
        let sg = seg([-1.0, -1.0], [0.5, 0.5], [0.5, 0.5], 4.0);
        let c = segment_clearance(&sg, &rect(0.0, 0.0, 2.0, 2.0));
        expect(c, -1.0, 1e-12, 2.0, 1e-9);
        // Straight line through the centre of a 4 x 2 box: depth 1 (half of 2) first at x = 1.
        let bx = rect(0.0, 0.0, 4.0, 2.0);
        let c = segment_clearance(&seg([-1.0, 1.0], [3.0, 0.0], [0.0, 0.0], 2.0), &bx);
        expect(c, -1.0, 1e-12, 1.0, 1.0 / 3.0 + 1e-12); // plateau x in [1, 3] <=> tau in [2/3, 4/3]
    }

    #[test]
    fn stationary_point_inside_and_outside() {
        let c = segment_clearance(&seg([0.5, 0.3], [0.0; 2], [0.0; 2], 3.0), &UNIT);
        expect(c, -0.3, 1e-15, 0.0, 0.0);
        let c = segment_clearance(&seg([2.0, 3.0], [0.0; 2], [0.0; 2], 3.0), &UNIT);
        expect(c, 5f64.sqrt(), 1e-15, 0.0, 0.0);
    }

    #[test]
    fn corner_cut_between_clear_endpoints() {
        // Line (-0.2 + tau, 0.7 + tau): both endpoints outside, clips the top-left corner;
        // inside, depth = min(tau - 0.2, 0.3 - tau), maximal 0.05 at tau = 0.25.
        let sg = seg([-0.2, 0.7], [1.0, 1.0], [0.0, 0.0], 1.0);
        assert!(signed_distance(sg.position(0.0), &UNIT) > 0.19);
        assert!(signed_distance(sg.position(1.0), &UNIT) > 0.69);
        expect(segment_clearance(&sg, &UNIT), -0.05, 1e-12, 0.25, 1e-9);
        // Curved version: endpoints clear, the arc dips into the corner.
        let arc = seg([-0.3, 0.5], [1.2, 1.6], [0.0, -1.0], 1.0);
        assert!(signed_distance(arc.position(0.0), &UNIT) > 0.0);
        assert!(signed_distance(arc.position(1.0), &UNIT) > 0.0);
        let c = segment_clearance(&arc, &UNIT);
        assert!(c.distance < -0.05, "{c:?}");
        let bf = brute(&arc, &UNIT, 200_000);
        assert!((c.distance - bf).abs() < 1e-10, "{c:?} vs {bf}");
    }

    #[test]
    fn path_along_an_edge() {
        // Along y = 1 from x = -1 to x = 2: touches the top edge for tau in [1, 2].
        let c = segment_clearance(&seg([-1.0, 1.0], [1.0, 0.0], [0.0, 0.0], 3.0), &UNIT);
        assert!(c.distance == 0.0 && (1.0..=2.0).contains(&c.tau), "{c:?}");
        // Along the edge line x = 0 with acceleration, starting below the box, ending inside span.
        let c = segment_clearance(&seg([0.0, -2.0], [0.0, 1.0], [0.0, 0.5], 2.0), &UNIT);
        let t_enter = -2.0 + 12f64.sqrt(); // y(tau) = -2 + tau + tau^2/4 reaches 0
        assert!(c.distance.abs() < 1e-15 && c.tau >= t_enter - 1e-12 && c.tau <= 2.0, "{c:?}");
        // Along the edge line but beyond it: distance to the corner end.
        let c = segment_clearance(&seg([2.0, 1.0], [1.0, 0.0], [0.0, 0.0], 3.0), &UNIT);
        assert!((c.distance - 1.0).abs() < 1e-15 && c.tau == 0.0, "{c:?}");
    }

    #[test]
    fn zero_duration_is_the_start_point() {
        let sg = seg([0.5, 0.4], [5.0, 5.0], [9.0, 9.0], 0.0);
        expect(segment_clearance(&sg, &UNIT), -0.4, 0.0, 0.0, 0.0);
        let sg = seg([3.0, 0.5], [-5.0, 0.0], [0.0, 0.0], -1.0); // negative duration -> point
        expect(segment_clearance(&sg, &UNIT), 2.0, 0.0, 0.0, 0.0);
    }

    #[test]
    fn far_away_and_large_coordinates_are_finite() {
        let sg = seg([1e5, 1e5], [3.0, -2.0], [1.0, 1.0], 2.0);
        let c = segment_clearance(&sg, &UNIT);
        assert!(c.distance.is_finite() && c.distance > 1e5);
        assert!((c.distance - brute(&sg, &UNIT, 1000)).abs() < 1e-6, "{c:?}");
        // Obstacle at 1e6 m with a crossing path: depth 1 at the centre, no precision collapse.
        let r = rect(1e6, 1e6, 1e6 + 2.0, 1e6 + 2.0);
        let sg = seg([1e6 - 1.0, 1e6 - 1.0], [1.0, 1.0], [0.0, 0.0], 4.0);
        expect(segment_clearance(&sg, &r), -1.0, 1e-9, 2.0, 1e-9);
    }

    #[test]
    fn signed_distance_cases() {
        assert_eq!(signed_distance([0.5, 0.2], &UNIT), -0.2); // inside, nearest bottom edge
        assert_eq!(signed_distance([0.5, 0.5], &UNIT), -0.5); // centre
        assert_eq!(signed_distance([1.5, 0.5], &UNIT), 0.5); // right edge region
        assert_eq!(signed_distance([0.25, -2.0], &UNIT), 2.0); // bottom edge region
        assert_eq!(signed_distance([4.0, 5.0], &UNIT), 5.0); // corner region: 3-4-5
        assert_eq!(signed_distance([-3.0, -4.0], &UNIT), 5.0); // opposite corner
        for p in [[1.0, 0.5], [0.0, 0.3], [0.7, 1.0], [1.0, 1.0], [0.0, 0.0]] {
            let d = signed_distance(p, &UNIT);
            assert!(d == 0.0 && d.is_sign_positive(), "{p:?}: {d}"); // boundary is +0
        }
    }

    #[test]
    fn cubic_root_finder_finds_all_three_roots() {
        // (t - 0.5)(t - 1)(t - 2.5) on [0, 3].
        let c = [-1.25, 4.25, -4.0, 1.0];
        let mut out = Times::<8>::new(3.0);
        push_cubic_roots(&mut out, &c);
        let mut roots: Vec<f64> = out.as_slice().to_vec();
        roots.sort_by(f64::total_cmp);
        assert_eq!(roots.len(), 3, "{roots:?}");
        for (r, e) in roots.iter().zip([0.5, 1.0, 2.5]) {
            assert!((r - e).abs() < 1e-14, "{roots:?}");
        }
    }

    // ---- Clearance to the union of touching / overlapping obstacles ----

    /// Plain membership in the union of closed rectangles.
    fn in_union(rs: &[Rect], q: [f64; 2]) -> bool {
        rs.iter().any(|r| r.min[0] <= q[0] && q[0] <= r.max[0] && r.min[1] <= q[1] && q[1] <= r.max[1])
    }

    /// Oracle 1, exact up to `ETA`: outside, the distance to the nearest rectangle; inside, minus
    /// the distance to the nearest of the points just off every edge line (at the foot of the
    /// perpendicular from `p`) and just off every crossing of two edge lines that are not in the
    /// union. The nearest point of the complement's closure is such a foot or crossing, and a
    /// point `ETA` beside it on its free side is a genuine complement point.
    fn oracle_sd(rs: &[Rect], p: [f64; 2]) -> f64 {
        const ETA: f64 = 1e-9;
        if !in_union(rs, p) {
            return rs
                .iter()
                .map(|r| {
                    let dx = (r.min[0] - p[0]).max(p[0] - r.max[0]).max(0.0);
                    let dy = (r.min[1] - p[1]).max(p[1] - r.max[1]).max(0.0);
                    (dx * dx + dy * dy).sqrt()
                })
                .fold(f64::INFINITY, f64::min);
        }
        let xs: Vec<f64> = rs.iter().flat_map(|r| [r.min[0], r.max[0]]).collect();
        let ys: Vec<f64> = rs.iter().flat_map(|r| [r.min[1], r.max[1]]).collect();
        let mut best = f64::INFINITY;
        let mut free = |q: [f64; 2]| {
            if !in_union(rs, q) {
                best = best.min(((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt());
            }
        };
        for s in [-ETA, ETA] {
            for &x in &xs {
                free([x + s, p[1]]);
                for &y in &ys {
                    for t in [-ETA, ETA] {
                        free([x + s, y + t]);
                    }
                }
            }
            for &y in &ys {
                free([p[0], y + s]);
            }
        }
        -best
    }

    /// Oracle 2, independent of any geometric argument: minus the distance to the nearest point
    /// of a fine grid (spacing `h`, offset so it never lies on an edge) that is in no rectangle.
    /// Its depth is never below the true depth and at most `h / sqrt 2` above it.
    fn grid_depth(rs: &[Rect], p: [f64; 2], h: f64) -> f64 {
        let lo = [p[0] - 6.0, p[1] - 6.0];
        let n = (12.0 / h) as usize;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            let x = lo[0] + (i as f64 + 0.3137) * h;
            for j in 0..=n {
                let y = lo[1] + (j as f64 + 0.2791) * h;
                if !in_union(rs, [x, y]) {
                    best = best.min((x - p[0]).hypot(y - p[1]));
                }
            }
        }
        best
    }

    /// 2-5 grid-aligned boxes, each touching (edge, part of an edge, corner), overlapping or
    /// nested in an earlier one.
    fn random_cluster(rng: &mut Rng) -> Vec<Rect> {
        let n = 2 + (rng.next_u64() % 4) as usize;
        let (x, y) = (rng.grid(-3.0, 1.0), rng.grid(-3.0, 1.0));
        let mut rs = vec![rect(x, y, x + rng.grid(0.5, 3.0), y + rng.grid(0.5, 3.0))];
        while rs.len() < n {
            let r = rs[(rng.next_u64() % rs.len() as u64) as usize];
            let (w, h) = (rng.grid(0.25, 3.0), rng.grid(0.25, 3.0));
            let across = |rng: &mut Rng, lo: f64, hi: f64, len: f64| rng.grid(lo - len, hi);
            let (x0, y0) = match rng.next_u64() % 7 {
                0 => (r.max[0], across(rng, r.min[1], r.max[1], h)), // right side
                1 => (r.min[0] - w, across(rng, r.min[1], r.max[1], h)), // left side
                2 => (across(rng, r.min[0], r.max[0], w), r.max[1]), // on top
                3 => (across(rng, r.min[0], r.max[0], w), r.min[1] - h), // below
                4 => {
                    let c = rng.next_u64();
                    let x0 = if c & 1 == 0 { r.max[0] } else { r.min[0] - w };
                    let y0 = if c & 2 == 0 { r.max[1] } else { r.min[1] - h };
                    (x0, y0) // corner to corner
                }
                5 => (rng.grid(r.min[0] - w + 0.25, r.max[0] - 0.25), rng.grid(r.min[1] - h + 0.25, r.max[1] - 0.25)), // overlapping
                _ => {
                    let (w, h) = ((r.max[0] - r.min[0]) * 0.5, (r.max[1] - r.min[1]) * 0.5);
                    let x0 = rng.grid(r.min[0], r.max[0] - w);
                    let y0 = rng.grid(r.min[1], r.max[1] - h);
                    rs.push(rect(x0, y0, x0 + w, y0 + h)); // nested (may touch the outer edges)
                    continue;
                }
            };
            rs.push(rect(x0, y0, x0 + w, y0 + h));
        }
        rs
    }

    fn union_of(rs: &[Rect]) -> Obstacles {
        Obstacles::new(rs)
    }

    #[test]
    fn union_point_depth_crafted_cases() {
        let touch = [rect(9.0, -4.0, 11.0, 0.0), rect(9.0, 0.0, 11.0, 4.0)];
        let overlap = [rect(9.0, -4.0, 11.0, 0.4), rect(9.0, 0.0, 11.0, 4.0)];
        let diagonal = [rect(0.0, 0.0, 1.0, 1.0), rect(1.0, 1.0, 2.0, 2.0)];
        let block =
            [rect(0.0, 0.0, 1.0, 1.0), rect(1.0, 0.0, 2.0, 1.0), rect(0.0, 1.0, 1.0, 2.0), rect(1.0, 1.0, 2.0, 2.0)];
        let nested = [rect(0.0, 0.0, 4.0, 4.0), rect(1.0, 1.0, 2.0, 2.0)];
        let ell = [rect(0.0, 0.0, 3.0, 1.0), rect(0.0, 0.0, 1.0, 3.0)];
        let ell_touching = [rect(0.0, 0.0, 3.0, 1.0), rect(0.0, 1.0, 1.0, 3.0)];
        let half = 0.5f64.sqrt();
        #[rustfmt::skip]
        let cases: [(&[Rect], [f64; 2], f64); 16] = [
            (&touch, [10.0, 0.0], -1.0),        // on the shared face: 1 m deep, not 0
            (&touch, [9.0, 0.0], 0.0),          // the shared face's end is true boundary
            (&touch, [10.0, 3.5], -0.5),
            (&overlap, [10.0, 0.2], -1.0),      // per rectangle this was 0.2 deep
            (&overlap, [10.0, 0.0], -1.0),
            (&diagonal, [1.0, 1.0], 0.0),       // corners touching: a pinch, on the boundary
            (&diagonal, [0.9, 0.9], -0.1),
            (&block, [1.0, 1.0], -1.0),         // four boxes meeting at a corner
            (&block, [1.0, 0.5], -0.5),
            (&nested, [1.5, 1.5], -1.5),        // the inner box's own boundary is interior
            (&ell, [0.5, 1.0], -0.5),
            (&ell, [0.9, 0.9], -0.1 * 2f64.sqrt()), // nearest: the L's inner corner (1, 1)
            (&ell_touching, [0.5, 1.0], -0.5),
            (&ell_touching, [1.0 - 0.5 * half, 1.0 - 0.5 * half], -0.5),
            (&ell, [2.0, 2.0], 1.0),            // outside, in the L's notch
            (&touch, [12.0, 0.0], 1.0),
        ];
        for (n, (rs, p, want)) in cases.iter().enumerate() {
            let u = union_of(rs);
            let got = u.signed_distance(*p);
            assert!((got - want).abs() < 1e-12, "case {n}: {p:?} in {rs:?}: {got}, want {want}");
            assert!((oracle_sd(rs, *p) - want).abs() < 1e-8, "case {n}: the oracle disagrees");
            let per = (0..rs.len()).map(|i| u.obstacle_distance(*p, i)).fold(f64::INFINITY, f64::min);
            assert_eq!(per, got, "case {n}: min over obstacles of c_i is sd_U");
            // The nearest boundary point is at the reported distance and on the boundary.
            let q = u.nearest_boundary_point(*p);
            assert!(((q[0] - p[0]).hypot(q[1] - p[1]) - want.abs()).abs() < 1e-12, "case {n}: {q:?}");
            assert!(u.signed_distance(q).abs() < 1e-12, "case {n}: {q:?} is not on the boundary");
        }
    }

    #[test]
    fn union_boundary_of_crafted_clusters() {
        // Two boxes sharing the edge y = 0: the union is [9, 11] x [-4, 4]; the shared face
        // is no boundary and the sides are one piece each.
        let u = union_of(&[rect(9.0, -4.0, 11.0, 0.0), rect(9.0, 0.0, 11.0, 4.0)]);
        let mut pieces = u.cluster_boundary(0).unwrap().to_vec();
        pieces.sort_by(|a, b| (a.axis, a.at).partial_cmp(&(b.axis, b.at)).unwrap());
        let want = [(0, 9.0, -4.0, 4.0), (0, 11.0, -4.0, 4.0), (1, -4.0, 9.0, 11.0), (1, 4.0, 9.0, 11.0)];
        let got: Vec<_> = pieces.iter().map(|q| (q.axis, q.at, q.lo, q.hi)).collect();
        assert_eq!(got, want);
        // Apart boxes are isolated; a third box touching one of them joins it.
        let u = union_of(&[rect(0.0, 0.0, 1.0, 1.0), rect(3.0, 0.0, 4.0, 1.0), rect(1.0, 1.0, 2.0, 2.0)]);
        assert!(u.cluster_boundary(1).is_none());
        assert_eq!(u.cluster_boundary(0).unwrap().len(), 6); // corner to corner: x = 1 and y = 1 are one piece each
        assert_eq!(u.cluster_boundary(0), u.cluster_boundary(2));
    }

    #[test]
    fn union_point_depth_matches_both_oracles_on_random_clusters() {
        let mut rng = Rng(0x0B57_AC1E_5EED_0001);
        let mut worst = 0.0f64;
        for case in 0..400 {
            let rs = random_cluster(&mut rng);
            let u = union_of(&rs);
            for k in 0..40 {
                // Grid points (shared edges and corners) and arbitrary points.
                let p = if k % 2 == 0 {
                    [rng.grid(-7.0, 7.0) * 0.5, rng.grid(-7.0, 7.0) * 0.5]
                } else {
                    [rng.range(-4.0, 4.0), rng.range(-4.0, 4.0)]
                };
                let got = u.signed_distance(p);
                let want = oracle_sd(&rs, p);
                assert!((got - want).abs() < 1e-8, "case {case}: {p:?} in {rs:?}: {got} vs oracle {want}");
                assert!(in_union(&rs, p) == (got <= 0.0), "case {case}: {p:?} inside/outside");
                let per = (0..rs.len()).map(|i| u.obstacle_distance(p, i)).fold(f64::INFINITY, f64::min);
                assert_eq!(per, got, "case {case}: min over obstacles of c_i is sd_U");
                worst = worst.max((got - want).abs());
            }
            if case % 40 == 0 {
                // The grid oracle needs no argument about where the nearest point can be.
                for _ in 0..3 {
                    let p = [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0)];
                    if !in_union(&rs, p) {
                        continue;
                    }
                    let (h, depth) = (0.01, -u.signed_distance(p));
                    let g = grid_depth(&rs, p, h);
                    assert!(depth <= g + 1e-12 && depth >= g - h, "case {case}: {p:?} in {rs:?}: {depth} vs grid {g}");
                }
            }
        }
        assert!(worst < 1e-8, "{worst:e}");
    }

    #[test]
    fn clusters_match_pairwise_touching_and_many_box_unions_match_the_oracle() {
        let mut rng = Rng(0x0B57_AC1E_5EED_0004);
        for case in 0..6 {
            // Many grid-aligned boxes in a field: chains, isolated boxes and big clusters; the
            // later cases are tall columns (the sweep runs along the other axis).
            let n = 50;
            let rs: Vec<Rect> = (0..n)
                .map(|_| {
                    let (w, h) = (rng.grid(0.25, 2.0), rng.grid(0.25, 2.0));
                    let (x, y) = if case < 3 {
                        (rng.grid(-6.0, 6.0), rng.grid(-6.0, 6.0))
                    } else {
                        (rng.grid(-1.0, 1.0), rng.grid(-30.0, 30.0))
                    };
                    rect(x, y, x + w, y + h)
                })
                .collect();
            let u = union_of(&rs);
            // Brute force: touching = closed rectangles intersect; clusters by flood fill.
            let touch = |a: &Rect, b: &Rect| {
                a.min[0] <= b.max[0] && b.min[0] <= a.max[0] && a.min[1] <= b.max[1] && b.min[1] <= a.max[1]
            };
            let mut label = vec![usize::MAX; n];
            for start in 0..n {
                if label[start] != usize::MAX {
                    continue;
                }
                let mut stack = vec![start];
                label[start] = start;
                while let Some(i) = stack.pop() {
                    for j in 0..n {
                        if label[j] == usize::MAX && touch(&rs[i], &rs[j]) {
                            label[j] = start;
                            stack.push(j);
                        }
                    }
                }
            }
            for i in 0..n {
                let alone = (0..n).all(|j| j == i || !touch(&rs[i], &rs[j]));
                assert_eq!(u.cluster_boundary(i).is_none(), alone, "case {case}: box {i}");
                for j in 0..n {
                    let same = !alone && u.cluster[i] == u.cluster[j];
                    assert_eq!(same, !alone && label[i] == label[j], "case {case}: boxes {i}, {j}");
                }
            }
            for k in 0..200 {
                let p = if k % 2 == 0 {
                    let y = rng.grid(-32.0, 32.0);
                    [rng.grid(-7.0, 7.0), if case < 3 { (y * 0.25 * 4.0).round() / 4.0 } else { y }]
                } else {
                    [rng.range(-7.0, 7.0), rng.range(-7.0, 7.0)]
                };
                let (got, want) = (u.signed_distance(p), oracle_sd(&rs, p));
                assert!((got - want).abs() < 1e-8, "case {case}: {p:?}: {got} vs oracle {want}");
            }
        }
    }

    /// Minimum of `f` over `[0, duration]` by `n` samples refined by golden sections around every
    /// sampled local minimum that could still beat the best sample (`f` is `lip`-Lipschitz).
    fn sampled_min(f: &dyn Fn(f64) -> f64, duration: f64, lip: f64, n: usize) -> (f64, f64) {
        let h = duration / n as f64;
        let vals: Vec<f64> = (0..=n).map(|i| f(i as f64 * h)).collect();
        let sampled = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let mut best = sampled;
        for i in 0..=n {
            let left_ok = i == 0 || vals[i] < vals[i - 1];
            let right_ok = i == n || vals[i] <= vals[i + 1];
            if left_ok && right_ok && vals[i] <= sampled + 2.0 * lip * h + 1e-12 {
                let a = i.saturating_sub(1) as f64 * h;
                let b = ((i + 1) as f64 * h).min(duration);
                best = best.min(golden(f, a, b));
            }
        }
        (sampled, best)
    }

    /// Segments through random clusters: the exact per-obstacle minima of `c_i` against dense
    /// samples of the oracle.
    #[test]
    fn union_path_clearance_matches_sampled_oracle() {
        let mut rng = Rng(0x0B57_AC1E_5EED_0002);
        let mut scratch = ClearanceScratch::default();
        let (mut worst, mut deep) = (0.0f64, 0);
        for case in 0..1000 {
            let rs = random_cluster(&mut rng);
            let u = union_of(&rs);
            let mut g = |lo: f64, hi: f64| {
                if case % 3 == 0 { rng.grid(lo, hi) } else { rng.range(lo, hi) }
            };
            let mut s = seg(
                [g(-3.0, 3.0), g(-3.0, 3.0)],
                [g(-4.0, 4.0), g(-4.0, 4.0)],
                [g(-4.0, 4.0), g(-4.0, 4.0)],
                g(0.25, 2.0),
            );
            if case % 5 == 1 {
                s.accel = [0.0, 0.0];
            }
            if case % 7 == 2 {
                // Along an edge line of one box (e.g. a shared face).
                let r = rs[case % rs.len()];
                (s.p0[1], s.v0[1], s.accel[1]) = (r.max[1], 0.0, 0.0);
            }
            let mut out = vec![SegmentClearance { distance: f64::NAN, tau: f64::NAN }; rs.len()];
            u.segment_clearances(&s, &mut scratch, &mut out);
            let lip = s.v0[0].hypot(s.v0[1]) + s.accel[0].hypot(s.accel[1]) * s.duration;
            // The union: sd_U along the path is continuous (lip-Lipschitz in tau).
            let f = |t: f64| oracle_sd(&rs, s.position(t));
            let (sampled, refined) = sampled_min(&f, s.duration, lip, 400);
            let exact = out.iter().map(|c| c.distance).fold(f64::INFINITY, f64::min);
            assert!(exact <= refined + 1e-8, "case {case}: exact {exact} above the oracle {refined}; {s:?} {rs:?}");
            assert!(exact >= sampled - lip * s.duration / 800.0 - 1e-8, "case {case}: {exact} vs {sampled}");
            assert!(
                (exact - refined).abs() < 1e-6,
                "case {case}: exact {exact} vs refined oracle {refined}; {s:?} {rs:?}"
            );
            worst = worst.max((exact - refined).abs());
            deep += usize::from(exact < -0.05);
            for (i, c) in out.iter().enumerate() {
                // Each per-obstacle value is attained where reported, and no sample beats it.
                assert!(c.tau >= 0.0 && c.tau <= s.duration);
                assert_eq!(c.distance, u.obstacle_distance(s.position(c.tau), i), "case {case} obstacle {i}");
                let fi = |t: f64| {
                    let p = s.position(t);
                    let d = oracle_sd(&[rs[i]], p);
                    if d > 0.0 { d } else { oracle_sd(&rs, p) }
                };
                let si = (0..=400).map(|k| fi(s.duration * k as f64 / 400.0)).fold(f64::INFINITY, f64::min);
                assert!(c.distance <= si + 1e-8, "case {case} obstacle {i}: {c:?} above a sample {si}; {s:?} {rs:?}");
            }
        }
        assert!(deep > 250, "too few segments go deep into a cluster: {deep}");
        assert!(worst < 1e-7, "{worst:e}");
    }

    #[test]
    fn union_path_clearance_crafted_segments() {
        let mut scratch = ClearanceScratch::default();
        let touch = [rect(9.0, -4.0, 11.0, 0.0), rect(9.0, 0.0, 11.0, 4.0)];
        let overlap = [rect(9.0, -4.0, 11.0, 0.4), rect(9.0, 0.0, 11.0, 4.0)];
        let ell = [rect(0.0, 0.0, 3.0, 1.0), rect(0.0, 0.0, 1.0, 3.0)];
        let block =
            [rect(0.0, 0.0, 1.0, 1.0), rect(1.0, 0.0, 2.0, 1.0), rect(0.0, 1.0, 1.0, 2.0), rect(1.0, 1.0, 2.0, 2.0)];
        #[rustfmt::skip]
        let cases: [(&[Rect], Segment, f64, [f64; 2]); 5] = [
            // Straight along the shared face y = 0: 1 m deep at x = 10 (per box: 0).
            (&touch, seg([0.0, 0.0], [4.0, 0.0], [0.0, 0.0], 5.0), -1.0, [10.0, 0.0]),
            // Along y = 0.2 through the 0.4 m overlap: 1 m deep (per box: 0.2).
            (&overlap, seg([8.0, 0.2], [1.0, 0.0], [0.0, 0.0], 4.0), -1.0, [10.0, 0.2]),
            // A parabola crossing the shared face and staying near it: 1 m deep at (10, 0.1).
            (&touch, seg([9.2, -0.3], [0.8, 0.6], [0.0, -0.4], 2.0), -1.0, [10.0, 0.1]),
            // Diagonal into the L's corner: deepest where t = sqrt 2 (1 - t) from (1, 1).
            (&ell, seg([-0.5, -0.5], [1.0, 1.0], [0.0, 0.0], 3.0), 2f64.sqrt() - 2.0, [0.586, 0.586]),
            // Diagonally through four unit squares meeting at (1, 1): 1 m deep there.
            (&block, seg([-0.5, -0.5], [1.0, 1.0], [0.0, 0.0], 3.0), -1.0, [1.0, 1.0]),
        ];
        for (n, (rs, s, want, at)) in cases.iter().enumerate() {
            let u = union_of(rs);
            let mut out = vec![SegmentClearance { distance: f64::NAN, tau: f64::NAN }; rs.len()];
            u.segment_clearances(s, &mut scratch, &mut out);
            let best = out.iter().min_by(|a, b| a.distance.total_cmp(&b.distance)).unwrap();
            assert!((best.distance - want).abs() < 1e-12, "case {n}: {out:?}, want {want}");
            let p = s.position(best.tau);
            assert!((u.signed_distance(p) - want).abs() < 1e-12, "case {n}: at {p:?}");
            assert!((p[0] - at[0]).hypot(p[1] - at[1]) < 1e-3, "case {n}: at {p:?}, want {at:?}");
            // The old per-rectangle minimum is shallower: these are the holes being closed.
            let per_rect = rs.iter().map(|r| segment_clearance(s, r).distance).fold(f64::INFINITY, f64::min);
            assert!(per_rect > want + 0.08, "case {n}: per rectangle {per_rect}");
        }
    }

    #[test]
    fn isolated_obstacles_cost_and_give_what_one_rectangle_gives() {
        let mut rng = Rng(0x0B57_AC1E_5EED_0003);
        let rs = [rect(0.0, 0.0, 1.0, 1.0), rect(2.0, 0.0, 3.0, 2.0), rect(-2.0, 3.0, 4.0, 3.5)];
        let u = union_of(&rs);
        let mut scratch = ClearanceScratch::default();
        let mut out = vec![SegmentClearance { distance: 0.0, tau: 0.0 }; 3];
        for _ in 0..500 {
            let (s, _) = random_case(&mut rng, 0);
            u.segment_clearances(&s, &mut scratch, &mut out);
            for (i, r) in rs.iter().enumerate() {
                assert_eq!(out[i], segment_clearance(&s, r));
                assert!(u.cluster_boundary(i).is_none());
                let p = s.p0;
                assert_eq!(u.obstacle_distance(p, i), signed_distance(p, r));
            }
        }
    }
}
