//! Linear–quadratic regulators about an operating point of the pendulum.
//!
//! The controller's state is the robotics one, joint coordinates
//! `x = (q1, q2, q̇1, q̇2)`: `q1 = θ1` from the downward vertical, `q2 = θ2 −
//! θ1` of link 2 against link 1 (the acrobot/pendubot convention, and
//! `dpend linearize --coordinates joint`). The inputs are joint torques:
//! the shoulder's `τ1` (a pendubot), the elbow's `τ2` (an acrobot) or both.
//!
//! An operating point is one of the four equilibria, or any configuration
//! at rest with the constant torque that holds it there (which exists only
//! where the chosen inputs can supply the gravity torques it needs).

use crate::riccati::{care, dare, discretize, RiccatiError, Solution};
use dpend_analysis::linearize::{
    equilibrium_angles, field_with_forces, input_matrix, jacobian_with_forces, Basis, Input,
};
use dpend_models::{Equilibrium, Pendulum};
use nalgebra::DMatrix;
use std::f64::consts::{PI, TAU};
use thiserror::Error;

/// Why a controller cannot be designed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    /// A parameter out of its range.
    #[error("invalid `{field}` = {value}: {allowed}")]
    Invalid {
        /// The parameter's name.
        field: &'static str,
        /// Its value, as text.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// The Riccati equation has no stabilising solution or bad weights.
    #[error(transparent)]
    Riccati(#[from] RiccatiError),
    /// The exact stick–slip plant's integration failed (a run-time error,
    /// not a bad parameter).
    #[error("the stick-slip plant: {0}")]
    Plant(#[from] dpend_hybrid::HybridError),
}

/// Where to regulate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// One of the four equilibria.
    Equilibrium(Equilibrium),
    /// The joint angles `(q1, q2)` at rest, held by constant torques.
    Held([f64; 2]),
}

/// Largest |angle| that [`wrap_reduced`] reduces exactly (2⁴⁰ rad).
pub const WRAP_EXACT: f64 = 1_099_511_627_776.0;

/// Wrap an angle into (−π, π] (π and 2π as `f64` has them): `a − 2π n`
/// with the integer `n` that puts it there, computed exactly (one fused
/// multiply-add, no rounding) for |a| <= [`WRAP_EXACT`]; beyond, by an exact
/// remainder (then rounded once more by the shift to (−π, π]). An angle
/// already inside is returned as it is.
#[inline]
pub fn wrap(a: f64) -> f64 {
    if a.abs() <= WRAP_EXACT {
        return wrap_reduced(a);
    }
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w == -PI {
        PI
    } else {
        w
    }
}

/// [`wrap`] for |a| <= [`WRAP_EXACT`] (NaN stays NaN), branch-free so that
/// it vectorises: `n = round(a / 2π)` is the right integer or one off (the
/// quotient's error is below 2⁻¹⁵), and `a − 2π n` is exact — a multiple
/// of ulp(2π) = 2⁻⁵⁰ below 4 in magnitude fits in 53 bits — so one fused
/// multiply-add gives it without rounding; the neighbours n ± 1 fix the
/// off-by-one case.
#[inline(always)]
pub fn wrap_reduced(a: f64) -> f64 {
    let n = (a / TAU).round();
    let w = (-n).mul_add(TAU, a);
    let above = (-(n + 1.0)).mul_add(TAU, a);
    let below = (-(n - 1.0)).mul_add(TAU, a);
    if w > PI {
        above
    } else if w <= -PI {
        below
    } else {
        w
    }
}

/// An operating point and the linear model about it.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatingPoint {
    /// The state `(q1, q2, q̇1, q̇2)` (joint coordinates).
    pub x: [f64; 4],
    /// The holding torques of the inputs (one per input), N m.
    pub u: Vec<f64>,
    /// The inputs.
    pub input: Input,
    /// `A` (4×4) in joint coordinates.
    pub a: DMatrix<f64>,
    /// `B` (4 × inputs) in joint coordinates.
    pub b: DMatrix<f64>,
}

impl OperatingPoint {
    /// The joint torques `[τ1, τ2]` of input values `u` (one per input).
    pub fn torques(input: Input, u: &[f64]) -> [f64; 2] {
        match (input, u) {
            (Input::Shoulder, [a, ..]) => [*a, 0.0],
            (Input::Elbow, [a, ..]) => [0.0, *a],
            (Input::Both, [a, b, ..]) => [*a, *b],
            _ => [0.0, 0.0],
        }
    }
}

/// The joint torques' generalised forces in absolute angles.
fn forces(tau: [f64; 2]) -> [f64; 2] {
    [tau[0] - tau[1], tau[1]]
}

/// The operating point `target` of `p` with `input`, and `A`, `B` there.
///
/// # Errors
/// [`ControlError::Invalid`] for no inputs, non-finite angles, or a
/// configuration the inputs cannot hold (naming the torque it would need).
pub fn operating_point(
    p: &Pendulum,
    target: Target,
    input: Input,
) -> Result<OperatingPoint, ControlError> {
    if input == Input::None {
        return Err(ControlError::Invalid {
            field: "input",
            value: "none".into(),
            allowed: "must be shoulder, elbow or both".into(),
        });
    }
    let q = match target {
        Target::Equilibrium(e) => {
            let [t1, t2] = equilibrium_angles(e);
            [t1, wrap(t2 - t1)]
        }
        Target::Held(q) => {
            for (f, v) in [("q1", q[0]), ("q2", q[1])] {
                if !v.is_finite() {
                    return Err(ControlError::Invalid {
                        field: f,
                        value: v.to_string(),
                        allowed: "must be finite".into(),
                    });
                }
            }
            q
        }
    };
    let x = [q[0], q[1], 0.0, 0.0];
    // Gravity's joint torques at rest: the holding torques are their negatives.
    let [_, _, _, g1, g2] = p.coefficients();
    let (t1, t2) = (q[0], q[0] + q[1]);
    // Generalised gravity forces (absolute): −G_i sin θ_i; in joint torques
    // τ1 − τ2 = G1 sin θ1, τ2 = G2 sin θ2 hold the pendulum.
    let need = [g1 * t1.sin() + g2 * t2.sin(), g2 * t2.sin()];
    // At the equilibria the holding torques are exactly zero (not sin π).
    let need = if matches!(target, Target::Equilibrium(_)) {
        [0.0, 0.0]
    } else {
        need
    };
    let tol = 1e-9 * (g1.abs() + g2.abs()).max(1e-300);
    let u: Vec<f64> = match input {
        Input::Shoulder => {
            if need[1].abs() > tol {
                return Err(hold_error("the shoulder alone", "an elbow", need[1]));
            }
            vec![need[0]]
        }
        Input::Elbow => {
            if need[0].abs() > tol {
                return Err(hold_error("the elbow alone", "a shoulder", need[0]));
            }
            vec![need[1]]
        }
        Input::Both => vec![need[0], need[1]],
        Input::None => vec![],
    };
    let tau = OperatingPoint::torques(input, &u);
    let basis = Basis::JOINT;
    let f = field_with_forces(p, basis, &x, forces(tau));
    if f.iter()
        .any(|v| v.abs() > 1e-9 * (g1.abs() + g2.abs()).max(1.0))
    {
        return Err(ControlError::Invalid {
            field: "target",
            value: format!("{q:?}"),
            allowed: "must be a configuration the inputs hold at rest".into(),
        });
    }
    let j = jacobian_with_forces(p, basis, &x, forces(tau));
    let bm = input_matrix(p, basis, &x, input);
    let a = DMatrix::from_fn(4, 4, |i, k| j[i][k]);
    let m = bm[0].len();
    let b = DMatrix::from_fn(4, m, |i, k| bm[i][k]);
    Ok(OperatingPoint { x, u, input, a, b })
}

fn hold_error(who: &str, other: &str, torque: f64) -> ControlError {
    ControlError::Invalid {
        field: "target",
        value: "that configuration".into(),
        allowed: format!(
            "{who} cannot hold it at rest: it needs {other} torque of {torque:.6} N m; choose an \
             equilibrium, a configuration with link {} upright or hanging, or both inputs",
            if other == "an elbow" { 2 } else { 1 }
        ),
    }
}

/// An LQR design: the operating point, the weights and the solution.
#[derive(Debug, Clone, PartialEq)]
pub struct Lqr {
    /// Where, and the linear model.
    pub point: OperatingPoint,
    /// State weight `Q` (4×4).
    pub q: DMatrix<f64>,
    /// Input weight `R` (m×m).
    pub r: DMatrix<f64>,
    /// `None` for the continuous design; the sample period (s) of a
    /// discrete one (the ZOH model, [`discretize`]).
    pub period: Option<f64>,
    /// `S`, `K`, the closed-loop eigenvalues and the residual.
    pub solution: Solution,
}

impl Lqr {
    /// The gain `K` (m × 4).
    pub fn gain(&self) -> &DMatrix<f64> {
        &self.solution.k
    }
}

/// Design an LQR for `p` about `target` with `input`, state weight `q`
/// (4×4) and input weight `r` (one row and column per input); continuous
/// unless a sample `period` (s) is given.
///
/// ```
/// use dpend_analysis::linearize::{Input, UP_UP};
/// use dpend_control::lqr::{design, Target};
/// use dpend_models::Pendulum;
/// use nalgebra::DMatrix;
/// let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
/// let q = DMatrix::from_diagonal(&nalgebra::dvector![10.0, 10.0, 1.0, 1.0]);
/// let lqr = design(&p, Target::Equilibrium(UP_UP), Input::Elbow, &q, &DMatrix::identity(1, 1), None)?;
/// assert!(lqr.solution.eigenvalues.iter().all(|(re, _)| *re < 0.0));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`ControlError`]: an operating point the inputs cannot hold, bad
/// weights, an unstabilisable pair, a bad period.
pub fn design(
    p: &Pendulum,
    target: Target,
    input: Input,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    period: Option<f64>,
) -> Result<Lqr, ControlError> {
    let point = operating_point(p, target, input)?;
    let solution = match period {
        None => care(&point.a, &point.b, q, r)?,
        Some(dt) => {
            let (ad, bd) = discretize(&point.a, &point.b, dt)?;
            dare(&ad, &bd, q, r)?
        }
    };
    Ok(Lqr {
        point,
        q: q.clone(),
        r: r.clone(),
        period,
        solution,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A splitmix64 stream of uniform numbers in [0, 1).
    fn uniform(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn wrap_is_exact_and_in_range() {
        let mut st = 7;
        for i in 0..200_000 {
            // Magnitudes from 1e-20 to 2^40, both signs.
            let mag = 10f64.powf(-20.0 + 32.0 * uniform(&mut st)).min(WRAP_EXACT);
            let a = if i % 2 == 0 { mag } else { -mag };
            let w = wrap(a);
            assert!(w > -PI && w <= PI, "wrap({a}) = {w}");
            // a − w is an integer multiple n of 2π, exactly: n 2π + w rounds
            // back to a, and n is within 1e-3 of an integer.
            let n = ((a - w) / TAU).round();
            assert!(((a - w) / TAU - n).abs() < 1e-3, "wrap({a}) = {w}");
            assert_eq!(n.mul_add(TAU, w), a, "wrap({a}) = {w}: not exact");
            // Against the remainder: the same angle to the rounding of a + π.
            let r = (a + PI).rem_euclid(TAU) - PI;
            let d = (w - r)
                .abs()
                .min((w - r - TAU).abs())
                .min((w - r + TAU).abs());
            assert!(
                d <= 2.0 * (a.abs() + PI) * f64::EPSILON,
                "wrap({a}) = {w}, remainder {r}"
            );
        }
        // Inside (−π, π]: the angle itself; the ends.
        for a in [1e-300, -1e-20, 3.0, -3.0, PI] {
            assert_eq!(wrap(a).to_bits(), a.to_bits());
        }
        assert_eq!(wrap(0.0), 0.0);
        assert_eq!(wrap(-0.0), 0.0);
        assert_eq!(wrap(-PI), PI);
        assert_eq!(wrap(TAU), 0.0);
        assert_eq!(wrap(3.0 * PI), PI);
        assert_eq!(wrap(-3.0 * PI), PI);
        assert!(wrap(f64::NAN).is_nan() && wrap(f64::INFINITY).is_nan());
        let big = wrap(1e300);
        assert!(big > -PI && big <= PI);
    }
}
