//! The 0–1 test for chaos on a time series (Gottwald & Melbourne).
//!
//! For a scalar observable `φ(j)`, `j = 1 … N`, sampled along an orbit, and
//! a frequency `c ∈ (π/5, 4π/5)`, the translation variables
//!
//! ```text
//!   p_c(n) = Σ_{j ≤ n} φ(j) cos(j c),    q_c(n) = Σ_{j ≤ n} φ(j) sin(j c)
//! ```
//!
//! stay bounded for regular dynamics and behave like a Brownian motion for
//! chaotic dynamics. Their mean square displacement
//!
//! ```text
//!   M_c(n) = 1/(N − n) Σ_{j ≤ N − n} [p_c(j + n) − p_c(j)]² + [q_c(j + n) − q_c(j)]²
//! ```
//!
//! minus its bounded oscillating part `V_osc = (Eφ)² (1 − cos n c) / (1 −
//! cos c)` gives `D_c(n)`, and `K_c` is the correlation coefficient of `n`
//! and `D_c(n)` over `n = 1 … n_cut` (`n_cut = N/10`). `K`, the median of
//! `K_c` over random `c` (the median removes the rare resonant `c`), is
//! near 0 for regular dynamics and near 1 for chaotic dynamics. A constant
//! `D_c` (a constant signal) counts as `K_c = 0`.
//!
//! `M_c` is computed for all `n` at once from the autocorrelation of
//! `z = p + i q` by FFT (`rustfft`), `O(N log N)` per `c` instead of
//! `O(N n_cut)`.
//!
//! *Sampling.* The test needs samples that are not oversampled: a sample
//! interval of the order of the signal's characteristic period or longer
//! (Gottwald & Melbourne 2009 §4). For the pendulum, an angle sampled every
//! 0.5–1 s (or a Poincaré section's crossings) works; samples every 0.01 s
//! make a chaotic orbit look regular over short windows.
//!
//! # References
//! - G. A. Gottwald, I. Melbourne, "A new test for chaos in deterministic
//!   systems", Proc. R. Soc. Lond. A 460 (2004) 603–611,
//!   doi:10.1098/rspa.2003.1183.
//! - G. A. Gottwald, I. Melbourne, "On the implementation of the 0–1 test
//!   for chaos", SIAM J. Appl. Dyn. Syst. 8 (2009) 129–145,
//!   doi:10.1137/080718851.

use crate::error::{invalid, AnalysisError};
use rustfft::{num_complex::Complex, FftPlanner};
use std::f64::consts::PI;

/// Options of [`zero_one_test`].
///
/// *Options* (defaults):
/// - `frequencies` (100): how many random `c` the median is taken over;
/// - `cut` (0.1): `n_cut = cut · N`, the largest displacement used;
/// - `seed` (1): the random frequencies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZeroOneOptions {
    /// Number of random frequencies `c`, 1..=10000.
    pub frequencies: usize,
    /// `n_cut / N`, in (0, 0.5].
    pub cut: f64,
    /// Seed of the frequencies.
    pub seed: u64,
}

impl Default for ZeroOneOptions {
    fn default() -> Self {
        Self {
            frequencies: 100,
            cut: 0.1,
            seed: 1,
        }
    }
}

/// What [`zero_one_test`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct ZeroOne {
    /// The median of the `K_c`: near 0 regular, near 1 chaotic.
    pub k: f64,
    /// Every frequency and its `K_c`.
    pub k_c: Vec<(f64, f64)>,
    /// `n_cut`.
    pub n_cut: usize,
}

/// The 0–1 test of the series `phi` (see the [module docs](self)).
///
/// # Errors
/// [`AnalysisError::InvalidOption`] for fewer than 100 samples, a
/// non-finite sample, or options out of range.
///
/// ```
/// use dpend_analysis::zero_one::{zero_one_test, ZeroOneOptions};
/// // The logistic map at r = 4 (chaotic) and at r = 3.5 (period 4).
/// let series = |r: f64| {
///     let mut x = 0.3;
///     (0..3000).map(|_| { x = r * x * (1.0 - x); x }).collect::<Vec<f64>>()
/// };
/// let o = ZeroOneOptions::default();
/// assert!(zero_one_test(&series(4.0), &o)?.k > 0.9);
/// assert!(zero_one_test(&series(3.5), &o)?.k.abs() < 0.1);
/// # Ok::<(), dpend_analysis::AnalysisError>(())
/// ```
pub fn zero_one_test(phi: &[f64], opts: &ZeroOneOptions) -> Result<ZeroOne, AnalysisError> {
    let n = phi.len();
    if n < 100 {
        return invalid("samples", n, "need at least 100 samples");
    }
    if n > 1 << 26 {
        return invalid("samples", n, "at most 2^26 samples");
    }
    if let Some(v) = phi.iter().find(|v| !v.is_finite()) {
        return invalid("samples", v, "every sample must be finite");
    }
    if opts.frequencies == 0 || opts.frequencies > 10_000 {
        return invalid("frequencies", opts.frequencies, "must be in 1..=10000");
    }
    if !(opts.cut > 0.0 && opts.cut <= 0.5) {
        return invalid("cut", opts.cut, "must be in (0, 0.5]");
    }
    let n_cut = ((opts.cut * n as f64).floor() as usize).max(2);
    let mut work = Work::new(phi);
    let mut st = opts.seed;
    let mut k_c = Vec::with_capacity(opts.frequencies);
    for _ in 0..opts.frequencies {
        let c = PI / 5.0 + 3.0 * PI / 5.0 * uniform(&mut st);
        let (d, scale) = work.displacement(c, n_cut);
        k_c.push((c, correlation_with_index(&d, scale)));
    }
    let mut ks: Vec<f64> = k_c.iter().map(|x| x.1).collect();
    ks.sort_by(f64::total_cmp);
    let mid = ks.len() / 2;
    let k = if ks.len() % 2 == 1 {
        ks[mid]
    } else {
        0.5 * (ks[mid - 1] + ks[mid])
    };
    Ok(ZeroOne { k, k_c, n_cut })
}

/// The FFT plans and buffers of one series.
struct Work<'a> {
    phi: &'a [f64],
    mean: f64,
    fwd: std::sync::Arc<dyn rustfft::Fft<f64>>,
    inv: std::sync::Arc<dyn rustfft::Fft<f64>>,
    buf: Vec<Complex<f64>>,
    sq: Vec<f64>,
}

impl<'a> Work<'a> {
    fn new(phi: &'a [f64]) -> Self {
        let n = phi.len();
        let len = (2 * n).next_power_of_two();
        let mut planner = FftPlanner::<f64>::new();
        Self {
            phi,
            mean: phi.iter().sum::<f64>() / n as f64,
            fwd: planner.plan_fft_forward(len),
            inv: planner.plan_fft_inverse(len),
            buf: vec![Complex::new(0.0, 0.0); len],
            sq: vec![0.0; n + 1],
        }
    }

    /// `D_c(n)` for `n = 1 … n_cut`, and the largest `M_c(n)` (the scale
    /// of their rounding errors).
    fn displacement(&mut self, c: f64, n_cut: usize) -> (Vec<f64>, f64) {
        let n = self.phi.len();
        let buf = &mut self.buf;
        // z(j) = p(j) + i q(j), j = 1 … N (stored at j − 1), zero-padded.
        let (mut p, mut q) = (0.0, 0.0);
        for (j, v) in self.phi.iter().enumerate() {
            let (s, co) = ((j + 1) as f64 * c).sin_cos();
            p += v * co;
            q += v * s;
            buf[j] = Complex::new(p, q);
        }
        for b in &mut buf[n..] {
            *b = Complex::new(0.0, 0.0);
        }
        // Prefix sums of |z|²: sq[m] = Σ_{j < m} |z_j|².
        for j in 0..n {
            self.sq[j + 1] = self.sq[j] + buf[j].norm_sqr();
        }
        // The autocorrelation Σ_j z_{j+m} conj(z_j) = IFFT(|FFT z|²)[m] / len.
        self.fwd.process(buf);
        for b in buf.iter_mut() {
            *b = Complex::new(b.norm_sqr(), 0.0);
        }
        self.inv.process(buf);
        let scale = 1.0 / buf.len() as f64;
        let sq = &self.sq;
        let mut largest: f64 = 0.0;
        let d = (1..=n_cut)
            .map(|m| {
                let cross = buf[m].re * scale;
                // Σ_{j ≥ m} |z_j|² + Σ_{j < N − m} |z_j|² − 2 Re Σ z_{j+m} conj(z_j).
                let msd = (sq[n] - sq[m] + sq[n - m] - 2.0 * cross) / (n - m) as f64;
                largest = largest.max(msd.abs());
                msd - self.mean * self.mean * (1.0 - (m as f64 * c).cos()) / (1.0 - c.cos())
            })
            .collect();
        (d, largest)
    }
}

/// The correlation coefficient of `1, 2, …, len` and `d` (0 when `d`
/// varies by less than 10⁻¹⁰ of `scale`, the size of the displacements it
/// is the difference of: rounding only).
fn correlation_with_index(d: &[f64], scale: f64) -> f64 {
    let n = d.len() as f64;
    let mx = (n + 1.0) / 2.0;
    let my = d.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (i, y) in d.iter().enumerate() {
        let dx = (i + 1) as f64 - mx;
        let dy = y - my;
        sxy += dx * dy;
        sxx += dx * dx;
        syy += dy * dy;
    }
    if syy <= (1e-20 * scale * scale) * n || syy == 0.0 {
        return 0.0;
    }
    sxy / (sxx * syy).sqrt()
}

/// A splitmix64 stream of uniform numbers in [0, 1).
pub(crate) fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The FFT mean square displacement against the direct sum.
    #[test]
    fn the_fft_displacement_is_the_direct_sum() {
        let phi: Vec<f64> = (0..500)
            .map(|j| ((j * j) as f64 * 0.37).sin() + 0.3)
            .collect();
        let n = phi.len();
        let c = 1.234;
        let (mut p, mut q) = (vec![0.0; n], vec![0.0; n]);
        let (mut ps, mut qs) = (0.0, 0.0);
        for j in 0..n {
            ps += phi[j] * ((j + 1) as f64 * c).cos();
            qs += phi[j] * ((j + 1) as f64 * c).sin();
            p[j] = ps;
            q[j] = qs;
        }
        let mean = phi.iter().sum::<f64>() / n as f64;
        let direct: Vec<f64> = (1..=50)
            .map(|m| {
                let s: f64 = (0..n - m)
                    .map(|j| (p[j + m] - p[j]).powi(2) + (q[j + m] - q[j]).powi(2))
                    .sum();
                s / (n - m) as f64 - mean * mean * (1.0 - (m as f64 * c).cos()) / (1.0 - c.cos())
            })
            .collect();
        let (got, _) = Work::new(&phi).displacement(c, 50);
        for (m, (g, d)) in got.iter().zip(&direct).enumerate() {
            assert!(
                (g - d).abs() <= 1e-9 * d.abs().max(1.0),
                "n = {}: {g} vs {d}",
                m + 1
            );
        }
    }
}
