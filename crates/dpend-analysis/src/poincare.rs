//! Poincaré sections of the double pendulum.
//!
//! A section is a surface `q = value` in state space (q one of the angles,
//! angular velocities or momenta; angles optionally modulo 2π), crossed in a
//! chosen direction. Each crossing is an event located on the integrator's
//! dense output ([`dpend_ode::Event`]) and projected on two chosen
//! coordinates. The default is the paper's §5.3: θ2 = 0 (mod 2π) with
//! ω2 > 0, projected on (θ1, ω1).
//!
//! - [`PoincareSection`]: the surface, direction and projection;
//! - [`section_orbit`]: the crossings of one orbit;
//! - [`energy_seed`]: a start on the section with prescribed energy, solving
//!   the energy equation for the missing velocity (the paper's §5.3,
//!   corrected: see `shared/seed/ERRATA.md`);
//! - [`fixed_energy_map`]: many orbits of one energy, seeded on a grid, run in
//!   parallel — the classic picture of islands in a chaotic sea.

use crate::error::{invalid, AnalysisError};
use crate::solver::Integrator;
use dpend_models::{GeneralizedForces, Pendulum};
use dpend_ode::{Direction, Event, Output, Record};
use rayon::prelude::*;
use std::f64::consts::{PI, TAU};
use std::ops::ControlFlow;

/// A coordinate of the pendulum's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Coord {
    /// Angle of link 1, rad.
    Theta1,
    /// Angle of link 2, rad.
    Theta2,
    /// Angular velocity of link 1, rad/s.
    Omega1,
    /// Angular velocity of link 2, rad/s.
    Omega2,
    /// Canonical momentum of link 1.
    P1,
    /// Canonical momentum of link 2.
    P2,
}

impl Coord {
    /// All coordinates, in the order of the names.
    pub const ALL: [Coord; 6] = [
        Coord::Theta1,
        Coord::Theta2,
        Coord::Omega1,
        Coord::Omega2,
        Coord::P1,
        Coord::P2,
    ];

    /// Name (`theta1`, `omega2`, `p1`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Coord::Theta1 => "theta1",
            Coord::Theta2 => "theta2",
            Coord::Omega1 => "omega1",
            Coord::Omega2 => "omega2",
            Coord::P1 => "p1",
            Coord::P2 => "p2",
        }
    }

    /// The coordinate called `name`.
    pub fn parse(name: &str) -> Option<Coord> {
        Coord::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Is it an angle?
    pub fn is_angle(self) -> bool {
        matches!(self, Coord::Theta1 | Coord::Theta2)
    }

    /// Its value at canonical state `y`.
    pub fn of<F>(self, p: &Pendulum<F>, y: &[f64; 4]) -> f64 {
        match self {
            Coord::Theta1 => y[0],
            Coord::Theta2 => y[1],
            Coord::P1 => y[2],
            Coord::P2 => y[3],
            Coord::Omega1 => p.velocities(y)[0],
            Coord::Omega2 => p.velocities(y)[1],
        }
    }
}

/// Wrap an angle into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w == -PI {
        PI
    } else {
        w
    }
}

/// A Poincaré section: the surface `coord = value`, crossed in `direction`,
/// projected on `projection`.
///
/// *Options* (defaults): `coord` (θ2), `value` (0), `modulo_2pi` (true: for
/// an angle, every crossing of `value + 2πk` counts), `direction` (rising:
/// the coordinate increases, for θ2 that is ω2 > 0), `projection` ((θ1, ω1)),
/// `wrap_projection` (true: projected angles are wrapped into (−π, π]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoincareSection {
    /// The coordinate that defines the surface.
    pub coord: Coord,
    /// Its value on the surface.
    pub value: f64,
    /// For angles: count crossings of `value` modulo 2π.
    pub modulo_2pi: bool,
    /// Which crossings count.
    pub direction: Direction,
    /// The two coordinates each crossing is projected on.
    pub projection: [Coord; 2],
    /// Wrap projected angles into (−π, π].
    pub wrap_projection: bool,
}

impl Default for PoincareSection {
    fn default() -> Self {
        Self {
            coord: Coord::Theta2,
            value: 0.0,
            modulo_2pi: true,
            direction: Direction::Rising,
            projection: [Coord::Theta1, Coord::Omega1],
            wrap_projection: true,
        }
    }
}

/// One crossing of the section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Which orbit (0 for a single orbit; the seed's index in a map).
    pub orbit: usize,
    /// Time of the crossing, s.
    pub t: f64,
    /// Canonical state `(θ1, θ2, p1, p2)` at the crossing.
    pub state: [f64; 4],
    /// The projected point.
    pub point: [f64; 2],
}

impl PoincareSection {
    /// Check the section's values.
    ///
    /// # Errors
    /// [`AnalysisError::InvalidOption`] for a non-finite value.
    pub fn validate(&self) -> Result<(), AnalysisError> {
        if !self.value.is_finite() {
            return invalid("value", self.value, "the section's value must be finite");
        }
        Ok(())
    }

    /// The event function of the section. For an angle modulo 2π it is
    /// `sin(θ − value)`, whose zeros with `cos(θ − value) > 0` are the
    /// crossings (the others, at `value + π`, are discarded by [`Self::accepts`]);
    /// otherwise `q − value`.
    pub fn g<F>(&self, p: &Pendulum<F>, y: &[f64; 4]) -> f64 {
        let q = self.coord.of(p, y);
        if self.coord.is_angle() && self.modulo_2pi {
            (q - self.value).sin()
        } else {
            q - self.value
        }
    }

    /// Whether a root of [`Self::g`] at `y` is a crossing of the section.
    pub fn accepts<F>(&self, p: &Pendulum<F>, y: &[f64; 4]) -> bool {
        if self.coord.is_angle() && self.modulo_2pi {
            (self.coord.of(p, y) - self.value).cos() > 0.0
        } else {
            true
        }
    }

    /// The projection of state `y`.
    pub fn project<F>(&self, p: &Pendulum<F>, y: &[f64; 4]) -> [f64; 2] {
        self.projection.map(|c| {
            let v = c.of(p, y);
            if c.is_angle() && self.wrap_projection {
                wrap_angle(v)
            } else {
                v
            }
        })
    }
}

/// Options of a section run.
///
/// *Options* (defaults): `t_end` (1000 s), `max_crossings` (None: no limit;
/// the run stops at the n-th crossing), `solver` (DOP853 at rtol = atol =
/// 1e-11, so crossing times are good to about 1e-10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionRun {
    /// End time of each orbit, s.
    pub t_end: f64,
    /// Stop an orbit after this many crossings.
    pub max_crossings: Option<usize>,
    /// The integrator.
    pub solver: Integrator,
}

impl Default for SectionRun {
    fn default() -> Self {
        Self {
            t_end: 1000.0,
            max_crossings: None,
            solver: Integrator::dop853(1e-11),
        }
    }
}

impl SectionRun {
    fn validate(&self) -> Result<(), AnalysisError> {
        if !(self.t_end.is_finite() && self.t_end > 0.0) {
            return invalid("t_end", self.t_end, "must be finite and > 0");
        }
        self.solver.check()?;
        if self.max_crossings == Some(0) {
            return invalid("max_crossings", 0, "must be >= 1");
        }
        Ok(())
    }
}

/// The crossings of one orbit from `y0` (at most `run.max_crossings`),
/// streamed to `sink` in time order, so long runs need constant memory;
/// returns their number.
///
/// # Errors
/// Invalid options or start, or an integrator failure (with its time).
pub fn stream_orbit<F: GeneralizedForces + Copy>(
    p: &Pendulum<F>,
    y0: [f64; 4],
    section: &PoincareSection,
    run: &SectionRun,
    orbit: usize,
    mut sink: impl FnMut(Crossing),
) -> Result<usize, AnalysisError> {
    section.validate()?;
    run.validate()?;
    dpend_models::check_canonical(&y0)?;
    let ev = Event::new(|_t, y: &[f64; 4]| section.g(p, y)).direction(section.direction);
    let limit = run.max_crossings.unwrap_or(usize::MAX);
    let mut n = 0;
    run.solver
        .run_until(*p, 0.0, y0, run.t_end, &Output::End, &[ev], |r| {
            if let Record::Event(h) = r {
                if section.accepts(p, &h.y) {
                    n += 1;
                    sink(Crossing {
                        orbit,
                        t: h.t,
                        state: h.y,
                        point: section.project(p, &h.y),
                    });
                    if n >= limit {
                        return ControlFlow::Break(());
                    }
                }
            }
            ControlFlow::Continue(())
        })?;
    Ok(n)
}

/// The crossings of one orbit from `y0` (at most `run.max_crossings`).
///
/// ```
/// use dpend_analysis::poincare::{section_orbit, PoincareSection, SectionRun};
/// use dpend_models::{GeneralizedForces, Pendulum};
/// let p = Pendulum::point_masses(1.0, 1.0, 1.0, 1.0, 9.81)?;
/// let run = SectionRun { t_end: 50.0, ..SectionRun::default() };
/// let pts = section_orbit(&p, [2.0, 2.5, 0.0, 0.0], &PoincareSection::default(), &run)?;
/// assert!(!pts.is_empty());
/// for c in &pts {
///     assert!(c.state[1].sin().abs() < 1e-10); // on θ2 = 0 (mod 2π)
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// As [`stream_orbit`].
pub fn section_orbit<F: GeneralizedForces + Copy>(
    p: &Pendulum<F>,
    y0: [f64; 4],
    section: &PoincareSection,
    run: &SectionRun,
) -> Result<Vec<Crossing>, AnalysisError> {
    let mut out = Vec::new();
    stream_orbit(p, y0, section, run, 0, |c| out.push(c))?;
    Ok(out)
}

/// A start on the section `θ_k = value` (k = 1 or 2, the section's
/// coordinate) with total energy `energy`, given the other angle and its
/// angular velocity `(angle, omega)`.
///
/// *Description.* On θ2 = v the energy equation is a quadratic in the
/// missing ω2:
///
/// ```text
///   ½ J2 ω2² + (K cos(θ1 − v) + C) ω1 ω2 + (½ J1 ω1² − G1 cos θ1 − G2 cos v − E) = 0
/// ```
///
/// (and symmetrically on θ1 = v). Of its two roots, the crossing direction
/// picks the one with ω2 > 0 (rising) or ω2 < 0 (falling). Returns `None`
/// where no root has that sign: outside the energetically allowed region
/// (negative discriminant), or where the direction cannot occur. This is the
/// paper's §5.3 corrected (ERRATA.md).
///
/// # Errors
/// [`AnalysisError::InvalidOption`] when the section is not on an angle, is
/// crossed in both directions, or a value is not finite.
pub fn energy_seed<F>(
    p: &Pendulum<F>,
    section: &PoincareSection,
    energy: f64,
    angle: f64,
    omega: f64,
) -> Result<Option<[f64; 4]>, AnalysisError> {
    section.validate()?;
    for (f, v) in [("energy", energy), ("theta", angle), ("omega", omega)] {
        if !v.is_finite() {
            return invalid(f, v, "must be finite");
        }
    }
    let on_second = match section.coord {
        Coord::Theta2 => true,
        Coord::Theta1 => false,
        _ => {
            return invalid(
                "coord",
                section.coord.name(),
                "fixed-energy seeding needs a section on theta1 or theta2",
            )
        }
    };
    let sign = match section.direction {
        Direction::Rising => 1.0,
        Direction::Falling => -1.0,
        Direction::Both => {
            return invalid(
                "direction",
                "both",
                "fixed-energy seeding needs rising or falling",
            )
        }
    };
    let [j1, j2, k, g1, g2] = p.coefficients();
    let v = section.value;
    // Unknown velocity w of the section's link; (a, wa) the other link.
    let (jw, ja, gw, ga) = if on_second {
        (j2, j1, g2, g1)
    } else {
        (j1, j2, g1, g2)
    };
    let qa = 0.5 * jw;
    let qb = (k * (angle - v).cos() + p.coupling()) * omega;
    let qc = 0.5 * ja * omega * omega - ga * angle.cos() - gw * v.cos() - energy;
    let disc = qb * qb - 4.0 * qa * qc;
    if disc < 0.0 {
        return Ok(None);
    }
    // The root of the requested sign, computed without cancellation.
    let sq = disc.sqrt();
    let (r1, r2) = if qb >= 0.0 {
        let q = -0.5 * (qb + sq);
        (q / qa, if q != 0.0 { qc / q } else { 0.0 })
    } else {
        let q = -0.5 * (qb - sq);
        (if q != 0.0 { qc / q } else { 0.0 }, q / qa)
    };
    let w = [r1, r2]
        .into_iter()
        .filter(|w| w * sign > 0.0)
        .fold(None, |acc: Option<f64>, w| {
            Some(match acc {
                None => w,
                Some(x) => {
                    if (w - x) * sign > 0.0 {
                        w
                    } else {
                        x
                    }
                }
            })
        });
    let Some(w) = w else {
        return Ok(None);
    };
    let v4 = if on_second {
        [angle, v, omega, w]
    } else {
        [v, angle, w, omega]
    };
    Ok(Some(p.canonical_from_velocities(v4)?))
}

/// A fixed-energy Poincaré map: orbits of energy `energy` seeded on the
/// section at every `(angle, omega)` of `seeds` (those outside the allowed
/// region are skipped), integrated in parallel, each until `run.t_end` or
/// `run.max_crossings`.
///
/// Returns the seeds that were used (with their orbit ids, the index in
/// `seeds`) and all crossings, ordered by orbit then time — the same result
/// for any number of threads.
///
/// # Errors
/// As [`energy_seed`] and [`section_orbit`]; the first failing orbit's error.
pub fn fixed_energy_map<F: GeneralizedForces + Copy + Sync>(
    p: &Pendulum<F>,
    section: &PoincareSection,
    energy: f64,
    seeds: &[[f64; 2]],
    run: &SectionRun,
) -> Result<EnergyMap, AnalysisError> {
    run.validate()?;
    let mut used = Vec::new();
    for (i, s) in seeds.iter().enumerate() {
        if let Some(y0) = energy_seed(p, section, energy, s[0], s[1])? {
            used.push((i, y0));
        }
    }
    let orbits: Result<Vec<Vec<Crossing>>, AnalysisError> = used
        .par_iter()
        .map(|&(i, y0)| {
            let mut v = Vec::new();
            stream_orbit(p, y0, section, run, i, |c| v.push(c)).map(|_| v)
        })
        .collect();
    Ok(EnergyMap {
        seeds: used,
        crossings: orbits?.into_iter().flatten().collect(),
    })
}

/// The result of [`fixed_energy_map`].
#[derive(Debug, Clone, PartialEq)]
pub struct EnergyMap {
    /// `(orbit id, canonical start)` of every seed inside the allowed region.
    pub seeds: Vec<(usize, [f64; 4])>,
    /// Every crossing of every orbit, by orbit then time.
    pub crossings: Vec<Crossing>,
}

/// A grid of `n1 × n2` seeds over `[a1, b1] × [a2, b2]` (both ends included;
/// `n = 1` takes the midpoint), row-major in the first coordinate.
///
/// # Errors
/// [`AnalysisError::InvalidOption`] for a zero count or a non-finite bound.
pub fn seed_grid(
    r1: [f64; 2],
    n1: usize,
    r2: [f64; 2],
    n2: usize,
) -> Result<Vec<[f64; 2]>, AnalysisError> {
    if n1 == 0 || n2 == 0 {
        return invalid("grid", format!("{n1}x{n2}"), "each count must be >= 1");
    }
    for v in r1.iter().chain(&r2) {
        if !v.is_finite() {
            return invalid("grid", v, "bounds must be finite");
        }
    }
    let pts = |r: [f64; 2], n: usize| -> Vec<f64> {
        if n == 1 {
            vec![0.5 * (r[0] + r[1])]
        } else {
            (0..n)
                .map(|i| r[0] + (r[1] - r[0]) * i as f64 / (n - 1) as f64)
                .collect()
        }
    };
    let (a, b) = (pts(r1, n1), pts(r2, n2));
    Ok(a.iter()
        .flat_map(|&x| b.iter().map(move |&y| [x, y]))
        .collect())
}
