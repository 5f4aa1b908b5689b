#pragma once
// Leaf evaluators for tree search (open_spiel's Evaluator idea): the value of a state, and
// optionally a prior over the actions a search may take there. The heuristic and rollout
// evaluators live here; a learned policy/value evaluator implements the same interface.

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "kessler/env/env.hpp"
#include "kessler/mission/config.hpp"

namespace kessler {

// The actions a search expands: valid, within the fuel left and ending before T_max (any other
// choice ends the episode with the penalty and nothing gained).
[[nodiscard]] std::vector<int> affordable_actions(const Env& env);
// Whether any action is affordable (affordable_actions(env) is not empty), without the list.
[[nodiscard]] bool any_affordable(const Env& env);

// Steps env with greedy-greedy's choices (greedy CA while a detour is pending) for up to
// max_steps steps, until the episode ends or until greedy's choice is unaffordable (`stuck`).
struct RolloutResult {
  double reward = 0.0;  // the rewards of the steps taken
  bool stuck = false;   // stopped because greedy's choice was unaffordable
};
RolloutResult greedy_rollout(Env& env, int max_steps);

class Evaluator {
 public:
  virtual ~Evaluator() = default;
  // The reward still to come from env (not done) under good play, in the env's reward units.
  // rng is the search's generator (a stochastic evaluator draws from it, so runs stay repeatable).
  [[nodiscard]] virtual double value(const Env& env, Rng& rng) = 0;
  // A prior over `actions` (the affordable actions of env) into `out`, summing to 1. Returns false
  // when the evaluator has none (the search then uses UCT).
  virtual bool prior(const Env& env, std::span<const int> actions, std::span<double> out) { return false; }
  // True when the search should order a node's edges by this prior (most likely first) for
  // progressive widening, instead of greedy's choice, Refuel, then by cost.
  [[nodiscard]] virtual bool orders_edges() const { return false; }
};

// The visits still possible, estimated from the state alone (no search): 0 when no action is
// affordable; otherwise the pace of the cheapest transfers (their mean dv and duration) over the
// fuel and time left, counting refuels when a depot (or tanker) is reachable, capped by the
// unvisited debris. It knows fuel, time and whether a refuel is still reachable.
[[nodiscard]] double heuristic_value(const Env& env);

// Prior from the transfer costs: weight exp(-(dv + lambda * time) / scale) for Visit and CA
// actions; Refuel gets the largest weight of the others when refuelling is what greedy would do
// (the cheapest visit would strand the servicer), else the smallest.
class CostPrior {
 public:
  explicit CostPrior(double scale_kms) : m_scale(scale_kms) {}
  // greedy_choice: greedy's choice in env when the caller has it (-1: computed here).
  void operator()(const Env& env, std::span<const int> actions, std::span<double> out,
                  int greedy_choice = -1) const;

 private:
  double m_scale;
};

// Leaf value by a rollout policy (greedy or random, over affordable actions, hazards sampled from
// the env's stream) for up to `depth` steps, plus the heuristic value where the rollout stops
// before the episode ends; optional cost prior. evaluator "heuristic" is depth 0.
class RolloutEvaluator : public Evaluator {
 public:
  explicit RolloutEvaluator(const MctsConfig& c);
  [[nodiscard]] double value(const Env& env, Rng& rng) override;
  bool prior(const Env& env, std::span<const int> actions, std::span<double> out) override;

 private:
  int m_depth;
  bool m_greedy;
  bool m_use_prior;
  CostPrior m_prior;
  std::vector<int> m_scratch;
};

// The evaluator an [mcts] configuration names; throws std::invalid_argument for an unknown name.
[[nodiscard]] std::unique_ptr<Evaluator> make_evaluator(const MctsConfig& c);

}  // namespace kessler
