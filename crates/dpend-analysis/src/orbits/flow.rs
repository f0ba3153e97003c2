//! Periodic orbits on the flow, without a section: Newton (Gauss–Newton)
//! shooting for the start and the period together, and seeds for it from
//! the near-returns of one long orbit.
//!
//! *The equations.* The unknowns are the start `x0 ∈ R⁴` and the period `T`;
//! the equations are the closing condition `φ_T(x0) − x0 = 0` (the angles'
//! differences wrapped into (−π, π], so rotating orbits count), a phase
//! condition `f(x_ref) · (x0 − x_ref) = 0` with `x_ref` the previous iterate
//! (the correction is orthogonal to the flow there: the start cannot slide
//! along the orbit) and the energy `H(x0) = E`: six equations in five
//! unknowns. Each Newton step solves the linearised system
//!
//! ```text
//!   [ Φ(T) − I      f(φ_T(x0)) ] [δx]   [ −(φ_T(x0) − x0)  ]
//!   [ f(x0)ᵀ/|f|    0          ] [δT] = [  0                ]
//!   [ ∇H(x0)ᵀ/|∇H|  0          ]        [ −(H(x0) − E)/|∇H| ]
//! ```
//!
//! in the least-squares sense (Gauss–Newton, by the SVD), the last two rows
//! scaled to state units. The system is consistent at a solution and its
//! matrix has full rank 5 there: `Φ − I` has the rank-2 kernel direction `f`
//! (the flow) and a generalized one `ξ` with `(Φ − I) ξ ∝ f` (the next
//! orbit of the energy family), and the phase row removes `f`, the energy
//! row `ξ` (`∇H · ξ ≠ 0`), so Newton converges quadratically. This is the
//! over-determined form of the periodic-orbit boundary-value problem of a
//! conservative system, where the first integral makes the square system
//! `(φ_T(x0) − x0, phase)` singular; the square alternative adds an
//! unfolding parameter `μ` to the vector field, `f + μ ∇H`, whose periodic
//! orbits all have `μ = 0` (Muñoz-Almaraz et al. 2003). `Φ(T)` is the
//! monodromy from the variational equations (the tangent system of the
//! state and four vectors, as for the section's map), `∂φ_T/∂T = f(φ_T(x0))`
//! and `∇H = (−ṗ1, −ṗ2, θ̇1, θ̇2)` (Hamilton's equations).
//!
//! *Multipliers.* `Φ(T)` is symplectic with a pair of multipliers at 1 (the
//! flow and the energy, a Jordan block: its numerical eigenvalues are at 1
//! only to about the square root of the integration error); the other pair
//! `λ, 1/λ` has `λ + 1/λ = tr Φ − 2` — the same number as `tr DP` of the
//! section map when the orbit crosses one — and gives the verdict as for
//! [`super::find_periodic_orbit`].
//!
//! *Near-returns.* A long orbit passes close to the unstable periodic
//! orbits of its energy again and again; where it comes back near an
//! earlier point, `x(t_j) ≈ x(t_i)`, the segment between shadows a periodic
//! orbit of period near `t_j − t_i` (the "close returns" of Auerbach et al.
//! 1987 and Lathrop & Kostelich 1989). [`near_returns`] records those pairs
//! on the sampled orbit: for each start sample, the lags where the scaled
//! distance has a local minimum below a threshold; [`search_near_returns`]
//! shoots from each and keeps each orbit once ([`same_orbit`]).
//!
//! # References
//! - F. J. Muñoz-Almaraz, E. Freire, J. Galán, E. Doedel, A.
//!   Vanderbauwhede, "Continuation of periodic orbits in conservative and
//!   Hamiltonian systems", Physica D 181 (2003) 1–38,
//!   doi:10.1016/S0167-2789(03)00097-6.
//! - E. J. Doedel, H. B. Keller, J. P. Kernévez, "Numerical analysis and
//!   control of bifurcation problems (II): bifurcation in infinite
//!   dimensions", Int. J. Bifurcation and Chaos 1 (1991) 745–772 (the
//!   periodic boundary-value problem with its phase condition).
//! - D. Auerbach, P. Cvitanović, J.-P. Eckmann, G. Gunaratne, I. Procaccia,
//!   "Exploring chaotic motion through periodic orbits", Phys. Rev. Lett.
//!   58 (1987) 2387–2389, doi:10.1103/PhysRevLett.58.2387.
//! - D. P. Lathrop, E. J. Kostelich, "Characterization of an experimental
//!   strange attractor by periodic orbits", Phys. Rev. A 40 (1989)
//!   4028–4031, doi:10.1103/PhysRevA.40.4028.

use super::{gap, pair_of, Stability};
use crate::error::{invalid, AnalysisError};
use crate::lyapunov::TangentSystem;
use crate::poincare::wrap_angle;
use crate::Integrator;
use dpend_models::Pendulum;
use dpend_ode::{Direction, Event, Output, Record, System};
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;
use std::ops::ControlFlow;

type Tangent = TangentSystem<Pendulum, 4, 20>;

/// Options of [`find_periodic_orbit_flow`].
///
/// *Options* (defaults): `tol` (1e-10: the largest `|φ_T(x0) − x0|`, and
/// distance to the energy surface, accepted), `max_iterations` (40), `t_max`
/// (500 s: the longest period accepted), `integrator` (DOP853 at 1e-12).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowOptions {
    /// Convergence tolerance on the state, in (0, 1).
    pub tol: f64,
    /// Most Newton iterations, 1..=10000.
    pub max_iterations: usize,
    /// Longest period, s (> 0).
    pub t_max: f64,
    /// The integrator of the flow and its monodromy.
    pub integrator: Integrator,
}

impl Default for FlowOptions {
    fn default() -> Self {
        Self {
            tol: 1e-10,
            max_iterations: 40,
            t_max: 500.0,
            integrator: Integrator::dop853(1e-12),
        }
    }
}

/// A periodic orbit found on the flow.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowOrbit {
    /// A canonical state of the orbit (where Newton converged; the angles
    /// wrapped into (−π, π]).
    pub state: [f64; 4],
    /// Its energy.
    pub energy: f64,
    /// The period, s.
    pub period: f64,
    /// Crossings of the section `θ2 = 0 (mod 2π)`, `ω2 > 0` per period (the
    /// `k` of a period-`k` orbit of [`super::find_periodic_orbit`]; 0 for an
    /// orbit that never crosses it).
    pub section_returns: usize,
    /// The monodromy matrix `Φ(T)` (4 × 4, canonical coordinates).
    pub monodromy: [[f64; 4]; 4],
    /// The eigenvalues of `Φ(T)` `(re, im)`, largest modulus first: two at 1
    /// (to about the square root of the integration error) and `λ, 1/λ`.
    pub eigenvalues: [(f64, f64); 4],
    /// The nontrivial multipliers `λ, 1/λ` from `λ + 1/λ = tr Φ − 2`.
    pub multipliers: [(f64, f64); 2],
    /// `tr Φ − 2` (`tr DP` of a section map).
    pub trace: f64,
    /// The stability verdict from `tr Φ − 2`.
    pub stability: Stability,
    /// `max(|φ_T(x0) − x0|, |H(x0) − E| / |∇H|)` at the solution (angles
    /// wrapped).
    pub residual: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// `φ_t(x0)` and the monodromy `∂φ_t/∂x0` (rows).
fn flow_monodromy(
    p: &Pendulum,
    x0: [f64; 4],
    t: f64,
    integrator: &Integrator,
) -> Result<([f64; 4], [[f64; 4]; 4]), AnalysisError> {
    let ts = Tangent::new(*p);
    let big0 = ts.pack(&x0, &Tangent::identity());
    let r = integrator.run_until(ts, 0.0, big0, t, &Output::End, &[], |_| {
        ControlFlow::Continue(())
    })?;
    let (x, v) = ts.unpack(&r.y);
    let mut phi = [[0.0; 4]; 4];
    for (c, col) in v.iter().enumerate() {
        for r in 0..4 {
            phi[r][c] = col[r];
        }
    }
    Ok((x, phi))
}

/// `∇H = (−ṗ1, −ṗ2, θ̇1, θ̇2)` from the vector field `f`.
fn grad_h(f: &[f64; 4]) -> [f64; 4] {
    [-f[2], -f[3], f[0], f[1]]
}

fn norm2(v: &[f64; 4]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn norm_inf(v: &[f64; 4]) -> f64 {
    v.iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

/// One shot: the closing gap, the energy row and the Jacobian.
struct FlowShot {
    gap: [f64; 4],
    energy_row: f64,
    phi: [[f64; 4]; 4],
    f1: [f64; 4],
}

impl FlowShot {
    fn residual(&self) -> f64 {
        norm_inf(&self.gap).max(self.energy_row.abs())
    }
    fn merit(&self) -> f64 {
        (norm2(&self.gap).powi(2) + self.energy_row.powi(2)).sqrt()
    }
}

fn flow_shot(
    p: &Pendulum,
    x0: [f64; 4],
    t: f64,
    energy: f64,
    integrator: &Integrator,
) -> Result<FlowShot, AnalysisError> {
    let (x1, phi) = flow_monodromy(p, x0, t, integrator)?;
    let f0 = p.rhs(0.0, &x0);
    let gh = norm2(&grad_h(&f0));
    Ok(FlowShot {
        gap: gap(&x1, &x0),
        energy_row: (p.energy(&x0).total - energy) / gh,
        phi,
        f1: p.rhs(0.0, &x1),
    })
}

fn check_flow(
    p: &Pendulum,
    x0: &[f64; 4],
    t_guess: f64,
    energy: f64,
    opts: &FlowOptions,
) -> Result<(), AnalysisError> {
    if x0.iter().any(|v| !v.is_finite()) {
        return invalid("start", format!("{x0:?}"), "every component must be finite");
    }
    if !energy.is_finite() {
        return invalid("energy", energy, "must be finite");
    }
    let [_, _, _, g1, g2] = p.coefficients();
    if energy < -(g1.abs() + g2.abs()) {
        return invalid(
            "energy",
            energy,
            "must be at least the potential's minimum −(|G1| + |G2|)",
        );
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
    if !(t_guess.is_finite() && t_guess > 0.0 && t_guess <= opts.t_max) {
        return invalid("period", t_guess, "must be a finite number in (0, t_max]");
    }
    opts.integrator.check()
}

/// The periodic orbit of the conservative pendulum near the start `x0` and
/// the period `t_guess`, at the energy `energy` (`None`: the start's), by
/// Gauss–Newton shooting on the flow with the period unknown (see the
/// [module docs](self)): no section is needed, so orbits that never cross
/// `θ2 = 0` are found as well.
///
/// As [`super::find_periodic_orbit`], Newton iterates with the integrator at
/// 1e-8 until the residual is below 1e-6 and finishes with the one asked
/// for; a step is halved (up to eight times) when it does not decrease the
/// residual or would change the period by more than a factor 2.
///
/// # Errors
/// [`AnalysisError::InvalidOption`] for a non-finite start, an energy below
/// the potential's minimum, a period guess outside `(0, t_max]` or bad
/// options; [`AnalysisError::NotConverged`] with the last residual when
/// Newton does not converge (also when the iterates shrink onto an
/// equilibrium, where the flow vanishes).
///
/// ```
/// use dpend_analysis::orbits::{find_periodic_orbit_flow, FlowOptions};
/// use dpend_models::Pendulum;
/// let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
/// // Near the in-phase normal mode: θ2 = √2 θ1 at rest, the linear period.
/// let t_lin = std::f64::consts::TAU / ((2.0 - 2f64.sqrt()) * 9.81f64).sqrt();
/// let x0 = [0.01, 0.01 * 2f64.sqrt(), 0.0, 0.0];
/// let o = find_periodic_orbit_flow(&p, x0, t_lin, None, &FlowOptions::default())?;
/// assert!(o.residual < 1e-10 && (o.period - t_lin).abs() < 1e-3 * t_lin);
/// assert_eq!(o.section_returns, 1);
/// # Ok::<(), dpend_analysis::AnalysisError>(())
/// ```
pub fn find_periodic_orbit_flow(
    p: &Pendulum,
    x0: [f64; 4],
    t_guess: f64,
    energy: Option<f64>,
    opts: &FlowOptions,
) -> Result<FlowOrbit, AnalysisError> {
    if x0.iter().any(|v| !v.is_finite()) {
        return invalid("start", format!("{x0:?}"), "every component must be finite");
    }
    let energy = energy.unwrap_or_else(|| p.energy(&x0).total);
    check_flow(p, &x0, t_guess, energy, opts)?;
    let not_converged = |iterations: usize, residual: f64, what: &'static str| {
        Err(AnalysisError::NotConverged {
            what,
            iterations,
            residual,
        })
    };
    let coarse = Integrator {
        rtol: opts.integrator.rtol.max(1e-8),
        atol: opts.integrator.atol.max(1e-8),
        ..opts.integrator
    };
    let mut fine = coarse == opts.integrator;
    let mut integ = if fine { opts.integrator } else { coarse };
    let (mut x, mut t) = (x0, t_guess);
    let mut shot = flow_shot(p, x, t, energy, &integ)?;
    for it in 0..=opts.max_iterations {
        let r = shot.residual();
        let f0 = p.rhs(0.0, &x);
        let nf = norm2(&f0);
        if nf.is_nan() || nf <= 1e-8 {
            return not_converged(
                it,
                r,
                "the iterates shrink onto an equilibrium (the flow vanishes there)",
            );
        }
        if fine && r < opts.tol {
            return flow_orbit_of(p, x, t, energy, &shot, it, &opts.integrator);
        }
        if !fine && r < 1e-6_f64.max(opts.tol) {
            fine = true;
            integ = opts.integrator;
            shot = flow_shot(p, x, t, energy, &integ)?;
            continue;
        }
        if it == opts.max_iterations {
            return not_converged(it, r, "Newton did not converge");
        }
        // From a good seed Newton converges in a dozen iterations; a seed
        // still far off after 15 (or 8, with a residual of order one) is
        // given up early, which keeps a search's failed seeds cheap.
        if (it >= 15 && r > 1e-3) || (it >= 8 && r > 1e-1) {
            return not_converged(it, r, "Newton is not converging (the residual stays large)");
        }
        let gh = grad_h(&f0);
        let ngh = norm2(&gh);
        let mut a = SMatrix::<f64, 6, 5>::zeros();
        let mut b = SVector::<f64, 6>::zeros();
        for i in 0..4 {
            for j in 0..4 {
                a[(i, j)] = shot.phi[i][j] - if i == j { 1.0 } else { 0.0 };
            }
            a[(i, 4)] = shot.f1[i];
            a[(4, i)] = f0[i] / nf;
            a[(5, i)] = gh[i] / ngh;
            b[i] = -shot.gap[i];
        }
        b[5] = -shot.energy_row;
        let Ok(d) = a.svd(true, true).solve(&b, 1e-14) else {
            return not_converged(it, r, "the Newton system could not be solved");
        };
        let m = shot.merit();
        let mut step = 1.0;
        let mut next = None;
        for _ in 0..9 {
            let y = [0, 1, 2, 3].map(|i| x[i] + step * d[i]);
            let s = t + step * d[4];
            if s > 0.5 * t && s < 2.0 * t && s <= opts.t_max {
                if let Ok(sh) = flow_shot(p, y, s, energy, &integ) {
                    if sh.merit() < m || step < 1.0 / 128.0 {
                        next = Some((y, s, sh));
                        break;
                    }
                }
            }
            step *= 0.5;
        }
        let Some((y, s, sh)) = next else {
            return not_converged(
                it,
                r,
                "a Newton step does not reduce the residual or leaves (T/2, 2T)",
            );
        };
        x = y;
        t = s;
        shot = sh;
    }
    not_converged(
        opts.max_iterations,
        shot.residual(),
        "Newton did not converge",
    )
}

/// Crossings of `θ2 = 0 (mod 2π)` with `ω2 > 0` in `(0, t]` from `x0`.
fn section_crossings(
    p: &Pendulum,
    x0: [f64; 4],
    t: f64,
    integrator: &Integrator,
) -> Result<usize, AnalysisError> {
    let ev = Event::new(|_t, y: &[f64; 4]| y[1].sin()).direction(Direction::Rising);
    let mut n = 0;
    // A crossing at the start counts once: at t = 0 or at t = T, not both.
    let start_on = x0[1].sin().abs() < 1e-9 && x0[1].cos() > 0.0;
    integrator.run_until(*p, 0.0, x0, t, &Output::End, &[ev], |r| {
        if let Record::Event(h) = r {
            let late = h.t > t * (1.0 - 1e-9);
            if h.t > 1e-9 * t && !(start_on && late) && h.y[1].cos() > 0.0 {
                n += 1;
            }
        }
        ControlFlow::Continue(())
    })?;
    Ok(n + usize::from(start_on))
}

fn flow_orbit_of(
    p: &Pendulum,
    x: [f64; 4],
    t: f64,
    energy: f64,
    shot: &FlowShot,
    iterations: usize,
    integrator: &Integrator,
) -> Result<FlowOrbit, AnalysisError> {
    let phi = shot.phi;
    let tr = (0..4).map(|i| phi[i][i]).sum::<f64>() - 2.0;
    let (multipliers, stability) = pair_of(tr, 1.0);
    let m = nalgebra::Matrix4::from_fn(|i, j| phi[i][j]);
    let mut ev: Vec<(f64, f64)> = m
        .complex_eigenvalues()
        .iter()
        .map(|c| (c.re, c.im))
        .collect();
    ev.sort_by(|a, b| b.0.hypot(b.1).total_cmp(&a.0.hypot(a.1)));
    // The angles wrapped into (−π, π]: the same state of the pendulum.
    let x = [wrap_angle(x[0]), wrap_angle(x[1]), x[2], x[3]];
    Ok(FlowOrbit {
        state: x,
        energy,
        period: t,
        section_returns: section_crossings(p, x, t, integrator)?,
        monodromy: phi,
        eigenvalues: [ev[0], ev[1], ev[2], ev[3]],
        multipliers,
        trace: tr,
        stability,
        residual: shot.residual(),
        iterations,
    })
}

/// Do `a` and `b` trace the same closed curve? Their periods must agree up
/// to an integer multiple (to 1e-6 relative), and the shorter orbit must
/// pass within `tol` of the other's state: the shorter orbit is integrated
/// over its period with an event on the hyperplane through `b`'s state
/// orthogonal to the flow there (located on the dense output), and the
/// crossing points are compared with that state (angles wrapped).
///
/// # Errors
/// Whatever the integrator reports.
pub fn same_orbit(
    p: &Pendulum,
    a: &FlowOrbit,
    b: &FlowOrbit,
    tol: f64,
    integrator: &Integrator,
) -> Result<bool, AnalysisError> {
    let (short, long) = if a.period <= b.period { (a, b) } else { (b, a) };
    let n = (long.period / short.period).round();
    if n < 1.0 || (long.period - n * short.period).abs() > 1e-6 * long.period {
        return Ok(false);
    }
    if (short.energy - long.energy).abs() > 1e-6 * short.energy.abs().max(1.0) {
        return Ok(false);
    }
    let target = long.state;
    if norm_inf(&gap(&short.state, &target)) < tol {
        return Ok(true);
    }
    let ft = p.rhs(0.0, &target);
    let ev = Event::new(|_t, y: &[f64; 4]| {
        let d = gap(y, &target);
        (0..4).map(|i| ft[i] * d[i]).sum::<f64>()
    })
    .direction(Direction::Rising);
    let mut hit = false;
    integrator.run_until(
        *p,
        0.0,
        short.state,
        short.period * (1.0 + 1e-6),
        &Output::End,
        &[ev],
        |r| {
            if let Record::Event(h) = r {
                if norm_inf(&gap(&h.y, &target)) < tol {
                    hit = true;
                    return ControlFlow::Break(());
                }
            }
            ControlFlow::Continue(())
        },
    )?;
    Ok(hit)
}

/// Options of [`near_returns`] and [`search_near_returns`].
///
/// *Options* (defaults): `duration` (200 s: the long orbit), `dt` (0.01 s:
/// its sample spacing), `min_period` (0.5 s) and `max_period` (10 s: the
/// return times considered), `threshold` (0.2: the largest scaled distance
/// of a near-return), `max_seeds` (64: the closest near-returns shot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearReturns {
    /// Length of the long orbit, s (> 0).
    pub duration: f64,
    /// Its sample spacing, s (> 0; at most 10⁶ samples, and at most 10¹⁰
    /// samples × lags).
    pub dt: f64,
    /// Shortest return time, s (> 0, at least 2 dt).
    pub min_period: f64,
    /// Longest return time, s (> min_period, at most duration).
    pub max_period: f64,
    /// Largest scaled distance of a near-return, > 0.
    pub threshold: f64,
    /// Most seeds, 1..=100000.
    pub max_seeds: usize,
}

impl Default for NearReturns {
    fn default() -> Self {
        Self {
            duration: 200.0,
            dt: 0.01,
            min_period: 0.5,
            max_period: 10.0,
            threshold: 0.2,
            max_seeds: 64,
        }
    }
}

/// A near-return of the long orbit: a seed for [`find_periodic_orbit_flow`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearReturn {
    /// The time of the earlier point on the long orbit, s.
    pub t: f64,
    /// Its canonical state.
    pub state: [f64; 4],
    /// The return time `t_j − t_i`, s: the period guess.
    pub period: f64,
    /// The scaled distance `|x(t_j) − x(t_i)|`.
    pub distance: f64,
}

/// The scale `Ω = √((|G1| + |G2|) / (J1 + J2))` (rad/s, 1 without gravity)
/// that makes angular velocities comparable to angles in the distance of
/// [`near_returns`].
pub fn velocity_scale(p: &Pendulum) -> f64 {
    let [j1, j2, _, g1, g2] = p.coefficients();
    let w = ((g1.abs() + g2.abs()) / (j1 + j2)).sqrt();
    if w > 0.0 && w.is_finite() {
        w
    } else {
        1.0
    }
}

fn check_near(nr: &NearReturns) -> Result<(), AnalysisError> {
    if !(nr.duration.is_finite() && nr.duration > 0.0) {
        return invalid("duration", nr.duration, "must be a finite number > 0");
    }
    if !(nr.dt.is_finite() && nr.dt > 0.0 && nr.duration / nr.dt <= 1e6) {
        return invalid("dt", nr.dt, "must be > 0 with at most 1e6 samples");
    }
    if !(nr.min_period.is_finite() && nr.min_period >= 2.0 * nr.dt) {
        return invalid("min_period", nr.min_period, "must be finite and >= 2 dt");
    }
    if !(nr.max_period.is_finite() && nr.max_period > nr.min_period && nr.max_period <= nr.duration)
    {
        return invalid(
            "max_period",
            nr.max_period,
            "must be finite, > min_period and <= duration",
        );
    }
    if (nr.duration / nr.dt) * (nr.max_period / nr.dt) > 1e10 {
        return invalid(
            "max_period",
            nr.max_period,
            "with duration and dt gives more than 1e10 distances (samples × lags)",
        );
    }
    if !(nr.threshold.is_finite() && nr.threshold > 0.0) {
        return invalid("threshold", nr.threshold, "must be a finite number > 0");
    }
    if nr.max_seeds == 0 || nr.max_seeds > 100_000 {
        return invalid("max_seeds", nr.max_seeds, "must be in 1..=100000");
    }
    Ok(())
}

/// The near-returns of the orbit from `x0`: the orbit is sampled every
/// `dt` for `duration` (by `integrator` at no tighter than 1e-8: the
/// samples are only seeds); for each sample `i` and lag `k` (return time `k dt`
/// in `[min_period, max_period]`) the scaled distance
///
/// ```text
///   d(i, k) = √(Δθ1² + Δθ2² + (Δω1/Ω)² + (Δω2/Ω)²)
/// ```
///
/// between samples `i` and `i + k` (angles wrapped, `Ω` the
/// [`velocity_scale`]) is a near-return where it is a local minimum in `k`
/// and below `threshold` (the four closest of each sample `i`). A near-return repeats along the segment that
/// shadows a periodic orbit (`(i + 1, k)`, … are as close): of those within
/// a lag `k` in `i` and 5 % (at least 2 samples) in `k` of a closer one only
/// the closest is kept, and the `max_seeds` closest are returned, closest
/// first.
///
/// # Errors
/// [`AnalysisError::InvalidOption`] for bad options or a non-finite start;
/// the integrator's errors.
pub fn near_returns(
    p: &Pendulum,
    x0: [f64; 4],
    nr: &NearReturns,
    integrator: &Integrator,
) -> Result<Vec<NearReturn>, AnalysisError> {
    check_near(nr)?;
    if x0.iter().any(|v| !v.is_finite()) {
        return invalid("start", format!("{x0:?}"), "every component must be finite");
    }
    integrator.check()?;
    // The long orbit only gives seeds: 1e-8 is plenty (Newton refines them).
    let coarse = Integrator {
        rtol: integrator.rtol.max(1e-8),
        atol: integrator.atol.max(1e-8),
        ..*integrator
    };
    let mut xs: Vec<[f64; 4]> = Vec::with_capacity((nr.duration / nr.dt) as usize + 2);
    coarse.run_until(*p, 0.0, x0, nr.duration, &Output::Every(nr.dt), &[], |r| {
        if let Record::Sample { y, .. } = r {
            xs.push(*y);
        }
        ControlFlow::Continue(())
    })?;
    let w = 1.0 / velocity_scale(p);
    let v: Vec<[f64; 4]> = xs
        .iter()
        .map(|y| {
            let [a, b] = p.velocities(y);
            [y[0], y[1], a * w, b * w]
        })
        .collect();
    let dist = |i: usize, j: usize| {
        let d = gap(&v[j], &v[i]);
        norm2(&d)
    };
    let kmin = ((nr.min_period / nr.dt).ceil() as usize).max(2);
    let kmax = (nr.max_period / nr.dt).floor() as usize;
    let n = v.len();
    // Local minima in the lag, below the threshold, for every start sample.
    let mut cand: Vec<(f64, usize, usize)> = (0..n)
        .into_par_iter()
        .flat_map_iter(|i| {
            let hi = kmax.min(n.saturating_sub(1 + i));
            let mut out = Vec::new();
            // Ctrl-C (dpend_ode::interrupt): the remaining samples are
            // skipped and the error returned below.
            if hi > kmin && !dpend_ode::interrupt::requested() {
                let mut prev = dist(i, i + kmin - 1);
                let mut cur = dist(i, i + kmin);
                for k in kmin..hi {
                    let next = dist(i, i + k + 1);
                    if cur < nr.threshold && cur < prev && cur <= next {
                        out.push((cur, i, k));
                    }
                    prev = cur;
                    cur = next;
                }
            }
            // The four closest of this start (memory stays O(samples)).
            out.sort_by(|a, b| a.0.total_cmp(&b.0));
            out.truncate(4);
            out.into_iter()
        })
        .collect();
    dpend_ode::interrupt::check(nr.duration)?;
    cand.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut kept: Vec<(f64, usize, usize)> = Vec::new();
    for c in cand {
        if kept.len() >= nr.max_seeds {
            break;
        }
        let near = kept.iter().any(|k| {
            let dk = k.2.abs_diff(c.2);
            k.1.abs_diff(c.1) <= k.2.max(c.2) && dk <= (k.2 / 20).max(2)
        });
        if !near {
            kept.push(c);
        }
    }
    Ok(kept
        .into_iter()
        .map(|(d, i, k)| NearReturn {
            t: i as f64 * nr.dt,
            state: xs[i],
            period: k as f64 * nr.dt,
            distance: d,
        })
        .collect())
}

/// What [`search_near_returns`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct NearReturnSearch {
    /// The energy of the long orbit (and of every orbit found).
    pub energy: f64,
    /// The near-returns used as seeds, closest first.
    pub seeds: Vec<NearReturn>,
    /// Each orbit once, in the order of the first seed that found it (its
    /// shortest period: an orbit found as twice itself is replaced by it).
    pub orbits: Vec<FlowOrbit>,
    /// For each orbit, the index of the seed that found it.
    pub found_by: Vec<usize>,
}

/// Periodic orbits from the near-returns of the long orbit from `x0`
/// ([`near_returns`]): each seed `(x(t_i), t_j − t_i)` is shot by
/// [`find_periodic_orbit_flow`] at the long orbit's energy, in parallel;
/// seeds that do not converge are skipped, and each orbit is kept once
/// ([`same_orbit`] to 1e-6: the same orbit from another of its points, or
/// traversed `n` times, is dropped; a multiple found first is replaced by
/// the orbit itself).
///
/// # Errors
/// As [`near_returns`]; [`AnalysisError::InvalidOption`] for bad options.
pub fn search_near_returns(
    p: &Pendulum,
    x0: [f64; 4],
    nr: &NearReturns,
    opts: &FlowOptions,
) -> Result<NearReturnSearch, AnalysisError> {
    if x0.iter().any(|v| !v.is_finite()) {
        return invalid("start", format!("{x0:?}"), "every component must be finite");
    }
    check_near(nr)?;
    let energy = p.energy(&x0).total;
    check_flow(p, &x0, nr.max_period.min(opts.t_max), energy, opts)?;
    let seeds = near_returns(p, x0, nr, &opts.integrator)?;
    let found: Vec<Option<FlowOrbit>> = seeds
        .par_iter()
        .map(|s| find_periodic_orbit_flow(p, s.state, s.period, Some(energy), opts).ok())
        .collect();
    let mut orbits: Vec<FlowOrbit> = Vec::new();
    let mut found_by = Vec::new();
    for (i, o) in found.into_iter().enumerate() {
        let Some(o) = o else { continue };
        let mut dup = false;
        for (k, a) in orbits.iter_mut().enumerate() {
            if same_orbit(p, a, &o, 1e-6, &opts.integrator)? {
                dup = true;
                if o.period < a.period * (1.0 - 1e-6) {
                    *a = o.clone();
                    found_by[k] = i;
                }
                break;
            }
        }
        if !dup {
            orbits.push(o);
            found_by.push(i);
        }
    }
    Ok(NearReturnSearch {
        energy,
        seeds,
        orbits,
        found_by,
    })
}
