// Experiment (docs/results/hazard-labels/README.md): where does the margin rule (partial.cpp with a
// margin: play the best of the top 8 by 4 hazard completions only where it beats the policy's own
// choice by at least MARGIN visits) move off the policy? Flies the rule on test cases (trial 0) and
// counts its moves by kind (the policy's Visit or Refuel against the rule's) and by mission phase
// (fifths of T_max), with the mean gain the 4 completions credit each. Then, as a reactive check of
// the one systematic pattern it could reveal, rl-rl with a constant added to the Refuel logit.
//
// smoke: models/tanker-attn.kpol 1 1 0 1.0 0.5
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/util/rng.hpp"
#include "kessler/util/thread_pool.hpp"
#include "paired.hpp"
#include "setup.hpp"
using namespace kessler;

namespace {
struct Tally {
  // kinds: 0 Visit -> other Visit, 1 Visit -> Refuel, 2 Refuel -> Visit
  std::array<long, 3> moves{}, kind_states{};
  std::array<double, 3> gain{};
  std::array<long, 5> phase_states{}, phase_moves{};
  long states = 0;
  double visited = 0.0;
  void add(const Tally& o) {
    for (int k = 0; k < 3; ++k) moves[k] += o.moves[k], kind_states[k] += o.kind_states[k], gain[k] += o.gain[k];
    for (int k = 0; k < 5; ++k) phase_states[k] += o.phase_states[k], phase_moves[k] += o.phase_moves[k];
    states += o.states;
    visited += o.visited;
  }
};

// rl-rl's argmax with `bias` added to the Refuel logit.
int biased_choice(const Env& env, const MlpPolicy& pol, double bias, std::vector<float>& obs,
                  std::vector<float>& lg) {
  env.observe(obs.data(), pol.observation());
  pol.logits(obs.data(), lg.data());
  lg[env.actions().refuel()] += static_cast<float>(bias);
  return records::masked_argmax(env, lg);
}
}  // namespace

int main(int argc, char** argv) {
  auto [cfg, cat, pol] =
      records::tanker_setup(argc, argv, 5, "moves POLICY CASES THREADS FIRST MARGIN [BIAS...]");
  const int C = std::atoi(argv[2]), threads = std::atoi(argv[3]), first = std::atoi(argv[4]);
  const double margin = std::atof(argv[5]);
  std::vector<double> biases = {0.0};
  for (int i = 6; i < argc; ++i) biases.push_back(std::atof(argv[i]));
  const int B = static_cast<int>(biases.size());
  std::vector<Tally> tallies(static_cast<std::size_t>(C));
  std::vector<double> reactive(static_cast<std::size_t>(C * B));
  ThreadPool pool(threads);
  pool.parallel_for(C, [&](int b, int e) {
    Env env(cfg, cat);
    env.set_recording(false);
    RlPlanner pl(pol, RlRole::all), fl(pol, RlRole::all);
    std::vector<double> q;
    std::vector<float> obs(static_cast<std::size_t>(env.obs_size())), lg(static_cast<std::size_t>(env.n_actions()));
    for (int c = b; c < e; ++c) {
      const std::uint64_t ss = 1000000 + first + c, hs = derive_seed(ss, Stream::test_hazard, 0);
      Tally& t = tallies[static_cast<std::size_t>(c)];
      env.reset(ss, hs);
      for (int step = 0; !env.done(); ++step) {
        int a = pl.choose(env);
        if (!ca_decision_pending(env)) {
          hazard_completion_values(env, pol.get(), fl, 4, 8,
                                   derive_seed(hs ^ 0x9e3779b97f4a7c15ULL, static_cast<std::uint64_t>(step)), q);
          int best = -1;
          for (int x = 0; x < static_cast<int>(q.size()); ++x)
            if (std::isfinite(q[x]) && (best < 0 || q[x] > q[best])) best = x;
          const int phase = std::clamp(static_cast<int>(5.0 * env.time() / cfg.t_max()), 0, 4);
          const bool own_refuel = env.actions().is_refuel(a);
          ++t.states;
          ++t.phase_states[phase];
          if (best >= 0 && std::isfinite(q[a])) {
            const int kind = own_refuel ? 2 : 0;
            ++t.kind_states[kind];
            if (q[best] - q[a] >= margin && best != a) {
              const int k = own_refuel ? 2 : (env.actions().is_refuel(best) ? 1 : 0);
              ++t.moves[k];
              t.gain[k] += q[best] - q[a];
              ++t.phase_moves[phase];
              a = best;
            }
          }
        }
        (void)env.step(a);
      }
      t.visited = env.visited_count();
      for (int v = 0; v < B; ++v) {
        env.reset(ss, hs);
        while (!env.done()) (void)env.step(biased_choice(env, *pol, biases[v], obs, lg));
        reactive[static_cast<std::size_t>(B * c + v)] = env.visited_count();
      }
    }
  });
  Tally all;
  for (const Tally& t : tallies) all.add(t);
  std::printf("cases %d-%d, margin %.2f: the rule visits %.2f; %ld decisions without a pending detour\n", first,
              first + C - 1, margin, all.visited / C, all.states);
  const char* names[3] = {"policy's Visit -> another Visit", "policy's Visit -> Refuel", "policy's Refuel -> a Visit"};
  const long own_visits = all.kind_states[0];
  for (int k = 0; k < 3; ++k) {
    const long base = k == 2 ? all.kind_states[2] : own_visits;
    std::printf("  %-32s %5ld moves (%.1f%% of such decisions), mean credited gain %.2f\n", names[k], all.moves[k],
                base ? 100.0 * all.moves[k] / base : 0.0, all.moves[k] ? all.gain[k] / all.moves[k] : 0.0);
  }
  for (int p = 0; p < 5; ++p)
    std::printf("  phase %d/5 of T_max: %5ld decisions, %.1f%% moved\n", p + 1, all.phase_states[p],
                all.phase_states[p] ? 100.0 * all.phase_moves[p] / all.phase_states[p] : 0.0);
  for (int v = 0; v < B; ++v) {
    const records::Paired p = records::paired_with_first(reactive, B, C, v);
    std::printf("rl-rl with Refuel logit %+.2f: %.2f (paired with no bias %+.2f, t = %.1f)\n", biases[v], p.mean, p.diff,
                p.t);
  }
}
