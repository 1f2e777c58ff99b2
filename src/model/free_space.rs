//! The free space the global route search works in, in any dimension (`const D`): the margin the
//! boxes are grown by, the grown boxes, and the exact tests of a point or a segment against the
//! *union* of the grown boxes (seams included), which every route of either search
//! (`model::routes` in the plane, `model::lattice_routes` on a lattice) is checked with.
//!
//! A point is in the interior of a union of closed boxes when a small ball around it is covered.
//! Locally, a box that contains the point covers, per axis, both sides of it (the point is
//! strictly inside the box's slab), only the + side (it is on the box's min face) or only the −
//! side (on its max face); so it covers a product of half-axes, and the ball is covered exactly
//! when the boxes containing the point cover all 2^D orthants around it. A point on the shared
//! face of two touching boxes is therefore inside the union although it is inside neither box.
//!
//! A segment passes through the union's interior when one of its points does. Along the segment
//! that local picture changes only where a coordinate meets a face of a box it touches, so
//! between consecutive such parameters it is constant, and the interior being open, testing one
//! point (the middle) of each piece is exact. Faces are compared with a tolerance `eps` (1e-9 of
//! the scene's coordinate scale, `tolerance`): a point within `eps` of a face is on it.

use std::time::Instant;

/// A box as `[min, max]`.
pub type Extent<const D: usize> = [[f64; D]; 2];

/// The margin the boxes are grown by when `penalty.ensure_clearance` is not set: zero, the
/// clearance a collision-free path must keep. (Not tied to the boxes' sizes: a margin that
/// grows with the boxes closes gaps the vehicle can fly through.)
pub const DEFAULT_ROUTE_CLEARANCE: f64 = 0.0;

/// The margin the global route search grows the boxes by: what the path must keep clear,
/// `penalty.ensure_clearance` when set, else [`DEFAULT_ROUTE_CLEARANCE`]. (A vehicle's radius,
/// when the model has one, is to be added here.)
pub fn route_margin(ensure_clearance: Option<f64>) -> f64 {
    ensure_clearance.unwrap_or(DEFAULT_ROUTE_CLEARANCE).max(0.0)
}

/// Each box grown by `margin`, but never so far that it contains the start or the goal (by at
/// most their distance to it, and not at all when one is inside it), as refinement does.
pub fn grown<const D: usize>(boxes: &[Extent<D>], start: [f64; D], goal: [f64; D], margin: f64) -> Vec<Extent<D>> {
    boxes
        .iter()
        .map(|b| {
            let room = outside_distance(start, b).min(outside_distance(goal, b));
            let by = margin.min(room);
            [b[0].map(|x| x - by), b[1].map(|x| x + by)]
        })
        .collect()
}

/// The distance from `p` to box `b`, 0 inside it.
fn outside_distance<const D: usize>(p: [f64; D], b: &Extent<D>) -> f64 {
    (0..D).map(|i| (b[0][i] - p[i]).max(p[i] - b[1][i]).max(0.0).powi(2)).sum::<f64>().sqrt()
}

/// The geometric tolerance of a scene: 1e-9 of its coordinate scale (the largest magnitude of
/// any coordinate of the boxes, start and goal, at least 1).
pub fn tolerance<const D: usize>(boxes: &[Extent<D>], points: &[[f64; D]]) -> f64 {
    let scale = boxes.iter().flat_map(|b| b.iter()).chain(points).flatten().map(|x| x.abs()).fold(0.0, f64::max);
    1e-9 * (1.0 + scale)
}

/// Which sides of `x` along one axis the slab [lo, hi] covers: bit 0 the − side, bit 1 the +
/// side; 0 when `x` is outside the slab (farther than `eps`).
fn covers(x: f64, lo: f64, hi: f64, eps: f64) -> u8 {
    if x < lo - eps || x > hi + eps {
        return 0;
    }
    u8::from(x > lo + eps) | (u8::from(x < hi - eps) << 1)
}

/// Whether `p` is in the interior of the union of `boxes` (module note): the boxes that contain
/// it cover every orthant around it.
pub fn inside_union<'a, const D: usize>(p: [f64; D], boxes: impl IntoIterator<Item = &'a Extent<D>>, eps: f64) -> bool {
    let orthants = 1usize << D;
    let all: u64 = if orthants >= 64 { u64::MAX } else { (1u64 << orthants) - 1 };
    let mut covered = 0u64;
    for b in boxes {
        let mut sides = [0u8; D];
        let mut contains = true;
        for i in 0..D {
            sides[i] = covers(p[i], b[0][i], b[1][i], eps);
            contains &= sides[i] != 0;
        }
        if !contains {
            continue;
        }
        // Orthant o: bit i set for the + side of axis i.
        for o in 0..orthants.min(64) {
            if (0..D).all(|i| sides[i] & (1 << ((o >> i) & 1)) != 0) {
                covered |= 1 << o;
            }
        }
        if covered == all {
            return true;
        }
    }
    false
}

/// The parameter interval [lo, hi] ⊂ [0, 1] where a + t·(b − a) is in the box `[min − grow,
/// max + grow]` (strictly inside it when `open`); `None` when there is none (empty when open).
fn clip<const D: usize>(a: [f64; D], b: [f64; D], bx: &Extent<D>, grow: f64, open: bool) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for i in 0..D {
        let (min, max) = (bx[0][i] - grow, bx[1][i] + grow);
        let d = b[i] - a[i];
        if d == 0.0 {
            let inside = if open { a[i] > min && a[i] < max } else { a[i] >= min && a[i] <= max };
            if !inside {
                return None;
            }
        } else {
            let (t0, t1) = ((min - a[i]) / d, (max - a[i]) / d);
            lo = lo.max(t0.min(t1));
            hi = hi.min(t0.max(t1));
        }
    }
    let nonempty = if open { lo < hi } else { lo <= hi };
    nonempty.then_some((lo, hi))
}

/// Whether the segment a → b passes through the interior of the union of `boxes` (module
/// note): through one box's interior (shrunk by `eps`), or along a seam where touching boxes
/// together cover it. Touching a face, an edge or a corner from outside does not count.
pub fn segment_crosses_union<'a, const D: usize>(
    a: [f64; D],
    b: [f64; D],
    boxes: impl IntoIterator<Item = &'a Extent<D>>,
    eps: f64,
) -> bool {
    let mut touched: Vec<&Extent<D>> = Vec::new();
    for bx in boxes {
        let bx: &Extent<D> = bx;
        if clip(a, b, bx, eps, false).is_none() {
            continue;
        }
        if clip(a, b, bx, -eps, true).is_some() {
            return true;
        }
        touched.push(bx);
    }
    if touched.len() < 2 {
        return false;
    }
    // The parameters where the local picture can change: where a coordinate meets a face of a
    // touched box (within eps on either side).
    let mut cuts = vec![0.0, 1.0];
    for bx in &touched {
        for i in 0..D {
            let d = b[i] - a[i];
            if d == 0.0 {
                continue;
            }
            for face in [bx[0][i], bx[1][i]] {
                for at in [face - eps, face + eps] {
                    let t = (at - a[i]) / d;
                    if t > 0.0 && t < 1.0 {
                        cuts.push(t);
                    }
                }
            }
        }
    }
    cuts.sort_by(f64::total_cmp);
    cuts.windows(2).filter(|w| w[1] > w[0]).any(|w| {
        // The middle of a piece, the piece being where nothing changes.
        let t = 0.5 * (w[0] + w[1]);
        let p = std::array::from_fn(|i| a[i] + t * (b[i] - a[i]));
        inside_union(p, touched.iter().copied(), eps)
    })
}

/// What a route search found: the routes, shortest first, and whether the deadline cut the
/// search short (then `routes` are those found by then, possibly none).
#[derive(Debug, Clone, PartialEq)]
pub struct Found<R> {
    pub routes: Vec<R>,
    pub cut_short: bool,
    /// The search stopped at its own limit of work (the planar class search's
    /// `routes::MAX_SEARCH_STATES`) with fewer routes than asked: those found are the shortest
    /// ones, at least one when start and goal are connected.
    pub capped: bool,
}

/// When the route search must stop: the run's deadline (`--max-seconds`), checked every
/// `every`-th call of [`Budget::spent`] (reading the clock is not free).
#[derive(Debug, Clone)]
pub struct Budget {
    deadline: Option<Instant>,
    calls: u32,
    spent: bool,
}

impl Budget {
    /// Clock reads: one in this many calls of `spent`.
    const EVERY: u32 = 64;

    pub fn new(deadline: Option<Instant>) -> Budget {
        Budget { deadline, calls: 0, spent: false }
    }

    /// Whether the deadline has passed (once true, it stays true).
    pub fn spent(&mut self) -> bool {
        if !self.spent && self.deadline.is_some() {
            self.calls = self.calls.wrapping_add(1);
            if self.calls % Self::EVERY == 1 {
                self.spent = self.deadline.is_some_and(|d| Instant::now() >= d);
            }
        }
        self.spent
    }

    /// Whether the deadline ended a search (`spent` has said so).
    pub fn was_spent(&self) -> bool {
        self.spent
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dense sampling oracle: some sample of the open segment has every one of its 2^D diagonal
    /// neighbours at distance `d` inside a closed box.
    fn sampled<const D: usize>(a: [f64; D], b: [f64; D], boxes: &[Extent<D>]) -> bool {
        let d = 1e-7;
        (1..4000).any(|j| {
            let t = j as f64 / 4000.0;
            let p: [f64; D] = std::array::from_fn(|i| a[i] + t * (b[i] - a[i]));
            (0..1usize << D).all(|o| {
                let q: [f64; D] = std::array::from_fn(|i| p[i] + if (o >> i) & 1 == 1 { d } else { -d });
                boxes.iter().any(|bx| (0..D).all(|i| q[i] >= bx[0][i] && q[i] <= bx[1][i]))
            })
        })
    }

    #[test]
    fn segments_against_a_union_with_a_seam_agree_with_sampling() {
        // Two boxes touching along x = 1, and a third apart.
        let boxes: [Extent<2>; 3] = [[[0.0, 0.0], [1.0, 1.0]], [[1.0, 0.0], [2.0, 1.0]], [[3.0, 0.0], [4.0, 1.0]]];
        let cases: [([f64; 2], [f64; 2], bool); 8] = [
            ([1.0, -1.0], [1.0, 2.0], true),  // along the seam
            ([0.5, -1.0], [0.5, 2.0], true),  // through one box
            ([-1.0, 1.0], [5.0, 1.0], false), // along the top faces
            ([-1.0, 0.0], [5.0, 0.0], false), // along the bottom faces
            ([2.0, -1.0], [2.0, 2.0], false), // along the outer face
            ([2.5, -1.0], [2.5, 2.0], false), // between
            ([0.0, 2.0], [2.0, 0.0], true),   // diagonally into the seam's top
            ([1.0, 1.0], [1.0, 3.0], false),  // from the seam's top end away
        ];
        for (a, b, want) in cases {
            assert_eq!(segment_crosses_union(a, b, &boxes, 1e-12), want, "{a:?} → {b:?}");
            assert_eq!(sampled(a, b, &boxes), want, "sampling {a:?} → {b:?}");
        }
    }

    #[test]
    fn in_3d_a_segment_along_the_edge_where_four_cubes_meet_is_inside_and_along_two_is_not() {
        let cube = |x: f64, y: f64| -> Extent<3> { [[x, y, 0.0], [x + 1.0, y + 1.0, 1.0]] };
        let four = [cube(0.0, 0.0), cube(1.0, 0.0), cube(0.0, 1.0), cube(1.0, 1.0)];
        let (a, b) = ([1.0, 1.0, -1.0], [1.0, 1.0, 2.0]);
        assert!(segment_crosses_union(a, b, &four, 1e-12));
        assert!(sampled(a, b, &four));
        assert!(!segment_crosses_union(a, b, &four[..2], 1e-12));
        assert!(!sampled(a, b, &four[..2]));
        assert!(inside_union([1.0, 1.0, 0.5], &four, 1e-12));
        assert!(!inside_union([1.0, 1.0, 0.5], &four[..3], 1e-12));
    }

    #[test]
    fn random_segments_agree_with_sampling() {
        // A deterministic generator; boxes on a 0.5 m grid so that many touch.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % 9) as f64 * 0.5
        };
        for _ in 0..300 {
            let boxes: Vec<Extent<2>> = (0..4)
                .map(|_| {
                    let (x, y) = (next(), next());
                    [[x, y], [x + 0.5 + 0.5 * (next() / 2.0).floor(), y + 0.5 + 0.5 * (next() / 2.0).floor()]]
                })
                .collect();
            let (a, b) = ([next() - 0.3, next() + 0.2], [next() + 0.1, next() - 0.4]);
            let (aligned_a, aligned_b) = ([next(), -1.0], [next(), 6.0]);
            for (a, b) in [(a, b), (aligned_a, aligned_b), ([-1.0, next()], [6.0, next()])] {
                assert_eq!(
                    segment_crosses_union(a, b, &boxes, 1e-12),
                    sampled(a, b, &boxes),
                    "{a:?} → {b:?} {boxes:?}"
                );
            }
        }
    }

    #[test]
    fn the_margin_is_what_must_be_kept_clear_and_never_swallows_start_or_goal() {
        assert_eq!(route_margin(None), DEFAULT_ROUTE_CLEARANCE);
        assert_eq!(route_margin(Some(0.3)), 0.3);
        let g = grown(&[[[1.0, -1.0], [2.0, 1.0]]], [0.8, 0.0], [5.0, 0.0], 0.5);
        assert!((g[0][0][0] - 0.8).abs() < 1e-12 && (g[0][1][0] - 2.2).abs() < 1e-12, "{g:?}");
    }
}
