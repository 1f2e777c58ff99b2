//! The `plan` binary: parses the command line, runs, prints an error once, exits with its code.
//! The command line itself (arguments, the order of work, verdicts, exit codes, signals) is the
//! `cli` module, private to the binary.

/// plan's `eprintln!` (it shadows std's in the whole binary): a standard error that cannot be
/// written (`2>/dev/full`, a closed pipe) must not turn plan's exit code into a panic's 101.
macro_rules! eprintln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

mod cli;

use std::process::ExitCode;

/// Runs before Rust's start-up code, which reopens closed standard descriptors on /dev/null:
/// records which were closed, so that `plan >&-` is an error rather than a silent success.
// SAFETY: a function pointer in .init_array is called once by the C runtime before `main`, with
// the (argc, argv, envp) signature given here; `record` only queries descriptors 0-2.
#[allow(unsafe_code)]
#[cfg(target_os = "linux")]
#[used]
#[unsafe(link_section = ".init_array")]
static RECORD_CLOSED_STANDARD_FDS: extern "C" fn(i32, *const *const u8, *const *const u8) = {
    extern "C" fn record(_argc: i32, _argv: *const *const u8, _envp: *const *const u8) {
        plan::io::paths::record_closed_standard_fds();
    }
    record
};

fn main() -> ExitCode {
    let result = cli::run::run(std::env::args_os());
    // From here the run ends with its own code and a signal no longer ends it; if a signal is
    // ending the process already (cli::signals), this waits for that instead.
    plan::io::output::settle();
    match result {
        Ok(code) => code,
        Err(err) if err.is_broken_pipe() => cli::error::end_by_broken_pipe(),
        Err(err) => {
            eprintln!("plan: error: {}", cli::error::error_chain(&err));
            err.exit_code()
        }
    }
}
