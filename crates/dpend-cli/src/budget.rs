//! The size of a job before it starts: output on disk, work and time.
//!
//! A request that cannot finish (an output larger than the free space
//! where it goes, members that need more steps than any map should) is
//! refused up front; a merely large one is announced on stderr with its
//! estimate, and goes on (maps then show a progress bar with the time left).

use crate::error::{note, usage, Num, UsageError};
use std::path::Path;

/// Announce jobs estimated above these.
const ANNOUNCE_BYTES: f64 = 1e9;
const ANNOUNCE_SECONDS: f64 = 60.0;

/// Bytes for people: "5.7 MB", "137 GB" (decimal units, as `df -H`).
pub fn bytes_text(b: f64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB", "PB", "EB"];
    let mut v = b.max(0.0);
    let mut k = 0;
    while v >= 1000.0 && k + 1 < units.len() {
        v /= 1000.0;
        k += 1;
    }
    if k == 0 {
        format!("{v:.0} B")
    } else {
        format!("{v:.1} {}", units[k])
    }
}

/// Seconds for people: "40 s", "3.2 min", "16 h", "2.1 days".
pub fn time_text(s: f64) -> String {
    if !s.is_finite() {
        "forever".to_string()
    } else if s < 90.0 {
        format!("{s:.0} s")
    } else if s < 5400.0 {
        format!("{:.1} min", s / 60.0)
    } else if s < 172_800.0 {
        format!("{:.1} h", s / 3600.0)
    } else {
        format!("{:.1} days", s / 86_400.0)
    }
}

/// Refuse an output of `bytes` that cannot fit where `path` goes.
///
/// # Errors
/// A [`UsageError`] naming `flag`, the size and the free space.
pub fn fits_on_disk(path: &Path, bytes: f64, flag: &str) -> Result<(), UsageError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    // An unknown free space (a special file system) is no reason to refuse.
    let Ok(free) = fs4::available_space(dir) else {
        return Ok(());
    };
    if bytes > free as f64 {
        return usage(format!(
            "`{flag}` = {}: the output would take about {}, but {} holds only {} free",
            path.display(),
            bytes_text(bytes),
            dir.display(),
            bytes_text(free as f64)
        ));
    }
    Ok(())
}

/// Say on stderr what a large job will take (unless `quiet`).
pub fn announce(what: &str, bytes: f64, seconds: Option<f64>, quiet: bool) {
    let big = bytes > ANNOUNCE_BYTES || seconds.is_some_and(|s| s > ANNOUNCE_SECONDS);
    if quiet || !big {
        return;
    }
    match seconds {
        Some(s) => note!(
            "note: {what}: about {} of output and {} of computing (estimated); Ctrl-C stops it cleanly",
            bytes_text(bytes),
            time_text(s)
        ),
        None => note!(
            "note: {what}: about {} of output (estimated); Ctrl-C stops it cleanly",
            bytes_text(bytes)
        ),
    }
}

/// More steps than this per member of a map are refused: far outside what
/// a map of the double pendulum needs (10 s at 1e-9 takes ~10^3-10^4).
pub const MAX_STEPS_PER_MEMBER: f64 = 1e7;

/// Refuse members that need more than [`MAX_STEPS_PER_MEMBER`] steps.
///
/// # Errors
/// A [`UsageError`] with the estimate and what to change.
pub fn steps_in_range(steps: f64, why: &str) -> Result<(), UsageError> {
    if steps.is_finite() && steps <= MAX_STEPS_PER_MEMBER {
        return Ok(());
    }
    usage(format!(
        "the members of this map would need about {} steps each ({why}); more than {} is refused: \
         lower the velocities or --t-end, or loosen --rtol/--atol",
        Num(steps.round()),
        Num(MAX_STEPS_PER_MEMBER)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_times_read_well() {
        assert_eq!(bytes_text(5.7e6), "5.7 MB");
        assert_eq!(bytes_text(137.4e9), "137.4 GB");
        assert_eq!(bytes_text(12.0), "12 B");
        assert_eq!(time_text(40.0), "40 s");
        assert_eq!(time_text(16.0 * 3600.0), "16.0 h");
        assert_eq!(time_text(3.0 * 86_400.0), "3.0 days");
        assert!(steps_in_range(1e4, "x").is_ok());
        assert!(steps_in_range(1e8, "x").is_err());
        assert!(steps_in_range(f64::NAN, "x").is_err());
        assert!(fits_on_disk(Path::new("x.npy"), 1.0, "output").is_ok());
        let e = fits_on_disk(Path::new("x.npy"), 1e30, "output")
            .err()
            .map(|e| e.0);
        assert!(e.is_some_and(|m| m.contains("free")));
    }
}
