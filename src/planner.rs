//! The planner's library entry point: a validated `Problem` in, a solved `Trajectory` out.
//!
//! Beyond a single solve of the seed formulation this is where the two trust features live:
//! `ensure_clearance` (refine and re-solve until the exact continuous path keeps a margin) and
//! the `multi-start` strategy (solve from detour guesses around each obstacle and keep the
//! cheapest converged result).

use std::sync::atomic::AtomicBool;

use serde::Serialize;

use crate::clearance::Rect;
use crate::cost::{CostTerms, cost_terms};
use crate::ipopt::{self, IpoptError, OptionValue, SolveOutcome};
use crate::nlp::{MultipleShooting, Nlp};
use crate::single_shooting::SingleShooting;
use crate::problem::{Formulation, MAX_SAMPLES_PER_STEP, Problem, Strategy};
use crate::trajectory::{Trajectory, control_index, min_clearance, state_index, variable_count};

/// Ipopt's print level used for `--verbose` when the config leaves `solver.print_level` at 0.
pub const VERBOSE_PRINT_LEVEL: u8 = 5;
/// Most solves one `ensure_clearance` run makes per start.
pub const MAX_CLEARANCE_ROUNDS: usize = 8;
/// Extra inflation added each refinement round beyond the measured shortfall, m.
pub const INFLATION_SLACK: f64 = 0.02;
/// Most obstacles combined in multi-start detours (2^4 = 16 side assignments).
pub const MAX_DETOUR_OBSTACLES: usize = 4;
/// Two converged starts whose costs differ by less than this (relative) reached the same local
/// optimum up to Ipopt's tolerance; the earlier start is kept, so the seed guess wins ties.
/// Distinct homotopy classes differ by percents.
pub const SAME_OPTIMUM_RELATIVE_COST: f64 = 1e-6;
/// How far outside an obstacle's extent a detour guess passes, m.
pub const DETOUR_MARGIN: f64 = 0.5;

/// How to run a solve, beyond the problem itself.
#[derive(Debug, Clone, Copy, Default)]
pub struct SolveRequest<'a> {
    /// Show Ipopt's iteration log on standard error.
    pub verbose: bool,
    /// Raising this flag ends the solve at the next iteration.
    pub stop: Option<&'a AtomicBool>,
    /// Further Ipopt options, set after plan's own.
    pub extra_options: &'a [(String, OptionValue)],
}

/// The result of one solve: the final iterate (converged or not) and what Ipopt said about it.
#[derive(Debug, Clone)]
pub struct Solution {
    pub trajectory: Trajectory,
    pub outcome: SolveOutcome,
    /// J of the problem that was solved, at the final iterate.
    pub cost_terms: CostTerms,
}

/// MUMPS settings plan uses by default, each overridable in `[solver.ipopt]`: a smaller initial
/// workspace (MUMPS grows it itself when short), no minimum iterative refinement, and no MUMPS
/// scaling or permuting scaling (the KKT matrices here are well scaled). Measured in
/// BENCHMARKS.md on every config in `configs/` and at N = 2000: identical iterations and the same
/// trajectories to ~1e-15, 13–21 % less time.
///
/// `mumps_pivot_order = 2` (AMF) makes every result reproducible byte for byte: MUMPS's automatic
/// choice (7) uses AMF below 10 000 KKT rows (N < 1000, so no config in `configs/` changes) and
/// METIS above, whose orderings and so the last digits of the trajectory vary from run to run.
/// Of the deterministic orderings AMF is the fastest at every N measured (BENCHMARKS.md: AMD 0,
/// PORD 4 and QAMD 6 are slower); `mumps_pivot_order = 7` in `[solver.ipopt]` restores the
/// automatic, non-deterministic choice.
pub const DEFAULT_IPOPT_OPTIONS: [(&str, i32); 5] = [
    ("mumps_mem_percent", 5),
    ("min_refinement_steps", 0),
    ("mumps_scaling", 0),
    ("mumps_permuting_scaling", 0),
    ("mumps_pivot_order", 2),
];

/// The Ipopt options plan sets for a problem (after the shim's fixed `sb` and `option_file_name`).
/// Later entries win, so `[solver.ipopt]` overrides the defaults.
pub fn ipopt_options(problem: &Problem, request: &SolveRequest<'_>) -> Vec<(String, OptionValue)> {
    let mut print_level = problem.solver.print_level;
    if request.verbose && print_level == 0 {
        print_level = VERBOSE_PRINT_LEVEL;
    }
    let mut options = vec![
        ("tol".to_string(), OptionValue::Num(problem.solver.tol)),
        ("max_iter".to_string(), OptionValue::Int(problem.solver.max_iter.min(i32::MAX as u32) as i32)),
        ("print_level".to_string(), OptionValue::Int(i32::from(print_level))),
    ];
    options.extend(DEFAULT_IPOPT_OPTIONS.iter().map(|&(name, value)| (name.to_string(), OptionValue::Int(value))));
    options.extend_from_slice(&problem.solver.ipopt);
    options.extend_from_slice(request.extra_options);
    options
}

/// The seed's starting point: X = 0, U = +accel for k < N/2 and −accel for k ≥ N/2.
pub fn bang_bang_guess(problem: &Problem) -> Vec<f64> {
    let n = problem.steps;
    let mut z = vec![0.0; variable_count(n)];
    let g = problem.guess_accel;
    for k in 0..n {
        let sign = if k < n / 2 { 1.0 } else { -1.0 };
        let i = control_index(k);
        z[i] = sign * g[0];
        z[i + 1] = sign * g[1];
    }
    z
}

/// Solves `problem` once from the starting point `z` (stage-major), with the configured
/// transcription. Single shooting uses only the controls of `z`; its states are rolled out.
pub fn solve_from(problem: &Problem, z: Vec<f64>, request: &SolveRequest<'_>) -> Result<Solution, IpoptError> {
    let options = ipopt_options(problem, request);
    let (z, outcome) = match problem.formulation {
        Formulation::MultipleShooting => {
            let nlp = MultipleShooting::new(problem);
            let mut z = z;
            let outcome = run(&nlp, &options, &mut z, request.stop)?;
            if outcome.status.converged() {
                make_exactly_feasible(problem, &mut z);
            }
            (z, outcome)
        }
        Formulation::SingleShooting => {
            let nlp = SingleShooting::new(problem).map_err(|e| IpoptError::Refused(e.to_string()))?;
            let mut u = nlp.controls(&z);
            let outcome = run(&nlp, &options, &mut u, request.stop)?;
            (nlp.expand(&u), outcome)
        }
    };
    let trajectory = Trajectory { steps: problem.steps, dt: problem.dt, z };
    let cost_terms = cost_terms(problem, trajectory.stages());
    Ok(Solution { trajectory, outcome, cost_terms })
}

/// Re-rolls the states of a converged multiple-shooting solution from the start with its
/// (bound-clipped) controls, so the returned trajectory satisfies x_0 = start and
/// x_{k+1} = A x_k + B u_k to rounding and the bounds exactly.
///
/// Ipopt relaxes bounds by `bound_relax_factor` (1e-8) while iterating and clips the final
/// controls back onto them, which leaves the states of a control on its bound inconsistent with
/// the dynamics by up to ~1e-8; the rollout moves the states by that much and no more.
fn make_exactly_feasible(problem: &Problem, z: &mut [f64]) {
    let dynamics = crate::dynamics::Dynamics::new(problem.dt);
    z[state_index(0)..state_index(0) + 4].copy_from_slice(&problem.start);
    for k in 0..problem.steps {
        let (i, j) = (state_index(k), control_index(k));
        let x = [z[i], z[i + 1], z[i + 2], z[i + 3]];
        let mut u = [z[j], z[j + 1]];
        for c in 0..2 {
            u[c] = u[c].clamp(-problem.max_accel[c], problem.max_accel[c]);
            z[j + c] = u[c];
        }
        let next = dynamics.step(&x, &u);
        z[state_index(k + 1)..state_index(k + 1) + 4].copy_from_slice(&next);
    }
}

/// One Ipopt solve, through the fault injector when a debug build is asked for one.
fn run<P: Nlp>(
    nlp: &P,
    options: &[(String, OptionValue)],
    x: &mut [f64],
    stop: Option<&AtomicBool>,
) -> Result<SolveOutcome, IpoptError> {
    #[cfg(debug_assertions)]
    if let Some(fault) = crate::fault::from_env() {
        return ipopt::solve(&crate::fault::Faulty::new(nlp, fault), options, x, stop);
    }
    ipopt::solve(nlp, options, x, stop)
}

/// Solves the seed formulation of `problem` once from its configured starting point.
pub fn solve(problem: &Problem, request: &SolveRequest<'_>) -> Result<Solution, IpoptError> {
    let z = problem.initial_trajectory.clone().unwrap_or_else(|| bang_bang_guess(problem));
    solve_from(problem, z, request)
}

/// One solve of an `ensure_clearance` refinement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Round {
    pub round: usize,
    pub samples_per_step: usize,
    /// How far every obstacle was grown for the penalty in this round, m.
    pub inflation: f64,
    pub status: &'static str,
    pub iterations: u32,
    /// The objective of this round's (refined) problem.
    pub objective: f64,
    /// Exact continuous-path clearance to the configured obstacles, m.
    pub path_clearance: Option<f64>,
    pub solve_seconds: f64,
}

/// One start of the strategy, after all its rounds.
#[derive(Debug, Clone)]
pub struct Start {
    pub guess: String,
    pub solution: Solution,
    /// J of the configured problem at this start's final trajectory.
    pub cost: CostTerms,
    pub path_clearance: Option<f64>,
    pub rounds: Vec<Round>,
    /// `ensure_clearance` reached (true without the option).
    pub clear: bool,
}

impl Start {
    pub fn converged(&self) -> bool {
        self.solution.outcome.status.converged()
    }
    pub fn iterations(&self) -> u32 {
        self.rounds.iter().map(|r| r.iterations).sum()
    }
}

/// Everything a run produced: every start, and which one was chosen.
#[derive(Debug, Clone)]
pub struct Plan {
    pub starts: Vec<Start>,
    pub chosen: usize,
    /// Wall time spent inside Ipopt, over every solve.
    pub solve_seconds: f64,
}

impl Plan {
    pub fn best(&self) -> &Start {
        &self.starts[self.chosen]
    }
}

fn inflated(rect: &Rect, by: f64) -> Rect {
    Rect { min: [rect.min[0] - by, rect.min[1] - by], max: [rect.max[0] + by, rect.max[1] + by] }
}

/// Solves from `z`, then, with `ensure_clearance = margin`, refines while the exact path is
/// closer than the margin, warm-starting each round from the previous trajectory:
/// - round 1 samples the penalty between knots (S = max(4, 2S)) and penalises every rectangle
///   grown by the margin, so "≈ 0 outside" now means "≈ 0 beyond the margin";
/// - each later round doubles S (up to `MAX_SAMPLES_PER_STEP`) and grows the rectangles further
///   by the remaining shortfall plus `INFLATION_SLACK`;
/// - at most `MAX_CLEARANCE_ROUNDS` solves; a run that still falls short says so (exit 4).
fn solve_start(problem: &Problem, guess: String, z: Vec<f64>, request: &SolveRequest<'_>) -> Result<Start, IpoptError> {
    let mut refined = problem.clone();
    let mut inflation = 0.0;
    let mut z = z;
    let mut rounds = Vec::new();
    loop {
        let solution = solve_from(&refined, z, request)?;
        let per_obstacle = solution.trajectory.path_clearance(&problem.obstacles);
        let clearance = min_clearance(&per_obstacle);
        rounds.push(Round {
            round: rounds.len(),
            samples_per_step: refined.samples_per_step,
            inflation,
            status: solution.outcome.status.name(),
            iterations: solution.outcome.iterations,
            objective: solution.cost_terms.total(),
            path_clearance: clearance,
            solve_seconds: solution.outcome.solve_seconds,
        });
        let clear = match (problem.ensure_clearance, clearance) {
            (Some(margin), Some(d)) => d >= margin,
            _ => true,
        };
        let stop = clear
            || !solution.outcome.status.converged()
            || solution.outcome.stopped
            || rounds.len() >= MAX_CLEARANCE_ROUNDS;
        if stop {
            let cost = cost_terms(problem, solution.trajectory.stages());
            return Ok(Start { guess, solution, cost, path_clearance: clearance, rounds, clear });
        }
        let (margin, d) = (problem.ensure_clearance.unwrap_or(0.0), clearance.unwrap_or(0.0));
        // First refinement: sample between knots and penalise the rectangles grown by the margin
        // itself. Later ones: more samples, and grow further by the remaining shortfall.
        inflation = if rounds.len() == 1 { margin } else { inflation + (margin - d).max(0.0) + INFLATION_SLACK };
        refined.samples_per_step = (refined.samples_per_step * 2).clamp(4, MAX_SAMPLES_PER_STEP);
        refined.obstacles = problem.obstacles.iter().map(|r| inflated(r, inflation)).collect();
        z = solution.trajectory.z;
    }
}

/// A starting trajectory that follows the polyline start → waypoints → goal at constant speed.
fn polyline_guess(problem: &Problem, waypoints: &[[f64; 2]]) -> Vec<f64> {
    let n = problem.steps;
    let mut points = vec![[problem.start[0], problem.start[1]]];
    points.extend_from_slice(waypoints);
    points.push([problem.goal[0], problem.goal[1]]);
    let lengths: Vec<f64> = points.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).collect();
    let total: f64 = lengths.iter().sum();
    let at = |s: f64| -> [f64; 2] {
        let mut s = s;
        for (i, &l) in lengths.iter().enumerate() {
            if s <= l || i + 1 == lengths.len() {
                let f = if l > 0.0 { (s / l).clamp(0.0, 1.0) } else { 0.0 };
                return [points[i][0] + f * (points[i + 1][0] - points[i][0]), points[i][1] + f * (points[i + 1][1] - points[i][1])];
            }
            s -= l;
        }
        points[points.len() - 1]
    };
    let positions: Vec<[f64; 2]> = (0..=n).map(|k| at(total * k as f64 / n as f64)).collect();
    let mut z = vec![0.0; variable_count(n)];
    let velocity = |k: usize| -> [f64; 2] {
        if k == 0 || k == n {
            return [0.0; 2];
        }
        let (a, b) = (positions[k - 1], positions[k + 1]);
        [(b[0] - a[0]) / (2.0 * problem.dt), (b[1] - a[1]) / (2.0 * problem.dt)]
    };
    for k in 0..=n {
        let i = state_index(k);
        let v = velocity(k);
        z[i] = positions[k][0];
        z[i + 1] = positions[k][1];
        z[i + 2] = v[0];
        z[i + 3] = v[1];
        if k < n {
            let next = velocity(k + 1);
            let j = control_index(k);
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
/// that line) to each, as a polyline through a waypoint `DETOUR_MARGIN` beyond the obstacle's
/// extent on that side. Deterministic: obstacles are ranked by distance, then index.
pub fn detour_guesses(problem: &Problem) -> Vec<(String, Vec<f64>)> {
    let s = [problem.start[0], problem.start[1]];
    let g = [problem.goal[0], problem.goal[1]];
    let length = (g[0] - s[0]).hypot(g[1] - s[1]);
    let d = if length > 0.0 { [(g[0] - s[0]) / length, (g[1] - s[1]) / length] } else { [1.0, 0.0] };
    let left = [-d[1], d[0]];
    let along = |p: [f64; 2]| (p[0] - s[0]) * d[0] + (p[1] - s[1]) * d[1];
    let across = |p: [f64; 2]| (p[0] - s[0]) * left[0] + (p[1] - s[1]) * left[1];

    // Rank obstacles by how close the straight segment passes to them.
    let straight = crate::clearance::Segment { p0: s, v0: [g[0] - s[0], g[1] - s[1]], accel: [0.0; 2], duration: 1.0 };
    let mut ranked: Vec<(f64, usize)> = problem
        .obstacles
        .iter()
        .enumerate()
        .map(|(i, r)| (crate::clearance::segment_clearance(&straight, r).distance, i))
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    ranked.truncate(MAX_DETOUR_OBSTACLES);
    let mut chosen: Vec<usize> = ranked.iter().map(|&(_, i)| i).collect();
    chosen.sort_by(|&a, &b| {
        let centre = |r: &Rect| [(r.min[0] + r.max[0]) / 2.0, (r.min[1] + r.max[1]) / 2.0];
        along(centre(&problem.obstacles[a])).total_cmp(&along(centre(&problem.obstacles[b]))).then(a.cmp(&b))
    });

    let mut guesses = Vec::new();
    for mask in 0..(1usize << chosen.len()) {
        let mut waypoints = Vec::new();
        let mut description = Vec::new();
        for (bit, &o) in chosen.iter().enumerate() {
            let r = &problem.obstacles[o];
            let corners = [r.min, [r.max[0], r.min[1]], r.max, [r.min[0], r.max[1]]];
            let centre = [(r.min[0] + r.max[0]) / 2.0, (r.min[1] + r.max[1]) / 2.0];
            let go_left = mask & (1 << bit) == 0;
            let offset = if go_left {
                corners.iter().map(|&c| across(c)).fold(f64::NEG_INFINITY, f64::max) + DETOUR_MARGIN
            } else {
                corners.iter().map(|&c| across(c)).fold(f64::INFINITY, f64::min) - DETOUR_MARGIN
            };
            let a = along(centre);
            waypoints.push([s[0] + a * d[0] + offset * left[0], s[1] + a * d[1] + offset * left[1]]);
            description.push(format!("obstacle {o} {}", if go_left { "left" } else { "right" }));
        }
        guesses.push((format!("detour: {}", description.join(", ")), polyline_guess(problem, &waypoints)));
    }
    guesses
}

/// Plans: every start of the configured strategy (with `ensure_clearance` rounds), then the
/// cheapest converged start by the configured J, preferring clear ones when `ensure_clearance`
/// is set; ties go to the earlier start, so the seed guess wins when it is as good.
pub fn plan(problem: &Problem, request: &SolveRequest<'_>) -> Result<Plan, IpoptError> {
    let first = match &problem.initial_trajectory {
        Some(z) => ("initial_guess.from_csv".to_string(), z.clone()),
        None => ("bang-bang (the seed guess)".to_string(), bang_bang_guess(problem)),
    };
    let mut guesses = vec![first];
    if problem.strategy == Strategy::MultiStart && !problem.obstacles.is_empty() {
        guesses.extend(detour_guesses(problem));
    }
    let mut starts = Vec::with_capacity(guesses.len());
    for (description, z) in guesses {
        let start = solve_start(problem, description, z, request)?;
        let stopped = start.solution.outcome.stopped;
        starts.push(start);
        if stopped {
            break;
        }
    }
    let mut chosen = 0;
    let rank = |s: &Start| (s.converged(), s.clear);
    for (i, s) in starts.iter().enumerate().skip(1) {
        let best = &starts[chosen];
        let better = match (rank(s), rank(best)) {
            (a, b) if a != b => a > b,
            _ => s.converged() && s.cost.total() < best.cost.total() * (1.0 - SAME_OPTIMUM_RELATIVE_COST),
        };
        if better {
            chosen = i;
        }
    }
    let solve_seconds = starts.iter().flat_map(|s| &s.rounds).map(|r| r.solve_seconds).sum();
    Ok(Plan { starts, chosen, solve_seconds })
}
