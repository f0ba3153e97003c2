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

from . import _native
from ._native import IntegrationError, Pendulum, Preset, preset, presets
from . import dask  # dpend.dask.map; dask itself is imported when that is called
from ._map import MapResult

__version__: str = _native.__version__

__all__ = [
    "IntegrationError",
    "MapResult",
    "OdeResult",
    "Pendulum",
    "Preset",
    "preset",
    "presets",
    "simulate",
]


class OdeResult(dict):
    """The result of `dpend.simulate`, as SciPy's `solve_ivp` returns it.

    A dict whose keys are also attributes: `t` (n,), `y` (4, n),
    `t_events`, `y_events`, `nfev`, `njev`, `nlu`, `status`, `message`,
    `success`, and dpend's `energy` (n,), `energy_drift`, `n_accepted`,
    `n_rejected`, `method`, `velocities`.
    """

    def __getattr__(self, name: str):
        try:
            return self[name]
        except KeyError as e:
            raise AttributeError(name) from e

    def __setattr__(self, name: str, value) -> None:
        self[name] = value

    def __dir__(self):
        return list(self.keys())

    def __repr__(self) -> str:
        if not self:
            return self.__class__.__name__ + "()"
        width = max(map(len, self.keys())) + 1
        return "\n".join(f"{k.rjust(width)}: {v!r}" for k, v in self.items())


def simulate(pendulum, y0, t_end, **options) -> OdeResult:
    return OdeResult(_native.simulate(pendulum, y0, t_end, **options))


simulate.__doc__ = _native.simulate.__doc__
simulate.__wrapped__ = _native.simulate  # type: ignore[attr-defined]


# `dpend.map` is served by the module's __getattr__, not bound as a global:
# the code of this module (OdeResult.__repr__) calls the builtin `map`. For
# the same reason it is not in __all__ (`from dpend import *` would shadow
# the builtin).
def __getattr__(name: str):
    if name == "map":
        from ._map import map

        return map
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | {"map"})
