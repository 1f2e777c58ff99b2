//! Property tests (proptest, fixed ChaCha seeds so every run draws the same cases; shrinking on).
//!
//! Failing cases are recorded in `tests/proptest-regressions/*.txt` and replayed first on every
//! run (commit them); the long CI pass adds one run from a new seed each time
//! (`…_with_a_rotating_seed`, the seed printed and overridable with `PLAN_PROPTEST_SEED`).
//!
//! 1. Random valid problems, built directly as `plan::model::problem::Problem` (start/goal in a box,
//!    1–5 obstacles with min < max, weights in sane ranges including 0, α in 1..30, N from 2,
//!    |a| bounds 0.5..5 per axis, dt such that T = N·dt is 1..10 s), solved with
//!    `plan::strategy::solve::solve_once`: the solve returns Ok with a named status (never `Unknown`), and a
//!    converged solution has x_0 = start, |u| ≤ max_accel and the dynamics x_{k+1} = A x_k + B u_k
//!    to 1e-9 (A and B written out in the test), is finite everywhere, its cost terms equal an
//!    independent evaluation of J, and it is a KKT point of the problem: with the equality
//!    multipliers recovered in the test by a backward recursion from the stationarity in the
//!    states and ∇J written out by hand, the control stationarity and the bound
//!    complementarity are below 1e-4 relative (`kkt_residual`). The dynamics alone cannot fail
//!    (plan re-rolls the states from the controls, `strategy::solve::make_exactly_feasible`); the KKT
//!    check is what shows the re-rolled point is still the optimum.
//!    The cost matches Ipopt's objective to 1e-9 relative, or to 1e-5 where a control sits on its
//!    bound: there Ipopt relaxes the bound by 1e-8 while iterating and clips the final control,
//!    and plan (since fa289c2) re-rolls the states from the clipped controls, which keeps the
//!    dynamics exact but moves J off Ipopt's reported objective (fuzz/README.md, "Findings", 4).
//!    `clipped_problem_*` keep the case that found it; `…_without_bound_relaxation` shows that
//!    with `bound_relax_factor = 0` the objective matches to 1e-9 as well.
//!    `cargo test` runs 300 cases with N ≤ 60; the ignored test runs 3000 with N ≤ 200:
//!    `cargo test --release --test suite -- --ignored --nocapture properties::random_valid_problems_solve_cleanly_3000`.
//!    `random_problems_with_limits_keep_them_on_the_exact_path`: the same problems with random
//!    `limits.max_velocity`, `max_speed` and `max_accel_norm` (120 cases, N ≤ 40, either
//!    formulation): every converged
//!    solution keeps each limit on its exact path, the dynamics and the independent J, and each
//!    limit is active in at least a tenth of the cases.
//! 2. Random single-key mutations of valid config documents (in the file and as `--set`):
//!    `config::parse` returns Ok or a typed error and never panics; the checks are the fuzz
//!    target's (`fuzz/check.rs`), which also covers 3D configs.
//! 3. Random valid 3D problems (`random_3d_problems_solve_cleanly`: 80 cases, N ≤ 30, 0–4 boxes,
//!    either cost scale) through `strategy::plan`: named status; a converged plan
//!    starts at the start state, keeps |a_i| ≤ max_accel_i exactly, meets the dynamics to 1e-9,
//!    costs the README's J (written out in the test) to 1e-9, and its exact path clearance is a
//!    minimum the path reaches (no dense sample closer, the reported point on the path) and the
//!    one the test's own dense sampling finds, within the sampling gap it bounds.
//!    `random_3d_problems_with_limits_keep_them_on_the_exact_path`: the same with random 3D
//!    `max_velocity`, `max_speed` and `max_accel_norm` (80 cases): each held on the exact path
//!    (knots and 50 samples per interval) and each active in at least a tenth of the cases.

#![allow(clippy::needless_range_loop)]

use crate::check;

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::time::Instant;

use plan::model::clearance::Rect;
use plan::model::limits::{Limits, limit_reports};
use plan::model::problem::{CostScale, Problem, Weights};
use plan::solver::ipopt::OptionValue;
use plan::solver::status::SolveStatus;
use plan::strategy::SolveRequest;
use plan::strategy::result::Solution;
use plan::strategy::solve::solve_once;
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngAlgorithm, TestCaseError, TestRng, TestRunner};

/// Where failing cases are persisted (proptest's `cc <seed>` lines, with the shrunk value as a
/// comment) and replayed first on every later run, before the seeded cases: commit a file that
/// appears here as a regression case.
macro_rules! regressions {
    ($name:literal) => {
        concat!(env!("CARGO_MANIFEST_DIR"), "/tests/proptest-regressions/", $name, ".txt")
    };
}

/// The ChaCha seed bytes for a run: a historic fixed seed s < 256 is [s; 32] (the cases every
/// run has drawn so far); a larger (rotating) seed is its 8 bytes repeated.
fn seed_bytes(seed: u64) -> [u8; 32] {
    if seed < 256 {
        return [seed as u8; 32];
    }
    let mut bytes = [0u8; 32];
    for (i, b) in bytes.iter_mut().enumerate() {
        *b = seed.to_le_bytes()[i % 8];
    }
    bytes
}

/// A runner with a given ChaCha seed (independent of PROPTEST_RNG_SEED and of the environment's
/// PROPTEST_CASES) that replays and records failures in `regressions`.
fn runner(cases: u32, seed: u64, regressions: &'static str) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(regressions))),
        max_shrink_iters: 256,
        // Rejections (prop_assume) are rare here; allow some headroom.
        max_global_rejects: cases * 4,
        ..Config::default()
    };
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &seed_bytes(seed)))
}

// ---------------------------------------------------------------------------------------------
// 1. Random valid problems through the solver.
// ---------------------------------------------------------------------------------------------

/// A weight in `range`, or exactly 0 one time in five.
fn weight(range: std::ops::Range<f64>) -> impl Strategy<Value = f64> {
    prop_oneof![1 => Just(0.0), 4 => range]
}

fn obstacle() -> impl Strategy<Value = Rect> {
    (-10.0..10.0f64, -10.0..10.0f64, 0.1..3.0f64, 0.1..3.0f64)
        .prop_map(|(cx, cy, hx, hy)| Rect { min: [cx - hx, cy - hy], max: [cx + hx, cy + hy] })
}

fn problem(max_steps: usize) -> impl Strategy<Value = Problem> {
    let endpoints = (
        prop::array::uniform2(-10.0..10.0f64),
        prop::array::uniform2(-2.0..2.0f64),
        prop::array::uniform2(-10.0..10.0f64),
        prop::array::uniform2(-2.0..2.0f64),
    );
    let weights = (weight(0.0..1.0), weight(0.0..2.0), weight(0.0..1000.0), weight(0.0..1000.0)).prop_map(
        |(control, smoothness, terminal, obstacle)| Weights {
            control,
            smoothness,
            terminal,
            obstacle,
            scale: CostScale::PerStep,
        },
    );
    (
        2..=max_steps,
        1.0..10.0f64,
        endpoints,
        prop::array::uniform2(0.5..5.0f64),
        weights,
        prop::collection::vec(obstacle(), 1..=5),
        1.0..30.0f64,
    )
        .prop_map(|(steps, horizon, (p0, v0, p1, v1), max_accel, weights, obstacles, alpha)| Problem {
            steps,
            dt: horizon / steps as f64,
            start: [p0, v0].into(),
            goal: [p1, v1].into(),
            max_accel,
            weights,
            obstacles,
            alpha,
            ..Problem::seed()
        })
}

/// ln(1 + e^{αz})/α, written independently of plan's `cost::softplus`.
fn softplus(alpha: f64, z: f64) -> f64 {
    let t = alpha * z;
    if t > 0.0 { (t + (-t).exp().ln_1p()) / alpha } else { t.exp().ln_1p() / alpha }
}

/// The four weighted terms of J, from the README's formula.
fn reference_cost(p: &Problem, z: &[f64]) -> [f64; 4] {
    let n = p.steps;
    let x = |k: usize| &z[6 * k..6 * k + 4];
    let u = |k: usize| &z[6 * k + 4..6 * k + 6];
    let sq = |v: &[f64]| v.iter().map(|c| c * c).sum::<f64>();
    let control: f64 = (0..n).map(|k| sq(u(k))).sum();
    let smoothness: f64 = (1..n).map(|k| sq(&[u(k)[0] - u(k - 1)[0], u(k)[1] - u(k - 1)[1]])).sum();
    let xn = x(n);
    let g = p.goal.as_flattened();
    let terminal = sq(&[xn[0] - g[0], xn[1] - g[1], xn[2] - g[2], xn[3] - g[3]]);
    let mut obstacle = 0.0;
    for k in 1..=n {
        let q = x(k);
        for r in &p.obstacles {
            let a = p.alpha;
            obstacle += softplus(a, q[0] - r.min[0])
                * softplus(a, r.max[0] - q[0])
                * softplus(a, q[1] - r.min[1])
                * softplus(a, r.max[1] - q[1]);
        }
    }
    let w = &p.weights;
    [w.control * control, w.smoothness * smoothness, w.terminal * terminal, w.obstacle * obstacle]
}

/// x_{k+1} = A x_k + B u_k with the README's A and B, written out (independent of
/// `plan::model::dynamics`).
fn plain_step(dt: f64, x: &[f64; 4], u: &[f64; 2]) -> [f64; 4] {
    let h = 0.5 * dt * dt;
    [x[0] + dt * x[2] + h * u[0], x[1] + dt * x[3] + h * u[1], x[2] + dt * u[0], x[3] + dt * u[1]]
}

/// d/dz ln(1 + e^{αz})/α = 1/(1 + e^{−αz}), the logistic function, in its two stable forms.
fn logistic(alpha: f64, z: f64) -> f64 {
    let t = alpha * z;
    if t >= 0.0 { 1.0 / (1.0 + (-t).exp()) } else { t.exp() / (1.0 + t.exp()) }
}

/// ∇J from the README's formula, by hand (independent of `plan::model::cost::gradient`).
fn reference_gradient(p: &Problem, z: &[f64]) -> Vec<f64> {
    let n = p.steps;
    let w = &p.weights;
    let mut g = vec![0.0; z.len()];
    for k in 0..n {
        for c in 0..2 {
            let i = 6 * k + 4 + c;
            g[i] += 2.0 * w.control * z[i];
            if k + 1 < n {
                let d = z[i + 6] - z[i];
                g[i + 6] += 2.0 * w.smoothness * d;
                g[i] -= 2.0 * w.smoothness * d;
            }
        }
    }
    for c in 0..4 {
        g[6 * n + c] += 2.0 * w.terminal * (z[6 * n + c] - p.goal.as_flattened()[c]);
    }
    let a = p.alpha;
    for k in 1..=n {
        let (px, py) = (z[6 * k], z[6 * k + 1]);
        for r in &p.obstacles {
            let (sx0, sx1, sy0, sy1) = (
                softplus(a, px - r.min[0]),
                softplus(a, r.max[0] - px),
                softplus(a, py - r.min[1]),
                softplus(a, r.max[1] - py),
            );
            let dx = logistic(a, px - r.min[0]) * sx1 - sx0 * logistic(a, r.max[0] - px);
            let dy = logistic(a, py - r.min[1]) * sy1 - sy0 * logistic(a, r.max[1] - py);
            g[6 * k] += w.obstacle * dx * sy0 * sy1;
            g[6 * k + 1] += w.obstacle * sx0 * sx1 * dy;
        }
    }
    g
}

/// How far a point is from satisfying the KKT conditions of
/// min J s.t. x_0 = start, x_{k+1} = A x_k + B u_k, −a_max ≤ u_k ≤ a_max,
/// with the equality multipliers recovered in the test, not taken from Ipopt: stationarity in
/// x_N, …, x_1 fixes them exactly by the backward recursion λ_N = −∇_{x_N}J,
/// λ_k = Aᵀλ_{k+1} − ∇_{x_k}J; then the reduced gradient r_k = ∇_{u_k}J − Bᵀλ_{k+1} must vanish
/// where a control is free and equal the bound multiplier (r ≤ 0 at the upper bound, r ≥ 0 at
/// the lower one) where it is active. Both measures are relative to 1 + max|∇J|.
#[derive(Debug, Clone, Copy, Default)]
struct Kkt {
    /// max |r| over the controls whose r does not fit a bound multiplier (free controls).
    stationarity: f64,
    /// max |r|·(a_max − |u|) over the controls whose r fits the nearer bound's multiplier.
    complementarity: f64,
    /// Controls within 1e-7 of a bound with a fitting multiplier (for the statistics).
    active: usize,
}

/// The tolerances of the KKT check for a problem, relative to 1 + max|∇J|.
///
/// Ipopt stops when its *scaled* problem is stationary to `tol` (1e-8); unscaled, every
/// variable's dual infeasibility is then ~1e-6 (1.8e-6 on the case recorded in
/// proptest-regressions/solve_cleanly.txt), and plan clips controls onto their bounds and
/// re-rolls the states afterwards. The backward recursion above puts every state row's residual
/// e onto the controls: the error in r_k is Σ_m Bᵀ(Aᵀ)^m e_{k+1+m}, and per axis
/// Bᵀ(Aᵀ)^m = [dt²/2 + m·dt², dt], so a per-variable residual ε becomes at most ε·amp with
/// amp = 1 + N·(dt²/2 + dt) + dt²·N(N−1)/2 (55 at N = 37, dt = 0.26; 1 300 at N = 200,
/// dt = 0.25). The stationarity bound is therefore `KKT_EPSILON`·amp (never below 1e-4), and
/// complementarity r·(a_max − |u|) that times the largest gap 2·a_max. A point that is feasible
/// but not optimal is O(1e-2) or more on the seed
/// (`kkt_check_rejects_a_feasible_point_that_is_not_optimal`), where the bound is 1.9e-4.
fn kkt_tolerances(p: &Problem) -> (f64, f64) {
    let (n, dt) = (p.steps as f64, p.dt);
    let amp = 1.0 + n * (0.5 * dt * dt + dt) + dt * dt * n * (n - 1.0) / 2.0;
    let stationarity = (KKT_EPSILON * amp).max(1e-4);
    let widest_gap = 2.0 * p.max_accel.iter().fold(1.0f64, |m, a| m.max(*a));
    (stationarity, stationarity * widest_gap)
}

/// The per-variable residual the KKT check allows before the recursion's amplification: five
/// times the 1.8e-6 measured on the recorded case (the margin covers plan's re-roll).
const KKT_EPSILON: f64 = 1e-5;

fn kkt_residual(p: &Problem, z: &[f64]) -> Kkt {
    let n = p.steps;
    let dt = p.dt;
    let g = reference_gradient(p, z);
    let scale = 1.0 + g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // λ_k for k = 1..=N (index k), by the backward recursion.
    let mut lambda = vec![[0.0f64; 4]; n + 1];
    for c in 0..4 {
        lambda[n][c] = -g[6 * n + c];
    }
    for k in (1..n).rev() {
        let l = lambda[k + 1];
        let at_l = [l[0], l[1], dt * l[0] + l[2], dt * l[1] + l[3]];
        for c in 0..4 {
            lambda[k][c] = at_l[c] - g[6 * k + c];
        }
    }
    let mut kkt = Kkt::default();
    for k in 0..n {
        let l = lambda[k + 1];
        let bt_l = [0.5 * dt * dt * l[0] + dt * l[2], 0.5 * dt * dt * l[1] + dt * l[3]];
        for c in 0..2 {
            let u = z[6 * k + 4 + c];
            let r = (g[6 * k + 4 + c] - bt_l[c]) / scale;
            let gap = (p.max_accel[c] - u.abs()).max(0.0);
            // r is the multiplier of the nearer bound when its sign fits that bound (r ≤ 0 at
            // the upper, r ≥ 0 at the lower): then complementarity r·gap must vanish; otherwise
            // the control is free and r itself must vanish.
            let fits_bound = if u > 0.0 { r <= 0.0 } else { r >= 0.0 };
            if fits_bound {
                kkt.complementarity = kkt.complementarity.max(r.abs() * gap);
                if gap <= 10.0 * IPOPT_BOUND_RELAX * p.max_accel[c].max(1.0) {
                    kkt.active += 1;
                }
            } else {
                kkt.stationarity = kkt.stationarity.max(r.abs());
            }
        }
    }
    kkt
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * (1.0 + a.abs().max(b.abs()))
}

/// Ipopt's default `bound_relax_factor`: it relaxes each bound by this times max(1, |bound|) and,
/// with `honor_original_bounds = yes`, clips the final iterate back into the original bounds.
const IPOPT_BOUND_RELAX: f64 = 1e-8;

/// How strictly a converged solution is checked.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Strictness {
    /// The dynamics to 1e-9 everywhere (what plan guarantees since fa289c2).
    Exact,
    /// The dynamics to 1e-9 except at intervals whose control sits on its bound, where Ipopt's
    /// clipping is allowed: |x_{k+1} − A x_k − B u_k| up to max(dt, dt²/2)·1e-8·max(1, a_max)
    /// (what plan gave before fa289c2; kept for `clipped_problem_meets_the_relaxed_properties`).
    AllowBoundClipping,
}

/// What the converged cases looked like, for the printed statistics.
#[derive(Debug, Default)]
struct Stats {
    statuses: BTreeMap<&'static str, usize>,
    solves: usize,
    /// Converged cases whose dynamics residual exceeds 1e-9 somewhere.
    over_1e9: usize,
    worst_at_active_bound: f64,
    worst_elsewhere: f64,
    worst_objective_rel: f64,
    worst_stationarity: f64,
    active_controls: usize,
    worst_complementarity: f64,
}

/// Checks one solve and returns its status.
fn check_solution(
    p: &Problem,
    solution: &Solution,
    mode: Strictness,
    stats: &mut Stats,
) -> Result<SolveStatus, TestCaseError> {
    let status = solution.outcome.status;
    prop_assert!(!matches!(status, SolveStatus::Unknown(_)), "unknown Ipopt status {status:?}");
    let z = &solution.trajectory.z;
    prop_assert_eq!(z.len(), 6 * p.steps + 4);
    prop_assert_eq!(solution.trajectory.steps, p.steps);
    if !status.converged() {
        return Ok(status);
    }
    for (i, v) in z.iter().enumerate() {
        prop_assert!(v.is_finite(), "z[{}] = {} in a converged trajectory", i, v);
    }
    let stages = solution.trajectory.stages::<2>();
    let x0 = stages.state(0);
    let x0 = x0.as_flattened();
    for c in 0..4 {
        prop_assert!(
            (x0[c] - p.start.as_flattened()[c]).abs() <= 1e-9,
            "x_0[{}] = {} but start is {}",
            c,
            x0[c],
            p.start.as_flattened()[c]
        );
    }
    let mut any_active = false;
    let mut worst = 0.0f64;
    for k in 0..p.steps {
        let u = stages.control(k);
        for c in 0..2 {
            prop_assert!(u[c].abs() <= p.max_accel[c] + 1e-9, "|u_{}[{}]| = {} > {}", k, c, u[c].abs(), p.max_accel[c]);
        }
        let bound_scale = p.max_accel[0].max(p.max_accel[1]).max(1.0);
        let active = (0..2).any(|c| p.max_accel[c] - u[c].abs() <= 2.0 * IPOPT_BOUND_RELAX * bound_scale);
        any_active |= active;
        let tolerance = match mode {
            Strictness::AllowBoundClipping if active => {
                1e-9 + 1.5 * p.dt.max(0.5 * p.dt * p.dt) * IPOPT_BOUND_RELAX * bound_scale
            }
            _ => 1e-9,
        };
        let predicted = plain_step(p.dt, &stages.state(k).as_flattened().try_into().unwrap(), &u);
        let next = stages.state(k + 1);
        let next = next.as_flattened();
        for c in 0..4 {
            let r = (next[c] - predicted[c]).abs();
            worst = worst.max(r);
            if active {
                stats.worst_at_active_bound = stats.worst_at_active_bound.max(r);
            } else {
                stats.worst_elsewhere = stats.worst_elsewhere.max(r);
            }
            prop_assert!(
                r <= tolerance,
                "dynamics violated at k = {} (control {:?}, bounds {:?}), component {}: x_k+1 = {} but A x_k + B u_k = {} (|diff| {:e} > {:e})",
                k,
                u,
                p.max_accel,
                c,
                next[c],
                predicted[c],
                r,
                tolerance
            );
        }
    }
    if worst > 1e-9 {
        stats.over_1e9 += 1;
    }
    let t = &solution.cost_terms;
    for v in [t.control, t.smoothness, t.terminal, t.obstacle] {
        prop_assert!(v.is_finite() && v >= 0.0, "cost term {} in {:?}", v, t);
    }
    let reference = reference_cost(p, z);
    for (name, ours, theirs) in [
        ("control", t.control, reference[0]),
        ("smoothness", t.smoothness, reference[1]),
        ("terminal", t.terminal, reference[2]),
        ("obstacle", t.obstacle, reference[3]),
    ] {
        prop_assert!(close(ours, theirs, 1e-9), "{} term {} differs from the README formula's {}", name, ours, theirs);
    }
    let objective = solution.outcome.objective;
    let rel = (t.total() - objective).abs() / (1.0 + t.total().abs().max(objective.abs()));
    stats.worst_objective_rel = stats.worst_objective_rel.max(rel);
    // With a control on its bound, plan re-rolls the states from Ipopt's clipped controls
    // (strategy::solve::make_exactly_feasible), which moves the states by up to ~T²/2·1e-8·a_max and J off
    // Ipopt's objective (up to 1.3e-6 relative over the 3000 ignored cases).
    let allowed = if any_active { 1e-5 } else { 1e-9 };
    prop_assert!(
        rel <= allowed,
        "cost {} differs from Ipopt's objective {} (rel {:e} > {:e})",
        t.total(),
        objective,
        rel,
        allowed
    );
    let kkt = kkt_residual(p, z);
    let (stationarity_tol, complementarity_tol) = kkt_tolerances(p);
    stats.worst_stationarity = stats.worst_stationarity.max(kkt.stationarity);
    stats.active_controls += kkt.active;
    stats.worst_complementarity = stats.worst_complementarity.max(kkt.complementarity);
    prop_assert!(
        kkt.stationarity <= stationarity_tol && kkt.complementarity <= complementarity_tol,
        "not a KKT point: {:?} (tolerances {:e}, {:e} for N = {}, dt = {})",
        kkt,
        stationarity_tol,
        complementarity_tol,
        p.steps,
        p.dt
    );
    Ok(status)
}

fn run_solver_properties(
    cases: u32,
    max_steps: usize,
    seed: u64,
    regressions: &'static str,
    mode: Strictness,
    extra: &[(String, OptionValue)],
) {
    let stats = RefCell::new(Stats::default());
    let started = Instant::now();
    let mut runner = runner(cases, seed, regressions);
    let request = SolveRequest { extra_options: extra, ..Default::default() };
    let result = runner.run(&problem(max_steps), |p| {
        let mut stats = stats.borrow_mut();
        stats.solves += 1;
        let solution =
            solve_once(&p, &request).map_err(|e| TestCaseError::fail(format!("solve returned an error: {e}")))?;
        let status = check_solution(&p, &solution, mode, &mut stats)?;
        *stats.statuses.entry(status.name()).or_default() += 1;
        Ok(())
    });
    let elapsed = started.elapsed().as_secs_f64();
    let stats = stats.into_inner();
    let converged = stats.statuses.get("optimal").copied().unwrap_or(0);
    eprintln!(
        "solver properties: {cases} cases (N 2..={max_steps}, seed {seed}, {mode:?}, extra options {extra:?}): \
         {} solves in {elapsed:.1} s; converged {converged}; statuses {:?}; converged with a dynamics residual \
         > 1e-9: {}; worst residual at an active bound {:e}, elsewhere {:e}; worst |cost − objective| rel {:e}; \
         worst KKT stationarity {:e}, complementarity {:e} ({} controls at a bound)",
        stats.solves,
        stats.statuses,
        stats.over_1e9,
        stats.worst_at_active_bound,
        stats.worst_elsewhere,
        stats.worst_objective_rel,
        stats.worst_stationarity,
        stats.worst_complementarity,
        stats.active_controls
    );
    if let Err(e) = result {
        panic!("seed {seed}: {e}\n(the failing case is recorded in {regressions}; commit it as a regression case)");
    }
    // Almost every random instance converges; a large drop is a regression worth a look.
    assert!(
        converged * 10 >= cases as usize * 9,
        "only {converged} of {cases} random problems converged: {:?}",
        stats.statuses
    );
}

#[test]
fn random_valid_problems_solve_cleanly() {
    run_solver_properties(300, 60, 7, regressions!("solve_cleanly"), Strictness::Exact, &[]);
}

#[test]
#[ignore = "slow: 3000 solves with N up to 200; run with --release -- --ignored"]
fn random_valid_problems_solve_cleanly_3000() {
    run_solver_properties(3000, 200, 11, regressions!("solve_cleanly"), Strictness::Exact, &[]);
}

/// The fixed seeds draw the same cases every run; this one draws new ones each time (the seed
/// is the clock's nanoseconds, or `PLAN_PROPTEST_SEED`), prints the seed first, and names it in
/// the failure, so a failure reproduces with
/// `PLAN_PROPTEST_SEED=<seed> cargo test --release --test suite -- --ignored properties::random_valid_problems_solve_cleanly_with`.
#[test]
#[ignore = "slow: 1000 solves with N up to 200 from a new seed each run; run with --release -- --ignored"]
fn random_valid_problems_solve_cleanly_with_a_rotating_seed() {
    let seed = match std::env::var("PLAN_PROPTEST_SEED") {
        Ok(text) => text
            .trim()
            .parse::<u64>()
            .unwrap_or_else(|_| panic!("PLAN_PROPTEST_SEED={text} is not an unsigned integer")),
        Err(_) => {
            let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64;
            nanos | (1 << 40) // never one of the small fixed seeds
        }
    };
    eprintln!("rotating seed: PLAN_PROPTEST_SEED={seed}");
    run_solver_properties(1000, 200, seed, regressions!("solve_cleanly"), Strictness::Exact, &[]);
}

#[test]
fn random_valid_problems_meet_every_property_to_1e9_without_bound_relaxation() {
    // With Ipopt's bound relaxation off, nothing is clipped after convergence and the dynamics
    // and the objective hold to 1e-9 everywhere: the clipping is the only source of the error.
    let extra = [("bound_relax_factor".to_string(), OptionValue::Num(0.0))];
    run_solver_properties(60, 60, 5, regressions!("without_bound_relaxation"), Strictness::Exact, &extra);
}

/// Random valid problems with random hard limits (`limits.max_velocity`, `max_speed`,
/// `max_accel_norm`, each present one time in two, 0.5..5), the start velocity scaled into them,
/// solved by either formulation (single shooting one time in two):
/// every converged solution keeps x_0 = start and the dynamics to 1e-9, keeps every limit on its
/// exact path to 1e-6 relative (per-axis velocity and speed at the knots, where the continuous
/// path's maxima are; the controls for the accelerations), its cost terms equal the independent
/// J, and plan's own report of the limits (`limit_reports`) agrees and says they hold. (No KKT
/// check: the limits' multipliers are not recovered here; `tests/suite/casadi_oracles.rs` checks two
/// limited optima against CasADi instead.)
fn limited_problem(max_steps: usize) -> impl Strategy<Value = Problem> {
    let limit = || prop::option::of(0.5..5.0f64);
    let limits = (prop::option::of(prop::array::uniform2(0.5..5.0f64)), limit(), limit());
    (problem(max_steps), limits, any::<bool>()).prop_map(
        |(mut p, (max_velocity, max_speed, max_accel_norm), single_shooting)| {
            p.limits = Limits { max_velocity, max_speed, max_accel_norm, max_jerk: None };
            if single_shooting {
                p.formulation = plan::model::problem::Formulation::SingleShooting;
            }
            let v = p.start[1];
            let mut scale = 1.0f64;
            if let Some(b) = max_velocity {
                scale = scale.min(b[0] / v[0].abs().max(1e-300)).min(b[1] / v[1].abs().max(1e-300));
            }
            if let Some(s) = max_speed {
                scale = scale.min(s / v[0].hypot(v[1]).max(1e-300));
            }
            if scale < 1.0 {
                p.start[1][0] *= 0.99 * scale;
                p.start[1][1] *= 0.99 * scale;
            }
            p
        },
    )
}

#[test]
fn random_problems_with_limits_keep_them_on_the_exact_path() {
    let counts: RefCell<BTreeMap<&'static str, usize>> = RefCell::new(BTreeMap::new());
    let cases = 120;
    let mut runner = runner(cases, 13, regressions!("limits"));
    let result = runner.run(&limited_problem(40), |p| {
        let solution = solve_once(&p, &SolveRequest::default())
            .map_err(|e| TestCaseError::fail(format!("solve returned an error: {e}")))?;
        let status = solution.outcome.status;
        prop_assert!(!matches!(status, SolveStatus::Unknown(_)), "unknown Ipopt status {status:?}");
        *counts.borrow_mut().entry(status.name()).or_default() += 1;
        if !status.converged() {
            return Ok(());
        }
        let z = &solution.trajectory.z;
        let (state, control) = (|k: usize| &z[6 * k..6 * k + 4], |k: usize| &z[6 * k + 4..6 * k + 6]);
        prop_assert_eq!(state(0), p.start.as_flattened());
        let l = p.limits;
        let over = |value: f64, bound: f64| value > bound * (1.0 + 1e-6);
        for k in 0..=p.steps {
            let x = state(k);
            if k < p.steps {
                let u = control(k);
                let next = plain_step(p.dt, &[x[0], x[1], x[2], x[3]], &[u[0], u[1]]);
                for i in 0..4 {
                    prop_assert!((state(k + 1)[i] - next[i]).abs() <= 1e-9 * (1.0 + next[i].abs()), "dynamics at {k}");
                }
                for c in 0..2 {
                    prop_assert!(u[c].abs() <= p.max_accel[c], "|u_{k}[{c}]| = {} > {}", u[c].abs(), p.max_accel[c]);
                }
                if let Some(a) = l.max_accel_norm {
                    prop_assert!(!over(u[0].hypot(u[1]), a), "|u_{k}| = {} > {a}", u[0].hypot(u[1]));
                }
            }
            if let Some(b) = l.max_velocity {
                for i in 0..2 {
                    prop_assert!(!over(x[2 + i].abs(), b[i]), "|v_{k}[{i}]| = {} > {}", x[2 + i].abs(), b[i]);
                }
            }
            if let Some(s) = l.max_speed {
                prop_assert!(!over(x[2].hypot(x[3]), s), "|v_{k}| = {} > {s}", x[2].hypot(x[3]));
            }
        }
        let reference = reference_cost(&p, z);
        let ours = solution.cost_terms;
        for (name, a, b) in [
            ("control", ours.control, reference[0]),
            ("smoothness", ours.smoothness, reference[1]),
            ("terminal", ours.terminal, reference[2]),
            ("obstacle", ours.obstacle, reference[3]),
        ] {
            prop_assert!(close(a, b, 1e-9), "cost term {name}: {a} vs {b}");
        }
        for r in limit_reports(p.max_accel, &p.limits, &solution.trajectory) {
            prop_assert!(r.held(), "plan reports {} not held: {r:?}", r.name);
            if r.name != "max_accel" && r.fraction >= 1.0 - 1e-4 {
                *counts.borrow_mut().entry(r.name).or_default() += 1;
            }
        }
        Ok(())
    });
    let counts = counts.into_inner();
    eprintln!("limited problems: {cases} cases: statuses and active limits {counts:?}");
    if let Err(e) = result {
        panic!("{e}\n(the failing case is recorded in tests/proptest-regressions/limits.txt; commit it)");
    }
    let converged = counts.get("optimal").copied().unwrap_or(0);
    assert!(converged * 10 >= cases as usize * 8, "only {converged} of {cases} limited problems converged: {counts:?}");
    // Not vacuous: each limit is active at the optimum of a good share of the cases.
    for name in ["max_velocity", "max_speed", "max_accel_norm"] {
        let active = counts.get(name).copied().unwrap_or(0);
        assert!(active * 10 >= cases as usize, "{name} active in only {active} of {cases} cases: {counts:?}");
    }
}

/// The shrunk case proptest found (seed 7): a 1 s horizon whose x-acceleration runs into its
/// bound of 3.38 m/s², with only the terminal weight.
fn clipped_problem() -> Problem {
    Problem {
        steps: 23,
        dt: 1.0 / 23.0,
        start: [[0.0; 2]; 2].into(),
        goal: [[0.0, 0.0], [-1.8563447896518592, 0.0]].into(),
        max_accel: [3.3816272946465737, 0.5],
        weights: Weights {
            control: 0.0,
            smoothness: 0.0,
            terminal: 434.35049404091586,
            obstacle: 0.0,
            scale: CostScale::PerStep,
        },
        obstacles: vec![Rect { min: [-0.1, -0.1], max: [0.1, 0.1] }],
        alpha: 1.0,
        ..Problem::seed()
    }
}

#[test]
fn clipped_problem_meets_the_relaxed_properties() {
    let p = clipped_problem();
    let solution = solve_once(&p, &Default::default()).unwrap();
    assert!(solution.outcome.status.converged());
    check_solution(&p, &solution, Strictness::AllowBoundClipping, &mut Stats::default()).unwrap();
}

#[test]
fn clipped_problem_meets_the_dynamics_to_1e9() {
    let p = clipped_problem();
    let solution = solve_once(&p, &Default::default()).unwrap();
    assert!(solution.outcome.status.converged());
    if let Err(e) = check_solution(&p, &solution, Strictness::Exact, &mut Stats::default()) {
        panic!("{e}");
    }
}

/// The negative control of the KKT check: the seed's solution passes; the same solution with one
/// free control moved by 0.01 m/s² and the states rolled out again (feasible, not optimal) fails.
#[test]
fn kkt_check_rejects_a_feasible_point_that_is_not_optimal() {
    let p = Problem::seed();
    let solution = solve_once(&p, &Default::default()).unwrap();
    assert!(solution.outcome.status.converged());
    let mut z = solution.trajectory.z.clone();
    let real = kkt_residual(&p, &z);
    let (stationarity_tol, complementarity_tol) = kkt_tolerances(&p);
    eprintln!("seed solution: {real:?} (tolerances {stationarity_tol:e}, {complementarity_tol:e})");
    assert!(real.stationarity <= stationarity_tol && real.complementarity <= complementarity_tol, "{real:?}");
    let k = (0..p.steps).find(|&k| z[6 * k + 4].abs() < p.max_accel[0] - 0.1).expect("a free control");
    z[6 * k + 4] += 0.01;
    for j in 0..p.steps {
        let x = [z[6 * j], z[6 * j + 1], z[6 * j + 2], z[6 * j + 3]];
        let next = plain_step(p.dt, &x, &[z[6 * j + 4], z[6 * j + 5]]);
        z[6 * (j + 1)..6 * (j + 1) + 4].copy_from_slice(&next);
    }
    let moved = kkt_residual(&p, &z);
    eprintln!("u_{k} moved by 0.01: {moved:?}");
    assert!(moved.stationarity > 50.0 * stationarity_tol, "the KKT check accepted a non-optimal point: {moved:?}");
}

// ---------------------------------------------------------------------------------------------
// 2. Random single-key mutations of valid config documents.
// ---------------------------------------------------------------------------------------------

/// Dotted keys of a full valid config (tables, values and array elements).
const KEYS: &[&str] = &[
    "horizon",
    "horizon.steps",
    "horizon.dt",
    "start",
    "start.position",
    "start.position.0",
    "start.velocity",
    "goal",
    "goal.position",
    "goal.position.1",
    "goal.velocity",
    "goal.tolerance",
    "limits",
    "limits.max_accel",
    "limits.max_velocity",
    "limits.max_velocity.1",
    "limits.max_speed",
    "limits.max_accel_norm",
    "weights",
    "weights.control",
    "weights.smoothness",
    "weights.terminal",
    "weights.obstacle",
    "obstacles",
    "obstacles.0",
    "obstacles.0.min",
    "obstacles.0.max",
    "obstacles.0.max.1",
    "obstacles.1",
    "penalty",
    "penalty.alpha",
    "penalty.samples_per_step",
    "penalty.ensure_clearance",
    "initial_guess",
    "initial_guess.accel",
    "initial_guess.strategy",
    "solver",
    "solver.max_iter",
    "solver.tol",
    "solver.print_level",
    "solver.formulation",
    "solver.ipopt",
    "solver.ipopt.mu_strategy",
    "extra",
    "horizon.extra",
];

fn base_document(with_optional: bool) -> toml::Table {
    let text = crate::common::scenarios::seed_text();
    let mut table: toml::Table = text.parse().unwrap();
    if !with_optional {
        for key in ["penalty", "initial_guess", "solver"] {
            table.remove(key);
        }
    }
    table
}

/// Random TOML values: numbers at the edges, strings, booleans, dates, arrays and tables.
fn toml_value() -> impl Strategy<Value = toml::Value> {
    let leaf = prop_oneof![
        any::<i64>().prop_map(toml::Value::Integer),
        prop_oneof![Just(0i64), Just(1), Just(-1), Just(20), Just(100_000), Just(100_001), Just(i64::MAX)]
            .prop_map(toml::Value::Integer),
        any::<f64>().prop_map(toml::Value::Float),
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(0.0),
            Just(-0.0),
            Just(5e-324),
            Just(1e308),
            Just(0.25),
            Just(-3.0)
        ]
        .prop_map(toml::Value::Float),
        "[a-z_ -]{0,12}".prop_map(toml::Value::String),
        prop_oneof![Just("multi-start"), Just("bang-bang"), Just("single-shooting"), Just("a\nb"), Just("\0")]
            .prop_map(|s| toml::Value::String(s.to_string())),
        any::<bool>().prop_map(toml::Value::Boolean),
        Just(toml::Value::Datetime("1979-05-27T07:32:00Z".parse().unwrap())),
    ];
    leaf.prop_recursive(3, 16, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(toml::Value::Array),
            prop::collection::btree_map("[a-z_]{1,8}", inner, 0..3)
                .prop_map(|m| toml::Value::Table(m.into_iter().collect())),
        ]
    })
}

#[derive(Debug, Clone)]
enum Mutation {
    Set(toml::Value),
    Remove,
    Rename(String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => toml_value().prop_map(Mutation::Set),
        2 => Just(Mutation::Remove),
        1 => "[a-z_]{1,10}".prop_map(Mutation::Rename),
    ]
}

/// Applies one mutation at a dotted key, creating tables on the way; false if the path does not
/// lead anywhere (e.g. through a number).
fn mutate(root: &mut toml::Table, key: &str, m: &Mutation) -> bool {
    let parts: Vec<&str> = key.split('.').collect();
    let mut owned = toml::Value::Table(std::mem::take(root));
    let ok = mutate_at(&mut owned, &parts, m);
    if let toml::Value::Table(t) = owned {
        *root = t;
    }
    ok
}

fn mutate_at(node: &mut toml::Value, parts: &[&str], m: &Mutation) -> bool {
    let (first, rest) = parts.split_first().unwrap();
    if !rest.is_empty() {
        let child = match node {
            toml::Value::Table(t) => {
                Some(t.entry(first.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new())))
            }
            toml::Value::Array(a) => first.parse::<usize>().ok().and_then(|i| a.get_mut(i)),
            _ => None,
        };
        return child.is_some_and(|c| mutate_at(c, rest, m));
    }
    match (node, m) {
        (toml::Value::Table(t), Mutation::Set(v)) => {
            t.insert(first.to_string(), v.clone());
            true
        }
        (toml::Value::Table(t), Mutation::Remove) => t.remove(*first).is_some(),
        (toml::Value::Table(t), Mutation::Rename(to)) => match t.remove(*first) {
            Some(v) => {
                t.insert(to.clone(), v);
                true
            }
            None => false,
        },
        (toml::Value::Array(a), m) => match first.parse::<usize>() {
            Ok(i) if i < a.len() => {
                match m {
                    Mutation::Set(v) => a[i] = v.clone(),
                    _ => {
                        a.remove(i);
                    }
                }
                true
            }
            _ => false,
        },
        _ => false,
    }
}

#[test]
fn mutated_configs_are_accepted_or_rejected_with_typed_errors() {
    let verdicts: RefCell<BTreeMap<String, usize>> = RefCell::new(BTreeMap::new());
    let mut runner = runner(2000, 3, regressions!("mutated_configs"));
    let strategy = (any::<bool>(), prop::sample::select(KEYS), mutation());
    let result = runner.run(&strategy, |(with_optional, key, m)| {
        // In the file.
        let mut doc = base_document(with_optional);
        if mutate(&mut doc, key, &m)
            && let Ok(text) = toml::to_string(&doc)
        {
            let v = check::check_case(&text, &[]);
            *verdicts.borrow_mut().entry(format!("file {v:?}")).or_default() += 1;
        }
        // The same change as a --set over the unchanged document.
        if let Mutation::Set(value) = &m {
            let text = toml::to_string(&base_document(with_optional)).unwrap();
            let arg = format!("{key}={value}");
            let v = check::check_case(&text, &[&arg]);
            *verdicts.borrow_mut().entry(format!("--set {v:?}")).or_default() += 1;
        }
        Ok(())
    });
    let verdicts = verdicts.into_inner();
    eprintln!("config mutations: {verdicts:?}");
    if let Err(e) = result {
        panic!("{e}");
    }
    // Both layers were reached with both outcomes.
    for needed in ["file Accepted", "--set Accepted", "file Rejected(\"Invalid\")", "file Rejected(\"Schema\")"] {
        assert!(verdicts.contains_key(needed), "no mutation ended in {needed}: {verdicts:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// 3. Random valid 3D problems through the solver (issue 11).
// ---------------------------------------------------------------------------------------------

/// A random 3D problem: start and goal in a 20 m cube with velocities up to 2 m/s, 0–4 boxes,
/// weights including 0, either cost scale, per-axis |a| bounds 0.5..5, α in 1..30, N from 2,
/// T = N·dt in 1..10 s.
fn spatial_problem(max_steps: usize) -> impl Strategy<Value = plan::model::problem::Problem<3>> {
    use plan::model::aabb::Aabb;
    let cube = || prop::array::uniform3(-10.0..10.0f64);
    let velocity = || prop::array::uniform3(-2.0..2.0f64);
    let boxes = prop::collection::vec(
        (cube(), prop::array::uniform3(0.1..3.0f64)).prop_map(|(c, h)| Aabb {
            min: std::array::from_fn(|i| c[i] - h[i]),
            max: std::array::from_fn(|i| c[i] + h[i]),
        }),
        0..=4,
    );
    let weights = (weight(0.0..1.0), weight(0.0..2.0), weight(0.0..1000.0), weight(0.0..1000.0), any::<bool>())
        .prop_map(|(control, smoothness, terminal, obstacle, per_second)| Weights {
            control,
            smoothness,
            terminal,
            obstacle,
            scale: if per_second { CostScale::PerSecond } else { CostScale::PerStep },
        });
    (
        (2..=max_steps, 1.0..10.0f64),
        (cube(), velocity(), cube(), velocity()),
        prop::array::uniform3(0.5..5.0f64),
        weights,
        boxes,
        1.0..30.0f64,
    )
        .prop_map(|((steps, horizon), (p0, v0, p1, v1), max_accel, weights, obstacles, alpha)| {
            plan::model::problem::Problem {
                start: [p0, v0].into(),
                goal: [p1, v1].into(),
                max_accel,
                weights,
                obstacles,
                alpha,
                guess_accel: max_accel.map(|a| a.min(1.5)),
                ..plan::model::problem::Problem::<3>::at_rest(steps, horizon / steps as f64, p0, p1, 1.0)
            }
        })
}

/// J of a 3D problem from the README's formula (3-vectors, the box penalty the product of six
/// softplus factors, `weights.scale` as written there), independent of `model::path_clearance`.
fn reference_spatial_cost(p: &plan::model::problem::Problem<3>, z: &[f64]) -> f64 {
    let n = p.steps;
    let pos = |k: usize| &z[9 * k..9 * k + 3];
    let vel = |k: usize| &z[9 * k + 3..9 * k + 6];
    let u = |k: usize| &z[9 * k + 6..9 * k + 9];
    let sq = |v: &[f64]| v.iter().map(|c| c * c).sum::<f64>();
    let diff = |a: &[f64], b: &[f64]| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x - y).collect() };
    let control: f64 = (0..n).map(|k| sq(u(k))).sum();
    let smoothness: f64 = (1..n).map(|k| sq(&diff(u(k), u(k - 1)))).sum();
    let terminal = sq(&diff(pos(n), &p.goal[0])) + sq(&diff(vel(n), &p.goal[1]));
    let mut obstacle = 0.0;
    for k in 1..=n {
        let q = pos(k);
        for b in &p.obstacles {
            obstacle += (0..3)
                .map(|i| softplus(p.alpha, q[i] - b.min[i]) * softplus(p.alpha, b.max[i] - q[i]))
                .product::<f64>();
        }
    }
    let w = &p.weights;
    let (wc, ws, wo) = match w.scale {
        CostScale::PerStep => (w.control, w.smoothness, w.obstacle),
        CostScale::PerSecond => (w.control * p.dt, w.smoothness / p.dt, w.obstacle * p.dt),
    };
    wc * control + ws * smoothness + w.terminal * terminal + wo * obstacle
}

/// The signed distance of `q` to box `b` (Euclidean outside, minus the depth inside), written
/// out independently of `Aabb::signed_distance`.
fn box_distance(b: &plan::model::aabb::Aabb<3>, q: [f64; 3]) -> f64 {
    let gaps: Vec<f64> = (0..3).map(|i| (b.min[i] - q[i]).max(q[i] - b.max[i])).collect();
    if gaps.iter().any(|&g| g > 0.0) {
        gaps.iter().map(|g| g.max(0.0).powi(2)).sum::<f64>().sqrt()
    } else {
        gaps.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }
}

/// Random 3D problems solved through `strategy::plan`: the solve ends with a
/// named status; a converged plan starts at the start state, keeps |a_i| ≤ max_accel_i,
/// satisfies the exact zero-order-hold dynamics to 1e-9, is finite, costs what the README's J
/// gives (1e-9 relative), and its exact path clearance is a minimum the path reaches: no sample
/// of the continuous path (200 per interval) is closer to a box, and the reported point is on
/// the path at the reported time, at the reported distance.
#[test]
fn random_3d_problems_solve_cleanly() {
    let mut runner = runner(80, 13, regressions!("solve_cleanly_3d"));
    let converged = RefCell::new(0usize);
    // How many converged cases had a control on its bound, and an exact clearance to check.
    let (at_bound, with_boxes) = (RefCell::new(0usize), RefCell::new(0usize));
    let result = runner.run(&spatial_problem(30), |p| {
        let plan = plan::strategy::plan(&p, &plan::strategy::SolveRequest::default())
            .map_err(|e| TestCaseError::fail(format!("strategy::plan returned an error: {e}")))?;
        let best = &plan.best().solution;
        prop_assert!(!matches!(best.outcome.status, SolveStatus::Unknown(_)), "{:?}", best.outcome.status);
        if !best.outcome.status.converged() {
            return Ok(());
        }
        *converged.borrow_mut() += 1;
        let z = &best.trajectory.z;
        prop_assert!(z.iter().all(|v| v.is_finite()), "a non-finite value");
        let start: Vec<f64> = p.start.as_flattened().to_vec();
        prop_assert_eq!(&z[..6], &start[..], "x_0 is not the start state");
        let (dt, h) = (p.dt, 0.5 * p.dt * p.dt);
        let on_bound = (0..p.steps).any(|k| (0..3).any(|i| z[9 * k + 6 + i].abs() >= p.max_accel[i] * (1.0 - 1e-9)));
        *at_bound.borrow_mut() += usize::from(on_bound);
        for k in 0..p.steps {
            let (x, u, next) = (&z[9 * k..9 * k + 6], &z[9 * k + 6..9 * k + 9], &z[9 * k + 9..9 * k + 15]);
            for i in 0..3 {
                prop_assert!(u[i].abs() <= p.max_accel[i], "u_{k}[{i}] = {} beyond {}", u[i], p.max_accel[i]);
                let want = [x[i] + dt * x[3 + i] + h * u[i], x[3 + i] + dt * u[i]];
                for (j, w) in want.iter().enumerate() {
                    let got = next[3 * j + i];
                    prop_assert!((got - w).abs() <= 1e-9 * (1.0 + w.abs()), "x_{}[{}]: {got} vs {w}", k + 1, 3 * j + i);
                }
            }
        }
        let reference = reference_spatial_cost(&p, z);
        let cost = plan.best().cost.total();
        prop_assert!(close(cost, reference, 1e-9), "cost {cost} vs the README's J {reference}");
        if let Some((distance, time, point)) = p.exact_path_clearance(z) {
            *with_boxes.borrow_mut() += 1;
            let at = |t: f64| -> [f64; 3] {
                let k = ((t / dt).floor() as usize).min(p.steps - 1);
                let tau = t - k as f64 * dt;
                std::array::from_fn(|i| z[9 * k + i] + z[9 * k + 3 + i] * tau + 0.5 * z[9 * k + 6 + i] * tau * tau)
            };
            let nearest = |q: [f64; 3]| p.obstacles.iter().map(|b| box_distance(b, q)).fold(f64::INFINITY, f64::min);
            let on_path = at(time);
            prop_assert!(
                (0..3).all(|i| (on_path[i] - point[i]).abs() <= 1e-9 * (1.0 + point[i].abs())),
                "{point:?} vs {on_path:?}"
            );
            prop_assert!(
                (nearest(point) - distance).abs() <= 1e-9,
                "distance at the point {} vs {distance}",
                nearest(point)
            );
            // The oracle, the test's own: the smallest distance over 200 samples per interval of
            // the exact path. It lies between the exact minimum and that plus the sampling gap
            // (the distance changes at most 1 m per metre flown; |v_k| + |a_k|·dt bounds the
            // speed on interval k), so both figures plan reports must lie in that band.
            let samples = 200 * p.steps;
            let mut sampled = f64::INFINITY;
            for s in 0..=samples {
                let d = nearest(at(s as f64 * p.steps as f64 * dt / samples as f64));
                prop_assert!(d >= distance - 1e-9, "a sample at {} m is closer than the exact minimum {distance}", d);
                sampled = sampled.min(d);
            }
            let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
            let speed = (0..p.steps)
                .map(|k| norm(&z[9 * k + 3..9 * k + 6]) + norm(&z[9 * k + 6..9 * k + 9]) * dt)
                .fold(0.0, f64::max);
            let gap = 0.5 * speed * p.steps as f64 * dt / samples as f64;
            for (what, reported) in [
                ("the plan's clearance", plan.best().path_clearance.unwrap_or(f64::INFINITY)),
                ("the exact path clearance", distance),
            ] {
                prop_assert!(
                    reported <= sampled + 1e-9 && reported >= sampled - gap - 1e-9,
                    "{what} {reported} vs the sampled {sampled} (gap {gap:e})"
                );
            }
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}\n(the failing case is recorded in tests/proptest-regressions/solve_cleanly_3d.txt)");
    }
    let (converged, at_bound, with_boxes) = (converged.into_inner(), at_bound.into_inner(), with_boxes.into_inner());
    eprintln!(
        "3D solver properties: 80 cases, {converged} converged, {at_bound} with a control on its bound, \
         {with_boxes} with boxes"
    );
    assert!(at_bound >= 8 && with_boxes >= 40, "the cases no longer reach the bounds or the boxes");
    assert!(converged * 10 >= 80 * 8, "only {converged} of 80 random 3D problems converged");
}

/// `spatial_problem` with random `limits.max_velocity` (per axis), `max_speed` and
/// `max_accel_norm`, each present half the time, the start velocity scaled inside them.
fn limited_spatial_problem(max_steps: usize) -> impl Strategy<Value = plan::model::problem::Problem<3>> {
    let limit = || prop::option::of(0.5..5.0f64);
    let limits = (prop::option::of(prop::array::uniform3(0.5..5.0f64)), limit(), limit());
    (spatial_problem(max_steps), limits).prop_map(|(mut p, (max_velocity, max_speed, max_accel_norm))| {
        p.limits = Limits { max_velocity, max_speed, max_accel_norm, max_jerk: None };
        let v = p.start[1];
        let mut scale = 1.0f64;
        if let Some(b) = max_velocity {
            scale = (0..3).fold(scale, |s, i| s.min(b[i] / v[i].abs().max(1e-300)));
        }
        if let Some(s) = max_speed {
            scale = scale.min(s / v.iter().map(|c| c * c).sum::<f64>().sqrt().max(1e-300));
        }
        if scale < 1.0 {
            p.start[1] = v.map(|c| c * 0.99 * scale);
        }
        p
    })
}

/// Random 3D problems with the hard limits through `strategy::plan`: every converged plan keeps
/// each limit on its exact path (velocity per axis and speed at the knots, where they peak on
/// each interval, and at 50 samples per interval; the acceleration norm per control, constant
/// on its interval, to rounding; the others 1e-6 relative, Ipopt's constraint tolerance), meets
/// the dynamics to 1e-9,
/// and each limit is active (within 1e-4 of its bound) in at least a tenth of the cases.
#[test]
fn random_3d_problems_with_limits_keep_them_on_the_exact_path() {
    let cases = 80;
    let mut runner = runner(cases, 17, regressions!("limits_3d"));
    let active: RefCell<BTreeMap<&'static str, usize>> = RefCell::new(BTreeMap::new());
    let converged = RefCell::new(0usize);
    let result = runner.run(&limited_spatial_problem(24), |p| {
        let plan = plan::strategy::plan(&p, &plan::strategy::SolveRequest::default())
            .map_err(|e| TestCaseError::fail(format!("strategy::plan returned an error: {e}")))?;
        let best = &plan.best().solution;
        if !best.outcome.status.converged() {
            return Ok(());
        }
        *converged.borrow_mut() += 1;
        let (z, dt, n) = (&best.trajectory.z, p.dt, p.steps);
        let norm = |v: &[f64]| v.iter().map(|c| c * c).sum::<f64>().sqrt();
        let tol = |bound: f64| bound * (1.0 + 1e-6);
        let mut peak = (0.0f64, [0.0f64; 3], 0.0f64);
        for k in 0..n {
            let (x, u) = (&z[9 * k..9 * k + 6], &z[9 * k + 6..9 * k + 9]);
            let next = &z[9 * k + 9..9 * k + 15];
            for i in 0..3 {
                let w = [x[i] + dt * x[3 + i] + 0.5 * dt * dt * u[i], x[3 + i] + dt * u[i]];
                prop_assert!((next[i] - w[0]).abs() <= 1e-9 * (1.0 + w[0].abs()), "dynamics p at {k}");
                prop_assert!((next[3 + i] - w[1]).abs() <= 1e-9 * (1.0 + w[1].abs()), "dynamics v at {k}");
            }
            peak.2 = peak.2.max(norm(u));
            if let Some(a) = p.limits.max_accel_norm {
                // Projected onto the ball by plan: exact up to the rounding of the scaling.
                prop_assert!(
                    norm(u) <= a * (1.0 + 4.0 * f64::EPSILON),
                    "|u_{k}| = {} beyond max_accel_norm {a}",
                    norm(u)
                );
            }
            for s in 0..=50 {
                let tau = dt * s as f64 / 50.0;
                let v: [f64; 3] = std::array::from_fn(|i| x[3 + i] + u[i] * tau);
                if k == 0 && s == 0 {
                    continue; // the start velocity is given, not planned
                }
                peak.0 = peak.0.max(norm(&v));
                for i in 0..3 {
                    peak.1[i] = peak.1[i].max(v[i].abs());
                }
                if let Some(b) = p.limits.max_velocity {
                    for i in 0..3 {
                        prop_assert!(
                            v[i].abs() <= tol(b[i]),
                            "|v_{i}| = {} at t = {} beyond {}",
                            v[i],
                            k as f64 * dt + tau,
                            b[i]
                        );
                    }
                }
                if let Some(smax) = p.limits.max_speed {
                    prop_assert!(
                        norm(&v) <= tol(smax),
                        "|v| = {} at t = {} beyond {smax}",
                        norm(&v),
                        k as f64 * dt + tau
                    );
                }
            }
        }
        let mut active = active.borrow_mut();
        if let Some(b) = p.limits.max_velocity
            && (0..3).any(|i| peak.1[i] >= b[i] * (1.0 - 1e-4))
        {
            *active.entry("max_velocity").or_default() += 1;
        }
        if p.limits.max_speed.is_some_and(|s| peak.0 >= s * (1.0 - 1e-4)) {
            *active.entry("max_speed").or_default() += 1;
        }
        if p.limits.max_accel_norm.is_some_and(|a| peak.2 >= a * (1.0 - 1e-4)) {
            *active.entry("max_accel_norm").or_default() += 1;
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}\n(the failing case is recorded in tests/proptest-regressions/limits_3d.txt)");
    }
    let (active, converged) = (active.into_inner(), converged.into_inner());
    eprintln!("3D limit properties: {cases} cases, {converged} converged, active {active:?}");
    assert!(converged * 10 >= cases as usize * 8, "only {converged} of {cases} converged");
    for name in ["max_velocity", "max_speed", "max_accel_norm"] {
        let hits = active.get(name).copied().unwrap_or(0);
        assert!(hits * 10 >= cases as usize, "{name} active in only {hits} of {cases} cases");
    }
}
