// Experiment (docs/results/hazard-labels/README.md): how often the bc_prior target (T = 0.1, 0.02) over the
// hazard values keeps the initial policy's choice where another action has the larger hazard value.
// smoke: models/tanker-attn.kpol 1
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/util/rng.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"
#include "setup.hpp"
using namespace kessler;
int main(int argc, char** argv) {
  auto [cfg, cat, pol] = records::tanker_setup(argc, argv, 2, "prior POLICY EPISODES");
  const int N = std::atoi(argv[2]);
  Env env(cfg, cat); env.set_recording(false);
  RlPlanner pl(pol, RlRole::all), fl(pol, RlRole::all);
  std::vector<double> q; std::vector<float> t(env.n_actions()), obs(pol->info().obs_size), lg(pol->info().n_actions);
  for (double T : {0.1, 0.02}) {
    int states = 0, differ = 0, policy_best = 0, target_policy = 0;
    for (int k = 0; k < N; ++k) {
      std::uint64_t s = 3000000 + k; env.reset(s, Env::default_hazard_seed(s));
      while (!env.done()) {
        int a = pl.choose(env);
        if (!ca_decision_pending(env)) {
          hazard_completion_values(env, pol.get(), fl, 4, 8, derive_seed(env.hazard_seed(), Stream::label_hazard, static_cast<std::uint64_t>(env.steps())), q);
          env.observe(obs.data(), pol->observation()); pol->logits(obs.data(), lg.data());
          for (int b = 0; b < (int)t.size(); ++b) t[b] = std::isfinite(q[b]) ? float(lg[b] + q[b] / T) : -1e30f;
          int qa = -1, ta = 0;
          for (int b = 0; b < (int)q.size(); ++b) if (std::isfinite(q[b]) && (qa < 0 || q[b] > q[qa])) qa = b;
          for (int b = 0; b < (int)t.size(); ++b) if (t[b] > t[ta]) ta = b;
          if (qa >= 0) { ++states; differ += q[ta] < q[qa]; policy_best += q[a] >= q[qa]; target_policy += ta == a; }
        }
        (void)env.step(a);
      }
    }
    std::printf("T %.2f: %d states; target argmax below the best hazard value in %.1f%%; policy's choice best-valued in %.1f%%; target argmax = policy's choice in %.1f%%\n", T, states, 100.0 * differ / states, 100.0 * policy_best / states, 100.0 * target_policy / states);
  }
}
