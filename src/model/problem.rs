//! The validated planning problem: the domain type every other module works from.
//!
//! A `Problem` is only ever built by `config::load` (or directly in tests), after every check
//! has passed; nothing downstream re-validates.

use crate::model::aabb::Aabb;
use crate::model::kinematics::{Control, DIM, Input};
use crate::model::limits::Limits;
use crate::model::room::Workspace;
use crate::model::waypoints::Waypoint;

/// Largest horizon accepted. Ipopt's memory grows linearly in N (about 6 N variables).
pub const MAX_STEPS: usize = 100_000;
/// Largest number of obstacles accepted (hand-written and from `[map]` together): about 0.2 GB
/// of boxes and their indexes. The penalty sums only the boxes near each point
/// (`model::box_index`), so a solve costs what the boxes near the path cost.
pub const MAX_OBSTACLES: usize = 1_000_000;
/// Largest `steps × obstacles × samples`: what the per-obstacle parts of a plan (the exact path
/// clearance of every obstacle, the penalty where every box is near the path) cost at worst.
pub const MAX_PENALTY_TERMS: usize = 1_000_000_000;

pub use crate::model::kinematics::State;

/// The cost weights w_u, w_s, w_t, w_o, and how the sums over the grid are scaled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    pub control: f64,
    pub smoothness: f64,
    pub terminal: f64,
    pub obstacle: f64,
    pub scale: CostScale,
}

/// How the control, smoothness and obstacle sums are weighted (`weights.scale`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CostScale {
    /// The seed's plain sums over the steps: J changes with N for the same motion.
    #[default]
    PerStep,
    /// Integrals over time: control and obstacle terms × dt, smoothness as ∫|Δu/dt|² dt, i.e.
    /// Σ|Δu|²/dt; the same motion costs the same on any grid.
    PerSecond,
}

impl Weights {
    /// The factors the per-step sums are multiplied by at interval length `dt`: the weights
    /// themselves with `PerStep` (bit for bit), (w_u·dt, w_s/dt, w_t, w_o·dt) with `PerSecond`.
    pub fn on_grid(&self, dt: f64) -> Weights {
        match self.scale {
            CostScale::PerStep => *self,
            CostScale::PerSecond => Weights {
                control: self.control * dt,
                smoothness: self.smoothness / dt,
                terminal: self.terminal,
                obstacle: self.obstacle * dt,
                scale: self.scale,
            },
        }
    }
}

/// Ipopt settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverSettings {
    pub max_iter: u32,
    pub tol: f64,
    pub print_level: u8,
    /// Further options from `[solver.ipopt]`, passed through in key order.
    pub ipopt: Vec<(String, OptionValue)>,
}

/// Largest `penalty.samples_per_step`.
pub const MAX_SAMPLES_PER_STEP: usize = 64;

/// How the starting point is chosen (`initial_guess.strategy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// The single bang-bang start: X_k = x_0, U = ±s ⊙ accel towards the goal (or the `from_csv` trajectory).
    BangBang,
    /// The seed start plus detours around each obstacle on each side; the cheapest converged wins.
    MultiStart,
    /// The seed start plus up to `routes` homotopy-distinct shortest routes through the free
    /// space (`model::routes`); the cheapest converged collision-free result wins.
    Global { routes: usize },
}

/// Which transcription is handed to Ipopt (`solver.formulation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Formulation {
    /// States and controls are variables, tied by the dynamics as equality constraints.
    MultipleShooting,
    /// Controls only; states are rolled out from the start.
    SingleShooting,
}

/// `horizon.free_time = true` with its bounds and weight (`model::free_time` transcribes it;
/// defined here, with the problem it is a setting of, so that module may read `Problem`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeTime {
    /// w_T ≥ 0 (`weights.time`), per second of the total duration.
    pub weight: f64,
    /// `horizon.min_duration`, s (0 when not given).
    pub min_duration: f64,
    /// `horizon.max_duration`, s (infinite when not given).
    pub max_duration: f64,
}

/// A fully validated planning problem in `D` dimensions (the plane by default, 3 for space):
/// every field means the same in both, a per-axis field has one entry per axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem<const D: usize = DIM> {
    /// N, the number of control intervals.
    pub steps: usize,
    /// Interval length in seconds.
    pub dt: f64,
    /// `model.input`: the chain's control (acceleration, jerk, snap); `start` and `goal` have its
    /// order of links and every stage vector of the problem its layout.
    pub input: Input,
    pub start: State<D>,
    pub goal: State<D>,
    /// Box bound on |a_i| per axis (`limits.max_accel`).
    pub max_accel: Control<D>,
    /// The other hard limits (`limits.max_velocity`, `max_speed`, `max_accel_norm`).
    pub limits: Limits<D>,
    pub weights: Weights,
    pub obstacles: Vec<Aabb<D>>,
    /// Softplus sharpness α.
    pub alpha: f64,
    /// The bang-bang guess magnitude: s ⊙ accel for k < N/2, −s ⊙ accel after (s: towards the goal).
    pub guess_accel: Control<D>,
    /// A full starting trajectory (stage-major, `variable_count::<2>(order, steps)` long) replacing the
    /// bang-bang guess, from `initial_guess.from_csv` or `--init`.
    pub initial_trajectory: Option<Vec<f64>>,
    pub strategy: Strategy,
    /// S: penalty samples per interval, at t_k + j·dt/S (j = 1..S, the last at the knot),
    /// each with weight w_o/S. S = 1 is the seed formulation.
    pub samples_per_step: usize,
    /// `penalty.ensure_clearance`: refine and re-solve until the exact path keeps this distance.
    pub ensure_clearance: Option<f64>,
    /// `goal.tolerance`: the terminal position error (m) below which the goal counts as reached.
    pub goal_tolerance: f64,
    /// `goal.velocity_tolerance`: the terminal velocity error (m/s) below which the goal counts
    /// as reached (both must hold).
    pub goal_velocity_tolerance: f64,
    pub formulation: Formulation,
    pub solver: SolverSettings,
    /// `[[waypoints]]`: passed exactly at their knots, in order (steps strictly increasing in
    /// 1..N−1; `model::waypoints`).
    pub waypoints: Vec<Waypoint<D>>,
    /// `goal.hard`: x_N = goal as equality constraints; the terminal weight is then 0.
    pub goal_hard: bool,
    /// `vehicle.radius`, m (≥ 0; 0: a point): every clearance is the body's (`model::body`).
    pub vehicle_radius: f64,
    /// `[workspace]`: the box the body stays inside, a hard constraint on the exact path.
    pub workspace: Option<Workspace<D>>,
    /// `horizon.free_time`: each segment's interval length a variable (`model::free_time`),
    /// `dt` its first guess; None on the fixed grid.
    pub free_time: Option<FreeTime>,
    /// `penalty.normalize` (default: with `[map]`): each box's penalty is divided by
    /// Π_i min(h_i, [`NORMALIZED_UP_TO`])², h_i the half-extents of the box the penalty sees
    /// (`model::cost`), so a small box pushes as hard as a 2 m one instead of ∝ its size^{2D}.
    pub normalize_penalty: bool,
}

/// The half-extent (m) up to which `penalty.normalize` scales a box's penalty: boxes at least
/// 2 m on every side keep theirs.
pub const NORMALIZED_UP_TO: f64 = 1.0;

impl<const D: usize> Problem<D> {
    /// Links of the state chain (`model.input`'s order: 2, 3 or 4).
    #[inline]
    pub fn order(&self) -> usize {
        self.input.order()
    }

    /// Whether a trajectory ending this far from the goal reaches it: position error within
    /// `goal.tolerance` and velocity error within `goal.velocity_tolerance` (the one definition
    /// the strategy, the summary and `--require-goal` share).
    pub fn goal_reached(&self, position_error: f64, velocity_error: f64) -> bool {
        position_error <= self.goal_tolerance && velocity_error <= self.goal_velocity_tolerance
    }

    /// A problem of `steps` intervals of `dt` seconds from rest at `start` to rest at `goal`, with
    /// the seed's weights, α, tolerances and solver settings, the acceleration box `max_accel` on
    /// every axis and the seed guess at half of it, no obstacles and no further limits: a base
    /// for tests and benchmarks in any dimension (`Problem { obstacles, ..Problem::at_rest(…) }`).
    pub fn at_rest(steps: usize, dt: f64, start: [f64; D], goal: [f64; D], max_accel: f64) -> Problem<D> {
        let seed = Problem::seed();
        Problem {
            steps,
            dt,
            input: Input::Acceleration,
            start: [start, [0.0; D]].into(),
            goal: [goal, [0.0; D]].into(),
            max_accel: [max_accel; D],
            limits: Limits::default(),
            weights: seed.weights,
            obstacles: Vec::new(),
            alpha: seed.alpha,
            guess_accel: [0.5 * max_accel; D],
            initial_trajectory: None,
            strategy: seed.strategy,
            samples_per_step: seed.samples_per_step,
            ensure_clearance: seed.ensure_clearance,
            goal_tolerance: seed.goal_tolerance,
            goal_velocity_tolerance: seed.goal_velocity_tolerance,
            formulation: seed.formulation,
            solver: seed.solver,
            waypoints: Vec::new(),
            goal_hard: false,
            vehicle_radius: 0.0,
            workspace: None,
            free_time: None,
            normalize_penalty: false,
        }
    }
}

impl<const D: usize> Problem<D> {
    /// The per-axis boxes on links of the state chain, as (link, lower, upper): the centre's
    /// room (`[workspace]` shrunk by the radius, link 0), `limits.max_velocity` (1),
    /// `limits.max_accel` (2) and `limits.max_jerk` (3), those configured. A link equal to the
    /// model's order is the input (bounded as a variable); below it, a state link (its knots and,
    /// for a piece of degree ≥ 2, its interior Bézier points: `transcription::bezier_rows`).
    pub fn link_boxes(&self) -> Vec<(usize, [f64; D], [f64; D])> {
        let symmetric = |b: [f64; D]| (b.map(|x| -x), b);
        let mut boxes = Vec::new();
        if let Some(w) = self.centre_bounds() {
            boxes.push((0, w.min, w.max));
        }
        for (r, bound) in [(1, self.limits.max_velocity), (2, Some(self.max_accel)), (3, self.limits.max_jerk)] {
            if let Some(b) = bound {
                let (lo, hi) = symmetric(b);
                boxes.push((r, lo, hi));
            }
        }
        boxes
    }

    /// The box on the input (`limits.max_accel` with acceleration input, `limits.max_jerk` with
    /// jerk; snap has none).
    pub fn input_bound(&self) -> Option<&[f64; D]> {
        match self.order() {
            2 => Some(&self.max_accel),
            3 => self.limits.max_jerk.as_ref(),
            _ => None,
        }
    }
}

impl Problem<2> {
    /// The seed setup (`configs/default.toml`), for tests and benchmarks.
    pub fn seed() -> Problem {
        Problem {
            steps: 20,
            dt: 0.25,
            input: Input::Acceleration,
            start: [[0.0; 2]; 2].into(),
            goal: [[10.0, 8.0], [0.0, 0.0]].into(),
            max_accel: [3.0, 3.0],
            limits: Limits::default(),
            weights: Weights {
                control: 0.1,
                smoothness: 0.5,
                terminal: 600.0,
                obstacle: 500.0,
                scale: CostScale::PerStep,
            },
            obstacles: vec![Aabb { min: [3.5, 2.5], max: [6.2, 5.5] }],
            alpha: 10.0,
            guess_accel: [1.5, 1.5],
            initial_trajectory: None,
            strategy: Strategy::BangBang,
            samples_per_step: 1,
            ensure_clearance: None,
            goal_tolerance: 0.05,
            goal_velocity_tolerance: 0.05,
            formulation: Formulation::MultipleShooting,
            solver: SolverSettings { max_iter: 1000, tol: 1e-8, print_level: 0, ipopt: Vec::new() },
            waypoints: Vec::new(),
            goal_hard: false,
            vehicle_radius: 0.0,
            workspace: None,
            free_time: None,
            normalize_penalty: false,
        }
    }
}

/// A value for a solver option (`[solver.ipopt]`): the domain keeps options as plain data; the
/// solver layer hands them to Ipopt.
#[derive(Debug, Clone, PartialEq)]
pub enum OptionValue {
    Str(String),
    Int(i32),
    Num(f64),
}

impl std::fmt::Display for OptionValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OptionValue::Str(s) => write!(f, "\"{s}\""),
            OptionValue::Int(i) => write!(f, "{i}"),
            OptionValue::Num(x) => write!(f, "{x:?}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_step_weights_are_used_as_given_and_per_second_ones_scaled_by_dt() {
        let w = Weights { control: 0.3, smoothness: 0.7, terminal: 11.0, obstacle: 13.0, scale: CostScale::PerStep };
        assert_eq!(w.on_grid(0.1), w);
        let s = Weights { scale: CostScale::PerSecond, ..w };
        assert_eq!(
            s.on_grid(0.25),
            Weights { control: 0.075, smoothness: 2.8, terminal: 11.0, obstacle: 3.25, scale: CostScale::PerSecond }
        );
    }
}
