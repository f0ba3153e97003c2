//! Long calls: off the GIL, interruptible by Ctrl-C, panics caught.
//!
//! [`interruptible`] runs the work on a scoped thread while the calling
//! thread, without the GIL, waits for it in slices of [`POLL`]; between
//! slices it takes the GIL and lets Python run its signal handlers
//! (`PyErr_CheckSignals`). A `KeyboardInterrupt` there asks the Rust work
//! to stop ([`dpend::ode::interrupt::request`]: every stepper and ensemble
//! lane checks it once per step), waits for it (within a step or a tile),
//! discards its partial result and raises. A panic in the work (a bug: no
//! input should cause one) becomes a `RuntimeError`, never a crash.

use dpend::ode::interrupt;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// How often a waiting call lets Python check for Ctrl-C.
pub const POLL: Duration = Duration::from_millis(20);

/// Run `work` off the GIL; Ctrl-C stops it. `work`'s error type is turned
/// into a Python exception by `to_py` once the GIL is back.
pub fn interruptible<T, E, W, C>(py: Python<'_>, work: W, to_py: C) -> PyResult<T>
where
    T: Send,
    E: Send,
    W: FnOnce() -> Result<T, E> + Send,
    C: FnOnce(Python<'_>, E) -> PyErr,
{
    let scope = interrupt::Scope::enter();
    let done = AtomicBool::new(false);
    let waiter = std::thread::current();
    let (done, waiter) = (&done, &waiter);
    let outcome = std::thread::scope(|s| {
        let handle = s.spawn(move || {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(work));
            done.store(true, Ordering::Release);
            waiter.unpark();
            r
        });
        let mut interrupted: Option<PyErr> = None;
        loop {
            py.detach(|| {
                if !done.load(Ordering::Acquire) {
                    std::thread::park_timeout(POLL);
                }
            });
            if done.load(Ordering::Acquire) {
                break;
            }
            if interrupted.is_none() {
                if let Err(e) = py.check_signals() {
                    interrupt::request();
                    interrupted = Some(e);
                }
            }
        }
        let joined = py.detach(|| handle.join());
        (joined, interrupted)
    });
    // A request from another thread's Ctrl-C stops this work too, and work
    // that cannot fail (a map) then returns meaningless values: discard them.
    let stopped = interrupt::requested();
    drop(scope);
    match outcome {
        (_, Some(e)) => Err(e),
        (Ok(Ok(_)), None) if stopped => Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
            "interrupted (Ctrl-C during the run)",
        )),
        (Ok(Ok(Ok(v))), None) => Ok(v),
        (Ok(Ok(Err(e))), None) => Err(to_py(py, e)),
        (Ok(Err(panic)) | Err(panic), None) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            Err(PyRuntimeError::new_err(format!(
                "dpend internal error (please report it): {what}"
            )))
        }
    }
}

/// [`interruptible`] for work that cannot fail.
#[allow(dead_code)] // the map bindings
pub fn interruptible_infallible<T, W>(py: Python<'_>, work: W) -> PyResult<T>
where
    T: Send,
    W: FnOnce() -> T + Send,
{
    interruptible(
        py,
        move || Ok::<T, std::convert::Infallible>(work()),
        |_, e| match e {},
    )
}

/// Whether a Rust-side interrupt is pending (work that ignores steppers,
/// such as a map's tiles, checks this after it ran).
#[allow(dead_code)] // the map bindings
pub fn was_interrupted() -> bool {
    interrupt::requested()
}
