"""The analyses' defaults are the CLI's: with the same options, the Python
functions and the `dpend` binary (target/debug/dpend or $DPEND_CLI; build
it with `cargo build -p dpend-cli`) give the same numbers, bit for bit."""

import csv
import io
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import dpend

ROOT = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("DPEND_CLI", ROOT / "target" / "debug" / "dpend"))



@pytest.fixture(autouse=True)
def _cli_built():
    # These comparisons are the point of the file: fail, do not skip.
    if not CLI.exists():
        pytest.fail(f"no dpend binary at {CLI}: build it with `cargo build -p dpend-cli` (or set DPEND_CLI)")


def run(*args):
    r = subprocess.run([str(CLI), *args, "--preset", "problem-s"], capture_output=True, text=True, check=True)
    return r.stdout


def table(*args):
    rows = list(csv.reader(io.StringIO(run(*args, "-q"))))
    return rows[0], np.array(rows[1:], dtype=float).T


@pytest.fixture
def s():
    return dpend.preset("problem-s")


def test_poincare_is_the_cli(s):
    cols, v = table("poincare", "--t-end", "60")
    r = dpend.poincare(s.pendulum, s.y0, 60.0)
    c = dict(zip(cols, v))
    assert np.array_equal(c["t"], r.t)
    assert np.array_equal(np.array([c["theta1"], c["theta2"], c["omega1"], c["omega2"]]), r.y)
    assert np.array_equal(np.array([c["x"], c["y"]]), r.points)
    assert np.array_equal(c["energy"], r.energy)
    can = dpend.poincare(s.pendulum, s.y0, 60.0, velocities=False)
    assert np.array_equal(np.array([c["p1"], c["p2"]]), can.y[2:])
    # Another section, direction and projection.
    cols, v = table("poincare", "--t-end", "60", "--section", "omega1=0.5", "--direction", "falling",
                    "--project", "theta2,p1", "--no-wrap")
    r = dpend.poincare(s.pendulum, s.y0, 60.0, section="omega1=0.5", direction="falling",
                       projection=("theta2", "p1"), wrap=False)
    c = dict(zip(cols, v))
    assert np.array_equal(c["t"], r.t) and np.array_equal(np.array([c["x"], c["y"]]), r.points)


def test_poincare_map_is_the_cli(s):
    cols, v = table("poincare", "--energy", "-10", "--seed-angle", "-2:2:3", "--seed-omega", "-3:3:3",
                    "--max-crossings", "30", "--t-end", "1000")
    m = dpend.poincare_map(s.pendulum, -10.0, seed_angle=(-2, 2, 3), seed_omega=(-3, 3, 3),
                           max_crossings=30, t_end=1000.0)
    c = dict(zip(cols, v))
    assert np.array_equal(c["orbit"], m.orbit) and np.array_equal(c["t"], m.t)
    assert np.array_equal(np.array([c["x"], c["y"]]), m.points)


@pytest.mark.parametrize("estimator", ["benettin", "separation", "spectrum"])
def test_lyapunov_is_the_cli(s, estimator):
    doc = json.loads(run("lyapunov", "--estimator", estimator, "--t-end", "40", "--format", "json", "-q"))
    rows = np.array(doc["rows"]).T
    r = dpend.lyapunov(s.pendulum, s.y0, 40.0, estimator=estimator)
    end = doc["end"] if "end" in doc else doc["summary"]
    if estimator == "benettin":
        assert end["exponent"] == r.exponent and end["uncertainty"] == r.uncertainty
        assert np.array_equal(rows[0], r.t) and np.array_equal(rows[1], r.history)
        assert end["segment_exponents"] == r.segment_exponents.tolist()
    elif estimator == "separation":
        assert end["slope"] == r.slope and end["stderr"] == r.stderr
        assert (end["fit_from"], end["fit_to"], end["fit_points"]) == (r.fit_from, r.fit_to, r.fit_points)
        assert np.array_equal(rows[0], r.t) and np.array_equal(rows[1], r.ln_d)
    else:
        assert end["exponents"] == r.exponents.tolist() and end["sum"] == r.sum
        assert end["uncertainty"] == r.uncertainty.tolist()
        assert np.array_equal(rows[0], r.t) and np.array_equal(rows[1:], r.history)


def test_classify_is_the_cli(s):
    doc = json.loads(run("classify", "--t-end", "40", "--format", "json"))
    c = dpend.classify(s.pendulum, s.y0, 40.0)
    e = doc["evidence"]
    assert doc["motion"] == c.motion and doc["reasons"] == c.reasons
    for k in ("lyapunov", "lyapunov_uncertainty", "lyapunov_half", "crossings", "section_dimension",
              "spectral_concentration"):
        assert e[k] == c[k], k
    assert tuple(e["occupied_boxes"]) == c.occupied_boxes and e["peaks_hz"] == c.peak_freqs.tolist()


@pytest.mark.parametrize("args,kwargs", [
    ([], {}),
    (["--about", "up-up", "--input", "both"], dict(about="up-up", input="both")),
    (["--about", "down-up", "--coordinates", "joint", "--elbow-first", "--input", "elbow"],
     dict(about="down-up", coordinates="joint", elbow_first=True, input="elbow")),
])
def test_linearize_is_the_cli(s, args, kwargs):
    doc = json.loads(run("linearize", *args, "--format", "json"))
    lin = dpend.linearize(s.pendulum, **kwargs)
    for k in ("A", "B", "C", "D", "W"):
        assert np.array_equal(np.array(doc[k], dtype=float).reshape(lin[k].shape), lin[k]), k
    assert doc["state"] == lin.state and doc["inputs"] == lin.inputs
    assert doc["stability"]["verdict"] == lin.stability
    assert doc["stability"]["unstable_directions"] == lin.unstable_directions
    for m, n in zip(doc["modes"], lin.modes):
        assert m["mu"] == n["mu"] and m["kind"] == n["kind"] and m["shape"] == n["shape"].tolist()
        assert m["omega"] == n["omega"] and m["growth_rate"] == n["growth_rate"]
    if doc["controllability"] is None:
        assert lin.controllability is None
    else:
        assert doc["controllability"]["rank"] == lin.controllability["rank"]
        assert doc["controllability"]["singular_values"] == lin.controllability["singular_values"].tolist()


def test_linerr_is_the_cli(s):
    cols, v = table("linerr", "--deflect", "1,4", "--degrees", "--joint", "elbow", "--t-end", "3")
    e = dpend.linerr(s.pendulum, [1, 4], degrees=True, joint="elbow", t_end=3.0)
    c = dict(zip(cols, v))
    n = len(e.t)
    assert np.array_equal(c["deflection"], np.repeat(e.deflections, n))
    assert np.array_equal(c["t"], np.tile(e.t, 2))
    assert np.array_equal(c["theta1"], e.nonlinear[:, 0].ravel())
    assert np.array_equal(c["theta2_lin"], e.linear[:, 1].ravel())
    assert np.array_equal(c["error1"], e.angle_error[:, 0].ravel())
    assert np.array_equal(c["error"], e.error.ravel())


def test_indicators_are_the_cli(s):
    cols, v = table("indicators", "--t-end", "40")
    r = dpend.indicators(s.pendulum, s.y0, 40.0)
    c = dict(zip(cols, v))
    for name in ("t", "megno", "mean_megno", "ln_norm", "fli", "sali"):
        assert np.array_equal(c[name], r[name]), name
    assert np.array_equal(np.array([c["gali2"], c["gali3"], c["gali4"]]), r.gali)


def test_orbits_are_the_cli(s):
    doc = json.loads(run("orbits", "--energy", "-20", "--seed", "0,1", "--format", "json", "-q"))
    o = dpend.periodic_orbit(s.pendulum, -20.0, (0.0, 1.0))
    c = dict(zip(doc["columns"], np.array(doc["rows"]).T))
    assert doc["summary"]["period"] == o.period and doc["summary"]["residual"] == o.residual
    assert np.array_equal(c["t"], o.t)
    assert np.array_equal(np.array([c["theta1"], c["theta2"], c["omega1"], c["omega2"]]), o.y)
    assert np.array_equal(np.array(doc["summary"]["monodromy"]), o.monodromy)
    doc = json.loads(run("orbits", "--energy", "-20", "--seed-angle", "-0.5:0.5:3", "--seed-omega", "-2:2:3",
                         "--format", "json", "-q"))
    found = dpend.search_periodic_orbits(s.pendulum, -20.0, seed_angle=(-0.5, 0.5, 3), seed_omega=(-2, 2, 3))
    assert [x["period"] for x in doc["summary"]["orbits"]] == [x.period for x in found]
