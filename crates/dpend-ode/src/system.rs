//! The vector field `y' = f(t, y)` on a fixed-size state.

use crate::arith::madd;

/// A first-order system `y' = f(t, y)` with state `[f64; N]`.
///
/// The state lives on the stack and the right-hand side is a generic
/// parameter of every integrator, so it is inlined into the step loop.
/// Closures `Fn(f64, &[f64; N]) -> [f64; N]` implement it.
///
/// ```
/// use dpend_ode::System;
/// let decay = |_t: f64, y: &[f64; 1]| [-y[0]];
/// assert_eq!(decay.rhs(0.0, &[2.0]), [-2.0]);
/// ```
pub trait System<const N: usize> {
    /// The derivative `f(t, y)`.
    fn rhs(&self, t: f64, y: &[f64; N]) -> [f64; N];
}

impl<F, const N: usize> System<N> for F
where
    F: Fn(f64, &[f64; N]) -> [f64; N],
{
    #[inline(always)]
    fn rhs(&self, t: f64, y: &[f64; N]) -> [f64; N] {
        self(t, y)
    }
}

/// `y + h * sum_j(c_j * k_j)`: the stage combination every Runge–Kutta step uses.
///
/// The newest stage, `k[M - 1]`, is the one the caller has just computed and
/// the next one waits for, so it comes last: `y + h * sum_{j<M-1}(c_j k_j)`
/// is formed from the older stages first (in the shadow of the newest
/// evaluation), and only one multiply-add (`+ (h c_{M-1}) k_{M-1}`, fused
/// where the build has FMA: [`crate::arith::madd`]) follows the newest stage.
#[inline(always)]
pub(crate) fn axpy_n<const N: usize, const M: usize>(
    y: &[f64; N],
    h: f64,
    coef: [f64; M],
    k: [&[f64; N]; M],
) -> [f64; N] {
    let mut out = *y;
    if M == 0 {
        return out;
    }
    let h_last = h * coef[M - 1];
    for (i, o) in out.iter_mut().enumerate() {
        if M > 1 {
            // -0.0 is the additive identity: the first add folds away.
            let mut acc = -0.0;
            for j in 0..M - 1 {
                acc = madd(coef[j], k[j][i], acc);
            }
            *o = madd(h, acc, *o);
        }
        *o = madd(h_last, k[M - 1][i], *o);
    }
    out
}

/// True when every component is finite.
#[inline]
pub(crate) fn all_finite<const N: usize>(y: &[f64; N]) -> bool {
    y.iter().all(|v| v.is_finite())
}
