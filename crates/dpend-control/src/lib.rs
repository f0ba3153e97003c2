//! # dpend-control: closing the loop on the double pendulum
//!
//! The numerical core of control design and closed-loop simulation, without
//! I/O: [`riccati`] (the continuous and discrete algebraic Riccati
//! equations, LQR gains, zero-order-hold discretisation).

pub mod riccati;

pub use riccati::{care, dare, discretize, RiccatiError, Solution};
