//! Errors of the integrators.

use thiserror::Error;

/// Why an integration could not be set up or could not continue.
///
/// Every variant that happens during a run says *when* (the time `t`), so a
/// user can see how far the run got.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OdeError {
    /// An option is outside its allowed range.
    #[error("invalid option `{field}` = {value}: {allowed}")]
    InvalidOption {
        /// The option's name.
        field: &'static str,
        /// The value given, as text.
        value: String,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// The state or its derivative became NaN or infinite.
    #[error("the state became non-finite (NaN or infinite) at t = {t}")]
    NonFinite {
        /// Time of the last finite state.
        t: f64,
    },
    /// The step size fell below what floating point can resolve at `t`.
    #[error("step size {h:e} too small at t = {t} (the problem may be stiff or singular there)")]
    StepSizeTooSmall {
        /// Time where the step size collapsed.
        t: f64,
        /// The step size that was rejected.
        h: f64,
    },
    /// The stage equations of an implicit method ([`crate::Gauss`]) did not
    /// converge: the fixed step is too large for fixed-point iteration there
    /// (roughly `|h| L ≳ 1`, L the Lipschitz constant of f).
    #[error("the stage equations did not converge in {iterations} iterations at t = {t} (h = {h:e}; take a smaller step)")]
    NoConvergence {
        /// Time at the start of the failed step.
        t: f64,
        /// The (signed) step that was tried.
        h: f64,
        /// The iteration limit.
        iterations: u32,
    },
    /// The run needed more steps than `max_steps` allows.
    #[error("more than {max_steps} steps needed; stopped at t = {t} (raise max_steps)")]
    TooManySteps {
        /// Time reached.
        t: f64,
        /// The limit.
        max_steps: u64,
    },
    /// The run was stopped from outside ([`crate::interrupt::request`]).
    #[error("interrupted at t = {t}")]
    Interrupted {
        /// Time reached.
        t: f64,
    },
}

pub(crate) fn check_finite(field: &'static str, v: f64) -> Result<(), OdeError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(OdeError::InvalidOption {
            field,
            value: crate::Num(v).to_string(),
            allowed: "must be a finite number",
        })
    }
}
