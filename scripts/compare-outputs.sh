#!/usr/bin/env bash
# Runs every command of a fixed list with two qdecomp binaries and compares all they print and
# write, byte for byte: the check that a refactoring changed no output.
#   scripts/compare-outputs.sh OLD_BINARY NEW_BINARY [WORKDIR]
# Lines that hold wall times (which differ between any two runs) are dropped before comparing
# (see `strip` below), and stderr is compared sorted (worker threads print progress in any
# order). Exit 0 if every output agrees, 1 with the differing files listed otherwise. About a
# two minutes on 2 cores.
set -uo pipefail
old=$(realpath "$1") new=$(realpath "$2")
work=${3:-$(mktemp -d)}
root=$(cd "$(dirname "$0")/.." && pwd)
shared=$(realpath "$root/../shared" 2>/dev/null || true)
models="$root/tests/data/models"

# one command per line; {Q} is the binary, {O} the output folder of this run
commands() {
  for m in "$models"/*.qdm "$root/examples/illusion.qdm"; do
    b=$(basename "$m" .qdm)
    for what in optimal selfish; do
      for fmt in table csv json; do
        echo "{Q} solve $m --what $what --format $fmt"
      done
      echo "{Q} solve $m --what $what --exact --format json"
    done
    echo "{Q} solve $m --what optimal --method pi --format json"
    echo "{Q} solve $m --what optimal --method vi --format json"
    echo "{Q} solve $m --what selfish --format npz -o {O}/$b.npz"
    echo "{Q} validate $m"
    echo "{Q} convert $m {O}/$b.drn"
    echo "{Q} convert $m {O}/$b.tra"
  done
  echo "{Q} generate random --states 40 --actions 3 --successors 3 --components 2 --seed 5 --terminals 2 -o {O}/gen.qdm"
  echo "{Q} generate random --oracle-grade --states 8 --actions 3 --seed 3 -o {O}/og.qdm"
  echo "{Q} solve {O}/gen.qdm --what optimal --format json --save-pi-star {O}/pistar.txt"
  echo "{Q} solve {O}/gen.qdm --what evaluate --policy {O}/pistar.txt --format csv"
  echo "{Q} export dollars-euros -o {O}/de.qdm"
  echo "{Q} export racetrack --track tiny -o {O}/rt.qdm"
  echo "{Q} solve {O}/rt.qdm --what selfish --format csv"
  for method in local-q local-sarsa global-q global-sarsa; do
    echo "{Q} learn dollars-euros --method $method --steps 3000 --seeds 4"
    echo "{Q} learn $models/three_components.qdm --method $method --steps 2000 --seeds 3 --format json"
    echo "{Q} learn $models/three_components.qdm --method $method --steps 2000 --seeds 3 --format csv --states 0,1"
    echo "{Q} learn $models/three_components.qdm --method $method --steps 500 --seeds 1"
    echo "{Q} trace dollars-euros --method $method --steps 200 --seed 1 -o {O}/$method.trace"
    echo "{Q} trace $models/unavailable_action.qdm --method $method --steps 100 --seed 2 --exact -o {O}/$method-exact.trace"
    echo "{Q} check-trace dollars-euros {O}/$method.trace"
    echo "{Q} check-trace $models/unavailable_action.qdm {O}/$method-exact.trace"
  done
  echo "{Q} diff-trace {O}/local-q.trace {O}/local-sarsa.trace"
  echo "{Q} solve {O}/de.qdm --what selfish --format csv | tables_csv > {O}/tables.csv"
  echo "{Q} check {O}/de.qdm --tables {O}/tables.csv"
  echo "{Q} check {O}/de.qdm --tables {O}/tables.csv --against optimal --format json"
  echo "{Q} check-finite {O}/de.qdm --method local-q --steps 500 --seeds 3 --tables {O}/tables.csv"
  echo "{Q} table dollars-euros"
  echo "{Q} table dollars-euros --format csv"
  echo "{Q} map dollars-euros --resolution 31 --no-figure --output-dir {O}/map"
  echo "{Q} reproduce racetrack --track tiny --seeds 2 --episodes 20 --no-references --output {O}/rt-report"
  echo "{Q} fishery reference --help"
  # the worlds' references (solve_references with every_reference_request), 1 and 2 threads
  echo "{Q} reproduce racetrack --track tiny --seeds 1 --episodes 20 --threads 1 --output {O}/rt-ref1"
  echo "{Q} reproduce racetrack --track tiny --seeds 1 --episodes 20 --threads 2 --output {O}/rt-ref2"
  echo "{Q} fishery reference --world small --threads 2 --csv {O}/fishery-small.csv"
  echo "{Q} reproduce fishery --seeds 2 --episodes 20 --output {O}/fishery-report"
  if [ -f "$work/w2.qdm" ]; then
    echo "{Q} solve $work/w2.qdm --what optimal --format json"
    echo "{Q} solve $work/w2.qdm --what selfish --format csv"
  fi
}

# two runs of the Q~_j rows of a solve CSV, as a learned-tables CSV for check and check-finite
tables_csv() {
  awk -F, 'NR == 1 { print "run,component,state,action,value" }
           $2 == "Q~_j" { for (r = 0; r < 2; ++r) print r "," $3 "," $4 "," $5 "," $7 }'
}

# text files without their wall-time lines, stderr sorted; other files whole
strip() {
  if ! grep -Iq . "$1" 2>/dev/null; then cat "$1"; return; fi
  local order=cat
  # stderr: progress counters "[3/8]" count completions, whose order varies: dropped, then sorted
  [[ $1 == *.err ]] && order="sed -E s@\[[0-9]+/[0-9]+\]@[n]@ | sort"
  # a progress line keeps its counts; only its wall time is blanked
  { grep -Ev 'seconds|elapsed| s\)|in [0-9.]+ ?s\b|[0-9.]+ ?ms\b|time:|wall' "$1" || true; } |
    sed -E 's/: [0-9.]+ s, /: T s, /' |
    eval "$order"
}

run_all() {  # binary, output folder
  local bin=$1 out=$2 i=0
  rm -rf "$out" && mkdir -p "$out"
  while IFS= read -r line; do
    i=$((i + 1))
    cmd=${line//\{Q\}/$bin}
    cmd=${cmd//\{O\}/$out}
    (cd "$out" && eval "$cmd") >"$out/cmd$i.out" 2>"$out/cmd$i.err"
    echo "$?" >"$out/cmd$i.rc"
    sed -i "s#$out#{O}#g; s#$bin#{Q}#g" "$out/cmd$i.out" "$out/cmd$i.err"
  done < <(commands)
}

mkdir -p "$work"
if [ -n "$shared" ] && [ -f "$shared/bench/gen_mdp.py" ] && [ ! -f "$work/w2.qdm" ]; then
  # the benchmark workload W2 (10,000 states), K = 2
  /usr/bin/python3 "$shared/bench/gen_mdp.py" W2 "$work/w2.txt" >/dev/null &&
    /usr/bin/python3 "$shared/bench/to_qdm.py" "$work/w2.txt" "$work/w2.qdm" --k 2 >/dev/null
  rm -f "$work/w2.txt"
fi
run_all "$old" "$work/old"
run_all "$new" "$work/new"
status=0
while IFS= read -r f; do
  rel=${f#"$work/old/"}
  if [ ! -f "$work/new/$rel" ]; then echo "only in old: $rel"; status=1; continue; fi
  if ! cmp -s <(strip "$f") <(strip "$work/new/$rel"); then echo "differs: $rel"; status=1; fi
done < <(find "$work/old" -type f ! -name timings.txt | sort)  # timings.txt: wall times only
while IFS= read -r f; do
  rel=${f#"$work/new/"}
  [ -f "$work/old/$rel" ] || { echo "only in new: $rel"; status=1; }
done < <(find "$work/new" -type f | sort)
n=$(commands | wc -l)
[ $status -eq 0 ] && echo "compare-outputs: all $n commands agree (outputs in $work)"
exit $status
