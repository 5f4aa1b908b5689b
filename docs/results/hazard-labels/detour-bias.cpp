// Experiment (docs/results/hazard-labels/README.md): rl-rollout replaces the policy's detour with a
// Visit in most of the pending decisions it moves (docs/results/rl-rollout/decides.cpp). Does the
// reactive policy detour too often, in a way a constant could mend? rl-rl with BIAS added to both
// detour logits (CA_Above and CA_Below) whenever a detour is pending, on eval's own episodes
// (test cases FIRST.., TRIALS trials, eval's hazard seeds), each variant paired with no bias.
//
// smoke: models/tanker-attn.kpol 1 1 1 0 -1
#include <cstdio>
#include <cstdlib>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/eval/evaluate.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/util/thread_pool.hpp"
#include "paired.hpp"
#include "setup.hpp"
using namespace kessler;

namespace {
// rl-rl's argmax with `bias` added to the detour logits while a detour is pending.
int biased_choice(const Env& env, const MlpPolicy& pol, double bias, std::vector<float>& obs,
                  std::vector<float>& lg) {
  env.observe(obs.data(), pol.observation());
  pol.logits(obs.data(), lg.data());
  if (ca_decision_pending(env))
    for (int a = env.actions().first_ca(); a < env.n_actions(); ++a) lg[a] += static_cast<float>(bias);
  return records::masked_argmax(env, lg);
}
}  // namespace

int main(int argc, char** argv) {
  auto [cfg, cat, pol] =
      records::tanker_setup(argc, argv, 5, "detour-bias POLICY CASES TRIALS THREADS FIRST [BIAS...]");
  const int C = std::atoi(argv[2]), T = std::atoi(argv[3]), threads = std::atoi(argv[4]), first = std::atoi(argv[5]);
  std::vector<double> biases = {0.0};
  for (int i = 6; i < argc; ++i) biases.push_back(std::atof(argv[i]));
  const int B = static_cast<int>(biases.size());
  std::vector<double> res(static_cast<std::size_t>(C * B), 0.0), detours(static_cast<std::size_t>(B), 0.0);
  std::vector<std::vector<double>> det(static_cast<std::size_t>(C), std::vector<double>(B, 0.0));
  ThreadPool pool(threads);
  pool.parallel_for(C, [&](int b, int e) {
    Env env(cfg, cat);
    env.set_recording(false);
    std::vector<float> obs(static_cast<std::size_t>(env.obs_size())), lg(static_cast<std::size_t>(env.n_actions()));
    for (int c = b; c < e; ++c)
      for (int v = 0; v < B; ++v)
        for (int t = 0; t < T; ++t) {
          const std::uint64_t ss = test_scenario_seed(first + c);
          env.reset(ss, test_hazard_seed(first + c, t));
          while (!env.done()) {
            const int a = biased_choice(env, *pol, biases[v], obs, lg);
            if (a > env.n_debris()) det[static_cast<std::size_t>(c)][v] += 1.0;
            (void)env.step(a);
          }
          res[static_cast<std::size_t>(B * c + v)] += static_cast<double>(env.visited_count()) / T;
        }
  });
  for (int c = 0; c < C; ++c)
    for (int v = 0; v < B; ++v) detours[v] += det[static_cast<std::size_t>(c)][v] / (C * T);
  for (int v = 0; v < B; ++v) {
    const records::Paired p = records::paired_with_first(res, B, C, v);
    std::printf("rl-rl with detour logits %+.2f: %.2f, %.2f detours per episode (paired with no bias %+.2f, t = %.1f)\n",
                biases[v], p.mean, detours[v], p.diff, p.t);
  }
}
