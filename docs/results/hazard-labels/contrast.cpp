// Experiment (docs/results/hazard-labels/README.md): each network fitted to the hazard labels moves
// off its initial policy in about 5% of the decisions, unsure, and ties it. If the fits share a
// little signal under their own noise, their mean shift might hold it. rl-rl on the logits
// base + ALPHA x mean_i (fit_i - base), base the first policy, fit_i the others, on eval's own
// episodes (test cases FIRST.., TRIALS trials), each variant paired with ALPHA = 0 (the base).
// Logits are summed raw: each network's softmax normaliser is the same for every action.
//
// smoke: 1 1 1 0 models/tanker-attn.kpol models/tanker-attn.kpol -- 1
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/eval/evaluate.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/util/thread_pool.hpp"
#include "paired.hpp"
using namespace kessler;

int main(int argc, char** argv) {
  if (argc < 8) {
    std::fprintf(stderr, "usage: contrast CASES TRIALS THREADS FIRST BASE FIT... -- ALPHA...\n");
    return 2;
  }
  const int C = std::atoi(argv[1]), T = std::atoi(argv[2]), threads = std::atoi(argv[3]),
            first = std::atoi(argv[4]);
  const Config cfg = preset("tanker");
  const auto cat = load_catalogue(cfg);
  std::vector<MlpPolicy> pols;
  int i = 5;
  for (; i < argc && std::strcmp(argv[i], "--") != 0; ++i) pols.push_back(MlpPolicy::load(argv[i]));
  std::vector<double> alphas = {0.0};
  for (++i; i < argc; ++i) alphas.push_back(std::atof(argv[i]));
  const int B = static_cast<int>(alphas.size()), F = static_cast<int>(pols.size()) - 1;
  if (F < 1) {
    std::fprintf(stderr, "contrast: name a base and at least one fitted policy\n");
    return 2;
  }
  std::vector<double> res(static_cast<std::size_t>(C * B), 0.0);
  std::vector<long> moved(static_cast<std::size_t>(C * B), 0), decisions(static_cast<std::size_t>(C * B), 0),
      refuels(static_cast<std::size_t>(C * B), 0);
  ThreadPool pool(threads);
  pool.parallel_for(C, [&](int b, int e) {
    Env env(cfg, cat);
    env.set_recording(false);
    std::vector<float> obs(static_cast<std::size_t>(env.obs_size()));
    std::vector<std::vector<float>> lg(pols.size(),
                                       std::vector<float>(static_cast<std::size_t>(env.n_actions())));
    std::vector<double> mix(static_cast<std::size_t>(env.n_actions()));
    for (int c = b; c < e; ++c)
      for (int v = 0; v < B; ++v)
        for (int t = 0; t < T; ++t) {
          env.reset(test_scenario_seed(first + c), test_hazard_seed(first + c, t));
          while (!env.done()) {
            env.observe(obs.data(), pols[0].observation());
            for (std::size_t p = 0; p < pols.size(); ++p) pols[p].logits(obs.data(), lg[p].data());
            const auto& m = env.action_mask();
            int best = -1, own = -1;
            for (int a = 0; a < env.n_actions(); ++a) {
              if (!m[a]) continue;
              double s = 0.0;
              for (int p = 1; p <= F; ++p) s += lg[p][a] - lg[0][a];
              mix[a] = lg[0][a] + alphas[v] * s / F;
              if (best < 0 || mix[a] > mix[best]) best = a;
              if (own < 0 || lg[0][a] > lg[0][own]) own = a;
            }
            const std::size_t k = static_cast<std::size_t>(B * c + v);
            ++decisions[k];
            if (best != own) ++moved[k];
            if (env.actions().is_refuel(best)) ++refuels[k];
            (void)env.step(best);
          }
          res[static_cast<std::size_t>(B * c + v)] += static_cast<double>(env.visited_count()) / T;
        }
  });
  for (int v = 0; v < B; ++v) {
    long mv = 0, dc = 0, sp = 0;
    for (int c = 0; c < C; ++c) {
      const std::size_t k = static_cast<std::size_t>(B * c + v);
      mv += moved[k], dc += decisions[k], sp += refuels[k];
    }
    const records::Paired p = records::paired_with_first(res, B, C, v);
    std::printf(
        "alpha %.2f over %d fits: %.2f, %.1f%% of decisions off the base, %.1f Refuels per episode (paired "
        "with the base %+.2f, t = %.1f)\n",
        alphas[v], F, p.mean, dc ? 100.0 * mv / dc : 0.0, static_cast<double>(sp) / (C * T), p.diff, p.t);
  }
}
