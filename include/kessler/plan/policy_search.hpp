#pragma once
// Search guided by a trained policy (expert iteration's planner, strategy rl-mcts): the policy's
// masked distribution is the PUCT prior and its value network the leaf value, evaluated with
// Eigen like the RL planners, so the search runs without LibTorch.

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "kessler/plan/evaluator.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"

namespace kessler {

// Prior: the softmax of the policy's logits over the affordable actions only. Value: the value
// network's estimate of the rewards still to come, clamped to [0, visit reward x unvisited
// debris], mixed with a rollout's value: (1 - mix) x network + mix x rollout (mix 0: the network
// alone, no rollout is run). The rollout is the rollout evaluator's (c.rl_rollout "greedy") or the
// policy's own completion of a hazard-free copy to the episode's end ("policy": policy_rollout,
// rl-beam's ranking), or the better of that and greedy's hazard-free completion ("best": the
// rollout algorithm with several base heuristics, Bertsekas 2013). Throws PolicyError when the
// policy has no value network.
class PolicyEvaluator : public Evaluator {
 public:
  PolicyEvaluator(std::shared_ptr<const MlpPolicy> policy, const MctsConfig& c, double value_mix);
  [[nodiscard]] double value(const Env& env, Rng& rng) override;
  bool prior(const Env& env, std::span<const int> actions, std::span<double> out) override;
  [[nodiscard]] bool orders_edges() const override { return true; }
  // The network's value alone (clamped), for diagnostics.
  [[nodiscard]] double network_value(const Env& env);
  // The rewards of the policy's hazard-free completion of env (the "policy" rollout), or the
  // larger of those and greedy's ("best").
  [[nodiscard]] double completion(const Env& env);

 private:
  std::shared_ptr<const MlpPolicy> m_policy;
  double m_mix;
  bool m_completion, m_best_of_two;
  RolloutEvaluator m_rollout;
  std::vector<float> m_obs, m_logits;
};

// The search parameters rl-mcts runs with: [mcts] with rl_simulations, rl_widening and rl_c_uct
// in place of simulations, widening and c_uct.
[[nodiscard]] MctsParams rl_mcts_params(const MctsConfig& c);

// rl-mcts: MCTS with a PolicyEvaluator (named "rl-mcts"). `source` names the policy in errors:
// a policy without a value network is refused.
[[nodiscard]] std::unique_ptr<Mcts> make_rl_mcts(std::shared_ptr<const MlpPolicy> policy, const MctsConfig& c,
                                                 const std::string& source = "policy");

}  // namespace kessler
