//! `dpend.map`: a map over a grid of starts or parameters (dpend-ensemble),
//! bit for bit the array `dpend map` writes to its NPY file.
//!
//! The arguments become the CLI's [`MapRequest`] and go through its
//! [`plan`] (the checks, defaults and messages of `dpend map`, the
//! [`dpend::ensemble::MapSpec`] and the JSON side file); the rows are then
//! computed in bands, as the CLI does, on the interruptible path.

use crate::error::value_error;
use crate::model::PyPendulum;
use crate::run::interruptible;
use dpend::ensemble::Param;
use dpend::models::{ModelKind, RigParams};
use dpend::ode::interrupt;
use dpend_cli::args::{
    DirectionArg, MethodArg, ModelArg, ModelArgs, ScenarioArgs, SolverArgs, StateArgs,
};
use dpend_cli::error::MEMORY_CAP;
use dpend_cli::map::{plan, AxisRequest, MapKind, MapPlan, MapRequest, MAX_AXIS_POINTS};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::io::Write;

/// The kinds by name (`energy_error` accepted for `energy-error`).
const KINDS: &str = "flip, ftle, energy-error, final, work, megno, fli, sali, gali, poincare";

fn kind(name: &str) -> PyResult<MapKind> {
    Ok(match name {
        "flip" => MapKind::Flip,
        "ftle" => MapKind::Ftle,
        "energy-error" | "energy_error" => MapKind::EnergyError,
        "final" => MapKind::Final,
        "work" => MapKind::Work,
        "poincare" => MapKind::Poincare,
        "megno" => MapKind::Megno,
        "fli" => MapKind::Fli,
        "sali" => MapKind::Sali,
        "gali" => MapKind::Gali,
        _ => {
            return Err(value_error(format!(
                "unknown map `kind` {name:?} (one of: {KINDS})"
            )))
        }
    })
}

/// The items of a tuple or list (not a string); None for anything else.
fn items<'py>(obj: &Bound<'py, PyAny>) -> Option<Vec<Bound<'py, PyAny>>> {
    if !(obj.is_instance_of::<PyTuple>() || obj.is_instance_of::<PyList>()) {
        return None;
    }
    obj.try_iter().ok()?.collect::<PyResult<_>>().ok()
}

/// `(NAME, FROM, TO, N)` as the CLI's axis.
fn axis(obj: &Bound<'_, PyAny>, flag: &str) -> PyResult<AxisRequest> {
    let shape_error = || {
        PyTypeError::new_err(format!(
            "`{flag}` must be a tuple (NAME, FROM, TO, N), e.g. (\"theta1\", -3.14, 3.14, 512): \
             NAME one of {}, FROM and TO numbers (rad, or degrees with degrees=True), N an integer \
             in 1..={MAX_AXIS_POINTS}",
            Param::NAMES.join(", ")
        ))
    };
    let items = items(obj).ok_or_else(shape_error)?;
    let [name, from, to, n] = items.as_slice() else {
        return Err(shape_error());
    };
    let name: String = name.extract().map_err(|_| shape_error())?;
    if Param::parse(name.trim()).is_none() {
        return Err(value_error(format!(
            "`{flag}`: unknown parameter {name:?} (one of {})",
            Param::NAMES.join(", ")
        )));
    }
    let num = |v: &Bound<'_, PyAny>, what: &str| -> PyResult<f64> {
        let v: f64 = v.extract().map_err(|_| shape_error())?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(value_error(format!(
                "`{flag}`: {what} = {}: must be a finite number",
                dpend::ode::Num(v)
            )))
        }
    };
    let (from, to) = (num(from, "FROM")?, num(to, "TO")?);
    if n.is_instance_of::<pyo3::types::PyFloat>() || n.is_instance_of::<pyo3::types::PyBool>() {
        return Err(shape_error());
    }
    let n: i64 = n.extract().map_err(|_| shape_error())?;
    if n < 0 {
        return Err(value_error(format!(
            "`{flag}`: N = {n}: N must be in 1..={MAX_AXIS_POINTS}"
        )));
    }
    Ok(AxisRequest::Parts {
        name,
        from,
        to,
        // Out of range (0, negative, huge) is the CLI's "N must be in 1..=65536".
        n: usize::try_from(n).unwrap_or(0),
    })
}

/// A count that must be >= 0.
fn count(name: &str, v: Option<i64>) -> PyResult<Option<usize>> {
    v.map(|v| {
        usize::try_from(v)
            .map_err(|_| value_error(format!("`{name}` = {v}: must be an integer >= 1")))
    })
    .transpose()
}

fn method_arg(name: &str) -> PyResult<MethodArg> {
    Ok(match name {
        "rk4" => MethodArg::Rk4,
        "gauss4" | "gl4" => MethodArg::Gauss4,
        "dopri5" | "RK45" | "rk45" => MethodArg::Dopri5,
        // Refused by the CLI's rules, with its message.
        "dop853" | "DOP853" => MethodArg::Dop853,
        "gauss6" | "gl6" => MethodArg::Gauss6,
        _ => {
            return Err(value_error(format!(
                "unknown `method` {name:?} (a map integrates with rk4, gauss4 (gl4) or dopri5)"
            )))
        }
    })
}

fn direction_arg(name: &str) -> PyResult<DirectionArg> {
    Ok(match name {
        "rising" => DirectionArg::Rising,
        "falling" => DirectionArg::Falling,
        "both" => DirectionArg::Both,
        _ => {
            return Err(value_error(format!(
                "unknown `direction` {name:?} (one of: rising, falling)"
            )))
        }
    })
}

fn model_arg(name: &str) -> PyResult<ModelArg> {
    Ok(match name {
        "point-mass" | "point-masses" | "point_mass" | "point_masses" => ModelArg::PointMass,
        "rods" => ModelArg::Rods,
        "rigid" => ModelArg::Rigid,
        _ => {
            return Err(value_error(format!(
                "unknown `model` {name:?} (one of: point-mass, rods, rigid)"
            )))
        }
    })
}

/// `shard=(K, N)` (1-based, as `--shard K/N`) or `"K/N"`.
fn shard_arg(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(s) = obj.extract::<String>() {
        return Ok(s);
    }
    let bad = || {
        PyTypeError::new_err(
            "`shard` must be a tuple (K, N) of integers: part K of N, 1 <= K <= N (as `dpend map --shard K/N`)",
        )
    };
    let t = items(obj).ok_or_else(bad)?;
    let [k, n] = t.as_slice() else {
        return Err(bad());
    };
    let (k, n): (i64, i64) = (
        k.extract().map_err(|_| bad())?,
        n.extract().map_err(|_| bad())?,
    );
    Ok(format!("{k}/{n}"))
}

/// `section=("theta2", 0.0)` or `"theta2=0"`.
fn section_arg(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(s) = obj.extract::<String>() {
        return Ok(s);
    }
    let bad = || {
        PyTypeError::new_err(
            "`section` must be a tuple (COORD, VALUE): COORD \"theta1\" or \"theta2\", VALUE in rad (degrees with degrees=True)",
        )
    };
    let t = items(obj).ok_or_else(bad)?;
    let [c, v] = t.as_slice() else {
        return Err(bad());
    };
    let (c, v): (String, f64) = (
        c.extract().map_err(|_| bad())?,
        v.extract().map_err(|_| bad())?,
    );
    // f64's Display is its shortest exact form: the CLI parses the same bits.
    Ok(format!("{c}={v}"))
}

/// The model flags of a `Pendulum`: the layers rebuild it bit for bit.
/// The CLI's model layers for a pendulum: its parameters as model flags,
/// or for a rig its parameters as `--params` would give them (so the map's
/// pendulum is bit for bit this one).
fn model_of(pp: &PyPendulum) -> PyResult<(ModelArgs, Option<RigParams>)> {
    let p = &pp.inner;
    if p.kind() == ModelKind::Rig {
        return match pp.rig {
            Some(r) => Ok((ModelArgs::default(), Some(r))),
            None => Err(value_error(
                "`pendulum`: a rig pendulum whose rig parameters are not known cannot be given to \
                 dpend.map; build it with dpend.Pendulum.rig(...) or dpend.load_params(path)"
                    .to_string(),
            )),
        };
    }
    let [a, b] = p.links();
    let rigid = matches!(p.kind(), ModelKind::Rigid | ModelKind::Rig);
    Ok((
        ModelArgs {
            model: Some(match p.kind() {
                ModelKind::PointMass => ModelArg::PointMass,
                ModelKind::Rods => ModelArg::Rods,
                ModelKind::Rigid | ModelKind::Rig => ModelArg::Rigid,
            }),
            m1: Some(a.m),
            m2: Some(b.m),
            l1: Some(a.l),
            l2: Some(b.l),
            g: Some(p.g()),
            c1: rigid.then_some(a.c),
            c2: rigid.then_some(b.c),
            i1: rigid.then_some(a.i),
            i2: rigid.then_some(b.i),
        },
        None,
    ))
}

/// The checked plan of a `dpend.map` call, and its size held in memory.
fn checked_plan(py: Python<'_>, req: MapRequest) -> PyResult<MapPlan> {
    let plan = py.detach(move || plan(&req)).map_err(crate::error::usage)?;
    let bytes = plan.len() as f64 * 8.0;
    if bytes > MEMORY_CAP {
        let (x, y) = (plan.spec.x.n, plan.rows.len());
        return Err(value_error(format!(
            "`x` × `y` = {x} × {y} points (values of shape {:?}) would take {:.1} GiB held in memory; \
             the cap is 1 GiB: lower the counts of `x` or `y`, or compute the map in parts with \
             `shard` (or `dpend map`, which streams to disk)",
            plan.shape,
            bytes / MEMORY_CAP
        )));
    }
    Ok(plan)
}

/// The SHA-256 of the NPY file of `values` (shape `shape`), as `dpend map`
/// writes it; None if `stop()` says so first (it is asked every 32 KiB).
fn npy_digest(
    shape: &[usize],
    values: &[f64],
    stop: impl Fn() -> bool,
) -> Result<Option<String>, String> {
    let mut w = dpend_cli::npy::Writer::new(std::io::sink(), shape).map_err(|e| e.to_string())?;
    let mut bytes = Vec::with_capacity(8 * 4096);
    for chunk in values.chunks(4096) {
        if stop() {
            return Ok(None);
        }
        bytes.clear();
        bytes.extend(chunk.iter().flat_map(|v| v.to_le_bytes()));
        w.write_all(&bytes).map_err(|e| e.to_string())?;
    }
    w.finish().map(Some).map_err(|e| e.to_string())
}

fn meta_dict<'py>(py: Python<'py>, meta: &impl std::fmt::Display) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?
        .getattr("loads")?
        .call1((meta.to_string(),))
}

/// The axes' coordinates: x's, and y's for the plan's rows.
fn coordinates<'py>(
    py: Python<'py>,
    plan: &MapPlan,
) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
    let (x, y) = (plan.spec.x, plan.spec.y);
    let xs: Vec<f64> = (0..x.n).map(|i| x.value(i)).collect();
    let ys: Vec<f64> = plan.rows.clone().map(|i| y.value(i)).collect();
    (PyArray1::from_vec(py, xs), PyArray1::from_vec(py, ys))
}

/// A map over a grid of starts or model parameters (native; `dpend.map`
/// wraps the dict it returns into a `dpend.MapResult`: see its help).
#[pyfunction]
#[pyo3(signature = (
    kind,
    x = None,
    y = None,
    *,
    pendulum = None,
    preset = None,
    config = None,
    model = None,
    m1 = None, m2 = None, l1 = None, l2 = None, g = None,
    c1 = None, c2 = None, i1 = None, i2 = None,
    theta1 = None, theta2 = None, omega1 = None, omega2 = None, p1 = None, p2 = None,
    degrees = false,
    method = None,
    step = None,
    rtol = None,
    atol = None,
    t_end = None,
    d0 = 1e-8,
    renorm = 10,
    k = None,
    energy = None,
    crossings = None,
    section = None,
    direction = None,
    shard = None,
    plan_only = false,
))]
#[allow(clippy::too_many_arguments)]
pub fn map<'py>(
    py: Python<'py>,
    kind: &str,
    x: Option<&Bound<'py, PyAny>>,
    y: Option<&Bound<'py, PyAny>>,
    pendulum: Option<PyRef<'py, PyPendulum>>,
    preset: Option<String>,
    config: Option<std::path::PathBuf>,
    model: Option<&str>,
    m1: Option<f64>,
    m2: Option<f64>,
    l1: Option<f64>,
    l2: Option<f64>,
    g: Option<f64>,
    c1: Option<f64>,
    c2: Option<f64>,
    i1: Option<f64>,
    i2: Option<f64>,
    theta1: Option<f64>,
    theta2: Option<f64>,
    omega1: Option<f64>,
    omega2: Option<f64>,
    p1: Option<f64>,
    p2: Option<f64>,
    degrees: bool,
    method: Option<&str>,
    step: Option<f64>,
    rtol: Option<f64>,
    atol: Option<f64>,
    t_end: Option<f64>,
    d0: f64,
    renorm: i64,
    k: Option<i64>,
    energy: Option<f64>,
    crossings: Option<i64>,
    section: Option<&Bound<'py, PyAny>>,
    direction: Option<&str>,
    shard: Option<&Bound<'py, PyAny>>,
    plan_only: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let kind = self::kind(kind)?;
    // A bad DPEND_SIMD cap is refused, as the CLI refuses it.
    dpend::ensemble::simd::from_env().map_err(pyo3::exceptions::PyValueError::new_err)?;
    // The documented default ±3.14 rad (just inside ±π), not π itself.
    #[allow(clippy::approx_constant)]
    let default_axis = |name: &str| AxisRequest::Parts {
        name: name.into(),
        from: -3.14,
        to: 3.14,
        n: 512,
    };
    let x = match x {
        Some(a) => axis(a, "x")?,
        None => default_axis("theta1"),
    };
    let y = match y {
        Some(a) => axis(a, "y")?,
        None => default_axis("theta2"),
    };
    let mut rig = None;
    let mut model_args = ModelArgs {
        model: model.map(model_arg).transpose()?,
        m1,
        m2,
        l1,
        l2,
        g,
        c1,
        c2,
        i1,
        i2,
    };
    if let Some(p) = pendulum {
        let given: Vec<&str> = [
            ("model", model.is_some()),
            ("m1", m1.is_some()),
            ("m2", m2.is_some()),
            ("l1", l1.is_some()),
            ("l2", l2.is_some()),
            ("g", g.is_some()),
            ("c1", c1.is_some()),
            ("c2", c2.is_some()),
            ("i1", i1.is_some()),
            ("i2", i2.is_some()),
        ]
        .into_iter()
        .filter_map(|(n, set)| set.then_some(n))
        .collect();
        if !given.is_empty() {
            return Err(value_error(format!(
                "`pendulum` and `{}` both set the model: give a Pendulum or its parameters, not both",
                given.join("`, `")
            )));
        }
        (model_args, rig) = model_of(&p)?;
    }
    if (omega1.is_some() || omega2.is_some()) && (p1.is_some() || p2.is_some()) {
        return Err(value_error(
            "`omega1`/`omega2` and `p1`/`p2` exclude each other: give the start's angular velocities or its momenta",
        ));
    }
    let renorm = usize::try_from(renorm).unwrap_or(0);
    let req = MapRequest {
        kind,
        x,
        y,
        shard: shard.map(shard_arg).transpose()?,
        d0,
        renorm,
        // Out of range (negative) is the CLI's "`k` = ...: k = 2, 3 or 4".
        k: k.map(|k| usize::try_from(k).unwrap_or(0)),
        energy,
        crossings: count("crossings", crossings)?,
        section: section.map(section_arg).transpose()?,
        direction: direction.map(direction_arg).transpose()?,
        scenario: ScenarioArgs {
            preset,
            config,
            params: None,
            rig,
            model: model_args,
            state: StateArgs {
                theta1,
                theta2,
                omega1,
                omega2,
                p1,
                p2,
                degrees,
            },
        },
        solver: SolverArgs {
            t_end,
            method: method.map(method_arg).transpose()?,
            rtol,
            atol,
            step,
            ..SolverArgs::default()
        },
    };
    let plan = checked_plan(py, req)?;
    plan.work().map_err(crate::error::usage)?;
    let d = PyDict::new(py);
    let (xs, ys) = coordinates(py, &plan);
    d.set_item("x", xs)?;
    d.set_item("y", ys)?;
    d.set_item("shape", plan.shape.clone())?;
    d.set_item("full_shape", plan.full_shape.clone())?;
    d.set_item("rows", (plan.rows.start, plan.rows.end))?;
    if plan_only {
        d.set_item("meta", meta_dict(py, &plan.meta)?)?;
        return Ok(d);
    }
    let (values, digest) = interruptible(
        py,
        || -> Result<(Vec<f64>, String), String> {
            let mut out = vec![0.0; plan.len()];
            let row_len = plan.spec.row_len();
            let per_band = plan.band_rows(rayon::current_num_threads());
            let mut r = plan.rows.start;
            // Bands of rows, as the CLI computes them; a Ctrl-C (the tiles
            // stop within a step) ends the loop and the caller raises.
            while r < plan.rows.end && !interrupt::requested() {
                let e = (r + per_band).min(plan.rows.end);
                let at = (r - plan.rows.start) * row_len;
                plan.spec
                    .compute_rows(r..e, &mut out[at..at + (e - r) * row_len]);
                r = e;
            }
            // Interrupted: `interruptible` discards what this returns.
            let digest = npy_digest(&plan.shape, &out, interrupt::requested)?.unwrap_or_default();
            Ok((out, digest))
        },
        |_, e| PyRuntimeError::new_err(format!("dpend internal error (please report it): {e}")),
    )?;
    let mut meta = plan.meta.clone();
    meta["npy_sha256"] = digest.into();
    d.set_item("meta", meta_dict(py, &meta)?)?;
    d.set_item(
        "values",
        PyArray1::from_vec(py, values).reshape(plan.shape.clone())?,
    )?;
    Ok(d)
}

/// The SHA-256 (hex) of the NPY file `dpend map` writes for `values`, a
/// float64 array (the `npy_sha256` of its side file): `dpend.dask.map`'s
/// check of an assembled map.
#[pyfunction]
pub fn npy_sha256(py: Python<'_>, values: &Bound<'_, PyAny>) -> PyResult<String> {
    let a = values
        .cast::<PyArrayDyn<f64>>()
        .map_err(|_| PyTypeError::new_err("`values` must be a NumPy float64 array"))?;
    let ro = a.readonly();
    let shape = ro.shape().to_vec();
    let slice = ro
        .as_slice()
        .map_err(|_| value_error("`values` must be C-contiguous (numpy.ascontiguousarray)"))?;
    py.detach(|| npy_digest(&shape, slice, || false))
        .map_err(PyRuntimeError::new_err)?
        .ok_or_else(|| {
            PyRuntimeError::new_err("dpend internal error (please report it): digest stopped")
        })
}
