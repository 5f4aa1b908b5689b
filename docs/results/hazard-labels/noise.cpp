// Experiment (docs/results/hazard-labels/README.md): how noisy are the hazard values of the labels? At the
// policy's own states (scenarios 5,000,000+), the top-8 actions' hazard values from K streams (two
// independent sets) against a 32-stream re-estimate. With a second policy file, that policy flies the
// episodes and its choices are scored (the values stay the first policy's).
//
// smoke: models/tanker-attn.kpol 1 1 2
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/util/rng.hpp"
#include "kessler/util/thread_pool.hpp"
#include "policy_states.hpp"
#include "setup.hpp"
using namespace kessler;
static int amax(const std::vector<double>& q) {
  return int(std::max_element(q.begin(), q.end()) - q.begin());
}
int main(int argc, char** argv) {
  auto [cfg, cat, pol] = records::tanker_setup(argc, argv, 3, "noise POLICY EPISODES THREADS [K [CHOOSER]]");
  const int E = std::atoi(argv[2]), threads = std::atoi(argv[3]), K = argc > 4 ? std::atoi(argv[4]) : 4;
  auto chooser = argc > 5 ? std::make_shared<const MlpPolicy>(MlpPolicy::load(argv[5])) : pol;
  std::mutex mu;
  long outside = 0, n = 0, agreeAB = 0, agreeAT = 0, polT = 0;
  double regA = 0, regPol = 0, regFree = 0, gapsum = 0;
  long early_n = 0;
  double early_regA = 0, early_regPol = 0;
  records::for_policy_states(
      cfg, cat, chooser, pol, E, 5000000, threads,
      [&](const Env& env, int a, std::uint64_t ss, int step, Planner& fl) {
        std::vector<double> qa, qb, qt, qf;
        completion_values(env, pol.get(), qf);
        hazard_completion_values(env, pol.get(), fl, K, 8, derive_seed(ss * 131 + 11, step), qa);
        hazard_completion_values(env, pol.get(), fl, K, 8, derive_seed(ss * 131 + 12, step), qb);
        hazard_completion_values(env, pol.get(), fl, 32, 8, derive_seed(ss * 131 + 13, step), qt);
        const int ia = amax(qa), ib = amax(qb), it = amax(qt), ifr = amax(qf);
        const double best = qt[it];
        if (!std::isfinite(best)) return;
        // the chosen action's value by the same definition, also where it is not among the top 8
        double qchosen = qt[a];
        if (!std::isfinite(qchosen))
          qchosen = hazard_completion_value(env, a, fl, 32, derive_seed(ss * 131 + 13, step));
        std::lock_guard<std::mutex> g(mu);
        ++n;
        agreeAB += ia == ib;
        agreeAT += ia == it;
        polT += a == it;
        regA += best - qt[ia];
        regFree += best - qt[ifr];
        regPol += best - qchosen;
        outside += !std::isfinite(qt[a]);
        if (env.time() < 0.2 * cfg.t_max()) {
          ++early_n;
          early_regA += best - qt[ia];
          early_regPol += best - qchosen;
        }
        // second-best gap
        std::vector<double> s = qt;
        std::sort(s.rbegin(), s.rend());
        if (std::isfinite(s[1])) gapsum += s[0] - s[1];
      });
  std::printf(
      "%d episodes, %ld states; K=%d: argmax agrees with an independent K-set %.1f%%, with the 32-seed "
      "%.1f%%; the flying policy's choice = 32-seed argmax %.1f%%\n",
      E, n, K, 100.0 * agreeAB / n, 100.0 * agreeAT / n, 100.0 * polT / n);
  std::printf(
      "the flying policy's choice is outside the top 8 in %.1f%% of the states (valued the same way there)\n",
      100.0 * outside / n);
  std::printf(
      "32-seed regret per state (best of the top 8 minus the value): K-argmax %.3f, flying policy %.3f, "
      "hazard-free argmax %.3f; best - second %.3f\n",
      regA / n, regPol / n, regFree / n, gapsum / n);
  std::printf("early (time left > 0.8): %ld states, regret K-argmax %.3f, flying policy %.3f\n", early_n,
              early_regA / early_n, early_regPol / early_n);
}
