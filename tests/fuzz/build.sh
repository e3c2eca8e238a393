#!/bin/sh
# Builds the libFuzzer targets with CMake and clang 14 into build-fuzz/ (docs/testing.md):
#   tests/fuzz/build.sh            -> build-fuzz/tests/fuzz/{fuzz_model_reader,fuzz_solve,fuzz_options}
# Every object is instrumented (-DQDECOMP_FUZZ=ON: fuzzer-no-link, address, undefined).
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
bash "$root/scripts/install-deps.sh" clang-14 libclang-rt-14-dev
cmake -S "$root" -B "$root/build-fuzz" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_C_COMPILER=clang-14 -DQDECOMP_FUZZ=ON \
  -DQDECOMP_BUILD_TESTS=OFF -DQDECOMP_BUILD_BENCH=OFF -DQDECOMP_BUILD_PROOFS=OFF >/dev/null
cmake --build "$root/build-fuzz" -j"$(nproc)" --target fuzz_model_reader fuzz_solve fuzz_options
echo "built $root/build-fuzz/tests/fuzz/fuzz_model_reader fuzz_solve fuzz_options"
