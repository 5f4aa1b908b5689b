// Decision time of the learned planners at the reactive budget on `tanker` (the 1 ms a
// decision): rl-rl (the policy alone) and rl-lookahead at depths 5 (its default), 10 and 12, with and
// without the reuse of the own choice's completion, over the decision states of test case 0's rl-rl
// episode with the bundled models/tanker-gamma1.kpol. Run them in one invocation to compare them
// on the same machine state:
//   ./build/kessler_bench --benchmark_filter=ReactiveDecision
#include <benchmark/benchmark.h>
#include <fmt/core.h>

#include <memory>
#include <string>
#include <vector>

#include "kessler/env/env.hpp"
#include "kessler/eval/evaluate.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/policy.hpp"

using namespace kessler;

namespace {
struct TankerStates {
  Config config = preset("tanker");
  StrategyParams params = search_params(config);
  std::vector<Env> states;
};

const TankerStates& tanker_states() {
  static const TankerStates s = [] {
    TankerStates t;
    t.params.policy = std::make_shared<const MlpPolicy>(MlpPolicy::load(data_path("../models/tanker-gamma1.kpol")));
    t.params.policy->check_compatible(t.config, "models/tanker-gamma1.kpol");
    Env env(t.config, load_catalogue(t.config));
    env.set_recording(false);
    env.reset(test_scenario_seed(0), test_hazard_seed(0, 0));
    auto rl = make_planner("rl-rl", t.params);
    rl->begin_episode(1);
    while (!env.done()) {
      t.states.push_back(env);
      (void)env.step(rl->choose(env));
    }
    return t;
  }();
  return s;
}
}  // namespace

// Args (planner, depth): planner 0 rl-rl, 1 rl-lookahead, 2 rl-lookahead flying every completion
// afresh ([lookahead] reuse off: the same choices, the baseline of the reuse); depth its
// [lookahead] depth (5 the default). One iteration is one decision; the states are taken in turn.
static void BM_ReactiveDecision(benchmark::State& st) {
  const TankerStates& t = tanker_states();
  const int kind = static_cast<int>(st.range(0));
  StrategyParams p = t.params;
  p.lookahead.depth = static_cast<int>(st.range(1));
  p.lookahead.reuse = kind != 2;
  const std::string name = kind == 0 ? "rl-rl" : "rl-lookahead";
  auto planner = make_planner(name, p);
  planner->begin_episode(1);
  std::size_t k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(planner->choose(t.states[k]));
    k = (k + 1) % t.states.size();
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
