//! The config's serde schema: one `Raw*` struct per TOML table, unknown keys rejected, values
//! not yet checked (that is `validate`'s job).

use std::path::PathBuf;

use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    pub horizon: RawHorizon,
    pub start: RawEndpoint,
    pub goal: RawGoal,
    pub limits: RawLimits,
    pub weights: RawWeights,
    #[serde(default)]
    pub obstacles: Vec<RawObstacle>,
    #[serde(default)]
    pub penalty: RawPenalty,
    #[serde(default)]
    pub initial_guess: RawInitialGuess,
    #[serde(default)]
    pub solver: RawSolver,
    #[serde(default)]
    pub export: RawExport,
    /// `[map]`: obstacles from an occupancy grid or a point cloud (`io::map`).
    pub map: Option<crate::io::map::RawMap>,
    #[serde(default)]
    pub waypoints: Vec<RawWaypoint>,
    /// `[vehicle]` and `[workspace]`: the body and the room (`body`).
    #[serde(default)]
    pub vehicle: RawVehicle,
    pub workspace: Option<RawWorkspace>,
    /// `[model]`: the integrator chain's input.
    #[serde(default)]
    pub model: RawModel,
}

/// `[model]`: `input = "acceleration" | "jerk" | "snap"`.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawModel {
    pub input: Option<String>,
}

/// `[[waypoints]]`: a point the trajectory passes exactly, in order.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWaypoint {
    pub position: Vec<f64>,
    pub velocity: Option<Vec<f64>>,
    /// The knot it is passed at (1..N−1); spread by distance when absent.
    pub step: Option<u64>,
}

/// `[vehicle]`: the body's size.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawVehicle {
    pub radius: Option<f64>,
}

/// `[workspace]`: the box the body stays inside.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWorkspace {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHorizon {
    pub steps: u64,
    pub dt: f64,
    /// `horizon.free_time`: each segment's interval length a variable (`dt` the first guess).
    pub free_time: Option<bool>,
    /// Bounds on the total duration with `free_time`, s.
    pub min_duration: Option<f64>,
    pub max_duration: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEndpoint {
    pub position: Vec<f64>,
    pub velocity: Option<Vec<f64>>,
    /// With `model.input = "jerk" | "snap"`: the state's acceleration (default 0).
    pub acceleration: Option<Vec<f64>>,
    /// With `model.input = "snap"`: the state's jerk (default 0).
    pub jerk: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGoal {
    pub position: Vec<f64>,
    pub velocity: Option<Vec<f64>>,
    /// As `start.acceleration`.
    pub acceleration: Option<Vec<f64>>,
    /// As `start.jerk`.
    pub jerk: Option<Vec<f64>>,
    pub tolerance: Option<f64>,
    pub velocity_tolerance: Option<f64>,
    /// `goal.hard`: the terminal state as equality constraints instead of the terminal cost.
    pub hard: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLimits {
    /// A number or an array [ax, ay]; interpreted in `validate`.
    pub max_accel: toml::Value,
    /// A number or an array [vx, vy]; interpreted in `validate`.
    pub max_velocity: Option<toml::Value>,
    pub max_speed: Option<f64>,
    pub max_accel_norm: Option<f64>,
    /// A number or an array [jx, jy]: needs `model.input = "jerk" | "snap"`.
    pub max_jerk: Option<toml::Value>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWeights {
    pub control: f64,
    pub smoothness: f64,
    pub terminal: f64,
    pub obstacle: f64,
    /// `"per-step"` (the default) or `"per-second"`; interpreted in `validate`.
    pub scale: Option<String>,
    /// w_T, per second of the total duration (`horizon.free_time`).
    pub time: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawObstacle {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawPenalty {
    pub alpha: Option<f64>,
    pub samples_per_step: Option<u64>,
    pub ensure_clearance: Option<f64>,
    /// `penalty.normalize`: each box's penalty divided by its size's scale (default: with `[map]`).
    pub normalize: Option<bool>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawInitialGuess {
    pub accel: Option<Vec<f64>>,
    pub strategy: Option<String>,
    /// `initial_guess.routes`: how many routes `"global"` tries (1..=64, default 8).
    pub routes: Option<i64>,
    /// A trajectory CSV written by plan; relative paths are relative to the config file.
    pub from_csv: Option<PathBuf>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawSolver {
    pub max_iter: Option<u32>,
    pub tol: Option<f64>,
    pub print_level: Option<u32>,
    pub formulation: Option<String>,
    /// Any Ipopt option, passed through: `[solver.ipopt]` `mu_strategy = "adaptive"`.
    pub ipopt: Option<toml::Table>,
}

/// `[export]`: how `--export-crazyflie` flies the plan.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawExport {
    pub altitude: Option<f64>,
    pub yaw: Option<f64>,
    pub max_pieces: Option<u64>,
}
