//! `dpend.indicators` (MEGNO, FLI, SALI, GALI_2..4 of one orbit) and
//! `dpend.zero_one_test` (the 0–1 test for chaos on a time series).

use super::common::{analysis_as, check_size, integrator, out_state, put_stats, start};
use crate::convert::{count, vector};
use crate::error::value_error;
use crate::model::PyPendulum;
use crate::run::interruptible;
use dpend::analysis::lyapunov::{indicators as run_indicators, IndicatorOptions};
use dpend::analysis::zero_one::{zero_one_test as run_zero_one, ZeroOneOptions};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The chaos indicators of the orbit from `y0` (`dpend indicators`).
///
/// One integration of the orbit with four deviation vectors (random,
/// orthonormal, from `seed`) through the variational equations gives:
///
/// - MEGNO Y(t) and its running mean ⟨Y⟩ (Cincotta & Simó 2000): ⟨Y⟩ → 2
///   on a torus (quasi-periodic), → 0 near a stable periodic orbit, grows
///   like λ1 t / 2 on a chaotic orbit;
/// - the fast Lyapunov indicator FLI = ln of the largest deviation's growth
///   (Froeschlé, Lega & Gonczi 1997): linear in t at rate λ1 when chaotic,
///   logarithmic when regular;
/// - SALI (Skokos 2001): the smaller of |v1 − v2|, |v1 + v2| of two unit
///   deviations; falls like e^{−(λ1 − λ2) t} when chaotic, stays away from
///   0 on a torus;
/// - GALI_2..4 (Skokos, Bountis & Antonopoulos 2007): the volume of 2, 3, 4
///   unit deviations; on a 2-torus GALI_2 stays finite and GALI_3, GALI_4
///   fall like t^-2, t^-4; chaotic: all fall exponentially.
///
/// SALI and GALI are followed down to `floor`; the times at which they
/// first fall below it are reported.
///
/// Arguments:
///     pendulum: a `dpend.Pendulum` (conservative: no forces).
///     y0: the start, (θ1, θ2, ω1, ω2), or canonical with `velocities=False`.
///     t_end: integration time, s, > 0 (default 200).
///     tau: sample and renormalisation interval, s, in (0, t_end] (0.5).
///     floor: lowest SALI/GALI value followed, in (0, 1) (1e-14).
///     seed: seed of the initial deviation vectors (1).
///     method: "dop853" (default) or "dopri5"; rtol, atol (1e-10 each),
///         h_max, max_steps.
///     velocities: the form of `y0` and of `y` in the result.
///
/// Returns a `dpend.IndicatorResult` with the arrays (n,) sampled every
/// `tau` from t = 0: `t`, `megno`, `mean_megno`, `ln_norm` (ln of the
/// first deviation's growth), `fli`, `sali`, `gali` (3, n) rows GALI_2,
/// GALI_3, GALI_4, `y` (4, n) the orbit; the last values `megno_final`
/// (⟨Y⟩ at t_end), `fli_final`, `sali_final`, `gali_final` (3,);
/// `sali_floor_time`, `gali_floor_time` (3,) (NaN where never below the
/// floor), `final_state` (4,); the options and `nfev`, `n_accepted`,
/// `n_rejected`.
///
/// Raises ValueError for bad arguments (naming the argument and its range),
/// dpend.IntegrationError when the integration fails, KeyboardInterrupt on
/// Ctrl-C.
///
/// Example:
///     >>> p = dpend.Pendulum.point_masses()
///     >>> r = dpend.indicators(p, [2.0, 2.5, 0.0, 0.0], 100.0)
///     >>> r.megno_final, r.sali_final          # large, tiny: chaotic
///     >>> q = dpend.indicators(p, [0.5, -0.5, 0.0, 0.0], 100.0)
///     >>> q.megno_final                        # ≈ 2: quasi-periodic
#[pyfunction]
#[pyo3(signature = (pendulum, y0, t_end=None, *, tau=None, floor=None, seed=None,
    method="dop853", rtol=None, atol=None, h_max=None, max_steps=100_000_000, velocities=true))]
#[allow(clippy::too_many_arguments)]
pub fn indicators<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    y0: &Bound<'py, PyAny>,
    t_end: Option<f64>,
    tau: Option<f64>,
    floor: Option<f64>,
    seed: Option<i64>,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    max_steps: i64,
    velocities: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = *pendulum;
    let y = start(py, &p, y0, velocities)?;
    let solver = integrator(method, rtol, atol, h_max, max_steps, 1e-10)?;
    let def = IndicatorOptions::default();
    let seed = match seed {
        Some(s) => count("seed", s.into(), 0)?,
        None => def.seed,
    };
    let opts = IndicatorOptions {
        duration: t_end.unwrap_or(def.duration),
        tau: tau.unwrap_or(def.tau),
        floor: floor.unwrap_or(def.floor),
        seed,
        integrator: solver,
    };
    if opts.duration.is_finite() && opts.tau.is_finite() && opts.tau > 0.0 {
        check_size(opts.duration / opts.tau + 1.0, 128.0, "`t_end` / `tau`")?;
    }
    let r = interruptible(
        py,
        move || run_indicators(&p.inner, 0.0, y, &opts),
        |py, e| analysis_as(py, e, &[("duration", "t_end")]),
    )?;
    let h = &r.history;
    let col = |f: &dyn Fn(&dpend::analysis::lyapunov::IndicatorSample) -> f64| -> Vec<f64> {
        h.iter().map(f).collect()
    };
    let d = PyDict::new(py);
    d.set_item("t", PyArray1::from_vec(py, col(&|s| s.t)))?;
    d.set_item("megno", PyArray1::from_vec(py, col(&|s| s.megno)))?;
    d.set_item("mean_megno", PyArray1::from_vec(py, col(&|s| s.mean_megno)))?;
    d.set_item("ln_norm", PyArray1::from_vec(py, col(&|s| s.ln_norm)))?;
    d.set_item("fli", PyArray1::from_vec(py, col(&|s| s.fli)))?;
    d.set_item("sali", PyArray1::from_vec(py, col(&|s| s.sali)))?;
    let gali: Vec<[f64; 3]> = h.iter().map(|s| s.gali).collect();
    d.set_item("gali", crate::convert::columns(py, &gali)?)?;
    let ys: Vec<[f64; 4]> = h.iter().map(|s| out_state(&p, &s.y, velocities)).collect();
    d.set_item("y", crate::convert::columns(py, &ys)?)?;
    d.set_item("megno_final", r.last.mean_megno)?;
    d.set_item("fli_final", r.last.fli)?;
    d.set_item("sali_final", r.last.sali)?;
    d.set_item("gali_final", PyArray1::from_slice(py, &r.last.gali))?;
    d.set_item("sali_floor_time", r.sali_floor_time.unwrap_or(f64::NAN))?;
    d.set_item(
        "gali_floor_time",
        PyArray1::from_vec(
            py,
            r.gali_floor_time
                .iter()
                .map(|t| t.unwrap_or(f64::NAN))
                .collect(),
        ),
    )?;
    d.set_item(
        "final_state",
        PyArray1::from_slice(py, &out_state(&p, &r.final_state, velocities)),
    )?;
    d.set_item("t_end", opts.duration)?;
    d.set_item("tau", opts.tau)?;
    d.set_item("floor", opts.floor)?;
    d.set_item("seed", opts.seed)?;
    d.set_item("method", opts.integrator.method.name())?;
    d.set_item("rtol", opts.integrator.rtol)?;
    d.set_item("atol", opts.integrator.atol)?;
    d.set_item("velocities", velocities)?;
    put_stats(&d, r.stats)?;
    Ok(d)
}

/// The 0–1 test for chaos (Gottwald & Melbourne 2004, 2009) on a series.
///
/// For `frequencies` random frequencies c in (π/5, 4π/5) the series φ_j
/// drives the translation p_c(n) = Σ φ_j cos(jc), q_c(n) = Σ φ_j sin(jc);
/// K_c is the correlation of n with the mean square displacement (its
/// oscillating part removed) for n up to `cut`·N; K is the median of the
/// K_c: near 0 for a regular series, near 1 for a chaotic one. The
/// displacements are computed by FFT (O(N log N) per frequency).
///
/// Arguments:
///     series: the observable sampled at equal intervals (1-D, at least 100
///         finite values, at most 2^26), e.g. sin θ2 of an orbit every 0.5 s.
///     frequencies: number of random frequencies, 1..=10000 (100).
///     cut: n_cut / N, in (0, 0.5] (0.1).
///     seed: seed of the frequencies (1).
///
/// Returns a `dpend.ZeroOneResult`: `k` (the median), `c` (frequencies,)
/// and `k_c` (frequencies,), `n_cut`, `n_samples` and the options.
///
/// Raises ValueError for bad arguments (naming the argument).
///
/// Example:
///     >>> r = dpend.indicators(dpend.Pendulum.point_masses(), [2.0, 2.5, 0, 0], 500.0)
///     >>> dpend.zero_one_test(np.sin(r.y[1])).k      # ≈ 1: chaotic
#[pyfunction]
#[pyo3(signature = (series, *, frequencies=None, cut=None, seed=None))]
pub fn zero_one_test<'py>(
    py: Python<'py>,
    series: &Bound<'py, PyAny>,
    frequencies: Option<i64>,
    cut: Option<f64>,
    seed: Option<i64>,
) -> PyResult<Bound<'py, PyDict>> {
    let phi = vector(py, series, "series")?;
    let def = ZeroOneOptions::default();
    let frequencies = match frequencies {
        Some(f) => usize::try_from(count("frequencies", f.into(), 1)?).map_err(|_| {
            value_error(format!("invalid `frequencies` = {f}: must be in 1..=10000"))
        })?,
        None => def.frequencies,
    };
    let seed = match seed {
        Some(s) => count("seed", s.into(), 0)?,
        None => def.seed,
    };
    let opts = ZeroOneOptions {
        frequencies,
        cut: cut.unwrap_or(def.cut),
        seed,
    };
    let n = phi.len();
    let r = interruptible(
        py,
        move || run_zero_one(&phi, &opts),
        |py, e| match e {
            dpend::analysis::AnalysisError::InvalidOption {
                field: "samples",
                value,
                allowed,
            } => value_error(format!("invalid `series` ({value}): {allowed}")),
            other => analysis_as(py, other, &[]),
        },
    )?;
    let d = PyDict::new(py);
    d.set_item("k", r.k)?;
    let (c, kc): (Vec<f64>, Vec<f64>) = r.k_c.iter().copied().unzip();
    d.set_item("c", PyArray1::from_vec(py, c))?;
    d.set_item("k_c", PyArray1::from_vec(py, kc))?;
    d.set_item("n_cut", r.n_cut)?;
    d.set_item("n_samples", n)?;
    d.set_item("frequencies", opts.frequencies)?;
    d.set_item("cut", opts.cut)?;
    d.set_item("seed", opts.seed)?;
    Ok(d)
}
