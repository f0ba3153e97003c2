//! `dpend.classify` and `dpend.power_spectrum`.

use super::common::{analysis_as, count, integrator, section, start};
use crate::convert::{finite, vector};
use crate::model::PyPendulum;
use crate::run::interruptible;
use dpend::analysis::classify::{classify as classify_orbit, ClassifyOptions};
use dpend::analysis::spectrum::power_spectrum as spectrum_of;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Periodic, quasi-periodic or chaotic? The verdict on the orbit from `y0`
/// and the evidence behind it (`dpend classify`).
///
/// Three witnesses from one orbit of `t_end` seconds: the largest Lyapunov
/// exponent (Benettin, averaged over `t_end` after a 10 s transient); the
/// Poincaré section (box counting on 4×4 and 16×16 grids over the orbit's
/// range of the projected coordinates, and the correlation dimension:
/// near 0 for points, 1 for a curve, 2 for an area); the power spectrum of
/// sin θ2 sampled every `dt` (the fraction of the power in its ten
/// strongest lines). Chaotic when the exponent exceeds
/// `lyapunov_threshold` and four times its uncertainty; else periodic when
/// the section points occupy at most three of the fine boxes; else
/// quasi-periodic.
///
/// Arguments:
///     pendulum: a `dpend.Pendulum`.
///     y0: the start, (θ1, θ2, ω1, ω2) or canonical with `velocities=False`.
///     t_end: the orbit's length, s, >= 20 (default 500).
///     dt: sampling of the spectrum's signal, s, > 0 and <= t_end / 64
///         (default 0.02).
///     lyapunov_threshold: exponents below it count as zero, 1/s (0.02).
///     section, value, direction, modulo, projection, wrap: the Poincaré
///         section, as in `dpend.poincare` (default θ2 = 0 rising, on (θ1, ω1)).
///     method, rtol, atol, h_max, max_steps: the integrator (DOP853 at
///         1e-10 by default).
///
/// Returns a `dpend.Classification`: `motion` ("periodic",
/// "quasi-periodic" or "chaotic"), `reasons` (one line per witness: what
/// it shows and whether it agrees), and the evidence: `lyapunov` (1/s),
/// `lyapunov_uncertainty`, `lyapunov_half` (the running estimate at half
/// the averaging time), `crossings` (int), `occupied_boxes` ((4×4, 16×16)
/// counts), `section_dimension` (None with fewer than 20 crossings),
/// `spectral_concentration` (0–1), `peak_freqs` (k,) Hz and `peak_powers`
/// (k,) of the strongest lines; and the options used.
///
/// Example:
///     >>> c = dpend.classify(dpend.Pendulum.point_masses(), [2.0, 2.5, 0.0, 0.0], 200.0)
///     >>> c.motion
///     'chaotic'
#[pyfunction]
#[pyo3(signature = (pendulum, y0, t_end=500.0, *, dt=0.02, lyapunov_threshold=0.02,
    section="theta2", value=None, direction="rising", modulo=true, projection=None, wrap=true,
    method="dop853", rtol=None, atol=None, h_max=None, max_steps=100_000_000, velocities=true))]
#[allow(clippy::too_many_arguments)]
pub fn classify<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    y0: &Bound<'py, PyAny>,
    t_end: f64,
    dt: f64,
    lyapunov_threshold: f64,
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
    let y = start(py, &p, y0, velocities)?;
    let opts = ClassifyOptions {
        duration: t_end,
        dt,
        section: self::section(section, value, direction, modulo, projection, wrap)?,
        integrator: integrator(method, rtol, atol, h_max, max_steps, 1e-10)?,
        lyapunov_threshold,
    };
    // The crate names the orbit's length `duration`; here it is `t_end`.
    let c = interruptible(
        py,
        move || classify_orbit(&p.inner, y, &opts),
        |py, e| analysis_as(py, e, &[("duration", "t_end")]),
    )?;
    let e = &c.evidence;
    let d = PyDict::new(py);
    d.set_item("motion", c.motion.name())?;
    d.set_item("reasons", c.reasons.clone())?;
    d.set_item("lyapunov", e.lyapunov)?;
    d.set_item("lyapunov_uncertainty", e.lyapunov_uncertainty)?;
    d.set_item("lyapunov_half", e.lyapunov_half)?;
    d.set_item("crossings", e.crossings)?;
    d.set_item("occupied_boxes", (e.occupied_boxes[0], e.occupied_boxes[1]))?;
    d.set_item("section_dimension", e.section_dimension)?;
    d.set_item("spectral_concentration", e.spectral_concentration)?;
    d.set_item(
        "peak_freqs",
        PyArray1::from_vec(py, e.peaks.iter().map(|p| p.freq).collect()),
    )?;
    d.set_item(
        "peak_powers",
        PyArray1::from_vec(py, e.peaks.iter().map(|p| p.power).collect()),
    )?;
    d.set_item("t_end", opts.duration)?;
    d.set_item("dt", opts.dt)?;
    d.set_item("lyapunov_threshold", opts.lyapunov_threshold)?;
    d.set_item("method", opts.integrator.method.name())?;
    d.set_item("rtol", opts.integrator.rtol)?;
    d.set_item("atol", opts.integrator.atol)?;
    Ok(d)
}

/// The one-sided power spectrum of a signal `x` sampled every `dt`
/// seconds, with the mean removed and a Hann window (what
/// `dpend.classify` computes of sin θ2).
///
/// Arguments:
///     x: the samples, 1-D, at least 16, finite.
///     dt: the sampling interval, s, > 0.
///     peaks: how many of the strongest local maxima to report (default 5).
///     lines: the concentration counts the power in this many strongest
///         peaks, each five bins wide (default 10, the classification's).
///
/// Returns a `dpend.PowerSpectrum`: `freq` (n//2 + 1,) Hz from 0 to the
/// Nyquist frequency, `power` (same shape; the sum is the windowed signal's
/// variance), `df` (Hz), `total`, `peak_freqs` and `peak_powers` (strongest
/// first; frequencies refined by a quadratic fit, powers summed over five
/// bins), and `concentration` (0–1: near 1 for discrete lines, small for a
/// broad band).
///
/// Example:
///     >>> t = np.arange(4096) * 0.01
///     >>> s = dpend.power_spectrum(np.sin(2 * np.pi * 3.0 * t), 0.01)
///     >>> s.peak_freqs[0]                     # ≈ 3.0 Hz
#[pyfunction]
#[pyo3(signature = (x, dt, *, peaks=5, lines=10))]
pub fn power_spectrum<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    dt: f64,
    peaks: i64,
    lines: i64,
) -> PyResult<Bound<'py, PyDict>> {
    let x = vector(py, x, "x")?;
    finite("dt", dt)?;
    let peaks = count("peaks", peaks)?;
    let lines = count("lines", lines)?;
    let (s, pk, conc) = interruptible(
        py,
        move || {
            spectrum_of(&x, dt).map(|s| {
                let pk = s.peaks(peaks);
                let c = s.concentration(lines);
                (s, pk, c)
            })
        },
        |py, e| analysis_as(py, e, &[("samples", "x")]),
    )?;
    let d = PyDict::new(py);
    d.set_item("total", s.total())?;
    d.set_item("df", s.df)?;
    d.set_item("freq", PyArray1::from_vec(py, s.freq))?;
    d.set_item("power", PyArray1::from_vec(py, s.power))?;
    d.set_item(
        "peak_freqs",
        PyArray1::from_vec(py, pk.iter().map(|p| p.freq).collect()),
    )?;
    d.set_item(
        "peak_powers",
        PyArray1::from_vec(py, pk.iter().map(|p| p.power).collect()),
    )?;
    d.set_item("concentration", conc)?;
    Ok(d)
}
