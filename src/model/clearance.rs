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
//! Outside the union of the obstacles the signed distance is the distance to the nearest
//! rectangle, so the per-rectangle minimum above is exact there; inside, the depth below the
//! union's boundary is [`crate::model::union`]'s, the one definition for every dimension
//! ([`Obstacles`] is its planar instance), which uses [`segment_clearance`] as its one-box minimum.
//!
//! Accuracy: distances are exact up to rounding of the inputs, i.e. an absolute error of a few
//! `f64::EPSILON * max|coordinate|` (about 1e-10 m at 1e6 m). Inputs must be finite;
//! non-finite inputs never panic but give an unspecified (possibly NaN) result.
//!
//! The method is planar (four edge lines, four corners): [`Point`] names a position of the
//! plane, but the algorithm itself is written for `DIM` = 2.

use crate::model::aabb::Aabb;
pub use crate::model::aabb::Segment;
use crate::model::kinematics::Point;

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

/// The obstacles prepared for clearance to their union: the one definition in any dimension,
/// [`crate::model::union::Union`], in the plane.
pub type Obstacles = crate::model::union::Union<2>;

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
    #[ignore = "slow in a debug build: .ci/run runs it in its release stage (cargo test --release -- --ignored)"]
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

    /// Per obstacle, the union clearance's minimum over one segment (its certified bound) and
    /// where its attained value is, through the generic union with this file's one-box minimum.
    fn segment_clearances(u: &Obstacles, s: &Segment) -> Vec<(SegmentClearance, f64)> {
        let piece = crate::model::union::Piece::constant_acceleration(s.p0, s.v0, s.accel, s.duration);
        u.path_clearances(&[piece], |_, i| {
            let (min, max) = u.bounds(i);
            let c = segment_clearance(s, &Rect { min, max });
            (c.distance, c.tau)
        })
        .into_iter()
        .map(|c| (SegmentClearance { distance: c.distance, tau: c.tau }, c.attained))
        .collect()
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
                assert_eq!(u.is_isolated(i), alone, "case {case}: box {i}");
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
    #[ignore = "slow in a debug build: .ci/run runs it in its release stage (cargo test --release -- --ignored)"]
    fn union_path_clearance_matches_sampled_oracle() {
        let mut rng = Rng(0x0B57_AC1E_5EED_0002);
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
            let out = segment_clearances(&u, &s);
            let lip = s.v0[0].hypot(s.v0[1]) + s.accel[0].hypot(s.accel[1]) * s.duration;
            // The union: sd_U along the path is continuous (lip-Lipschitz in tau).
            let f = |t: f64| oracle_sd(&rs, s.position(t));
            let (sampled, refined) = sampled_min(&f, s.duration, lip, 400);
            let exact = out.iter().map(|c| c.0.distance).fold(f64::INFINITY, f64::min);
            assert!(exact <= refined + 1e-8, "case {case}: exact {exact} above the oracle {refined}; {s:?} {rs:?}");
            assert!(exact >= sampled - lip * s.duration / 800.0 - 1e-8, "case {case}: {exact} vs {sampled}");
            assert!(
                (exact - refined).abs() < 1e-6,
                "case {case}: exact {exact} vs refined oracle {refined}; {s:?} {rs:?}"
            );
            worst = worst.max((exact - refined).abs());
            deep += usize::from(exact < -0.05);
            for (i, (c, attained)) in out.iter().enumerate() {
                // Each per-obstacle value is attained where reported (to the union's tolerance),
                // and no sample beats it.
                assert!(c.tau >= 0.0 && c.tau <= s.duration);
                let there = u.obstacle_distance(s.position(c.tau), i);
                assert!((attained - there).abs() <= 1e-12, "case {case} obstacle {i}: {attained} vs {there}");
                assert!(c.distance <= *attained && attained - c.distance <= 1e-9, "case {case} obstacle {i}: {c:?}");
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
            let out: Vec<SegmentClearance> = segment_clearances(&u, s).into_iter().map(|c| c.0).collect();
            let best = out.iter().min_by(|a, b| a.distance.total_cmp(&b.distance)).unwrap();
            assert!((best.distance - want).abs() < 1e-9, "case {n}: {out:?}, want {want}");
            let p = s.position(best.tau);
            assert!((u.signed_distance(p) - want).abs() < 1e-9, "case {n}: at {p:?}");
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
        for _ in 0..500 {
            let (s, _) = random_case(&mut rng, 0);
            let out = segment_clearances(&u, &s);
            for (i, r) in rs.iter().enumerate() {
                assert_eq!(out[i].0, segment_clearance(&s, r));
                assert!(u.is_isolated(i));
                let p = s.p0;
                assert_eq!(u.obstacle_distance(p, i), signed_distance(p, r));
            }
        }
    }
}
