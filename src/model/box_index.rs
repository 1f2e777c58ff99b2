//! A bounding-volume hierarchy over axis-aligned boxes in `D` dimensions: which boxes lie
//! within a reach of a point on every axis, or within a distance of a region, in time that grows
//! with the boxes found, not with the boxes indexed.
//!
//! The penalty uses it with the reach beyond which a box's penalty is exactly zero in floating
//! point ([`penalty_reach`]): there the softplus factor of the axis the point is outside on is
//! ln(1 + e^{αz})/α with e^{αz} below the smallest subnormal, so 0.0, its slope and curvature
//! 0.0, and the box's value, gradient and Hessian are all ±0.0: leaving such a box out of a sum
//! changes no bit of it. [`BoxIndex::near`] returns the others in ascending index order, so
//! the sum over them is the sum over every box, bit for bit.

use std::any::Any;
use std::sync::{Arc, Mutex};

use crate::model::aabb::Aabb;

/// Boxes per leaf.
const LEAF: usize = 4;

/// α·z below which e^{αz} (as `f64::exp` computes it) is exactly 0: e^{−745.14} is below half the
/// smallest subnormal 2^−1074 ≈ e^{−744.44}; 750 leaves room for the rounding of α·z.
pub const ZERO_EXPONENT: f64 = 750.0;

/// The distance beyond which (on one axis) a box's penalty σ(p − min)·σ(max − p)·… with
/// sharpness `alpha` is exactly 0.0 with its derivatives: `ZERO_EXPONENT / alpha` (75 m at α = 10).
pub fn penalty_reach(alpha: f64) -> f64 {
    ZERO_EXPONENT / alpha
}

/// Indexes [`BoxIndex::shared`] keeps, most recent first (a plan's union and its penalty's
/// boxes; a refinement round's grown boxes replace the previous round's).
const SHARED: usize = 2;

/// The kept indexes (of either dimension).
static KEPT: Mutex<Vec<Arc<dyn Any + Send + Sync>>> = Mutex::new(Vec::new());

#[derive(Debug, Clone)]
struct Node<const D: usize> {
    lo: [f64; D],
    hi: [f64; D],
    /// A leaf: `order[start..end]`; an inner node: children `start` and `end` (node indices).
    start: u32,
    end: u32,
    leaf: bool,
}

/// The hierarchy over a list of boxes; queries return indices into that list.
#[derive(Debug, Clone)]
pub struct BoxIndex<const D: usize> {
    nodes: Vec<Node<D>>,
    order: Vec<u32>,
    boxes: Vec<([f64; D], [f64; D])>,
}

impl<const D: usize> BoxIndex<D> {
    /// Builds the hierarchy: median splits along the longest axis of the boxes' centres.
    pub fn new(boxes: &[Aabb<D>]) -> BoxIndex<D> {
        Self::of(boxes.iter().map(|b| (b.min, b.max)).collect())
    }

    /// [`BoxIndex::new`] of the boxes `lo[i]` to `hi[i]`.
    pub fn from_corners(lo: &[[f64; D]], hi: &[[f64; D]]) -> BoxIndex<D> {
        Self::of(lo.iter().copied().zip(hi.iter().copied()).collect())
    }

    /// [`BoxIndex::from_corners`], shared: the index of exactly these boxes (bit for bit) built
    /// once per process while it is among the last [`SHARED`] asked for. One solve asks for the
    /// same boxes several times (the transcription's penalty, the solved trajectory's cost terms,
    /// the union's clearances), and a map's 10⁴–10⁶ boxes cost more to index than the solve.
    pub fn shared(lo: &[[f64; D]], hi: &[[f64; D]]) -> Arc<BoxIndex<D>> {
        let same = |index: &BoxIndex<D>| {
            index.boxes.len() == lo.len()
                && index.boxes.iter().zip(lo.iter().zip(hi)).all(|((a, b), (l, h))| {
                    (0..D).all(|d| a[d].to_bits() == l[d].to_bits() && b[d].to_bits() == h[d].to_bits())
                })
        };
        let mut kept = KEPT.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(at) = kept.iter().position(|k| k.downcast_ref::<BoxIndex<D>>().is_some_and(same)) {
            let hit = kept.remove(at);
            kept.insert(0, hit.clone());
            return hit.downcast::<BoxIndex<D>>().expect("checked above");
        }
        let built = Arc::new(Self::from_corners(lo, hi));
        kept.insert(0, built.clone());
        kept.truncate(SHARED);
        built
    }

    fn of(boxes: Vec<([f64; D], [f64; D])>) -> BoxIndex<D> {
        let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
        let mut index = BoxIndex { nodes: Vec::with_capacity(2 * boxes.len() / LEAF + 1), order: Vec::new(), boxes };
        if !index.boxes.is_empty() {
            let n = order.len();
            index.build(&mut order, 0, n);
        }
        index.order = order;
        index
    }

    /// Boxes indexed.
    pub fn len(&self) -> usize {
        self.boxes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty()
    }

    fn bounds(&self, members: &[u32]) -> ([f64; D], [f64; D]) {
        let mut lo = [f64::INFINITY; D];
        let mut hi = [f64::NEG_INFINITY; D];
        for &i in members {
            let (a, b) = &self.boxes[i as usize];
            for d in 0..D {
                lo[d] = lo[d].min(a[d]);
                hi[d] = hi[d].max(b[d]);
            }
        }
        (lo, hi)
    }

    /// Builds the node of `order[start..end]` and returns its index.
    /// A leaf's bounds are its boxes'; an inner node's the union of its children's (the same
    /// minima and maxima, met once per level instead of once per box and level).
    fn build(&mut self, order: &mut [u32], start: usize, end: usize) -> u32 {
        let at = self.nodes.len() as u32;
        if end - start <= LEAF {
            let (lo, hi) = self.bounds(&order[start..end]);
            self.nodes.push(Node { lo, hi, start: start as u32, end: end as u32, leaf: true });
            return at;
        }
        let nan = [f64::NAN; D];
        self.nodes.push(Node { lo: nan, hi: nan, start: start as u32, end: end as u32, leaf: true });
        let centre = |i: u32, d: usize| {
            let (a, b) = &self.boxes[i as usize];
            a[d] + b[d]
        };
        let mut c_lo = [f64::INFINITY; D];
        let mut c_hi = [f64::NEG_INFINITY; D];
        for &i in &order[start..end] {
            for d in 0..D {
                c_lo[d] = c_lo[d].min(centre(i, d));
                c_hi[d] = c_hi[d].max(centre(i, d));
            }
        }
        let axis = (0..D).max_by(|&a, &b| (c_hi[a] - c_lo[a]).total_cmp(&(c_hi[b] - c_lo[b]))).unwrap_or(0);
        let mid = start + (end - start) / 2;
        order[start..end]
            .select_nth_unstable_by(mid - start, |&a, &b| centre(a, axis).total_cmp(&centre(b, axis)).then(a.cmp(&b)));
        let left = self.build(order, start, mid);
        let right = self.build(order, mid, end);
        let (l, r) = (&self.nodes[left as usize], &self.nodes[right as usize]);
        let lo = std::array::from_fn(|d| l.lo[d].min(r.lo[d]));
        let hi = std::array::from_fn(|d| l.hi[d].max(r.hi[d]));
        let node = &mut self.nodes[at as usize];
        node.lo = lo;
        node.hi = hi;
        node.leaf = false;
        node.start = left;
        node.end = right;
        at
    }

    /// Into `out` (cleared first), in ascending order: every box `b` such that `p` lies within
    /// `reach` of it on every axis, `b.min − reach ≤ p ≤ b.max + reach` (a non-finite `p` meets
    /// every box). Every other box is more than `reach` from `p` along some axis.
    pub fn near(&self, p: [f64; D], reach: f64, out: &mut Vec<usize>) {
        if !p.iter().all(|x| x.is_finite()) {
            // Every box's penalty at such a point is NaN (or ∞), whatever its distance on the
            // other axes: the sum must see them all.
            out.clear();
            out.extend(0..self.boxes.len());
            return;
        }
        let lo: [f64; D] = std::array::from_fn(|d| p[d] - reach);
        let hi: [f64; D] = std::array::from_fn(|d| p[d] + reach);
        self.overlapping(lo, hi, out);
    }

    /// Visits, in no set order, every box whose region grown by `grow` on every side the segment
    /// `a → b` meets (closed; a slab test, so only the nodes the segment passes near are opened),
    /// until `visit` returns true; returns whether it did. A NaN meets everything.
    pub fn segment_any(&self, a: [f64; D], b: [f64; D], grow: f64, mut visit: impl FnMut(usize) -> bool) -> bool {
        let meets = |lo: &[f64; D], hi: &[f64; D]| {
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            for d in 0..D {
                let (min, max) = (lo[d] - grow, hi[d] + grow);
                let dir = b[d] - a[d];
                if dir == 0.0 {
                    if a[d] < min || a[d] > max {
                        return false;
                    }
                } else {
                    let (u, v) = ((min - a[d]) / dir, (max - a[d]) / dir);
                    t0 = t0.max(u.min(v));
                    t1 = t1.min(u.max(v));
                }
            }
            t0.partial_cmp(&t1) != Some(std::cmp::Ordering::Greater)
        };
        if self.nodes.is_empty() {
            return false;
        }
        let mut stack = vec![0u32];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if !meets(&node.lo, &node.hi) {
                continue;
            }
            if node.leaf {
                for &i in &self.order[node.start as usize..node.end as usize] {
                    let (lo, hi) = &self.boxes[i as usize];
                    if meets(lo, hi) && visit(i as usize) {
                        return true;
                    }
                }
            } else {
                stack.push(node.end);
                stack.push(node.start);
            }
        }
        false
    }

    /// The box nearest to `p` by `distance(p, i)` (the smallest value, the smallest index on
    /// ties) and that value, where `distance` is never below the Euclidean distance from `p` to
    /// box `i` (0 inside): a signed distance qualifies. None without boxes. Subtrees are skipped
    /// only when their region is provably farther than the best so far, so the answer is the
    /// linear scan's.
    pub fn nearest(&self, p: [f64; D], distance: impl Fn(usize) -> f64) -> Option<(f64, usize)> {
        if self.nodes.is_empty() {
            return None;
        }
        let region = |n: &Node<D>| {
            let g: [f64; D] = std::array::from_fn(|d| (n.lo[d] - p[d]).max(p[d] - n.hi[d]).max(0.0));
            g.iter().map(|x| x * x).sum::<f64>().sqrt()
        };
        let mut best: Option<(f64, usize)> = None;
        // A region is skipped when it is farther than the best by more than the rounding of the
        // two ways of computing a distance (this one and the caller's).
        let beaten =
            |bound: f64, best: &Option<(f64, usize)>| best.is_some_and(|(b, _)| bound * (1.0 - 1e-9) > b.max(0.0));
        let mut stack = vec![(0u32, region(&self.nodes[0]))];
        while let Some((n, bound)) = stack.pop() {
            if beaten(bound, &best) {
                continue;
            }
            let node = &self.nodes[n as usize];
            if node.leaf {
                for &i in &self.order[node.start as usize..node.end as usize] {
                    let d = distance(i as usize);
                    let better = match best {
                        None => !d.is_nan(),
                        Some((b, j)) => d < b || (d == b && (i as usize) < j),
                    };
                    if better {
                        best = Some((d, i as usize));
                    }
                }
            } else {
                let (l, r) = (node.start, node.end);
                let (bl, br) = (region(&self.nodes[l as usize]), region(&self.nodes[r as usize]));
                // Nearer child last, so it is taken first.
                if bl <= br {
                    stack.push((r, br));
                    stack.push((l, bl));
                } else {
                    stack.push((l, bl));
                    stack.push((r, br));
                }
            }
        }
        best
    }

    /// Into `out` (cleared first), in ascending order: every box that meets the closed region
    /// `lo..hi` (not provably apart from it: a NaN bound meets everything).
    pub fn overlapping(&self, lo: [f64; D], hi: [f64; D], out: &mut Vec<usize>) {
        out.clear();
        if self.nodes.is_empty() {
            return;
        }
        // Apart only when provably so: a comparison with NaN is false, so NaN meets everything.
        let apart = |a: &[f64; D], b: &[f64; D]| (0..D).any(|d| hi[d] < a[d] || lo[d] > b[d]);
        let mut stack = vec![0u32];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if apart(&node.lo, &node.hi) {
                continue;
            }
            if node.leaf {
                for &i in &self.order[node.start as usize..node.end as usize] {
                    let (a, b) = &self.boxes[i as usize];
                    if !apart(a, b) {
                        out.push(i as usize);
                    }
                }
            } else {
                stack.push(node.end);
                stack.push(node.start);
            }
        }
        out.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_any_visits_every_box_a_segment_passes_within_the_growth_and_stops_when_told() {
        let boxes: Vec<Aabb<2>> = (0..300)
            .map(|i| {
                let (x, y) = ((i % 20) as f64 * 1.3 + (i % 7) as f64 * 0.05, (i / 20) as f64 * 1.1);
                Aabb { min: [x, y], max: [x + 0.4, y + 0.3 + (i % 3) as f64 * 0.1] }
            })
            .collect();
        let index = BoxIndex::new(&boxes);
        for (a, b, grow) in
            [([0.0, 0.0], [25.0, 16.0], 0.0), ([3.0, -1.0], [3.0, 20.0], 0.05), ([-1.0, 5.2], [30.0, 5.2], 0.2)]
        {
            let mut seen = Vec::new();
            assert!(!index.segment_any(a, b, grow, |i| {
                seen.push(i);
                false
            }));
            // The oracle: 20 001 points along the segment, each tested against every grown box.
            for (i, r) in boxes.iter().enumerate() {
                let hit = (0..=20_000).any(|s| {
                    let t = s as f64 / 20_000.0;
                    (0..2).all(|d| {
                        let x = a[d] + t * (b[d] - a[d]);
                        r.min[d] - grow <= x && x <= r.max[d] + grow
                    })
                });
                assert!(!hit || seen.contains(&i), "box {i} missed by {a:?} -> {b:?}");
            }
            if let Some(&first) = seen.first() {
                let mut calls = 0;
                assert!(index.segment_any(a, b, grow, |i| {
                    calls += 1;
                    i == first
                }));
                assert_eq!(calls, 1);
            }
        }
    }

    #[test]
    fn near_finds_exactly_the_boxes_within_reach_in_ascending_order() {
        let boxes: Vec<Aabb<2>> = (0..200)
            .map(|i| {
                let (x, y) = ((i % 20) as f64 * 1.5, (i / 20) as f64 * 2.0 - (i % 7) as f64 * 0.1);
                Aabb { min: [x, y], max: [x + 0.5 + (i % 3) as f64 * 0.2, y + 0.7] }
            })
            .collect();
        let index = BoxIndex::new(&boxes);
        let mut out = Vec::new();
        for (p, reach) in [([3.1, 4.2], 0.0), ([10.0, -3.0], 2.5), ([50.0, 50.0], 1.0), ([15.0, 9.0], 100.0)] {
            index.near(p, reach, &mut out);
            let brute: Vec<usize> = (0..boxes.len())
                .filter(|&i| (0..2).all(|d| boxes[i].min[d] - reach <= p[d] && p[d] <= boxes[i].max[d] + reach))
                .collect();
            assert_eq!(out, brute, "{p:?} {reach}");
        }
        index.near([f64::NAN, 0.0], 1.0, &mut out);
        assert_eq!(out.len(), boxes.len());
    }
}
