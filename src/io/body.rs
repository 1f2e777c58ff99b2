//! The summary's account of the vehicle's body and its room, in any dimension: `vehicle_radius`,
//! the body's smallest distance to the workspace's walls over the exact path
//! (`workspace_clearance`, with where and whether it stays inside), and the gate of the
//! Crazyflie export: written only for a run that succeeded (exit 0), unless `--write-failed`,
//! which writes it, names it in `unsafe_export` and warns.

use std::path::Path;

use serde::Serialize;

use crate::io::json::{number, numbers};
use crate::model::problem::Problem;

/// The fields every summary (2D and 3D) flattens in.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct BodyJson {
    /// `vehicle.radius`, m: every clearance in the summary is the body's (the centre's minus it).
    #[serde(serialize_with = "number")]
    pub vehicle_radius: f64,
    /// With `[workspace]`: the smallest distance from the body to a wall over the exact path, m
    /// (negative: the body leaves the room).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub workspace_clearance: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub workspace: Option<WorkspaceJson>,
    /// The Crazyflie file written by `--write-failed` for a run that did not succeed (absent
    /// otherwise): not to be flown as it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unsafe_export: Option<String>,
}

/// `[workspace]` and where the body comes closest to its walls.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorkspaceJson {
    #[serde(serialize_with = "numbers")]
    pub min: Vec<f64>,
    #[serde(serialize_with = "numbers")]
    pub max: Vec<f64>,
    /// The body stays inside over the whole exact path (to `model::body::WORKSPACE_TOLERANCE`).
    pub inside: bool,
    /// When and where `workspace_clearance` is reached.
    #[serde(serialize_with = "number")]
    pub clearance_time: f64,
    #[serde(serialize_with = "numbers")]
    pub clearance_position: Vec<f64>,
}

impl BodyJson {
    /// The body's account of the trajectory `z` of `problem` (step k `intervals[k]` long on a
    /// free-time plan; `intervals` empty on the fixed grid).
    pub fn of<const D: usize>(problem: &Problem<D>, z: &[f64], intervals: &[f64]) -> BodyJson {
        let clearance = problem.workspace_clearance_timed(z, intervals);
        BodyJson {
            vehicle_radius: problem.vehicle_radius,
            workspace_clearance: clearance.map(|c| c.distance),
            workspace: problem.workspace.zip(clearance).map(|(w, c)| WorkspaceJson {
                min: w.min.to_vec(),
                max: w.max.to_vec(),
                inside: c.inside(),
                clearance_time: c.time,
                clearance_position: c.position.to_vec(),
            }),
            unsafe_export: None,
        }
    }

    /// Whether the body stays inside the workspace (true without one).
    pub fn inside(&self) -> bool {
        self.workspace.as_ref().is_none_or(|w| w.inside)
    }

    /// The message for a body that leaves the workspace, if it does.
    pub fn outside_text(&self) -> Option<String> {
        let (w, d) = (self.workspace.as_ref()?, self.workspace_clearance?);
        (!w.inside).then(|| {
            format!(
                "workspace: the body leaves the workspace by {} m at t = {:.3} s ({:?}; vehicle.radius = {} m)",
                crate::human::fixed(-d, 6),
                w.clearance_time,
                w.clearance_position,
                self.vehicle_radius
            )
        })
    }

    /// Whether the Crazyflie export at `path` is written by a run that exits with `exit_code`
    /// and whose body's exact path is `collision_free`: always after a success (exit 0, clear of
    /// every obstacle, inside the workspace); otherwise only with `write_failed`, and then it is
    /// named in `unsafe_export` and the returned warning says so. `(write, warning)`.
    pub fn gate_export(
        &mut self,
        exit_code: u8,
        collision_free: bool,
        write_failed: bool,
        path: &Path,
    ) -> (bool, Option<String>) {
        let name = path.display().to_string();
        let why = if exit_code != 0 {
            format!("the run did not succeed (exit {exit_code})")
        } else if !collision_free {
            "the body's exact path enters an obstacle".to_string()
        } else if !self.inside() {
            "the body leaves the workspace".to_string()
        } else {
            return (true, None);
        };
        if write_failed {
            self.unsafe_export = Some(name.clone());
            (
                true,
                Some(format!(
                    "the Crazyflie export {name} was written by --write-failed although {why}: do not fly it as it is"
                )),
            )
        } else {
            let warning = format!(
                "the Crazyflie export {name} was not written: {why}; only a plan that converged, keeps the body \
                 clear of every obstacle and inside the workspace and meets every limit and requirement is exported \
                 (--write-failed writes it anyway, marked in the summary's unsafe_export)"
            );
            (false, Some(warning))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_export_is_written_after_a_success_or_with_write_failed_marked() {
        let path = Path::new("fly.csv");
        let mut b = BodyJson::default();
        assert_eq!(b.gate_export(0, true, false, path), (true, None));
        assert_eq!(b.unsafe_export, None);
        let (write, warning) = b.gate_export(4, true, false, path);
        assert!(!write && warning.unwrap().contains("was not written"));
        let (write, warning) = b.gate_export(0, false, false, path);
        assert!(!write && warning.unwrap().contains("enters an obstacle"));
        assert_eq!(b.unsafe_export, None);
        let (write, warning) = b.gate_export(1, true, true, path);
        assert!(write && warning.unwrap().contains("do not fly it"));
        assert_eq!(b.unsafe_export.as_deref(), Some("fly.csv"));
    }
}
