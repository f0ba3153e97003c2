//! Controllers: state and time in, joint torques out.
//!
//! A [`Controller`] sees the measured joint state `x = (q1, q2, q̇1, q̇2)`
//! (joint coordinates, [`crate::lqr`]) at its sample instants and returns
//! the commanded torques `[τ1, τ2]` (N m; an unactuated joint's entry is
//! ignored by the loop). Users implement the trait for their own laws.

use crate::lqr::{wrap, Lqr, OperatingPoint};
use dpend_analysis::linearize::{field_with_forces, input_matrix, Basis, Input};
use dpend_models::{Pendulum, Table};
use std::f64::consts::PI;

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
    /// Holding torques and gain rows, one per input (`m` of them).
    u0: [f64; 2],
    k: [[f64; 4]; 2],
    m: usize,
    input: Input,
    s: [[f64; 4]; 4],
}

impl LqrController {
    /// The controller of a design.
    pub fn new(lqr: &Lqr) -> Self {
        let m = lqr.solution.k.nrows().min(2);
        let mut k = [[0.0; 4]; 2];
        let mut u0 = [0.0; 2];
        for i in 0..m {
            k[i] = [0, 1, 2, 3].map(|j| lqr.solution.k[(i, j)]);
            u0[i] = lqr.point.u.get(i).copied().unwrap_or(0.0);
        }
        let s = [0, 1, 2, 3].map(|i| [0, 1, 2, 3].map(|j| lqr.solution.s[(i, j)]));
        Self {
            x0: lqr.point.x,
            u0,
            k,
            m,
            input: lqr.point.input,
            s,
        }
    }

    /// The target state `x*`.
    #[inline]
    pub fn target(&self) -> [f64; 4] {
        self.x0
    }

    /// The Riccati solution `S` (the cost to go is `eᵀ S e`).
    #[inline]
    pub fn cost_matrix(&self) -> &[[f64; 4]; 4] {
        &self.s
    }

    /// The holding torques `u*`, the gain rows of `K` and their number `m`.
    #[inline]
    pub fn gains(&self) -> ([f64; 2], [[f64; 4]; 2], usize) {
        (self.u0, self.k, self.m)
    }

    /// The input set the gains drive.
    #[inline]
    pub fn input(&self) -> Input {
        self.input
    }

    /// The state error `x − x*`, angles wrapped.
    #[inline]
    pub fn error(&self, x: &[f64; 4]) -> [f64; 4] {
        [
            wrap(x[0] - self.x0[0]),
            wrap(x[1] - self.x0[1]),
            x[2] - self.x0[2],
            x[3] - self.x0[3],
        ]
    }

    /// The cost to go `eᵀ S e` of the state error (the LQR's region test).
    #[inline]
    pub fn cost_to_go(&self, x: &[f64; 4]) -> f64 {
        self.cost_of_error(&self.error(x))
    }

    /// `eᵀ S e` of a state error.
    #[inline]
    pub fn cost_of_error(&self, e: &[f64; 4]) -> f64 {
        let mut c = 0.0;
        for i in 0..4 {
            for j in 0..4 {
                c += e[i] * self.s[i][j] * e[j];
            }
        }
        c
    }

    /// The joint torques `[τ1, τ2]` for the state error `e`.
    #[inline]
    pub fn torque_of_error(&self, e: &[f64; 4]) -> [f64; 2] {
        let mut u = [0.0; 2];
        for i in 0..self.m {
            let row = &self.k[i];
            u[i] = self.u0[i] - (row[0] * e[0] + row[1] * e[1] + row[2] * e[2] + row[3] * e[3]);
        }
        OperatingPoint::torques(self.input, &u[..self.m])
    }
}

impl Controller for LqrController {
    fn torque(&mut self, _t: f64, x: &[f64; 4]) -> [f64; 2] {
        self.torque_of_error(&self.error(x))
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

/// Which joint an energy swing-up drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Underactuated {
    /// Elbow only (an acrobot).
    Acrobot,
    /// Shoulder only (a pendubot).
    Pendubot,
}

/// Gains of the energy swing-up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingUpGains {
    /// Weight of the energy error, `kE` (> 0).
    pub ke: f64,
    /// Weight of the actuated joint's velocity in the Lyapunov function, `kD` (> 0).
    pub kd: f64,
    /// Weight of the actuated joint's angle, `kP` (>= 0).
    pub kp: f64,
    /// Damping of the actuated joint's velocity, `kV` (>= 0).
    pub kv: f64,
    /// The torque of the pulse that starts the motion from rest, N m.
    pub kick: f64,
    /// How long the pulse lasts, s.
    pub kick_time: f64,
    /// The LQR takes over below this cost to go `eᵀSe` (> 0).
    pub switch_cost: f64,
}

impl SwingUpGains {
    /// Gains that swing up the acrobot of the public platform (design C.0,
    /// elbow limit 6 N m, 500 Hz, LQR Q = diag(10, 10, 1, 1), R = 1):
    /// `tests/swingup.rs`. 17 of the 18 gain sets kD ∈ {0.3, 0.5, 1}, kP ∈ {2, 3,
    /// 5}, kV ∈ {0.5, 1} swing it up and hold it with this switch
    /// (`cargo run -p dpend-control --example swingup_tune -- acrobot 3e5`).
    pub const PLATFORM_ACROBOT: SwingUpGains = SwingUpGains {
        ke: 1.0,
        kd: 1.0,
        kp: 3.0,
        kv: 0.5,
        kick: 1.0,
        kick_time: 0.1,
        switch_cost: 3e5,
    };
    /// Gains that swing up the pendubot of the same platform (shoulder
    /// limit 6 N m); this set succeeds with switches from 5·10³ to 2·10⁴,
    /// where about half of the grid does (`-- pendubot 1e4`).
    pub const PLATFORM_PENDUBOT: SwingUpGains = SwingUpGains {
        ke: 1.0,
        kd: 0.5,
        kp: 2.0,
        kv: 0.5,
        kick: 1.0,
        kick_time: 0.1,
        switch_cost: 1e4,
    };
}

/// Energy-based swing-up with a switch to LQR near the top.
///
/// *Law* (Xin & Kaneda 2007 for the acrobot; Fantoni, Lozano & Spong 2000
/// for the pendubot). With the actuated joint `a`, the other `o`, the
/// energy `E` and its value `E_r` at rest upright, the Lyapunov function
/// `V = ½ kE (E − E_r)² + ½ kD q̇_a² + ½ kP q̃_a²` (`q̃_a` the actuated
/// joint's angle from its upright value: `q2` for the acrobot, `q1 − π` for
/// the pendubot) falls as
/// `V̇ = −kV q̇_a²` under
///
/// ```text
///   τ_a = [(−kV q̇_a − kP q̃_a) det M + kD (M_oo H_a − M_ao H_o)] / [kE (E − E_r) det M + kD M_oo]
/// ```
///
/// (`M q̈ + H = τ` in joint coordinates), because the energy changes only by
/// the actuated joint's power, `Ė = q̇_a τ_a`. The motion converges to the
/// upright energy with the actuated joint straight, which brings it near
/// the top, where the LQR takes over once its cost to go `eᵀSe` falls below
/// the gains' `switch_cost` (and hands back only if it exceeds ten times that). The
/// resting bottom is an equilibrium of the law, so a pulse of `kick` N m for
/// `kick_time` s starts the motion. The denominator stays positive when
/// `kD M_oo > kE (E_r − E) det M` over the motion: [`SwingUp::new`] checks
/// that bound at the bottom (the largest energy deficit).
#[derive(Debug, Clone, PartialEq)]
pub struct SwingUp {
    model: Pendulum,
    kind: Underactuated,
    gains: SwingUpGains,
    lqr: LqrController,
    switch_cost: f64,
    top_energy: f64,
    in_lqr: bool,
}

/// The joint-space mass matrix `[[m11, m12], [m12, m22]]` and
/// `H = −M q̈(τ = 0)` of `p` at the joint state `x`.
pub fn joint_dynamics(p: &Pendulum, x: &[f64; 4]) -> ([[f64; 2]; 2], [f64; 2]) {
    let m = p.mass_matrix(-x[1]);
    let (j1, m12, j2) = (m[0][0], m[0][1], m[1][1]);
    let a = [[j1 + j2 + 2.0 * m12, j2 + m12], [j2 + m12, j2]];
    let a0 = field_with_forces(p, Basis::JOINT, x, [0.0; 2]);
    let h = [
        -(a[0][0] * a0[2] + a[0][1] * a0[3]),
        -(a[1][0] * a0[2] + a[1][1] * a0[3]),
    ];
    (a, h)
}

/// The total energy at the joint state `x`, J.
pub fn joint_energy(p: &Pendulum, x: &[f64; 4]) -> f64 {
    p.energy(&crate::closed_loop::canonical(p, x)).total
}

impl SwingUp {
    /// The swing-up of `kind` on `model`, handing over to `lqr` (a design
    /// about up-up with the same single input) below the gains' switch cost.
    ///
    /// # Errors
    /// [`crate::ControlError::Invalid`] for gains out of range or a `kD` too
    /// small for the denominator to stay positive.
    pub fn new(
        model: Pendulum,
        kind: Underactuated,
        gains: SwingUpGains,
        lqr: &Lqr,
    ) -> Result<Self, crate::ControlError> {
        let switch_cost = gains.switch_cost;
        let bad = |field: &'static str, v: f64, allowed: String| {
            Err(crate::ControlError::Invalid {
                field,
                value: v.to_string(),
                allowed,
            })
        };
        for (f, v, pos) in [
            ("ke", gains.ke, true),
            ("kd", gains.kd, true),
            ("kp", gains.kp, false),
            ("kv", gains.kv, false),
            ("kick_time", gains.kick_time, false),
            ("switch_cost", switch_cost, true),
        ] {
            if !(v.is_finite() && if pos { v > 0.0 } else { v >= 0.0 }) {
                return bad(
                    f,
                    v,
                    format!(
                        "must be a finite number {}",
                        if pos { "> 0" } else { ">= 0" }
                    ),
                );
            }
        }
        if !gains.kick.is_finite() {
            return bad("kick", gains.kick, "must be finite (N m)".into());
        }
        let [_, _, _, g1, g2] = model.coefficients();
        let top_energy = g1 + g2;
        // The denominator at the bottom at rest: kE (E_bottom − E_r) det + kD M_oo.
        let bottom = [0.0; 4];
        let (m, _) = joint_dynamics(&model, &bottom);
        let det = m[0][0] * m[1][1] - m[0][1] * m[0][1];
        let moo = match kind {
            Underactuated::Acrobot => m[0][0],
            Underactuated::Pendubot => m[1][1],
        };
        let need = gains.ke * 2.0 * top_energy * det / moo;
        if gains.kd <= need {
            return bad(
                "kd",
                gains.kd,
                format!(
                    "must exceed kE · 2 E_r · det M / M_oo = {need:.6} for the law's denominator to \
                     stay positive"
                ),
            );
        }
        Ok(Self {
            model,
            kind,
            gains,
            lqr: LqrController::new(lqr),
            switch_cost,
            top_energy,
            in_lqr: false,
        })
    }

    /// The energy law's torque on the actuated joint.
    fn energy_torque(&self, x: &[f64; 4]) -> f64 {
        let g = &self.gains;
        let (m, h) = joint_dynamics(&self.model, x);
        let det = m[0][0] * m[1][1] - m[0][1] * m[0][1];
        let de = joint_energy(&self.model, x) - self.top_energy;
        let (qa, va, moo, mao, ha, ho) = match self.kind {
            Underactuated::Acrobot => (wrap(x[1]), x[3], m[0][0], m[1][0], h[1], h[0]),
            Underactuated::Pendubot => (wrap(x[0] - PI), x[2], m[1][1], m[0][1], h[0], h[1]),
        };
        let num = (-g.kv * va - g.kp * qa) * det + g.kd * (moo * ha - mao * ho);
        let den = g.ke * de * det + g.kd * moo;
        num / den
    }
}

impl Controller for SwingUp {
    fn torque(&mut self, t: f64, x: &[f64; 4]) -> [f64; 2] {
        let cost = self.lqr.cost_to_go(x);
        if self.in_lqr && cost > 10.0 * self.switch_cost {
            self.in_lqr = false;
        } else if !self.in_lqr && cost < self.switch_cost {
            self.in_lqr = true;
        }
        if self.in_lqr {
            return self.lqr.torque(t, x);
        }
        let tau = if t < self.gains.kick_time {
            self.gains.kick
        } else {
            self.energy_torque(x)
        };
        match self.kind {
            Underactuated::Acrobot => [0.0, tau],
            Underactuated::Pendubot => [tau, 0.0],
        }
    }
    fn mode(&self) -> &'static str {
        if self.in_lqr {
            "lqr"
        } else {
            "swing-up"
        }
    }
    fn reset(&mut self) {
        self.in_lqr = false;
    }
}
