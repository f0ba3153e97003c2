//! Joint friction, stiction and drives: `dpend.JointFriction`,
//! `dpend.Friction`, `dpend.TorqueDrive`, `dpend.PivotMotion`,
//! `dpend.Drives` (the parameter types of dpend-models, with their checks
//! and messages), and `dpend.simulate_friction`, the event-driven
//! stick–slip automaton of dpend-hybrid, with the columns `dpend simulate`
//! writes for a run with friction or drives.

use crate::convert::{finite, vector};
use crate::error::{hybrid, model, usage, value_error};
use crate::model::PyPendulum;
use crate::run::interruptible;
use crate::simulate::{Method, MAX_SAMPLES};
use dpend::hybrid::{self as dh, HybridError, HybridPendulum, JointMode, Options, State};
use dpend::models::{
    DriveError, Drives, Friction, FrictionLaw, Joint, JointFriction, Pendulum, PivotMotion, Table,
    TorqueDrive,
};
use dpend::ode::{Num, Output};
use dpend_cli::scenario::{parse_friction, parse_pivot, parse_torque};
use numpy::{Element, PyArray1, PyArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::ops::ControlFlow;

fn drive_error(e: DriveError) -> PyErr {
    value_error(e.to_string())
}

// --- friction ----------------------------------------------------------------

/// Friction in one joint: viscous `damping` (N m s/rad), kinetic (Coulomb)
/// torque `kinetic` (N m) and breakaway (static) torque `breakaway` (N m,
/// >= kinetic; default the kinetic torque), all finite and >= 0.
///
/// While the joint slips with relative velocity v its friction torque is
/// `−damping·v − kinetic·sign(v)`; while it is stuck, whatever torque up to
/// `breakaway` holds it (the scenario file's `{ damping, kinetic,
/// breakaway }`, the CLI's `--shoulder-friction B,TK,TS`). A joint with
/// breakaway 0 never sticks.
///
/// Example:
///     >>> dpend.JointFriction(damping=0.05, kinetic=1.4, breakaway=2.0)
///     JointFriction(damping=0.05, kinetic=1.4, breakaway=2)
#[pyclass(frozen, module = "dpend", name = "JointFriction", eq)]
#[derive(Clone, Copy, PartialEq)]
pub struct PyJointFriction {
    /// The Rust parameters.
    pub inner: JointFriction,
}

#[pymethods]
impl PyJointFriction {
    #[new]
    #[pyo3(signature = (damping=0.0, kinetic=0.0, breakaway=None))]
    fn new(damping: f64, kinetic: f64, breakaway: Option<f64>) -> PyResult<Self> {
        Ok(Self {
            inner: JointFriction::new(damping, kinetic, breakaway.unwrap_or(kinetic))
                .map_err(model)?,
        })
    }
    /// Viscous damping, N m s/rad.
    #[getter]
    fn damping(&self) -> f64 {
        self.inner.damping()
    }
    /// Kinetic (Coulomb) torque, N m.
    #[getter]
    fn kinetic(&self) -> f64 {
        self.inner.kinetic()
    }
    /// Breakaway (static) torque, N m.
    #[getter]
    fn breakaway(&self) -> f64 {
        self.inner.breakaway()
    }
    /// True when the joint can stick (breakaway > 0).
    #[getter]
    fn can_stick(&self) -> bool {
        self.inner.can_stick()
    }
    fn __repr__(&self) -> String {
        format!(
            "JointFriction(damping={}, kinetic={}, breakaway={})",
            Num(self.inner.damping()),
            Num(self.inner.kinetic()),
            Num(self.inner.breakaway())
        )
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (f64, f64, f64))> {
        let j = slf.get().inner;
        Ok((
            slf.get_type().into_any(),
            (j.damping(), j.kinetic(), j.breakaway()),
        ))
    }
}

fn joint_friction(joint: Joint, obj: Option<&Bound<'_, PyAny>>) -> PyResult<JointFriction> {
    let Some(o) = obj.filter(|o| !o.is_none()) else {
        return Ok(JointFriction::NONE);
    };
    if let Ok(j) = o.cast::<PyJointFriction>() {
        return Ok(j.get().inner);
    }
    if let Ok(s) = o.extract::<String>() {
        return parse_friction(joint, &s).map_err(usage);
    }
    Err(PyTypeError::new_err(format!(
        "`{}` must be a dpend.JointFriction, a string \"DAMPING,KINETIC,BREAKAWAY\" or None, not {}",
        joint.name(),
        o.get_type().name()?
    )))
}

/// Friction in both joints: `shoulder` (link 1 against the ground) and
/// `elbow` (link 2 against link 1), each a `dpend.JointFriction`, the CLI's
/// spec string `"DAMPING,KINETIC,BREAKAWAY"`, or None (frictionless).
///
/// The law is exact stick–slip (joints lock and unlock at located events)
/// unless `smooth_width` (rad/s, > 0) is given: then the Coulomb torque is
/// `−kinetic·tanh(v/smooth_width)` and no joint sticks (the breakaway
/// torque is ignored), as the CLI's `--smooth-friction WIDTH`; or unless
/// `atan_sharpness` (s/rad, > 0) is given: the lab rig's law
/// `−kinetic·atan(atan_sharpness·v)` (saturating at π/2·kinetic), as the
/// CLI's `--atan-friction K` and a rig parameter file.
///
/// Example:
///     >>> f = dpend.Friction(shoulder=dpend.JointFriction(0.05, 1.4, 2.0),
///     ...                    elbow="0.02,0.3,0.5")
///     >>> f.elbow.breakaway
///     0.5
#[pyclass(frozen, module = "dpend", name = "Friction", eq)]
#[derive(Clone, Copy, PartialEq)]
pub struct PyFriction {
    /// The Rust parameters.
    pub inner: Friction,
}

#[pymethods]
impl PyFriction {
    #[new]
    #[pyo3(signature = (shoulder=None, elbow=None, *, smooth_width=None, atan_sharpness=None))]
    fn new(
        shoulder: Option<&Bound<'_, PyAny>>,
        elbow: Option<&Bound<'_, PyAny>>,
        smooth_width: Option<f64>,
        atan_sharpness: Option<f64>,
    ) -> PyResult<Self> {
        let f = Friction::exact(
            joint_friction(Joint::Shoulder, shoulder)?,
            joint_friction(Joint::Elbow, elbow)?,
        );
        Ok(Self {
            inner: match (smooth_width, atan_sharpness) {
                (Some(_), Some(_)) => {
                    return Err(pyo3::exceptions::PyValueError::new_err(
                        "give at most one of `smooth_width` and `atan_sharpness`",
                    ))
                }
                (Some(w), None) => f.smooth(w).map_err(model)?,
                (None, Some(k)) => f.atan(k).map_err(model)?,
                (None, None) => f,
            },
        })
    }
    /// The shoulder's friction.
    #[getter]
    fn shoulder(&self) -> PyJointFriction {
        PyJointFriction {
            inner: self.inner.joints[0],
        }
    }
    /// The elbow's friction.
    #[getter]
    fn elbow(&self) -> PyJointFriction {
        PyJointFriction {
            inner: self.inner.joints[1],
        }
    }
    /// The smooth law's velocity scale (rad/s), or None for exact stick–slip.
    #[getter]
    fn smooth_width(&self) -> Option<f64> {
        match self.inner.law {
            FrictionLaw::Smooth { width } => Some(width),
            _ => None,
        }
    }
    /// The rig law's sharpness k in atan(k v) (s/rad), or None.
    #[getter]
    fn atan_sharpness(&self) -> Option<f64> {
        match self.inner.law {
            FrictionLaw::Atan { sharpness } => Some(sharpness),
            _ => None,
        }
    }
    fn __repr__(&self) -> String {
        let smooth = match self.inner.law {
            FrictionLaw::Exact => String::new(),
            FrictionLaw::Smooth { width } => format!(", smooth_width={}", Num(width)),
            FrictionLaw::Atan { sharpness } => format!(", atan_sharpness={}", Num(sharpness)),
        };
        format!(
            "Friction(shoulder={}, elbow={}{smooth})",
            self.shoulder().__repr__(),
            self.elbow().__repr__()
        )
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let py = slf.py();
        let f = slf.get();
        let kw = PyDict::new(py);
        kw.set_item("smooth_width", f.smooth_width())?;
        kw.set_item("atan_sharpness", f.atan_sharpness())?;
        let partial = py
            .import("functools")?
            .getattr("partial")?
            .call((slf.get_type(),), Some(&kw))?;
        Ok((
            partial,
            (f.shoulder(), f.elbow()).into_pyobject(py)?.into_any(),
        ))
    }
}

// --- drives ------------------------------------------------------------------

/// A joint torque actuator (N m), positive in the sense of positive relative
/// rotation of the joint (on the outer link; its reaction on the inner one).
///
/// Build one with `TorqueDrive.constant(torque)`,
/// `TorqueDrive.sine(amplitude, frequency, phase=0.0)` (amplitude N m,
/// frequency Hz >= 0, phase rad: `amplitude·sin(2π·frequency·t + phase)`),
/// `TorqueDrive.step(time, before, after)`, `TorqueDrive.table(t, torque)`
/// (piecewise linear through the points, constant beyond the ends; times
/// strictly increasing), `TorqueDrive.from_csv(path)` (a `t,torque` CSV as
/// the CLI reads it), `TorqueDrive.none()`, or from the CLI's spec with
/// `TorqueDrive.parse("sine:8,0.05")`.
///
/// Example:
///     >>> d = dpend.TorqueDrive.sine(8.0, 0.05)
///     >>> float(d.torque(5.0))
///     8.0
#[pyclass(frozen, module = "dpend", name = "TorqueDrive", eq)]
#[derive(Clone, PartialEq)]
pub struct PyTorqueDrive {
    /// The Rust drive.
    pub inner: TorqueDrive,
}

fn parse_joint(joint: &str) -> PyResult<Joint> {
    match joint {
        "shoulder" => Ok(Joint::Shoulder),
        "elbow" => Ok(Joint::Elbow),
        _ => Err(value_error(format!(
            "unknown `joint` {joint:?} (one of: shoulder, elbow)"
        ))),
    }
}

/// `f` at a float (a float back) or at an array of times (an array back).
fn at_times<'py>(
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    f: impl Fn(f64) -> f64,
) -> PyResult<Bound<'py, PyAny>> {
    if let Ok(x) = t.extract::<f64>() {
        return Ok(pyo3::types::PyFloat::new(py, f(x)).into_any());
    }
    let v = vector(py, t, "t")?;
    Ok(PyArray1::from_vec(py, v.into_iter().map(f).collect()).into_any())
}

#[pymethods]
impl PyTorqueDrive {
    /// No torque.
    #[staticmethod]
    fn none() -> Self {
        Self {
            inner: TorqueDrive::None,
        }
    }
    /// A constant `torque`, N m.
    #[staticmethod]
    fn constant(torque: f64) -> PyResult<Self> {
        Ok(Self {
            inner: TorqueDrive::constant(torque).map_err(drive_error)?,
        })
    }
    /// `amplitude·sin(2π·frequency·t + phase)`: N m, Hz (>= 0), rad.
    #[staticmethod]
    #[pyo3(signature = (amplitude, frequency, phase=0.0))]
    fn sine(amplitude: f64, frequency: f64, phase: f64) -> PyResult<Self> {
        Ok(Self {
            inner: TorqueDrive::sine(amplitude, frequency, phase).map_err(drive_error)?,
        })
    }
    /// `before` (N m) until `time` (s), `after` from then on.
    #[staticmethod]
    fn step(time: f64, before: f64, after: f64) -> PyResult<Self> {
        Ok(Self {
            inner: TorqueDrive::step(time, before, after).map_err(drive_error)?,
        })
    }
    /// Piecewise linear through the points `(t[k], torque[k])` (s, N m),
    /// constant beyond the ends: 1-D arrays of equal length >= 1, finite,
    /// `t` strictly increasing.
    ///
    /// Example:
    ///     >>> d = dpend.TorqueDrive.table([0.0, 1.0, 2.0], [0.0, 2.0, 0.0])
    #[staticmethod]
    fn table(py: Python<'_>, t: &Bound<'_, PyAny>, torque: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (tt, vv) = (vector(py, t, "t")?, vector(py, torque, "torque")?);
        if tt.len() != vv.len() {
            return Err(value_error(format!(
                "`t` and `torque` must have the same length; got {} and {}",
                tt.len(),
                vv.len()
            )));
        }
        let pts: Vec<(f64, f64)> = tt.into_iter().zip(vv).collect();
        let table = Table::new(&pts).map_err(|e| match e {
            DriveError::Table { line, message } if line > 0 => value_error(format!(
                "torque table, point {} (index {}): {message}",
                line,
                line - 1
            )),
            e => drive_error(e),
        })?;
        Ok(Self {
            inner: TorqueDrive::Table(table),
        })
    }
    /// A table from a CSV file of `t,torque` lines (a header line, blank
    /// lines and `#` comments are skipped), as the CLI's `table:FILE.csv`
    /// reads it, with its messages; `joint` names the joint in them.
    #[staticmethod]
    #[pyo3(signature = (path, joint="shoulder"))]
    fn from_csv(path: std::path::PathBuf, joint: &str) -> PyResult<Self> {
        let spec = format!("table:{}", path.display());
        Ok(Self {
            inner: parse_torque(parse_joint(joint)?, &spec).map_err(usage)?,
        })
    }
    /// From the CLI's spec: `constant:T`, `sine:A,F[,PHASE]`,
    /// `step:TIME,BEFORE,AFTER`, `table:FILE.csv` or `none`; `joint`
    /// (`"shoulder"` or `"elbow"`) names the joint in the messages.
    ///
    /// Example:
    ///     >>> dpend.TorqueDrive.parse("step:1,0,0.5")
    ///     TorqueDrive.step(time=1, before=0, after=0.5)
    #[staticmethod]
    #[pyo3(signature = (spec, joint="shoulder"))]
    fn parse(spec: &str, joint: &str) -> PyResult<Self> {
        Ok(Self {
            inner: parse_torque(parse_joint(joint)?, spec).map_err(usage)?,
        })
    }
    /// `"none"`, `"constant"`, `"sine"`, `"step"` or `"table"`.
    #[getter]
    fn kind(&self) -> &'static str {
        match self.inner {
            TorqueDrive::None => "none",
            TorqueDrive::Constant(_) => "constant",
            TorqueDrive::Sine { .. } => "sine",
            TorqueDrive::Step { .. } => "step",
            TorqueDrive::Table(_) => "table",
        }
    }
    /// The times where the torque or its slope jumps (steps, table points), s.
    #[getter]
    fn breakpoints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.breakpoints())
    }
    /// The torque (N m) at time(s) `t` (a float or an array of times).
    fn torque<'py>(&self, py: Python<'py>, t: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        at_times(py, t, |x| self.inner.torque(x))
    }
    fn __repr__(&self) -> String {
        match &self.inner {
            TorqueDrive::None => "TorqueDrive.none()".into(),
            TorqueDrive::Constant(c) => format!("TorqueDrive.constant({})", Num(*c)),
            TorqueDrive::Sine {
                amplitude,
                frequency,
                phase,
            } => format!(
                "TorqueDrive.sine(amplitude={}, frequency={}, phase={})",
                Num(*amplitude),
                Num(*frequency),
                Num(*phase)
            ),
            TorqueDrive::Step {
                time,
                before,
                after,
            } => format!(
                "TorqueDrive.step(time={}, before={}, after={})",
                Num(*time),
                Num(*before),
                Num(*after)
            ),
            TorqueDrive::Table(t) => format!("<TorqueDrive.table: {} points>", t.times().len()),
        }
    }
    /// Pickling: rebuilt by the same constructor.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let py = slf.py();
        let cls = slf.get_type();
        let (f, args) = match &slf.get().inner {
            TorqueDrive::None => ("none", ().into_pyobject(py)?.into_any()),
            TorqueDrive::Constant(c) => ("constant", (*c,).into_pyobject(py)?.into_any()),
            TorqueDrive::Sine {
                amplitude,
                frequency,
                phase,
            } => (
                "sine",
                (*amplitude, *frequency, *phase)
                    .into_pyobject(py)?
                    .into_any(),
            ),
            TorqueDrive::Step {
                time,
                before,
                after,
            } => (
                "step",
                (*time, *before, *after).into_pyobject(py)?.into_any(),
            ),
            TorqueDrive::Table(t) => {
                // A table's value at each of its times is that point's value.
                let ts = t.times().to_vec();
                let vs: Vec<f64> = ts.iter().map(|&x| t.value(x)).collect();
                (
                    "table",
                    (PyArray1::from_vec(py, ts), PyArray1::from_vec(py, vs))
                        .into_pyobject(py)?
                        .into_any(),
                )
            }
        };
        Ok((cls.getattr(f)?, args))
    }
}

fn torque_drive(joint: Joint, obj: Option<&Bound<'_, PyAny>>) -> PyResult<TorqueDrive> {
    let Some(o) = obj.filter(|o| !o.is_none()) else {
        return Ok(TorqueDrive::None);
    };
    if let Ok(d) = o.cast::<PyTorqueDrive>() {
        return Ok(d.get().inner.clone());
    }
    if let Ok(s) = o.extract::<String>() {
        return parse_torque(joint, &s).map_err(usage);
    }
    Err(PyTypeError::new_err(format!(
        "`{}` must be a dpend.TorqueDrive, a spec string such as \"sine:8,0.05\", or None, not {}",
        joint.name(),
        o.get_type().name()?
    )))
}

/// Motion of the support (the shoulder pivot): `PivotMotion.fixed()`,
/// `PivotMotion.vertical(amplitude, frequency)` (`y_p = A sin(2π f t)`, y
/// up; amplitude m >= 0, frequency Hz >= 0), `PivotMotion.horizontal(...)`
/// (`x_p = A sin(2π f t)`), or the CLI's spec with
/// `PivotMotion.parse("vertical:0.02,50")`.
///
/// The angles are measured in the pivot's frame, where its acceleration
/// is the inertial force −m·a_p on every mass (vertically an effective
/// gravity g + ÿ_p: the Kapitza pendulum).
///
/// Example:
///     >>> m = dpend.PivotMotion.vertical(0.02, 50.0)
///     >>> m.kind, m.amplitude, m.frequency
///     ('vertical', 0.02, 50.0)
#[pyclass(frozen, module = "dpend", name = "PivotMotion", eq)]
#[derive(Clone, Copy, PartialEq)]
pub struct PyPivotMotion {
    /// The Rust motion.
    pub inner: PivotMotion,
}

#[pymethods]
impl PyPivotMotion {
    /// A fixed pivot.
    #[staticmethod]
    fn fixed() -> Self {
        Self {
            inner: PivotMotion::Fixed,
        }
    }
    /// `y_p = amplitude·sin(2π·frequency·t)` (m, Hz; both >= 0).
    #[staticmethod]
    fn vertical(amplitude: f64, frequency: f64) -> PyResult<Self> {
        Ok(Self {
            inner: PivotMotion::vertical(amplitude, frequency).map_err(drive_error)?,
        })
    }
    /// `x_p = amplitude·sin(2π·frequency·t)` (m, Hz; both >= 0).
    #[staticmethod]
    fn horizontal(amplitude: f64, frequency: f64) -> PyResult<Self> {
        Ok(Self {
            inner: PivotMotion::horizontal(amplitude, frequency).map_err(drive_error)?,
        })
    }
    /// From the CLI's spec: `vertical:A,F`, `horizontal:A,F` or `fixed`.
    #[staticmethod]
    fn parse(spec: &str) -> PyResult<Self> {
        Ok(Self {
            inner: parse_pivot(spec).map_err(usage)?,
        })
    }
    /// `"fixed"`, `"vertical"` or `"horizontal"`.
    #[getter]
    fn kind(&self) -> &'static str {
        match self.inner {
            PivotMotion::Fixed => "fixed",
            PivotMotion::Vertical { .. } => "vertical",
            PivotMotion::Horizontal { .. } => "horizontal",
        }
    }
    /// Amplitude, m (0 when fixed).
    #[getter]
    fn amplitude(&self) -> f64 {
        match self.inner {
            PivotMotion::Fixed => 0.0,
            PivotMotion::Vertical { amplitude, .. } | PivotMotion::Horizontal { amplitude, .. } => {
                amplitude
            }
        }
    }
    /// Frequency, Hz (0 when fixed).
    #[getter]
    fn frequency(&self) -> f64 {
        match self.inner {
            PivotMotion::Fixed => 0.0,
            PivotMotion::Vertical { frequency, .. } | PivotMotion::Horizontal { frequency, .. } => {
                frequency
            }
        }
    }
    /// The pivot's position `(x, y)` (m) at time `t` (s).
    fn position(&self, t: f64) -> (f64, f64) {
        let [x, y] = self.inner.position(t);
        (x, y)
    }
    /// The pivot's acceleration `(ẍ, ÿ)` (m/s²) at time `t` (s).
    fn acceleration(&self, t: f64) -> (f64, f64) {
        let [x, y] = self.inner.acceleration(t);
        (x, y)
    }
    fn __repr__(&self) -> String {
        match self.inner {
            PivotMotion::Fixed => "PivotMotion.fixed()".into(),
            _ => format!(
                "PivotMotion.{}(amplitude={}, frequency={})",
                self.kind(),
                Num(self.amplitude()),
                Num(self.frequency())
            ),
        }
    }
    /// Pickling: rebuilt by the same constructor.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let py = slf.py();
        let m = slf.get();
        let args = match m.inner {
            PivotMotion::Fixed => ().into_pyobject(py)?.into_any(),
            _ => (m.amplitude(), m.frequency()).into_pyobject(py)?.into_any(),
        };
        Ok((slf.get_type().getattr(m.kind())?, args))
    }
}

/// All drives of a run: torques at the `shoulder` and the `elbow` (each a
/// `dpend.TorqueDrive`, the CLI's spec string such as `"sine:8,0.05"`, or
/// None) and the `pivot`'s motion (a `dpend.PivotMotion`, a spec such as
/// `"vertical:0.02,50"`, or None: fixed). `torque_limit` `(T1, T2)` (N m,
/// > 0, `inf` for none; default none) clips each drive torque to ±T, as a
/// motor saturates (a rig's `tl1`, `tl2`; the CLI's `--torque-limit`).
///
/// Example:
///     >>> d = dpend.Drives(shoulder=dpend.TorqueDrive.sine(8.0, 0.05),
///     ...                  pivot="vertical:0.02,50", torque_limit=(5.0, 5.0))
#[pyclass(frozen, module = "dpend", name = "Drives", eq)]
#[derive(Clone, PartialEq)]
pub struct PyDrives {
    /// The Rust drives.
    pub inner: Drives,
}

impl PyDrives {
    /// The drives of `shoulder`, `elbow` and `pivot` as `Drives(...)` takes
    /// them, without torque limits.
    ///
    /// # Errors
    /// As `Drives(...)`.
    pub fn build(
        shoulder: Option<&Bound<'_, PyAny>>,
        elbow: Option<&Bound<'_, PyAny>>,
        pivot: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Drives> {
        let pivot = match pivot.filter(|o| !o.is_none()) {
            None => PivotMotion::Fixed,
            Some(o) => {
                if let Ok(m) = o.cast::<PyPivotMotion>() {
                    m.get().inner
                } else if let Ok(s) = o.extract::<String>() {
                    parse_pivot(&s).map_err(usage)?
                } else {
                    return Err(PyTypeError::new_err(format!(
                        "`pivot` must be a dpend.PivotMotion, a spec string such as \"vertical:0.02,50\", or None, not {}",
                        o.get_type().name()?
                    )));
                }
            }
        };
        Ok(Drives {
            torque: [
                torque_drive(Joint::Shoulder, shoulder)?,
                torque_drive(Joint::Elbow, elbow)?,
            ],
            pivot,
            ..Drives::default()
        })
    }
}

#[pymethods]
impl PyDrives {
    #[new]
    #[pyo3(signature = (shoulder=None, elbow=None, pivot=None, *, torque_limit=None))]
    fn new(
        shoulder: Option<&Bound<'_, PyAny>>,
        elbow: Option<&Bound<'_, PyAny>>,
        pivot: Option<&Bound<'_, PyAny>>,
        torque_limit: Option<(f64, f64)>,
    ) -> PyResult<Self> {
        let d = Self::build(shoulder, elbow, pivot)?;
        let limits = torque_limit.map_or([f64::INFINITY; 2], |(a, b)| [a, b]);
        Ok(Self {
            inner: d
                .with_limits(limits)
                .map_err(|e| value_error(format!("`torque_limit`: {e}")))?,
        })
    }
    /// The torque limits `(T1, T2)`, N m (`inf`: none).
    #[getter]
    fn torque_limit(&self) -> (f64, f64) {
        (self.inner.limits[0], self.inner.limits[1])
    }
    /// The shoulder's torque drive.
    #[getter]
    fn shoulder(&self) -> PyTorqueDrive {
        PyTorqueDrive {
            inner: self.inner.torque[0].clone(),
        }
    }
    /// The elbow's torque drive.
    #[getter]
    fn elbow(&self) -> PyTorqueDrive {
        PyTorqueDrive {
            inner: self.inner.torque[1].clone(),
        }
    }
    /// The pivot's motion.
    #[getter]
    fn pivot(&self) -> PyPivotMotion {
        PyPivotMotion {
            inner: self.inner.pivot,
        }
    }
    fn __repr__(&self) -> String {
        let limits = if self.inner.limited() {
            let [a, b] = self.inner.limits;
            format!(", torque_limit=({}, {})", Num(a), Num(b))
        } else {
            String::new()
        };
        format!(
            "Drives(shoulder={}, elbow={}, pivot={}{limits})",
            self.shoulder().__repr__(),
            self.elbow().__repr__(),
            self.pivot().__repr__()
        )
    }
    /// Pickling: rebuilt by the same constructor.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let py = slf.py();
        let d = slf.get();
        let kw = PyDict::new(py);
        kw.set_item("torque_limit", d.torque_limit())?;
        let partial = py
            .import("functools")?
            .getattr("partial")?
            .call((slf.get_type(),), Some(&kw))?;
        Ok((
            partial,
            (d.shoulder(), d.elbow(), d.pivot())
                .into_pyobject(py)?
                .into_any(),
        ))
    }
}

// --- the simulation ------------------------------------------------------------

/// What [`friction_run`] needs besides the model.
pub struct FrictionRun {
    /// The start.
    pub x0: State,
    /// The start as given, (θ1, θ2, ω1, ω2), shown as the first sample.
    pub given: Option<[f64; 4]>,
    /// Start time.
    pub t0: f64,
    /// End time.
    pub t_end: f64,
    /// Sampling.
    pub output: Output,
    /// Automaton options.
    pub opts: Options,
    /// The method's name.
    pub method: &'static str,
    /// Report (θ, ω) (true) or (θ, p).
    pub velocities: bool,
    /// Add the joint sensors.
    pub sensors: bool,
}

/// The per-sample columns, computed off the GIL.
struct Columns {
    t: Vec<f64>,
    y: Vec<[f64; 4]>,
    energy: Vec<f64>,
    mode: Vec<[i8; 2]>,
    friction: Vec<[f64; 2]>,
    drive: Vec<[f64; 2]>,
    velocity: Vec<[f64; 2]>,
    ledger: Vec<[f64; 4]>,
    balance: Vec<f64>,
    /// alpha (2), pivot force (2), elbow force (2), kinetic (2), constraint (2).
    sensors: Vec<[f64; 10]>,
    switches: Vec<dh::Switch>,
    report: dh::Report,
    b0: f64,
}

fn mode_code(m: JointMode) -> i8 {
    match m {
        JointMode::SlipPositive => 1,
        JointMode::SlipNegative => -1,
        JointMode::Stick => 0,
    }
}

enum RunError {
    Hybrid(HybridError),
    TooMany,
}

fn collect(model: &HybridPendulum, r: &FrictionRun) -> Result<Columns, RunError> {
    let mut samples: Vec<dh::Sample> = Vec::new();
    let mut switches = Vec::new();
    let mut too_many = false;
    let report = dh::run(model, r.t0, r.x0, r.t_end, &r.output, &r.opts, |rec| {
        match rec {
            dh::Record::Sample(s) => {
                if samples.len() >= MAX_SAMPLES {
                    too_many = true;
                    return ControlFlow::Break(());
                }
                samples.push(*s);
            }
            dh::Record::Switch(s) => switches.push(*s),
        }
        ControlFlow::Continue(())
    })
    .map_err(RunError::Hybrid)?;
    if too_many {
        return Err(RunError::TooMany);
    }
    let n = samples.len();
    let p = model.pendulum();
    let b0 = model.ledger(&r.x0).balance();
    let mut c = Columns {
        t: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
        energy: Vec::with_capacity(n),
        mode: Vec::with_capacity(n),
        friction: Vec::with_capacity(n),
        drive: Vec::with_capacity(n),
        velocity: Vec::with_capacity(n),
        ledger: Vec::with_capacity(n),
        balance: Vec::with_capacity(n),
        sensors: Vec::with_capacity(if r.sensors { n } else { 0 }),
        switches,
        report,
        b0,
    };
    for (k, s) in samples.iter().enumerate() {
        let [t1, t2] = HybridPendulum::angles(&s.x);
        let [w1, w2] = HybridPendulum::omegas(&s.x);
        let y = match (k, r.given) {
            (0, Some(g)) if r.velocities && s.t == r.t0 => g,
            _ if r.velocities => [t1, t2, w1, w2],
            _ => {
                let [p1, p2] = p.momenta(t1, t2, w1, w2);
                [t1, t2, p1, p2]
            }
        };
        let l = model.ledger(&s.x);
        let tq = model.joint_torques(s.t, &s.x, s.mode);
        c.t.push(s.t);
        c.y.push(y);
        c.energy.push(l.mechanical);
        c.mode.push(s.mode.map(mode_code));
        c.friction
            .push([tq[0].total_friction(), tq[1].total_friction()]);
        c.drive.push([tq[0].drive, tq[1].drive]);
        c.velocity.push([s.x[2], s.x[3]]);
        c.ledger.push([
            l.dissipated_viscous,
            l.dissipated_coulomb,
            l.work_drive,
            l.work_pivot,
        ]);
        c.balance.push(l.balance());
        if r.sensors {
            let se = model.sensors(s.t, &s.x, s.mode);
            let [a, b] = se.torques;
            c.sensors.push([
                se.alpha[0],
                se.alpha[1],
                se.pivot_force[0],
                se.pivot_force[1],
                se.elbow_force[0],
                se.elbow_force[1],
                a.friction,
                b.friction,
                a.constraint,
                b.constraint,
            ]);
        }
    }
    Ok(c)
}

/// Rows of `K` values of type `T` as a (K, n) array.
fn rows_to_array<'py, T: Element + Copy, const K: usize>(
    py: Python<'py>,
    rows: impl ExactSizeIterator<Item = [T; K]> + Clone,
) -> PyResult<Bound<'py, PyAny>> {
    let n = rows.len();
    let mut flat: Vec<T> = Vec::with_capacity(K * n);
    for i in 0..K {
        flat.extend(rows.clone().map(|r| r[i]));
    }
    Ok(PyArray1::from_vec(py, flat).reshape([K, n])?.into_any())
}

/// `dpend.OdeResult(d)`.
pub fn ode_result<'py>(d: Bound<'py, PyDict>) -> PyResult<Bound<'py, PyAny>> {
    let py = d.py();
    py.import("dpend")?.getattr("OdeResult")?.call1((d,))
}

/// Run the automaton on `model` and build the result.
pub fn friction_run<'py>(
    py: Python<'py>,
    model: &HybridPendulum,
    r: &FrictionRun,
) -> PyResult<Bound<'py, PyAny>> {
    let c = interruptible(
        py,
        || collect(model, r),
        |py, e| {
            match e {
            RunError::Hybrid(h) => hybrid(py, h),
            RunError::TooMany => value_error(format!(
                "more than {MAX_SAMPLES} samples: pass `dt` or `t_eval` (every accepted step was requested)"
            )),
        }
        },
    )?;
    let d = PyDict::new(py);
    d.set_item("t", PyArray1::from_slice(py, &c.t))?;
    d.set_item("y", crate::convert::columns(py, &c.y)?)?;
    d.set_item("t_events", py.None())?;
    d.set_item("y_events", py.None())?;
    d.set_item("energy", PyArray1::from_slice(py, &c.energy))?;
    d.set_item("mode", rows_to_array(py, c.mode.iter().copied())?)?;
    let legend = PyDict::new(py);
    for m in [
        JointMode::SlipPositive,
        JointMode::SlipNegative,
        JointMode::Stick,
    ] {
        legend.set_item(mode_code(m), m.name())?;
    }
    d.set_item("mode_names", legend)?;
    d.set_item(
        "friction_torque",
        rows_to_array(py, c.friction.iter().copied())?,
    )?;
    d.set_item("drive_torque", rows_to_array(py, c.drive.iter().copied())?)?;
    d.set_item(
        "joint_velocity",
        rows_to_array(py, c.velocity.iter().copied())?,
    )?;
    let col = |i: usize| PyArray1::from_vec(py, c.ledger.iter().map(|l| l[i]).collect());
    d.set_item("dissipated_viscous", col(0))?;
    d.set_item("dissipated_coulomb", col(1))?;
    d.set_item("work_drive", col(2))?;
    d.set_item("work_pivot", col(3))?;
    d.set_item(
        "dissipated",
        PyArray1::from_vec(py, c.ledger.iter().map(|l| l[0] + l[1]).collect()),
    )?;
    d.set_item(
        "work",
        PyArray1::from_vec(py, c.ledger.iter().map(|l| l[2] + l[3]).collect()),
    )?;
    d.set_item("energy_balance", PyArray1::from_slice(py, &c.balance))?;
    let drift = c
        .balance
        .iter()
        .map(|b| (b - c.b0).abs())
        .fold(0.0, f64::max);
    d.set_item("energy_balance_drift", drift)?;
    if r.sensors {
        let s = &c.sensors;
        let pair = |i: usize| rows_to_array(py, s.iter().map(move |r| [r[i], r[i + 1]]));
        d.set_item("alpha", pair(0)?)?;
        d.set_item("pivot_force", pair(2)?)?;
        d.set_item("elbow_force", pair(4)?)?;
        d.set_item("kinetic_torque", pair(6)?)?;
        d.set_item("constraint_torque", pair(8)?)?;
    }
    let sw = PyDict::new(py);
    sw.set_item(
        "t",
        PyArray1::from_vec(py, c.switches.iter().map(|s| s.t).collect()),
    )?;
    sw.set_item(
        "joint",
        PyArray1::from_vec(
            py,
            c.switches
                .iter()
                .map(|s| s.joint.index() as i8)
                .collect::<Vec<i8>>(),
        ),
    )?;
    sw.set_item(
        "from_mode",
        PyArray1::from_vec(
            py,
            c.switches
                .iter()
                .map(|s| mode_code(s.from))
                .collect::<Vec<i8>>(),
        ),
    )?;
    sw.set_item(
        "to_mode",
        PyArray1::from_vec(
            py,
            c.switches
                .iter()
                .map(|s| mode_code(s.to))
                .collect::<Vec<i8>>(),
        ),
    )?;
    d.set_item("switches", ode_result(sw)?)?;
    let rep = c.report;
    d.set_item("n_switches", (rep.switches[0], rep.switches[1]))?;
    d.set_item("final_mode", (rep.mode[0].name(), rep.mode[1].name()))?;
    d.set_item("segments", rep.segments)?;
    d.set_item("nfev", rep.stats.n_eval)?;
    d.set_item("njev", 0)?;
    d.set_item("nlu", 0)?;
    d.set_item("n_accepted", rep.stats.n_accept)?;
    d.set_item("n_rejected", rep.stats.n_reject)?;
    d.set_item("status", 0)?;
    d.set_item(
        "message",
        "The solver successfully reached the end of the integration interval.",
    )?;
    d.set_item("success", true)?;
    d.set_item("method", r.method)?;
    d.set_item("velocities", r.velocities)?;
    ode_result(d)
}

/// The automaton's options from a parsed method (adaptive only).
pub fn options(m: Method, max_switches: u64) -> PyResult<Options> {
    let (method, o) = match m {
        Method::Dopri5(o) => (dh::Method::Dopri5, o),
        Method::Dop853(o) => (dh::Method::Dop853, o),
        Method::Rk4(_) | Method::Gauss(..) => {
            return Err(value_error(format!(
                "joint friction and drives need an adaptive method (method=\"dopri5\" or \"dop853\"), not {}",
                m.name()
            )))
        }
    };
    Ok(Options {
        method,
        rtol: o.tol.rtol()[0],
        atol: o.tol.atol()[0],
        h_max: o.h_max,
        max_steps: o.max_steps,
        max_switches,
    })
}

/// The model, with the CLI's message for a bad drive.
pub fn hybrid_model(p: &Pendulum, f: Friction, d: Drives) -> PyResult<HybridPendulum> {
    HybridPendulum::new(p, f, d).map_err(drive_error)
}

/// Simulate the double pendulum with joint friction (viscous, Coulomb,
/// stiction) and drives (joint torques, pivot motion): the event-driven
/// stick–slip model of dpend-hybrid that `dpend simulate` runs when a
/// scenario has friction or drives (docs/friction.md).
///
/// A joint is slipping forward (mode 1), backward (−1) or stuck (0). A
/// slipping joint stops when its relative velocity reaches zero; a stuck one
/// breaks loose when its holding torque reaches the breakaway torque; the
/// switching instants are located on the dense output, and a stuck joint's
/// angle and velocity are exactly constant. Joints: the shoulder (link 1
/// against the ground, relative velocity v1 = ω1) and the elbow (link 2
/// against link 1, v2 = ω2 − ω1).
///
/// Arguments:
///     pendulum: a `dpend.Pendulum`.
///     y0: the start, (θ1, θ2, ω1, ω2) (rad, rad/s), or canonical
///         (θ1, θ2, p1, p2) with `velocities=False`.
///     t_end: end time, s (> t0: runs go forward in time).
///     friction: a `dpend.Friction` (default: none).
///     drives: a `dpend.Drives` (default: none).
///     method: "dopri5" (default, alias "RK45") or "dop853" ("DOP853"):
///         the adaptive methods (each mode is integrated by a fresh stepper).
///     rtol, atol: tolerances (default 1e-10 each, as the CLI).
///     dt: report every dt seconds (t0 + k dt, and t_end); or
///     t_eval: times to report (inside [t0, t_end], non-decreasing);
///         neither: every accepted step.
///     velocities: states in (θ, ω) (default) or canonical (θ, p).
///     sensors: also report the joint sensors (angular accelerations,
///         reaction forces, torque split), as the CLI's `--sensors`.
///     h_max: largest step, s (> 0). max_steps: most step attempts (1e8).
///     max_switches: most mode switches in all (1e7).
///     t0: start time, s (default 0; the drives are functions of t).
///
/// Returns an `OdeResult` with `t` (n,), `y` (4, n), `energy` (n,)
/// (mechanical: kinetic in the pivot's frame plus potential, J), and per
/// joint (shoulder row 0, elbow row 1): `mode` (2, n) int8 (1 slipping
/// forward, −1 backward, 0 stuck; `mode_names` maps them to "slip+",
/// "slip-", "stick"; at a switching instant the mode before the switch),
/// `friction_torque` (2, n) (N m: viscous + kinetic while slipping, the
/// holding torque while stuck), `drive_torque` (2, n), `joint_velocity`
/// (2, n) (v1, v2, rad/s); the energy ledger (J, each (n,)):
/// `dissipated_viscous`, `dissipated_coulomb`, `dissipated` (their sum),
/// `work_drive`, `work_pivot`, `work` (their sum), `energy_balance`
/// (energy + dissipated − work, constant to the integrator's accuracy) and
/// `energy_balance_drift` (its largest change); `switches` (an OdeResult of
/// arrays: `t`, `joint` (0 shoulder, 1 elbow), `from_mode`, `to_mode`),
/// `n_switches` (shoulder, elbow), `final_mode` (names), `segments`,
/// `nfev`, `n_accepted`, `n_rejected`, `status` (0), `message`, `success`,
/// `method`. With `sensors=True` also `alpha` (2, n) (θ̈1, θ̈2, rad/s²),
/// `pivot_force` and `elbow_force` (2, n) ((x, y), N, inertial frame: the
/// force of the pivot on link 1 and of link 1 on link 2), `kinetic_torque`
/// and `constraint_torque` (2, n) (the split of `friction_torque`).
///
/// Raises ValueError for bad arguments (naming the argument and its
/// range), dpend.IntegrationError (with `.t`) when the run cannot go on
/// (also when the switching does not settle or exceeds `max_switches`),
/// KeyboardInterrupt on Ctrl-C.
///
/// Example:
///     >>> p = dpend.Pendulum.rods()
///     >>> f = dpend.Friction(shoulder=dpend.JointFriction(0.05, 1.4, 2.0),
///     ...                    elbow=dpend.JointFriction(0.02, 0.3, 0.5))
///     >>> d = dpend.Drives(shoulder=dpend.TorqueDrive.sine(8.0, 0.05))
///     >>> r = dpend.simulate_friction(p, [0, 0, 0, 0], 40.0, friction=f, drives=d, dt=0.01)
///     >>> r.n_switches, r.mode.shape     # the preset paper-stiction-slow
///     ((21, 39), (2, 4001))
#[pyfunction]
#[pyo3(signature = (pendulum, y0, t_end, *, friction=None, drives=None, method="dopri5",
    rtol=None, atol=None, t_eval=None, dt=None, velocities=true, sensors=false, h_max=None,
    max_steps=100_000_000, max_switches=10_000_000, t0=0.0))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_friction<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    y0: &Bound<'py, PyAny>,
    t_end: f64,
    friction: Option<&Bound<'py, PyAny>>,
    drives: Option<&Bound<'py, PyAny>>,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    t_eval: Option<&Bound<'py, PyAny>>,
    dt: Option<f64>,
    velocities: bool,
    sensors: bool,
    h_max: Option<f64>,
    max_steps: i128,
    max_switches: i128,
    t0: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let p = pendulum.inner;
    let max_steps = crate::convert::count("max_steps", max_steps, 1)?;
    let max_switches = crate::convert::count("max_switches", max_switches, 1)?;
    let friction = match friction.filter(|o| !o.is_none()) {
        None => Friction::default(),
        Some(o) => match o.cast::<PyFriction>() {
            Ok(f) => f.get().inner,
            Err(_) => {
                return Err(PyTypeError::new_err(format!(
                    "`friction` must be a dpend.Friction or None, not {}",
                    o.get_type().name()?
                )))
            }
        },
    };
    let drives = match drives.filter(|o| !o.is_none()) {
        None => Drives::default(),
        Some(o) => match o.cast::<PyDrives>() {
            Ok(d) => d.get().inner.clone(),
            Err(_) => {
                return Err(PyTypeError::new_err(format!(
                    "`drives` must be a dpend.Drives or None, not {}",
                    o.get_type().name()?
                )))
            }
        },
    };
    let m = crate::simulate::method(method, rtol, atol, None, h_max, max_steps)?;
    let opts = options(m, max_switches)?;
    finite("t0", t0)?;
    finite("t_end", t_end)?;
    if t_end <= t0 {
        return Err(value_error(format!(
            "`t_end` = {} must be after `t0` = {} (friction runs go forward in time)",
            Num(t_end),
            Num(t0)
        )));
    }
    let (given, canonical) = pendulum.start(py, y0, velocities)?;
    let model = hybrid_model(&p, friction, drives)?;
    let x0 = if velocities {
        HybridPendulum::state([given[0], given[1]], [given[2], given[3]])
    } else {
        model.state_from_canonical(&canonical)
    };
    let output = self::output(py, t_eval, dt, t0, t_end)?;
    let run = FrictionRun {
        x0,
        given: velocities.then_some(given),
        t0,
        t_end,
        output,
        opts,
        method: m.name(),
        velocities,
        sensors,
    };
    friction_run(py, &model, &run)
}

/// The sampling from `t_eval` / `dt`, checked.
fn output(
    py: Python<'_>,
    t_eval: Option<&Bound<'_, PyAny>>,
    dt: Option<f64>,
    t0: f64,
    t_end: f64,
) -> PyResult<Output> {
    let out = crate::simulate::output(py, t_eval, dt, t_end - t0)?;
    // The stick-slip driver runs forward only: say so for `t_eval` here.
    if let Output::At(ts) = &out {
        for (i, &t) in ts.iter().enumerate() {
            if !(t >= t0 && t <= t_end) {
                return Err(value_error(format!(
                    "invalid `t_eval` value {}: must lie inside [t0, t_end] = [{}, {}]",
                    Num(t),
                    Num(t0),
                    Num(t_end)
                )));
            }
            if i > 0 && t < ts[i - 1] {
                return Err(value_error(format!(
                    "invalid `t_eval` value {} after {}: the times must not decrease",
                    Num(t),
                    Num(ts[i - 1])
                )));
            }
        }
    }
    Ok(out)
}
