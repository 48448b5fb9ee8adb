#!/usr/bin/env bash
# Installs what deltaest needs on a Debian 12/13 machine: the system packages through apt (as root
# or through sudo), then deltaest itself into a virtual environment of the project's own, `.venv/`
# (Debian's /usr/bin/python3 refuses `pip install` outside one, PEP 668). An active virtual
# environment ($VIRTUAL_ENV) is used instead; DELTAEST_VENV names another location.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/venv.sh

apt_packages=(
  g++ cmake ninja-build git ccache              # C++ toolchain (ccache: see below)
  python3-dev python3-venv                      # headers for the extension, venv for PEP 668
  libeigen3-dev libgtest-dev libbenchmark-dev   # Eigen, GoogleTest, Google Benchmark
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm qemu-user g++-aarch64-linux-gnu googletest  # docs/embedded.md
  clang-14 libclang-rt-14-dev llvm-14           # libFuzzer, its sanitizers, llvm-symbolizer (scripts/fuzz.sh)
)
missing=()
for pkg in "${apt_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ((${#missing[@]})); then
  echo "== installing system packages: ${missing[*]}"
  sudo_cmd=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo > /dev/null || {
      echo "setup: missing system packages (${missing[*]}); run as root or install sudo" >&2
      exit 1
    }
    sudo_cmd=(sudo)
  fi
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}"
fi

if [ ! -x "$DELTAEST_PYTHON" ]; then
  echo "== creating the virtual environment $DELTAEST_VENV"
  python3 -m venv "$DELTAEST_VENV"
fi
# The compiler cache (scripts/ccache.sh): the wheel's build of the library is then served
# again to the test command's portable build, which compiles it with the same flags.
source scripts/ccache.sh
CMAKE_ARGS="${CMAKE_ARGS:+$CMAKE_ARGS }${DELTAEST_CCACHE_ARGS}"
export CMAKE_ARGS
pip=("$DELTAEST_PYTHON" -m pip install -q --disable-pip-version-check)
echo "== installing deltaest (C++ core + Python bindings) into $DELTAEST_VENV"
"${pip[@]}" "scikit-build-core>=0.10" "pybind11>=2.12"
"${pip[@]}" --no-build-isolation ".[test,bench]"
echo "== deltaest is installed in $DELTAEST_VENV: run '$DELTAEST_VENV/bin/deltaest', or"
echo "   'source $DELTAEST_VENV/bin/activate' first to use 'deltaest' and 'import deltaest'"
