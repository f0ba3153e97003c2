#!/usr/bin/env bash
# Development build of the native module without pip: builds crates/dpend-py
# with cargo and copies it next to python/dpend/__init__.py, so that
#   PYTHONPATH=python python -m pytest python/tests
# tests the working tree. PROFILE=dev (default: fast to build, slow to run)
# or PROFILE=release (what `pip install ./python` builds).
set -euo pipefail
cd "$(dirname "$0")/.."
profile=${PROFILE:-dev}
cargo build -q -p dpend-py --profile "$profile"
dir=$([ "$profile" = dev ] && echo debug || echo "$profile")
cp "target/$dir/lib_native.so" python/dpend/_native.abi3.so
echo "python/dpend/_native.abi3.so: $profile build"
