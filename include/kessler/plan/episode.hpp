#pragma once
// The one episode loop: a planner flies an environment from its current state to the end.

#include <cstdint>
#include <functional>

#include "kessler/plan/planner.hpp"

namespace kessler {

// Optional callbacks: before each step with the state the planner saw and the action it chose
// (demonstration recording), and after it with the step's result.
struct EpisodeHooks {
  std::function<void(const Env& env, int action)> before_step;
  std::function<void(const StepResult& result)> after_step;
};

struct EpisodeRun {
  int decisions = 0;
  double decision_ms = 0.0;  // total wall time in planner.choose [ms]
  double reward = 0.0;       // sum of the step rewards
};

// Calls planner.begin_episode(planner_seed), then steps env with the planner's choices until it
// is done (the env ends every episode: a terminal reason or the step limit).
EpisodeRun play_episode(Env& env, Planner& planner, std::uint64_t planner_seed,
                        const EpisodeHooks& hooks = {});

}  // namespace kessler
