// Experiment (docs/results/hazard-labels/README.md): a fitted policy that deviates from its initial policy
// only where it is sure. At every decision the fitted network's choice is played when its masked
// probability is at least TAU, else the initial policy's choice. The test protocol's cases and 10 trials
// (kessler eval's hazard seeds), paired with the initial policy.
//
// smoke: models/tanker-attn.kpol models/tanker.kpol 1 0 0.5
#include <algorithm>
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
int main(int argc, char** argv) {
  auto [cfg, cat, base] = records::tanker_setup(argc, argv, 5, "gate INITIAL FITTED CASES FIRST TAU...");
  auto fitted = std::make_shared<const MlpPolicy>(MlpPolicy::load(argv[2]));
  const int C = std::atoi(argv[3]), first = std::atoi(argv[4]), trials = 10;
  std::vector<double> taus;
  for (int i = 5; i < argc; ++i) taus.push_back(std::atof(argv[i]));
  taus.insert(taus.begin(), 2.0);  // 2: never the fitted network (the initial policy alone)
  const int V = static_cast<int>(taus.size());
  // per case and variant: mean visits, decisions, and decisions where the played action is not the initial
  // policy's
  std::vector<double> visits(static_cast<std::size_t>(V * C), 0.0), switched(visits), decisions(visits);
  ThreadPool pool(2);
  pool.parallel_for(C, [&](int b, int e) {
    Env env(cfg, cat);
    env.set_recording(false);
    std::vector<float> obs_b(base->info().obs_size), obs_f(fitted->info().obs_size),
        lb(base->info().n_actions), lf(fitted->info().n_actions);
    for (int c = b; c < e; ++c) {
      const std::uint64_t ss = 1000000 + first + c;
      for (int v = 0; v < V; ++v)
        for (int t = 0; t < trials; ++t) {
          env.reset(ss, derive_seed(ss, Stream::test_hazard, static_cast<std::uint64_t>(t)));
          while (!env.done()) {
            const auto& mask = env.action_mask();
            env.observe(obs_b.data(), base->observation());
            base->logits(obs_b.data(), lb.data());
            env.observe(obs_f.data(), fitted->observation());
            fitted->logits(obs_f.data(), lf.data());
            int ab = -1, af = -1;
            for (int a = 0; a < static_cast<int>(mask.size()); ++a) {
              if (!mask[a]) continue;
              if (ab < 0 || lb[a] > lb[ab]) ab = a;
              if (af < 0 || lf[a] > lf[af]) af = a;
            }
            double z = 0.0;
            for (int a = 0; a < static_cast<int>(mask.size()); ++a)
              if (mask[a]) z += std::exp(static_cast<double>(lf[a] - lf[af]));
            const bool sure = 1.0 / z >= taus[v];
            const int a = sure ? af : ab;
            decisions[static_cast<std::size_t>(V * c + v)] += 1;
            switched[static_cast<std::size_t>(V * c + v)] += a != ab;
            (void)env.step(a);
          }
          visits[static_cast<std::size_t>(V * c + v)] += env.visited_count() / static_cast<double>(trials);
        }
    }
  });
  for (int v = 0; v < V; ++v) {
    double n_sw = 0, n_dec = 0;
    for (int c = 0; c < C; ++c) {
      n_sw += switched[V * c + v];
      n_dec += decisions[V * c + v];
    }
    const records::Paired p = records::paired_with_first(visits, V, C, v);
    std::printf(
        "cases %d-%d, tau %.2f: %.2f (paired with the initial policy %+.2f, t = %.1f); fitted choice differs "
        "in %.1f%% of decisions\n",
        first, first + C - 1, taus[v], p.mean, p.diff, p.t, 100.0 * n_sw / std::max(1.0, n_dec));
  }
}
