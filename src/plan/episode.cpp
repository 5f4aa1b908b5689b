#include "kessler/plan/episode.hpp"

#include <chrono>

namespace kessler {

EpisodeRun play_episode(Env& env, Planner& planner, std::uint64_t planner_seed, const EpisodeHooks& hooks) {
  planner.begin_episode(planner_seed);
  EpisodeRun run;
  while (!env.done()) {
    const auto t0 = std::chrono::steady_clock::now();
    const int a = planner.choose(env);
    run.decision_ms +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ++run.decisions;
    if (hooks.before_step) hooks.before_step(env, a);
    const StepResult r = env.step(a);
    run.reward += r.reward;
    if (hooks.after_step) hooks.after_step(r);
  }
  return run;
}

}  // namespace kessler
