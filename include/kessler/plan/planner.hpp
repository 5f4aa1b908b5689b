#pragma once
// Planners: given the environment, choose an action. A planner may clone the environment.

#include <cstdint>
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

struct MctsParams {
  int simulations = 200;   // per decision
  int rollout_depth = 15;  // random valid steps after the tree
  double c_uct = 1.5;
};

// UCT over action sequences (open loop); each simulation runs on a clone whose hazard stream is
// reseeded from the planner's own generator, so the planner never sees the real future draws.
class Mcts : public Planner {
 public:
  explicit Mcts(MctsParams p = {}) : m_p(p) {}
  [[nodiscard]] std::string name() const override { return "mcts"; }
  void begin_episode(std::uint64_t seed) override { m_rng.reseed(seed); }
  [[nodiscard]] int choose(const Env& env) override;
 private:
  MctsParams m_p;
  Rng m_rng{0};
};

struct BeamParams {
  int width = 8;
  int depth = 4;
};

// Receding-horizon beam search over the hazard-free model: expands every valid Visit and Refuel,
// keeps the `width` best partial plans by (reward, then fuel and time left), and plays the first
// action of the best plan after `depth` levels.
class BeamSearch : public Planner {
 public:
  explicit BeamSearch(BeamParams p = {}) : m_p(p) {}
  [[nodiscard]] std::string name() const override { return "beam"; }
  [[nodiscard]] int choose(const Env& env) override;
 private:
  BeamParams m_p;
};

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

// True when a pending hazard offers a valid CA action.
[[nodiscard]] bool ca_decision_pending(const Env& env);

}  // namespace kessler
