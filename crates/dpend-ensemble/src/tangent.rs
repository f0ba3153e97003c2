//! Chaos indicators on the lanes: the state and up to four deviation
//! vectors (the tangent flow `v' = J(y) v`), with the MEGNO integrals, by
//! RK4 on [`LANES`] pendulums at once.
//!
//! - **The Jacobian–vector product.** [`tangent_rhs_one`] is the canonical
//!   right-hand side of one pendulum (the operations of
//!   [`crate::lanes::rhs`], hence of `Pendulum::rhs`) together with `J v`
//!   for each vector, in closed form from the same sines and cosines
//!   (no 4×4 Jacobian is formed: `∂ω/∂y · v` first, then `∂t3/∂y · v`;
//!   the derivation is the one of `dpend_models`'s `impl Jacobian<4> for
//!   Pendulum`). It is a branch-free `#[inline(always)]` function of one
//!   lane; the lanes call it in a loop over the lanes, which LLVM
//!   vectorises, and the single-orbit reference [`orbit`] calls it for its
//!   one orbit, so a lane is bit for bit that reference (`tests/tangent.rs`).
//! - **MEGNO.** The integrals `ỹ' = (v̇·v / v·v) s` and `ȳ' = 2ỹ/s` of the
//!   first vector (Goździewski et al. 2001, as `dpend_analysis`'s
//!   `indicators`) are two more RK4 components of each lane, with
//!   `s = t` at each stage (`t`, `t + h/2`, `t + h/2`, `t + h`) and
//!   `ȳ' = 0` at `s = 0` (where `ỹ/s → 0`): the discrete sums are RK4's
//!   quadrature of the continuous definition, exact as `dt → 0` (error
//!   O(dt⁴)). `⟨Y⟩(T) = ȳ(T) / T`. The integrand does not depend on `|v|`,
//!   so renormalising `v` changes nothing.
//! - **Renormalisation.** Every `renorm_steps` steps, and after the last,
//!   each vector is divided by its own norm (not orthogonalised: SALI and
//!   GALI measure the alignment); the logarithm of the first vector's norm
//!   is summed, and the FLI is the largest sum seen (at these instants).
//! - **Initial vectors:** `dpend_analysis::lyapunov::random_frame(1)`, the
//!   orthonormal set `dpend indicators` uses by default (`--seed 1`), so a
//!   map's cell and the single-orbit indicators start alike.
//! - **Angles beyond the lane `sin_cos`'s range** (|θ| > 2^18 π in a
//!   chunk): that chunk's step is taken lane by lane with the full scalar
//!   `trig::sin_cos`, which equals the reduced one within the range, so the
//!   bits do not depend on the path.

use crate::common::{coefficients, Member};
use crate::lanes::{self, State, LANES, TRIG_LIMIT, V};
use dpend_models::Pendulum;
use dpend_ode::arith::madd;

/// SALI and GALI_k values are reported no lower than this (the vectors are
/// then parallel to round-off; below it the value is noise).
pub const FLOOR: f64 = 1e-16;

/// The seed of the initial deviation vectors (`random_frame(SEED)`).
pub const SEED: u64 = 1;

/// Which chaos indicator a map reports (see [`crate::Quantity::Indicator`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Indicator {
    /// The mean MEGNO `⟨Y⟩(T)`: → 2 on a torus, → 0 near a stable
    /// periodic orbit, ≈ λ1 T / 2 on a chaotic orbit. One vector.
    Megno,
    /// The fast Lyapunov indicator `sup ln |v|` over the renormalisation
    /// instants (`|v(0)| = 1`): ≈ ln T regular, ≈ λ1 T chaotic. One vector.
    Fli,
    /// SALI `min(|v̂1 + v̂2|, |v̂1 − v̂2|)` at T, at least [`FLOOR`]. Two vectors.
    Sali,
    /// GALI_k (k = 2, 3, 4) at T: the volume of the k unit vectors, at
    /// least [`FLOOR`]. k vectors.
    Gali(usize),
}

impl Indicator {
    /// Deviation vectors it needs.
    pub fn vectors(self) -> usize {
        match self {
            Indicator::Megno | Indicator::Fli => 1,
            Indicator::Sali => 2,
            Indicator::Gali(k) => k,
        }
    }
}

/// What the single-orbit reference [`orbit`] finds at T (all four vectors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitIndicators {
    /// The state at T.
    pub y: [f64; 4],
    /// MEGNO `Y(T) = 2 ỹ / T`.
    pub megno: f64,
    /// The mean MEGNO `⟨Y⟩(T) = ȳ / T`.
    pub mean_megno: f64,
    /// `ln |v1(T)|` (the sum over the renormalisations).
    pub ln_norm: f64,
    /// The FLI, the largest `ln |v1|` at the renormalisation instants.
    pub fli: f64,
    /// SALI of v1, v2 at T (at least [`FLOOR`]).
    pub sali: f64,
    /// GALI_2, GALI_3, GALI_4 at T (each at least [`FLOOR`]).
    pub gali: [f64; 3],
}

/// `(sin θ1, cos θ1, sin θ2, cos θ2)` of one lane.
pub type Trig = [f64; 4];

/// What the Jacobian–vector products of one lane reuse from its
/// right-hand side: `[K sin Δ, K cos Δ, M12, 1/det, ω1, ω2, ω1 ω2, cos θ1, cos θ2]`.
pub type Aux = [f64; 9];

/// The right-hand side `f(y)` of one pendulum with coefficients `co`
/// (`[J1, J2, K, G1, G2, J1 J2 − K², C]`) from the angles' sines and
/// cosines `tr`: [`crate::lanes::rhs`]'s operations (with `COUPLED`, its
/// rotor branch), and what [`jvp_one`] needs of them.
#[inline(always)]
pub fn state_one<const COUPLED: bool>(co: &[f64; 7], tr: &Trig, y: &[f64; 4]) -> ([f64; 4], Aux) {
    let [j1, j2, k, g1, g2, det0, c0] = *co;
    let [s1, c1, s2, c2] = *tr;
    let sd = madd(s1, c2, -(c1 * s2));
    let cd = madd(c1, c2, s1 * s2);
    let kc = k * cd;
    let ks = k * sd;
    let (m12, inv) = if COUPLED {
        let m12 = kc + c0;
        (m12, 1.0 / (madd(ks, ks, det0) - c0 * (m12 + kc)))
    } else {
        (kc, 1.0 / madd(ks, ks, det0))
    };
    let w1 = madd(j2, y[2], -(m12 * y[3])) * inv;
    let w2 = madd(j1, y[3], -(m12 * y[2])) * inv;
    let t3 = ks * w1 * w2;
    let f = [w1, w2, madd(-g1, s1, -t3), madd(-g2, s2, t3)];
    (f, [ks, kc, m12, inv, w1, w2, w1 * w2, c1, c2])
}

/// `J(y) a` for one pendulum, from [`state_one`]'s `aux`. With
/// `Δ = θ1 − θ2`, `dΔ = a0 − a1`, `κ = K sin Δ dΔ`:
///
/// ```text
///   d det = 2 M12 κ,   d M12 = −κ
///   dω1 = (κ p2 + J2 a2 − M12 a3 − ω1 d det) / det
///   dω2 = (κ p1 + J1 a3 − M12 a2 − ω2 d det) / det
///   d t3 = K cos Δ dΔ ω1 ω2 + K sin Δ (dω1 ω2 + ω1 dω2)
///   J a = (dω1, dω2, −G1 cos θ1 a0 − d t3, −G2 cos θ2 a1 + d t3)
/// ```
///
/// (the derivation of `dpend_models`'s `impl Jacobian<4> for Pendulum`,
/// applied to `a` without forming the matrix; tested against it).
#[inline(always)]
pub fn jvp_one(co: &[f64; 7], aux: &Aux, y: &[f64; 4], a: &[f64; 4]) -> [f64; 4] {
    let [j1, j2, _, g1, g2, _, _] = *co;
    let [ks, kc, m12, inv, w1, w2, ww, c1, c2] = *aux;
    let dd = a[0] - a[1];
    let kap = ks * dd;
    let ddet = 2.0 * m12 * kap;
    let dw1 = (madd(kap, y[3], madd(j2, a[2], -(m12 * a[3]))) - w1 * ddet) * inv;
    let dw2 = (madd(kap, y[2], madd(j1, a[3], -(m12 * a[2]))) - w2 * ddet) * inv;
    let dt3 = madd(kc * dd, ww, ks * madd(dw1, w2, w1 * dw2));
    [
        dw1,
        dw2,
        madd(-g1, c1 * a[0], -dt3),
        madd(-g2, c2 * a[1], dt3),
    ]
}

/// [`state_one`] and [`jvp_one`] for each of `v`: `(f(y), [J v])`.
#[inline(always)]
pub fn tangent_rhs_one<const COUPLED: bool, const NV: usize>(
    co: &[f64; 7],
    tr: &Trig,
    y: &[f64; 4],
    v: &[[f64; 4]; NV],
) -> ([f64; 4], [[f64; 4]; NV]) {
    let (f, aux) = state_one::<COUPLED>(co, tr, y);
    let mut jv = [[0.0; 4]; NV];
    for q in 0..NV {
        jv[q] = jvp_one(co, &aux, y, &v[q]);
    }
    (f, jv)
}

/// The MEGNO integrands `(ỹ', ȳ')` of one lane at `s`: `(v̇·v / v·v) s`
/// and `ỹ · (2/s)` (`tos` = 2/s, 0 at s = 0).
#[inline(always)]
fn megno_rhs_one(v: &[f64; 4], dv: &[f64; 4], yt: f64, s: f64, tos: f64) -> (f64, f64) {
    let vv = madd(v[0], v[0], madd(v[1], v[1], madd(v[2], v[2], v[3] * v[3])));
    let dvv = madd(
        dv[0],
        v[0],
        madd(dv[1], v[1], madd(dv[2], v[2], dv[3] * v[3])),
    );
    (dvv / vv * s, yt * tos)
}

/// `2/s`, 0 at `s = 0`.
#[inline(always)]
fn two_over(s: f64) -> f64 {
    if s > 0.0 {
        2.0 / s
    } else {
        0.0
    }
}

/// Divide `v` by its norm; the norm.
#[inline(always)]
fn normalise_one(v: &mut [f64; 4]) -> f64 {
    let n = madd(v[0], v[0], madd(v[1], v[1], madd(v[2], v[2], v[3] * v[3]))).sqrt();
    for x in v.iter_mut() {
        *x /= n;
    }
    n
}

/// The extended state of one pendulum: `y`, `NV` vectors, `(ỹ, ȳ)`.
#[derive(Debug, Clone, Copy)]
struct One<const NV: usize> {
    y: [f64; 4],
    v: [[f64; 4]; NV],
    m: [f64; 2],
}

/// The derivative of one pendulum's extended state at `s` (`sc`: the
/// sine/cosine function, the reduced lane one or the full scalar one).
#[inline(always)]
fn ext_rhs_one<const C: bool, const NV: usize>(
    co: &[f64; 7],
    tr: &Trig,
    e: &One<NV>,
    s: f64,
    tos: f64,
) -> One<NV> {
    let (f, jv) = tangent_rhs_one::<C, NV>(co, tr, &e.y, &e.v);
    let (a, b) = megno_rhs_one(&e.v[0], &jv[0], e.m[0], s, tos);
    One {
        y: f,
        v: jv,
        m: [a, b],
    }
}

/// `e + a k` for one pendulum (`madd(a, k, e)` component by component, as
/// [`crate::lanes::axpy`]).
#[inline(always)]
fn axpy_one<const NV: usize>(e: &One<NV>, a: f64, k: &One<NV>) -> One<NV> {
    let mut o = *e;
    for j in 0..4 {
        o.y[j] = madd(a, k.y[j], o.y[j]);
        for q in 0..NV {
            o.v[q][j] = madd(a, k.v[q][j], o.v[q][j]);
        }
    }
    for j in 0..2 {
        o.m[j] = madd(a, k.m[j], o.m[j]);
    }
    o
}

/// The RK4 combination for one pendulum (`dpend_ode::rk4::increment`).
#[inline(always)]
fn combine_one<const NV: usize>(e: &One<NV>, k: [&One<NV>; 4], h6: f64) -> One<NV> {
    let inc = dpend_ode::rk4::increment;
    let mut o = *e;
    for j in 0..4 {
        o.y[j] = inc(e.y[j], k[0].y[j], k[1].y[j], k[2].y[j], k[3].y[j], h6);
        for q in 0..NV {
            o.v[q][j] = inc(
                e.v[q][j],
                k[0].v[q][j],
                k[1].v[q][j],
                k[2].v[q][j],
                k[3].v[q][j],
                h6,
            );
        }
    }
    for j in 0..2 {
        o.m[j] = inc(e.m[j], k[0].m[j], k[1].m[j], k[2].m[j], k[3].m[j], h6);
    }
    o
}

/// The full scalar sines and cosines of one state.
#[inline(always)]
fn trig_full(y: &[f64; 4]) -> Trig {
    let (s1, c1) = dpend_models::trig::sin_cos(y[0]);
    let (s2, c2) = dpend_models::trig::sin_cos(y[1]);
    [s1, c1, s2, c2]
}

/// One RK4 step of size `hs` from `t` of one pendulum (full scalar trig):
/// the single-orbit path, and the lanes' fallback for huge angles.
#[inline(always)]
fn step_one<const C: bool, const NV: usize>(
    co: &[f64; 7],
    e: &One<NV>,
    t: f64,
    hs: f64,
) -> One<NV> {
    let half = hs * 0.5;
    let (sm, se) = (t + half, t + hs);
    let (tm, te) = (two_over(sm), two_over(se));
    let k1 = ext_rhs_one::<C, NV>(co, &trig_full(&e.y), e, t, two_over(t));
    let a = axpy_one(e, half, &k1);
    let k2 = ext_rhs_one::<C, NV>(co, &trig_full(&a.y), &a, sm, tm);
    let a = axpy_one(e, half, &k2);
    let k3 = ext_rhs_one::<C, NV>(co, &trig_full(&a.y), &a, sm, tm);
    let a = axpy_one(e, hs, &k3);
    let k4 = ext_rhs_one::<C, NV>(co, &trig_full(&a.y), &a, se, te);
    combine_one(e, [&k1, &k2, &k3, &k4], hs / 6.0)
}

/// SALI of two unit vectors (`dpend_analysis::lyapunov::sali_of`'s sums).
#[inline]
fn sali_of(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    dpend_analysis::lyapunov::sali_of(a, b).max(FLOOR)
}

/// GALI_k of the first `k` of `v` (unit vectors): the product of the
/// diagonal of their QR, by Gram–Schmidt with one reorthogonalisation.
fn gali_of(v: &[[f64; 4]], k: usize) -> f64 {
    let mut q: Vec<[f64; 4]> = v[..k].to_vec();
    let mut vol = 1.0;
    for i in 0..k {
        for _ in 0..2 {
            for j in 0..i {
                let d: f64 = (0..4).map(|c| q[i][c] * q[j][c]).sum();
                for c in 0..4 {
                    q[i][c] -= d * q[j][c];
                }
            }
        }
        let n: f64 = q[i].iter().map(|x| x * x).sum::<f64>().sqrt();
        vol *= n;
        if n > 0.0 {
            for c in 0..4 {
                q[i][c] /= n;
            }
        }
    }
    vol.max(FLOOR)
}

/// The step sizes of the RK4 lanes (`Rk4`'s: the last one shortened).
fn steps(dt: f64, t_end: f64) -> impl Iterator<Item = (f64, f64, bool)> {
    let mut t = 0.0;
    let mut done = false;
    std::iter::from_fn(move || {
        if done {
            return None;
        }
        let (hs, t_new, last) = crate::common::next_step(t, dt, t_end);
        let out = (t, hs, last);
        t = t_new;
        done = last || t == t_end;
        Some(out)
    })
}

/// The indicators of one orbit of `p` from `y0`, by the same RK4 steps of
/// size `dt` to `t_end`, renormalising every `renorm_steps` steps, that the
/// lanes take: the single-orbit reference of the map kinds (a lane's value
/// is bit for bit the matching field).
pub fn orbit(
    p: &Pendulum,
    y0: [f64; 4],
    dt: f64,
    t_end: f64,
    renorm_steps: usize,
) -> OrbitIndicators {
    let co = coefficients(p);
    let frame = dpend_analysis::lyapunov::random_frame(SEED);
    let mut e = One::<4> {
        y: y0,
        v: frame,
        m: [0.0; 2],
    };
    let coupled = p.coupling() != 0.0;
    let every = renorm_steps.max(1);
    let (mut ln_sum, mut fli) = (0.0f64, 0.0f64);
    for (n, (t, hs, last)) in steps(dt, t_end).enumerate() {
        e = if coupled {
            step_one::<true, 4>(&co, &e, t, hs)
        } else {
            step_one::<false, 4>(&co, &e, t, hs)
        };
        if (n + 1) % every == 0 || last {
            for q in 0..4 {
                let nrm = normalise_one(&mut e.v[q]);
                if q == 0 {
                    ln_sum += nrm.ln();
                    fli = fli.max(ln_sum);
                }
            }
        }
    }
    OrbitIndicators {
        y: e.y,
        megno: 2.0 * e.m[0] / t_end,
        mean_megno: e.m[1] / t_end,
        ln_norm: ln_sum,
        fli,
        sali: sali_of(&e.v[0], &e.v[1]),
        gali: [gali_of(&e.v, 2), gali_of(&e.v, 3), gali_of(&e.v, 4)],
    }
}

/// A chunk of [`LANES`] pendulums' extended states.
#[derive(Debug, Clone, Copy)]
struct Chunk<const NV: usize> {
    y: State,
    v: [State; NV],
    m: [V; 2],
}

impl<const NV: usize> Chunk<NV> {
    const ZERO: Self = Self {
        y: [[0.0; LANES]; 4],
        v: [[[0.0; LANES]; 4]; NV],
        m: [[0.0; LANES]; 2],
    };

    #[inline(always)]
    fn lane(&self, i: usize) -> One<NV> {
        let mut o = One {
            y: [self.y[0][i], self.y[1][i], self.y[2][i], self.y[3][i]],
            v: [[0.0; 4]; NV],
            m: [self.m[0][i], self.m[1][i]],
        };
        for q in 0..NV {
            let w = &self.v[q];
            o.v[q] = [w[0][i], w[1][i], w[2][i], w[3][i]];
        }
        o
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, o: &One<NV>) {
        for j in 0..4 {
            self.y[j][i] = o.y[j];
            for q in 0..NV {
                self.v[q][j][i] = o.v[q][j];
            }
        }
        self.m[0][i] = o.m[0];
        self.m[1][i] = o.m[1];
    }
}

/// The derivative of a chunk at `s` into `out` (lane `sin_cos`; every
/// angle within range). Short lane loops, each a call of one lane's scalar
/// function: the state with its auxiliaries, then each vector's `J v`, then
/// the MEGNO integrands, so that every loop vectorises.
#[inline(always)]
fn chunk_rhs<const C: bool, const NV: usize>(
    co: &[[f64; LANES]; 7],
    e: &Chunk<NV>,
    s: f64,
    tos: f64,
    out: &mut Chunk<NV>,
) {
    let (s1, c1) = lanes::sin_cos(&e.y[0]);
    let (s2, c2) = lanes::sin_cos(&e.y[1]);
    let mut aux = [[0.0; LANES]; 9];
    for i in 0..LANES {
        let c = [
            co[0][i], co[1][i], co[2][i], co[3][i], co[4][i], co[5][i], co[6][i],
        ];
        let y = [e.y[0][i], e.y[1][i], e.y[2][i], e.y[3][i]];
        let (f, a) = state_one::<C>(&c, &[s1[i], c1[i], s2[i], c2[i]], &y);
        for j in 0..4 {
            out.y[j][i] = f[j];
        }
        for j in 0..9 {
            aux[j][i] = a[j];
        }
    }
    for q in 0..NV {
        let (w, o) = (&e.v[q], &mut out.v[q]);
        for i in 0..LANES {
            let c = [
                co[0][i], co[1][i], co[2][i], co[3][i], co[4][i], co[5][i], co[6][i],
            ];
            let a = [
                aux[0][i], aux[1][i], aux[2][i], aux[3][i], aux[4][i], aux[5][i], aux[6][i],
                aux[7][i], aux[8][i],
            ];
            let y = [e.y[0][i], e.y[1][i], e.y[2][i], e.y[3][i]];
            let d = jvp_one(&c, &a, &y, &[w[0][i], w[1][i], w[2][i], w[3][i]]);
            for j in 0..4 {
                o[j][i] = d[j];
            }
        }
    }
    for i in 0..LANES {
        let (w, d) = (&e.v[0], &out.v[0]);
        let (a, b) = megno_rhs_one(
            &[w[0][i], w[1][i], w[2][i], w[3][i]],
            &[d[0][i], d[1][i], d[2][i], d[3][i]],
            e.m[0][i],
            s,
            tos,
        );
        out.m[0][i] = a;
        out.m[1][i] = b;
    }
}

/// `e + a k` into `out`, component by component (`axpy_one`'s operations).
#[inline(always)]
fn chunk_axpy<const NV: usize>(e: &Chunk<NV>, a: f64, k: &Chunk<NV>, out: &mut Chunk<NV>) {
    for j in 0..4 {
        for i in 0..LANES {
            out.y[j][i] = madd(a, k.y[j][i], e.y[j][i]);
        }
    }
    for q in 0..NV {
        for j in 0..4 {
            for i in 0..LANES {
                out.v[q][j][i] = madd(a, k.v[q][j][i], e.v[q][j][i]);
            }
        }
    }
    for j in 0..2 {
        for i in 0..LANES {
            out.m[j][i] = madd(a, k.m[j][i], e.m[j][i]);
        }
    }
}

/// The stages and the stage argument of a chunk's step.
struct Work<const NV: usize> {
    k: [Chunk<NV>; 4],
    arg: Chunk<NV>,
}

/// One RK4 step of a chunk, in place.
#[inline(always)]
fn chunk_step<const C: bool, const NV: usize>(
    co: &[[f64; LANES]; 7],
    e: &mut Chunk<NV>,
    w: &mut Work<NV>,
    t: f64,
    hs: f64,
) {
    if !lanes::angles_within(&e.y, 0.5 * TRIG_LIMIT) {
        for i in 0..LANES {
            let c = std::array::from_fn(|j| co[j][i]);
            let o = step_one::<C, NV>(&c, &e.lane(i), t, hs);
            e.set_lane(i, &o);
        }
        return;
    }
    let half = hs * 0.5;
    let (sm, se) = (t + half, t + hs);
    let (tm, te) = (two_over(sm), two_over(se));
    let Work { k, arg } = w;
    let [k1, k2, k3, k4] = k;
    chunk_rhs::<C, NV>(co, e, t, two_over(t), k1);
    chunk_axpy(e, half, k1, arg);
    chunk_rhs::<C, NV>(co, arg, sm, tm, k2);
    chunk_axpy(e, half, k2, arg);
    chunk_rhs::<C, NV>(co, arg, sm, tm, k3);
    chunk_axpy(e, hs, k3, arg);
    chunk_rhs::<C, NV>(co, arg, se, te, k4);
    let h6 = hs / 6.0;
    let inc = dpend_ode::rk4::increment;
    for j in 0..4 {
        for i in 0..LANES {
            e.y[j][i] = inc(
                e.y[j][i], k1.y[j][i], k2.y[j][i], k3.y[j][i], k4.y[j][i], h6,
            );
        }
    }
    for q in 0..NV {
        for j in 0..4 {
            for i in 0..LANES {
                let (a, b, c, d) = (k1.v[q][j][i], k2.v[q][j][i], k3.v[q][j][i], k4.v[q][j][i]);
                e.v[q][j][i] = inc(e.v[q][j][i], a, b, c, d, h6);
            }
        }
    }
    for j in 0..2 {
        for i in 0..LANES {
            e.m[j][i] = inc(
                e.m[j][i], k1.m[j][i], k2.m[j][i], k3.m[j][i], k4.m[j][i], h6,
            );
        }
    }
}

/// The indicator `which` of every member of a tile, RK4 lanes at step `dt`
/// to `t_end`, renormalised every `renorm_steps` steps (and after the last).
#[inline(always)]
pub(crate) fn tile<const C: bool>(
    which: Indicator,
    renorm_steps: usize,
    members: &[Member],
    dt: f64,
    t_end: f64,
    out: &mut [f64],
) {
    match which.vectors() {
        1 => tile_nv::<C, 1>(which, renorm_steps, members, dt, t_end, out),
        2 => tile_nv::<C, 2>(which, renorm_steps, members, dt, t_end, out),
        3 => tile_nv::<C, 3>(which, renorm_steps, members, dt, t_end, out),
        4 => tile_nv::<C, 4>(which, renorm_steps, members, dt, t_end, out),
        _ => out.fill(f64::NAN),
    }
}

#[inline(always)]
fn tile_nv<const C: bool, const NV: usize>(
    which: Indicator,
    renorm_steps: usize,
    members: &[Member],
    dt: f64,
    t_end: f64,
    out: &mut [f64],
) {
    let n = members.len();
    let nch = n.div_ceil(LANES);
    let frame = dpend_analysis::lyapunov::random_frame(SEED);
    let mut co = vec![[[0.0; LANES]; 7]; nch];
    let mut ch = vec![Chunk::<NV>::ZERO; nch];
    let mut work = Work::<NV> {
        k: [Chunk::ZERO; 4],
        arg: Chunk::ZERO,
    };
    for slot in 0..nch * LANES {
        // Padding lanes copy the first member.
        let m = &members[if slot < n { slot } else { 0 }];
        let (c, l) = (slot / LANES, slot % LANES);
        let cf = coefficients(&m.pendulum);
        for j in 0..7 {
            co[c][j][l] = cf[j];
        }
        let one = One::<NV> {
            y: m.y0,
            v: std::array::from_fn(|q| frame[q]),
            m: [0.0; 2],
        };
        ch[c].set_lane(l, &one);
    }
    let every = renorm_steps.max(1);
    let mut ln_sum = vec![[0.0f64; LANES]; nch];
    let mut fli = vec![[0.0f64; LANES]; nch];
    for (k, (t, hs, last)) in steps(dt, t_end).enumerate() {
        for c in 0..nch {
            chunk_step::<C, NV>(&co[c], &mut ch[c], &mut work, t, hs);
        }
        if (k + 1) % every == 0 || last {
            for c in 0..nch {
                for i in 0..LANES {
                    let mut o = ch[c].lane(i);
                    for q in 0..NV {
                        let nrm = normalise_one(&mut o.v[q]);
                        if q == 0 {
                            ln_sum[c][i] += nrm.ln();
                            fli[c][i] = fli[c][i].max(ln_sum[c][i]);
                        }
                    }
                    ch[c].set_lane(i, &o);
                }
            }
        }
    }
    for i in 0..n {
        let (c, l) = (i / LANES, i % LANES);
        let o = ch[c].lane(l);
        out[i] = match which {
            Indicator::Megno => o.m[1] / t_end,
            Indicator::Fli => fli[c][l],
            Indicator::Sali => sali_of(&o.v[0], &o.v[1 % NV]),
            Indicator::Gali(k) => gali_of(&o.v, k.min(NV)),
        };
    }
}
