#include <benchmark/benchmark.h>

#include "kessler/env/env.hpp"
#include "kessler/plan/planner.hpp"

using namespace kessler;

namespace {
std::shared_ptr<const Catalogue> cat() {
  static auto c = load_catalogue(Config{});
  return c;
}
}  // namespace

static void BM_Transfer(benchmark::State& st) {
  Config c;
  const Scenario s = make_scenario(c, *cat(), 1);
  int k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(plan_transfer(s.debris[k % 50].orbit, s.debris[(k + 7) % 50].orbit, 1000.0 + k, c));
    ++k;
  }
}
BENCHMARK(BM_Transfer);

static void BM_TransferCost(benchmark::State& st) {
  Config c;
  const Scenario s = make_scenario(c, *cat(), 1);
  int k = 0;
  double dv, dur;
  for (auto _ : st) {
    transfer_cost(s.debris[k % 50].orbit, s.debris[(k + 7) % 50].orbit, 1000.0 + k, c, dv, dur);
    benchmark::DoNotOptimize(dv);
    benchmark::DoNotOptimize(dur);
    ++k;
  }
}
BENCHMARK(BM_TransferCost);

// The same with the catalogue's cached Hohmann leg, as the environment's cost table evaluates it.
static void BM_TransferCostCached(benchmark::State& st) {
  Config c;
  const Scenario s = make_scenario(c, *cat(), 1);
  int k = 0;
  double dv, dur;
  for (auto _ : st) {
    const auto& a = s.debris[k % 50];
    const auto& b = s.debris[(k + 7) % 50];
    transfer_cost(a.orbit, b.orbit, 1000.0 + k, c, *cat()->leg(a.catalogue_index, b.catalogue_index), dv, dur);
    benchmark::DoNotOptimize(dv);
    benchmark::DoNotOptimize(dur);
    ++k;
  }
}
BENCHMARK(BM_TransferCostCached);

static void BM_EnvStep(benchmark::State& st) {
  Config c;
  c.env.mask_infeasible = st.range(0) != 0;
  const bool observe = st.range(0) != 0;
  Env e(c, cat());
  e.set_recording(false);
  RandomPlanner p;
  std::vector<float> obs(e.obs_size());
  std::uint64_t seed = 0;
  e.reset(seed, seed);
  for (auto _ : st) {
    if (e.done() || e.n_valid() == 0) { ++seed; e.reset(seed, seed); }
    (void)e.step(p.choose(e));
    if (observe) e.observe(obs.data());
  }
}
BENCHMARK(BM_EnvStep)->Arg(0)->Arg(1);

static void BM_MctsDecision(benchmark::State& st) {
  Env e(Config{}, cat());
  e.reset(1, 1);
  Mcts m;
  for (auto _ : st) benchmark::DoNotOptimize(m.choose(e));
}
BENCHMARK(BM_MctsDecision)->Unit(benchmark::kMillisecond);
