//! The multi-start detours: polylines from start to goal that pass each of the obstacles nearest
//! the straight line on a chosen side, followed at constant speed (`polyline_guess`, one
//! definition in any dimension). In the plane a side is left or right of the line
//! (`plane_detours`); in space also over or under it (`space_detours`). Which applies is the
//! dimension's [`Geometry::detours`](crate::model::dimension::Geometry::detours). The seed guess is
//! `model::guess`.

use crate::model::aabb::Aabb;
use crate::model::clearance::{Segment, segment_clearance};
use crate::model::problem::Problem;
use crate::model::trajectory::{control_index, state_index, variable_count};

/// Most obstacles combined in plane detours (2^4 = 16 side assignments).
pub(crate) const MAX_DETOUR_OBSTACLES: usize = 4;
/// Most boxes combined in space detours (4 sides each: at most 4² = 16 detours).
pub const MAX_SPACE_DETOUR_OBSTACLES: usize = 2;
/// How far outside an obstacle's extent a detour guess passes, m.
pub const DETOUR_MARGIN: f64 = 0.5;

/// The Euclidean length of `d` (hypot axis by axis: in the plane exactly `dx.hypot(dy)`).
fn length<const D: usize>(d: [f64; D]) -> f64 {
    d.iter().fold(0.0, |acc: f64, &x| acc.hypot(x))
}

/// A starting trajectory along the polyline start → waypoints → goal at constant speed, at rest
/// at both ends, velocities by central differences, controls the clamped velocity differences.
fn polyline_guess<const D: usize>(problem: &Problem<D>, waypoints: &[[f64; D]]) -> Vec<f64> {
    let n = problem.steps;
    let mut points = vec![problem.start[0]];
    points.extend_from_slice(waypoints);
    points.push(problem.goal[0]);
    let lengths: Vec<f64> =
        points.windows(2).map(|w| length::<D>(std::array::from_fn(|i| w[1][i] - w[0][i]))).collect();
    let total: f64 = lengths.iter().sum();
    let at = |s: f64| -> [f64; D] {
        let mut s = s;
        for (i, &l) in lengths.iter().enumerate() {
            if s <= l || i + 1 == lengths.len() {
                let f = if l > 0.0 { (s / l).clamp(0.0, 1.0) } else { 0.0 };
                return std::array::from_fn(|c| points[i][c] + f * (points[i + 1][c] - points[i][c]));
            }
            s -= l;
        }
        points[points.len() - 1]
    };
    let positions: Vec<[f64; D]> = (0..=n).map(|k| at(total * k as f64 / n as f64)).collect();
    let velocity = |k: usize| -> [f64; D] {
        if k == 0 || k == n {
            return [0.0; D];
        }
        std::array::from_fn(|c| (positions[k + 1][c] - positions[k - 1][c]) / (2.0 * problem.dt))
    };
    // A guess in the double integrator's layout (`guess::lift` gives a higher order its own).
    let order = 2;
    let mut z = vec![0.0; variable_count::<D>(order, n)];
    for (k, p) in positions.iter().enumerate() {
        let x = state_index::<D>(order, k);
        let v = velocity(k);
        z[x..x + D].copy_from_slice(p);
        z[x + D..x + 2 * D].copy_from_slice(&v);
        if k < n {
            let next = velocity(k + 1);
            let u = control_index::<D>(order, k);
            for c in 0..D {
                let a = problem.max_accel[c];
                z[u + c] = ((next[c] - v[c]) / problem.dt).clamp(-a, a);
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
pub(crate) fn plane_detours(problem: &Problem<2>) -> Vec<(String, Vec<f64>)> {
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

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| a[i] - b[i])
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| a[i] * b[i]).sum()
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    std::array::from_fn(|i| a[i] / n)
}

/// The distance from the segment s → g to a box: the distance to a convex set along a line is
/// convex in the line parameter, so a golden-section search on [0, 1] finds its minimum (to
/// 1e-12 of the parameter; used to rank boxes only).
fn segment_distance(s: [f64; 3], g: [f64; 3], b: &Aabb<3>) -> f64 {
    let at = |t: f64| b.signed_distance(std::array::from_fn(|i| s[i] + t * (g[i] - s[i])));
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    let (mut lo, mut hi) = (0.0, 1.0);
    while hi - lo > 1e-12 {
        let (m1, m2) = (hi - ratio * (hi - lo), lo + ratio * (hi - lo));
        if at(m1) <= at(m2) { hi = m2 } else { lo = m1 }
    }
    at(0.5 * (lo + hi)).min(at(0.0)).min(at(1.0))
}

/// The detours after the seed guess: for the (up to [`MAX_SPACE_DETOUR_OBSTACLES`]) boxes
/// nearest the straight line from start to goal, taken in order along it, every assignment of a
/// side — left, right (horizontal, across the line), over, under (along the line's "up", the
/// component of +z across it) — as a waypoint [`DETOUR_MARGIN`] beyond the box's extent
/// on that side. "Under" is offered only where the box leaves room: its bottom is above the lower
/// of the start and goal heights. Deterministic: boxes ranked by distance, then index;
/// assignments enumerated left, right, over, under per box, the first box slowest.
pub(crate) fn space_detours(problem: &Problem<3>) -> Vec<(String, Vec<f64>)> {
    let (s, g) = (problem.start[0], problem.goal[0]);
    let line = sub(g, s);
    let d = if dot(line, line) > 0.0 { unit(line) } else { [1.0, 0.0, 0.0] };
    // Across the line and horizontal; for a vertical line, +y.
    let horizontal = cross([0.0, 0.0, 1.0], d);
    let left = if dot(horizontal, horizontal) > 1e-24 { unit(horizontal) } else { [0.0, 1.0, 0.0] };
    let up = cross(d, left);
    let mut ranked: Vec<(f64, usize)> =
        problem.obstacles.iter().enumerate().map(|(i, b)| (segment_distance(s, g, b), i)).collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    ranked.truncate(MAX_SPACE_DETOUR_OBSTACLES);
    let centre = |b: &Aabb<3>| -> [f64; 3] { std::array::from_fn(|i| 0.5 * (b.min[i] + b.max[i])) };
    let mut chosen: Vec<usize> = ranked.iter().map(|&(_, i)| i).collect();
    chosen.sort_by(|&a, &b| {
        let along = |o: usize| dot(sub(centre(&problem.obstacles[o]), s), d);
        along(a).total_cmp(&along(b)).then(a.cmp(&b))
    });
    let lowest = s[2].min(g[2]);
    // Per box: its name and its candidate waypoints.
    let sides: Vec<Vec<(String, [f64; 3])>> = chosen
        .iter()
        .map(|&o| {
            let b = &problem.obstacles[o];
            let corners: Vec<[f64; 3]> =
                (0..8).map(|m| std::array::from_fn(|i| if m & (1 << i) == 0 { b.min[i] } else { b.max[i] })).collect();
            let extent = |axis: [f64; 3]| {
                let values: Vec<f64> = corners.iter().map(|&c| dot(sub(c, s), axis)).collect();
                (
                    values.iter().copied().fold(f64::INFINITY, f64::min),
                    values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                )
            };
            let a = dot(sub(centre(b), s), d);
            let (across_lo, across_hi) = extent(left);
            let (up_lo, up_hi) = extent(up);
            let point =
                |l: f64, u: f64| -> [f64; 3] { std::array::from_fn(|i| s[i] + a * d[i] + l * left[i] + u * up[i]) };
            let mid_up = 0.5 * (up_lo + up_hi);
            let mid_across = 0.5 * (across_lo + across_hi);
            let mut options = vec![
                (format!("obstacle {o} left"), point(across_hi + DETOUR_MARGIN, mid_up)),
                (format!("obstacle {o} right"), point(across_lo - DETOUR_MARGIN, mid_up)),
                (format!("obstacle {o} over"), point(mid_across, up_hi + DETOUR_MARGIN)),
            ];
            if b.min[2] > lowest {
                options.push((format!("obstacle {o} under"), point(mid_across, up_lo - DETOUR_MARGIN)));
            }
            options
        })
        .collect();
    let mut guesses = Vec::new();
    let count: usize = sides.iter().map(Vec::len).product();
    for index in 0..if sides.is_empty() { 0 } else { count } {
        let mut rest = index;
        let mut picks = vec![0; sides.len()];
        for (i, options) in sides.iter().enumerate().rev() {
            picks[i] = rest % options.len();
            rest /= options.len();
        }
        let (names, waypoints): (Vec<String>, Vec<[f64; 3]>) =
            sides.iter().zip(&picks).map(|(options, &p)| options[p].clone()).unzip();
        guesses.push((format!("detour: {}", names.join(", ")), polyline_guess(problem, &waypoints)));
    }
    guesses
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::clearance::Rect;
    use crate::model::guess::tests::{assert_close, transform_z, transformed};
    use crate::model::problem::{SolverSettings, Weights};

    #[test]
    fn detour_guesses_transform_with_the_problem_and_swap_sides_when_mirrored() {
        let mut p = Problem::seed();
        p.obstacles.push(Rect { min: [6.5, 6.0], max: [8.0, 7.5] });
        p.obstacles.push(Rect { min: [1.0, 2.0], max: [2.0, 2.6] });
        let original = plane_detours(&p);
        assert_eq!(original.len(), 8);
        let swap = |name: &str| name.replace("left", "L").replace("right", "left").replace('L', "right");
        for (m, offset) in [([1.0, 1.0], [100.0, -37.5]), ([-1.0, 1.0], [0.0, 0.0]), ([1.0, -1.0], [-20.0, 5.0])] {
            let q = transformed(&p, m, offset);
            let moved = plane_detours(&q);
            let mirrored = m[0] * m[1] < 0.0;
            for (i, ((name, z), (moved_name, moved_z))) in original.iter().zip(&moved).enumerate() {
                let want_name = if mirrored { swap(name) } else { name.clone() };
                assert_eq!(moved_name, &want_name, "guess {i}, m = {m:?}");
                assert_close(moved_z, &transform_z(z, p.steps, m, offset), 1e-9, &format!("guess {i}, m = {m:?}"));
            }
        }
    }

    fn problem(obstacles: Vec<Aabb<3>>) -> Problem<3> {
        Problem {
            weights: Weights { control: 1.0, smoothness: 1.0, terminal: 1.0, obstacle: 1.0, scale: Default::default() },
            obstacles,
            guess_accel: [1.5; 3],
            solver: SolverSettings { max_iter: 10, tol: 1e-8, print_level: 0, ipopt: Vec::new() },
            ..Problem::at_rest(100, 0.05, [0.0, 0.0, 1.0], [10.0, 0.0, 1.0], 3.0)
        }
    }

    #[test]
    fn detours_pass_each_box_on_every_side_it_leaves_room_for() {
        // A floating block (room under it) and a pillar from the ground (none).
        let block = Aabb { min: [2.0, -1.0, 1.5], max: [3.0, 1.0, 2.5] };
        let pillar = Aabb { min: [6.0, -1.0, -5.0], max: [7.0, 1.0, 5.0] };
        let p = problem(vec![pillar, block]);
        let guesses = space_detours(&p);
        let names: Vec<&str> = guesses.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names.len(), 4 * 3, "{names:?}");
        assert_eq!(names[0], "detour: obstacle 1 left, obstacle 0 left");
        assert_eq!(names[11], "detour: obstacle 1 under, obstacle 0 over");
        assert_eq!(
            space_detours(&p).iter().map(|g| &g.1).collect::<Vec<_>>(),
            guesses.iter().map(|g| &g.1).collect::<Vec<_>>()
        );
        // "over the block": the knots near the waypoint (z = 3, the margin above its top) pass above
        // it; "left": at y = 1.5, the margin beyond both boxes' sides.
        let (_, over) = guesses.iter().find(|(n, _)| n == "detour: obstacle 1 over, obstacle 0 left").unwrap();
        let top = (0..=p.steps).map(|k| over[state_index::<3>(2, k) + 2]).fold(f64::MIN, f64::max);
        assert!(top > 2.5 && top <= 3.0 + 1e-12, "{top}");
        let (_, left) = &guesses[0];
        let widest = (0..=p.steps).map(|k| left[state_index::<3>(2, k) + 1]).fold(f64::MIN, f64::max);
        assert!((widest - 1.5).abs() < 1e-9, "{widest}");
        for (_, z) in &guesses {
            assert_eq!(&z[..6], &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        }
        assert!(space_detours(&problem(Vec::new())).is_empty());
    }

    #[test]
    fn segment_distance_is_the_closest_approach_of_the_straight_line() {
        let b = Aabb { min: [4.0, 1.0, 0.0], max: [5.0, 2.0, 3.0] };
        assert!((segment_distance([0.0, 0.0, 1.0], [10.0, 0.0, 1.0], &b) - 1.0).abs() < 1e-9);
        assert!(segment_distance([0.0, 1.5, 1.0], [10.0, 1.5, 1.0], &b) < 0.0);
    }
}
