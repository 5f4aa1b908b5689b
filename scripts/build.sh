#!/usr/bin/env bash
# Configures (Release by default) and builds every target into build/.
set -euo pipefail
cd "$(dirname "$0")/.."
GEN=()
command -v ninja >/dev/null && GEN=(-G Ninja)
if [ ! -f build/CMakeCache.txt ]; then
  cmake -S . -B build "${GEN[@]}" -DPython_EXECUTABLE=/usr/bin/python3 >/dev/null
fi
cmake --build build -j "${KESSLER_JOBS:-2}"
