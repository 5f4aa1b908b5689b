// Experiment (docs/results/hazard-labels/README.md): does the hazard value of Visit(j) follow the cost of
// j's detours? At the policy's own states (scenarios 6,000,000+), the top-8 actions' hazard values (K
// streams) against their hazard-free values and the mean extra time and dv of the cheaper detour for six
// nominal zones, all taken within the state.
//
// smoke: models/tanker-attn.kpol 1 1 2
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <vector>
#include <Eigen/Dense>
#include "kessler/env/env.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/hazard.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/util/rng.hpp"
#include "kessler/util/thread_pool.hpp"
#include "policy_states.hpp"
#include "setup.hpp"
using namespace kessler;
int main(int argc, char** argv) {
  auto [cfg, cat, pol] = records::tanker_setup(argc, argv, 3, "detour POLICY EPISODES THREADS K");
  const int E = std::atoi(argv[2]), threads = std::atoi(argv[3]), K = std::atoi(argv[4]);
  std::mutex mu;
  // rows: qh, qfree, dT, dV, Tdirect, Vdirect, invalid share (all demeaned within state)
  std::vector<std::array<double, 7>> rows;
  std::array<double, 7> raw{};  // sums of the values themselves
  long raw_n = 0;
  records::for_policy_states(
      cfg, cat, pol, pol, E, 6000000, threads,
      [&](const Env& env, int, std::uint64_t ss, int step, Planner& fl) {
        std::vector<double> qh, qf;
        completion_values(env, pol.get(), qf);
        hazard_completion_values(env, pol.get(), fl, K, 8, derive_seed(ss * 977 + 5, step), qh);
        std::vector<std::array<double, 7>> st;
        for (int j = 0; j < env.n_debris(); ++j) {
          if (!std::isfinite(qh[j])) continue;
          const TransferPlan nom = env.transfer(j);
          double dT = 0, dV = 0, inv = 0;
          int nz = 0;
          for (double nu : {130.0, 147.5, 165.0})
            for (double off : {-1.5, 1.5}) {
              Zone z = make_zone(nom, nu * M_PI / 180, off, cfg.hazard.zone_size_km);
              const auto& to = env.scenario().debris[j].orbit;
              Detour u = find_detour(env.servicer_orbit(), to, env.time(), z, true, cfg);
              Detour d = find_detour(env.servicer_orbit(), to, env.time(), z, false, cfg);
              ++nz;
              const Detour* best = nullptr;
              for (const Detour* x : {&u, &d})
                if (x->valid && (!best || x->plan.dv + cfg.lambda() * x->plan.duration <
                                              best->plan.dv + cfg.lambda() * best->plan.duration))
                  best = x;
              if (!best) {
                inv += 1;
                continue;
              }
              dT += best->plan.duration - nom.duration;
              dV += best->plan.dv - nom.dv;
            }
          st.push_back({qh[j], qf[j], dT / nz / 3600.0, dV / nz, nom.duration / 3600.0, nom.dv, inv / nz});
        }
        if (st.size() >= 3) {
          std::array<double, 7> m{};
          for (auto& r : st)
            for (int i = 0; i < 7; ++i) m[i] += r[i] / st.size();
          std::lock_guard<std::mutex> g(mu);
          for (auto& r : st)
            for (int i = 0; i < 7; ++i) raw[i] += r[i];
          raw_n += st.size();
          for (auto& r : st) {
            std::array<double, 7> x;
            for (int i = 0; i < 7; ++i) x[i] = r[i] - m[i];
            rows.push_back(x);
          }
        }
      });
  const int N = rows.size();
  Eigen::MatrixXd X(N, 7);
  for (int r = 0; r < N; ++r)
    for (int i = 0; i < 7; ++i) X(r, i) = rows[r][i];
  const char* nm[7] = {"Qh", "Qfree", "dT_h", "dV", "T_direct_h", "V_direct", "invalid"};
  for (int i = 0; i < 7; ++i) {
    const double sd = std::sqrt(X.col(i).squaredNorm() / N);
    std::printf("%-11s mean %.3f, within-state sd %.3f", nm[i], raw[i] / raw_n, sd);
    if (sd == 0.0) {
      std::printf(" (the same for every action)\n");
      continue;
    }
    const double corr = X.col(0).dot(X.col(i)) / std::sqrt(X.col(0).squaredNorm() * X.col(i).squaredNorm());
    const double corrP = (X.col(0) - X.col(1)).dot(X.col(i)) /
                         std::sqrt((X.col(0) - X.col(1)).squaredNorm() * X.col(i).squaredNorm());
    std::printf(", corr with Qh %.3f, with Qh - Qfree %.3f\n", corr, corrP);
  }
  auto r2 = [&](std::vector<int> cols) {
    Eigen::MatrixXd A(N, cols.size());
    for (size_t k = 0; k < cols.size(); ++k) A.col(k) = X.col(cols[k]);
    Eigen::VectorXd w = A.colPivHouseholderQr().solve(X.col(0));
    return 1 - (X.col(0) - A * w).squaredNorm() / X.col(0).squaredNorm();
  };
  std::printf("%d action rows; R2 of Qh on Qfree %.3f; + detour dT, dV, invalid %.3f; + direct T, V %.3f\n",
              N, r2({1}), r2({1, 2, 3, 6}), r2({1, 2, 3, 4, 5, 6}));
}
