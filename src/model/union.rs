//! The signed distance to the **union** of axis-aligned boxes in any dimension `D`, from a point
//! and from the exact continuous path: one definition for the plane and for space.
//!
//! # The union
//!
//! `sd_U(p)` is `dist(p, U)` outside the union `U` of the closed boxes and minus the depth
//! `dist(p, closure(complement U))` inside it: a point on a face two touching boxes share is
//! inside (its depth is the distance to the union's true boundary), and a path along such a seam
//! is a collision. The first depth asked of a [`Union`] cuts space once into a k-d tree whose leaves
//! are boxes either covered by the union or free of it: a region is split at a box coordinate
//! (first peeling off the free slabs beyond all the boxes it meets, then at the median coordinate
//! of its most-cut axis) until it meets no box (free) or lies in one (covered), and two sibling
//! leaves of one kind merge back into their parent. The complement of `U` is then the union of
//! the free leaves, so the depth of a point is its distance to the nearest free leaf: a
//! branch-and-bound descent of the tree. Voxel maps (blocks of touching unit cubes) make few
//! leaves: a solid 10 × 10 × 10 block is one covered leaf and six free slabs.
//!
//! # Along the path
//!
//! A path is a list of [`Piece`]s, each position a polynomial in local time per axis (quadratic
//! for the double integrator; the degree is the const parameter `K` − 1, so a jerk or snap model's
//! pieces use the same code). [`Union::path_clearances`] gives, per obstacle `i`, the minimum over
//! the path of `c_i`: the distance to box `i` outside it, minus the union depth inside it (the
//! minimum over `i` is the minimum of `sd_U`). Outside a box the caller's exact one-box minimum is
//! used as it is. Where the path is inside a box that touches another, the deepest point is found
//! by branch and bound in time: on a time interval, with `X` the padded bounding box of the path
//! there clipped to box `i`, the depth is at most `min over free leaves F` of
//! `sqrt(max_t Σ_clean g_a(t)² + Σ_mixed max_X g_a²)`, where `g_a` is the gap to `F` along axis
//! `a`, a polynomial in `t` when `X` lies on one side of `F`'s slab ("clean": its maximum is
//! found exactly at the roots of the derivative) and bounded over `X` otherwise. That bound is
//! exact on a plateau (a path sliding at constant depth along a face or a seam) and converges
//! linearly at a kink, so the intervals are halved until the largest bound is within
//! [`tolerance`] of the deepest point found. The reported distance is that certified bound: never
//! above the true minimum. No cap: an interval too short to halve further (a few ulps) keeps its
//! bound, and then [`Clearance::exact`] says the result is a bound, not the value.
//!
//! The sign is exact: a path inside a box's interior has a negative clearance; a path that only
//! touches the union from outside (depth 0 everywhere) reports 0. A contact shallower than the
//! tolerance (1e-10 m plus the rounding of the coordinates) counts as touching.

use std::collections::BinaryHeap;

/// Something with a lower and an upper corner (a rectangle, a box): what [`Union::new`] reads.
pub trait Bounds<const D: usize> {
    fn lower(&self) -> [f64; D];
    fn upper(&self) -> [f64; D];
}

impl<const D: usize> Bounds<D> for crate::model::aabb::Aabb<D> {
    fn lower(&self) -> [f64; D] {
        self.min
    }
    fn upper(&self) -> [f64; D] {
        self.max
    }
}

impl<const D: usize> Bounds<D> for ([f64; D], [f64; D]) {
    fn lower(&self) -> [f64; D] {
        self.0
    }
    fn upper(&self) -> [f64; D] {
        self.1
    }
}

/// Most polynomial coefficients handled (degree 15): a squared gap of a piece of degree 7.
const MAX_COEFFICIENTS: usize = 16;

/// One interval of a path: `p_a(τ) = Σ_m coefficients[m][a] τ^m` for `τ ∈ [0, duration]`, `K`
/// coefficients per axis (3: the double integrator's constant-acceleration motion).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece<const D: usize, const K: usize = 3> {
    pub coefficients: [[f64; D]; K],
    pub duration: f64,
}

impl<const D: usize> Piece<D, 3> {
    /// The constant-acceleration piece `p + vτ + ½aτ²`.
    pub fn constant_acceleration(p: [f64; D], v: [f64; D], a: [f64; D], duration: f64) -> Self {
        Piece { coefficients: [p, v, std::array::from_fn(|i| 0.5 * a[i])], duration }
    }
}

impl<const D: usize, const K: usize> Piece<D, K> {
    const FITS: () = assert!(K >= 1 && 2 * K - 1 <= MAX_COEFFICIENTS, "piece degree too high");

    /// Position at local time `tau` (Horner per axis).
    pub fn position(&self, tau: f64) -> [f64; D] {
        std::array::from_fn(|a| self.coefficients.iter().rev().fold(0.0, |acc, c| acc * tau + c[a]))
    }

    /// The polynomial of axis `a`, ascending powers.
    fn axis(&self, a: usize) -> Poly {
        let () = Self::FITS;
        let mut p = Poly::zero();
        for (m, c) in self.coefficients.iter().enumerate() {
            p.c[m] = c[a];
        }
        p.n = K;
        p
    }

    /// The duration as a time span: non-positive or NaN durations are a single point.
    fn span(&self) -> f64 {
        self.duration.max(0.0)
    }

    /// Bounding box of the positions for `τ ∈ [lo, hi]`, padded for rounding.
    fn bounds(&self, lo: f64, hi: f64) -> ([f64; D], [f64; D]) {
        let mut bmin = [0.0; D];
        let mut bmax = [0.0; D];
        let t = lo.abs().max(hi.abs());
        for a in 0..D {
            let p = self.axis(a);
            let (mut x0, mut x1) = (p.eval(lo).min(p.eval(hi)), p.eval(lo).max(p.eval(hi)));
            let mut r = Roots::new();
            p.derivative().roots(lo, hi, &mut r);
            for &s in r.as_slice() {
                let v = p.eval(s);
                x0 = x0.min(v);
                x1 = x1.max(v);
            }
            let mag = self.coefficients.iter().rev().fold(0.0, |acc, c| acc * t + c[a].abs());
            let pad = 8.0 * f64::EPSILON * mag + f64::MIN_POSITIVE;
            bmin[a] = x0 - pad;
            bmax[a] = x1 + pad;
        }
        (bmin, bmax)
    }
}

impl<const D: usize, const K: usize> Piece<D, K> {
    /// The exact minimum over τ ∈ [0, duration] of the signed distance to the closed box
    /// `[lo, hi]` alone ([`box_signed_distance`]) and the τ where it is reached, for a piece of
    /// any degree (the one-box minimum of the jerk and snap models' pieces, in any dimension).
    ///
    /// The times where an axis crosses one of the box's planes cut the piece into spans on which
    /// every axis keeps its side. On a span outside, the squared distance is the polynomial
    /// Σ gap_a(τ)² over the axes outside: its minimum is at an end or a root of its derivative.
    /// On a span inside, the depth is the smallest of the 2D face gaps, polynomials in τ: its
    /// maximum is at an end, a stationary point of one gap or where two gaps cross. Every
    /// candidate is evaluated with the signed distance itself, so the result is the minimum up to
    /// the rounding of the roots (bisected to the last bit).
    pub fn box_minimum(&self, lo: &[f64; D], hi: &[f64; D]) -> (f64, f64) {
        let span = self.span();
        let axes: [Poly; D] = std::array::from_fn(|a| self.axis(a));
        let mut cuts = vec![0.0, span];
        let mut r = Roots::new();
        for a in 0..D {
            for c in [lo[a], hi[a]] {
                let mut p = axes[a];
                p.c[0] -= c;
                r.n = 0;
                p.roots(0.0, span, &mut r);
                cuts.extend_from_slice(r.as_slice());
            }
        }
        cuts.sort_unstable_by(f64::total_cmp);
        cuts.dedup();
        let mut candidates = cuts.clone();
        for w in cuts.windows(2) {
            let (a0, b0) = (w[0], w[1]);
            if b0 <= a0 {
                continue;
            }
            let mid = self.position(0.5 * (a0 + b0));
            let outside: [Option<Poly>; D] = std::array::from_fn(|a| {
                let mut g = axes[a];
                if mid[a] < lo[a] {
                    // lo − p
                    for c in &mut g.c[..g.n] {
                        *c = -*c;
                    }
                    g.c[0] += lo[a];
                    Some(g)
                } else if mid[a] > hi[a] {
                    g.c[0] -= hi[a];
                    Some(g)
                } else {
                    None
                }
            });
            if outside.iter().any(Option::is_some) {
                let mut squared = Poly::zero();
                for g in outside.iter().flatten() {
                    squared.add_square(g);
                }
                r.n = 0;
                squared.derivative().roots(a0, b0, &mut r);
                candidates.extend_from_slice(r.as_slice());
            } else {
                // The face gaps p_a − lo_a and hi_a − p_a.
                let mut gaps = Vec::with_capacity(2 * D);
                for (a, axis) in axes.iter().enumerate() {
                    let mut below = *axis;
                    below.c[0] -= lo[a];
                    let mut above = *axis;
                    for c in &mut above.c[..above.n] {
                        *c = -*c;
                    }
                    above.c[0] += hi[a];
                    gaps.extend([below, above]);
                }
                for (i, g) in gaps.iter().enumerate() {
                    r.n = 0;
                    g.derivative().roots(a0, b0, &mut r);
                    candidates.extend_from_slice(r.as_slice());
                    for h in &gaps[..i] {
                        let mut d = *g;
                        d.n = d.n.max(h.n);
                        for m in 0..d.n {
                            d.c[m] -= h.c[m];
                        }
                        r.n = 0;
                        d.roots(a0, b0, &mut r);
                        candidates.extend_from_slice(r.as_slice());
                    }
                }
            }
        }
        let mut best = (f64::INFINITY, 0.0);
        for &t in &candidates {
            let d = box_signed_distance(self.position(t), lo, hi);
            if d < best.0 || (d == best.0 && t < best.1) {
                best = (d, t);
            }
        }
        best
    }

    /// The lowest and highest value of axis `a` over τ ∈ [0, duration] and where: ((low, τ),
    /// (high, τ)), at an end or a root of the derivative.
    pub fn axis_range(&self, a: usize) -> ((f64, f64), (f64, f64)) {
        let p = self.axis(a);
        let span = self.span();
        let mut r = Roots::new();
        p.derivative().roots(0.0, span, &mut r);
        let mut low = (p.eval(0.0), 0.0);
        let mut high = low;
        for &t in [span].iter().chain(r.as_slice()) {
            let v = p.eval(t);
            if v < low.0 {
                low = (v, t);
            }
            if v > high.0 {
                high = (v, t);
            }
        }
        (low, high)
    }

    /// The largest Euclidean norm |p(τ)| over τ ∈ [0, duration] and where: the squared norm
    /// Σ_a p_a(τ)² is a polynomial, so its maximum is at an end or a root of its derivative.
    pub fn norm_maximum(&self) -> (f64, f64) {
        let mut squared = Poly::zero();
        for a in 0..D {
            squared.add_square(&self.axis(a));
        }
        let span = self.span();
        let mut r = Roots::new();
        squared.derivative().roots(0.0, span, &mut r);
        let norm = |t: f64| crate::model::kinematics::length(self.position(t));
        let mut best = (norm(0.0), 0.0);
        for &t in [span].iter().chain(r.as_slice()) {
            let v = norm(t);
            if v > best.0 || v.is_nan() {
                best = (v, t);
            }
        }
        best
    }
}

/// A polynomial with at most [`MAX_COEFFICIENTS`] coefficients (ascending), `n` of them used.
#[derive(Debug, Clone, Copy)]
struct Poly {
    c: [f64; MAX_COEFFICIENTS],
    n: usize,
}

/// Fixed-capacity list of times.
struct Roots {
    t: [f64; MAX_COEFFICIENTS],
    n: usize,
}

impl Roots {
    fn new() -> Self {
        Roots { t: [0.0; MAX_COEFFICIENTS], n: 0 }
    }
    fn push(&mut self, t: f64) {
        if self.n < MAX_COEFFICIENTS && t.is_finite() {
            self.t[self.n] = t;
            self.n += 1;
        }
    }
    fn as_slice(&self) -> &[f64] {
        &self.t[..self.n]
    }
}

impl Poly {
    fn zero() -> Self {
        Poly { c: [0.0; MAX_COEFFICIENTS], n: 0 }
    }

    fn eval(&self, t: f64) -> f64 {
        self.c[..self.n].iter().rev().fold(0.0, |acc, &c| acc * t + c)
    }

    fn derivative(&self) -> Poly {
        let mut d = Poly::zero();
        for m in 1..self.n {
            d.c[m - 1] = m as f64 * self.c[m];
        }
        d.n = self.n.saturating_sub(1);
        d
    }

    /// `self += g²`.
    fn add_square(&mut self, g: &Poly) {
        for i in 0..g.n {
            for j in 0..g.n {
                self.c[i + j] += g.c[i] * g.c[j];
            }
        }
        self.n = self.n.max(2 * g.n - 1);
    }

    /// The roots in the open interval `(lo, hi)` where the polynomial changes sign (roots of even
    /// multiplicity may be missed: they are no crossings). The derivative's roots split the
    /// interval into monotone pieces; each piece with a sign change holds one root, found by
    /// bisection to the last bit.
    fn roots(&self, lo: f64, hi: f64, out: &mut Roots) {
        let mut n = self.n;
        while n > 0 && self.c[n - 1] == 0.0 {
            n -= 1;
        }
        if n <= 1 || hi <= lo {
            return;
        }
        if n == 2 {
            let t = -self.c[0] / self.c[1];
            if t > lo && t < hi {
                out.push(t);
            }
            return;
        }
        let mut crit = Roots::new();
        Poly { c: self.c, n }.derivative().roots(lo, hi, &mut crit);
        let mut knots = [0.0; MAX_COEFFICIENTS + 2];
        knots[0] = lo;
        let mut k = 1;
        let mut sorted = crit;
        sorted.t[..sorted.n].sort_unstable_by(f64::total_cmp);
        for &t in sorted.as_slice() {
            knots[k] = t;
            k += 1;
        }
        knots[k] = hi;
        k += 1;
        let f = |t: f64| self.eval(t);
        for w in knots[..k].windows(2) {
            let (mut a, mut b) = (w[0], w[1]);
            if b <= a {
                continue;
            }
            let (fa, fb) = (f(a), f(b));
            if fa == 0.0 {
                if a > lo {
                    out.push(a);
                }
                continue;
            }
            if fb == 0.0 || (fa < 0.0) == (fb < 0.0) {
                continue;
            }
            let a_negative = fa < 0.0;
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if m <= a || m >= b {
                    break;
                }
                if (f(m) < 0.0) == a_negative {
                    a = m;
                } else {
                    b = m;
                }
            }
            out.push(0.5 * (a + b));
        }
        // A root exactly at an inner knot whose right piece starts there.
        for w in knots[1..k - 1].iter() {
            if f(*w) == 0.0 && *w > lo && *w < hi && !out.as_slice().contains(w) {
                out.push(*w);
            }
        }
    }

    /// The largest value on `[lo, hi]`: at an end or at a root of the derivative.
    fn max_on(&self, lo: f64, hi: f64) -> f64 {
        let mut best = self.eval(lo).max(self.eval(hi));
        let mut r = Roots::new();
        self.derivative().roots(lo, hi, &mut r);
        for &t in r.as_slice() {
            best = best.max(self.eval(t));
        }
        best
    }
}

/// Euclidean length of the gap vector: `hypot` in the plane (as the planar clearance always
/// computed it), the square root of the sum of squares otherwise.
fn length<const D: usize>(g: [f64; D]) -> f64 {
    if D == 2 { g[0].hypot(g[1]) } else { g.iter().map(|x| x * x).sum::<f64>().sqrt() }
}

/// Signed distance from `p` to the closed box `[lo, hi]`: Euclidean outside, minus the depth
/// (distance to the nearest face) inside, `+0.0` on the boundary.
pub fn box_signed_distance<const D: usize>(p: [f64; D], lo: &[f64; D], hi: &[f64; D]) -> f64 {
    let gap: [f64; D] = std::array::from_fn(|a| (lo[a] - p[a]).max(p[a] - hi[a]));
    if gap.iter().any(|&g| g > 0.0) {
        length::<D>(std::array::from_fn(|a| gap[a].max(0.0)))
    } else {
        0.0 - gap.iter().map(|g| -g).fold(f64::INFINITY, f64::min)
    }
}

/// Distance from the point `p` to the closed box `[lo, hi]` (0 inside; bounds may be infinite).
fn point_box<const D: usize>(p: &[f64; D], lo: &[f64; D], hi: &[f64; D]) -> f64 {
    length::<D>(std::array::from_fn(|a| (lo[a] - p[a]).max(p[a] - hi[a]).max(0.0)))
}

/// Smallest distance between two closed boxes (0 where they meet).
fn box_box<const D: usize>(alo: &[f64; D], ahi: &[f64; D], blo: &[f64; D], bhi: &[f64; D]) -> f64 {
    length::<D>(std::array::from_fn(|a| (blo[a] - ahi[a]).max(alo[a] - bhi[a]).max(0.0)))
}

/// Pieces visited in [`Union::path_clearances`] by selecting the nearest before the rest are sorted.
const EARLY_PICKS: usize = 3;

const FREE: u8 = 0;
const COVERED: u8 = 1;
const SPLIT: u8 = 2;

/// A k-d tree node: its region, what it is, and (when split) its second child (the first is the
/// next node).
#[derive(Debug, Clone, Copy)]
struct Node<const D: usize> {
    lo: [f64; D],
    hi: [f64; D],
    kind: u8,
    /// Whether the subtree holds a free leaf.
    has_free: bool,
    right: u32,
}

/// A set of boxes prepared for signed distances to their union (see the module documentation).
#[derive(Debug, Clone)]
pub struct Union<const D: usize> {
    lo: Vec<[f64; D]>,
    hi: Vec<[f64; D]>,
    /// Boxes touching no other box: inside them the union depth is their own depth.
    isolated: Vec<bool>,
    /// The k-d tree, built on the first question that needs it (a union depth): a map's many
    /// boxes far from the path are answered by their own distances, and never need it.
    tree: std::sync::OnceLock<Vec<Node<D>>>,
    /// Largest magnitude of a finite box coordinate (for the tolerance).
    scale: f64,
}

/// The minimum over a path of one obstacle's clearance `c_i` (see [`Union::path_clearances`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// A certified lower bound on the minimum (the reported value): never above it.
    pub distance: f64,
    /// The clearance at `(piece, tau)`, a point of the path: the minimum is at most this.
    pub attained: f64,
    pub piece: usize,
    pub tau: f64,
    /// `attained − distance ≤ tolerance`: the value, not only a bound.
    pub exact: bool,
}

/// Most intervals one box's branch and bound halves before it reports its certified bound as a
/// bound (`exact: false`) instead of the exact minimum (~0.1 s of work on a small union).
pub const MAX_HALVINGS: usize = 50_000;

/// The gap [`Union::path_clearances`] closes between its certified bound and a point of the path
/// at coordinates of magnitude `scale`: 1e-10 m plus the rounding of such coordinates.
pub fn tolerance(scale: f64) -> f64 {
    1e-10 + 1e-14 * scale
}

/// An interval `[a, b]` of piece `k` and an upper bound on the union depth there (max-heap).
struct Interval {
    ub: f64,
    k: usize,
    a: f64,
    b: f64,
}

impl PartialEq for Interval {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == std::cmp::Ordering::Equal
    }
}
impl Eq for Interval {}
impl PartialOrd for Interval {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Interval {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.ub.total_cmp(&other.ub).then(other.k.cmp(&self.k)).then(other.a.total_cmp(&self.a))
    }
}

impl<const D: usize> Union<D> {
    /// Prepares `boxes` (each with `lower < upper` on every axis, finite).
    pub fn new<B: Bounds<D>>(boxes: &[B]) -> Union<D> {
        let lo: Vec<[f64; D]> = boxes.iter().map(|b| b.lower()).collect();
        let hi: Vec<[f64; D]> = boxes.iter().map(|b| b.upper()).collect();
        let scale = lo.iter().chain(&hi).flatten().filter(|x| x.is_finite()).fold(0.0f64, |m, x| m.max(x.abs()));
        Union { isolated: isolated(&lo, &hi), lo, hi, tree: std::sync::OnceLock::new(), scale }
    }

    /// The k-d tree's nodes (built on the first call).
    fn nodes_built(&self) -> &[Node<D>] {
        self.tree.get_or_init(|| {
            let all: Vec<usize> =
                (0..self.lo.len()).filter(|&i| (0..D).all(|a| self.lo[i][a] < self.hi[i][a])).collect();
            let mut nodes = Vec::new();
            self.build(&mut nodes, [f64::NEG_INFINITY; D], [f64::INFINITY; D], all);
            nodes
        })
    }

    pub fn len(&self) -> usize {
        self.lo.len()
    }

    pub fn is_empty(&self) -> bool {
        self.lo.is_empty()
    }

    /// Box `i`'s lower and upper corner.
    pub fn bounds(&self, i: usize) -> ([f64; D], [f64; D]) {
        (self.lo[i], self.hi[i])
    }

    /// Whether box `i` touches no other box (then the union depth inside it is its own depth).
    pub fn is_isolated(&self, i: usize) -> bool {
        self.isolated[i]
    }

    /// Number of k-d tree nodes (a measure of how the union was cut).
    pub fn nodes(&self) -> usize {
        self.nodes_built().len()
    }

    /// Builds the node for the region `[lo, hi]` meeting the boxes `items` (with positive
    /// volume); returns its index.
    fn build(&self, nodes: &mut Vec<Node<D>>, lo: [f64; D], hi: [f64; D], items: Vec<usize>) -> u32 {
        let me = nodes.len();
        nodes.push(Node { lo, hi, kind: FREE, has_free: true, right: 0 });
        if items.is_empty() {
            return me as u32;
        }
        if items.iter().any(|&i| (0..D).all(|a| self.lo[i][a] <= lo[a] && self.hi[i][a] >= hi[a])) {
            nodes[me].kind = COVERED;
            nodes[me].has_free = false;
            return me as u32;
        }
        let (axis, at) = self.split(&lo, &hi, &items);
        let (mut lhi, mut rlo) = (hi, lo);
        lhi[axis] = at;
        rlo[axis] = at;
        let meets =
            |u: &Self, i: usize, l: &[f64; D], h: &[f64; D]| (0..D).all(|a| u.lo[i][a] < h[a] && u.hi[i][a] > l[a]);
        let left: Vec<usize> = items.iter().copied().filter(|&i| meets(self, i, &lo, &lhi)).collect();
        let right: Vec<usize> = items.iter().copied().filter(|&i| meets(self, i, &rlo, &hi)).collect();
        drop(items);
        let l = self.build(nodes, lo, lhi, left) as usize;
        let r = self.build(nodes, rlo, hi, right) as usize;
        let (ln, rn) = (nodes[l], nodes[r]);
        if ln.kind != SPLIT && ln.kind == rn.kind {
            // Two leaves of one kind: the parent is one leaf of that kind.
            nodes.truncate(me + 1);
            nodes[me].kind = ln.kind;
            nodes[me].has_free = ln.kind == FREE;
        } else {
            nodes[me].kind = SPLIT;
            nodes[me].right = r as u32;
            nodes[me].has_free = ln.has_free || rn.has_free;
        }
        me as u32
    }

    /// Where to cut a region that meets boxes but lies in none: first the free slab beyond all of
    /// them on some side, else the median box coordinate strictly inside on the most-cut axis.
    fn split(&self, lo: &[f64; D], hi: &[f64; D], items: &[usize]) -> (usize, f64) {
        for a in 0..D {
            let m = items.iter().map(|&i| self.lo[i][a]).fold(f64::INFINITY, f64::min);
            if m > lo[a] {
                return (a, m);
            }
            let m = items.iter().map(|&i| self.hi[i][a]).fold(f64::NEG_INFINITY, f64::max);
            if m < hi[a] {
                return (a, m);
            }
        }
        let mut best = (0, Vec::new());
        for a in 0..D {
            let mut c: Vec<f64> = items
                .iter()
                .flat_map(|&i| [self.lo[i][a], self.hi[i][a]])
                .filter(|&x| x > lo[a] && x < hi[a])
                .collect();
            c.sort_unstable_by(f64::total_cmp);
            c.dedup();
            if c.len() > best.1.len() {
                best = (a, c);
            }
        }
        // Some box meets the region without holding it, so it has a coordinate strictly inside.
        let (a, c) = best;
        (a, c[c.len() / 2])
    }

    /// The depth of `p` in the union: its distance to the nearest free leaf (0 outside or on the
    /// boundary; `+inf` for a union without free space, which boxes never are).
    pub fn depth(&self, p: [f64; D]) -> f64 {
        let mut best = f64::INFINITY;
        self.descend(|n| point_box(&p, &n.lo, &n.hi), |n| point_box(&p, &n.lo, &n.hi), &mut best);
        best
    }

    /// Smallest `value(leaf)` over the free leaves, where `bound(node)` is at most `value` of every
    /// free leaf in the node's subtree: a depth-first descent, nearer child first, that skips a
    /// subtree whose bound cannot beat the best so far.
    fn descend(&self, bound: impl Fn(&Node<D>) -> f64, value: impl Fn(&Node<D>) -> f64, best: &mut f64) {
        let nodes = self.nodes_built();
        if nodes.is_empty() {
            return;
        }
        let mut stack: Vec<(u32, f64)> = Vec::with_capacity(64);
        stack.push((0, bound(&nodes[0])));
        while let Some((i, b)) = stack.pop() {
            let n = &nodes[i as usize];
            if !n.has_free || b >= *best {
                continue;
            }
            match n.kind {
                FREE => *best = best.min(value(n)),
                SPLIT => {
                    let (l, r) = (i + 1, n.right);
                    let (bl, br) = (bound(&nodes[l as usize]), bound(&nodes[r as usize]));
                    if bl <= br {
                        stack.push((r, br));
                        stack.push((l, bl));
                    } else {
                        stack.push((l, bl));
                        stack.push((r, br));
                    }
                }
                _ => {}
            }
        }
    }

    /// Signed distance to box `i` alone.
    fn box_distance(&self, p: [f64; D], i: usize) -> f64 {
        box_signed_distance(p, &self.lo[i], &self.hi[i])
    }

    /// Signed distance to the union (`+inf` without boxes, NaN for a NaN point): the distance to
    /// the nearest box outside, minus the union depth inside.
    pub fn signed_distance(&self, p: [f64; D]) -> f64 {
        let mut best = (f64::INFINITY, 0);
        for i in 0..self.len() {
            let d = self.box_distance(p, i);
            if d < best.0 {
                best = (d, i);
            }
        }
        if best.0 <= 0.0 {
            if self.isolated[best.1] { best.0 } else { best.0.min(-self.depth(p)) }
        } else if best.0 == f64::INFINITY && !self.is_empty() {
            self.box_distance(p, 0) // a non-finite point: NaN stays NaN
        } else {
            best.0
        }
    }

    /// The per-obstacle clearance `c_i(p)`: the distance to box `i` outside it, minus the union
    /// depth inside it. The minimum over `i` is [`Union::signed_distance`].
    pub fn obstacle_distance(&self, p: [f64; D], i: usize) -> f64 {
        let d = self.box_distance(p, i);
        if d <= 0.0 && !self.isolated[i] { d.min(-self.depth(p)) } else { d }
    }

    /// The nearest point of the union (outside) or of its boundary (inside) to `p`; `p` itself
    /// without boxes.
    pub fn nearest_boundary_point(&self, p: [f64; D]) -> [f64; D] {
        let mut best = (f64::INFINITY, 0);
        for i in 0..self.len() {
            let d = self.box_distance(p, i);
            if d < best.0 {
                best = (d, i);
            }
        }
        if best.0 == f64::INFINITY {
            return p;
        }
        let clamp = |lo: &[f64; D], hi: &[f64; D]| std::array::from_fn(|a| p[a].clamp(lo[a], hi[a]));
        if best.0 > 0.0 {
            return clamp(&self.lo[best.1], &self.hi[best.1]);
        }
        // The nearest free leaf: the nearest point of the complement's closure.
        let mut nearest = (f64::INFINITY, 0usize);
        let nodes = self.nodes_built();
        for (j, n) in nodes.iter().enumerate() {
            if n.kind == FREE {
                let d = point_box(&p, &n.lo, &n.hi);
                if d < nearest.0 {
                    nearest = (d, j);
                }
            }
        }
        let n = &nodes[nearest.1];
        clamp(&n.lo, &n.hi)
    }

    /// For every box `i`, the minimum over the path of `c_i` ([`Union::obstacle_distance`]).
    ///
    /// `per_box(k, i)` is the exact minimum over piece `k` of the signed distance to box `i` alone
    /// and the local time where it is reached (the caller's one-box clearance); it is called only
    /// where it can matter (a piece whose padded bounding box is farther from the box than the
    /// box's best so far cannot beat it, so the first minimum on ties is kept). That minimum is
    /// the result wherever it is positive or the box touches no other; where the path enters a
    /// box of a cluster, the deepest union depth while inside the box is found by branch and bound
    /// (see the module documentation) and the result is its certified bound.
    pub fn path_clearances<const K: usize>(
        &self,
        pieces: &[Piece<D, K>],
        mut per_box: impl FnMut(usize, usize) -> (f64, f64),
    ) -> Vec<Clearance> {
        let bounds: Vec<([f64; D], [f64; D])> = pieces.iter().map(|q| q.bounds(0.0, q.span())).collect();
        let mut out = Vec::with_capacity(self.len());
        let mut contacts: Vec<(usize, f64)> = Vec::new();
        // The pieces by their bounding box's distance to box i, nearest first: the first exact
        // minimum is then (nearly) the best, and the rest are cut off by their bound, so a box
        // far from the path costs one or two exact minima, not one per piece.
        let mut by_bound: Vec<(f64, usize)> = Vec::with_capacity(bounds.len());
        for i in 0..self.len() {
            let mut best =
                Clearance { distance: f64::INFINITY, attained: f64::INFINITY, piece: 0, tau: 0.0, exact: true };
            contacts.clear();
            by_bound.clear();
            by_bound.extend(
                bounds.iter().enumerate().map(|(k, (blo, bhi))| (box_box(blo, bhi, &self.lo[i], &self.hi[i]), k)),
            );
            let order = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
            for next in 0..by_bound.len() {
                // The nearest few by selection, the rest sorted once needed: a far box stops
                // after one or two, and sorting every box's pieces was most of a map's report.
                if next < EARLY_PICKS {
                    let m = (next..by_bound.len()).min_by(|&a, &b| order(&by_bound[a], &by_bound[b])).unwrap_or(next);
                    by_bound.swap(next, m);
                } else if next == EARLY_PICKS {
                    by_bound[next..].sort_unstable_by(order);
                }
                let (bound, k) = by_bound[next];
                // Farther than the best so far (or, once inside, not touching): neither it nor
                // any piece after it can beat it or enter the box.
                if bound > best.distance.max(0.0) {
                    break;
                }
                let (d, tau) = per_box(k, i);
                // The smallest distance, the earliest piece on ties: the same piece as visiting
                // them in order, whatever the order.
                if d < best.distance || (d == best.distance && k < best.piece) {
                    best = Clearance { distance: d, attained: d, piece: k, tau, exact: true };
                }
                if d <= 0.0 {
                    contacts.push((k, tau));
                }
            }
            contacts.sort_unstable_by_key(|c| c.0);
            if !contacts.is_empty() && !self.isolated[i] {
                best = self.deepest_inside(pieces, i, &contacts, best);
            }
            out.push(best);
        }
        out
    }

    /// The minimum of `−depth_U` over the times the path is in box `i`, given the pieces that
    /// enter the closed box with the time of their one-box minimum, and that minimum `touch`.
    fn deepest_inside<const K: usize>(
        &self,
        pieces: &[Piece<D, K>],
        i: usize,
        contacts: &[(usize, f64)],
        touch: Clearance,
    ) -> Clearance {
        let (blo, bhi) = (self.lo[i], self.hi[i]);
        let inside = |p: &[f64; D]| (0..D).all(|a| p[a] >= blo[a] && p[a] <= bhi[a]);
        let piece_scale = contacts
            .iter()
            .flat_map(|&(k, _)| pieces[k].coefficients[0])
            .fold(self.scale, |m, x| if x.is_finite() { m.max(x.abs()) } else { m });
        let tol = tolerance(piece_scale);
        // The deepest point found: (depth, piece, tau).
        let mut found = (f64::max(0.0, -touch.distance), touch.piece, touch.tau);
        let probe = |k: usize, t: f64, found: &mut (f64, usize, f64)| {
            let p = pieces[k].position(t);
            if inside(&p) {
                let d = self.depth(p);
                if d > found.0 {
                    *found = (d, k, t);
                }
            }
        };
        let mut heap = BinaryHeap::new();
        for &(k, tau) in contacts {
            let q = &pieces[k];
            let dt = q.span();
            probe(k, tau, &mut found);
            let mut cuts = Roots::new();
            let mut times = vec![0.0, dt];
            for a in 0..D {
                for c in [blo[a], bhi[a]] {
                    let mut p = q.axis(a);
                    p.c[0] -= c;
                    cuts.n = 0;
                    p.roots(0.0, dt, &mut cuts);
                    times.extend_from_slice(cuts.as_slice());
                }
            }
            times.sort_unstable_by(f64::total_cmp);
            times.dedup();
            for w in times.windows(2) {
                let (a, b) = (w[0], w[1]);
                if inside(&q.position(0.5 * (a + b))) {
                    probe(k, a, &mut found);
                    probe(k, b, &mut found);
                    probe(k, 0.5 * (a + b), &mut found);
                    if let Some(ub) = self.depth_bound(q, a, b, &blo, &bhi) {
                        heap.push(Interval { ub, k, a, b });
                    }
                }
            }
            if let Some(ub) = self.depth_bound(q, tau, tau, &blo, &bhi) {
                heap.push(Interval { ub, k, a: tau, b: tau });
            }
        }
        // Intervals too short to halve keep their bound here.
        let mut kept = f64::NEG_INFINITY;
        let mut halvings = 0usize;
        while let Some(top) = heap.peek() {
            if top.ub <= found.0 + tol {
                break;
            }
            // A path along a seam of touching boxes can keep every interval's bound above the
            // deepest point found down to machine precision (2^50 halvings): past the budget the
            // heap's top is still a certified bound, reported with `exact: false`, never a hang.
            halvings += 1;
            if halvings > MAX_HALVINGS {
                break;
            }
            let Interval { ub, k, a, b } = heap.pop().expect("peeked");
            let m = 0.5 * (a + b);
            let short = m <= a || m >= b || b - a <= 4.0 * f64::EPSILON * b.abs().max(a.abs());
            if short || !ub.is_finite() {
                // Too short to halve, or unbounded (a non-finite path): keep the bound as it is.
                kept = kept.max(ub);
                continue;
            }
            probe(k, m, &mut found);
            let q = &pieces[k];
            for (lo, hi) in [(a, m), (m, b)] {
                if let Some(ub) = self.depth_bound(q, lo, hi, &blo, &bhi) {
                    heap.push(Interval { ub, k, a: lo, b: hi });
                }
            }
        }
        let top = heap.peek().map_or(f64::NEG_INFINITY, |t| t.ub);
        let certified = found.0.max(top).max(kept);
        let exact = certified - found.0 <= tol;
        let (depth, k, tau) = found;
        if depth == 0.0 && touch.distance >= 0.0 && exact {
            // Touching the union from outside: 0 all along (the sign stays exact).
            return Clearance { distance: 0.0, attained: 0.0, piece: touch.piece, tau: touch.tau, exact: true };
        }
        let attained = if depth > -touch.distance { -depth } else { touch.distance };
        Clearance { distance: (-certified).min(attained), attained, piece: k, tau, exact }
    }

    /// An upper bound on the union depth of the path's points in the box `[blo, bhi]` for
    /// `τ ∈ [a, b]` of piece `q`, None when the path's bounding box there misses the box.
    fn depth_bound<const K: usize>(
        &self,
        q: &Piece<D, K>,
        a: f64,
        b: f64,
        blo: &[f64; D],
        bhi: &[f64; D],
    ) -> Option<f64> {
        let (mut xlo, mut xhi) = q.bounds(a, b);
        for ax in 0..D {
            xlo[ax] = xlo[ax].max(blo[ax]);
            xhi[ax] = xhi[ax].min(bhi[ax]);
            if xlo[ax] > xhi[ax] {
                return None;
            }
        }
        let axes: [Poly; D] = std::array::from_fn(|ax| q.axis(ax));
        let value = |n: &Node<D>| {
            let mut poly = Poly::zero();
            let (mut constant, mut box_only) = (0.0, 0.0);
            let mut clean = false;
            for ax in 0..D {
                let (flo, fhi) = (n.lo[ax], n.hi[ax]);
                let g = (flo - xlo[ax]).max(xhi[ax] - fhi).max(0.0);
                box_only += g * g;
                if xhi[ax] <= flo || xlo[ax] >= fhi {
                    let mut p = axes[ax];
                    if xhi[ax] <= flo {
                        for c in &mut p.c[..p.n] {
                            *c = -*c;
                        }
                        p.c[0] += flo;
                    } else {
                        p.c[0] -= fhi;
                    }
                    poly.add_square(&p);
                    clean = true;
                } else {
                    constant += g * g;
                }
            }
            let mut v = box_only;
            if clean && a < b {
                v = v.min(poly.max_on(a, b).max(0.0) + constant);
            }
            v.sqrt() * (1.0 + 8.0 * f64::EPSILON) + f64::MIN_POSITIVE
        };
        let mut best = f64::INFINITY;
        self.descend(|n| box_box(&xlo, &xhi, &n.lo, &n.hi), value, &mut best);
        Some(best)
    }
}

/// For each box, whether it touches (closed boxes intersect) no other: a sort and sweep along
/// the first axis.
fn isolated<const D: usize>(lo: &[[f64; D]], hi: &[[f64; D]]) -> Vec<bool> {
    // The boxes each box may meet, from a hierarchy over them (a map's thousands of boxes in
    // long rows and columns would make a sweep along one axis quadratic), then the exact test.
    let index = crate::model::box_index::BoxIndex::from_corners(lo, hi);
    let mut near = Vec::new();
    (0..lo.len())
        .map(|i| {
            index.overlapping(lo[i], hi[i], &mut near);
            !near.iter().any(|&j| j != i && (0..D).all(|a| lo[j][a] <= hi[i][a] && lo[i][a] <= hi[j][a]))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |p(τ)| of p = (4τ(1 − τ), ½) on [0, 1] is largest inside, at τ = ½ (√1.25); of
    /// p = (1 − τ, τ) at both ends (1, the first one reported); of a cubic in space against a
    /// dense sampling.
    #[test]
    fn the_norm_maximum_is_at_an_end_or_inside() {
        let bump = Piece::<2> { coefficients: [[0.0, 0.5], [4.0, 0.0], [-4.0, 0.0]], duration: 1.0 };
        let (v, t) = bump.norm_maximum();
        assert!((v - 1.25f64.sqrt()).abs() < 1e-15 && (t - 0.5).abs() < 1e-7, "{v} at {t}");
        let line = Piece::<2, 2> { coefficients: [[1.0, 0.0], [-1.0, 1.0]], duration: 1.0 };
        assert_eq!(line.norm_maximum(), (1.0, 0.0));
        let cubic = Piece::<3, 4> {
            coefficients: [[0.3, -0.2, 0.1], [1.0, 0.5, -0.7], [-2.0, 0.4, 0.9], [0.8, -0.6, 0.2]],
            duration: 1.7,
        };
        let sampled = (0..=100_000)
            .map(|i| crate::model::kinematics::length(cubic.position(1.7 * i as f64 / 100_000.0)))
            .fold(0.0f64, f64::max);
        let (v, _) = cubic.norm_maximum();
        assert!(v >= sampled && v - sampled < 1e-8, "{v} vs sampled {sampled}");
    }
}
