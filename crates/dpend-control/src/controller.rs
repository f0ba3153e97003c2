//! Controllers: state and time in, joint torques out.
//!
//! A [`Controller`] sees the measured joint state `x = (q1, q2, q̇1, q̇2)`
//! (joint coordinates, [`crate::lqr`]) at its sample instants and returns
//! the commanded torques `[τ1, τ2]` (N m; an unactuated joint's entry is
//! ignored by the loop). Users implement the trait for their own laws.

use crate::lqr::{wrap, Lqr, OperatingPoint};
use dpend_analysis::linearize::{field_with_forces, input_matrix, Basis, Input};
use dpend_models::{Pendulum, Table};

/// A feedback law.
pub trait Controller {
    /// The commanded joint torques at time `t` for the measured state `x`.
    fn torque(&mut self, t: f64, x: &[f64; 4]) -> [f64; 2];
    /// What the controller is doing now (for the trace: `lqr`, `swing-up`,
    /// ...).
    fn mode(&self) -> &'static str {
        ""
    }
    /// Back to the initial internal state (before a new run).
    fn reset(&mut self) {}
}

/// LQR about an operating point: `u = u* − K (x − x*)`, the angle errors
/// wrapped into (−π, π].
#[derive(Debug, Clone, PartialEq)]
pub struct LqrController {
    x0: [f64; 4],
    u0: Vec<f64>,
    k: Vec<[f64; 4]>,
    input: Input,
    s: [[f64; 4]; 4],
}

impl LqrController {
    /// The controller of a design.
    pub fn new(lqr: &Lqr) -> Self {
        let k = (0..lqr.solution.k.nrows())
            .map(|i| [0, 1, 2, 3].map(|j| lqr.solution.k[(i, j)]))
            .collect();
        let s = [0, 1, 2, 3].map(|i| [0, 1, 2, 3].map(|j| lqr.solution.s[(i, j)]));
        Self {
            x0: lqr.point.x,
            u0: lqr.point.u.clone(),
            k,
            input: lqr.point.input,
            s,
        }
    }

    /// The state error `x − x*`, angles wrapped.
    pub fn error(&self, x: &[f64; 4]) -> [f64; 4] {
        [
            wrap(x[0] - self.x0[0]),
            wrap(x[1] - self.x0[1]),
            x[2] - self.x0[2],
            x[3] - self.x0[3],
        ]
    }

    /// The cost to go `eᵀ S e` of the state error (the LQR's region test).
    pub fn cost_to_go(&self, x: &[f64; 4]) -> f64 {
        let e = self.error(x);
        let mut c = 0.0;
        for i in 0..4 {
            for j in 0..4 {
                c += e[i] * self.s[i][j] * e[j];
            }
        }
        c
    }
}

impl Controller for LqrController {
    fn torque(&mut self, _t: f64, x: &[f64; 4]) -> [f64; 2] {
        let e = self.error(x);
        let u: Vec<f64> = self
            .k
            .iter()
            .zip(&self.u0)
            .map(|(row, u0)| u0 - (0..4).map(|j| row[j] * e[j]).sum::<f64>())
            .collect();
        OperatingPoint::torques(self.input, &u)
    }
    fn mode(&self) -> &'static str {
        "lqr"
    }
}

/// PD control of the joint angles toward `target`, with gravity
/// compensation through the model when `model` is given (computed torque
/// for full actuation: `τ = M(q)(−Kp e − Kd ė) + h(q, q̇) + g(q)`, through the
/// model's own accelerations, so no second copy of its equations).
#[derive(Debug, Clone, PartialEq)]
pub struct Pd {
    /// Target `(q1, q2, q̇1, q̇2)`.
    pub target: [f64; 4],
    /// Proportional gains per joint, N m/rad (or 1/s² with a model).
    pub kp: [f64; 2],
    /// Derivative gains per joint, N m s/rad (or 1/s with a model).
    pub kd: [f64; 2],
    /// The model for computed torque (`None`: plain PD torques).
    pub model: Option<Pendulum>,
}

impl Controller for Pd {
    fn torque(&mut self, _t: f64, x: &[f64; 4]) -> [f64; 2] {
        let e = [
            wrap(x[0] - self.target[0]),
            wrap(x[1] - self.target[1]),
            x[2] - self.target[2],
            x[3] - self.target[3],
        ];
        let v = [0, 1].map(|i| -self.kp[i] * e[i] - self.kd[i] * e[2 + i]);
        match &self.model {
            None => v,
            Some(p) => {
                // q̈ = a0(x) + Bj(x) τ: τ = Bj⁻¹ (v − a0).
                let a0 = field_with_forces(p, Basis::JOINT, x, [0.0; 2]);
                let b = input_matrix(p, Basis::JOINT, x, Input::Both);
                let (b11, b12, b21, b22) = (b[2][0], b[2][1], b[3][0], b[3][1]);
                let det = b11 * b22 - b12 * b21;
                let r = [v[0] - a0[2], v[1] - a0[3]];
                [
                    (b22 * r[0] - b12 * r[1]) / det,
                    (b11 * r[1] - b21 * r[0]) / det,
                ]
            }
        }
    }
    fn mode(&self) -> &'static str {
        if self.model.is_some() {
            "computed-torque"
        } else {
            "pd"
        }
    }
}

/// Open-loop torques from tables (piecewise linear in time; `None` is 0).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TorqueTable {
    /// Shoulder then elbow.
    pub tables: [Option<Table>; 2],
}

impl Controller for TorqueTable {
    fn torque(&mut self, t: f64, _x: &[f64; 4]) -> [f64; 2] {
        [0, 1].map(|i| self.tables[i].as_ref().map_or(0.0, |tab| tab.value(t)))
    }
    fn mode(&self) -> &'static str {
        "table"
    }
}
