//! How a run ends early: `AppError` (every failure, typed by where it came from), its exit code,
//! the one-line message with its causes, and the quiet end by a broken pipe.

use std::process::ExitCode;

use plan::io::compare::CsvError;
use plan::io::config::ConfigError;
use plan::io::output::OutputError;
use plan::solver::ipopt::IpoptError;

use crate::cli::verdict::{EXIT_BAD_INPUT, EXIT_NOT_CONVERGED};

/// Every failure that ends a run early, typed by where it came from.
#[derive(Debug, thiserror::Error)]
pub(crate) enum AppError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("--compare: reference {0}")]
    Reference(#[from] CsvError),
    #[error("{0}")]
    Usage(String),
    #[error("{0}")]
    Ipopt(#[from] IpoptError),
    #[error("--sample-dt: {0}")]
    Dense(#[from] plan::io::dense::DenseError),
    #[error("--plot: {0}")]
    Plot(#[from] plan::io::plot::PlotError),
    #[error("cannot install the SIGINT/SIGTERM handler: {0}")]
    Signal(std::io::Error),
}

impl AppError {
    pub(crate) fn exit_code(&self) -> ExitCode {
        ExitCode::from(self.code())
    }

    /// The exit code as a number: 2 for bad input (an option Ipopt rejects included), 1 for the
    /// rest.
    fn code(&self) -> u8 {
        match self {
            AppError::Config(_)
            | AppError::Output(_)
            | AppError::Reference(_)
            | AppError::Usage(_)
            | AppError::Dense(_) => EXIT_BAD_INPUT,
            AppError::Plot(_) | AppError::Signal(_) => EXIT_NOT_CONVERGED,
            AppError::Ipopt(
                IpoptError::OptionRejected { .. } | IpoptError::OptionNul { .. } | IpoptError::OptionUnusable { .. },
            ) => EXIT_BAD_INPUT,
            AppError::Ipopt(_) => EXIT_NOT_CONVERGED,
        }
    }

    /// The reader of a pipe plan writes to went away (`plan | head`).
    pub(crate) fn is_broken_pipe(&self) -> bool {
        matches!(self, AppError::Output(OutputError::BrokenPipe { .. }))
    }
}

/// Ends the process as a broken pipe ends Unix tools (`cat`, `seq`): quietly, killed by SIGPIPE,
/// which the shell reports as 141. Rust ignores SIGPIPE, so writes saw EPIPE instead; by now
/// every temporary file has been removed. Exits 141 should the signal somehow not end it.
pub(crate) fn end_by_broken_pipe() -> ExitCode {
    ExitCode::from(plan::io::os::die_by_sigpipe())
}

/// The error and its causes on one line, each cause only if the message does not already say it.
pub(crate) fn error_chain(err: &dyn std::error::Error) -> String {
    let mut text = err.to_string();
    let mut source = err.source();
    while let Some(cause) = source {
        let c = cause.to_string();
        if !text.contains(&c) {
            text = format!("{text}: {c}");
        }
        source = cause.source();
    }
    text
}
