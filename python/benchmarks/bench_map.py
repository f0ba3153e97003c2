"""Benchmark problem E (65,536 pendulums, RK4, dt = 0.01, 1000 steps: a
256 x 256 `final` map over theta1, theta2 in [-3.14, 3.14], point masses
m = l = 1, g = 9.81, at rest) through

  * dpend.map (every core, and one thread),
  * the CLI `dpend map final ... -o FILE.npy` (its process, NPY and side file included),
  * a NumPy vectorised RK4 of the same equations (Hamilton's, in canonical
    θ1, θ2, p1, p2, as dpend integrates them) written here (one thread),
  * dpend.dask.map on a 2-worker LocalCluster (processes, one thread each):
    its speed-up over one process and its overhead per shard,

side by side, and prints a table. Not a test: build the release module and
binary first,

    PROFILE=release ./python/dev.sh && cargo build --release -p dpend-cli
    PYTHONPATH=python python python/benchmarks/bench_map.py

The one-thread runs are repeated with the lanes capped at AVX2
(DPEND_SIMD=avx2), so an AVX-512 machine also measures the AVX2 kernel.

Options: --n (grid side, 256), --steps (1000), --repeat (3), --skip-numpy,
--skip-dask, --dpend-bin PATH (default $DPEND_BIN or target/release/dpend).
"""

from __future__ import annotations

# NumPy single-threaded (its ufuncs are anyway; this pins BLAS too).
import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse
import gc
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import dpend

ROOT = Path(__file__).resolve().parents[2]
M1 = M2 = L1 = L2 = 1.0
G = 9.81


def best(f, repeat: int):
    """The best wall time of `repeat` calls of f, and the last result."""
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return min(times), out


def settle(client) -> None:
    """Wait until the scheduler has forgotten the previous run's tasks: the
    shards are pure, so the same arguments submitted again while their
    results are still held would be served from memory, not computed."""
    gc.collect()
    for _ in range(1000):
        if client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)) == 0:
            return
        time.sleep(0.01)
    raise RuntimeError("the scheduler still holds tasks after 10 s")


def best_dask(client, f, repeat: int):
    def run():
        settle(client)
        return f()

    return best(run, repeat)


def grid(n: int):
    a = np.linspace(-3.14, 3.14, n)
    t1, t2 = np.meshgrid(a, a)  # rows = theta2 (y), columns = theta1 (x)
    return t1.ravel(), t2.ravel()


# The Hamiltonian's coefficients of point masses (dpend's Pendulum.coefficients):
# T = (J1 ω1² + 2 K cos(θ1−θ2) ω1 ω2 + J2 ω2²)/2, V = −G1 cos θ1 − G2 cos θ2.
J1, J2, K = (M1 + M2) * L1 * L1, M2 * L2 * L2, M2 * L1 * L2
G1, G2 = (M1 + M2) * G * L1, M2 * G * L2


def rhs(y):
    """Hamilton's equations in canonical (θ1, θ2, p1, p2), the equations dpend
    integrates, vectorised over the last axis."""
    t1, t2, p1, p2 = y
    d = t1 - t2
    s, c = np.sin(d), np.cos(d)
    kc = K * c
    det = J1 * J2 - kc * kc
    w1 = (J2 * p1 - kc * p2) / det
    w2 = (J1 * p2 - kc * p1) / det
    ksw = K * s * w1 * w2
    return np.stack([w1, w2, -ksw - G1 * np.sin(t1), ksw - G2 * np.sin(t2)])


def numpy_rk4(n: int, steps: int, dt: float) -> np.ndarray:
    t1, t2 = grid(n)
    y = np.stack([t1, t2, np.zeros_like(t1), np.zeros_like(t1)])  # at rest: p = 0
    h2, h6 = dt / 2, dt / 6
    for _ in range(steps):
        k1 = rhs(y)
        k2 = rhs(y + h2 * k1)
        k3 = rhs(y + h2 * k2)
        k4 = rhs(y + dt * k3)
        y = y + h6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.moveaxis(y, 0, -1).reshape(n, n, 4)


def dpend_bin(arg: str | None) -> Path:
    p = Path(arg or os.environ.get("DPEND_BIN") or ROOT / "target" / "release" / "dpend")
    if not p.is_file():
        sys.exit(f"no dpend binary at {p}: cargo build --release -p dpend-cli (or pass --dpend-bin)")
    return p


def cpu_model() -> str:
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def threads() -> int:
    return int(os.environ.get("RAYON_NUM_THREADS") or os.cpu_count() or 1)


ONE_THREAD = """
import json, sys, time
import dpend
kw = json.loads(sys.argv[1]); repeat = int(sys.argv[2])
ts = []
for _ in range(repeat):
    t = time.perf_counter(); dpend.map("final", **kw); ts.append(time.perf_counter() - t)
print(min(ts))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=256)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-numpy", action="store_true")
    ap.add_argument("--skip-dask", action="store_true")
    ap.add_argument("--dpend-bin")
    a = ap.parse_args()
    n, steps, dt = a.n, a.steps, 0.01
    t_end = steps * dt
    members = n * n
    work = members * steps
    kw = dict(x=("theta1", -3.14, 3.14, n), y=("theta2", -3.14, 3.14, n), t_end=t_end, step=dt)
    so = Path(dpend._native.__file__)
    print(f"problem E: {members} pendulums ({n} x {n} final map), RK4, dt = {dt}, {steps} steps")
    print(f"CPU: {cpu_model()}; {os.cpu_count()} logical CPUs; dpend threads (rayon): {threads()}; NumPy {np.__version__}, 1 thread")
    print(f"module: {so.name} ({time.ctime(so.stat().st_mtime)}); Python {platform.python_version()}")
    print(f"load average before: {os.getloadavg()[0]:.2f} (other processes on these CPUs slow every row)")
    rows = []  # (what, threads, seconds, note)

    dpend.map("final", **dict(kw, x=("theta1", -1, 1, 8), y=("theta2", -1, 1, 8)))  # warm up
    env1 = dict(os.environ, RAYON_NUM_THREADS="1")
    binary = dpend_bin(a.dpend_bin)
    # The six runs in turn, `repeat` rounds, the best of each: a burst of
    # load from elsewhere then hits them alike.
    # The one-thread runs also with the lanes capped at AVX2 (DPEND_SIMD=avx2:
    # the AVX2 kernel's speed on an AVX-512 machine; the same run elsewhere).
    env1v3 = dict(env1, DPEND_SIMD="avx2")
    times: dict[str, list[float]] = {"map": [], "map1": [], "cli": [], "cli1": [], "map1v3": [], "cli1v3": []}
    with tempfile.TemporaryDirectory() as d:
        npy = Path(d) / "e.npy"
        cmd = [str(binary), "map", "final", f"--x=theta1=-3.14:3.14:{n}", f"--y=theta2=-3.14:3.14:{n}",
               "--t-end", repr(t_end), "--step", repr(dt), "-o", str(npy), "--quiet"]
        for _ in range(a.repeat):
            t, r = best(lambda: dpend.map("final", **kw), 1)
            times["map"].append(t)
            out = subprocess.run([sys.executable, "-c", ONE_THREAD, json.dumps(kw), "1"],
                                 capture_output=True, text=True, env=env1, check=True)
            times["map1"].append(float(out.stdout.split()[-1]))
            out = subprocess.run([sys.executable, "-c", ONE_THREAD, json.dumps(kw), "1"],
                                 capture_output=True, text=True, env=env1v3, check=True)
            times["map1v3"].append(float(out.stdout.split()[-1]))
            times["cli"].append(best(lambda: subprocess.run(cmd, check=True), 1)[0])
            times["cli1"].append(best(lambda: subprocess.run(cmd, check=True, env=env1), 1)[0])
            times["cli1v3"].append(best(lambda: subprocess.run(cmd, check=True, env=env1v3), 1)[0])
        same = np.load(npy).tobytes() == r.values.tobytes()
    t_map, t_map1, t_cli, t_cli1 = (min(times[k]) for k in ("map", "map1", "cli", "cli1"))
    rows.append(("dpend.map", threads(), t_map, ""))
    rows.append(("dpend.map", 1, t_map1, "RAYON_NUM_THREADS=1"))
    rows.append(("dpend map (CLI)", threads(), t_cli, f"process + NPY; its file (the AVX2 run's, the last) == dpend.map bit for bit: {same}"))
    rows.append(("dpend map (CLI)", 1, t_cli1, "RAYON_NUM_THREADS=1"))
    rows.append(("dpend.map, AVX2 lanes", 1, min(times["map1v3"]), "RAYON_NUM_THREADS=1 DPEND_SIMD=avx2"))
    rows.append(("dpend map (CLI), AVX2 lanes", 1, min(times["cli1v3"]), "RAYON_NUM_THREADS=1 DPEND_SIMD=avx2"))

    if not a.skip_numpy:
        # The best of as many runs as dpend's rows get: a fair ratio.
        t_np, ynp = best(lambda: numpy_rk4(n, steps, dt), a.repeat)
        diff = np.abs(ynp - r.values).max(axis=-1)
        agree = float(np.mean(diff < 1e-6))
        rows.append(("NumPy RK4 (this script)", 1, t_np, f"{agree:.0%} of members within 1e-6 of dpend, median |diff| {np.median(diff):.1e} (round-off, grown by chaos)"))

    dask_rows = []
    if not a.skip_dask:
        from dask.distributed import Client, LocalCluster

        per_worker = max(1, (os.cpu_count() or 1) // 2)
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                          env={"RAYON_NUM_THREADS": str(per_worker), "PYTHONPATH": os.environ.get("PYTHONPATH", "")}) as cluster, \
                Client(cluster) as client:
            dpend.dask.map("final", **dict(kw, x=("theta1", -1, 1, 8), y=("theta2", -1, 1, 8)), client=client, shards=2)
            for shards in [s for s in (2, 8, 32) if s <= n]:
                t, rd = best_dask(client, lambda: dpend.dask.map("final", **kw, client=client, shards=shards), a.repeat)
                dask_rows.append((shards, t, rd == r))
            # Overhead: shards of one row of 8 members, 1 step each (next to no work).
            tiny = dict(x=("theta1", -1, 1, 8), y=("theta2", -1, 1, 64), t_end=dt, step=dt)
            t_tiny, _ = best_dask(client, lambda: dpend.dask.map("final", **tiny, client=client, shards=64), a.repeat)
            t_tiny_local, _ = best(lambda: dpend.map("final", **tiny), a.repeat)
            overhead = (t_tiny - t_tiny_local) / 64

    print()
    print(f"{'':28} {'threads':>7} {'time (s)':>9} {'Mstep/s':>8} {'Mstep/s/thr':>11}  note")
    for what, th, t, note in rows:
        rate = work / t / 1e6
        print(f"{what:28} {th:7d} {t:9.3f} {rate:8.1f} {rate / th:11.1f}  {note}")
    if not a.skip_numpy:
        per_core = ", ".join(f"{what} {t_np / t:.1f}x" for what, th, t, _ in rows if th == 1 and "NumPy" not in what)
        print(f"per core against NumPy (one thread each): {per_core}")
    if dask_rows:
        print()
        print(f"dpend.dask.map, LocalCluster: 2 worker processes x 1 thread, RAYON_NUM_THREADS={per_worker} each")
        print(f"{'shards':>26} {'time (s)':>17} {'speed-up':>8} {'vs 1 thr':>11}  "
              f"(speed-up over one process: dpend.map with {threads()} threads, and with 1)")
        for shards, t, same in dask_rows:
            print(f"{shards:26d} {t:17.3f} {t_map / t:8.2f} {t_map1 / t:11.2f}  == dpend.map bit for bit: {same}")
        print(f"overhead per shard: {overhead * 1e3:.1f} ms (64 shards of 8 members x 1 step: "
              f"{t_tiny:.3f} s on Dask, {t_tiny_local * 1e3:.1f} ms locally)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
