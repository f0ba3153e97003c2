//! What the analysis bindings share: the integrator, the start, the
//! Poincaré section, matrices out, and the cap on what a call may hold.

use crate::convert::positive;
use crate::error::value_error;
use crate::model::PyPendulum;
use dpend::analysis::poincare::{Coord, PoincareSection};
use dpend::analysis::{Integrator, Method};
use dpend::ode::{Direction, Num};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

/// The integrators an analysis takes.
pub const ADAPTIVE: &str = "dop853 (alias DOP853), dopri5 (RK45)";

/// The integrator of an analysis from `method`, `rtol`, `atol` (default
/// `default_tol` each), `h_max` and `max_steps`, with the crate's checks
/// and messages.
pub fn integrator(
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    max_steps: i64,
    default_tol: f64,
) -> PyResult<Integrator> {
    let method = match method {
        "dop853" | "DOP853" => Method::Dop853,
        "dopri5" | "RK45" | "rk45" => Method::Dopri5,
        "rk4" | "gauss4" | "gl4" | "gauss6" | "gl6" => {
            return Err(value_error(format!(
                "`method` {method:?}: the analyses need an adaptive method, one of: {ADAPTIVE}"
            )))
        }
        _ => {
            return Err(value_error(format!(
                "unknown `method` {method:?} (one of: {ADAPTIVE})"
            )))
        }
    };
    let h_max = h_max.map(|h| positive("h_max", h)).transpose()?;
    let max_steps = crate::convert::count("max_steps", max_steps.into(), 1)?;
    let i = Integrator {
        method,
        rtol: rtol.unwrap_or(default_tol),
        atol: atol.unwrap_or(default_tol),
        h_max,
        max_steps,
    };
    i.check().map_err(|e| value_error(e.to_string()))?;
    Ok(i)
}

/// A count given as a Python int: at least 1 (a negative int is a
/// ValueError here, not the OverflowError of an unsigned argument).
pub fn count(name: &str, v: i64) -> PyResult<usize> {
    let n = crate::convert::count(name, v.into(), 1)?;
    usize::try_from(n).map_err(|_| value_error(format!("invalid `{name}` = {v}: too large")))
}

/// The canonical start from `y0`: `(θ1, θ2, ω1, ω2)` when `velocities`,
/// else `(θ1, θ2, p1, p2)`; every component finite.
pub fn start(
    py: Python<'_>,
    p: &PyPendulum,
    y0: &Bound<'_, PyAny>,
    velocities: bool,
) -> PyResult<[f64; 4]> {
    Ok(p.start(py, y0, velocities)?.1)
}

/// A state as the caller asked for them: `(θ1, θ2, ω1, ω2)` or canonical.
pub fn out_state(p: &PyPendulum, y: &[f64; 4], velocities: bool) -> [f64; 4] {
    if velocities {
        p.inner.velocity_state(y)
    } else {
        *y
    }
}

const COORDS: &str = "theta1, theta2, omega1, omega2, p1, p2";

fn coord(name: &str, param: &str) -> PyResult<Coord> {
    Coord::parse(name.trim()).ok_or_else(|| {
        value_error(format!(
            "unknown coordinate {name:?} in `{param}` (one of: {COORDS})"
        ))
    })
}

/// The direction of a section by name.
pub fn direction(name: &str) -> PyResult<Direction> {
    match name {
        "rising" => Ok(Direction::Rising),
        "falling" => Ok(Direction::Falling),
        "both" => Ok(Direction::Both),
        _ => Err(value_error(format!(
            "unknown `direction` {name:?} (one of: rising, falling, both)"
        ))),
    }
}

/// The name of a direction.
pub fn direction_name(d: Direction) -> &'static str {
    match d {
        Direction::Rising => "rising",
        Direction::Falling => "falling",
        Direction::Both => "both",
    }
}

/// A Poincaré section from the bindings' arguments, the CLI's rules:
/// `section` is a coordinate name, or `COORD=VALUE` as `--section` takes
/// it; `projection` two names (a sequence or `"A,B"`), default
/// `(theta1, omega1)`, or `(theta2, omega2)` for a section on θ1.
pub fn section(
    section: &str,
    value: Option<f64>,
    direction_: &str,
    modulo: bool,
    projection: Option<&Bound<'_, PyAny>>,
    wrap: bool,
) -> PyResult<PoincareSection> {
    let mut sec = PoincareSection::default();
    let (name, v) = match section.split_once('=') {
        Some((name, text)) => {
            if value.is_some() {
                return Err(value_error(format!(
                    "`section` = {section:?} gives the value and so does `value`: give one"
                )));
            }
            let v: f64 = text.trim().parse().map_err(|_| {
                value_error(format!(
                    "`section` = {section:?}: expected COORD=VALUE with a number, e.g. \"theta2=0\""
                ))
            })?;
            (name, v)
        }
        None => (section, value.unwrap_or(0.0)),
    };
    sec.coord = coord(name, "section")?;
    if !v.is_finite() {
        return Err(value_error(format!(
            "invalid `value` = {}: the section's value must be finite",
            Num(v)
        )));
    }
    sec.value = v;
    sec.direction = direction(direction_)?;
    sec.modulo_2pi = modulo;
    sec.wrap_projection = wrap;
    match projection {
        None => {
            if sec.coord == Coord::Theta1 {
                sec.projection = [Coord::Theta2, Coord::Omega2];
            }
        }
        Some(obj) => {
            let names: Vec<String> = if let Ok(s) = obj.extract::<String>() {
                s.split(',').map(|x| x.trim().to_string()).collect()
            } else {
                obj.extract::<Vec<String>>().map_err(|_| {
                    pyo3::exceptions::PyTypeError::new_err(
                        "`projection` must be two coordinate names, e.g. (\"theta1\", \"omega1\") or \"theta1,omega1\"",
                    )
                })?
            };
            if names.len() != 2 {
                return Err(value_error(format!(
                    "`projection` must name two coordinates (of: {COORDS}); got {}",
                    names.len()
                )));
            }
            sec.projection = [
                coord(&names[0], "projection")?,
                coord(&names[1], "projection")?,
            ];
        }
    }
    Ok(sec)
}

/// A small matrix of rows as a (r, c) array.
pub fn matrix<'py, R: AsRef<[f64]>>(
    py: Python<'py>,
    rows: &[R],
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = rows.iter().flat_map(|r| r.as_ref().to_vec()).collect();
    PyArray1::from_vec(py, flat).reshape([rows.len(), cols])
}

/// The most bytes a call may hold in its result (arrays of every sample).
pub const MEMORY_CAP: f64 = 4.0 * (1u64 << 30) as f64;

/// Refuse a request for `count` items of `bytes_each` bytes above [`MEMORY_CAP`].
pub fn check_size(count: f64, bytes_each: f64, params: &str) -> PyResult<()> {
    let bytes = count * bytes_each;
    if bytes.is_finite() && bytes <= MEMORY_CAP {
        return Ok(());
    }
    Err(value_error(format!(
        "{params} ask for {} samples, about {} GiB; the cap is 4 GiB: choose fewer samples",
        Num(count.ceil()),
        Num((bytes / (1u64 << 30) as f64 * 10.0).ceil() / 10.0)
    )))
}

/// The work counters as dict entries.
pub fn put_stats(d: &Bound<'_, pyo3::types::PyDict>, s: dpend::ode::Stats) -> PyResult<()> {
    d.set_item("nfev", s.n_eval)?;
    d.set_item("n_accepted", s.n_accept)?;
    d.set_item("n_rejected", s.n_reject)?;
    Ok(())
}

/// [`crate::error::analysis`], with the crate's option names that differ
/// from the Python parameters renamed (`renames`: crate name, parameter).
pub fn analysis_as(
    py: Python<'_>,
    e: dpend::analysis::AnalysisError,
    renames: &[(&str, &str)],
) -> PyErr {
    use dpend::analysis::AnalysisError;
    match e {
        AnalysisError::InvalidOption {
            field,
            value,
            allowed,
        } => {
            let name = renames
                .iter()
                .find(|(f, _)| *f == field)
                .map_or(field, |(_, to)| *to);
            value_error(format!("invalid `{name}` = {value}: {allowed}"))
        }
        other => crate::error::analysis(py, other),
    }
}
