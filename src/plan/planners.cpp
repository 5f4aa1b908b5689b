#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "kessler/plan/planner.hpp"

namespace kessler {

bool ca_decision_pending(const Env& env) {
  const auto& m = env.action_mask();
  for (int a = env.actions().first_ca(); a < env.n_actions(); ++a)
    if (m[a]) return true;
  return false;
}

int first_valid(const Env& env) {
  const auto& m = env.action_mask();
  for (int a = 0; a < env.n_actions(); ++a)
    if (m[a]) return a;
  return 0;
}

int GreedySequence::choose(const Env& env) {
  const int n = env.n_debris();
  const auto& m = env.action_mask();
  int best = -1;
  double best_dv = std::numeric_limits<double>::infinity(), best_dur = 0.0;
  for (int j = 0; j < n; ++j) {
    if (!m[j]) continue;
    const TransferCost c = env.transfer_cost(j);
    if (c.dv < best_dv) {
      best_dv = c.dv;
      best_dur = c.duration;
      best = j;
    }
  }
  const int refuel_action = env.actions().refuel();
  if (m[refuel_action]) {
    bool refuel = best < 0;
    if (!refuel) {
      // dv from the chosen target to the nearest depot, on arrival
      refuel = best_dv + env.depot_dv_after(best, env.time() + best_dur) > env.fuel();
    }
    if (refuel && env.action_cost(refuel_action).dv <= env.fuel()) return refuel_action;
  }
  return best >= 0 ? best : first_valid(env);
}

int GreedyCA::choose(const Env& env) {
  const auto& m = env.action_mask();
  int best = -1;
  double best_dur = std::numeric_limits<double>::infinity();
  for (int a = env.actions().first_ca(); a < env.n_actions(); ++a) {
    if (!m[a]) continue;
    const double dur = env.action_cost(a).duration;
    if (dur < best_dur) {
      best_dur = dur;
      best = a;
    }
  }
  return best >= 0 ? best : first_valid(env);
}

int RandomPlanner::choose(const Env& env) {
  const auto& m = env.action_mask();
  const int nv = static_cast<int>(std::count(m.begin(), m.end(), 1));
  int pick = static_cast<int>(m_rng.below(static_cast<std::uint64_t>(std::max(1, nv))));
  for (int a = 0; a < env.n_actions(); ++a)
    if (m[a] && pick-- == 0) return a;
  return 0;
}

void Mode::begin_episode(std::uint64_t seed) {
  m_seq->begin_episode(seed);
  m_ca->begin_episode(derive_seed(seed, Stream::ca_planner));
}

int Mode::choose(const Env& env) { return ca_decision_pending(env) ? m_ca->choose(env) : m_seq->choose(env); }

}  // namespace kessler
