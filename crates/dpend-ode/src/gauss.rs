//! Implicit Gauss–Legendre Runge–Kutta methods: symplectic and symmetric, for
//! long runs of conservative systems.
//!
//! The s-stage Gauss method is the collocation method at the zeros
//! `c_1 < … < c_s` of the shifted Legendre polynomial `P_s(2c − 1)`:
//!
//! ```text
//!     Z_i = h Σ_j a_ij f(t + c_j h, y_n + Z_j)      (i = 1..s)
//!     y_{n+1} = y_n + Σ_i d_i Z_i                    (d = b A⁻¹)
//! ```
//!
//! - *Order:* 2s at the grid points — [`GaussOrder::Four`] (s = 2, "GL4") and
//!   [`GaussOrder::Six`] (s = 3, "GL6"). The methods are A-stable, symmetric
//!   (time-reversible) and symplectic: on a Hamiltonian system the energy
//!   error stays bounded, `O(h^{2s})`, over exponentially long times instead
//!   of drifting (Hairer, Lubich & Wanner, *Geometric Numerical
//!   Integration*, §VI.4 and Theorem IX.8.1). The double pendulum's
//!   Hamiltonian is not separable, so explicit symplectic (leapfrog-type)
//!   splittings do not apply; an implicit method is the standard choice.
//! - *Dense output:* the collocation polynomial of the step, of degree s,
//!   exact at the nodes (`u(t_n + c_i h) = y_n + Z_i`, `u(t_n) = y_n`,
//!   `u(t_n + h) = y_{n+1}`). It is a continuous extension of order s: its
//!   local error is `O(h^{s+1})` (Hairer, Nørsett & Wanner, *Solving ODEs I*,
//!   Theorem II.7.10), i.e. `O(h³)` for GL4 and `O(h⁴)` for GL6 between the
//!   grid points, where the grid values themselves are `O(h^{2s})`.
//! - *Cost per step:* s right-hand-side evaluations per fixed-point
//!   iteration; no Jacobian and no linear algebra. Each step starts from the
//!   previous step's collocation polynomial extrapolated to the new nodes, so
//!   on problem S (the chaotic start) at h = 0.01 a step takes 8.5
//!   iterations (17 evaluations) with GL4 and 7.3 (22 evaluations) with GL6
//!   to reach round-off — see [`Gauss::iterations`]; fewer with smaller
//!   steps (4.9 iterations for GL6 at h = 2⁻⁹). Per unit of accuracy that is
//!   several times the cost of an explicit method; what it buys is the
//!   absence of energy drift: on a regular orbit of the double pendulum at
//!   h = 0.01, |ΔH| stays at 6.9e-9 (GL4) over 10⁶ steps while RK4's grows
//!   linearly from 1.8e-5 to 1.8e-4.
//! - *When to use it:* long conservative runs (energy surfaces, Poincaré
//!   sections, statistics over 10⁶ and more steps) where an explicit method's
//!   secular energy drift would dominate. For short runs, tight tolerances or
//!   dissipative forces, prefer [`crate::Dopri5`] or [`crate::Dop853`].
//!   Fixed-point iteration converges for `h L ≲ 1` (L the Lipschitz constant
//!   of f); it is not suited to stiff problems.
//!
//! # Solving the stage equations
//!
//! Fixed-point iteration `Z^{k+1} = h A F(Z^k)`, as recommended for non-stiff
//! problems in *Geometric Numerical Integration*, §VIII.6. With
//! `Δ_k = ‖Z^k − Z^{k−1}‖∞ / ‖Z^k‖∞`, the iteration stops when
//!
//! - `Δ_k ≤ ε` (unit round-off): the increments are exact to about an ulp of
//!   *their own* size, which is what the compensated update below retains; or
//! - `Δ_k ≥ Δ_{k−1}` while `‖Z^k − Z^{k−1}‖∞ ≤ 1000 ε max(‖y_n‖∞, ‖Z^k‖∞)`:
//!   the iteration has reached its round-off floor and further iterations
//!   only stir the noise (Hairer's criterion, §VIII.6.1).
//!
//! Without convergence in `max_iterations` iterations (default 50) the step
//! fails with [`OdeError::NoConvergence`].
//!
//! Iterating only to an ulp of `y` (rather than of `Z`, which is `O(h)`
//! smaller) leaves a bias in every step that shows up as a slow linear
//! energy drift: on the double pendulum with GL6 at h = 0.01 the energy
//! error grew from 1.3e-12 to 3.9e-12 over 10⁶ steps with that looser test,
//! and stays at 1.04e-12 to 1.13e-12 with this one (about one iteration more
//! per step).

//! # Round-off
//!
//! The update uses Hairer's "y + d" form, `y_{n+1} = y_n + Σ d_i Z_i`
//! (*Geometric Numerical Integration*, §VIII.5.3; no extra evaluation of f),
//! and adds the increment by compensated (Kahan) summation (§VIII.5, Algorithm
//! 5.1), so that rounding `y_n + δ` does not random-walk the energy over
//! millions of steps.
//!
//! # References
//! - J. C. Butcher, "Implicit Runge–Kutta processes", Math. Comp. 18 (1964)
//!   50–64 (the methods and their coefficients).
//! - E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential
//!   Equations I*, 2nd ed., Springer 1993, §II.7, Table 7.3 (coefficients) and
//!   Theorem 7.10 (collocation polynomial).
//! - E. Hairer, C. Lubich, G. Wanner, *Geometric Numerical Integration*, 2nd
//!   ed., Springer 2006, §VIII.5 (round-off, compensated summation) and
//!   §VIII.6 (starting approximations, fixed-point iteration, stopping
//!   criterion).

#![allow(clippy::excessive_precision)]

use crate::{
    error::{check_finite, OdeError},
    stats::Stats,
    stepper::{check_span, StepStatus, Stepper},
    system::{all_finite, System},
};

/// Butcher tableaus of the Gauss–Legendre methods, in closed form.
///
/// Source: J. C. Butcher, Math. Comp. 18 (1964) 50–64; Hairer, Nørsett &
/// Wanner, *Solving ODEs I*, Table II.7.3. The roots are the correctly rounded
/// values of √3 and √15; every entry is one or two roundings from exact.
pub mod tableau {
    /// √3, correctly rounded.
    pub const SQRT3: f64 = 1.732_050_807_568_877_293_527_446_341_505_872_367;
    /// √15, correctly rounded.
    pub const SQRT15: f64 = 3.872_983_346_207_416_885_179_265_399_782_399_611;

    /// The coefficients of one s-stage Gauss–Legendre method.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Tableau<const S: usize> {
        /// Order at the grid points (2s).
        pub order: u32,
        /// Nodes `c_i`: zeros of the shifted Legendre polynomial of degree s.
        pub c: [f64; S],
        /// Stage matrix `a_ij = ∫_0^{c_i} ℓ_j(τ) dτ` (ℓ_j the Lagrange basis
        /// on the nodes).
        pub a: [[f64; S]; S],
        /// Weights `b_j = ∫_0^1 ℓ_j(τ) dτ` (the Gauss quadrature weights).
        pub b: [f64; S],
        /// `d = b A⁻¹`: the update `y_{n+1} = y_n + Σ d_i Z_i`
        /// (Hairer, Lubich & Wanner, *Geometric Numerical Integration*,
        /// §VIII.5.3). Equal to `L_i(1)`, the degree-s Lagrange basis on the
        /// nodes `0, c_1, …, c_s` that vanishes at 0.
        pub d: [f64; S],
    }

    /// GL4: s = 2, order 4.
    ///
    /// ```text
    ///   1/2 − √3/6 | 1/4          1/4 − √3/6
    ///   1/2 + √3/6 | 1/4 + √3/6   1/4
    ///   -----------+-------------------------
    ///              | 1/2          1/2          d = (−√3, √3)
    /// ```
    pub const GL4: Tableau<2> = Tableau {
        order: 4,
        c: [0.5 - SQRT3 / 6.0, 0.5 + SQRT3 / 6.0],
        a: [[0.25, 0.25 - SQRT3 / 6.0], [0.25 + SQRT3 / 6.0, 0.25]],
        b: [0.5, 0.5],
        d: [-SQRT3, SQRT3],
    };

    /// GL6: s = 3, order 6.
    ///
    /// ```text
    ///   1/2 − √15/10 | 5/36           2/9 − √15/15   5/36 − √15/30
    ///   1/2          | 5/36 + √15/24  2/9            5/36 − √15/24
    ///   1/2 + √15/10 | 5/36 + √15/30  2/9 + √15/15   5/36
    ///   -------------+---------------------------------------------
    ///                | 5/18           4/9            5/18          d = (5/3, −4/3, 5/3)
    /// ```
    pub const GL6: Tableau<3> = Tableau {
        order: 6,
        c: [0.5 - SQRT15 / 10.0, 0.5, 0.5 + SQRT15 / 10.0],
        a: [
            [
                5.0 / 36.0,
                2.0 / 9.0 - SQRT15 / 15.0,
                5.0 / 36.0 - SQRT15 / 30.0,
            ],
            [
                5.0 / 36.0 + SQRT15 / 24.0,
                2.0 / 9.0,
                5.0 / 36.0 - SQRT15 / 24.0,
            ],
            [
                5.0 / 36.0 + SQRT15 / 30.0,
                2.0 / 9.0 + SQRT15 / 15.0,
                5.0 / 36.0,
            ],
        ],
        b: [5.0 / 18.0, 4.0 / 9.0, 5.0 / 18.0],
        d: [5.0 / 3.0, -4.0 / 3.0, 5.0 / 3.0],
    };

    /// The basis `L_j(θ) = (θ / c_j) Π_{m≠j} (θ − c_m)/(c_j − c_m)` of the
    /// polynomials of degree s that vanish at 0, on the nodes `c`: the
    /// collocation polynomial of a step is `u(t_n + θh) = y_n + Σ_j L_j(θ) Z_j`.
    #[inline]
    pub fn lagrange<const S: usize>(c: &[f64; S], theta: f64) -> [f64; S] {
        let mut l = [0.0; S];
        for j in 0..S {
            let mut p = theta / c[j];
            for m in 0..S {
                if m != j {
                    p *= (theta - c[m]) / (c[j] - c[m]);
                }
            }
            l[j] = p;
        }
        l
    }
}
use tableau::{lagrange, Tableau, GL4, GL6};

/// Which Gauss–Legendre method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GaussOrder {
    /// GL4: 2 stages, order 4 (the default; the implicit midpoint rule's
    /// order-4 sibling).
    #[default]
    Four,
    /// GL6: 3 stages, order 6.
    Six,
}

impl GaussOrder {
    /// Number of stages s.
    pub fn stages(self) -> usize {
        match self {
            GaussOrder::Four => 2,
            GaussOrder::Six => 3,
        }
    }

    /// Order 2s at the grid points.
    pub fn order(self) -> u32 {
        2 * self.stages() as u32
    }
}

/// Default most fixed-point iterations per step (as in Hairer's `gni_irk2`).
pub const DEFAULT_MAX_ITERATIONS: u32 = 50;

/// Stop when `Δ_k` (relative to the increments' size) is at most this.
const CONVERGED: f64 = f64::EPSILON;
/// `Δ_k ≥ Δ_{k−1}` with a change below this (relative to the state's size)
/// counts as the round-off floor.
const ROUND_OFF_FLOOR: f64 = 1000.0 * f64::EPSILON;

/// A fixed-step Gauss–Legendre integrator (GL4 or GL6) on `[t0, t_end]`,
/// forward or backward in time. See the [module docs](self) for the method.
///
/// The steps are `h` each, and the last one is shortened to land exactly on
/// `t_end` (unless the span is a whole number of steps, to within 1e-12 h),
/// as with [`crate::Rk4`].
///
/// *Options* (defaults in parentheses): `order` ([`GaussOrder::Four`]);
/// `max_iterations`, the most fixed-point iterations per step (50), set with
/// [`Gauss::with_max_iterations`].
///
/// ```
/// use dpend_ode::{Gauss, GaussOrder, Stepper};
/// // Harmonic oscillator from (0, 1): x = sin t.
/// let f = |_t: f64, y: &[f64; 2]| [y[1], -y[0]];
/// let mut s = Gauss::new(f, 0.0, [0.0, 1.0], 10.0, 0.05, GaussOrder::Six)?;
/// while !s.finished() { s.step()?; }
/// assert!((s.y()[0] - 10.0f64.sin()).abs() < 1e-10);
/// // Energy x² + v² is conserved to round-off for this quadratic invariant.
/// let e = s.y()[0].powi(2) + s.y()[1].powi(2);
/// assert!((e - 1.0).abs() < 1e-13);
/// # Ok::<(), dpend_ode::OdeError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Gauss<S, const N: usize> {
    sys: S,
    order: GaussOrder,
    t: f64,
    y: [f64; N],
    /// Kahan compensation: the part of the increments not yet in `y`.
    comp: [f64; N],
    t_end: f64,
    dir: f64,
    h: f64,
    max_iter: u32,
    stats: Stats,
    iterations: u64,
    /// f(t0, y0), for the first step's predictor.
    f0: [f64; N],
    // The last accepted step: start, state there, signed length, and its stage
    // increments (rows 0..s), which define the collocation polynomial.
    t_prev: f64,
    y_prev: [f64; N],
    h_last: f64,
    z: [[f64; N]; 3],
}

impl<S: System<N>, const N: usize> Gauss<S, N> {
    /// Set up an integration from `(t0, y0)` to `t_end` with steps of size
    /// `h > 0` and the method `order`.
    ///
    /// # Errors
    /// [`OdeError::InvalidOption`] for a non-finite time or a step `h` that is
    /// not positive and finite (field `"h"`); [`OdeError::NonFinite`] when `y0`
    /// or `f(t0, y0)` is not finite.
    pub fn new(
        sys: S,
        t0: f64,
        y0: [f64; N],
        t_end: f64,
        h: f64,
        order: GaussOrder,
    ) -> Result<Self, OdeError> {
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
        let f0 = sys.rhs(t0, &y0);
        if !all_finite(&f0) {
            return Err(OdeError::NonFinite { t: t0 });
        }
        Ok(Self {
            sys,
            order,
            t: t0,
            y: y0,
            comp: [0.0; N],
            t_end,
            dir: if t_end >= t0 { 1.0 } else { -1.0 },
            h,
            max_iter: DEFAULT_MAX_ITERATIONS,
            stats: Stats {
                n_eval: 1,
                ..Stats::default()
            },
            iterations: 0,
            f0,
            t_prev: t0,
            y_prev: y0,
            h_last: 0.0,
            z: [[0.0; N]; 3],
        })
    }

    /// Allow at most `n` fixed-point iterations per step (default 50).
    ///
    /// # Errors
    /// [`OdeError::InvalidOption`] (field `"max_iterations"`) for `n = 0`.
    pub fn with_max_iterations(mut self, n: u32) -> Result<Self, OdeError> {
        if n == 0 {
            return Err(OdeError::InvalidOption {
                field: "max_iterations",
                value: "0".into(),
                allowed: "must be >= 1",
            });
        }
        self.max_iter = n;
        Ok(self)
    }

    /// The method.
    pub fn order(&self) -> GaussOrder {
        self.order
    }

    /// The step size (before the last step is clipped to `t_end`).
    pub fn step_size(&self) -> f64 {
        self.h
    }

    /// The system being integrated.
    pub fn system(&self) -> &S {
        &self.sys
    }

    /// Fixed-point iterations so far, all steps together; each costs s
    /// evaluations, so `stats().n_eval = 1 + s · iterations()` (the 1 is
    /// `f(t0, y0)`).
    pub fn iterations(&self) -> u64 {
        self.iterations
    }

    fn step_s<const M: usize>(&mut self, tab: &Tableau<M>) -> Result<StepStatus, OdeError> {
        let remaining = (self.t_end - self.t) * self.dir;
        let last = self.h * (1.0 + 1e-12) >= remaining;
        let h = if last { remaining } else { self.h };
        let hs = h * self.dir;
        let (t, y) = (self.t, self.y);

        // Starting approximation (Geometric Numerical Integration, §VIII.6.1):
        // the previous step's collocation polynomial extrapolated to the new
        // nodes, Z_i = u(t + c_i hs) − u(t); on the first step Z_i = c_i hs f0.
        let mut z = [[0.0; N]; M];
        if self.h_last != 0.0 {
            let r = hs / self.h_last;
            for i in 0..M {
                let l = lagrange(&tab.c, 1.0 + tab.c[i] * r);
                for (j, lj) in l.iter().enumerate() {
                    let w = lj - tab.d[j];
                    for n in 0..N {
                        z[i][n] += w * self.z[j][n];
                    }
                }
            }
        } else {
            for i in 0..M {
                for n in 0..N {
                    z[i][n] = tab.c[i] * hs * self.f0[n];
                }
            }
        }

        // Fixed-point iteration Z ← hs A F(Z) until round-off.
        let y_norm = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut delta_old = f64::INFINITY;
        let mut converged = false;
        let mut k = 0;
        while k < self.max_iter {
            k += 1;
            let mut f = [[0.0; N]; M];
            for i in 0..M {
                let mut yi = y;
                for n in 0..N {
                    yi[n] += z[i][n];
                }
                f[i] = self.sys.rhs(t + tab.c[i] * hs, &yi);
            }
            self.stats.n_eval += M as u64;
            self.iterations += 1;
            let (mut diff, mut z_norm): (f64, f64) = (0.0, 0.0);
            let mut finite = true;
            for i in 0..M {
                for n in 0..N {
                    let mut acc = 0.0;
                    for j in 0..M {
                        acc += tab.a[i][j] * f[j][n];
                    }
                    let znew = hs * acc;
                    finite &= znew.is_finite();
                    diff = diff.max((znew - z[i][n]).abs());
                    z_norm = z_norm.max(znew.abs());
                    z[i][n] = znew;
                }
            }
            if !finite {
                return Err(OdeError::NonFinite { t });
            }
            let delta = if diff == 0.0 { 0.0 } else { diff / z_norm };
            let at_floor = diff <= ROUND_OFF_FLOOR * y_norm.max(z_norm);
            if delta <= CONVERGED || (delta >= delta_old && at_floor) {
                converged = true;
                break;
            }
            delta_old = delta;
        }
        if !converged {
            return Err(OdeError::NoConvergence {
                t,
                h: hs,
                iterations: self.max_iter,
            });
        }

        // y_{n+1} = y_n + Σ d_i Z_i, added with compensated summation
        // (Geometric Numerical Integration, §VIII.5, Algorithm 5.1).
        let mut y_new = y;
        let mut comp = self.comp;
        for n in 0..N {
            let mut inc = 0.0;
            for i in 0..M {
                inc += tab.d[i] * z[i][n];
            }
            let a = inc + comp[n];
            y_new[n] = y[n] + a;
            comp[n] = (y[n] - y_new[n]) + a;
        }
        if !all_finite(&y_new) {
            return Err(OdeError::NonFinite { t });
        }
        let t_new = if last { self.t_end } else { t + hs };
        self.t_prev = t;
        self.y_prev = y;
        // The step actually taken (t + hs is rounded), so that θ = 1 at t_new.
        self.h_last = t_new - t;
        self.z[..M].copy_from_slice(&z);
        self.t = t_new;
        self.y = y_new;
        self.comp = comp;
        self.stats.n_accept += 1;
        Ok(if last {
            StepStatus::Finished
        } else {
            StepStatus::Stepped
        })
    }

    fn dense_s<const M: usize>(&self, tab: &Tableau<M>, t: f64) -> [f64; N] {
        let theta = (t - self.t_prev) / self.h_last;
        let l = lagrange(&tab.c, theta);
        let mut out = self.y_prev;
        for n in 0..N {
            let mut acc = 0.0;
            for j in 0..M {
                acc += l[j] * self.z[j][n];
            }
            out[n] += acc;
        }
        out
    }
}

impl<S: System<N>, const N: usize> Stepper<N> for Gauss<S, N> {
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
        match self.order {
            GaussOrder::Four => self.step_s(&GL4),
            GaussOrder::Six => self.step_s(&GL6),
        }
    }

    /// The collocation polynomial of the last step (degree s, order s as a
    /// continuous extension); `y()` itself at `t()`.
    fn dense(&self, t: f64) -> [f64; N] {
        if t == self.t || self.h_last == 0.0 {
            return self.y;
        }
        match self.order {
            GaussOrder::Four => self.dense_s(&GL4, t),
            GaussOrder::Six => self.dense_s(&GL6, t),
        }
    }

    fn truncate(&mut self, t: f64) {
        // The polynomial on [t_prev, t] stays valid: only its end moves.
        self.y = self.dense(t);
        self.t = t;
        self.comp = [0.0; N];
        self.t_end = t;
    }
}
