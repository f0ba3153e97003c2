//! # dpend-ode: explicit Runge–Kutta integrators on fixed-size states
//!
//! Solves initial value problems
//!
//! ```text
//!     y'(t) = f(t, y(t)),    y(t0) = y0,    y ∈ ℝᴺ,  t ∈ [t0, t_end]
//! ```
//!
//! with the state held in a stack array `[f64; N]` and the right-hand side a
//! generic parameter, so that the step loop inlines it and allocates nothing.
//! This crate knows nothing about pendulums.
//!
//! The principal types are:
//! - [`System`]: the vector field (closures implement it);
//! - [`Dopri5`]: Dormand–Prince 5(4) with Hairer's initial step, PI step
//!   control, FSAL and the 4th-order continuous extension (MATLAB's `ode45`);
//! - [`Dop853`]: Hairer's DOP853, order 8 with a 7th-order dense output, for
//!   tight tolerances;
//! - [`Rk4`]: the classical fixed-step RK4 with cubic Hermite dense output;
//! - [`Gauss`]: the implicit symplectic Gauss–Legendre methods of order 4
//!   and 6 ([`GaussOrder`]), fixed step, for long conservative runs;
//! - [`Stepper`]: the contract both fulfil (one accepted step at a time, the
//!   last step's interpolant, [`Stats`]);
//! - [`Event`]: `g(t, y) = 0` crossings with a [`Direction`] and a terminal
//!   flag, located on the dense output;
//! - [`integrate`] / [`solve`]: drive a stepper, streaming [`Record`]s to a
//!   callback in constant memory, or collecting a [`Solution`].
//!
//! Possible workflows are:
//! 1. step by step: build a [`Dopri5`], call [`Stepper::step`] and read
//!    [`Stepper::t`], [`Stepper::y`] and [`Stepper::dense`];
//! 2. streaming: [`integrate`] with [`Output::Every`] and a closure that writes
//!    each sample out;
//! 3. collecting: [`solve`] for a [`Solution`] with samples and events.
//!
//! ```
//! use dpend_ode::{solve, Dopri5, Dopri5Options, Event, Direction, Output};
//! // Harmonic oscillator x'' = -x from x = 0, v = 1: x = sin t.
//! let f = |_t: f64, y: &[f64; 2]| [y[1], -y[0]];
//! let mut s = Dopri5::new(f, 0.0, [0.0, 1.0], 10.0, Dopri5Options::with_tol(1e-10, 1e-10)?)?;
//! // Zeros of x while it falls: t = π, 3π.
//! let falling = Event::new(|_t, y: &[f64; 2]| y[0]).direction(Direction::Falling);
//! let sol = solve(&mut s, &Output::Every(0.5), &[falling])?;
//! assert_eq!(sol.events.len(), 2);
//! assert!((sol.events[0].t - std::f64::consts::PI).abs() < 1e-9);
//! assert!((sol.y[4][0] - 2.0f64.sin()).abs() < 1e-9);
//! # Ok::<(), dpend_ode::OdeError>(())
//! ```

pub mod arith;
pub mod controller;
pub mod dop853;
pub mod dopri5;
pub mod driver;
pub mod error;
pub mod event;
pub mod gauss;
pub mod grid;
pub mod interrupt;
pub mod jacobian;
pub mod num;
pub mod rk4;
pub mod setup;
pub mod stats;
pub mod stepper;
pub mod system;
pub mod tolerance;

pub use controller::{PiController, PiLanes, StepDecision};
pub use dop853::Dop853;
pub use dopri5::{Dopri5, Dopri5Options, StepControl};
pub use driver::{integrate, integrate_until, solve, Output, Record, RunReport, Solution};
pub use error::OdeError;
pub use event::{brent, Direction, Event, EventHit};
pub use gauss::{Gauss, GaussOrder};
pub use grid::Grid;
pub use jacobian::Jacobian;
pub use num::Num;
pub use rk4::Rk4;
pub use stats::Stats;
pub use stepper::{StepStatus, Stepper};
pub use system::System;
pub use tolerance::Tolerance;
