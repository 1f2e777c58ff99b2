//! `weights.scale = "per-second"` makes J a discretisation of one continuous problem: the same
//! problem on finer grids (N = 20, 40, 80, 160 over the same 5 s) converges, in cost and in the
//! exact continuous path, while the seed's per-step sums do not. The README's convergence table
//! is printed by `cargo test --test suite grid_refinement:: -- --nocapture`.

use crate::common::harness::{Csv, Sandbox, json};
use crate::common::plain_position_at;
use crate::common::scenarios::seed_config;

const HORIZON: f64 = 5.0;
const GRIDS: [usize; 4] = [20, 40, 80, 160];

/// The seed problem with per-second weights chosen so that at N = 20 (dt = 0.25 s) the grid
/// weights w_u·dt, w_s/dt, w_o·dt are exactly the seed's 0.1, 0.5 and 500.
const PER_SECOND: [&str; 8] = [
    "--set",
    "weights.scale=per-second",
    "--set",
    "weights.control=0.4",
    "--set",
    "weights.smoothness=0.125",
    "--set",
    "weights.obstacle=2000",
];

struct Solved {
    steps: usize,
    cost: f64,
    states: Vec<[f64; 4]>,
    controls: Vec<[f64; 2]>,
}

impl Solved {
    fn position(&self, t: f64) -> [f64; 2] {
        plain_position_at(&self.states, &self.controls, HORIZON / self.steps as f64, t)
    }
}

/// Solves the seed problem with `scale` on N steps of 5/N s (exit 0: converged), with
/// multi-start: a fine grid's bang-bang start lands left of the block and a coarse one's right
/// of it (two local optima); multi-start takes the cheaper, which is right of it on every grid.
fn solve(sandbox: &Sandbox, scale: &[&str], steps: usize) -> Solved {
    let (csv, summary) = (format!("n{steps}.csv"), format!("n{steps}.json"));
    let (n, dt) = (format!("horizon.steps={steps}"), format!("horizon.dt={}", HORIZON / steps as f64));
    let config = seed_config();
    let mut args = vec!["--config", &config, "--set", &n, "--set", &dt, "--out", &csv, "--summary", &summary];
    args.extend_from_slice(scale);
    args.extend(["--set", "initial_guess.strategy=multi-start", "-q"]);
    sandbox.plan(&args).expect_code(0);
    let (states, controls) = Csv::trajectory_csv(&sandbox.read(&csv)).trajectory();
    let cost = json(&sandbox.read(&summary))["cost"].as_f64().expect("cost");
    Solved { steps, cost, states, controls }
}

/// The largest distance between the two exact continuous paths, over 5001 evenly spaced times
/// (every knot of the finest grid among them).
fn path_distance(a: &Solved, b: &Solved) -> f64 {
    (0..=5000)
        .map(|i| {
            let t = HORIZON * i as f64 / 5000.0;
            let (p, q) = (a.position(t), b.position(t));
            (p[0] - q[0]).hypot(p[1] - q[1])
        })
        .fold(0.0, f64::max)
}

/// Costs and successive differences (|ΔJ|, max path distance) on the four grids.
fn refine(scale: &[&str], name: &str) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let sandbox = Sandbox::new();
    let solved: Vec<Solved> = GRIDS.iter().map(|&n| solve(&sandbox, scale, n)).collect();
    let costs: Vec<f64> = solved.iter().map(|s| s.cost).collect();
    let dj: Vec<f64> = costs.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    let dp: Vec<f64> = solved.windows(2).map(|w| path_distance(&w[0], &w[1])).collect();
    eprintln!("{name}: | N | dt | J | |J − J(previous N)| | max distance to the previous N's path (m) |");
    for (i, s) in solved.iter().enumerate() {
        let (d_cost, d_path) = if i == 0 {
            (String::new(), String::new())
        } else {
            (format!("{:.3e}", dj[i - 1]), format!("{:.3e}", dp[i - 1]))
        };
        eprintln!("| {} | {} | {:.6} | {d_cost} | {d_path} |", s.steps, HORIZON / s.steps as f64, s.cost);
    }
    (costs, dj, dp)
}

/// Per-second: each refinement moves the cost and the path less than half as much as the one
/// before (measured: |ΔJ| 2.4e-2, 4.9e-3, 1.9e-3, ratios 0.20 and 0.39; path 8.0e-2, 1.9e-3,
/// 2.1e-4 m, ratios 0.024 and 0.11), so the solutions form a convergent sequence.
#[test]
fn per_second_solutions_converge_as_the_grid_is_refined() {
    let (costs, dj, dp) = refine(&PER_SECOND, "per-second");
    for i in 1..dj.len() {
        assert!(dj[i] <= 0.5 * dj[i - 1], "cost differences do not shrink: {dj:?} (costs {costs:?})");
        assert!(dp[i] <= 0.5 * dp[i - 1], "path distances do not shrink: {dp:?}");
    }
    // The finest grids agree to a fraction of a per cent and within a few millimetres.
    assert!(dj[2] < 1e-3 * costs[3], "{dj:?}");
    assert!(dp[2] < 5e-3, "{dp:?}");
}

/// The negative control: the seed's per-step sums on the same grids weigh the control ~N times
/// more each time N doubles, so the same check fails: the optimum keeps moving.
#[test]
fn per_step_solutions_do_not_converge() {
    let (costs, dj, dp) = refine(&[], "per-step");
    let shrinking = (1..dj.len()).all(|i| dj[i] <= 0.5 * dj[i - 1] && dp[i] <= 0.5 * dp[i - 1]);
    assert!(!shrinking, "per-step converged: costs {costs:?}, {dj:?}, {dp:?}");
    assert!(dj[2] > 0.1 * costs[3], "the per-step cost should still move by > 10 %: {costs:?}");
}

/// At N = 20 the per-second weights above give exactly the seed's grid weights, so the solve is
/// the seed's, byte for byte.
#[test]
fn per_second_at_the_seeds_grid_with_scaled_weights_is_the_seed() {
    let sandbox = Sandbox::new();
    let config = seed_config();
    let mut args = vec!["--config", config.as_str(), "--out", "per_second.csv", "-q"];
    args.extend_from_slice(&PER_SECOND);
    sandbox.plan(&args).expect_code(0);
    sandbox.plan(&["--config", config.as_str(), "--out", "seed.csv", "-q"]).expect_code(0);
    sandbox
        .plan(&["--config", config.as_str(), "--set", "weights.scale=per-step", "--out", "explicit.csv", "-q"])
        .expect_code(0);
    assert_eq!(sandbox.read("per_second.csv"), sandbox.read("seed.csv"));
    assert_eq!(sandbox.read("explicit.csv"), sandbox.read("seed.csv"));
}
