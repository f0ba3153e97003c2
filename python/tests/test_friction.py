"""dpend.simulate_friction (joint friction, stiction, drives) against
independent references: closed-form thresholds and decay rates, SciPy's
solve_ivp on the driven, damped Lagrangian equations written here, and the
energy balance computed here from the states."""

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, solve_ivp

import dpend

from conftest import energy_velocities, lagrange_rhs

G = 9.81

# An elbow that cannot move: a kinetic torque as large as its breakaway
# torque, far above any load here (with no kinetic torque, slipping at no
# cost would be as consistent as the shoulder slipping).
LOCKED = dpend.JointFriction(kinetic=1e4, breakaway=1e4)


def joint_rhs(m1, m2, l1, l2, g, tau, g_of_t=None):
    """The point-mass double pendulum in (θ1, θ2, ω1, ω2) with joint torques
    tau(t, v1, v2) -> (τ1, τ2) (τ_j on the outer link, in the sense of
    positive relative rotation: Q1 = τ1 − τ2, Q2 = τ2) and, optionally, a
    time-dependent effective gravity (a vertically shaken pivot, in its
    frame), from the Euler–Lagrange equations M(θ) ω̇ = F + Q."""

    def f(t, y):
        t1, t2, w1, w2 = y
        d = t1 - t2
        c, s = np.cos(d), np.sin(d)
        gg = g if g_of_t is None else g_of_t(t)
        M = np.array([[(m1 + m2) * l1**2, m2 * l1 * l2 * c], [m2 * l1 * l2 * c, m2 * l2**2]])
        F1 = -m2 * l1 * l2 * s * w2**2 - (m1 + m2) * gg * l1 * np.sin(t1)
        F2 = m2 * l1 * l2 * s * w1**2 - m2 * gg * l2 * np.sin(t2)
        tau1, tau2 = tau(t, w1, w2 - w1)
        a = np.linalg.solve(M, [F1 + tau1 - tau2, F2 + tau2])
        return np.array([w1, w2, a[0], a[1]])

    return f


def test_the_reference_equations_are_the_free_pendulum_without_torques():
    # The reference written here against conftest's independent one.
    f = joint_rhs(1.0, 1.5, 1.0, 0.8, G, lambda t, v1, v2: (0.0, 0.0))
    g = lagrange_rhs(1.0, 1.5, 1.0, 0.8, G)
    for y in ([1.0, -0.5, 0.3, 2.0], [2.5, 0.1, -1.0, 0.4]):
        np.testing.assert_allclose(f(0.0, np.array(y)), g(0.0, np.array(y)), rtol=1e-13, atol=1e-13)


def test_viscous_damping_matches_solve_ivp_and_the_ledger_closes():
    m1, m2, l1, l2 = 1.0, 1.5, 1.0, 0.8
    b1, b2 = 0.3, 0.1
    p = dpend.Pendulum.point_masses(m1=m1, m2=m2, l1=l1, l2=l2, g=G)
    fr = dpend.Friction(shoulder=dpend.JointFriction(damping=b1), elbow=dpend.JointFriction(damping=b2))
    y0 = [1.2, -0.5, 0.3, 0.0]
    te = np.linspace(0.0, 10.0, 20001)
    r = dpend.simulate_friction(p, y0, 10.0, friction=fr, t_eval=te, rtol=1e-12, atol=1e-12)
    assert r.success and r.status == 0
    ref = solve_ivp(joint_rhs(m1, m2, l1, l2, G, lambda t, v1, v2: (-b1 * v1, -b2 * v2)),
                    (0, 10), y0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=te)
    np.testing.assert_allclose(r.t, te, rtol=0, atol=0)
    np.testing.assert_allclose(r.y, ref.y, rtol=0, atol=1e-8)
    # Never stuck (no breakaway torque), no switches.
    assert set(np.unique(r.mode)) <= {-1, 1}
    assert r.n_switches == (0, 0) and r.switches.t.size == 0
    # Friction torque is −b v, v the relative joint velocity.
    v1, v2 = r.y[2], r.y[3] - r.y[2]
    np.testing.assert_allclose(r.joint_velocity, [v1, v2], rtol=0, atol=1e-14)
    np.testing.assert_allclose(r.friction_torque, [-b1 * v1, -b2 * v2], rtol=0, atol=1e-13)
    # The ledger: H (computed here) + dissipated = H0; the dissipation is
    # the integral of b v², by the trapezoid rule here.
    H = energy_velocities(m1, m2, l1, l2, G, r.y)
    np.testing.assert_allclose(r.energy, H, rtol=0, atol=1e-12)
    H0 = energy_velocities(m1, m2, l1, l2, G, np.array(y0))
    assert np.all(np.abs(H + r.dissipated - H0) < 1e-9)
    assert np.all(np.diff(r.dissipated) >= 0) and r.dissipated[-1] > 1.0
    trap = cumulative_trapezoid(b1 * v1**2 + b2 * v2**2, te, initial=0)
    np.testing.assert_allclose(r.dissipated_viscous, trap, rtol=1e-5, atol=1e-5)
    assert np.all(r.dissipated_coulomb == 0) and np.all(r.work == 0)
    assert r.energy_balance_drift < 1e-9


def test_small_oscillation_decays_at_the_analytic_rate_with_the_elbow_locked():
    # The elbow held (friction far above its load) makes one rigid body:
    # I θ̈ + b θ̇ + S g θ = 0 for small θ, I = m1 l1² + m2 (l1 + l2)²,
    # S = m1 l1 + m2 (l1 + l2): θ = θ0 e^(−γt) (cos ωd t + γ/ωd sin ωd t).
    m1, m2, l1, l2, b = 1.0, 0.5, 1.0, 0.6, 0.4
    p = dpend.Pendulum.point_masses(m1=m1, m2=m2, l1=l1, l2=l2, g=G)
    fr = dpend.Friction(shoulder=dpend.JointFriction(damping=b),
                        elbow=dpend.JointFriction(kinetic=1e3, breakaway=1e3))
    th0 = 1e-4
    r = dpend.simulate_friction(p, [th0, th0, 0, 0], 20.0, friction=fr, dt=0.01, rtol=1e-12, atol=1e-16)
    I = m1 * l1**2 + m2 * (l1 + l2) ** 2
    S = m1 * l1 + m2 * (l1 + l2)
    gamma = b / (2 * I)
    wd = math.sqrt(S * G / I - gamma**2)
    exact = th0 * np.exp(-gamma * r.t) * (np.cos(wd * r.t) + gamma / wd * np.sin(wd * r.t))
    # sin θ ≈ θ: the neglected term is θ0³/6 relative to θ0.
    np.testing.assert_allclose(r.y[0], exact, rtol=0, atol=th0 * 1e-7)
    # The elbow stays stuck: the links stay aligned to the bit.
    assert np.all(r.mode[1] == 0)
    assert np.array_equal(r.y[1], r.y[0]) and np.array_equal(r.y[3], r.y[2])
    assert r.n_switches == (0, 0)


@pytest.mark.parametrize("margin", [1.02, 0.98])
def test_a_held_joint_stays_stuck_exactly_while_the_breakaway_torque_exceeds_the_load(margin):
    # Straight and tilted by θ0, at rest, the elbow locked: the shoulder must
    # hold the gravity torque τ* = g sin θ0 (m1 l1 + m2 (l1 + l2)).
    m1, m2, l1, l2, th0 = 1.0, 2.0, 1.0, 0.5, 0.3
    p = dpend.Pendulum.point_masses(m1=m1, m2=m2, l1=l1, l2=l2, g=G)
    need = G * math.sin(th0) * (m1 * l1 + m2 * (l1 + l2))
    fr = dpend.Friction(shoulder=dpend.JointFriction(kinetic=0.5 * need, breakaway=margin * need),
                        elbow=LOCKED)
    r = dpend.simulate_friction(p, [th0, th0, 0, 0], 2.0, friction=fr, dt=0.01)
    if margin > 1:
        assert np.all(r.mode == 0) and r.n_switches == (0, 0)
        # Nothing moves, to the bit; the holding torque is the gravity torque.
        assert np.all(r.y[:2] == th0) and np.all(r.y[2:] == 0)
        np.testing.assert_allclose(r.friction_torque[0], need, rtol=1e-13)
        np.testing.assert_allclose(r.friction_torque[1], G * m2 * l2 * math.sin(th0), rtol=1e-13)
        assert np.all(r.dissipated == 0)
    else:
        # It slips at once, falling back towards the vertical.
        assert r.mode[0, 1] == -1 and np.all(r.mode[1] == 0)
        assert r.y[0, -1] < th0 and r.y[2, 1] < 0


def test_a_sine_torque_breaks_the_shoulder_loose_at_the_analytic_instant():
    # Hanging at rest, both joints held: the shoulder's holding torque is
    # −A sin(2π f t) (gravity exerts none), so it breaks loose when
    # A sin(2π f t*) = τs, forwards (against the holding torque).
    A, f, ts, tk = 3.0, 0.5, 2.0, 1.5
    p = dpend.Pendulum.point_masses()
    fr = dpend.Friction(shoulder=dpend.JointFriction(kinetic=tk, breakaway=ts),
                        elbow=LOCKED)
    d = dpend.Drives(shoulder=dpend.TorqueDrive.sine(A, f))
    r = dpend.simulate_friction(p, [0, 0, 0, 0], 1.0, friction=fr, drives=d, dt=0.001, rtol=1e-12, atol=1e-12)
    t_star = math.asin(ts / A) / (2 * math.pi * f)
    sw = r.switches
    assert sw.joint[0] == 0 and sw.from_mode[0] == 0 and sw.to_mode[0] == 1
    assert abs(sw.t[0] - t_star) < 1e-12
    before = r.t <= t_star
    assert np.all(r.y[:, before] == 0) and np.all(r.mode[0, before] == 0)
    np.testing.assert_allclose(r.friction_torque[0, before], -A * np.sin(2 * np.pi * f * r.t[before]), atol=1e-12)
    np.testing.assert_allclose(r.drive_torque[0], A * np.sin(2 * np.pi * f * r.t), rtol=0, atol=1e-14)
    assert np.all(r.y[0, ~before] > 0)


def test_coulomb_friction_brings_it_to_rest_and_the_ledger_closes():
    m1, m2, l1, l2 = 1.0, 1.0, 1.0, 1.0
    tk = (0.6, 0.3)
    tsk = (0.8, 0.4)
    p = dpend.Pendulum.point_masses(m1=m1, m2=m2, l1=l1, l2=l2, g=G)
    fr = dpend.Friction(shoulder=dpend.JointFriction(0.0, tk[0], tsk[0]),
                        elbow=dpend.JointFriction(0.0, tk[1], tsk[1]))
    y0 = np.array([1.0, 1.5, 0.0, 0.0])
    r = dpend.simulate_friction(p, y0, 60.0, friction=fr, dt=1e-3)
    assert r.final_mode == ("stick", "stick")
    assert np.all(r.y[2:, -1] == 0) and np.all(r.mode[:, -1] == 0)
    # At rest for good: the last stretch is constant to the bit.
    last = r.t > r.switches.t[-1]
    assert last.sum() > 100 and np.all(r.y[:, last] == r.y[:, -1:])
    # At rest the holding torques are the gravity torques, computed here,
    # and within the breakaway limits.
    t1, t2 = r.y[0, -1], r.y[1, -1]
    lam = (G * ((m1 + m2) * l1 * math.sin(t1) + m2 * l2 * math.sin(t2)), G * m2 * l2 * math.sin(t2))
    np.testing.assert_allclose(r.friction_torque[:, -1], lam, rtol=1e-12, atol=1e-12)
    assert abs(lam[0]) <= tsk[0] and abs(lam[1]) <= tsk[1]
    # Initial energy = final energy + dissipated − work (no drives: 0).
    H0 = energy_velocities(m1, m2, l1, l2, G, y0)
    H = energy_velocities(m1, m2, l1, l2, G, r.y)
    scale = abs(H0) + 1
    assert abs(H0 - (H[-1] + r.dissipated[-1] - r.work[-1])) < 1e-9 * scale
    assert np.max(np.abs(H + r.dissipated - H0)) < 1e-9 * scale
    assert np.all(r.work == 0) and np.all(r.dissipated_viscous == 0)
    # Coulomb dissipation = ∫ Σ τk |v| dt, by the trapezoid rule here.
    pw = tk[0] * np.abs(r.joint_velocity[0]) + tk[1] * np.abs(r.joint_velocity[1])
    trap = np.sum(np.diff(r.t) * 0.5 * (pw[1:] + pw[:-1]))
    assert abs(trap - r.dissipated_coulomb[-1]) < 1e-4 * r.dissipated_coulomb[-1]
    assert r.dissipated[-1] > 1.0
    # Slipping joints move in their mode's sense; stuck ones do not move.
    for j in range(2):
        v, m = r.joint_velocity[j], r.mode[j]
        assert np.all(v[m == 0] == 0)
        assert np.all(v[m == 1] >= 0) and np.all(v[m == -1] <= 0)
    assert r.n_switches[0] + r.n_switches[1] == r.switches.t.size > 2
    assert np.all(np.diff(r.switches.t) >= 0)


def test_a_driven_damped_run_with_a_shaken_pivot_matches_solve_ivp():
    # Sine torque at the shoulder, constant at the elbow, viscous damping
    # (no joint can stick), a vertically shaken pivot: effective gravity
    # g + ÿp(t) in the pivot's frame.
    m1, m2, l1, l2 = 1.2, 0.8, 0.9, 1.1
    A, f, ph, c = 2.0, 0.3, 0.4, 0.25
    b1, b2 = 0.05, 0.02
    a_p, f_p = 0.01, 2.0
    w_p = 2 * math.pi * f_p
    p = dpend.Pendulum.point_masses(m1=m1, m2=m2, l1=l1, l2=l2, g=G)
    fr = dpend.Friction(dpend.JointFriction(damping=b1), dpend.JointFriction(damping=b2))
    d = dpend.Drives(shoulder=dpend.TorqueDrive.sine(A, f, ph), elbow=dpend.TorqueDrive.constant(c),
                     pivot=dpend.PivotMotion.vertical(a_p, f_p))
    y0 = [0.4, -0.2, 0.0, 0.5]
    te = np.linspace(0, 8, 1601)
    r = dpend.simulate_friction(p, y0, 8.0, friction=fr, drives=d, t_eval=te, rtol=1e-12, atol=1e-12)

    def tau(t, v1, v2):
        return A * math.sin(2 * math.pi * f * t + ph) - b1 * v1, c - b2 * v2

    ref = solve_ivp(joint_rhs(m1, m2, l1, l2, G, tau, lambda t: G - a_p * w_p**2 * math.sin(w_p * t)),
                    (0, 8), y0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=te)
    np.testing.assert_allclose(r.y, ref.y, rtol=0, atol=1e-8)
    assert set(np.unique(r.mode)) <= {-1, 1}
    np.testing.assert_allclose(r.drive_torque[0], A * np.sin(2 * np.pi * f * te + ph), atol=1e-13)
    assert np.all(r.drive_torque[1] == c)
    # The drives' work, by the trapezoid rule here.
    v1, v2 = r.joint_velocity
    pw = r.drive_torque[0] * v1 + r.drive_torque[1] * v2
    trap = np.concatenate([[0], np.cumsum(np.diff(te) * 0.5 * (pw[1:] + pw[:-1]))])
    np.testing.assert_allclose(r.work_drive, trap, rtol=0, atol=2e-4 * np.max(np.abs(trap)))
    # The balance: energy (pivot frame, computed here with true g)
    # + dissipated − work stays at its start.
    H = energy_velocities(m1, m2, l1, l2, G, r.y)
    np.testing.assert_allclose(r.energy, H, atol=1e-12)
    bal = H + r.dissipated - r.work_drive - r.work_pivot
    assert np.max(np.abs(bal - bal[0])) < 1e-8
    assert np.max(np.abs(r.work_pivot)) > 1e-3


def test_smooth_friction_matches_solve_ivp_with_the_tanh_law():
    m1, m2, l1, l2, tk, w = 1.0, 1.0, 1.0, 1.0, 0.5, 0.2
    p = dpend.Pendulum.point_masses(m1=m1, m2=m2, l1=l1, l2=l2, g=G)
    fr = dpend.Friction(shoulder=dpend.JointFriction(kinetic=tk, breakaway=3.0), smooth_width=w)
    assert fr.smooth_width == w
    y0 = [1.0, 0.5, 0.0, 0.0]
    te = np.linspace(0, 5, 501)
    r = dpend.simulate_friction(p, y0, 5.0, friction=fr, t_eval=te, rtol=1e-12, atol=1e-12)
    ref = solve_ivp(joint_rhs(m1, m2, l1, l2, G, lambda t, v1, v2: (-tk * math.tanh(v1 / w), 0.0)),
                    (0, 5), y0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=te)
    np.testing.assert_allclose(r.y, ref.y, rtol=0, atol=1e-8)
    assert r.n_switches == (0, 0)


def test_sensors_canonical_output_and_tables():
    p = dpend.Pendulum.rods()
    fr = dpend.Friction("0.05,1.4,2.0", "0.02,0.3,0.5")
    tab = dpend.TorqueDrive.table([0.0, 1.0, 3.0], [0.0, 4.0, -4.0])
    assert tab.kind == "table" and list(tab.breakpoints) == [0.0, 1.0, 3.0]
    np.testing.assert_allclose(tab.torque([0.5, 2.0, 9.0]), [2.0, 0.0, -4.0])
    d = dpend.Drives(shoulder=tab)
    y0 = [0.3, 0.2, 0.0, 0.0]
    rv = dpend.simulate_friction(p, y0, 4.0, friction=fr, drives=d, dt=0.001, sensors=True)
    rc = dpend.simulate_friction(p, p.to_canonical(y0), 4.0, friction=fr, drives=d, dt=0.001, velocities=False)
    assert not rc.velocities and rv.velocities
    np.testing.assert_allclose(p.to_velocities(rc.y), rv.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rv.drive_torque[0], tab.torque(rv.t), atol=1e-14)
    # The torque split adds up to the friction torque.
    np.testing.assert_allclose(rv.kinetic_torque + rv.constraint_torque, rv.friction_torque, atol=1e-13)
    assert np.all(rv.constraint_torque[rv.mode != 0] == 0)
    assert np.all(rv.kinetic_torque[rv.mode == 0] == 0)
    # α are the derivatives of ω: central differences here, away from the
    # switches and the table's corners (where α jumps).
    jumps = np.concatenate([rv.switches.t, tab.breakpoints])
    away = np.min(np.abs(rv.t[:, None] - jumps[None, :]), axis=1) > 0.003
    away[[0, -1]] = False
    fd = np.gradient(rv.y[2:], rv.t, axis=1)
    assert away.sum() > 3000
    np.testing.assert_allclose(rv.alpha[:, away], fd[:, away], rtol=0, atol=1e-4 * np.max(np.abs(rv.alpha)))
    # Both stuck, at rest: the pivot carries the weight, straight up.
    stuck = np.all(rv.mode == 0, axis=0)
    assert stuck.sum() > 100
    np.testing.assert_allclose(rv.pivot_force[1, stuck], 2 * G, rtol=1e-12)
    np.testing.assert_allclose(rv.pivot_force[0, stuck], 0, atol=1e-12)
    np.testing.assert_allclose(rv.elbow_force[1, stuck], G, rtol=1e-12)
    assert rv.mode_names == {1: "slip+", -1: "slip-", 0: "stick"}
    assert rv.mode.dtype == np.int8 and rv.switches.joint.dtype == np.int8


def test_every_step_output_and_errors_carry_the_time():
    p = dpend.Pendulum.point_masses()
    fr = dpend.Friction(dpend.JointFriction(0.0, 0.6, 0.8), dpend.JointFriction(0.0, 0.3, 0.4))
    r = dpend.simulate_friction(p, [1.0, 1.5, 0, 0], 5.0, friction=fr)
    assert r.t[0] == 0 and r.t[-1] == 5.0 and np.all(np.diff(r.t) >= 0) and r.t.size == r.y.shape[1]
    with pytest.raises(dpend.IntegrationError, match="max_switches") as e:
        dpend.simulate_friction(p, [1.0, 1.5, 0, 0], 20.0, friction=fr, max_switches=1)
    assert 0 < e.value.t < 20
    with pytest.raises(dpend.IntegrationError, match="too many|steps") as e:
        dpend.simulate_friction(p, [1.0, 1.5, 0, 0], 20.0, friction=fr, max_steps=10)


def test_bad_arguments_raise_value_errors_with_the_models_messages():
    with pytest.raises(ValueError, match=r"invalid parameter `kinetic` = -1: must be a finite number >= 0"):
        dpend.JointFriction(kinetic=-1.0)
    with pytest.raises(ValueError, match=r"`damping` = NaN"):
        dpend.JointFriction(damping=float("nan"))
    with pytest.raises(ValueError, match="at least the kinetic torque"):
        dpend.JointFriction(kinetic=1.0, breakaway=0.5)
    with pytest.raises(ValueError, match=r"invalid --shoulder-friction `1,2`: expected 3 comma-separated numbers"):
        dpend.Friction(shoulder="1,2")
    with pytest.raises(ValueError, match=r"`elbow.breakaway`"):
        dpend.Friction(elbow="0,0.5,0.1")
    with pytest.raises(ValueError, match="smooth_width"):
        dpend.Friction(smooth_width=0.0)
    with pytest.raises(TypeError, match="shoulder"):
        dpend.Friction(shoulder=1.5)
    with pytest.raises(ValueError, match="`frequency` = -1"):
        dpend.TorqueDrive.sine(1.0, -1.0)
    with pytest.raises(ValueError, match="`torque` = inf"):
        dpend.TorqueDrive.constant(float("inf"))
    with pytest.raises(ValueError, match="`before` = NaN"):
        dpend.TorqueDrive.step(1.0, float("nan"), 0.0)
    with pytest.raises(ValueError, match=r"point 3 \(index 2\): times must increase strictly"):
        dpend.TorqueDrive.table([0.0, 1.0, 1.0], [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="not a finite number"):
        dpend.TorqueDrive.table([0.0, 1.0], [0.0, float("nan")])
    with pytest.raises(ValueError, match="no points"):
        dpend.TorqueDrive.table([], [])
    with pytest.raises(ValueError, match="same length"):
        dpend.TorqueDrive.table([0.0, 1.0], [0.0])
    with pytest.raises(ValueError, match="one-dimensional"):
        dpend.TorqueDrive.table([[0.0, 1.0]], [[0.0, 1.0]])
    with pytest.raises(ValueError, match=r"invalid elbow torque `wobble:1`: expected constant:T"):
        dpend.TorqueDrive.parse("wobble:1", joint="elbow")
    with pytest.raises(ValueError, match="unknown `joint`"):
        dpend.TorqueDrive.parse("none", joint="knee")
    with pytest.raises(ValueError, match=r"invalid shoulder torque `1`: expected 2 to 3 comma-separated numbers"):
        dpend.Drives(shoulder="sine:1")
    with pytest.raises(ValueError, match="`pivot.amplitude` = -0.1"):
        dpend.PivotMotion.vertical(-0.1, 1.0)
    with pytest.raises(ValueError, match="invalid pivot motion `sideways:1,2`"):
        dpend.Drives(pivot="sideways:1,2")
    with pytest.raises(TypeError, match="pivot"):
        dpend.Drives(pivot=3)
    p = dpend.Pendulum.point_masses()
    fr = dpend.Friction(dpend.JointFriction(0.1))
    with pytest.raises(ValueError, match="need an adaptive method"):
        dpend.simulate_friction(p, [1, 0, 0, 0], 1.0, friction=fr, method="rk4")
    with pytest.raises(ValueError, match="unknown `method`"):
        dpend.simulate_friction(p, [1, 0, 0, 0], 1.0, method="euler")
    with pytest.raises(ValueError, match="`omega1` = NaN"):
        dpend.simulate_friction(p, [1, 0, float("nan"), 0], 1.0, friction=fr)
    with pytest.raises(ValueError, match="`p2` = inf"):
        dpend.simulate_friction(p, [1, 0, 0, float("inf")], 1.0, velocities=False)
    with pytest.raises(ValueError, match="shape"):
        dpend.simulate_friction(p, [1, 0, 0], 1.0)
    with pytest.raises(ValueError, match="after `t0`"):
        dpend.simulate_friction(p, [1, 0, 0, 0], -1.0)
    with pytest.raises(ValueError, match="`t_end` = NaN"):
        dpend.simulate_friction(p, [1, 0, 0, 0], float("nan"))
    with pytest.raises(ValueError, match="`dt` = -0.1"):
        dpend.simulate_friction(p, [1, 0, 0, 0], 1.0, dt=-0.1)
    with pytest.raises(ValueError, match="inside"):
        dpend.simulate_friction(p, [1, 0, 0, 0], 1.0, t_eval=[0.0, 2.0])
    with pytest.raises(ValueError, match="must not decrease"):
        dpend.simulate_friction(p, [1, 0, 0, 0], 1.0, t_eval=[0.5, 0.2])
    with pytest.raises(ValueError, match="not both"):
        dpend.simulate_friction(p, [1, 0, 0, 0], 1.0, t_eval=[0.5], dt=0.1)
    with pytest.raises(ValueError, match="rtol"):
        dpend.simulate_friction(p, [1, 0, 0, 0], 1.0, rtol=2.0)
    with pytest.raises(TypeError, match="dpend.Friction"):
        dpend.simulate_friction(p, [1, 0, 0, 0], 1.0, friction=dpend.JointFriction(0.1))
    with pytest.raises(TypeError, match="dpend.Drives"):
        dpend.simulate_friction(p, [1, 0, 0, 0], 1.0, drives="sine:1,1")


def test_reprs_equality_and_pickling():
    import pickle

    j = dpend.JointFriction(0.05, 1.4, 2.0)
    assert repr(j) == "JointFriction(damping=0.05, kinetic=1.4, breakaway=2)"
    assert dpend.JointFriction(kinetic=0.3).breakaway == 0.3
    f = dpend.Friction(j, "0.02,0.3,0.5", smooth_width=0.01)
    assert pickle.loads(pickle.dumps(f)) == f and pickle.loads(pickle.dumps(j)) == j
    assert f.elbow == dpend.JointFriction(0.02, 0.3, 0.5)
    assert dpend.TorqueDrive.parse("sine:8,0.05") == dpend.TorqueDrive.sine(8, 0.05)
    assert dpend.TorqueDrive.parse("none") == dpend.TorqueDrive.none()
    assert dpend.PivotMotion.parse("horizontal:0.02,50") == dpend.PivotMotion.horizontal(0.02, 50)
    m = dpend.PivotMotion.vertical(0.1, 1.0)
    assert m.acceleration(0.25) == pytest.approx((0.0, -0.1 * (2 * math.pi) ** 2))
    d = dpend.Drives(elbow="step:1,0,0.5")
    assert d.elbow.torque(0.5) == 0.0 and d.elbow.torque(1.0) == 0.5 and d.pivot.kind == "fixed"
    assert "TorqueDrive.step" in repr(d)
    tab = dpend.TorqueDrive.table([0.0, 0.1, 0.7], [1.0, -1.0 / 3.0, 2.0])
    for obj in (d, tab, m, dpend.TorqueDrive.none(), dpend.PivotMotion.fixed(),
                dpend.Drives("sine:8,0.05,0.3", tab, "horizontal:0.02,50")):
        assert pickle.loads(pickle.dumps(obj)) == obj, obj
    for obj in (dpend.simulate_friction, dpend.Friction, dpend.TorqueDrive.sine, dpend.JointFriction):
        assert obj.__doc__ and len(obj.__doc__) > 60


def test_ctrl_c_stops_a_long_run():
    import _thread
    import threading
    import time

    p = dpend.Pendulum.rods()
    s = dpend.Scenario.from_preset("paper-stiction-fast")
    threading.Timer(0.3, _thread.interrupt_main).start()
    t = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        dpend.simulate_friction(p, [0, 0, 0, 0], 1e7, friction=s.friction, drives=s.drives, dt=1.0)
    assert time.perf_counter() - t < 3.0
    # The next run is not affected.
    r = dpend.simulate_friction(p, [0, 0, 0, 0], 1.0, friction=s.friction, drives=s.drives, dt=0.1)
    assert r.success and r.t[-1] == 1.0
