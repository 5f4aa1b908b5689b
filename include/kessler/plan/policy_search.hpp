#pragma once
// Search guided by a trained policy (expert iteration's planner, strategy rl-mcts): the policy's
// masked distribution is the PUCT prior and its value network the leaf value, evaluated with
// Eigen like the RL planners, so the search runs without LibTorch.

#include <cstdint>
#include <memory>
#include <optional>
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
// The value network's estimate of the rewards still to come at env, clamped to [0, the visit reward
// x the debris left] (0 where it is not finite, and where the mission has ended): rl-mcts's leaf value
// and rl-lookahead's. obs is scratch of the policy's observation size; the policy must have a value
// network.
[[nodiscard]] double clamped_network_value(const Env& env, const MlpPolicy& policy, std::vector<float>& obs);

class PolicyEvaluator : public Evaluator {
 public:
  PolicyEvaluator(std::shared_ptr<const MlpPolicy> policy, const MctsConfig& c, double value_mix);
  [[nodiscard]] double value(const Env& env, Rng& rng) override;
  bool prior(const Env& env, std::span<const int> actions, std::span<double> out) override;
  [[nodiscard]] bool orders_edges() const override { return true; }
  // The network's value alone (clamped_network_value), for diagnostics.
  [[nodiscard]] double network_value(const Env& env) { return clamped_network_value(env, *m_policy, m_obs); }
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

// rl-rollout: one step of policy improvement over the policy's own completions with hazards (the
// rollout algorithm, Bertsekas 2013, valued as hazard_completion_values does; docs/learning.md "The
// rollout planner"). At every decision without a pending detour it values the `top` actions of the
// largest hazard-free completion values by `hazard_seeds` completions of the policy (rl-rl, its
// detours included) on fresh hazard streams, derived from the episode's planner seed and the
// decision's index (the episode's step count), and plays the best where it beats the value of the
// policy's own choice by at least `margin` visits. Elsewhere, and where the policy's choice is not
// among the `top` (it has no value to compare), it plays the policy's choice, as it does while a
// detour is pending unless `detours` is set: then CA_Above and CA_Below join the top there, valued
// by the same completions, and the same rule decides between them and the Visits. Where that
// choice would end the mission at once (it does not fit the fuel or the time left, or its flight
// meets a pending zone) it plays the best value instead, or while a detour is pending (detours not
// valued) the policy's most likely action that would not. The real future draws are never seen:
// each completion's hazard stream is reseeded; a pending zone is already drawn and in the
// observation.
// Whether action a ends the mission at once at env: it does not fit the fuel or the time left, or,
// flown on a copy with no new hazard drawn (the real future draws stay unseen), it meets a zone
// already pending.
[[nodiscard]] bool ends_mission_at_once(const Env& env, int a);

class PolicyRollout : public Planner {
 public:
  PolicyRollout(std::shared_ptr<const MlpPolicy> policy, const RolloutConfig& c);
  [[nodiscard]] std::string name() const override { return "rl-rollout"; }
  void begin_episode(std::uint64_t seed) override;
  [[nodiscard]] int choose(const Env& env) override;
  // Decisions in the current episode at which the policy was overruled.
  [[nodiscard]] int moves() const { return m_moves; }

 private:
  std::shared_ptr<const MlpPolicy> m_policy;
  RolloutConfig m_c;
  RlPlanner m_own, m_completion;
  std::uint64_t m_seed = 0;
  int m_moves = 0;
  std::vector<double> m_q;
  // The policy's most likely valid action that does not end the mission (-1 when none), by the
  // logits of m_own's choice at env.
  int safe_choice(const Env& env);
};

// rl-lookahead: policy improvement by truncated rollouts at about the reactive policy's cost
// (LookaheadConfig; docs/learning.md, "Truncated rollouts at the reactive cost"). At every decision
// it takes the policy's own choice (rl-rl's) and the `top` most likely other valid actions that fit
// the fuel and time left. Each is valued on a copy with no new hazard drawn (the real future draws
// stay unseen; a pending zone is already drawn): the action's reward, plus those of `depth` - 1
// steps of the policy's most likely affordable Visit or Refuel (policy_rollout), plus the value
// network's estimate where they stop (clamped as rl-mcts's leaf value; 0 where the mission has
// ended or nothing is affordable). A flight into a pending zone is never valued. The best is played
// where it beats the value of the policy's own choice by at least `margin` visits, or wherever the
// policy's choice does not fit the fuel or time left or meets a pending zone; the policy's choice
// everywhere else, and where nothing else is valued. Deterministic: it draws no random number.
// Where the episode flew the played action's valued step and drew no hazard, the new state is the
// hazard-free copy's after that step, and the completion from it is the played action's (the own
// choice's or the best other's) moved on by a step: it is reused for the next own choice where that
// is the completion's next action (one step flown, not `depth`; LookaheadConfig::reuse), with the
// same values to the bit.
// Throws PolicyError naming `source` when the policy has no value network, std::invalid_argument
// for an impossible setting.
class PolicyLookahead : public Planner {
 public:
  PolicyLookahead(std::shared_ptr<const MlpPolicy> policy, const LookaheadConfig& c,
                  const std::string& source = "policy");
  [[nodiscard]] std::string name() const override { return "rl-lookahead"; }
  void begin_episode(std::uint64_t seed) override;
  [[nodiscard]] int choose(const Env& env) override;
  // Decisions in the current episode at which the policy's choice was not played.
  [[nodiscard]] int moves() const { return m_moves; }
  // The value of action a at env as choose computes it (-infinity for a flight into a pending zone),
  // flown afresh.
  [[nodiscard]] double action_value(const Env& env, int a);
  // The value of the policy's own choice at the last choose (-infinity where it did not fit), and
  // the decisions in the current episode at which that value came from the previous decision's
  // completion rather than a fresh one.
  [[nodiscard]] double last_own_value() const { return m_q_own; }
  [[nodiscard]] int reused() const { return m_reused; }

 private:
  // The hazard-free copy's state after a step of the own choice's completion, as far as the next
  // decision must match it to take that completion over (StateKey in policy_search.cpp).
  struct StateKey {
    double time = 0.0, fuel = 0.0;
    int steps = 0, visited = 0, location = 0;
    std::size_t pending = 0;
    std::uint64_t visited_hash = 0, hazard_seed = 0;
    bool eligible = false, done = false;
    bool operator==(const StateKey&) const = default;
  };
  struct WindowStep {
    int action;
    double reward;
    StateKey after;
  };
  static StateKey key(const Env& env);
  // Flies action a and its completion on a hazard-free copy of env, keeping the steps and the copy
  // where they stop (both empty where the action ends the mission); returns its value.
  double fly(const Env& env, int a, std::vector<WindowStep>& steps, std::optional<Env>& end);
  // The value of a completion's steps (the action first) ending at `end`.
  double window_value(const std::vector<WindowStep>& steps, const Env& end);
  // The own choice's value, flown afresh into the window or, where env is the state after the
  // last decision's played action with no hazard drawn, its completion moved on by one step.
  double own_value(const Env& env, int own);
  bool reuse_window(const Env& env, int own, double& q);
  void forget();  // drops the window

  std::shared_ptr<const MlpPolicy> m_policy;
  LookaheadConfig m_c;
  RlPlanner m_own;
  std::vector<float> m_obs, m_logits;
  std::vector<int> m_order;
  int m_moves = 0, m_reused = 0;
  double m_q_own = 0.0;
  // The played action's completion: its steps (the action first) and the copy where they stop.
  std::vector<WindowStep> m_window;
  std::optional<Env> m_end;
  // The other actions' flights: the one being valued and the best so far.
  std::vector<WindowStep> m_try, m_best;
  std::optional<Env> m_try_end, m_best_end;
};

}  // namespace kessler
