//! `[vehicle]` and `[workspace]` validated in any dimension: `vehicle.radius` ≥ 0, the
//! workspace's corners (D numbers each, `min < max`, room for the body), the start and the goal
//! inside it (the first step's middle Bézier point too), and the warning for a 3D plan with no
//! floor below a start or goal under z = 0.

use crate::human::exact;
use crate::model::body::Workspace;
use crate::model::kinematics::State;

use super::error::ConfigError;
use super::locate::Locator;
use super::raw::RawConfig;
use super::validate::{number, vector};

/// The body and the room of a config in `D` dimensions.
pub(super) struct Body<const D: usize> {
    pub(super) radius: f64,
    pub(super) workspace: Option<Workspace<D>>,
    pub(super) warnings: Vec<String>,
}

/// `[vehicle]` and `[workspace]` for the start and goal states of a problem with steps of `dt`.
pub(super) fn body<const D: usize>(
    loc: &Locator<'_>,
    raw: &RawConfig,
    start: &State<D>,
    goal: &State<D>,
    dt: f64,
) -> Result<Body<D>, ConfigError> {
    let radius = raw.vehicle.radius.unwrap_or(0.0);
    let radius = number(loc, "vehicle.radius", radius, radius >= 0.0, "it must be the body's radius in metres >= 0")?;
    let mut warnings = Vec::new();
    let Some(w) = &raw.workspace else {
        // A 3D plan is flown in a room: below z = 0 is under the floor of every lab frame.
        if D == 3 {
            for (name, x) in [("start", start), ("goal", goal)] {
                if x[0][D - 1] < 0.0 {
                    warnings.push(format!(
                        "{}: {name}.position has z = {} m, below z = 0 (the floor of a lab's frame), and no \
                         [workspace] keeps the plan in the room: set workspace.min and workspace.max",
                        loc.path.display(),
                        exact(x[0][D - 1])
                    ));
                }
            }
        }
        return Ok(Body { radius, workspace: None, warnings });
    };
    let min: [f64; D] = vector(loc, "workspace.min", &w.min)?;
    let max: [f64; D] = vector(loc, "workspace.max", &w.max)?;
    if !(0..D).all(|i| min[i] < max[i]) {
        return Err(
            loc.invalid("workspace", format!("min {min:?} must be below max {max:?} on every axis (min < max)"))
        );
    }
    let workspace = Workspace { min, max };
    let Some(centre) = workspace.for_centre(radius) else {
        return Err(loc.invalid(
            "vehicle.radius",
            format!(
                "{} m leaves no room in the workspace {min:?} to {max:?}: a side shorter than the body's \
                 diameter {} m",
                exact(radius),
                exact(2.0 * radius)
            ),
        ));
    };
    let room = format!(
        "the workspace {min:?} to {max:?} less vehicle.radius = {} m on every side leaves {:?} to {:?} for the centre",
        exact(radius),
        centre.min,
        centre.max
    );
    for (name, x) in [("start", start), ("goal", goal)] {
        let p = x[0];
        if (0..D).any(|i| p[i] < centre.min[i] || p[i] > centre.max[i]) {
            return Err(loc.invalid(&format!("{name}.position"), format!("{p:?} is outside the workspace: {room}")));
        }
    }
    // The first step's middle control point p_0 + v_0·dt/2 is fixed by the start: outside the
    // room, the constraint that keeps the first step inside cannot hold. Under free time it
    // moves with the first step's length h_0 (a row of `workspace_rows`, which a shorter step
    // can meet): dt is only the first guess there, so nothing is refused.
    let first: [f64; D] = std::array::from_fn(|i| start[0][i] + 0.5 * dt * start[1][i]);
    let free_time = raw.horizon.free_time == Some(true);
    if !free_time && (0..D).any(|i| first[i] < centre.min[i] || first[i] > centre.max[i]) {
        return Err(loc.invalid(
            "start.velocity",
            format!(
                "carries the body out of the workspace in the first step: start.position + start.velocity·dt/2 = \
                 {first:?}, and {room}"
            ),
        ));
    }
    Ok(Body { radius, workspace: Some(workspace), warnings })
}
