"""Ctrl-C stops the long analyses: a Python subprocess starts one, gets
SIGINT about a second later, and must end with KeyboardInterrupt within a
second of the signal."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import dpend

PACKAGE = Path(dpend.__file__).resolve().parents[1]  # the folder holding the dpend that is imported (installed or python/)

LONG_CALLS = {
    # About 10^6 s of the variational equations: hours, even in a release build.
    "spectrum": 'dpend.lyapunov(p, [2.0, 2.5, 0.0, 0.0], 1e6, estimator="spectrum")',
    "benettin": "dpend.lyapunov(p, [2.0, 2.5, 0.0, 0.0], 1e6)",
    # Many orbits on all cores (rayon).
    "poincare_map": "dpend.poincare_map(p, -5.0, seed_angle=(-3, 3, 40), seed_omega=(-6, 6, 40),"
                    " max_crossings=5000, t_end=1e7)",
    "classify": "dpend.classify(p, [2.0, 2.5, 0.0, 0.0], 1e6, dt=1.0)",
    "poincare": "dpend.poincare(p, [2.0, 2.5, 0.0, 0.0], 1e9)",
    "linerr": "dpend.linerr(p, [0.1, 0.2], t_end=1e7, dt=10.0)",
    "indicators": "dpend.indicators(p, [2.0, 2.5, 0.0, 0.0], 1e6, tau=10.0)",
    # Thousands of Newton solves on all cores.
    # 10^6 samples x 10^4 return times: the near-return scan itself is long.
    "near_returns": "dpend.near_return_orbits(p, [2.0, 2.5, 0.0, 0.0], duration=1e4, max_period=100.0)",
    "orbit_search": "dpend.search_periodic_orbits(p, 0.0, seed_angle=(-3, 3, 100), seed_omega=(-6, 6, 100))",
}


def start(body):
    code = textwrap.dedent(
        """
        import dpend
        p = dpend.Pendulum.point_masses()
        print("started", flush=True)
        """
    ) + textwrap.dedent(body)
    env = dict(os.environ, PYTHONPATH=str(PACKAGE))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    assert proc.stdout.readline().strip() == "started"
    return proc


@pytest.mark.parametrize("call", list(LONG_CALLS))
def test_sigint_stops_a_long_call(call):
    proc = start(LONG_CALLS[call] + '\nprint("finished", flush=True)\n')
    time.sleep(1.0)
    assert proc.poll() is None, "the call ended before the signal"
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=10)
    finally:
        proc.kill()
    elapsed = time.monotonic() - t0
    assert "KeyboardInterrupt" in err, err
    assert "finished" not in out
    assert proc.returncode != 0
    assert elapsed < 1.0, f"{call}: {elapsed:.2f} s from SIGINT to exit"


def test_the_next_call_runs_after_an_interrupt():
    proc = start(
        """
        try:
            dpend.lyapunov(p, [2.0, 2.5, 0.0, 0.0], 1e6, estimator="spectrum")
        except KeyboardInterrupt:
            print("caught", flush=True)
        s = dpend.lyapunov(p, [2.0, 2.5, 0.0, 0.0], 30.0, estimator="spectrum")
        print("sum", abs(s.sum) < 1e-6, flush=True)
        """
    )
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert out.split() == ["caught", "sum", "True"]
