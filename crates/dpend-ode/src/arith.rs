//! Multiply-adds that fuse where the build targets FMA.
//!
//! Every hot formula of dpend (the stage combinations of the Runge–Kutta
//! steppers, the pendulum's right-hand side, the `sin`/`cos` kernels and the
//! ensemble lanes that mirror them) writes `a * b + c` as [`madd`]. Rust never
//! contracts a multiply and an add into an FMA by itself, so the choice is
//! explicit and made once, at compile time:
//!
//! - where the target has FMA (x86-64-v3 and later, which the workspace's
//!   `.cargo/config.toml` selects, and every aarch64), [`madd`] is one fused
//!   multiply-add: one rounding instead of two, and one instruction of
//!   latency instead of two on the integrators' critical path;
//! - elsewhere it is a multiply and an add (a software `fma` call would cost
//!   more than the whole right-hand side).
//!
//! Within one build every path (a scalar trajectory, an ensemble lane, the
//! AVX-512 and AVX2 copies of the lanes chosen at run time) therefore
//! performs the same roundings, which is what makes an ensemble lane bit for
//! bit the single-trajectory result. Builds for different targets differ in
//! the last bits, as any two compilers' builds would.

/// `a * b + c`: fused (one rounding) where the target has FMA, else a
/// multiply and an add.
///
/// ```
/// use dpend_ode::arith::madd;
/// assert_eq!(madd(2.0, 3.0, 1.0), 7.0);
/// ```
#[inline(always)]
pub fn madd(a: f64, b: f64, c: f64) -> f64 {
    #[cfg(any(target_feature = "fma", target_arch = "aarch64"))]
    {
        a.mul_add(b, c)
    }
    #[cfg(not(any(target_feature = "fma", target_arch = "aarch64")))]
    {
        a * b + c
    }
}

/// True when [`madd`] fuses in this build.
pub const FUSED: bool = cfg!(any(target_feature = "fma", target_arch = "aarch64"));
