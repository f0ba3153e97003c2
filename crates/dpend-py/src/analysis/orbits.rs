//! `dpend.periodic_orbit`, `dpend.search_periodic_orbits`,
//! `dpend.continue_orbit`: periodic orbits at a fixed energy by Newton
//! shooting on the return map of the section θ2 = 0 (`dpend orbits`,
//! `docs/orbits.md`).

use super::common::{integrator, matrix, out_state};
use super::poincare::seed_list;
use crate::convert::{finite, positive};
use crate::error::value_error;
use crate::model::PyPendulum;
use crate::run::interruptible;
use dpend::analysis::orbits::{
    continue_orbit as run_continue, find_periodic_orbit, find_periodic_orbit_flow, sample_period,
    search_near_returns, search_periodic_orbits as run_search, Continuation, FlowOptions,
    FlowOrbit, NearReturn, NearReturns, OrbitOptions, PeriodicOrbit,
};
use dpend::ode::Num;
use numpy::{Complex64, PyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// The options shared by the three functions, with the crate's checks.
#[allow(clippy::too_many_arguments)]
fn options(
    returns: i64,
    tol: Option<f64>,
    max_iterations: i64,
    t_max: Option<f64>,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    max_steps: i64,
) -> PyResult<OrbitOptions> {
    let d = OrbitOptions::default();
    if !(1..=1000).contains(&returns) {
        return Err(value_error(format!(
            "invalid `returns` = {returns}: must be an integer in 1..=1000"
        )));
    }
    if !(1..=1000).contains(&max_iterations) {
        return Err(value_error(format!(
            "invalid `max_iterations` = {max_iterations}: must be an integer in 1..=1000"
        )));
    }
    if let Some(t) = tol {
        if !(t > 0.0 && t < 1.0) {
            return Err(value_error(format!(
                "invalid `tol` = {}: must be in (0, 1)",
                Num(t)
            )));
        }
    }
    let t_max = match t_max {
        Some(t) => positive("t_max", t)?,
        None => d.t_max,
    };
    Ok(OrbitOptions {
        returns: returns as usize,
        tol: tol.unwrap_or(d.tol),
        max_iterations: max_iterations as usize,
        t_max,
        integrator: integrator(method, rtol, atol, h_max, max_steps, 1e-12)?,
    })
}

/// `t` (n,) and `y` (4, n) of a trajectory into `d`.
fn put_samples(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    p: &PyPendulum,
    samples: Option<&[(f64, [f64; 4])]>,
    velocities: bool,
) -> PyResult<()> {
    if let Some(s) = samples {
        let t: Vec<f64> = s.iter().map(|x| x.0).collect();
        let y: Vec<[f64; 4]> = s.iter().map(|x| out_state(p, &x.1, velocities)).collect();
        d.set_item("t", PyArray1::from_vec(py, t))?;
        d.set_item("y", crate::convert::columns(py, &y)?)?;
    }
    Ok(())
}

/// Multipliers `(re, im)` as a complex array.
fn complex<'py>(py: Python<'py>, v: &[(f64, f64)]) -> Bound<'py, PyArray1<Complex64>> {
    PyArray1::from_vec(
        py,
        v.iter().map(|(re, im)| Complex64::new(*re, *im)).collect(),
    )
}

/// An orbit as a dict (with its trajectory when given).
fn orbit_dict<'py>(
    py: Python<'py>,
    p: &PyPendulum,
    o: &PeriodicOrbit,
    samples: Option<&[(f64, [f64; 4])]>,
    velocities: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(
        "state",
        PyArray1::from_slice(py, &out_state(p, &o.state, velocities)),
    )?;
    d.set_item("energy", o.energy)?;
    d.set_item("period", o.period)?;
    d.set_item("returns", o.returns)?;
    let pts: Vec<[f64; 2]> = o.section_points.clone();
    d.set_item("section_points", crate::convert::columns(py, &pts)?)?;
    d.set_item("dp", matrix(py, &o.dp, 2)?)?;
    d.set_item("trace", o.dp[0][0] + o.dp[1][1])?;
    d.set_item("monodromy", matrix(py, &o.monodromy, 4)?)?;
    d.set_item("multipliers", complex(py, &o.multipliers))?;
    d.set_item("stability", o.stability.name())?;
    d.set_item("residual", o.residual)?;
    d.set_item("iterations", o.iterations)?;
    d.set_item("velocities", velocities)?;
    put_samples(py, &d, p, samples, velocities)?;
    Ok(d)
}

fn seed_of(seed: (f64, f64)) -> PyResult<[f64; 2]> {
    if !(seed.0.is_finite() && seed.1.is_finite()) {
        return Err(value_error(format!(
            "invalid `seed` = ({}, {}): must be two finite numbers (θ1 rad, ω1 rad/s)",
            Num(seed.0),
            Num(seed.1)
        )));
    }
    Ok([seed.0, seed.1])
}

/// A periodic orbit of energy `energy` near `seed` (`dpend orbits --seed`).
///
/// Newton's method on the return map of the section θ2 = 0 (mod 2π),
/// ω2 > 0, at fixed energy: the unknowns are the section point (θ1, p1)
/// (p2 follows from the energy), the Jacobian the monodromy matrix from
/// the variational equations projected onto the section. A period-k orbit
/// (`returns=k`) is a fixed point of the k-th return. Converged when the
/// return misses the start by less than `tol` in (θ1, p1).
///
/// Arguments:
///     pendulum: a `dpend.Pendulum` (conservative).
///     energy: the orbits' energy, J.
///     seed: (θ1, ω1) on the section, rad and rad/s.
///     returns: returns to the section per period, 1..=1000 (1).
///     tol: Newton's tolerance, in (0, 1) (1e-10).
///     max_iterations: 1..=1000 (40).
///     t_max: longest wait for the returns, s (500).
///     method: "dop853" (default) or "dopri5"; rtol, atol (1e-12 each),
///         h_max, max_steps.
///     dt: spacing of the returned trajectory over one period, s (0.01);
///         None: no trajectory.
///     velocities: `state` and `y` as (θ1, θ2, ω1, ω2) (default) or canonical.
///
/// Returns a `dpend.PeriodicOrbit`: `state` (4,) the start on the section,
/// `energy`, `period` (s), `returns`, `section_points` (2, k) the k
/// section points (θ1, ω1) in time order, `dp` (2, 2) the derivative of
/// the period map on the section in (θ1, p1) and its `trace`, `monodromy`
/// (4, 4), `multipliers` (2,) complex (λ and 1/λ: a unit-modulus pair when
/// elliptic), `stability` ("elliptic", "hyperbolic",
/// "inverse-hyperbolic", "parabolic"), `residual`, `iterations`; with `dt`,
/// `t` (n,) and `y` (4, n) over one period.
///
/// Raises ValueError for bad arguments or a seed the energy does not allow,
/// dpend.IntegrationError when Newton does not converge (the message gives
/// the last residual), KeyboardInterrupt on Ctrl-C.
///
/// Example:
///     >>> p = dpend.Pendulum.point_masses()
///     >>> o = dpend.periodic_orbit(p, -29.3, (0.0, 0.1))    # near the bottom
///     >>> o.period, o.stability                            # ≈ 2π/ω of a normal mode
#[pyfunction]
#[pyo3(signature = (pendulum, energy, seed, *, returns=1, tol=None, max_iterations=40,
    t_max=None, method="dop853", rtol=None, atol=None, h_max=None, max_steps=100_000_000,
    dt=Some(0.01), velocities=true))]
#[allow(clippy::too_many_arguments)]
pub fn periodic_orbit<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    energy: f64,
    seed: (f64, f64),
    returns: i64,
    tol: Option<f64>,
    max_iterations: i64,
    t_max: Option<f64>,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    max_steps: i64,
    dt: Option<f64>,
    velocities: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = *pendulum;
    finite("energy", energy)?;
    let seed = seed_of(seed)?;
    let opts = options(
        returns,
        tol,
        max_iterations,
        t_max,
        method,
        rtol,
        atol,
        h_max,
        max_steps,
    )?;
    let dt = dt.map(|v| positive("dt", v)).transpose()?;
    let (o, samples) = interruptible(
        py,
        move || {
            let o = find_periodic_orbit(&p.inner, energy, seed, &opts)?;
            let s = dt
                .map(|dt| sample_period(p.inner, o.state, o.period, dt, &opts.integrator))
                .transpose()?;
            Ok((o, s))
        },
        crate::error::analysis,
    )?;
    orbit_dict(py, &p, &o, samples.as_deref(), velocities)
}

/// Periodic orbits of energy `energy` from many seeds, each found once
/// (`dpend orbits --seed-angle --seed-omega`).
///
/// Every seed runs `dpend.periodic_orbit` (in parallel); seeds that do not
/// converge are skipped; an orbit found again (the same period to 1e-6
/// relative, its section point within 1e-6 of one of an earlier orbit's k
/// points) is reported once, in the order of the first seed that found it.
///
/// Arguments:
///     pendulum, energy: as `dpend.periodic_orbit`.
///     seeds: (2, S) seeds (θ1, ω1) by rows; or the grid
///     seed_angle, seed_omega: (from, to, n) each (default (−3, 3, 16) and
///         (−6, 6, 16)).
///     returns, tol, max_iterations, t_max, method, rtol, atol, h_max,
///         max_steps, velocities: as `dpend.periodic_orbit` (no trajectory).
///
/// Returns a list of `dpend.PeriodicOrbit` (see `dpend.periodic_orbit`).
///
/// Raises ValueError for bad arguments, KeyboardInterrupt on Ctrl-C.
///
/// Example:
///     >>> p = dpend.Pendulum.point_masses()
///     >>> orbits = dpend.search_periodic_orbits(p, 0.0, seed_angle=(-3, 3, 8), seed_omega=(-6, 6, 8))
///     >>> [(o.period, o.stability) for o in orbits]
#[pyfunction]
#[pyo3(signature = (pendulum, energy, seeds=None, *, seed_angle=None, seed_omega=None,
    returns=1, tol=None, max_iterations=40, t_max=None, method="dop853", rtol=None, atol=None,
    h_max=None, max_steps=100_000_000, velocities=true))]
#[allow(clippy::too_many_arguments)]
pub fn search_periodic_orbits<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    energy: f64,
    seeds: Option<&Bound<'py, PyAny>>,
    seed_angle: Option<&Bound<'py, PyAny>>,
    seed_omega: Option<&Bound<'py, PyAny>>,
    returns: i64,
    tol: Option<f64>,
    max_iterations: i64,
    t_max: Option<f64>,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    max_steps: i64,
    velocities: bool,
) -> PyResult<Bound<'py, PyList>> {
    let p = *pendulum;
    finite("energy", energy)?;
    let list = seed_list(
        py,
        seeds,
        seed_angle,
        seed_omega,
        (-3.0, 3.0, 16),
        (-6.0, 6.0, 16),
    )?;
    let opts = options(
        returns,
        tol,
        max_iterations,
        t_max,
        method,
        rtol,
        atol,
        h_max,
        max_steps,
    )?;
    let found = interruptible(
        py,
        move || run_search(&p.inner, energy, &list, &opts),
        crate::error::analysis,
    )?;
    let out = PyList::empty(py);
    for o in &found {
        out.append(orbit_dict(py, &p, o, None, velocities)?)?;
    }
    Ok(out)
}

/// The family of the orbit near `seed` at `energy`, continued in the
/// energy to `to`, with its bifurcations (`dpend orbits --continue-to`).
///
/// Natural-parameter continuation: each next orbit is seeded by linear
/// extrapolation from the last two and found by Newton; the energy step
/// grows by 1.5 after an easy solve and halves after a failure (a period
/// jump over 20 % or a change of tr DP over 0.25 counts as one). Where tr
/// DP crosses +2 (a tangent or pitchfork bifurcation) or −2 (a period
/// doubling), the crossing is refined by bisection.
///
/// Arguments:
///     pendulum, energy, seed: the start, as `dpend.periodic_orbit`.
///     to: the last energy, J.
///     step: the first energy step, J, > 0 (0.1); max_step (1, >= step).
///     returns, tol, max_iterations, t_max, method, rtol, atol, h_max,
///         max_steps, velocities: as `dpend.periodic_orbit`.
///
/// Returns a `dpend.OrbitFamily`: `energy`, `period`, `trace` (n,) along
/// the family, `stability` (list of n names), `orbits` (list of n
/// `dpend.PeriodicOrbit`), `bifurcations` (list of dicts: `energy`,
/// `multiplier` (+1 or −1), `orbit`), `stopped` (None, or why the family
/// ends before `to`).
///
/// Raises ValueError for bad arguments, dpend.IntegrationError when the
/// first orbit cannot be found, KeyboardInterrupt on Ctrl-C.
///
/// Example:
///     >>> p = dpend.Pendulum.point_masses()
///     >>> f = dpend.continue_orbit(p, -29.3, (0.0, 0.1), to=-25.0)
///     >>> f.energy, f.period
#[pyfunction]
#[pyo3(signature = (pendulum, energy, seed, to, *, step=None, max_step=None, returns=1,
    tol=None, max_iterations=40, t_max=None, method="dop853", rtol=None, atol=None,
    h_max=None, max_steps=100_000_000, velocities=true))]
#[allow(clippy::too_many_arguments)]
pub fn continue_orbit<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    energy: f64,
    seed: (f64, f64),
    to: f64,
    step: Option<f64>,
    max_step: Option<f64>,
    returns: i64,
    tol: Option<f64>,
    max_iterations: i64,
    t_max: Option<f64>,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    max_steps: i64,
    velocities: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = *pendulum;
    finite("energy", energy)?;
    finite("to", to)?;
    let seed = seed_of(seed)?;
    let opts = options(
        returns,
        tol,
        max_iterations,
        t_max,
        method,
        rtol,
        atol,
        h_max,
        max_steps,
    )?;
    let dc = Continuation::to(to);
    let first = step.unwrap_or(dc.step);
    let cont = Continuation {
        step: first,
        max_step: max_step.unwrap_or(dc.max_step.max(first)),
        min_step: dc.min_step.min(first),
        ..dc
    };
    let fam = interruptible(
        py,
        move || {
            let start = find_periodic_orbit(&p.inner, energy, seed, &opts)?;
            run_continue(&p.inner, &start, &cont, &opts)
        },
        |py, e| super::common::analysis_as(py, e, &[]),
    )?;
    let d = PyDict::new(py);
    let col =
        |f: &dyn Fn(&PeriodicOrbit) -> f64| -> Vec<f64> { fam.orbits.iter().map(f).collect() };
    d.set_item("energy", PyArray1::from_vec(py, col(&|o| o.energy)))?;
    d.set_item("period", PyArray1::from_vec(py, col(&|o| o.period)))?;
    d.set_item(
        "trace",
        PyArray1::from_vec(py, col(&|o| o.dp[0][0] + o.dp[1][1])),
    )?;
    let names: Vec<&str> = fam.orbits.iter().map(|o| o.stability.name()).collect();
    d.set_item("stability", names)?;
    let orbits = PyList::empty(py);
    for o in &fam.orbits {
        orbits.append(orbit_dict(py, &p, o, None, velocities)?)?;
    }
    d.set_item("orbits", orbits)?;
    let bif = PyList::empty(py);
    for b in &fam.bifurcations {
        let x = PyDict::new(py);
        x.set_item("energy", b.energy)?;
        x.set_item("multiplier", b.multiplier)?;
        x.set_item("orbit", orbit_dict(py, &p, &b.orbit, None, velocities)?)?;
        bif.append(x)?;
    }
    d.set_item("bifurcations", bif)?;
    d.set_item("stopped", fam.stopped.clone())?;
    d.set_item("to", to)?;
    d.set_item("step", cont.step)?;
    d.set_item("max_step", cont.max_step)?;
    Ok(d)
}

/// The flow-shooting options from the bindings' arguments.
#[allow(clippy::too_many_arguments)]
fn flow_options(
    tol: Option<f64>,
    max_iterations: i64,
    t_max: Option<f64>,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    max_steps: i64,
) -> PyResult<FlowOptions> {
    let o = options(
        1,
        tol,
        max_iterations,
        t_max,
        method,
        rtol,
        atol,
        h_max,
        max_steps,
    )?;
    Ok(FlowOptions {
        tol: o.tol,
        max_iterations: o.max_iterations,
        t_max: o.t_max,
        integrator: o.integrator,
    })
}

/// A flow orbit as a dict (with its trajectory when given).
fn flow_dict<'py>(
    py: Python<'py>,
    p: &PyPendulum,
    o: &FlowOrbit,
    samples: Option<&[(f64, [f64; 4])]>,
    velocities: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(
        "state",
        PyArray1::from_slice(py, &out_state(p, &o.state, velocities)),
    )?;
    d.set_item("energy", o.energy)?;
    d.set_item("period", o.period)?;
    d.set_item("section_returns", o.section_returns)?;
    d.set_item("monodromy", matrix(py, &o.monodromy, 4)?)?;
    d.set_item("eigenvalues", complex(py, &o.eigenvalues))?;
    d.set_item("multipliers", complex(py, &o.multipliers))?;
    d.set_item("trace", o.trace)?;
    d.set_item("stability", o.stability.name())?;
    d.set_item("residual", o.residual)?;
    d.set_item("iterations", o.iterations)?;
    d.set_item("velocities", velocities)?;
    put_samples(py, &d, p, samples, velocities)?;
    Ok(d)
}

/// A periodic orbit near `y0` with a period near `period`, by shooting on
/// the flow: no section needed (`dpend orbits --flow`).
///
/// Gauss–Newton for the start x0 and the period T together on the closing
/// condition φ_T(x0) = x0 (angles modulo 2π), a phase condition (x0 moves
/// orthogonally to the flow at the previous iterate) and the energy
/// H(x0) = E, with the monodromy Φ(T) from the variational equations. It
/// finds orbits that never cross θ2 = 0, which `dpend.periodic_orbit`
/// cannot (the Lyapunov orbits about the down-up equilibrium).
///
/// Arguments:
///     pendulum: a `dpend.Pendulum` (conservative).
///     y0: the start guess, (θ1, θ2, ω1, ω2), or canonical with `velocities=False`.
///     period: the period guess, s, in (0, t_max].
///     energy: the orbit's energy, J (default: the start's).
///     tol: Newton's tolerance on the state, in (0, 1) (1e-10).
///     max_iterations: 1..=1000 (40).
///     t_max: the longest period accepted, s (500).
///     method: "dop853" (default) or "dopri5"; rtol, atol (1e-12 each),
///         h_max, max_steps.
///     dt: spacing of the returned trajectory over one period, s (0.01);
///         None: no trajectory.
///     velocities: the form of `y0`, `state` and `y`.
///
/// Returns a `dpend.FlowOrbit`: `state` (4,), `energy`, `period` (s),
/// `section_returns` (rising crossings of θ2 = 0 per period; 0 for an
/// orbit off the section), `monodromy` (4, 4), `eigenvalues` (4,) complex
/// (largest modulus first: λ, 1, 1, 1/λ), `multipliers` (2,) complex (λ,
/// 1/λ from tr Φ − 2), `trace` (tr Φ − 2), `stability`, `residual`,
/// `iterations`; with `dt`, `t` (n,) and `y` (4, n).
///
/// Raises ValueError for bad arguments, dpend.IntegrationError when Newton
/// does not converge (with the last residual), KeyboardInterrupt on Ctrl-C.
///
/// Example:
///     >>> p = dpend.Pendulum.point_masses()
///     >>> t_lin = 2 * np.pi / np.sqrt((2 - np.sqrt(2)) * 9.81)   # the in-phase mode
///     >>> o = dpend.periodic_orbit_flow(p, [0.01, 0.01 * np.sqrt(2), 0, 0], t_lin)
///     >>> o.period, o.stability
#[pyfunction]
#[pyo3(signature = (pendulum, y0, period, *, energy=None, tol=None, max_iterations=40,
    t_max=None, method="dop853", rtol=None, atol=None, h_max=None, max_steps=100_000_000,
    dt=Some(0.01), velocities=true))]
#[allow(clippy::too_many_arguments)]
pub fn periodic_orbit_flow<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    y0: &Bound<'py, PyAny>,
    period: f64,
    energy: Option<f64>,
    tol: Option<f64>,
    max_iterations: i64,
    t_max: Option<f64>,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    max_steps: i64,
    dt: Option<f64>,
    velocities: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = *pendulum;
    let x0 = super::common::start(py, &p, y0, velocities)?;
    finite("period", period)?;
    if let Some(e) = energy {
        finite("energy", e)?;
    }
    let opts = flow_options(
        tol,
        max_iterations,
        t_max,
        method,
        rtol,
        atol,
        h_max,
        max_steps,
    )?;
    let dt = dt.map(|v| positive("dt", v)).transpose()?;
    let (o, samples) = interruptible(
        py,
        move || {
            let o = find_periodic_orbit_flow(&p.inner, x0, period, energy, &opts)?;
            let s = dt
                .map(|dt| sample_period(p.inner, o.state, o.period, dt, &opts.integrator))
                .transpose()?;
            Ok((o, s))
        },
        |py, e| super::common::analysis_as(py, e, &[("start", "y0")]),
    )?;
    flow_dict(py, &p, &o, samples.as_deref(), velocities)
}

/// Periodic orbits from the near-returns of one long orbit
/// (`dpend orbits --near-returns`).
///
/// The orbit from `y0` is integrated for `duration` s and sampled every
/// `dt`; where it comes back close to an earlier point (a local minimum in
/// the return time of the scaled distance √(Δθ1² + Δθ2² + (Δω1/Ω)² +
/// (Δω2/Ω)²), Ω = √((G1 + G2)/(J1 + J2)), below `threshold`), that point
/// and return time seed `dpend.periodic_orbit_flow` at the long orbit's
/// energy. The `max_seeds` closest near-returns are shot in parallel and
/// each orbit is reported once (the same closed curve from another phase,
/// or traversed n times, is dropped).
///
/// Arguments:
///     pendulum: a `dpend.Pendulum` (conservative).
///     y0: the long orbit's start.
///     duration: its length, s (200); dt: its sample spacing, s (0.01;
///         at most 10⁶ samples).
///     min_period, max_period: the return times considered, s (0.5, 10).
///     threshold: the largest scaled distance, > 0 (0.2).
///     max_seeds: 1..=100000 (64).
///     tol, max_iterations, t_max, method, rtol, atol, h_max, max_steps,
///         velocities: as `dpend.periodic_orbit_flow` (no trajectories).
///
/// Returns a `dpend.NearReturnSearch`: `energy`, `orbits` (list of
/// `dpend.FlowOrbit`), `found_by` (the seed index of each orbit), and the
/// seeds: `seed_t` (s,) the earlier point's time, `seed_period` (s,) the
/// return time, `seed_distance` (s,), `seed_state` (4, s).
///
/// Raises ValueError for bad arguments, dpend.IntegrationError when the
/// long orbit fails, KeyboardInterrupt on Ctrl-C.
///
/// Example:
///     >>> p = dpend.Pendulum.point_masses()
///     >>> r = dpend.near_return_orbits(p, [2.0, 2.5, 0, 0], duration=100.0, max_seeds=8, threshold=0.3)
///     >>> [(o.period, o.stability) for o in r.orbits]
#[pyfunction]
#[pyo3(signature = (pendulum, y0, *, duration=None, dt=None, min_period=None, max_period=None,
    threshold=None, max_seeds=None, tol=None, max_iterations=40, t_max=None, method="dop853",
    rtol=None, atol=None, h_max=None, max_steps=100_000_000, velocities=true))]
#[allow(clippy::too_many_arguments)]
pub fn near_return_orbits<'py>(
    py: Python<'py>,
    pendulum: &PyPendulum,
    y0: &Bound<'py, PyAny>,
    duration: Option<f64>,
    dt: Option<f64>,
    min_period: Option<f64>,
    max_period: Option<f64>,
    threshold: Option<f64>,
    max_seeds: Option<i64>,
    tol: Option<f64>,
    max_iterations: i64,
    t_max: Option<f64>,
    method: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    max_steps: i64,
    velocities: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = *pendulum;
    let x0 = super::common::start(py, &p, y0, velocities)?;
    let opts = flow_options(
        tol,
        max_iterations,
        t_max,
        method,
        rtol,
        atol,
        h_max,
        max_steps,
    )?;
    let d0 = NearReturns::default();
    let max_seeds = match max_seeds {
        Some(m) if (1..=100_000).contains(&m) => m as usize,
        Some(m) => {
            return Err(value_error(format!(
                "invalid `max_seeds` = {m}: must be an integer in 1..=100000"
            )))
        }
        None => d0.max_seeds,
    };
    let nr = NearReturns {
        duration: duration.unwrap_or(d0.duration),
        dt: dt.unwrap_or(d0.dt),
        min_period: min_period.unwrap_or(d0.min_period),
        max_period: max_period.unwrap_or(d0.max_period),
        threshold: threshold.unwrap_or(d0.threshold),
        max_seeds,
    };
    let r = interruptible(
        py,
        move || search_near_returns(&p.inner, x0, &nr, &opts),
        |py, e| super::common::analysis_as(py, e, &[("start", "y0")]),
    )?;
    let d = PyDict::new(py);
    d.set_item("energy", r.energy)?;
    let orbits = PyList::empty(py);
    for o in &r.orbits {
        orbits.append(flow_dict(py, &p, o, None, velocities)?)?;
    }
    d.set_item("orbits", orbits)?;
    d.set_item("found_by", r.found_by.clone())?;
    let col = |f: &dyn Fn(&NearReturn) -> f64| -> Vec<f64> { r.seeds.iter().map(f).collect() };
    d.set_item("seed_t", PyArray1::from_vec(py, col(&|s| s.t)))?;
    d.set_item("seed_period", PyArray1::from_vec(py, col(&|s| s.period)))?;
    d.set_item(
        "seed_distance",
        PyArray1::from_vec(py, col(&|s| s.distance)),
    )?;
    let st: Vec<[f64; 4]> = r
        .seeds
        .iter()
        .map(|s| out_state(&p, &s.state, velocities))
        .collect();
    d.set_item("seed_state", crate::convert::columns(py, &st)?)?;
    d.set_item("duration", nr.duration)?;
    d.set_item("dt", nr.dt)?;
    d.set_item("min_period", nr.min_period)?;
    d.set_item("max_period", nr.max_period)?;
    d.set_item("threshold", nr.threshold)?;
    d.set_item("max_seeds", nr.max_seeds)?;
    Ok(d)
}
