//! The set-up that the adaptive Runge–Kutta methods share: option checks,
//! the first evaluation, and Hairer's initial step size; and the clipping
//! and checks of every attempt ([`attempt_size`], [`check_attempt`]), public
//! so that re-implementations of a stepper (the ensemble lanes of
//! `dpend-ensemble`) take the same decisions bit for bit.

use crate::{
    dopri5::{Dopri5Options, StepControl},
    error::{check_finite, OdeError},
    stats::Stats,
    stepper::check_span,
    system::{all_finite, System},
    tolerance::Tolerance,
};

/// What an adaptive method needs to start.
pub(crate) struct Start<const N: usize> {
    /// `f(t0, y0)`.
    pub f0: [f64; N],
    /// The first step size (positive; 0 for an empty span).
    pub h: f64,
    /// The largest step size.
    pub h_max: f64,
    /// Fixed steps (error control off).
    pub fixed: bool,
    /// +1 forward in time, −1 backward.
    pub dir: f64,
    /// Work so far (the first evaluation and the initial-step guess).
    pub stats: Stats,
}

fn positive(field: &'static str, h: f64, allowed: &'static str) -> Result<f64, OdeError> {
    check_finite(field, h)?;
    if h <= 0.0 {
        return Err(OdeError::InvalidOption {
            field,
            value: crate::Num(h).to_string(),
            allowed,
        });
    }
    Ok(h)
}

/// Check the span, the start and the options, evaluate `f(t0, y0)` and pick
/// the first step for a method of order `order`.
pub(crate) fn start<S: System<N>, const N: usize>(
    sys: &S,
    t0: f64,
    y0: &[f64; N],
    t_end: f64,
    opts: &Dopri5Options<N>,
    order: u32,
) -> Result<Start<N>, OdeError> {
    check_span(t0, t_end)?;
    if !all_finite(y0) {
        return Err(OdeError::NonFinite { t: t0 });
    }
    let span = (t_end - t0).abs();
    let h_max = match opts.h_max {
        None => span,
        Some(h) => positive("h_max", h, "must be > 0")?.min(span),
    };
    if opts.max_steps == 0 {
        return Err(OdeError::InvalidOption {
            field: "max_steps",
            value: "0".into(),
            allowed: "must be >= 1",
        });
    }
    let dir = if t_end >= t0 { 1.0 } else { -1.0 };
    let f0 = sys.rhs(t0, y0);
    let mut stats = Stats {
        n_eval: 1,
        ..Stats::default()
    };
    if !all_finite(&f0) {
        return Err(OdeError::NonFinite { t: t0 });
    }
    let (h, fixed) = match opts.control {
        StepControl::Fixed(h) => (positive("h", h, "fixed step must be > 0")?, true),
        StepControl::Adaptive => match opts.h0 {
            Some(h) => (positive("h0", h, "must be > 0")?.min(h_max), false),
            None if span == 0.0 => (0.0, false),
            None => {
                let g = Guess {
                    sys,
                    t0,
                    y0,
                    f0: &f0,
                    dir,
                    h_max,
                    tol: &opts.tol,
                    order,
                };
                (g.initial_step(&mut stats), false)
            }
        },
    };
    Ok(Start {
        f0,
        h,
        h_max,
        fixed,
        dir,
        stats,
    })
}

/// The data of Hairer's initial step guess.
struct Guess<'a, S, const N: usize> {
    sys: &'a S,
    t0: f64,
    y0: &'a [f64; N],
    f0: &'a [f64; N],
    dir: f64,
    h_max: f64,
    tol: &'a Tolerance<N>,
    order: u32,
}

impl<S: System<N>, const N: usize> Guess<'_, S, N> {
    /// Hairer's initial step size guess (DOPRI5 and DOP853 `HINIT`): from
    /// the sizes of `y0`, `f0` and an estimate of the second derivative.
    fn initial_step(&self, stats: &mut Stats) -> f64 {
        let (y0, f0, tol) = (self.y0, self.f0, self.tol);
        let (mut dnf, mut dny) = (0.0, 0.0);
        for i in 0..N {
            let sk = tol.scale(i, y0[i].abs());
            dnf += (f0[i] / sk).powi(2);
            dny += (y0[i] / sk).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(self.h_max);
        let mut y1 = *y0;
        for i in 0..N {
            y1[i] += self.dir * h * f0[i];
        }
        let f1 = self.sys.rhs(self.t0 + self.dir * h, &y1);
        stats.n_eval += 1;
        let mut der2 = 0.0;
        for i in 0..N {
            let sk = tol.scale(i, y0[i].abs());
            der2 += ((f1[i] - f0[i]) / sk).powi(2);
        }
        let der2 = der2.sqrt() / h;
        let der12 = der2.abs().max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 || der12.is_nan() {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(1.0 / self.order as f64)
        };
        (100.0 * h).min(h1).min(self.h_max)
    }
}

/// The size of the next attempt: the proposal `h` clipped to `h_max` and, if
/// it (nearly) reaches `t_end`, shortened to land there; with `true` for that
/// last step. Fixed steps land on `t_end` only when within 1e-12 of it.
#[inline(always)]
pub fn attempt_size(t: f64, t_end: f64, dir: f64, h: f64, h_max: f64, fixed: bool) -> (f64, bool) {
    let remaining = (t_end - t) * dir;
    let h = h.min(h_max);
    let reach = if fixed { 1.0 + 1e-12 } else { 1.01 };
    if h * reach >= remaining {
        (remaining, true)
    } else {
        (h, false)
    }
}

/// The checks before an attempt of size `h` at `t`: the attempt budget and
/// a step too small for floating point at `t` (reported as non-finite when
/// the attempts shrank because the state became NaN or infinite).
#[inline(always)]
pub fn check_attempt(
    t: f64,
    h: f64,
    attempts: u64,
    max_steps: u64,
    nonfinite: bool,
) -> Result<(), OdeError> {
    if attempts >= max_steps {
        return Err(OdeError::TooManySteps { t, max_steps });
    }
    if h <= 10.0 * f64::EPSILON * t.abs() || h <= 0.0 || !h.is_finite() {
        return Err(if nonfinite {
            OdeError::NonFinite { t }
        } else {
            OdeError::StepSizeTooSmall { t, h }
        });
    }
    Ok(())
}
