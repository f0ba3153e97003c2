//! `dpend.Pendulum` and the presets.

use crate::convert::{columns_or_one, scalar_or_vec, states};
use crate::error::{model, value_error};
use dpend::models::{presets as mp, Link, ModelKind, Pendulum, RigParams, Start};
use dpend::ode::System;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A planar double pendulum of two rigid links, pivot fixed, gravity down.
///
/// Build one with `Pendulum.point_masses(...)` (the paper's model: point
/// bobs on massless rods), `Pendulum.rods(...)` (uniform rods) or
/// `Pendulum.rigid(...)` (general links: centre of mass `c` and inertia `i`
/// about it). Units: kg, m, kg m², m/s².
///
/// States are `(θ1, θ2, ω1, ω2)` (rad, rad/s; θ from the downward
/// vertical, θ2 absolute) by default, or canonical `(θ1, θ2, p1, p2)`
/// (p in kg m²/s) with `velocities=False`. A method taking states accepts
/// one of shape (4,) or many of shape (4, n), as `OdeResult.y` holds them.
///
/// Example:
///     >>> p = dpend.Pendulum.point_masses(m1=1, m2=1, l1=1, l2=1, g=9.81)
///     >>> round(p.energy([0, 0, 0, 0]), 6)
///     -29.43
#[pyclass(frozen, module = "dpend", name = "Pendulum", eq)]
#[derive(Clone, Copy, PartialEq)]
pub struct PyPendulum {
    /// The Rust model.
    pub inner: Pendulum,
    /// The rig's parameters a rig pendulum was built from (friction 0, no
    /// torque limits: the model alone), so that `dpend.map` and pickling
    /// rebuild it bit for bit; None for the other models.
    pub rig: Option<RigParams>,
}

/// A rig's model part: its parameters without friction or torque limits.
pub fn rig_model(r: &RigParams) -> RigParams {
    RigParams {
        b1: 0.0,
        b2: 0.0,
        cf1: 0.0,
        cf2: 0.0,
        tl1: f64::INFINITY,
        tl2: f64::INFINITY,
        ..*r
    }
}

impl From<Pendulum> for PyPendulum {
    fn from(inner: Pendulum) -> Self {
        Self { inner, rig: None }
    }
}

fn to_canonical(p: &Pendulum, y: &[f64; 4], velocities: bool) -> PyResult<[f64; 4]> {
    if velocities {
        p.canonical_from_velocities(*y).map_err(model)
    } else {
        dpend::models::check_canonical(y).map_err(model)?;
        Ok(*y)
    }
}

impl PyPendulum {
    /// The start `y0` of a run, shape (4,): as given (`(θ1, θ2, ω1, ω2)`
    /// when `velocities`, else canonical) and canonical, checked.
    pub fn start(
        &self,
        py: Python<'_>,
        y0: &Bound<'_, PyAny>,
        velocities: bool,
    ) -> PyResult<([f64; 4], [f64; 4])> {
        let what = if velocities {
            "(θ1, θ2, ω1, ω2)"
        } else {
            "(θ1, θ2, p1, p2) (velocities=False)"
        };
        let given = crate::convert::state4(py, y0, "y0", what)?;
        Ok((given, to_canonical(&self.inner, &given, velocities)?))
    }

    /// Canonical states from a (4,) or (4, n) argument.
    pub fn canonical_states(
        &self,
        py: Python<'_>,
        y: &Bound<'_, PyAny>,
        velocities: bool,
    ) -> PyResult<(Vec<[f64; 4]>, bool)> {
        let (v, single) = states(py, y, "y")?;
        let c = v
            .iter()
            .map(|s| to_canonical(&self.inner, s, velocities))
            .collect::<PyResult<Vec<_>>>()?;
        Ok((c, single))
    }
}

#[pymethods]
#[allow(clippy::wrong_self_convention)] // Python's names
impl PyPendulum {
    /// Point masses `m1`, `m2` (kg, > 0) on massless rods `l1`, `l2`
    /// (m, > 0), gravity `g` (m/s², >= 0).
    ///
    /// Example:
    ///     >>> p = dpend.Pendulum.point_masses(m1=2, m2=1, l1=1, l2=2, g=9.81)
    #[staticmethod]
    #[pyo3(signature = (m1=1.0, m2=1.0, l1=1.0, l2=1.0, g=9.81))]
    fn point_masses(m1: f64, m2: f64, l1: f64, l2: f64, g: f64) -> PyResult<Self> {
        Ok(Pendulum::point_masses(m1, m2, l1, l2, g)
            .map_err(model)?
            .into())
    }

    /// Uniform rods of masses `m1`, `m2` (kg, > 0) and lengths `l1`, `l2`
    /// (m, > 0): centre of mass at mid-length, inertia m l²/12; gravity `g`.
    ///
    /// Example:
    ///     >>> p = dpend.Pendulum.rods(m1=1, m2=1, l1=1, l2=1)
    #[staticmethod]
    #[pyo3(signature = (m1=1.0, m2=1.0, l1=1.0, l2=1.0, g=9.81))]
    fn rods(m1: f64, m2: f64, l1: f64, l2: f64, g: f64) -> PyResult<Self> {
        Ok(Pendulum::rods(m1, m2, l1, l2, g).map_err(model)?.into())
    }

    /// A lab rig's parameters, named as in its parameter file (`docs/rig.md`):
    /// masses `m1`, `m2` (kg), lengths `l1`, `l2` (m), centre-of-mass
    /// distances `r1`, `r2` from the joints (m), inertias `I1`, `I2` about the
    /// JOINT axes (kg m²), the motors' rotor inertia `Ir` (kg m², default 0)
    /// and gear ratio `gr` (default 1), gravity `g`. An identified set need
    /// not be a physical rigid body: a negative inertia about a centre of mass
    /// is accepted with a `UserWarning` when the mass matrix stays positive
    /// definite at every angle. Friction and torque limits are not part of
    /// the model: pass `dpend.Friction(..., atan_sharpness=100)` and
    /// `dpend.Drives(..., torque_limit=(tl1, tl2))` to `simulate_friction`,
    /// or read a whole parameter file with `dpend.load_params(path)`.
    ///
    /// Example:
    ///     >>> p = dpend.Pendulum.rig(m1=0.64, m2=0.56, l1=0.2, l2=0.3, r1=0.2, r2=0.32,
    ///     ...                        I1=0.027, I2=0.058, Ir=9.9e-5, gr=6)
    #[staticmethod]
    #[pyo3(signature = (m1, m2, l1, l2, r1, r2, I1, I2, Ir=0.0, gr=1.0, g=9.81))]
    #[allow(clippy::too_many_arguments, non_snake_case)]
    fn rig(
        py: Python<'_>,
        m1: f64,
        m2: f64,
        l1: f64,
        l2: f64,
        r1: f64,
        r2: f64,
        I1: f64,
        I2: f64,
        Ir: f64,
        gr: f64,
        g: f64,
    ) -> PyResult<Self> {
        let rig = rig_model(&RigParams {
            m1,
            m2,
            l1,
            l2,
            r1,
            r2,
            i1: I1,
            i2: I2,
            ir: Ir,
            gr,
            g,
            ..RigParams::dfki_c0()
        });
        let inner = rig.pendulum().map_err(model)?;
        warn_unphysical(py, &inner)?;
        Ok(Self {
            inner,
            rig: Some(rig),
        })
    }

    /// General rigid links: masses `m1`, `m2` (kg, > 0), joint-to-joint
    /// lengths `l1`, `l2` (m, > 0), centres of mass `c1`, `c2` (m from the
    /// link's upper joint; default the link's end, `l`), inertias `i1`, `i2`
    /// about the centres of mass (kg m², >= 0, default 0), gravity `g`.
    ///
    /// Example:
    ///     >>> p = dpend.Pendulum.rigid(m1=1, m2=1, l1=1, l2=1, c1=0.5, c2=0.5, i1=0.1, i2=0.1)
    #[staticmethod]
    #[pyo3(signature = (m1=1.0, m2=1.0, l1=1.0, l2=1.0, c1=None, c2=None, i1=0.0, i2=0.0, g=9.81))]
    #[allow(clippy::too_many_arguments)]
    fn rigid(
        m1: f64,
        m2: f64,
        l1: f64,
        l2: f64,
        c1: Option<f64>,
        c2: Option<f64>,
        i1: f64,
        i2: f64,
        g: f64,
    ) -> PyResult<Self> {
        let a = Link {
            m: m1,
            l: l1,
            c: c1.unwrap_or(l1),
            i: i1,
        };
        let b = Link {
            m: m2,
            l: l2,
            c: c2.unwrap_or(l2),
            i: i2,
        };
        Ok(Pendulum::rigid(a, b, g).map_err(model)?.into())
    }

    /// `"point-mass"`, `"rods"`, `"rigid"` or `"rig"`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind().name()
    }
    /// Mass of link 1, kg.
    #[getter]
    fn m1(&self) -> f64 {
        self.inner.links()[0].m
    }
    /// Mass of link 2, kg.
    #[getter]
    fn m2(&self) -> f64 {
        self.inner.links()[1].m
    }
    /// Length of link 1, m.
    #[getter]
    fn l1(&self) -> f64 {
        self.inner.links()[0].l
    }
    /// Length of link 2, m.
    #[getter]
    fn l2(&self) -> f64 {
        self.inner.links()[1].l
    }
    /// Centre of mass of link 1 from the pivot, m.
    #[getter]
    fn c1(&self) -> f64 {
        self.inner.links()[0].c
    }
    /// Centre of mass of link 2 from the elbow, m.
    #[getter]
    fn c2(&self) -> f64 {
        self.inner.links()[1].c
    }
    /// Inertia of link 1 about its centre of mass, kg m².
    #[getter]
    fn i1(&self) -> f64 {
        self.inner.links()[0].i
    }
    /// Inertia of link 2 about its centre of mass, kg m².
    #[getter]
    fn i2(&self) -> f64 {
        self.inner.links()[1].i
    }
    /// Gravity, m/s².
    #[getter]
    fn g(&self) -> f64 {
        self.inner.g()
    }
    /// The Hamiltonian's coefficients `(J1, J2, K, G1, G2)`:
    /// `T = (J1 ω1² + 2 K cos(θ1−θ2) ω1 ω2 + J2 ω2²)/2`, `V = −G1 cos θ1 − G2 cos θ2`.
    #[getter]
    fn coefficients(&self) -> (f64, f64, f64, f64, f64) {
        let [a, b, c, d, e] = self.inner.coefficients();
        (a, b, c, d, e)
    }

    /// Total energy H = T + V (J) of state(s) `y`: a float for one state
    /// (shape (4,)), an array of n for shape (4, n). `parts=True` returns
    /// `(kinetic, potential, total)`. The potential is zero with both
    /// centres of mass at the pivot's height.
    ///
    /// Example:
    ///     >>> p.energy([0.0, 0.0, 1.0, 0.0])        # (θ1, θ2, ω1, ω2)
    #[pyo3(signature = (y, *, velocities=true, parts=false))]
    fn energy<'py>(
        &self,
        py: Python<'py>,
        y: &Bound<'py, PyAny>,
        velocities: bool,
        parts: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (c, single) = self.canonical_states(py, y, velocities)?;
        let e: Vec<_> = c.iter().map(|s| self.inner.energy(s)).collect();
        let total = scalar_or_vec(py, e.iter().map(|e| e.total).collect(), single)?;
        if !parts {
            return Ok(total);
        }
        let k = scalar_or_vec(py, e.iter().map(|e| e.kinetic).collect(), single)?;
        let v = scalar_or_vec(py, e.iter().map(|e| e.potential).collect(), single)?;
        Ok((k, v, total).into_pyobject(py)?.into_any())
    }

    /// Positions `(x1, y1, x2, y2)` (m) of the elbow (bob 1) and the tip
    /// (bob 2), x to the right and y up from the pivot: shape (4,) or (4, n).
    /// `centres=True` gives the links' centres of mass instead.
    ///
    /// Example:
    ///     >>> x1, y1, x2, y2 = p.positions(sol.y)     # the traces of the bobs
    #[pyo3(signature = (y, *, velocities=true, centres=false))]
    fn positions<'py>(
        &self,
        py: Python<'py>,
        y: &Bound<'py, PyAny>,
        velocities: bool,
        centres: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (c, single) = self.canonical_states(py, y, velocities)?;
        let rows: Vec<[f64; 4]> = c
            .iter()
            .map(|s| {
                let q = self.inner.positions(s);
                let (a, b) = if centres {
                    (q.com1, q.com2)
                } else {
                    (q.elbow, q.tip)
                };
                [a[0], a[1], b[0], b[1]]
            })
            .collect();
        columns_or_one(py, &rows, single)
    }

    /// Canonical states `(θ1, θ2, p1, p2)` from `(θ1, θ2, ω1, ω2)`.
    fn to_canonical<'py>(
        &self,
        py: Python<'py>,
        y: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (c, single) = self.canonical_states(py, y, true)?;
        columns_or_one(py, &c, single)
    }

    /// `(θ1, θ2, ω1, ω2)` from canonical states `(θ1, θ2, p1, p2)`.
    fn to_velocities<'py>(
        &self,
        py: Python<'py>,
        y: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (c, single) = self.canonical_states(py, y, false)?;
        let v: Vec<_> = c.iter().map(|s| self.inner.velocity_state(s)).collect();
        columns_or_one(py, &v, single)
    }

    /// The right-hand side of Hamilton's equations, `d(θ1, θ2, p1, p2)/dt`
    /// at canonical state(s) `y` (time `t` does not enter: no forces).
    ///
    /// Example:
    ///     >>> p.rhs([0.5, 0.0, 0.0, 0.0])
    #[pyo3(signature = (y, t=0.0))]
    fn rhs<'py>(
        &self,
        py: Python<'py>,
        y: &Bound<'py, PyAny>,
        t: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (c, single) = self.canonical_states(py, y, false)?;
        let d: Vec<_> = c.iter().map(|s| self.inner.rhs(t, s)).collect();
        columns_or_one(py, &d, single)
    }

    /// The four equilibria: a list of dicts with `name` (`"down-down"`,
    /// `"down-up"`, `"up-down"`, `"up-up"`, link 1 first), `y` (the state,
    /// `(θ1, θ2, 0, 0)`) and `stable`.
    fn equilibria<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        use std::f64::consts::PI;
        let mut out = Vec::new();
        for (t1, t2) in [(0.0, 0.0), (0.0, PI), (PI, 0.0), (PI, PI)] {
            let y = [t1, t2, 0.0, 0.0];
            let Some(e) = self.inner.near_equilibrium(&y, 1e-9) else {
                continue;
            };
            let d = PyDict::new(py);
            d.set_item("name", e.name())?;
            d.set_item("y", numpy::PyArray1::from_slice(py, &y))?;
            d.set_item("stable", self.inner.is_stable(e))?;
            out.push(d);
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        let [a, b] = self.inner.links();
        let g = self.inner.g();
        match self.inner.kind() {
            ModelKind::PointMass => format!(
                "Pendulum.point_masses(m1={}, m2={}, l1={}, l2={}, g={g})",
                a.m, b.m, a.l, b.l
            ),
            ModelKind::Rods => format!(
                "Pendulum.rods(m1={}, m2={}, l1={}, l2={}, g={g})",
                a.m, b.m, a.l, b.l
            ),
            ModelKind::Rigid => format!(
                "Pendulum.rigid(m1={}, m2={}, l1={}, l2={}, c1={}, c2={}, i1={}, i2={}, g={g})",
                a.m, b.m, a.l, b.l, a.c, b.c, a.i, b.i
            ),
            ModelKind::Rig => {
                let r = self.rig.unwrap_or_else(|| rig_of(&self.inner));
                format!(
                    "Pendulum.rig(m1={}, m2={}, l1={}, l2={}, r1={}, r2={}, I1={}, I2={}, Ir={}, \
                     gr={}, g={g})",
                    r.m1, r.m2, r.l1, r.l2, r.r1, r.r2, r.i1, r.i2, r.ir, r.gr
                )
            }
        }
    }

    /// Pickling (Dask, multiprocessing): rebuilt by the same constructor.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let py = slf.py();
        let p = slf.get().inner;
        let [a, b] = p.links();
        let cls = py.get_type::<PyPendulum>();
        let (f, args) = match p.kind() {
            ModelKind::PointMass => (
                "point_masses",
                (a.m, b.m, a.l, b.l, p.g()).into_pyobject(py)?.into_any(),
            ),
            ModelKind::Rods => (
                "rods",
                (a.m, b.m, a.l, b.l, p.g()).into_pyobject(py)?.into_any(),
            ),
            ModelKind::Rigid => (
                "rigid",
                (a.m, b.m, a.l, b.l, a.c, b.c, a.i, b.i, p.g())
                    .into_pyobject(py)?
                    .into_any(),
            ),
            ModelKind::Rig => {
                let r = slf.get().rig.unwrap_or_else(|| rig_of(&p));
                (
                    "rig",
                    (
                        r.m1, r.m2, r.l1, r.l2, r.r1, r.r2, r.i1, r.i2, r.ir, r.gr, r.g,
                    )
                        .into_pyobject(py)?
                        .into_any(),
                )
            }
        };
        Ok((cls.getattr(f)?, args))
    }
}

/// A named scenario: `pendulum`, the start `y0` (θ1, θ2, ω1, ω2) and
/// `y0_canonical` (θ1, θ2, p1, p2), `t_end` and the output spacing `dt`
/// (s), `name` and `summary`. Made by `dpend.preset(name)`.
///
/// Example:
///     >>> s = dpend.preset("paper-appendix-b-tilted")
///     >>> sol = dpend.simulate(s.pendulum, s.y0, s.t_end, dt=s.dt)
#[pyclass(frozen, module = "dpend", name = "Preset", get_all)]
pub struct PyPreset {
    /// Name.
    name: &'static str,
    /// One line.
    summary: &'static str,
    /// The pendulum.
    pendulum: PyPendulum,
    /// Start, (θ1, θ2, ω1, ω2).
    y0: [f64; 4],
    /// Start, canonical (θ1, θ2, p1, p2).
    y0_canonical: [f64; 4],
    /// End time, s.
    t_end: f64,
    /// Output spacing, s.
    dt: f64,
}

#[pymethods]
impl PyPreset {
    fn __repr__(&self) -> String {
        format!("<dpend.Preset {:?}: {}>", self.name, self.summary)
    }
}

/// The named scenario `name` (see `dpend.presets()`): the paper's runs and
/// the project's reference problems.
///
/// Example:
///     >>> s = dpend.preset("problem-s")
///     >>> sol = dpend.simulate(s.pendulum, s.y0, s.t_end)
#[pyfunction]
pub fn preset(name: &str) -> PyResult<PyPreset> {
    let Some(p) = mp::preset(name) else {
        let names: Vec<_> = mp::PRESETS.iter().map(|p| p.name).collect();
        return Err(value_error(format!(
            "unknown preset `{name}` (one of: {})",
            names.join(", ")
        )));
    };
    let pendulum = p.model.build(p.g).map_err(model)?;
    let y = p.start.canonical(&pendulum).map_err(model)?;
    let v = match p.start {
        Start::Velocities(v) => v,
        Start::Momenta(_) => pendulum.velocity_state(&y),
    };
    Ok(PyPreset {
        name: p.name,
        summary: p.summary,
        pendulum: pendulum.into(),
        y0: v,
        y0_canonical: y,
        t_end: p.t_end,
        dt: p.dt,
    })
}

/// The names of the presets, in order (`dpend.preset(name)` gives one).
///
/// Example:
///     >>> "problem-s" in dpend.presets()
///     True
#[pyfunction]
pub fn presets() -> Vec<&'static str> {
    mp::PRESETS.iter().map(|p| p.name).collect()
}

/// The rig parameters of a rig-kind pendulum (friction-free, no limits).
fn rig_of(p: &Pendulum) -> RigParams {
    let none = dpend::models::Friction::default();
    RigParams::from_pendulum(p, &none).unwrap_or_else(RigParams::dfki_c0)
}

/// A `UserWarning` for each of [`Pendulum::warnings`].
pub fn warn_unphysical(py: Python<'_>, p: &Pendulum) -> PyResult<()> {
    for w in p.warnings() {
        let msg = std::ffi::CString::new(w).unwrap_or_default();
        PyErr::warn(
            py,
            &py.get_type::<pyo3::exceptions::PyUserWarning>(),
            &msg,
            1,
        )?;
    }
    Ok(())
}
