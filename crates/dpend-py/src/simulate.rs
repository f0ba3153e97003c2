//! `dpend.simulate`: one trajectory, the result in `solve_ivp`'s shape.

use crate::convert::{columns, finite, positive, vector};
use crate::error::{ode, value_error};
use crate::model::PyPendulum;
use crate::run::Watched;
use dpend::ode::{
    dop853, integrate_until, Direction, Dop853, Dopri5, Dopri5Options, Event, Gauss, GaussOrder,
    OdeError, Output, Record, Rk4, RunReport, Stepper,
};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::cell::RefCell;
use std::ops::ControlFlow;
use std::sync::Mutex;

/// The integrator with its options: the CLI's own type.
pub use dpend_cli::scenario::Method;

/// The method names `simulate` takes.
pub const METHODS: &str = "dopri5 (alias RK45), dop853 (DOP853), rk4, gauss4 (gl4), gauss6 (gl6)";

/// Parse `method` with its options, the CLI's rules and messages.
pub fn method(
    name: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    step: Option<f64>,
    h_max: Option<f64>,
    max_steps: u64,
) -> PyResult<Method> {
    let adaptive = match name {
        "dopri5" | "RK45" | "rk45" | "dop853" | "DOP853" => true,
        "rk4" | "gauss4" | "gl4" | "gauss6" | "gl6" => false,
        _ => {
            return Err(value_error(format!(
                "unknown `method` {name:?} (one of: {METHODS})"
            )))
        }
    };
    if adaptive {
        if step.is_some() {
            return Err(value_error(
                "`step` applies only to the fixed-step methods rk4, gauss4, gauss6 (dopri5 and dop853 choose their own steps; set rtol, atol)",
            ));
        }
        let (rtol, atol) = (rtol.unwrap_or(1e-10), atol.unwrap_or(1e-10));
        let dp5 = matches!(name, "dopri5" | "RK45" | "rk45");
        let mut o = if dp5 {
            Dopri5Options::with_tol(rtol, atol)
        } else {
            dop853::default_options(rtol, atol)
        }
        .map_err(|e| value_error(e.to_string()))?;
        o.h_max = h_max.map(|h| positive("h_max", h)).transpose()?;
        if max_steps == 0 {
            return Err(value_error("invalid `max_steps` = 0: must be >= 1"));
        }
        o.max_steps = max_steps;
        Ok(if dp5 {
            Method::Dopri5(o)
        } else {
            Method::Dop853(o)
        })
    } else {
        for (n, v) in [("rtol", rtol), ("atol", atol), ("h_max", h_max)] {
            if v.is_some() {
                return Err(value_error(format!(
                    "`{n}` applies only to the adaptive methods dopri5 and dop853 (the fixed-step methods take `step`)"
                )));
            }
        }
        let default = if name == "rk4" { 1e-3 } else { 1e-2 };
        let h = positive("step", step.unwrap_or(default))?;
        Ok(match name {
            "rk4" => Method::Rk4(h),
            "gauss4" | "gl4" => Method::Gauss(h, GaussOrder::Four),
            _ => Method::Gauss(h, GaussOrder::Six),
        })
    }
}

/// Run `method` on `p` with `output`, `events`, streaming to `sink`; with
/// `watch`, the stepper is [`Watched`] (Ctrl-C stops it, the exception
/// kept there).
#[allow(clippy::too_many_arguments)]
pub fn drive<S: dpend::ode::System<4> + Copy>(
    p: S,
    m: Method,
    t0: f64,
    y0: [f64; 4],
    t_end: f64,
    output: &Output,
    events: &[Event<'_, 4>],
    watch: Option<&Mutex<Option<PyErr>>>,
    sink: impl FnMut(&Record<4>) -> ControlFlow<()>,
) -> Result<RunReport<4>, OdeError> {
    fn go<St: Stepper<4>>(
        s: St,
        output: &Output,
        events: &[Event<'_, 4>],
        watch: Option<&Mutex<Option<PyErr>>>,
        sink: impl FnMut(&Record<4>) -> ControlFlow<()>,
    ) -> Result<RunReport<4>, OdeError> {
        match watch {
            Some(w) => integrate_until(&mut Watched::new(s, w), output, events, sink),
            None => {
                let mut s = s;
                integrate_until(&mut s, output, events, sink)
            }
        }
    }
    match m {
        Method::Dopri5(o) => go(
            Dopri5::new(p, t0, y0, t_end, o)?,
            output,
            events,
            watch,
            sink,
        ),
        Method::Dop853(o) => go(
            Dop853::new(p, t0, y0, t_end, o)?,
            output,
            events,
            watch,
            sink,
        ),
        Method::Rk4(h) => go(Rk4::new(p, t0, y0, t_end, h)?, output, events, watch, sink),
        Method::Gauss(h, k) => go(
            Gauss::new(p, t0, y0, t_end, h, k)?,
            output,
            events,
            watch,
            sink,
        ),
    }
}

/// What a run reports: `t_eval` times, every `dt` (at most [`MAX_SAMPLES`]
/// over `span`), or every accepted step.
pub fn output(
    py: Python<'_>,
    t_eval: Option<&Bound<'_, PyAny>>,
    dt: Option<f64>,
    span: f64,
) -> PyResult<Output> {
    Ok(match (t_eval, dt) {
        (Some(_), Some(_)) => return Err(value_error("give `t_eval` or `dt`, not both")),
        (Some(te), None) => Output::At(vector(py, te, "t_eval")?),
        (None, Some(d)) => {
            let d = positive("dt", d)?;
            if span / d > MAX_SAMPLES as f64 {
                return Err(value_error(format!(
                    "`dt` = {} gives more than {MAX_SAMPLES} samples over the span {}; choose a larger dt",
                    dpend::ode::Num(d),
                    dpend::ode::Num(span)
                )));
            }
            Output::Every(d)
        }
        (None, None) => Output::Steps,
    })
}

/// Most samples one call may return (3.2 GB of states).
pub const MAX_SAMPLES: usize = 100_000_000;

struct Collected {
    t: Vec<f64>,
    y: Vec<[f64; 4]>,
    events: Vec<(usize, f64, [f64; 4])>,
    report: RunReport<4>,
    too_many: bool,
}

/// Solve the double pendulum's equations from `y0` over `[t0, t_end]`.
///
/// Arguments (SciPy's `solve_ivp` conventions where they apply):
///     pendulum: a `dpend.Pendulum`.
///     y0: the start, (θ1, θ2, ω1, ω2) in rad and rad/s, or canonical
///         (θ1, θ2, p1, p2) with `velocities=False`.
///     t_end: end time, s (`t0` to `t_end`, either direction).
///     method: "dopri5" (Dormand–Prince 5(4), SciPy's "RK45"), "dop853"
///         ("DOP853"), "rk4", "gauss4", "gauss6" (symplectic Gauss–Legendre).
///     rtol, atol: tolerances of the adaptive methods (default 1e-10 each;
///         rtol in (0, 1), atol >= 0).
///     step: the fixed step of rk4 (default 1e-3 s) and gauss4/gauss6 (1e-2 s).
///     t_eval: times to report (inside the span, monotone); or
///     dt: report every dt seconds (t0 + k dt exactly, and t_end);
///         neither: every accepted step.
///     events: callables `g(t, y)` (or a list of them), `y` as the result's
///         rows; a sign change of g is located on the dense output. As in
///         SciPy, `g.terminal = True` stops the run there and
///         `g.direction` (> 0 rising, < 0 falling, 0 both) filters crossings.
///         (Python events hold the GIL; for fast sections use
///         `dpend.poincare`.)
///     velocities: states in (θ, ω) (default) or canonical (θ, p).
///     h_max: largest step of the adaptive methods (s, > 0).
///     max_steps: most step attempts (default 1e8).
///     t0: start time (default 0).
///
/// Returns an `OdeResult`: `t` (n,), `y` (4, n), `t_events`, `y_events`
/// (per event: times (k,) and states (k, 4)), `nfev`, `njev` (0), `nlu` (0),
/// `status` (0: reached t_end, 1: a terminal event), `message`, `success`,
/// and dpend's `energy` (n,) (J), `energy_drift` (max |H − H0| / scale),
/// `n_accepted`, `n_rejected`, `method`.
///
/// Raises ValueError for bad arguments (naming the argument and its range),
/// dpend.IntegrationError (with `.t`) when the run cannot go on,
/// KeyboardInterrupt on Ctrl-C.
///
/// Example:
///     >>> p = dpend.Pendulum.point_masses()
///     >>> sol = dpend.simulate(p, [2.0, 2.5, 0.0, 0.0], 100.0, dt=0.01)
///     >>> sol.y.shape
///     (4, 10001)
#[pyfunction]
#[pyo3(signature = (pendulum, y0, t_end, *, method="dopri5", rtol=None, atol=None, step=None,
    t_eval=None, dt=None, events=None, velocities=true, h_max=None, max_steps=100_000_000, t0=0.0))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    y0: &Bound<'py, PyAny>,
    t_end: f64,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    step: Option<f64>,
    t_eval: Option<&Bound<'py, PyAny>>,
    dt: Option<f64>,
    events: Option<&Bound<'py, PyAny>>,
    velocities: bool,
    h_max: Option<f64>,
    max_steps: i128,
    t0: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let p = pendulum.inner;
    let max_steps = crate::convert::count("max_steps", max_steps, 1)?;
    let m = self::method(method, rtol, atol, step, h_max, max_steps)?;
    finite("t0", t0)?;
    finite("t_end", t_end)?;
    if t_end == t0 {
        return Err(value_error("`t_end` must differ from `t0`"));
    }
    let (given, y0c) = pendulum.start(py, y0, velocities)?;
    let span = (t_end - t0).abs();
    let output = self::output(py, t_eval, dt, span)?;
    if let Method::Rk4(h) | Method::Gauss(h, _) = m {
        if span / h > 1e10 {
            return Err(value_error(format!(
                "`step` = {} needs more than 1e10 steps; choose a larger step",
                dpend::ode::Num(h)
            )));
        }
    }
    let user_events: Vec<Bound<'py, PyAny>> = match events {
        None => vec![],
        Some(e) if e.is_callable() => vec![e.clone()],
        Some(e) => e
            .try_iter()
            .map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(
                    "`events` must be a callable g(t, y) or a list of them",
                )
            })?
            .collect::<PyResult<Vec<_>>>()?,
    };
    for e in &user_events {
        if !e.is_callable() {
            return Err(pyo3::exceptions::PyTypeError::new_err(
                "`events` must be a callable g(t, y) or a list of them",
            ));
        }
    }

    let caught: Mutex<Option<PyErr>> = Mutex::new(None);
    let collect = |events: &[Event<'_, 4>]| -> Result<Collected, OdeError> {
        let mut c = Collected {
            t: Vec::new(),
            y: Vec::new(),
            events: Vec::new(),
            report: RunReport {
                stats: Default::default(),
                t: t0,
                y: y0c,
                stopped_by: None,
                interrupted: false,
            },
            too_many: false,
        };
        let report = drive(p, m, t0, y0c, t_end, &output, events, Some(&caught), |r| {
            match r {
                Record::Sample { t, y } => {
                    if c.t.len() >= MAX_SAMPLES {
                        c.too_many = true;
                        return ControlFlow::Break(());
                    }
                    c.t.push(*t);
                    c.y.push(*y);
                }
                Record::Event(h) => c.events.push((h.index, h.t, h.y)),
            }
            ControlFlow::Continue(())
        })?;
        c.report = report;
        Ok(c)
    };

    let c = if user_events.is_empty() {
        // Off the GIL, on this thread: the watched stepper takes the GIL
        // back every 20 ms to let Python see Ctrl-C.
        let r = py.detach(|| collect(&[]));
        r.map_err(|e| interrupted(&caught).unwrap_or_else(|| ode(py, e)))?
    } else {
        // Python events: the run holds the GIL (each g is Python code).
        let failure: RefCell<Option<PyErr>> = RefCell::new(None);
        let evs: Vec<Event<'_, 4>> = user_events
            .iter()
            .map(|g| {
                let f = |t: f64, y: &[f64; 4]| -> f64 {
                    if failure.borrow().is_some() {
                        return 0.0;
                    }
                    let yy = if velocities { p.velocity_state(y) } else { *y };
                    let r = g
                        .call1((t, PyArray1::from_slice(py, &yy)))
                        .and_then(|v| v.extract::<f64>());
                    match r {
                        Ok(v) => v,
                        Err(e) => {
                            *failure.borrow_mut() = Some(e);
                            0.0
                        }
                    }
                };
                let dir = match g.getattr("direction").and_then(|d| d.extract::<f64>()) {
                    Ok(d) if d > 0.0 => Direction::Rising,
                    Ok(d) if d < 0.0 => Direction::Falling,
                    _ => Direction::Both,
                };
                let term = g
                    .getattr("terminal")
                    .and_then(|d| d.is_truthy())
                    .unwrap_or(false);
                Event::new(f).direction(dir).terminal(term)
            })
            .collect();
        let r = collect(&evs);
        drop(evs);
        if let Some(e) = failure.into_inner() {
            return Err(e);
        }
        r.map_err(|e| interrupted(&caught).unwrap_or_else(|| ode(py, e)))?
    };
    if c.too_many {
        return Err(value_error(format!(
            "more than {MAX_SAMPLES} samples: pass `dt` or `t_eval` (every accepted step was requested)"
        )));
    }

    // The result, as SciPy's OdeResult holds it.
    let mut ys = c.y;
    let h0 = p.energy(&y0c).total;
    let scale = p.energy_scale(h0);
    let energy: Vec<f64> = ys.iter().map(|y| p.energy(y).total).collect();
    let drift = energy
        .iter()
        .map(|h| ((h - h0) / scale).abs())
        .fold(0.0, f64::max);
    if velocities {
        for y in ys.iter_mut() {
            *y = p.velocity_state(y);
        }
        if c.t.first() == Some(&t0) {
            // The start as given (3, not 2.9999999999999996 through p).
            ys[0] = given;
        }
    }
    let d = PyDict::new(py);
    d.set_item("t", PyArray1::from_vec(py, c.t))?;
    d.set_item("y", columns(py, &ys)?)?;
    let (te, ye) = (PyList::empty(py), PyList::empty(py));
    for k in 0..user_events.len() {
        let hits: Vec<_> = c.events.iter().filter(|e| e.0 == k).collect();
        te.append(PyArray1::from_vec(py, hits.iter().map(|e| e.1).collect()))?;
        let rows: Vec<[f64; 4]> = hits
            .iter()
            .map(|e| {
                if velocities {
                    p.velocity_state(&e.2)
                } else {
                    e.2
                }
            })
            .collect();
        // SciPy's y_events[k] is (hits, n_state).
        let flat: Vec<f64> = rows.iter().flatten().copied().collect();
        ye.append(PyArray1::from_vec(py, flat).reshape([rows.len(), 4])?)?;
    }
    d.set_item(
        "t_events",
        if user_events.is_empty() {
            py.None().into_bound(py)
        } else {
            te.into_any()
        },
    )?;
    d.set_item(
        "y_events",
        if user_events.is_empty() {
            py.None().into_bound(py)
        } else {
            ye.into_any()
        },
    )?;
    let st = c.report.stats;
    d.set_item("nfev", st.n_eval)?;
    d.set_item("njev", 0)?;
    d.set_item("nlu", 0)?;
    let terminal = c.report.stopped_by.is_some();
    d.set_item("status", if terminal { 1 } else { 0 })?;
    d.set_item(
        "message",
        if terminal {
            "A termination event occurred."
        } else {
            "The solver successfully reached the end of the integration interval."
        },
    )?;
    d.set_item("success", true)?;
    d.set_item("energy", PyArray1::from_vec(py, energy))?;
    d.set_item("energy_drift", drift)?;
    d.set_item("n_accepted", st.n_accept)?;
    d.set_item("n_rejected", st.n_reject)?;
    d.set_item("method", m.name())?;
    d.set_item("velocities", velocities)?;
    Ok(d)
}

/// The exception a [`Watched`] run caught, if any.
fn interrupted(caught: &Mutex<Option<PyErr>>) -> Option<PyErr> {
    caught.lock().ok().and_then(|mut c| c.take())
}
