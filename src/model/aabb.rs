//! The axis-aligned box in `D` dimensions (a rectangle in the plane, a cuboid in space), the
//! constant-acceleration path piece, and what is measured between them one box at a time: the
//! signed distance of a point, the nearest boundary point and the exact minimum along a piece.
//! (The union of several boxes is `clearance`'s and `union`'s business.)

use crate::model::kinematics::{Control, Point, Vector, position_after};

/// An axis-aligned box, `min < max` on every axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb<const D: usize = 2> {
    pub min: [f64; D],
    pub max: [f64; D],
}

impl<const D: usize> Aabb<D> {
    /// The centre, (min + max)/2 per axis.
    pub fn centre(&self) -> Point<D> {
        std::array::from_fn(|i| 0.5 * (self.min[i] + self.max[i]))
    }

    /// The box grown by `by` on every side (shrunk for a negative `by`).
    pub fn grown(&self, by: f64) -> Aabb<D> {
        Aabb { min: self.min.map(|c| c - by), max: self.max.map(|c| c + by) }
    }

    /// Half the extent per axis, (max − min)/2.
    pub(crate) fn half_extent(&self) -> Vector<D> {
        std::array::from_fn(|i| 0.5 * (self.max[i] - self.min[i]))
    }
}

/// Constant-acceleration path piece: `p(tau) = p0 + v0*tau + accel*tau^2/2` for
/// `tau in [0, duration]`. A non-positive or NaN duration is treated as 0 (a single point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment<const D: usize = 2> {
    pub p0: Point<D>,
    pub v0: Vector<D>,
    pub accel: Control<D>,
    pub duration: f64,
}

impl<const D: usize> Segment<D> {
    /// Position at local time `tau` (not clamped to `[0, duration]`).
    pub fn position(&self, tau: f64) -> Point<D> {
        position_after(self.p0, self.v0, self.accel, tau)
    }
}

impl<const D: usize> Aabb<D> {
    /// Signed distance from `p` to this box: the Euclidean distance outside, minus the depth
    /// (the distance to the nearest face) inside, 0 on the boundary.
    pub fn signed_distance(&self, p: [f64; D]) -> f64 {
        let mut outside = 0.0;
        let mut depth = f64::INFINITY;
        for ((&lo, &hi), &x) in self.min.iter().zip(&self.max).zip(&p) {
            let below = lo - x;
            let above = x - hi;
            let gap = below.max(above);
            if gap > 0.0 {
                outside += gap * gap;
            }
            depth = depth.min(-gap);
        }
        if outside > 0.0 { outside.sqrt() } else { -depth.max(0.0) }
    }

    /// The point of this box's boundary nearest to `p`: `p` clamped into the box from outside,
    /// `p` moved onto the nearest face (the first axis on ties) from inside; its distance from
    /// `p` is |[`Self::signed_distance`]|.
    pub fn nearest_boundary_point(&self, p: [f64; D]) -> [f64; D] {
        let mut q: [f64; D] = std::array::from_fn(|i| p[i].clamp(self.min[i], self.max[i]));
        if q != p {
            return q;
        }
        let mut nearest = (f64::INFINITY, 0, 0.0);
        for (i, (&x, (&lo, &hi))) in p.iter().zip(self.min.iter().zip(&self.max)).enumerate() {
            for face in [lo, hi] {
                let d = (x - face).abs();
                if d < nearest.0 {
                    nearest = (d, i, face);
                }
            }
        }
        if let Some(c) = q.get_mut(nearest.1) {
            *c = nearest.2;
        }
        q
    }
}

/// The real roots of a·τ² + b·τ + c strictly inside (lo, hi), appended to `out` (a linear or
/// constant polynomial when a = 0; the numerically stable pair q/a, c/q otherwise).
fn push_quadratic_roots(a: f64, b: f64, c: f64, lo: f64, hi: f64, out: &mut Vec<f64>) {
    let mut push = |r: f64| {
        if r > lo && r < hi {
            out.push(r);
        }
    };
    if a == 0.0 {
        if b != 0.0 {
            push(-c / b);
        }
        return;
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return;
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q != 0.0 {
        push(q / a);
        push(c / q);
    } else {
        push(0.0);
    }
}

/// The roots of the cubic c3·τ³ + c2·τ² + c1·τ + c0 in (lo, hi): the interval is split at the
/// roots of its derivative into monotone pieces, and a piece whose ends differ in sign is bisected
/// to the last bit.
fn push_cubic_roots(c: [f64; 4], lo: f64, hi: f64, out: &mut Vec<f64>) {
    let f = |t: f64| ((c[3] * t + c[2]) * t + c[1]) * t + c[0];
    let mut cuts = vec![lo];
    push_quadratic_roots(3.0 * c[3], 2.0 * c[2], c[1], lo, hi, &mut cuts);
    cuts.push(hi);
    cuts.sort_by(f64::total_cmp);
    for w in cuts.windows(2) {
        let (mut a, mut b) = (w[0], w[1]);
        let (fa, fb) = (f(a), f(b));
        if fa == 0.0 {
            out.push(a);
            continue;
        }
        if fa.signum() == fb.signum() {
            continue;
        }
        let rising = fb > fa;
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            if (f(m) > 0.0) == rising { b = m } else { a = m }
        }
        out.push(0.5 * (a + b));
    }
}

impl<const D: usize> Aabb<D> {
    /// The smallest signed distance to this box along q(τ) = p + v·τ + ½·a·τ², τ ∈ [0, T], with
    /// the τ where it is reached: exact up to rounding. The τ where an axis enters or leaves the
    /// box's slab (roots of quadratics) split [0, T] into pieces on which each axis is below,
    /// within or above its slab throughout. Outside, the squared distance is the sum over the
    /// axes outside of (q_i − bound_i)², a quartic whose minima are roots of its cubic
    /// derivative; inside, the depth is the smallest of six quadratics, whose maximum is at an
    /// end, a vertex of one of them or a crossing of two. The distance is evaluated exactly
    /// ([`Aabb::signed_distance`]) at every such candidate and the smallest kept.
    pub fn min_along(&self, p: [f64; D], v: [f64; D], a: [f64; D], duration: f64) -> (f64, f64) {
        let at = |t: f64| -> [f64; D] { std::array::from_fn(|i| p[i] + t * (v[i] + 0.5 * a[i] * t)) };
        let mut cuts = vec![0.0, duration];
        for i in 0..D {
            for bound in [self.min[i], self.max[i]] {
                push_quadratic_roots(0.5 * a[i], v[i], p[i] - bound, 0.0, duration, &mut cuts);
            }
        }
        cuts.sort_by(f64::total_cmp);
        let mut candidates = cuts.clone();
        for w in cuts.windows(2) {
            let (lo, hi) = (w[0], w[1]);
            if hi <= lo {
                continue;
            }
            let q = at(0.5 * (lo + hi));
            let outside: Vec<(usize, f64)> = (0..D)
                .filter_map(|i| {
                    if q[i] < self.min[i] {
                        Some((i, self.min[i]))
                    } else if q[i] > self.max[i] {
                        Some((i, self.max[i]))
                    } else {
                        None
                    }
                })
                .collect();
            if !outside.is_empty() {
                // g(τ) = Σ (α + βτ + γτ²)², g'(τ) = Σ 2(α + βτ + γτ²)(β + 2γτ).
                let mut c = [0.0; 4];
                for &(i, bound) in &outside {
                    let (al, be, ga) = (p[i] - bound, v[i], 0.5 * a[i]);
                    c[3] += 4.0 * ga * ga;
                    c[2] += 6.0 * be * ga;
                    c[1] += 2.0 * (be * be + 2.0 * al * ga);
                    c[0] += 2.0 * al * be;
                }
                push_cubic_roots(c, lo, hi, &mut candidates);
            } else {
                // Depth quadratics h(τ) = s·(q_i(τ) − bound) with s = +1 for min, −1 for max.
                let h: Vec<[f64; 3]> = (0..D)
                    .flat_map(|i| [[p[i] - self.min[i], v[i], 0.5 * a[i]], [self.max[i] - p[i], -v[i], -0.5 * a[i]]])
                    .collect();
                for (j, hj) in h.iter().enumerate() {
                    if hj[2] != 0.0 {
                        let vertex = -hj[1] / (2.0 * hj[2]);
                        if vertex > lo && vertex < hi {
                            candidates.push(vertex);
                        }
                    }
                    for hk in &h[j + 1..] {
                        push_quadratic_roots(hj[2] - hk[2], hj[1] - hk[1], hj[0] - hk[0], lo, hi, &mut candidates);
                    }
                }
            }
        }
        candidates
            .into_iter()
            .map(|t| (self.signed_distance(at(t)), t))
            .fold((f64::INFINITY, 0.0), |best, c| if c.0 < best.0 { c } else { best })
    }
}
