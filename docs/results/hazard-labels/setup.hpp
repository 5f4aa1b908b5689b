#pragma once
// Shared by the measuring programs here: the usage check, and the `tanker` preset, its catalogue and
// the policy file named first on the command line; rl-rl's masked argmax.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/policy.hpp"

namespace kessler::records {

struct TankerSetup {
  Config cfg;
  std::shared_ptr<const Catalogue> cat;
  std::shared_ptr<const MlpPolicy> pol;
};

// With fewer than `args` arguments after the program's name, prints the usage line and exits
// with status 2; else the `tanker` preset, its catalogue and the policy file argv[1].
inline TankerSetup tanker_setup(int argc, char** argv, int args, const char* usage) {
  if (argc < args + 1) {
    std::fprintf(stderr, "usage: %s\n", usage);
    std::exit(2);
  }
  TankerSetup s{preset("tanker"), nullptr, nullptr};
  s.cat = load_catalogue(s.cfg);
  s.pol = std::make_shared<const MlpPolicy>(MlpPolicy::load(argv[1]));
  return s;
}

// The valid action of the largest logit, the first of equal ones: rl-rl's choice.
inline int masked_argmax(const Env& env, const std::vector<float>& lg) {
  const auto& m = env.action_mask();
  int best = -1;
  for (int a = 0; a < env.n_actions(); ++a)
    if (m[a] && (best < 0 || lg[a] > lg[best])) best = a;
  return best;
}

}  // namespace kessler::records
