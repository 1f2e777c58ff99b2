//! Transcriptions of a problem in any dimension into an NLP for the solver: the `Nlp` trait (in
//! `nlp`) and its two implementations, multiple shooting (`nlp::MultipleShooting<D>`) and single
//! shooting (`single_shooting::SingleShooting<D>`); the hard limits as bounds and rows of
//! multiple shooting (`limit_rows`); the waypoints' and `goal.hard`'s equality rows of both
//! (`waypoint_rows`); `[workspace]` as linear rows of both (`workspace_rows`); the free-time lengths of multiple
//! shooting (`time_rows`).

/// Ipopt treats bounds at or beyond ±1e19 as infinite (its `nlp_*_bound_inf` default).
pub(crate) const INFINITE_BOUND: f64 = 1e19;

pub(crate) mod bezier_rows;
pub(crate) mod limit_rows;
pub mod nlp;
pub mod single_shooting;
pub(crate) mod time_rows;
pub(crate) mod waypoint_rows;
pub(crate) mod workspace_rows;
