// Experiment (docs/results/hazard-labels/README.md): one step of policy improvement by hazard-free completions (Q_free) against completions
// that fly with hazards (Q_h, K hazard seeds over the top-m actions by Q_free); detours: the policy's.
// smoke: models/tanker-attn.kpol 1 2 1 1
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
#include "setup.hpp"
using namespace kessler;
int main(int argc, char** argv) {
  auto [cfg, cat, pol] = records::tanker_setup(argc, argv, 5, "qh POLICY CASES TOP SEEDS THREADS [FIRST]");
  const int C = std::atoi(argv[2]), M = std::atoi(argv[3]), K = std::atoi(argv[4]), threads = std::atoi(argv[5]);
  const int first = argc > 6 ? std::atoi(argv[6]) : 0;
  std::vector<double> res(3 * C);
  ThreadPool pool(threads);
  pool.parallel_for(C, [&](int b, int e) {
    Env env(cfg, cat); env.set_recording(false);
    RlPlanner pl(pol, RlRole::all), fl(pol, RlRole::all);
    std::vector<double> q;
    for (int c = b; c < e; ++c) {
      const std::uint64_t ss = 1000000 + first + c, hs = derive_seed(ss, Stream::test_hazard, 0);
      for (int mode = 0; mode < 3; ++mode) {
        env.reset(ss, hs);
        int step = 0;
        while (!env.done()) {
          int a = pl.choose(env);
          if (mode > 0 && !ca_decision_pending(env)) {
            completion_values(env, pol.get(), q);
            std::vector<int> acts;
            for (int x = 0; x < (int)q.size(); ++x) if (std::isfinite(q[x])) acts.push_back(x);
            if (!acts.empty()) {
              std::stable_sort(acts.begin(), acts.end(), [&](int x, int y) { return q[x] > q[y]; });
              if (mode == 1) a = acts[0];
              else {
                if ((int)acts.size() > M) acts.resize(M);
                double best = -1e9;
                for (int x : acts) {
                  double v = 0;
                  for (int r = 0; r < K; ++r) {
                    Env y = env; y.reseed_hazards(derive_seed(hs ^ 0x9e3779b97f4a7c15ULL, step * 64 + r));
                    (void)y.step(x);
                    while (!y.done()) (void)y.step(fl.choose(y));
                    v += y.visited_count();
                  }
                  v = v / K + 1e-3 * q[x];
                  if (v > best) { best = v; a = x; }
                }
              }
            }
          }
          (void)env.step(a); ++step;
        }
        res[3 * c + mode] = env.visited_count();
      }
    }
  });
  double s[3] = {0, 0, 0}, d2 = 0, d2s = 0;
  for (int c = 0; c < C; ++c) { for (int m = 0; m < 3; ++m) s[m] += res[3 * c + m]; double d = res[3*c+2]-res[3*c+1]; d2 += d; d2s += d*d; }
  double md = d2 / C, sd = std::sqrt(d2s / C - md * md);
  std::printf("cases %d-%d (trial 0): policy %.2f, argmax Q_free %.2f, argmax Q_h (top %d, %d seeds) %.2f; Q_h - Q_free %.2f (t = %.1f)\n", first, first + C - 1, s[0] / C, s[1] / C, M, K, s[2] / C, md, md / (sd / std::sqrt(C)));
}
