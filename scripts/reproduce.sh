#!/usr/bin/env bash
# The README's main job: installs missing Debian packages, builds the qdecomp command (only it:
# not the tests, the benchmarks or the Python module), and runs the main job into report/ (see
# README). Extra arguments go to the qdecomp command.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh --target qdecomp
if ./build/qdecomp reproduce --help >/dev/null 2>&1; then
  ./build/qdecomp reproduce --output report "$@"
else
  ./build/qdecomp solve examples/illusion.qdm --exact "$@"
fi
