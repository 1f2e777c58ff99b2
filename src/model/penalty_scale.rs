//! The guard rail on `penalty.alpha`: whether α, the obstacle sizes and the knot spacing make
//! the softplus penalty leak far outside the obstacles or vanish between knots (config warnings).
//!
//! With σ(z) = ln(1+e^{αz})/α, P depends on α only through α·distance, so both criteria are
//! dimensionless:
//! - **leak**: at one smallest half-size L outside an obstacle (straight out from the middle of
//!   its nearer long face) P is still more than [`LEAK_FRACTION`] of P at its centre. That is
//!   α·L below [`leak_threshold`] ≈ 4.24; the path then stays away by far more than the obstacle's
//!   size and J carries a penalty everywhere (α = 0.1 on the seed: the drone does not move).
//! - **vanish**: outside an obstacle P falls by e every 1/α, and the penalty only sees the
//!   samples (knots) at spacing h ≈ |goal − start| / (steps · samples_per_step). When
//!   α·h > [`VANISH_PRODUCT`] the penalty is gone a small part of a step away from the box, and a
//!   path segment can cut through an obstacle while every sample stays outside (α = 100 on the
//!   seed: 0.27 m deep). Not checked with `penalty.ensure_clearance`, which verifies the exact
//!   path and refines until it is clear.

use crate::human::{exact, fixed};
use crate::model::aabb::Aabb;
#[cfg(test)]
use crate::model::clearance::Rect;
use crate::model::cost::penalty;
use crate::model::kinematics::{DIM, Point};

/// Leak: P one smallest half-size outside, relative to P at the centre, above which α warns.
pub(crate) const LEAK_FRACTION: f64 = 0.01;
/// Vanish: α × (sample spacing) above which α warns.
pub(crate) const VANISH_PRODUCT: f64 = 10.0;
/// The largest `penalty.samples_per_step` (as in config validation).
const MAX_SAMPLES: usize = 64;

/// P one half-size L outside the obstacle [−a, a] × [−b, b] (× [−c, c] in space; L the smallest
/// half-extent, stepping out across it, the first such axis on ties), relative to P at its
/// centre. P is a product of one factor per axis and only the factor of the axis stepped along
/// changes, so the ratio depends on α·L and the aspect ratio only, in any dimension.
pub(crate) fn leak_ratio<const D: usize>(alpha: f64, rect: &Aabb<D>) -> f64 {
    let centre = rect.centre();
    let half = rect.half_extent();
    let axis = (1..D).fold(0, |m, i| if half[i] < half[m] { i } else { m });
    let mut outside = centre;
    outside[axis] = rect.max[axis] + half[axis];
    penalty(alpha, rect, outside).value / penalty(alpha, rect, centre).value
}

/// The α·L at which [`leak_ratio`] of a square obstacle equals [`LEAK_FRACTION`] (bisection;
/// the ratio falls monotonically in α·L). About 4.24.
pub(crate) fn leak_threshold() -> f64 {
    let unit = Aabb { min: [-1.0, -1.0], max: [1.0, 1.0] };
    let (mut lo, mut hi) = (0.0f64, 50.0f64);
    for _ in 0..100 {
        let mid = (lo + hi) / 2.0;
        if leak_ratio(mid, &unit) > LEAK_FRACTION {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// What the config warning needs besides α and the obstacles.
#[derive(Debug, Clone, Copy)]
pub struct Sampling<const D: usize = DIM> {
    pub start: Point<D>,
    pub goal: Point<D>,
    pub steps: usize,
    pub samples_per_step: usize,
    pub ensure_clearance: bool,
}

/// The warnings (without a file prefix) for this α; empty when it suits the obstacles and the
/// sampling. The leak is judged on the obstacles the penalty can reach from the box spanned by
/// the start, the goal and the points `through` (the waypoints): within `penalty_reach(α)`
/// (750/α m) of it on every axis. Farther, a box's penalty is exactly 0 near that box, so its
/// leak cannot keep the path away; a map's other rooms do not warn.
pub fn alpha_warnings<const D: usize>(
    alpha: f64,
    obstacles: &[Aabb<D>],
    sampling: &Sampling<D>,
    through: &[Point<D>],
) -> Vec<String> {
    let mut warnings = Vec::new();
    let half_size = |r: &Aabb<D>| r.half_extent().into_iter().fold(f64::INFINITY, f64::min);
    let reach = crate::model::box_index::penalty_reach(alpha);
    let (mut lo, mut hi) = (sampling.start, sampling.start);
    for p in through.iter().chain([&sampling.goal]) {
        for a in 0..D {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let (lo, hi): ([f64; D], [f64; D]) =
        (std::array::from_fn(|a| lo[a] - reach), std::array::from_fn(|a| hi[a] + reach));
    let near: Vec<usize> = if obstacles.len() >= 64 {
        let (min, max): (Vec<_>, Vec<_>) = obstacles.iter().map(|r| (r.min, r.max)).unzip();
        let mut out = Vec::new();
        crate::model::box_index::BoxIndex::shared(&min, &max).overlapping(lo, hi, &mut out);
        out
    } else {
        // Apart only when provably so (as the index's test).
        let apart = |r: &Aabb<D>| (0..D).any(|a| hi[a] < r.min[a] || lo[a] > r.max[a]);
        (0..obstacles.len()).filter(|&i| !apart(&obstacles[i])).collect()
    };
    // Leak: the obstacle with the largest ratio (the smallest α·L for equal aspect ratios).
    let worst =
        near.iter().map(|&i| (i, &obstacles[i], leak_ratio(alpha, &obstacles[i]))).max_by(|x, y| x.2.total_cmp(&y.2));
    if let Some((i, r, ratio)) = worst
        && ratio > LEAK_FRACTION
    {
        let l = half_size(r);
        let needed = leak_threshold();
        let l_text = fixed(l, 3);
        warnings.push(format!(
            "penalty.alpha = {} is too soft for obstacle {i} (smallest half-size L = {l_text} m): \
             {l_text} m outside it the penalty is still {} % of its value at the centre (α·L = {}; \
             above {} % when α·L < {}), so it keeps the path far away and adds cost everywhere; \
             raise penalty.alpha to at least {}",
            exact(alpha),
            fixed(100.0 * ratio, 3),
            fixed(alpha * l, 3),
            exact(100.0 * LEAK_FRACTION),
            fixed(needed, 2),
            fixed(needed / l, 3)
        ));
    }
    // Vanish: only with obstacles, and not when the exact path is verified anyway.
    let distance = start_goal_distance(sampling.start, sampling.goal);
    let samples = sampling.steps.max(1) * sampling.samples_per_step.max(1);
    let spacing = distance / samples as f64;
    let product = alpha * spacing;
    if !obstacles.is_empty() && !sampling.ensure_clearance && product > VANISH_PRODUCT {
        let per_step_needed = (alpha * distance / (VANISH_PRODUCT * sampling.steps.max(1) as f64)).ceil() as usize;
        let mut hints = Vec::new();
        let alpha_max = VANISH_PRODUCT / spacing;
        // Suggest a smaller α only where it would not leak at the smallest obstacle.
        let smallest = obstacles.iter().map(half_size).fold(f64::INFINITY, f64::min);
        if alpha_max * smallest >= leak_threshold() {
            hints.push(format!("lower penalty.alpha to at most {}", fixed(alpha_max, 3)));
        }
        if per_step_needed <= MAX_SAMPLES {
            hints.push(format!("raise penalty.samples_per_step to at least {per_step_needed}"));
        }
        hints.push("set penalty.ensure_clearance (which checks the exact path)".to_string());
        warnings.push(format!(
            "penalty.alpha = {} is too sharp for the sample spacing: outside an obstacle the penalty falls by \
             a factor e every 1/α = {} m, but its samples are about {} m apart (|goal − start| / \
             (horizon.steps × penalty.samples_per_step)); α × spacing = {} > {}, so the \
             penalty vanishes between samples and the path can cut through an obstacle while every sample \
             stays outside; {}",
            exact(alpha),
            fixed(1.0 / alpha, 4),
            fixed(spacing, 4),
            fixed(product, 3),
            exact(VANISH_PRODUCT),
            hints.join(", or ")
        ));
    }
    warnings
}

/// |goal − start| without overflow: hypot of the halved differences (halving is exact for
/// normal numbers and `a/2 − b/2` cannot overflow), doubled, so `goal = [1e200, 0]` gives 1e200
/// (squaring gave inf) and only a distance beyond f64::MAX is infinite.
fn start_goal_distance<const D: usize>(start: [f64; D], goal: [f64; D]) -> f64 {
    let half = |i: usize| goal[i] / 2.0 - start[i] / 2.0;
    // hypot axis by axis: in the plane exactly half(0).hypot(half(1)).
    2.0 * (0..D).fold(0.0, |acc: f64, i| acc.hypot(half(i)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checked against the distance written out with a scale factor (an independent oracle).
    #[test]
    fn the_start_goal_distance_does_not_overflow_for_huge_coordinates() {
        let scaled = |s: [f64; 2], g: [f64; 2]| {
            let m = (g[0] - s[0]).abs().max((g[1] - s[1]).abs());
            let (x, y) = ((g[0] - s[0]) / m, (g[1] - s[1]) / m);
            m * (x * x + y * y).sqrt()
        };
        for (s, g) in [([0.0, 0.0], [1e200, 0.0]), ([0.0, 0.0], [1e200, 1e200]), ([1.0, -2.0], [9.0, 7.0])] {
            let (got, want) = (start_goal_distance(s, g), scaled(s, g));
            assert!(got.is_finite() && (got - want).abs() <= 1e-15 * want, "{s:?} -> {g:?}: {got} vs {want}");
        }
        assert_eq!(start_goal_distance([-1e308, 0.0], [1e308, 0.0]), f64::INFINITY, "beyond f64::MAX");
        let sampling =
            Sampling { start: [0.0, 0.0], goal: [1e200, 0.0], steps: 20, samples_per_step: 1, ensure_clearance: false };
        let rect = Rect { min: [3.5, 2.5], max: [6.2, 5.5] };
        let warnings = alpha_warnings(10.0, &[rect], &sampling, &[]);
        assert!(warnings.iter().any(|w| w.contains("about 5.0000e198 m apart")), "{warnings:?}");
    }

    /// An independent evaluation of the leak ratio for the seed's block: the softplus written
    /// directly as ln(1 + e^{αz})/α with `ln_1p` (no overflow at these arguments).
    #[test]
    fn leak_ratio_matches_the_softplus_product_written_out() {
        let r = Rect { min: [3.5, 2.5], max: [6.2, 5.5] };
        for alpha in [0.1, 1.0, 3.0, 10.0] {
            let s = |z: f64| (alpha * z).exp().ln_1p() / alpha;
            // half-sizes 1.35 (x) and 1.5 (y): step 1.35 m right of xmax at y = 4.
            let outside = s(6.2 + 1.35 - 3.5) * s(-1.35) * s(1.5) * s(1.5);
            let centre = s(1.35) * s(1.35) * s(1.5) * s(1.5);
            let expected = outside / centre;
            let got = leak_ratio(alpha, &r);
            assert!((got - expected).abs() <= 1e-12 * expected, "alpha {alpha}: {got} vs {expected}");
        }
    }

    #[test]
    fn leak_threshold_is_where_the_square_ratio_is_one_percent() {
        let t = leak_threshold();
        let f = |t: f64| (1.0 + t.exp()).ln();
        let ratio = |t: f64| f(-t) * f(3.0 * t) / (f(t) * f(t));
        assert!((ratio(t) - LEAK_FRACTION).abs() < 1e-9, "ratio({t}) = {}", ratio(t));
        assert!(t > 4.0 && t < 4.6, "{t}");
    }
}
