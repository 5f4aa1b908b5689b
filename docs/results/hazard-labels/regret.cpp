// Experiment (docs/results/hazard-labels/README.md): where the policy's choice and the best completion value disagree (tanker).
// smoke: models/tanker-attn.kpol 1
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/episode.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/plan/policy_search.hpp"
#include "setup.hpp"
using namespace kessler;
int main(int argc, char** argv) {
  auto [cfg, cat, pol] = records::tanker_setup(argc, argv, 2, "regret POLICY EPISODES");
  const int N = std::atoi(argv[2]);
  Env env(cfg, cat); env.set_recording(false);
  RlPlanner pl(pol, RlRole::all);
  const int refuel = env.actions().refuel();
  // type: 0 visit, 1 refuel
  double states = 0, miss = 0, regret = 0; std::map<std::pair<int,int>, std::pair<int,double>> by;
  std::vector<double> q; double debris = 0;
  std::vector<int> miss_by_fuel(5, 0), n_by_fuel(5, 0); std::vector<double> reg_by_time(5, 0); std::vector<int> n_by_time(5,0);
  for (int k = 0; k < N; ++k) {
    std::uint64_t s = 3000000 + k; env.reset(s, Env::default_hazard_seed(s));
    while (!env.done()) {
      int a = pl.choose(env);
      if (!ca_decision_pending(env)) {
        completion_values(env, pol.get(), q);
        double best = -1e9; int ba = -1;
        for (int b = 0; b <= refuel; ++b) if (q[b] > best) { best = q[b]; ba = b; }
        if (ba >= 0 && std::isfinite(q[a])) {
          states++;
          double r = best - q[a];
          int fb = std::min(4, int(env.fuel_fraction() * 5)); n_by_fuel[fb]++;
          int tb = std::min(4, int(env.time() / cfg.t_max() * 5)); n_by_time[tb]++; reg_by_time[tb] += r;
          if (r > 0) {
            miss++; regret += r; miss_by_fuel[fb]++;
            // best type: is some best-valued action a refuel? a visit?
            bool best_ref = q[refuel] == best; bool best_vis = false;
            for (int b = 0; b < refuel; ++b) if (q[b] == best) best_vis = true;
            int ct = a == refuel ? 1 : 0; int bt = best_vis ? (best_ref ? 2 : 0) : 1;
            auto& e = by[{ct, bt}]; e.first++; e.second += r;
          }
        }
      }
      (void)env.step(a);
    }
    debris += env.visited_count();
  }
  std::printf("episodes %d debris %.2f states/ep %.1f missed %.1f%% regret/ep %.2f\n", N, debris / N, states / N, 100 * miss / states, regret / N);
  const char* nm[] = {"visit", "refuel", "either"};
  for (auto& [k, v] : by) std::printf("chose %s, best %s: %.2f per ep, regret %.2f per ep (mean %.2f)\n", nm[k.first], nm[k.second], v.first / double(N), v.second / N, v.second / v.first);
  for (int i = 0; i < 5; ++i) std::printf("fuel %d/5: states %d missed %.1f%%\n", i, n_by_fuel[i], 100.0 * miss_by_fuel[i] / std::max(1, n_by_fuel[i]));
  for (int i = 0; i < 5; ++i) std::printf("time %d/5: states %d regret/state %.3f\n", i, n_by_time[i], reg_by_time[i] / std::max(1, n_by_time[i]));
}
