#!/usr/bin/env bash
# Configures and builds qdecomp in build/ (Release). Extra arguments go to cmake.
#   scripts/build.sh [--target T ...] [CMAKE ARGS...]
# --target builds only the named targets (and what they need) instead of everything: the main
# job builds only `qdecomp`, the test command everything.
set -euo pipefail
cd "$(dirname "$0")/.."
targets=()
while [ $# -gt 0 ] && [ "$1" = "--target" ]; do
  targets+=(--target "$2")
  shift 2
done
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build build -j"$(nproc)" "${targets[@]}"
