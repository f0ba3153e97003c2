//! Errors of the analyses.

use dpend_models::ModelError;
use dpend_ode::OdeError;
use thiserror::Error;

/// Why an analysis could not run.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AnalysisError {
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
    /// The integrator failed.
    #[error(transparent)]
    Ode(#[from] OdeError),
    /// The model description is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// An iteration (Newton's, for a periodic orbit) did not converge.
    #[error("{what} (after {iterations} iterations, residual {residual:e})")]
    NotConverged {
        /// What failed, in words.
        what: &'static str,
        /// Iterations done.
        iterations: usize,
        /// The last residual.
        residual: f64,
    },
}

pub(crate) fn invalid<T>(
    field: &'static str,
    value: impl ToString,
    allowed: &'static str,
) -> Result<T, AnalysisError> {
    // A float's `Display` never uses an exponent (1e-300 prints as 300
    // digits); long numerals are shown compactly, exact to the last digit.
    let text = value.to_string();
    let value = match text.parse::<f64>() {
        Ok(v) if text.len() > 20 => dpend_ode::Num(v).to_string(),
        _ => text,
    };
    Err(AnalysisError::InvalidOption {
        field,
        value,
        allowed,
    })
}
