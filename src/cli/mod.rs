//! The command line: the `Cli` arguments and the run (`app`), and the verdicts that decide the
//! exit code (`verdict`). The only place that chooses an exit code.

pub mod app;
pub mod verdict;
