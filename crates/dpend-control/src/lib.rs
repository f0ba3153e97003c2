//! # dpend-control: closing the loop on the double pendulum
//!
//! The numerical core of control design and closed-loop simulation, without
//! I/O:
//!
//! - [`riccati`]: the continuous and discrete algebraic Riccati equations,
//!   checked and polished, and the zero-order-hold discretisation;
//! - [`lqr`]: operating points (the four equilibria, or a configuration held
//!   by constant torques), their linear models in joint coordinates, LQR
//!   designs for the shoulder (pendubot), the elbow (acrobot) or both;
//! - [`controller`]: the [`Controller`] trait and its implementations (LQR,
//!   PD and computed torque, open-loop tables);
//! - [`closed_loop`]: a sampled controller on the plant through torque
//!   limits, delay, a first-order torque response and seeded noise; the
//!   plant's joint friction smooth (RK4) or the exact stick–slip law
//!   (`dpend-hybrid`'s automaton, joints locking and unlocking at located
//!   events);
//! - [`mod@metrics`]: the public acrobot/pendubot benchmark's metrics of a run;
//! - [`mod@robustness`]: success rates over ensembles of runs with the plant's
//!   parameters off, noise or delay;
//! - [`roa`]: regions of attraction of LQR designs over grids of starts.

pub mod closed_loop;
pub mod controller;
pub mod lqr;
pub mod metrics;
pub mod riccati;
pub mod roa;
pub mod robustness;

pub use closed_loop::{simulate, LoopOptions, Noise, Plant, Trace, MAX_SWITCHES};
pub use controller::{
    Controller, LqrController, Pd, SwingUp, SwingUpGains, TorqueTable, Underactuated,
};
pub use lqr::{design, operating_point, wrap, ControlError, Lqr, OperatingPoint, Target};
pub use metrics::{metrics, Metrics};
pub use riccati::{care, dare, discretize, RiccatiError, Solution};
pub use roa::{roa_map, roa_of_starts, RoaAxis, RoaOptions};
pub use robustness::{robustness, RobustnessRow, Stress};
