#!/usr/bin/env bash
# The ctest entry "consumer" (docs/cpp.md): installs the build into a temporary prefix, builds
# examples/consumer against it with find_package(qdecomp), runs it on examples/illusion.qdm
# (expected values by hand, in the model file's comment), and imports the installed Python
# module from the prefix.   Usage: scripts/test-consumer.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
cmake -S "$src/examples/consumer" -B "$tmp/b" -DCMAKE_PREFIX_PATH="$tmp/prefix" >/dev/null
cmake --build "$tmp/b" >/dev/null
out=$("$tmp/b/consumer" "$src/examples/illusion.qdm")
expected="V*(s0) = 3, V^pi~(s0) = 2, loss 1"
if [ "$out" != "$expected" ]; then
  echo "consumer printed '$out', expected '$expected'"
  exit 1
fi
echo "consumer: $out"
site=$(ls -d "$tmp"/prefix/lib/python3*/dist-packages 2>/dev/null | head -1 || true)
if [ -n "$site" ]; then
  PYTHONPATH="$site" /usr/bin/python3 -c "
import qdecomp
m = qdecomp.read_model('$src/examples/illusion.qdm')
loss = qdecomp.solve(m, exact=True)['selfish']['loss'][0]
assert loss == 1, loss
print('installed Python module: loss', loss)"
fi
