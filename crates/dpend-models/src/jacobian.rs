//! The analytic Jacobian of the pendulum's vector field, forces included.
//!
//! [`Pendulum`] implements [`dpend_ode::Jacobian`] whenever its force model
//! implements [`ForcesJacobian`], which says how the generalised forces
//! change with the state. This is what the variational equations of the
//! Lyapunov spectrum (`dpend-analysis`) and linearisations integrate.

use crate::{
    forces::{GeneralizedForces, NoForces},
    pendulum::Pendulum,
};
use dpend_ode::Jacobian;

/// The partial derivatives of generalised forces `Q(t, y, ω)` (see
/// [`GeneralizedForces::forces`]), taken with the other arguments fixed.
///
/// The pendulum chains them with `∂ω/∂y`:
/// `dQ_i/dy_j = dq_dy[i][j] + Σ_k dq_domega[i][k] ∂ω_k/∂y_j`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ForceDerivatives {
    /// `∂Q_i/∂y_j` at fixed `ω`, `y = (θ1, θ2, p1, p2)`.
    pub dq_dy: [[f64; 4]; 2],
    /// `∂Q_i/∂ω_k` at fixed `y`.
    pub dq_domega: [[f64; 2]; 2],
}

/// Generalised forces that know their derivatives.
///
/// ```
/// use dpend_models::{ForcesJacobian, NoForces};
/// let d = NoForces.force_derivatives(0.0, &[0.0; 4], [0.0; 2]);
/// assert_eq!(d.dq_domega, [[0.0; 2]; 2]);
/// ```
pub trait ForcesJacobian: GeneralizedForces {
    /// The partial derivatives at time `t`, canonical state `y` and angular
    /// velocities `omega`.
    fn force_derivatives(&self, t: f64, y: &[f64; 4], omega: [f64; 2]) -> ForceDerivatives;
}

impl ForcesJacobian for NoForces {
    #[inline(always)]
    fn force_derivatives(&self, _t: f64, _y: &[f64; 4], _omega: [f64; 2]) -> ForceDerivatives {
        ForceDerivatives::default()
    }
}

/// The Jacobian `∂f/∂y` of Hamilton's equations (see [`Pendulum`]).
///
/// *Description.* With `s = sin Δ`, `c = cos Δ`, `det = J1 J2 − K² c²` and
/// `det' = d det/dΔ = 2 K² s c`:
///
/// ```text
///   ∂ω1/∂Δ = (K s p2 − ω1 det') / det,   ∂ω2/∂Δ = (K s p1 − ω2 det') / det
///   ∂ω/∂θ1 = ∂ω/∂Δ,  ∂ω/∂θ2 = −∂ω/∂Δ,   ∂ω/∂p = M⁻¹ = [[J2, −K c], [−K c, J1]] / det
///   t3 = K ω1 ω2 s,   ∂t3/∂y_j = K s (ω2 ∂ω1/∂y_j + ω1 ∂ω2/∂y_j) + K ω1 ω2 c ∂Δ/∂y_j
///   row 1, 2: ∂ω1/∂y, ∂ω2/∂y
///   row 3:    −∂t3/∂y − G1 cos θ1 e_θ1 + dQ1/dy
///   row 4:    +∂t3/∂y − G2 cos θ2 e_θ2 + dQ2/dy
/// ```
///
/// with `dQ/dy` from [`ForcesJacobian`] chained through `∂ω/∂y`. Without
/// forces the trace is zero (Liouville); with [`ViscousDamping`](crate::ViscousDamping) it is
/// `−tr(B M⁻¹) ≤ 0`.
///
/// ```
/// use dpend_models::Pendulum;
/// use dpend_ode::Jacobian;
/// let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
/// let j = p.jacobian(0.0, &[0.0; 4]);
/// // At the bottom: ∂ṗ1/∂θ1 = −G1 = −2 g, ∂θ̇1/∂p1 = J2 / (J1 J2 − K²) = 1.
/// assert!((j[2][0] + 2.0 * 9.81).abs() < 1e-12 && (j[0][2] - 1.0).abs() < 1e-12);
/// assert!(p.divergence(0.0, &[1.0, 2.0, 0.3, -0.4]).abs() < 1e-12);
/// # Ok::<(), dpend_models::ModelError>(())
/// ```
impl<F: ForcesJacobian> Jacobian<4> for Pendulum<F> {
    fn jacobian(&self, t: f64, y: &[f64; 4]) -> [[f64; 4]; 4] {
        let [j1, j2, k, g1, g2] = self.coefficients();
        let (det0, c0) = (self.det0(), self.coupling());
        let (s1, c1) = y[0].sin_cos();
        let (s2, c2) = y[1].sin_cos();
        let s = s1 * c2 - c1 * s2;
        let c = c1 * c2 + s1 * s2;
        let (p1, p2) = (y[2], y[3]);
        // M12 = K cos Δ + C; det = J1 J2 − M12².
        let m12 = k * c + c0;
        let inv = 1.0 / (det0 + k * k * s * s - c0 * (m12 + k * c));
        let w1 = (j2 * p1 - m12 * p2) * inv;
        let w2 = (j1 * p2 - m12 * p1) * inv;
        // ∂det/∂Δ = 2 M12 K sin Δ; ∂M12/∂Δ = −K sin Δ.
        let ddet = 2.0 * m12 * k * s;
        let dw1 = (k * s * p2 - w1 * ddet) * inv;
        let dw2 = (k * s * p1 - w2 * ddet) * inv;
        // ∂ω/∂y, rows ω1, ω2.
        let w = [
            [dw1, -dw1, j2 * inv, -m12 * inv],
            [dw2, -dw2, -m12 * inv, j1 * inv],
        ];
        let dd = [1.0, -1.0, 0.0, 0.0];
        let fd = self.forces().force_derivatives(t, y, [w1, w2]);
        let mut out = [w[0], w[1], [0.0; 4], [0.0; 4]];
        for jj in 0..4 {
            let dt3 = k * s * (w2 * w[0][jj] + w1 * w[1][jj]) + k * w1 * w2 * c * dd[jj];
            let dq = |i: usize| {
                fd.dq_dy[i][jj] + fd.dq_domega[i][0] * w[0][jj] + fd.dq_domega[i][1] * w[1][jj]
            };
            out[2][jj] = -dt3 + dq(0);
            out[3][jj] = dt3 + dq(1);
        }
        out[2][0] -= g1 * c1;
        out[3][1] -= g2 * c2;
        out
    }
}
