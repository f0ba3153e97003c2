"""dpend.map against the `dpend map` binary: the same arrays bit for bit
(numpy.load of its .npy), the same side file, the same refusals; shards;
Ctrl-C; the GIL released during a map."""

from __future__ import annotations

import json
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

PYTHON_DIR = Path(__file__).resolve().parents[1]
# The folder holding the dpend that is imported (installed, or python/ with PYTHONPATH).
PKG_DIR = Path(dpend.__file__).resolve().parents[1]


def dpend_bin() -> Path:
    """The CLI binary: $DPEND_BIN, else ../target/{release,debug}/dpend
    relative to python/ (the newer of the two when both exist)."""
    env = os.environ.get("DPEND_BIN")
    if env:
        p = Path(env)
        if not p.is_file():
            pytest.fail(f"DPEND_BIN={env} is not a file: build the CLI with `cargo build -p dpend-cli`")
        return p
    found = [PYTHON_DIR.parent / "target" / d / "dpend" for d in ("release", "debug")]
    found = [p for p in found if p.is_file()]
    if not found:
        pytest.fail(
            "the `dpend` binary is missing (these tests compare dpend.map with `dpend map`): "
            "build it with `cargo build -p dpend-cli` (target/debug/dpend) or set DPEND_BIN"
        )
    return max(found, key=lambda p: p.stat().st_mtime)


def axis_text(a) -> str:
    name, lo, hi, n = a
    return f"{name}={lo!r}:{hi!r}:{n}"


def cli_map(tmp_path: Path, kind: str, x, y, *flags: str, name: str = "m"):
    """Run `dpend map` and return (values, side file)."""
    out = tmp_path / f"{name}.npy"
    cmd = [str(dpend_bin()), "map", kind, f"--x={axis_text(x)}", f"--y={axis_text(y)}", "-o", str(out), "--quiet", *flags]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"{' '.join(cmd)}: exit {r.returncode}\n{r.stderr}"
    return np.load(out), json.loads(out.with_suffix(".json").read_text())


def cli_error(tmp_path: Path, kind: str, x, y, *flags: str) -> str:
    out = tmp_path / "bad.npy"
    cmd = [str(dpend_bin()), "map", kind, f"--x={axis_text(x)}", f"--y={axis_text(y)}", "-o", str(out), "--quiet", *flags]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, f"{' '.join(cmd)}: expected a usage error, got exit {r.returncode}\n{r.stderr}"
    return r.stderr


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype == np.float64 and a.shape == b.shape and a.tobytes() == b.tobytes()


X = ("theta1", -2.5, 2.9, 9)
Y = ("theta2", -3.0, 1.7, 7)

# (kind, x, y, Python keywords, the CLI's flags for the same map)
CASES = [
    ("flip", X, Y, dict(t_end=2.0), ["--t-end", "2"]),
    (
        "flip",
        X,
        Y,
        dict(t_end=1.5, method="dopri5", rtol=1e-7, atol=1e-8),
        ["--t-end", "1.5", "--method", "dopri5", "--rtol", "1e-7", "--atol", "1e-8"],
    ),
    (
        "ftle",
        X,
        Y,
        dict(t_end=1.0, d0=1e-7, renorm=5, step=0.02),
        ["--t-end", "1", "--d0", "1e-7", "--renorm", "5", "--step", "0.02"],
    ),
    (
        "ftle",
        ("omega1", -1.0, 1.0, 5),
        ("theta2", 0.1, 0.4, 3),
        dict(t_end=1.0, method="dopri5", theta1=0.3),
        ["--t-end", "1", "--method", "dopri5", "--theta1", "0.3"],
    ),
    (
        "energy-error",
        ("omega1", -2.0, 2.0, 6),
        ("m2", 0.5, 3.0, 4),
        dict(t_end=2.0, method="gauss4", step=0.05, theta1=1.0, theta2=-0.5, l2=1.3),
        ["--t-end", "2", "--method", "gauss4", "--step", "0.05", "--theta1", "1", "--theta2=-0.5", "--l2", "1.3"],
    ),
    (
        "final",
        ("theta1", -90.0, 120.0, 5),
        ("omega2", -30.0, 30.0, 4),
        dict(t_end=1.0, degrees=True, model="rods", m1=2.0, g=9.8, theta2=10.0),
        ["--t-end", "1", "--degrees", "--model", "rods", "--m1", "2", "--g", "9.8", "--theta2", "10"],
    ),
    (
        "final",
        ("g", 1.0, 20.0, 4),
        ("l1", 0.5, 2.0, 3),
        dict(t_end=0.7, theta1=2.0, theta2=2.5, p1=0.1, p2=-0.2),
        ["--t-end", "0.7", "--theta1", "2", "--theta2", "2.5", "--p1", "0.1", "--p2=-0.2"],
    ),
    (
        "work",
        X,
        Y,
        dict(t_end=1.0, method="dopri5", rtol=1e-6, atol=1e-6),
        ["--t-end", "1", "--method", "dopri5", "--rtol", "1e-6", "--atol", "1e-6"],
    ),
    ("work", X, Y, dict(t_end=0.5, method="gl4"), ["--t-end", "0.5", "--method", "gauss4"]),
    # The chaos indicators (tangent-flow RK4 lanes).
    ("megno", X, Y, dict(t_end=2.0), ["--t-end", "2"]),
    ("fli", X, Y, dict(t_end=1.5, renorm=7, step=0.02), ["--t-end", "1.5", "--renorm", "7", "--step", "0.02"]),
    ("sali", X, Y, dict(t_end=2.0, l2=1.3), ["--t-end", "2", "--l2", "1.3"]),
    ("gali", X, Y, dict(t_end=2.0, k=3), ["--t-end", "2", "--k", "3"]),
    ("gali", ("m2", 0.5, 2.0, 4), Y, dict(t_end=1.0, theta1=2.0), ["--t-end", "1", "--theta1", "2"]),
    (
        "poincare",
        ("theta1", -1.0, 1.0, 5),
        ("omega1", -2.0, 2.0, 4),
        dict(energy=-5.0, crossings=6, t_end=15.0),
        ["--energy=-5", "--crossings", "6", "--t-end", "15"],
    ),
    (
        "poincare",
        ("theta2", -0.5, 0.5, 3),
        ("omega2", -1.0, 1.0, 3),
        dict(energy=-10.0, crossings=4, t_end=10.0, section=("theta1", 0.0), direction="falling"),
        ["--energy=-10", "--crossings", "4", "--t-end", "10", "--section", "theta1=0", "--direction", "falling"],
    ),
    (
        "flip",
        ("theta1", -3.0, 3.0, 6),
        ("theta2", -3.0, 3.0, 5),
        dict(preset="paper-appendix-b", t_end=1.0),
        ["--preset", "paper-appendix-b", "--t-end", "1"],
    ),
]


@pytest.mark.parametrize("kind,x,y,kw,flags", CASES, ids=[f"{c[0]}-{i}" for i, c in enumerate(CASES)])
def test_map_is_the_cli_map_bit_for_bit(tmp_path, kind, x, y, kw, flags):
    r = dpend.map(kind, x=x, y=y, **kw)
    values, side = cli_map(tmp_path, kind, x, y, *flags)
    assert same_bits(r.values, values), f"{kind}: dpend.map differs from `dpend map` (max |diff| {np.nanmax(np.abs(r.values - values))})"
    assert r.meta == side
    assert r.kind == side["kind"]
    assert r.values.shape == tuple(side["shape"])
    nx, ny = x[3], y[3]
    assert r.x.shape == (nx,) and r.y.shape == (ny,)
    scale = np.pi / 180 if kw.get("degrees") and x[0].startswith(("theta", "omega")) else 1.0
    assert r.x[0] == x[1] * scale and r.x[-1] == x[2] * scale
    np.testing.assert_allclose(r.x, np.linspace(x[1], x[2], nx) * scale, rtol=1e-15, atol=1e-15)
    # The maps are not trivial: values vary over the grid.
    assert np.nanmax(r.values) > np.nanmin(r.values)


def test_shapes_of_each_kind():
    x, y = ("theta1", -1.0, 1.0, 4), ("omega1", -1.0, 1.0, 3)
    assert dpend.map("flip", x=x, y=("theta2", 0, 1, 3), t_end=0.2).values.shape == (3, 4)
    assert dpend.map("energy_error", x=x, y=("theta2", 0, 1, 3), t_end=0.2).values.shape == (3, 4)
    assert dpend.map("final", x=x, y=y, theta2=0.3, t_end=0.2).values.shape == (3, 4, 4)
    assert dpend.map("work", x=x, y=y, theta2=0.3, t_end=0.2).values.shape == (3, 4, 3)
    with pytest.raises(ValueError, match="no initial angles"):
        dpend.map("final", x=x, y=y, t_end=0.2)
    assert dpend.map("poincare", x=x, y=y, energy=-5, crossings=7, t_end=1).values.shape == (3, 4, 7, 2)
    for kind in ("megno", "fli", "sali", "gali"):
        assert dpend.map(kind, x=x, y=y, theta2=0.3, t_end=0.2).values.shape == (3, 4)


def test_indicator_shards_merge_to_the_whole_map(tmp_path):
    """`dpend map megno --shard k/3` parts joined by `dpend merge` are the
    whole map's file byte for byte, and dpend.map's array."""
    x, y = ("theta1", -3.0, 3.0, 6), ("theta2", -3.0, 3.0, 7)
    whole, _ = cli_map(tmp_path, "megno", x, y, "--t-end", "2", name="whole")
    for k in (1, 2, 3):
        cli_map(tmp_path, "megno", x, y, "--t-end", "2", "--shard", f"{k}/3", name=f"p{k}")
    out = tmp_path / "joined.npy"
    parts = [str(tmp_path / f"p{k}.npy") for k in (3, 1, 2)]
    r = subprocess.run([str(dpend_bin()), "merge", *parts, "-o", str(out)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes() == (tmp_path / "whole.npy").read_bytes()
    assert same_bits(dpend.map("megno", x=x, y=y, t_end=2.0).values, whole)


def test_a_pendulum_object_is_its_parameters(tmp_path):
    p = dpend.Pendulum.rigid(m1=1.5, m2=0.7, l1=1.2, l2=0.9, c1=0.5, c2=0.4, i1=0.1, i2=0.05, g=9.7)
    r = dpend.map("ftle", x=X, y=Y, pendulum=p, t_end=1.0)
    flags = ["--model", "rigid", "--m1", "1.5", "--m2", "0.7", "--l1", "1.2", "--l2", "0.9",
             "--c1", "0.5", "--c2", "0.4", "--i1", "0.1", "--i2", "0.05", "--g", "9.7", "--t-end", "1"]
    values, side = cli_map(tmp_path, "ftle", X, Y, *flags)
    assert same_bits(r.values, values)
    assert r.meta == side
    q = dpend.Pendulum.rods(m1=2, l2=0.5)
    a = dpend.map("final", x=X, y=Y, pendulum=q, t_end=0.5)
    b = dpend.map("final", x=X, y=Y, model="rods", m1=2, l2=0.5, t_end=0.5)
    assert a == b


def test_shards_are_the_cli_shards_and_stack_to_the_whole_map(tmp_path):
    x, y = ("theta1", -3.0, 3.0, 6), ("theta2", -3.0, 3.0, 11)
    whole = dpend.map("final", x=x, y=y, t_end=1.0)
    for n in (1, 3, 4, 11):
        parts = [dpend.map("final", x=x, y=y, t_end=1.0, shard=(k, n)) for k in range(1, n + 1)]
        assert same_bits(np.concatenate([p.values for p in parts]), whole.values)
        assert same_bits(np.concatenate([p.y for p in parts]), whole.y)
        assert [p.meta["rows"] for p in parts][0][0] == 0 and parts[-1].meta["rows"][1] == 11
    for k in (1, 2, 3):
        part = dpend.map("final", x=x, y=y, t_end=1.0, shard=(k, 3))
        values, side = cli_map(tmp_path, "final", x, y, "--t-end", "1", "--shard", f"{k}/3", name=f"s{k}")
        assert same_bits(part.values, values)
        assert part.meta == side
        assert side["shard"] == [k, 3]
    assert dpend.map("final", x=x, y=y, t_end=1.0, shard="2/3") == dpend.map("final", x=x, y=y, t_end=1.0, shard=(2, 3))


def test_result_object():
    r = dpend.map("flip", x=("theta1", 0.5, 1.0, 3), y=("theta2", 0.5, 1.0, 2), t_end=0.5)
    assert isinstance(r, dpend.MapResult)
    assert r.values.dtype == np.float64 and r.values.flags.c_contiguous
    assert "flip" in repr(r) and "theta1" in repr(r)
    # Small angles never flip: the map holds t_end.
    assert np.all(r.values == 0.5)
    assert r.meta["unit"] == "s"
    assert "t_end" in dpend.map.__doc__ and "shard" in dpend.map.__doc__
    assert dpend.MapResult.__doc__


BAD = [
    # (kind, x, y, keywords, exception, words the message must have)
    ("wobble", X, Y, {}, ValueError, ["kind", "flip"]),
    ("flip", ("theta1", -1, 1, 0), Y, {}, ValueError, ["`x`", "1..=65536"]),
    ("flip", X, ("theta2", -1, 1, 70000), {}, ValueError, ["`y`", "1..=65536"]),
    ("flip", X, ("theta2", -1, 1, -3), {}, ValueError, ["`y`", "1..=65536"]),
    ("flip", ("theta1", -3, 3, 31623), ("theta2", -3, 3, 31623), {}, ValueError, ["`x`", "`y`", "GiB", "cap"]),
    ("final", ("theta1", -3, 3, 8192), ("theta2", -3, 3, 8192), {}, ValueError, ["`x`", "`y`", "GiB"]),
    ("poincare", ("theta1", -1, 1, 600), ("omega1", -1, 1, 600), dict(energy=0, crossings=1000), ValueError, ["GiB", "cap"]),
    ("flip", "theta1=-3:3:5", Y, {}, TypeError, ["`x`", "NAME"]),
    ("flip", ("theta1", -3, 3), Y, {}, TypeError, ["`x`"]),
    ("flip", ("theta1", -3, 3, 2.5), Y, {}, TypeError, ["`x`"]),
    ("flip", X, ("nope", -3, 3, 5), {}, ValueError, ["`y`", "nope", "theta1"]),
    ("flip", (1, -3, 3, 5), Y, {}, TypeError, ["`x`"]),
    ("flip", ("theta1", float("nan"), 3, 5), Y, {}, ValueError, ["`x`", "finite"]),
    ("flip", ("theta1", 0, float("inf"), 5), Y, {}, ValueError, ["`x`", "finite"]),
    ("flip", ("theta1", -3, 3, 5), ("theta1", 0, 1, 3), {}, ValueError, ["both vary theta1"]),
    ("flip", X, Y, dict(energy=1.0), ValueError, ["energy", "poincare"]),
    ("flip", X, Y, dict(crossings=3), ValueError, ["crossings", "poincare"]),
    ("poincare", ("theta1", -1, 1, 3), ("omega1", -1, 1, 3), {}, ValueError, ["--energy"]),
    ("poincare", ("theta1", -1, 1, 3), ("omega1", -1, 1, 3), dict(energy=-100.0), ValueError, ["energy", "lowest"]),
    ("poincare", ("theta1", -1, 1, 3), ("omega1", -1, 1, 3), dict(energy=-5.0, crossings=0), ValueError, ["crossings", "1..=100000"]),
    ("poincare", ("theta1", -1, 1, 3), ("omega1", -1, 1, 3), dict(energy=-5.0, crossings=-2), ValueError, ["crossings"]),
    ("poincare", ("theta1", -1, 1, 3), ("omega1", -1, 1, 3), dict(energy=-5.0, method="dopri5"), ValueError, ["RK4"]),
    ("poincare", ("theta1", -1, 1, 3), ("omega1", -1, 1, 3), dict(energy=-5.0, direction="both"), ValueError, ["direction"]),
    ("poincare", ("theta1", -1, 1, 3), ("omega1", -1, 1, 3), dict(energy=-5.0, direction="up"), ValueError, ["direction"]),
    ("poincare", ("theta1", -1, 1, 3), ("omega1", -1, 1, 3), dict(energy=-5.0, section=("omega1", 0)), ValueError, ["section"]),
    ("poincare", ("theta1", -1, 1, 3), ("omega1", -1, 1, 3), dict(energy=-5.0, section=42), TypeError, ["section"]),
    ("poincare", ("theta1", -1, 1, 3), ("omega1", -1, 1, 3), dict(energy=-5.0, theta2=0.1), ValueError, ["theta2"]),
    ("poincare", ("theta1", -1, 1, 3), ("theta2", -1, 1, 3), dict(energy=-5.0), ValueError, ["omega1"]),
    ("flip", X, Y, dict(method="euler"), ValueError, ["method", "rk4"]),
    ("flip", X, Y, dict(method="dop853"), ValueError, ["dop853"]),
    ("flip", X, Y, dict(step=-0.01), ValueError, ["`step`"]),
    ("flip", X, Y, dict(step=float("nan")), ValueError, ["`step`"]),
    ("flip", X, Y, dict(rtol=1e-6), ValueError, ["`rtol`", "dopri5"]),
    ("flip", X, Y, dict(method="dopri5", step=0.1), ValueError, ["`step`"]),
    ("flip", X, Y, dict(method="dopri5", rtol=-1.0), ValueError, ["`rtol`"]),
    ("flip", X, Y, dict(t_end=-1.0), ValueError, ["t_end"]),
    ("flip", X, Y, dict(t_end=float("nan")), ValueError, ["t_end"]),
    ("flip", X, Y, dict(t_end=1e8), ValueError, ["1e9 steps"]),
    ("flip", X, Y, dict(m1=-1.0), ValueError, ["m1"]),
    ("flip", X, Y, dict(l2=float("nan")), ValueError, ["l2"]),
    ("flip", X, Y, dict(g=-9.81), ValueError, ["`g`"]),
    ("flip", X, Y, dict(c1=0.5), ValueError, ["c1", "rigid"]),
    ("flip", X, Y, dict(model="spring"), ValueError, ["model"]),
    ("flip", ("omega1", -1, 1, 3), Y, dict(theta1=float("inf")), ValueError, ["theta1"]),
    ("flip", X, Y, dict(omega1=1.0, p1=1.0), ValueError, ["omega1", "p1"]),
    ("flip", X, Y, dict(pendulum=dpend.Pendulum.point_masses(), m1=2.0), ValueError, ["pendulum", "m1"]),
    ("flip", X, Y, dict(pendulum="heavy"), TypeError, ["pendulum"]),
    ("ftle", X, Y, dict(d0=2.0), ValueError, ["--d0"]),
    ("ftle", X, Y, dict(d0=float("nan")), ValueError, ["--d0"]),
    ("ftle", X, Y, dict(renorm=0), ValueError, ["--renorm"]),
    ("ftle", X, Y, dict(renorm=-4), ValueError, ["--renorm"]),
    ("gali", X, Y, dict(k=5), ValueError, ["`k`", "2, 3 or 4"]),
    ("gali", X, Y, dict(k=-1), ValueError, ["`k`"]),
    ("megno", X, Y, dict(k=3), ValueError, ["--k", "gali"]),
    ("megno", X, Y, dict(method="dopri5"), ValueError, ["rk4"]),
    ("sali", X, Y, dict(renorm=0), ValueError, ["--renorm"]),
    ("flip", X, Y, dict(shard=(3, 2)), ValueError, ["`shard`", "K/N"]),
    ("flip", X, Y, dict(shard=(0, 2)), ValueError, ["`shard`"]),
    ("flip", X, Y, dict(shard=(1, 8)), ValueError, ["`shard`", "more shards than rows"]),
    ("flip", X, Y, dict(shard=(1, 2, 3)), TypeError, ["`shard`"]),
    ("flip", X, Y, dict(shard="a/b"), ValueError, ["`shard`"]),
    ("flip", X, Y, dict(preset="nonesuch"), ValueError, ["preset", "problem-s"]),
    ("flip", X, Y, dict(preset="paper-stiction-slow"), ValueError, ["friction"]),
    ("flip", X, Y, dict(config="/nonexistent/scenario.toml"), ValueError, ["scenario.toml"]),
    ("flip", X, Y, dict(dt=0.1), TypeError, ["dt"]),
]


@pytest.mark.parametrize("kind,x,y,kw,exc,words", BAD, ids=[f"bad-{i}" for i in range(len(BAD))])
def test_bad_arguments_are_refused_naming_them(kind, x, y, kw, exc, words):
    with pytest.raises(exc) as e:
        dpend.map(kind, x=x, y=y, **kw)
    msg = str(e.value)
    for w in words:
        assert w.lower() in msg.lower(), f"{w!r} not in {msg!r}"


@pytest.mark.parametrize(
    "kind,x,y,kw,flags",
    [
        ("flip", ("theta1", -1, 1, 0), Y, {}, []),
        ("flip", X, Y, dict(energy=1.0), ["--energy", "1"]),
        ("flip", X, Y, dict(rtol=1e-6), ["--rtol", "1e-6"]),
        ("flip", X, Y, dict(step=-0.5), ["--step=-0.5"]),
        ("flip", X, Y, dict(m1=-1.0), ["--m1=-1"]),
        ("flip", X, Y, dict(shard=(3, 2)), ["--shard", "3/2"]),
        ("ftle", X, Y, dict(d0=2.0), ["--d0", "2"]),
        ("poincare", ("theta1", -1, 1, 3), ("omega1", -1, 1, 3), dict(energy=-100.0), ["--energy=-100"]),
        ("poincare", ("theta1", -1, 1, 3), ("theta2", -1, 1, 3), dict(energy=-5.0), ["--energy=-5"]),
    ],
)
def test_refusals_are_the_cli_messages(tmp_path, kind, x, y, kw, flags):
    with pytest.raises(ValueError) as e:
        dpend.map(kind, x=x, y=y, **kw)
    stderr = cli_error(tmp_path, kind, x, y, *flags)
    assert str(e.value) in stderr, f"{e.value!s} not in the CLI's {stderr!r}"


def test_ctrl_c_stops_a_long_map_within_a_second():
    code = textwrap.dedent(
        """
        import sys, time
        import dpend
        print("ready", flush=True)
        try:
            dpend.map("ftle", x=("theta1", -3, 3, 512), y=("theta2", -3, 3, 512), t_end=1000.0)
        except KeyboardInterrupt:
            print("KeyboardInterrupt", time.monotonic(), flush=True)
            sys.exit(3)
        print("finished", flush=True)
        """
    )
    env = dict(os.environ, PYTHONPATH=str(PKG_DIR) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert p.stdout.readline().strip() == "ready"
        time.sleep(1.5)  # well into the map
        assert p.poll() is None, "the map ended before the interrupt"
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=10)
    finally:
        if p.poll() is None:
            p.kill()
    elapsed = time.monotonic() - t0
    assert p.returncode == 3, f"exit {p.returncode}: {out!r} {err!r}"
    t_raised = float(out.split()[1])
    assert t_raised - t0 < 1.0, f"KeyboardInterrupt {t_raised - t0:.2f} s after SIGINT"
    assert elapsed < 5.0


def test_a_map_releases_the_gil():
    # Long enough (about 0.5 s, in a debug or release build) that the other
    # thread gets many slices of the GIL.
    kw = dict(x=("theta1", -3, 3, 48), y=("theta2", -3, 3, 48), t_end=1.0)
    for _ in range(12):
        start = time.perf_counter()
        dpend.map("flip", **kw)
        took = time.perf_counter() - start
        if took > 0.4:
            break
        kw["t_end"] *= min(16.0, 0.6 / max(took, 1e-3))
    out = {}
    t = threading.Thread(target=lambda: out.setdefault("r", dpend.map("flip", **kw)))
    ticks = 0
    start = time.perf_counter()
    t.start()
    while t.is_alive():
        ticks += 1
        time.sleep(0.001)
    took = time.perf_counter() - start
    t.join()
    assert out["r"].values.shape == (48, 48)
    assert took > 0.2, f"the map took only {took:.3f} s: too short to tell"
    # With the GIL held for the map, the loop would run about once.
    assert ticks > 0.2 * took / 0.001, f"{ticks} ticks in {took:.2f} s"
    # And the result is the map's, undisturbed.
    assert out["r"] == dpend.map("flip", **kw)


def test_a_bad_simd_cap_is_refused_as_the_cli_refuses_it(tmp_path, monkeypatch):
    """DPEND_SIMD outside its table: ValueError naming it (the CLI: exit 2,
    the same words); a valid cap changes nothing in the values."""
    grid = dict(x=("theta1", -3.0, 3.0, 8), y=("theta2", -3.0, 3.0, 8), t_end=2.0)
    want = dpend.map("final", **grid).values
    monkeypatch.setenv("DPEND_SIMD", "sse9")
    with pytest.raises(ValueError, match=r'DPEND_SIMD="sse9".*auto, avx512, avx2 or baseline'):
        dpend.map("final", **grid)
    out = subprocess.run(
        [str(dpend_bin()), "map", "final", "--x=theta1=-3:3:8", "--y=theta2=-3:3:8", "--t-end", "2",
         "-o", str(tmp_path / "m.npy")],
        capture_output=True, text=True, env=dict(os.environ),
    )
    assert out.returncode == 2 and 'DPEND_SIMD="sse9"' in out.stderr, out.stderr
    assert not (tmp_path / "m.npy").exists()
    monkeypatch.setenv("DPEND_SIMD", "baseline")
    # (The cap in force was fixed at this process's first map; the check
    # still runs and accepts the value.)
    assert same_bits(dpend.map("final", **grid).values, want)
