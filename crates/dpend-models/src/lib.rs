//! # dpend-models: the planar double pendulum
//!
//! One model type, [`Pendulum`], covers every planar double pendulum of two
//! rigid links on revolute joints in uniform gravity: point masses on
//! massless rods, uniform rods (the paper's compound pendulum), or general
//! rigid bodies ([`Link`]: mass, length, centre of mass, inertia). It
//! implements [`dpend_ode::System`] for the canonical state
//! `(θ1, θ2, p1, p2)`, so any integrator of `dpend-ode` runs it.
//!
//! - [`Pendulum::energy`], [`Pendulum::positions`], conversions between
//!   momenta and angular velocities;
//! - [`GeneralizedForces`]: the hook for friction and drives ([`NoForces`]
//!   by default, at no cost);
//! - [`presets`]: the paper's runs and the benchmark problem;
//! - [`RigParams`]: a lab rig's identified parameters (inertias about the
//!   joints, motor [`Rotors`], the `atan` Coulomb law, torque limits).
//!
//! The equations are those of `Pendulum`'s documentation, which correct the
//! errors of the seed paper's eq. 18–20, 26, 28, 31 and 34.

pub mod damping;
pub mod drive;
pub mod error;
pub mod forces;
pub mod friction;
pub mod jacobian;
pub mod pendulum;
pub mod presets;
pub mod rig;
pub mod trig;

pub use damping::ViscousDamping;
pub use drive::{DriveError, Drives, PivotMotion, Table, TorqueDrive};
pub use error::ModelError;
pub use forces::{GeneralizedForces, NoForces};
pub use friction::{Friction, FrictionLaw, Joint, JointFriction};
pub use jacobian::{ForceDerivatives, ForcesJacobian};
pub use pendulum::{
    check_canonical, Energy, Equilibrium, Link, ModelKind, Pendulum, Positions, Rotors, DEFAULT_G,
};
pub use presets::{preset, ModelSpec, Preset, Start, PRESETS};
pub use rig::{RigParams, RIG_COULOMB_SHARPNESS, RIG_KEYS};
