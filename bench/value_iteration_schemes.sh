#!/usr/bin/env bash
# Value-iteration schemes on the shared workloads (docs/performance.md, "Gauss-Seidel and
# topological value iteration"): for each model and each --method, one line with the sweeps
# (the certificate's `iterations`), the certified bound of Q*, the exit code, wall and CPU
# seconds and the peak memory of the whole process.
#   bench/value_iteration_schemes.sh BUILD_DIR WORK_DIR [TOLERANCE]
# WORK_DIR receives the generated models (W1, W2, W3 of ../shared/bench/gen_mdp.py and W3 at
# gamma = 0.999), kept for later runs. Needs Debian's /usr/bin/python3 and GNU time.
set -euo pipefail
build=$(cd "$1" && pwd)
work=$2
tol=${3:-1e-6}
root=$(cd "$(dirname "$0")/.." && pwd)
gen=$root/../shared/bench
mkdir -p "$work"
make_model() {  # name, gen_mdp.py arguments...
  local name=$1
  shift
  if [ ! -s "$work/$name.qdm" ]; then
    /usr/bin/python3 "$gen/gen_mdp.py" "$@" "$work/$name.txt" >/dev/null
    /usr/bin/python3 "$gen/to_qdm.py" "$work/$name.txt" "$work/$name.qdm" >/dev/null
    rm -f "$work/$name.txt"
  fi
}
make_model W1 W1
make_model W2 W2
make_model W3 W3
make_model W3g999 grid --width 300 --height 300 --gamma 0.999 --seed 1
printf 'model\tmethod\tsweeps\tbound\texit\twall_s\tcpu_s\tpeak_MB\tscheme\n'
for m in W1 W2 W3 W3g999; do
  for method in auto vi gs tvi pi; do
    out=$work/$m-$method.json
    set +e
    /usr/bin/time -f '%e %U %S %M' -o "$work/time.txt" "$build/qdecomp" solve "$work/$m.qdm" \
      --what optimal --tolerance "$tol" --format json -o "$out" --method "$method" 2>/dev/null
    code=$?
    set -e
    /usr/bin/python3 - "$out" "$work/time.txt" "$m" "$method" "$code" <<'EOF'
import json, sys
out, tfile, model, method, code = sys.argv[1:]
wall, user, system, kb = open(tfile).read().split()[-4:]
try:
    c = json.load(open(out))["optimal"]["certificate_total"]
    sweeps, bound, scheme = c["iterations"], c["bound"], c["method"]
except (OSError, ValueError, KeyError):
    sweeps, bound, scheme = "-", "-", "-"
print(f"{model}\t{method}\t{sweeps}\t{bound}\t{code}\t{wall}\t"
      f"{float(user) + float(system):.2f}\t{int(kb) // 1024}\t{scheme}")
EOF
  done
done
