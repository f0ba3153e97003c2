"""Writes examples/paper.ipynb (cells without outputs; CI executes it)."""
import sys
import nbformat as nbf

cells = []
md = lambda s: cells.append(nbf.v4.new_markdown_cell(s.strip()))
code = lambda s: cells.append(nbf.v4.new_code_cell(s.strip()))

md("""
# The paper's runs from Python

"Simulation of Double Pendulum" (`shared/seed/`), figure by figure, with the
`dpend` Python package and matplotlib — the *correct* physics (see
`shared/seed/ERRATA.md`). Install: `pip install './python[test]'` from the
repository root. CI executes this notebook (`python/tests/test_notebook.py`).
""")
code("""
import numpy as np
import matplotlib
import matplotlib.pyplot as plt
import dpend

plt.rcParams.update({"figure.dpi": 110, "axes.grid": True, "grid.alpha": 0.3})
print("dpend", dpend.__version__)
""")
md("""
## Traces of the bobs (Appendix B)

The paper's Appendix B pendulum (m1 = 2, m2 = 1, l1 = 1, l2 = 2) released
1 mrad from upright: the paper's own start (π, π, 0, 0) is an unstable
equilibrium, whose motion would be pure round-off.
""")
code("""
s = dpend.preset("paper-appendix-b-tilted")
p = s.pendulum
sol = dpend.simulate(p, s.y0, s.t_end, dt=s.dt)
x1, y1, x2, y2 = p.positions(sol.y)
fig, ax = plt.subplots(figsize=(5.5, 5.5))
ax.plot(x1, y1, lw=0.6, label="bob 1")
ax.plot(x2, y2, lw=0.6, label="bob 2")
ax.plot(0, 0, "ko", ms=4)
ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=f"{s.name}: traces over {s.t_end:g} s")
ax.legend(loc="lower right");
""")
md("""
## Energy at every instant

Without friction the Hamiltonian is conserved; the relative error of the
integrator (Dormand–Prince 5(4) at 1e-10) stays near 1e-9.
""")
code("""
t, h = sol.t, sol.energy
kin, pot, tot = p.energy(sol.y, parts=True)
fig, (a, b) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
a.plot(t, kin, label="kinetic T"); a.plot(t, pot, label="potential V"); a.plot(t, tot, "k", label="H = T + V")
a.set(ylabel="energy (J)"); a.legend(ncol=3, fontsize=8)
b.semilogy(t[1:], np.maximum(np.abs(h[1:] - h[0]) / abs(h[0]), 1e-17))
b.set(xlabel="t (s)", ylabel="|H − H(0)| / |H(0)|")
print(f"max relative energy error {sol.energy_drift:.2e}, {sol.nfev} evaluations")
""")
md("""
## The four state variables against each other

Problem S (m = l = 1, from (2.0, 2.5, 0, 0)) is chaotic: its phase portraits
fill regions instead of closing curves.
""")
code("""
ps = dpend.preset("problem-s")
sol_s = dpend.simulate(ps.pendulum, ps.y0, 100.0, dt=0.01)
def wrap(a):
    # Angles into [−π, π).
    return (a + np.pi) % (2 * np.pi) - np.pi

def broken(y):
    # (θ1, θ2, ω1, ω2) with the angles wrapped, and NaN where they jump by
    # 2π, so that no line is drawn across the plot.
    y = np.array(y, dtype=float)
    y[:2] = wrap(y[:2])
    jump = np.any(np.abs(np.diff(y[:2], axis=1)) > np.pi, axis=0)
    return np.insert(y, np.flatnonzero(jump) + 1, np.nan, axis=1)

th1, th2, w1, w2 = broken(sol_s.y)
pairs = [(th1, th2, "θ1", "θ2"), (th1, w1, "θ1", "ω1"), (th2, w2, "θ2", "ω2"),
         (w1, w2, "ω1", "ω2"), (th1, w2, "θ1", "ω2"), (th2, w1, "θ2", "ω1")]
fig, axes = plt.subplots(2, 3, figsize=(10, 6.2))
for ax, (u, v, nu, nv) in zip(axes.flat, pairs):
    ax.plot(u, v, lw=0.25)
    ax.set(xlabel=nu + (" (rad)" if "θ" in nu else " (rad/s)"), ylabel=nv + (" (rad)" if "θ" in nv else " (rad/s)"))
fig.suptitle("problem S: state variables against each other, 0–100 s")
fig.tight_layout()
""")
md("""
## Periodic, quasi-periodic, chaotic

A small oscillation along the slow normal mode is periodic (θ2 = √2 θ1 at
all times); a small generic start is quasi-periodic (two incommensurate
normal-mode frequencies); problem S is chaotic.
""")
code("""
unit = dpend.Pendulum.point_masses(1, 1, 1, 1, 9.81)
runs = {"periodic (slow mode)": [0.05, 0.05 * np.sqrt(2), 0, 0],
        "quasi-periodic": [0.05, 0.0, 0, 0],
        "chaotic (problem S)": [2.0, 2.5, 0, 0]}
fig, axes = plt.subplots(1, 3, figsize=(11, 3.4))
for ax, (name, y0) in zip(axes, runs.items()):
    r = dpend.simulate(unit, y0, 60.0, dt=0.01)
    b = broken(r.y)
    ax.plot(b[0], b[1], lw=0.4)
    ax.set(title=name, xlabel="θ1 (rad)", ylabel="θ2 (rad)")
fig.tight_layout()
""")

md("""
## Stick–slip: a driven pendulum with stiction on both joints

Our version of the paper's Figure 6: two uniform rods hanging at rest, Coulomb
friction with a higher breakaway torque on both joints, a slow sine torque at
the shoulder. The joints lock and unlock; the energy ledger closes (the
energy put in by the drive equals the energy gained plus the energy
dissipated by friction).
""")
code("""
sc = dpend.Scenario.from_preset("paper-stiction-slow")
fr = sc.simulate()
fig, (a, b, c) = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
a.plot(fr.t, fr.y[0], label="θ1"); a.plot(fr.t, fr.y[1], label="θ2")
a.set(ylabel="angle (rad)"); a.legend(ncol=2, fontsize=8)
for j, name in enumerate(["shoulder", "elbow"]):
    stuck = fr.mode[j] == 0
    b.fill_between(fr.t, j + 0.1, j + 0.9, where=stuck, step="post", alpha=0.6, label=f"{name} stuck")
b.set(yticks=[0.5, 1.5], yticklabels=["shoulder", "elbow"], ylabel="locked")
c.plot(fr.t, fr.drive_torque[0], label="drive torque, shoulder")
c.plot(fr.t, fr.friction_torque[0], label="friction torque, shoulder", lw=0.8)
c.plot(fr.t, fr.friction_torque[1], label="friction torque, elbow", lw=0.8)
c.set(xlabel="t (s)", ylabel="torque (N m)"); c.legend(fontsize=8)
print(f"{fr.n_switches} mode switches (shoulder, elbow); energy ledger closes to {fr.energy_balance_drift:.1e}")
""")

md("""
## Poincaré section at fixed energy

Orbits of the unit pendulum at H = −15 J, each seeded on the section
θ2 = 0 (ω2 > 0) and recorded at its crossings of it, projected on (θ1, ω1):
closed curves are quasi-periodic orbits on tori, the scattered points one
chaotic sea.
""")
code("""
pm = dpend.poincare_map(unit, -15.0, seed_angle=(-1.4, 1.4, 9), seed_omega=(-5.5, 4.0, 9), t_end=500.0, max_crossings=300)
fig, ax = plt.subplots(figsize=(6.5, 5.5))
ax.scatter(pm.points[0], pm.points[1], c=pm.orbit, s=0.6, cmap="turbo", linewidths=0)
ax.set(xlabel="θ1 (rad)", ylabel="ω1 (rad/s)", title="Poincaré section θ2 = 0, ω2 > 0, H = −15 J")
print(f"{len(pm.orbits)} orbits, {pm.points.shape[1]} crossings")
""")
md("""
## The largest Lyapunov exponent

The paper's way: the logarithm of the distance between two nearby
trajectories grows linearly while they are close; its slope is λ1. Benettin's
method (repeated renormalisation of one nearby trajectory) gives the
asymptotic exponent with an uncertainty. The fit over the first seconds
measures the finite-time growth from this start, which is faster than the
long-time average.
""")
code("""
sep = dpend.lyapunov(ps.pendulum, ps.y0, estimator="separation")
ben = dpend.lyapunov(ps.pendulum, ps.y0, estimator="benettin")
fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.8))
a.plot(sep.t, sep.ln_d, lw=0.8, label="ln d(t)")
tt = np.array([sep.fit_from, sep.fit_to])
a.plot(tt, sep.intercept + sep.slope * tt, "r--", label=f"fit: slope {sep.slope:.2f} ± {sep.stderr:.2f} /s")
a.set(xlabel="t (s)", ylabel="ln d", title="separation of two trajectories"); a.legend(fontsize=8)
b.plot(ben.t, ben.history)
b.axhline(ben.exponent, color="k", lw=0.6)
b.set(xlabel="t (s)", ylabel="λ1 estimate (1/s)", title=f"Benettin: λ1 = {ben.exponent:.3f} ± {ben.uncertainty:.3f} /s")
fig.tight_layout()
""")
md("""
## Linearization about the equilibria and the error of the linear model

The paper's A matrix (its §6.2) about hanging down: x' = A x. The linear
model is good for small deflections only: its error grows with the
deflection (here the shoulder deflected, from rest, over 10 s).
""")
code("""
lin = dpend.linearize(unit, "down-down", input="shoulder")
np.set_printoptions(precision=4, suppress=True)
print("A =")
print(lin.A)
print("B =", lin.B.ravel())
print("normal-mode frequencies (rad/s):", lin.frequencies)
err = dpend.linearization_error(unit, np.radians([1, 2, 5, 10, 20]))
fig, ax = plt.subplots(figsize=(7, 3.8))
for d, e in zip(err.deflections, err.error):
    ax.semilogy(err.t[1:], e[1:], label=f"{np.degrees(d):.0f}°")
ax.set(xlabel="t (s)", ylabel="|θ nonlinear − θ linear| (rad)", title="error of the linear model"); ax.legend(title="deflection", fontsize=8)
""")

md("""
## A flip map

The time until either link first flips over (|θ| passes π), over a grid of
starts from rest: 200 × 200 pendulums integrated at once (SIMD lanes on
every core), bit for bit the array `dpend map flip` writes.
""")
code("""
fm = dpend.map("flip", x=("theta1", -np.pi, np.pi, 200), y=("theta2", -np.pi, np.pi, 200), t_end=20.0)
fig, ax = plt.subplots(figsize=(6.4, 5.2))
# Starts on the edges (|θ| = π) count as flipped at t = 0: clip for the log scale.
im = ax.imshow(np.clip(fm.values, 0.3, None), origin="lower", extent=(fm.x[0], fm.x[-1], fm.y[0], fm.y[-1]),
               norm=matplotlib.colors.LogNorm(vmin=0.3, vmax=20.0), cmap="viridis", interpolation="nearest")
fig.colorbar(im, label="time of the first flip (s); 20 = none", extend="min")
ax.set(xlabel="θ1(0) (rad)", ylabel="θ2(0) (rad)", title="flip-time map, from rest")
ax.grid(False)
""")
nb = nbf.v4.new_notebook(cells=cells, metadata={"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}})
nbf.write(nb, sys.argv[1])
