//! The analyses of `dpend-analysis` for Python: Poincaré sections and
//! fixed-energy maps, Lyapunov exponents (Benettin, the paper's separation
//! fit, the whole spectrum), classification, power spectra, and the
//! linearization about the equilibria with the linear model's error, the
//! chaos indicators (MEGNO, FLI, SALI, GALI, the 0–1 test) and periodic
//! orbits (Newton shooting, searches, continuation in energy).
//!
//! Each binding converts its arguments (the CLI's names and defaults),
//! runs the crate's function through [`crate::run::interruptible`] (off
//! the GIL, Ctrl-C stops it) and returns a dict of NumPy arrays and
//! numbers, which `python/dpend/_analysis.py` wraps in a result class with
//! attribute access.

pub mod classify;
pub mod common;
pub mod indicators;
pub mod linearize;
pub mod lyapunov;
pub mod orbits;
pub mod poincare;

use pyo3::prelude::*;

/// Add the analysis functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(poincare::poincare, m)?)?;
    m.add_function(wrap_pyfunction!(poincare::poincare_map, m)?)?;
    m.add_function(wrap_pyfunction!(poincare::energy_seed, m)?)?;
    m.add_function(wrap_pyfunction!(lyapunov::lyapunov, m)?)?;
    m.add_function(wrap_pyfunction!(classify::classify, m)?)?;
    m.add_function(wrap_pyfunction!(classify::power_spectrum, m)?)?;
    m.add_function(wrap_pyfunction!(linearize::linearize, m)?)?;
    m.add_function(wrap_pyfunction!(linearize::jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(linearize::linearization_error, m)?)?;
    m.add_function(wrap_pyfunction!(indicators::indicators, m)?)?;
    m.add_function(wrap_pyfunction!(indicators::zero_one_test, m)?)?;
    m.add_function(wrap_pyfunction!(orbits::periodic_orbit, m)?)?;
    m.add_function(wrap_pyfunction!(orbits::search_periodic_orbits, m)?)?;
    m.add_function(wrap_pyfunction!(orbits::continue_orbit, m)?)?;
    m.add_function(wrap_pyfunction!(orbits::periodic_orbit_flow, m)?)?;
    m.add_function(wrap_pyfunction!(orbits::near_return_orbits, m)?)?;
    Ok(())
}
