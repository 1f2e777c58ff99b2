//! The starts of a problem with waypoints: every start passes the waypoints in order. The seed
//! guess follows the straight tour (`waypoints::straight_tour_guess`); `"multi-start"` and
//! `"global"` take each leg between two tour points as a problem of its own
//! (`Problem::leg`), find that leg's detours or routes, and join start j of every leg (the
//! straight leg where a leg has fewer) into start j of the tour (`waypoints::tour_guess`).

use std::time::Instant;

use crate::model::dimension::{Dim, Geometry, Route};
use crate::model::guess::route_guess;
use crate::model::problem::{Problem, Strategy};
use crate::model::tour::{straight_tour_guess, tour_guess};
use crate::strategy::Starts;
use crate::strategy::result::RouteSearch;

/// The starts of `problem` (which has waypoints), the route search stopped at `deadline`.
pub(crate) fn tour_starts<const D: usize>(problem: &Problem<D>, deadline: Option<Instant>) -> Starts<D>
where
    Dim<D>: Geometry<D>,
{
    let first = match &problem.initial_trajectory {
        Some(z) => ("initial_guess.from_csv".to_string(), z.clone()),
        None => ("the seed guess through the waypoints".to_string(), straight_tour_guess(problem)),
    };
    let mut guesses = vec![first];
    let legs: Vec<Problem<D>> = (0..=problem.waypoints.len()).map(|i| problem.leg(i)).collect();
    let straight = |leg: &Problem<D>| vec![leg.start[0], leg.goal[0]];
    let mut routes = None;
    match problem.strategy {
        Strategy::BangBang => {}
        Strategy::MultiStart => {
            let detours: Vec<Vec<(String, Vec<f64>)>> = legs
                .iter()
                .map(|leg| if leg.obstacles.is_empty() { Vec::new() } else { <Dim<D> as Geometry<D>>::detours(leg) })
                .collect();
            let count = detours.iter().map(Vec::len).max().unwrap_or(0);
            for j in 0..count {
                let mut names = Vec::new();
                let zs: Vec<Vec<f64>> = legs
                    .iter()
                    .zip(&detours)
                    .enumerate()
                    .map(|(i, (leg, d))| match d.get(j) {
                        Some((name, z)) => {
                            names.push(format!("leg {i}: {name}"));
                            z.clone()
                        }
                        None => route_guess(leg, &straight(leg)),
                    })
                    .collect();
                guesses.push((names.join("; "), tour_guess(problem, &zs)));
            }
        }
        Strategy::Global { routes: wanted } => {
            let margin = crate::model::free_space::route_margin(problem.ensure_clearance);
            let margin_from = if problem.ensure_clearance.is_some() { "penalty.ensure_clearance" } else { "default" };
            let found: Vec<_> = legs
                .iter()
                .map(|leg| {
                    let (s, g) = (leg.start[0], leg.goal[0]);
                    <Dim<D> as Geometry<D>>::routes(&leg.obstacles, s, g, margin, wanted, deadline)
                })
                .collect();
            let count = found.iter().map(|f| f.routes.len()).max().unwrap_or(0);
            let mut joined = Vec::with_capacity(count);
            for j in 0..count {
                let mut route = Route::<D> { waypoints: vec![problem.start[0]], length: 0.0, sides: Vec::new() };
                let mut zs = Vec::with_capacity(legs.len());
                for (leg, f) in legs.iter().zip(&found) {
                    let polyline = match f.routes.get(j).or(f.routes.last()) {
                        Some(r) => {
                            route.length += r.length;
                            r.waypoints.clone()
                        }
                        None => {
                            route.length += crate::model::kinematics::distance(leg.start[0], leg.goal[0]);
                            straight(leg)
                        }
                    };
                    route.waypoints.extend_from_slice(&polyline[1..]);
                    zs.push(route_guess(leg, &polyline));
                }
                route.sides = (0..problem.obstacles.len())
                    .map(|o| {
                        let per_leg: Vec<&str> = found
                            .iter()
                            .map(|f| f.routes.get(j).or(f.routes.last()).map_or("-", |r| &r.sides[o][..]))
                            .collect();
                        per_leg.join("/")
                    })
                    .collect();
                guesses.push((
                    format!("route {j} through the waypoints ({:.3} m)", route.length),
                    tour_guess(problem, &zs),
                ));
                joined.push(route);
            }
            let cut_short = found.iter().any(|f| f.cut_short);
            let capped = found.iter().any(|f| f.capped);
            routes = Some(RouteSearch { margin, margin_from, routes: joined, first_start: 1, cut_short, capped });
        }
    }
    crate::strategy::lift_all(problem, &mut guesses);
    Starts { guesses, routes }
}
