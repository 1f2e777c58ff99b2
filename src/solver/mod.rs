//! The Ipopt boundary: the only code that talks to Ipopt (all of its `unsafe` is in `ipopt`), the
//! options plan hands it, the named statuses it returns, and debug-build fault injection.

#[cfg(debug_assertions)]
pub mod fault;
pub mod ipopt;
pub mod options;
pub mod status;

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::model::problem::OptionValue;
use crate::solver::ipopt::{IpoptError, SolveOutcome};
use crate::transcription::nlp::Nlp;

/// One Ipopt solve of `nlp` from `x`, until `stop` is raised or `deadline` passes; in a debug build
/// through the fault injector when `PLAN_FAULT` asks for one.
pub fn solve<P: Nlp>(
    nlp: &P,
    options: &[(String, OptionValue)],
    x: &mut [f64],
    stop: Option<&AtomicBool>,
    deadline: Option<Instant>,
) -> Result<SolveOutcome, IpoptError> {
    #[cfg(debug_assertions)]
    if let Some(fault) = fault::from_env() {
        return ipopt::solve_until(&fault::Faulty::new(nlp, fault), options, x, stop, deadline);
    }
    ipopt::solve_until(nlp, options, x, stop, deadline)
}
