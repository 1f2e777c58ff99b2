//! Test-only fault injection, compiled into debug builds only (`cargo test` builds): the
//! environment variable `PLAN_FAULT` makes one callback misbehave so the failure paths can be
//! exercised end to end through the real binary. Release builds contain none of this.
//!
//! `PLAN_FAULT` values: `nan-objective` (the objective is NaN from the first evaluation),
//! `nan-after-3` (the objective turns NaN from the 4th iteration's trial points on, once the
//! solve is under way), `inf-gradient`, `panic-gradient`, `panic-hessian`. `PLAN_PAUSE` names a
//! pause point (see [`pause`]).
//!
//! `PLAN_TRACE_SOLVES=FILE` appends one line per Ipopt solve started to FILE, so a test can tell
//! "refused before solving" from "solved, then refused" by what a solve leaves behind.

use std::cell::Cell;

use crate::transcription::nlp::Nlp;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    NanObjective,
    NanAfter3,
    InfGradient,
    PanicGradient,
    PanicHessian,
}

/// The fault requested by `PLAN_FAULT`, if any (unknown values are ignored).
pub(crate) fn from_env() -> Option<Fault> {
    match std::env::var("PLAN_FAULT").ok()?.as_str() {
        "nan-objective" => Some(Fault::NanObjective),
        "nan-after-3" => Some(Fault::NanAfter3),
        "inf-gradient" => Some(Fault::InfGradient),
        "panic-gradient" => Some(Fault::PanicGradient),
        "panic-hessian" => Some(Fault::PanicHessian),
        _ => None,
    }
}

/// An `Nlp` that forwards to `inner` except for the injected fault.
pub(crate) struct Faulty<'a, P: Nlp> {
    pub inner: &'a P,
    pub fault: Fault,
    objective_calls: Cell<usize>,
}

impl<'a, P: Nlp> Faulty<'a, P> {
    pub fn new(inner: &'a P, fault: Fault) -> Self {
        Faulty { inner, fault, objective_calls: Cell::new(0) }
    }
}

impl<P: Nlp> Nlp for Faulty<'_, P> {
    fn variables(&self) -> usize {
        self.inner.variables()
    }
    fn constraints(&self) -> usize {
        self.inner.constraints()
    }
    fn jacobian_nonzeros(&self) -> usize {
        self.inner.jacobian_nonzeros()
    }
    fn hessian_nonzeros(&self) -> usize {
        self.inner.hessian_nonzeros()
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        self.inner.variable_bounds(lower, upper)
    }
    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        self.inner.constraint_bounds(lower, upper)
    }
    fn objective(&self, x: &[f64]) -> f64 {
        let calls = self.objective_calls.get() + 1;
        self.objective_calls.set(calls);
        match self.fault {
            Fault::NanObjective => f64::NAN,
            Fault::NanAfter3 if calls > 3 => f64::NAN,
            _ => self.inner.objective(x),
        }
    }
    fn gradient(&self, x: &[f64], grad: &mut [f64]) {
        self.inner.gradient(x, grad);
        match self.fault {
            Fault::InfGradient => grad[0] = f64::INFINITY,
            Fault::PanicGradient => panic!("injected fault: panic in the gradient (PLAN_FAULT=panic-gradient)"),
            _ => {}
        }
    }
    fn constraint_values(&self, x: &[f64], g: &mut [f64]) {
        self.inner.constraint_values(x, g)
    }
    fn jacobian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        self.inner.jacobian_structure(rows, cols)
    }
    fn jacobian_values(&self, x: &[f64], values: &mut [f64]) {
        self.inner.jacobian_values(x, values)
    }
    fn hessian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        self.inner.hessian_structure(rows, cols)
    }
    fn hessian_values(&self, x: &[f64], obj_factor: f64, lambda: &[f64], values: &mut [f64]) {
        if self.fault == Fault::PanicHessian {
            panic!("injected fault: panic in the Hessian (PLAN_FAULT=panic-hessian)");
        }
        self.inner.hessian_values(x, obj_factor, lambda, values)
    }
}

/// A test-only pause point: with `PLAN_PAUSE=<point>` a debug build stops here, says
/// `plan: paused at PLAN_PAUSE=<point>` on stderr and waits until `until` is set (SIGINT or
/// SIGTERM) or 60 s have passed, so a test can act in a window too short to hit by timing.
/// Points: `before-publish` (the solve is over, every output staged, nothing visible yet),
/// `mid-publish` (the first output renamed into place, the others not yet; it waits until a
/// signal is waiting for the renames to finish).
pub fn pause(point: &str, until: Option<&std::sync::atomic::AtomicBool>) {
    use std::time::{Duration, Instant};
    if std::env::var_os("PLAN_PAUSE").is_none_or(|v| v != point) {
        return;
    }
    eprintln!("plan: paused at PLAN_PAUSE={point}");
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline && !until.is_some_and(|f| f.load(std::sync::atomic::Ordering::SeqCst)) {
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A test-only marker: with `PLAN_PAUSE=<point>` a debug build says `plan: reached
/// PLAN_PAUSE=<point>` on stderr and goes on, for points where plan waits by itself (so a test
/// knows when to act). Points: `fifo-wait` (publishing is waiting for a FIFO's reader).
pub(crate) fn announce(point: &str) {
    if std::env::var_os("PLAN_PAUSE").is_some_and(|v| v == point) {
        eprintln!("plan: reached PLAN_PAUSE={point}");
    }
}

/// Appends `solve n=N m=M` to the file named by `PLAN_TRACE_SOLVES`, if set (see the module
/// note); called once at the start of every Ipopt solve, outside the callbacks.
pub(crate) fn trace_solve_started(variables: usize, constraints: usize) {
    use std::io::Write;
    let Some(path) = std::env::var_os("PLAN_TRACE_SOLVES") else { return };
    if let Ok(mut file) = std::fs::OpenOptions::new().create(true).append(true).open(path) {
        let _ = writeln!(file, "solve n={variables} m={constraints}");
    }
}
