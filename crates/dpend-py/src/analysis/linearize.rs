//! `dpend.linearize`, `dpend.jacobian`, `dpend.linearization_error`.

use super::common::{analysis_as, check_size, matrix};
use crate::convert::{as_array, state4};
use crate::error::{analysis, value_error};
use crate::model::PyPendulum;
use crate::run::interruptible;
use dpend::analysis::linearize::{
    controllability_matrix, equilibrium, jacobian as jacobian_at, linearization_error as linerr,
    linearize as lin, Basis, Complex, Coordinates, Input, Joint, LinErrOptions, ModeKind,
    Stability,
};
use dpend::analysis::Integrator;
use dpend::models::Equilibrium;
use numpy::{Complex64, PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

const ABOUT: &str = "down-down, down-up, up-down, up-up";

/// The equilibrium called `name`.
pub fn about(name: &str) -> PyResult<Equilibrium> {
    equilibrium(name).ok_or_else(|| {
        value_error(format!(
            "unknown equilibrium `about` = {name:?} (one of: {ABOUT})"
        ))
    })
}

fn basis(coordinates: &str, elbow_first: bool) -> PyResult<Basis> {
    let c = match coordinates {
        "absolute" => Coordinates::Absolute,
        "joint" => Coordinates::Joint,
        _ => {
            return Err(value_error(format!(
                "unknown `coordinates` {coordinates:?} (one of: absolute, joint)"
            )))
        }
    };
    Ok(Basis {
        coordinates: c,
        elbow_first,
    })
}

fn input(name: &str) -> PyResult<Input> {
    match name {
        "none" => Ok(Input::None),
        "shoulder" => Ok(Input::Shoulder),
        "elbow" => Ok(Input::Elbow),
        "both" => Ok(Input::Both),
        _ => Err(value_error(format!(
            "unknown `input` {name:?} (one of: none, shoulder, elbow, both)"
        ))),
    }
}

fn c64(z: Complex) -> Complex64 {
    Complex64::new(z.re, z.im)
}

/// The state-space model about an equilibrium (`dpend linearize`, the
/// paper's §6.2 `linmod`): `dx/dt = A x + B u`, `y = C x + D u`, with the
/// modal analysis, the stability verdict and the controllability.
///
/// At an equilibrium `A = [[0, I], [−W, 0]]`; its eigenvalues are
/// `±√(−μ)` for the two eigenvalues μ of `W` (closed form): μ > 0 is a
/// normal mode of angular frequency √μ, μ < 0 an unstable direction
/// growing at rate √(−μ).
///
/// Arguments:
///     pendulum: a `dpend.Pendulum`.
///     about: "down-down" (default, stable), "down-up", "up-down", "up-up".
///     coordinates: "absolute" (θ1, θ2, ω1, ω2) (default) or "joint"
///         (φ1 = θ1, φ2 = θ2 − θ1 and their rates, as Simscape).
///     elbow_first: list the elbow's coordinate first (q2, q1, q2', q1').
///     input: joint torques as inputs: "none" (default, B is 4×0 as
///         linmod returns it), "shoulder" (τ1), "elbow" (τ2), "both" (τ1, τ2).
///
/// Returns a `dpend.Linearization`: `A` (4, 4), `B` (4, m), `C` (4, 4) = I,
/// `D` (4, m) = 0 (float64), `W` (2, 2), `mu` (2,) (1/s², largest first),
/// `eigenvalues` (4,) complex (1/s; per mode +√(−μ) then −√(−μ)),
/// `eigenvectors` (4, 4) complex (columns, for `eigenvalues`),
/// `frequencies` (2,) rad/s (NaN for a mode that is not an oscillation),
/// `growth_rates` (2,) 1/s (NaN for a mode that does not grow), `modes`
/// (per mode a dict: `mu`, `kind` "oscillation"/"growth"/"neutral",
/// `omega`, `growth_rate`, `shape` (2,) (largest component +1),
/// `eigenvalues` (2,), `eigenvectors` (4, 2)), `stability` ("stable",
/// "unstable" or "marginal"), `unstable_directions`, `controllability`
/// (None without inputs, else a dict: `rank` of [B, AB, A²B, A³B] with
/// MATLAB's tolerance, `controllable`, `singular_values` (4,),
/// `condition`, `matrix` (4, 4m) = [B, AB, A²B, A³B]), `about`, `state` (the state's names) and `inputs`.
///
/// Example:
///     >>> lin = dpend.linearize(dpend.Pendulum.point_masses(), "up-up", input="elbow")
///     >>> lin.stability, lin.controllability["rank"]
///     ('unstable', 4)
#[pyfunction]
#[pyo3(signature = (pendulum, about="down-down", *, coordinates="absolute", elbow_first=false,
    input="none"))]
pub fn linearize<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    about: &str,
    coordinates: &str,
    elbow_first: bool,
    input: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let e = self::about(about)?;
    let b = basis(coordinates, elbow_first)?;
    let i = self::input(input)?;
    let l = lin(&pendulum.inner, e, b, i).map_err(|e| analysis(py, e))?;
    let m = l.b[0].len();
    let d = PyDict::new(py);
    d.set_item("about", l.equilibrium.name())?;
    d.set_item("state", l.basis.names().to_vec())?;
    d.set_item("inputs", l.input.names())?;
    d.set_item("A", matrix(py, &l.a, 4)?)?;
    d.set_item("B", matrix(py, &l.b, m)?)?;
    d.set_item("C", matrix(py, &l.c, 4)?)?;
    d.set_item("D", matrix(py, &l.d, m)?)?;
    d.set_item("W", matrix(py, &l.w, 2)?)?;
    d.set_item(
        "mu",
        PyArray1::from_vec(py, l.modes.iter().map(|m| m.mu).collect()),
    )?;
    let eig: Vec<Complex64> = l.eigenvalues().iter().map(|z| c64(*z)).collect();
    d.set_item("eigenvalues", PyArray1::from_vec(py, eig))?;
    // Columns: mode 1's two eigenvectors, then mode 2's.
    let cols: Vec<[Complex; 4]> = l.modes.iter().flat_map(|m| m.eigenvectors).collect();
    let flat: Vec<Complex64> = (0..4)
        .flat_map(|r| cols.iter().map(move |c| c64(c[r])))
        .collect();
    d.set_item(
        "eigenvectors",
        PyArray1::from_vec(py, flat).reshape([4, 4])?,
    )?;
    d.set_item("frequencies", PyArray1::from_slice(py, &l.frequencies()))?;
    d.set_item("growth_rates", PyArray1::from_slice(py, &l.growth_rates()))?;
    let modes = PyList::empty(py);
    for md in &l.modes {
        let x = PyDict::new(py);
        x.set_item("mu", md.mu)?;
        let (kind, omega, rate) = match md.kind {
            ModeKind::Oscillation { omega } => ("oscillation", Some(omega), None),
            ModeKind::Growth { rate } => ("growth", None, Some(rate)),
            ModeKind::Neutral => ("neutral", None, None),
        };
        x.set_item("kind", kind)?;
        x.set_item("omega", omega)?;
        x.set_item("growth_rate", rate)?;
        x.set_item("shape", PyArray1::from_slice(py, &md.shape))?;
        x.set_item(
            "eigenvalues",
            PyArray1::from_vec(py, md.eigenvalues.iter().map(|z| c64(*z)).collect()),
        )?;
        let v: Vec<Complex64> = (0..4)
            .flat_map(|r| md.eigenvectors.iter().map(move |c| c64(c[r])))
            .collect();
        x.set_item("eigenvectors", PyArray1::from_vec(py, v).reshape([4, 2])?)?;
        modes.append(x)?;
    }
    d.set_item("modes", modes)?;
    d.set_item("stability", l.stability.name())?;
    d.set_item(
        "unstable_directions",
        match l.stability {
            Stability::Unstable { directions } => directions,
            _ => 0,
        },
    )?;
    match l.controllability {
        None => d.set_item("controllability", py.None())?,
        Some(c) => {
            let x = PyDict::new(py);
            x.set_item("rank", c.rank)?;
            x.set_item("controllable", c.rank == 4)?;
            x.set_item(
                "singular_values",
                PyArray1::from_slice(py, &c.singular_values),
            )?;
            x.set_item("condition", c.condition)?;
            x.set_item(
                "matrix",
                matrix(py, &controllability_matrix(&l.a, &l.b), 4 * m)?,
            )?;
            d.set_item("controllability", x)?;
        }
    }
    Ok(d)
}

/// The analytic Jacobian ∂f/∂x (4, 4) of the pendulum's vector field at
/// state `x`, both in the basis of `coordinates` and `elbow_first` (as in
/// `dpend.linearize`; default (θ1, θ2, ω1, ω2): note, velocities, not
/// canonical momenta). At an equilibrium this is `linearize(...).A`.
///
/// Example:
///     >>> dpend.jacobian(p, [0.3, -0.2, 1.0, 0.5])
#[pyfunction]
#[pyo3(signature = (pendulum, x, *, coordinates="absolute", elbow_first=false))]
pub fn jacobian<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    x: &Bound<'py, PyAny>,
    coordinates: &str,
    elbow_first: bool,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let b = basis(coordinates, elbow_first)?;
    let names = b.names();
    let x = state4(py, x, "x", &format!("({})", names.join(", ")))?;
    if let Some(k) = x.iter().position(|v| !v.is_finite()) {
        return Err(value_error(format!(
            "invalid `x`: component {} ({}) must be finite",
            k, names[k]
        )));
    }
    matrix(py, &jacobian_at(&pendulum.inner, b, &x), 4)
}

/// The error of the linear model (`dpend linerr`, the paper's §6.3): from
/// the equilibrium `about` with one joint deflected by each of
/// `deflections` and zero velocity, the nonlinear motion (DOP853) and the
/// linear one (exactly, by the matrix exponential: equilibrium plus
/// exp(A t) δx0), sampled every `dt`.
///
/// Arguments:
///     pendulum: a `dpend.Pendulum`.
///     deflections: one or more joint deflections, rad (degrees with
///         `degrees=True`; default the paper's 2° and 5°).
///     joint: "shoulder" (default, the paper's case: both links tilt by δ)
///         or "elbow" (link 2 alone).
///     about: the equilibrium (default "down-down").
///     t_end: end time, s, > 0 (default 10); dt: spacing, s, > 0 (0.01).
///     tol: rtol = atol of DOP853 for the nonlinear model (default 1e-12).
///
/// Returns a `dpend.LinearizationError`: `deflections` (d,) rad, `t` (n,),
/// `nonlinear` and `linear` (d, 4, n) the states (θ1, θ2, ω1, ω2),
/// `angle_error` (d, 2, n) nonlinear − linear (θ1, θ2), `error` (d, n) its
/// largest absolute value, `max_error` (d,), `final_error` (d,), and the
/// options used.
///
/// Example:
///     >>> e = dpend.linearization_error(p, [2, 5], degrees=True)
///     >>> e.max_error                          # rad, for 2° and 5°
#[pyfunction]
#[pyo3(signature = (pendulum, deflections=None, *, degrees=false, joint="shoulder",
    about="down-down", t_end=10.0, dt=0.01, tol=1e-12))]
#[allow(clippy::too_many_arguments)]
pub fn linearization_error<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    deflections: Option<&Bound<'py, PyAny>>,
    degrees: bool,
    joint: &str,
    about: &str,
    t_end: f64,
    dt: f64,
    tol: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let scale = if degrees {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    };
    let defl: Vec<f64> = match deflections {
        None => vec![2f64.to_radians(), 5f64.to_radians()],
        Some(o) => {
            let a = as_array(py, o, "deflections")?;
            let ro = a.readonly();
            let v = ro.as_array();
            if v.ndim() > 1 {
                return Err(value_error(format!(
                    "`deflections` must be a number or one-dimensional; got shape {:?}",
                    v.shape()
                )));
            }
            v.iter().map(|x| x * scale).collect()
        }
    };
    if defl.is_empty() {
        return Err(value_error(
            "`deflections` is empty: give at least one deflection",
        ));
    }
    if let Some(x) = defl.iter().find(|x| !x.is_finite()) {
        return Err(value_error(format!(
            "invalid `deflections`: {} is not a finite number",
            dpend::ode::Num(*x)
        )));
    }
    let opts = LinErrOptions {
        about: self::about(about)?,
        joint: match joint {
            "shoulder" => Joint::Shoulder,
            "elbow" => Joint::Elbow,
            _ => {
                return Err(value_error(format!(
                    "unknown `joint` {joint:?} (one of: shoulder, elbow)"
                )))
            }
        },
        t_end,
        dt,
        integrator: Integrator::dop853(tol),
    };
    if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
        return Err(value_error(format!(
            "invalid `tol` = {}: must be finite, > 0 and < 1",
            dpend::ode::Num(tol)
        )));
    }
    if t_end.is_finite() && t_end > 0.0 && dt.is_finite() && dt > 0.0 {
        check_size(
            defl.len() as f64 * (t_end / dt + 1.0),
            260.0,
            "`t_end` / `dt` (times the deflections)",
        )?;
    }
    let p = pendulum.inner;
    let series = interruptible(
        py,
        move || linerr(&p, &defl, &opts),
        |py, e| analysis_as(py, e, &[("deflect", "deflections")]),
    )?;
    let nd = series.len();
    let n = series[0].t.len();
    if series.iter().any(|s| s.t.len() != n) {
        return Err(pyo3::exceptions::PyRuntimeError::new_err(
            "dpend internal error (please report it): the series differ in length",
        ));
    }
    let cube = |f: &dyn Fn(&dpend::analysis::linearize::ErrorSeries, usize, usize) -> f64,
                rows: usize|
     -> PyResult<Bound<'py, PyAny>> {
        let mut flat = Vec::with_capacity(nd * rows * n);
        for s in &series {
            for r in 0..rows {
                for k in 0..n {
                    flat.push(f(s, r, k));
                }
            }
        }
        Ok(PyArray1::from_vec(py, flat)
            .reshape([nd, rows, n])?
            .into_any())
    };
    let d = PyDict::new(py);
    d.set_item(
        "deflections",
        PyArray1::from_vec(py, series.iter().map(|s| s.deflection).collect()),
    )?;
    d.set_item("t", PyArray1::from_slice(py, &series[0].t))?;
    d.set_item("nonlinear", cube(&|s, r, k| s.nonlinear[k][r], 4)?)?;
    d.set_item("linear", cube(&|s, r, k| s.linear[k][r], 4)?)?;
    d.set_item("angle_error", cube(&|s, r, k| s.angle_error(k)[r], 2)?)?;
    let err: Vec<f64> = series
        .iter()
        .flat_map(|s| (0..n).map(move |k| s.error(k)))
        .collect();
    d.set_item("error", PyArray1::from_vec(py, err).reshape([nd, n])?)?;
    d.set_item(
        "max_error",
        PyArray1::from_vec(py, series.iter().map(|s| s.max_error()).collect()),
    )?;
    d.set_item(
        "final_error",
        PyArray1::from_vec(
            py,
            series
                .iter()
                .map(|s| if n == 0 { 0.0 } else { s.error(n - 1) })
                .collect(),
        ),
    )?;
    d.set_item("about", opts.about.name())?;
    d.set_item("joint", joint)?;
    d.set_item("t_end", t_end)?;
    d.set_item("dt", dt)?;
    d.set_item("tol", tol)?;
    Ok(d)
}
