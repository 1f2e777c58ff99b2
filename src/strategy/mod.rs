//! Strategies that turn a problem into a plan: the starts (seed guess, detours, warm start), the
//! `ensure_clearance` refinement, multi-start selection and the run budget. Never prints and
//! never reads the environment: everything it needs comes in a `SolveRequest`.

pub mod planner;
