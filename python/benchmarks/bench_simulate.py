"""Problem S from Python, side by side in one run (not a test).

Problem S: point masses m1 = m2 = l1 = l2 = 1, g = 9.81, from
(θ1, θ2, p1, p2) = (2.0, 2.5, 0, 0) to T = 100 at rtol = atol = 1e-10.

    python python/benchmarks/bench_simulate.py            # from the repository root

Measures, in interleaved rounds (the machine is shared: compare within a run):
  - dpend.simulate (Dormand–Prince 5(4)), the result at T only;
  - the same integration in Rust without Python (crates/dpend-models
    example `peer_s`, built here with `cargo build --release`), i.e. the
    engine's own time;
  - SciPy solve_ivp RK45 at the same tolerance, on the canonical equations
    written here in NumPy (as shared/peers/py/model.py has them);
  - the fixed cost of one call: a 1 ms simulation.
Prints a table of minimum and median times and the ratios.
"""

from __future__ import annotations

import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import dpend

ROOT = Path(__file__).resolve().parents[2]
ROUNDS = int(os.environ.get("ROUNDS", "3"))
S0 = [2.0, 2.5, 0.0, 0.0]
TOL = 1e-10


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def canonical_rhs(t, y, g=9.81):
    """Hamilton's equations of the unit point-mass pendulum (m = l = 1)."""
    t1, t2, p1, p2 = y
    c, s = math.cos(t1 - t2), math.sin(t1 - t2)
    den = 1.0 + s * s  # m1 + m2 sin²
    w1 = (p1 - c * p2) / den
    w2 = (2.0 * p2 - c * p1) / den
    a = p1 * p2 * s / den
    b = (p1 * p1 + 2.0 * p2 * p2 - 2.0 * p1 * p2 * c) * s * c / (den * den)
    return [w1, w2, -2.0 * g * math.sin(t1) - a + b, -g * math.sin(t2) + a - b]


def timed(f, min_time=0.02):
    """Seconds per call: repeated inside the sample when shorter than min_time."""
    t = time.perf_counter()
    f()
    first = time.perf_counter() - t
    k = max(1, math.ceil(min_time / max(first, 1e-9)))
    t = time.perf_counter()
    for _ in range(k):
        f()
    return (time.perf_counter() - t) / k


def rust_engine_times() -> list[float]:
    subprocess.run(["cargo", "build", "-q", "--release", "-p", "dpend-models", "--example", "peer_s"],
                   cwd=ROOT, check=True)
    exe = ROOT / "target" / "release" / "examples" / "peer_s"
    out = subprocess.run([str(exe), str(TOL)], env={**os.environ, "REPEATS": "5"}, check=True,
                         capture_output=True, text=True).stdout
    for line in out.splitlines():
        r = json.loads(line)
        if r["T"] == 100:
            return [float(x) for x in r["times"]]
    raise RuntimeError("peer_s printed no T = 100 line")


def main() -> None:
    p = dpend.Pendulum.point_masses(1, 1, 1, 1, 9.81)
    sim = lambda: dpend.simulate(p, S0, 100.0, rtol=TOL, atol=TOL, t_eval=[100.0])  # noqa: E731
    tiny = lambda: dpend.simulate(p, S0, 1e-3, t_eval=[1e-3])  # noqa: E731
    scipy = lambda: solve_ivp(canonical_rhs, (0, 100), S0, method="RK45", rtol=TOL, atol=TOL)  # noqa: E731
    ref = solve_ivp(canonical_rhs, (0, 2), S0, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    mine = dpend.simulate(p, S0, 2.0, rtol=TOL, atol=TOL, t_eval=[2.0], velocities=False).y[:, -1]
    err2 = float(np.max(np.abs(mine - ref)))
    res: dict[str, list[float]] = {"python": [], "rust": [], "scipy": [], "call": []}
    for _ in range(ROUNDS):
        res["python"] += [timed(sim) for _ in range(5)]
        res["rust"] += rust_engine_times()
        res["scipy"].append(timed(scipy, 0.0))
        res["call"] += [timed(tiny, 0.2) for _ in range(5)]
    sol = sim()
    m = {k: (min(v), statistics.median(v)) for k, v in res.items()}
    print(f"# problem S from Python: {cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"dpend {dpend.__version__}, load {os.getloadavg()[0]:.2f}, {ROUNDS} rounds")
    print(f"# dpend nfev {sol.nfev}, err@2 vs SciPy DOP853 1e-13: {err2:.2e}")
    print("| what | min | median |")
    print("|---|---|---|")
    print(f"| dpend.simulate, T = 100 | {m['python'][0]*1e3:.2f} ms | {m['python'][1]*1e3:.2f} ms |")
    print(f"| Rust engine (peer_s), T = 100 | {m['rust'][0]*1e3:.2f} ms | {m['rust'][1]*1e3:.2f} ms |")
    print(f"| SciPy solve_ivp RK45, T = 100 | {m['scipy'][0]*1e3:.0f} ms | {m['scipy'][1]*1e3:.0f} ms |")
    print(f"| one call, a 1 ms simulation | {m['call'][0]*1e6:.1f} µs | {m['call'][1]*1e6:.1f} µs |")
    print(f"| Python / Rust | {m['python'][0]/m['rust'][0]:.3f} | {m['python'][1]/m['rust'][1]:.3f} |")
    print(f"| SciPy / dpend.simulate | {m['scipy'][0]/m['python'][0]:.0f}x | {m['scipy'][1]/m['python'][1]:.0f}x |")


if __name__ == "__main__":
    sys.exit(main())
