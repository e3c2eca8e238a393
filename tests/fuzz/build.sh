#!/bin/sh
# Builds the libFuzzer target (not part of the CMake build). Usage, from anywhere:
#   tests/fuzz/build.sh [output]     (default output: build-fuzz/fuzz_model_reader)
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
out=${1:-"$root/build-fuzz/fuzz_model_reader"}
mkdir -p "$(dirname "$out")"
clang++-14 -std=c++20 -O1 -g -fno-omit-frame-pointer \
  -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -I "$root/src" $(pkg-config --cflags gmpxx gmp) \
  "$root/tests/fuzz/fuzz_model_reader.cpp" \
  "$root/src/mdp/model_io.cpp" "$root/src/mdp/atomic_file.cpp" "$root/src/mdp/rational.cpp" "$root/src/mdp/decomposed_mdp.cpp" \
  $(pkg-config --libs gmpxx gmp) -o "$out"
echo "built $out"
