//! # dpend-rig: real double-pendulum rigs
//!
//! Lab double pendulums built from two motors (acrobots, pendubots) are
//! described by the parameter files their identification writes
//! ([`params`]: the model of `dpend_models::RigParams`) and record logs of
//! time, angles, velocities and torques ([`log`]). [`replay()`] drives the
//! rig's model with a log's torques from its first measured state and
//! measures how far the simulated angles stray from the measured ones
//! ([`mod@replay`]: the model's forces, the holds, the integrators, the
//! error windows). [`identify`] fits the parameters a recording can determine (least squares on the dynamics
//! written linear in its base parameters), from angles and torques
//! low-passed without phase lag and differentiated on the log's own time
//! stamps ([`filter`]), and [`refine`] adjusts them to reproduce the logs'
//! motion (output error by multiple shooting, Levenberg–Marquardt).
//! [`offsets`] estimates the constant offsets of a log's angles from the
//! hanging equilibrium (an encoder zero elsewhere), by equation error and by
//! output error.

pub mod error;
pub mod filter;
pub mod identify;
pub mod log;
pub mod offsets;
pub mod params;
pub mod refine;
pub mod replay;

pub use error::RigError;
pub use log::{Layout, Log, Signals, TorqueSource};
pub use params::{parse_params, read_params, write_params};
pub use replay::{
    replay, replay_signals, Hold, Method, Replay, ReplayOptions, RigForces, WindowError, WINDOWS,
};
