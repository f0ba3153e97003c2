//! Lyapunov exponents: how fast nearby orbits separate.
//!
//! For a flow `y' = f(t, y)` the Lyapunov exponents are the exponential rates
//!
//! ```text
//!   λ = lim_{T→∞} (1/T) ln( |δ(T)| / |δ(0)| ),      δ' = J(t, y) δ,  J = ∂f/∂y,
//! ```
//!
//! of tangent vectors `δ` carried along an orbit; the largest one belongs to
//! almost every `δ(0)`, the others to the growth rates of areas, volumes, …
//! spanned by several vectors. A positive largest exponent is the signature
//! of chaos; `1/λ1` is the time over which a small error grows `e`-fold.
//!
//! Three estimators, one per question:
//!
//! - [`largest_exponent`] — Benettin's two-trajectory method: a reference
//!   orbit and a neighbour at distance `d0`, the neighbour pulled back to
//!   distance `d0` along the separation every `τ` and the logarithms of the
//!   growth factors averaged (Benettin, Galgani & Strelcyn 1976; Benettin et
//!   al. 1980). Needs only the vector field ([`dpend_ode::System`]).
//! - [`separation`] — the seed paper's method (§5.4): `ln d(t)` of two close
//!   trajectories, never renormalised, and its slope fitted by least squares
//!   over the region where it grows (before it saturates at the size of the
//!   accessible phase space). This is the paper's Figure 4; it gives a
//!   finite-time estimate of `λ1` from one growth episode.
//! - [`spectrum`] — all exponents from the variational equations (a
//!   [`TangentSystem`] of the state and `N` deviation vectors, needs a
//!   [`dpend_ode::Jacobian`]), re-orthonormalised by QR every `τ`, the
//!   exponents being the time averages of `ln |R_ii|` (Shimada & Nagashima
//!   1979; Benettin et al. 1980). By default ([`SpectrumOptions::parallel`])
//!   the vectors are split between two threads over each interval, each
//!   half with its own copy of the base orbit ([`spectrum_split`]).
//!
//! Every estimator takes an options struct whose `Default` is documented
//! field by field, validates it (bad values give
//! [`AnalysisError::InvalidOption`] naming the field), and returns the
//! estimate with an uncertainty and its convergence history `(t, λ(t))`, so a
//! caller can print or plot how the estimate settled. The integrator is
//! chosen by [`Integrator`].
//!
//! *Uncertainty.* The time after the transient is cut into `segments`
//! consecutive blocks of equal length (whole renormalisation intervals); each
//! block gives its own estimate, and the reported uncertainty is the standard
//! error of their mean, `sd(λ_k) / √K`. Blocks much longer than `1/λ1` are
//! nearly independent; in sticky regions of a mixed phase space the estimate
//! converges more slowly than this error suggests.
//!
//! # References
//! - G. Benettin, L. Galgani, A. Giorgilli, J.-M. Strelcyn, "Lyapunov
//!   characteristic exponents for smooth dynamical systems and for
//!   Hamiltonian systems; a method for computing all of them", Meccanica 15
//!   (1980) 9–20 (Part 1: theory) and 21–30 (Part 2: numerical application),
//!   doi:10.1007/BF02128236, doi:10.1007/BF02128237.
//! - I. Shimada, T. Nagashima, "A numerical approach to ergodic problem of
//!   dissipative dynamical systems", Prog. Theor. Phys. 61 (1979) 1605–1616,
//!   doi:10.1143/PTP.61.1605.
//! - A. Wolf, J. B. Swift, H. L. Swinney, J. A. Vastano, "Determining
//!   Lyapunov exponents from a time series", Physica D 16 (1985) 285–317,
//!   doi:10.1016/0167-2789(85)90011-9.
//!
//! ```
//! use dpend_analysis::lyapunov::{largest_exponent, spectrum, BenettinOptions, SpectrumOptions};
//! use dpend_models::Pendulum;
//! let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
//! let y0 = [2.0, 2.5, 0.0, 0.0];
//! let opts = BenettinOptions { duration: 20.0, ..BenettinOptions::default() };
//! let l1 = largest_exponent(&p, 0.0, y0, &opts)?;
//! assert!(l1.exponent > 0.0);
//! let s = spectrum(&p, 0.0, y0, &SpectrumOptions { duration: 20.0, ..SpectrumOptions::default() })?;
//! assert!(s.exponents.iter().sum::<f64>().abs() < 1e-3); // Hamiltonian: the sum is zero
//! # Ok::<(), dpend_analysis::AnalysisError>(())
//! ```

mod benettin;
pub mod indicators;
mod separation;
mod spectrum;
mod tangent;

pub use benettin::{largest_exponent, BenettinOptions, LargestExponent};
pub use indicators::{
    gali_of, indicators, random_frame, sali_of, IndicatorOptions, IndicatorSample, Indicators,
};
pub use separation::{separation, FitRange, Separation, SeparationFit, SeparationOptions};
pub use spectrum::{
    orthonormalize, spectrum, spectrum_generic, spectrum_split, Spectrum, SpectrumOptions,
};
pub use tangent::TangentSystem;

use crate::error::{invalid, AnalysisError};
use dpend_ode::{Dop853, Dopri5, Jacobian, Stats, Stepper, System};

pub use crate::solver::{Integrator, Method};

/// A borrowed system (the integrators take theirs by value).
struct Ref<'a, S>(&'a S);

impl<S: System<N>, const N: usize> System<N> for Ref<'_, S> {
    #[inline(always)]
    fn rhs(&self, t: f64, y: &[f64; N]) -> [f64; N] {
        self.0.rhs(t, y)
    }
}

impl<S: Jacobian<N>, const N: usize> Jacobian<N> for Ref<'_, S> {
    #[inline(always)]
    fn jacobian(&self, t: f64, y: &[f64; N]) -> [[f64; N]; N] {
        self.0.jacobian(t, y)
    }
}

/// Integrates one system piece by piece (the state is modified between the
/// pieces), carrying a step-size guess from one piece to the next and
/// adding up the work.
struct Flow<'a, S> {
    sys: &'a S,
    integrator: Integrator,
    h_hint: Option<f64>,
    stats: Stats,
}

impl<'a, S> Flow<'a, S> {
    fn new(sys: &'a S, integrator: Integrator) -> Self {
        Self {
            sys,
            integrator,
            h_hint: None,
            stats: Stats::default(),
        }
    }

    /// The state at `t1` of the orbit through `(t0, y0)`.
    fn advance<const N: usize>(
        &mut self,
        t0: f64,
        y0: [f64; N],
        t1: f64,
    ) -> Result<[f64; N], AnalysisError>
    where
        S: System<N>,
    {
        if t1 == t0 {
            return Ok(y0);
        }
        let opts = self.integrator.options::<N>(self.h_hint)?;
        let sys = Ref(self.sys);
        let (y, stats, h_next) = match self.integrator.method {
            Method::Dopri5 => run(Dopri5::new(sys, t0, y0, t1, opts)?)?,
            Method::Dop853 => run(Dop853::new(sys, t0, y0, t1, opts)?)?,
        };
        self.stats.n_eval += stats.n_eval;
        self.stats.n_accept += stats.n_accept;
        self.stats.n_reject += stats.n_reject;
        if h_next > 0.0 {
            self.h_hint = Some(h_next);
        }
        Ok(y)
    }
}

/// Step to the end; the final state, the work, and the step the controller
/// proposed for the last step before it was clipped to the interval's end
/// (the natural first step of the next interval; the largest step taken if
/// the method proposes none).
fn run<St: Stepper<N>, const N: usize>(mut s: St) -> Result<([f64; N], Stats, f64), AnalysisError> {
    let mut h_big: f64 = 0.0;
    let mut proposal = None;
    while !s.finished() {
        proposal = s.proposed_step();
        s.step()?;
        h_big = h_big.max((s.t() - s.t_prev()).abs());
    }
    Ok((*s.y(), s.stats(), proposal.unwrap_or(h_big)))
}

fn check_positive(field: &'static str, v: f64) -> Result<(), AnalysisError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        invalid(field, v, "must be a finite number > 0")
    }
}

fn check_nonnegative(field: &'static str, v: f64) -> Result<(), AnalysisError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        invalid(field, v, "must be a finite number >= 0")
    }
}

fn check_state<const N: usize>(t0: f64, y0: &[f64; N]) -> Result<(), AnalysisError> {
    if !t0.is_finite() {
        return invalid("t0", t0, "must be a finite number");
    }
    if let Some(v) = y0.iter().find(|v| !v.is_finite()) {
        return invalid("y0", *v, "every component must be a finite number");
    }
    Ok(())
}

fn norm<const N: usize>(v: &[f64; N]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The log-growth record of a renormalised run: per interval its length and
/// the `P` logarithms of the growth factors.
struct GrowthLog<const P: usize> {
    t_start: f64,
    dt: Vec<f64>,
    ln: Vec<[f64; P]>,
    sum_ln: [f64; P],
    elapsed: f64,
    history: Vec<(f64, [f64; P])>,
}

impl<const P: usize> GrowthLog<P> {
    fn new(t_start: f64, capacity: usize) -> Self {
        Self {
            t_start,
            dt: Vec::with_capacity(capacity),
            ln: Vec::with_capacity(capacity),
            sum_ln: [0.0; P],
            elapsed: 0.0,
            history: Vec::with_capacity(capacity),
        }
    }

    fn push(&mut self, dt: f64, ln: [f64; P]) {
        self.dt.push(dt);
        self.ln.push(ln);
        self.elapsed += dt;
        for i in 0..P {
            self.sum_ln[i] += ln[i];
        }
        let mut l = [0.0; P];
        for i in 0..P {
            l[i] = self.sum_ln[i] / self.elapsed;
        }
        self.history.push((self.t_start + self.elapsed, l));
    }

    fn estimate(&self) -> [f64; P] {
        let mut l = [0.0; P];
        for i in 0..P {
            l[i] = self.sum_ln[i] / self.elapsed;
        }
        l
    }

    /// The estimates of `k` consecutive blocks of intervals, and the standard
    /// error of their mean per exponent.
    fn blocks(&self, k: usize) -> (Vec<[f64; P]>, [f64; P]) {
        let n = self.dt.len();
        let mut est = Vec::with_capacity(k);
        for b in 0..k {
            let (lo, hi) = (b * n / k, (b + 1) * n / k);
            let t: f64 = self.dt[lo..hi].iter().sum();
            let mut l = [0.0; P];
            for r in &self.ln[lo..hi] {
                for i in 0..P {
                    l[i] += r[i];
                }
            }
            for v in &mut l {
                *v /= t;
            }
            est.push(l);
        }
        let mut se = [f64::NAN; P];
        if k >= 2 {
            for i in 0..P {
                let mean = est.iter().map(|e| e[i]).sum::<f64>() / k as f64;
                let var = est.iter().map(|e| (e[i] - mean).powi(2)).sum::<f64>() / (k - 1) as f64;
                se[i] = (var / k as f64).sqrt();
            }
        }
        (est, se)
    }
}

/// Renormalisation intervals of `duration` in steps of `tau`, checked
/// against the number of blocks: the end times relative to the start.
fn intervals(tau: f64, duration: f64, segments: usize) -> Result<Vec<f64>, AnalysisError> {
    if segments < 2 {
        return invalid(
            "segments",
            segments,
            "must be >= 2 (the uncertainty needs two blocks)",
        );
    }
    let n = (duration / tau - 1e-9).ceil().max(1.0);
    if n > 1e8 {
        return invalid(
            "tau",
            tau,
            "gives more than 10^8 renormalisations over the duration",
        );
    }
    let n = n as usize;
    if n < segments {
        return invalid(
            "duration",
            duration,
            "must hold at least `segments` renormalisation intervals (duration >= segments * tau)",
        );
    }
    Ok((1..=n)
        .map(|k| if k == n { duration } else { k as f64 * tau })
        .collect())
}
