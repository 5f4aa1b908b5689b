#!/usr/bin/env bash
# Builds and runs every test (C++ GoogleTest and Python pytest) through CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
bash scripts/build.sh
cd build
ctest --output-on-failure -j "${KESSLER_JOBS:-2}"
