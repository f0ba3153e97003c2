"""dpend.simulate against SciPy and the conservation laws."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dpend
from conftest import energy_velocities, lagrange_rhs

S0 = [2.0, 2.5, 0.0, 0.0]


def test_problem_s_agrees_with_scipy_dop853(unit):
    # SciPy's DOP853 at 1e-13 on the Lagrangian equations (independent of
    # dpend's Hamiltonian form) to t = 2.
    ref = solve_ivp(lagrange_rhs(1, 1, 1, 1, 9.81), (0, 2), S0, method="DOP853",
                    rtol=1e-13, atol=1e-13, t_eval=np.linspace(0, 2, 21))
    for method in ["dopri5", "dop853"]:
        sol = dpend.simulate(unit, S0, 2.0, method=method, rtol=1e-12, atol=1e-12,
                             t_eval=np.linspace(0, 2, 21))
        assert sol.success and sol.status == 0
        assert sol.t.shape == (21,) and sol.y.shape == (4, 21)
        assert np.max(np.abs(sol.y - ref.y)) < 1e-8, method


def test_general_masses_and_lengths_agree_with_scipy():
    p = dpend.Pendulum.point_masses(m1=2, m2=1, l1=1, l2=2, g=9.81)
    f = lagrange_rhs(2, 1, 1, 2, 9.81)
    y0 = [1.0, -0.5, 0.3, 0.2]
    ref = solve_ivp(f, (0, 3), y0, method="DOP853", rtol=1e-13, atol=1e-13, t_eval=[3.0])
    sol = dpend.simulate(p, y0, 3.0, method="dop853", rtol=1e-13, atol=1e-13, t_eval=[3.0])
    assert np.max(np.abs(sol.y[:, -1] - ref.y[:, -1])) < 1e-8


def test_energy_is_conserved_and_reported(unit):
    sol = dpend.simulate(unit, S0, 50.0, dt=0.05)
    h = energy_velocities(1, 1, 1, 1, 9.81, sol.y)
    assert np.allclose(sol.energy, h, rtol=0, atol=1e-9)
    rel = np.max(np.abs(h - h[0])) / abs(h[0])
    assert rel < 1e-7
    assert sol.energy_drift == pytest.approx(rel, rel=1e-6)


def test_symplectic_gauss6_bounded_energy(unit):
    sol = dpend.simulate(unit, S0, 100.0, method="gauss6", step=0.01, dt=1.0)
    assert np.max(np.abs(sol.energy - sol.energy[0])) < 1e-6


def test_rk4_fourth_order(unit):
    # Halving the step divides the error at t = 1 by ~16.
    ref = dpend.simulate(unit, S0, 1.0, method="dop853", rtol=1e-14, atol=1e-14, t_eval=[1.0]).y[:, -1]
    e = [np.max(np.abs(dpend.simulate(unit, S0, 1.0, method="rk4", step=h, t_eval=[1.0]).y[:, -1] - ref))
         for h in (0.02, 0.01)]
    assert 13 < e[0] / e[1] < 19


def test_normal_mode_frequencies(unit):
    # Small oscillations of m = l = 1: ω² = g (2 ∓ √2) (analytic).
    g = 9.81
    w_slow, w_fast = math.sqrt(g * (2 - math.sqrt(2))), math.sqrt(g * (2 + math.sqrt(2)))
    for w, shape in [(w_slow, (1, math.sqrt(2))), (w_fast, (1, -math.sqrt(2)))]:
        a = 1e-4
        y0 = [a * shape[0], a * shape[1], 0.0, 0.0]
        T = 2 * math.pi / w
        sol = dpend.simulate(unit, y0, 3 * T, t_eval=np.linspace(0, 3 * T, 301))
        # A normal mode returns to its start after each period.
        assert abs(sol.y[0, -1] - y0[0]) < 1e-9 and abs(sol.y[1, -1] - y0[1]) < 1e-9
        assert np.allclose(sol.y[1], shape[1] * sol.y[0], atol=1e-9)


def test_canonical_states_round_trip(unit):
    sol = dpend.simulate(unit, S0, 1.0, dt=0.1)
    can = dpend.simulate(unit, unit.to_canonical(S0), 1.0, dt=0.1, velocities=False)
    assert np.allclose(unit.to_velocities(can.y), sol.y, atol=1e-12)
    assert sol.y[:, 0].tolist() == S0  # the start as given


def test_events_as_in_scipy(unit):
    def theta2_up(t, y):
        return y[1]
    theta2_up.direction = 1
    sol = dpend.simulate(unit, [0.5, 0.5, 0, 0], 10.0, events=theta2_up)
    ref = solve_ivp(lagrange_rhs(1, 1, 1, 1, 9.81), (0, 10), [0.5, 0.5, 0, 0], method="DOP853",
                    rtol=1e-12, atol=1e-12, events=theta2_up)
    assert len(sol.t_events[0]) == len(ref.t_events[0]) > 0
    assert np.allclose(sol.t_events[0], ref.t_events[0], atol=1e-8)
    assert sol.y_events[0].shape == ref.y_events[0].shape

    def stop(t, y):
        return t - 1.5
    stop.terminal = True
    s = dpend.simulate(unit, S0, 10.0, events=stop)
    assert s.status == 1 and abs(s.t[-1] - 1.5) < 1e-12


def test_event_exception_propagates(unit):
    def bad(t, y):
        raise ZeroDivisionError("in the event")
    with pytest.raises(ZeroDivisionError):
        dpend.simulate(unit, S0, 1.0, events=bad)


@pytest.mark.parametrize("kw, fragment", [
    (dict(rtol=-1.0), "rtol"),
    (dict(rtol=float("nan")), "rtol"),
    (dict(atol=-1.0), "atol"),
    (dict(method="RK23"), "method"),
    (dict(step=0.01), "step"),
    (dict(method="rk4", rtol=1e-6), "rtol"),
    (dict(method="rk4", step=0.0), "step"),
    (dict(dt=0.0), "dt"),
    (dict(dt=1e-12), "dt"),
    (dict(t_eval=[0.5, 0.2]), "output times"),
    (dict(t_eval=[5.0]), "output times"),
    (dict(h_max=-1.0), "h_max"),
    (dict(max_steps=0), "max_steps"),
])
def test_bad_options_name_the_argument(unit, kw, fragment):
    with pytest.raises(ValueError, match=fragment):
        dpend.simulate(unit, S0, 1.0, **kw)


def test_bad_states_and_spans(unit):
    with pytest.raises(ValueError, match="y0"):
        dpend.simulate(unit, [1.0, 2.0, 3.0], 1.0)
    with pytest.raises(ValueError, match="y0"):
        dpend.simulate(unit, np.zeros((4, 2)), 1.0)
    with pytest.raises(ValueError, match="theta1"):
        dpend.simulate(unit, [float("nan"), 0, 0, 0], 1.0)
    with pytest.raises(TypeError, match="y0"):
        dpend.simulate(unit, "2 2.5 0 0", 1.0)
    with pytest.raises(ValueError, match="t_end"):
        dpend.simulate(unit, S0, float("inf"))
    with pytest.raises(ValueError, match="t_end"):
        dpend.simulate(unit, S0, 0.0)
    with pytest.raises(TypeError):
        dpend.simulate("not a pendulum", S0, 1.0)


def test_failed_run_raises_integration_error_with_time(unit):
    with pytest.raises(dpend.IntegrationError) as e:
        dpend.simulate(unit, S0, 100.0, max_steps=50)
    assert isinstance(e.value, RuntimeError)
    assert 0 < e.value.t < 100
    assert "max_steps" in str(e.value)


def test_integer_and_list_inputs(unit):
    a = dpend.simulate(unit, [1, 0, 0, 0], 1, dt=0.5)
    b = dpend.simulate(unit, np.array([1.0, 0.0, 0.0, 0.0]), 1.0, dt=0.5)
    assert np.array_equal(a.y, b.y)
