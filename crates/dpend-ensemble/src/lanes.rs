//! The lane kernel: [`LANES`] pendulums side by side in structure-of-arrays
//! form, one RK4 step at a time, written as short loops over fixed-size
//! arrays with no branches, calls or cross-lane dependencies, so that LLVM
//! turns every loop into packed vector instructions (SSE2 on baseline
//! x86-64, AVX2/AVX-512 where the build enables them).
//!
//! Every lane performs *the same floating-point operations in the same
//! order* as the single-trajectory path ([`dpend_models::Pendulum`]'s
//! right-hand side and [`dpend_ode::Rk4`]'s stage combinations), and vector
//! instructions round exactly like scalar ones, so a lane's trajectory is
//! bit for bit the scalar one (tested in `tests/lanes.rs`).
//!
//! The lane-wise `sin_cos` is `dpend_models::trig::sin_cos`'s reduced path
//! (fdlibm kernels, Cody–Waite reduction, the quadrant by a select and sign
//! bits), called lane by lane: within 1 ulp of libm for |x| <= 2^19 π
//! ([`TRIG_LIMIT`]). Larger angles (a pendulum that has spun 10^5 turns)
//! are handled by the caller with the scalar fallback.

use dpend_ode::arith::madd;

/// Pendulums per vector chunk. Eight f64 fill one AVX-512 register, two
/// AVX2 or four SSE2 registers.
pub const LANES: usize = 8;

/// One value per lane.
pub type V = [f64; LANES];

/// Largest |angle| the lane `sin_cos` handles (beyond it the scalar
/// fallback of `dpend_models::trig::sin_cos` applies).
pub const TRIG_LIMIT: f64 = dpend_models::trig::LIMIT; // 2^19 π

/// `(sin x, cos x)` for `|x| <= TRIG_LIMIT`: `dpend_models::trig`'s reduced
/// path, branch-free.
#[inline(always)]
pub fn sin_cos_one(x: f64) -> (f64, f64) {
    dpend_models::trig::sin_cos_reduced(x)
}

/// Lane-wise `(sin x, cos x)` for `|x| <= TRIG_LIMIT` in every lane.
#[inline(always)]
pub fn sin_cos(x: &V) -> (V, V) {
    let mut s = [0.0; LANES];
    let mut c = [0.0; LANES];
    for i in 0..LANES {
        (s[i], c[i]) = sin_cos_one(x[i]);
    }
    (s, c)
}

/// The per-lane coefficients of the canonical form.
///
/// `COUPLED` says whether any lane has motor rotors, i.e. a constant
/// coupling `C ≠ 0` in the mass matrix (`dpend_models::Pendulum::coupling`):
/// the right-hand side then takes `Pendulum::rhs`'s coupled branch in every
/// lane (bit for bit the plain one in a lane with `C = 0`, at the cost of a
/// few more operations). A `Coeffs<false>` must hold `c0 = 0` in every lane;
/// the engine picks `COUPLED` once per tile, so maps without rotors run the
/// plain kernel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coeffs<const COUPLED: bool = false> {
    /// J1.
    pub j1: V,
    /// J2.
    pub j2: V,
    /// K.
    pub k: V,
    /// G1.
    pub g1: V,
    /// G2.
    pub g2: V,
    /// J1 J2 − K², as the model has it (`Pendulum::det0`).
    pub det0: V,
    /// The rotors' constant coupling C (0 in every lane unless `COUPLED`).
    pub c0: V,
}

impl<const COUPLED: bool> Coeffs<COUPLED> {
    /// Every coefficient 0 (lanes to be filled).
    pub const ZERO: Self = Self {
        j1: [0.0; LANES],
        j2: [0.0; LANES],
        k: [0.0; LANES],
        g1: [0.0; LANES],
        g2: [0.0; LANES],
        det0: [0.0; LANES],
        c0: [0.0; LANES],
    };

    /// Every lane the pendulum `p` (its `Pendulum::rhs` coefficients; `C`
    /// read only by the coupled lanes).
    pub fn splat(p: &dpend_models::Pendulum) -> Self {
        let [j1, j2, k, g1, g2] = p.coefficients();
        Self {
            j1: [j1; LANES],
            j2: [j2; LANES],
            k: [k; LANES],
            g1: [g1; LANES],
            g2: [g2; LANES],
            det0: [p.det0(); LANES],
            c0: [p.coupling(); LANES],
        }
    }
}

/// The state of [`LANES`] pendulums: θ1, θ2, p1, p2.
pub type State = [V; 4];

/// The right-hand side of every lane: exactly `Pendulum::rhs` (without
/// forces), lane by lane; with `COUPLED`, its branch for rotors
/// (`m12 = K cos Δ + C`, `det = (J1 J2 − K²) + K² sin² Δ − C (m12 + K cos Δ)`).
#[inline(always)]
pub fn rhs<const COUPLED: bool>(c: &Coeffs<COUPLED>, y: &State) -> State {
    let (s1, c1) = sin_cos(&y[0]);
    let (s2, c2) = sin_cos(&y[1]);
    let mut out = [[0.0; LANES]; 4];
    for i in 0..LANES {
        let sd = madd(s1[i], c2[i], -(c1[i] * s2[i]));
        let cd = madd(c1[i], c2[i], s1[i] * s2[i]);
        let kc = c.k[i] * cd;
        let ks = c.k[i] * sd;
        // `Pendulum::velocities_with`, operation for operation.
        let (m12, inv) = if COUPLED {
            let m12 = kc + c.c0[i];
            (m12, 1.0 / (madd(ks, ks, c.det0[i]) - c.c0[i] * (m12 + kc)))
        } else {
            (kc, 1.0 / madd(ks, ks, c.det0[i]))
        };
        let w1 = madd(c.j2[i], y[2][i], -(m12 * y[3][i])) * inv;
        let w2 = madd(c.j1[i], y[3][i], -(m12 * y[2][i])) * inv;
        let t3 = ks * w1 * w2;
        out[0][i] = w1;
        out[1][i] = w2;
        out[2][i] = madd(-c.g1[i], s1[i], -t3);
        out[3][i] = madd(-c.g2[i], s2[i], t3);
    }
    out
}

/// The right-hand side of every lane, with `scalar(lane, y)` (the model's own
/// `Pendulum::rhs`) for any lane whose angles are beyond the lane
/// `sin_cos`'s range. Bit for bit `Pendulum::rhs` in every lane.
#[inline(always)]
pub fn rhs_guarded<F, const COUPLED: bool>(c: &Coeffs<COUPLED>, y: &State, scalar: &F) -> State
where
    F: Fn(usize, &[f64; 4]) -> [f64; 4],
{
    let mut f = rhs(c, y);
    if !angles_within(y, TRIG_LIMIT) {
        for l in 0..LANES {
            if y[0][l].abs() > TRIG_LIMIT || y[1][l].abs() > TRIG_LIMIT {
                let yl = [y[0][l], y[1][l], y[2][l], y[3][l]];
                let fl = scalar(l, &yl);
                for j in 0..4 {
                    f[j][l] = fl[j];
                }
            }
        }
    }
    f
}

/// `y + a k`, lane by lane (`axpy_n` with one stage).
#[inline(always)]
pub fn axpy(y: &State, a: f64, k: &State) -> State {
    let mut out = *y;
    for j in 0..4 {
        for i in 0..LANES {
            out[j][i] = madd(a, k[j][i], out[j][i]);
        }
    }
    out
}

/// The stage `rhs(y + a k)` of an RK4 step (`a` = `hs / 2` or `hs`).
#[inline(always)]
pub fn stage<const COUPLED: bool>(c: &Coeffs<COUPLED>, y: &State, a: f64, k: &State) -> State {
    rhs(c, &axpy(y, a, k))
}

/// The new state of an RK4 step of size `hs` from its four stages.
#[inline(always)]
pub fn rk4_combine(y: &State, k1: &State, k2: &State, k3: &State, k4: &State, hs: f64) -> State {
    let h6 = hs / 6.0;
    let mut out = *y;
    for j in 0..4 {
        for i in 0..LANES {
            out[j][i] =
                dpend_ode::rk4::increment(out[j][i], k1[j][i], k2[j][i], k3[j][i], k4[j][i], h6);
        }
    }
    out
}

/// True when no lane has |θ1| or |θ2| above `limit` (NaN counts as within:
/// it stays NaN on either path). Lane-wise compares and one mask test (a
/// max-fold over the lanes compiles to a chain of scalar maxima).
#[inline(always)]
pub fn angles_within(y: &State, limit: f64) -> bool {
    let mut out = [false; LANES];
    for i in 0..LANES {
        out[i] = (y[0][i].abs() > limit) | (y[1][i].abs() > limit);
    }
    !out.iter().fold(false, |a, &b| a | b)
}
