//! Maps: one value (or the final state) per point of a grid over two axes,
//! each an initial angle or angular velocity or a model parameter; or, for
//! [`Quantity::Poincare`], a grid of seeds on a Poincaré section at one
//! energy.

use crate::engine::{self, Member, Method, Options, Quantity};
use dpend_analysis::poincare::{energy_seed, Coord, PoincareSection};
use dpend_models::{ModelError, ModelKind, Pendulum};
use std::ops::Range;

/// The most crossings per orbit of a fixed-energy map.
pub const MAX_CROSSINGS: usize = 100_000;

/// What an axis varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Param {
    /// Initial θ1, rad.
    Theta1,
    /// Initial θ2, rad.
    Theta2,
    /// Initial ω1, rad/s.
    Omega1,
    /// Initial ω2, rad/s.
    Omega2,
    /// Mass of link 1, kg.
    M1,
    /// Mass of link 2, kg.
    M2,
    /// Length of link 1, m.
    L1,
    /// Length of link 2, m.
    L2,
    /// Gravity, m/s².
    G,
}

impl Param {
    /// Every axis name, as [`Param::parse`] reads it.
    pub const NAMES: [&'static str; 9] = [
        "theta1", "theta2", "omega1", "omega2", "m1", "m2", "l1", "l2", "g",
    ];

    /// From its name (`theta1`, …, `g`).
    pub fn parse(s: &str) -> Option<Self> {
        use Param::*;
        let all = [Theta1, Theta2, Omega1, Omega2, M1, M2, L1, L2, G];
        Self::NAMES.iter().position(|n| *n == s).map(|i| all[i])
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// An angle (θ) or angular velocity (ω): degrees apply.
    pub fn is_angular(self) -> bool {
        (self as usize) < 4
    }

    /// A model parameter rather than a part of the start.
    pub fn is_model(self) -> bool {
        (self as usize) >= 4
    }
}

/// One axis: `n` evenly spaced values from `from` to `to` inclusive (`from` alone when `n = 1`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// What it varies.
    pub param: Param,
    /// First value (SI units, radians).
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values (>= 1).
    pub n: usize,
}

impl Axis {
    /// The i-th value.
    pub fn value(&self, i: usize) -> f64 {
        if self.n <= 1 {
            self.from
        } else if i + 1 == self.n {
            self.to
        } else {
            self.from + (self.to - self.from) * (i as f64 / (self.n - 1) as f64)
        }
    }
}

/// `base` with the model parameter `param` set to `v` (described the same way:
/// point masses, rods, or rigid links keeping their centres of mass and inertias).
///
/// # Errors
/// As the model's constructors, for a value they reject.
pub fn with_param(base: &Pendulum, param: Param, v: f64) -> Result<Pendulum, ModelError> {
    let [mut a, mut b] = *base.links();
    let mut g = base.g();
    match param {
        Param::M1 => a.m = v,
        Param::M2 => b.m = v,
        Param::L1 => a.l = v,
        Param::L2 => b.l = v,
        Param::G => g = v,
        _ => return Ok(*base),
    }
    match base.kind() {
        ModelKind::PointMass => Pendulum::point_masses(a.m, b.m, a.l, b.l, g),
        ModelKind::Rods => Pendulum::rods(a.m, b.m, a.l, b.l, g),
        ModelKind::Rigid => Pendulum::rigid(a, b, g),
        ModelKind::Rig => {
            Pendulum::general(a, b, g, base.rotors()).map(|p| p.described_as(ModelKind::Rig))
        }
    }
}

/// The two seed coordinates of a fixed-energy map on `section`: the other
/// angle and its angular velocity, as [`energy_seed`] takes them (θ1, ω1 on
/// a θ2 section; θ2, ω2 on a θ1 section). `None` for a section that is not
/// on an angle.
pub fn seed_params(section: &PoincareSection) -> Option<[Param; 2]> {
    match section.coord {
        Coord::Theta2 => Some([Param::Theta1, Param::Omega1]),
        Coord::Theta1 => Some([Param::Theta2, Param::Omega2]),
        _ => None,
    }
}

/// The lowest energy a start on the section `θ_k = value` can have (at rest
/// with the other link hanging down), J: `−G_other − G_k cos(value)`.
pub fn section_min_energy(p: &Pendulum, section: &PoincareSection) -> f64 {
    let [_, _, _, g1, g2] = p.coefficients();
    let (gk, go) = if section.coord == Coord::Theta1 {
        (g1, g2)
    } else {
        (g2, g1)
    };
    -go - gk * section.value.cos()
}

/// A map: the grid (`x` varies along a row, `y` from row to row), the base
/// pendulum and start for everything the axes leave alone, what to compute
/// and the integration settings.
///
/// For [`Quantity::Poincare`] the axes are the two seed coordinates on the
/// section ([`seed_params`], in either order) and every grid point is the
/// start [`energy_seed`] gives at the quantity's energy (`start` is not
/// used); a point outside the energetically allowed region gets a start of
/// NaN, which the engine does not integrate (its values are NaN).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapSpec {
    /// Column axis.
    pub x: Axis,
    /// Row axis.
    pub y: Axis,
    /// The pendulum where no axis is a model parameter.
    pub base: Pendulum,
    /// `(θ1, θ2, ω1, ω2)` where no axis sets them.
    pub start: [f64; 4],
    /// What each point reports.
    pub quantity: Quantity,
    /// Method and end time.
    pub options: Options,
}

impl MapSpec {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.n * self.y.n
    }

    /// True for an empty grid.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Values per row.
    pub fn row_len(&self) -> usize {
        self.x.n * self.quantity.width()
    }

    /// The pendulum and start of grid point (`row`, `col`).
    ///
    /// # Errors
    /// A model parameter the constructors reject.
    pub fn member(&self, row: usize, col: usize) -> Result<Member, ModelError> {
        if let Quantity::Poincare {
            section, energy, ..
        } = &self.quantity
        {
            return self.seed(section, *energy, row, col);
        }
        let mut p = self.base;
        let mut v = self.start;
        for (ax, i) in [(&self.x, col), (&self.y, row)] {
            let val = ax.value(i);
            match ax.param {
                Param::Theta1 => v[0] = val,
                Param::Theta2 => v[1] = val,
                Param::Omega1 => v[2] = val,
                Param::Omega2 => v[3] = val,
                m => p = with_param(&p, m, val)?,
            }
        }
        let y0 = p.canonical_from_velocities(v)?;
        Ok(Member { pendulum: p, y0 })
    }

    /// The fixed-energy seed at (`row`, `col`).
    fn seed(
        &self,
        section: &PoincareSection,
        energy: f64,
        row: usize,
        col: usize,
    ) -> Result<Member, ModelError> {
        let mut angle = f64::NAN;
        let mut omega = f64::NAN;
        for (ax, i) in [(&self.x, col), (&self.y, row)] {
            match ax.param {
                Param::Theta1 | Param::Theta2 => angle = ax.value(i),
                _ => omega = ax.value(i),
            }
        }
        let y0 = energy_seed(&self.base, section, energy, angle, omega)
            .map_err(|_| ModelError::InvalidParameter {
                field: "section",
                value: section.value,
                allowed: "a fixed-energy map needs a section on theta1 or theta2, crossed rising \
                          or falling, with finite energy and seeds",
            })?
            .unwrap_or([f64::NAN; 4]);
        Ok(Member {
            pendulum: self.base,
            y0,
        })
    }

    /// The checks of a fixed-energy map: the section, the crossings, the
    /// energy and the axes.
    fn validate_poincare(
        &self,
        crossings: usize,
        section: &PoincareSection,
        energy: f64,
    ) -> Result<(), ModelError> {
        let bad = |field, value, allowed| {
            Err(ModelError::InvalidParameter {
                field,
                value,
                allowed,
            })
        };
        if crossings == 0 || crossings > MAX_CROSSINGS {
            return bad(
                "crossings",
                crossings as f64,
                "must be in 1..=100000 crossings per orbit",
            );
        }
        let Some(params) = seed_params(section) else {
            return bad(
                "section",
                section.value,
                "a fixed-energy map needs a section on theta1 or theta2",
            );
        };
        if !section.value.is_finite() {
            return bad("section", section.value, "must be finite");
        }
        if section.direction == dpend_ode::Direction::Both {
            return bad(
                "direction",
                f64::NAN,
                "a fixed-energy map needs the crossings of one direction (rising or falling)",
            );
        }
        if !energy.is_finite() {
            return bad("energy", energy, "must be finite");
        }
        let e_min = section_min_energy(&self.base, section);
        if energy < e_min {
            return bad(
                "energy",
                energy,
                "below the lowest energy on the section (at rest, the other link hanging down)",
            );
        }
        let mut axes = [self.x.param, self.y.param];
        axes.sort_by_key(|p| *p as usize);
        if axes != params {
            return bad(
                "axes",
                f64::NAN,
                "the axes of a fixed-energy map are the seed coordinates on the section: theta1 \
                 and omega1 on a theta2 section, theta2 and omega2 on a theta1 section",
            );
        }
        Ok(())
    }

    /// Check every grid point's model and start (fast: no integration).
    ///
    /// # Errors
    /// The first point the model rejects; for [`Quantity::Poincare`] a
    /// section not on an angle, both directions, crossings outside
    /// `1..=`[`MAX_CROSSINGS`], an energy below [`section_min_energy`] or
    /// axes that are not [`seed_params`].
    pub fn validate(&self) -> Result<(), ModelError> {
        if let Quantity::Poincare {
            crossings,
            section,
            energy,
        } = &self.quantity
        {
            self.validate_poincare(*crossings, section, *energy)?;
            if !matches!(self.options.method, Method::Rk4 { .. }) {
                return Err(ModelError::InvalidParameter {
                    field: "method",
                    value: f64::NAN,
                    allowed: "the Poincaré ensemble integrates with RK4 lanes only",
                });
            }
        }
        if let Quantity::Indicator {
            which,
            renorm_steps,
        } = self.quantity
        {
            if !matches!(self.options.method, Method::Rk4 { .. }) {
                return Err(ModelError::InvalidParameter {
                    field: "method",
                    value: f64::NAN,
                    allowed: "the chaos indicators integrate the tangent flow with RK4 lanes only",
                });
            }
            if renorm_steps == 0 {
                return Err(ModelError::InvalidParameter {
                    field: "renorm",
                    value: 0.0,
                    allowed: "must be >= 1",
                });
            }
            if let crate::Indicator::Gali(k) = which {
                if !(2..=4).contains(&k) {
                    return Err(ModelError::InvalidParameter {
                        field: "k",
                        value: k as f64,
                        allowed: "GALI_k needs k = 2, 3 or 4",
                    });
                }
            }
        }
        let t_end = self.options.t_end;
        if !(t_end > 0.0 && t_end.is_finite()) {
            return Err(ModelError::InvalidParameter {
                field: "t_end",
                value: t_end,
                allowed: "must be a finite number > 0",
            });
        }
        if let Err((field, allowed)) = self.options.method.check() {
            let value = match (field, self.options.method) {
                (_, Method::Rk4 { dt } | Method::Gl4 { dt }) => dt,
                ("atol", Method::Dopri5 { atol, .. }) => atol,
                (_, Method::Dopri5 { rtol, .. }) => rtol,
            };
            return Err(ModelError::InvalidParameter {
                field,
                value,
                allowed,
            });
        }
        let rows: Vec<usize> = if self.x.param.is_model() || self.y.param.is_model() {
            (0..self.y.n).collect()
        } else {
            vec![0, self.y.n - 1]
        };
        for r in rows {
            for c in 0..self.x.n {
                self.member(r, c)?;
            }
        }
        Ok(())
    }

    /// Compute `rows` of the map into `out` (`rows.len() * row_len()` values,
    /// row-major, `quantity.width()` values per point), in parallel over tiles.
    ///
    /// # Panics
    /// On a grid point that [`MapSpec::validate`] would reject, or a wrong `out` length.
    pub fn compute_rows(&self, rows: Range<usize>, out: &mut [f64]) {
        let nx = self.x.n;
        let first = rows.start * nx;
        let n = rows.len() * nx;
        let member = |i: usize| {
            let k = first + i;
            self.member(k / nx, k % nx)
                .expect("grid point validated by MapSpec::validate")
        };
        engine::run(&self.quantity, n, member, &self.options, out);
    }
}

/// Rows `[start, end)` of shard `k` (0-based) of `n` over `rows` rows: contiguous
/// row blocks, the first `rows % n` one row longer.
pub fn shard_rows(rows: usize, k: usize, n: usize) -> Range<usize> {
    let (q, r) = (rows / n, rows % n);
    let start = k * q + k.min(r);
    start..start + q + usize::from(k < r)
}
