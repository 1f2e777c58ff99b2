//! The command line, private to the binary and the only place that chooses an exit code:
//! `args` (the clap `Cli`), `run` (the order of work of one run, generic over the dimension of
//! its plan), `outputs` (the files a run writes, by dimension), `phases` (what every run path
//! shares, below `run` and `starts`), `requirements` (what was asked and what was found),
//! `verdict` (the exit code they imply), `report` (stderr after publishing), `starts` (`--jobs`
//! worker processes for the starts), `error` (early ends and their codes), `signals` (SIGINT,
//! SIGTERM), `lines` (worker processes that answer in lines) and `sweep` (`plan sweep`).

mod args;
pub(crate) mod error;
pub(crate) mod lines;
mod outputs;
mod phases;
mod report;
mod requirements;
pub(crate) mod run;
mod signals;
mod starts;
mod sweep;
mod verdict;
