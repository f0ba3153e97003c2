"""Periodic orbits and the chaos indicators from Python, against
independent references: SciPy's solve_ivp on the Lagrange equations
(conftest.lagrange_rhs), the linear normal modes, theory (MEGNO → 2 on a
torus, GALI_4 ∝ t^-4), and series with known answers for the 0–1 test."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dpend

from conftest import lagrange_rhs


def _returns_to_itself(orbit, rtol=1e-12):
    """The orbit's start integrated by SciPy over one period, and the miss."""
    y0 = orbit.state
    sol = solve_ivp(lagrange_rhs(1, 1, 1, 1, 9.81), (0.0, orbit.period), y0,
                    method="DOP853", rtol=rtol, atol=rtol)
    end = sol.y[:, -1].copy()
    # Angles return modulo 2π.
    end[:2] = y0[:2] + np.angle(np.exp(1j * (end[:2] - y0[:2])))
    return np.max(np.abs(end - y0))


def test_small_orbit_period_is_the_normal_mode_period(unit):
    lin = dpend.linearize(unit, "down-down")
    periods = np.sort(2 * np.pi / lin.frequencies)
    e_min = unit.energy([0.0, 0.0, 0.0, 0.0])
    o = dpend.periodic_orbit(unit, e_min + 1e-4, (0.0, 0.0))
    # One of the two modes, to first order in the small energy.
    rel = np.min(np.abs(o.period - periods) / periods)
    assert rel < 1e-5, (o.period, periods)
    assert o.stability == "elliptic"
    assert np.allclose(np.abs(o.multipliers), 1.0, atol=1e-8)
    assert o.residual < 1e-10


def test_orbit_returns_to_itself_under_scipy(unit):
    o = dpend.periodic_orbit(unit, -20.0, (0.0, 1.0))
    assert o.residual < 1e-10
    assert _returns_to_itself(o) < 1e-8
    # The trajectory over one period: starts and ends at the state.
    assert o.y.shape[0] == 4 and o.t[0] == 0.0
    assert np.isclose(o.t[-1], o.period, rtol=0, atol=1e-12)
    assert np.allclose(o.y[:, 0], o.state)
    # Its energy is the one asked for.
    assert abs(unit.energy(o.state) - (-20.0)) < 1e-9
    # Conservative: det DP = 1, the monodromy keeps volume.
    assert abs(np.linalg.det(o.dp) - 1.0) < 1e-8
    assert abs(np.linalg.det(o.monodromy) - 1.0) < 1e-7
    assert np.isclose(np.trace(o.monodromy), 2.0 + o.trace, atol=1e-7)


def test_search_reports_each_orbit_once(unit):
    orbits = dpend.search_periodic_orbits(unit, -20.0, seed_angle=(-0.5, 0.5, 4),
                                          seed_omega=(-2.0, 2.0, 4))
    assert orbits, "no orbit found"
    periods = sorted(o.period for o in orbits)
    # No two reports of the same orbit: distinct periods or distinct points.
    for a in orbits:
        for b in orbits:
            if a is b:
                continue
            same_period = abs(a.period - b.period) < 1e-6 * a.period
            near = np.min(np.hypot(np.angle(np.exp(1j * (b.section_points[0] - a.section_points[0][0]))),
                                   b.section_points[1] - a.section_points[1][0])) < 1e-6
            assert not (same_period and near)
    for o in orbits:
        assert o.residual < 1e-10
        assert _returns_to_itself(o) < 1e-8
    assert periods[0] > 0


def test_explicit_seeds_array_matches_the_grid(unit):
    a = np.linspace(-0.5, 0.5, 3)
    w = np.linspace(-2.0, 2.0, 3)
    aa, ww = np.meshgrid(a, w, indexing="ij")
    seeds = np.vstack([aa.ravel(), ww.ravel()])
    by_array = dpend.search_periodic_orbits(unit, -20.0, seeds)
    by_grid = dpend.search_periodic_orbits(unit, -20.0, seed_angle=(-0.5, 0.5, 3),
                                           seed_omega=(-2.0, 2.0, 3))
    assert sorted(o.period for o in by_array) == sorted(o.period for o in by_grid)


def test_continuation_follows_the_family(unit):
    e_min = unit.energy([0.0, 0.0, 0.0, 0.0])
    f = dpend.continue_orbit(unit, e_min + 0.5, (0.0, 0.5), e_min + 3.0, step=0.5)
    assert f.stopped is None
    assert np.all(np.diff(f.energy) > 0)
    assert np.isclose(f.energy[-1], e_min + 3.0)
    # The period changes smoothly along the family (no jump to another).
    assert np.all(np.abs(np.diff(f.period)) < 0.2 * f.period[:-1])
    for o in f.orbits:
        assert isinstance(o, dpend.PeriodicOrbit)
        assert _returns_to_itself(o) < 1e-8


def test_orbit_errors(unit):
    with pytest.raises(ValueError, match="returns"):
        dpend.periodic_orbit(unit, -20.0, (0.0, 1.0), returns=0)
    with pytest.raises(ValueError, match="seed"):
        dpend.periodic_orbit(unit, -20.0, (np.nan, 1.0))
    with pytest.raises(ValueError, match="energy"):
        dpend.periodic_orbit(unit, np.inf, (0.0, 1.0))
    with pytest.raises(ValueError, match="tol"):
        dpend.periodic_orbit(unit, -20.0, (0.0, 1.0), tol=2.0)
    with pytest.raises(ValueError, match="dt"):
        dpend.periodic_orbit(unit, -20.0, (0.0, 1.0), dt=-1.0)
    with pytest.raises(ValueError, match="t_max"):
        dpend.periodic_orbit(unit, -20.0, (0.0, 1.0), t_max=0.0)
    with pytest.raises(ValueError, match="method"):
        dpend.periodic_orbit(unit, -20.0, (0.0, 1.0), method="rk4")
    # Below the minimum energy no state exists on the section.
    with pytest.raises(ValueError):
        dpend.periodic_orbit(unit, -100.0, (0.0, 1.0))
    with pytest.raises(ValueError, match="seeds"):
        dpend.search_periodic_orbits(unit, -20.0, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="to"):
        dpend.continue_orbit(unit, -20.0, (0.0, 1.0), np.nan)
    # Newton given one iteration from a poor seed: a runtime failure with
    # the last residual.
    with pytest.raises(dpend.IntegrationError, match="residual"):
        dpend.periodic_orbit(unit, 0.0, (0.5, 2.0), max_iterations=1)


def test_megno_and_gali_on_a_torus(unit):
    r = dpend.indicators(unit, [0.5, -0.5, 0.0, 0.0], 400.0)
    # ⟨Y⟩ → 2 on a torus (Cincotta & Simó 2000), approached like 2 − c/t:
    # the limit of a + b/t fitted to the late samples.
    late = r.t >= 100
    b, a = np.polyfit(1.0 / r.t[late], r.mean_megno[late], 1)
    assert abs(a - 2.0) < 0.05, (a, b)
    assert 1.85 < r.megno_final < 2.0
    assert r.sali_final > 1e-3
    # GALI_4 ∝ t^-4 on a 2-torus (Skokos, Bountis & Antonopoulos 2007).
    late = r.t > 50
    slope = np.polyfit(np.log(r.t[late]), np.log(r.gali[2, late]), 1)[0]
    assert abs(slope + 4.0) < 0.3, slope
    # The orbit itself, against SciPy.
    sol = solve_ivp(lagrange_rhs(1, 1, 1, 1, 9.81), (0.0, 20.0), [0.5, -0.5, 0.0, 0.0],
                    method="DOP853", rtol=1e-12, atol=1e-12, t_eval=r.t[r.t <= 20.0])
    assert np.max(np.abs(sol.y - r.y[:, r.t <= 20.0])) < 1e-7


def test_indicators_on_problem_s_agree_with_benettin(unit):
    y0 = [2.0, 2.5, 0.0, 0.0]
    r = dpend.indicators(unit, y0, 200.0)
    lam = dpend.lyapunov(unit, y0, 210.0, transient=10.0).exponent
    # ⟨Y⟩ grows like λ1 t / 2; FLI like λ1 t (both with O(1) offsets).
    assert abs(2 * r.megno_final / r.t_end - lam) < 0.25 * lam
    assert abs(r.fli_final / r.t_end - lam) < 0.25 * lam
    assert r.sali_final < 1e-12
    assert np.isfinite(r.sali_floor_time)


def test_indicator_errors(unit):
    with pytest.raises(ValueError, match="t_end"):
        dpend.indicators(unit, [0.5, -0.5, 0, 0], -1.0)
    with pytest.raises(ValueError, match="tau"):
        dpend.indicators(unit, [0.5, -0.5, 0, 0], 10.0, tau=0.0)
    with pytest.raises(ValueError, match="floor"):
        dpend.indicators(unit, [0.5, -0.5, 0, 0], 10.0, floor=2.0)
    with pytest.raises(ValueError, match="seed"):
        dpend.indicators(unit, [0.5, -0.5, 0, 0], 10.0, seed=-1)
    with pytest.raises(ValueError, match="theta2"):
        dpend.indicators(unit, [0.5, np.nan, 0, 0], 10.0)


def test_zero_one_test_on_known_series():
    n = np.arange(1, 3001)
    regular = np.sin(0.37 * n) + 0.5 * np.cos(0.11 * n)
    assert dpend.zero_one_test(regular).k < 0.1
    x = np.empty(3000)
    x[0] = 0.3
    for i in range(1, 3000):
        x[i] = 3.97 * x[i - 1] * (1 - x[i - 1])  # the logistic map, chaotic
    r = dpend.zero_one_test(x)
    assert r.k > 0.9
    assert r.c.shape == r.k_c.shape == (100,)
    assert np.all((r.c > np.pi / 5) & (r.c < 4 * np.pi / 5))
    with pytest.raises(ValueError, match="series"):
        dpend.zero_one_test(np.ones(50))
    with pytest.raises(ValueError, match="series"):
        dpend.zero_one_test(np.full(200, np.nan))
    with pytest.raises(ValueError, match="frequencies"):
        dpend.zero_one_test(regular, frequencies=0)
    with pytest.raises(ValueError, match="cut"):
        dpend.zero_one_test(regular, cut=0.9)


def test_flow_shooting_finds_an_orbit_off_the_section(unit):
    # Lyapunov orbits about the down-up equilibrium (a saddle-centre): θ2
    # stays near π, so θ2 = 0 is never crossed. Linear centre frequency
    # ω² = √2 g for m = l = 1, the saddle's rate gives λ → e^{2π}.
    w = np.sqrt(np.sqrt(2) * 9.81)
    t_lin = 2 * np.pi / w
    amp = 3e-3
    o = dpend.periodic_orbit_flow(unit, [amp, np.pi + amp * (2 - np.sqrt(2)), 0.0, 0.0], t_lin)
    assert o.section_returns == 0
    assert o.stability == "hyperbolic"
    assert abs(o.period - t_lin) < 1e-5 * t_lin
    assert abs(o.multipliers[0].real / np.exp(2 * np.pi) - 1) < 1e-4
    assert np.max(np.abs(np.angle(np.exp(1j * (o.y[1] - np.pi))))) < 0.1
    assert _returns_to_itself(o) < 1e-8
    assert abs(np.linalg.det(o.monodromy) - 1.0) < 1e-7


def test_flow_shooting_agrees_with_the_section_method(unit):
    s = dpend.periodic_orbit(unit, -20.0, (0.0, 1.0))
    y0 = s.state + np.array([1e-3, -1e-3, 2e-3, 0.0])
    f = dpend.periodic_orbit_flow(unit, y0, 1.01 * s.period, energy=-20.0)
    assert abs(f.period - s.period) < 1e-10 * s.period
    assert abs(f.trace - s.trace) < 1e-6 * max(1.0, abs(s.trace))
    assert f.section_returns == 1
    assert abs(unit.energy(f.state) + 20.0) < 1e-9


def test_near_returns_of_problem_s_give_distinct_unstable_orbits(unit):
    r = dpend.near_return_orbits(unit, [2.0, 2.5, 0.0, 0.0], duration=100.0, threshold=0.3, max_seeds=12)
    assert len(r.orbits) >= 2
    periods = [o.period for o in r.orbits]
    assert len(set(np.round(periods, 8))) == len(periods)
    for o in r.orbits:
        assert o.stability != "elliptic"
        assert abs(o.energy - r.energy) < 1e-9
        assert o.residual < 1e-10
        assert _returns_to_itself(o) < 1e-7
    assert r.seed_state.shape == (4, len(r.seed_t))


def test_flow_errors(unit):
    with pytest.raises(ValueError, match="period"):
        dpend.periodic_orbit_flow(unit, [0.1, 0.1, 0, 0], -1.0)
    with pytest.raises(ValueError, match="theta1"):
        dpend.periodic_orbit_flow(unit, [np.nan, 0.1, 0, 0], 1.0)
    with pytest.raises(ValueError, match="max_seeds"):
        dpend.near_return_orbits(unit, [2.0, 2.5, 0, 0], max_seeds=0)
    with pytest.raises(ValueError, match="threshold"):
        dpend.near_return_orbits(unit, [2.0, 2.5, 0, 0], threshold=-1.0)
    with pytest.raises(ValueError, match="max_period"):
        dpend.near_return_orbits(unit, [2.0, 2.5, 0, 0], duration=5.0, max_period=10.0)
    with pytest.raises(dpend.IntegrationError, match="residual"):
        dpend.periodic_orbit_flow(unit, [2.0, 2.5, 0.0, 0.0], 3.0, max_iterations=1)
