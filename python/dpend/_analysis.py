"""The analyses' results: dicts whose keys are also attributes (as
`dpend.OdeResult`), one class per kind of result, each documenting its
fields. The work is `dpend._native`'s; these wrappers only wrap."""

from __future__ import annotations

import numpy as np

from . import _native

__all__ = [
    "Classification",
    "EQUILIBRIA",
    "FlowOrbit",
    "IndicatorResult",
    "NearReturnSearch",
    "OrbitFamily",
    "PeriodicOrbit",
    "ZeroOneResult",
    "continue_orbit",
    "indicators",
    "periodic_orbit",
    "periodic_orbit_flow",
    "search_periodic_orbits",
    "zero_one_test",
    "Linearization",
    "LinearizationError",
    "LyapunovResult",
    "PoincareMap",
    "PoincareResult",
    "PowerSpectrum",
    "classify",
    "energy_seed",
    "jacobian",
    "linearization_error",
    "linearize",
    "linearize_all",
    "linerr",
    "lyapunov",
    "near_return_orbits",
    "poincare",
    "poincare_map",
    "power_spectrum",
]

#: The equilibria's names, in the order of `Pendulum.equilibria()`.
EQUILIBRIA = ("down-down", "down-up", "up-down", "up-up")


class _Result(dict):
    """A dict whose keys are also attributes."""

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
        width = max(len(k) for k in self.keys()) + 1
        return "\n".join(f"{k.rjust(width)}: {v!r}" for k, v in self.items())


class PoincareResult(_Result):
    """The crossings of one orbit with a Poincaré section (`dpend.poincare`).

    Fields: `t` (k,) crossing times, s; `y` (4, k) the states there,
    (θ1, θ2, ω1, ω2) or canonical with `velocities=False`; `points` (2, k)
    the projected points (the coordinates named by `projection`); `energy`
    (k,) J; `n_crossings`; the section: `section` (coordinate), `value`,
    `direction`, `modulo`, `projection` (two names), `wrap`; the solver:
    `method`, `rtol`, `atol`, `t_end`, `max_crossings`, `velocities`.
    In a `PoincareMap`'s `orbits` also `seed_index`, `seed` (angle, omega)
    and `y0` (4,).

    Example:
        >>> r = dpend.poincare(dpend.Pendulum.point_masses(), [2.0, 2.5, 0, 0], 200.0)
        >>> theta1, omega1 = r.points
    """


class PoincareMap(_Result):
    """A fixed-energy Poincaré map of many orbits (`dpend.poincare_map`).

    Per crossing (N in all, by orbit then time): `orbit` (N,) the seed's
    index, `t` (N,), `y` (4, N), `points` (2, N), `energy` (N,).
    Per seed given (S): `seeds` (2, S) (angle, omega), `seed_used` (S,)
    bool (inside the energetically allowed region).
    Per orbit run (U): `seed_index` (U,), `y0` (4, U) the starts, `counts`
    (U,) their crossings, and `orbits`, a list of U `PoincareResult`s whose
    arrays are views into the ones above.
    Also `energy_level` (J), `n_crossings`, and the section and solver as
    in `PoincareResult`.

    Example:
        >>> m = dpend.poincare_map(dpend.Pendulum.point_masses(), -10.0, t_end=200.0)
        >>> m.points.shape, len(m.orbits) == m.seed_used.sum()
    """


class LyapunovResult(_Result):
    """Lyapunov exponents (`dpend.lyapunov`); the fields depend on `estimator`.

    benettin: `exponent` (1/s), `uncertainty` (standard error over
    `segments` blocks), `t` (n,) and `history` (n,) the running estimate
    after each renormalisation, `segment_exponents` (segments,),
    `averaging_time`, `transient`, `tau`, `segments`, `d0`, `t_end`.

    separation: `slope` (1/s), `stderr` (of the least-squares slope),
    `intercept`, `fit_from`, `fit_to`, `fit_points`, `t` (n,), `ln_d` (n,),
    `d0`, `dt`, `t_end`.

    spectrum: `exponents` (4,) largest first, `uncertainty` (4,), `sum`,
    `sum_uncertainty`, `t` (n,) and `history` (4, n), `segment_exponents`
    (4, segments), `averaging_time`, `final_state` (4,), `transient`,
    `tau`, `segments`, `parallel`, `t_end`.

    All: `estimator`, `method`, `rtol`, `atol`, `velocities`, `nfev`,
    `n_accepted`, `n_rejected`.

    Example:
        >>> r = dpend.lyapunov(dpend.Pendulum.point_masses(), [2.0, 2.5, 0, 0])
        >>> r.exponent, r.uncertainty
    """


class Classification(_Result):
    """Periodic, quasi-periodic or chaotic (`dpend.classify`).

    Fields: `motion` ("periodic", "quasi-periodic", "chaotic"), `reasons`
    (list of str, one per witness), `lyapunov` (1/s),
    `lyapunov_uncertainty`, `lyapunov_half`, `crossings` (int),
    `occupied_boxes` (boxes of 4×4 and 16×16 grids), `section_dimension`
    (float, or None with fewer than 20 crossings), `spectral_concentration`
    (0–1), `peak_freqs` (k,) Hz, `peak_powers` (k,), and the options
    `t_end`, `dt`, `lyapunov_threshold`, `method`, `rtol`, `atol`.

    Example:
        >>> c = dpend.classify(dpend.Pendulum.point_masses(), [2.0, 2.5, 0, 0])
        >>> c.motion, c.reasons
    """


class PowerSpectrum(_Result):
    """A one-sided power spectrum (`dpend.power_spectrum`).

    Fields: `freq` (m,) Hz, `power` (m,), `df` (Hz), `total`, `peak_freqs`
    (k,) Hz and `peak_powers` (k,) strongest first, `concentration` (0–1).

    Example:
        >>> sol = dpend.simulate(dpend.Pendulum.point_masses(), [0.1, 0.0, 0, 0], 100.0, dt=0.01)
        >>> s = dpend.power_spectrum(sol.y[0], 0.01)
        >>> s.peak_freqs[:2]
    """


class Linearization(_Result):
    """A state-space model about an equilibrium (`dpend.linearize`).

    Fields: `A` (4, 4), `B` (4, m), `C` (4, 4), `D` (4, m) (float64), `W`
    (2, 2) with A = [[0, I], [−W, 0]], `mu` (2,) the eigenvalues of W
    (1/s², largest first), `eigenvalues` (4,) and `eigenvectors` (4, 4)
    (complex; columns) of A, `frequencies` (2,) rad/s and `growth_rates`
    (2,) 1/s (NaN where not applicable), `modes` (list of 2 dicts: `mu`,
    `kind`, `omega`, `growth_rate`, `shape`, `eigenvalues`,
    `eigenvectors`), `stability`, `unstable_directions`,
    `controllability` (None, or a dict `rank`, `controllable`,
    `singular_values`, `condition`, `matrix` (4, 4m) = [B, AB, A²B, A³B]),
    `about`, `state`, `inputs`.

    Example:
        >>> lin = dpend.linearize(dpend.Pendulum.point_masses(), "up-up")
        >>> lin.A, lin.stability
    """


class LinearizationError(_Result):
    """Nonlinear against linear motion from small deflections
    (`dpend.linearization_error`).

    Fields: `deflections` (d,) rad, `t` (n,) s, `nonlinear` and `linear`
    (d, 4, n) (θ1, θ2, ω1, ω2), `angle_error` (d, 2, n) (nonlinear −
    linear, rad), `error` (d, n) its largest absolute value, `max_error`
    (d,), `final_error` (d,), and `about`, `joint`, `t_end`, `dt`, `tol`.

    Example:
        >>> e = dpend.linearization_error(dpend.Pendulum.point_masses(), [0.035, 0.087])
        >>> e.max_error
    """


class IndicatorResult(_Result):
    """MEGNO, FLI, SALI and GALI_2..4 of one orbit (`dpend.indicators`).

    Sampled every `tau` from t = 0, arrays (n,): `t`, `megno` (Y(t)),
    `mean_megno` (⟨Y⟩(t): → 2 on a torus, → 0 near a stable periodic
    orbit, ~ λ1 t/2 when chaotic), `ln_norm`, `fli`, `sali`; `gali` (3, n)
    rows GALI_2, GALI_3, GALI_4; `y` (4, n) the orbit. The last values
    `megno_final`, `fli_final`, `sali_final`, `gali_final` (3,);
    `sali_floor_time`, `gali_floor_time` (3,) (NaN: never below `floor`);
    `final_state` (4,); the options `t_end`, `tau`, `floor`, `seed`,
    `method`, `rtol`, `atol`, `velocities`; `nfev`, `n_accepted`,
    `n_rejected`.

    Example:
        >>> r = dpend.indicators(dpend.Pendulum.point_masses(), [0.5, -0.5, 0, 0], 100.0)
        >>> r.megno_final                     # ≈ 2: quasi-periodic
    """


class ZeroOneResult(_Result):
    """The 0–1 test for chaos (`dpend.zero_one_test`).

    Fields: `k` (the median of the K_c: ≈ 0 regular, ≈ 1 chaotic), `c`
    (m,) the random frequencies and `k_c` (m,) their K_c, `n_cut`,
    `n_samples`, `frequencies`, `cut`, `seed`.

    Example:
        >>> dpend.zero_one_test(np.sin(np.arange(2000) * 0.3)).k     # ≈ 0
    """


class PeriodicOrbit(_Result):
    """A periodic orbit (`dpend.periodic_orbit`, `dpend.search_periodic_orbits`).

    Fields: `state` (4,) the start on the section θ2 = 0, ω2 > 0,
    `energy` (J), `period` (s), `returns` (k), `section_points` (2, k) the
    section points (θ1, ω1) in time order, `dp` (2, 2) the period map's
    derivative on the section in (θ1, p1), `trace` (tr DP), `monodromy`
    (4, 4), `multipliers` (2,) complex (λ, 1/λ), `stability`
    ("elliptic", "hyperbolic", "inverse-hyperbolic", "parabolic"),
    `residual`, `iterations`, `velocities`; from `dpend.periodic_orbit`
    with `dt`, also `t` (n,) and `y` (4, n) over one period.

    Example:
        >>> o = dpend.periodic_orbit(dpend.Pendulum.point_masses(), -29.3, (0.0, 0.1))
        >>> o.period, o.stability, abs(o.multipliers)
    """


class OrbitFamily(_Result):
    """A family of periodic orbits continued in the energy (`dpend.continue_orbit`).

    Fields: `energy`, `period`, `trace` (n,) along the family, `stability`
    (n names), `orbits` (n `PeriodicOrbit`), `bifurcations` (list of dicts
    `energy`, `multiplier` (+1 or −1), `orbit` (a `PeriodicOrbit`)),
    `stopped` (None, or why the family ends early), `to`, `step`,
    `max_step`.

    Example:
        >>> f = dpend.continue_orbit(dpend.Pendulum.point_masses(), -29.3, (0.0, 0.1), -25.0)
        >>> f.energy, f.period
    """


class FlowOrbit(_Result):
    """A periodic orbit found on the flow (`dpend.periodic_orbit_flow`,
    `dpend.near_return_orbits`).

    Fields: `state` (4,), `energy` (J), `period` (s), `section_returns`
    (rising crossings of θ2 = 0 per period; 0 off the section),
    `monodromy` (4, 4), `eigenvalues` (4,) complex (largest modulus first),
    `multipliers` (2,) complex (λ, 1/λ), `trace` (tr Φ − 2), `stability`,
    `residual`, `iterations`, `velocities`; from `dpend.periodic_orbit_flow`
    with `dt`, also `t` (n,) and `y` (4, n) over one period.

    Example:
        >>> o = dpend.periodic_orbit_flow(dpend.Pendulum.point_masses(), [0.03, np.pi + 0.0176, 0, 0], 1.687)
        >>> o.period, o.section_returns, o.stability      # off the section, hyperbolic
    """


class NearReturnSearch(_Result):
    """Periodic orbits from one long orbit's near-returns (`dpend.near_return_orbits`).

    Fields: `energy`, `orbits` (list of `FlowOrbit`), `found_by` (the seed
    index of each), the seeds `seed_t` (s,), `seed_period` (s,),
    `seed_distance` (s,), `seed_state` (4, s), and the options `duration`,
    `dt`, `min_period`, `max_period`, `threshold`, `max_seeds`.

    Example:
        >>> r = dpend.near_return_orbits(dpend.Pendulum.point_masses(), [2.0, 2.5, 0, 0], duration=100.0)
        >>> [(o.period, o.stability) for o in r.orbits]
    """


def _wraps(native):
    def deco(f):
        f.__doc__ = native.__doc__
        f.__wrapped__ = native  # type: ignore[attr-defined]
        return f

    return deco


@_wraps(_native.poincare)
def poincare(pendulum, y0, t_end=1000.0, **options) -> PoincareResult:
    return PoincareResult(_native.poincare(pendulum, y0, t_end, **options))


@_wraps(_native.poincare_map)
def poincare_map(pendulum, energy, **options) -> PoincareMap:
    m = PoincareMap(_native.poincare_map(pendulum, energy, **options))
    ends = np.cumsum(m["counts"])
    starts = ends - m["counts"]
    shared = {k: m[k] for k in ("section", "value", "direction", "modulo", "projection", "wrap",
                                "method", "rtol", "atol", "t_end", "max_crossings", "velocities")}
    orbits = []
    for j, (a, b) in enumerate(zip(starts, ends)):
        i = int(m["seed_index"][j])
        o = PoincareResult(
            t=m["t"][a:b], y=m["y"][:, a:b], points=m["points"][:, a:b],
            energy=m["energy"][a:b], n_crossings=int(b - a),
            seed_index=i, seed=m["seeds"][:, i], y0=m["y0"][:, j], **shared)
        orbits.append(o)
    m["orbits"] = orbits
    return m


@_wraps(_native.energy_seed)
def energy_seed(pendulum, energy, angle, omega, **options):
    return _native.energy_seed(pendulum, energy, angle, omega, **options)


@_wraps(_native.lyapunov)
def lyapunov(pendulum, y0, t_end=None, **options) -> LyapunovResult:
    return LyapunovResult(_native.lyapunov(pendulum, y0, t_end, **options))


@_wraps(_native.classify)
def classify(pendulum, y0, t_end=500.0, **options) -> Classification:
    return Classification(_native.classify(pendulum, y0, t_end, **options))


@_wraps(_native.power_spectrum)
def power_spectrum(x, dt, **options) -> PowerSpectrum:
    return PowerSpectrum(_native.power_spectrum(x, dt, **options))


@_wraps(_native.linearize)
def linearize(pendulum, about="down-down", **options) -> Linearization:
    return Linearization(_native.linearize(pendulum, about, **options))


def linearize_all(pendulum, **options) -> dict[str, Linearization]:
    """`dpend.linearize` about each of the four equilibria: a dict from
    "down-down", "down-up", "up-down", "up-up" to its `Linearization`
    (options as `dpend.linearize`'s).

    Example:
        >>> {k: v.stability for k, v in dpend.linearize_all(p).items()}
        {'down-down': 'stable', 'down-up': 'unstable', 'up-down': 'unstable', 'up-up': 'unstable'}
    """
    return {e: linearize(pendulum, e, **options) for e in EQUILIBRIA}


@_wraps(_native.jacobian)
def jacobian(pendulum, x, **options):
    return _native.jacobian(pendulum, x, **options)


@_wraps(_native.linearization_error)
def linearization_error(pendulum, deflections=None, **options) -> LinearizationError:
    return LinearizationError(_native.linearization_error(pendulum, deflections, **options))


#: The CLI's name of `linearization_error` (`dpend linerr`).
linerr = linearization_error


@_wraps(_native.indicators)
def indicators(pendulum, y0, t_end=None, **options) -> IndicatorResult:
    return IndicatorResult(_native.indicators(pendulum, y0, t_end, **options))


@_wraps(_native.zero_one_test)
def zero_one_test(series, **options) -> ZeroOneResult:
    return ZeroOneResult(_native.zero_one_test(series, **options))


def _orbit(d: dict) -> PeriodicOrbit:
    return PeriodicOrbit(d)


@_wraps(_native.periodic_orbit)
def periodic_orbit(pendulum, energy, seed, **options) -> PeriodicOrbit:
    return _orbit(_native.periodic_orbit(pendulum, energy, seed, **options))


@_wraps(_native.search_periodic_orbits)
def search_periodic_orbits(pendulum, energy, seeds=None, **options) -> list[PeriodicOrbit]:
    return [_orbit(d) for d in _native.search_periodic_orbits(pendulum, energy, seeds, **options)]


@_wraps(_native.continue_orbit)
def continue_orbit(pendulum, energy, seed, to, **options) -> OrbitFamily:
    f = OrbitFamily(_native.continue_orbit(pendulum, energy, seed, to, **options))
    f["orbits"] = [_orbit(d) for d in f["orbits"]]
    for b in f["bifurcations"]:
        b["orbit"] = _orbit(b["orbit"])
    return f


@_wraps(_native.periodic_orbit_flow)
def periodic_orbit_flow(pendulum, y0, period, **options) -> FlowOrbit:
    return FlowOrbit(_native.periodic_orbit_flow(pendulum, y0, period, **options))


@_wraps(_native.near_return_orbits)
def near_return_orbits(pendulum, y0, **options) -> NearReturnSearch:
    r = NearReturnSearch(_native.near_return_orbits(pendulum, y0, **options))
    r["orbits"] = [FlowOrbit(d) for d in r["orbits"]]
    return r
