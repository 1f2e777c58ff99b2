//! SIGINT and SIGTERM: a thread that ends the process on either at once, whatever the main
//! thread is doing (inside Ipopt's factorization, waiting for a worker), with exit code 128 +
//! the signal's number, the staged temporary files removed and the worker processes ended first;
//! the message it says; the worker processes it ends.
//!
//! The end waits only for a step that must finish whole (`plan::io::output::whole`: the renames
//! that publish the outputs, a journal record). Once the outputs are published, or `main` is
//! returning its own exit code, a signal no longer ends the run: it finishes by itself.

use std::os::fd::OwnedFd;
use std::process::{Child, ExitCode};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use crate::cli::error::AppError;
use crate::cli::verdict::{EXIT_INTERRUPTED, EXIT_TERMINATED};

/// What the run says on standard error when a signal ends it, `{signal}` standing for SIGINT or
/// SIGTERM (empty: nothing, as for a worker process).
const NOTHING_WRITTEN: &str = "plan: error: interrupted by {signal}; nothing was written";

/// How long a signalled process waits for its worker processes to end after SIGTERM (they end
/// at once: their own signal thread exits them) before it kills them, and then for that.
const WORKERS_END: Duration = Duration::from_millis(300);
const WORKERS_KILLED: Duration = Duration::from_millis(150);

/// What the signal thread and the main thread share.
struct Shared {
    /// Raised once a signal is ending the process (read by the solver once per iteration).
    stop: AtomicBool,
    sigint: AtomicBool,
    farewell: Mutex<String>,
}

/// The worker processes this process started (pidfds: a signal through one never reaches a
/// process that reused the number).
static CHILDREN: Mutex<Vec<OwnedFd>> = Mutex::new(Vec::new());

static SHARED: OnceLock<Result<Arc<Shared>, String>> = OnceLock::new();

/// The handle of the signal thread: the stop flag and how a stopped run ends.
pub(crate) struct Signals {
    shared: Arc<Shared>,
}

impl Signals {
    /// Starts the signal thread (once per process; later calls share it).
    pub(crate) fn install() -> Result<Signals, AppError> {
        let shared = SHARED.get_or_init(|| start().map_err(|e| e.to_string()));
        match shared {
            Ok(shared) => Ok(Signals { shared: Arc::clone(shared) }),
            Err(e) => Err(AppError::Signal(std::io::Error::other(e.clone()))),
        }
    }

    /// Raised once a signal is ending the process.
    pub(crate) fn flag(&self) -> &AtomicBool {
        &self.shared.stop
    }

    /// The exit code for the signal received, if any.
    pub(crate) fn received(&self) -> Option<u8> {
        if !self.shared.stop.load(Ordering::SeqCst) {
            return None;
        }
        Some(if self.shared.sigint.load(Ordering::SeqCst) { EXIT_INTERRUPTED } else { EXIT_TERMINATED })
    }

    /// What a signal that ends the run from now on says on standard error (`{signal}` stands for
    /// its name; empty: nothing). Set it inside the `whole` step that makes it true (a journal
    /// record), so that what is said matches what is on disk.
    pub(crate) fn farewell(&self, text: impl Into<String>) {
        *self.shared.farewell.lock().unwrap_or_else(|p| p.into_inner()) = text.into();
    }

    /// For a main thread that saw the flag raised: the signal thread is ending the process, and
    /// says why; this thread waits for it. (The message and code below are never reached.)
    pub(crate) fn report(&self) -> ExitCode {
        plan::io::output::settle();
        let code = self.received().unwrap_or(EXIT_INTERRUPTED);
        eprintln!("plan: error: interrupted by {}; nothing was written", name(code));
        ExitCode::from(code)
    }
}

/// Registers a worker process just started, so that a signal ends it before this process ends.
pub(crate) fn adopt(child: &Child) {
    // A process that cannot be adopted (no pidfd) still dies with this one (PR_SET_PDEATHSIG).
    if let Ok(pidfd) = plan::io::os::pidfd_open(child.id()) {
        let mut children = CHILDREN.lock().unwrap_or_else(|p| p.into_inner());
        // Those that ended are forgotten (a long sweep replaces workers that died).
        children.retain(|c| !plan::io::os::wait_ended(std::slice::from_ref(c), Duration::ZERO));
        children.push(pidfd);
    }
}

fn name(code: u8) -> &'static str {
    if code == EXIT_INTERRUPTED { "SIGINT" } else { "SIGTERM" }
}

fn start() -> std::io::Result<Arc<Shared>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let shared = Arc::new(Shared {
        stop: AtomicBool::new(false),
        sigint: AtomicBool::new(false),
        farewell: Mutex::new(NOTHING_WRITTEN.to_string()),
    });
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    let handler = Arc::clone(&shared);
    std::thread::Builder::new().name("signals".into()).spawn(move || {
        for signal in signals.forever() {
            end(signal, &handler);
        }
    })?;
    Ok(shared)
}

/// Ends the process for `signal`, unless its outputs are published or `main` is returning.
fn end(signal: i32, shared: &Shared) {
    // Waits for a whole step under way, removes the staged files, stops any more.
    let Some(ending) = plan::io::output::end_now() else { return };
    let code = if signal == signal_hook::consts::SIGINT { EXIT_INTERRUPTED } else { EXIT_TERMINATED };
    shared.sigint.store(code == EXIT_INTERRUPTED, Ordering::SeqCst);
    shared.stop.store(true, Ordering::SeqCst);
    end_children();
    let farewell = shared.farewell.lock().unwrap_or_else(|p| p.into_inner()).clone();
    let mut message = match ending.stream {
        Some(what) => format!(
            "plan: error: interrupted by {} while writing {what}, which may be cut short; no file was written",
            name(code)
        ),
        None => farewell.replace("{signal}", name(code)),
    };
    if !message.is_empty() {
        message.push('\n');
    }
    plan::io::os::exit_now(code, message.as_bytes())
}

/// SIGTERM to every worker process, a short wait for them to end, SIGKILL to any left.
fn end_children() {
    let children = CHILDREN.lock().unwrap_or_else(|p| p.into_inner());
    if children.is_empty() {
        return;
    }
    for child in children.iter() {
        let _ = plan::io::os::pidfd_signal(child, libc::SIGTERM);
    }
    if !plan::io::os::wait_ended(&children, WORKERS_END) {
        for child in children.iter() {
            let _ = plan::io::os::pidfd_signal(child, libc::SIGKILL);
        }
        plan::io::os::wait_ended(&children, WORKERS_KILLED);
    }
}
