//! SIGINT and SIGTERM: the flags the solver checks once per iteration, and the exit code and
//! message of a run they stopped.

use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::cli::error::AppError;
use crate::cli::verdict::{EXIT_INTERRUPTED, EXIT_TERMINATED};

/// SIGINT and SIGTERM set flags that the solver checks once per iteration.
pub(crate) struct Signals {
    stop: Arc<AtomicBool>,
    sigint: Arc<AtomicBool>,
}

impl Signals {
    pub(crate) fn install() -> Result<Signals, AppError> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let stop = Arc::new(AtomicBool::new(false));
        let sigint = Arc::new(AtomicBool::new(false));
        for (signal, flag) in [(SIGINT, &sigint), (SIGINT, &stop), (SIGTERM, &stop)] {
            signal_hook::flag::register(signal, Arc::clone(flag)).map_err(AppError::Signal)?;
        }
        Ok(Signals { stop, sigint })
    }

    pub(crate) fn flag(&self) -> &AtomicBool {
        &self.stop
    }

    /// The exit code for the signal received, if any.
    pub(crate) fn received(&self) -> Option<u8> {
        if !self.stop.load(Ordering::SeqCst) {
            return None;
        }
        Some(if self.sigint.load(Ordering::SeqCst) { EXIT_INTERRUPTED } else { EXIT_TERMINATED })
    }

    /// Says which signal stopped the run and returns its exit code (call once one was received).
    pub(crate) fn report(&self) -> ExitCode {
        let code = self.received().unwrap_or(EXIT_INTERRUPTED);
        let name = if code == EXIT_INTERRUPTED { "SIGINT" } else { "SIGTERM" };
        eprintln!("plan: error: interrupted by {name}; nothing was written");
        ExitCode::from(code)
    }
}
