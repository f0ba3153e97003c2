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

use dpend::ode::{interrupt, OdeError, StepStatus, Stepper};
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

/// A stepper that, every [`POLL`] of stepping, takes the GIL for a moment
/// to let Python handle signals: a single-threaded run watched this way
/// needs no thread of its own (the fixed cost of a call stays a few µs),
/// and stops within a step of Ctrl-C with [`OdeError::Interrupted`], the
/// Python exception kept in `caught`.
pub struct Watched<'a, St> {
    inner: St,
    count: u32,
    last: std::time::Instant,
    caught: &'a std::sync::Mutex<Option<PyErr>>,
}

impl<'a, St> Watched<'a, St> {
    /// Watch `inner`; a signal's exception goes to `caught`.
    pub fn new(inner: St, caught: &'a std::sync::Mutex<Option<PyErr>>) -> Self {
        Self {
            inner,
            count: 0,
            last: std::time::Instant::now(),
            caught,
        }
    }
}

impl<St: Stepper<N>, const N: usize> Stepper<N> for Watched<'_, St> {
    fn t(&self) -> f64 {
        self.inner.t()
    }
    fn y(&self) -> &[f64; N] {
        self.inner.y()
    }
    fn t_prev(&self) -> f64 {
        self.inner.t_prev()
    }
    fn t_end(&self) -> f64 {
        self.inner.t_end()
    }
    fn step(&mut self) -> Result<StepStatus, OdeError> {
        self.count = self.count.wrapping_add(1);
        if self.count % 128 == 0 && self.last.elapsed() >= POLL {
            self.last = std::time::Instant::now();
            if let Err(e) = Python::attach(|py| py.check_signals()) {
                if let Ok(mut c) = self.caught.lock() {
                    *c = Some(e);
                }
                return Err(OdeError::Interrupted { t: self.inner.t() });
            }
        }
        self.inner.step()
    }
    fn dense(&self, t: f64) -> [f64; N] {
        self.inner.dense(t)
    }
    fn stats(&self) -> dpend::ode::Stats {
        self.inner.stats()
    }
    fn finished(&self) -> bool {
        self.inner.finished()
    }
    fn truncate(&mut self, t: f64) {
        self.inner.truncate(t)
    }
    fn proposed_step(&self) -> Option<f64> {
        self.inner.proposed_step()
    }
}
