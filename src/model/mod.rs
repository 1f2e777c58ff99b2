//! The domain model: the validated problem, the dynamics, trajectories and what is measured on
//! them (clearance, cost, requirements). Knows nothing of Ipopt, files or the command line.

pub mod aabb;
pub mod body;
pub mod box_index;
pub mod clearance;
pub mod cost;
pub mod detours;
pub mod dimension;
pub mod dynamics;
pub mod free_space;
pub mod free_time;
pub mod guess;
pub mod kinematics;
pub mod lattice_routes;
pub mod limits;
pub mod path_clearance;
pub mod penalty_scale;
pub mod problem;
pub mod requirement;
pub mod room;
pub mod routes;
pub mod tour;
pub mod trajectory;
pub mod union;
pub mod voxels;
pub mod waypoints;
