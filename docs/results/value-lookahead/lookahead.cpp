// Experiment (docs/results/value-lookahead/README.md): is there a planner of about the reactive
// policy's cost that holds some of rl-rollout's gain? At each decision the planner takes the policy's
// own choice (rl-rl's argmax) and its K most likely other valid actions that fit the fuel and time
// left. Each is flown one step on a copy with no new hazard drawn, and valued by the reward of that
// step plus the value network at the state it reaches (0 where the mission ends; a flight into a
// pending zone is left out). The planner plays the best where it beats the policy's choice by at
// least MARGIN (in visits: the value network estimates the discounted visits still to come), and
// the policy's choice elsewhere. Where the policy's choice does not fit the fuel or time left, the
// best valued action is played. Episodes are `kessler eval`'s test episodes (its scenario and hazard
// seeds). Prints rl-rl and every (K, MARGIN) variant paired with rl-rl per case, with the time per
// decision.
//
// K may be written K@DEPTH (DEPTH >= 1; plain K is depth 1): each action is then valued by a
// truncated rollout, the step and DEPTH - 1 more steps of the policy's most likely affordable Visit
// or Refuel (policy_rollout, no new hazard drawn), plus the value network where it stops (0 where
// nothing is affordable any more). K@DEPTH/P values only where the policy's largest masked
// probability is below P (and where its choice does not fit), the policy's choice elsewhere.
//
// smoke: models/tanker-attn.kpol 2 1 1 0 4 1.0 2@3 0.5
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <string>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/eval/evaluate.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/evaluator.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/plan/policy_search.hpp"
#include "../hazard-labels/paired.hpp"
#include "../hazard-labels/setup.hpp"
#include "../hazard-labels/variants.hpp"
using namespace kessler;

namespace {
struct Variant {
  int k = 0;  // 0: rl-rl
  double margin = 0.0;
  int depth = 1;
  double gate = 1.0;  // value only where the policy's largest masked probability is below this
};

class Lookahead {
 public:
  explicit Lookahead(std::shared_ptr<const MlpPolicy> pol)
      : m_pol(std::move(pol)),
        m_obs(static_cast<std::size_t>(m_pol->info().obs_size)),
        m_lg(static_cast<std::size_t>(m_pol->info().n_actions)) {}

  int choose(const Env& env, const Variant& v) {
    env.observe(m_obs.data(), m_pol->observation());
    m_pol->logits(m_obs.data(), m_lg.data());
    std::vector<int> order;
    for (int a = 0; a < env.n_actions(); ++a)
      if (env.valid(a)) order.push_back(a);
    std::stable_sort(order.begin(), order.end(), [&](int x, int y) { return m_lg[x] > m_lg[y]; });
    const int own = order.front();
    if (v.k == 0) return own;
    const bool own_fits = env.affordable(own);
    if (v.gate < 1.0 && own_fits) {
      double z = 0.0;
      for (int a : order) z += std::exp(static_cast<double>(m_lg[a] - m_lg[own]));
      if (1.0 / z >= v.gate) return own;
    }
    double q_own = -std::numeric_limits<double>::infinity();
    if (own_fits) q_own = q(env, own, v.depth);
    int best = -1, taken = 0;
    double q_best = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 1; i < order.size() && taken < v.k; ++i) {
      const int a = order[i];
      if (!env.affordable(a)) continue;
      ++taken;
      const double x = q(env, a, v.depth);
      if (x > q_best) best = a, q_best = x;
    }
    if (best < 0) return own;
    if (!own_fits || !std::isfinite(q_own)) return best;
    return q_best - q_own >= v.margin ? best : own;
  }

 private:
  std::shared_ptr<const MlpPolicy> m_pol;
  std::vector<float> m_obs, m_lg;
  std::map<int, PolicyLookahead> m_by_depth;  // their action_value, one per depth

  // rl-lookahead's value of action a at that depth (PolicyLookahead::action_value): the reward of
  // one step with no new hazard drawn and of depth - 1 more of the policy's, plus the value network
  // after them (clamped as rl-mcts clamps its leaf value; 0 where nothing is affordable); -inf for a
  // flight into a pending zone.
  double q(const Env& env, int a, int depth) {
    auto it = m_by_depth.find(depth);
    if (it == m_by_depth.end()) {
      LookaheadConfig c;
      c.depth = depth;
      it = m_by_depth.try_emplace(depth, m_pol, c).first;
    }
    return it->second.action_value(env, a);
  }
};
}  // namespace

int main(int argc, char** argv) {
  auto [cfg, cat, pol] = records::tanker_setup(
      argc, argv, 6, "lookahead POLICY CASES TRIALS THREADS FIRST K MARGIN [K MARGIN...]");
  if (!pol->has_value()) {
    std::fprintf(stderr, "%s: the policy has no value network\n", argv[1]);
    return 2;
  }
  const int C = std::atoi(argv[2]), T = std::atoi(argv[3]), threads = std::atoi(argv[4]),
            first = std::atoi(argv[5]);
  std::vector<Variant> vars = {{0, 0.0}};
  for (int i = 6; i + 1 < argc; i += 2) {
    const char *at = std::strchr(argv[i], '@'), *gate = std::strchr(argv[i], '/');
    vars.push_back({std::atoi(argv[i]), std::atof(argv[i + 1]), at ? std::max(1, std::atoi(at + 1)) : 1,
                    gate ? std::atof(gate + 1) : 1.0});
  }
  const int V = static_cast<int>(vars.size());
  const records::VariantRuns runs = records::fly_variants(cfg, cat, C, T, threads, first, V, [&] {
    return [la = std::make_shared<Lookahead>(pol), &vars](const Env& env, int v) {
      return la->choose(env, vars[static_cast<std::size_t>(v)]);
    };
  });
  std::printf("cases %d-%d x %d trials\n", first, first + C - 1, T);
  for (int v = 0; v < V; ++v) {
    const double per = runs.ms_per_decision(v);
    const records::Paired p = records::paired_with_first(runs.visits, V, C, v);
    if (v == 0) std::printf("rl-rl: %.2f, %.3f ms per decision\n", p.mean, per);
    else {
      const Variant& x = vars[static_cast<std::size_t>(v)];
      std::string depth = x.depth > 1 ? ", depth " + std::to_string(x.depth) : "";
      if (x.gate < 1.0) depth += ", gate " + std::to_string(x.gate).substr(0, 4);
      std::printf("K = %d%s, margin %.2f: %.2f (paired with rl-rl %+.2f, t = %.1f), %.3f ms per decision\n",
                  x.k, depth.c_str(), x.margin, p.mean, p.diff, p.t, per);
    }
  }
}
