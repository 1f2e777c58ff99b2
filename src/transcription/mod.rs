//! Transcriptions of the problem into an NLP for the solver: the `Nlp` trait (in `nlp`) and its
//! two implementations, multiple shooting (`nlp::MultipleShooting`) and single shooting, and multiple
//! shooting for a problem in any dimension (`spatial::SpatialShooting`, what 3D is solved with);
//! the hard limits as bounds and rows of either multiple shooting (`limit_rows`).

/// Ipopt treats bounds at or beyond ±1e19 as infinite (its `nlp_*_bound_inf` default).
pub(crate) const INFINITE_BOUND: f64 = 1e19;

pub(crate) mod limit_rows;
pub mod nlp;
pub mod single_shooting;
pub mod spatial;
