//! Joint friction: viscous damping, kinetic (Coulomb) friction and a
//! breakaway (static) torque per joint, and the law that applies them.
//!
//! These are parameter types only: the event-driven stick–slip automaton
//! that applies them exactly lives in `dpend-hybrid` (`DESIGN.md` §4), a
//! layer above the ODE solvers, because a stuck joint is a constraint (one
//! degree of freedom fewer), not a force that a right-hand side can return.
//!
//! Sign conventions (`DESIGN.md` §1): the shoulder is link 1 against the
//! ground, relative velocity `v1 = ω1`; the elbow is link 2 against link 1,
//! relative angle `φ2 = θ2 − θ1` and velocity `v2 = ω2 − ω1`. A joint torque
//! `τ` acts on the outer link in the sense of positive relative rotation
//! (and its reaction on the inner link): `Q1 += τ1`, `Q1 −= τ2`, `Q2 += τ2`.

use crate::error::ModelError;

/// One of the two revolute joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Joint {
    /// Link 1 against the ground (the pivot).
    Shoulder,
    /// Link 2 against link 1.
    Elbow,
}

impl Joint {
    /// Both joints, shoulder first (the order of every `[_; 2]` per joint).
    pub const BOTH: [Joint; 2] = [Joint::Shoulder, Joint::Elbow];

    /// `shoulder` or `elbow`.
    pub fn name(self) -> &'static str {
        match self {
            Joint::Shoulder => "shoulder",
            Joint::Elbow => "elbow",
        }
    }

    /// 0 for the shoulder, 1 for the elbow.
    pub fn index(self) -> usize {
        match self {
            Joint::Shoulder => 0,
            Joint::Elbow => 1,
        }
    }
}

/// Friction in one joint.
///
/// While the joint slips with relative velocity `v`, the friction torque is
/// `−damping · v − kinetic · sign(v)`; while it is stuck, whatever torque
/// (up to `breakaway` in magnitude) holds it still.
///
/// ```
/// use dpend_models::JointFriction;
/// let f = JointFriction::new(0.01, 0.2, 0.3)?;
/// assert_eq!(f.kinetic(), 0.2);
/// assert!(JointFriction::new(0.0, 0.3, 0.2).is_err()); // breakaway below kinetic
/// # Ok::<(), dpend_models::ModelError>(())
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JointFriction {
    damping: f64,
    kinetic: f64,
    breakaway: f64,
}

impl JointFriction {
    /// A frictionless joint.
    pub const NONE: JointFriction = JointFriction {
        damping: 0.0,
        kinetic: 0.0,
        breakaway: 0.0,
    };

    /// Viscous `damping` (N m s/rad), `kinetic` (Coulomb) torque and
    /// `breakaway` (static) torque (N m).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming `damping`, `kinetic` or
    /// `breakaway` when it is negative or not finite, or `breakaway` when it
    /// is below `kinetic`.
    pub fn new(damping: f64, kinetic: f64, breakaway: f64) -> Result<Self, ModelError> {
        Self::for_joint(None, damping, kinetic, breakaway)
    }

    /// [`JointFriction::new`], with errors naming the joint
    /// (`shoulder.kinetic`, `elbow.breakaway`, ...).
    ///
    /// # Errors
    /// As [`JointFriction::new`].
    pub fn for_joint(
        joint: Option<Joint>,
        damping: f64,
        kinetic: f64,
        breakaway: f64,
    ) -> Result<Self, ModelError> {
        let name = |f: usize| -> &'static str {
            const N: [[&str; 3]; 3] = [
                ["damping", "kinetic", "breakaway"],
                ["shoulder.damping", "shoulder.kinetic", "shoulder.breakaway"],
                ["elbow.damping", "elbow.kinetic", "elbow.breakaway"],
            ];
            N[joint.map_or(0, |j| j.index() + 1)][f]
        };
        for (f, v) in [damping, kinetic, breakaway].into_iter().enumerate() {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ModelError::InvalidParameter {
                    field: name(f),
                    value: v,
                    allowed: "must be a finite number >= 0",
                });
            }
        }
        if breakaway < kinetic {
            return Err(ModelError::InvalidParameter {
                field: name(2),
                value: breakaway,
                allowed: "the breakaway (static) torque must be at least the kinetic torque",
            });
        }
        Ok(Self {
            damping,
            kinetic,
            breakaway,
        })
    }

    /// Viscous damping only.
    ///
    /// # Errors
    /// As [`JointFriction::new`].
    pub fn viscous(damping: f64) -> Result<Self, ModelError> {
        Self::new(damping, 0.0, 0.0)
    }

    /// Viscous damping, N m s/rad.
    pub fn damping(&self) -> f64 {
        self.damping
    }
    /// Kinetic (Coulomb) torque, N m.
    pub fn kinetic(&self) -> f64 {
        self.kinetic
    }
    /// Breakaway (static) torque, N m.
    pub fn breakaway(&self) -> f64 {
        self.breakaway
    }
    /// True when the joint can stick (a positive breakaway torque).
    pub fn can_stick(&self) -> bool {
        self.breakaway > 0.0
    }
}

/// How Coulomb friction is applied.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum FrictionLaw {
    /// The event-driven stick–slip model (the default): exact, with the
    /// switching instants located as events.
    #[default]
    Exact,
    /// A smooth regularisation for comparison: the Coulomb torque is
    /// `−kinetic · tanh(v / width)` and joints never stick (the breakaway
    /// torque is ignored). Small `width` (rad/s) makes the equations stiff
    /// and an explicit solver slow; large `width` lets a held joint creep.
    Smooth {
        /// Velocity scale of the tanh, rad/s (> 0).
        width: f64,
    },
    /// The lab rig's smooth law (`docs/rig.md`): the Coulomb torque is
    /// `−kinetic · atan(sharpness · v)`, so it saturates at `π/2 · kinetic`
    /// (the rig's `cf` is `kinetic`), and joints never stick.
    Atan {
        /// The factor `k` in `atan(k v)`, s/rad (> 0; the rig uses 100).
        sharpness: f64,
    },
}

/// Friction in both joints and the law that applies it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Friction {
    /// Shoulder then elbow.
    pub joints: [JointFriction; 2],
    /// Exact stick–slip or smooth.
    pub law: FrictionLaw,
}

impl Friction {
    /// Exact stick–slip friction with these joint parameters.
    pub fn exact(shoulder: JointFriction, elbow: JointFriction) -> Self {
        Self {
            joints: [shoulder, elbow],
            law: FrictionLaw::Exact,
        }
    }

    /// The smooth law of velocity scale `width` instead.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming `smooth_width` unless it is
    /// finite and > 0.
    pub fn smooth(self, width: f64) -> Result<Self, ModelError> {
        if !(width.is_finite() && width > 0.0) {
            return Err(ModelError::InvalidParameter {
                field: "smooth_width",
                value: width,
                allowed: "must be a finite number > 0",
            });
        }
        Ok(Self {
            law: FrictionLaw::Smooth { width },
            ..self
        })
    }

    /// The lab rig's law `atan(sharpness · v)` instead.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming `coulomb_sharpness` unless it
    /// is finite and > 0.
    pub fn atan(self, sharpness: f64) -> Result<Self, ModelError> {
        if !(sharpness.is_finite() && sharpness > 0.0) {
            return Err(ModelError::InvalidParameter {
                field: "coulomb_sharpness",
                value: sharpness,
                allowed: "must be a finite number > 0",
            });
        }
        Ok(Self {
            law: FrictionLaw::Atan { sharpness },
            ..self
        })
    }

    /// The parameters of `joint`.
    pub fn joint(&self, joint: Joint) -> &JointFriction {
        &self.joints[joint.index()]
    }

    /// True when any joint has friction of any kind.
    pub fn any(&self) -> bool {
        self.joints
            .iter()
            .any(|j| j.damping > 0.0 || j.kinetic > 0.0 || j.breakaway > 0.0)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_field() {
        let e = JointFriction::for_joint(Some(Joint::Elbow), 0.0, -1.0, 1.0).unwrap_err();
        assert!(e.to_string().contains("elbow.kinetic"), "{e}");
        let e = JointFriction::for_joint(Some(Joint::Shoulder), 0.0, 0.5, 0.4).unwrap_err();
        assert!(e.to_string().contains("shoulder.breakaway"), "{e}");
        assert!(e.to_string().contains("at least the kinetic"), "{e}");
        let e = JointFriction::new(f64::NAN, 0.0, 0.0).unwrap_err();
        assert!(e.to_string().contains("damping"), "{e}");
        assert!(JointFriction::new(0.0, 0.0, f64::INFINITY).is_err());
        assert!(Friction::default().smooth(0.0).is_err());
        assert!(Friction::default().smooth(1e-3).is_ok());
    }
}
