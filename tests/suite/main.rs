//! The one integration-test crate (as ripgrep has): every module drives the real binary or
//! the library's public API; `cargo test --test suite <module>::` runs one module.

mod casadi_oracles;
mod chain_models;
mod chain_norm_limits;
mod chain_single_shooting;
mod cli;
mod common;
// The fuzz target's oracle (fuzz/check.rs), shared by `fuzz_corpus` and `properties`.
#[path = "../../fuzz/check.rs"]
mod check;
mod compare_gate;
mod conveniences;
mod crazyflie_export;
mod derivatives;
mod determinism;
mod docs;
mod file_safety;
mod free_time;
mod fuzz_corpus;
mod global_3d;
mod global_invariance;
mod global_routes;
mod grid_refinement;
mod harness_selftest;
mod layers;
mod limits;
mod maps;
mod one_planner;
mod outputs;
mod parallel_starts;
mod penalty_alpha;
mod planner_fixes;
mod promises;
mod properties;
mod quad_lab;
mod regression;
mod reliability;
mod repository;
mod route_search;
mod single_shooting;
mod slurm_scripts;
mod spatial;
mod spatial_flags;
mod spatial_oracles;
mod sweep;
mod tour;
mod trust;
mod union_clearance;
mod union_map_scale;
mod verdicts;
