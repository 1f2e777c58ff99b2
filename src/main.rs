//! The `plan` binary: parses the command line, runs, prints an error once, exits with its code.

use std::process::ExitCode;

fn main() -> ExitCode {
    match plan::app::run(std::env::args_os()) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("plan: error: {}", plan::app::error_chain(&err));
            err.exit_code()
        }
    }
}
