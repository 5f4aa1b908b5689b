#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, AddressSanitizer + UndefinedBehaviorSanitizer) into
# build-fuzz/ and runs each for SECONDS (default 60) on a copy of its seed corpus in fuzz/corpus.
# Longer runs: bash scripts/fuzz.sh 3600. A finding stops its target and leaves a crash-* file in
# build-fuzz/findings/; the script then exits non-zero.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET="${1:-60}"
if ! command -v clang++ >/dev/null; then
  echo "fuzz.sh: clang++ not found (Debian: apt-get install clang libclang-rt-14-dev)" >&2
  exit 1
fi
GEN=()
command -v ninja >/dev/null && GEN=(-G Ninja)
if [ ! -f build-fuzz/CMakeCache.txt ]; then
  cmake -S . -B build-fuzz "${GEN[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DKESSLER_FUZZ=ON -DKESSLER_WITH_TORCH=OFF -DKESSLER_BUILD_TESTS=OFF -DKESSLER_BUILD_BENCH=OFF \
    -DKESSLER_BUILD_PYTHON=OFF >/dev/null
fi
cmake --build build-fuzz -j "${KESSLER_JOBS:-2}" --target fuzz_tle fuzz_config fuzz_policy
mkdir -p build-fuzz/findings
status=0
for t in tle config policy; do
  work="build-fuzz/corpus-$t"
  rm -rf "$work" && mkdir -p "$work" && cp fuzz/corpus/$t/* "$work/"
  log="build-fuzz/fuzz_$t.log"
  if ASAN_OPTIONS=detect_leaks=0 "build-fuzz/fuzz_$t" -max_total_time="$SECONDS_PER_TARGET" -rss_limit_mb=4096 \
      -timeout=10 -artifact_prefix=build-fuzz/findings/ "$work" >"$log" 2>&1; then
    runs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | grep -o '[0-9]*$' || true)
    [ -z "$runs" ] && runs=$(grep -oE '^#[0-9]+' "$log" | tail -1 | tr -d '#')
    echo "fuzz_$t: no finding in ${SECONDS_PER_TARGET} s, ${runs} inputs"
  else
    echo "fuzz_$t: FINDING (see $log and build-fuzz/findings/)" >&2
    tail -30 "$log" >&2
    status=1
  fi
done
exit $status
