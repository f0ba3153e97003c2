//! `dpend.poincare`, `dpend.poincare_map`, `dpend.energy_seed`.

use super::common::{
    analysis_as, check_size, count, direction_name, integrator, out_state, section, start,
};
use crate::convert::{as_array, columns, finite};
use crate::error::{analysis, value_error};
use crate::model::PyPendulum;
use crate::run::interruptible;
use dpend::analysis::poincare::{
    energy_seed as seed_of, fixed_energy_map, seed_grid, stream_orbit, Crossing, PoincareSection,
    SectionRun,
};
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Most crossings one call may hold (64 bytes each: 3.2 GB).
pub const MAX_CROSSINGS: usize = 50_000_000;

/// The section's description as dict entries.
fn put_section(d: &Bound<'_, PyDict>, s: &PoincareSection) -> PyResult<()> {
    d.set_item("section", s.coord.name())?;
    d.set_item("value", s.value)?;
    d.set_item("direction", direction_name(s.direction))?;
    d.set_item("modulo", s.modulo_2pi)?;
    d.set_item(
        "projection",
        (s.projection[0].name(), s.projection[1].name()),
    )?;
    d.set_item("wrap", s.wrap_projection)?;
    Ok(())
}

/// `t`, `y`, `points`, `energy` of crossings.
fn put_crossings(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    p: &PyPendulum,
    cs: &[Crossing],
    velocities: bool,
) -> PyResult<()> {
    let t: Vec<f64> = cs.iter().map(|c| c.t).collect();
    let y: Vec<[f64; 4]> = cs
        .iter()
        .map(|c| out_state(p, &c.state, velocities))
        .collect();
    let pts: Vec<[f64; 2]> = cs.iter().map(|c| c.point).collect();
    let e: Vec<f64> = cs.iter().map(|c| p.inner.energy(&c.state).total).collect();
    d.set_item("t", PyArray1::from_vec(py, t))?;
    d.set_item("y", columns(py, &y)?)?;
    d.set_item("points", columns(py, &pts)?)?;
    d.set_item("energy", PyArray1::from_vec(py, e))?;
    Ok(())
}

/// The crossings of one orbit with a Poincaré section (`dpend poincare`).
///
/// The section is the surface `section = value` in state space, crossed in
/// `direction`; each crossing is located on the integrator's dense output
/// (an event, good to about the tolerance) and projected on two
/// coordinates. The default is the paper's §5.3: θ2 = 0 (mod 2π) with
/// ω2 > 0, projected on (θ1, ω1).
///
/// Arguments:
///     pendulum: a `dpend.Pendulum`.
///     y0: the start, (θ1, θ2, ω1, ω2) (rad, rad/s), or canonical
///         (θ1, θ2, p1, p2) with `velocities=False`.
///     t_end: end time, s, > 0 (default 1000).
///     section: the coordinate, one of "theta1", "theta2", "omega1",
///         "omega2", "p1", "p2" (default "theta2"), or "COORD=VALUE" as the
///         CLI's --section takes it.
///     value: its value on the section (rad, rad/s or kg m²/s; default 0).
///     direction: "rising" (the coordinate increases; default), "falling"
///         or "both".
///     modulo: for an angle, count crossings of value + 2πk too (default True).
///     projection: the two coordinates of each point (default
///         ("theta1", "omega1"); ("theta2", "omega2") for a section on θ1).
///     wrap: wrap projected angles into (−π, π] (default True).
///     max_crossings: stop after this many crossings (>= 1; default none).
///     method: "dop853" (default) or "dopri5".
///     rtol, atol: tolerances (default 1e-11 each, the CLI's).
///     h_max, max_steps: largest step (s) and most step attempts (1e8).
///     velocities: states in and out as (θ, ω) (default) or canonical (θ, p).
///
/// Returns a `dpend.PoincareResult` with `t` (k,) crossing times (s), `y`
/// (4, k) the full states there, `points` (2, k) the projected points,
/// `energy` (k,) (J), `n_crossings`, the section's description (`section`,
/// `value`, `direction`, `modulo`, `projection`, `wrap`), `method`, `rtol`, `atol`, `t_end`,
/// `velocities`.
///
/// Raises ValueError for bad arguments (naming the argument),
/// dpend.IntegrationError when the run fails, KeyboardInterrupt on Ctrl-C.
///
/// Example:
///     >>> p = dpend.Pendulum.point_masses()
///     >>> r = dpend.poincare(p, [2.0, 2.5, 0.0, 0.0], 500.0)
///     >>> x, v = r.points                     # θ1 (wrapped), ω1 at each crossing
#[pyfunction]
#[pyo3(signature = (pendulum, y0, t_end=1000.0, *, section="theta2", value=None,
    direction="rising", modulo=true, projection=None, wrap=true, max_crossings=None,
    method="dop853", rtol=None, atol=None, h_max=None, max_steps=100_000_000, velocities=true))]
#[allow(clippy::too_many_arguments)]
pub fn poincare<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    y0: &Bound<'py, PyAny>,
    t_end: f64,
    section: &str,
    value: Option<f64>,
    direction: &str,
    modulo: bool,
    projection: Option<&Bound<'py, PyAny>>,
    wrap: bool,
    max_crossings: Option<i64>,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    max_steps: i64,
    velocities: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = *pendulum;
    let y = start(py, &p, y0, velocities)?;
    crate::convert::positive("t_end", t_end)?;
    let sec = self::section(section, value, direction, modulo, projection, wrap)?;
    let solver = integrator(method, rtol, atol, h_max, max_steps, 1e-11)?;
    let max_crossings = match max_crossings {
        Some(n) => Some(count("max_crossings", n)?),
        None => None,
    };
    let limit = match max_crossings {
        Some(n) if n > MAX_CROSSINGS => {
            return Err(value_error(format!(
                "invalid `max_crossings` = {n}: at most {MAX_CROSSINGS} crossings per call"
            )))
        }
        Some(n) => n,
        None => MAX_CROSSINGS,
    };
    let run = SectionRun {
        t_end,
        max_crossings: Some(limit),
        solver,
    };
    let cs = interruptible(
        py,
        || {
            let mut v = Vec::new();
            stream_orbit(&p.inner, y, &sec, &run, 0, |c| v.push(c)).map(|_| v)
        },
        analysis,
    )?;
    if max_crossings.is_none() && cs.len() >= MAX_CROSSINGS {
        return Err(value_error(format!(
            "more than {MAX_CROSSINGS} crossings before `t_end`: pass `max_crossings` or a shorter `t_end`"
        )));
    }
    let d = PyDict::new(py);
    put_crossings(py, &d, &p, &cs, velocities)?;
    d.set_item("n_crossings", cs.len())?;
    put_section(&d, &sec)?;
    d.set_item("method", solver.method.name())?;
    d.set_item("rtol", solver.rtol)?;
    d.set_item("atol", solver.atol)?;
    d.set_item("t_end", t_end)?;
    d.set_item("max_crossings", max_crossings)?;
    d.set_item("velocities", velocities)?;
    Ok(d)
}

/// `(from, to, n)` seeds along one axis.
fn axis(
    obj: Option<&Bound<'_, PyAny>>,
    name: &str,
    default: (f64, f64, i64),
) -> PyResult<([f64; 2], usize)> {
    let (a, b, n) = match obj {
        None => default,
        Some(o) => o.extract::<(f64, f64, i64)>().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "`{name}` must be (from, to, n): two numbers and a count >= 1"
            ))
        })?,
    };
    if !(a.is_finite() && b.is_finite()) {
        return Err(value_error(format!(
            "invalid `{name}` = ({a}, {b}, {n}): the bounds must be finite"
        )));
    }
    if !(1..=4096).contains(&n) {
        return Err(value_error(format!(
            "invalid `{name}` = ({a}, {b}, {n}): the count must be in 1..=4096"
        )));
    }
    Ok(([a, b], n as usize))
}

/// The seeds `(angle, omega)` of a fixed-energy map or an orbit search:
/// `seeds` of shape (2, S), or the grid `seed_angle` × `seed_omega` (each
/// `(from, to, n)`, the defaults when not given).
pub fn seed_list(
    py: Python<'_>,
    seeds: Option<&Bound<'_, PyAny>>,
    seed_angle: Option<&Bound<'_, PyAny>>,
    seed_omega: Option<&Bound<'_, PyAny>>,
    default_angle: (f64, f64, i64),
    default_omega: (f64, f64, i64),
) -> PyResult<Vec<[f64; 2]>> {
    let list: Vec<[f64; 2]> = match seeds {
        Some(s) => {
            if seed_angle.is_some() || seed_omega.is_some() {
                return Err(value_error(
                    "give `seeds` or `seed_angle`/`seed_omega`, not both",
                ));
            }
            let a = as_array(py, s, "seeds")?;
            let ro = a.readonly();
            let v = ro.as_array();
            if v.ndim() != 2 || v.shape()[0] != 2 || v.shape()[1] == 0 {
                return Err(value_error(format!(
                    "`seeds` must have shape (2, S), S >= 1 (rows: angle, omega); got shape {:?}",
                    a.shape()
                )));
            }
            (0..v.shape()[1]).map(|k| [v[[0, k]], v[[1, k]]]).collect()
        }
        None => {
            let (ra, na) = axis(seed_angle, "seed_angle", default_angle)?;
            let (rw, nw) = axis(seed_omega, "seed_omega", default_omega)?;
            seed_grid(ra, na, rw, nw).map_err(|e| analysis(py, e))?
        }
    };
    if let Some(s) = list
        .iter()
        .find(|s| !(s[0].is_finite() && s[1].is_finite()))
    {
        return Err(value_error(format!(
            "invalid seed ({}, {}) in `seeds`: must be finite",
            s[0], s[1]
        )));
    }
    Ok(list)
}

/// A fixed-energy Poincaré map: many orbits of one energy, seeded on the
/// section, integrated in parallel (`dpend poincare --energy`, the CLI's
/// `plot poincare`).
///
/// Each seed `(angle, omega)` gives the angle not on the section and its
/// angular velocity; the section link's velocity is solved from the energy
/// equation (the root of the section's direction, `dpend.energy_seed`).
/// Seeds outside the energetically allowed region are skipped. Each orbit
/// runs until `t_end` or `max_crossings` crossings. The result does not
/// depend on the number of threads.
///
/// Arguments:
///     pendulum: a `dpend.Pendulum`.
///     energy: the energy of every orbit, J (finite).
///     seed_angle: the other angle over (from, to, n), rad (default
///         (-3, 3, 11); n in 1..=4096; n = 1 takes the midpoint).
///     seed_omega: its angular velocity over (from, to, n), rad/s (default
///         (-6, 6, 11)); the seeds are the grid of both, angle-major.
///     seeds: instead of the grid, explicit seeds, shape (2, S): rows
///         angle and omega.
///     t_end: end time of each orbit, s (default 10000).
///     max_crossings: crossings per orbit, >= 1 (default 500).
///     section, value, direction, modulo, projection, wrap: as in
///         `dpend.poincare` (the section must be on theta1 or theta2 and
///         the direction rising or falling).
///     method, rtol, atol, h_max, max_steps: as in `dpend.poincare`
///         (tolerances 1e-11 by default).
///     velocities: the states out as (θ, ω) (default) or canonical.
///
/// Returns a `dpend.PoincareMap`: per crossing (all orbits, by orbit then
/// time) `orbit` (N,) the seed's index, `t` (N,), `y` (4, N), `points`
/// (2, N), `energy` (N,); per seed `seeds` (2, S) and `seed_used` (S,)
/// bool; per orbit run `seed_index` (U,), `y0` (4, U) the starts,
/// `counts` (U,) crossings; and `orbits`, a list of U `PoincareResult`s
/// (views into the arrays), plus the section and solver description.
///
/// Example:
///     >>> p = dpend.Pendulum.point_masses()
///     >>> m = dpend.poincare_map(p, -15.0, seed_angle=(-1, 1, 5), seed_omega=(-2, 2, 5),
///     ...                        max_crossings=200)
///     >>> for o in m.orbits: plt.plot(*o.points, ",")
#[pyfunction]
#[pyo3(signature = (pendulum, energy, *, seed_angle=None, seed_omega=None, seeds=None,
    t_end=10_000.0, max_crossings=500, section="theta2", value=None, direction="rising",
    modulo=true, projection=None, wrap=true, method="dop853", rtol=None, atol=None, h_max=None,
    max_steps=100_000_000, velocities=true))]
#[allow(clippy::too_many_arguments)]
pub fn poincare_map<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    energy: f64,
    seed_angle: Option<&Bound<'py, PyAny>>,
    seed_omega: Option<&Bound<'py, PyAny>>,
    seeds: Option<&Bound<'py, PyAny>>,
    t_end: f64,
    max_crossings: i64,
    section: &str,
    value: Option<f64>,
    direction: &str,
    modulo: bool,
    projection: Option<&Bound<'py, PyAny>>,
    wrap: bool,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    max_steps: i64,
    velocities: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = *pendulum;
    finite("energy", energy)?;
    crate::convert::positive("t_end", t_end)?;
    let max_crossings = count("max_crossings", max_crossings)?;
    let sec = self::section(section, value, direction, modulo, projection, wrap)?;
    let solver = integrator(method, rtol, atol, h_max, max_steps, 1e-11)?;
    let list = seed_list(
        py,
        seeds,
        seed_angle,
        seed_omega,
        (-3.0, 3.0, 11),
        (-6.0, 6.0, 11),
    )?;
    check_size(
        list.len() as f64 * max_crossings as f64,
        136.0,
        "`max_crossings` times the number of seeds",
    )?;
    let run = SectionRun {
        t_end,
        max_crossings: Some(max_crossings),
        solver,
    };
    let m = interruptible(
        py,
        || fixed_energy_map(&p.inner, &sec, energy, &list, &run),
        |py, e| analysis_as(py, e, &[("coord", "section")]),
    )?;

    let d = PyDict::new(py);
    d.set_item("energy_level", energy)?;
    put_crossings(py, &d, &p, &m.crossings, velocities)?;
    let orbit: Vec<i64> = m.crossings.iter().map(|c| c.orbit as i64).collect();
    d.set_item("orbit", PyArray1::from_vec(py, orbit))?;
    d.set_item("seeds", columns(py, &list)?)?;
    let mut used = vec![false; list.len()];
    for (i, _) in &m.seeds {
        used[*i] = true;
    }
    d.set_item("seed_used", PyArray1::from_vec(py, used))?;
    let idx: Vec<i64> = m.seeds.iter().map(|s| s.0 as i64).collect();
    let starts: Vec<[f64; 4]> = m
        .seeds
        .iter()
        .map(|s| out_state(&p, &s.1, velocities))
        .collect();
    let mut counts = vec![0i64; m.seeds.len()];
    let mut k = 0;
    for c in &m.crossings {
        while m.seeds[k].0 != c.orbit {
            k += 1;
        }
        counts[k] += 1;
    }
    d.set_item("seed_index", PyArray1::from_vec(py, idx))?;
    d.set_item("y0", columns(py, &starts)?)?;
    d.set_item("counts", PyArray1::from_vec(py, counts))?;
    d.set_item("n_crossings", m.crossings.len())?;
    put_section(&d, &sec)?;
    d.set_item("method", solver.method.name())?;
    d.set_item("rtol", solver.rtol)?;
    d.set_item("atol", solver.atol)?;
    d.set_item("t_end", t_end)?;
    d.set_item("max_crossings", max_crossings)?;
    d.set_item("velocities", velocities)?;
    Ok(d)
}

/// A start on the section with total energy `energy` (J): the state at
/// which an orbit of that energy crosses θ_k = value (k the section's
/// link) with the other angle `angle` (rad) and its angular velocity
/// `omega` (rad/s), or None outside the energetically allowed region (or
/// where the crossing direction cannot occur).
///
/// The section link's velocity solves the energy equation, a quadratic;
/// `direction` ("rising": ω_k > 0, default; or "falling") picks the root.
/// This is the paper's §5.3, corrected (shared/seed/ERRATA.md).
///
/// Arguments: `section` ("theta2", default, or "theta1"; or
/// "theta2=VALUE"), `value` (rad, default 0), `direction`, `velocities`
/// (return (θ1, θ2, ω1, ω2), default, or canonical (θ1, θ2, p1, p2)).
///
/// Example:
///     >>> y0 = dpend.energy_seed(p, -15.0, 0.5, 0.0)   # θ1 = 0.5, ω1 = 0 on θ2 = 0
///     >>> round(p.energy(y0), 9)
///     -15.0
#[pyfunction]
#[pyo3(signature = (pendulum, energy, angle, omega, *, section="theta2", value=None,
    direction="rising", velocities=true))]
#[allow(clippy::too_many_arguments)]
pub fn energy_seed<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    energy: f64,
    angle: f64,
    omega: f64,
    section: &str,
    value: Option<f64>,
    direction: &str,
    velocities: bool,
) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
    let sec = self::section(section, value, direction, true, None, true)?;
    let y = seed_of(&pendulum.inner, &sec, energy, angle, omega)
        .map_err(|e| analysis_as(py, e, &[("coord", "section"), ("theta", "angle")]))?;
    Ok(y.map(|y| PyArray1::from_slice(py, &out_state(pendulum, &y, velocities))))
}
