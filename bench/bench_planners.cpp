// Decision time of the learned planners at the reactive budget on `tanker` (the 1 ms a
// decision): rl-rl (the policy alone) and rl-lookahead at depths 5 (its default), 10 and 12, with and
// without the reuse of the played action's completion, over the decision states of the planner's
// own episodes on test cases 0-2 with the bundled models/tanker-gamma1.kpol, taken in order (so the
// reuse is taken where it is in an evaluation). Run them in one invocation to compare them on the
// same machine state:
//   ./build/kessler_bench --benchmark_filter=ReactiveDecision
#include <benchmark/benchmark.h>
#include <fmt/core.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "kessler/env/env.hpp"
#include "kessler/eval/evaluate.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/policy.hpp"

using namespace kessler;

namespace {
// The preset's planner settings with the bundled policy, loaded once for every benchmark.
const StrategyParams& tanker_params() {
  static const StrategyParams p = [] {
    const Config config = preset("tanker");
    StrategyParams q = search_params(config);
    q.policy = std::make_shared<const MlpPolicy>(MlpPolicy::load(data_path("../models/tanker-gamma1.kpol")));
    q.policy->check_compatible(config, "models/tanker-gamma1.kpol");
    return q;
  }();
  return p;
}

// The decision states of `name`'s own episodes at rl-lookahead depth `depth` on test cases 0-2.
const std::vector<Env>& own_states(const std::string& name, int depth) {
  static std::map<std::pair<std::string, int>, std::vector<Env>> cache;
  auto [it, fresh] = cache.try_emplace({name, depth});
  if (!fresh) return it->second;
  const Config config = preset("tanker");
  StrategyParams p = tanker_params();
  p.lookahead.depth = depth;
  auto planner = make_planner(name, p);
  Env env(config, load_catalogue(config));
  env.set_recording(false);
  for (int c = 0; c < 3; ++c) {
    env.reset(test_scenario_seed(c), test_hazard_seed(c, 0));
    planner->begin_episode(test_hazard_seed(c, 0));
    while (!env.done()) {
      it->second.push_back(env);
      (void)env.step(planner->choose(env));
    }
  }
  return it->second;
}
}  // namespace

// Args (planner, depth): planner 0 rl-rl, 1 rl-lookahead, 2 rl-lookahead flying every completion
// afresh ([lookahead] reuse off: the same choices, the baseline of the reuse); depth its
// [lookahead] depth (5 the default). One iteration is one decision; the states of the planner's own
// episodes are taken in turn.
static void BM_ReactiveDecision(benchmark::State& st) {
  const int kind = static_cast<int>(st.range(0));
  StrategyParams p = tanker_params();
  p.lookahead.depth = static_cast<int>(st.range(1));
  p.lookahead.reuse = kind != 2;
  const std::string name = kind == 0 ? "rl-rl" : "rl-lookahead";
  const std::vector<Env>& states = own_states(name, p.lookahead.depth);
  auto planner = make_planner(name, p);
  planner->begin_episode(1);
  std::size_t k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(planner->choose(states[k]));
    k = (k + 1) % states.size();
  }
  st.SetLabel(kind == 0   ? name
              : kind == 1 ? fmt::format("{} depth {}", name, p.lookahead.depth)
                          : fmt::format("{} depth {}, reuse off", name, p.lookahead.depth));
}
BENCHMARK(BM_ReactiveDecision)
    ->Args({0, 5})
    ->Args({1, 5})
    ->Args({2, 5})
    ->Args({1, 10})
    ->Args({2, 10})
    ->Args({1, 12})
    ->Args({2, 12})
    ->Unit(benchmark::kMicrosecond);
