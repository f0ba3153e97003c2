"""The analyses (dpend.poincare, poincare_map, energy_seed, lyapunov,
classify, power_spectrum, linearize, jacobian, linearization_error) against
independent references: SciPy's solve_ivp with events on the Lagrangian
equations, finite-difference Jacobians in NumPy, the analytic normal modes
and growth rates of m = l = 1 (ω² = g (2 ∓ √2)), the matrix exponential of
SciPy, NumPy's eigenvalues, ranks and FFT, and the symmetries of a
Hamiltonian flow."""

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

import dpend
from conftest import energy_velocities, lagrange_rhs

G = 9.81
S0 = [2.0, 2.5, 0.0, 0.0]  # problem S
W_FAST = math.sqrt(G * (2 + math.sqrt(2)))
W_SLOW = math.sqrt(G * (2 - math.sqrt(2)))


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def scipy_crossings(f, y0, t_end, coord=1, tol=1e-12):
    """Crossings of θ_coord = 0 (mod 2π) rising, by SciPy's event location."""

    def g(t, y):
        return math.sin(y[coord])

    g.direction = 1.0
    sol = solve_ivp(f, (0, t_end), y0, method="DOP853", rtol=tol, atol=tol, events=g)
    t, y = sol.t_events[0], sol.y_events[0].T
    # sin θ = 0 at θ = π + 2πk too; a start on the section is no crossing.
    keep = (np.cos(y[coord]) > 0) & (t > 1e-9)
    return t[keep], y[:, keep]


# --- Poincaré sections ------------------------------------------------------


@pytest.mark.parametrize("y0,t_end,atol", [([0.5, 0.3, 0.0, 0.0], 60.0, 1e-8), (S0, 8.0, 1e-5)])
def test_poincare_crossings_agree_with_scipy_events(unit, y0, t_end, atol):
    # A regular orbit for a long time, problem S (chaotic) for a short one.
    t_ref, y_ref = scipy_crossings(lagrange_rhs(1, 1, 1, 1, G), y0, t_end)
    r = dpend.poincare(unit, y0, t_end, rtol=1e-12, atol=1e-12)
    assert isinstance(r, dpend.PoincareResult) and r.n_crossings == len(t_ref) > 3
    assert r.t.shape == (len(t_ref),) and r.y.shape == (4, len(t_ref))
    assert r.points.shape == (2, len(t_ref)) and r.t.dtype == np.float64
    assert np.max(np.abs(r.t - t_ref)) < atol
    assert np.max(np.abs(r.y - y_ref)) < 100 * atol
    # On the section, rising, projected on (θ1 wrapped, ω1).
    assert np.max(np.abs(np.sin(r.y[1]))) < 1e-9 and np.all(r.y[3] > 0)
    assert np.allclose(r.points[0], wrap(r.y[0]), atol=1e-15)
    assert np.array_equal(r.points[1], r.y[2])
    e0 = energy_velocities(1, 1, 1, 1, G, np.array(y0))
    assert np.allclose(r.energy, e0, atol=1e-8)
    assert np.allclose(energy_velocities(1, 1, 1, 1, G, r.y), e0, atol=1e-8)
    assert r.section == "theta2" and r.direction == "rising" and r.projection == ("theta1", "omega1")


def test_poincare_section_on_theta1_projects_on_link_2(unit):
    y0 = [0.4, -0.6, 0.0, 0.0]
    t_ref, y_ref = scipy_crossings(lagrange_rhs(1, 1, 1, 1, G), y0, 40.0, coord=0)
    r = dpend.poincare(unit, y0, 40.0, section="theta1", rtol=1e-12, atol=1e-12)
    assert r.projection == ("theta2", "omega2")
    assert np.max(np.abs(r.t - t_ref)) < 1e-8
    assert np.allclose(r.points, [wrap(y_ref[1]), y_ref[3]], atol=1e-7)


def test_poincare_directions_and_other_sections(unit):
    y0 = [0.5, 0.3, 0.0, 0.0]
    up = dpend.poincare(unit, y0, 30.0)
    down = dpend.poincare(unit, y0, 30.0, direction="falling")
    both = dpend.poincare(unit, y0, 30.0, direction="both")
    assert np.all(down.y[3] < 0)
    assert np.allclose(np.sort(np.concatenate([up.t, down.t])), both.t, atol=1e-9)
    # A velocity section, given as the CLI's COORD=VALUE: ω1 = 0.5 falling.
    v = dpend.poincare(unit, y0, 30.0, section="omega1=0.5", direction="falling",
                       projection="theta1,theta2")
    assert v.section == "omega1" and v.value == 0.5 and v.n_crossings > 5
    assert np.allclose(v.y[2], 0.5, atol=1e-9)
    assert np.allclose(v.points, v.y[:2], atol=1e-15)
    # No modulo: only θ2 = 0 itself (a small orbit never leaves (−π, π), so same).
    nm = dpend.poincare(unit, y0, 30.0, modulo=False)
    assert np.allclose(nm.t, up.t, atol=1e-9)
    # max_crossings stops the run.
    assert dpend.poincare(unit, y0, 30.0, max_crossings=3).n_crossings == 3


def test_poincare_canonical_states(unit):
    a = dpend.poincare(unit, S0, 10.0)
    b = dpend.poincare(unit, unit.to_canonical(S0), 10.0, velocities=False)
    assert np.allclose(unit.to_velocities(b.y), a.y, atol=1e-12)
    assert np.array_equal(a.t, b.t)


def test_energy_seed_solves_the_energy_equation(unit):
    for e, angle, omega in [(-15.0, 0.5, 0.0), (-5.0, -1.0, 2.0), (3.0, 2.0, -1.0)]:
        for direction, sign in [("rising", 1), ("falling", -1)]:
            y = dpend.energy_seed(unit, e, angle, omega, direction=direction)
            assert y.shape == (4,)
            assert y[0] == angle and y[1] == 0.0 and sign * y[3] > 0
            assert y[2] == pytest.approx(omega, abs=1e-14)  # through the momenta
            assert energy_velocities(1, 1, 1, 1, G, y) == pytest.approx(e, abs=1e-12)
    # Below the minimum of the energy (−29.43 J): nothing.
    assert dpend.energy_seed(unit, -40.0, 0.0, 0.0) is None
    # On θ1 = 0.2: the other angle is θ2.
    y = dpend.energy_seed(unit, -10.0, 0.3, 1.0, section="theta1", value=0.2)
    assert y[0] == 0.2 and y[1] == 0.3 and y[2] > 0
    assert y[3] == pytest.approx(1.0, abs=1e-14)
    assert energy_velocities(1, 1, 1, 1, G, y) == pytest.approx(-10.0, abs=1e-12)


def test_poincare_map_at_fixed_energy(unit):
    e = -12.0
    m = dpend.poincare_map(unit, e, seed_angle=(-2.5, 2.5, 4), seed_omega=(-6, 6, 3),
                           max_crossings=40, t_end=2000.0)
    assert isinstance(m, dpend.PoincareMap)
    assert m.seeds.shape == (2, 12) and m.seed_used.shape == (12,)
    # The grid: angle-major, ends included.
    assert np.allclose(m.seeds[0], np.repeat(np.linspace(-2.5, 2.5, 4), 3))
    assert np.allclose(m.seeds[1], np.tile([-6.0, 0.0, 6.0], 4))
    # A seed is used exactly when it is inside the allowed region.
    allowed = [dpend.energy_seed(unit, e, a, w) is not None for a, w in m.seeds.T]
    assert m.seed_used.tolist() == allowed and 0 < sum(allowed) < 12
    u = int(m.seed_used.sum())
    assert m.y0.shape == (4, u) and m.seed_index.tolist() == np.flatnonzero(m.seed_used).tolist()
    assert m.counts.tolist() == [40] * u and m.n_crossings == 40 * u
    assert m.t.shape == (40 * u,) and m.y.shape == (4, 40 * u) and m.points.shape == (2, 40 * u)
    assert np.array_equal(m.orbit, np.repeat(m.seed_index, 40))
    # Every crossing and every start on the energy surface and the section.
    assert np.allclose(energy_velocities(1, 1, 1, 1, G, m.y), e, atol=1e-8)
    assert np.allclose(energy_velocities(1, 1, 1, 1, G, m.y0), e, atol=1e-12)
    assert np.max(np.abs(np.sin(m.y[1]))) < 1e-9 and np.all(m.y[3] > 0)
    # Per seed: the orbit's own crossings, as one orbit run from its start.
    assert len(m.orbits) == u
    for j in (0, u - 1):
        o = m.orbits[j]
        assert isinstance(o, dpend.PoincareResult) and o.n_crossings == 40
        assert np.array_equal(o.seed, m.seeds[:, o.seed_index])
        one = dpend.poincare(unit, o.y0, 2000.0, max_crossings=40)
        assert np.allclose(one.t, o.t, atol=1e-9) and np.allclose(one.points, o.points, atol=1e-7)
    # Below the lowest energy no seed is allowed: an empty map.
    none = dpend.poincare_map(unit, -40.0, seed_angle=(-1, 1, 2), seed_omega=(-1, 1, 2))
    assert none.n_crossings == 0 and none.y.shape == (4, 0) and none.y0.shape == (4, 0)
    assert not none.seed_used.any() and none.orbits == []
    # Explicit seeds give the same map.
    m2 = dpend.poincare_map(unit, e, seeds=m.seeds, max_crossings=40, t_end=2000.0)
    assert np.array_equal(m2.t, m.t) and np.array_equal(m2.points, m.points)


def test_poincare_map_first_crossing_matches_scipy(unit):
    e = -15.0
    m = dpend.poincare_map(unit, e, seeds=[[0.5], [1.0]], max_crossings=10, rtol=1e-12, atol=1e-12)
    t_ref, y_ref = scipy_crossings(lagrange_rhs(1, 1, 1, 1, G), m.y0[:, 0], m.t[-1] + 0.01)
    assert len(t_ref) == 10
    assert np.max(np.abs(m.t - t_ref)) < 1e-7


@pytest.mark.parametrize("kwargs,name", [
    (dict(section="theta3"), "section"),
    (dict(section="theta2=abc"), "section"),
    (dict(section="theta2=1", value=1.0), "value"),
    (dict(value=float("nan")), "value"),
    (dict(direction="up"), "direction"),
    (dict(projection=("theta1",)), "projection"),
    (dict(projection="theta1,q"), "projection"),
    (dict(max_crossings=0), "max_crossings"),
    (dict(max_crossings=-3), "max_crossings"),
    (dict(max_steps=-1), "max_steps"),
    (dict(method="rk4"), "method"),
    (dict(method="euler"), "method"),
    (dict(rtol=2.0), "rtol"),
    (dict(atol=-1.0), "atol"),
    (dict(h_max=0.0), "h_max"),
    (dict(max_steps=0), "max_steps"),
])
def test_poincare_bad_arguments(unit, kwargs, name):
    with pytest.raises(ValueError, match=f"`{name}`"):
        dpend.poincare(unit, S0, 10.0, **kwargs)


def test_poincare_bad_starts_and_times(unit):
    for y0 in ([1.0, 2.0, 3.0], [[1, 2], [3, 4]], [np.nan, 0, 0, 0], [0, 0, np.inf, 0]):
        with pytest.raises(ValueError, match="y0|theta|omega"):
            dpend.poincare(unit, y0, 10.0)
    with pytest.raises(TypeError, match="y0"):
        dpend.poincare(unit, "abcd", 10.0)
    for t in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="t_end"):
            dpend.poincare(unit, S0, t)
    with pytest.raises(TypeError):
        dpend.poincare(unit, S0, 10.0, projection=3)


def test_poincare_map_bad_arguments(unit):
    bad = [
        (dict(seed_angle=(-1, 1, 0)), "seed_angle"),
        (dict(seed_omega=(-1, float("nan"), 3)), "seed_omega"),
        (dict(seed_angle=(-1, 1, 5000)), "seed_angle"),
        (dict(seeds=[[0.0, 1.0]]), "seeds"),
        (dict(seeds=np.zeros((2, 0))), "seeds"),
        (dict(seeds=[[np.nan], [0.0]]), "seeds"),
        (dict(seeds=[[0.0], [0.0]], seed_angle=(-1, 1, 3)), "seeds"),
        (dict(section="omega1"), "section"),
        (dict(direction="both"), "direction"),
        (dict(max_crossings=0), "max_crossings"),
        (dict(max_crossings=-1), "max_crossings"),
        (dict(seed_angle=(-1, 1, -2)), "seed_angle"),
        (dict(t_end=-1.0), "t_end"),
    ]
    for kwargs, name in bad:
        with pytest.raises(ValueError, match=f"`{name}`"):
            dpend.poincare_map(unit, -10.0, **kwargs)
    with pytest.raises(ValueError, match="`energy`"):
        dpend.poincare_map(unit, float("nan"))
    with pytest.raises(TypeError, match="seed_angle"):
        dpend.poincare_map(unit, -10.0, seed_angle="-1:1:3")
    with pytest.raises(ValueError, match="`angle`"):
        dpend.energy_seed(unit, -10.0, float("inf"), 0.0)
    with pytest.raises(ValueError, match="`section`"):
        dpend.energy_seed(unit, -10.0, 0.0, 0.0, section="p1")


# --- Lyapunov exponents -----------------------------------------------------


def test_benettin_problem_s(unit):
    r = dpend.lyapunov(unit, S0, 210.0)
    assert isinstance(r, dpend.LyapunovResult) and r.estimator == "benettin"
    assert 0.8 < r.exponent < 2.5 and 0 < r.uncertainty < 0.3
    # History: one entry per renormalisation after the 10 s transient.
    assert r.t.shape == r.history.shape == (200,)
    assert np.allclose(r.t, 10.0 + np.arange(1, 201)) and r.history[-1] == r.exponent
    # Equal blocks: the estimate is their mean; the uncertainty their standard error.
    seg = r.segment_exponents
    assert seg.shape == (10,) and np.mean(seg) == pytest.approx(r.exponent, rel=1e-12)
    assert np.std(seg, ddof=1) / math.sqrt(10) == pytest.approx(r.uncertainty, rel=1e-9)
    assert r.averaging_time == 200.0 and r.nfev > 0 and r.t_end == 210.0


def test_spectrum_is_hamiltonian_and_matches_benettin(unit):
    b = dpend.lyapunov(unit, S0, 210.0)
    s = dpend.lyapunov(unit, S0, 210.0, estimator="spectrum")
    lam = s.exponents
    assert lam.shape == (4,) and s.uncertainty.shape == (4,)
    assert np.all(np.diff(lam) <= 0)
    # Liouville: the sum vanishes; symplectic: the exponents pair as ±λ.
    assert abs(s.sum) < 1e-6 and abs(lam.sum() - s.sum) < 1e-12
    assert abs(lam[0] + lam[3]) < 1e-5 and abs(lam[1] + lam[2]) < 1e-5
    assert lam[0] > 0.8
    # The same orbit: λ1 within the two estimates' uncertainties of Benettin's.
    assert abs(lam[0] - b.exponent) < 3 * math.hypot(b.uncertainty, s.uncertainty[0]) + 0.05
    assert s.t.shape == (200,) and s.history.shape == (4, 200)
    assert np.array_equal(s.history[:, -1], lam)
    assert s.segment_exponents.shape == (4, 10)
    # The final state is on the energy surface of the start.
    e0 = energy_velocities(1, 1, 1, 1, G, np.array(S0))
    assert energy_velocities(1, 1, 1, 1, G, s.final_state) == pytest.approx(e0, abs=1e-6)
    # Sequential and split between two threads agree to the tolerance (on a
    # regular orbit: on a chaotic one the difference grows like the orbit's).
    y = [0.5, 0.3, 0.0, 0.0]
    q = dpend.lyapunov(unit, y, 40.0, estimator="spectrum", parallel=False)
    r = dpend.lyapunov(unit, y, 40.0, estimator="spectrum", parallel=True)
    assert q.parallel is False and r.parallel is True
    assert np.allclose(q.exponents, r.exponents, atol=1e-6)


def test_regular_orbit_has_zero_exponents(unit):
    y0 = [0.1, 0.12, 0.0, 0.0]
    b = dpend.lyapunov(unit, y0, 210.0)
    assert abs(b.exponent) < 0.05
    s = dpend.lyapunov(unit, y0, 210.0, estimator="spectrum")
    assert np.max(np.abs(s.exponents)) < 0.1


def test_exponents_at_the_up_up_equilibrium_are_its_growth_rates(unit):
    # At the inverted equilibrium the linearization's growth rates
    # sqrt(g (2 ± √2)) (analytic for m = l = 1) are the exponents.
    # d0 well above the integration error of the states (of order π rtol).
    up = [math.pi, math.pi, 0.0, 0.0]
    tol = dict(rtol=1e-12, atol=1e-12)
    # A 3 s transient turns the vectors onto the unstable directions; the
    # orbit stays at the top (sin π = 1.2e-16 grows to ~1e-6 by t = 4 s).
    b = dpend.lyapunov(unit, up, 4.0, transient=3.0, tau=0.25, segments=2, d0=1e-6, **tol)
    assert b.exponent == pytest.approx(W_FAST, rel=2e-4)
    s = dpend.lyapunov(unit, up, 5.0, estimator="spectrum", transient=3.0, tau=0.25, segments=2, **tol)
    assert np.allclose(s.exponents, [W_FAST, W_SLOW, -W_SLOW, -W_FAST], rtol=1e-4)
    # The paper's fit: ln d grows at the largest rate, from the start when
    # the separation is along the unstable eigenvector (canonical: p = M ω).
    lin = dpend.linearize(unit, "up-up")
    k = int(np.argmax(lin.eigenvalues.real))
    v = lin.eigenvectors[:, k].real
    u = np.concatenate([v[:2], mass_matrix(unit, math.pi, math.pi) @ v[2:]])
    f = dpend.lyapunov(unit, up, 3.0, estimator="separation", fit=(0.5, 2.0), direction=u, **tol)
    assert f.slope == pytest.approx(W_FAST, rel=1e-4)
    assert 0.5 <= f.fit_from < 0.52 and 1.98 < f.fit_to <= 2.0 and f.fit_points == 151


def test_separation_series(unit):
    r = dpend.lyapunov(unit, S0, estimator="separation")
    assert r.t_end == 30.0 and r.dt == 0.01
    assert r.t.shape == r.ln_d.shape == (3001,) and np.allclose(np.diff(r.t), 0.01)
    assert r.ln_d[0] == pytest.approx(math.log(1e-8), abs=1e-6)  # y0 + d0 u rounds
    assert 0.5 < r.slope < 4.0 and r.stderr > 0 and r.fit_points >= 3
    # The fit is the least-squares line through the series over its range.
    k = (r.t >= r.fit_from) & (r.t <= r.fit_to)
    slope, intercept = np.polyfit(r.t[k], r.ln_d[k], 1)
    assert slope == pytest.approx(r.slope, rel=1e-9) and intercept == pytest.approx(r.intercept, rel=1e-9)
    # An explicit direction and d0.
    r2 = dpend.lyapunov(unit, S0, 10.0, estimator="separation", d0=1e-6, direction=[1, 0, 0, 0], dt=0.1)
    assert r2.ln_d[0] == pytest.approx(math.log(1e-6), abs=1e-8) and r2.t.shape == (101,)


@pytest.mark.parametrize("kwargs,name", [
    (dict(estimator="wolf"), "estimator"),
    (dict(d0=0.0), "d0"),
    (dict(d0=2.0), "d0"),
    (dict(tau=-1.0), "tau"),
    (dict(tau=float("nan")), "tau"),
    (dict(segments=1), "segments"),
    (dict(segments=-4), "segments"),
    (dict(estimator="spectrum", max_steps=-1), "max_steps"),
    (dict(transient=-1.0), "transient"),
    (dict(t_end=5.0), "t_end"),  # not beyond the 10 s transient
    (dict(t_end=float("inf")), "t_end"),
    (dict(t_end=15.0, tau=2.0, segments=10), "t_end − transient"),
    (dict(direction=[0, 0, 0, 0]), "direction"),
    (dict(direction=[1, 0, 0]), "direction"),
    (dict(method="gauss6"), "method"),
    (dict(rtol=0.0), "rtol"),
    (dict(dt=0.1), "dt"),  # does not apply to benettin
    (dict(fit=(1, 2)), "fit"),
    (dict(estimator="spectrum", d0=1e-6), "d0"),
    (dict(estimator="spectrum", direction=[1, 0, 0, 0]), "direction"),
    (dict(estimator="separation", tau=1.0), "tau"),
    (dict(estimator="separation", segments=5), "segments"),
    (dict(estimator="separation", dt=0.0), "dt"),
    (dict(estimator="separation", fit=(3.0, 2.0)), "to"),
    (dict(estimator="separation", fit=(1.0, 2.0), skip=1.0), "skip"),
    (dict(estimator="separation", margin=-1.0), "margin"),
    (dict(estimator="separation", t_end=-1.0), "t_end"),
    (dict(estimator="separation", t_end=1e9, dt=1e-3), "t_end"),
    (dict(t_end=1e12, tau=1e-3), "t_end"),
])
def test_lyapunov_bad_arguments(unit, kwargs, name):
    kwargs.setdefault("t_end", 30.0)
    with pytest.raises(ValueError, match=f"`{name}`"):
        dpend.lyapunov(unit, S0, **kwargs)


def test_lyapunov_canonical_start(unit):
    a = dpend.lyapunov(unit, S0, 30.0, estimator="spectrum")
    b = dpend.lyapunov(unit, unit.to_canonical(S0), 30.0, estimator="spectrum", velocities=False)
    assert np.array_equal(a.exponents, b.exponents)
    assert np.allclose(unit.to_velocities(b.final_state), a.final_state, atol=1e-12)


def test_failed_integrations_raise_integration_error(unit):
    for f, args, kwargs in [
        (dpend.lyapunov, (S0, 30.0), dict(max_steps=5)),
        (dpend.lyapunov, (S0, 30.0), dict(max_steps=5, estimator="spectrum")),
        (dpend.lyapunov, (S0, 30.0), dict(max_steps=5, estimator="separation")),
        (dpend.poincare, (S0, 30.0), dict(max_steps=5)),
        (dpend.classify, (S0, 30.0), dict(max_steps=5)),
    ]:
        with pytest.raises(dpend.IntegrationError) as e:
            f(unit, *args, **kwargs)
        assert 0 <= e.value.t < 30.0 and "steps" in str(e.value)
    with pytest.raises(dpend.IntegrationError):
        dpend.poincare_map(unit, -10.0, seeds=[[0.5], [0.0]], max_steps=5)


def test_lyapunov_bad_start(unit):
    with pytest.raises(ValueError, match="y0"):
        dpend.lyapunov(unit, [0, 0, 0], 20.0)
    with pytest.raises(ValueError, match="y0|theta"):
        dpend.lyapunov(unit, [np.nan, 0, 0, 0], 20.0, estimator="spectrum")


# --- classification and spectra ---------------------------------------------


def test_classify_problem_s_is_chaotic(unit):
    c = dpend.classify(unit, S0, 200.0)
    assert isinstance(c, dpend.Classification) and c.motion == "chaotic"
    assert c.lyapunov > 0.5 and c.lyapunov > 4 * c.lyapunov_uncertainty
    assert c.crossings > 20 and c.section_dimension > 1.4
    assert len(c.occupied_boxes) == 2 and c.occupied_boxes[1] > 3
    assert len(c.reasons) == 3 and "Lyapunov" in c.reasons[0]
    assert c.peak_freqs.shape == c.peak_powers.shape and c.peak_freqs.dtype == np.float64
    # The evidence's exponent is Benettin's over the same time.
    b = dpend.lyapunov(unit, S0, 210.0)
    assert c.lyapunov == pytest.approx(b.exponent, rel=1e-9)


def test_classify_small_oscillations(unit):
    # A normal mode (analytic shape (1, √2), frequency W_SLOW) closes: periodic.
    a = 0.01
    c = dpend.classify(unit, [a, a * math.sqrt(2), 0.0, 0.0], 100.0)
    assert c.motion == "periodic" and abs(c.lyapunov) < 0.02
    assert c.occupied_boxes[1] <= 3
    # Its line is at the mode's frequency, within the bin width 1/100 Hz.
    assert c.peak_freqs[0] == pytest.approx(W_SLOW / (2 * math.pi), abs=0.01)
    # Two incommensurate modes: a torus.
    q = dpend.classify(unit, [0.1, 0.1, 0.0, 0.0], 100.0)
    assert q.motion == "quasi-periodic" and q.spectral_concentration > 0.9
    assert q.section_dimension < 1.4


def test_classify_bad_arguments(unit):
    for kwargs, name in [(dict(t_end=10.0), "t_end"), (dict(dt=0.0), "dt"), (dict(dt=10.0), "dt"),
                         (dict(lyapunov_threshold=-1.0), "lyapunov_threshold"),
                         (dict(section="x"), "section"), (dict(method="rk4"), "method")]:
        kwargs.setdefault("t_end", 50.0)
        with pytest.raises(ValueError, match=f"`{name}`"):
            dpend.classify(unit, S0, **kwargs)


def test_power_spectrum_against_numpy():
    dt, n = 0.01, 4096
    t = np.arange(n) * dt
    x = np.sin(2 * np.pi * 3.0 * t) + 0.2 * np.cos(2 * np.pi * 11.0 * t) + 0.7
    s = dpend.power_spectrum(x, dt)
    assert isinstance(s, dpend.PowerSpectrum)
    w = np.hanning(n + 1)[:n]  # periodic Hann, 0.5 − 0.5 cos(2π i / n)
    p = np.abs(np.fft.rfft((x - x.mean()) * w)) ** 2 / (np.sum(w * w) * n)
    p[1:-1] *= 2
    assert np.allclose(s.freq, np.fft.rfftfreq(n, dt)) and s.df == pytest.approx(1 / (n * dt))
    assert np.allclose(s.power, p, rtol=1e-9, atol=1e-15)
    assert s.total == pytest.approx(0.5 + 0.02, rel=0.01)  # the variance
    assert s.peak_freqs[0] == pytest.approx(3.0, abs=s.df / 4)
    assert s.peak_freqs[1] == pytest.approx(11.0, abs=s.df / 4)
    assert s.concentration > 0.99
    noise = np.random.default_rng(1).standard_normal(n)
    assert dpend.power_spectrum(noise, dt).concentration < 0.2
    assert dpend.power_spectrum(x, dt, peaks=2).peak_freqs.shape == (2,)
    with pytest.raises(ValueError, match="`x`"):
        dpend.power_spectrum(x[:10], dt)
    with pytest.raises(ValueError, match="`x`"):
        dpend.power_spectrum(np.full(32, np.nan), dt)
    with pytest.raises(ValueError, match="`x`"):
        dpend.power_spectrum(np.zeros((4, 8)), dt)
    with pytest.raises(ValueError, match="`dt`"):
        dpend.power_spectrum(x, 0.0)
    with pytest.raises(ValueError, match="`peaks`"):
        dpend.power_spectrum(x, dt, peaks=-1)
    with pytest.raises(ValueError, match="`lines`"):
        dpend.power_spectrum(x, dt, lines=0)


# --- linearization ----------------------------------------------------------


def fd_jacobian(f, x, h=1e-6):
    x = np.asarray(x, float)
    cols = [(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(4)]
    return np.array(cols).T


def mass_matrix(p, t1, t2):
    j1, j2, k, _, _ = p.coefficients
    c = k * math.cos(t1 - t2)
    return np.array([[j1, c], [c, j2]])


PENDULUMS = [
    dpend.Pendulum.point_masses(1, 1, 1, 1, G),
    dpend.Pendulum.point_masses(2, 1, 1, 2, G),
    dpend.Pendulum.rigid(m1=1.5, m2=0.7, l1=1.2, l2=0.8, c1=0.5, c2=0.35, i1=0.1, i2=0.04, g=G),
]


@pytest.mark.parametrize("p", PENDULUMS, ids=["unit", "2-1-1-2", "rigid"])
@pytest.mark.parametrize("about", dpend.EQUILIBRIA)
def test_a_is_the_finite_difference_jacobian(p, about):
    lin = dpend.linearize(p, about)
    th = [0.0 if s == "down" else math.pi for s in about.split("-")]
    x = np.array([th[0], th[1], 0.0, 0.0])
    # dpend.Pendulum.rhs is Hamilton's (θ, p); at rest ω = M⁻¹ p, so
    # A = P J P⁻¹ with P = diag(I, M⁻¹).
    J = fd_jacobian(lambda y: p.rhs(y), x)
    P = scipy.linalg.block_diag(np.eye(2), np.linalg.inv(mass_matrix(p, *th)))
    A = P @ J @ np.linalg.inv(P)
    assert lin.A.shape == (4, 4) and lin.A.dtype == np.float64
    assert np.allclose(lin.A, A, rtol=1e-7, atol=1e-7 * np.max(np.abs(A)))
    assert np.array_equal(lin.C, np.eye(4)) and lin.B.shape == (4, 0) and lin.D.shape == (4, 0)
    assert np.array_equal(lin.A[:2], np.hstack([np.zeros((2, 2)), np.eye(2)]))
    assert np.allclose(lin.A[2:, :2], -lin.W) and np.all(lin.A[2:, 2:] == 0)
    # Eigenvalues as NumPy finds them, eigenvectors that are eigenvectors.
    ev = np.linalg.eigvals(lin.A)
    key = lambda z: (round(z.real, 6), round(z.imag, 6))  # noqa: E731
    assert np.allclose(sorted(lin.eigenvalues, key=key), sorted(ev, key=key), atol=1e-9)
    for k in range(4):
        v = lin.eigenvectors[:, k]
        assert np.allclose(lin.A @ v, lin.eigenvalues[k] * v, atol=1e-9 * np.max(np.abs(lin.A)))
    assert np.allclose(np.sort(lin.mu), np.sort(np.linalg.eigvals(lin.W).real))
    n_up = int(np.sum(ev.real > 1e-9))
    assert lin.unstable_directions == n_up
    assert lin.stability == ("stable" if n_up == 0 else "unstable")


def test_point_mass_jacobian_against_the_lagrangian():
    p = dpend.Pendulum.point_masses(2, 1, 1, 2, G)
    f = lagrange_rhs(2, 1, 1, 2, G)
    for x in ([0.3, -0.2, 1.0, 0.5], [2.0, 2.5, -0.7, 1.3], [0.0, 0.0, 0.0, 0.0]):
        J = dpend.jacobian(p, x)
        assert np.allclose(J, fd_jacobian(lambda y: f(0, y), x), rtol=1e-7, atol=1e-7)
    assert np.allclose(dpend.jacobian(p, [0, 0, 0, 0]), dpend.linearize(p).A, atol=1e-12)
    # In joint coordinates: P⁻¹ J(P φ) P with θ = P φ.
    P = np.array([[1, 0, 0, 0], [1, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]], float)
    phi = np.array([0.3, -0.5, 1.0, 0.5])
    Jj = dpend.jacobian(p, phi, coordinates="joint")
    assert np.allclose(Jj, np.linalg.inv(P) @ fd_jacobian(lambda y: f(0, y), P @ phi) @ P, rtol=1e-7, atol=1e-7)
    with pytest.raises(ValueError, match="`coordinates`"):
        dpend.jacobian(p, phi, coordinates="cartesian")


def test_analytic_small_oscillations_and_growth_rates(unit):
    lin = dpend.linearize(unit)
    assert lin.stability == "stable" and lin.unstable_directions == 0
    assert np.allclose(lin.frequencies, [W_FAST, W_SLOW], rtol=1e-12)
    assert np.allclose(lin.mu, [W_FAST**2, W_SLOW**2], rtol=1e-12)
    assert np.all(np.isnan(lin.growth_rates))
    assert np.allclose(lin.eigenvalues, [1j * W_FAST, -1j * W_FAST, 1j * W_SLOW, -1j * W_SLOW])
    # Mode shapes (θ1, θ2) ∝ (1, ∓√2).
    assert np.allclose(lin.modes[0]["shape"], [-1 / math.sqrt(2), 1]) or \
        np.allclose(lin.modes[0]["shape"], [1, -math.sqrt(2)])
    s = lin.modes[1]["shape"]
    assert s[1] / s[0] == pytest.approx(math.sqrt(2))
    assert lin.modes[0]["kind"] == "oscillation" and lin.modes[0]["omega"] == pytest.approx(W_FAST)
    up = dpend.linearize(unit, "up-up")
    assert up.stability == "unstable" and up.unstable_directions == 2
    assert np.allclose(up.growth_rates, [W_FAST, W_SLOW]) or np.allclose(up.growth_rates, [W_SLOW, W_FAST])
    assert up.modes[1]["kind"] == "growth"
    for about in ("down-up", "up-down"):
        assert dpend.linearize(unit, about).unstable_directions == 1
    all4 = dpend.linearize_all(unit)
    assert list(all4) == list(dpend.EQUILIBRIA)
    assert [v.stability for v in all4.values()] == ["stable", "unstable", "unstable", "unstable"]


@pytest.mark.parametrize("input_,cols", [("shoulder", [[1, 0]]), ("elbow", [[-1, 1]]),
                                         ("both", [[1, 0], [-1, 1]])])
@pytest.mark.parametrize("about", dpend.EQUILIBRIA)
def test_inputs_and_controllability(unit, about, input_, cols):
    lin = dpend.linearize(unit, about, input=input_)
    th = [0.0 if s == "down" else math.pi for s in about.split("-")]
    E = np.array(cols, float).T
    B = np.vstack([np.zeros((2, E.shape[1])), np.linalg.solve(mass_matrix(unit, *th), E)])
    assert lin.B.shape == (4, len(cols)) and np.allclose(lin.B, B, rtol=1e-12, atol=1e-15)
    assert np.array_equal(lin.D, np.zeros((4, len(cols))))
    K = np.hstack([np.linalg.matrix_power(lin.A, k) @ lin.B for k in range(4)])
    c = lin.controllability
    assert c["matrix"].shape == (4, 4 * len(cols)) and np.allclose(c["matrix"], K, rtol=1e-12, atol=1e-12)
    assert c["rank"] == np.linalg.matrix_rank(K) == 4 and c["controllable"]
    assert np.allclose(c["singular_values"], np.linalg.svd(K, compute_uv=False), rtol=1e-9)
    assert c["condition"] == pytest.approx(np.linalg.cond(K), rel=1e-6)
    assert lin.inputs == (["tau1"] if input_ == "shoulder" else ["tau2"] if input_ == "elbow"
                          else ["tau1", "tau2"])
    assert dpend.linearize(unit, about).controllability is None


def test_joint_coordinates_are_a_change_of_basis(unit):
    a = dpend.linearize(unit, "up-down", input="both")
    j = dpend.linearize(unit, "up-down", coordinates="joint", input="both")
    # θ = P φ: θ1 = φ1, θ2 = φ1 + φ2.
    P = np.array([[1, 0, 0, 0], [1, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]], float)
    assert np.allclose(j.A, np.linalg.inv(P) @ a.A @ P, atol=1e-12)
    assert np.allclose(j.B, np.linalg.inv(P) @ a.B, atol=1e-12)
    assert j.state == ["phi1", "phi2", "phi1_dot", "phi2_dot"]
    e = dpend.linearize(unit, "up-down", elbow_first=True)
    Q = np.eye(4)[[1, 0, 3, 2]]
    assert np.allclose(e.A, Q @ a.A @ Q.T) and e.state == ["theta2", "theta1", "omega2", "omega1"]
    assert np.allclose(np.sort_complex(j.eigenvalues), np.sort_complex(a.eigenvalues))


def test_linearization_error_against_scipy(unit):
    e = dpend.linearization_error(unit)
    assert isinstance(e, dpend.LinearizationError)
    assert np.allclose(e.deflections, np.radians([2, 5]))
    assert e.t.shape == (1001,) and e.nonlinear.shape == e.linear.shape == (2, 4, 1001)
    assert e.angle_error.shape == (2, 2, 1001) and e.error.shape == (2, 1001)
    A = dpend.linearize(unit).A
    f = lagrange_rhs(1, 1, 1, 1, G)
    for k, d in enumerate(e.deflections):
        x0 = np.array([d, d, 0.0, 0.0])  # the shoulder: both links tilt by δ
        lin = np.array([scipy.linalg.expm(A * t) @ x0 for t in e.t]).T
        assert np.allclose(e.linear[k], lin, atol=1e-12)
        ref = solve_ivp(f, (0, 10), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=e.t)
        assert np.allclose(e.nonlinear[k], ref.y, atol=1e-8)
        err = ref.y[:2] - lin[:2]
        assert np.allclose(e.angle_error[k], err, atol=1e-8)
        assert e.max_error[k] == pytest.approx(np.max(np.abs(err)), abs=1e-8)
        assert e.final_error[k] == pytest.approx(np.max(np.abs(err[:, -1])), abs=1e-8)
    # The error is of third order in the deflection.
    assert 8 < e.max_error[1] / e.max_error[0] < 25
    # Degrees, the elbow, other equilibria; linerr is the CLI's name.
    el = dpend.linerr(unit, 3.0, degrees=True, joint="elbow", about="down-up", t_end=1.0, dt=0.1)
    assert el.deflections == pytest.approx([math.radians(3)]) and el.t.shape == (11,)
    assert np.allclose(el.nonlinear[0, :, 0], [0, math.pi + math.radians(3), 0, 0])


def test_linearization_bad_arguments(unit):
    for f, kwargs, name in [
        (dpend.linearize, dict(about="sideways"), "about"),
        (dpend.linearize, dict(coordinates="polar"), "coordinates"),
        (dpend.linearize, dict(input="knee"), "input"),
        (dpend.linearization_error, dict(deflections=[]), "deflections"),
        (dpend.linearization_error, dict(deflections=[0.1, np.nan]), "deflections"),
        (dpend.linearization_error, dict(deflections=[[0.1]]), "deflections"),
        (dpend.linearization_error, dict(joint="knee"), "joint"),
        (dpend.linearization_error, dict(about="up"), "about"),
        (dpend.linearization_error, dict(t_end=-1.0), "t_end"),
        (dpend.linearization_error, dict(dt=0.0), "dt"),
        (dpend.linearization_error, dict(tol=2.0), "tol"),
        (dpend.linearization_error, dict(t_end=1e9, dt=1e-3), "t_end"),
        (dpend.jacobian, dict(x=[0, 0, 0]), "x"),
        (dpend.jacobian, dict(x=[0, 0, np.nan, 0]), "x"),
    ]:
        with pytest.raises(ValueError, match=f"`{name}`"):
            f(unit, **kwargs)


def test_results_are_dicts_with_attributes_and_docs(unit):
    import pickle

    p = dpend.poincare(unit, S0, 10.0)
    q = pickle.loads(pickle.dumps(p))
    assert type(q) is dpend.PoincareResult and np.array_equal(q.points, p.points)
    r = dpend.linearize(unit)
    assert isinstance(r, dict) and r["A"] is r.A and "A" in dir(r)
    with pytest.raises(AttributeError):
        r.nope
    for f in (dpend.poincare, dpend.poincare_map, dpend.energy_seed, dpend.lyapunov,
              dpend.classify, dpend.power_spectrum, dpend.linearize, dpend.jacobian,
              dpend.linearization_error):
        assert f.__doc__ and "Example" in f.__doc__, f.__name__
