// Experiment (docs/results/hazard-labels/README.md): is the hazard-free completion gap between the best-valued action and the policy's
// choice still there when the completions fly with hazards (the evaluation's conditions)?
// smoke: models/tanker-attn.kpol 1 1
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/episode.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/util/rng.hpp"
#include "setup.hpp"
using namespace kessler;
int main(int argc, char** argv) {
  auto [cfg, cat, pol] = records::tanker_setup(argc, argv, 2, "gap POLICY EPISODES K");
  const int N = std::atoi(argv[2]), K = std::atoi(argv[3]);
  Env env(cfg, cat); env.set_recording(false);
  RlPlanner pl(pol, RlRole::all), fl(pol, RlRole::all);
  const int refuel = env.actions().refuel();
  std::vector<double> q;
  double n = 0, free_gap = 0, haz_gap = 0, sq = 0; int states = 0;
  auto fly = [&](const Env& s, int a, std::uint64_t h) {
    Env x = s; x.reseed_hazards(h); (void)x.step(a);
    while (!x.done()) (void)x.step(fl.choose(x));
    return double(x.visited_count());
  };
  for (int k = 0; k < N; ++k) {
    std::uint64_t s = 3000000 + k; env.reset(s, Env::default_hazard_seed(s));
    int step = 0;
    while (!env.done()) {
      int a = pl.choose(env);
      if (!ca_decision_pending(env)) {
        ++states;
        completion_values(env, pol.get(), q);
        int ba = -1;
        for (int b = 0; b <= refuel; ++b) if (std::isfinite(q[b]) && (ba < 0 || q[b] > q[ba])) ba = b;
        if (ba >= 0 && std::isfinite(q[a]) && q[ba] > q[a]) {
          double g = 0;
          for (int r = 0; r < K; ++r) {
            std::uint64_t h = derive_seed(s * 1000 + step, r);
            g += fly(env, ba, h) - fly(env, a, h);
          }
          g /= K;
          n++; free_gap += q[ba] - q[a]; haz_gap += g; sq += g * g;
        }
      }
      (void)env.step(a); ++step;
    }
  }
  double mg = haz_gap / n, sd = std::sqrt(sq / n - mg * mg);
  std::printf("%d episodes, %d states, %g where the best-valued action beats the policy's choice\n", N, states, n);
  std::printf("hazard-free gap %.3f; with hazards (%d seeds, policy completions with detours) %.3f (sd %.3f, se %.3f)\n", free_gap / n, K, mg, sd, sd / std::sqrt(n));
}
