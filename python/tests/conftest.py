"""Shared fixtures. The tests compare dpend with independent references
(SciPy's solve_ivp on the paper's equations written here in NumPy, analytic
results, conservation laws), never with dpend itself."""

import signal

import numpy as np
import pytest

import dpend

# A process started in the background of a shell without job control (a CI
# runner's `cmd &`, nohup) inherits SIGINT *ignored*, and Python then leaves
# it ignored: neither `_thread.interrupt_main` nor a SIGINT sent to a child
# would raise KeyboardInterrupt, and the Ctrl-C tests would test the
# launcher. Take SIGINT back; children (whose caught signals reset on exec)
# then start with the default, as from a terminal.
if signal.getsignal(signal.SIGINT) in (signal.SIG_IGN, None):
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def unit():
    """Problem S's pendulum: point masses m = l = 1, g = 9.81."""
    return dpend.Pendulum.point_masses(m1=1, m2=1, l1=1, l2=1, g=9.81)


def lagrange_rhs(m1, m2, l1, l2, g):
    """The point-mass double pendulum in (θ1, θ2, ω1, ω2), from the
    Euler–Lagrange equations (the paper's eq. 27–28 solved for the
    accelerations), written independently of dpend."""

    def f(t, y):
        t1, t2, w1, w2 = y
        d = t1 - t2
        c, s = np.cos(d), np.sin(d)
        den = m1 + m2 * s * s
        a1 = (
            -m2 * l1 * w1 * w1 * s * c
            - m2 * l2 * w2 * w2 * s
            - (m1 + m2) * g * np.sin(t1)
            + m2 * g * np.sin(t2) * c
        ) / (l1 * den)
        a2 = (
            (m1 + m2) * l1 * w1 * w1 * s
            + m2 * l2 * w2 * w2 * s * c
            + (m1 + m2) * g * np.sin(t1) * c
            - (m1 + m2) * g * np.sin(t2)
        ) / (l2 * den)
        return np.array([w1, w2, a1, a2])

    return f


def energy_velocities(m1, m2, l1, l2, g, y):
    """H = T + V of (θ1, θ2, ω1, ω2) for point masses, independently of dpend."""
    t1, t2, w1, w2 = y
    T = 0.5 * (m1 + m2) * l1**2 * w1**2 + 0.5 * m2 * l2**2 * w2**2 + m2 * l1 * l2 * w1 * w2 * np.cos(t1 - t2)
    V = -(m1 + m2) * g * l1 * np.cos(t1) - m2 * g * l2 * np.cos(t2)
    return T + V
