//! Errors of model descriptions.

use thiserror::Error;

/// A pendulum description that cannot be simulated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// A parameter is outside its allowed range.
    #[error("invalid parameter `{field}` = {}: {allowed}", dpend_ode::Num(*.value))]
    InvalidParameter {
        /// The parameter's name (`m1`, `l2`, `c1`, `i2`, `g`, ...).
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// The mass matrix is singular at some configuration.
    #[error(
        "singular mass matrix: link 1 has no inertia about the shoulder beyond the elbow mass \
         (m1 c1² + I1 = {inner:e}) and link 2 none about its centre of mass (I2 = {i2:e}), or link 2 \
         has no inertia about the elbow (m2 c2² + I2 = {j2:e}); give link 1 a centre of mass off the \
         pivot, or an inertia, and link 2 an inertia"
    )]
    Singular {
        /// `m1 c1² + I1`.
        inner: f64,
        /// `I2`.
        i2: f64,
        /// `m2 c2² + I2`.
        j2: f64,
    },
    /// The mass matrix is not positive definite at every angle (parameters
    /// with a negative inertia about a centre of mass, or large rotors).
    #[error(
        "mass matrix not positive definite at every angle: J1 = {j1:e}, J2 = {j2:e} and the largest \
         coupling |K| + |C| = {coupling:e} need J1 > 0, J2 > 0 and J1 J2 > (|K| + |C|)²; check the \
         inertias (about the joints, or about the centres of mass as the file says) and the rotor \
         inertia"
    )]
    Indefinite {
        /// `J1` (absolute angles, with rotor terms).
        j1: f64,
        /// `J2`.
        j2: f64,
        /// `|K| + |C|`.
        coupling: f64,
    },
    /// A state component is not finite.
    #[error("invalid state `{field}` = {}: must be a finite number", dpend_ode::Num(*.value))]
    InvalidState {
        /// The component's name (`theta1`, `omega2`, `p1`, ...).
        field: &'static str,
        /// The value given.
        value: f64,
    },
}
