//! Dormand–Prince 5(4): the method of MATLAB's `ode45`, SciPy's `RK45` and
//! Hairer's DOPRI5.
//!
//! *Order:* 5 (local extrapolation), error estimate of order 4, 7 stages with
//! FSAL (6 evaluations per step), continuous extension of order 4 (Dormand &
//! Prince's, as in DOPRI5's `CONTD5`).
//!
//! *Coefficients:* J. R. Dormand, P. J. Prince, "A family of embedded
//! Runge–Kutta formulae", J. Comput. Appl. Math. 6 (1980) 19–26; the dense
//! output coefficients are those of Hairer's DOPRI5 (Hairer, Nørsett & Wanner,
//! *Solving ODEs I*, §II.6).

use crate::setup::{attempt_size, check_attempt};
use crate::{
    arith::madd,
    controller::{PiController, StepDecision},
    error::OdeError,
    stats::Stats,
    stepper::{StepStatus, Stepper},
    system::{all_finite, axpy_n, System},
    tolerance::Tolerance,
};

/// Butcher tableau of Dormand–Prince 5(4), exact rationals.
#[allow(missing_docs)]
pub mod tableau {
    pub const ORDER: u32 = 5;
    pub const ERROR_ORDER: u32 = 4;
    pub const STAGES: usize = 7;
    pub const FSAL: bool = true;

    pub const C2: f64 = 1.0 / 5.0;
    pub const C3: f64 = 3.0 / 10.0;
    pub const C4: f64 = 4.0 / 5.0;
    pub const C5: f64 = 8.0 / 9.0;

    pub const A21: f64 = 1.0 / 5.0;
    pub const A31: f64 = 3.0 / 40.0;
    pub const A32: f64 = 9.0 / 40.0;
    pub const A41: f64 = 44.0 / 45.0;
    pub const A42: f64 = -56.0 / 15.0;
    pub const A43: f64 = 32.0 / 9.0;
    pub const A51: f64 = 19372.0 / 6561.0;
    pub const A52: f64 = -25360.0 / 2187.0;
    pub const A53: f64 = 64448.0 / 6561.0;
    pub const A54: f64 = -212.0 / 729.0;
    pub const A61: f64 = 9017.0 / 3168.0;
    pub const A62: f64 = -355.0 / 33.0;
    pub const A63: f64 = 46732.0 / 5247.0;
    pub const A64: f64 = 49.0 / 176.0;
    pub const A65: f64 = -5103.0 / 18656.0;
    // The 5th-order weights b_i are the last row a_7i (FSAL).
    pub const A71: f64 = 35.0 / 384.0;
    pub const A73: f64 = 500.0 / 1113.0;
    pub const A74: f64 = 125.0 / 192.0;
    pub const A75: f64 = -2187.0 / 6784.0;
    pub const A76: f64 = 11.0 / 84.0;
    // e_i = b_i - b*_i (5th minus 4th order weights).
    pub const E1: f64 = 71.0 / 57600.0;
    pub const E3: f64 = -71.0 / 16695.0;
    pub const E4: f64 = 71.0 / 1920.0;
    pub const E5: f64 = -17253.0 / 339200.0;
    pub const E6: f64 = 22.0 / 525.0;
    pub const E7: f64 = -1.0 / 40.0;
    // Dense output (DOPRI5 CONTD5).
    pub const D1: f64 = -12715105075.0 / 11282082432.0;
    pub const D3: f64 = 87487479700.0 / 32700410799.0;
    pub const D4: f64 = -10690763975.0 / 1880347072.0;
    pub const D5: f64 = 701980252875.0 / 199316789632.0;
    pub const D6: f64 = -1453857185.0 / 822651844.0;
    pub const D7: f64 = 69997945.0 / 29380423.0;
}
use tableau::*;

/// How the step size is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepControl {
    /// Error-controlled steps (the default).
    Adaptive,
    /// Every step of this size (the last one shortened to land on `t_end`);
    /// the error estimate is ignored. For convergence studies.
    Fixed(f64),
}

/// Options of [`Dopri5`].
///
/// *Options* (defaults in parentheses): `tol` (rtol 1e-6, atol 1e-9);
/// `h0`, the first step (Hairer's initial guess); `h_max` (|t_end − t0|);
/// `max_steps`, attempts in all (10⁸); `controller` (None: the method's own PI constants);
/// `control` (adaptive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dopri5Options<const N: usize> {
    /// Error tolerances.
    pub tol: Tolerance<N>,
    /// First step size; `None` for Hairer's estimate.
    pub h0: Option<f64>,
    /// Largest step size; `None` for the span length.
    pub h_max: Option<f64>,
    /// Most step attempts (accepted plus rejected) before giving up.
    pub max_steps: u64,
    /// Step-size controller; `None` for the method's own defaults (DOPRI5's
    /// for [`Dopri5`], DOP853's for [`crate::Dop853`]).
    pub controller: Option<PiController>,
    /// Adaptive or fixed steps.
    pub control: StepControl,
}

impl<const N: usize> Default for Dopri5Options<N> {
    fn default() -> Self {
        Self {
            tol: Tolerance::default(),
            h0: None,
            h_max: None,
            max_steps: 100_000_000,
            controller: None,
            control: StepControl::Adaptive,
        }
    }
}

impl<const N: usize> Dopri5Options<N> {
    /// Default options with tolerances `rtol`, `atol`.
    ///
    /// # Errors
    /// See [`Tolerance::new`].
    pub fn with_tol(rtol: f64, atol: f64) -> Result<Self, OdeError> {
        Ok(Self {
            tol: Tolerance::new(rtol, atol)?,
            ..Self::default()
        })
    }

    /// Fixed steps of size `h` (error control off).
    pub fn fixed(h: f64) -> Self {
        Self {
            control: StepControl::Fixed(h),
            ..Self::default()
        }
    }
}

/// The Dormand–Prince 5(4) integrator for `y' = f(t, y)` on `[t0, t_end]`
/// (forward or backward in time).
///
/// ```
/// use dpend_ode::{Dopri5, Dopri5Options, Stepper};
/// // y' = -y, y(0) = 1, so y(1) = 1/e.
/// let mut s = Dopri5::new(|_t: f64, y: &[f64; 1]| [-y[0]], 0.0, [1.0], 1.0,
///                         Dopri5Options::with_tol(1e-10, 1e-12).unwrap()).unwrap();
/// while !s.finished() { s.step().unwrap(); }
/// assert!((s.y()[0] - (-1.0f64).exp()).abs() < 1e-10);
/// ```
#[derive(Debug, Clone)]
pub struct Dopri5<S, const N: usize> {
    sys: S,
    t: f64,
    y: [f64; N],
    f: [f64; N],
    t_end: f64,
    dir: f64,
    h: f64,
    h_max: f64,
    fixed: bool,
    max_steps: u64,
    tol: Tolerance<N>,
    ctrl: PiController,
    stats: Stats,
    // Last accepted step: t_prev and the signed step, and the dense coefficients.
    t_prev: f64,
    h_last: f64,
    r: [[f64; N]; 5],
}

impl<S: System<N>, const N: usize> Dopri5<S, N> {
    /// Set up an integration from `(t0, y0)` to `t_end`.
    ///
    /// # Errors
    /// [`OdeError::InvalidOption`] for a non-finite time or bad option,
    /// [`OdeError::NonFinite`] when `y0` or `f(t0, y0)` is not finite.
    pub fn new(
        sys: S,
        t0: f64,
        y0: [f64; N],
        t_end: f64,
        opts: Dopri5Options<N>,
    ) -> Result<Self, OdeError> {
        let st = crate::setup::start(&sys, t0, &y0, t_end, &opts, ORDER)?;
        Ok(Self {
            sys,
            t: t0,
            y: y0,
            f: st.f0,
            t_end,
            dir: st.dir,
            h: st.h,
            h_max: st.h_max,
            fixed: st.fixed,
            max_steps: opts.max_steps,
            tol: opts.tol,
            ctrl: opts
                .controller
                .unwrap_or_else(|| PiController::new(ERROR_ORDER + 1)),
            stats: st.stats,
            t_prev: t0,
            h_last: 0.0,
            r: [y0, [0.0; N], [0.0; N], [0.0; N], [0.0; N]],
        })
    }

    /// The system being integrated.
    pub fn system(&self) -> &S {
        &self.sys
    }

    /// The step size the next attempt will use (before clipping to `t_end`).
    pub fn next_step_size(&self) -> f64 {
        self.h
    }

    /// `f(t, y)` at the current state (FSAL).
    pub fn derivative(&self) -> &[f64; N] {
        &self.f
    }
}

/// `‖err_old + c k‖²` in [`Tolerance::error_norm_sq`]'s mean-square norm at
/// the scales of `y0`, `y1`, arranged so that only a multiply-add, a square
/// and the pairwise sum follow `k` (the last stage, on the critical path):
/// `e_i = err_old_i / sk_i + (c / sk_i) k_i`, with `1 / sk_i` formed from
/// `y0`, `y1` while `k` is being evaluated. The same norm as
/// `error_norm_sq(&(err_old + c k), y0, y1)` up to rounding.
#[inline(always)]
fn error_norm_sq_fsal<const N: usize>(
    tol: &Tolerance<N>,
    err_old: &[f64; N],
    c: f64,
    k: &[f64; N],
    y0: &[f64; N],
    y1: &[f64; N],
) -> f64 {
    let mut sq = [0.0; N];
    for i in 0..N {
        let inv = 1.0 / tol.scale(i, y0[i].abs().max(y1[i].abs()));
        let e = madd(c * inv, k[i], err_old[i] * inv);
        sq[i] = e * e;
    }
    pairwise_sum(&sq) * (1.0 / N as f64)
}

/// Sum of `v` as a balanced tree (pairs, then pairs of pairs) for a short
/// dependency chain.
#[inline(always)]
fn pairwise_sum<const N: usize>(v: &[f64; N]) -> f64 {
    let mut w = *v;
    let mut n = N;
    while n > 1 {
        let half = n / 2;
        for i in 0..half {
            w[i] = w[2 * i] + w[2 * i + 1];
        }
        if n % 2 == 1 {
            w[half] = w[n - 1];
        }
        n = half + n % 2;
    }
    if N == 0 {
        0.0
    } else {
        w[0]
    }
}

impl<S: System<N>, const N: usize> Stepper<N> for Dopri5<S, N> {
    #[inline]
    fn t(&self) -> f64 {
        self.t
    }
    #[inline]
    fn y(&self) -> &[f64; N] {
        &self.y
    }
    #[inline]
    fn t_prev(&self) -> f64 {
        self.t_prev
    }
    #[inline]
    fn t_end(&self) -> f64 {
        self.t_end
    }
    fn stats(&self) -> Stats {
        self.stats
    }

    fn proposed_step(&self) -> Option<f64> {
        (!self.fixed).then_some(self.h)
    }

    fn step(&mut self) -> Result<StepStatus, OdeError> {
        if self.finished() {
            return Ok(StepStatus::Finished);
        }
        crate::interrupt::check(self.t)?;
        let mut nonfinite = false;
        loop {
            let (h, last) =
                attempt_size(self.t, self.t_end, self.dir, self.h, self.h_max, self.fixed);
            check_attempt(self.t, h, self.stats.n_attempt(), self.max_steps, nonfinite)?;
            let hs = h * self.dir;
            let (t, y, k1, sys) = (self.t, &self.y, &self.f, &self.sys);
            // k1 is known before hs (which waits for the controller), so
            // A21 k1 is formed first: one multiply and one add after hs.
            let mut y2 = *y;
            for i in 0..N {
                y2[i] = madd(hs, A21 * k1[i], y2[i]);
            }
            let k2 = sys.rhs(t + C2 * hs, &y2);
            let k3 = sys.rhs(t + C3 * hs, &axpy_n(y, hs, [A31, A32], [k1, &k2]));
            let k4 = sys.rhs(t + C4 * hs, &axpy_n(y, hs, [A41, A42, A43], [k1, &k2, &k3]));
            let k5 = sys.rhs(
                t + C5 * hs,
                &axpy_n(y, hs, [A51, A52, A53, A54], [k1, &k2, &k3, &k4]),
            );
            let t_new = if last { self.t_end } else { t + hs };
            let k6 = sys.rhs(
                t + hs,
                &axpy_n(y, hs, [A61, A62, A63, A64, A65], [k1, &k2, &k3, &k4, &k5]),
            );
            let y_new = axpy_n(y, hs, [A71, A73, A74, A75, A76], [k1, &k3, &k4, &k5, &k6]);
            let k7 = sys.rhs(t_new, &y_new);
            self.stats.n_eval += 6;
            let finite = all_finite(&y_new) && all_finite(&k7);
            let decision = if self.fixed {
                if !finite {
                    return Err(OdeError::NonFinite { t: self.t });
                }
                StepDecision::Accept { next_h: self.h }
            } else if !finite {
                nonfinite = true;
                self.ctrl.decide(f64::NAN, h)
            } else {
                // The error norm² with the scales and the older stages
                // folded in before k7 is known (see `error_norm_sq_fsal`).
                let err_old = axpy_n(
                    &[-0.0; N],
                    hs,
                    [E1, E3, E4, E5, E6],
                    [k1, &k3, &k4, &k5, &k6],
                );
                let err2 = error_norm_sq_fsal(&self.tol, &err_old, hs * E7, &k7, y, &y_new);
                self.ctrl.decide_squared(err2, h)
            };
            match decision {
                StepDecision::Accept { next_h } => {
                    // Dense output coefficients (CONTD5).
                    let mut r = [[0.0; N]; 5];
                    for i in 0..N {
                        let ydiff = y_new[i] - y[i];
                        let bspl = hs * k1[i] - ydiff;
                        r[0][i] = y[i];
                        r[1][i] = ydiff;
                        r[2][i] = bspl;
                        r[3][i] = ydiff - hs * k7[i] - bspl;
                        r[4][i] = hs
                            * (D1 * k1[i]
                                + D3 * k3[i]
                                + D4 * k4[i]
                                + D5 * k5[i]
                                + D6 * k6[i]
                                + D7 * k7[i]);
                    }
                    self.r = r;
                    self.t_prev = t;
                    // The step actually taken (t + hs is rounded), so that θ = 1 at t_new.
                    self.h_last = t_new - t;
                    self.t = t_new;
                    self.y = y_new;
                    self.f = k7;
                    if !(self.fixed && last) {
                        self.h = next_h;
                    }
                    self.stats.n_accept += 1;
                    return Ok(if last {
                        StepStatus::Finished
                    } else {
                        StepStatus::Stepped
                    });
                }
                StepDecision::Reject { retry_h } => {
                    self.h = retry_h;
                    self.stats.n_reject += 1;
                }
            }
        }
    }

    #[inline]
    fn dense(&self, t: f64) -> [f64; N] {
        if self.h_last == 0.0 {
            return self.y;
        }
        let theta = (t - self.t_prev) / self.h_last;
        let theta1 = 1.0 - theta;
        let r = &self.r;
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = r[0][i]
                + theta * (r[1][i] + theta1 * (r[2][i] + theta * (r[3][i] + theta1 * r[4][i])));
        }
        out
    }

    fn truncate(&mut self, t: f64) {
        let y = self.dense(t);
        // The interpolant on [t_prev, t] stays valid: only its end moves.
        self.t = t;
        self.y = y;
        self.f = self.sys.rhs(t, &y);
        self.stats.n_eval += 1;
        self.t_end = t;
    }
}
