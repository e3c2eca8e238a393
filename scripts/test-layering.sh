#!/usr/bin/env bash
# The ctest entry "layering" (docs/architecture.md): shows that the build enforces the layers.
# Builds two probe objects with the usage requirements of the solvers layer: one including only
# what solvers may include must compile; one including a worlds header must fail, with the
# compiler naming that header as not found.   Usage: scripts/test-layering.sh BUILD_DIR
set -uo pipefail
build=$1
if ! out=$(cmake --build "$build" --target layering_probe_allowed 2>&1); then
  echo "layering: the allowed probe did not compile:"
  echo "$out" | tail -20
  exit 1
fi
if out=$(cmake --build "$build" --target layering_probe_violation 2>&1); then
  echo "layering: a solvers file including qdecomp/worlds/racetrack.hpp compiled; the layers are not enforced"
  exit 1
fi
# GCC: "qdecomp/worlds/racetrack.hpp: No such file or directory"; clang: "'qdecomp/worlds/racetrack.hpp' file not found"
if ! grep -Eq "qdecomp/worlds/racetrack.hpp('|: No such file or directory| file not found)" <<<"$out" ||
  ! grep -Eq "No such file or directory|file not found" <<<"$out"; then
  echo "layering: the violating probe failed, but not for its include:"
  echo "$out" | tail -20
  exit 1
fi
echo "layering: solvers may include mdp; its include of worlds/racetrack.hpp fails to compile"
