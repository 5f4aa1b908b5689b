#include <benchmark/benchmark.h>

#include "kessler/astro/lambert.hpp"
#include "kessler/astro/maneuvers.hpp"
#include "kessler/astro/propagate.hpp"

using namespace kessler::astro;

static void BM_Propagate(benchmark::State& st) {
  const Vec3 r0(1131.340, -2282.343, 6672.423), v0(-5.64305, 4.30333, 2.42879);
  double dt = 2400.0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(propagate(r0, v0, dt));
    dt += 1e-3;
  }
}
BENCHMARK(BM_Propagate);

static void BM_LambertSingleRev(benchmark::State& st) {
  const Vec3 r1(15945.34, 0, 0), r2(12214.83399, 10249.46731, 0);
  for (auto _ : st) benchmark::DoNotOptimize(lambert(r1, r2, 4560.0));
}
BENCHMARK(BM_LambertSingleRev);

static void BM_LambertMultiRev(benchmark::State& st) {
  const Vec3 r1(7000, 0, 0), r2(0, 7200, 300);
  for (auto _ : st) benchmark::DoNotOptimize(lambert(r1, r2, 30000.0, MU_EARTH, true, 5));
}
BENCHMARK(BM_LambertMultiRev);

static void BM_HohmannPlaneChange(benchmark::State& st) {
  double th = 0.4974;
  for (auto _ : st) {
    benchmark::DoNotOptimize(hohmann_plane_change(6569.137, 42158.137, th));
    th += 1e-9;
  }
}
BENCHMARK(BM_HohmannPlaneChange);
