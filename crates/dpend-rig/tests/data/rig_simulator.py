"""Reference errors of a replay of data/dfki's recordings, computed the way
the rig's own simulator (dfki-ric-underactuated-lab/double_pendulum,
`Simulator.step` with `runge_integrator` and `SymbolicDoublePendulum`'s
forward dynamics) does it: relative coordinates (q1, q2, qd1, qd2), the
issue's block term for term (M, C, G, F; M qdd = tau - C qd + G - F), the
measured torque tau_meas held over each log interval and clipped to the
torque limits, one classical RK4 step per interval from row 0's measured
state. NumPy only; independent of dpend.

Run from the repository root: python3 crates/dpend-rig/tests/data/rig_simulator.py
It prints rig_simulator.txt (what tests/integration/replay.rs compares against).
"""
import numpy as np

ROOT = "data/dfki/"
P = {}
for line in open(ROOT + "model_parameters.yml"):
    k, v = line.split(":")
    P[k.strip()] = float(v)
KEYS = "m1 m2 l1 l2 r1 r2 I1 I2 Ir gr b1 b2 cf1 cf2 tl1 tl2 g".split()


def rhs(x, u, p):
    m1, m2, l1, l2, r1, r2, I1, I2, Ir, gr, b1, b2, cf1, cf2, tl1, tl2, g = [p[k] for k in KEYS]
    q1, q2, v1, v2 = x
    k = m2 * l1 * r2 * np.cos(q2)
    M = np.array([[I1 + I2 + m2 * l1**2 + 2 * k + gr**2 * Ir + Ir, I2 + k - gr * Ir],
                  [I2 + k - gr * Ir, I2 + gr**2 * Ir]])
    s = m2 * l1 * r2 * np.sin(q2)
    C = np.array([[-2 * s * v2, -s * v2], [s * v1, 0.0]])
    G = np.array([-m1 * g * r1 * np.sin(q1) - m2 * g * (l1 * np.sin(q1) + r2 * np.sin(q1 + q2)),
                  -m2 * g * r2 * np.sin(q1 + q2)])
    F = np.array([b1 * v1 + cf1 * np.arctan(100 * v1), b2 * v2 + cf2 * np.arctan(100 * v2)])
    u = np.clip(u, [-tl1, -tl2], [tl1, tl2])
    a = np.linalg.solve(M, u - C @ np.array([v1, v2]) + G - F)
    return np.array([v1, v2, a[0], a[1]])


def replay(d, p):
    t = d["time"]
    x = np.array([d["pos_meas1"][0], d["pos_meas2"][0], d["vel_meas1"][0], d["vel_meas2"][0]])
    out = [x]
    for k in range(len(t) - 1):
        u = np.array([d["tau_meas1"][k], d["tau_meas2"][k]])
        h = t[k + 1] - t[k]
        k1 = rhs(x, u, p)
        k2 = rhs(x + 0.5 * h * k1, u, p)
        k3 = rhs(x + 0.5 * h * k2, u, p)
        k4 = rhs(x + h * k3, u, p)
        x = x + h * (k1 + 2 * (k2 + k3) + k4) / 6.0
        out.append(x)
    return np.array(out)


for name in ["trajectory_00", "trajectory_01"]:
    d = np.genfromtxt(ROOT + name + ".csv", delimiter=",", names=True)
    t = d["time"]
    for label, change in [("given", {}), ("Ir=0", {"Ir": 0.0}), ("cf=0", {"cf1": 0.0, "cf2": 0.0})]:
        sim = replay(d, {**P, **change})
        e = [sim[:, 0] - d["pos_meas1"], sim[:, 1] - d["pos_meas2"]]
        for w in [0.5, 1.0, 2.0, None]:
            n = len(t) if w is None else int(np.sum(t - t[0] <= w))
            rms = [np.sqrt(np.mean(e[j][:n] ** 2)) for j in range(2)]
            mx = [np.max(np.abs(e[j][:n])) for j in range(2)]
            print(f"{name} {label} {'whole' if w is None else w} {n} "
                  f"{rms[0]:.9f} {rms[1]:.9f} {mx[0]:.9f} {mx[1]:.9f}")
