//! `dpend._native`: the dpend Python package's native module (PyO3).
//!
//! The numerical work is the dpend crates'; this crate converts arguments
//! (NumPy float64 arrays in and out), calls, and turns errors into Python
//! exceptions. The public Python API is `python/dpend/__init__.py`, which
//! re-exports what is here (and adds `OdeResult` and `dpend.dask`).

mod analysis;
mod convert;
mod error;
mod hybrid;
mod map;
mod model;
mod rig;
mod run;
mod scenario;
mod simulate;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("IntegrationError", py.get_type::<error::IntegrationError>())?;
    m.add_class::<model::PyPendulum>()?;
    m.add_class::<model::PyPreset>()?;
    m.add_function(wrap_pyfunction!(model::preset, m)?)?;
    m.add_function(wrap_pyfunction!(model::presets, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_class::<hybrid::PyJointFriction>()?;
    m.add_class::<hybrid::PyFriction>()?;
    m.add_class::<hybrid::PyTorqueDrive>()?;
    m.add_class::<hybrid::PyPivotMotion>()?;
    m.add_class::<hybrid::PyDrives>()?;
    m.add_function(wrap_pyfunction!(hybrid::simulate_friction, m)?)?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_function(wrap_pyfunction!(scenario::load_scenario, m)?)?;
    m.add_class::<rig::PyRigParams>()?;
    m.add_function(wrap_pyfunction!(rig::load_params, m)?)?;
    analysis::register(m)?;
    m.add_function(wrap_pyfunction!(map::map, m)?)?;
    m.add_function(wrap_pyfunction!(map::npy_sha256, m)?)?;
    Ok(())
}
