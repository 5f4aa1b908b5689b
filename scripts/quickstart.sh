#!/usr/bin/env bash
# Quick start: install what is missing, build, and run the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
bash scripts/build.sh
exec ./build/kessler main --force "$@"  # the quick start regenerates results/main
