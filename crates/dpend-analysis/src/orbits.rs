//! Periodic orbits of the conservative pendulum: found by Newton shooting on
//! the Poincaré return map at fixed energy, with their period and Floquet
//! multipliers.
//!
//! *The map.* The section is `θ2 = 0 (mod 2π)` crossed with `ω2 > 0` (the
//! default of [`crate::poincare`]). At a fixed energy `E` a point of the
//! section is given by `u = (θ1, p1)`; `p2` follows from `H(θ1, 0, p1, p2) =
//! E`, the root with `ω2 > 0`. The return map `P` carries `u` to the next
//! crossing; a period-`k` orbit is a fixed point of `P^k`, found by Newton's
//! method on `F(u) = P^k(u) − u` (the angle difference wrapped into
//! (−π, π], so rotating orbits count).
//!
//! *Its derivative.* The flow and its monodromy `Φ = ∂x(t)/∂x(0)` are
//! integrated together (the tangent system of the state and four vectors,
//! DOP853 at 10⁻¹² by default) to the `k`-th crossing. A change `δu` of the
//! start moves the state by `δx0 = S δu`, `S` keeping the energy fixed
//! (`δp2 = (ṗ1 δθ1 − θ̇1 δp1) / θ̇2`, since `∂H/∂θ = −ṗ` and `∂H/∂p = θ̇`);
//! the crossing moves in time by `δt = −(Φ δx0)_θ2 / θ̇2(x1)` so that the
//! end stays on the section; so `DP = R (I − f(x1) e_θ2ᵀ / θ̇2(x1)) Φ S`,
//! `R` picking `(θ1, p1)`. Newton steps are damped (halved up to eight
//! times) when they would leave the allowed region or increase the residual.
//!
//! *Stability.* For the conservative pendulum `det DP = 1`: the multipliers
//! are `λ, 1/λ` with `λ + 1/λ = tr DP` — elliptic (a centre, an island in
//! the section) for `|tr DP| < 2`, hyperbolic (a saddle) for `|tr DP| > 2`
//! (inverse hyperbolic when `tr DP < −2`). The full monodromy over the
//! period has two more multipliers at 1 (the flow and the energy), so
//! `tr Φ = 2 + tr DP` (checked in the tests).
//!
//! *Without a section.* [`find_periodic_orbit_flow`] shoots on the flow
//! with the period unknown (a phase condition and the energy as
//! constraints), for orbits that never cross `θ2 = 0`;
//! [`search_near_returns`] seeds it from the near-returns of a long orbit.
//!
//! # References
//! - M. Hénon, "On the numerical computation of Poincaré maps", Physica D 5
//!   (1982) 412–414, doi:10.1016/0167-2789(82)90034-3.
//! - P. Cvitanović et al., *Chaos: Classical and Quantum*, ChaosBook.org,
//!   ch. "Fixed points, and how to get them" (Newton shooting on a section).

use crate::error::{invalid, AnalysisError};
use crate::lyapunov::TangentSystem;
use crate::poincare::wrap_angle;
use crate::Integrator;
use dpend_models::Pendulum;
use dpend_ode::{Direction, Event, Output, Record, System};
use rayon::prelude::*;
use std::ops::ControlFlow;

pub mod flow;
pub use flow::{
    find_periodic_orbit_flow, near_returns, same_orbit, search_near_returns, velocity_scale,
    FlowOptions, FlowOrbit, NearReturn, NearReturnSearch, NearReturns,
};

/// Options of [`find_periodic_orbit`].
///
/// *Options* (defaults): `returns` (1: a fixed point of the return map;
/// `k` for period-`k`), `tol` (1e-10: the largest `|P^k(u) − u|` accepted),
/// `max_iterations` (40), `t_max` (500 s: the longest wait for `k`
/// returns), `integrator` (DOP853 at 1e-12).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitOptions {
    /// Returns to the section per period, >= 1.
    pub returns: usize,
    /// Convergence tolerance on the section coordinates, > 0.
    pub tol: f64,
    /// Most Newton iterations, >= 1.
    pub max_iterations: usize,
    /// Longest time to wait for the returns, s (> 0).
    pub t_max: f64,
    /// The integrator of the flow and its monodromy.
    pub integrator: Integrator,
}

impl Default for OrbitOptions {
    fn default() -> Self {
        Self {
            returns: 1,
            tol: 1e-10,
            max_iterations: 40,
            t_max: 500.0,
            integrator: Integrator::dop853(1e-12),
        }
    }
}

/// How a periodic orbit responds to perturbations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stability {
    /// `|tr DP| < 2`: multipliers `e^{±iφ}`, a centre (an island).
    Elliptic,
    /// `tr DP > 2`: real multipliers `λ > 1`, `1/λ`, a saddle.
    Hyperbolic,
    /// `tr DP < −2`: real multipliers `λ < −1`, `1/λ`, a saddle with reflection.
    InverseHyperbolic,
    /// `|tr DP| = 2` to the tolerance: a bifurcation point.
    Parabolic,
}

impl Stability {
    /// The name (`elliptic`, `hyperbolic`, `inverse-hyperbolic`, `parabolic`).
    pub fn name(self) -> &'static str {
        match self {
            Stability::Elliptic => "elliptic",
            Stability::Hyperbolic => "hyperbolic",
            Stability::InverseHyperbolic => "inverse-hyperbolic",
            Stability::Parabolic => "parabolic",
        }
    }
}

/// A periodic orbit.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicOrbit {
    /// The canonical state on the section where the orbit was found.
    pub state: [f64; 4],
    /// Its energy.
    pub energy: f64,
    /// The period, s.
    pub period: f64,
    /// Returns to the section per period.
    pub returns: usize,
    /// The `returns` section points `(θ1, ω1)` of the orbit, in time order
    /// (θ1 wrapped into (−π, π]).
    pub section_points: Vec<[f64; 2]>,
    /// The derivative of the period map on the section, `DP` (2 × 2, in
    /// `(θ1, p1)`).
    pub dp: [[f64; 2]; 2],
    /// The monodromy matrix over one period (4 × 4, canonical coordinates).
    pub monodromy: [[f64; 4]; 4],
    /// The multipliers of `DP`: `(re, im)` of `λ` and `1/λ`.
    pub multipliers: [(f64, f64); 2],
    /// The stability verdict from `tr DP`.
    pub stability: Stability,
    /// `max |P^k(u) − u|` at the solution.
    pub residual: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// `p2` with `H(θ1, 0, p1, p2) = energy` and `ω2 > 0`, if there is one.
pub fn section_state(p: &Pendulum, energy: f64, theta1: f64, p1: f64) -> Option<[f64; 4]> {
    let [j1, j2, k, g1, g2] = p.coefficients();
    let m12 = k * theta1.cos() + p.coupling();
    let det = j1 * j2 - m12 * m12;
    // H = (J2 p1² − 2 m12 p1 p2 + J1 p2²) / (2 det) − G1 cos θ1 − G2.
    let a = j1 / (2.0 * det);
    let b = -m12 * p1 / det;
    let c = j2 * p1 * p1 / (2.0 * det) - g1 * theta1.cos() - g2 - energy;
    let disc = b * b - 4.0 * a * c;
    if !(disc >= 0.0 && det > 0.0) {
        return None;
    }
    // ω2 = (J1 p2 − m12 p1) / det > 0: the larger root.
    let p2 = (-b + disc.sqrt()) / (2.0 * a);
    let y = [theta1, 0.0, p1, p2];
    (p.velocities(&y)[1] > 0.0).then_some(y)
}

/// The state, the monodromy and the time at the `k`-th return to the
/// section from `x0` (at `t = 0`).
struct Return {
    x: [f64; 4],
    phi: [[f64; 4]; 4],
    t: f64,
    points: Vec<[f64; 2]>,
}

fn flow_to_return(
    p: &Pendulum,
    x0: [f64; 4],
    opts: &OrbitOptions,
) -> Result<Option<Return>, AnalysisError> {
    let ts = TangentSystem::<Pendulum, 4, 20>::new(*p);
    let big0 = ts.pack(&x0, &TangentSystem::<Pendulum, 4, 20>::identity());
    let ev = Event::new(|_t, y: &[f64; 20]| y[1].sin()).direction(Direction::Rising);
    let mut n = 0;
    let mut last = None;
    let mut points = Vec::with_capacity(opts.returns);
    opts.integrator
        .run_until(ts, 0.0, big0, opts.t_max, &Output::End, &[ev], |r| {
            if let Record::Event(h) = r {
                // The start itself (t = 0) is not a return; sin θ2 also
                // vanishes at θ2 = π (cos θ2 < 0), not on the section.
                if h.t > 0.0 && h.y[1].cos() > 0.0 {
                    n += 1;
                    let (x, _) = ts.unpack(&h.y);
                    points.push([wrap_angle(x[0]), p.velocities(&x)[0]]);
                    if n == opts.returns {
                        last = Some((h.t, h.y));
                        return ControlFlow::Break(());
                    }
                }
            }
            ControlFlow::Continue(())
        })?;
    Ok(last.map(|(t, big)| {
        let (x, v) = ts.unpack(&big);
        // v[k] is column k of Φ (the image of e_k): transpose to rows.
        let mut phi = [[0.0; 4]; 4];
        for (c, col) in v.iter().enumerate() {
            for r in 0..4 {
                phi[r][c] = col[r];
            }
        }
        Return { x, phi, t, points }
    }))
}

/// `F(u) = P^k(u) − u` (angle wrapped) and `DP` at `u`.
struct Shot {
    f: [f64; 2],
    dp: [[f64; 2]; 2],
    ret: Return,
    x0: [f64; 4],
}

fn shoot(
    p: &Pendulum,
    energy: f64,
    u: [f64; 2],
    opts: &OrbitOptions,
) -> Result<Option<Shot>, AnalysisError> {
    let Some(x0) = section_state(p, energy, u[0], u[1]) else {
        return Ok(None);
    };
    let Some(ret) = flow_to_return(p, x0, opts)? else {
        return Ok(None);
    };
    let f0 = p.rhs(0.0, &x0);
    let f1 = p.rhs(0.0, &ret.x);
    // S: (δθ1, δp1) → δx0 on the energy surface and the section.
    let s = [
        [1.0, 0.0],
        [0.0, 0.0],
        [0.0, 1.0],
        [f0[2] / f0[1], -f0[0] / f0[1]],
    ];
    // Φ S, then the time shift back onto the section, then rows θ1, p1.
    let mut ps = [[0.0; 2]; 4];
    for r in 0..4 {
        for c in 0..2 {
            ps[r][c] = (0..4).map(|m| ret.phi[r][m] * s[m][c]).sum();
        }
    }
    let mut dp = [[0.0; 2]; 2];
    for (i, row) in [0usize, 2].into_iter().enumerate() {
        for c in 0..2 {
            dp[i][c] = ps[row][c] - f1[row] * ps[1][c] / f1[1];
        }
    }
    let f = [wrap_angle(ret.x[0] - u[0]), ret.x[2] - u[1]];
    Ok(Some(Shot { f, dp, ret, x0 }))
}

fn norm(f: &[f64; 2]) -> f64 {
    f[0].abs().max(f[1].abs())
}

fn check(energy: f64, seed: &[f64; 2], opts: &OrbitOptions) -> Result<(), AnalysisError> {
    if !energy.is_finite() {
        return invalid("energy", energy, "must be finite");
    }
    if !(seed[0].is_finite() && seed[1].is_finite()) {
        return invalid("seed", format!("{seed:?}"), "must be finite");
    }
    if opts.returns == 0 || opts.returns > 1000 {
        return invalid("returns", opts.returns, "must be in 1..=1000");
    }
    if !(opts.tol > 0.0 && opts.tol < 1.0) {
        return invalid("tol", opts.tol, "must be in (0, 1)");
    }
    if opts.max_iterations == 0 || opts.max_iterations > 10_000 {
        return invalid(
            "max_iterations",
            opts.max_iterations,
            "must be in 1..=10000",
        );
    }
    if !(opts.t_max.is_finite() && opts.t_max > 0.0) {
        return invalid("t_max", opts.t_max, "must be a finite number > 0");
    }
    opts.integrator.check()
}

/// The periodic orbit of energy `energy` through the section near the seed
/// `(θ1, ω1)` (the section's projection, as `dpend poincare` draws it), by
/// Newton shooting on `P^k` (see the [module docs](self)).
///
/// # Errors
/// [`AnalysisError::InvalidOption`] for bad options, a seed outside the
/// energetically allowed region; [`AnalysisError::NotConverged`] (with the
/// last residual) when Newton does not converge, the orbit does not return
/// within `t_max`, or a step cannot stay in the allowed region.
///
/// ```
/// use dpend_analysis::orbits::{find_periodic_orbit, OrbitOptions};
/// use dpend_models::Pendulum;
/// let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
/// // Near the bottom, the in-phase normal mode at θ1 = 0 (θ2 = 0, rising).
/// let o = find_periodic_orbit(&p, -29.3, [0.0, 0.1], &OrbitOptions::default())?;
/// assert!(o.residual < 1e-10 && o.period > 0.0);
/// assert!((o.dp[0][0] * o.dp[1][1] - o.dp[0][1] * o.dp[1][0] - 1.0).abs() < 1e-6);
/// # Ok::<(), dpend_analysis::AnalysisError>(())
/// ```
pub fn find_periodic_orbit(
    p: &Pendulum,
    energy: f64,
    seed: [f64; 2],
    opts: &OrbitOptions,
) -> Result<PeriodicOrbit, AnalysisError> {
    check(energy, &seed, opts)?;
    // (θ1, ω1) on the section → (θ1, p1): p1 = J1 ω1 + m12 ω2 needs ω2,
    // from the energy (the section's own seeding).
    let section = crate::poincare::PoincareSection::default();
    let Some(x) = crate::poincare::energy_seed(p, &section, energy, seed[0], seed[1])? else {
        return invalid(
            "seed",
            format!("{seed:?}"),
            "lies outside the region the energy allows on the section (θ2 = 0, ω2 > 0)",
        );
    };
    let mut u = [x[0], x[2]];
    let not_converged = |iterations: usize, residual: f64, why: &'static str| {
        Err(AnalysisError::NotConverged {
            what: why,
            iterations,
            residual,
        })
    };
    // Far from the orbit, Newton's steps need no 1e-12 flow: iterate with
    // the integrator at 1e-8 (a third of the steps of DOP853 at 1e-12) until
    // the residual is below 1e-6, then finish with the one asked for. Each
    // shot waits at most twice the last return time (plus 1 s) for its
    // returns, so a step towards an orbit that never comes back costs
    // little.
    let coarse = Integrator {
        rtol: opts.integrator.rtol.max(1e-8),
        atol: opts.integrator.atol.max(1e-8),
        ..opts.integrator
    };
    let mut fine = coarse == opts.integrator;
    let mut o = OrbitOptions {
        integrator: if fine { opts.integrator } else { coarse },
        ..*opts
    };
    let Some(mut shot) = shoot(p, energy, u, &o)? else {
        return not_converged(
            0,
            f64::INFINITY,
            "the seed's orbit does not return to the section within t_max",
        );
    };
    for it in 0..=opts.max_iterations {
        let r = norm(&shot.f);
        if fine && r < opts.tol {
            return Ok(orbit_of(p, energy, shot, opts.returns, it));
        }
        if !fine && r < 1e-6_f64.max(opts.tol) {
            fine = true;
            o.integrator = opts.integrator;
            match shoot(p, energy, u, &o)? {
                Some(s) => shot = s,
                None => {
                    return not_converged(
                        it,
                        r,
                        "the orbit does not return to the section within t_max",
                    )
                }
            }
            continue;
        }
        if it == opts.max_iterations {
            return not_converged(it, r, "Newton did not converge");
        }
        if it >= 25 && r > 1e-3 {
            return not_converged(it, r, "Newton is not converging (the residual stays large)");
        }
        o.t_max = opts.t_max.min(2.0 * shot.ret.t + 1.0);
        // (DP − I) Δu = −F.
        let a = [
            [shot.dp[0][0] - 1.0, shot.dp[0][1]],
            [shot.dp[1][0], shot.dp[1][1] - 1.0],
        ];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if !(det.is_finite() && det != 0.0) {
            return not_converged(it, r, "DP − I is singular (a parabolic orbit or a family)");
        }
        let du = [
            -(a[1][1] * shot.f[0] - a[0][1] * shot.f[1]) / det,
            -(-a[1][0] * shot.f[0] + a[0][0] * shot.f[1]) / det,
        ];
        let mut step = 1.0;
        let mut next = None;
        for _ in 0..9 {
            let v = [u[0] + step * du[0], u[1] + step * du[1]];
            if let Some(s) = shoot(p, energy, v, &o)? {
                if norm(&s.f) < r || step < 1.0 / 128.0 {
                    next = Some((v, s));
                    break;
                }
            }
            step *= 0.5;
        }
        let Some((v, s)) = next else {
            return not_converged(
                it,
                r,
                "a Newton step leaves the allowed region or the orbit does not return",
            );
        };
        u = v;
        shot = s;
    }
    not_converged(
        opts.max_iterations,
        norm(&shot.f),
        "Newton did not converge",
    )
}

/// The multipliers `λ, det/λ` of a 2 × 2 map with trace `tr` and
/// determinant `det`, and the stability verdict from `tr`.
fn pair_of(tr: f64, det: f64) -> ([(f64, f64); 2], Stability) {
    // λ² − tr λ + det = 0.
    let disc = tr * tr - 4.0 * det;
    let multipliers = if disc >= 0.0 {
        let s = disc.sqrt();
        let l1 = if tr >= 0.0 {
            0.5 * (tr + s)
        } else {
            0.5 * (tr - s)
        };
        [(l1, 0.0), (det / l1, 0.0)]
    } else {
        let im = 0.5 * (-disc).sqrt();
        [(0.5 * tr, im), (0.5 * tr, -im)]
    };
    let stability = if (tr.abs() - 2.0).abs() < 1e-9 {
        Stability::Parabolic
    } else if tr.abs() < 2.0 {
        Stability::Elliptic
    } else if tr > 0.0 {
        Stability::Hyperbolic
    } else {
        Stability::InverseHyperbolic
    };
    (multipliers, stability)
}

fn orbit_of(
    p: &Pendulum,
    energy: f64,
    shot: Shot,
    returns: usize,
    iterations: usize,
) -> PeriodicOrbit {
    let tr = shot.dp[0][0] + shot.dp[1][1];
    let det = shot.dp[0][0] * shot.dp[1][1] - shot.dp[0][1] * shot.dp[1][0];
    let (multipliers, stability) = pair_of(tr, det);
    let mut section_points = shot.ret.points.clone();
    // The start first (the k-th return is the start itself), then the others.
    section_points.rotate_right(1);
    section_points[0] = [wrap_angle(shot.x0[0]), p.velocities(&shot.x0)[0]];
    PeriodicOrbit {
        state: shot.x0,
        energy,
        period: shot.ret.t,
        returns,
        section_points,
        dp: shot.dp,
        monodromy: shot.ret.phi,
        multipliers,
        stability,
        residual: norm(&shot.f),
        iterations,
    }
}

/// Periodic orbits of energy `energy` from many seeds `(θ1, ω1)` on the
/// section, in parallel, each orbit reported once: a result whose period
/// agrees with an earlier one's to `1e-6` relative and whose first section
/// point lies within `1e-6` of one of that orbit's points is the same orbit
/// (of a period-`k` orbit, any of its `k` points may be found). Seeds that
/// fail to converge are skipped; the orbits come in the order of the first
/// seed that found each.
///
/// # Errors
/// [`AnalysisError::InvalidOption`] for bad options (as
/// [`find_periodic_orbit`]).
pub fn search_periodic_orbits(
    p: &Pendulum,
    energy: f64,
    seeds: &[[f64; 2]],
    opts: &OrbitOptions,
) -> Result<Vec<PeriodicOrbit>, AnalysisError> {
    check(energy, &[0.0, 0.0], opts)?;
    if seeds.len() > 1 << 20 {
        return invalid("seeds", seeds.len(), "at most 2^20 seeds");
    }
    let found: Vec<Option<PeriodicOrbit>> = seeds
        .par_iter()
        .map(|s| find_periodic_orbit(p, energy, *s, opts).ok())
        .collect();
    let mut out: Vec<PeriodicOrbit> = Vec::new();
    for o in found.into_iter().flatten() {
        let same = |a: &PeriodicOrbit| {
            (a.period - o.period).abs() <= 1e-6 * a.period
                && a.section_points.iter().any(|q| {
                    wrap_angle(q[0] - o.section_points[0][0]).abs() < 1e-6
                        && (q[1] - o.section_points[0][1]).abs() < 1e-6
                })
        };
        if !out.iter().any(same) {
            out.push(o);
        }
    }
    Ok(out)
}

/// An orbit over one period: `sys` from `state` at `t = 0` to `period`,
/// sampled every `dt` and at `period` (the trajectory `dpend orbits` and
/// the Python bindings return for a section, flow or forced orbit).
///
/// # Errors
/// [`AnalysisError::InvalidOption`] for a `dt` that is not finite and > 0
/// or gives more than 5·10⁷ samples; the integrator's errors.
pub fn sample_period<S: System<4>>(
    sys: S,
    state: [f64; 4],
    period: f64,
    dt: f64,
    integrator: &Integrator,
) -> Result<Vec<(f64, [f64; 4])>, AnalysisError> {
    if !(dt.is_finite() && dt > 0.0) {
        return invalid("dt", dt, "must be a finite number > 0");
    }
    if period / dt > 5e7 {
        return invalid(
            "dt",
            dt,
            "too small for the orbit's period: at most 5e7 samples",
        );
    }
    let mut out = Vec::new();
    integrator.run_until(sys, 0.0, state, period, &Output::Every(dt), &[], |r| {
        if let Record::Sample { t, y } = r {
            out.push((*t, *y));
        }
        ControlFlow::Continue(())
    })?;
    Ok(out)
}

/// The trace of the monodromy over the period (`2 + tr DP` for the
/// conservative pendulum: two multipliers at 1).
pub fn monodromy_trace(o: &PeriodicOrbit) -> f64 {
    (0..4).map(|i| o.monodromy[i][i]).sum()
}

/// Options of [`continue_orbit`]: natural-parameter continuation in the
/// energy.
///
/// *Options* (defaults): `to` (required: the last energy), `step` (0.1: the
/// first energy step, its sign taken from `to − E0`), `max_step` (1.0),
/// `min_step` (1e-6: below it the family is given up — a fold in the
/// energy, where the family turns back, or a loss of convergence),
/// `max_orbits` (10000).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Continuation {
    /// The energy to continue to.
    pub to: f64,
    /// First step, > 0.
    pub step: f64,
    /// Largest step, >= step.
    pub max_step: f64,
    /// Smallest step, in (0, step].
    pub min_step: f64,
    /// Most orbits in the family, >= 2.
    pub max_orbits: usize,
}

impl Continuation {
    /// Continue to `to` with the default steps.
    pub fn to(to: f64) -> Self {
        Self {
            to,
            step: 0.1,
            max_step: 1.0,
            min_step: 1e-6,
            max_orbits: 10_000,
        }
    }
}

/// Where a family changes stability: a multiplier crosses +1 (`tr DP = 2`:
/// a tangent or pitchfork bifurcation, a new family branches off) or −1
/// (`tr DP = −2`: a period doubling, a period-2k family is born).
#[derive(Debug, Clone, PartialEq)]
pub struct Bifurcation {
    /// The energy, refined by bisection until `|tr DP ∓ 2| < 1e-8` (or the
    /// energy interval is below 1e-12).
    pub energy: f64,
    /// The multiplier that crosses: +1 or −1.
    pub multiplier: f64,
    /// The orbit at the refined energy.
    pub orbit: PeriodicOrbit,
}

/// A family of periodic orbits.
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    /// The orbits in order of the energy (the start first).
    pub orbits: Vec<PeriodicOrbit>,
    /// The bifurcations found between consecutive orbits.
    pub bifurcations: Vec<Bifurcation>,
    /// Why the family ends before `to` (None: it reached `to`).
    pub stopped: Option<String>,
}

fn trace(o: &PeriodicOrbit) -> f64 {
    o.dp[0][0] + o.dp[1][1]
}

fn orbit_at(
    p: &Pendulum,
    energy: f64,
    seed: [f64; 2],
    opts: &OrbitOptions,
) -> Option<PeriodicOrbit> {
    find_periodic_orbit(p, energy, seed, opts).ok()
}

/// The first section point's `(θ1, ω1)`, the seed of the next energy
/// extrapolated linearly from the last two orbits.
fn predict(a: &PeriodicOrbit, b: Option<&PeriodicOrbit>, energy: f64) -> [f64; 2] {
    let pa = a.section_points[0];
    match b {
        Some(b) if b.energy != a.energy => {
            let pb = b.section_points[0];
            let s = (energy - a.energy) / (a.energy - b.energy);
            [
                pa[0] + s * wrap_angle(pa[0] - pb[0]),
                pa[1] + s * (pa[1] - pb[1]),
            ]
        }
        _ => pa,
    }
}

/// The family of `start` continued in the energy to `cont.to`, with the
/// bifurcations along it (see [`Continuation`], [`Bifurcation`]). Each new
/// orbit is seeded by linear extrapolation from the last two and found by
/// [`find_periodic_orbit`]; the step grows by 1.5 after an easy solve (at
/// most 3 iterations), halves after a failure, and an orbit whose period
/// jumps by more than 20 % (another family captured), or whose `tr DP`
/// (clipped to [−4, 4]) moves by more than 0.25 (a crossing of ±2 stepped
/// over, or a jump onto a branch born at a bifurcation), counts as a
/// failure.
///
/// # Errors
/// [`AnalysisError::InvalidOption`] for bad continuation options.
pub fn continue_orbit(
    p: &Pendulum,
    start: &PeriodicOrbit,
    cont: &Continuation,
    opts: &OrbitOptions,
) -> Result<Family, AnalysisError> {
    if !cont.to.is_finite() {
        return invalid("to", cont.to, "must be finite");
    }
    if !(cont.step.is_finite() && cont.step > 0.0) {
        return invalid("step", cont.step, "must be a finite number > 0");
    }
    if !(cont.max_step.is_finite() && cont.max_step >= cont.step) {
        return invalid("max_step", cont.max_step, "must be finite and >= step");
    }
    if !(cont.min_step > 0.0 && cont.min_step <= cont.step) {
        return invalid("min_step", cont.min_step, "must be in (0, step]");
    }
    if cont.max_orbits < 2 || cont.max_orbits > 1_000_000 {
        return invalid("max_orbits", cont.max_orbits, "must be in 2..=1000000");
    }
    let opts = OrbitOptions {
        returns: start.returns,
        ..*opts
    };
    let dir = if cont.to >= start.energy { 1.0 } else { -1.0 };
    let mut orbits = vec![start.clone()];
    let mut bifurcations = Vec::new();
    let mut step = cont.step;
    let mut stopped = None;
    while (cont.to - orbits[orbits.len() - 1].energy) * dir > 0.0 {
        if orbits.len() >= cont.max_orbits {
            stopped = Some(format!("max_orbits ({}) reached", cont.max_orbits));
            break;
        }
        let last = &orbits[orbits.len() - 1];
        let prev = orbits.len().checked_sub(2).map(|i| &orbits[i]);
        let mut e = last.energy + dir * step;
        if (e - cont.to) * dir > 0.0 {
            e = cont.to;
        }
        // A step is accepted when the period moves by at most 20 % (no
        // jump to another family) and, near the stability boundaries, tr DP
        // by at most 0.25 (so that crossings of ±2 are not stepped over).
        let clip = |o: &PeriodicOrbit| trace(o).clamp(-4.0, 4.0);
        let found = orbit_at(p, e, predict(last, prev, e), &opts).filter(|o| {
            (o.period - last.period).abs() <= 0.2 * last.period
                && ((clip(o) - clip(last)).abs() <= 0.25 || step <= cont.min_step)
        });
        match found {
            Some(o) => {
                for m in [2.0, -2.0] {
                    if (trace(last) - m) * (trace(&o) - m) < 0.0 {
                        bifurcations.push(refine(p, last, &o, m, &opts));
                    }
                }
                if o.iterations <= 3 {
                    step = (step * 1.5).min(cont.max_step);
                }
                orbits.push(o);
            }
            None => {
                step *= 0.5;
                if step < cont.min_step {
                    stopped = Some(format!(
                        "no orbit of the family found beyond E = {} (a fold of the family in the energy, or a loss of convergence)",
                        last.energy
                    ));
                    break;
                }
            }
        }
    }
    Ok(Family {
        orbits,
        bifurcations,
        stopped,
    })
}

/// Bisect the energy between `a` and `b` (where `tr DP − m` changes sign).
fn refine(
    p: &Pendulum,
    a: &PeriodicOrbit,
    b: &PeriodicOrbit,
    m: f64,
    opts: &OrbitOptions,
) -> Bifurcation {
    let (mut lo, mut hi) = (a.clone(), b.clone());
    for _ in 0..60 {
        let mid_e = 0.5 * (lo.energy + hi.energy);
        if (trace(&lo) - m).abs() < 1e-8 || (hi.energy - lo.energy).abs() < 1e-12 {
            break;
        }
        let seed = predict(&lo, Some(&hi), mid_e);
        let Some(mid) = orbit_at(p, mid_e, seed, opts) else {
            break;
        };
        if (trace(&lo) - m) * (trace(&mid) - m) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let best = if (trace(&lo) - m).abs() <= (trace(&hi) - m).abs() {
        lo
    } else {
        hi
    };
    Bifurcation {
        energy: best.energy,
        multiplier: m / 2.0,
        orbit: best,
    }
}

/// A periodic response of a forced (driven, possibly damped) pendulum: a
/// fixed point of the stroboscopic map over the drive's period.
#[derive(Debug, Clone, PartialEq)]
pub struct ForcedOrbit {
    /// The canonical state at `t0` (and, the angles modulo 2π, at `t0 + period`).
    pub state: [f64; 4],
    /// The period, s (the drive's, or a multiple of it).
    pub period: f64,
    /// The monodromy `∂x(t0 + T)/∂x(t0)` (central differences of the flow).
    pub monodromy: [[f64; 4]; 4],
    /// Its eigenvalues, the Floquet multipliers `(re, im)`, by modulus, largest first.
    pub multipliers: [(f64, f64); 4],
    /// Stable: every multiplier inside the unit circle.
    pub stable: bool,
    /// `max |x(t0 + T) − x(t0)|` (angles wrapped) at the solution.
    pub residual: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// A borrowed system for the integrators, which take theirs by value.
struct ByRef<'a, S>(&'a S);

impl<S: System<4>> System<4> for ByRef<'_, S> {
    #[inline(always)]
    fn rhs(&self, t: f64, y: &[f64; 4]) -> [f64; 4] {
        self.0.rhs(t, y)
    }
}

fn flow<S: System<4>>(
    sys: &S,
    t0: f64,
    x: [f64; 4],
    period: f64,
    integrator: &Integrator,
) -> Result<[f64; 4], AnalysisError> {
    let r = integrator.run_until(ByRef(sys), t0, x, t0 + period, &Output::End, &[], |_| {
        ControlFlow::Continue(())
    })?;
    Ok(r.y)
}

fn gap(a: &[f64; 4], b: &[f64; 4]) -> [f64; 4] {
    [
        wrap_angle(a[0] - b[0]),
        wrap_angle(a[1] - b[1]),
        a[2] - b[2],
        a[3] - b[3],
    ]
}

/// The periodic orbit of period `period` (the drive's period or a multiple)
/// of the forced system `sys` near the state `seed` at `t0`, by Newton's
/// method on the stroboscopic map `x ↦ φ(t0 + T; t0, x)` with its
/// monodromy from central differences of the flow (8 more integrations per
/// iteration, steps `10⁻⁶ max(1, |x_j|)`), damped steps as
/// [`find_periodic_orbit`]'s. For a forced system the orbit is isolated
/// (no energy family), so `Φ − I` is invertible unless a multiplier is 1.
/// `sys` is any vector field — `Pendulum::with_forces` of a drive and
/// damping, for instance.
///
/// # Errors
/// [`AnalysisError::InvalidOption`] for a bad period, seed or options;
/// [`AnalysisError::NotConverged`] with the last residual.
pub fn find_forced_orbit<S: System<4>>(
    sys: &S,
    t0: f64,
    period: f64,
    seed: [f64; 4],
    opts: &OrbitOptions,
) -> Result<ForcedOrbit, AnalysisError> {
    if !(period.is_finite() && period > 0.0) {
        return invalid("period", period, "must be a finite number > 0");
    }
    if !t0.is_finite() {
        return invalid("t0", t0, "must be finite");
    }
    if seed.iter().any(|v| !v.is_finite()) {
        return invalid(
            "seed",
            format!("{seed:?}"),
            "every component must be finite",
        );
    }
    check(0.0, &[0.0, 0.0], opts)?;
    let integ = &opts.integrator;
    let mut x = seed;
    let mut f = gap(&flow(sys, t0, x, period, integ)?, &x);
    let norm4 = |v: &[f64; 4]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    for it in 0..=opts.max_iterations {
        // The monodromy by central differences (also at the solution, for
        // the multipliers).
        let mut phi = [[0.0; 4]; 4];
        for j in 0..4 {
            let h = 1e-6 * x[j].abs().max(1.0);
            let (mut a, mut b) = (x, x);
            a[j] += h;
            b[j] -= h;
            let d = gap(
                &flow(sys, t0, a, period, integ)?,
                &flow(sys, t0, b, period, integ)?,
            );
            for i in 0..4 {
                phi[i][j] = d[i] / (2.0 * h);
            }
        }
        let r = norm4(&f);
        if r < opts.tol {
            let m = nalgebra::Matrix4::from_fn(|i, j| phi[i][j]);
            let mut ev: Vec<(f64, f64)> = m
                .complex_eigenvalues()
                .iter()
                .map(|c| (c.re, c.im))
                .collect();
            ev.sort_by(|a, b| b.0.hypot(b.1).total_cmp(&a.0.hypot(a.1)));
            let multipliers = [ev[0], ev[1], ev[2], ev[3]];
            return Ok(ForcedOrbit {
                state: x,
                period,
                monodromy: phi,
                stable: multipliers.iter().all(|m| m.0.hypot(m.1) < 1.0),
                multipliers,
                residual: r,
                iterations: it,
            });
        }
        if it == opts.max_iterations {
            break;
        }
        // (Φ − I) Δx = −F.
        let a = nalgebra::Matrix4::from_fn(|i, j| phi[i][j] - if i == j { 1.0 } else { 0.0 });
        let rhs = nalgebra::Vector4::new(-f[0], -f[1], -f[2], -f[3]);
        let Some(dx) = a.lu().solve(&rhs) else {
            return Err(AnalysisError::NotConverged {
                what: "Φ − I is singular (a multiplier at 1)",
                iterations: it,
                residual: r,
            });
        };
        let mut step = 1.0;
        let mut accepted = false;
        for _ in 0..9 {
            let y = [0, 1, 2, 3].map(|i| x[i] + step * dx[i]);
            if let Ok(fy) = flow(sys, t0, y, period, integ) {
                let g = gap(&fy, &y);
                if norm4(&g) < r || step < 1.0 / 128.0 {
                    x = y;
                    f = g;
                    accepted = true;
                    break;
                }
            }
            step *= 0.5;
        }
        if !accepted {
            return Err(AnalysisError::NotConverged {
                what: "a Newton step of the forced orbit does not reduce the residual",
                iterations: it,
                residual: r,
            });
        }
    }
    Err(AnalysisError::NotConverged {
        what: "Newton did not converge",
        iterations: opts.max_iterations,
        residual: norm4(&f),
    })
}
