//! Linearization about the four equilibria, the inputs for control, and the
//! error of the linear model (the seed paper's §6.2–6.3, for any pendulum).
//!
//! *Description.* In velocity coordinates `x = (θ1, θ2, ω1, ω2)` the
//! pendulum of `dpend_models::Pendulum` obeys `M(Δ) α = r`, `Δ = θ1 − θ2`,
//!
//! ```text
//!   M = [[J1, K cos Δ], [K cos Δ, J2]]
//!   r1 = −K sin Δ ω2² − G1 sin θ1 + Q1,    r2 = +K sin Δ ω1² − G2 sin θ2 + Q2
//!   ẋ = (ω1, ω2, α1, α2),   α = M⁻¹ r
//! ```
//!
//! with the joint torques entering as `Q1 = τ1 − τ2`, `Q2 = τ2` (`τ1` at the
//! shoulder, `τ2` at the elbow: `shared/DESIGN.md` §1). Its Jacobian at any
//! state is ([`jacobian`])
//!
//! ```text
//!   ∂α/∂x_j = M⁻¹ (∂r/∂x_j − (∂M/∂x_j) α),   ∂M/∂θ1 = −∂M/∂θ2 = [[0, −K sin Δ], [−K sin Δ, 0]]
//! ```
//!
//! At an equilibrium `(θ1, θ2) ∈ {0, π}²` with zero velocity this is
//! `A = [[0, I], [−W, 0]]` with `W = M⁻¹ G`, `G = diag(G1 cos θ1, G2 cos θ2)`,
//! and `B = [0; M⁻¹ E]` with `E`'s columns `(1, 0)` (shoulder) and
//! `(−1, 1)` (elbow); `C = I`, `D = 0`.
//!
//! *The eigenproblem.* Because `A = [[0, I], [−W, 0]]`, `A (v, λ v) = λ (v, λ v)`
//! exactly when `W v = −λ² v`: the four eigenvalues of `A` are `±√(−μ)` for
//! the two eigenvalues `μ` of `W`, and those solve the 2×2 symmetric-definite
//! pencil `det(G − μ M) = 0` — real, in closed form ([`linalg::pencil_eigenvalues`]).
//! No general 4×4 eigensolver is needed: `μ > 0` is a normal mode of angular
//! frequency `√μ` and shape `v`, `μ < 0` an unstable direction growing at
//! rate `√(−μ)`. For the same reason the exact matrix exponential is
//! `exp(A t) = [[C(t), S(t)], [−W S(t), C(t)]]` with `C = cos(√W t)`,
//! `S = sin(√W t)/√W` as functions of the diagonalisable 2×2 `W`
//! ([`LinearFlow`]).
//!
//! *Coordinates.* [`Basis`] chooses the state vector: absolute angles
//! (θ1, θ2, ω1, ω2) or joint angles (φ1 = θ1, φ2 = θ2 − θ1, φ̇1, φ̇2), as
//! Simscape and robotics texts use, optionally listed elbow first. A linear
//! change `x_v = P x` maps `A ↦ P⁻¹ A P`, `B ↦ P⁻¹ B` and keeps the block
//! form, so the eigenvalues do not depend on the basis; `W` becomes
//! `T⁻¹ W T` with `T = [[1, 0], [1, 1]]`.
//!
//! - [`linearize`] → [`Linearization`]: `A, B, C, D`, `W`, the modes, a
//!   [`Stability`] verdict and the [`Controllability`] of the chosen [`Input`];
//! - [`jacobian`], [`velocity_field`], [`input_matrix`]: the nonlinear field
//!   and its analytic Jacobian at any state, in any basis;
//! - [`linearization_error`]: nonlinear (DOP853) against linear (exact
//!   exponential) motion from small deflections of one joint.
//!
//! *References.* The seed paper's §6.2 (`linmod`) and §6.3 (the linearization
//! error for 2° and 5°); `docs/linearization.md` for the derivation and the
//! paper's A matrix.
//!
//! ```
//! use dpend_analysis::linearize::{linearize, Basis, Input, Stability, DOWN_DOWN};
//! use dpend_models::Pendulum;
//! let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
//! let lin = linearize(&p, DOWN_DOWN, Basis::ABSOLUTE, Input::Both)?;
//! assert_eq!(lin.stability, Stability::Stable);
//! let w = lin.frequencies();
//! assert!((w[0] - (9.81 * (2.0 + 2f64.sqrt())).sqrt()).abs() < 1e-12);
//! assert_eq!(lin.controllability.map(|c| c.rank), Some(4));
//! # Ok::<(), dpend_analysis::AnalysisError>(())
//! ```

pub mod linalg;
mod linerr;

pub use linalg::Mat4;
pub use linerr::{linearization_error, ErrorSeries, Joint, LinErrOptions};

use crate::error::{invalid, AnalysisError};
use dpend_models::{Equilibrium, Pendulum};
use std::f64::consts::PI;

/// Both links hanging down: the stable equilibrium.
pub const DOWN_DOWN: Equilibrium = Equilibrium {
    upper_up: false,
    lower_up: false,
};
/// Link 1 down, link 2 up.
pub const DOWN_UP: Equilibrium = Equilibrium {
    upper_up: false,
    lower_up: true,
};
/// Link 1 up, link 2 down.
pub const UP_DOWN: Equilibrium = Equilibrium {
    upper_up: true,
    lower_up: false,
};
/// Both links up: two unstable directions.
pub const UP_UP: Equilibrium = Equilibrium {
    upper_up: true,
    lower_up: true,
};
/// The four equilibria, in the order down-down, down-up, up-down, up-up.
pub const EQUILIBRIA: [Equilibrium; 4] = [DOWN_DOWN, DOWN_UP, UP_DOWN, UP_UP];

/// The equilibrium called `down-down`, `down-up`, `up-down` or `up-up`.
///
/// ```
/// use dpend_analysis::linearize::{equilibrium, UP_UP};
/// assert_eq!(equilibrium("up-up"), Some(UP_UP));
/// assert_eq!(equilibrium("sideways"), None);
/// ```
pub fn equilibrium(name: &str) -> Option<Equilibrium> {
    EQUILIBRIA.into_iter().find(|e| e.name() == name)
}

/// The angles `(θ1, θ2)` of an equilibrium (0 or π).
pub fn equilibrium_angles(e: Equilibrium) -> [f64; 2] {
    let a = |up: bool| if up { PI } else { 0.0 };
    [a(e.upper_up), a(e.lower_up)]
}

/// The angle coordinates of the state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Coordinates {
    /// Absolute angles from the downward vertical, `(θ1, θ2)`.
    #[default]
    Absolute,
    /// Joint angles `(φ1, φ2) = (θ1, θ2 − θ1)` (Simscape, robotics).
    Joint,
}

/// The layout of the state vector: which angles, in which order.
///
/// *Options* (defaults): `coordinates` ([`Coordinates::Absolute`]),
/// `elbow_first` (false: `(q1, q2, q̇1, q̇2)`; true: `(q2, q1, q̇2, q̇1)`).
///
/// ```
/// use dpend_analysis::linearize::Basis;
/// assert_eq!(Basis::JOINT.names(), ["phi1", "phi2", "phi1_dot", "phi2_dot"]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Basis {
    /// Absolute or joint angles.
    pub coordinates: Coordinates,
    /// List the elbow's coordinate first.
    pub elbow_first: bool,
}

impl Basis {
    /// `(θ1, θ2, ω1, ω2)`.
    pub const ABSOLUTE: Basis = Basis {
        coordinates: Coordinates::Absolute,
        elbow_first: false,
    };
    /// `(φ1, φ2, φ̇1, φ̇2)`, `φ1 = θ1`, `φ2 = θ2 − θ1`.
    pub const JOINT: Basis = Basis {
        coordinates: Coordinates::Joint,
        elbow_first: false,
    };

    /// The names of the four state components.
    pub fn names(&self) -> [&'static str; 4] {
        let n = match self.coordinates {
            Coordinates::Absolute => ["theta1", "theta2", "omega1", "omega2"],
            Coordinates::Joint => ["phi1", "phi2", "phi1_dot", "phi2_dot"],
        };
        if self.elbow_first {
            [n[1], n[0], n[3], n[2]]
        } else {
            n
        }
    }

    /// `P` with `x_velocity = P x` (`x` in this basis).
    pub fn to_velocity(&self) -> Mat4 {
        let mut p = linalg::identity();
        if self.coordinates == Coordinates::Joint {
            // θ2 = φ1 + φ2, ω2 = φ̇1 + φ̇2.
            p[1][0] = 1.0;
            p[3][2] = 1.0;
        }
        if self.elbow_first {
            for r in p.iter_mut() {
                r.swap(0, 1);
                r.swap(2, 3);
            }
        }
        p
    }

    /// `P⁻¹`, with `x = P⁻¹ x_velocity`.
    pub fn from_velocity(&self) -> Mat4 {
        let mut q = linalg::identity();
        if self.coordinates == Coordinates::Joint {
            q[1][0] = -1.0;
            q[3][2] = -1.0;
        }
        if self.elbow_first {
            q.swap(0, 1);
            q.swap(2, 3);
        }
        q
    }
}

/// Which joint torques are inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Input {
    /// None: `B` is 4×0, as the paper's `linmod` returns it.
    #[default]
    None,
    /// `τ1` at the shoulder (pivot): `Q = (τ1, 0)`.
    Shoulder,
    /// `τ2` at the elbow, on link 2 with the reaction on link 1: `Q = (−τ2, τ2)`.
    Elbow,
    /// Both, `u = (τ1, τ2)`.
    Both,
}

impl Input {
    /// The generalised force per unit torque of each input.
    pub fn force_directions(self) -> Vec<[f64; 2]> {
        match self {
            Input::None => vec![],
            Input::Shoulder => vec![[1.0, 0.0]],
            Input::Elbow => vec![[-1.0, 1.0]],
            Input::Both => vec![[1.0, 0.0], [-1.0, 1.0]],
        }
    }
    /// The input names (`tau1`, `tau2`).
    pub fn names(self) -> Vec<&'static str> {
        match self {
            Input::None => vec![],
            Input::Shoulder => vec!["tau1"],
            Input::Elbow => vec!["tau2"],
            Input::Both => vec!["tau1", "tau2"],
        }
    }
}

/// Mass matrix entries `(M11, M12, M22)`, `det M` free of cancellation, and
/// `sin Δ`, `cos Δ` at angles `(θ1, θ2)`.
fn mass(p: &Pendulum, t1: f64, t2: f64) -> ([f64; 3], f64, f64, f64) {
    let [j1, j2, k, ..] = p.coefficients();
    let c0 = p.coupling();
    let (s, c) = (t1 - t2).sin_cos();
    // M12 = K cos Δ + C (C from motor rotors, else 0); det = J1 J2 − M12².
    let m12 = k * c + c0;
    let det = p.det0() + k * k * s * s - c0 * (m12 + k * c);
    ([j1, m12, j2], det, s, c)
}

fn solve_m(m: [f64; 3], det: f64, r: [f64; 2]) -> [f64; 2] {
    [
        (m[2] * r[0] - m[1] * r[1]) / det,
        (m[0] * r[1] - m[1] * r[0]) / det,
    ]
}

/// The vector field in velocity coordinates `(θ1, θ2, ω1, ω2)` with
/// generalised forces `q` (from joint torques: `Q1 = τ1 − τ2`, `Q2 = τ2`).
///
/// ```
/// use dpend_analysis::linearize::velocity_field;
/// use dpend_models::Pendulum;
/// let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
/// assert_eq!(velocity_field(&p, &[0.0; 4], [0.0; 2]), [0.0; 4]);
/// # Ok::<(), dpend_models::ModelError>(())
/// ```
pub fn velocity_field(p: &Pendulum, x: &[f64; 4], q: [f64; 2]) -> [f64; 4] {
    let [_, _, k, g1, g2] = p.coefficients();
    let (m, det, s, _) = mass(p, x[0], x[1]);
    let r = [
        -k * s * x[3] * x[3] - g1 * x[0].sin() + q[0],
        k * s * x[2] * x[2] - g2 * x[1].sin() + q[1],
    ];
    let a = solve_m(m, det, r);
    [x[2], x[3], a[0], a[1]]
}

fn jacobian_velocity(p: &Pendulum, x: &[f64; 4], q: [f64; 2]) -> Mat4 {
    let [_, _, k, g1, g2] = p.coefficients();
    let (m, det, s, c) = mass(p, x[0], x[1]);
    let (w1, w2) = (x[2], x[3]);
    let f = velocity_field(p, x, q);
    let (a1, a2) = (f[2], f[3]);
    // ∂r/∂x_j − (∂M/∂x_j) α, columns θ1, θ2, ω1, ω2; (∂M/∂θ1) α = −K s (α2, α1).
    let cols = [
        [
            -k * c * w2 * w2 - g1 * x[0].cos() + k * s * a2,
            k * c * w1 * w1 + k * s * a1,
        ],
        [
            k * c * w2 * w2 - k * s * a2,
            -k * c * w1 * w1 - g2 * x[1].cos() - k * s * a1,
        ],
        [0.0, 2.0 * k * s * w1],
        [-2.0 * k * s * w2, 0.0],
    ];
    let mut j = [[0.0; 4]; 4];
    j[0][2] = 1.0;
    j[1][3] = 1.0;
    for (jj, col) in cols.iter().enumerate() {
        let d = solve_m(m, det, *col);
        j[2][jj] = d[0];
        j[3][jj] = d[1];
    }
    j
}

/// The analytic Jacobian of the nonlinear vector field (no inputs) at state
/// `x`, both in `basis`: `P⁻¹ J_v(P x) P`, `J_v` as in the module's
/// description.
///
/// ```
/// use dpend_analysis::linearize::{jacobian, Basis};
/// use dpend_models::Pendulum;
/// let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
/// let j = jacobian(&p, Basis::ABSOLUTE, &[0.0; 4]);
/// // At the bottom −W = −M⁻¹ G = −g [[2, −1], [−2, 2]].
/// assert!((j[2][0] + 2.0 * 9.81).abs() < 1e-12 && (j[3][0] - 2.0 * 9.81).abs() < 1e-12);
/// # Ok::<(), dpend_models::ModelError>(())
/// ```
pub fn jacobian(p: &Pendulum, basis: Basis, x: &[f64; 4]) -> Mat4 {
    let to = basis.to_velocity();
    let xv = linalg::mul_vec(&to, x);
    let jv = jacobian_velocity(p, &xv, [0.0; 2]);
    linalg::mul(&basis.from_velocity(), &linalg::mul(&jv, &to))
}

/// The analytic Jacobian of the vector field with the constant generalised
/// forces `q` (from joint torques: `Q1 = τ1 − τ2`, `Q2 = τ2`) at state `x`,
/// both in `basis`: the `A` of a linearization about an operating point held
/// by constant torques.
pub fn jacobian_with_forces(p: &Pendulum, basis: Basis, x: &[f64; 4], q: [f64; 2]) -> Mat4 {
    let to = basis.to_velocity();
    let xv = linalg::mul_vec(&to, x);
    let jv = jacobian_velocity(p, &xv, q);
    linalg::mul(&basis.from_velocity(), &linalg::mul(&jv, &to))
}

/// The vector field in `basis` at state `x` (in that basis), with the
/// generalised forces `q`.
pub fn field_with_forces(p: &Pendulum, basis: Basis, x: &[f64; 4], q: [f64; 2]) -> [f64; 4] {
    let xv = linalg::mul_vec(&basis.to_velocity(), x);
    linalg::mul_vec(&basis.from_velocity(), &velocity_field(p, &xv, q))
}

/// The vector field in `basis` at state `x` (in that basis), no inputs.
pub fn field(p: &Pendulum, basis: Basis, x: &[f64; 4]) -> [f64; 4] {
    let xv = linalg::mul_vec(&basis.to_velocity(), x);
    linalg::mul_vec(&basis.from_velocity(), &velocity_field(p, &xv, [0.0; 2]))
}

/// `B` (rows of length = number of inputs) in `basis` at state `x`:
/// `P⁻¹ [0; M⁻¹ E]`. The field is affine in the torques, so this holds at
/// any state, not only at equilibria.
pub fn input_matrix(p: &Pendulum, basis: Basis, x: &[f64; 4], input: Input) -> [Vec<f64>; 4] {
    let xv = linalg::mul_vec(&basis.to_velocity(), x);
    let (m, det, ..) = mass(p, xv[0], xv[1]);
    let from = basis.from_velocity();
    let mut b: [Vec<f64>; 4] = Default::default();
    for e in input.force_directions() {
        let a = solve_m(m, det, e);
        let col = linalg::mul_vec(&from, &[0.0, 0.0, a[0], a[1]]);
        for i in 0..4 {
            b[i].push(col[i]);
        }
    }
    b
}

/// A complex number (eigenvalues and eigenvectors of `A`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Complex {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

/// What one eigenvalue `μ` of `W` makes of the motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModeKind {
    /// `μ > 0`: a normal mode, `A`'s eigenvalues `±i ω`.
    Oscillation {
        /// Angular frequency `√μ`, rad/s.
        omega: f64,
    },
    /// `μ < 0`: a saddle, `A`'s eigenvalues `±σ`; `+σ` is an unstable direction.
    Growth {
        /// Growth rate `√(−μ)`, 1/s.
        rate: f64,
    },
    /// `μ = 0` (no gravity): a double zero eigenvalue (a Jordan block of `A`).
    Neutral,
}

/// One mode of the linearization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// The eigenvalue `μ` of `W`, 1/s².
    pub mu: f64,
    /// Oscillation, growth or neutral.
    pub kind: ModeKind,
    /// The eigenvector of `W` in the basis's angles, scaled so that its
    /// largest component is +1: the mode shape.
    pub shape: [f64; 2],
    /// `A`'s eigenvalues for this mode, `+√(−μ)` then `−√(−μ)`.
    pub eigenvalues: [Complex; 2],
    /// `A`'s eigenvectors `(v, λ v)` for those eigenvalues.
    pub eigenvectors: [[Complex; 4]; 2],
}

/// The stability verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stability {
    /// Both `μ > 0`: an elliptic point, stable in the linear sense (Lyapunov
    /// stable, not asymptotically: there is no friction).
    Stable,
    /// Some `μ < 0`: unstable, with this many unstable directions (1 or 2).
    Unstable {
        /// The number of eigenvalues of `A` with positive real part.
        directions: usize,
    },
    /// No `μ < 0` but some `μ = 0` (zero gravity): neither.
    Marginal,
}

impl Stability {
    /// `stable`, `unstable` or `marginal`.
    pub fn name(self) -> &'static str {
        match self {
            Stability::Stable => "stable",
            Stability::Unstable { .. } => "unstable",
            Stability::Marginal => "marginal",
        }
    }
}

/// The controllability of `(A, B)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controllability {
    /// The numerical rank of `[B, A B, A² B, A³ B]` (4: controllable), with
    /// MATLAB's tolerance `max(4, n) ε σ_max`.
    pub rank: usize,
    /// Its singular values, largest first.
    pub singular_values: [f64; 4],
    /// `σ_max / σ_min` (infinite when rank-deficient to round-off).
    pub condition: f64,
}

/// The controllability matrix `[B, A B, A² B, A³ B]` of `(a, b)`: 4 rows
/// of `4 n` entries for `b` with `n` columns (empty rows for none).
///
/// ```
/// use dpend_analysis::linearize::controllability_matrix;
/// // A double integrator per axis, a force on the first: [B, AB, 0, 0].
/// let a = [[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0; 4], [0.0; 4]];
/// let b = [vec![0.0], vec![0.0], vec![1.0], vec![0.0]];
/// let k = controllability_matrix(&a, &b);
/// assert_eq!(k[0], [0.0, 1.0, 0.0, 0.0]);
/// assert_eq!(k[2], [1.0, 0.0, 0.0, 0.0]);
/// ```
pub fn controllability_matrix(a: &Mat4, b: &[Vec<f64>; 4]) -> [Vec<f64>; 4] {
    let m = b[0].len();
    let mut rows: [Vec<f64>; 4] = Default::default();
    let mut block = b.clone();
    for _ in 0..4 {
        for i in 0..4 {
            rows[i].extend_from_slice(&block[i]);
        }
        let mut next: [Vec<f64>; 4] = Default::default();
        for i in 0..4 {
            next[i] = (0..m)
                .map(|c| (0..4).map(|k| a[i][k] * block[k][c]).sum())
                .collect();
        }
        block = next;
    }
    rows
}

/// The controllability of `(a, b)` (`b` with `n >= 1` columns); `None` for
/// no inputs.
pub fn controllability(a: &Mat4, b: &[Vec<f64>; 4]) -> Option<Controllability> {
    let m = b[0].len();
    if m == 0 {
        return None;
    }
    let rows = controllability_matrix(a, b);
    let s = linalg::singular_values(&rows);
    let tol = (4 * m).max(4) as f64 * f64::EPSILON * s[0];
    let rank = s.iter().filter(|&&v| v > tol).count();
    Some(Controllability {
        rank,
        singular_values: s,
        condition: if s[3] > 0.0 {
            s[0] / s[3]
        } else {
            f64::INFINITY
        },
    })
}

/// The exact solution `exp(A t)` of `ẋ = A x` for `A = [[0, I], [−W, 0]]`.
///
/// ```
/// use dpend_analysis::linearize::LinearFlow;
/// // W = diag(4, −1): cos 2t, sin(2t)/2 and cosh t, sinh t.
/// let f = LinearFlow::new([[4.0, 0.0], [0.0, -1.0]]);
/// let e = f.exp(0.5);
/// assert!((e[0][0] - 1f64.cos()).abs() < 1e-15 && (e[1][3] - 0.5f64.sinh()).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearFlow {
    w: [[f64; 2]; 2],
    mu: [f64; 2],
    v: [[f64; 2]; 2],
    vinv: [[f64; 2]; 2],
}

fn eigvec2(w: &[[f64; 2]; 2], mu: f64, other: Option<[f64; 2]>) -> [f64; 2] {
    // Rows of W − μ I are orthogonal to v: v ⟂ (w11 − μ, w12) and (w21, w22 − μ).
    let c1 = [w[0][1], mu - w[0][0]];
    let c2 = [mu - w[1][1], w[1][0]];
    let n = |v: [f64; 2]| v[0].hypot(v[1]);
    let scale = n(w[0]).max(n(w[1])).max(mu.abs());
    let v = if n(c1) >= n(c2) { c1 } else { c2 };
    if n(v) <= 1e-14 * scale {
        // W = μ I: any vector; take one independent of the other mode's.
        return match other {
            Some(o) if o[0].abs() >= o[1].abs() => [0.0, 1.0],
            _ => [1.0, 0.0],
        };
    }
    let k = if v[0].abs() >= v[1].abs() { v[0] } else { v[1] };
    [v[0] / k, v[1] / k]
}

impl LinearFlow {
    /// The flow of `A = [[0, I], [−w, 0]]`, `w` diagonalisable with real
    /// eigenvalues (true for every pendulum linearization).
    pub fn new(w: [[f64; 2]; 2]) -> Self {
        let tr = w[0][0] + w[1][1];
        let det = w[0][0] * w[1][1] - w[0][1] * w[1][0];
        let half = 0.5 * (w[0][0] - w[1][1]);
        let root = (half * half + w[0][1] * w[1][0]).max(0.0).sqrt();
        let mu = [0.5 * tr + root, 0.5 * tr - root];
        let mu = if mu[0] != 0.0 {
            [mu[0], det / mu[0]]
        } else {
            mu
        };
        Self::with_eigenvalues(w, mu)
    }

    fn with_eigenvalues(w: [[f64; 2]; 2], mu: [f64; 2]) -> Self {
        let v0 = eigvec2(&w, mu[0], None);
        let v1 = eigvec2(&w, mu[1], Some(v0));
        let v = [[v0[0], v1[0]], [v0[1], v1[1]]];
        let d = v[0][0] * v[1][1] - v[0][1] * v[1][0];
        let vinv = [[v[1][1] / d, -v[0][1] / d], [-v[1][0] / d, v[0][0] / d]];
        Self { w, mu, v, vinv }
    }

    /// `exp(A t)`.
    pub fn exp(&self, t: f64) -> Mat4 {
        let (mut c, mut s) = ([0.0; 2], [0.0; 2]);
        for k in 0..2 {
            let mu = self.mu[k];
            (c[k], s[k]) = if mu > 0.0 {
                let r = mu.sqrt();
                ((r * t).cos(), (r * t).sin() / r)
            } else if mu < 0.0 {
                let r = (-mu).sqrt();
                ((r * t).cosh(), (r * t).sinh() / r)
            } else {
                (1.0, t)
            };
        }
        let f = |d: [f64; 2]| {
            let mut m = [[0.0; 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    m[i][j] = (0..2).map(|k| self.v[i][k] * d[k] * self.vinv[k][j]).sum();
                }
            }
            m
        };
        let (cm, sm) = (f(c), f(s));
        let mut e = [[0.0; 4]; 4];
        for i in 0..2 {
            for j in 0..2 {
                e[i][j] = cm[i][j];
                e[i][j + 2] = sm[i][j];
                e[i + 2][j + 2] = cm[i][j];
                e[i + 2][j] = -(0..2).map(|k| self.w[i][k] * sm[k][j]).sum::<f64>();
            }
        }
        e
    }
}

/// A state-space model `ẋ = A x + B u`, `y = C x + D u` about an
/// equilibrium, with its modal analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearization {
    /// The equilibrium.
    pub equilibrium: Equilibrium,
    /// The state vector's layout.
    pub basis: Basis,
    /// The inputs.
    pub input: Input,
    /// `A` (4×4).
    pub a: Mat4,
    /// `B`: 4 rows of one entry per input (4×0 for none).
    pub b: [Vec<f64>; 4],
    /// `C = I` (4×4): the whole state is the output.
    pub c: Mat4,
    /// `D = 0` (4 × inputs).
    pub d: [Vec<f64>; 4],
    /// `W`, with `A = [[0, I], [−W, 0]]`.
    pub w: [[f64; 2]; 2],
    /// The two modes, `μ` largest first.
    pub modes: [Mode; 2],
    /// The verdict.
    pub stability: Stability,
    /// Controllability of the inputs (`None` without inputs).
    pub controllability: Option<Controllability>,
}

impl Linearization {
    /// The angular frequencies `√μ` of the normal modes, rad/s (NaN for a
    /// mode that is not an oscillation), largest first.
    pub fn frequencies(&self) -> [f64; 2] {
        self.modes.map(|m| match m.kind {
            ModeKind::Oscillation { omega } => omega,
            _ => f64::NAN,
        })
    }

    /// The growth rates `√(−μ)` of the unstable directions, 1/s (NaN for a
    /// mode that does not grow), in the order of [`Linearization::modes`].
    pub fn growth_rates(&self) -> [f64; 2] {
        self.modes.map(|m| match m.kind {
            ModeKind::Growth { rate } => rate,
            _ => f64::NAN,
        })
    }

    /// The four eigenvalues of `A`.
    pub fn eigenvalues(&self) -> [Complex; 4] {
        let [a, b] = self.modes;
        [
            a.eigenvalues[0],
            a.eigenvalues[1],
            b.eigenvalues[0],
            b.eigenvalues[1],
        ]
    }

    /// The exact flow `exp(A t)` of the linear model.
    pub fn flow(&self) -> LinearFlow {
        LinearFlow::with_eigenvalues(self.w, [self.modes[0].mu, self.modes[1].mu])
    }
}

/// Linearize `p` about `equilibrium`, in `basis`, with `input`.
///
/// *Options:* `basis` ([`Basis::ABSOLUTE`] is the paper's `(θ1, θ2, ω1, ω2)`
/// without the momenta), `input` ([`Input::None`] is the paper's `linmod`
/// call).
///
/// # Errors
/// None at present for a valid [`Pendulum`]; an [`AnalysisError::InvalidOption`]
/// if `W` is not diagonalisable (not possible for a positive definite mass
/// matrix).
pub fn linearize(
    p: &Pendulum,
    equilibrium: Equilibrium,
    basis: Basis,
    input: Input,
) -> Result<Linearization, AnalysisError> {
    let [t1, t2] = equilibrium_angles(equilibrium);
    let x = linalg::mul_vec(&basis.from_velocity(), &[t1, t2, 0.0, 0.0]);
    let j = jacobian(p, basis, &x);
    // The blocks that are exactly 0 and I in theory are set so (they are
    // up to terms in sin(π) = 1.2e-16 times zero velocities).
    let w = [[-j[2][0], -j[2][1]], [-j[3][0], -j[3][1]]];
    let mut a = [[0.0; 4]; 4];
    a[0][2] = 1.0;
    a[1][3] = 1.0;
    for i in 0..2 {
        for k in 0..2 {
            a[i + 2][k] = -w[i][k];
        }
    }
    // μ from the pencil det(G − μ M) = 0 (basis-free, closed form).
    let [_, _, _, g1, g2] = p.coefficients();
    let (m, det, ..) = mass(p, t1, t2);
    let mu = linalg::pencil_eigenvalues(m[0], m[1], m[2], det, g1 * t1.cos(), g2 * t2.cos());
    let flow = LinearFlow::with_eigenvalues(w, mu);
    if !flow.vinv.iter().flatten().all(|v| v.is_finite()) {
        return invalid("W", format!("{w:?}"), "must be diagonalisable");
    }
    let modes = [0, 1].map(|k| {
        let mu = mu[k];
        let shape = [flow.v[0][k], flow.v[1][k]];
        let (kind, lam) = if mu > 0.0 {
            let r = mu.sqrt();
            (
                ModeKind::Oscillation { omega: r },
                Complex { re: 0.0, im: r },
            )
        } else if mu < 0.0 {
            let r = (-mu).sqrt();
            (ModeKind::Growth { rate: r }, Complex { re: r, im: 0.0 })
        } else {
            (ModeKind::Neutral, Complex::default())
        };
        let neg = Complex {
            re: -lam.re,
            im: -lam.im,
        };
        let vec = |l: Complex| {
            [
                Complex {
                    re: shape[0],
                    im: 0.0,
                },
                Complex {
                    re: shape[1],
                    im: 0.0,
                },
                Complex {
                    re: l.re * shape[0],
                    im: l.im * shape[0],
                },
                Complex {
                    re: l.re * shape[1],
                    im: l.im * shape[1],
                },
            ]
        };
        Mode {
            mu,
            kind,
            shape,
            eigenvalues: [lam, neg],
            eigenvectors: [vec(lam), vec(neg)],
        }
    });
    let negative = mu.iter().filter(|&&v| v < 0.0).count();
    let stability = if negative > 0 {
        Stability::Unstable {
            directions: negative,
        }
    } else if mu.contains(&0.0) {
        Stability::Marginal
    } else {
        Stability::Stable
    };
    let b = input_matrix(p, basis, &x, input);
    let n = b[0].len();
    let controllability = controllability(&a, &b);
    Ok(Linearization {
        equilibrium,
        basis,
        input,
        a,
        b,
        c: linalg::identity(),
        d: std::array::from_fn(|_| vec![0.0; n]),
        w,
        modes,
        stability,
        controllability,
    })
}
