//! How a run ends early: `AppError` (every failure, typed by where it came from), its exit code,
//! the one-line message with its causes, and the quiet end by a broken pipe.

use std::process::ExitCode;

use plan::io::compare::CsvError;
use plan::io::config::ConfigError;
use plan::io::output::OutputError;
use plan::solver::ipopt::IpoptError;
use plan::strategy::PlanError;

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
    /// From `--check`'s probe of the Ipopt options (`solver::probe_options`).
    #[error("{0}")]
    Ipopt(#[from] IpoptError),
    /// From the solve itself (`strategy::plan`).
    #[error("{0}")]
    Plan(#[from] PlanError),
    #[error("--sample-dt: {0}")]
    Dense(#[from] plan::io::dense::DenseError),
    #[error("--plot: {0}")]
    Plot(#[from] plan::io::plot::PlotError),
    /// `--export-crazyflie` with settings the plan cannot be flown with (found before solving).
    #[error(transparent)]
    Export(#[from] plan::io::crazyflie::ExportError),
    #[error("cannot install the SIGINT/SIGTERM handler: {0}")]
    Signal(std::io::Error),
    /// `plan sweep`: a bad spec.
    #[error(transparent)]
    Spec(#[from] plan::io::sweep::spec::SpecError),
    /// `plan sweep`: the directory's manifest cannot be read or written.
    #[error(transparent)]
    Manifest(#[from] plan::io::sweep::journal::ManifestError),
    /// `plan sweep --resume`: a journal that cannot be read.
    #[error(transparent)]
    Journal(#[from] plan::io::sweep::journal::JournalError),
    /// `plan sweep`: a failure once the sweep is under way (a worker that cannot be started, a
    /// journal that cannot be written); what is in the journal so far is kept. Exit 2.
    #[error("{0}")]
    Sweep(String),
    /// `--jobs`: a worker process for the starts could not be started or died, or wrote what
    /// is not an answer. Exit 1, as an internal failure caught.
    #[error("{0}")]
    Workers(String),
    /// SIGINT or SIGTERM before anything was written (the code: 130 or 143).
    #[error("interrupted by {} before any point was solved; nothing was written", if *.0 == crate::cli::verdict::EXIT_INTERRUPTED { "SIGINT" } else { "SIGTERM" })]
    Interrupted(u8),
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
            | AppError::Dense(_)
            | AppError::Export(_)
            | AppError::Spec(_)
            | AppError::Journal(_)
            | AppError::Manifest(_) => EXIT_BAD_INPUT,
            // A sweep that cannot go on is not "finished with failing points" (1, which Slurm
            // scripts treat as done): 2, as for an output plan cannot write.
            AppError::Sweep(_) => EXIT_BAD_INPUT,
            AppError::Plot(_) | AppError::Signal(_) | AppError::Workers(_) => EXIT_NOT_CONVERGED,
            AppError::Interrupted(code) => *code,
            AppError::Ipopt(e) | AppError::Plan(PlanError::Solver(e)) => match e {
                IpoptError::OptionRejected { .. }
                | IpoptError::OptionNul { .. }
                | IpoptError::OptionUnusable { .. } => EXIT_BAD_INPUT,
                _ => EXIT_NOT_CONVERGED,
            },
            // A problem single shooting cannot take is bad input (validation refuses it first).
            AppError::Plan(PlanError::SingleShooting(_)) => EXIT_BAD_INPUT,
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    use plan::io::dense::DenseError;
    use plan::io::plot::PlotError;
    use plan::model::problem::OptionValue;
    use plan::transcription::single_shooting::SingleShootingError;

    /// An error whose message does not say its cause, for the cases the real types never reach.
    #[derive(Debug, thiserror::Error)]
    #[error("{text}")]
    struct Link {
        text: &'static str,
        #[source]
        source: Option<Box<Link>>,
    }

    fn chain(links: &[&'static str]) -> Link {
        links.iter().rev().fold(None, |source, &text| Some(Link { text, source: source.map(Box::new) })).unwrap()
    }

    #[test]
    fn error_chain_appends_each_cause_the_message_does_not_already_say() {
        assert_eq!(error_chain(&chain(&["top"])), "top");
        assert_eq!(error_chain(&chain(&["top", "middle", "bottom"])), "top: middle: bottom");
        // A cause already in the text is skipped, and the walk goes on to its own cause.
        assert_eq!(
            error_chain(&chain(&["reading x: disk full", "disk full", "errno 28"])),
            "reading x: disk full: errno 28"
        );
        assert_eq!(error_chain(&chain(&["a: b", "a", "b"])), "a: b");
    }

    #[test]
    fn error_chain_does_not_repeat_the_io_error_a_real_message_names() {
        let source = std::io::Error::other("no space left on device");
        let err = AppError::from(OutputError::Write { what: "the trajectory", path: PathBuf::from("t.csv"), source });
        assert_eq!(
            error_chain(&err),
            "cannot write the trajectory to t.csv: no space left on device; the previous file (if any) is unchanged"
        );
        let err = AppError::from(plan::io::compare::read_reference("/nonexistent/ref.csv".as_ref()).unwrap_err());
        let text = error_chain(&err);
        assert!(text.starts_with("--compare: reference cannot read /nonexistent/ref.csv: "), "{text}");
        assert_eq!(text.matches("No such file").count(), 1, "{text}");
    }

    #[test]
    fn each_error_has_its_exit_code() {
        let config = plan::io::config::parse("c.toml".as_ref(), "steps = [", &[]).unwrap_err();
        let reference = plan::io::compare::read_reference("/nonexistent/ref.csv".as_ref()).unwrap_err();
        let io = || std::io::Error::other("x");
        let bad_input = [
            AppError::Config(config),
            AppError::Output(OutputError::BrokenPipe { what: "the trajectory" }),
            AppError::Reference(reference),
            AppError::Usage("--bogus".into()),
            AppError::Dense(DenseError::InvalidSampleDt(0.0)),
            AppError::Export(plan::io::crazyflie::ExportError::MissingAltitude {
                config: "c.toml".into(),
                dimension: 2,
            }),
            AppError::Ipopt(IpoptError::OptionRejected { name: "tol".into(), value: OptionValue::Num(-1.0) }),
            AppError::Ipopt(IpoptError::OptionNul { name: "a\0b".into() }),
            AppError::Ipopt(IpoptError::OptionUnusable { options: "linear_solver = ma27".into() }),
            AppError::Plan(PlanError::Solver(IpoptError::OptionRejected {
                name: "tol".into(),
                value: OptionValue::Num(-1.0),
            })),
            AppError::Plan(PlanError::Solver(IpoptError::OptionNul { name: "a\0b".into() })),
            AppError::Plan(PlanError::Solver(IpoptError::OptionUnusable { options: "linear_solver = ma27".into() })),
            AppError::Plan(PlanError::SingleShooting(SingleShootingError::TooManySteps {
                steps: 501,
                entries: 502_503,
            })),
        ];
        for err in &bad_input {
            assert_eq!(err.code(), EXIT_BAD_INPUT, "{err:?}");
        }
        let failures = [
            AppError::Plot(PlotError::Write(io())),
            AppError::Signal(io()),
            AppError::Ipopt(IpoptError::CreateFailed { variables: 1, constraints: 1 }),
            AppError::Ipopt(IpoptError::TooLarge { what: "nnz", count: 1 << 40 }),
            AppError::Ipopt(IpoptError::CallbackPanicked { callback: "eval_f", message: "boom".into() }),
            AppError::Ipopt(IpoptError::StdoutNotRestored),
            AppError::Plan(PlanError::Solver(IpoptError::CreateFailed { variables: 1, constraints: 1 })),
            AppError::Plan(PlanError::Solver(IpoptError::CallbackPanicked {
                callback: "eval_f",
                message: "boom".into(),
            })),
        ];
        for err in &failures {
            assert_eq!(err.code(), EXIT_NOT_CONVERGED, "{err:?}");
        }
        assert!(bad_input[1].is_broken_pipe());
        assert!(!bad_input.iter().chain(&failures).enumerate().any(|(i, e)| i != 1 && e.is_broken_pipe()));
    }

    /// A failure from the strategy reads as the solver's or single shooting's own message,
    /// word for word, as when the strategy returned `IpoptError` and squeezed single shooting in.
    #[test]
    fn a_plan_error_says_its_cause_once_and_nothing_more() {
        let rejected = || IpoptError::OptionRejected { name: "tol".into(), value: OptionValue::Num(-1.0) };
        let direct = error_chain(&AppError::Ipopt(rejected()));
        assert_eq!(error_chain(&AppError::Plan(PlanError::Solver(rejected()))), direct);
        assert!(direct.starts_with("Ipopt rejected the option tol = -1"), "{direct}");
        let steps = SingleShootingError::TooManySteps { steps: 501, entries: 502_503 };
        let text = error_chain(&AppError::Plan(PlanError::SingleShooting(steps.clone())));
        assert_eq!(text, steps.to_string());
        assert!(text.starts_with("single shooting supports at most 500 steps, but horizon.steps = 501"), "{text}");
    }
}
