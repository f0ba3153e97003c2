//! The classical fourth-order Runge–Kutta method with a fixed step.
//!
//! *Order:* 4, 4 evaluations per step, no error estimate. *Dense output:*
//! cubic Hermite interpolation between the step's end points and slopes
//! (order 3); the slope at the end of a step is the first stage of the next,
//! so the interpolant costs no extra evaluation.
//!
//! *Coefficients:* W. Kutta, "Beitrag zur näherungsweisen Integration totaler
//! Differentialgleichungen", Z. Math. Phys. 46 (1901); Hairer, Nørsett &
//! Wanner, *Solving ODEs I*, Table II.1.2.

use crate::{
    arith::madd,
    error::{check_finite, OdeError},
    stats::Stats,
    stepper::{check_span, StepStatus, Stepper},
    system::{all_finite, axpy_n, System},
};

/// One component of the RK4 update, `y + h/6 (((2 (k2 + k3)) + k1) + k4)`,
/// with `h6 = h / 6`: four additions (the doubling is exact) and one
/// multiply-add, where the weights one by one take five multiplies or FMAs
/// (what counts in `dpend-ensemble`'s vector lanes, which are bound by the
/// multiply/FMA pipes and call this for every lane, so they stay bit for
/// bit [`Rk4`]); `k4`, the last stage, enters last, so a single trajectory
/// waits only one addition and the FMA for it.
#[inline(always)]
pub fn increment(y: f64, k1: f64, k2: f64, k3: f64, k4: f64, h6: f64) -> f64 {
    let mid = k2 + k3;
    madd(h6, ((mid + mid) + k1) + k4, y)
}

/// One classical RK4 step of size `h` from `(t, y)`, given its first stage
/// `k1 = f(t, y)`: the new state, formed exactly as [`Rk4`] forms it (three
/// more evaluations). For loops that change the system between steps (a
/// held torque, a sampled controller) without a stepper's bookkeeping.
#[inline]
pub fn step_from<S: System<N>, const N: usize>(
    sys: &S,
    t: f64,
    y: &[f64; N],
    k1: &[f64; N],
    h: f64,
) -> [f64; N] {
    let k2 = sys.rhs(t + 0.5 * h, &axpy_n(y, h, [0.5], [k1]));
    let k3 = sys.rhs(t + 0.5 * h, &axpy_n(y, h, [0.5], [&k2]));
    let k4 = sys.rhs(t + h, &axpy_n(y, h, [1.0], [&k3]));
    let h6 = h / 6.0;
    std::array::from_fn(|i| increment(y[i], k1[i], k2[i], k3[i], k4[i], h6))
}

/// Fixed-step classical RK4 on `[t0, t_end]` (either direction).
///
/// The steps are `h` each, and the last one is shortened to land exactly on
/// `t_end` (unless the span is a whole number of steps, to within 1e-12 h).
///
/// ```
/// use dpend_ode::{Rk4, Stepper};
/// let mut s = Rk4::new(|_t: f64, y: &[f64; 1]| [-y[0]], 0.0, [1.0], 1.0, 0.01).unwrap();
/// while !s.finished() { s.step().unwrap(); }
/// assert!((s.y()[0] - (-1.0f64).exp()).abs() < 1e-9);
/// ```
#[derive(Debug, Clone)]
pub struct Rk4<S, const N: usize> {
    sys: S,
    t: f64,
    y: [f64; N],
    f: [f64; N],
    t_end: f64,
    dir: f64,
    h: f64,
    stats: Stats,
    t_prev: f64,
    y_prev: [f64; N],
    f_prev: [f64; N],
}

impl<S: System<N>, const N: usize> Rk4<S, N> {
    /// Set up an integration with step `h > 0`.
    ///
    /// # Errors
    /// [`OdeError::InvalidOption`] for a non-finite time or a step that is not
    /// positive and finite; [`OdeError::NonFinite`] for a non-finite start.
    pub fn new(sys: S, t0: f64, y0: [f64; N], t_end: f64, h: f64) -> Result<Self, OdeError> {
        check_span(t0, t_end)?;
        check_finite("h", h)?;
        if h <= 0.0 {
            return Err(OdeError::InvalidOption {
                field: "h",
                value: crate::Num(h).to_string(),
                allowed: "must be > 0",
            });
        }
        if !all_finite(&y0) {
            return Err(OdeError::NonFinite { t: t0 });
        }
        let f = sys.rhs(t0, &y0);
        if !all_finite(&f) {
            return Err(OdeError::NonFinite { t: t0 });
        }
        Ok(Self {
            sys,
            t: t0,
            y: y0,
            f,
            t_end,
            dir: if t_end >= t0 { 1.0 } else { -1.0 },
            h,
            stats: Stats {
                n_eval: 1,
                ..Stats::default()
            },
            t_prev: t0,
            y_prev: y0,
            f_prev: f,
        })
    }
}

impl<S: System<N>, const N: usize> Stepper<N> for Rk4<S, N> {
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

    fn step(&mut self) -> Result<StepStatus, OdeError> {
        if self.finished() {
            return Ok(StepStatus::Finished);
        }
        crate::interrupt::check(self.t)?;
        let remaining = (self.t_end - self.t) * self.dir;
        let last = self.h * (1.0 + 1e-12) >= remaining;
        let h = if last { remaining } else { self.h };
        let hs = h * self.dir;
        let (t, sys) = (self.t, &self.sys);
        let y_new = step_from(sys, t, &self.y, &self.f, hs);
        let t_new = if last { self.t_end } else { t + hs };
        let f_new = sys.rhs(t_new, &y_new);
        self.stats.n_eval += 4;
        if !(all_finite(&y_new) && all_finite(&f_new)) {
            return Err(OdeError::NonFinite { t });
        }
        self.t_prev = t;
        self.y_prev = self.y;
        self.f_prev = self.f;
        self.t = t_new;
        self.y = y_new;
        self.f = f_new;
        self.stats.n_accept += 1;
        Ok(if last {
            StepStatus::Finished
        } else {
            StepStatus::Stepped
        })
    }

    fn dense(&self, t: f64) -> [f64; N] {
        let hs = self.t - self.t_prev;
        if hs == 0.0 {
            return self.y;
        }
        let s = (t - self.t_prev) / hs;
        // Cubic Hermite basis.
        let h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s);
        let h10 = s * (1.0 - s) * (1.0 - s);
        let h01 = s * s * (3.0 - 2.0 * s);
        let h11 = s * s * (s - 1.0);
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = h00 * self.y_prev[i]
                + h10 * hs * self.f_prev[i]
                + h01 * self.y[i]
                + h11 * hs * self.f[i];
        }
        out
    }

    fn truncate(&mut self, t: f64) {
        let y = self.dense(t);
        let f = self.sys.rhs(t, &y);
        self.stats.n_eval += 1;
        // Keep the interpolant on [t_prev, t] consistent with the new end point.
        self.t = t;
        self.y = y;
        self.f = f;
        self.t_end = t;
    }
}
