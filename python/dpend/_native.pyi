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

# --- analyses (dpend._analysis wraps the dicts in result classes) -------------

_Direction = Literal["rising", "falling", "both"]
_Coord = Literal["theta1", "theta2", "omega1", "omega2", "p1", "p2"]
_Adaptive = Literal["dop853", "DOP853", "dopri5", "RK45", "rk45"]
_Equilibrium = Literal["down-down", "down-up", "up-down", "up-up"]

def poincare(pendulum: Pendulum, y0: ArrayLike, t_end: float = 1000.0, *, section: str = "theta2",
             value: float | None = None, direction: _Direction = "rising", modulo: bool = True,
             projection: Sequence[str] | str | None = None, wrap: bool = True,
             max_crossings: int | None = None, method: _Adaptive = "dop853", rtol: float | None = None,
             atol: float | None = None, h_max: float | None = None, max_steps: int = 100_000_000,
             velocities: bool = True) -> dict[str, Any]: ...
def poincare_map(pendulum: Pendulum, energy: float, *, seed_angle: tuple[float, float, int] | None = None,
                 seed_omega: tuple[float, float, int] | None = None, seeds: ArrayLike | None = None,
                 t_end: float = 10_000.0, max_crossings: int = 500, section: str = "theta2",
                 value: float | None = None, direction: _Direction = "rising", modulo: bool = True,
                 projection: Sequence[str] | str | None = None, wrap: bool = True,
                 method: _Adaptive = "dop853", rtol: float | None = None, atol: float | None = None,
                 h_max: float | None = None, max_steps: int = 100_000_000,
                 velocities: bool = True) -> dict[str, Any]: ...
def energy_seed(pendulum: Pendulum, energy: float, angle: float, omega: float, *, section: str = "theta2",
                value: float | None = None, direction: _Direction = "rising",
                velocities: bool = True) -> F64 | None: ...
def lyapunov(pendulum: Pendulum, y0: ArrayLike, t_end: float | None = None, *,
             estimator: Literal["benettin", "separation", "spectrum"] = "benettin",
             method: _Adaptive = "dop853", rtol: float | None = None, atol: float | None = None,
             h_max: float | None = None, max_steps: int = 100_000_000, transient: float | None = None,
             tau: float | None = None, segments: int | None = None, d0: float | None = None,
             direction: ArrayLike | None = None, dt: float | None = None,
             fit: tuple[float, float] | None = None, skip: float | None = None,
             margin: float | None = None, parallel: bool | None = None,
             velocities: bool = True) -> dict[str, Any]: ...
def classify(pendulum: Pendulum, y0: ArrayLike, t_end: float = 500.0, *, dt: float = 0.02,
             lyapunov_threshold: float = 0.02, section: str = "theta2", value: float | None = None,
             direction: _Direction = "rising", modulo: bool = True,
             projection: Sequence[str] | str | None = None, wrap: bool = True,
             method: _Adaptive = "dop853", rtol: float | None = None, atol: float | None = None,
             h_max: float | None = None, max_steps: int = 100_000_000,
             velocities: bool = True) -> dict[str, Any]: ...
def power_spectrum(x: ArrayLike, dt: float, *, peaks: int = 5, lines: int = 10) -> dict[str, Any]: ...
def linearize(pendulum: Pendulum, about: _Equilibrium = "down-down", *,
              coordinates: Literal["absolute", "joint"] = "absolute", elbow_first: bool = False,
              input: Literal["none", "shoulder", "elbow", "both"] = "none") -> dict[str, Any]: ...
def jacobian(pendulum: Pendulum, x: ArrayLike, *, coordinates: Literal["absolute", "joint"] = "absolute",
             elbow_first: bool = False) -> F64: ...
def linearization_error(pendulum: Pendulum, deflections: ArrayLike | None = None, *, degrees: bool = False,
                        joint: Literal["shoulder", "elbow"] = "shoulder", about: _Equilibrium = "down-down",
                        t_end: float = 10.0, dt: float = 0.01, tol: float = 1e-12) -> dict[str, Any]: ...
