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

# ---- embedded targets (docs/embedded.md) ----------------------------------------------------
# aarch64_tests: the C++ suite cross-built for ARM64 Linux, run by ctest under qemu-aarch64:
# deltaest_cpp_tests (model, estimators, integrator, robustness; double and float) and
# deltaest_observer_tests, without AkfLongRun (10^6 steps). Left to the x86-64 stages, as minutes per test under emulation
# (docs/embedded.md): AkfLongRun and deltaest_realtime_tests (each of its test processes first
# records a 2 s closed loop with 100 RK4 substeps per sample; FloatAgainstDouble is there too).
aarch64_tests() {
  local dir=build/cpp-tests-aarch64
  echo "== C++ tests, aarch64 Linux under qemu-aarch64 (deltaest_cpp_tests, deltaest_observer_tests)"
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    --toolchain cmake/toolchains/aarch64-linux-gnu.cmake -DDELTAEST_BUILD_TESTS=ON \
    -DDELTAEST_BUILD_PYTHON=OFF -DDELTAEST_GTEST_SOURCE_DIR=/usr/src/googletest > build-aarch64.log \
    || { cat build-aarch64.log; exit 1; }
  rm -f build-aarch64.log
  cmake --build "$dir" -j 2 --target deltaest_cpp_tests deltaest_observer_tests
  ctest --test-dir "$dir" --output-on-failure -j 2 \
    -E '^(Realtime|AllocationProbe|deltaest_realtime_tests|AkfLongRun|FloatAgainstDouble)'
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
# UndefinedBehaviorSanitizer, every report fatal) at -O1 with line tables (the Debug type, so
# Eigen's index and size assertions are on too), run by ctest: deltaest_cpp_tests (model,
# estimators, integrator, sensors, faults, robustness; AkfLongRun's 10^6 steps take
# about a minute here) and deltaest_observer_tests. deltaest_realtime_tests (allocation detectors, noexcept, the recorded
# closed loop) is left to the Release stages above for time: under ASan its build and its 2 s
# recording take minutes; `cmake --build build/cpp-tests-sanitize` builds it for a manual run.
sanitize_tests() {
  local dir=build/cpp-tests-sanitize
  echo "== C++ tests, -DDELTAEST_SANITIZE=ON (AddressSanitizer, UndefinedBehaviorSanitizer)"
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" \
    -DDELTAEST_SANITIZE=ON -DDELTAEST_BUILD_TESTS=ON -DDELTAEST_BUILD_PYTHON=OFF \
    > build-sanitize.log || { cat build-sanitize.log; exit 1; }
  rm -f build-sanitize.log
  cmake --build "$dir" -j 2 --target deltaest_cpp_tests deltaest_observer_tests
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --test-dir "$dir" --output-on-failure -j 2 -E '^deltaest_realtime_tests$' 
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

# On every core (pytest-xdist); the install test installs the portable Release tree built above
# instead of compiling the library once more (tests/test_install.py).
echo "== Python tests"
DELTAEST_CPP_BUILD_DIR="$PWD/build/cpp-tests" "$DELTAEST_PYTHON" -m pytest tests -q -n auto
