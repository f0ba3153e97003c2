#!/usr/bin/env bash
# Problem E side by side: dpend's ensemble lanes and our own scalar loop
# against the peers of shared/peers (the C loop vectorised with libmvec, the
# plain C loop, NumPy in place), one thread each, in interleaved rounds.
#
#   scripts/bench-ensemble.sh                 # ~3-5 minutes; prints the table
#   ROUNDS=3 scripts/bench-ensemble.sh
#   WORK=/tmp/x scripts/bench-ensemble.sh     # scratch folder (default: mktemp -d)
#
# Problem E: 65,536 point-mass pendulums (m = l = 1, g = 9.81) on a 256x256
# grid of (theta1, theta2) over [-pi, pi]^2 from rest, RK4, dt = 0.01, 1000
# steps. Rates are million pendulum-steps per second on the CPU-time basis
# (process CPU seconds / threads), as shared/peers reports them. The C peers
# are built as shared/peers/run.sh builds them (gcc -O3 -march=native; the
# libmvec variant with -DDECLARE_SIMD -fdisable-tree-sincos); NumPy runs the
# peers' own py/numpy_e.py `inplace` variant. Needs gcc, python3 (venv +
# pip: numpy), cargo.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PEERS_SRC=${PEERS_SRC:-$ROOT/../shared/peers}
WORK=${WORK:-$(mktemp -d /tmp/dpend-bench-e.XXXXXX)}
ROUNDS=${ROUNDS:-3}
log() { printf '[bench-ensemble %s] %s\n' "$(date -u +%T)" "$*" >&2; }

log "work folder: $WORK"
mkdir -p "$WORK"
rm -rf "$WORK/peers"
cp -r "$PEERS_SRC" "$WORK"
chmod -R u+w "$WORK/peers"
P=$WORK/peers
mkdir -p "$P/build"
RAW=$WORK/raw.jsonl
: >"$RAW"

log "setup: C peers (gcc -O3 -march=native, as run.sh)"
N="-O3 -march=native -fopenmp"
# shellcheck disable=SC2086
gcc $N -DDECLARE_SIMD -fdisable-tree-sincos -DVARIANT='"O3-native+libmvec"' \
    -o "$P/build/rk4_mvec" "$P/c/rk4_ens.c" -lmvec -lm 2>/dev/null
# shellcheck disable=SC2086
gcc $N -DVARIANT='"O3-native"' -o "$P/build/rk4_ieee" "$P/c/rk4_ens.c" -lmvec -lm 2>/dev/null

log "setup: python venv (numpy)"
[ -x "$WORK/venv/bin/python" ] || python3 -m venv "$WORK/venv"
"$WORK/venv/bin/pip" install -q numpy
PY=$WORK/venv/bin/python

log "setup: dpend (cargo build --release --example problem_e)"
(cd "$ROOT" && cargo build -q --release -p dpend-ensemble --example problem_e)
PE=${CARGO_TARGET_DIR:-$ROOT/target}/release/examples/problem_e

for r in $(seq 1 "$ROUNDS"); do
    log "round $r/$ROUNDS: dpend lanes"
    "$PE" lanes 1 3 | tail -n 2 | sed 's/^{/{"src": "dpend", /' >>"$RAW"
    log "round $r/$ROUNDS: C libmvec"
    REPEATS_E=2 "$P/build/rk4_mvec" blocked 1 "$P/build/e_mvec.bin" | sed 's/^{/{"src": "c", /' >>"$RAW"
    log "round $r/$ROUNDS: dpend scalar"
    "$PE" scalar 1 1 | tail -1 | sed 's/^{/{"src": "dpend", /' >>"$RAW"
    log "round $r/$ROUNDS: C scalar"
    REPEATS_E=1 "$P/build/rk4_ieee" scalar 1 "$P/build/e_ieee.bin" | sed 's/^{/{"src": "c", /' >>"$RAW"
    log "round $r/$ROUNDS: NumPy in place"
    (cd "$P/py" && PEERS_BUILD="$P/build" REPEATS_E=1 "$PY" -c '
import json, sys, numpy as np
import numpy_e as m
from timing import bench
y0 = m.grid_e(); n = y0.shape[1]
_, times, cpus = bench(lambda: m.make_inplace(n)(y0), repeats=1)
print(json.dumps({"src": "numpy", "peer": "numpy " + np.__version__, "variant": "inplace", "threads": 1, "N": n, "steps": m.STEPS, "times": times, "cpu": cpus}))
') >>"$RAW"
done

python3 - "$RAW" <<'EOF'
import json, statistics, sys
rates = {}
for line in open(sys.argv[1]):
    d = json.loads(line)
    if d["src"] == "dpend":
        name = d["impl"]
        r = [d["msteps_cpu_per_thread"]]
    else:
        name = d["peer"] + " " + d.get("variant", "")
        if d["src"] == "c" and "scalar" in d.get("variant", ""):
            name = d["peer"] + " scalar O3-native"
        r = [d["N"] * d["steps"] / c / 1e6 for c in d["cpu"]]
    rates.setdefault(name, []).extend(r)
print("| implementation | samples | M pendulum-steps/s per core (median) | best |")
print("|---|---|---|---|")
for k, v in rates.items():
    print(f"| {k} | {len(v)} | {statistics.median(v):.2f} | {max(v):.2f} |")
med = {k: statistics.median(v) for k, v in rates.items()}
def find(sub):
    for k in med:
        if sub in k:
            return med[k]
    return float("nan")
lanes, scalar = find("dpend lanes"), find("dpend scalar")
mvec, numpy = find("libmvec"), find("numpy")
print()
print("| ratio (medians, one run) | value | target |")
print("|---|---|---|")
print(f"| dpend lanes / C + libmvec | {lanes / mvec:.2f}x | >= 1 |")
print(f"| dpend lanes / NumPy in place | {lanes / numpy:.1f}x | >= 15 |")
print(f"| dpend lanes / dpend scalar | {lanes / scalar:.2f}x | >= 5 |")
EOF
