#!/usr/bin/env bash
# Sets up a fresh machine and runs every test: the C++ suite (ctest) and the Python suite (pytest).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

echo "== C++ tests"
cmake -S . -B build/cpp-tests -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DDELTAEST_BUILD_TESTS=ON -DDELTAEST_BUILD_PYTHON=OFF > build-cpp-tests.log \
  || { cat build-cpp-tests.log; exit 1; }
rm -f build-cpp-tests.log
cmake --build build/cpp-tests -j 2
ctest --test-dir build/cpp-tests --output-on-failure -j 2

echo "== Python tests"
python3 -m pytest tests -q
