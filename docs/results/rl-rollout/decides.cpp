// Experiment (docs/results/rl-rollout/README.md): where does rl-rollout at its defaults move off the
// policy? Flies `kessler eval`'s episodes of rl-rollout (the same scenario, hazard and planner
// seeds, so the visits are eval's) and, before every step, compares the action played with the
// policy's own choice (rl-rl's argmax at that state). Counts the decisions with and without a
// pending detour, the moves by kind (the policy's Visit, Refuel or detour against the planner's),
// the moves at which the policy's choice would end the mission at once (the fallback's share: it
// does not fit the fuel or the time left, or its flight meets a pending zone), and the moves by
// mission phase (fifths of T_max).
//
// smoke: models/tanker-attn.kpol 1 1 1 0
#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/eval/evaluate.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/episode.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/plan/policy_search.hpp"
#include "kessler/util/rng.hpp"
#include "kessler/util/thread_pool.hpp"
#include "../hazard-labels/setup.hpp"
using namespace kessler;

namespace {
constexpr int KINDS = 3;  // 0 Visit, 1 Refuel, 2 detour (CA_Above or CA_Below)
const char* const KIND[KINDS] = {"Visit", "Refuel", "detour"};

struct Tally {
  std::array<long, 2> decisions{}, moves{}, fallback{};      // [pending]
  std::array<std::array<long, KINDS * KINDS>, 2> by_kind{};  // [pending][own * KINDS + played]
  std::array<std::array<long, KINDS>, 2> own_kind{};         // [pending][own]
  std::array<long, 5> phase_decisions{}, phase_moves{};
  double visited = 0.0;
  long episodes = 0;
  void add(const Tally& o) {
    for (int p = 0; p < 2; ++p) {
      decisions[p] += o.decisions[p], moves[p] += o.moves[p], fallback[p] += o.fallback[p];
      for (int k = 0; k < KINDS * KINDS; ++k) by_kind[p][k] += o.by_kind[p][k];
      for (int k = 0; k < KINDS; ++k) own_kind[p][k] += o.own_kind[p][k];
    }
    for (int k = 0; k < 5; ++k)
      phase_decisions[k] += o.phase_decisions[k], phase_moves[k] += o.phase_moves[k];
    visited += o.visited;
    episodes += o.episodes;
  }
};

int kind(const Env& env, int a) { return env.actions().is_visit(a) ? 0 : env.actions().is_refuel(a) ? 1 : 2; }

double pct(long a, long b) { return b ? 100.0 * static_cast<double>(a) / static_cast<double>(b) : 0.0; }
}  // namespace

int main(int argc, char** argv) {
  auto [cfg, cat, pol] = records::tanker_setup(argc, argv, 4, "decides POLICY CASES TRIALS THREADS [FIRST]");
  const int C = std::atoi(argv[2]), T = std::atoi(argv[3]), threads = std::atoi(argv[4]);
  const int first = argc > 5 ? std::atoi(argv[5]) : 0;
  const RolloutConfig rc = cfg.rollout;
  std::vector<Tally> tallies(static_cast<std::size_t>(C * T));
  ThreadPool pool(threads);
  pool.parallel_for(C * T, [&](int b, int e) {
    Env env(cfg, cat);
    PolicyRollout ro(pol, rc);
    RlPlanner own(pol, RlRole::all);
    for (int i = b; i < e; ++i) {
      const int c = first + i / T, trial = i % T;
      Tally& t = tallies[static_cast<std::size_t>(i)];
      env.reset(test_scenario_seed(c), test_hazard_seed(c, trial));
      EpisodeHooks hooks;
      hooks.before_step = [&](const Env& s, int a) {
        const int o = own.choose(s);
        const int p = ca_decision_pending(s) ? 1 : 0;
        const int phase = std::clamp(static_cast<int>(5.0 * s.time() / cfg.t_max()), 0, 4);
        ++t.decisions[p];
        ++t.own_kind[p][kind(s, o)];
        ++t.phase_decisions[phase];
        if (a == o) return;
        ++t.moves[p];
        ++t.phase_moves[phase];
        ++t.by_kind[p][kind(s, o) * KINDS + kind(s, a)];
        if (ends_mission_at_once(s, o)) ++t.fallback[p];
      };
      (void)play_episode(env, ro, derive_seed(test_hazard_seed(c, trial), Stream::planner), hooks);
      t.visited = env.visited_count();
      t.episodes = 1;
    }
  });
  Tally all;
  for (const Tally& t : tallies) all.add(t);
  std::printf("cases %d-%d x %d trials: rl-rollout visits %.2f\n", first, first + C - 1, T,
              all.visited / static_cast<double>(all.episodes));
  for (int p = 0; p < 2; ++p) {
    std::printf(
        "%s: %ld decisions (%.1f per episode), %ld moves (%.1f%%), %ld of them where the policy's "
        "choice ends the mission at once\n",
        p ? "a detour pending" : "no detour pending", all.decisions[p],
        static_cast<double>(all.decisions[p]) / static_cast<double>(all.episodes), all.moves[p],
        pct(all.moves[p], all.decisions[p]), all.fallback[p]);
    for (int o = 0; o < KINDS; ++o)
      for (int a = 0; a < KINDS; ++a) {
        const long n = all.by_kind[p][o * KINDS + a];
        if (n == 0) continue;
        std::printf("  policy's %-6s -> %-6s %6ld moves (%.1f%% of the policy's %s choices there)\n", KIND[o],
                    KIND[a], n, pct(n, all.own_kind[p][o]), KIND[o]);
      }
  }
  std::printf("moves per episode: %.2f without a pending detour, %.2f with one\n",
              static_cast<double>(all.moves[0]) / static_cast<double>(all.episodes),
              static_cast<double>(all.moves[1]) / static_cast<double>(all.episodes));
  for (int ph = 0; ph < 5; ++ph)
    std::printf("  phase %d/5 of T_max: %6ld decisions, %.1f%% moved\n", ph + 1, all.phase_decisions[ph],
                pct(all.phase_moves[ph], all.phase_decisions[ph]));
}
