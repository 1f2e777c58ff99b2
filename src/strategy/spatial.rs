//! Solving a 3D problem: the seed guess alone (`bang-bang`), with `multi-start` the seed
//! guess and polyline detours passing each of the boxes nearest the straight line left, right,
//! over or under, or with `global` the seed guess and the routes of the lattice front-end
//! (`model::lattice_routes`); every start is solved, made exactly feasible (its controls
//! projected onto the acceleration limits, its states rolled out from the start state) and
//! measured, and the best is chosen deterministically.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::model::aabb::Aabb;
use crate::model::cost::cost_terms;
use crate::model::free_space::route_margin;
use crate::model::guess::{bang_bang_guess, route_guess};
use crate::model::lattice_routes::{LatticeRoute, find_lattice_routes};
use crate::model::problem::{Problem, Strategy};
use crate::model::trajectory::{Stages, control_index, state_index, variable_count};
use crate::solver::ipopt::SolveOutcome;
use crate::strategy::PlanError;
use crate::strategy::solve::{make_exactly_feasible, solve_with};

/// Most boxes combined in 3D detours (4 sides each: at most 4² = 16 detours).
pub const MAX_SPATIAL_DETOUR_OBSTACLES: usize = 2;
/// How far outside a box's extent a detour passes, m.
pub const SPATIAL_DETOUR_MARGIN: f64 = 0.5;
/// Converged starts whose costs differ by less than this (relative) reached the same optimum; the
/// earlier is kept (as `strategy::select`).
const SAME_OPTIMUM_RELATIVE_COST: f64 = 1e-6;

/// One solved start.
#[derive(Debug, Clone)]
pub struct SpatialStart {
    /// "seed guess", or "detour: obstacle 0 over, …".
    pub guess: String,
    /// The returned controls with the states rolled out exactly from the start.
    pub z: Vec<f64>,
    pub outcome: SolveOutcome,
    pub cost: f64,
    /// The exact path clearance (+∞ without boxes).
    pub clearance: f64,
    pub goal_reached: bool,
}

impl SpatialStart {
    fn rank(&self) -> (bool, bool, bool) {
        let converged = self.outcome.status.converged();
        let clear = self.clearance >= 0.0;
        (converged, converged && clear && self.goal_reached, converged && clear)
    }
}

/// Every start and the chosen one: converged first, then clear of every box with the goal
/// reached, then clear; the cheapest within a rank, ties (within 1e-6 relative) to the earlier.
#[derive(Debug, Clone)]
pub struct SpatialPlan {
    pub starts: Vec<SpatialStart>,
    pub chosen: usize,
    /// True when `stop` ended a solve (the plan is then not to be written).
    pub stopped: bool,
    /// With `initial_guess.strategy = "global"`: what the front-end found.
    pub routes: Option<SpatialRouteSearch>,
}

/// The 3D front-end's result (`model::lattice_routes`): the margin the boxes were grown by
/// (`free_space::route_margin`: 3D has no `penalty.ensure_clearance`, so the default) and the
/// routes, route i being start `first_start + i` when that start was run.
#[derive(Debug, Clone)]
pub struct SpatialRouteSearch {
    pub margin: f64,
    /// Empty when the grown free space does not connect start and goal (or `cut_short`).
    pub routes: Vec<LatticeRoute<3>>,
    pub first_start: usize,
    /// The deadline stopped the search: `routes` are those found by then.
    pub cut_short: bool,
}

impl SpatialPlan {
    pub fn best(&self) -> &SpatialStart {
        &self.starts[self.chosen]
    }
}

/// Solves `problem` as its strategy asks, each start with `options`, until `stop` or `deadline`.
pub fn plan_spatial(
    problem: &Problem<3>,
    strategy: Strategy,
    goal_reached: impl Fn(&[f64]) -> bool,
    options: &[(String, crate::model::problem::OptionValue)],
    stop: Option<&AtomicBool>,
    deadline: Option<Instant>,
) -> Result<SpatialPlan, PlanError> {
    let seed = problem.initial_trajectory.clone().unwrap_or_else(|| bang_bang_guess(problem));
    let mut guesses = vec![("seed guess".to_string(), seed)];
    let mut routes = None;
    match strategy {
        Strategy::MultiStart => guesses.extend(detour_guesses(problem)),
        Strategy::Global { routes: wanted } => {
            // The body's margin, the workspace's walls as boxes (`model::body`).
            let margin = problem.route_margin_for_body(route_margin(None));
            let (s, g) = (problem.start[0], problem.goal[0]);
            let mut found = find_lattice_routes(&problem.route_boxes(), s, g, margin, wanted, deadline);
            found.routes.iter_mut().for_each(|r| r.sides.truncate(problem.obstacles.len()));
            for (i, r) in found.routes.iter().enumerate() {
                guesses.push((format!("route {i} ({:.3} m)", r.length), route_guess(problem, &r.waypoints)));
            }
            routes =
                Some(SpatialRouteSearch { margin, routes: found.routes, first_start: 1, cut_short: found.cut_short });
        }
        Strategy::BangBang => {}
    }
    guesses.iter_mut().for_each(|(_, z)| problem.keep_inside(z));
    let mut starts: Vec<SpatialStart> = Vec::new();
    let mut stopped = false;
    for (guess, z) in guesses {
        if stopped || deadline.is_some_and(|d| Instant::now() >= d) && !starts.is_empty() {
            break;
        }
        // In the configured transcription (`strategy::solve`); converged or not, the states
        // are rolled out from the start under the projected controls.
        let (mut z, outcome) = solve_with(problem, z, options, stop, deadline)?;
        stopped = outcome.stopped;
        make_exactly_feasible(problem, &mut z);
        let clearance = problem.exact_path_clearance(&z).map_or(f64::INFINITY, |c| c.0);
        let reached = goal_reached(&z);
        let cost = cost_terms(problem, Stages::<3>::new(problem.steps, &z)).total();
        starts.push(SpatialStart { guess, cost, z, outcome, clearance, goal_reached: reached });
    }
    let mut chosen = 0;
    for (i, s) in starts.iter().enumerate().skip(1) {
        let best = &starts[chosen];
        let better = match (s.rank(), best.rank()) {
            (a, b) if a != b => a > b,
            _ => s.outcome.status.converged() && s.cost < best.cost * (1.0 - SAME_OPTIMUM_RELATIVE_COST),
        };
        if better {
            chosen = i;
        }
    }
    Ok(SpatialPlan { starts, chosen, stopped, routes })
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

/// A starting trajectory along the polyline start → waypoints → goal at constant speed, at rest
/// at both ends, velocities by central differences, controls the clamped velocity differences.
fn polyline_guess(problem: &Problem<3>, waypoints: &[[f64; 3]]) -> Vec<f64> {
    let n = problem.steps;
    let mut points = vec![problem.start[0]];
    points.extend_from_slice(waypoints);
    points.push(problem.goal[0]);
    let lengths: Vec<f64> = points.windows(2).map(|w| dot(sub(w[1], w[0]), sub(w[1], w[0])).sqrt()).collect();
    let total: f64 = lengths.iter().sum();
    let at = |s: f64| -> [f64; 3] {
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
    let positions: Vec<[f64; 3]> = (0..=n).map(|k| at(total * k as f64 / n as f64)).collect();
    let velocity = |k: usize| -> [f64; 3] {
        if k == 0 || k == n {
            return [0.0; 3];
        }
        std::array::from_fn(|c| (positions[k + 1][c] - positions[k - 1][c]) / (2.0 * problem.dt))
    };
    let mut z = vec![0.0; variable_count::<3>(n)];
    for (k, p) in positions.iter().enumerate() {
        let x = state_index::<3>(k);
        let v = velocity(k);
        z[x..x + 3].copy_from_slice(p);
        z[x + 3..x + 6].copy_from_slice(&v);
        if k < n {
            let next = velocity(k + 1);
            let u = control_index::<3>(k);
            for c in 0..3 {
                let a = problem.max_accel[c];
                z[u + c] = ((next[c] - v[c]) / problem.dt).clamp(-a, a);
            }
        }
    }
    z
}

/// The detours after the seed guess: for the (up to [`MAX_SPATIAL_DETOUR_OBSTACLES`]) boxes
/// nearest the straight line from start to goal, taken in order along it, every assignment of a
/// side — left, right (horizontal, across the line), over, under (along the line's "up", the
/// component of +z across it) — as a waypoint [`SPATIAL_DETOUR_MARGIN`] beyond the box's extent
/// on that side. "Under" is offered only where the box leaves room: its bottom is above the lower
/// of the start and goal heights. Deterministic: boxes ranked by distance, then index;
/// assignments enumerated left, right, over, under per box, the first box slowest.
pub fn detour_guesses(problem: &Problem<3>) -> Vec<(String, Vec<f64>)> {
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
    ranked.truncate(MAX_SPATIAL_DETOUR_OBSTACLES);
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
                (format!("obstacle {o} left"), point(across_hi + SPATIAL_DETOUR_MARGIN, mid_up)),
                (format!("obstacle {o} right"), point(across_lo - SPATIAL_DETOUR_MARGIN, mid_up)),
                (format!("obstacle {o} over"), point(mid_across, up_hi + SPATIAL_DETOUR_MARGIN)),
            ];
            if b.min[2] > lowest {
                options.push((format!("obstacle {o} under"), point(mid_across, up_lo - SPATIAL_DETOUR_MARGIN)));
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
    use crate::model::problem::{SolverSettings, Weights};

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
        let guesses = detour_guesses(&p);
        let names: Vec<&str> = guesses.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names.len(), 4 * 3, "{names:?}");
        assert_eq!(names[0], "detour: obstacle 1 left, obstacle 0 left");
        assert_eq!(names[11], "detour: obstacle 1 under, obstacle 0 over");
        assert_eq!(
            detour_guesses(&p).iter().map(|g| &g.1).collect::<Vec<_>>(),
            guesses.iter().map(|g| &g.1).collect::<Vec<_>>()
        );
        // "over the block": the knots near the waypoint (z = 3, the margin above its top) pass above
        // it; "left": at y = 1.5, the margin beyond both boxes' sides.
        let (_, over) = guesses.iter().find(|(n, _)| n == "detour: obstacle 1 over, obstacle 0 left").unwrap();
        let top = (0..=p.steps).map(|k| over[state_index::<3>(k) + 2]).fold(f64::MIN, f64::max);
        assert!(top > 2.5 && top <= 3.0 + 1e-12, "{top}");
        let (_, left) = &guesses[0];
        let widest = (0..=p.steps).map(|k| left[state_index::<3>(k) + 1]).fold(f64::MIN, f64::max);
        assert!((widest - 1.5).abs() < 1e-9, "{widest}");
        for (_, z) in &guesses {
            assert_eq!(&z[..6], &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        }
        assert!(detour_guesses(&problem(Vec::new())).is_empty());
    }

    #[test]
    fn segment_distance_is_the_closest_approach_of_the_straight_line() {
        let b = Aabb { min: [4.0, 1.0, 0.0], max: [5.0, 2.0, 3.0] };
        assert!((segment_distance([0.0, 0.0, 1.0], [10.0, 0.0, 1.0], &b) - 1.0).abs() < 1e-9);
        assert!(segment_distance([0.0, 1.5, 1.0], [10.0, 1.5, 1.0], &b) < 0.0);
    }
}
