//! `dpend.load_params` and `dpend.RigParams`: a lab rig's parameter file
//! (YAML), read and checked by the CLI's own code
//! (`dpend_cli::scenario::read_params`), so that a file means, and fails,
//! in Python exactly as in `dpend simulate --params FILE`.

use crate::error::{model, usage};
use crate::hybrid::{PyDrives, PyFriction};
use crate::model::{rig_model, warn_unphysical, PyPendulum};
use dpend::models::{Drives, RigParams, RIG_KEYS};
use dpend::ode::Num;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A lab rig's parameters, named as in its parameter file: masses `m1`,
/// `m2` (kg), lengths `l1`, `l2` (m), centre-of-mass distances `r1`, `r2`
/// from the joints (m), inertias `I1`, `I2` about the JOINT axes (kg m²),
/// the motors' rotor inertia `Ir` (kg m²) and gear ratio `gr`, viscous
/// friction `b1`, `b2` (N m s/rad), Coulomb friction `cf1`, `cf2` (N m, in
/// `cf·atan(100 v)`), torque limits `tl1`, `tl2` (N m; `inf`: none) and
/// gravity `g` (m/s²).
///
/// `pendulum` is the model (`Pendulum.rig`), `friction` the rig's friction
/// (the atan law, `Friction(..., atan_sharpness=100)`), `torque_limits`
/// the limits as `Drives(..., torque_limit=...)` takes them, and
/// `drives(...)` drives with those limits: together what `dpend simulate
/// --params FILE` runs. Made by `dpend.load_params(path)`.
///
/// Example:
///     >>> rig = dpend.load_params("data/dfki/model_parameters.yml")
///     >>> rig.gr, rig.torque_limits
///     (6.0, (10.0, 10.0))
///     >>> sol = dpend.simulate_friction(rig.pendulum, [0.5, 0.5, 0, 0], 2.0,
///     ...                               friction=rig.friction, drives=rig.drives("sine:0.5,1"))
#[pyclass(frozen, module = "dpend", name = "RigParams", eq)]
#[derive(Clone, Copy, PartialEq)]
pub struct PyRigParams {
    /// The Rust parameters (checked).
    pub inner: RigParams,
}

#[pymethods]
#[allow(clippy::wrong_self_convention)] // Python's names
impl PyRigParams {
    /// Mass of link 1, kg.
    #[getter]
    fn m1(&self) -> f64 {
        self.inner.m1
    }
    /// Mass of link 2, kg.
    #[getter]
    fn m2(&self) -> f64 {
        self.inner.m2
    }
    /// Length of link 1, m.
    #[getter]
    fn l1(&self) -> f64 {
        self.inner.l1
    }
    /// Length of link 2, m.
    #[getter]
    fn l2(&self) -> f64 {
        self.inner.l2
    }
    /// Centre of mass of link 1 from the shoulder, m.
    #[getter]
    fn r1(&self) -> f64 {
        self.inner.r1
    }
    /// Centre of mass of link 2 from the elbow, m.
    #[getter]
    fn r2(&self) -> f64 {
        self.inner.r2
    }
    /// Inertia of link 1 about the shoulder axis, kg m².
    #[getter(I1)]
    fn i1(&self) -> f64 {
        self.inner.i1
    }
    /// Inertia of link 2 about the elbow axis, kg m².
    #[getter(I2)]
    fn i2(&self) -> f64 {
        self.inner.i2
    }
    /// Rotor inertia of each motor, kg m².
    #[getter(Ir)]
    fn ir(&self) -> f64 {
        self.inner.ir
    }
    /// Gear ratio of the motors.
    #[getter]
    fn gr(&self) -> f64 {
        self.inner.gr
    }
    /// Viscous friction of the shoulder, N m s/rad.
    #[getter]
    fn b1(&self) -> f64 {
        self.inner.b1
    }
    /// Viscous friction of the elbow, N m s/rad.
    #[getter]
    fn b2(&self) -> f64 {
        self.inner.b2
    }
    /// Coulomb friction of the shoulder, N m.
    #[getter]
    fn cf1(&self) -> f64 {
        self.inner.cf1
    }
    /// Coulomb friction of the elbow, N m.
    #[getter]
    fn cf2(&self) -> f64 {
        self.inner.cf2
    }
    /// Torque limit of the shoulder motor, N m (inf: none).
    #[getter]
    fn tl1(&self) -> f64 {
        self.inner.tl1
    }
    /// Torque limit of the elbow motor, N m (inf: none).
    #[getter]
    fn tl2(&self) -> f64 {
        self.inner.tl2
    }
    /// Gravity, m/s².
    #[getter]
    fn g(&self) -> f64 {
        self.inner.g
    }
    /// The rig as a `dpend.Pendulum` (kind "rig": inertias about the joints,
    /// motor rotors; no friction).
    #[getter]
    fn pendulum(&self) -> PyResult<PyPendulum> {
        Ok(PyPendulum {
            inner: self.inner.pendulum().map_err(model)?,
            rig: Some(rig_model(&self.inner)),
        })
    }
    /// The rig's friction: viscous `b` and Coulomb `cf·atan(100 v)` per joint
    /// (`dpend.Friction` with `atan_sharpness=100`).
    #[getter]
    fn friction(&self) -> PyResult<PyFriction> {
        Ok(PyFriction {
            inner: self.inner.friction().map_err(model)?,
        })
    }
    /// The torque limits `(tl1, tl2)`, N m, as `Drives(torque_limit=...)`
    /// takes them.
    #[getter]
    fn torque_limits(&self) -> (f64, f64) {
        (self.inner.tl1, self.inner.tl2)
    }
    /// `dpend.Drives(shoulder, elbow, pivot)` with the rig's torque limits.
    #[pyo3(signature = (shoulder=None, elbow=None, pivot=None))]
    fn drives(
        &self,
        shoulder: Option<&Bound<'_, PyAny>>,
        elbow: Option<&Bound<'_, PyAny>>,
        pivot: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyDrives> {
        let d = PyDrives::build(shoulder, elbow, pivot)?;
        Ok(PyDrives {
            inner: Drives {
                limits: [self.inner.tl1, self.inner.tl2],
                ..d
            },
        })
    }
    /// The parameters as a dict, under the file's keys.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in RIG_KEYS.iter().zip(self.inner.values()) {
            d.set_item(*k, v)?;
        }
        Ok(d)
    }
    fn __repr__(&self) -> String {
        let parts: Vec<String> = RIG_KEYS
            .iter()
            .zip(self.inner.values())
            .map(|(k, v)| format!("{k}={}", Num(v)))
            .collect();
        format!("RigParams({})", parts.join(", "))
    }
}

/// Read a lab rig's parameter file (YAML with the keys m1 m2 l1 l2 r1 r2
/// I1 I2 Ir gr b1 b2 cf1 cf2 tl1 tl2 g): a `dpend.RigParams` with the
/// model (`.pendulum`), friction (`.friction`) and torque limits
/// (`.torque_limits`), checked as `dpend simulate --params FILE` checks
/// it. A negative inertia about a centre of mass (an identified set need not
/// be a physical rigid body) is accepted with a `UserWarning`.
///
/// Raises ValueError naming the file, and the key and its line, for a file
/// that cannot be used.
///
/// Example:
///     >>> rig = dpend.load_params("data/dfki/model_parameters.yml")
///     >>> rig.pendulum.kind
///     'rig'
#[pyfunction]
pub fn load_params(py: Python<'_>, path: std::path::PathBuf) -> PyResult<PyRigParams> {
    let inner = dpend_cli::scenario::read_params(&path).map_err(usage)?;
    let p = inner.pendulum().map_err(model)?;
    warn_unphysical(py, &p)?;
    Ok(PyRigParams { inner })
}
