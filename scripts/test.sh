#!/usr/bin/env bash
# Sets up a fresh machine and runs the test command: the C++ suite (ctest) in the portable, ARM64,
# Cortex-M7 and sanitizer builds, the fuzz harnesses, and the Python suite (pytest). The whole
# C++ suite on x86-64, with and without -march=x86-64-v3: scripts/test_cpp.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/venv.sh
source scripts/ccache.sh

# ---- C++, portable Release build --------------------------------------------------------------
# The build a user installs (no ISA flags), for what needs Release: deltaest_realtime_tests
# (allocation detectors, noexcept, the recorded closed loop in double and float), record_run
# (the host float recording the firmware stage compares against) and the library the install test
# installs (tests/test_install.py). The rest of the C++ suite (deltaest_cpp_tests,
# deltaest_observer_tests) runs in the ARM64 Release build and under the sanitizers below, and the
# same core at -O3 on x86-64 through the Python suite; `bash scripts/test_cpp.sh` runs all of it
# here, and with -DDELTAEST_ARCH_FLAGS=-march=x86-64-v3 (docs/realtime.md, "ISA flags").
portable_tests() {
  local dir=build/cpp-tests
  echo "== C++ tests, portable Release build (deltaest_realtime_tests)"
  # shellcheck disable=SC2086  # DELTAEST_CCACHE_ARGS: words, or empty (scripts/ccache.sh)
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release $DELTAEST_CCACHE_ARGS \
    -DDELTAEST_BUILD_TESTS=ON -DDELTAEST_BUILD_PYTHON=OFF > build-cpp-tests.log \
    || { cat build-cpp-tests.log; exit 1; }
  rm -f build-cpp-tests.log
  cmake --build "$dir" -j 2 --target deltaest_realtime_tests record_run
  ctest --test-dir "$dir" --output-on-failure -j 2 -L '^deltaest_realtime_tests$'
  if [ -n "$DELTAEST_CCACHE_ARGS" ]; then ccache --show-stats | grep -iE 'hits|misses' || true; fi
}
portable_tests

# ---- embedded targets (docs/embedded.md) ----------------------------------------------------
# aarch64_tests: the C++ suite cross-built for ARM64 Linux (Release, the test files too: several
# tests compare the library's sums bit for bit with the same sums in the test file, and GCC fuses
# a*b + c into one FMA instruction on ARM64 at -O2 and above only, so both sides need one level;
# docs/realtime.md), run by ctest under
# qemu-aarch64: deltaest_cpp_tests (model, estimators, integrator, sensors, faults, robustness;
# double and float), deltaest_observer_tests and deltaest_joint_tests (the estimators on 1 and 6
# joints), without AkfLongRun (10^6 steps, minutes under emulation; it runs in the sanitizer
# build). deltaest_realtime_tests stays with the x86-64 stage above: each of its test processes
# first records a 2 s closed loop, which under emulation adds up over its 101 tests
# (docs/embedded.md).
aarch64_tests() {
  local dir=build/cpp-tests-aarch64
  echo "== C++ tests, aarch64 Linux under qemu-aarch64 (deltaest_cpp_tests, deltaest_observer_tests," \
    "deltaest_joint_tests)"
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    --toolchain cmake/toolchains/aarch64-linux-gnu.cmake -DDELTAEST_BUILD_TESTS=ON \
    -DDELTAEST_BUILD_PYTHON=OFF -DDELTAEST_GTEST_SOURCE_DIR=/usr/src/googletest > build-aarch64.log \
    || { cat build-aarch64.log; exit 1; }
  rm -f build-aarch64.log
  cmake --build "$dir" -j 2 --target deltaest_cpp_tests deltaest_observer_tests \
    deltaest_joint_tests
  ctest --test-dir "$dir" --output-on-failure -j 2 -L '^deltaest_(cpp|observer|joint)_tests$' \
    -E '^AkfLongRun\.'
}
aarch64_tests

# firmware_tests: the core built for a Cortex-M7 (arm-none-eabi, -fno-exceptions -fno-rtti), the
# bare-metal test image run under qemu-system-arm -M mps2-an500 against the host float build's
# recorded outputs, and the symbol checks (no heap, no exception runtime, float only) of the
# image and of the 1 kHz interrupt example (tests/firmware/CMakeLists.txt).
firmware_tests() {
  local dir=build/firmware
  echo "== firmware: Cortex-M7 image under qemu-system-arm (tests/firmware)"
  # record_run (the host float build's recording) from the portable build above
  cmake -S tests/firmware -B "$dir" -G Ninja \
    -DDELTAEST_RECORD_RUN="$PWD/build/cpp-tests/tests/cpp/record_run" > build-firmware.log \
    || { cat build-firmware.log; exit 1; }
  rm -f build-firmware.log
  cmake --build "$dir" -j 2
  ctest --test-dir "$dir" --output-on-failure
}
firmware_tests
# ---- end of embedded targets ----------------------------------------------------------------

# ---- sanitizer build (docs/realtime.md, "Sanitizers and fuzzing") ----------------------------
# sanitize_tests: the C++ suite built with -DDELTAEST_SANITIZE=ON (GCC, AddressSanitizer and
# UndefinedBehaviorSanitizer, every report fatal) at -O1, the test files themselves at -Og, with
# line tables (the Debug type, so Eigen's index and size assertions are on too), run by ctest:
# deltaest_cpp_tests (model, estimators, integrator, sensors, faults, robustness; AkfLongRun's
# 10^6 steps take about a minute here), deltaest_observer_tests and deltaest_joint_tests.
# deltaest_realtime_tests (allocation detectors, noexcept, the recorded closed loop) is left to
# the Release stages above for time: under ASan its build and its 2 s recording take minutes;
# `cmake --build build/cpp-tests-sanitize` builds it for a manual run.
sanitize_tests() {
  local dir=build/cpp-tests-sanitize
  echo "== C++ tests, -DDELTAEST_SANITIZE=ON (AddressSanitizer, UndefinedBehaviorSanitizer)"
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" \
    -DDELTAEST_SANITIZE=ON -DDELTAEST_BUILD_TESTS=ON -DDELTAEST_BUILD_PYTHON=OFF \
    -DDELTAEST_TEST_OPTIMIZATION=-Og > build-sanitize.log || { cat build-sanitize.log; exit 1; }
  rm -f build-sanitize.log
  cmake --build "$dir" -j 2 --target deltaest_cpp_tests deltaest_observer_tests \
    deltaest_joint_tests
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --test-dir "$dir" --output-on-failure -j 2 -L '^deltaest_(cpp|observer|joint)_tests$'
}
sanitize_tests
# ---- end of sanitizer build -------------------------------------------------------------------

# ---- fuzzing (docs/realtime.md, "Sanitizers and fuzzing") ------------------------------------
# fuzz_smoke: every libFuzzer harness of tests/fuzz (clang++-14, AddressSanitizer,
# UndefinedBehaviorSanitizer) for 5 s from the seeds of scripts/fuzz.sh (a minute in all); a
# crash, a sanitizer report or a failed contract check fails the command. Long campaigns with a
# kept corpus: bash scripts/fuzz.sh.
fuzz_smoke() {
  echo "== libFuzzer harnesses, 5 s each (scripts/fuzz.sh --smoke)"
  bash scripts/fuzz.sh --smoke
}
fuzz_smoke
# ---- end of fuzzing ---------------------------------------------------------------------------

# On every core (pytest-xdist), a test file's tests on one worker (--dist loadscope), so that a
# file's module-scoped fixtures (the 1 s `deltaest reproduce` of test_cli.py, the recorded runs of
# test_faults.py, test_plant.py, test_simulation.py) are computed once, not once per worker; the
# install test installs the portable Release tree built above instead of compiling the library
# once more (tests/test_install.py).
echo "== Python tests"
DELTAEST_CPP_BUILD_DIR="$PWD/build/cpp-tests" "$DELTAEST_PYTHON" -m pytest tests -q -n auto \
  --dist loadscope
