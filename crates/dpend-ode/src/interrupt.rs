//! Stopping long runs from outside: a process-wide request that every
//! stepper of this crate (and the ensemble's lanes) checks once per step.
//!
//! A host that wants Ctrl-C to stop a computation running on other threads
//! (the Python bindings, for instance) opens a [`Scope`] around the call
//! and, when the user interrupts, calls [`request`]: every stepper's next
//! [`Stepper::step`](crate::Stepper::step) then fails with
//! [`OdeError::Interrupted`], which the analyses pass on like any other
//! integration error. When the last open
//! scope closes, the request is withdrawn, so the next call runs normally.
//!
//! Work that returns no `Result` cannot say it was stopped: an ensemble map
//! (`dpend_ensemble::MapSpec::compute_rows`) ends its tiles early and leaves
//! meaningless values. Its caller checks [`requested`] before closing its
//! scope and discards them, as the Python bindings do.
//!
//! The request is process-wide on purpose: the work of one call may run on
//! any thread of a rayon pool. It stops *every* run in progress in the
//! process, which is what an interrupt means. The check is one relaxed
//! atomic load per step (a few hundred floating-point operations each), so
//! it costs nothing measurable; a program that never calls [`request`] sees
//! no change.
//!
//! ```
//! use dpend_ode::{interrupt, Dopri5, Dopri5Options, OdeError, Stepper, System};
//! struct Osc;
//! impl System<2> for Osc {
//!     fn rhs(&self, _t: f64, y: &[f64; 2]) -> [f64; 2] { [y[1], -y[0]] }
//! }
//! let scope = interrupt::Scope::enter();
//! let mut s = Dopri5::new(Osc, 0.0, [1.0, 0.0], 1e6, Dopri5Options::default())?;
//! s.step()?; // runs
//! interrupt::request();
//! assert!(matches!(s.step(), Err(OdeError::Interrupted { .. })));
//! drop(scope); // the last scope withdraws the request
//! assert!(!interrupt::requested());
//! # Ok::<(), OdeError>(())
//! ```

use crate::OdeError;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

static REQUESTED: AtomicBool = AtomicBool::new(false);
static SCOPES: Mutex<usize> = Mutex::new(0);
static OPEN: AtomicUsize = AtomicUsize::new(0);

/// Ask every run in progress to stop at its next step.
pub fn request() {
    REQUESTED.store(true, Ordering::Relaxed);
}

/// True while a stop is requested.
#[inline(always)]
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// Withdraw a request (what closing the last [`Scope`] does).
pub fn clear() {
    REQUESTED.store(false, Ordering::Relaxed);
}

/// Number of [`Scope`]s open now.
pub fn open_scopes() -> usize {
    OPEN.load(Ordering::Relaxed)
}

/// `Err(Interrupted { t })` when a stop is requested (every stepper checks it
/// once per step; loops that step without a stepper call it themselves).
#[inline(always)]
pub fn check(t: f64) -> Result<(), OdeError> {
    if requested() {
        Err(OdeError::Interrupted { t })
    } else {
        Ok(())
    }
}

/// A call that may be interrupted: while any scope is open a [`request`]
/// stays in force; when the last one closes, it is withdrawn.
#[derive(Debug)]
#[must_use = "the scope ends when dropped"]
pub struct Scope(());

impl Scope {
    /// Open a scope.
    pub fn enter() -> Self {
        let mut n = SCOPES.lock().unwrap_or_else(|e| e.into_inner());
        *n += 1;
        OPEN.store(*n, Ordering::Relaxed);
        Scope(())
    }
}

impl Drop for Scope {
    fn drop(&mut self) {
        let mut n = SCOPES.lock().unwrap_or_else(|e| e.into_inner());
        *n = n.saturating_sub(1);
        OPEN.store(*n, Ordering::Relaxed);
        if *n == 0 {
            clear();
        }
    }
}
