// The search planners: MCTS on a pluggable leaf evaluator, and beam search with state merging.
#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>
#include <vector>

#include "kessler/plan/episode.hpp"
#include "kessler/plan/evaluator.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/util/io.hpp"
#include "kessler/util/rng.hpp"

namespace kessler {

// ---- MCTS ----

struct Mcts::Edge {
  int action = -1;
  double prior = 0.0;
  int visits = 0;
  double value = 0.0;              // sum of the rewards to come through this edge
  int executed = -1, hazard = -1;  // child nodes per chance outcome (-1: not yet)
};

struct Mcts::Node {
  std::vector<Edge> edges;
  int visits = 0;
  bool has_prior = false;
};

Mcts::Mcts(MctsParams p) : Mcts(p, make_evaluator(p)) {}
Mcts::Mcts(MctsParams p, std::unique_ptr<Evaluator> evaluator)
    : m_p(std::move(p)), m_eval(std::move(evaluator)) {}
Mcts::~Mcts() = default;

void Mcts::begin_episode(std::uint64_t seed) {
  m_rng.reseed(derive_seed(seed, Stream::search));
  m_nodes.clear();
  m_last_node = m_last_edge = m_last_steps = -1;
  m_reused = 0;
}

int Mcts::new_node(const Env& env) {
  Node nd;
  m_actions = affordable_actions(env);
  const bool by_prior = m_eval->orders_edges();
  // order: greedy's choice, then Refuel, then the others by the cost prior's weight
  if (m_actions.size() > 1 && !by_prior) {
    m_prior.assign(m_actions.size(), 0.0);
    const bool ca = ca_decision_pending(env);
    const int first = ca ? GreedyCA().choose(env) : GreedySequence().choose(env);
    CostPrior(m_p.prior_scale_kms)(env, m_actions, m_prior, ca ? -1 : first);
    const int refuel = env.actions().refuel();
    std::vector<std::pair<double, int>> key(m_actions.size());
    for (std::size_t q = 0; q < m_actions.size(); ++q) {
      const int a = m_actions[q];
      key[q] = {a == first ? 3.0 : a == refuel ? 2.0 : m_prior[q], a};
    }
    std::stable_sort(key.begin(), key.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
    for (std::size_t q = 0; q < m_actions.size(); ++q) m_actions[q] = key[q].second;
  }
  nd.edges.resize(m_actions.size());
  m_prior.assign(m_actions.size(), 0.0);
  nd.has_prior = !m_actions.empty() && m_eval->prior(env, m_actions, m_prior);
  if (by_prior && nd.has_prior && m_actions.size() > 1) {
    // most likely first (ties: action order), so that widening opens the policy's choices first
    std::vector<std::size_t> order(m_actions.size());
    for (std::size_t q = 0; q < order.size(); ++q) order[q] = q;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t x, std::size_t y) { return m_prior[x] > m_prior[y]; });
    std::vector<int> a(order.size());
    std::vector<double> pr(order.size());
    for (std::size_t q = 0; q < order.size(); ++q) {
      a[q] = m_actions[order[q]];
      pr[q] = m_prior[order[q]];
    }
    m_actions = std::move(a);
    m_prior = std::move(pr);
  }
  for (std::size_t q = 0; q < m_actions.size(); ++q) {
    nd.edges[q].action = m_actions[q];
    nd.edges[q].prior = nd.has_prior ? m_prior[q] : 1.0 / m_actions.size();
  }
  m_nodes.push_back(std::move(nd));
  return static_cast<int>(m_nodes.size()) - 1;
}

int Mcts::select(const Env& env, int node) {
  const Node& nd = m_nodes[node];
  // returns normalised to [0, 1] by the range of the node's own edges (UCT's constant then means
  // the same at the root and deep in the tree, whatever the rewards still to come there)
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Edge& e : nd.edges)
    if (e.visits > 0) {
      lo = std::min(lo, e.value / e.visits);
      hi = std::max(hi, e.value / e.visits);
    }
  const double range = hi - lo;
  const double sqrt_n = std::sqrt(static_cast<double>(std::max(1, nd.visits)));
  const double log_n = std::log(static_cast<double>(std::max(1, nd.visits)));
  int best = -1;
  double best_u = -std::numeric_limits<double>::infinity();
  int untried = 0;
  const int width =
      m_p.widening > 0.0
          ? m_p.widening_base + static_cast<int>(std::pow(static_cast<double>(nd.visits), m_p.widening))
          : static_cast<int>(nd.edges.size());
  int considered = 0;
  for (int q = 0; q < static_cast<int>(nd.edges.size()) && considered < width; ++q) {
    const Edge& e = nd.edges[q];
    // open loop below a drawn hazard: the sampled zone differs, so an edge may not apply
    if (!env.affordable(e.action)) continue;
    ++considered;
    double u;
    if (e.visits == 0) {
      if (!nd.has_prior) {
        // UCT tries every edge once first, in uniformly random order (reservoir sampling)
        if (m_rng.below(static_cast<std::uint64_t>(++untried)) == 0) best = q;
        best_u = std::numeric_limits<double>::infinity();
        continue;
      }
      u = m_p.c_uct * e.prior * sqrt_n;  // PUCT: Q of an unvisited edge counts as 0
    } else {
      const double q_norm = range > 0.0 ? (e.value / e.visits - lo) / range : 0.5;
      u = nd.has_prior ? q_norm + m_p.c_uct * e.prior * sqrt_n / (1.0 + e.visits)
                       : q_norm + m_p.c_uct * std::sqrt(log_n / e.visits);
    }
    if (untried == 0 && u > best_u) {
      best_u = u;
      best = q;
    }
  }
  return best;
}

// One simulation from `node` with env in that node's state; returns the rewards to come.
double Mcts::simulate(Env& env, int node, int depth) {
  if (env.done()) return 0.0;
  const int q = select(env, node);
  if (q < 0) return 0.0;  // nothing affordable: the episode ends with nothing more gained
  const int action = m_nodes[node].edges[q].action;
  const StepResult r = env.step(action);
  const bool hazard = r.hazard;
  int child = hazard ? m_nodes[node].edges[q].hazard : m_nodes[node].edges[q].executed;
  double g = r.reward;
  if (child < 0) {
    // expand the outcome seen and value the new leaf with the evaluator
    if (!env.done()) {
      child = new_node(env);
      Edge& e = m_nodes[node].edges[q];
      (hazard ? e.hazard : e.executed) = child;
      g += m_eval->value(env, m_rng);
    }
  } else {
    g += simulate(env, child, depth + 1);
  }
  Edge& e = m_nodes[node].edges[q];
  e.visits += 1;
  e.value += g;
  m_nodes[node].visits += 1;
  return g;
}

void Mcts::played(int action) {
  if (m_last_node < 0) return;
  const auto& edges = m_nodes[m_last_node].edges;
  for (int q = 0; q < static_cast<int>(edges.size()); ++q)
    if (edges[q].action == action) {
      m_last_edge = q;
      return;
    }
  m_last_node = -1;
}

// The node for the real state: the subtree of the last action played, for the outcome observed.
int Mcts::find_root(const Env& env) {
  m_reused = 0;
  if (m_p.reuse_tree && m_last_node >= 0 && env.steps() == m_last_steps + 1) {
    const Edge& e = m_nodes[m_last_node].edges[m_last_edge];
    const ActionSpace s = env.actions();
    const int j = s.debris(e.action);
    const bool hazard_seen = s.is_visit(e.action) && env.hazard(j) != nullptr;
    const int child = hazard_seen ? e.hazard : e.executed;
    if (child >= 0) {
      m_reused = m_nodes[child].visits;
      // a reused hazard node holds edges for the zones simulated, not the one drawn: rebuild its
      // edge list for the real state, keeping the statistics of the edges that still apply
      if (hazard_seen) {
        Node fresh = std::move(m_nodes[new_node(env)]);
        m_nodes.pop_back();
        for (Edge& ne : fresh.edges)
          for (const Edge& oe : m_nodes[child].edges)
            if (oe.action == ne.action) {
              const double p = ne.prior;
              ne = oe;
              ne.prior = p;
            }
        fresh.visits = 0;
        for (const Edge& ne : fresh.edges) fresh.visits += ne.visits;
        m_reused = fresh.visits;
        m_nodes[child] = std::move(fresh);
      }
      return child;
    }
  }
  m_nodes.clear();
  return new_node(env);
}

int Mcts::choose(const Env& real) {
  const int root = find_root(real);
  m_root_visits.clear();
  if (m_nodes[root].edges.empty()) {
    m_last_node = -1;
    GreedySequence g;  // nothing affordable: any choice ends the episode
    return g.choose(real);
  }
  Env env = real;
  for (int sim = 0; sim < m_p.simulations; ++sim) {
    if (sim > 0) env = real;
    env.set_recording(false);
    env.reseed_hazards(m_rng.next());
    (void)simulate(env, root, 0);
  }
  const Node& nd = m_nodes[root];
  int best = 0;
  for (int q = 1; q < static_cast<int>(nd.edges.size()); ++q) {
    const Edge& a = nd.edges[q];
    const Edge& b = nd.edges[best];
    if (a.visits > b.visits ||
        (a.visits == b.visits && a.visits > 0 && a.value / a.visits > b.value / b.visits))
      best = q;
  }
  for (const Edge& e : nd.edges) m_root_visits.emplace_back(e.action, e.visits);
  if (real.steps() < m_explore_steps && nd.visits > 0) {
    // self-play: an edge with probability proportional to its visits
    std::uint64_t u = m_rng.below(static_cast<std::uint64_t>(nd.visits));
    for (int q = 0; q < static_cast<int>(nd.edges.size()); ++q) {
      const auto v = static_cast<std::uint64_t>(nd.edges[q].visits);
      if (u < v) {
        best = q;
        break;
      }
      u -= v;
    }
  }
  m_last_node = root;
  m_last_edge = best;
  m_last_steps = real.steps();
  return nd.edges[best].action;
}

// ---- beam search ----

double BeamSearch::score(const Env& env) const {
  const double depot_dv = env.nearest_depot().cost.dv;
  const double stranded = depot_dv > env.fuel() ? m_p.stranded_penalty : 0.0;
  const double t_left = 1.0 - env.time() / env.config().t_max();
  return m_p.visit_weight * env.visited_count() + m_p.fuel_weight * env.fuel_fraction() +
         m_p.time_weight * t_left - stranded;
}

namespace {
struct BeamState {
  Env env;
  int first = -1;
  double score = 0.0;
};

std::uint64_t situation_key(const Env& env) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (int j = 0; j < env.n_debris(); ++j) {
    const std::uint8_t v = env.visited(j);
    h = fnv1a64(&v, 1, h);
  }
  const int where = env.location();
  const std::uint8_t elig = env.refuel_eligible();
  h = fnv1a64(&where, sizeof where, h);
  return fnv1a64(&elig, 1, h);
}

bool same_situation(const Env& a, const Env& b) {
  if (a.location() != b.location() || a.refuel_eligible() != b.refuel_eligible()) return false;
  for (int j = 0; j < a.n_debris(); ++j)
    if (a.visited(j) != b.visited(j)) return false;
  return true;
}

// a replaces b when it has at least as much fuel and time left and more of one, or, when neither
// dominates, more fuel plus time fractions left
bool better_resources(const Env& a, const Env& b) {
  const double fa = a.fuel_fraction(), fb = b.fuel_fraction();
  const double ta = -a.time() / a.config().t_max(), tb = -b.time() / b.config().t_max();
  if (fa >= fb && ta >= tb) return fa > fb || ta > tb;
  if (fa <= fb && ta <= tb) return false;
  return fa + ta > fb + tb;
}
}  // namespace

BeamSearch::BeamSearch(BeamParams p, std::shared_ptr<const MlpPolicy> completion)
    : m_p(std::move(p)), m_policy(std::move(completion)) {
  if (!m_policy) throw PolicyError("rl-beam needs a trained policy (--policy FILE)");
  m_obs.resize(m_policy->info().obs_size);
  m_logits.resize(m_policy->info().n_actions);
}

double policy_rollout(Env& env, const MlpPolicy& policy, std::vector<float>& obs, std::vector<float>& logits,
                      int max_steps) {
  return policy_rollout(env, policy, obs, logits, max_steps, nullptr);
}

double policy_rollout(Env& env, const MlpPolicy& policy, std::vector<float>& obs, std::vector<float>& logits,
                      int max_steps, const std::function<void(int, double, const Env&)>& on_step) {
  const int refuel = env.actions().refuel();
  double ret = 0.0;
  for (int s = 0; s < max_steps && !env.done(); ++s) {
    env.observe(obs.data(), policy.observation());
    policy.logits(obs.data(), logits.data());
    const auto& m = env.action_mask();
    int best = -1;
    for (int a = 0; a <= refuel; ++a)
      if (m[a] && env.affordable(a) && (best < 0 || logits[a] > logits[best])) best = a;
    if (best < 0) return ret;
    const double r = env.step(best).reward;
    ret += r;
    if (on_step) on_step(best, r, env);
  }
  return ret;
}

void completion_values(const Env& root, const MlpPolicy* policy, std::vector<double>& q) {
  q.assign(root.n_actions(), -std::numeric_limits<double>::infinity());
  if (root.done()) return;
  Env base = root;
  base.set_recording(false);
  base.disable_hazards();
  std::vector<float> obs, logits;
  if (policy) {
    obs.resize(policy->info().obs_size);
    logits.resize(policy->info().n_actions);
  }
  const auto& m = base.action_mask();
  for (int a = 0; a <= base.actions().refuel(); ++a) {
    if (!m[a] || !base.affordable(a)) continue;
    Env x = base;
    (void)x.step(a);
    if (policy) policy_rollout(x, *policy, obs, logits, std::numeric_limits<int>::max());
    else (void)greedy_rollout(x, std::numeric_limits<int>::max());
    q[a] = x.visited_count();
  }
}

void hazard_completion_values(const Env& root, const MlpPolicy* policy, Planner& completion, int seeds,
                              int top, std::uint64_t seed, std::vector<double>& q) {
  if (seeds < 1 || top < 1)
    throw std::invalid_argument(
        fmt::format("hazard_completion_values: seeds {} and top {} must be >= 1", seeds, top));
  completion_values(root, policy, q);
  const std::vector<int> ranked = top_completion_actions(q, top);
  std::fill(q.begin(), q.end(), -std::numeric_limits<double>::infinity());
  for (int a : ranked) q[a] = hazard_completion_value(root, a, completion, seeds, seed);
}

std::vector<int> top_completion_actions(const std::vector<double>& q, int top) {
  std::vector<int> ranked;
  for (int a = 0; a < static_cast<int>(q.size()); ++a)
    if (std::isfinite(q[a])) ranked.push_back(a);
  std::stable_sort(ranked.begin(), ranked.end(), [&](int x, int y) { return q[x] > q[y]; });
  if (static_cast<int>(ranked.size()) > std::max(top, 0))
    ranked.resize(static_cast<std::size_t>(std::max(top, 0)));
  return ranked;
}

double hazard_completion_value(const Env& root, int action, Planner& completion, int seeds,
                               std::uint64_t seed) {
  if (seeds < 1)
    throw std::invalid_argument(fmt::format("hazard_completion_value: seeds {} must be >= 1", seeds));
  double sum = 0.0;
  for (int r = 0; r < seeds; ++r) {
    const std::uint64_t stream = derive_seed(seed, static_cast<std::uint64_t>(r));
    Env x = root;
    x.set_recording(false);
    x.reseed_hazards(stream);
    (void)x.step(action);
    (void)play_episode(x, completion, stream);
    sum += x.visited_count();
  }
  return sum / seeds;
}

int BeamSearch::choose(const Env& root) {
  if (m_policy) m_policy->check_fits(root);
  std::vector<BeamState> beam;
  beam.push_back({root, -1, 0.0});
  beam.front().env.set_recording(false);
  beam.front().env.disable_hazards();
  const int refuel = root.actions().refuel();
  for (int level = 0; level < m_p.depth; ++level) {
    std::vector<BeamState> next;
    std::unordered_multimap<std::uint64_t, int> seen;
    auto offer = [&](BeamState&& c) {
      const std::uint64_t key = situation_key(c.env);
      auto [lo, hi] = seen.equal_range(key);
      for (auto it = lo; it != hi; ++it) {
        BeamState& old = next[it->second];
        if (!same_situation(old.env, c.env)) continue;
        if (better_resources(c.env, old.env)) old = std::move(c);
        return;
      }
      seen.emplace(key, static_cast<int>(next.size()));
      next.push_back(std::move(c));
    };
    bool expanded = false;
    // Visit and Refuel (the model has no hazards); rl-beam also weighs the root's pending detours
    const int last = m_policy && level == 0 ? root.n_actions() - 1 : refuel;
    for (const BeamState& b : beam) {
      const auto& m = b.env.action_mask();
      bool any = false;
      for (int a = 0; a <= last && !b.env.done(); ++a) {
        if (!m[a] || !b.env.affordable(a)) continue;
        BeamState c{b.env, b.first < 0 ? a : b.first, 0.0};
        (void)c.env.step(a);
        offer(std::move(c));
        any = expanded = true;
      }
      // a finished episode competes on unchanged; a state with nothing affordable left is dropped
      if (!any && b.env.done()) offer(BeamState(b));
    }
    if (!expanded) break;  // the deepest level is the last one that had a successor
    for (BeamState& c : next) c.score = score(c.env);
    const int keep = std::min<int>(m_p.width, static_cast<int>(next.size()));
    std::partial_sort(next.begin(), next.begin() + keep, next.end(),
                      [](const BeamState& a, const BeamState& b) { return a.score > b.score; });
    next.erase(next.begin() + keep, next.end());
    beam = std::move(next);
  }
  if (m_policy || m_p.completion == "greedy") {
    // rank the deepest level by the visits a greedy (or the policy's) completion reaches (ties: the score)
    for (BeamState& b : beam) {
      Env x = b.env;
      if (m_policy) policy_rollout(x, *m_policy, m_obs, m_logits, std::numeric_limits<int>::max());
      else (void)greedy_rollout(x, std::numeric_limits<int>::max());
      b.score = x.visited_count() + 1e-3 * std::tanh(b.score);
    }
    std::stable_sort(beam.begin(), beam.end(),
                     [](const BeamState& a, const BeamState& b) { return a.score > b.score; });
  }
  const BeamState& best = beam.front();
  if (best.first >= 0 && root.valid(best.first)) return best.first;
  // nothing affordable: fall back to the greedy choice (which ends the episode as the model says)
  GreedySequence g;
  return g.choose(root);
}

}  // namespace kessler
