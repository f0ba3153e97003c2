//! The user's mistakes (exit code 2) and how numbers appear in messages.

/// A configuration problem: the user's input is wrong (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// `Err(UsageError(msg))`.
pub fn usage<T>(msg: impl Into<String>) -> Result<T, UsageError> {
    Err(UsageError(msg.into()))
}

/// A number as a message shows it (`1e-300`, not a 300-digit decimal).
pub use dpend::ode::Num;
