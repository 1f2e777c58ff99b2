//! The Ipopt boundary: the only module with `unsafe` code. It hands an `Nlp` to the C shim in
//! `ffi/ipopt_shim.c` and exposes one safe function, `solve`.
//!
//! Guarantees of the safe API:
//! - solves are serialised process-wide (Ipopt 3.11 with MUMPS is not thread-safe);
//! - a panic inside a callback is caught, stops the solve and comes back as
//!   `IpoptError::CallbackPanicked` (unwinding into C would abort the process);
//! - the callbacks allocate nothing, print nothing and take no lock.
#![allow(unsafe_code)] // the Ipopt boundary: see the SAFETY note on every block

use std::cell::{Cell, RefCell};
use std::ffi::{CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, Once};
use std::time::Instant;

use crate::solver::status::SolveStatus;
use crate::transcription::nlp::Nlp;

/// The Ipopt version plan was built against (from pkg-config at build time).
pub const IPOPT_VERSION: &str = env!("PLAN_IPOPT_VERSION");

pub use crate::model::problem::OptionValue;

/// What a finished `IpoptSolve` call reports. Non-convergence is a status, not an error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOutcome {
    pub status: SolveStatus,
    /// Iterations, as recorded by the shim's intermediate callback.
    pub iterations: u32,
    /// Ipopt's final objective value.
    pub objective: f64,
    /// Wall time of the `IpoptSolve` call.
    pub solve_seconds: f64,
    /// True when `stop` was raised and ended the solve.
    pub stopped: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum IpoptError {
    #[error(
        "Ipopt rejected the option {name} = {value} (unknown name, wrong type or value out of range); check solver.ipopt.{name} against Ipopt's option list"
    )]
    OptionRejected { name: String, value: OptionValue },
    #[error("the Ipopt option {name} contains a NUL byte")]
    OptionNul { name: String },
    #[error("Ipopt could not create a problem with {variables} variables and {constraints} constraints")]
    CreateFailed { variables: usize, constraints: usize },
    #[error("the problem is too large for Ipopt's 32-bit indices ({what} = {count})")]
    TooLarge { what: &'static str, count: usize },
    #[error("internal error: the {callback} callback panicked ({message}); the solve was stopped")]
    CallbackPanicked { callback: &'static str, message: String },
    /// Ipopt accepted the options by name but could not use them (status `invalid_option` at
    /// solve time): a linear solver, scaling or dependency detector this build lacks.
    #[error(
        "Ipopt could not use {options} (it ended with invalid_option before the first iteration): a linear solver, scaling method or dependency detector that this Ipopt build ({IPOPT_VERSION}) does not have; this build solves with MUMPS only (the HSL and Pardiso solvers need libraries Debian does not ship); remove the key or use the default"
    )]
    OptionUnusable { options: String },
    #[error("standard output could not be restored after the solve")]
    StdoutNotRestored,
}

mod sys {
    //! Mirrors of the C declarations in `ffi/ipopt_shim.h`.
    use std::ffi::{c_char, c_int, c_void};

    pub(crate) type EvalF = unsafe extern "C" fn(c_int, *mut f64, c_int, *mut f64, *mut c_void) -> c_int;
    pub(crate) type EvalGradF = unsafe extern "C" fn(c_int, *mut f64, c_int, *mut f64, *mut c_void) -> c_int;
    pub(crate) type EvalG = unsafe extern "C" fn(c_int, *mut f64, c_int, c_int, *mut f64, *mut c_void) -> c_int;
    pub(crate) type EvalJacG = unsafe extern "C" fn(
        c_int,
        *mut f64,
        c_int,
        c_int,
        c_int,
        *mut c_int,
        *mut c_int,
        *mut f64,
        *mut c_void,
    ) -> c_int;
    pub(crate) type EvalH = unsafe extern "C" fn(
        c_int,
        *mut f64,
        c_int,
        f64,
        c_int,
        *mut f64,
        c_int,
        c_int,
        *mut c_int,
        *mut c_int,
        *mut f64,
        *mut c_void,
    ) -> c_int;
    pub(crate) type KeepGoing = unsafe extern "C" fn(*mut c_void, c_int) -> c_int;

    #[repr(C)]
    pub(crate) struct Context {
        pub user: *mut c_void,
        pub keep_going: Option<KeepGoing>,
        pub iterations: c_int,
    }

    pub(crate) const OPTION_STR: c_int = 0;
    pub(crate) const OPTION_INT: c_int = 1;
    pub(crate) const OPTION_NUM: c_int = 2;

    #[repr(C)]
    pub(crate) struct IpoptOption {
        pub name: *const c_char,
        pub kind: c_int,
        pub str_value: *const c_char,
        pub int_value: c_int,
        pub num_value: f64,
    }

    #[repr(C)]
    pub struct Nlp {
        pub n: c_int,
        pub m: c_int,
        pub nnz_jac: c_int,
        pub nnz_hess: c_int,
        pub x_lower: *const f64,
        pub x_upper: *const f64,
        pub g_lower: *const f64,
        pub g_upper: *const f64,
        pub eval_f: EvalF,
        pub eval_grad_f: EvalGradF,
        pub eval_g: EvalG,
        pub eval_jac_g: EvalJacG,
        pub eval_h: EvalH,
    }

    pub(crate) const SHIM_SOLVED: c_int = 0;
    pub(crate) const SHIM_CREATE_FAILED: c_int = -1;
    pub(crate) const SHIM_OPTION_REJECTED: c_int = -2;
    pub(crate) const SHIM_RESTORE_FAILED: c_int = -3;

    unsafe extern "C" {
        pub(crate) fn plan_solve(
            nlp: *const Nlp,
            options: *const IpoptOption,
            n_options: c_int,
            x: *mut f64,
            objective: *mut f64,
            context: *mut Context,
            status: *mut c_int,
            rejected_option: *mut c_int,
        ) -> c_int;

        /// The C sizes and offsets of the mirrored structs (see `ffi/ipopt_shim.h`); only the
        /// layout test calls it.
        #[cfg(test)]
        pub(crate) fn plan_abi_layout(out: *mut usize);
    }

    #[cfg(test)]
    mod tests {
        /// Number of entries `plan_abi_layout` writes (`PLAN_ABI_LAYOUT_LEN`).
        const ABI_LAYOUT_LEN: usize = 7;

        use super::*;
        use std::mem::{offset_of, size_of};

        #[test]
        fn rust_mirrors_have_the_c_layout() {
            let mut c = [0usize; ABI_LAYOUT_LEN];
            // SAFETY: plan_abi_layout writes exactly ABI_LAYOUT_LEN (= PLAN_ABI_LAYOUT_LEN) values
            // into the buffer it is given, which holds that many.
            unsafe { plan_abi_layout(c.as_mut_ptr()) };
            let rust = [
                size_of::<Context>(),
                offset_of!(Context, iterations),
                size_of::<IpoptOption>(),
                offset_of!(IpoptOption, num_value),
                size_of::<Nlp>(),
                offset_of!(Nlp, eval_f),
                offset_of!(Nlp, eval_h),
            ];
            assert_eq!(rust, c, "Rust mirror (left) vs C (right) of ffi/ipopt_shim.h");
        }
    }
}

/// Ipopt 3.11 with MUMPS keeps global state: one solve at a time per process.
static SOLVE_LOCK: Mutex<()> = Mutex::new(());

thread_local! {
    /// Set while this thread runs a user callback, so the panic hook stays silent for panics
    /// that `guarded` catches and reports itself.
    static IN_CALLBACK: Cell<bool> = const { Cell::new(false) };
    /// Where the last caught callback panic happened.
    static PANIC_LOCATION: RefCell<Option<String>> = const { RefCell::new(None) };
}

fn install_quiet_panic_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if IN_CALLBACK.with(Cell::get) {
                let location = info.location().map(|l| format!("{}:{}", l.file(), l.line()));
                PANIC_LOCATION.with(|slot| {
                    if let Ok(mut s) = slot.try_borrow_mut() {
                        *s = location;
                    }
                });
            } else {
                previous(info);
            }
        }));
    });
}

/// Everything the callbacks see, reached through `Context::user`.
struct CallbackState<'a, P: Nlp> {
    nlp: &'a P,
    stop: Option<&'a AtomicBool>,
    stopped: Cell<bool>,
    deadline: Option<Instant>,
    timed_out: Cell<bool>,
    panicked: Cell<Option<&'static str>>,
    panic_message: RefCell<Option<String>>,
}

/// Runs `body` for `callback`, turning a panic into `false` (Ipopt's "evaluation failed") and
/// recording it so `keep_going` stops the solve at the next iteration.
fn guarded<P: Nlp>(user: *mut c_void, callback: &'static str, body: impl FnOnce(&P)) -> c_int {
    // SAFETY: Ipopt hands every evaluation callback the user_data that the shim gave IpoptSolve:
    // the `sys::Context` on `solve`'s stack, whose `user` is the `CallbackState<P>` beside it.
    // Both outlive the `plan_solve` call that invokes this callback, and callbacks only take
    // shared references (the state's mutable parts are Cells).
    let state = unsafe { &*((*(user as *const sys::Context)).user as *const CallbackState<'_, P>) };
    if state.panicked.get().is_some() {
        return 0;
    }
    IN_CALLBACK.with(|c| c.set(true));
    let result = catch_unwind(AssertUnwindSafe(|| body(state.nlp)));
    IN_CALLBACK.with(|c| c.set(false));
    match result {
        Ok(()) => 1,
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "non-string panic payload".to_string());
            // Nothing on this path may panic again: it runs outside catch_unwind.
            let location = PANIC_LOCATION.with(|slot| slot.try_borrow_mut().ok().and_then(|mut s| s.take()));
            let message = match location {
                Some(at) => format!("{message} at {at}"),
                None => message,
            };
            if let Ok(mut slot) = state.panic_message.try_borrow_mut() {
                *slot = Some(message);
            }
            state.panicked.set(Some(callback));
            0
        }
    }
}

/// A read-only view of an array Ipopt passes in.
///
/// # Safety
/// `ptr` must point to `len` initialised f64 values that stay valid and unaliased by writes for
/// the returned lifetime.
unsafe fn input<'a>(ptr: *const f64, len: c_int) -> &'a [f64] {
    if len <= 0 {
        return &[];
    }
    // SAFETY: guaranteed by the caller (Ipopt passes arrays of the sizes it was given).
    unsafe { std::slice::from_raw_parts(ptr, len as usize) }
}

/// A writable view of an output array Ipopt passes in.
///
/// # Safety
/// `ptr` must point to `len` f64 (or i32) slots that nothing else reads or writes meanwhile.
unsafe fn output<'a, T>(ptr: *mut T, len: c_int) -> &'a mut [T] {
    if len <= 0 {
        return &mut [];
    }
    // SAFETY: guaranteed by the caller (Ipopt owns these buffers for the callback's duration).
    unsafe { std::slice::from_raw_parts_mut(ptr, len as usize) }
}

unsafe extern "C" fn eval_f<P: Nlp>(n: c_int, x: *mut f64, _new_x: c_int, obj: *mut f64, user: *mut c_void) -> c_int {
    guarded::<P>(user, "objective", |nlp| {
        // SAFETY: Ipopt passes x with n entries and a valid pointer for the objective value.
        unsafe { *obj = nlp.objective(input(x, n)) }
    })
}

unsafe extern "C" fn eval_grad_f<P: Nlp>(
    n: c_int,
    x: *mut f64,
    _new_x: c_int,
    grad: *mut f64,
    user: *mut c_void,
) -> c_int {
    guarded::<P>(user, "gradient", |nlp| {
        // SAFETY: Ipopt passes x and grad_f with n entries each, distinct buffers.
        unsafe { nlp.gradient(input(x, n), output(grad, n)) }
    })
}

unsafe extern "C" fn eval_g<P: Nlp>(
    n: c_int,
    x: *mut f64,
    _new_x: c_int,
    m: c_int,
    g: *mut f64,
    user: *mut c_void,
) -> c_int {
    guarded::<P>(user, "constraints", |nlp| {
        // SAFETY: Ipopt passes x with n entries and g with m entries, distinct buffers.
        unsafe { nlp.constraint_values(input(x, n), output(g, m)) }
    })
}

unsafe extern "C" fn eval_jac_g<P: Nlp>(
    n: c_int,
    x: *mut f64,
    _new_x: c_int,
    _m: c_int,
    nele_jac: c_int,
    rows: *mut c_int,
    cols: *mut c_int,
    values: *mut f64,
    user: *mut c_void,
) -> c_int {
    guarded::<P>(user, "constraint Jacobian", |nlp| {
        if values.is_null() {
            // SAFETY: in structure mode Ipopt passes iRow and jCol with nele_jac entries each.
            unsafe { nlp.jacobian_structure(output(rows, nele_jac), output(cols, nele_jac)) }
        } else {
            // SAFETY: in value mode Ipopt passes x (n entries) and values (nele_jac entries).
            unsafe { nlp.jacobian_values(input(x, n), output(values, nele_jac)) }
        }
    })
}

unsafe extern "C" fn eval_h<P: Nlp>(
    n: c_int,
    x: *mut f64,
    _new_x: c_int,
    obj_factor: f64,
    m: c_int,
    lambda: *mut f64,
    _new_lambda: c_int,
    nele_hess: c_int,
    rows: *mut c_int,
    cols: *mut c_int,
    values: *mut f64,
    user: *mut c_void,
) -> c_int {
    guarded::<P>(user, "Hessian", |nlp| {
        if values.is_null() {
            // SAFETY: in structure mode Ipopt passes iRow and jCol with nele_hess entries each.
            unsafe { nlp.hessian_structure(output(rows, nele_hess), output(cols, nele_hess)) }
        } else {
            // SAFETY: in value mode x has n entries, lambda m, values nele_hess.
            unsafe { nlp.hessian_values(input(x, n), obj_factor, input(lambda, m), output(values, nele_hess)) }
        }
    })
}

unsafe extern "C" fn keep_going<P: Nlp>(user: *mut c_void, _iteration: c_int) -> c_int {
    // SAFETY: the shim calls this with `context->user`, the live `CallbackState<P>` of the
    // running solve (see `guarded`).
    let state = unsafe { &*(user as *const CallbackState<'_, P>) };
    if state.panicked.get().is_some() {
        return 0;
    }
    if state.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
        state.stopped.set(true);
        return 0;
    }
    // Once per iteration, not per evaluation: a clock read, no allocation, no lock.
    if state.deadline.is_some_and(|d| Instant::now() >= d) {
        state.timed_out.set(true);
        return 0;
    }
    1
}

fn index(what: &'static str, count: usize) -> Result<c_int, IpoptError> {
    c_int::try_from(count).map_err(|_| IpoptError::TooLarge { what, count })
}

/// Solves `nlp` from the starting point in `x`, leaving Ipopt's final iterate there.
///
/// `options` are set after plan's fixed `sb=yes` and `option_file_name=""`, in order. When `stop`
/// becomes true the solve ends at the next iteration with `stopped = true`.
pub fn solve<P: Nlp>(
    nlp: &P,
    options: &[(String, OptionValue)],
    x: &mut [f64],
    stop: Option<&AtomicBool>,
) -> Result<SolveOutcome, IpoptError> {
    solve_until(nlp, options, x, stop, None)
}

/// `solve` with a wall-clock deadline, checked once per iteration: a solve still running at
/// `deadline` ends there with status `MaxCpuTime` (the time-limit status; Ipopt's own
/// `max_cpu_time` counts CPU time only, which lags the wall clock on a loaded machine).
pub(crate) fn solve_until<P: Nlp>(
    nlp: &P,
    options: &[(String, OptionValue)],
    x: &mut [f64],
    stop: Option<&AtomicBool>,
    deadline: Option<Instant>,
) -> Result<SolveOutcome, IpoptError> {
    run(nlp, options, x, stop, deadline, true)
}

/// `solve` for an options probe (see [`crate::solver::probe_options`]): not a solve of the
/// problem, so it leaves no line in the debug builds' `PLAN_TRACE_SOLVES` trace.
pub fn probe<P: Nlp>(nlp: &P, options: &[(String, OptionValue)], x: &mut [f64]) -> Result<SolveOutcome, IpoptError> {
    run(nlp, options, x, None, None, false)
}

fn run<P: Nlp>(
    nlp: &P,
    options: &[(String, OptionValue)],
    x: &mut [f64],
    stop: Option<&AtomicBool>,
    deadline: Option<Instant>,
    traced: bool,
) -> Result<SolveOutcome, IpoptError> {
    let n = nlp.variables();
    let m = nlp.constraints();
    assert_eq!(x.len(), n, "starting point length");
    let dims = (
        index("variables", n)?,
        index("constraints", m)?,
        index("Jacobian nonzeros", nlp.jacobian_nonzeros())?,
        index("Hessian nonzeros", nlp.hessian_nonzeros())?,
    );

    let mut x_lower = vec![0.0; n];
    let mut x_upper = vec![0.0; n];
    let mut g_lower = vec![0.0; m];
    let mut g_upper = vec![0.0; m];
    nlp.variable_bounds(&mut x_lower, &mut x_upper);
    nlp.constraint_bounds(&mut g_lower, &mut g_upper);

    // Owned C strings first, then the array of pointers into them.
    let mut c_strings = Vec::with_capacity(options.len());
    for (name, value) in options {
        let c_name = CString::new(name.as_str()).map_err(|_| IpoptError::OptionNul { name: name.clone() })?;
        let c_value = match value {
            OptionValue::Str(s) => {
                Some(CString::new(s.as_str()).map_err(|_| IpoptError::OptionNul { name: name.clone() })?)
            }
            _ => None,
        };
        c_strings.push((c_name, c_value));
    }
    let c_options: Vec<sys::IpoptOption> = options
        .iter()
        .zip(&c_strings)
        .map(|((_, value), (c_name, c_value))| {
            let (kind, int_value, num_value) = match value {
                OptionValue::Str(_) => (sys::OPTION_STR, 0, 0.0),
                OptionValue::Int(i) => (sys::OPTION_INT, *i, 0.0),
                OptionValue::Num(v) => (sys::OPTION_NUM, 0, *v),
            };
            sys::IpoptOption {
                name: c_name.as_ptr(),
                kind,
                str_value: c_value.as_ref().map_or(std::ptr::null::<c_char>(), |s| s.as_ptr()),
                int_value,
                num_value,
            }
        })
        .collect();

    let c_nlp = sys::Nlp {
        n: dims.0,
        m: dims.1,
        nnz_jac: dims.2,
        nnz_hess: dims.3,
        x_lower: x_lower.as_ptr(),
        x_upper: x_upper.as_ptr(),
        g_lower: g_lower.as_ptr(),
        g_upper: g_upper.as_ptr(),
        eval_f: eval_f::<P>,
        eval_grad_f: eval_grad_f::<P>,
        eval_g: eval_g::<P>,
        eval_jac_g: eval_jac_g::<P>,
        eval_h: eval_h::<P>,
    };
    let state = CallbackState {
        nlp,
        stop,
        stopped: Cell::new(false),
        deadline,
        timed_out: Cell::new(false),
        panicked: Cell::new(None),
        panic_message: RefCell::new(None),
    };
    let mut context = sys::Context {
        user: &state as *const CallbackState<'_, P> as *mut c_void,
        keep_going: Some(keep_going::<P>),
        iterations: 0,
    };
    let n_options = index("options", c_options.len())?;

    install_quiet_panic_hook();
    #[cfg(debug_assertions)]
    if traced {
        crate::solver::fault::trace_solve_started(n, m);
    }
    #[cfg(not(debug_assertions))]
    let _ = traced;
    let _serialised = SOLVE_LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let mut objective = f64::NAN;
    let mut status: c_int = 0;
    let mut rejected: c_int = 0;
    let started = Instant::now();
    // SAFETY: every pointer handed over is valid for the whole call: the bounds, options and
    // C strings are owned above and not touched until it returns; `x` has n entries; `context`
    // and `state` live on this stack frame; the callbacks are instantiated for this `P` and only
    // read through `user`. SOLVE_LOCK keeps any other Ipopt call out of this process meanwhile.
    let shim_result = unsafe {
        sys::plan_solve(
            &c_nlp,
            c_options.as_ptr(),
            n_options,
            x.as_mut_ptr(),
            &mut objective,
            &mut context,
            &mut status,
            &mut rejected,
        )
    };
    let solve_seconds = started.elapsed().as_secs_f64();
    drop(_serialised);

    match shim_result {
        sys::SHIM_SOLVED | sys::SHIM_RESTORE_FAILED => {}
        sys::SHIM_CREATE_FAILED => return Err(IpoptError::CreateFailed { variables: n, constraints: m }),
        sys::SHIM_OPTION_REJECTED => {
            let (name, value) = match usize::try_from(rejected) {
                Ok(i) => options[i].clone(),
                Err(_) if rejected == -1 => ("option_file_name".into(), OptionValue::Str(String::new())),
                Err(_) => ("sb".into(), OptionValue::Str("yes".into())),
            };
            return Err(IpoptError::OptionRejected { name, value });
        }
        other => unreachable!("ffi/ipopt_shim.c returned an undocumented code {other}"),
    }
    if let Some(callback) = state.panicked.get() {
        let message = state.panic_message.borrow_mut().take().unwrap_or_default();
        return Err(IpoptError::CallbackPanicked { callback, message });
    }
    if shim_result == sys::SHIM_RESTORE_FAILED {
        return Err(IpoptError::StdoutNotRestored);
    }
    let status = if state.timed_out.get() { SolveStatus::MaxCpuTime } else { SolveStatus::from_ipopt(status) };
    Ok(SolveOutcome {
        status,
        iterations: u32::try_from(context.iterations).unwrap_or(0),
        objective,
        solve_seconds,
        stopped: state.stopped.get(),
    })
}
