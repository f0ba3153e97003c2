#!/usr/bin/env bash
# The fuzz targets (fuzz/README.md), each for a short seeded run: CI's
# fuzz step, a minute in all. Installs cargo-fuzz when it is missing.
#
#   fuzz/run.sh              every target, FUZZ_SECONDS (default 8) each
#   fuzz/run.sh npy 600      one target, ten minutes
#
# A crash fails the run; libFuzzer prints the input and saves it under
# fuzz/artifacts/TARGET/ (fuzz/README.md: what to do with it).
set -euo pipefail
echo "== fuzz (fuzz/run.sh)"
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never
# cargo-fuzz passes nightly flags (-Z, -Cpasses=sancov-module, ...):
# RUSTC_BOOTSTRAP=1 lets the stable toolchain take them.
export RUSTC_BOOTSTRAP=1
# The version this was set up with (its own lock file: --locked).
CARGO_FUZZ_VERSION=0.13.2
if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "== cargo install cargo-fuzz $CARGO_FUZZ_VERSION"
  cargo install cargo-fuzz --locked --version "$CARGO_FUZZ_VERSION"
fi
targets=${1:-$(cargo fuzz list)}
secs=${2:-${FUZZ_SECONDS:-8}}
# CI builds fast: the dev profile, no sanitizer (the code is safe Rust;
# the build of every dependency with coverage instrumentation is most of
# the time). A long run wants FUZZ_RELEASE=1 (optimised, several times
# the executions per second) and may add FUZZ_SANITIZER=address.
san=${FUZZ_SANITIZER:-none}
profile=--dev
[ "${FUZZ_RELEASE:-0}" = 1 ] && profile=--release
echo "== cargo fuzz build $profile --sanitizer $san"
# fuzz/Cargo.lock holds the root Cargo.lock's versions and the fuzz-only
# crates (fuzz/README.md); a build that has to change it means a dependency
# moved in the workspace without it, and the fuzz build would run on
# versions nothing else was tested with.
lock_before=$(cksum < fuzz/Cargo.lock)
cargo fuzz build "$profile" --sanitizer "$san"
if [ "$(cksum < fuzz/Cargo.lock)" != "$lock_before" ]; then
  echo "fuzz/Cargo.lock changed during the build: it is out of step with Cargo.lock." >&2
  echo "Refresh it from the root's (fuzz/README.md) and commit it:" >&2
  echo "  cp Cargo.lock fuzz/Cargo.lock && cargo metadata --manifest-path fuzz/Cargo.toml --format-version 1 > /dev/null" >&2
  exit 1
fi
# New inputs a run finds go to a scratch corpus, not into fuzz/corpus/.
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
for t in $targets; do
  echo "== fuzz $t: ${secs} s, seed 1"
  mkdir -p "$scratch/$t"
  log="$scratch/$t.log"
  if ! cargo fuzz run "$profile" --sanitizer "$san" "$t" "$scratch/$t" "fuzz/corpus/$t" -- \
    -seed=1 -max_total_time="$secs" -timeout=10 -rss_limit_mb=4096 \
    -print_final_stats=1 >"$log" 2>&1; then
    tail -n 80 "$log" >&2
    echo "fuzz target $t failed: the input is in fuzz/artifacts/$t/ (fuzz/README.md)" >&2
    exit 1
  fi
  grep -E '^(INFO: seed corpus|#[0-9]+[[:space:]]+(INITED|DONE))|^Done|stat::number_of_executed_units' "$log" || true
done
echo "== fuzz: every target ran ${secs} s without a crash"
