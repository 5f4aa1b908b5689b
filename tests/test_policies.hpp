#pragma once
// Seeded random weights for the policies the planner tests build by hand (test_policy.cpp,
// test_policy_search.cpp).
#include <cstdint>

#include "kessler/plan/policy.hpp"
#include "kessler/util/rng.hpp"

namespace kessler_test {
// Every weight of p's policy and value layers uniform in +-0.3, every bias in +-0.1, drawn in
// layer order from Rng(seed); with `statistics`, then the observation means in +-0.2 and the
// variances in [0.1, 2].
inline void randomize(kessler::MlpPolicy& p, std::uint64_t seed, bool statistics = false) {
  kessler::Rng r(seed);
  auto fill = [&](auto& m, double s) {
    m = m.unaryExpr([&](float) { return static_cast<float>(r.uniform(-s, s)); });
  };
  for (auto* net : {&p.policy_layers(), &p.value_layers()})
    for (auto& l : *net) {
      fill(l.w, 0.3);
      fill(l.b, 0.1);
    }
  if (statistics) {
    fill(p.obs_mean(), 0.2);
    p.obs_var() = p.obs_var().unaryExpr([&](float) { return static_cast<float>(r.uniform(0.1, 2.0)); });
  }
}
}  // namespace kessler_test
