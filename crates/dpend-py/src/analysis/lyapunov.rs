//! `dpend.lyapunov`: Benettin's largest exponent, the paper's separation
//! fit, the whole spectrum.

use super::common::{analysis_as, check_size, integrator, out_state, put_stats, start};
use crate::convert::{columns, vector};
use crate::error::value_error;
use crate::model::PyPendulum;
use crate::run::interruptible;
use dpend::analysis::lyapunov::{
    largest_exponent, separation, spectrum, BenettinOptions, FitRange, SeparationOptions,
    SpectrumOptions,
};
use dpend::ode::Num;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn not_for(names: &[(&str, bool)], estimator: &str) -> PyResult<()> {
    for (name, given) in names {
        if *given {
            return Err(value_error(format!(
                "`{name}` does not apply to estimator=\"{estimator}\""
            )));
        }
    }
    Ok(())
}

/// The crate's errors, its averaging time `duration` named as here.
fn averaged(py: Python<'_>, e: dpend::analysis::AnalysisError) -> PyErr {
    analysis_as(py, e, &[("duration", "t_end − transient")])
}

/// The averaging time `t_end − transient`, or `default`.
fn averaging(t_end: Option<f64>, transient: f64, default: f64) -> PyResult<f64> {
    match t_end {
        Some(t) if t.is_finite() && t - transient > 0.0 => Ok(t - transient),
        Some(t) => Err(value_error(format!(
            "invalid `t_end` = {}: must be finite and exceed the transient, {} s",
            Num(t),
            Num(transient)
        ))),
        None => Ok(default),
    }
}

fn intervals_held(duration: f64, tau: f64, bytes: f64) -> PyResult<()> {
    if tau.is_finite() && tau > 0.0 && duration.is_finite() {
        check_size(duration / tau, bytes, "`t_end` / `tau`")?;
    }
    Ok(())
}

/// Lyapunov exponents of the orbit from `y0` (`dpend lyapunov`).
///
/// Three estimators (`estimator`):
///
/// - "benettin" (default): the largest exponent λ1 by Benettin's
///   two-trajectory renormalisation: a neighbour at distance `d0` is
///   pulled back to `d0` every `tau` seconds and the logarithms of the
///   growth factors are averaged over `t_end − transient` seconds after a
///   discarded `transient`.
/// - "separation": the seed paper's §5.4 (its Figure 4): `ln d(t)` of two
///   trajectories `d0` apart, never renormalised, sampled every `dt`, and
///   the least-squares slope over the growth region (detected: from
///   `skip` seconds to where ln d comes within `margin` of its saturated
///   level; or `fit=(from, to)`, s). A finite-time estimate from one episode.
/// - "spectrum": all four exponents λ1 ≥ … ≥ λ4 from the variational
///   equations, QR re-orthonormalised every `tau` (in the order of the QR's
///   vectors, which is by size once they have converged). For the conservative
///   pendulum they come in pairs ±λ and sum to zero (to the tolerance).
///
/// Distances and directions are Euclidean in the canonical state
/// (θ1, θ2, p1, p2), as the CLI measures them.
///
/// Arguments:
///     pendulum: a `dpend.Pendulum`.
///     y0: the start, (θ1, θ2, ω1, ω2) or canonical with `velocities=False`.
///     t_end: end time, s: the transient plus the averaging time
///         (benettin, spectrum; default 1010 = 10 + 1000), or the length of
///         the separation series (default 30).
///     estimator: "benettin", "separation" or "spectrum".
///     method: "dop853" (default) or "dopri5"; rtol, atol (default 1e-10
///         each, also for the deviation vectors); h_max, max_steps.
///     transient: time discarded first, s, >= 0 (benettin, spectrum; 10).
///     tau: renormalisation interval, s, > 0 (benettin, spectrum; 1).
///     segments: blocks for the uncertainty (the standard error over
///         blocks), >= 2 (benettin, spectrum; 10).
///     d0: initial separation, in (0, 1) (benettin, separation; 1e-8).
///     direction: initial separation direction, 4 numbers, not all zero
///         (benettin, separation; default all equal).
///     dt: spacing of the separation series, s (separation; 0.01).
///     fit: (from, to), the fit range in s (separation; default detected);
///     skip, margin: the detection's start (s, default 0.5) and distance
///         below saturation (in ln d, default ln 100) (separation).
///     parallel: split the deviation vectors between two threads
///         (spectrum; default True; agrees to the tolerance).
///     velocities: `y0` and `final_state` in (θ, ω) (default) or canonical.
///
/// Returns a `dpend.LyapunovResult` whose fields depend on the estimator:
///
/// - benettin: `exponent` (1/s), `uncertainty`, `t` (n,) and `history`
///   (n,) the running estimate after each renormalisation (the last is
///   `exponent`), `segment_exponents` (segments,), `averaging_time`;
/// - separation: `slope` (1/s), `stderr` (of the fitted slope: the scatter
///   about the line, not the exponent's uncertainty), `intercept`,
///   `fit_from`, `fit_to`, `fit_points`, `t` (n,) and `ln_d` (n,);
/// - spectrum: `exponents` (4,), `uncertainty` (4,), `sum`,
///   `sum_uncertainty`, `t` (n,) and `history` (4, n), `segment_exponents`
///   (4, segments), `averaging_time`, `final_state` (4,);
///
/// and for all `estimator`, the options used, `method`, `rtol`, `atol`,
/// `nfev`, `n_accepted`, `n_rejected`.
///
/// Raises ValueError for bad arguments (naming the argument, also an
/// option that does not apply to the estimator), dpend.IntegrationError
/// when the run fails, KeyboardInterrupt on Ctrl-C (within a step).
///
/// Example:
///     >>> p = dpend.Pendulum.point_masses()
///     >>> r = dpend.lyapunov(p, [2.0, 2.5, 0.0, 0.0], 210.0)
///     >>> r.exponent, r.uncertainty
///     >>> s = dpend.lyapunov(p, [2.0, 2.5, 0.0, 0.0], 210.0, estimator="spectrum")
///     >>> s.exponents                          # ≈ (λ, μ, −μ, −λ)
#[pyfunction]
#[pyo3(signature = (pendulum, y0, t_end=None, *, estimator="benettin", method="dop853",
    rtol=None, atol=None, h_max=None, max_steps=100_000_000, transient=None, tau=None,
    segments=None, d0=None, direction=None, dt=None, fit=None, skip=None, margin=None,
    parallel=None, velocities=true))]
#[allow(clippy::too_many_arguments)]
pub fn lyapunov<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    y0: &Bound<'py, PyAny>,
    t_end: Option<f64>,
    estimator: &str,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    max_steps: i64,
    transient: Option<f64>,
    tau: Option<f64>,
    segments: Option<i64>,
    d0: Option<f64>,
    direction: Option<&Bound<'py, PyAny>>,
    dt: Option<f64>,
    fit: Option<(f64, f64)>,
    skip: Option<f64>,
    margin: Option<f64>,
    parallel: Option<bool>,
    velocities: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = *pendulum;
    if !matches!(estimator, "benettin" | "separation" | "spectrum") {
        return Err(value_error(format!(
            "unknown `estimator` {estimator:?} (one of: benettin, separation, spectrum)"
        )));
    }
    let y = start(py, &p, y0, velocities)?;
    let solver = integrator(method, rtol, atol, h_max, max_steps, 1e-10)?;
    if let Some(d) = d0 {
        if !(d > 0.0 && d < 1.0) {
            return Err(value_error(format!(
                "invalid `d0` = {}: must be in (0, 1): a separation much smaller than the motion",
                Num(d)
            )));
        }
    }
    let segments = match segments {
        Some(k) if k < 2 => {
            return Err(value_error(format!(
                "invalid `segments` = {k}: must be >= 2 (the uncertainty needs two blocks)"
            )))
        }
        Some(k) => Some(k as usize),
        None => None,
    };
    let dir = match direction {
        Some(o) => Some(vector(py, o, "direction")?),
        None => None,
    };
    let d = PyDict::new(py);
    d.set_item("estimator", estimator)?;
    d.set_item("method", solver.method.name())?;
    d.set_item("rtol", solver.rtol)?;
    d.set_item("atol", solver.atol)?;
    d.set_item("velocities", velocities)?;
    match estimator {
        "benettin" => {
            not_for(
                &[
                    ("dt", dt.is_some()),
                    ("fit", fit.is_some()),
                    ("skip", skip.is_some()),
                    ("margin", margin.is_some()),
                    ("parallel", parallel.is_some()),
                ],
                estimator,
            )?;
            let def = BenettinOptions::default();
            let transient = transient.unwrap_or(def.transient);
            let opts = BenettinOptions {
                d0: d0.unwrap_or(def.d0),
                tau: tau.unwrap_or(def.tau),
                transient,
                duration: averaging(t_end, transient, def.duration)?,
                segments: segments.unwrap_or(def.segments),
                direction: dir,
                integrator: solver,
            };
            intervals_held(opts.duration, opts.tau, 48.0)?;
            let o = opts.clone();
            let r = interruptible(py, move || largest_exponent(&p.inner, 0.0, y, &o), averaged)?;
            d.set_item("exponent", r.exponent)?;
            d.set_item("uncertainty", r.uncertainty)?;
            let (t, h): (Vec<f64>, Vec<f64>) = r.history.iter().copied().unzip();
            d.set_item("t", PyArray1::from_vec(py, t))?;
            d.set_item("history", PyArray1::from_vec(py, h))?;
            d.set_item(
                "segment_exponents",
                PyArray1::from_vec(py, r.segment_exponents),
            )?;
            d.set_item("averaging_time", r.averaging_time)?;
            d.set_item("transient", opts.transient)?;
            d.set_item("tau", opts.tau)?;
            d.set_item("segments", opts.segments)?;
            d.set_item("d0", opts.d0)?;
            d.set_item("t_end", opts.transient + opts.duration)?;
            put_stats(&d, r.stats)?;
        }
        "separation" => {
            not_for(
                &[
                    ("tau", tau.is_some()),
                    ("transient", transient.is_some()),
                    ("segments", segments.is_some()),
                    ("parallel", parallel.is_some()),
                ],
                estimator,
            )?;
            let def = SeparationOptions::default();
            let range = match (fit, skip, margin) {
                (Some((from, to)), None, None) => FitRange::Between { from, to },
                (Some(_), _, _) => return Err(value_error(
                    "`skip` and `margin` apply to the detected fit range, not to `fit=(from, to)`",
                )),
                (None, s, m) => match def.fit {
                    FitRange::Auto {
                        skip: s0,
                        margin: m0,
                    } => FitRange::Auto {
                        skip: s.unwrap_or(s0),
                        margin: m.unwrap_or(m0),
                    },
                    other => other,
                },
            };
            let duration = match t_end {
                Some(t) if !(t.is_finite() && t > 0.0) => {
                    return Err(value_error(format!(
                        "invalid `t_end` = {}: must be finite and > 0",
                        Num(t)
                    )))
                }
                Some(t) => t,
                None => def.duration,
            };
            let opts = SeparationOptions {
                d0: d0.unwrap_or(def.d0),
                duration,
                dt: dt.unwrap_or(def.dt),
                fit: range,
                direction: dir,
                integrator: solver,
            };
            if opts.dt.is_finite() && opts.dt > 0.0 {
                // Two orbits' samples, the series and its arrays.
                check_size(opts.duration / opts.dt + 1.0, 112.0, "`t_end` / `dt`")?;
            }
            let o = opts.clone();
            let r = interruptible(
                py,
                move || separation(&p.inner, 0.0, y, &o),
                |py, e| analysis_as(py, e, &[("duration", "t_end")]),
            )?;
            let f = r.fit;
            d.set_item("slope", f.slope)?;
            d.set_item("stderr", f.stderr)?;
            d.set_item("intercept", f.intercept)?;
            d.set_item("fit_from", f.from)?;
            d.set_item("fit_to", f.to)?;
            d.set_item("fit_points", f.n_points)?;
            d.set_item("t", PyArray1::from_vec(py, r.t))?;
            d.set_item("ln_d", PyArray1::from_vec(py, r.ln_d))?;
            d.set_item("d0", opts.d0)?;
            d.set_item("dt", opts.dt)?;
            d.set_item("t_end", opts.duration)?;
            put_stats(&d, r.stats)?;
        }
        _ => {
            not_for(
                &[
                    ("d0", d0.is_some()),
                    ("direction", direction.is_some()),
                    ("dt", dt.is_some()),
                    ("fit", fit.is_some()),
                    ("skip", skip.is_some()),
                    ("margin", margin.is_some()),
                ],
                estimator,
            )?;
            let def = SpectrumOptions::default();
            let transient = transient.unwrap_or(def.transient);
            let opts = SpectrumOptions {
                tau: tau.unwrap_or(def.tau),
                transient,
                duration: averaging(t_end, transient, def.duration)?,
                segments: segments.unwrap_or(def.segments),
                integrator: solver,
                parallel: parallel.unwrap_or(def.parallel),
            };
            intervals_held(opts.duration, opts.tau, 120.0)?;
            let r = interruptible(py, move || spectrum(&p.inner, 0.0, y, &opts), averaged)?;
            d.set_item("exponents", PyArray1::from_slice(py, &r.exponents))?;
            d.set_item("uncertainty", PyArray1::from_slice(py, &r.uncertainty))?;
            d.set_item("sum", r.sum)?;
            d.set_item("sum_uncertainty", r.sum_uncertainty)?;
            let t: Vec<f64> = r.history.iter().map(|h| h.0).collect();
            let h: Vec<[f64; 4]> = r.history.iter().map(|h| h.1).collect();
            d.set_item("t", PyArray1::from_vec(py, t))?;
            d.set_item("history", columns(py, &h)?)?;
            d.set_item("segment_exponents", columns(py, &r.segment_exponents)?)?;
            d.set_item("averaging_time", r.averaging_time)?;
            d.set_item(
                "final_state",
                PyArray1::from_slice(py, &out_state(&p, &r.final_state, velocities)),
            )?;
            d.set_item("transient", opts.transient)?;
            d.set_item("tau", opts.tau)?;
            d.set_item("segments", opts.segments)?;
            d.set_item("parallel", opts.parallel)?;
            d.set_item("t_end", opts.transient + opts.duration)?;
            put_stats(&d, r.stats)?;
        }
    }
    Ok(d)
}
