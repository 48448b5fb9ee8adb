#!/usr/bin/env bash
# Installs what deltaest needs on a Debian machine (system packages, then the Python package).
set -euo pipefail
cd "$(dirname "$0")/.."

apt_packages=(libeigen3-dev libbenchmark-dev libgtest-dev)
missing=()
for pkg in "${apt_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ((${#missing[@]})); then
  echo "== installing system packages: ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}"
fi

echo "== installing deltaest (C++ core + Python bindings)"
python3 -m pip install -q --disable-pip-version-check "scikit-build-core>=0.10" "pybind11>=2.12" ninja cmake
python3 -m pip install -q --disable-pip-version-check --no-build-isolation ".[test,bench]"
