"""dpend: the double pendulum, simulated correctly and fast.

The numerical engine is Rust (the dpend crates); this package gives it to
Python with NumPy float64 arrays and SciPy's conventions:

    >>> import dpend
    >>> p = dpend.Pendulum.point_masses(m1=1, m2=1, l1=1, l2=1, g=9.81)
    >>> sol = dpend.simulate(p, [2.0, 2.5, 0.0, 0.0], 10.0, dt=0.01)
    >>> sol.y.shape                      # (θ1, θ2, ω1, ω2) by rows
    (4, 1001)

States are (θ1, θ2, ω1, ω2) in rad and rad/s (θ from the downward vertical,
θ2 absolute) unless a function says otherwise or takes `velocities=False`
(then canonical (θ1, θ2, p1, p2), p in kg m²/s). Units are SI throughout.

Long calls release the GIL, use every core (rayon) and stop on Ctrl-C
(KeyboardInterrupt) within a fraction of a second. Bad arguments raise
ValueError or TypeError naming the argument and its allowed range; a run
that cannot go on raises dpend.IntegrationError (a RuntimeError) with the
time `t` it reached.
"""

from __future__ import annotations

import inspect as _inspect

# NumPy first: the native module's arrays need its C API, and importing it
# here (not lazily at the first call) keeps a Ctrl-C during that import
# away from the native code.
import numpy as _np  # noqa: F401

from . import _native
from ._native import IntegrationError, Pendulum, Preset, preset, presets
from ._native import Drives, Friction, JointFriction, PivotMotion, TorqueDrive, simulate_friction
from ._native import Scenario, load_scenario
from ._native import RigParams, load_params
from ._analysis import __all__ as _analysis_all
from ._analysis import _Result
from ._analysis import (
    EQUILIBRIA,
    Classification,
    FlowOrbit,
    IndicatorResult,
    NearReturnSearch,
    OrbitFamily,
    PeriodicOrbit,
    ZeroOneResult,
    continue_orbit,
    indicators,
    near_return_orbits,
    periodic_orbit,
    periodic_orbit_flow,
    search_periodic_orbits,
    zero_one_test,
    Linearization,
    LinearizationError,
    LyapunovResult,
    PoincareMap,
    PoincareResult,
    PowerSpectrum,
    classify,
    energy_seed,
    jacobian,
    linearization_error,
    linearize,
    linearize_all,
    linerr,
    lyapunov,
    poincare,
    poincare_map,
    power_spectrum,
)
from . import dask  # dpend.dask.map; dask itself is imported when that is called
from ._map import MapResult

__version__: str = _native.__version__

__all__ = [
    "Drives",
    "Friction",
    "JointFriction",
    "PivotMotion",
    "RigParams",
    "Scenario",
    "TorqueDrive",
    "load_params",
    "load_scenario",
    "simulate_friction",
    "IntegrationError",
    "MapResult",
    "OdeResult",
    "Pendulum",
    "Preset",
    "preset",
    "presets",
    "simulate",
] + _analysis_all


class OdeResult(_Result):
    """The result of `dpend.simulate`, as SciPy's `solve_ivp` returns it.

    A dict whose keys are also attributes: `t` (n,), `y` (4, n),
    `t_events`, `y_events`, `nfev`, `njev`, `nlu`, `status`, `message`,
    `success`, and dpend's `energy` (n,), `energy_drift`, `n_accepted`,
    `n_rejected`, `method`, `velocities`.

    Example:
        >>> sol = dpend.simulate(dpend.Pendulum.point_masses(), [1.0, 0.0, 0.0, 0.0], 1.0, dt=0.5)
        >>> sol.t.tolist(), sol.success, sol["status"]
        ([0.0, 0.5, 1.0], True, 0)
    """


def simulate(pendulum, y0, t_end, **options) -> OdeResult:
    return OdeResult(_native.simulate(pendulum, y0, t_end, **options))


simulate.__doc__ = _native.simulate.__doc__
simulate.__wrapped__ = _native.simulate  # type: ignore[attr-defined]
simulate.__signature__ = _inspect.signature(_native.simulate)  # type: ignore[attr-defined]


# `dpend.map` is bound here but kept out of __all__: `from dpend import *`
# would shadow the builtin `map`.
from ._map import map  # noqa: E402,A001
