//! The double pendulum of two rigid links on revolute joints.

use crate::{error::ModelError, forces::GeneralizedForces, forces::NoForces};
use dpend_ode::{arith::madd, System};

/// Standard gravity used by default, m/s².
pub const DEFAULT_G: f64 = 9.81;

/// One rigid link: mass `m` (kg), joint-to-joint length `l` (m), centre of
/// mass at distance `c` (m) from the link's upper joint along the link, and
/// moment of inertia `i` (kg m²) about the centre of mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// Mass, kg (> 0).
    pub m: f64,
    /// Length from the upper joint to the lower joint (or the bob), m (> 0).
    pub l: f64,
    /// Distance of the centre of mass from the upper joint, m (finite; may be
    /// negative or beyond `l` for a counterweighted link).
    pub c: f64,
    /// Moment of inertia about the centre of mass, kg m² (>= 0).
    pub i: f64,
}

impl Link {
    /// A massless rod of length `l` with a point mass `m` at its end.
    pub fn point_mass(m: f64, l: f64) -> Self {
        Self { m, l, c: l, i: 0.0 }
    }

    /// A uniform rod of mass `m` and length `l`: `c = l/2`, `I = m l²/12`.
    pub fn uniform_rod(m: f64, l: f64) -> Self {
        Self {
            m,
            l,
            c: 0.5 * l,
            i: m * l * l / 12.0,
        }
    }
}

/// Motor rotors geared to the joints, as on a lab rig built from two motors.
///
/// The shoulder motor sits on the ground and its rotor turns at `gear · v1`;
/// the elbow motor is carried by link 1 and its rotor turns at
/// `v1 − gear · v2` against the ground (`v1 = ω1`, `v2 = ω2 − ω1` the joint
/// velocities). Their kinetic energy `½ vᵀ R v` adds the constant joint-space
/// matrix
///
/// ```text
///   R = inertia · [[gear² + 1, −gear], [−gear, gear²]]
/// ```
///
/// to the mass matrix: exactly the `gr² Ir + Ir`, `−gr Ir` and `gr² Ir`
/// terms of the rig's model (`docs/rig.md`). In absolute angles that is
/// `ΔJ1 = (2 gear² + 2 gear + 1) inertia`, `ΔJ2 = gear² inertia` and a
/// constant coupling `C = −(gear² + gear) inertia` beside `K cos Δ`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Rotors {
    /// Rotor inertia of each motor, kg m² (>= 0).
    pub inertia: f64,
    /// Gear ratio (finite).
    pub gear: f64,
}

impl Rotors {
    /// No rotors.
    pub const NONE: Rotors = Rotors {
        inertia: 0.0,
        gear: 0.0,
    };

    /// `(ΔJ1, ΔJ2, C)`: what the rotors add to the absolute-angle mass
    /// matrix `[[J1, K cos Δ + C], [K cos Δ + C, J2]]`.
    pub fn absolute_terms(&self) -> [f64; 3] {
        let (ir, gr) = (self.inertia, self.gear);
        [
            (2.0 * gr * gr + 2.0 * gr + 1.0) * ir,
            gr * gr * ir,
            -(gr * gr + gr) * ir,
        ]
    }
}

/// How a [`Pendulum`] was described (for output and display).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    /// Point masses on massless rods (the paper's eq. 21–34).
    PointMass,
    /// Uniform rods (the paper's compound pendulum, eq. 1–17).
    Rods,
    /// General rigid links.
    Rigid,
    /// A lab rig's parameters: inertias about the joints, motor rotors
    /// ([`Pendulum::general`]; `dpend-models::rig`).
    Rig,
}

impl ModelKind {
    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::PointMass => "point-mass",
            ModelKind::Rods => "rods",
            ModelKind::Rigid => "rigid",
            ModelKind::Rig => "rig",
        }
    }
}

/// A planar double pendulum in uniform gravity, in canonical form.
///
/// *Description.* In absolute angles θ1, θ2 from the downward vertical
/// (Δ = θ1 − θ2) every such pendulum has
///
/// ```text
///   T = ½ (J1 ω1² + 2 (K cos Δ + C) ω1 ω2 + J2 ω2²),    V = −(G1 cos θ1 + G2 cos θ2)
///   J1 = I1 + m1 c1² + m2 l1²,  J2 = I2 + m2 c2²,  K = m2 l1 c2,
///   G1 = g (m1 c1 + m2 l1),     G2 = g m2 c2,
/// ```
///
/// where `C = 0` and the [`Rotors`] terms are absent unless the pendulum has
/// motor rotors ([`Pendulum::general`]).
///
/// The state is `y = (θ1, θ2, p1, p2)` with the canonical momenta
/// `p = M(Δ) ω`, and Hamilton's equations are
///
/// ```text
///   det = J1 J2 − K² cos² Δ = (J1 J2 − K²) + K² sin² Δ       (C = 0)
///   ω1 = (J2 p1 − K cos Δ p2) / det,     ω2 = (J1 p2 − K cos Δ p1) / det
///   ṗ1 = −K ω1 ω2 sin Δ − G1 sin θ1 + Q1,   ṗ2 = +K ω1 ω2 sin Δ − G2 sin θ2 + Q2
/// ```
///
/// with generalised forces `Q` from `F` ([`NoForces`] by default). The
/// determinant is evaluated in the second form, with `J1 J2 − K²` computed
/// without cancellation as `(I1 + m1 c1²)(I2 + m2 c2²) + m2 l1² I2`. With
/// rotors, `K cos Δ` becomes `K cos Δ + C` in both lines and
/// `det = (J1 J2 − K²) + K² sin² Δ − C (2 K cos Δ + C)`; the momentum
/// equations do not change (`C` is constant).
///
/// One evaluation of the right-hand side costs two `sin_cos` (of θ1 and θ2;
/// sin Δ and cos Δ follow from the difference identities), one division and
/// about 20 multiply-adds.
///
/// ```
/// use dpend_models::Pendulum;
/// let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
/// let y = p.canonical_from_velocities([0.1, 0.2, 0.0, 0.0])?;
/// assert_eq!(y, [0.1, 0.2, 0.0, 0.0]);
/// # Ok::<(), dpend_models::ModelError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pendulum<F = NoForces> {
    links: [Link; 2],
    g: f64,
    kind: ModelKind,
    j1: f64,
    j2: f64,
    k: f64,
    g1: f64,
    g2: f64,
    det0: f64,
    c0: f64,
    rotors: Rotors,
    forces: F,
}

fn check(field: &'static str, v: f64, positive: bool) -> Result<(), ModelError> {
    let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
    if ok {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            field,
            value: v,
            allowed: if positive {
                "must be a finite number > 0"
            } else {
                "must be a finite number >= 0"
            },
        })
    }
}

impl Pendulum<NoForces> {
    /// Point masses `m1`, `m2` (kg) on massless rods `l1`, `l2` (m), gravity `g` (m/s²).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming the bad value.
    pub fn point_masses(m1: f64, m2: f64, l1: f64, l2: f64, g: f64) -> Result<Self, ModelError> {
        let p = Self::rigid(Link::point_mass(m1, l1), Link::point_mass(m2, l2), g)?;
        Ok(Self {
            kind: ModelKind::PointMass,
            ..p
        })
    }

    /// Two uniform rods of masses `m1`, `m2` and lengths `l1`, `l2`, gravity `g`.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming the bad value.
    pub fn rods(m1: f64, m2: f64, l1: f64, l2: f64, g: f64) -> Result<Self, ModelError> {
        for (f, v) in [("m1", m1), ("m2", m2), ("l1", l1), ("l2", l2)] {
            check(f, v, true)?;
        }
        let p = Self::rigid(Link::uniform_rod(m1, l1), Link::uniform_rod(m2, l2), g)?;
        Ok(Self {
            kind: ModelKind::Rods,
            ..p
        })
    }

    /// General rigid links, gravity `g`.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] for a mass or length that is not
    /// positive, a negative inertia, a non-finite value or a negative `g`;
    /// [`ModelError::Singular`] when the mass matrix is singular at some angle.
    pub fn rigid(link1: Link, link2: Link, g: f64) -> Result<Self, ModelError> {
        check("i1", link1.i, false)?;
        check("i2", link2.i, false)?;
        let p = Self::general(link1, link2, g, Rotors::NONE)?;
        Ok(Self {
            kind: ModelKind::Rigid,
            ..p
        })
    }

    /// General links with motor rotors: the form a lab rig's identified
    /// parameters take. Unlike [`Pendulum::rigid`], a link's inertia about
    /// its centre of mass may be negative (an identified parameter set need
    /// not be a physically consistent rigid body): anything whose mass matrix
    /// is positive definite at every angle is accepted, and
    /// [`Pendulum::warnings`] says what is unphysical about it.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] for a mass or length that is not
    /// positive, a non-finite value, a negative `g` or rotor inertia;
    /// [`ModelError::Singular`] or [`ModelError::Indefinite`] when the mass
    /// matrix is singular or indefinite at some angle.
    pub fn general(link1: Link, link2: Link, g: f64, rotors: Rotors) -> Result<Self, ModelError> {
        let [a, b] = [link1, link2];
        check("m1", a.m, true)?;
        check("m2", b.m, true)?;
        check("l1", a.l, true)?;
        check("l2", b.l, true)?;
        for (f, v) in [("c1", a.c), ("c2", b.c), ("i1", a.i), ("i2", b.i)] {
            if !v.is_finite() {
                return Err(ModelError::InvalidParameter {
                    field: f,
                    value: v,
                    allowed: "must be a finite number",
                });
            }
        }
        check("g", g, false)?;
        check("rotor_inertia", rotors.inertia, false)?;
        if !rotors.gear.is_finite() {
            return Err(ModelError::InvalidParameter {
                field: "gear_ratio",
                value: rotors.gear,
                allowed: "must be a finite number",
            });
        }
        let [dj1, dj2, c0] = rotors.absolute_terms();
        let inner = a.i + a.m * a.c * a.c;
        let j2 = b.i + b.m * b.c * b.c + dj2;
        let j1 = inner + b.m * a.l * a.l + dj1;
        let k = b.m * a.l * b.c;
        // J1 J2 − K², free of cancellation: (inner + ΔJ1) J2 + m2 l1² (I2 + ΔJ2).
        let det0 = if rotors == Rotors::NONE {
            inner * j2 + b.m * a.l * a.l * b.i
        } else {
            (inner + dj1) * j2 + b.m * a.l * a.l * (b.i + dj2)
        };
        let ok = |d: f64| d.is_finite() && d > 1e-12 * j1 * j2 && j2 > 0.0 && j1 > 0.0;
        if !ok(det0) {
            return Err(if c0 == 0.0 && a.i >= 0.0 && b.i >= 0.0 {
                ModelError::Singular { inner, i2: b.i, j2 }
            } else {
                ModelError::Indefinite {
                    j1,
                    j2,
                    coupling: k.abs() + c0.abs(),
                }
            });
        }
        // The smallest determinant over Δ: J1 J2 − (|K| + |C|)².
        let det_min = det0 - c0 * c0 - 2.0 * (k * c0).abs();
        if c0 != 0.0 && !ok(det_min) {
            return Err(ModelError::Indefinite {
                j1,
                j2,
                coupling: k.abs() + c0.abs(),
            });
        }
        Ok(Self {
            links: [a, b],
            g,
            kind: if rotors == Rotors::NONE && a.i >= 0.0 && b.i >= 0.0 {
                ModelKind::Rigid
            } else {
                ModelKind::Rig
            },
            j1,
            j2,
            k,
            g1: g * (a.m * a.c + b.m * a.l),
            g2: g * b.m * b.c,
            det0,
            c0,
            rotors,
            forces: NoForces,
        })
    }

    /// The same parameters described as `kind` (for output only).
    pub fn described_as(self, kind: ModelKind) -> Self {
        Self { kind, ..self }
    }
}

impl<F> Pendulum<F> {
    /// The same pendulum with generalised forces `forces`.
    pub fn with_forces<G: GeneralizedForces>(self, forces: G) -> Pendulum<G> {
        Pendulum {
            links: self.links,
            g: self.g,
            kind: self.kind,
            j1: self.j1,
            j2: self.j2,
            k: self.k,
            g1: self.g1,
            g2: self.g2,
            det0: self.det0,
            c0: self.c0,
            rotors: self.rotors,
            forces,
        }
    }

    /// The same pendulum without its generalised forces.
    pub fn bare(&self) -> Pendulum {
        Pendulum {
            links: self.links,
            g: self.g,
            kind: self.kind,
            j1: self.j1,
            j2: self.j2,
            k: self.k,
            g1: self.g1,
            g2: self.g2,
            det0: self.det0,
            c0: self.c0,
            rotors: self.rotors,
            forces: NoForces,
        }
    }

    /// The motor rotors ([`Rotors::NONE`] unless built by [`Pendulum::general`]).
    pub fn rotors(&self) -> Rotors {
        self.rotors
    }

    /// The constant coupling `C` of the mass matrix (0 without rotors).
    pub fn coupling(&self) -> f64 {
        self.c0
    }

    /// `J1 J2 − K²`, as the right-hand side uses it.
    pub fn det0(&self) -> f64 {
        self.det0
    }

    /// The mass matrix `[[J1, K cos Δ + C], [K cos Δ + C, J2]]` at `Δ = θ1 − θ2`
    /// (absolute angles; `p = M ω`).
    pub fn mass_matrix(&self, delta: f64) -> [[f64; 2]; 2] {
        let m12 = self.k * delta.cos() + self.c0;
        [[self.j1, m12], [m12, self.j2]]
    }

    /// What is unphysical about the parameters, in words (empty for a
    /// consistent rigid body): a negative inertia of a link about its centre
    /// of mass.
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (n, l) in self.links.iter().enumerate() {
            if l.i < 0.0 {
                out.push(format!(
                    "link {}'s inertia about its centre of mass is negative ({} kg m² = the \
                     inertia about the joint minus m{} r{}²): not a physical rigid body, but its \
                     mass matrix is positive definite, so it is simulated as given",
                    n + 1,
                    dpend_ode::Num(l.i),
                    n + 1,
                    n + 1
                ));
            }
        }
        out
    }

    /// The two links.
    pub fn links(&self) -> &[Link; 2] {
        &self.links
    }
    /// Gravity, m/s².
    pub fn g(&self) -> f64 {
        self.g
    }
    /// How the pendulum was described.
    pub fn kind(&self) -> ModelKind {
        self.kind
    }
    /// The coefficients `(J1, J2, K, G1, G2)` of the canonical form.
    pub fn coefficients(&self) -> [f64; 5] {
        [self.j1, self.j2, self.k, self.g1, self.g2]
    }
    /// The generalised forces.
    pub fn forces(&self) -> &F {
        &self.forces
    }

    /// `(sin θ1, cos θ1, sin θ2, cos θ2, sin Δ, cos Δ)`.
    #[inline(always)]
    fn trig(theta1: f64, theta2: f64) -> [f64; 6] {
        let ([s1, s2], [c1, c2]) = crate::trig::sin_cos2(theta1, theta2);
        [
            s1,
            c1,
            s2,
            c2,
            madd(s1, c2, -(c1 * s2)),
            madd(c1, c2, s1 * s2),
        ]
    }

    /// Angular velocities `(ω1, ω2)` from the canonical state.
    #[inline]
    pub fn velocities(&self, y: &[f64; 4]) -> [f64; 2] {
        let [.., sd, cd] = Self::trig(y[0], y[1]);
        self.velocities_with(sd, cd, y[2], y[3])
    }

    #[inline(always)]
    fn velocities_with(&self, sd: f64, cd: f64, p1: f64, p2: f64) -> [f64; 2] {
        let kc = self.k * cd;
        let ks = self.k * sd;
        let (kc, inv) = if self.c0 == 0.0 {
            (kc, 1.0 / madd(ks, ks, self.det0))
        } else {
            let m12 = kc + self.c0;
            (m12, 1.0 / (madd(ks, ks, self.det0) - self.c0 * (m12 + kc)))
        };
        [
            madd(self.j2, p1, -(kc * p2)) * inv,
            madd(self.j1, p2, -(kc * p1)) * inv,
        ]
    }

    /// Canonical momenta `(p1, p2)` at angles `θ1, θ2` and velocities `ω1, ω2`.
    #[inline]
    pub fn momenta(&self, theta1: f64, theta2: f64, omega1: f64, omega2: f64) -> [f64; 2] {
        let kc = self.k * (theta1 - theta2).cos() + self.c0;
        [
            self.j1 * omega1 + kc * omega2,
            kc * omega1 + self.j2 * omega2,
        ]
    }

    /// `(θ1, θ2, p1, p2)` from `(θ1, θ2, ω1, ω2)`.
    ///
    /// # Errors
    /// [`ModelError::InvalidState`] naming a non-finite component.
    pub fn canonical_from_velocities(&self, v: [f64; 4]) -> Result<[f64; 4], ModelError> {
        check_state(["theta1", "theta2", "omega1", "omega2"], &v)?;
        let [p1, p2] = self.momenta(v[0], v[1], v[2], v[3]);
        Ok([v[0], v[1], p1, p2])
    }

    /// `(θ1, θ2, ω1, ω2)` from the canonical state.
    pub fn velocity_state(&self, y: &[f64; 4]) -> [f64; 4] {
        let [w1, w2] = self.velocities(y);
        [y[0], y[1], w1, w2]
    }

    /// Kinetic, potential and total energy, J. The potential is zero with
    /// both pivots' centres of mass at the pivot height.
    pub fn energy(&self, y: &[f64; 4]) -> Energy {
        let [_, c1, _, c2, sd, cd] = Self::trig(y[0], y[1]);
        let [w1, w2] = self.velocities_with(sd, cd, y[2], y[3]);
        // T = ½ ωᵀ M ω = ½ pᵀ ω.
        let kinetic = 0.5 * (y[2] * w1 + y[3] * w2);
        let potential = -(self.g1 * c1 + self.g2 * c2);
        Energy {
            kinetic,
            potential,
            total: kinetic + potential,
        }
    }

    /// A scale for relative energy errors: `|H|` unless that is small
    /// against the depth of the potential well, `G1 + G2` (or 1 without gravity).
    pub fn energy_scale(&self, h0: f64) -> f64 {
        let well = self.g1.abs() + self.g2.abs();
        let well = if well > 0.0 { well } else { 1.0 };
        if h0.abs() > 1e-3 * well {
            h0.abs()
        } else {
            well
        }
    }

    /// The equilibrium `(θ1, θ2) ∈ {0, π}²` (modulo 2π) that `y` lies within
    /// `tol` of, with both momenta within `tol` of zero, if any.
    pub fn near_equilibrium(&self, y: &[f64; 4], tol: f64) -> Option<Equilibrium> {
        use std::f64::consts::{PI, TAU};
        let near =
            |a: f64, b: f64| ((a - b).rem_euclid(TAU)).min(TAU - (a - b).rem_euclid(TAU)) <= tol;
        if y[2].abs() > tol || y[3].abs() > tol {
            return None;
        }
        let pick = |a: f64| {
            if near(a, 0.0) {
                Some(false)
            } else if near(a, PI) {
                Some(true)
            } else {
                None
            }
        };
        Some(Equilibrium {
            upper_up: pick(y[0])?,
            lower_up: pick(y[1])?,
        })
    }

    /// Is the equilibrium stable? It is when the potential's Hessian
    /// `diag(G1 cos θ1, G2 cos θ2)` is positive definite (the mass matrix is).
    pub fn is_stable(&self, e: Equilibrium) -> bool {
        let c = |up: bool| if up { -1.0 } else { 1.0 };
        self.g1 * c(e.upper_up) > 0.0 && self.g2 * c(e.lower_up) > 0.0
    }

    /// Positions of the elbow, the tip, and both centres of mass (m; x to
    /// the right, y up, pivot at the origin): the paper's eq. 1–4 and 21.
    pub fn positions(&self, y: &[f64; 4]) -> Positions {
        let [s1, c1, s2, c2, ..] = Self::trig(y[0], y[1]);
        let [a, b] = self.links;
        let elbow = [a.l * s1, -a.l * c1];
        Positions {
            elbow,
            tip: [elbow[0] + b.l * s2, elbow[1] - b.l * c2],
            com1: [a.c * s1, -a.c * c1],
            com2: [elbow[0] + b.c * s2, elbow[1] - b.c * c2],
        }
    }
}

fn check_state(names: [&'static str; 4], v: &[f64; 4]) -> Result<(), ModelError> {
    for (n, x) in names.iter().zip(v) {
        if !x.is_finite() {
            return Err(ModelError::InvalidState {
                field: n,
                value: *x,
            });
        }
    }
    Ok(())
}

/// Check a canonical state `(θ1, θ2, p1, p2)` for non-finite components.
///
/// # Errors
/// [`ModelError::InvalidState`] naming the component.
pub fn check_canonical(y: &[f64; 4]) -> Result<(), ModelError> {
    check_state(["theta1", "theta2", "p1", "p2"], y)
}

/// One of the four equilibria `(θ1, θ2) ∈ {0, π}²` with zero velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Equilibrium {
    /// Link 1 points up (θ1 = π).
    pub upper_up: bool,
    /// Link 2 points up (θ2 = π).
    pub lower_up: bool,
}

impl Equilibrium {
    /// `down-down`, `down-up`, `up-down` or `up-up` (link 1 first).
    pub fn name(&self) -> &'static str {
        match (self.upper_up, self.lower_up) {
            (false, false) => "down-down",
            (false, true) => "down-up",
            (true, false) => "up-down",
            (true, true) => "up-up",
        }
    }
}

/// Energies of a state, J.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    /// Kinetic energy.
    pub kinetic: f64,
    /// Potential energy.
    pub potential: f64,
    /// Their sum, the Hamiltonian (conserved without forces).
    pub total: f64,
}

/// Positions `[x, y]` of the pendulum's points, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Positions {
    /// The joint between the links (the inner bob for point masses).
    pub elbow: [f64; 2],
    /// The end of link 2 (the outer bob for point masses).
    pub tip: [f64; 2],
    /// Centre of mass of link 1.
    pub com1: [f64; 2],
    /// Centre of mass of link 2.
    pub com2: [f64; 2],
}

impl<F: GeneralizedForces> System<4> for Pendulum<F> {
    #[inline(always)]
    fn rhs(&self, t: f64, y: &[f64; 4]) -> [f64; 4] {
        let [s1, _c1, s2, _c2, sd, cd] = Self::trig(y[0], y[1]);
        let [w1, w2] = self.velocities_with(sd, cd, y[2], y[3]);
        let t3 = self.k * sd * w1 * w2;
        let [q1, q2] = self.forces.forces(t, y, [w1, w2]);
        [
            w1,
            w2,
            madd(-self.g1, s1, -t3) + q1,
            madd(-self.g2, s2, t3) + q2,
        ]
    }
}
