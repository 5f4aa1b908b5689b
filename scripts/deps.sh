#!/usr/bin/env bash
# Installs the Debian packages Kessler needs, if any are missing (quiet when all are present).
set -euo pipefail
PKGS=(cmake ninja-build g++ libtorch-dev libopenblas0-openmp libeigen3-dev libcli11-dev
      libtomlplusplus-dev nlohmann-json3-dev libfmt-dev pybind11-dev python3-dev python3-numpy
      python3-matplotlib python3-pytest libgtest-dev googletest libbenchmark-dev clang libclang-rt-14-dev
      libopenmpi-dev openmpi-bin)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "Installing missing Debian packages: ${missing[*]}"
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
