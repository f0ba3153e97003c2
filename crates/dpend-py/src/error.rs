//! Rust errors as Python exceptions: a bad argument is a `ValueError` with
//! the message the CLI prints; a run that fails is a
//! `dpend.IntegrationError` (a `RuntimeError`) carrying the time `t` it
//! reached; an interrupted run is a `KeyboardInterrupt`.

use dpend::analysis::AnalysisError;
use dpend::hybrid::HybridError;
use dpend::models::ModelError;
use dpend::ode::OdeError;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    dpend,
    IntegrationError,
    PyRuntimeError,
    "An integration that could not go on (a non-finite state, a step size that \
     collapsed, too many steps, an implicit method that did not converge).\n\n\
     Attributes: `t`, the time (s) the run reached; `message`, the reason."
);

/// A `ValueError` with `msg`.
pub fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// An [`IntegrationError`] at time `t` (None where unknown).
pub fn integration_error(py: Python<'_>, msg: String, t: Option<f64>) -> PyErr {
    let err = IntegrationError::new_err(msg.clone());
    let v = err.value(py);
    // Setting attributes on a fresh exception instance cannot fail in
    // practice; if it did, the message still says what happened.
    let _ = v.setattr("t", t);
    let _ = v.setattr("message", msg);
    err
}

/// The exception for an integrator error.
pub fn ode(py: Python<'_>, e: OdeError) -> PyErr {
    let t = match &e {
        OdeError::InvalidOption { .. } => return value_error(e.to_string()),
        OdeError::Interrupted { .. } => return PyKeyboardInterrupt::new_err("interrupted"),
        OdeError::NonFinite { t }
        | OdeError::StepSizeTooSmall { t, .. }
        | OdeError::NoConvergence { t, .. }
        | OdeError::TooManySteps { t, .. } => *t,
    };
    integration_error(py, format!("integration failed: {e}"), Some(t))
}

/// The exception for a model error (always a bad argument).
pub fn model(e: ModelError) -> PyErr {
    value_error(e.to_string())
}

/// The exception for an analysis error.
pub fn analysis(py: Python<'_>, e: AnalysisError) -> PyErr {
    match e {
        AnalysisError::Ode(o) => ode(py, o),
        AnalysisError::Model(m) => model(m),
        other @ AnalysisError::InvalidOption { .. } => value_error(other.to_string()),
        // A Newton iteration that did not converge is a runtime failure.
        other @ AnalysisError::NotConverged { .. } => {
            integration_error(py, other.to_string(), None)
        }
    }
}

/// The exception for a friction/drive simulation error.
pub fn hybrid(py: Python<'_>, e: HybridError) -> PyErr {
    match e {
        HybridError::Ode(o) => ode(py, o),
        HybridError::Stalled { t, .. } | HybridError::TooManySwitches { t, .. } => {
            integration_error(py, format!("integration failed: {e}"), Some(t))
        }
        other @ HybridError::Invalid { .. } => value_error(other.to_string()),
    }
}

/// The exception for a CLI-layer (scenario file, option) error.
pub fn usage(e: dpend_cli::error::UsageError) -> PyErr {
    value_error(e.0)
}
