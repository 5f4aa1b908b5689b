// Experiment (docs/results/hazard-labels/README.md): how much of the one-step improvement on hazard values
// (qh.cpp's planner) does an imitation that matches it in only part of the states keep? At every decision
// without a pending detour, with probability P (a hash of case and step) the planner plays the best of the
// top 8 by 4 completions with hazards; otherwise the policy's own choice ("keep") or the second best of
// those values ("miss": an imitation that errs where it does not match). Test cases, trial 0.
// With margins after FIRST: instead, at every such decision the best of those values is played only where
// it beats the value of the policy's own choice by at least the margin (and that choice is among the 8),
// as the [ppo] bc_margin targets teach.
//
// smoke: models/tanker-attn.kpol 1 1 0
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numeric>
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
  auto [cfg, cat, pol] =
      records::tanker_setup(argc, argv, 3, "partial POLICY CASES THREADS [FIRST [MARGIN...]]");
  const int C = std::atoi(argv[2]), threads = std::atoi(argv[3]);
  const int first = argc > 4 ? std::atoi(argv[4]) : 0;
  struct Variant {
    double p;
    bool miss;
    double margin = -1.0;  // >= 0: the margin rule
  };
  std::vector<Variant> variants = {{0.0, false}, {0.33, false}, {0.67, false},
                                   {1.0, false}, {0.67, true},  {0.85, true}};
  if (argc > 5) {
    variants = {{0.0, false}};
    for (int i = 5; i < argc; ++i) variants.push_back({1.0, false, std::atof(argv[i])});
  }
  const int V = static_cast<int>(variants.size());
  std::vector<double> res(static_cast<std::size_t>(V * C));
  ThreadPool pool(threads);
  pool.parallel_for(C, [&](int b, int e) {
    Env env(cfg, cat);
    env.set_recording(false);
    RlPlanner pl(pol, RlRole::all), fl(pol, RlRole::all);
    std::vector<double> q;
    for (int c = b; c < e; ++c) {
      const std::uint64_t ss = 1000000 + first + c, hs = derive_seed(ss, Stream::test_hazard, 0);
      for (int v = 0; v < V; ++v) {
        env.reset(ss, hs);
        for (int step = 0; !env.done(); ++step) {
          int a = pl.choose(env);
          if (variants[v].p > 0.0 && !ca_decision_pending(env)) {
            const bool improve =
                Rng(derive_seed(ss * 7919 + 3, static_cast<std::uint64_t>(step))).uniform() < variants[v].p;
            if (improve || variants[v].miss) {
              hazard_completion_values(
                  env, pol.get(), fl, 4, 8,
                  derive_seed(hs ^ 0x9e3779b97f4a7c15ULL, static_cast<std::uint64_t>(step)), q);
              std::vector<int> acts;
              for (int x = 0; x < static_cast<int>(q.size()); ++x)
                if (std::isfinite(q[x])) acts.push_back(x);
              std::stable_sort(acts.begin(), acts.end(), [&](int x, int y) { return q[x] > q[y]; });
              if (acts.empty()) {
              } else if (variants[v].margin >= 0.0) {
                if (std::isfinite(q[a]) && q[acts[0]] - q[a] >= variants[v].margin) a = acts[0];
              } else {
                a = improve || acts.size() < 2 ? acts[0] : acts[1];
              }
            }
          }
          (void)env.step(a);
        }
        res[static_cast<std::size_t>(V * c + v)] = env.visited_count();
      }
    }
  });
  for (int v = 0; v < V; ++v) {
    const records::Paired p = records::paired_with_first(res, V, C, v);
    if (variants[v].margin >= 0.0)
      std::printf("cases %d-%d, margin %.2f: %.2f (paired with the policy %+.2f, t = %.1f)\n", first,
                  first + C - 1, variants[v].margin, p.mean, p.diff, p.t);
    else
      std::printf("cases %d-%d, P = %.2f, %s: %.2f (paired with the policy %+.2f, t = %.1f)\n", first,
                  first + C - 1, variants[v].p, variants[v].miss ? "miss" : "keep", p.mean, p.diff, p.t);
  }
}
