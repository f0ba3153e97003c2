//! What every path of the engine shares: the members of an ensemble and the
//! quantities they report, the lane coefficients of a member, the scalar
//! fallback of the lane right-hand side, the fixed-step sequence and the flip
//! crossing of a step.
//!
//! This module sits below [`crate::engine`] (which dispatches a tile to a
//! method) and the method tiles [`crate::gl4`] and [`crate::dp5`], which all
//! use it; it uses only [`crate::lanes`], so no module of the crate imports
//! one that imports it back.

use crate::lanes::{Coeffs, LANES};
use dpend_analysis::poincare::PoincareSection;
use dpend_models::Pendulum;
use dpend_ode::System;
use std::f64::consts::PI;

/// What every pendulum of an ensemble reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Quantity {
    /// Time until |θ1| or |θ2| first exceeds π (an arm flips over the top),
    /// capped at the end time. The crossing is placed by linear
    /// interpolation of the angle within the step where it happens (RK4,
    /// GL4), or by the root of `Dopri5`'s dense output within that step
    /// (Dopri5). A pendulum stops as soon as it flips.
    FlipTime,
    /// The finite-time Lyapunov exponent over `[0, T]`, 1/s: from a twin
    /// trajectory started `d0` away along (1, 1, 1, 1)/2 in (θ1, θ2, p1, p2)
    /// and renormalised back to `d0` every `renorm_steps` steps (Benettin),
    /// `Σ ln(d/d0) / T`. The twin takes the base trajectory's steps; with
    /// Dopri5 it is accepted and rejected with the base, and
    /// `renorm_steps` counts that pendulum's accepted steps.
    Ftle {
        /// Initial (and renormalised) separation.
        d0: f64,
        /// Steps between renormalisations (>= 1).
        renorm_steps: usize,
    },
    /// |H(T) − H(0)| / scale, with `Pendulum::energy_scale(H(0))`.
    EnergyError,
    /// The canonical state (θ1, θ2, p1, p2) at T: four values per pendulum.
    FinalState,
    /// The integrator's work to T, three values per pendulum: accepted
    /// steps, rejected attempts and right-hand-side evaluations (including
    /// the set-up's), what `dpend_ode`'s `Stats` of the single solver report
    /// (RK4: `1 + 4 n`; GL4: `1 + 2 ×` fixed-point iterations; Dopri5: its
    /// initial-step guess and 6 per attempt).
    Work,
    /// The first `crossings` crossings of a Poincaré section: `2 crossings`
    /// values per pendulum, the projection `(x, y)` of each crossing in time
    /// order, NaN where the orbit has fewer crossings by T (and in every
    /// value of a pendulum whose start is not finite: such a start, the mark
    /// of a seed that cannot have the map's energy, is not integrated).
    ///
    /// The section's coordinate must be θ1, θ2, p1 or p2 (an ω section gives
    /// NaN everywhere; [`crate::MapSpec::validate`] rejects it); an angle
    /// modulo 2π counts every passage through `value + 2πk`. A crossing is
    /// found lane-wise as a change of the band index `⌊(q − value)/2π⌋` (or
    /// of the sign of `q − value`) over a step, then located on the cubic
    /// Hermite interpolant of the step (the states and right-hand sides at
    /// both ends, all known to RK4) by safeguarded Newton iterations: an
    /// error of O(h⁴), the order of RK4 itself. At most one crossing is
    /// counted per step (a step that turns an angle by more than 2π counts
    /// one). A pendulum stops as soon as it has its crossings.
    Poincare {
        /// Crossings recorded per orbit (>= 1).
        crossings: usize,
        /// The section, its direction and the projection (angles in the
        /// projection wrapped into (−π, π] when `wrap_projection`).
        section: PoincareSection,
        /// The energy of the seeds, J: used by [`crate::MapSpec`] to seed
        /// the orbits on the section (the engine integrates the starts it
        /// is given).
        energy: f64,
    },
    /// A chaos indicator at T from the tangent flow (MEGNO, FLI, SALI or
    /// GALI_k; see [`crate::tangent`]): RK4 lanes only (other methods give
    /// NaN; [`crate::MapSpec::validate`] rejects them).
    Indicator {
        /// Which one.
        which: crate::tangent::Indicator,
        /// Steps between renormalisations of the deviation vectors (>= 1).
        renorm_steps: usize,
    },
}

impl Quantity {
    /// Values per pendulum.
    pub fn width(&self) -> usize {
        match self {
            Quantity::FinalState => 4,
            Quantity::Work => 3,
            Quantity::Poincare { crossings, .. } => 2 * crossings,
            _ => 1,
        }
    }
}

/// One pendulum of an ensemble: its model and canonical start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Member {
    /// The model (no forces).
    pub pendulum: Pendulum,
    /// `(θ1, θ2, p1, p2)` at t = 0.
    pub y0: [f64; 4],
}

/// Lane `l` of `c` set to the coefficients `v` (as [`coefficients`] gives).
#[inline(always)]
pub(crate) fn set_coefficients<const C: bool>(c: &mut Coeffs<C>, l: usize, v: &[f64; 7]) {
    let [j1, j2, k, g1, g2, det0, c0] = *v;
    (
        c.j1[l], c.j2[l], c.k[l], c.g1[l], c.g2[l], c.det0[l], c.c0[l],
    ) = (j1, j2, k, g1, g2, det0, c0);
}

/// The coefficients of one pendulum, bit for bit those its right-hand side
/// uses: `(J1, J2, K, G1, G2, J1 J2 − K², C)`.
pub(crate) fn coefficients(p: &Pendulum) -> [f64; 7] {
    let [j1, j2, k, g1, g2] = p.coefficients();
    [j1, j2, k, g1, g2, p.det0(), p.coupling()]
}

/// True when any of `members` has motor rotors (a coupling `C ≠ 0`): its
/// tile needs the coupled lanes (`Coeffs<true>`).
#[inline(always)]
pub(crate) fn coupled(members: &[Member]) -> bool {
    members.iter().any(|m| m.pendulum.coupling() != 0.0)
}

/// The scalar fallback of [`crate::lanes::rhs_guarded`] for a chunk whose lane `l`
/// holds member `who[l]`: that member's own `Pendulum::rhs`.
#[inline(always)]
pub(crate) fn member_rhs(
    members: &[Member],
    who: [usize; LANES],
) -> impl Fn(usize, &[f64; 4]) -> [f64; 4] + '_ {
    move |l, y| members[who[l]].pendulum.rhs(0.0, y)
}

/// The step sizes of `dpend_ode::Rk4` (and `Gauss`) at step `dt` on
/// `[0, t_end]`: `(hs, t_new, last)`.
#[inline(always)]
pub(crate) fn next_step(t: f64, dt: f64, t_end: f64) -> (f64, f64, bool) {
    // An interrupt (dpend_ode::interrupt) makes this the last step: the
    // values are then meaningless, and the caller discards them.
    let remaining = if dpend_ode::interrupt::requested() {
        0.0
    } else {
        t_end - t
    };
    let last = dt * (1.0 + 1e-12) >= remaining;
    let hs = if last { remaining } else { dt };
    (hs, if last { t_end } else { t + hs }, last)
}

/// Time where |θ| first passes π in a step from `t` of size `hs`, from
/// angles `old` (both within [−π, π]) to `new` (one beyond): linear
/// interpolation of each angle that crossed, the earlier one.
pub fn crossing(t: f64, hs: f64, old: [f64; 2], new: [f64; 2]) -> f64 {
    let mut best = f64::INFINITY;
    for j in 0..2 {
        let (a, b) = (old[j].abs(), new[j].abs());
        if b > PI {
            let frac = ((PI - a) / (b - a)).clamp(0.0, 1.0);
            best = best.min(t + hs * frac);
        }
    }
    best
}
