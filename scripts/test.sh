#!/usr/bin/env bash
# Builds and runs every test (C++ GoogleTest and Python pytest) through CTest, then each libFuzzer
# target for KESSLER_FUZZ_SECONDS (60 by default; 0 skips them).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
bash scripts/build.sh
(cd build && ctest --output-on-failure -j "${KESSLER_JOBS:-2}")
if [ "${KESSLER_FUZZ_SECONDS:-60}" != "0" ]; then
  bash scripts/fuzz.sh "${KESSLER_FUZZ_SECONDS:-60}"
fi
