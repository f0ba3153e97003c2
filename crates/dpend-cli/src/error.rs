//! The user's mistakes (exit code 2) and how numbers appear in messages.

/// A configuration problem: the user's input is wrong (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// `Err(UsageError(msg))`.
pub fn usage<T>(msg: impl Into<String>) -> Result<T, UsageError> {
    Err(UsageError(msg.into()))
}

/// The most memory a command may hold for a result it keeps whole (a series
/// to fit or to draw), bytes: 1 GiB. Streams (simulate, poincare, map) are
/// not bound by it; a request above it is refused before any work.
pub const MEMORY_CAP: f64 = (1u64 << 30) as f64;

/// An analysis error as the CLI reports it: a bad option is a usage error
/// (exit 2), anything else (an integration that failed) a runtime one.
pub fn analysis_error(e: dpend::analysis::AnalysisError) -> anyhow::Error {
    match e {
        dpend::analysis::AnalysisError::InvalidOption { .. } => UsageError(e.to_string()).into(),
        other => other.into(),
    }
}

/// Refuse up front a request that would keep `count` items of `bytes_each`
/// bytes in memory beyond [`MEMORY_CAP`], naming the flags that set `count`.
///
/// # Errors
/// A [`UsageError`] with the size it would need.
pub fn check_memory(count: f64, bytes_each: f64, flags: &str) -> Result<(), UsageError> {
    let bytes = count * bytes_each;
    if bytes.is_finite() && bytes <= MEMORY_CAP {
        return Ok(());
    }
    let gib = bytes / MEMORY_CAP;
    usage(format!(
        "{flags} ask for {} samples held in memory, about {} GiB; the cap is 1 GiB \
         (see docs/cli.md): raise --dt or lower --t-end",
        Num(count.ceil()),
        Num((gib * 10.0).ceil() / 10.0)
    ))
}

/// A number as a message shows it (`1e-300`, not a 300-digit decimal).
pub use dpend::ode::Num;

/// A line on stderr. A failure to write it is ignored: stderr is where
/// failures are reported, so there is nowhere left to say it (the exit code
/// still tells).
macro_rules! note {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// A line on stdout; a write error returns from the enclosing function (a
/// closed pipe then ends the program quietly with exit 0, any other error
/// exits 1 with a message: see `main`).
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout(), $($t)*)?;
    }};
}

pub(crate) use {note, say};
