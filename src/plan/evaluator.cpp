#include "kessler/plan/evaluator.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "kessler/plan/planner.hpp"

namespace kessler {

std::vector<int> affordable_actions(const Env& env) {
  std::vector<int> out;
  if (env.done()) return out;
  const auto& m = env.action_mask();
  for (int a = 0; a < env.n_actions(); ++a)
    if (m[a] && env.affordable(a)) out.push_back(a);
  return out;
}

bool any_affordable(const Env& env) {
  if (env.done()) return false;
  const auto& m = env.action_mask();
  for (int a = 0; a < env.n_actions(); ++a)
    if (m[a] && env.affordable(a)) return true;
  return false;
}

RolloutResult greedy_rollout(Env& env, int max_steps) {
  GreedySequence greedy;
  GreedyCA greedy_ca;
  RolloutResult r;
  for (int d = 0; d < max_steps && !env.done(); ++d) {
    const int a = ca_decision_pending(env) ? greedy_ca.choose(env) : greedy.choose(env);
    if (!env.affordable(a)) {
      r.stuck = true;
      break;
    }
    r.reward += env.step(a).reward;
  }
  return r;
}

double heuristic_value(const Env& env) {
  if (env.done()) return 0.0;
  const Config& c = env.config();
  const double t_left = c.t_max() - env.time();
  // the cheapest few direct transfers set the pace
  constexpr int K = 5;
  struct Leg {
    double dv, duration;
    int j;
  };
  std::vector<Leg> legs;
  legs.reserve(env.n_debris());
  for (int j = 0; j < env.n_debris(); ++j) {
    if (env.visited(j)) continue;
    const TransferCost x = env.transfer_cost(j);
    if (std::isfinite(x.dv)) legs.push_back({x.dv, x.duration, j});
  }
  if (legs.empty()) return 0.0;
  const int k = std::min<int>(K, static_cast<int>(legs.size()));
  std::partial_sort(legs.begin(), legs.begin() + k, legs.end(),
                    [](const Leg& a, const Leg& b) { return a.dv < b.dv; });
  double dv = 0.0, dur = 0.0;
  for (int q = 0; q < k; ++q) {
    dv += legs[q].dv;
    dur += legs[q].duration;
  }
  dv = std::max(dv / k, 1e-6);
  dur = std::max(dur / k, 1.0);
  const bool any_now = legs.front().dv <= env.fuel() && legs.front().duration <= t_left;
  // a refuel: the tanker's service, or a round trip to the nearest depot from a debris orbit
  const double service = c.depot.service_time_h * 3600.0;
  const double back =
      env.tanker() ? 0.0 : env.depot_dv_after(legs.front().j, env.time() + legs.front().duration);
  const bool can_refuel_now = env.refuel_eligible() && env.affordable(env.actions().refuel());
  if (!any_now && !can_refuel_now) return 0.0;
  // visits on this tank: keep the way back to a refuel when one is reachable
  const double reserve = std::isfinite(back) && back < c.dv_max() ? back : 0.0;
  double visits = std::max(0.0, (env.fuel() - reserve) / dv);
  if (!any_now) visits = 0.0;
  visits = std::min(visits, t_left / dur);
  double time_left = t_left - visits * dur;
  // each later tank: (tank - round trip) / dv visits in (those visits + service + the trip's time)
  const double per_tank = std::isfinite(back) ? std::max(0.0, (c.dv_max() - 2.0 * back) / dv) : 0.0;
  if (per_tank > 0.0 && time_left > 0.0) {
    const double cycle = per_tank * dur + service + (env.tanker() ? 0.0 : 2.0 * dur);
    visits += per_tank * time_left / cycle;
  }
  const double unvisited = env.n_debris() - env.visited_count();
  return c.reward.visit * std::min(visits, unvisited);
}

void CostPrior::operator()(const Env& env, std::span<const int> actions, std::span<double> out,
                           int greedy_choice) const {
  const double lambda = env.config().lambda();
  const ActionSpace s = env.actions();
  double wmax = 0.0, wmin = std::numeric_limits<double>::infinity();
  int refuel_at = -1;
  for (std::size_t q = 0; q < actions.size(); ++q) {
    if (s.is_refuel(actions[q])) {
      refuel_at = static_cast<int>(q);
      continue;
    }
    const TransferCost x = env.action_cost(actions[q]);
    out[q] = std::exp(-(x.dv + lambda * x.duration) / m_scale);
    wmax = std::max(wmax, out[q]);
    wmin = std::min(wmin, out[q]);
  }
  if (refuel_at >= 0) {
    if (actions.size() == 1) out[refuel_at] = 1.0;
    else {
      // greedy's refuel rule decides whether refuelling looks like the best or the least move
      if (greedy_choice < 0) greedy_choice = GreedySequence().choose(env);
      out[refuel_at] = greedy_choice == s.refuel() ? wmax : wmin;
    }
  }
  double sum = 0.0;
  for (std::size_t q = 0; q < actions.size(); ++q) sum += out[q];
  for (std::size_t q = 0; q < actions.size(); ++q) out[q] = sum > 0.0 ? out[q] / sum : 1.0 / actions.size();
}

RolloutEvaluator::RolloutEvaluator(const MctsConfig& c)
    : m_depth(c.evaluator == "heuristic" ? 0 : c.rollout_depth),
      m_greedy(c.rollout_policy == "greedy"),
      m_use_prior(c.prior == "cost"),
      m_prior(c.prior_scale_kms) {}

double RolloutEvaluator::value(const Env& start, Rng& rng) {
  if (start.done()) return 0.0;
  if (m_depth == 0) return heuristic_value(start);
  Env env = start;
  env.set_recording(false);
  double ret = 0.0;
  if (m_greedy) {
    const RolloutResult r = greedy_rollout(env, m_depth);
    if (r.stuck) return r.reward;  // nothing affordable to greedy: nothing more gained
    ret = r.reward;
  } else {
    for (int d = 0; d < m_depth && !env.done(); ++d) {
      m_scratch = affordable_actions(env);
      if (m_scratch.empty()) return ret;  // nothing affordable: the episode ends with nothing more gained
      ret += env.step(m_scratch[rng.below(m_scratch.size())]).reward;
    }
  }
  if (env.done()) return ret;
  // Stopped at the depth limit: the rest at the pace the rollout kept (visits per hour, its
  // refuels included), over the time left, when anything is still affordable.
  const int visits = env.visited_count() - start.visited_count();
  const double spent = env.time() - start.time();
  if (visits <= 0 || spent <= 0.0) return ret + heuristic_value(env);
  if (!any_affordable(env)) return ret;
  const double t_left = env.config().t_max() - env.time();
  const double unvisited = env.n_debris() - env.visited_count();
  return ret + env.config().reward.visit * std::min(unvisited, visits * t_left / spent);
}

bool RolloutEvaluator::prior(const Env& env, std::span<const int> actions, std::span<double> out) {
  if (!m_use_prior) return false;
  m_prior(env, actions, out);
  return true;
}

std::unique_ptr<Evaluator> make_evaluator(const MctsConfig& c) {
  if (c.evaluator != "rollout" && c.evaluator != "heuristic")
    throw std::invalid_argument(
        fmt::format("[mcts] evaluator: '{}' is not one of: rollout, heuristic", c.evaluator));
  if (c.rollout_policy != "greedy" && c.rollout_policy != "random")
    throw std::invalid_argument(
        fmt::format("[mcts] rollout_policy: '{}' is not one of: greedy, random", c.rollout_policy));
  if (c.prior != "none" && c.prior != "cost")
    throw std::invalid_argument(fmt::format("[mcts] prior: '{}' is not one of: none, cost", c.prior));
  return std::make_unique<RolloutEvaluator>(c);
}

}  // namespace kessler
