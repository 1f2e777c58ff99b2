//! Exact continuous-time clearance (minimum signed distance) between one constant-acceleration
//! trajectory segment and one axis-aligned rectangular obstacle.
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
//! Accuracy: distances are exact up to rounding of the inputs, i.e. an absolute error of a few
//! `f64::EPSILON * max|coordinate|` (about 1e-10 m at 1e6 m). Inputs must be finite;
//! non-finite inputs never panic but give an unspecified (possibly NaN) result.

/// Axis-aligned rectangle `[min[0], max[0]] x [min[1], max[1]]`; requires `min < max` per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

/// Constant-acceleration path piece: `p(tau) = p0 + v0*tau + accel*tau^2/2` for
/// `tau in [0, duration]`. A non-positive or NaN duration is treated as 0 (a single point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub p0: [f64; 2],
    pub v0: [f64; 2],
    pub accel: [f64; 2],
    pub duration: f64,
}

impl Segment {
    /// Position at local time `tau` (not clamped to `[0, duration]`).
    pub fn position(&self, tau: f64) -> [f64; 2] {
        [
            self.p0[0] + tau * (self.v0[0] + 0.5 * self.accel[0] * tau),
            self.p0[1] + tau * (self.v0[1] + 0.5 * self.accel[1] * tau),
        ]
    }
}

/// Signed distance of a point to a rectangle (negative inside = minus penetration depth).
///
/// Outside or on the boundary: Euclidean distance to the rectangle (`>= 0`, exactly `0.0` on
/// the boundary). Strictly inside: `-min(x - xmin, xmax - x, y - ymin, ymax - y)`.
pub fn signed_distance(p: [f64; 2], r: &Rect) -> f64 {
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
        Times {
            t: [0.0; N],
            n: 0,
            hi,
        }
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

/// The unique root of a cubic in `[lo, hi]`, given `f(lo)` and `f(hi)` of strictly opposite sign
/// and `f` monotone there. Newton steps are taken while they stay inside the shrinking bracket
/// and make good progress; otherwise the bracket is bisected.
fn bracketed_root(c: &[f64; 4], mut lo: f64, mut hi: f64, lo_negative: bool) -> f64 {
    let tol = 4.0 * f64::EPSILON * hi.abs().max(lo.abs());
    let mut t = 0.5 * (lo + hi);
    let mut last_step = hi - lo;
    for _ in 0..200 {
        let (f, df) = cubic(c, t);
        if f == 0.0 {
            return t;
        }
        if (f < 0.0) == lo_negative {
            lo = t;
        } else {
            hi = t;
        }
        let newton = t - f / df;
        let next = if newton > lo && newton < hi && (t - newton).abs() < 0.5 * last_step {
            newton
        } else {
            0.5 * (lo + hi)
        };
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
    let hi = out.hi;
    let mut crit = Times::<4>::new(hi);
    push_quadratic_roots(&mut crit, 3.0 * c[3], 2.0 * c[2], c[1]);
    let mut knots = [0.0; 6];
    let mut n = 1;
    for &t in crit.as_slice() {
        if t > 0.0 && t < hi {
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
        let (fa, _) = cubic(c, a);
        let (fb, _) = cubic(c, b);
        if fa == 0.0 {
            out.push(a);
        } else if fb != 0.0 && (fa < 0.0) != (fb < 0.0) {
            out.push(bracketed_root(c, a, b, fa < 0.0));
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
    let mut best = SegmentClearance {
        distance: at(0.0),
        tau: 0.0,
    };
    if dt == 0.0 {
        return best;
    }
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
    let vv = vx * vx + vy * vy;
    let av = ax * vx + ay * vy;
    let aa = ax * ax + ay * ay;
    for cx in [r.min[0], r.max[0]] {
        for cy in [r.min[1], r.max[1]] {
            let (ex, ey) = (px - cx, py - cy);
            let c = [
                ex * vx + ey * vy,
                ex * ax + ey * ay + vv,
                1.5 * av,
                0.5 * aa,
            ];
            push_cubic_roots(&mut cand, &c);
        }
    }
    for &tau in cand.as_slice() {
        let d = at(tau);
        if d < best.distance || (d == best.distance && tau < best.tau) {
            best = SegmentClearance { distance: d, tau };
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    const UNIT: Rect = rect(0.0, 0.0, 1.0, 1.0);

    const fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Rect {
        Rect {
            min: [x0, y0],
            max: [x1, y1],
        }
    }

    /// Assert distance and tau of `c` against expectations with separate tolerances.
    fn expect(c: SegmentClearance, d: f64, d_tol: f64, tau: f64, tau_tol: f64) {
        assert!((c.distance - d).abs() <= d_tol, "distance: {c:?}, want {d}");
        assert!((c.tau - tau).abs() <= tau_tol, "tau: {c:?}, want {tau}");
    }

    fn seg(p0: [f64; 2], v0: [f64; 2], accel: [f64; 2], duration: f64) -> Segment {
        Segment {
            p0,
            v0,
            accel,
            duration,
        }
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
                let b = if i == n {
                    s.duration
                } else {
                    (i + 1) as f64 * h
                };
                best = best.min(golden(&f, a, b.min(s.duration)));
            }
        }
        best
    }

    fn random_case(rng: &mut Rng, kind: usize) -> (Segment, Rect) {
        let g = kind == 3;
        let mut v = |lo: f64, hi: f64| {
            if g {
                rng.grid(lo, hi)
            } else {
                rng.range(lo, hi)
            }
        };
        let (cx, cy, w, h) = (v(-5.0, 5.0), v(-5.0, 5.0), v(0.25, 6.0), v(0.25, 6.0));
        let mut r = rect(cx - 0.5 * w, cy - 0.5 * h, cx + 0.5 * w, cy + 0.5 * h);
        let mut s = seg(
            [v(-9.0, 9.0), v(-9.0, 9.0)],
            [v(-8.0, 8.0), v(-8.0, 8.0)],
            [v(-8.0, 8.0), v(-8.0, 8.0)],
            v(0.0, 3.0),
        );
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
            assert!(
                exact.distance <= bf + 1e-9 * scale,
                "case {case}: {exact:?} vs brute {bf}, {s:?} {r:?}"
            );
            assert!(
                (exact.distance - bf).abs() <= 1e-7 * scale,
                "case {case}: {exact:?} vs {bf}"
            );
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
        assert!(
            c.distance.abs() < 1e-15 && c.tau >= t_enter - 1e-12 && c.tau <= 2.0,
            "{c:?}"
        );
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
}
