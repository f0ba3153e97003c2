//! Zero-phase low-pass filtering and differentiation of measured signals.
//!
//! A rig's log holds angles sampled at about 500 Hz with jittered time
//! stamps, quantised by the encoders. Velocities and accelerations for an
//! identification come from the angles low-passed without phase lag and
//! then differentiated:
//!
//! - [`Butterworth::low_pass`]: the digital Butterworth low-pass of order
//!   `N` with cut-off `f_c` at sampling rate `f_s`, designed as SciPy's
//!   `scipy.signal.butter(N, f_c, fs=f_s)` does (analog prototype poles
//!   `−exp(iπm/2N)`, `m = −N+1, −N+3, …, N−1`, the bilinear transform with
//!   the cut-off prewarped to `2 f_s tan(π f_c / f_s)`, expanded to the
//!   transfer function `b(z)/a(z)`);
//! - [`Butterworth::filtfilt`]: the forward–backward filter with SciPy's
//!   `filtfilt(b, a, x)` defaults (odd extension of `padlen = 3 (N + 1)`
//!   samples at each end, initial conditions [`lfilter_zi`] scaled by the
//!   first sample of each pass): gain `|H|²`, no phase;
//! - [`derivative`]: `df/dt` on a non-uniform grid, second order everywhere
//!   (central in the interior, one-sided at the ends), as NumPy's
//!   `numpy.gradient(f, t, edge_order=2)`.
//!
//! The filter acts on the samples as if they were uniformly spaced at the
//! log's mean rate ([`mean_rate`]); the derivative uses the true stamps.
//! Both are checked against SciPy and NumPy (`scripts/filter_reference.py`,
//! `crates/dpend-rig/tests/data/scipy_filter.txt`).

use crate::error::RigError;
use nalgebra::Complex;

/// The highest Butterworth order [`Butterworth::low_pass`] designs.
pub const MAX_ORDER: usize = 8;

/// The lowest cut-off, as a fraction of the sampling rate, a design takes.
pub const MIN_RELATIVE_CUTOFF: f64 = 1e-6;

/// The largest `|Σb / Σa − 1|` (the filter's gain at zero frequency, exactly
/// 1 for a Butterworth low-pass) that a design may show before its
/// transfer-function coefficients are taken to have lost the filter.
pub const DC_GAIN_TOLERANCE: f64 = 1e-6;

/// A digital low-pass filter as a transfer function
/// `H(z) = (b0 + b1 z⁻¹ + …) / (1 + a1 z⁻¹ + …)`.
///
/// ```
/// use dpend_rig::filter::Butterworth;
/// // scipy.signal.butter(2, 5, fs=500)
/// let f = Butterworth::low_pass(2, 5.0, 500.0)?;
/// assert!((f.b[0] - 9.446918438401507e-4).abs() < 1e-18);
/// assert!((f.a[1] + 1.911197067426073).abs() < 1e-15);
/// # Ok::<(), dpend_rig::RigError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Butterworth {
    /// Numerator coefficients `b0..bN`.
    pub b: Vec<f64>,
    /// Denominator coefficients `a0..aN`, `a0 = 1`.
    pub a: Vec<f64>,
    /// Order `N`.
    pub order: usize,
    /// Cut-off frequency (−3 dB of one pass), Hz.
    pub cutoff: f64,
    /// Sampling rate the design assumes, Hz.
    pub rate: f64,
}

fn filter_error(message: String) -> RigError {
    RigError::Filter { message }
}

/// The coefficients of `Π (x − r_k)`, highest power first (NumPy's `poly`).
fn poly(roots: &[Complex<f64>]) -> Vec<Complex<f64>> {
    let mut c = vec![Complex::new(1.0, 0.0)];
    for r in roots {
        let mut next = vec![Complex::new(0.0, 0.0); c.len() + 1];
        for (k, ck) in c.iter().enumerate() {
            next[k] += *ck;
            next[k + 1] -= *ck * *r;
        }
        c = next;
    }
    c
}

impl Butterworth {
    /// The Butterworth low-pass of `order` (1 to [`MAX_ORDER`]) with
    /// `cutoff` Hz at the sampling rate `rate` Hz, as
    /// `scipy.signal.butter(order, cutoff, fs=rate)`.
    ///
    /// # Errors
    /// [`RigError::Filter`] for an order outside 1..=[`MAX_ORDER`], a rate
    /// that is not a finite number > 0, a cut-off outside (0, rate/2) or
    /// below [`MIN_RELATIVE_CUTOFF`] of the rate, or a
    /// design whose coefficients lose the filter in floating point (its
    /// zero-frequency gain off by more than [`DC_GAIN_TOLERANCE`]: a high
    /// order at a cut-off far below the rate).
    pub fn low_pass(order: usize, cutoff: f64, rate: f64) -> Result<Self, RigError> {
        if !(1..=MAX_ORDER).contains(&order) {
            return Err(filter_error(format!(
                "order {order} is not one of 1 to {MAX_ORDER}"
            )));
        }
        if !(rate.is_finite() && rate > 0.0) {
            return Err(filter_error(format!(
                "sampling rate {rate} Hz must be a finite number > 0"
            )));
        }
        let nyquist = rate / 2.0;
        if !(cutoff.is_finite() && cutoff > 0.0 && cutoff < nyquist) {
            return Err(filter_error(format!(
                "cut-off {cutoff} Hz must be > 0 and below half the sampling rate ({nyquist} Hz \
                 at {rate} Hz)"
            )));
        }
        if cutoff < MIN_RELATIVE_CUTOFF * rate {
            return Err(filter_error(format!(
                "cut-off {cutoff} Hz is below a millionth of the sampling rate ({rate} Hz): check \
                 the time stamps' unit (seconds), or raise the cut-off"
            )));
        }
        // scipy.signal.iirfilter: Wn normalised to Nyquist, then fs = 2.
        let wn = cutoff / nyquist;
        let fs = 2.0;
        let warped = 2.0 * fs * (std::f64::consts::PI * wn / fs).tan();
        // buttap: poles −exp(iπm/2N), m = −N+1, −N+3, …, N−1; no zeros; k = 1.
        let n = order as f64;
        let poles: Vec<Complex<f64>> = (0..order)
            .map(|j| {
                let m = -n + 1.0 + 2.0 * j as f64;
                -(Complex::new(0.0, std::f64::consts::PI * m / (2.0 * n))).exp()
            })
            .collect();
        // lp2lp_zpk: scale the poles by wo; k · wo^degree.
        let poles: Vec<Complex<f64>> = poles.iter().map(|p| p * warped).collect();
        let k = warped.powi(order as i32);
        // bilinear_zpk with fs = 2: z → (fs2 + z)/(fs2 − z); the zeros at
        // infinity go to −1; k · real(Π(fs2 − z) / Π(fs2 − p)).
        let fs2 = 2.0 * fs;
        let pz: Vec<Complex<f64>> = poles
            .iter()
            .map(|p| (Complex::new(fs2, 0.0) + p) / (Complex::new(fs2, 0.0) - p))
            .collect();
        let zz = vec![Complex::new(-1.0, 0.0); order];
        let prod_p = poles.iter().fold(Complex::new(1.0, 0.0), |acc, p| {
            acc * (Complex::new(fs2, 0.0) - p)
        });
        let kz = k * (Complex::new(1.0, 0.0) / prod_p).re;
        // zpk2tf: b = k poly(z), a = poly(p), real parts (conjugate pairs).
        let b: Vec<f64> = poly(&zz).iter().map(|c| kz * c.re).collect();
        let a: Vec<f64> = poly(&pz).iter().map(|c| c.re).collect();
        let dc = b.iter().sum::<f64>() / a.iter().sum::<f64>();
        if (dc - 1.0).abs().is_nan() || (dc - 1.0).abs() > DC_GAIN_TOLERANCE {
            return Err(filter_error(format!(
                "order {order} at cut-off {cutoff} Hz and rate {rate} Hz cannot be represented \
                 as a transfer function in floating point (its gain at zero frequency comes \
                 out as {dc} instead of 1): lower the order or raise the cut-off"
            )));
        }
        Ok(Self {
            b,
            a,
            order,
            cutoff,
            rate,
        })
    }

    /// The samples of odd extension at each end: `3 (N + 1)`, SciPy's
    /// default `padlen = 3 · max(len(a), len(b))`.
    pub fn padlen(&self) -> usize {
        3 * self.a.len().max(self.b.len())
    }

    /// The forward–backward (zero-phase) filtering of `x`, as
    /// `scipy.signal.filtfilt(b, a, x)` with its defaults.
    ///
    /// # Errors
    /// [`RigError::Filter`] when `x` has no more than [`Butterworth::padlen`]
    /// samples (SciPy's "the length of the input vector x must be greater
    /// than padlen").
    pub fn filtfilt(&self, x: &[f64]) -> Result<Vec<f64>, RigError> {
        let pad = self.padlen();
        let n = x.len();
        if n <= pad {
            return Err(filter_error(format!(
                "{n} samples are too few for the order-{} filter's forward–backward pass: it \
                 needs more than {pad}",
                self.order
            )));
        }
        let (first, last) = (x[0], x[n - 1]);
        let mut ext = Vec::with_capacity(n + 2 * pad);
        ext.extend((1..=pad).rev().map(|k| 2.0 * first - x[k]));
        ext.extend_from_slice(x);
        ext.extend((1..=pad).map(|k| 2.0 * last - x[n - 1 - k]));
        let zi = lfilter_zi(&self.b, &self.a);
        let z0: Vec<f64> = zi.iter().map(|z| z * ext[0]).collect();
        let mut y = lfilter(&self.b, &self.a, &ext, &z0);
        y.reverse();
        let z0: Vec<f64> = zi.iter().map(|z| z * y[0]).collect();
        let mut y = lfilter(&self.b, &self.a, &y, &z0);
        y.reverse();
        Ok(y[pad..pad + n].to_vec())
    }

    /// How long the filter's impulse response takes to fall, for good, below
    /// `1e-3` of its peak, s: the transient at the ends of a record (and at
    /// any gap in its time stamps) that an identification leaves out.
    pub fn transient(&self) -> f64 {
        // Long enough for any order: the slowest pole of order 8 decays to
        // 1e-3 within 6 / cutoff seconds; 20 are taken. Two streaming passes
        // (the peak, then the last sample above 1e-3 of it): no storage.
        let len = ((20.0 * self.rate / self.cutoff).ceil() as usize).max(64);
        let mut peak = 0.0f64;
        self.impulse_response(len, |_, y| peak = peak.max(y.abs()));
        let mut last = 0;
        self.impulse_response(len, |k, y| {
            if y.abs() > 1e-3 * peak {
                last = k;
            }
        });
        (last + 1) as f64 / self.rate
    }

    /// The first `len` samples of the impulse response, each handed to `f`.
    fn impulse_response(&self, len: usize, mut f: impl FnMut(usize, f64)) {
        let m = self.a.len().min(self.b.len());
        let mut z = vec![0.0; m.saturating_sub(1)];
        for k in 0..len {
            let x = if k == 0 { 1.0 } else { 0.0 };
            let y = if m > 1 {
                z[0] + self.b[0] * x
            } else {
                self.b[0] * x
            };
            for j in 0..m.saturating_sub(2) {
                z[j] = z[j + 1] + x * self.b[j + 1] - y * self.a[j + 1];
            }
            if m > 1 {
                z[m - 2] = x * self.b[m - 1] - y * self.a[m - 1];
            }
            f(k, y);
        }
    }
}

/// `scipy.signal.lfilter(b, a, x, zi=z0)`: the direct form II transposed
/// filter (`a[0] = 1`, `b` and `a` of equal length), started from the
/// delays `z0` (`len(a) − 1` of them).
pub fn lfilter(b: &[f64], a: &[f64], x: &[f64], z0: &[f64]) -> Vec<f64> {
    let m = a.len().min(b.len());
    let mut z = z0.to_vec();
    z.resize(m.saturating_sub(1), 0.0);
    let mut y = Vec::with_capacity(x.len());
    for &xn in x {
        let yn = if m > 1 { z[0] + b[0] * xn } else { b[0] * xn };
        for k in 0..m.saturating_sub(2) {
            z[k] = z[k + 1] + xn * b[k + 1] - yn * a[k + 1];
        }
        if m > 1 {
            z[m - 2] = xn * b[m - 1] - yn * a[m - 1];
        }
        y.push(yn);
    }
    y
}

/// `scipy.signal.lfilter_zi(b, a)`: the delays of the filter's steady state
/// under a unit step, for `a[0] = 1` and `b`, `a` of equal length.
///
/// SciPy solves `zi = A zi + B` by LU; the steady state also has the closed
/// form `zi[k] = Σ_{j>k} (b[j] − a[j] y)` with the steady output
/// `y = Σb / Σa`, which this evaluates (with compensated sums). It is the
/// same solution, without the linear system's condition number (up to 10⁸
/// for a low cut-off): SciPy's own result is off by up to ~10⁻¹⁰ of it there
/// (`tests/data/scipy_filter.txt` holds both and the exact one).
pub fn lfilter_zi(b: &[f64], a: &[f64]) -> Vec<f64> {
    let n = a.len().min(b.len());
    if n < 2 {
        return Vec::new();
    }
    let y = fsum(&b[..n]) / fsum(&a[..n]);
    let mut zi = vec![0.0; n - 1];
    let mut acc = 0.0;
    for k in (0..n - 1).rev() {
        acc += b[k + 1] - a[k + 1] * y;
        zi[k] = acc;
    }
    zi
}

/// A sum with Neumaier's compensation.
fn fsum(v: &[f64]) -> f64 {
    let (mut s, mut c) = (0.0f64, 0.0f64);
    for &x in v {
        let t = s + x;
        c += if s.abs() >= x.abs() {
            (s - t) + x
        } else {
            (x - t) + s
        };
        s = t;
    }
    s + c
}

/// The mean sampling rate of the stamps `t`, Hz: `(n − 1) / (t_last − t_0)`
/// (0 for fewer than two stamps or a zero span).
pub fn mean_rate(t: &[f64]) -> f64 {
    match (t.first(), t.last()) {
        (Some(a), Some(b)) if t.len() > 1 && b > a => (t.len() - 1) as f64 / (b - a),
        _ => 0.0,
    }
}

/// `df/dt` of samples `f` at strictly increasing stamps `t`: the
/// derivative of the quadratic through each sample and its neighbours
/// (`numpy.gradient(f, t, edge_order=2)`): with `h₁ = tᵢ − tᵢ₋₁`,
/// `h₂ = tᵢ₊₁ − tᵢ`,
///
/// ```text
///   f'ᵢ = −h₂/(h₁(h₁+h₂)) fᵢ₋₁ + (h₂−h₁)/(h₁h₂) fᵢ + h₁/(h₂(h₁+h₂)) fᵢ₊₁
/// ```
///
/// and the one-sided second-order formulas on the first and last three
/// samples. The error is `O(h²)` on any grid.
///
/// ```
/// let t = [0.0, 0.1, 0.25, 0.3];
/// let f: Vec<f64> = t.iter().map(|t| t * t).collect();
/// let d = dpend_rig::filter::derivative(&t, &f)?;
/// for (t, d) in t.iter().zip(d) { assert!((d - 2.0 * t).abs() < 1e-12); }
/// # Ok::<(), dpend_rig::RigError>(())
/// ```
///
/// # Errors
/// [`RigError::Filter`] for fewer than 3 samples, `t` and `f` of different
/// lengths, or stamps that do not increase strictly.
pub fn derivative(t: &[f64], f: &[f64]) -> Result<Vec<f64>, RigError> {
    let n = t.len();
    if n != f.len() {
        return Err(filter_error(format!(
            "{} stamps for {} samples: a derivative needs one stamp per sample",
            n,
            f.len()
        )));
    }
    if n < 3 {
        return Err(filter_error(format!(
            "{n} samples are too few for a second-order derivative: it needs at least 3"
        )));
    }
    if let Some(k) =
        (1..n).find(|&k| t[k].partial_cmp(&t[k - 1]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(filter_error(format!(
            "stamp {k} ({}) does not exceed the one before ({}): a derivative needs strictly \
             increasing stamps",
            t[k],
            t[k - 1]
        )));
    }
    let mut d = vec![0.0; n];
    for i in 1..n - 1 {
        let (h1, h2) = (t[i] - t[i - 1], t[i + 1] - t[i]);
        d[i] = -h2 / (h1 * (h1 + h2)) * f[i - 1]
            + (h2 - h1) / (h1 * h2) * f[i]
            + h1 / (h2 * (h1 + h2)) * f[i + 1];
    }
    let (h1, h2) = (t[1] - t[0], t[2] - t[1]);
    d[0] = -(2.0 * h1 + h2) / (h1 * (h1 + h2)) * f[0] + (h1 + h2) / (h1 * h2) * f[1]
        - h1 / (h2 * (h1 + h2)) * f[2];
    let (h1, h2) = (t[n - 2] - t[n - 3], t[n - 1] - t[n - 2]);
    d[n - 1] = h2 / (h1 * (h1 + h2)) * f[n - 3] - (h1 + h2) / (h1 * h2) * f[n - 2]
        + (2.0 * h2 + h1) / (h2 * (h1 + h2)) * f[n - 1];
    Ok(d)
}
