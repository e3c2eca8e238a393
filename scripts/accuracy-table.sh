#!/usr/bin/env bash
# The accuracy table of docs/solvers.md ("Accuracy") is this command's output: it runs
# bench/accuracy_table (certified bound against the true error of the exact rational solver,
# 5 seeds per row; it exits non-zero if any certificate were violated) and compares its table
# with the block of docs/solvers.md between the two "accuracy_table" markers.
#   scripts/accuracy-table.sh BUILD_DIR            exit 1 if the docs' table is stale
#   scripts/accuracy-table.sh BUILD_DIR --update   rewrite the docs' table (atomically)
# ctest runs the first form (entry "accuracy_table"), so the table in the docs is the one the
# current code prints.
set -euo pipefail
build=$1 mode=${2:-check}
root=$(cd "$(dirname "$0")/.." && pwd)
doc="$root/docs/solvers.md"
begin='<!-- accuracy_table: begin (scripts/accuracy-table.sh writes this block) -->'
end='<!-- accuracy_table: end -->'
table=$("$build/bench/accuracy_table" 5)
grep -qxF "$begin" "$doc" && grep -qxF "$end" "$doc" || {
  echo "accuracy-table: $doc has no markers '$begin' / '$end'" >&2; exit 2; }
current=$(awk -v b="$begin" -v e="$end" '$0 == e {on = 0} on {print} $0 == b {on = 1}' "$doc")
if [ "$mode" = --update ]; then
  tmp=$(mktemp "$doc.XXXXXX")
  awk -v b="$begin" -v e="$end" -v t="$table" \
    '$0 == e {print t; on = 0} !on {print} $0 == b {on = 1}' "$doc" > "$tmp"
  mv "$tmp" "$doc"
  echo "accuracy-table: $doc updated"
elif [ "$current" = "$table" ]; then
  echo "accuracy-table: docs/solvers.md holds the table the code prints"
else
  echo "accuracy-table: docs/solvers.md's table differs from what the code prints:" >&2
  diff <(printf '%s\n' "$current") <(printf '%s\n' "$table") >&2 || true
  echo "accuracy-table: run scripts/accuracy-table.sh $build --update" >&2
  exit 1
fi
