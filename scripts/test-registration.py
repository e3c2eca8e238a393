#!/usr/bin/python3
"""Checks what ctest runs of the Catch2 binary (the ctest entry "registration"):
- no hidden case (tag [.]: benchmarks and calibrations, run only by name) is run by any entry.
  A Catch2 v2 spec made of exclusions only ("~[slow]") matches hidden cases too, so every
  spec must exclude them itself;
- every entry's spec matches at least one case (a spec that matches nothing runs nothing).
Usage: scripts/test-registration.py BUILD_DIR. Exit 0 if both hold, 1 with the offenders named.
"""
import json
import os
import subprocess
import sys

build = sys.argv[1]
binary = os.path.join(build, "tests", "qdecomp_tests")


def names(spec):
    out = subprocess.run([binary, "--list-test-names-only", spec], capture_output=True,
                         text=True, check=False).stdout
    return {line.strip() for line in out.splitlines() if line.strip()}


hidden = names("[.]")
tests = json.loads(subprocess.run(["ctest", "--show-only=json-v1"], cwd=build,
                                  capture_output=True, text=True, check=True).stdout)["tests"]
bad = []
seen = {}
for t in tests:
    cmd = t.get("command") or []
    if len(cmd) < 2 or os.path.basename(cmd[0]) != "qdecomp_tests" or cmd[1].startswith("-"):
        continue
    spec = cmd[1]
    if spec not in seen:
        seen[spec] = names(spec)
    matched = seen[spec]
    if not matched:
        bad.append(f"{t['name']}: its spec {spec!r} matches no test case")
    for h in sorted(matched & hidden):
        bad.append(f"{t['name']}: runs the hidden case {h!r} (its spec {spec!r})")
for line in bad:
    print("registration:", line)
print(f"registration: {len(tests)} entries, {len(seen)} specs, {len(hidden)} hidden cases: "
      + ("FAIL" if bad else "ok"))
sys.exit(1 if bad else 0)
