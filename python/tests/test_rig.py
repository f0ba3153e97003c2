"""A lab rig's parameter file in Python: dpend.load_params against the file
read by hand, the rig's run against its own equations (the issue's block in
the rig's relative coordinates, integrated by SciPy), and against the
`dpend` binary (`simulate --params`, `map --params`) bit for bit; scenario
files with [rig]; torque limits; bad files."""

from __future__ import annotations

import pickle
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dpend
from test_map import cli_map, dpend_bin, same_bits

REPO = Path(__file__).resolve().parents[2]
DFKI = REPO / "data" / "dfki" / "model_parameters.yml"


def by_hand(path: Path) -> dict[str, float]:
    """The parameter file's `key: value` lines, read without dpend."""
    out = {}
    for line in path.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            k, v = line.split(":")
            out[k.strip()] = float(v)
    return out


def load(path=DFKI):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return dpend.load_params(path)


def test_load_params_reads_the_file():
    with pytest.warns(UserWarning, match="inertia about its centre of mass is negative"):
        rig = dpend.load_params(str(DFKI))
    want = by_hand(DFKI)
    assert rig.to_dict() == want
    assert (rig.I1, rig.Ir, rig.gr, rig.tl2) == (want["I1"], want["Ir"], want["gr"], want["tl2"])
    p = rig.pendulum
    assert p.kind == "rig"
    # The pendulum's link 2 inertia about its centre of mass is I2 − m2 r2².
    assert p.i2 == pytest.approx(want["I2"] - want["m2"] * want["r2"] ** 2, rel=1e-14)
    f = rig.friction
    assert f.atan_sharpness == 100.0
    assert (f.shoulder.damping, f.shoulder.kinetic, f.elbow.kinetic) == (want["b1"], want["cf1"], want["cf2"])
    assert rig.torque_limits == (10.0, 10.0)
    d = rig.drives("sine:12,1")
    assert d.torque_limit == (10.0, 10.0)
    # Rebuilt bit for bit by pickling (the rig's parameters are kept).
    keys = ("m1", "m2", "l1", "l2", "r1", "r2", "I1", "I2", "Ir", "gr", "g")
    with pytest.warns(UserWarning, match="negative"):
        assert pickle.loads(pickle.dumps(p)) == p
    with pytest.warns(UserWarning, match="negative"):
        assert p == dpend.Pendulum.rig(**{k: want[k] for k in keys})
    assert pickle.loads(pickle.dumps(d)) == d


def rig_rhs(r: dict[str, float], tau):
    """The rig's model in its own relative coordinates (q1, q2, q̇1, q̇2),
    the block of the issue term for term, with the torque clipped to ±tl."""

    def f(t, x):
        q1, q2, v1, v2 = x
        m1, m2, l1, r1, r2 = r["m1"], r["m2"], r["l1"], r["r1"], r["r2"]
        I1, I2, Ir, gr, g = r["I1"], r["I2"], r["Ir"], r["gr"], r["g"]
        k = m2 * l1 * r2
        M = np.array(
            [
                [I1 + I2 + m2 * l1**2 + 2 * k * np.cos(q2) + gr**2 * Ir + Ir, I2 + k * np.cos(q2) - gr * Ir],
                [I2 + k * np.cos(q2) - gr * Ir, I2 + gr**2 * Ir],
            ]
        )
        s = k * np.sin(q2)
        C = np.array([[-2 * s * v2, -s * v2], [s * v1, 0.0]])
        G = np.array(
            [
                -m1 * g * r1 * np.sin(q1) - m2 * g * (l1 * np.sin(q1) + r2 * np.sin(q1 + q2)),
                -m2 * g * r2 * np.sin(q1 + q2),
            ]
        )
        v = np.array([v1, v2])
        F = np.array([r["b1"], r["b2"]]) * v + np.array([r["cf1"], r["cf2"]]) * np.arctan(100 * v)
        u = np.clip(tau(t), [-r["tl1"], -r["tl2"]], [r["tl1"], r["tl2"]])
        a = np.linalg.solve(M, u - C @ v + G - F)
        return [v1, v2, a[0], a[1]]

    return f


def test_the_rigs_run_is_its_own_equations():
    """dpend's absolute-angle form with rotors, friction cf·atan(100 v) and a
    12 N m drive clipped to 10 N m, against the rig's equations by SciPy."""
    rig = load()
    r = by_hand(DFKI)
    y0 = [0.5, 1.7, 0.3, 0.0]  # θ1, θ2 (absolute), ω1, ω2
    t = np.linspace(0, 2, 41)
    sol = dpend.simulate_friction(
        rig.pendulum, y0, 2.0, friction=rig.friction, drives=rig.drives("sine:12,1"),
        rtol=1e-12, atol=1e-12, t_eval=t,
    )
    tau = lambda t: np.array([12 * np.sin(2 * np.pi * t), 0.0])  # noqa: E731
    x0 = [y0[0], y0[1] - y0[0], y0[2], y0[3] - y0[2]]
    ref = solve_ivp(rig_rhs(r, tau), (0, 2), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)
    q1, q2 = ref.y[0], ref.y[1]
    assert np.max(np.abs(sol.y[0] - q1)) < 1e-7
    assert np.max(np.abs(sol.y[1] - (q1 + q2))) < 1e-7
    # The drive torque is the clipped one.
    assert np.max(np.abs(sol.drive_torque[0])) == 10.0
    # Without the limit, the run is another.
    free = dpend.simulate_friction(
        rig.pendulum, y0, 2.0, friction=rig.friction, drives=dpend.Drives("sine:12,1"), rtol=1e-12, atol=1e-12, t_eval=t,
    )
    assert np.max(np.abs(free.y[0] - sol.y[0])) > 1e-3


def csv(out: str):
    lines = out.strip().splitlines()
    return lines[0].split(","), np.array([[float(v) for v in l.split(",")] for l in lines[1:]])


def test_simulate_params_is_the_cli_run(tmp_path):
    rig = load()
    cmd = [str(dpend_bin()), "simulate", "--params", str(DFKI), "--theta1", "0.5", "--theta2", "1.2",
           "--omega1", "0.3", "--t-end", "2", "--dt", "0.05", "--shoulder-torque", "sine:12,1", "-q"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    head, rows = csv(r.stdout)
    sol = dpend.simulate_friction(rig.pendulum, [0.5, 1.2, 0.3, 0.0], 2.0, friction=rig.friction,
                                  drives=rig.drives(shoulder="sine:12,1"), dt=0.05)
    assert head[:5] == ["t", "theta1", "theta2", "omega1", "omega2"]
    assert same_bits(rows[:, 0].copy(), sol.t)
    assert same_bits(rows[:, 1:5].T.copy(), sol.y)


def test_map_of_a_rig_is_the_cli_map(tmp_path):
    """A rig pendulum in dpend.map is `dpend map --params`: the same values
    bit for bit; the side files differ only by what the CLI's file adds (its
    friction and limits, which a map does not use)."""
    rig = load()
    x, y = ("theta1", -2.0, 2.0, 7), ("theta2", -1.0, 1.0, 4)
    r = dpend.map("ftle", x=x, y=y, pendulum=rig.pendulum, t_end=2.0)
    values, side = cli_map(tmp_path, "ftle", x, y, "--params", str(DFKI), "--t-end", "2")
    assert same_bits(r.values, values)
    assert side.pop("rig_not_used")["cf1"] == 0.093
    assert r.meta == side
    assert r.meta["pendulum"]["rig"]["Ir"] == rig.Ir
    # A parameter axis over the rig keeps its rotors (the map's own m2 axis).
    m = dpend.map("energy-error", x=x, y=("m2", 0.4, 0.8, 3), pendulum=rig.pendulum, t_end=1.0, theta2=0.3)
    values, _ = cli_map(tmp_path, "energy-error", x, ("m2", 0.4, 0.8, 3), "--params", str(DFKI),
                        "--t-end", "1", "--theta2", "0.3", name="m2")
    assert same_bits(m.values, values)


def test_scenario_files_read_rig_sections(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "rig.yml").write_text(DFKI.read_text())
    f = tmp_path / "sub" / "s.toml"
    f.write_text('[rig]\nparams = "rig.yml"\ntl1 = 5.0\n[initial]\ntheta1 = 0.5\ntheta2 = 1.0\n'
                 '[drive]\nshoulder = "constant:8"\n[solver]\nt_end = 1.0\n')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        s = dpend.load_scenario(f)
    rig = load()
    assert s.rig.tl1 == 5.0 and s.rig.Ir == rig.Ir
    assert s.pendulum == rig.pendulum
    assert s.friction == rig.friction
    assert s.drives.torque_limit == (5.0, 10.0)
    assert any("negative" in w for w in s.warnings)
    sol = s.simulate()
    want = dpend.simulate_friction(rig.pendulum, [0.5, 1.0, 0.0, 0.0], 1.0, friction=rig.friction,
                                   drives=dpend.Drives("constant:5"), rtol=1e-10, atol=1e-10, dt=0.01)
    assert same_bits(sol.y, want.y)
    # From text, a relative path is the current folder's; --params' errors name the key.
    with pytest.raises(ValueError, match=r"\[model\] key `m1`"):
        dpend.Scenario.from_toml(f'[rig]\nparams = "{DFKI}"\n[model]\nm1 = 2.0\n[initial]\ntheta1 = 0.1\ntheta2 = 0.0\n')


def test_bad_files_and_limits_raise_naming_them(tmp_path):
    bad = tmp_path / "bad.yml"
    bad.write_text(DFKI.read_text().replace("cf2: 0.078", "cf2: fast"))
    with pytest.raises(ValueError, match=r"bad\.yml.*`cf2` \(line \d+\)"):
        dpend.load_params(bad)
    with pytest.raises(ValueError, match="none.yml"):
        dpend.load_params(tmp_path / "none.yml")
    bad.write_text(DFKI.read_text().replace("Ir:", "ir:"))
    with pytest.raises(ValueError, match="unknown key `ir`"):
        dpend.load_params(bad)
    with pytest.raises(ValueError, match="torque_limit.shoulder"):
        dpend.Drives("constant:1", torque_limit=(0.0, 1.0))
    d = dpend.Drives("constant:5", torque_limit=(2.0, float("inf")))
    assert "torque_limit=(2, inf)" in repr(d)
    # A clipped constant torque is the constant at the limit, to the bit.
    p = dpend.Pendulum.point_masses()
    a = dpend.simulate_friction(p, [0.2, 0, 0, 0], 1.0, drives=d, dt=0.1)
    b = dpend.simulate_friction(p, [0.2, 0, 0, 0], 1.0, drives=dpend.Drives("constant:2"), dt=0.1)
    assert same_bits(a.y, b.y)
