#!/usr/bin/env bash
# The C++ test suite under sanitizers: AddressSanitizer + UndefinedBehaviorSanitizer over every
# GoogleTest test (core and learning) in build-asan/, and ThreadSanitizer over the threaded code
# (thread pool, parallel items, vector environment, parallel evaluation and bounds, rl-mcts) in
# build-tsan/. Only the test targets are built, without LTO and without MPI (its paths are tested
# under mpirun by tests/python/test_mpi.py); any report fails the script.
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS="${KESSLER_JOBS:-2}"
GEN=()
command -v ninja >/dev/null && GEN=(-G Ninja)
common=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_INTERPROCEDURAL_OPTIMIZATION=OFF -DKESSLER_BUILD_BENCH=OFF
        -DKESSLER_BUILD_PYTHON=OFF -DKESSLER_BUILD_TESTS=ON -DKESSLER_WITH_MPI=OFF)
if [ ! -f build-asan/CMakeCache.txt ]; then
  cmake -S . -B build-asan "${GEN[@]}" "${common[@]}" \
    -DCMAKE_CXX_FLAGS="-O1 -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
fi
if [ ! -f build-tsan/CMakeCache.txt ]; then
  cmake -S . -B build-tsan "${GEN[@]}" "${common[@]}" -DKESSLER_WITH_TORCH=OFF \
    -DCMAKE_CXX_FLAGS="-O1 -fsanitize=thread -fno-omit-frame-pointer" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" >/dev/null
fi
targets=(kessler_tests)
grep -q "^KESSLER_WITH_TORCH:BOOL=ON" build-asan/CMakeCache.txt && [ -n "$(ls tests/learn/*.cpp 2>/dev/null)" ] &&
  targets+=(kessler_learn_tests)
cmake --build build-asan -j "$JOBS" --target "${targets[@]}"
cmake --build build-tsan -j "$JOBS" --target kessler_tests
# halt on the first report; LibTorch's own allocations at exit are not the project's leaks
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_leaks=1:strict_string_checks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
echo "== ASan + UBSan: kessler_tests"
build-asan/kessler_tests --gtest_brief=1
if [ -x build-asan/kessler_learn_tests ]; then
  echo "== ASan + UBSan: kessler_learn_tests"
  ASAN_OPTIONS="${ASAN_OPTIONS/detect_leaks=1/detect_leaks=0}" build-asan/kessler_learn_tests --gtest_brief=1
fi
echo "== TSan: threaded tests"
TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1" build-tsan/kessler_tests --gtest_brief=1 \
  --gtest_filter='ThreadPool.*:ParallelItems.*:VectorEnv.*:VectorEnvThreads.*:Eval.*:Bounds.*:RlMcts.*:DistSingleProcess.*'
echo "sanitize.sh: no report"
