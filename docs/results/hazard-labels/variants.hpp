#pragma once
// Shared by the measuring programs lookahead.cpp and ensemble.cpp: every variant of a planner flies
// `kessler eval`'s test episodes (its scenario and hazard seeds) of cases first .. first + cases - 1,
// trials 0 .. trials - 1, with the time of each decision measured.
#include <chrono>
#include <memory>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/eval/evaluate.hpp"
#include "kessler/util/thread_pool.hpp"

namespace kessler::records {

struct VariantRuns {
  int variants = 0, cases = 0;
  // per case and variant (row-major, as paired_with_first reads them): mean visits over the
  // trials, milliseconds spent choosing, decisions
  std::vector<double> visits, ms, decisions;
  [[nodiscard]] double ms_per_decision(int v) const {
    double m = 0.0, d = 0.0;
    for (int c = 0; c < cases; ++c)
      m += ms[static_cast<std::size_t>(variants * c + v)],
          d += decisions[static_cast<std::size_t>(variants * c + v)];
    return m / d;
  }
};

// make() gives each thread its chooser, a callable (const Env&, int variant) -> action.
template <class Make>
VariantRuns fly_variants(const Config& cfg, const std::shared_ptr<const Catalogue>& cat, int cases,
                         int trials, int threads, int first, int variants, Make make) {
  VariantRuns r{variants, cases, {}, {}, {}};
  const std::size_t n = static_cast<std::size_t>(cases * variants);
  r.visits.assign(n, 0.0);
  r.ms.assign(n, 0.0);
  r.decisions.assign(n, 0.0);
  ThreadPool pool(threads);
  pool.parallel_for(cases, [&](int b, int e) {
    Env env(cfg, cat);
    env.set_recording(false);
    auto choose = make();
    for (int c = b; c < e; ++c)
      for (int v = 0; v < variants; ++v)
        for (int t = 0; t < trials; ++t) {
          env.reset(test_scenario_seed(first + c), test_hazard_seed(first + c, t));
          const std::size_t at = static_cast<std::size_t>(variants * c + v);
          while (!env.done()) {
            const auto t0 = std::chrono::steady_clock::now();
            const int a = choose(env, v);
            r.ms[at] +=
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            r.decisions[at] += 1.0;
            (void)env.step(a);
          }
          r.visits[at] += env.visited_count() / static_cast<double>(trials);
        }
  });
  return r;
}

}  // namespace kessler::records
