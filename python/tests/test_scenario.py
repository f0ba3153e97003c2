"""Scenario files: dpend.load_scenario against the file's TOML parsed here
(tomllib) and against the `dpend` CLI's own output and messages for the
same file."""

import math
import os
import pathlib
import shutil
import subprocess
import tomllib

import numpy as np
import pytest

import dpend

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "scenario.toml"


@pytest.fixture(scope="session")
def cli():
    """The `dpend` binary of this tree (target/debug/dpend), built here."""
    exe = ROOT / "target" / "debug" / "dpend"
    if shutil.which("cargo") is None:
        if not exe.exists():
            pytest.fail("no cargo to build the dpend CLI, and no target/debug/dpend")
    else:
        subprocess.run(["cargo", "build", "-q", "-p", "dpend-cli"], cwd=ROOT, check=True)
    return exe


def run_cli(cli, config, out, cwd):
    return subprocess.run([str(cli), "simulate", "--config", str(config), "-o", str(out), "-q"],
                          cwd=cwd, capture_output=True, text=True)


def read_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, k] for k, name in enumerate(header)}


def cli_error(cli, tmp_path, text):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    r = run_cli(cli, cfg, tmp_path / "out.csv", tmp_path)
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("error: ")
    return r.stderr[len("error: "):].strip(), cfg


def test_the_example_file_fields_match_its_toml():
    doc = tomllib.loads(EXAMPLE.read_text())
    s = dpend.load_scenario(EXAMPLE)
    assert s.preset == doc["preset"]
    m = doc["model"]
    assert m["kind"] == s.pendulum.kind == "point-mass"
    for k in ("m1", "m2", "l1", "l2", "g"):
        assert getattr(s.pendulum, k) == m[k], k
    ini = doc["initial"]
    assert not ini["degrees"]
    assert s.y0[0] == ini["theta1"] and s.y0[1] == ini["theta2"]
    # No omega in the file: the preset's (at rest).
    assert "omega1" not in ini and list(s.y0[2:]) == list(dpend.preset(doc["preset"]).y0[2:]) == [0.0, 0.0]
    np.testing.assert_allclose(s.pendulum.to_canonical(s.y0), s.y0_canonical, rtol=0, atol=0)
    sol = doc["solver"]
    assert s.method == sol["method"] and s.t_end == sol["t_end"] and s.dt == sol["dt"]
    assert "rtol" not in sol and s.rtol == s.atol == 1e-10  # the CLI's default
    assert s.step is None and s.h_max is None and s.max_steps == 100_000_000
    assert "friction" not in {k for k, v in doc.items() if v} and not s.has_forces
    assert s.friction is None and s.drives is None
    # The text gives the same scenario.
    t = dpend.Scenario.from_toml(EXAMPLE.read_text(), name=str(EXAMPLE))
    a, b = s.to_dict(), t.to_dict()
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], np.ndarray):
            assert np.array_equal(a[k], b[k]), k
        else:
            assert a[k] == b[k], k


def test_uncommented_blocks_and_degrees_follow_the_toml(tmp_path):
    text = """
preset = "problem-s"
[model]
kind = "rigid"
m1 = 2.0
c1 = 0.5
i1 = 0.0833
i2 = 0.01
[initial]
theta1 = 90
theta2 = 45
omega1 = 10
degrees = true
[solver]
method = "dop853"
rtol = 1e-8
atol = 1e-9
h_max = 0.1
max_steps = 1000000
t_end = 3.0
[friction]
shoulder = { damping = 0.05, kinetic = 1.4, breakaway = 2.0 }
elbow = { kinetic = 0.3 }
[drive]
shoulder = "sine:8,0.05"
pivot = "vertical:0.02,50"
"""
    doc = tomllib.loads(text)
    s = dpend.Scenario.from_toml(text)
    assert s.pendulum.kind == "rigid" and s.pendulum.m1 == 2.0 and s.pendulum.c1 == 0.5
    assert s.pendulum.i1 == doc["model"]["i1"] and s.pendulum.c2 == s.pendulum.l2
    np.testing.assert_allclose(s.y0, [math.pi / 2, math.pi / 4, math.radians(10), 0.0], rtol=1e-15)
    assert (s.method, s.rtol, s.atol, s.h_max, s.max_steps) == ("dop853", 1e-8, 1e-9, 0.1, 1_000_000)
    fr = doc["friction"]["shoulder"]
    assert (s.friction.shoulder.damping, s.friction.shoulder.kinetic, s.friction.shoulder.breakaway) == (
        fr["damping"], fr["kinetic"], fr["breakaway"])
    # breakaway defaults to the kinetic torque, damping to 0.
    assert s.friction.elbow == dpend.JointFriction(0.0, 0.3, 0.3)
    assert s.drives.shoulder == dpend.TorqueDrive.sine(8, 0.05)
    assert s.drives.elbow.kind == "none" and s.drives.pivot == dpend.PivotMotion.vertical(0.02, 50)
    assert s.has_forces


def test_presets_layer_under_the_file():
    s = dpend.Scenario.from_preset("paper-stiction-slow")
    pr = dpend.preset("paper-stiction-slow")
    assert s.pendulum == pr.pendulum and s.t_end == pr.t_end and s.dt == pr.dt
    assert np.array_equal(s.y0, pr.y0)
    assert s.friction.shoulder == dpend.JointFriction(0.05, 1.4, 2.0)
    assert s.friction.elbow == dpend.JointFriction(0.02, 0.3, 0.5)
    assert s.drives.shoulder == dpend.TorqueDrive.sine(8.0, 0.05)
    # The file overrides the preset (per joint); preset= overrides the
    # file's preset key.
    text = 'preset = "problem-s"\n[solver]\nt_end = 5.0\n[friction]\nelbow = { damping = 0.5 }\n'
    t = dpend.Scenario.from_toml(text, preset="paper-stiction-slow")
    assert t.preset == "paper-stiction-slow" and t.t_end == 5.0
    assert t.friction.shoulder == s.friction.shoulder and t.friction.elbow == dpend.JointFriction(0.5)
    u = dpend.Scenario.from_toml(text)
    assert u.preset == "problem-s" and u.pendulum == dpend.preset("problem-s").pendulum
    assert dpend.load_scenario(EXAMPLE, preset="problem-s").preset == "problem-s"


def compare(a, b, tol):
    assert a.shape == b.shape
    assert np.max(np.abs(a - b)) <= tol * max(1.0, np.max(np.abs(b)))


def test_the_example_runs_as_the_cli_runs_it(cli, tmp_path):
    out = tmp_path / "out.csv"
    r = run_cli(cli, EXAMPLE, out, ROOT)
    assert r.returncode == 0, r.stderr
    c = read_csv(out)
    s = dpend.load_scenario(EXAMPLE)
    sol = s.simulate()
    assert sol.t.size == c["t"].size == 2501
    compare(sol.t, c["t"], 1e-12)
    for k, name in enumerate(["theta1", "theta2", "omega1", "omega2"]):
        compare(sol.y[k], c[name], 1e-12)
    compare(sol.energy, c["energy"], 1e-12)
    can = s.simulate(velocities=False)
    compare(can.y[2], c["p1"], 1e-12)
    compare(can.y[3], c["p2"], 1e-12)
    assert s.warnings == []


FREE = [
    ("momenta, gauss6", '[model]\nkind = "rods"\nm2 = 0.7\n[initial]\ntheta1 = 1.0\ntheta2 = -0.5\np1 = 0.2\np2 = 0.1\n'
     '[solver]\nmethod = "gauss6"\nstep = 0.005\nt_end = 4.0\ndt = 0.02\n'),
    ("degrees, rk4", '[initial]\ntheta1 = 120\ntheta2 = 10\nomega2 = 30\ndegrees = true\n'
     '[solver]\nmethod = "rk4"\nstep = 0.002\nt_end = 3.0\n'),
    ("dop853, rigid", '[model]\nkind = "rigid"\nc1 = 0.4\ni1 = 0.05\ni2 = 0.02\n[initial]\ntheta1 = 2.0\ntheta2 = 2.5\n'
     '[solver]\nmethod = "dop853"\nrtol = 1e-12\natol = 1e-12\nh_max = 0.05\nt_end = 5.0\n'),
]


@pytest.mark.parametrize("what,text", FREE, ids=[f[0] for f in FREE])
def test_free_scenarios_run_as_the_cli_runs_them(cli, tmp_path, what, text):
    cfg = tmp_path / "s.toml"
    cfg.write_text(text)
    out = tmp_path / "out.csv"
    r = run_cli(cli, cfg, out, tmp_path)
    assert r.returncode == 0, r.stderr
    c = read_csv(out)
    s = dpend.load_scenario(cfg)
    sol, can = s.simulate(), s.simulate(velocities=False)
    compare(sol.t, c["t"], 1e-12)
    for k, name in enumerate(["theta1", "theta2", "omega1", "omega2"]):
        compare(sol.y[k], c[name], 1e-12)
    compare(can.y[2], c["p1"], 1e-12)
    compare(can.y[3], c["p2"], 1e-12)
    compare(sol.energy, c["energy"], 1e-12)
    assert sol.method == s.method


def test_a_friction_scenario_with_a_torque_table_runs_as_the_cli_runs_it(cli, tmp_path):
    table = tmp_path / "torque.csv"
    table.write_text("t,torque\n0,0\n1,0.8\n2.5,-0.6\n4,0\n")
    text = f"""
[model]
kind = "rods"
[initial]
theta1 = 0.8
theta2 = 0.2
omega2 = -0.5
[solver]
t_end = 6.0
dt = 0.005
rtol = 1e-11
atol = 1e-11
[friction]
shoulder = {{ damping = 0.05, kinetic = 0.4, breakaway = 0.6 }}
elbow = {{ damping = 0.02, kinetic = 0.1, breakaway = 0.15 }}
[drive]
shoulder = "sine:1.5,0.4"
elbow = "table:{table}"
"""
    cfg = tmp_path / "friction.toml"
    cfg.write_text(text)
    out = tmp_path / "out.csv"
    r = run_cli(cli, cfg, out, tmp_path)
    assert r.returncode == 0, r.stderr
    c = read_csv(out)
    s = dpend.load_scenario(cfg)
    assert s.has_forces and s.drives.elbow.kind == "table"
    sol = s.simulate()
    compare(sol.t, c["t"], 1e-12)
    for k, name in enumerate(["theta1", "theta2", "omega1", "omega2"]):
        compare(sol.y[k], c[name], 1e-12)
    compare(sol.energy, c["energy"], 1e-12)
    for j, joint in enumerate(["shoulder", "elbow"]):
        assert np.array_equal(sol.mode[j], c[f"{joint}_mode"].astype(np.int8))
        compare(sol.friction_torque[j], c[f"{joint}_friction"], 1e-12)
        compare(sol.joint_velocity[j], c[f"{joint}_velocity"], 1e-12)
    compare(sol.dissipated, c["dissipated"], 1e-12)
    compare(sol.work, c["work"], 1e-12)
    compare(sol.energy_balance, c["energy_balance"], 1e-12)
    assert sum(sol.n_switches) > 0 and np.any(sol.mode == 0)
    # The same through dpend.simulate_friction with the scenario's parts.
    direct = dpend.simulate_friction(s.pendulum, s.y0, s.t_end, friction=s.friction, drives=s.drives,
                                     dt=s.dt, rtol=s.rtol, atol=s.atol)
    compare(direct.y, sol.y, 1e-12)
    assert direct.n_switches == sol.n_switches


def test_the_stiction_preset_runs_as_the_cli_runs_it(cli, tmp_path):
    cfg = tmp_path / "p.toml"
    cfg.write_text('preset = "paper-stiction-fast"\n[solver]\nt_end = 3.0\n')
    out = tmp_path / "out.csv"
    r = run_cli(cli, cfg, out, tmp_path)
    assert r.returncode == 0, r.stderr
    c = read_csv(out)
    sol = dpend.load_scenario(cfg).simulate(sensors=True)
    for k, name in enumerate(["theta1", "theta2", "omega1", "omega2"]):
        compare(sol.y[k], c[name], 1e-12)
    assert np.array_equal(sol.mode[0], c["shoulder_mode"].astype(np.int8))
    assert "alpha" in sol and sol.alpha.shape == (2, sol.t.size)


BAD = [
    ("unknown key", 'preset = "problem-s"\n[solver]\nbogus = 1\n', "unknown field `bogus`"),
    ("negative friction", 'preset = "problem-s"\n[friction]\nshoulder = { kinetic = -1.0 }\n',
     "`shoulder.kinetic` = -1"),
    ("breakaway below kinetic", 'preset = "problem-s"\n[friction]\nelbow = { kinetic = 1.0, breakaway = 0.5 }\n',
     "elbow.breakaway"),
    ("NaN angle", "[initial]\ntheta1 = nan\ntheta2 = 0.0\n", "theta1"),
    ("NaN mass", 'preset = "problem-s"\n[model]\nm1 = nan\n', "m1"),
    ("bad drive", 'preset = "problem-s"\n[drive]\nshoulder = "sine:1"\n', "shoulder torque"),
    ("bad pivot", 'preset = "problem-s"\n[drive]\npivot = "vertical:-1,2"\n', "pivot.amplitude"),
    ("fixed step with friction", 'preset = "paper-stiction-slow"\n[solver]\nmethod = "rk4"\n',
     "need an adaptive method"),
    ("unknown preset", 'preset = "nope"\n', "unknown preset `nope`"),
    ("no angles", "[solver]\nt_end = 1.0\n", "no initial angles"),
    ("omega and p", "[initial]\ntheta1 = 1.0\ntheta2 = 0.0\nomega1 = 1.0\np1 = 1.0\n", "not both"),
    ("bad TOML", "[solver\n", "scenario file"),
    ("negative dt", 'preset = "problem-s"\n[solver]\ndt = -0.1\n', "`dt`"),
]


@pytest.mark.parametrize("what,text,expect", BAD, ids=[b[0] for b in BAD])
def test_bad_files_raise_the_clis_messages(cli, tmp_path, what, text, expect):
    msg, cfg = cli_error(cli, tmp_path, text)
    with pytest.raises(ValueError) as e:
        dpend.load_scenario(cfg)
    assert str(e.value) == msg
    assert expect in msg
    # From text too (the file's name is the one given).
    with pytest.raises(ValueError) as e:
        dpend.Scenario.from_toml(text, name=str(cfg))
    assert str(e.value) == msg


def test_a_bad_torque_table_raises_the_clis_message(cli, tmp_path):
    table = tmp_path / "t.csv"
    table.write_text("t,torque\n0,1\n1,x\n")
    msg, cfg = cli_error(cli, tmp_path, f'preset = "problem-s"\n[drive]\nelbow = "table:{table}"\n')
    assert "line 3" in msg and "`x`" in msg
    with pytest.raises(ValueError) as e:
        dpend.load_scenario(cfg)
    assert str(e.value) == msg
    with pytest.raises(ValueError) as e:
        dpend.TorqueDrive.from_csv(table, joint="elbow")
    assert str(e.value) == msg
    with pytest.raises(ValueError, match="cannot read torque table"):
        dpend.TorqueDrive.from_csv(tmp_path / "missing.csv")


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(ValueError, match="cannot read scenario file"):
        dpend.load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="folder"):
        dpend.load_scenario(tmp_path)
    with pytest.raises(TypeError):
        dpend.load_scenario(3.5)
    free = dpend.Scenario.from_preset("problem-s")
    with pytest.raises(ValueError, match="sensors"):
        free.simulate(sensors=True)
    assert "problem-s" in repr(free)
