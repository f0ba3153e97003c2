//! Errors of rig files, logs and fits.

use thiserror::Error;

/// What went wrong with a parameter file, a log or a fit.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RigError {
    /// A parameter file that cannot be used.
    #[error("parameter file {file}: {message}")]
    Params {
        /// The file's path as given.
        file: String,
        /// What is wrong, naming the key (and its line) where one is at fault.
        message: String,
    },
    /// A log that cannot be used.
    #[error("log {file}{}: {message}", .line.map(|l| format!(", line {l}")).unwrap_or_default())]
    Log {
        /// The file's path as given.
        file: String,
        /// The 1-based line at fault, if one is.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A replay that cannot be run or did not finish.
    #[error("replay of {file}: {message}")]
    Replay {
        /// The log's path as given.
        file: String,
        /// The simulated time at fault, s, if one is.
        t: Option<f64>,
        /// What went wrong (naming the time and row where one is at fault).
        message: String,
    },
    /// A filter that cannot be designed or applied.
    #[error("filter: {message}")]
    Filter {
        /// What is wrong, with the values at fault and their allowed range.
        message: String,
    },
    /// An identification that cannot be run, or whose result is not a
    /// usable parameter set.
    #[error("identification: {message}")]
    Fit {
        /// What is wrong, naming the parameter, option or file at fault.
        message: String,
    },
}
