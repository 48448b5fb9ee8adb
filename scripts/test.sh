#!/usr/bin/env bash
# Sets up a fresh machine and runs every test: the C++ suite (ctest) and the Python suite (pytest).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/venv.sh

# cpp_tests BUILD_DIR [CMAKE_ARGS...]: configure, build and run the C++ suite.
cpp_tests() {
  local dir=$1
  shift
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DDELTAEST_BUILD_TESTS=ON -DDELTAEST_BUILD_PYTHON=OFF "$@" > build-cpp-tests.log \
    || { cat build-cpp-tests.log; exit 1; }
  rm -f build-cpp-tests.log
  cmake --build "$dir" -j 2
  ctest --test-dir "$dir" --output-on-failure -j 2
}

echo "== C++ tests"
cpp_tests build/cpp-tests

# The opt-in ISA build of docs/realtime.md (DELTAEST_ARCH_FLAGS), where this CPU can run it:
# AVX2 and FMA change Eigen's code paths and the rounding (fused multiply-adds).
v3=yes
for flag in avx2 fma bmi1 bmi2 f16c movbe abm; do  # x86-64-v3 (abm: lzcnt)
  grep -qw "$flag" /proc/cpuinfo || v3=no
done
if [ "$v3" = yes ]; then
  echo "== C++ tests, -DDELTAEST_ARCH_FLAGS=-march=x86-64-v3"
  cpp_tests build/cpp-tests-v3 -DDELTAEST_ARCH_FLAGS=-march=x86-64-v3
else
  echo "== C++ tests, -march=x86-64-v3: skipped, this CPU lacks part of x86-64-v3"
fi

echo "== Python tests"
"$DELTAEST_PYTHON" -m pytest tests -q
