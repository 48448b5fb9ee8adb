#!/usr/bin/env bash
# The whole C++ suite on this machine's x86-64 (a part of it runs in the test command; see
# scripts/test.sh): every program of tests/cpp in the portable Release build, then again with
# -DDELTAEST_ARCH_FLAGS=-march=x86-64-v3 (AVX2, FMA: other Eigen code paths and fused
# multiply-adds, docs/realtime.md "ISA flags") where this CPU has x86-64-v3. Needs the packages of
# scripts/setup.sh (run it, or scripts/test.sh, once).
#
#   bash scripts/test_cpp.sh [--no-isa]
set -euo pipefail
cd "$(dirname "$0")/.."

# cpp_suite BUILD_DIR [CMAKE_ARGS...]: configure, build and run every C++ test program.
cpp_suite() {
  local dir=$1
  shift
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DDELTAEST_BUILD_TESTS=ON -DDELTAEST_BUILD_PYTHON=OFF "$@" > "$dir.log" 2>&1 \
    || { cat "$dir.log"; exit 1; }
  rm -f "$dir.log"
  cmake --build "$dir" -j "$(nproc)"
  ctest --test-dir "$dir" --output-on-failure -j "$(nproc)"
}

mkdir -p build
echo "== C++ tests, portable Release build"
cpp_suite build/cpp-tests

[ "${1:-}" = --no-isa ] && exit 0
v3=yes
for flag in avx2 fma bmi1 bmi2 f16c movbe abm; do  # x86-64-v3 (abm: lzcnt)
  grep -qw "$flag" /proc/cpuinfo || v3=no
done
if [ "$v3" = yes ]; then
  echo "== C++ tests, -DDELTAEST_ARCH_FLAGS=-march=x86-64-v3"
  cpp_suite build/cpp-tests-v3 -DDELTAEST_ARCH_FLAGS=-march=x86-64-v3
else
  echo "== C++ tests, -march=x86-64-v3: skipped, this CPU lacks part of x86-64-v3"
fi
