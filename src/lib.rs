//! `plan`: a quadrotor trajectory planner (2D double integrator, softplus obstacle penalty)
//! solved with Ipopt. The binary is a thin layer over this library.
//!
//! Where things live: the dynamics in `dynamics`, the cost and its derivatives in `cost`, the NLP
//! (variables, constraints, sparsity) in `nlp`, the Ipopt boundary (all `unsafe`) in `ipopt`,
//! configuration in `config` and `overrides`, files in `output` and `compare`, the command line in
//! `app`.

pub mod app;
pub mod clearance;
pub mod compare;
pub mod config;
pub mod cost;
pub mod dense;
pub mod dynamics;
#[cfg(debug_assertions)]
pub mod fault;
pub mod human;
pub mod ipopt;
pub mod nlp;
pub mod os;
pub mod output;
pub mod overrides;
pub mod paths;
pub mod penalty_scale;
pub mod planner;
pub mod plot;
pub mod problem;
pub mod single_shooting;
pub mod status;
pub mod summary;
pub mod trajectory;
pub mod verdict;
