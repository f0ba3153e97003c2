//! Fast chaos indicators of one orbit: MEGNO, the fast Lyapunov indicator,
//! SALI and GALI_k, all from one integration of the variational equations.
//!
//! Along an orbit `y(t)` with deviation vectors `v_k' = J(t, y) v_k`
//! (`J = ∂f/∂y`, the same tangent flow as [`spectrum`](super::spectrum)),
//! with `s = t − t0`:
//!
//! - **MEGNO** (mean exponential growth factor of nearby orbits; Cincotta &
//!   Simó 2000): `Y(t) = (2/s) ∫₀ˢ (v̇·v / v·v) σ dσ` and its running mean
//!   `⟨Y⟩(t) = (1/s) ∫₀ˢ Y dσ`. `⟨Y⟩ → 2` on a quasi-periodic orbit (a
//!   torus with shear), `→ 0` on a stable periodic orbit without shear, and
//!   grows like `λ1 s / 2` on a chaotic one. Computed by two extra
//!   components of the ODE, `ỹ' = (v̇·v / v·v) s`, `ȳ' = 2 ỹ / s`
//!   (Goździewski et al. 2001), `Y = 2 ỹ / s`, `⟨Y⟩ = ȳ / s`; the integrand
//!   does not depend on `|v|`, so renormalising `v` changes nothing.
//! - **FLI** (fast Lyapunov indicator; Froeschlé, Lega & Gonczi 1997):
//!   `FLI(t) = sup_{σ ≤ s} ln |v(σ)|` for `|v(0)| = 1`, here the supremum
//!   over the sample instants (every `tau`). Linear in `ln s` on regular
//!   orbits, linear in `s` (slope `λ1`) on chaotic ones.
//! - **SALI** (smaller alignment index; Skokos 2001): for two deviation
//!   vectors, normalised, `SALI = min(|v̂1 + v̂2|, |v̂1 − v̂2|)`. On a chaotic
//!   orbit both vectors turn to the most unstable direction and SALI falls
//!   like `e^{−(λ1 − λ2) s}`; on a regular orbit of a two-degree-of-freedom
//!   Hamiltonian system it stays away from 0.
//! - **GALI_k** (generalised alignment index; Skokos, Bountis & Antonopoulos
//!   2007): the volume spanned by `k` normalised deviation vectors, the
//!   product of the singular values of `[v̂1 … v̂k]` (here `√det(VᵀV)` by a
//!   Gram–Schmidt QR). Chaotic: `GALI_k ∝ e^{−[(λ1−λ2) + … + (λ1−λk)] s}`;
//!   on a regular orbit of `N` degrees of freedom, constant for `k ≤ N`
//!   and `∝ s^{−2(k−N)}` for `k > N` (the pendulum: `N = 2`, so GALI_2
//!   constant, GALI_3 ∝ `s⁻²`, GALI_4 ∝ `s⁻⁴`).
//!
//! One integration carries the state, four deviation vectors (MEGNO and
//! the FLI use the first, SALI the first two, GALI_k the first `k`) and the
//! two MEGNO integrals: a system of 22 components, integrated by the chosen
//! [`Integrator`] interval by interval. After every interval `tau` each
//! vector is divided by its own norm (not orthogonalised: the alignment is
//! what SALI and GALI measure), the logarithm of the first one's norm going
//! into the FLI. The initial vectors are a random orthonormal set drawn
//! from `seed` (SALI and GALI start at `√2` and 1). SALI and GALI_k are
//! recorded until they fall below `floor`: below about 10⁻¹⁴ the vectors
//! are parallel to round-off and the index only measures rounding; the
//! time they fell below it is reported.
//!
//! # References
//! - P. M. Cincotta, C. Simó, "Simple tools to study global dynamics in
//!   non-axisymmetric galactic potentials — I", Astron. Astrophys. Suppl.
//!   Ser. 147 (2000) 205–228, doi:10.1051/aas:2000108.
//! - K. Goździewski, E. Bois, A. J. Maciejewski, L. Kiseleva-Eggleton,
//!   "Global dynamics of planetary systems with the MEGNO criterion",
//!   Astron. Astrophys. 378 (2001) 569–586, doi:10.1051/0004-6361:20011189.
//! - C. Froeschlé, E. Lega, R. Gonczi, "Fast Lyapunov indicators.
//!   Application to asteroidal motion", Celest. Mech. Dyn. Astron. 67
//!   (1997) 41–62, doi:10.1023/A:1008276418601.
//! - Ch. Skokos, "Alignment indices: a new, simple method for determining
//!   the ordered or chaotic nature of orbits", J. Phys. A 34 (2001)
//!   10029–10043, doi:10.1088/0305-4470/34/47/309.
//! - Ch. Skokos, T. C. Bountis, Ch. Antonopoulos, "Geometrical properties
//!   of local dynamics in Hamiltonian systems: the Generalized Alignment
//!   Index (GALI) method", Physica D 231 (2007) 30–54,
//!   doi:10.1016/j.physd.2007.04.004.

use super::{check_positive, check_state, orthonormalize, Flow, Integrator};
use crate::error::{invalid, AnalysisError};
use dpend_ode::{Jacobian, OdeError, Stats, System};

/// Options of [`indicators`].
///
/// *Options* (defaults):
/// - `duration` (200.0): the integration time;
/// - `tau` (0.5): the sample and renormalisation interval (`λ1 tau` must
///   stay below about 700; the FLI's supremum is over these instants);
/// - `floor` (1e-14): SALI and GALI_k are followed until they fall below
///   it (then frozen there, with the time it happened);
/// - `seed` (1): the random orthonormal initial deviation vectors;
/// - `integrator` ([`Integrator::default`]: DOP853 at 1e-10).
///
/// ```
/// use dpend_analysis::lyapunov::IndicatorOptions;
/// let o = IndicatorOptions::default();
/// assert_eq!((o.duration, o.tau, o.floor, o.seed), (200.0, 0.5, 1e-14, 1));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndicatorOptions {
    /// Integration time, > 0.
    pub duration: f64,
    /// Sample and renormalisation interval, > 0 and <= `duration`.
    pub tau: f64,
    /// Lowest SALI/GALI value followed, in (0, 1).
    pub floor: f64,
    /// Seed of the initial deviation vectors.
    pub seed: u64,
    /// Integrator and tolerances.
    pub integrator: Integrator,
}

impl Default for IndicatorOptions {
    fn default() -> Self {
        Self {
            duration: 200.0,
            tau: 0.5,
            floor: 1e-14,
            seed: 1,
            integrator: Integrator::default(),
        }
    }
}

/// The indicators at one sample instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndicatorSample {
    /// Time.
    pub t: f64,
    /// The state of the orbit.
    pub y: [f64; 4],
    /// MEGNO `Y(t)`.
    pub megno: f64,
    /// Its running mean `⟨Y⟩(t)`.
    pub mean_megno: f64,
    /// `ln |v1(t)|` (`|v1(0)| = 1`).
    pub ln_norm: f64,
    /// The fast Lyapunov indicator (the largest `ln_norm` so far).
    pub fli: f64,
    /// SALI (frozen at its last value above the floor).
    pub sali: f64,
    /// GALI_2, GALI_3, GALI_4 (each frozen at its last value above the floor).
    pub gali: [f64; 3],
}

/// What [`indicators`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Indicators {
    /// The indicators at the end of the run (the last sample).
    pub last: IndicatorSample,
    /// When SALI fell below the floor (None: it did not).
    pub sali_floor_time: Option<f64>,
    /// When GALI_2, GALI_3, GALI_4 fell below the floor.
    pub gali_floor_time: [Option<f64>; 3],
    /// Every sample, the first at `t0` (MEGNO 0, FLI 0, SALI √2 at most,
    /// GALI 1).
    pub history: Vec<IndicatorSample>,
    /// The state at the end.
    pub final_state: [f64; 4],
    /// Work of the integration.
    pub stats: Stats,
}

/// The state, four deviation vectors and the MEGNO integrals `ỹ`, `ȳ`.
struct IndicatorSystem<'a, S> {
    sys: &'a S,
    t0: f64,
}

const M: usize = 22;

impl<S: Jacobian<4>> System<M> for IndicatorSystem<'_, S> {
    #[inline]
    fn rhs(&self, t: f64, big: &[f64; M]) -> [f64; M] {
        let y = [big[0], big[1], big[2], big[3]];
        let f = self.sys.rhs(t, &y);
        let j = self.sys.jacobian(t, &y);
        let mut out = [0.0; M];
        out[..4].copy_from_slice(&f);
        for k in 0..4 {
            let base = 4 + 4 * k;
            for r in 0..4 {
                let mut acc = 0.0;
                for c in 0..4 {
                    acc += j[r][c] * big[base + c];
                }
                out[base + r] = acc;
            }
        }
        // MEGNO from the first vector: the growth rate v̇·v / v·v.
        let (mut vv, mut dv) = (0.0, 0.0);
        for r in 0..4 {
            vv += big[4 + r] * big[4 + r];
            dv += out[4 + r] * big[4 + r];
        }
        let s = t - self.t0;
        out[20] = if vv > 0.0 { dv / vv * s } else { 0.0 };
        out[21] = if s > 0.0 { 2.0 * big[20] / s } else { 0.0 };
        out
    }
}

/// A random orthonormal set of four vectors from `seed`.
pub fn random_frame(seed: u64) -> [[f64; 4]; 4] {
    let mut st = seed;
    loop {
        let mut v = [[0.0; 4]; 4];
        for row in &mut v {
            for x in row.iter_mut() {
                // Uniform in [−1, 1) from the 0–1 test's splitmix64 stream.
                *x = 2.0 * crate::zero_one::uniform(&mut st) - 1.0;
            }
        }
        let r = orthonormalize(&mut v);
        // A nearly dependent draw (never in practice): draw again.
        if r.iter().all(|r| *r > 1e-3) {
            return v;
        }
    }
}

/// SALI of two unit vectors: `min(|a + b|, |a − b|)`.
pub fn sali_of(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let (mut p, mut m) = (0.0, 0.0);
    for i in 0..4 {
        p += (a[i] + b[i]) * (a[i] + b[i]);
        m += (a[i] - b[i]) * (a[i] - b[i]);
    }
    p.sqrt().min(m.sqrt())
}

/// GALI_2, GALI_3, GALI_4 of four unit vectors: the volumes `|R_11 … R_kk|`
/// of the QR of the first `k` of them (Gram–Schmidt with reorthogonalisation).
pub fn gali_of(v: &[[f64; 4]; 4]) -> [f64; 3] {
    let mut q = *v;
    let r = orthonormalize(&mut q);
    let mut out = [0.0; 3];
    let mut vol = r[0];
    for k in 1..4 {
        vol *= r[k];
        out[k - 1] = vol;
    }
    out
}

fn check_options(t0: f64, y0: &[f64; 4], o: &IndicatorOptions) -> Result<(), AnalysisError> {
    check_state(t0, y0)?;
    check_positive("duration", o.duration)?;
    check_positive("tau", o.tau)?;
    if o.tau > o.duration {
        return invalid("tau", o.tau, "must be <= duration");
    }
    if o.duration / o.tau > 1e7 {
        return invalid(
            "tau",
            o.tau,
            "gives more than 10^7 samples over the duration",
        );
    }
    if !(o.floor > 0.0 && o.floor < 1.0) {
        return invalid("floor", o.floor, "must be in (0, 1)");
    }
    o.integrator.check()
}

/// MEGNO, FLI, SALI and GALI_2..4 of the orbit of `sys` through `(t0, y0)`
/// (see the [module docs](self) for the definitions and how they are
/// computed).
///
/// # Errors
/// [`AnalysisError::InvalidOption`] for bad options or a non-finite start;
/// an integration error (naming the time) if the orbit or its deviation
/// vectors blow up.
///
/// ```
/// use dpend_analysis::lyapunov::{indicators, IndicatorOptions};
/// use dpend_models::Pendulum;
/// let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
/// let o = IndicatorOptions { duration: 100.0, ..IndicatorOptions::default() };
/// // An oscillation of both modes: regular (a torus), MEGNO tending to 2
/// // (1.73 at t = 100).
/// let r = indicators(&p, 0.0, [0.5, -0.5, 0.0, 0.0], &o)?;
/// assert!((r.last.mean_megno - 2.0).abs() < 0.5);
/// // Problem S: chaotic, MEGNO far above 2 and SALI at the floor.
/// let c = indicators(&p, 0.0, [2.0, 2.5, 0.0, 0.0], &o)?;
/// assert!(c.last.mean_megno > 10.0 && c.sali_floor_time.is_some());
/// # Ok::<(), dpend_analysis::AnalysisError>(())
/// ```
pub fn indicators<S: Jacobian<4>>(
    sys: &S,
    t0: f64,
    y0: [f64; 4],
    opts: &IndicatorOptions,
) -> Result<Indicators, AnalysisError> {
    check_options(t0, &y0, opts)?;
    let isys = IndicatorSystem { sys, t0 };
    let mut flow = Flow::new(&isys, opts.integrator);
    let mut v = random_frame(opts.seed);
    let n = (opts.duration / opts.tau - 1e-9).ceil().max(1.0) as usize;
    let mut history = Vec::with_capacity(n + 1);
    let mut sample = IndicatorSample {
        t: t0,
        y: y0,
        megno: 0.0,
        mean_megno: 0.0,
        ln_norm: 0.0,
        fli: 0.0,
        sali: sali_of(&v[0], &v[1]),
        gali: gali_of(&v),
    };
    history.push(sample);
    let mut sali_floor_time = None;
    let mut gali_floor_time = [None; 3];
    let (mut y, mut yt, mut yb) = (y0, 0.0, 0.0);
    let mut ln_sum = 0.0;
    for k in 1..=n {
        let (ta, tb) = (
            t0 + (k - 1) as f64 * opts.tau,
            if k == n {
                t0 + opts.duration
            } else {
                t0 + k as f64 * opts.tau
            },
        );
        let mut big = [0.0; M];
        big[..4].copy_from_slice(&y);
        for (i, vi) in v.iter().enumerate() {
            big[4 + 4 * i..8 + 4 * i].copy_from_slice(vi);
        }
        big[20] = yt;
        big[21] = yb;
        let out = flow.advance(ta, big, tb)?;
        y.copy_from_slice(&out[..4]);
        for (i, vi) in v.iter_mut().enumerate() {
            vi.copy_from_slice(&out[4 + 4 * i..8 + 4 * i]);
            let nrm = vi.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(nrm.is_finite() && nrm > 0.0) {
                return Err(AnalysisError::Ode(OdeError::NonFinite { t: tb }));
            }
            if i == 0 {
                ln_sum += nrm.ln();
            }
            for x in vi.iter_mut() {
                *x /= nrm;
            }
        }
        (yt, yb) = (out[20], out[21]);
        let s = tb - t0;
        sample.t = tb;
        sample.y = y;
        sample.megno = 2.0 * yt / s;
        sample.mean_megno = yb / s;
        sample.ln_norm = ln_sum;
        sample.fli = sample.fli.max(ln_sum);
        if sali_floor_time.is_none() {
            let sa = sali_of(&v[0], &v[1]);
            if sa < opts.floor {
                sali_floor_time = Some(tb);
            } else {
                sample.sali = sa;
            }
        }
        let g = gali_of(&v);
        for i in 0..3 {
            if gali_floor_time[i].is_none() {
                if g[i] < opts.floor {
                    gali_floor_time[i] = Some(tb);
                } else {
                    sample.gali[i] = g[i];
                }
            }
        }
        history.push(sample);
    }
    Ok(Indicators {
        last: sample,
        sali_floor_time,
        gali_floor_time,
        history,
        final_state: y,
        stats: flow.stats,
    })
}
