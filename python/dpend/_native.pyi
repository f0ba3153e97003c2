# Type stubs of dpend._native (the Rust module); the docstrings are the
# module's own (help(dpend.simulate)). Sections by topic; append new ones.
from typing import Any, Callable, Literal, Sequence, Union, overload

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
F64 = npt.NDArray[np.float64]

__version__: str

class IntegrationError(RuntimeError):
    t: float | None
    message: str

# --- models -----------------------------------------------------------------

class Pendulum:
    @staticmethod
    def point_masses(m1: float = 1.0, m2: float = 1.0, l1: float = 1.0, l2: float = 1.0, g: float = 9.81) -> Pendulum: ...
    @staticmethod
    def rods(m1: float = 1.0, m2: float = 1.0, l1: float = 1.0, l2: float = 1.0, g: float = 9.81) -> Pendulum: ...
    @staticmethod
    def rigid(m1: float = 1.0, m2: float = 1.0, l1: float = 1.0, l2: float = 1.0, c1: float | None = None,
              c2: float | None = None, i1: float = 0.0, i2: float = 0.0, g: float = 9.81) -> Pendulum: ...
    @property
    def kind(self) -> Literal["point-masses", "rods", "rigid"]: ...
    @property
    def m1(self) -> float: ...
    @property
    def m2(self) -> float: ...
    @property
    def l1(self) -> float: ...
    @property
    def l2(self) -> float: ...
    @property
    def c1(self) -> float: ...
    @property
    def c2(self) -> float: ...
    @property
    def i1(self) -> float: ...
    @property
    def i2(self) -> float: ...
    @property
    def g(self) -> float: ...
    @property
    def coefficients(self) -> tuple[float, float, float, float, float]: ...
    def energy(self, y: ArrayLike, *, velocities: bool = True, parts: bool = False) -> Any: ...
    def positions(self, y: ArrayLike, *, velocities: bool = True, centres: bool = False) -> F64: ...
    def to_canonical(self, y: ArrayLike) -> F64: ...
    def to_velocities(self, y: ArrayLike) -> F64: ...
    def rhs(self, y: ArrayLike, t: float = 0.0) -> F64: ...
    def equilibria(self) -> list[dict[str, Any]]: ...

class Preset:
    name: str
    summary: str
    pendulum: Pendulum
    y0: tuple[float, float, float, float]
    y0_canonical: tuple[float, float, float, float]
    t_end: float
    dt: float

def preset(name: str) -> Preset: ...
def presets() -> list[str]: ...

# --- integration --------------------------------------------------------------

def simulate(pendulum: Pendulum, y0: ArrayLike, t_end: float, *, method: str = "dopri5",
             rtol: float | None = None, atol: float | None = None, step: float | None = None,
             t_eval: ArrayLike | None = None, dt: float | None = None,
             events: Callable[[float, F64], float] | Sequence[Callable[[float, F64], float]] | None = None,
             velocities: bool = True, h_max: float | None = None, max_steps: int = 100_000_000,
             t0: float = 0.0) -> dict[str, Any]: ...

# --- maps (dpend.map wraps this dict into a MapResult; dpend.dask.map) ---------

MapAxis = tuple[str, float, float, int]
MapKind = Literal["flip", "ftle", "energy-error", "energy_error", "final", "work", "poincare"]

def map(kind: MapKind, x: MapAxis | None = None, y: MapAxis | None = None, *,
        pendulum: Pendulum | None = None, preset: str | None = None, config: str | None = None,
        model: Literal["point-mass", "rods", "rigid"] | None = None,
        m1: float | None = None, m2: float | None = None, l1: float | None = None, l2: float | None = None,
        g: float | None = None, c1: float | None = None, c2: float | None = None,
        i1: float | None = None, i2: float | None = None,
        theta1: float | None = None, theta2: float | None = None,
        omega1: float | None = None, omega2: float | None = None,
        p1: float | None = None, p2: float | None = None, degrees: bool = False,
        method: Literal["rk4", "gauss4", "gl4", "dopri5"] | None = None, step: float | None = None,
        rtol: float | None = None, atol: float | None = None, t_end: float | None = None,
        d0: float = 1e-8, renorm: int = 10, energy: float | None = None, crossings: int | None = None,
        section: tuple[str, float] | str | None = None,
        direction: Literal["rising", "falling"] | None = None,
        shard: tuple[int, int] | str | None = None, plan_only: bool = False) -> dict[str, Any]: ...
def npy_sha256(values: F64) -> str: ...
