//! `plan`: a quadrotor trajectory planner (2D or 3D double integrator, softplus obstacle penalty)
//! solved with Ipopt. The binary (`src/main.rs`, `src/cli/`) is a thin layer over this library.
//!
//! # Layers
//!
//! Each layer is a folder and imports only from the layers above it in this list (`human` from
//! anywhere); `tests/suite/layers.rs` fails on an upward import or a cycle.
//!
//! | layer | owns | knows nothing of |
//! |---|---|---|
//! | [`human`] | numbers in human-readable messages | everything else |
//! | [`model`] | the problem, the dimension and kinematics, dynamics, trajectory, clearance, cost and its derivatives, the seed guess, the global front-end's routes, the limits and what a path reaches against them, requirements | Ipopt, files, the command line |
//! | [`transcription`] | the `Nlp` trait and the two transcriptions (multiple and single shooting) | Ipopt, files |
//! | [`solver`] | the Ipopt boundary (its `unsafe`), Ipopt options and statuses, debug-build hooks (fault injection, pause points, the `PLAN_TRACE_SOLVES` file; compiled out of release builds) | files (but that debug trace), the command line |
//! | [`strategy`] | solving a problem: guesses, multi-start, `ensure_clearance` refinement, the run budget | printing, the environment, files |
//! | [`io`] | config and `--set`, CSV/JSON/SVG outputs, atomic files and paths, `--compare`, dense output, the summary, the OS boundary (libc) | exit codes |
//! | `cli` (in the binary) | arguments, the order of work, verdicts and exit codes, signals | |
//!
//! A change to the cost function touches `model/cost.rs` (J, gradient, Hessian), its tests
//! (`tests/suite/derivatives.rs`, the plain J in `tests/suite/common/mod.rs`) and the two independent
//! models: `bench/baseline.c` and `bench/casadi_ref.py` (see `bench/README.md`).

pub mod human;
pub mod io;
pub mod model;
pub mod solver;
pub mod strategy;
pub mod transcription;
