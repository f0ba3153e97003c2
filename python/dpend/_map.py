"""`dpend.map`: maps over a grid of starts or model parameters."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _native

__all__ = ["MapResult", "map"]


class MapResult:
    """The result of `dpend.map` (and `dpend.dask.map`).

    Attributes:
        values: NumPy float64 array, the map: shape (ny, nx) for `flip`
            (s), `ftle` (1/s) and `energy-error`; (ny, nx, 4) for `final`
            (canonical θ1, θ2 in rad, p1, p2 in kg m²/s); (ny, nx, 3) for
            `work` (accepted steps, rejected attempts, right-hand-side
            evaluations); (ny, nx, K, 2) for `poincare` (the first K
            crossings of each orbit, x then y coordinate, NaN after the
            last one). Row r is `y[r]`, column c is `x[c]`. Bit for bit the
            array `dpend map` writes to its .npy file.
        x: the column axis' values (nx,), SI units (rad for angles).
        y: the row axis' values (ny,): the computed rows only for a shard.
        meta: dict, the content of `dpend map`'s JSON side file (axes,
            pendulum, start, method, units, `npy_sha256` of the .npy file).
        kind: the map's kind (`meta["kind"]`).

    Example:
        >>> r = dpend.map("flip", x=("theta1", -3, 3, 64), y=("theta2", -3, 3, 64), t_end=5)
        >>> r.values.shape, r.meta["unit"]
        ((64, 64), 's')
    """

    __slots__ = ("values", "x", "y", "meta")

    def __init__(self, values: np.ndarray, x: np.ndarray, y: np.ndarray, meta: dict[str, Any]):
        self.values = values
        self.x = x
        self.y = y
        self.meta = meta

    @property
    def kind(self) -> str:
        return self.meta["kind"]

    @property
    def shape(self) -> tuple[int, ...]:
        """`values.shape`."""
        return self.values.shape

    def __repr__(self) -> str:
        ax = self.meta["x"], self.meta["y"]
        return (
            f"MapResult(kind={self.kind!r}, shape={self.values.shape}, "
            f"x={ax[0]['name']} [{ax[0]['from']}, {ax[0]['to']}] ({ax[0]['unit']}), "
            f"y={ax[1]['name']} [{ax[1]['from']}, {ax[1]['to']}] ({ax[1]['unit']}), "
            f"rows={tuple(self.meta['rows'])})"
        )

    def __array__(self, dtype=None, copy=None):
        """`numpy.asarray(result)` is `result.values`."""
        if dtype is None or np.dtype(dtype) == self.values.dtype:
            return self.values.copy() if copy else self.values
        return self.values.astype(dtype)

    def __eq__(self, other: object) -> bool:
        """Bit-identical values (NaN equal to NaN), axes and metadata."""
        if not isinstance(other, MapResult):
            return NotImplemented
        return (
            self.meta == other.meta
            and self.values.shape == other.values.shape
            and self.values.tobytes() == other.values.tobytes()
            and self.x.tobytes() == other.x.tobytes()
            and self.y.tobytes() == other.y.tobytes()
        )

    __hash__ = None  # type: ignore[assignment]


def map(kind: str, x=("theta1", -3.14, 3.14, 512), y=("theta2", -3.14, 3.14, 512), **options) -> MapResult:
    return _wrap(_native.map(kind, x, y, **options))


def _wrap(d: dict) -> MapResult:
    return MapResult(d["values"], d["x"], d["y"], d["meta"])


map.__doc__ = """A map over a grid of starts or model parameters: one integration per
grid point, in parallel (SIMD lanes, every core), the GIL released;
Ctrl-C stops it (KeyboardInterrupt) within a fraction of a second.

The same computation as `dpend map KIND --x ... --y ... -o FILE.npy`,
bit for bit: `result.values` equals `numpy.load(FILE.npy)` and
`result.meta` the JSON side file, for the same arguments.

Args:
    kind: what each grid point reports:
        "flip": time until |θ1| or |θ2| first exceeds π, s (t_end if never);
        "ftle": finite-time Lyapunov exponent over [0, t_end], 1/s;
        "energy-error": relative energy error |H(T) − H(0)|/|H(0)| at t_end;
        "final": canonical state (θ1, θ2, p1, p2) at t_end, shape (ny, nx, 4);
        "work": accepted steps, rejected attempts, evaluations, (ny, nx, 3);
        "megno": the mean MEGNO <Y> at t_end (about 2 regular, 0 near a
            stable periodic orbit, λ1 t_end / 2 chaotic); "fli": the fast
            Lyapunov indicator sup ln |v|; "sali": SALI at t_end; "gali":
            GALI_k at t_end (k = 2, 3 or 4); SALI and GALI at least 1e-16.
            The tangent flow on RK4 lanes (docs/indicators.md, "Maps");
        "poincare": fixed-energy Poincaré map, seeds on the section at
            `energy`, the first `crossings` crossings, (ny, nx, K, 2).
    x: the column axis, (NAME, FROM, TO, N): NAME one of theta1, theta2,
        omega1, omega2, m1, m2, l1, l2, g; N values from FROM to TO, ends
        included, 1 <= N <= 65536 (angles in rad, degrees with degrees=True).
        Default ("theta1", -3.14, 3.14, 512).
    y: the row axis, as `x`. Default ("theta2", -3.14, 3.14, 512).

Keyword options (the CLI's flags; all optional):
    pendulum: a dpend.Pendulum (a rig's too: dpend.Pendulum.rig(...) or
        dpend.load_params(path).pendulum, as `dpend map --params FILE`
        without the rig's friction, which a map does not use), or the
        model by parameters:
    model: "point-mass" (default), "rods" or "rigid"; m1, m2 (kg, > 0,
        default 1), l1, l2 (m, > 0, default 1), g (m/s², >= 0, default
        9.81), c1, c2, i1, i2 (rigid links: centres of mass, m, and
        inertias about them, kg m²).
    preset: a named scenario (dpend.presets()); config: a scenario file
        (TOML). The other options override them.
    theta1, theta2 (rad): the start's angles where no axis sets them
        (then required, unless a preset or config gives them); omega1,
        omega2 (rad/s, default 0) or p1, p2 (kg m²/s): its velocities or
        momenta; every grid point starts there but for the axes' values.
        degrees: read angles (and angular velocities) in degrees.
    method: "rk4" (default), "gauss4" ("gl4") or "dopri5";
        step: the fixed step of rk4 and gauss4, s (default 0.01);
        rtol, atol: the tolerances of dopri5 (default 1e-9 each).
    t_end: end time, s (default 10; 1000 for poincare).
    d0: initial separation of the twin trajectory (ftle), in (0, 1),
        default 1e-8; renorm: steps between renormalisations (of the
        twin, or of the deviation vectors for megno, fli, sali, gali),
        default 10; k: GALI_k's k (gali), 2 (default), 3 or 4.
    energy: the energy of every seed, J (poincare, required);
        crossings: crossings recorded per orbit, 1..=100000 (default 200);
        section: ("theta2", 0.0) (default) or ("theta1", VALUE), crossed
        modulo 2π; direction: "rising" (default) or "falling".
    shard: (K, N), 1-based: compute only part K of N, a block of rows
        (`dpend map --shard K/N`); the parts stacked with numpy.concatenate
        are the whole map. dpend.dask.map distributes the parts.

Returns:
    A dpend.MapResult: `values`, `x`, `y`, `meta`.

Raises:
    ValueError / TypeError for a bad argument, naming it (the CLI's
    messages): an axis with N = 0 or over 65536, a grid whose values
    would take more than 1 GiB in memory (use `shard`, or `dpend map`),
    an option that does not apply to `kind`, a DPEND_SIMD environment
    variable other than auto, avx512, avx2 or baseline, ...
    KeyboardInterrupt on Ctrl-C.

The lanes run on the widest vectors the CPU has (AVX-512, else AVX2);
DPEND_SIMD=avx2 or baseline caps them (read at the process's first map):
the speed changes, never the bits.

Example:
    >>> r = dpend.map("flip", x=("theta1", -3, 3, 200), y=("theta2", -3, 3, 200), t_end=10)
    >>> r.values.shape
    (200, 200)
    >>> f = dpend.map("final", x=("theta1", 0, 1, 8), y=("g", 1, 20, 4), theta2=0.5, t_end=1)
    >>> f.values.shape                   # (ny, nx, 4): θ1, θ2, p1, p2 at t_end
    (4, 8, 4)
"""
