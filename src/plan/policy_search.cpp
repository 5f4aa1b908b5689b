#include "kessler/plan/policy_search.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace kessler {

namespace {
std::shared_ptr<const MlpPolicy> with_value(std::shared_ptr<const MlpPolicy> policy,
                                            const std::string& strategy, const std::string& source) {
  if (!policy) throw PolicyError(fmt::format("{} needs a trained policy (--policy FILE)", strategy));
  if (!policy->has_value())
    throw PolicyError(
        fmt::format("{}: {} needs a policy with a value network; this one has none "
                    "(value_target \"none\")",
                    source, strategy));
  return policy;
}
}  // namespace

PolicyEvaluator::PolicyEvaluator(std::shared_ptr<const MlpPolicy> policy, const MctsConfig& c,
                                 double value_mix)
    : m_policy(std::move(policy)),
      m_mix(value_mix),
      m_completion(c.rl_rollout != "greedy"),
      m_best_of_two(c.rl_rollout == "best"),
      m_rollout(c) {
  if (!m_policy) throw PolicyError("PolicyEvaluator needs a policy");
  if (c.rl_rollout != "greedy" && c.rl_rollout != "policy" && c.rl_rollout != "best")
    throw std::invalid_argument(
        fmt::format("[mcts] rl_rollout: '{}' is not one of: greedy, policy, best", c.rl_rollout));
  if (!m_policy->has_value()) throw PolicyError("PolicyEvaluator: the policy has no value network");
  if (!(m_mix >= 0.0 && m_mix <= 1.0))
    throw std::invalid_argument(fmt::format("value mix {} outside [0, 1]", m_mix));
  m_obs.resize(m_policy->info().obs_size);
  m_logits.resize(m_policy->info().n_actions);
}

double clamped_network_value(const Env& env, const MlpPolicy& policy, std::vector<float>& obs) {
  if (env.done()) return 0.0;
  env.observe(obs.data(), policy.observation());
  const double v = policy.value(obs.data());
  const double cap = std::max(0.0, env.config().reward.visit) * (env.n_debris() - env.visited_count());
  return std::isfinite(v) ? std::clamp(v, 0.0, cap) : 0.0;
}

double PolicyEvaluator::value(const Env& env, Rng& rng) {
  if (env.done() || !any_affordable(env)) return 0.0;
  const double net = m_mix < 1.0 ? network_value(env) : 0.0;
  const double roll = m_mix <= 0.0 ? 0.0 : m_completion ? completion(env) : m_rollout.value(env, rng);
  return (1.0 - m_mix) * net + m_mix * roll;
}

double PolicyEvaluator::completion(const Env& env) {
  Env x = env;
  x.set_recording(false);
  x.disable_hazards();
  if (!m_best_of_two) return policy_rollout(x, *m_policy, m_obs, m_logits, std::numeric_limits<int>::max());
  Env y = x;
  const double by_policy = policy_rollout(x, *m_policy, m_obs, m_logits, std::numeric_limits<int>::max());
  return std::max(by_policy, greedy_rollout(y, std::numeric_limits<int>::max()).reward);
}

bool PolicyEvaluator::prior(const Env& env, std::span<const int> actions, std::span<double> out) {
  env.observe(m_obs.data(), m_policy->observation());
  m_policy->logits(m_obs.data(), m_logits.data());
  float top = -std::numeric_limits<float>::infinity();
  for (int a : actions) top = std::max(top, m_logits[a]);
  double sum = 0.0;
  for (std::size_t q = 0; q < actions.size(); ++q)
    sum += out[q] = std::exp(static_cast<double>(m_logits[actions[q]] - top));
  if (!(sum > 0.0) || !std::isfinite(sum)) return false;  // a degenerate network: plain UCT
  for (std::size_t q = 0; q < actions.size(); ++q) out[q] /= sum;
  return true;
}

MctsParams rl_mcts_params(const MctsConfig& c) {
  MctsParams p = c;
  p.simulations = c.rl_simulations;
  p.widening = c.rl_widening;
  p.c_uct = c.rl_c_uct;
  return p;
}

std::unique_ptr<Mcts> make_rl_mcts(std::shared_ptr<const MlpPolicy> policy, const MctsConfig& c,
                                   const std::string& source) {
  policy = with_value(std::move(policy), "rl-mcts", source);
  auto m =
      std::make_unique<Mcts>(rl_mcts_params(c), std::make_unique<PolicyEvaluator>(policy, c, c.rl_value_mix));
  m->set_name("rl-mcts");
  return m;
}

PolicyRollout::PolicyRollout(std::shared_ptr<const MlpPolicy> policy, const RolloutConfig& c)
    : m_policy(std::move(policy)), m_c(c), m_own(m_policy, RlRole::all), m_completion(m_policy, RlRole::all) {
  if (c.hazard_seeds < 1 || c.top < 1 || !(c.margin >= 0.0))
    throw std::invalid_argument(
        fmt::format("rl-rollout: hazard_seeds {} and top {} must be >= 1, margin {} >= 0", c.hazard_seeds,
                    c.top, c.margin));
}

void PolicyRollout::begin_episode(std::uint64_t seed) {
  m_seed = seed;
  m_moves = 0;
  m_own.begin_episode(seed);
}

bool ends_mission_at_once(const Env& env, int a) {
  if (!env.affordable(a)) return true;
  if (!env.any_hazard()) return false;
  Env x = env;  // a flight through a pending zone is known before it is flown
  x.set_recording(false);
  x.disable_hazards();  // no new draw: the real future ones stay unseen
  (void)x.step(a);
  return x.done() && x.reason() == Reason::collision;
}

int PolicyRollout::safe_choice(const Env& env) {
  const std::vector<float>& logits = m_own.last_logits();  // m_own chose at this state
  std::vector<int> order;
  for (int a = 0; a < env.n_actions(); ++a)
    if (env.valid(a)) order.push_back(a);
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) { return logits[x] > logits[y]; });
  for (int a : order)
    if (!ends_mission_at_once(env, a)) return a;
  return -1;
}

int PolicyRollout::choose(const Env& env) {
  const int own = m_own.choose(env);
  // the streams are the decision's: every choose is followed by one step of the episode
  const std::uint64_t streams = derive_seed(m_seed, static_cast<std::uint64_t>(env.steps()));
  const bool pending = ca_decision_pending(env);
  int own_ends = -1;  // ends_mission_at_once(env, own), computed once when needed
  auto own_ends_mission = [&] {
    if (own_ends < 0) own_ends = ends_mission_at_once(env, own) ? 1 : 0;
    return own_ends == 1;
  };
  // the policy would end the mission at once: its best choice that does not, if there is one
  auto fall_back = [&] {
    const int safe = safe_choice(env);
    if (safe < 0) return own;
    ++m_moves;
    return safe;
  };
  if (pending && !m_c.detours) return own_ends_mission() ? fall_back() : own;
  completion_values(env, m_policy.get(), m_q);
  std::vector<int> valued = top_completion_actions(m_q, m_c.top);
  std::fill(m_q.begin(), m_q.end(), -std::numeric_limits<double>::infinity());
  if (pending)  // the detours join them, on the same streams
    for (int a = env.actions().first_ca(); a < env.n_actions(); ++a)
      if (env.valid(a) && env.affordable(a)) valued.push_back(a);
  for (int a : valued) {
    // a flight into the pending zone is never played for its value: a collision ends the mission
    // with the visits made, which a completion values like any other ending
    if (pending) {
      const bool ends = a == own ? own_ends_mission() : ends_mission_at_once(env, a);
      if (ends) continue;
    }
    m_q[a] = hazard_completion_value(env, a, m_completion, m_c.hazard_seeds, streams);
  }
  int best = -1;
  for (int a = 0; a < static_cast<int>(m_q.size()); ++a)
    if (std::isfinite(m_q[a]) && (best < 0 || m_q[a] > m_q[best])) best = a;
  if (best < 0) return pending && own_ends_mission() ? fall_back() : own;
  if (best == own) return own;
  // an own choice that ends the mission (it is not valued) does worse than any valued action
  if (std::isfinite(m_q[own]) ? m_q[best] - m_q[own] < m_c.margin : !own_ends_mission()) return own;
  ++m_moves;
  return best;
}

PolicyLookahead::PolicyLookahead(std::shared_ptr<const MlpPolicy> policy, const LookaheadConfig& c,
                                 const std::string& source)
    : m_policy(with_value(std::move(policy), "rl-lookahead", source)),
      m_c(c),
      m_own(m_policy, RlRole::all),
      m_obs(static_cast<std::size_t>(m_policy->info().obs_size)),
      m_logits(static_cast<std::size_t>(m_policy->info().n_actions)) {
  if (c.top < 0 || c.depth < 1 || !(c.margin >= 0.0))
    throw std::invalid_argument(fmt::format(
        "rl-lookahead: top {} must be >= 0, depth {} >= 1, margin {} >= 0", c.top, c.depth, c.margin));
}

void PolicyLookahead::begin_episode(std::uint64_t seed) {
  m_moves = 0;
  m_reused = 0;
  forget();
  m_own.begin_episode(seed);
}

double PolicyLookahead::action_value(const Env& env, int a) {
  std::vector<WindowStep> steps;
  std::optional<Env> end;
  return fly(env, a, steps, end);
}

PolicyLookahead::StateKey PolicyLookahead::key(const Env& env) {
  StateKey k;
  k.time = env.time();
  k.fuel = env.fuel();
  k.steps = env.steps();
  k.visited = env.visited_count();
  k.location = env.location();
  k.pending = env.pending_hazards().size();
  k.hazard_seed = env.hazard_seed();
  k.eligible = env.refuel_eligible();
  k.done = env.done();
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a over the visited flags
  for (int j = 0; j < env.n_debris(); ++j) h = (h ^ (env.visited(j) ? 1U : 0U)) * 1099511628211ULL;
  k.visited_hash = h;
  return k;
}

// The real step from the state the window was flown from differs from the hazard-free copy's only
// where it draws a hazard (Env::step: the Visit is then not flown, and a zone is pending). Where
// the step played the window's action (the own choice or the best other) and drew none, the real
// state is the copy's after that step, so the completion from it is the window's, moved on by one
// step: the same steps, the same sums. It is taken where the new own choice is its next action.
bool PolicyLookahead::reuse_window(const Env& env, int own, double& q) {
  if (!m_c.reuse || m_window.size() < 2 || !m_end || m_window[1].action != own ||
      !(key(env) == m_window[0].after))
    return false;
  m_window.erase(m_window.begin());
  if (m_window.size() == 1 && m_end->done()) {  // the mission ends with the own choice's step
    q = m_end->reason() == Reason::collision ? -std::numeric_limits<double>::infinity() : m_window[0].reward;
    forget();
    return true;
  }
  (void)policy_rollout(*m_end, *m_policy, m_obs, m_logits, m_c.depth - static_cast<int>(m_window.size()),
                       [this](int a, double r, const Env& e) {
                         m_window.push_back({a, r, key(e)});
                       });
  q = window_value(m_window, *m_end);
  return true;
}

double PolicyLookahead::window_value(const std::vector<WindowStep>& steps, const Env& end) {
  double rest = 0.0;  // summed in policy_rollout's order, as a fresh flight's return
  for (std::size_t s = 1; s < steps.size(); ++s) rest += steps[s].reward;
  double ret = steps[0].reward;
  ret += rest;
  return end.done() || !any_affordable(end) ? ret : ret + clamped_network_value(end, *m_policy, m_obs);
}

double PolicyLookahead::fly(const Env& env, int a, std::vector<WindowStep>& steps, std::optional<Env>& end) {
  steps.clear();
  end.reset();
  Env x = env;
  x.set_recording(false);
  x.disable_hazards();  // no new draw: the real future ones stay unseen
  const double first = x.step(a).reward;
  if (x.done()) return x.reason() == Reason::collision ? -std::numeric_limits<double>::infinity() : first;
  steps.push_back({a, first, key(x)});
  if (m_c.depth > 1)
    (void)policy_rollout(x, *m_policy, m_obs, m_logits, m_c.depth - 1,
                         [&steps](int b, double r, const Env& e) {
                           steps.push_back({b, r, key(e)});
                         });
  end = std::move(x);
  return window_value(steps, *end);
}

double PolicyLookahead::own_value(const Env& env, int own) {
  double q = 0.0;
  if (reuse_window(env, own, q)) {
    ++m_reused;
    return q;
  }
  return fly(env, own, m_window, m_end);
}

void PolicyLookahead::forget() {
  m_window.clear();
  m_end.reset();
}

int PolicyLookahead::choose(const Env& env) {
  const int own = m_own.choose(env);
  const bool fits = env.affordable(own);
  if (m_c.top == 0 && fits) {  // nothing else to value
    m_q_own = std::numeric_limits<double>::quiet_NaN();
    return own;
  }
  const std::vector<float>& logits = m_own.last_logits();
  m_order.clear();
  for (int a = 0; a < env.n_actions(); ++a)
    if (a != own && env.valid(a) && env.affordable(a)) m_order.push_back(a);
  std::stable_sort(m_order.begin(), m_order.end(), [&](int x, int y) { return logits[x] > logits[y]; });
  if (m_order.size() > static_cast<std::size_t>(m_c.top)) m_order.resize(static_cast<std::size_t>(m_c.top));
  if (fits) {
    m_q_own = own_value(env, own);
  } else {
    m_q_own = -std::numeric_limits<double>::infinity();
    forget();
  }
  int best = -1;
  double q_best = -std::numeric_limits<double>::infinity();
  for (int a : m_order) {
    const double q = fly(env, a, m_try, m_try_end);
    if (q > q_best) {
      best = a, q_best = q;
      std::swap(m_try, m_best);
      std::swap(m_try_end, m_best_end);
    }
  }
  if (best < 0) return own;
  if (std::isfinite(m_q_own) && q_best - m_q_own < m_c.margin) return own;
  ++m_moves;
  // the episode flies the best other action: its completion is the one the next decision may take
  std::swap(m_window, m_best);
  std::swap(m_end, m_best_end);
  return best;
}

}  // namespace kessler
