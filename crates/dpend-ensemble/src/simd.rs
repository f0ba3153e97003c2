//! Which vector instructions the lanes run on, and the `DPEND_SIMD`
//! environment variable that caps them.
//!
//! [`crate::engine::run_tile`] runs the tile loop inside `pulp`'s runtime
//! dispatch: the AVX-512 copy (x86-64-v4) on a CPU that has it, else the
//! AVX2+FMA copy (x86-64-v3), else the build's baseline. Every copy performs
//! the same operations and rounds alike, so the choice changes the speed
//! and never the bits (tested: `tests/simd.rs` runs a map under each cap).
//!
//! `DPEND_SIMD` caps the choice, for a benchmark of the AVX2 lanes on an
//! AVX-512 machine, or to rule the wide vectors out when something seems
//! off:
//!
//! | `DPEND_SIMD` | the lanes run on |
//! |---|---|
//! | unset, empty or `auto` | the best the CPU has |
//! | `avx512` | AVX-512 if the CPU has it, else as `avx2` |
//! | `avx2` | AVX2+FMA if the CPU has it, else the baseline |
//! | `baseline` | the build's own target (x86-64-v3 in this workspace's builds, `.cargo/config.toml`) |
//!
//! The variable is read once, at the first map of the process. A value
//! outside the table is refused by every `dpend` command before it starts
//! and by the Python package's maps, with an error naming the variable and
//! the values it takes ([`from_env`]); the engine itself falls back to
//! `auto`.

use std::sync::OnceLock;

/// The environment variable's name.
pub const ENV: &str = "DPEND_SIMD";

/// The most the lanes may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cap {
    /// The best the CPU has.
    Auto,
    /// At most AVX2+FMA (x86-64-v3).
    Avx2,
    /// The build's baseline: no runtime-dispatched copy.
    Baseline,
}

impl Cap {
    /// Parses a `DPEND_SIMD` value (case-insensitive, surrounding blanks
    /// ignored).
    ///
    /// # Errors
    /// A message naming the variable, the value and the values it takes.
    pub fn parse(value: &str) -> Result<Self, String> {
        match value.trim().to_ascii_lowercase().as_str() {
            "" | "auto" | "avx512" => Ok(Cap::Auto),
            "avx2" => Ok(Cap::Avx2),
            "baseline" => Ok(Cap::Baseline),
            _ => Err(refused(value)),
        }
    }
}

/// The cap the environment asks for (`Auto` when `DPEND_SIMD` is unset).
///
/// # Errors
/// [`Cap::parse`]'s, or a value that is not Unicode.
pub fn from_env() -> Result<Cap, String> {
    match std::env::var(ENV) {
        Ok(v) => Cap::parse(&v),
        Err(std::env::VarError::NotPresent) => Ok(Cap::Auto),
        Err(std::env::VarError::NotUnicode(v)) => Err(refused(v)),
    }
}

/// The message for a value outside the table.
fn refused(value: impl std::fmt::Debug) -> String {
    format!(
        "{ENV}={value:?}: not a vector instruction cap; use auto, avx512, avx2 or baseline \
         (or leave it unset)"
    )
}

/// The cap in force: the environment's at the first call, `Auto` if that
/// was not a valid value.
pub fn cap() -> Cap {
    static CAP: OnceLock<Cap> = OnceLock::new();
    *CAP.get_or_init(|| from_env().unwrap_or(Cap::Auto))
}

/// The dispatch target under `cap` on this CPU.
pub fn arch_for(cap: Cap) -> pulp::Arch {
    match cap {
        Cap::Auto => pulp::Arch::new(),
        Cap::Avx2 => match pulp::Arch::new() {
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            pulp::Arch::V4(_) => match pulp::x86::V3::try_new() {
                Some(v3) => pulp::Arch::V3(v3),
                None => pulp::Arch::Scalar,
            },
            a => a,
        },
        Cap::Baseline => pulp::Arch::Scalar,
    }
}

/// The dispatch target of the lanes in this process ([`arch_for`] of
/// [`cap`], detected once).
pub fn arch() -> pulp::Arch {
    static ARCH: OnceLock<pulp::Arch> = OnceLock::new();
    *ARCH.get_or_init(|| arch_for(cap()))
}

/// What the lanes run on under `cap` on this CPU, in words: `AVX-512`,
/// `AVX2` or `baseline` (the build's own target).
pub fn name_for(cap: Cap) -> &'static str {
    name_of(arch_for(cap))
}

/// The words for a dispatch target.
fn name_of(arch: pulp::Arch) -> &'static str {
    match arch {
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        pulp::Arch::V4(_) => "AVX-512",
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        pulp::Arch::V3(_) => "AVX2",
        _ => "baseline",
    }
}

/// What the lanes run on in this process (the name of [`arch`]).
pub fn name() -> &'static str {
    name_of(arch())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_parsed_and_bad_ones_named() {
        assert_eq!(Cap::parse("AVX2 "), Ok(Cap::Avx2));
        assert_eq!(Cap::parse(""), Ok(Cap::Auto));
        assert_eq!(Cap::parse("avx512"), Ok(Cap::Auto));
        assert_eq!(Cap::parse("Baseline"), Ok(Cap::Baseline));
        let Err(e) = Cap::parse("sse9") else {
            panic!("sse9 accepted")
        };
        assert!(
            e.contains("DPEND_SIMD=\"sse9\"") && e.contains("avx2"),
            "{e}"
        );
    }

    #[test]
    fn a_cap_never_raises_the_level() {
        let level = |c| match name_for(c) {
            "AVX-512" => 2,
            "AVX2" => 1,
            _ => 0,
        };
        assert!(level(Cap::Avx2) <= 1);
        assert!(level(Cap::Avx2) <= level(Cap::Auto));
        assert_eq!(level(Cap::Baseline), 0);
    }
}
