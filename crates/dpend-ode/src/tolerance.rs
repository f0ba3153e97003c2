//! Error tolerances and the weighted RMS error norm of Hairer & Wanner.

use crate::error::OdeError;

/// Relative and absolute tolerances, per state component.
///
/// The error of a step is measured in units of
/// `sk_i = atol_i + rtol_i * max(|y_old_i|, |y_new_i|)` and combined as a
/// root mean square, as in Hairer's DOPRI5 (`ITOL = 1`) and SciPy's
/// `solve_ivp`. A step is accepted when that norm is at most 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance<const N: usize> {
    rtol: [f64; N],
    atol: [f64; N],
}

impl<const N: usize> Tolerance<N> {
    /// The same `rtol` and `atol` for every component.
    ///
    /// # Errors
    /// As [`Tolerance::per_component`].
    pub fn new(rtol: f64, atol: f64) -> Result<Self, OdeError> {
        Self::per_component([rtol; N], [atol; N])
    }

    /// One `rtol` and one `atol` per component.
    ///
    /// # Errors
    /// [`OdeError::InvalidOption`] naming `rtol` or `atol` when a value is not
    /// finite, `rtol` is outside `[0, 1)`, `atol` is negative, or both are zero
    /// for a component.
    pub fn per_component(rtol: [f64; N], atol: [f64; N]) -> Result<Self, OdeError> {
        for i in 0..N {
            let (r, a) = (rtol[i], atol[i]);
            if !(r.is_finite() && (0.0..1.0).contains(&r)) {
                return Err(OdeError::InvalidOption {
                    field: "rtol",
                    value: crate::Num(r).to_string(),
                    allowed: "must be finite, >= 0 and < 1",
                });
            }
            if !(a.is_finite() && a >= 0.0) {
                return Err(OdeError::InvalidOption {
                    field: "atol",
                    value: crate::Num(a).to_string(),
                    allowed: "must be finite and >= 0",
                });
            }
            if r == 0.0 && a == 0.0 {
                return Err(OdeError::InvalidOption {
                    field: "rtol",
                    value: "0 (with atol = 0)".into(),
                    allowed: "rtol and atol must not both be zero",
                });
            }
        }
        Ok(Self { rtol, atol })
    }

    /// Relative tolerances.
    pub fn rtol(&self) -> &[f64; N] {
        &self.rtol
    }

    /// Absolute tolerances.
    pub fn atol(&self) -> &[f64; N] {
        &self.atol
    }

    /// The scale `atol_i + rtol_i * |y_i|`.
    #[inline(always)]
    pub fn scale(&self, i: usize, y_abs: f64) -> f64 {
        self.atol[i] + self.rtol[i] * y_abs
    }

    /// RMS norm of `err` in units of the scale at `max(|y0|, |y1|)`.
    #[inline(always)]
    pub fn error_norm(&self, err: &[f64; N], y0: &[f64; N], y1: &[f64; N]) -> f64 {
        let mut sum = 0.0;
        for i in 0..N {
            let sk = self.scale(i, y0[i].abs().max(y1[i].abs()));
            let e = err[i] / sk;
            sum += e * e;
        }
        (sum / N as f64).sqrt()
    }

    /// The square of [`Tolerance::error_norm`] (the mean square), computed
    /// for a short dependency chain on `err`: the reciprocal scales depend on
    /// `y0`, `y1` only, and the squares are summed pairwise.
    #[inline(always)]
    pub fn error_norm_sq(&self, err: &[f64; N], y0: &[f64; N], y1: &[f64; N]) -> f64 {
        let (mut even, mut odd) = (-0.0, -0.0);
        for i in 0..N {
            let inv = 1.0 / self.scale(i, y0[i].abs().max(y1[i].abs()));
            let e = err[i] * inv;
            if i % 2 == 0 {
                even += e * e;
            } else {
                odd += e * e;
            }
        }
        (even + odd) * (1.0 / N as f64)
    }
}

impl<const N: usize> Default for Tolerance<N> {
    /// `rtol = 1e-6`, `atol = 1e-9`.
    fn default() -> Self {
        Self {
            rtol: [1e-6; N],
            atol: [1e-9; N],
        }
    }
}
