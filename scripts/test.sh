#!/usr/bin/env bash
# The README's test command: installs missing Debian packages, builds, runs every fast test
# (unit + property + proofs + CLI catalogue). Slow tests: scripts/test.sh -L slow after
# configuring with -DQDECOMP_SLOW_TESTS=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
cd build
ctest --output-on-failure -j"$(nproc)" "$@"
