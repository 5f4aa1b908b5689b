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

// Transfers between the debris pairs (k, k + 7) of one scenario at shifting times.
template <class Body>
void over_pairs(benchmark::State& st, Body body) {
  const Config c;
  const Scenario s = make_scenario(c, *cat(), 1);
  int k = 0;
  for (auto _ : st) {
    body(c, s.debris[k % 50], s.debris[(k + 7) % 50], 1000.0 + k);
    ++k;
  }
}

static void BM_Transfer(benchmark::State& st) {
  over_pairs(st, [](const Config& c, const Debris& a, const Debris& b, double t) {
    benchmark::DoNotOptimize(plan_transfer(a.orbit, b.orbit, t, c));
  });
}
BENCHMARK(BM_Transfer);

static void BM_TransferCost(benchmark::State& st) {
  over_pairs(st, [](const Config& c, const Debris& a, const Debris& b, double t) {
    const TransferCost x = transfer_cost(a.orbit, b.orbit, t, c);
    benchmark::DoNotOptimize(x.dv + x.duration);
  });
}
BENCHMARK(BM_TransferCost);

// The same with the catalogue's cached Hohmann leg, as the environment's cost table evaluates it.
static void BM_TransferCostCached(benchmark::State& st) {
  over_pairs(st, [](const Config& c, const Debris& a, const Debris& b, double t) {
    const TransferCost x =
        transfer_cost(a.orbit, b.orbit, t, c, *cat()->leg(a.catalogue_index, b.catalogue_index));
    benchmark::DoNotOptimize(x.dv + x.duration);
  });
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
    if (e.done() || e.n_valid() == 0) {
      ++seed;
      e.reset(seed, seed);
    }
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
