//! The multi-start guesses: polylines from start to goal that pass each of the obstacles nearest
//! the straight line on a chosen side (`detour_guesses`). The seed guess is `model::guess`.

use crate::model::clearance::{Segment, segment_clearance};
use crate::model::problem::Problem;
use crate::model::trajectory::{control_index, state_index, variable_count};

/// Most obstacles combined in multi-start detours (2^4 = 16 side assignments).
pub(crate) const MAX_DETOUR_OBSTACLES: usize = 4;
/// How far outside an obstacle's extent a detour guess passes, m.
pub(crate) const DETOUR_MARGIN: f64 = 0.5;

/// A starting trajectory that follows the polyline start → waypoints → goal at constant speed.
fn polyline_guess(problem: &Problem, waypoints: &[[f64; 2]]) -> Vec<f64> {
    let n = problem.steps;
    let mut points = vec![problem.start[0]];
    points.extend_from_slice(waypoints);
    points.push(problem.goal[0]);
    let lengths: Vec<f64> = points.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).collect();
    let total: f64 = lengths.iter().sum();
    let at = |s: f64| -> [f64; 2] {
        let mut s = s;
        for (i, &l) in lengths.iter().enumerate() {
            if s <= l || i + 1 == lengths.len() {
                let f = if l > 0.0 { (s / l).clamp(0.0, 1.0) } else { 0.0 };
                return [
                    points[i][0] + f * (points[i + 1][0] - points[i][0]),
                    points[i][1] + f * (points[i + 1][1] - points[i][1]),
                ];
            }
            s -= l;
        }
        points[points.len() - 1]
    };
    let positions: Vec<[f64; 2]> = (0..=n).map(|k| at(total * k as f64 / n as f64)).collect();
    let mut z = vec![0.0; variable_count::<2>(n)];
    let velocity = |k: usize| -> [f64; 2] {
        if k == 0 || k == n {
            return [0.0; 2];
        }
        let (a, b) = (positions[k - 1], positions[k + 1]);
        [(b[0] - a[0]) / (2.0 * problem.dt), (b[1] - a[1]) / (2.0 * problem.dt)]
    };
    for (k, p) in positions.iter().enumerate() {
        let i = state_index::<2>(k);
        let v = velocity(k);
        z[i] = p[0];
        z[i + 1] = p[1];
        z[i + 2] = v[0];
        z[i + 3] = v[1];
        if k < n {
            let next = velocity(k + 1);
            let j = control_index::<2>(k);
            for c in 0..2 {
                let a = problem.max_accel[c];
                z[j + c] = ((next[c] - v[c]) / problem.dt).clamp(-a, a);
            }
        }
    }
    z
}

/// The multi-start guesses after the seed's: for the (up to `MAX_DETOUR_OBSTACLES`) obstacles
/// nearest the straight line from start to goal, every assignment of a side (left or right of
/// that line, looking from start to goal) to each, as a polyline through a waypoint
/// `DETOUR_MARGIN` beyond the obstacle's extent on that side. Deterministic: obstacles are ranked
/// by distance, then index, and taken in order along the line; the assignments are enumerated
/// with each obstacle's *near* side (the smaller sideways offset) first, ties left first.
///
/// Only differences from the start enter, and "near" does not depend on handedness, so the list
/// is invariant under translation and transforms with a mirrored axis: mirroring maps each guess
/// to the mirror image of the guess at the same position, with "left" and "right" swapped (they
/// swap geometrically too). Only for an obstacle centred on the line (both sides equally near)
/// can the order of a pair of guesses differ between a problem and its mirror image.
pub(crate) fn detour_guesses(problem: &Problem) -> Vec<(String, Vec<f64>)> {
    let s = problem.start[0];
    let g = problem.goal[0];
    let length = (g[0] - s[0]).hypot(g[1] - s[1]);
    let d = if length > 0.0 { [(g[0] - s[0]) / length, (g[1] - s[1]) / length] } else { [1.0, 0.0] };
    let left = [-d[1], d[0]];
    let along = |p: [f64; 2]| (p[0] - s[0]) * d[0] + (p[1] - s[1]) * d[1];
    let across = |p: [f64; 2]| (p[0] - s[0]) * left[0] + (p[1] - s[1]) * left[1];

    // Rank obstacles by how close the straight segment passes to them.
    let straight = Segment { p0: s, v0: [g[0] - s[0], g[1] - s[1]], accel: [0.0; 2], duration: 1.0 };
    let mut ranked: Vec<(f64, usize)> =
        problem.obstacles.iter().enumerate().map(|(i, r)| (segment_clearance(&straight, r).distance, i)).collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    ranked.truncate(MAX_DETOUR_OBSTACLES);
    let mut chosen: Vec<usize> = ranked.iter().map(|&(_, i)| i).collect();
    chosen.sort_by(|&a, &b| {
        along(problem.obstacles[a].centre()).total_cmp(&along(problem.obstacles[b].centre())).then(a.cmp(&b))
    });

    // Per chosen obstacle: (waypoint along the line, left offset, right offset, near side first).
    let sides: Vec<(usize, f64, f64, f64, bool)> = chosen
        .iter()
        .map(|&o| {
            let r = &problem.obstacles[o];
            let corners = [r.min, [r.max[0], r.min[1]], r.max, [r.min[0], r.max[1]]];
            let left_offset = corners.iter().map(|&c| across(c)).fold(f64::NEG_INFINITY, f64::max) + DETOUR_MARGIN;
            let right_offset = corners.iter().map(|&c| across(c)).fold(f64::INFINITY, f64::min) - DETOUR_MARGIN;
            let left_first = left_offset.abs() <= right_offset.abs();
            (o, along(r.centre()), left_offset, right_offset, left_first)
        })
        .collect();

    let mut guesses = Vec::new();
    for mask in 0..(1usize << sides.len()) {
        let mut waypoints = Vec::new();
        let mut description = Vec::new();
        for (bit, &(o, a, left_offset, right_offset, left_first)) in sides.iter().enumerate() {
            let near = mask & (1 << bit) == 0;
            let go_left = near == left_first;
            let offset = if go_left { left_offset } else { right_offset };
            waypoints.push([s[0] + a * d[0] + offset * left[0], s[1] + a * d[1] + offset * left[1]]);
            description.push(format!("obstacle {o} {}", if go_left { "left" } else { "right" }));
        }
        guesses.push((format!("detour: {}", description.join(", ")), polyline_guess(problem, &waypoints)));
    }
    guesses
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::clearance::Rect;
    use crate::model::guess::tests::{assert_close, transform_z, transformed};

    #[test]
    fn detour_guesses_transform_with_the_problem_and_swap_sides_when_mirrored() {
        let mut p = Problem::seed();
        p.obstacles.push(Rect { min: [6.5, 6.0], max: [8.0, 7.5] });
        p.obstacles.push(Rect { min: [1.0, 2.0], max: [2.0, 2.6] });
        let original = detour_guesses(&p);
        assert_eq!(original.len(), 8);
        let swap = |name: &str| name.replace("left", "L").replace("right", "left").replace('L', "right");
        for (m, offset) in [([1.0, 1.0], [100.0, -37.5]), ([-1.0, 1.0], [0.0, 0.0]), ([1.0, -1.0], [-20.0, 5.0])] {
            let q = transformed(&p, m, offset);
            let moved = detour_guesses(&q);
            let mirrored = m[0] * m[1] < 0.0;
            for (i, ((name, z), (moved_name, moved_z))) in original.iter().zip(&moved).enumerate() {
                let want_name = if mirrored { swap(name) } else { name.clone() };
                assert_eq!(moved_name, &want_name, "guess {i}, m = {m:?}");
                assert_close(moved_z, &transform_z(z, p.steps, m, offset), 1e-9, &format!("guess {i}, m = {m:?}"));
            }
        }
    }
}
