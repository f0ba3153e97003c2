//! # dpend-analysis: what kind of motion, and how chaotic
//!
//! Analyses built on the integrators of `dpend-ode` and the pendulum of
//! `dpend-models`:
//!
//! - [`poincare`]: Poincaré sections as events, one orbit or a fixed-energy
//!   map of many orbits (in parallel);
//! - [`lyapunov`]: Lyapunov exponents — the largest by Benettin's
//!   renormalisation, the seed paper's separation fit, and the whole
//!   spectrum from the variational equations;
//!
//! - [`classify`]: periodic, quasi-periodic or chaotic, with the evidence;
//! - [`spectrum`]: power spectra of an angle, their peaks and concentration;
//! - [`linearize`]: the four equilibria's state-space models (A, B, C, D),
//!   modes, stability, controllability, and the linear model's error;
//!
//! This crate depends on `dpend-models` (and not only on `dpend-ode`) because
//! several analyses are specific to the pendulum: seeding orbits on an energy
//! surface needs its Hamiltonian, and the variational equations its Jacobian.

pub mod classify;
pub mod error;
pub mod linearize;
pub mod lyapunov;
pub mod orbits;
pub mod poincare;
pub mod solver;
pub mod spectrum;
pub mod zero_one;

pub use error::AnalysisError;
pub use solver::{Integrator, Method};
