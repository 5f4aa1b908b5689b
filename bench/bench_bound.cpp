#include <benchmark/benchmark.h>

#include "kessler/eval/evaluate.hpp"
#include "kessler/plan/bound.hpp"
#include "kessler/plan/departures.hpp"

using namespace kessler;

namespace {
// The start of paper test case 0 and its leg bounds with detours (built once).
struct Start {
  Config c = preset("paper");
  Env env{c, load_catalogue(c)};
  std::unique_ptr<LegBounds> lb;
  RelaxedState s;
  Start() {
    env.reset(test_scenario_seed(0), 1);
    lb = std::make_unique<LegBounds>(env.scenario(), c, true);
    s.node = lb->depot_node(0);
    s.fuel = c.dv_max();
    for (int j = 0; j < env.n_debris(); ++j) s.unvisited.push_back(j);
  }
};
const Start& start() {
  static const Start st;
  return st;
}
}  // namespace

// One node of the bound searches: its forests, then the relaxation's bound of each child that
// visits one debris (an hour later, a tenth of the tank spent). Arg 0: every child's in-leg minima
// from scratch (O(n^2) each, the baseline); 1: kept once per node (InLegs).
static void BM_NodeChildBounds(benchmark::State& st) {
  const Start& x = start();
  const bool cached = st.range(0) != 0;
  for (auto _ : st) {
    const Forests fo = forests(*x.lb, x.s.unvisited, x.s.time);
    const InLegs in = cached ? in_legs(*x.lb, x.s.unvisited, x.lb->bucket(3600.0)) : InLegs{};
    int sum = 0;
    for (int j : x.s.unvisited) {
      RelaxedState k{j, 3600.0, 0.9 * x.s.fuel, true, {}};
      for (int y : x.s.unvisited)
        if (y != j) k.unvisited.push_back(y);
      sum += cached ? remaining_visits_bound(*x.lb, k, x.c, fo, &in, j)
                    : remaining_visits_bound(*x.lb, k, x.c, fo);
    }
    benchmark::DoNotOptimize(sum);
  }
}
BENCHMARK(BM_NodeChildBounds)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

static void BM_Forests(benchmark::State& st) {
  const Start& x = start();
  for (auto _ : st) benchmark::DoNotOptimize(forests(*x.lb, x.s.unvisited, x.s.time));
}
BENCHMARK(BM_Forests)->Unit(benchmark::kMicrosecond);

// The tables a case's bounds start from (paper case 0, one core): the departure table (every
// pair's crossings, detour leads and phasing cells), then the leg tables built from it, against
// the same tables built pair by pair (the departures enumerated again). Arg: 0 direct, 1 detours.
static void BM_DepartureTable(benchmark::State& st) {
  const Start& x = start();
  for (auto _ : st) benchmark::DoNotOptimize(DepartureTable(x.env.scenario(), x.c).memory_bytes());
}
BENCHMARK(BM_DepartureTable)->Unit(benchmark::kMillisecond)->Iterations(2);

static void BM_LegBoundsFromTable(benchmark::State& st) {
  const Start& x = start();
  static const DepartureTable table(x.env.scenario(), x.c);
  for (auto _ : st)
    benchmark::DoNotOptimize(LegBounds(x.env.scenario(), table, x.c, st.range(0) != 0).memory_bytes());
}
BENCHMARK(BM_LegBoundsFromTable)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(3);

static void BM_LegBoundsPairByPair(benchmark::State& st) {
  const Start& x = start();
  for (auto _ : st)
    benchmark::DoNotOptimize(LegBounds(x.env.scenario(), x.c, st.range(0) != 0).memory_bytes());
}
BENCHMARK(BM_LegBoundsPairByPair)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(2);
