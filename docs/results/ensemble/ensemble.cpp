// Experiment (docs/results/ensemble/README.md): does a reactive ensemble of independently trained
// policies choose better than each of them? At each decision every policy observes the state and
// gives its masked log-probabilities (log-softmax of its logits over the valid actions). The
// ensemble plays the valid action of the largest mean log-probability (the product of the
// policies' distributions, "logprob"), or of the largest mean probability ("prob"). Each policy
// alone plays its own masked argmax (rl-rl). Episodes are `kessler eval`'s test episodes (its
// scenario and hazard seeds) on the `tanker` preset. Prints every variant paired with the first
// policy alone per case, with the time per decision.
//
// smoke: models/tanker-gamma1.kpol 2 1 1 0 models/tanker-attn.kpol
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/eval/evaluate.hpp"
#include "kessler/plan/policy.hpp"
#include "../hazard-labels/paired.hpp"
#include "../hazard-labels/setup.hpp"
#include "../hazard-labels/variants.hpp"
using namespace kessler;

namespace {
enum class Rule { alone, logprob, prob };
struct Variant {
  Rule rule = Rule::alone;
  int policy = 0;  // for Rule::alone
  std::string name;
};

class Ensemble {
 public:
  explicit Ensemble(const std::vector<std::shared_ptr<const MlpPolicy>>& pols) : m_pols(pols) {
    for (const auto& p : pols) {
      m_obs.emplace_back(static_cast<std::size_t>(p->info().obs_size));
      m_lp.emplace_back(static_cast<std::size_t>(p->info().n_actions));
    }
  }

  int choose(const Env& env, const Variant& v) {
    const auto& mask = env.action_mask();
    const int A = env.n_actions();
    const std::size_t first = v.rule == Rule::alone ? static_cast<std::size_t>(v.policy) : 0;
    const std::size_t last = v.rule == Rule::alone ? first + 1 : m_pols.size();
    for (std::size_t k = first; k < last; ++k) {
      env.observe(m_obs[k].data(), m_pols[k]->observation());
      m_pols[k]->logits(m_obs[k].data(), m_lp[k].data());
      if (v.rule == Rule::alone) return records::masked_argmax(env, m_lp[k]);
      // masked log-softmax
      float hi = -std::numeric_limits<float>::infinity();
      for (int a = 0; a < A; ++a)
        if (mask[a]) hi = std::max(hi, m_lp[k][a]);
      double z = 0.0;
      for (int a = 0; a < A; ++a)
        if (mask[a]) z += std::exp(static_cast<double>(m_lp[k][a] - hi));
      const double lz = hi + std::log(z);
      for (int a = 0; a < A; ++a) m_lp[k][a] = static_cast<float>(m_lp[k][a] - lz);
    }
    int best = -1;
    double best_score = -std::numeric_limits<double>::infinity();
    for (int a = 0; a < A; ++a) {
      if (!mask[a]) continue;
      double s = 0.0;
      for (std::size_t k = 0; k < m_pols.size(); ++k)
        s += v.rule == Rule::logprob ? m_lp[k][a] : std::exp(static_cast<double>(m_lp[k][a]));
      if (best < 0 || s > best_score) best = a, best_score = s;
    }
    return best;
  }

 private:
  std::vector<std::shared_ptr<const MlpPolicy>> m_pols;
  std::vector<std::vector<float>> m_obs, m_lp;
};
}  // namespace

int main(int argc, char** argv) {
  auto [cfg, cat, pol] =
      records::tanker_setup(argc, argv, 6, "ensemble POLICY CASES TRIALS THREADS FIRST POLICY [POLICY...]");
  const int C = std::atoi(argv[2]), T = std::atoi(argv[3]), threads = std::atoi(argv[4]),
            first = std::atoi(argv[5]);
  std::vector<std::shared_ptr<const MlpPolicy>> pols = {pol};
  std::vector<std::string> names = {argv[1]};
  for (int i = 6; i < argc; ++i) {
    pols.push_back(std::make_shared<const MlpPolicy>(MlpPolicy::load(argv[i])));
    names.emplace_back(argv[i]);
  }
  for (std::size_t k = 0; k < pols.size(); ++k) pols[k]->check_compatible(cfg, names[k]);
  std::vector<Variant> vars;
  for (std::size_t k = 0; k < pols.size(); ++k) vars.push_back({Rule::alone, static_cast<int>(k), names[k]});
  vars.push_back({Rule::logprob, 0, "ensemble, mean log-probability"});
  vars.push_back({Rule::prob, 0, "ensemble, mean probability"});
  const int V = static_cast<int>(vars.size());
  const records::VariantRuns runs = records::fly_variants(cfg, cat, C, T, threads, first, V, [&] {
    return [ens = std::make_shared<Ensemble>(pols), &vars](const Env& env, int v) {
      return ens->choose(env, vars[static_cast<std::size_t>(v)]);
    };
  });
  std::printf("cases %d-%d x %d trials\n", first, first + C - 1, T);
  for (int v = 0; v < V; ++v) {
    const double per = runs.ms_per_decision(v);
    const records::Paired p = records::paired_with_first(runs.visits, V, C, v);
    std::printf("%s: %.2f (paired with the first %+.2f, t = %.1f), %.3f ms per decision\n",
                vars[static_cast<std::size_t>(v)].name.c_str(), p.mean, p.diff, p.t, per);
  }
}
