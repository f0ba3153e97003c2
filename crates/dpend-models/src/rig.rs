//! A lab rig's parameters: the double pendulum built from two motors.
//!
//! Robotics groups and teaching labs build double pendulums (acrobots,
//! pendubots) from two quasi-direct-drive motors, and identify their
//! parameters in the form their own simulators use (`docs/rig.md`):
//! relative joint angles (`q1` from the downward vertical, `q2` of link 2
//! against link 1), inertias about the JOINT axes, centre-of-mass distances
//! `r` from the joints, the motors' rotor inertia `Ir` and gear ratio `gr`,
//! viscous `b` and Coulomb `cf · atan(100 q̇)` friction and torque limits:
//!
//! ```text
//!   M00 = I1 + I2 + m2 l1² + 2 m2 l1 r2 cos q2 + gr² Ir + Ir
//!   M01 = M10 = I2 + m2 l1 r2 cos q2 − gr Ir,      M11 = I2 + gr² Ir
//!   C   = [[−2 m2 l1 r2 sin q2 q̇2, −m2 l1 r2 sin q2 q̇2], [m2 l1 r2 sin q2 q̇1, 0]]
//!   G0  = −m1 g r1 sin q1 − m2 g (l1 sin q1 + r2 sin(q1 + q2)),   G1 = −m2 g r2 sin(q1 + q2)
//!   F_i = b_i q̇_i + cf_i atan(100 q̇_i)
//!   M q̈ = τ − C q̇ + G − F,   τ clipped to ±tl_i
//! ```
//!
//! [`RigParams`] holds exactly those parameters; [`RigParams::pendulum`]
//! gives the same dynamics as a [`Pendulum`] (absolute angles θ1 = q1,
//! θ2 = q1 + q2, links with `c = r`, inertia about the centre of mass
//! `I − m r²`, [`Rotors`]), [`RigParams::friction`] the friction with the
//! rig's law ([`FrictionLaw::Atan`](crate::FrictionLaw::Atan)).

use crate::{
    error::ModelError,
    friction::{Friction, JointFriction},
    pendulum::{Link, ModelKind, Pendulum, Rotors},
};

/// The sharpness of the rig's Coulomb law `cf · atan(100 q̇)`, s/rad.
pub const RIG_COULOMB_SHARPNESS: f64 = 100.0;

/// A lab rig's parameters, named as in its parameter file (`docs/rig.md`).
///
/// ```
/// use dpend_models::RigParams;
/// let rig = RigParams::dfki_c0();
/// let p = rig.pendulum()?;
/// // I2 < m2 r2²: not a physical rigid body, accepted with a warning.
/// assert_eq!(p.warnings().len(), 1);
/// # Ok::<(), dpend_models::ModelError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigParams {
    /// Mass of link 1, kg (> 0).
    pub m1: f64,
    /// Mass of link 2, kg (> 0).
    pub m2: f64,
    /// Length of link 1 (shoulder to elbow), m (> 0).
    pub l1: f64,
    /// Length of link 2 (elbow to tip), m (> 0).
    pub l2: f64,
    /// Distance of link 1's centre of mass from the shoulder, m.
    pub r1: f64,
    /// Distance of link 2's centre of mass from the elbow, m.
    pub r2: f64,
    /// Inertia of link 1 about the shoulder axis, kg m².
    pub i1: f64,
    /// Inertia of link 2 about the elbow axis, kg m².
    pub i2: f64,
    /// Rotor inertia of each motor, kg m² (>= 0).
    pub ir: f64,
    /// Gear ratio of the motors.
    pub gr: f64,
    /// Viscous friction of the shoulder, N m s/rad (>= 0).
    pub b1: f64,
    /// Viscous friction of the elbow, N m s/rad (>= 0).
    pub b2: f64,
    /// Coulomb friction of the shoulder, N m, in `cf · atan(100 q̇)` (>= 0).
    pub cf1: f64,
    /// Coulomb friction of the elbow, N m (>= 0).
    pub cf2: f64,
    /// Torque limit of the shoulder motor, N m (> 0; may be infinite).
    pub tl1: f64,
    /// Torque limit of the elbow motor, N m (> 0; may be infinite).
    pub tl2: f64,
    /// Gravity, m/s² (>= 0).
    pub g: f64,
}

/// The keys of a rig parameter file, in [`RigParams`]' field order (the
/// file's spelling: `I1`, `I2`, `Ir` capitalised).
pub const RIG_KEYS: [&str; 17] = [
    "m1", "m2", "l1", "l2", "r1", "r2", "I1", "I2", "Ir", "gr", "b1", "b2", "cf1", "cf2", "tl1",
    "tl2", "g",
];

impl RigParams {
    /// The parameters in [`RIG_KEYS`] order.
    pub fn values(&self) -> [f64; 17] {
        [
            self.m1, self.m2, self.l1, self.l2, self.r1, self.r2, self.i1, self.i2, self.ir,
            self.gr, self.b1, self.b2, self.cf1, self.cf2, self.tl1, self.tl2, self.g,
        ]
    }

    /// From values in [`RIG_KEYS`] order (unchecked: see [`RigParams::check`]).
    pub fn from_values(v: [f64; 17]) -> Self {
        let [m1, m2, l1, l2, r1, r2, i1, i2, ir, gr, b1, b2, cf1, cf2, tl1, tl2, g] = v;
        Self {
            m1,
            m2,
            l1,
            l2,
            r1,
            r2,
            i1,
            i2,
            ir,
            gr,
            b1,
            b2,
            cf1,
            cf2,
            tl1,
            tl2,
            g,
        }
    }

    /// The parameters identified for design C.0 of the public
    /// acrobot/pendubot platform (its "model 3.0", `tests/data/dfki/`).
    pub fn dfki_c0() -> Self {
        Self {
            m1: 0.6416937799349799,
            m2: 0.563935954099688,
            l1: 0.2,
            l2: 0.3,
            r1: 0.2,
            r2: 0.3212669909674605,
            i1: 0.02671076499939512,
            i2: 0.053878129629650884,
            ir: 9.937281205437459e-05,
            gr: 6.0,
            b1: 0.001,
            b2: 0.001,
            cf1: 0.093,
            cf2: 0.078,
            tl1: 10.0,
            tl2: 10.0,
            g: 9.81,
        }
    }

    /// The same platform as the public acrobot/pendubot control benchmark
    /// uses it (issue 14's reference): the parameters to seven digits, no
    /// rotor inertia, no friction, a 6 N m limit on each motor
    /// (`examples/acrobot.toml`).
    pub fn platform() -> Self {
        Self {
            m1: 0.6416938,
            m2: 0.5639360,
            l1: 0.2,
            l2: 0.3,
            r1: 0.2,
            r2: 0.3212670,
            i1: 0.0267108,
            i2: 0.0538781,
            ir: 0.0,
            gr: 1.0,
            b1: 0.0,
            b2: 0.0,
            cf1: 0.0,
            cf2: 0.0,
            tl1: 6.0,
            tl2: 6.0,
            g: 9.81,
        }
    }

    /// Check every parameter's range and that the mass matrix is positive
    /// definite at every angle.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming the key (as the file spells
    /// it) and its allowed range; [`ModelError::Indefinite`] or
    /// [`ModelError::Singular`] for a mass matrix that is not positive
    /// definite at some angle.
    pub fn check(&self) -> Result<(), ModelError> {
        type Rule = (&'static str, fn(f64) -> bool, &'static str);
        const FINITE: Rule = ("", |v| v.is_finite(), "must be a finite number");
        const POS: Rule = (
            "",
            |v| v.is_finite() && v > 0.0,
            "must be a finite number > 0",
        );
        const NONNEG: Rule = (
            "",
            |v| v.is_finite() && v >= 0.0,
            "must be a finite number >= 0",
        );
        const LIMIT: Rule = ("", |v| v > 0.0, "must be > 0 (inf for no limit)");
        let rules = [
            POS, POS, POS, POS, FINITE, FINITE, FINITE, FINITE, NONNEG, FINITE, NONNEG, NONNEG,
            NONNEG, NONNEG, LIMIT, LIMIT, NONNEG,
        ];
        for ((key, v), (_, ok, allowed)) in RIG_KEYS.iter().zip(self.values()).zip(rules) {
            if !ok(v) {
                return Err(ModelError::InvalidParameter {
                    field: key,
                    value: v,
                    allowed,
                });
            }
        }
        self.pendulum_unchecked().map(|_| ())
    }

    fn pendulum_unchecked(&self) -> Result<Pendulum, ModelError> {
        let link1 = Link {
            m: self.m1,
            l: self.l1,
            c: self.r1,
            i: self.i1 - self.m1 * self.r1 * self.r1,
        };
        let link2 = Link {
            m: self.m2,
            l: self.l2,
            c: self.r2,
            i: self.i2 - self.m2 * self.r2 * self.r2,
        };
        let rotors = Rotors {
            inertia: self.ir,
            gear: self.gr,
        };
        Pendulum::general(link1, link2, self.g, rotors).map(|p| p.described_as(ModelKind::Rig))
    }

    /// The rig as a [`Pendulum`] (absolute angles; friction and limits not
    /// included: [`RigParams::friction`], [`RigParams::torque_limits`]).
    ///
    /// # Errors
    /// As [`RigParams::check`].
    pub fn pendulum(&self) -> Result<Pendulum, ModelError> {
        self.check()?;
        self.pendulum_unchecked()
    }

    /// The rig's friction: viscous `b` and Coulomb `cf · atan(100 q̇)` per
    /// joint, no stiction (the law ignores the breakaway torque, set to `cf`).
    ///
    /// # Errors
    /// As [`RigParams::check`].
    pub fn friction(&self) -> Result<Friction, ModelError> {
        self.check()?;
        let shoulder = JointFriction::new(self.b1, self.cf1, self.cf1)?;
        let elbow = JointFriction::new(self.b2, self.cf2, self.cf2)?;
        Friction::exact(shoulder, elbow).atan(RIG_COULOMB_SHARPNESS)
    }

    /// The motors' torque limits `[tl1, tl2]`, N m.
    pub fn torque_limits(&self) -> [f64; 2] {
        [self.tl1, self.tl2]
    }

    /// The rig's joint-space mass matrix at the relative elbow angle `q2`
    /// (the block in the module documentation, term for term).
    pub fn joint_mass_matrix(&self, q2: f64) -> [[f64; 2]; 2] {
        let k = self.m2 * self.l1 * self.r2 * q2.cos();
        let (ir, gr) = (self.ir, self.gr);
        let m00 = self.i1 + self.i2 + self.m2 * self.l1 * self.l1 + 2.0 * k + gr * gr * ir + ir;
        let m01 = self.i2 + k - gr * ir;
        let m11 = self.i2 + gr * gr * ir;
        [[m00, m01], [m01, m11]]
    }

    /// The parameters of a rig-kind pendulum and `friction` back in the
    /// rig's form (torque limits infinite). `None` unless `p` has rotors or
    /// was built from rig parameters.
    pub fn from_pendulum(p: &Pendulum, friction: &Friction) -> Option<Self> {
        if p.kind() != ModelKind::Rig {
            return None;
        }
        let [a, b] = *p.links();
        let Rotors { inertia, gear } = p.rotors();
        Some(Self {
            m1: a.m,
            m2: b.m,
            l1: a.l,
            l2: b.l,
            r1: a.c,
            r2: b.c,
            i1: a.i + a.m * a.c * a.c,
            i2: b.i + b.m * b.c * b.c,
            ir: inertia,
            gr: gear,
            b1: friction.joints[0].damping(),
            b2: friction.joints[1].damping(),
            cf1: friction.joints[0].kinetic(),
            cf2: friction.joints[1].kinetic(),
            tl1: f64::INFINITY,
            tl2: f64::INFINITY,
            g: p.g(),
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_absolute_mass_matrix_is_the_rigs_in_absolute_angles() {
        let rig = RigParams::dfki_c0();
        let p = rig.pendulum().unwrap();
        for q2 in [-2.5, -0.3, 0.0, 0.7, 3.0] {
            // θ = (q1, q1 + q2): ω = B⁻¹ q̇ with B⁻¹ = [[1, 0], [1, 1]], so the
            // joint-space matrix is B⁻ᵀ M B⁻¹.
            let m = p.mass_matrix(-q2);
            let a = [
                [m[0][0] + 2.0 * m[0][1] + m[1][1], m[0][1] + m[1][1]],
                [m[0][1] + m[1][1], m[1][1]],
            ];
            let r = rig.joint_mass_matrix(q2);
            for i in 0..2 {
                for j in 0..2 {
                    assert!((a[i][j] - r[i][j]).abs() < 1e-15, "{q2} {i}{j}");
                }
            }
        }
    }

    #[test]
    fn bad_keys_are_named_as_the_file_spells_them() {
        let mut rig = RigParams::dfki_c0();
        rig.ir = -1.0;
        let e = rig.pendulum().unwrap_err().to_string();
        assert!(e.contains("`Ir`") && e.contains(">= 0"), "{e}");
        let mut rig = RigParams::dfki_c0();
        rig.tl2 = 0.0;
        assert!(rig.check().unwrap_err().to_string().contains("`tl2`"));
        let mut rig = RigParams::dfki_c0();
        rig.i2 = 0.0; // far below m2 r2²: indefinite
        let e = rig.pendulum().unwrap_err();
        assert!(matches!(e, ModelError::Indefinite { .. }), "{e}");
    }

    #[test]
    fn round_trip_through_the_pendulum() {
        let rig = RigParams::dfki_c0();
        let back =
            RigParams::from_pendulum(&rig.pendulum().unwrap(), &rig.friction().unwrap()).unwrap();
        for (k, (a, b)) in RIG_KEYS.iter().zip(rig.values().iter().zip(back.values())) {
            if !k.starts_with("tl") {
                assert!((a - b).abs() <= 1e-15 * a.abs().max(1.0), "{k}: {a} {b}");
            }
        }
    }
}
