#pragma once
// Planners: given the environment, choose an action. A planner may clone the environment.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "kessler/env/env.hpp"

namespace kessler {

class Planner {
 public:
  virtual ~Planner() = default;
  [[nodiscard]] virtual std::string name() const = 0;
  // Called at the start of each episode with a seed for the planner's own randomness.
  virtual void begin_episode(std::uint64_t seed) {}
  // A valid action for the current state (the env is not done and has a valid action).
  [[nodiscard]] virtual int choose(const Env& env) = 0;
};

// Least-dv valid Visit (ties: lowest index); refuels instead when eligible and that dv plus the
// dv from the target to the nearest depot exceeds the fuel left (if the refuel is affordable).
class GreedySequence : public Planner {
 public:
  [[nodiscard]] std::string name() const override { return "greedy"; }
  [[nodiscard]] int choose(const Env& env) override;
};

// Among the valid CA actions, the one of least duration.
class GreedyCA : public Planner {
 public:
  [[nodiscard]] std::string name() const override { return "greedy-ca"; }
  [[nodiscard]] int choose(const Env& env) override;
};

class RandomPlanner : public Planner {
 public:
  [[nodiscard]] std::string name() const override { return "random"; }
  void begin_episode(std::uint64_t seed) override { m_rng.reseed(seed); }
  [[nodiscard]] int choose(const Env& env) override;

 private:
  Rng m_rng{0};
};

using MctsParams = MctsConfig;
class Evaluator;
class MlpPolicy;

// Monte Carlo tree search (MODEL.md section 8). Each simulation runs on a copy of the environment
// whose hazard stream is reseeded from the planner's own generator (the planner never sees the
// real future draws). Edges are the affordable actions of a state; a Visit edge keeps its two chance
// outcomes (executed, or a hazard drawn) as separate child nodes. A new leaf is valued by the
// evaluator; edge values are the rewards to come, normalised to [0, 1] by the range of the node's
// edges for UCT (or PUCT with the evaluator's prior). Unvisited edges are tried first, in random
// order (UCT) or by prior. The most visited root edge is played, and its subtree for the outcome
// observed is kept for the next decision. A node considers its first widening_base + N^widening
// edges (progressive widening), ordered greedy's choice first, Refuel next, then by cost.
class Mcts : public Planner {
 public:
  explicit Mcts(MctsParams p = {});
  Mcts(MctsParams p, std::unique_ptr<Evaluator> evaluator);
  ~Mcts() override;
  [[nodiscard]] std::string name() const override { return m_name; }
  void set_name(std::string name) { m_name = std::move(name); }
  void begin_episode(std::uint64_t seed) override;
  [[nodiscard]] int choose(const Env& env) override;
  // Simulations the last decision inherited from the previous tree (tree reuse), for tests.
  [[nodiscard]] int reused_visits() const { return m_reused; }
  // Self-play exploration: while env.steps() < steps, play a root edge drawn with probability
  // proportional to its visits (from the planner's generator) instead of the most visited.
  void set_exploration(int steps) { m_explore_steps = steps; }
  // Tells the search that `action` was played instead of its choice (a caller overriding it),
  // so the subtree kept for the next decision is that action's (none when it has no edge).
  void played(int action);
  // The last decision's root edges as (action, visits); empty when nothing was affordable.
  [[nodiscard]] const std::vector<std::pair<int, int>>& root_visits() const { return m_root_visits; }

 private:
  struct Edge;
  struct Node;
  int new_node(const Env& env);
  double simulate(Env& env, int node, int depth);
  int select(const Env& env, int node);
  int find_root(const Env& env);
  MctsParams m_p;
  std::unique_ptr<Evaluator> m_eval;
  std::string m_name = "mcts";
  int m_explore_steps = 0;
  std::vector<std::pair<int, int>> m_root_visits;
  Rng m_rng{0};
  std::vector<Node> m_nodes;
  // the decision played: its node and edge, and the env's step count then (tree reuse)
  int m_last_node = -1, m_last_edge = -1, m_last_steps = -1, m_reused = 0;
  std::vector<int> m_actions;
  std::vector<double> m_prior;
};

using BeamParams = BeamConfig;

// Receding-horizon beam search over the hazard-free model (MODEL.md section 8): each level expands
// every affordable Visit and Refuel of the kept states; states in the same situation (visited set,
// orbit, eligibility) are merged, keeping the one with more fuel and time left; the `width` best by
// score are kept. The first action of the best state of the deepest level reached is played.
class BeamSearch : public Planner {
 public:
  explicit BeamSearch(BeamParams p = {}) : m_p(p) {}
  // With a policy the deepest level is ranked by the visits that the policy's own completion
  // reaches (policy_rollout), whatever p.completion says, and the first level also expands the
  // affordable detours of a pending hazard (so it decides every state): the search "rl-beam".
  BeamSearch(BeamParams p, std::shared_ptr<const MlpPolicy> completion);
  [[nodiscard]] std::string name() const override { return m_policy ? "rl-beam" : "beam"; }
  [[nodiscard]] int choose(const Env& env) override;
  // The score a state gets (the named weights of BeamConfig).
  [[nodiscard]] double score(const Env& env) const;

 private:
  BeamParams m_p;
  std::shared_ptr<const MlpPolicy> m_policy;
  std::vector<float> m_obs, m_logits;
};

// Flies `env` to its end with the policy's most likely affordable Visit or Refuel (the observation
// the policy was trained on), stopping early where nothing is affordable (the model's episode would
// end there with an unaffordable pick) or after max_steps. Meant for hazard-free copies (no CA
// decision arises). obs and logits are scratch buffers of the policy's sizes. Returns the rewards
// of the steps flown.
double policy_rollout(Env& env, const MlpPolicy& policy, std::vector<float>& obs, std::vector<float>& logits,
                      int max_steps);
// The same, calling on_step(action, reward, env) after each step flown (env is then the state after
// it): the same steps and the same return.
double policy_rollout(Env& env, const MlpPolicy& policy, std::vector<float>& obs, std::vector<float>& logits,
                      int max_steps, const std::function<void(int, double, const Env&)>& on_step);

// The rollout algorithm's action values at `root` (Bertsekas, "Rollout Algorithms for Discrete
// Optimization", 2013): for each affordable Visit or Refuel, the visits that a hazard-free copy of
// root reaches after that action and a completion (greedy's, or with a policy its policy_rollout);
// -infinity for every other action. q gets root.n_actions() entries. Beam search at depth 1, at a
// width of at least the action count, plays an action of the largest value.
void completion_values(const Env& root, const MlpPolicy* policy, std::vector<double>& q);

// completion_values re-estimated where the episode goes on: the `top` actions of the largest
// hazard-free values (ties in action order) get the mean visits of `seeds` copies of root that fly
// the action and then `completion` to the episode's end with hazards on (its detours included), copy
// r's hazard stream reseeded to derive_seed(seed, r), the same `seeds` streams for every action
// (common random numbers); -infinity for every other action. With no hazards (probability 0) the
// values are the hazard-free ones wherever `completion` flies as the policy_rollout (or greedy) does.
void hazard_completion_values(const Env& root, const MlpPolicy* policy, Planner& completion, int seeds,
                              int top, std::uint64_t seed, std::vector<double>& q);
// The actions hazard_completion_values values: the `top` of the largest hazard-free values in q
// (completion_values' output), best first, ties in action order.
[[nodiscard]] std::vector<int> top_completion_actions(const std::vector<double>& q, int top);
// One action's value as hazard_completion_values computes it (the same streams): the mean visits of
// `seeds` copies of root that fly `action` and then `completion` with hazards on.
[[nodiscard]] double hazard_completion_value(const Env& root, int action, Planner& completion, int seeds,
                                             std::uint64_t seed);

// A mode: a sequence planner for Visit / Refuel decisions and a CA planner that picks between
// detours while a hazard with a valid detour is pending (when none exists the sequence planner
// decides again).
class Mode : public Planner {
 public:
  Mode(std::string name, std::unique_ptr<Planner> sequence, std::unique_ptr<Planner> ca)
      : m_name(std::move(name)), m_seq(std::move(sequence)), m_ca(std::move(ca)) {}
  [[nodiscard]] std::string name() const override { return m_name; }
  void begin_episode(std::uint64_t seed) override;
  [[nodiscard]] int choose(const Env& env) override;

 private:
  std::string m_name;
  std::unique_ptr<Planner> m_seq, m_ca;
};

// The first valid action (a fallback; 0 when none).
[[nodiscard]] int first_valid(const Env& env);

// True when a pending hazard offers a valid CA action.
[[nodiscard]] bool ca_decision_pending(const Env& env);

}  // namespace kessler
