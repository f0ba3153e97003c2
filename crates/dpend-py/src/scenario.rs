//! Scenario files: `dpend.load_scenario` and `dpend.Scenario`, read and
//! checked by the CLI's own code (`dpend_cli::scenario`,
//! `dpend_cli::simulate::resolve`), so that a file means, and fails, in
//! Python exactly as in `dpend simulate --config FILE`.

use crate::error::value_error;
use crate::hybrid::{
    friction_run, hybrid_model, ode_result, options, FrictionRun, PyDrives, PyFriction,
};
use crate::model::{rig_model, PyPendulum};
use crate::rig::PyRigParams;
use crate::simulate::Method as PyMethod;
use dpend::hybrid::HybridPendulum;
use dpend::ode::{Num, Output};
use dpend_cli::args::{Format, FrictionArgs, ModelArgs, ScenarioArgs, SolverArgs, StateArgs};
use dpend_cli::error::UsageError;
use dpend_cli::scenario::{layered_with, parse_scenario, Method, Sources};
use dpend_cli::simulate::{resolve, RunConfig, SimulateArgs};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The CLI's message as a `ValueError` (without the line break a TOML
/// error ends with).
fn usage(e: UsageError) -> PyErr {
    crate::error::usage(UsageError(e.0.trim_end().to_string()))
}

/// `dpend_cli::simulate::resolve` for a scenario given as text (resolve
/// reads its file from a path): the same layering, then the CLI's own checks
/// (`resolve_layers`).
fn resolve_text(text: &str, name: &str, preset: Option<String>) -> Result<RunConfig, UsageError> {
    let file = parse_scenario(text, name)?;
    let (model, state, solver) = (
        ModelArgs::default(),
        StateArgs::default(),
        SolverArgs::default(),
    );
    let l = layered_with(
        Some(file),
        &Sources {
            preset: &preset,
            config: &None,
            model: &model,
            state: &state,
            solver: &solver,
            params: &None,
            rig: &None,
        },
    )?;
    dpend_cli::simulate::resolve_layers(&l, &FrictionArgs::default())
}

/// `dpend simulate`'s resolution of `--preset`/`--config`.
fn resolve_args(
    config: Option<std::path::PathBuf>,
    preset: Option<String>,
) -> Result<RunConfig, UsageError> {
    let args = SimulateArgs {
        scenario: ScenarioArgs {
            preset,
            config,
            ..ScenarioArgs::default()
        },
        solver: SolverArgs::default(),
        friction: FrictionArgs::default(),
        format: Format::Csv,
        output: None,
        quiet: true,
    };
    resolve(&args)
}

/// A scenario as `dpend simulate` runs it: the pendulum, its start, the end
/// time, the output spacing, the integrator with its options, and the joint
/// friction and drives if any (from a preset, a scenario file, or both:
/// the file overrides the preset).
///
/// Make one with `dpend.load_scenario(path)`, `Scenario.from_toml(text)`
/// or `Scenario.from_preset(name)`; `scenario.simulate()` runs it
/// (`dpend.simulate`, or `dpend.simulate_friction` when it has friction or
/// drives) with the samples of `dpend simulate --config FILE`.
///
/// Attributes: `pendulum`, `y0` (θ1, θ2, ω1, ω2), `y0_canonical`
/// (θ1, θ2, p1, p2), `t_end`, `dt` (s), `method` (name), `rtol`, `atol`,
/// `h_max`, `max_steps` (adaptive methods; else None), `step` (fixed-step
/// methods; else None), `friction` (`dpend.Friction` or None), `drives`
/// (`dpend.Drives` or None), `has_forces`, `preset` (name or None),
/// `warnings` (what the CLI would warn about the start).
///
/// Example:
///     >>> s = dpend.load_scenario("examples/scenario.toml")
///     >>> s.t_end, s.method
///     (25.0, 'dopri5')
///     >>> sol = s.simulate()
#[pyclass(frozen, module = "dpend", name = "Scenario")]
pub struct PyScenario {
    cfg: RunConfig,
}

/// The method's options: `(rtol, atol, step, h_max, max_steps)`, None
/// where they do not apply.
type MethodOpts = (
    Option<f64>,
    Option<f64>,
    Option<f64>,
    Option<f64>,
    Option<u64>,
);

impl PyScenario {
    fn method_opts(&self) -> MethodOpts {
        match self.cfg.method {
            Method::Dopri5(o) | Method::Dop853(o) => (
                Some(o.tol.rtol()[0]),
                Some(o.tol.atol()[0]),
                None,
                o.h_max,
                Some(o.max_steps),
            ),
            Method::Rk4(h) | Method::Gauss(h, _) => (None, None, Some(h), None, None),
        }
    }

    fn given_velocities(&self) -> [f64; 4] {
        let y = &self.cfg.y0;
        match self.cfg.omega0 {
            Some(w) => [y[0], y[1], w[0], w[1]],
            None => self.cfg.pendulum.velocity_state(y),
        }
    }
}

#[pymethods]
impl PyScenario {
    /// A scenario from the TOML text of a scenario file (`name` names it in
    /// the messages); `preset` overrides the file's `preset` key, as
    /// `--preset` does.
    ///
    /// Example:
    ///     >>> s = dpend.Scenario.from_toml('preset = "problem-s"\n[solver]\nt_end = 5.0\n')
    #[staticmethod]
    #[pyo3(signature = (text, *, preset=None, name="<string>"))]
    fn from_toml(text: &str, preset: Option<String>, name: &str) -> PyResult<Self> {
        Ok(Self {
            cfg: resolve_text(text, name, preset).map_err(usage)?,
        })
    }

    /// The scenario of preset `name` alone (`dpend simulate --preset NAME`),
    /// with its friction and drives if it has any.
    ///
    /// Example:
    ///     >>> s = dpend.Scenario.from_preset("paper-stiction-slow")
    ///     >>> s.has_forces
    ///     True
    #[staticmethod]
    fn from_preset(name: String) -> PyResult<Self> {
        Ok(Self {
            cfg: resolve_args(None, Some(name)).map_err(usage)?,
        })
    }

    /// The preset the scenario starts from, if any.
    #[getter]
    fn preset(&self) -> Option<&'static str> {
        self.cfg.preset
    }
    /// The pendulum.
    #[getter]
    fn pendulum(&self) -> PyPendulum {
        PyPendulum {
            inner: self.cfg.pendulum,
            rig: self.cfg.rig.as_ref().map(|r| rig_model(&r.params)),
        }
    }
    /// The lab rig's parameters the model comes from (the file's `[rig]`),
    /// or None.
    #[getter]
    fn rig(&self) -> Option<PyRigParams> {
        self.cfg
            .rig
            .as_ref()
            .map(|r| PyRigParams { inner: r.params })
    }
    /// The start (θ1, θ2, ω1, ω2), rad and rad/s (the velocities as the
    /// file gives them, or from its momenta).
    #[getter]
    fn y0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.given_velocities())
    }
    /// The start, canonical (θ1, θ2, p1, p2).
    #[getter]
    fn y0_canonical<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.cfg.y0)
    }
    /// End time, s.
    #[getter]
    fn t_end(&self) -> f64 {
        self.cfg.t_end
    }
    /// Output spacing, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.cfg.dt
    }
    /// The integrator: "dopri5", "dop853", "rk4", "gauss4" or "gauss6".
    #[getter]
    fn method(&self) -> &'static str {
        self.cfg.method.name()
    }
    /// Relative tolerance (adaptive methods), else None.
    #[getter]
    fn rtol(&self) -> Option<f64> {
        self.method_opts().0
    }
    /// Absolute tolerance (adaptive methods), else None.
    #[getter]
    fn atol(&self) -> Option<f64> {
        self.method_opts().1
    }
    /// The fixed step (rk4, gauss4, gauss6), s, else None.
    #[getter]
    fn step(&self) -> Option<f64> {
        self.method_opts().2
    }
    /// Largest step (adaptive methods), s, or None.
    #[getter]
    fn h_max(&self) -> Option<f64> {
        self.method_opts().3
    }
    /// Most step attempts (adaptive methods), else None.
    #[getter]
    fn max_steps(&self) -> Option<u64> {
        self.method_opts().4
    }
    /// The joint friction, or None for the free pendulum.
    #[getter]
    fn friction(&self) -> Option<PyFriction> {
        self.cfg
            .forces
            .as_ref()
            .map(|f| PyFriction { inner: f.friction })
    }
    /// The drives, or None for the free pendulum.
    #[getter]
    fn drives(&self) -> Option<PyDrives> {
        self.cfg.forces.as_ref().map(|f| PyDrives {
            inner: f.drives.clone(),
        })
    }
    /// True when the scenario has joint friction or drives (it runs through
    /// `dpend.simulate_friction`).
    #[getter]
    fn has_forces(&self) -> bool {
        self.cfg.forces.is_some()
    }
    /// What `dpend simulate` would warn about the start.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.cfg.warnings.clone()
    }

    /// Run the scenario from t = 0 to `t_end`, sampled every `dt`, with its
    /// method and options: the samples of `dpend simulate --config FILE`.
    /// Returns `dpend.simulate`'s OdeResult, or `dpend.simulate_friction`'s
    /// when the scenario has friction or drives (then `sensors=True` adds
    /// the joint sensors). `velocities=False` reports canonical states.
    #[pyo3(signature = (*, velocities=true, sensors=false))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        velocities: bool,
        sensors: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let cfg = &self.cfg;
        let (rtol, atol, step, h_max, max_steps) = self.method_opts();
        let Some(forces) = &cfg.forces else {
            if sensors {
                return Err(value_error(
                    "`sensors` applies only to a scenario with friction or drives",
                ));
            }
            // From the canonical start, as the CLI integrates it; the first
            // sample shows the velocities as given.
            let y0 = PyArray1::from_slice(py, &cfg.y0).into_any();
            let d = crate::simulate::simulate(
                py,
                &self.pendulum(),
                &y0,
                cfg.t_end,
                cfg.method.name(),
                rtol,
                atol,
                step,
                None,
                Some(cfg.dt),
                None,
                false,
                h_max,
                i128::from(max_steps.unwrap_or(100_000_000)),
                0.0,
            )?;
            if velocities {
                let y = d
                    .get_item("y")?
                    .ok_or_else(|| value_error("internal: no `y`"))?
                    .cast_into::<PyArray2<f64>>()?;
                let ro = y.readonly();
                let a = ro.as_array();
                let n = a.shape()[1];
                let rows: Vec<[f64; 4]> = (0..n)
                    .map(|k| {
                        let c = [a[[0, k]], a[[1, k]], a[[2, k]], a[[3, k]]];
                        let mut v = cfg.pendulum.velocity_state(&c);
                        if let (0, Some(w)) = (k, cfg.omega0) {
                            v[2] = w[0];
                            v[3] = w[1];
                        }
                        v
                    })
                    .collect();
                d.set_item("y", crate::convert::columns(py, &rows)?)?;
                d.set_item("velocities", true)?;
            }
            return ode_result(d);
        };
        let pm = match cfg.method {
            Method::Dopri5(o) => PyMethod::Dopri5(o),
            Method::Dop853(o) => PyMethod::Dop853(o),
            Method::Rk4(h) => PyMethod::Rk4(h),
            Method::Gauss(h, k) => PyMethod::Gauss(h, k),
        };
        let opts = options(pm, dpend::hybrid::Options::default().max_switches)?;
        let model = hybrid_model(&cfg.pendulum, forces.friction, forces.drives.clone())?;
        // The CLI's start: the velocities as given, else from the momenta.
        let x0 = match cfg.omega0 {
            Some(w) => HybridPendulum::state([cfg.y0[0], cfg.y0[1]], w),
            None => model.state_from_canonical(&cfg.y0),
        };
        let run = FrictionRun {
            x0,
            given: None,
            t0: 0.0,
            t_end: cfg.t_end,
            output: Output::Every(cfg.dt),
            opts,
            method: cfg.method.name(),
            velocities,
            sensors,
        };
        friction_run(py, &model, &run)
    }

    /// The scenario's settings as a dict (for printing and comparing).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("preset", self.preset())?;
        d.set_item("pendulum", self.pendulum())?;
        d.set_item("y0", self.y0(py))?;
        d.set_item("y0_canonical", self.y0_canonical(py))?;
        d.set_item("t_end", self.t_end())?;
        d.set_item("dt", self.dt())?;
        d.set_item("method", self.method())?;
        d.set_item("rtol", self.rtol())?;
        d.set_item("atol", self.atol())?;
        d.set_item("step", self.step())?;
        d.set_item("h_max", self.h_max())?;
        d.set_item("max_steps", self.max_steps())?;
        d.set_item("friction", self.friction())?;
        d.set_item("drives", self.drives())?;
        d.set_item("rig", self.rig())?;
        Ok(d)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let pendulum = Bound::new(py, self.pendulum())?.repr()?.to_string();
        Ok(format!(
            "<dpend.Scenario{}: {pendulum}, t_end={}, dt={}, {}{}>",
            self.cfg
                .preset
                .map(|p| format!(" (preset {p})"))
                .unwrap_or_default(),
            Num(self.cfg.t_end),
            Num(self.cfg.dt),
            self.cfg.method.name(),
            if self.has_forces() {
                ", with friction/drives"
            } else {
                ""
            }
        ))
    }
}

/// Read the scenario file (TOML, as `dpend simulate --config FILE` reads
/// it: examples/scenario.toml documents every key) at `path`; `preset`
/// overrides the file's `preset` key, as `--preset` does (the file's
/// values still override the preset's).
///
/// Raises ValueError with the CLI's message for an unreadable file, a TOML
/// error (with its line), an unknown key, a bad value, or friction with a
/// fixed-step method.
///
/// Example:
///     >>> s = dpend.load_scenario("examples/scenario.toml")
///     >>> sol = s.simulate()
#[pyfunction]
#[pyo3(signature = (path, *, preset=None))]
pub fn load_scenario(path: std::path::PathBuf, preset: Option<String>) -> PyResult<PyScenario> {
    Ok(PyScenario {
        cfg: resolve_args(Some(path), preset).map_err(usage)?,
    })
}
