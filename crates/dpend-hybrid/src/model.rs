//! The driven pendulum with joint friction in joint coordinates, mode by mode.

use dpend_models::{
    DriveError, Drives, Friction, FrictionLaw, Joint, Pendulum, PivotMotion, TorqueDrive,
};

/// Length of the integration state (see [`HybridPendulum`]).
pub const STATE_LEN: usize = 8;

/// The integration state `[φ1, φ2, v1, v2, D_visc, D_coul, W_drive, W_pivot]`.
pub type State = [f64; STATE_LEN];

/// What one joint is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointMode {
    /// Slipping with positive relative velocity (kinetic friction negative).
    SlipPositive,
    /// Slipping with negative relative velocity.
    SlipNegative,
    /// Stuck: the joint is a constraint.
    Stick,
}

impl JointMode {
    /// `+1`, `−1` or `0`: the sense of the slip.
    pub fn sign(self) -> f64 {
        match self {
            JointMode::SlipPositive => 1.0,
            JointMode::SlipNegative => -1.0,
            JointMode::Stick => 0.0,
        }
    }
    /// True when stuck.
    pub fn is_stuck(self) -> bool {
        self == JointMode::Stick
    }
    /// Slipping in the sense of `x` (positive for `x >= 0`).
    pub fn slip(x: f64) -> Self {
        if x >= 0.0 {
            JointMode::SlipPositive
        } else {
            JointMode::SlipNegative
        }
    }
    /// `slip+`, `slip-` or `stick`.
    pub fn name(self) -> &'static str {
        match self {
            JointMode::SlipPositive => "slip+",
            JointMode::SlipNegative => "slip-",
            JointMode::Stick => "stick",
        }
    }
}

/// The modes of the shoulder and the elbow.
pub type Mode = [JointMode; 2];

/// An external joint torque in closed form, added to the drives' torques:
/// `τ_j(t) = base_j + step_j · e^{−rate (t − t0)}` (N m; `rate` in 1/s).
///
/// With `rate = 0` or `step = 0` it is the constant `base` (`+ step`); with
/// `rate = 1/T` it is the exact solution of a first-order torque response
/// `T τ̇ = base − τ` from `τ(t0) = base + step`, which is how a sampled
/// controller's zero-order-hold command reaches the joints through a motor
/// with time constant `T` (`dpend-control`'s closed loop sets one per hold
/// segment). It is smooth in time, so no segment needs to end inside it;
/// its curvature `|step| rate² e^{−rate (t − t0)}` (at most `|step| rate²`
/// for `t >= t0`) enters the bound that the search for a breakaway between
/// step ends uses. It is not clipped by the drives' torque limits (the
/// closed loop clips its commands itself).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointInput {
    /// Start of the exponential, s.
    pub t0: f64,
    /// The torque it tends to, N m (shoulder, elbow).
    pub base: [f64; 2],
    /// Its excess over `base` at `t0`, N m.
    pub step: [f64; 2],
    /// Decay rate, 1/s (>= 0; 0 for a constant torque `base + step`).
    pub rate: f64,
}

impl JointInput {
    /// A constant torque.
    pub fn constant(torque: [f64; 2]) -> Self {
        Self {
            base: torque,
            ..Self::default()
        }
    }

    /// The torque at `t`, N m.
    #[inline]
    pub fn torque(&self, t: f64) -> [f64; 2] {
        if self.rate == 0.0 {
            return [self.base[0] + self.step[0], self.base[1] + self.step[1]];
        }
        let e = (-(t - self.t0) * self.rate).exp();
        [
            self.base[0] + self.step[0] * e,
            self.base[1] + self.step[1] * e,
        ]
    }

    /// A bound on `|τ̈_j|` for `t >= t0`, N m/s².
    fn curvature_bound(&self) -> [f64; 2] {
        let r2 = self.rate * self.rate;
        [self.step[0].abs() * r2, self.step[1].abs() * r2]
    }
}

/// Everything the equations give at one instant in one mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eval {
    /// Relative accelerations `(v̇1, v̇2)`, rad/s².
    pub vdot: [f64; 2],
    /// Drive torques, N m.
    pub drive: [f64; 2],
    /// Viscous plus kinetic friction torques of slipping joints, N m.
    pub friction: [f64; 2],
    /// Constraint (holding) torques of stuck joints, N m (0 when slipping).
    pub constraint: [f64; 2],
    /// Powers `[viscous dissipation, Coulomb dissipation, drive power, pivot power]`, W.
    pub power: [f64; 4],
}

/// The double pendulum with joint friction and drives, in joint coordinates.
///
/// *State.* `x = [φ1, φ2, v1, v2, D_visc, D_coul, W_drive, W_pivot]`: the
/// joint angles `φ1 = θ1`, `φ2 = θ2 − θ1` and their rates (the joints'
/// relative velocities), then four ledger integrals — the energy dissipated
/// by viscous damping and by Coulomb friction, and the work done by the
/// joint drives and by the pivot motion. Joint coordinates make a stuck joint
/// exactly `v̇_j = 0`: its angle and velocity stay bit-for-bit constant.
///
/// *Equations.* With the mass matrix `M(θ)` and the generalised forces `F`
/// of gravity, the velocity terms and the pivot's inertial force (in
/// absolute angles, `DESIGN.md` §1), the joint-space form is
///
/// ```text
///   A v̇ = f + λ,   A = Bᵀ⁻¹ M B⁻¹ = [[J1 + J2 + 2(K cos φ2 + C), J2 + K cos φ2 + C],
///                                     [J2 + K cos φ2 + C,         J2              ]],
///   f = (F1 + F2 + τ1, F2 + τ2),   B⁻¹ = [[1, 0], [1, 1]]  (ω = B⁻¹ v)
/// ```
///
/// (`C` the rotors' constant coupling, [`dpend_models::Rotors`]), where `τ_j` are the known joint torques (drive plus, when slipping,
/// friction `−b v − τk sign`) and `λ_j` the constraint torques of stuck
/// joints (zero for slipping ones). A stuck joint `k` adds `v̇_k = 0`, so
/// `λ_k = Σ_j A_kj v̇_j − f_k`.
///
/// *Pivot.* The angles live in the pivot's frame, where the pivot's
/// acceleration `a_p` is an inertial force `−m a_p` per mass; the mechanical
/// energy is that frame's kinetic energy plus the potential in true gravity,
/// and the pivot's work is the work of that inertial force.
#[derive(Debug, Clone, PartialEq)]
pub struct HybridPendulum {
    pendulum: Pendulum,
    j1: f64,
    j2: f64,
    k: f64,
    c0: f64,
    s1: f64,
    s2: f64,
    g: f64,
    friction: Friction,
    drives: Drives,
    input: JointInput,
}

impl HybridPendulum {
    /// The pendulum `p` (its own generalised forces are not used) with
    /// `friction` and `drives`.
    ///
    /// # Errors
    /// [`DriveError`] for a drive built with bad values or a torque limit
    /// that is not > 0.
    pub fn new<F>(p: &Pendulum<F>, friction: Friction, drives: Drives) -> Result<Self, DriveError> {
        for d in &drives.torque {
            d.validate()?;
        }
        drives.check_limits()?;
        let [a, b] = *p.links();
        let pendulum = p.bare();
        let [j1, j2, k, _, _] = p.coefficients();
        Ok(Self {
            pendulum,
            j1,
            j2,
            k,
            c0: p.coupling(),
            s1: a.m * a.c + b.m * a.l,
            s2: b.m * b.c,
            g: p.g(),
            friction,
            drives,
            input: JointInput::default(),
        })
    }

    /// The external joint torque added to the drives' (none by default).
    pub fn input(&self) -> &JointInput {
        &self.input
    }

    /// Set the external joint torque added to the drives' torques (see
    /// [`JointInput`]); it counts as drive torque in [`Eval::drive`], the
    /// drives' power and the ledger's work.
    ///
    /// # Errors
    /// [`DriveError::InvalidParameter`] naming `input.t0`, `input.base`,
    /// `input.step` or `input.rate` for a non-finite value (or a negative
    /// rate); the model is left unchanged.
    pub fn set_input(&mut self, input: JointInput) -> Result<(), DriveError> {
        let bad = |field: &'static str, value: f64, allowed: &'static str| {
            Err(DriveError::InvalidParameter {
                field,
                value,
                allowed,
            })
        };
        if !input.t0.is_finite() {
            return bad("input.t0", input.t0, "must be finite");
        }
        for (field, v) in [
            ("input.base", input.base[0]),
            ("input.base", input.base[1]),
            ("input.step", input.step[0]),
            ("input.step", input.step[1]),
        ] {
            if !v.is_finite() {
                return bad(field, v, "must be finite (N m)");
            }
        }
        if !(input.rate.is_finite() && input.rate >= 0.0) {
            return bad(
                "input.rate",
                input.rate,
                "must be a finite number >= 0 (1/s)",
            );
        }
        self.input = input;
        Ok(())
    }

    /// The pendulum (without forces).
    pub fn pendulum(&self) -> &Pendulum {
        &self.pendulum
    }
    /// The friction.
    pub fn friction(&self) -> &Friction {
        &self.friction
    }
    /// The drives.
    pub fn drives(&self) -> &Drives {
        &self.drives
    }

    /// The state at absolute angles `θ` and angular velocities `ω`, with an
    /// empty ledger.
    pub fn state(theta: [f64; 2], omega: [f64; 2]) -> State {
        [
            theta[0],
            theta[1] - theta[0],
            omega[0],
            omega[1] - omega[0],
            0.0,
            0.0,
            0.0,
            0.0,
        ]
    }

    /// The state from a canonical state `(θ1, θ2, p1, p2)` of the pendulum.
    pub fn state_from_canonical(&self, y: &[f64; 4]) -> State {
        let [w1, w2] = self.pendulum.velocities(y);
        Self::state([y[0], y[1]], [w1, w2])
    }

    /// Absolute angles `(θ1, θ2)`.
    #[inline]
    pub fn angles(x: &State) -> [f64; 2] {
        [x[0], x[0] + x[1]]
    }
    /// Absolute angular velocities `(ω1, ω2)`.
    #[inline]
    pub fn omegas(x: &State) -> [f64; 2] {
        [x[2], x[2] + x[3]]
    }

    /// Kinetic energy in the pivot's frame plus potential energy, J.
    pub fn mechanical_energy(&self, x: &State) -> f64 {
        let [t1, t2] = Self::angles(x);
        let [w1, w2] = Self::omegas(x);
        let c = x[1].cos();
        let kin =
            0.5 * (self.j1 * w1 * w1 + 2.0 * (self.k * c + self.c0) * w1 * w2 + self.j2 * w2 * w2);
        kin - self.g * (self.s1 * t1.cos() + self.s2 * t2.cos())
    }

    /// The joint's friction torque while slipping in `mode` at velocity `v`.
    #[inline]
    fn slip_friction(&self, j: usize, mode: JointMode, v: f64) -> f64 {
        let p = &self.friction.joints[j];
        let coulomb = match self.friction.law {
            FrictionLaw::Exact => -p.kinetic() * mode.sign(),
            FrictionLaw::Smooth { width } => -p.kinetic() * (v / width).tanh(),
            FrictionLaw::Atan { sharpness } => -p.kinetic() * (sharpness * v).atan(),
        };
        coulomb - p.damping() * v
    }

    /// True when joint `j` takes part in stick–slip switching.
    #[inline]
    pub fn switches(&self, j: usize) -> bool {
        self.friction.law == FrictionLaw::Exact && self.friction.joints[j].can_stick()
    }

    /// `(A11, A12, A22, F1, F2, Q_pivot)` at `t`, `x`.
    #[inline]
    fn parts(&self, t: f64, x: &State) -> ([f64; 3], [f64; 2], [f64; 2]) {
        let [t1, t2] = Self::angles(x);
        let [w1, w2] = Self::omegas(x);
        let (s1, c1) = t1.sin_cos();
        let (s2, c2) = t2.sin_cos();
        let (sp, cp) = x[1].sin_cos(); // sin Δ = −sin φ2, cos Δ = cos φ2
        let [ax, ay] = self.drives.pivot.acceleration(t);
        let qp = [
            -self.s1 * (ax * c1 + ay * s1),
            -self.s2 * (ax * c2 + ay * s2),
        ];
        let kc = self.k * cp;
        let ks = self.k * sp;
        let f1 = ks * w2 * w2 - self.g * self.s1 * s1 + qp[0];
        let f2 = -ks * w1 * w1 - self.g * self.s2 * s2 + qp[1];
        (
            [
                self.j1 + self.j2 + 2.0 * (kc + self.c0),
                self.j2 + kc + self.c0,
                self.j2,
            ],
            [f1, f2],
            qp,
        )
    }

    /// Accelerations, torques and powers at `t`, `x` in `mode`.
    pub fn eval(&self, t: f64, x: &State, mode: Mode) -> Eval {
        let ([a11, a12, a22], [f1, f2], qp) = self.parts(t, x);
        let v = [x[2], x[3]];
        let drive = self.drives.torques(t);
        let extra = self.input.torque(t);
        let drive = [drive[0] + extra[0], drive[1] + extra[1]];
        let mut friction = [0.0; 2];
        for j in 0..2 {
            if !mode[j].is_stuck() {
                friction[j] = self.slip_friction(j, mode[j], v[j]);
            }
        }
        let f = [
            f1 + f2 + drive[0] + friction[0],
            f2 + drive[1] + friction[1],
        ];
        let (vdot, constraint) = match (mode[0].is_stuck(), mode[1].is_stuck()) {
            (false, false) => {
                let inv = 1.0 / (a11 * a22 - a12 * a12);
                (
                    [
                        (a22 * f[0] - a12 * f[1]) * inv,
                        (a11 * f[1] - a12 * f[0]) * inv,
                    ],
                    [0.0, 0.0],
                )
            }
            (true, false) => {
                let d2 = f[1] / a22;
                ([0.0, d2], [a12 * d2 - f[0], 0.0])
            }
            (false, true) => {
                let d1 = f[0] / a11;
                ([d1, 0.0], [0.0, a12 * d1 - f[1]])
            }
            (true, true) => ([0.0, 0.0], [-f[0], -f[1]]),
        };
        let [w1, w2] = Self::omegas(x);
        let mut visc = 0.0;
        let mut coul = 0.0;
        for j in 0..2 {
            if !mode[j].is_stuck() {
                let b = self.friction.joints[j].damping();
                visc += b * v[j] * v[j];
                // The rest of the friction torque is the Coulomb part.
                coul -= (friction[j] + b * v[j]) * v[j];
            }
        }
        Eval {
            vdot,
            drive,
            friction,
            constraint,
            power: [
                visc,
                coul,
                drive[0] * v[0] + drive[1] * v[1],
                qp[0] * w1 + qp[1] * w2,
            ],
        }
    }

    /// The vector field of `mode`.
    #[inline]
    pub fn rhs(&self, t: f64, x: &State, mode: Mode) -> State {
        let e = self.eval(t, x, mode);
        [
            x[2], x[3], e.vdot[0], e.vdot[1], e.power[0], e.power[1], e.power[2], e.power[3],
        ]
    }

    /// The switching function of joint `j` in `mode`, if it has one: for a
    /// slipping joint `sign · v_j` (it stops when this falls through zero),
    /// for a stuck one `breakaway − |λ_j|` (it breaks away when this falls
    /// through zero).
    pub fn switching_function(&self, t: f64, x: &State, mode: Mode, j: usize) -> Option<f64> {
        if !self.switches(j) {
            return None;
        }
        Some(match mode[j] {
            JointMode::Stick => {
                self.friction.joints[j].breakaway() - self.eval(t, x, mode).constraint[j].abs()
            }
            m => m.sign() * x[2 + j],
        })
    }

    /// With both joints stuck, bounds on `|λ̈_j(t)|`, the second time
    /// derivatives of the holding torques (N m/s²), within one integration
    /// segment (between drive breakpoints); `None` in any other mode.
    ///
    /// Both stuck, the state is constant, and the holding torques
    /// `λ1 = −(F1 + F2 + τ1(t))`, `λ2 = −(F2 + τ2(t))` depend on time only
    /// through the drive torques and the pivot's inertial force
    /// `−S_j (a_x cos θ_j + a_y sin θ_j)`, whose second derivative is at most
    /// `|S_j| A Ω⁴` (the pivot's snap). A sine torque contributes
    /// `|amplitude| (2π frequency)²`; constant, step and table torques are
    /// linear between breakpoints and contribute nothing. The integrator
    /// sees none of this (nothing moves), so its steps can be long; these
    /// bounds let the switching logic check a step's interior instead
    /// (a holding torque can rise above the breakaway limit and fall back
    /// within one step of a fast drive).
    pub(crate) fn stuck_curvature_bound(&self, mode: Mode) -> Option<[f64; 2]> {
        if !(mode[0].is_stuck() && mode[1].is_stuck()) {
            return None;
        }
        let snap = match self.drives.pivot {
            PivotMotion::Fixed => 0.0,
            PivotMotion::Vertical {
                amplitude,
                frequency,
            }
            | PivotMotion::Horizontal {
                amplitude,
                frequency,
            } => amplitude.abs() * (std::f64::consts::TAU * frequency).powi(4),
        };
        let torque = |d: &TorqueDrive| match d {
            TorqueDrive::Sine {
                amplitude,
                frequency,
                ..
            } => amplitude.abs() * (std::f64::consts::TAU * frequency).powi(2),
            TorqueDrive::None
            | TorqueDrive::Constant(_)
            | TorqueDrive::Step { .. }
            | TorqueDrive::Table(_) => 0.0,
        };
        let (s1, s2) = (self.s1.abs(), self.s2.abs());
        let input = self.input.curvature_bound();
        Some([
            torque(&self.drives.torque[0]) + input[0] + snap * (s1 + s2),
            torque(&self.drives.torque[1]) + input[1] + snap * s2,
        ])
    }

    /// The joint `j` as [`Joint`].
    pub fn joint(j: usize) -> Joint {
        Joint::BOTH[j]
    }
}
