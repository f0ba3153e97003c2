#!/usr/bin/env python3
"""SciPy/NumPy reference values for dpend-rig's filter module.

Writes crates/dpend-rig/tests/data/scipy_filter.txt, read by
crates/dpend-rig/tests/identify.rs (`filter_matches_scipy`):

    python3 scripts/filter_reference.py > crates/dpend-rig/tests/data/scipy_filter.txt

Each line is `KIND ARGS : VALUES` (shortest round-trip decimals):
- `butter.b N FC FS` / `butter.a N FC FS`: scipy.signal.butter(N, FC, fs=FS);
- `zi N FC FS`: scipy.signal.lfilter_zi of that design, and `zi.exact N FC
  FS` the exact solution of its system for those (floating-point) b and a,
  in rational arithmetic (SciPy's LU solve loses up to ~1e-10 of it at a
  low cut-off, where the system's condition number reaches 1e8);
- `signal.x` (the input, 120 samples) and `filtfilt.y N FC FS`:
  scipy.signal.filtfilt(b, a, x) with its defaults (odd padding,
  padlen = 3 max(len(a), len(b)), method 'pad'); `filtfilt.y 2 10 100` of
  the first 10 samples only, the shortest input it takes at order 2;
- `gradient.t` / `gradient.f` / `gradient.d`: numpy.gradient(f, t,
  edge_order=2) on a non-uniform grid.
Needs NumPy and SciPy (python3 -m venv /tmp/pyenv-id && /tmp/pyenv-id/bin/pip
install numpy scipy).
"""
from fractions import Fraction

import numpy as np
import scipy
import scipy.linalg
import scipy.signal as ss


def line(kind, args, values):
    vals = " ".join(repr(float(v)) for v in values)
    print(f"{kind} {' '.join(str(a) for a in args)} : {vals}")


def exact_zi(b, a):
    """lfilter_zi's system (I - companion(a).T) zi = b[1:] - a[1:] b[0],
    solved by Gauss-Jordan elimination in rational arithmetic."""
    m = len(a) - 1
    ia = np.eye(m) - scipy.linalg.companion(a).T
    mat = [[Fraction(ia[i][j]) for j in range(m)] for i in range(m)]
    rhs = [Fraction(b[i + 1]) - Fraction(a[i + 1]) * Fraction(b[0]) for i in range(m)]
    for c in range(m):
        p = max(range(c, m), key=lambda r: abs(mat[r][c]))
        mat[c], mat[p] = mat[p], mat[c]
        rhs[c], rhs[p] = rhs[p], rhs[c]
        for r in range(m):
            if r != c:
                f = mat[r][c] / mat[c][c]
                mat[r] = [x - f * y for x, y in zip(mat[r], mat[c])]
                rhs[r] -= f * rhs[c]
    return [rhs[i] / mat[i][i] for i in range(m)]


print(f"# scipy {scipy.__version__}, numpy {np.__version__}: scripts/filter_reference.py")
designs = [(1, 10, 500), (2, 5, 500), (4, 5, 498.7), (4, 20, 500), (5, 3, 250),
           (8, 40, 500), (3, 100, 500), (6, 2, 100)]
for n, fc, fs in designs:
    b, a = ss.butter(n, fc, fs=fs)
    line("butter.b", (n, fc, fs), b)
    line("butter.a", (n, fc, fs), a)
    line("zi", (n, fc, fs), ss.lfilter_zi(b, a))
    line("zi.exact", (n, fc, fs), [float(v) for v in exact_zi(b, a)])

k = np.arange(120)
x = np.sin(0.07 * k) + 0.5 * np.cos(0.31 * k + 0.4) + 0.2 * np.sin(1.9 * k) + 0.01 * k
line("signal.x", (), x)
for n, fc, fs in [(4, 5, 100), (3, 20, 100), (1, 30, 100), (2, 5, 500), (8, 40, 500)]:
    b, a = ss.butter(n, fc, fs=fs)
    line("filtfilt.y", (n, fc, fs), ss.filtfilt(b, a, x))
# The shortest input filtfilt takes for order 2: padlen + 1 = 10 samples.
b, a = ss.butter(2, 10, fs=100)
line("filtfilt.y", (2, 10, 100), ss.filtfilt(b, a, x[:10]))

j = np.arange(25)
t = 0.01 * j + 0.003 * np.sin(1.3 * j)
f = np.exp(np.sin(3 * t))
line("gradient.t", (), t)
line("gradient.f", (), f)
line("gradient.d", (), np.gradient(f, t, edge_order=2))
