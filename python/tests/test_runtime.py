"""The runtime contract: the GIL is released, Ctrl-C stops a long run and
leaves the module usable, no input crashes the interpreter."""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import dpend

PKG = str(Path(dpend.__file__).resolve().parents[1])
S0 = [2.0, 2.5, 0.0, 0.0]


def _long_run(p):
    # ~0.3 s of RK4 in a release build (more in a debug one).
    return dpend.simulate(p, S0, 2000.0, method="rk4", step=1e-3, t_eval=[2000.0])


def test_two_threads_run_in_parallel(unit):
    if (os.cpu_count() or 1) < 2:
        pytest.skip("needs two cores")
    one = []
    for _ in range(2):
        t = time.perf_counter()
        _long_run(unit)
        one.append(time.perf_counter() - t)
    single = min(one)
    out = []
    threads = [threading.Thread(target=lambda: out.append(_long_run(unit))) for _ in range(2)]
    t = time.perf_counter()
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    both = time.perf_counter() - t
    assert len(out) == 2 and np.array_equal(out[0].y, out[1].y)
    # Serialised by the GIL this would take 2x; in parallel about 1x.
    assert both < 1.6 * single, (both, single)


def _interrupt(code: str, wait_ready: float = 0.5):
    env = {**os.environ, "PYTHONPATH": PKG + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(wait_ready)
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    return time.monotonic() - sent, out, err, proc.returncode


def test_ctrl_c_stops_a_long_simulation_and_the_next_call_runs():
    took, out, err, rc = _interrupt("""
        import dpend, time
        p = dpend.Pendulum.point_masses()
        print("ready", flush=True)
        t = time.monotonic()
        try:
            dpend.simulate(p, [2.0, 2.5, 0, 0], 1e7, method="rk4", step=1e-3, t_eval=[1e7])
            print("finished?!")
        except KeyboardInterrupt:
            print("interrupted", flush=True)
        s = dpend.simulate(p, [2.0, 2.5, 0, 0], 1.0, dt=0.5)
        print("after", s.y.shape, s.success, flush=True)
    """)
    assert rc == 0, err
    assert "interrupted" in out and "after (4, 3) True" in out, (out, err)
    assert took < 1.0, took


def test_ctrl_c_stops_a_long_adaptive_simulation():
    took, out, err, rc = _interrupt("""
        import dpend
        p = dpend.Pendulum.point_masses()
        print("ready", flush=True)
        dpend.simulate(p, [2.0, 2.5, 0, 0], 1e6, rtol=1e-13, atol=1e-13, t_eval=[1e6])
    """)
    assert rc != 0 and "KeyboardInterrupt" in err, err
    assert took < 1.0, took


@pytest.mark.parametrize("bad", [
    None, "x", b"1234", object(), [1, 2, "a", 4], [[1, 2], [3, 4]], np.zeros((4, 0)),
    np.array([1, 2, 3, 4], dtype=complex), [1e308 * 10, 0, 0, 0], [], {"theta1": 1},
])
def test_no_state_crashes(unit, bad):
    for f in (lambda: dpend.simulate(unit, bad, 1.0), lambda: unit.energy(bad),
              lambda: unit.positions(bad), lambda: unit.to_canonical(bad), lambda: unit.rhs(bad)):
        try:
            f()
        except (ValueError, TypeError):
            pass


@pytest.mark.parametrize("kw", [
    dict(m1=0), dict(m1=-1), dict(m2=float("nan")), dict(l1=float("inf")), dict(l2=-2), dict(g=-9.81),
])
def test_bad_parameters_name_the_field(kw):
    (field, _), = kw.items()
    for make in (dpend.Pendulum.point_masses, dpend.Pendulum.rods, dpend.Pendulum.rigid):
        with pytest.raises(ValueError, match=f"`{field}`"):
            make(**kw)
    with pytest.raises(ValueError, match="i1"):
        dpend.Pendulum.rigid(i1=-1)
    with pytest.raises(ValueError, match="singular"):
        dpend.Pendulum.rigid(c1=0.0, i1=0.0, i2=0.0, c2=0.0)


def test_unknown_preset_lists_the_names():
    with pytest.raises(ValueError, match="problem-s"):
        dpend.preset("no-such-preset")
    assert "problem-s" in dpend.presets()


def test_every_public_name_is_documented_with_an_example():
    import inspect
    missing = []
    for name in dpend.__all__:
        obj = getattr(dpend, name)
        if not (inspect.isclass(obj) or callable(obj)):
            continue  # a constant (dpend.EQUILIBRIA)
        doc = inspect.getdoc(obj) or ""
        if inspect.isclass(obj) and issubclass(obj, BaseException):
            ok = len(doc) > 20
        else:
            ok = "Example" in doc or ">>>" in doc
        if not ok:
            missing.append(name)
    assert not missing, f"no docstring with an example: {missing}"


@pytest.mark.parametrize("call, name", [
    (lambda p: dpend.simulate(p, [1, 0, 0, 0], 1.0, max_steps=-1), "max_steps"),
    (lambda p: dpend.simulate(p, [1, 0, 0, 0], 1.0, max_steps=2**70), "max_steps"),
    (lambda p: dpend.simulate_friction(p, [1, 0, 0, 0], 1.0, max_steps=-1), "max_steps"),
    (lambda p: dpend.simulate_friction(p, [1, 0, 0, 0], 1.0, max_switches=0), "max_switches"),
    (lambda p: dpend.map("flip", x=("theta1", -1, 1, -5), y=("theta2", -1, 1, 4)), "N = -5"),
])
def test_bad_counts_are_value_errors_naming_the_argument(unit, call, name):
    with pytest.raises(ValueError, match=name):
        call(unit)


def test_wrong_argument_types_say_which_argument(unit):
    # PyO3 names the argument in a note (PEP 678; shown in tracebacks on 3.11+).
    with pytest.raises(TypeError) as e:
        dpend.simulate(unit, [1, 0, 0, 0], "1.0")
    if sys.version_info >= (3, 11):
        assert any("t_end" in n for n in getattr(e.value, "__notes__", []))
