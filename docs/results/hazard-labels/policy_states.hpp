#pragma once
// Shared by the measuring programs noise.cpp and detour.cpp: the decisions of a policy's own
// episodes, in parallel over the episodes.
#include <cstdint>
#include <memory>
#include "kessler/env/env.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/util/rng.hpp"
#include "kessler/util/thread_pool.hpp"

namespace kessler::records {

// Flies `episodes` episodes of `chooser` (scenario seeds first_seed + c, the test set's hazard
// stream of trial 0) on `threads` threads. At every decision without a pending detour it calls
// at(env, chosen action, scenario seed, step, completion), where `completion` is the thread's own
// RlPlanner on `completion_policy`; then it plays the chosen action.
template <class At>
void for_policy_states(const Config& cfg, const std::shared_ptr<const Catalogue>& cat,
                       const std::shared_ptr<const MlpPolicy>& chooser,
                       const std::shared_ptr<const MlpPolicy>& completion_policy, int episodes,
                       std::uint64_t first_seed, int threads, At at) {
  ThreadPool pool(threads);
  pool.parallel_for(episodes, [&](int b, int e) {
    Env env(cfg, cat);
    env.set_recording(false);
    RlPlanner pl(chooser, RlRole::all), fl(completion_policy, RlRole::all);
    for (int c = b; c < e; ++c) {
      const std::uint64_t ss = first_seed + static_cast<std::uint64_t>(c);
      env.reset(ss, derive_seed(ss, Stream::test_hazard, 0));
      for (int step = 0; !env.done(); ++step) {
        const int a = pl.choose(env);
        if (!ca_decision_pending(env)) at(static_cast<const Env&>(env), a, ss, step, fl);
        (void)env.step(a);
      }
    }
  });
}

}  // namespace kessler::records
