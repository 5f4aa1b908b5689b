#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "kessler/plan/planner.hpp"

namespace kessler {

bool ca_decision_pending(const Env& env) {
  const auto& m = env.action_mask();
  for (int a = env.actions().first_ca(); a < env.n_actions(); ++a) if (m[a]) return true;
  return false;
}

namespace {
int first_valid(const Env& env) {
  const auto& m = env.action_mask();
  for (int a = 0; a < env.n_actions(); ++a) if (m[a]) return a;
  return 0;
}
}  // namespace

int GreedySequence::choose(const Env& env) {
  const int n = env.n_debris();
  const auto& m = env.action_mask();
  int best = -1;
  double best_dv = std::numeric_limits<double>::infinity(), best_dur = 0.0;
  for (int j = 0; j < n; ++j) {
    if (!m[j]) continue;
    const TransferCost c = env.transfer_cost(j);
    if (c.dv < best_dv) { best_dv = c.dv; best_dur = c.duration; best = j; }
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
    if (dur < best_dur) { best_dur = dur; best = a; }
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

// ---- MCTS ----
namespace {
struct Node {
  int action = -1;        // action that led here
  int parent = -1;
  int visits = 0;
  double value = 0.0;     // sum of returns through this node
  std::vector<int> children;
  bool expanded = false;
};
}  // namespace

int Mcts::choose(const Env& root_env) {
  std::vector<Node> nodes;
  nodes.reserve(static_cast<size_t>(m_p.simulations) * 2 + 8);
  nodes.push_back(Node{});
  std::vector<int> valid;
  for (int sim = 0; sim < m_p.simulations; ++sim) {
    Env env = root_env;
    env.set_recording(false);
    env.reseed_hazards(m_rng.next());
    double ret = 0.0;
    int cur = 0;
    // selection / expansion
    while (!env.done()) {
      Node& nd = nodes[cur];
      if (!nd.expanded) {
        nd.expanded = true;
        const auto& m = env.action_mask();
        for (int a = 0; a < env.n_actions(); ++a) {
          if (!m[a]) continue;
          Node ch;
          ch.action = a;
          ch.parent = cur;
          nodes[cur].children.push_back(static_cast<int>(nodes.size()));
          nodes.push_back(ch);
        }
      }
      Node& n2 = nodes[cur];
      if (n2.children.empty()) break;
      // open loop: children whose action is masked in this sample are skipped
      int best = -1;
      double best_u = -std::numeric_limits<double>::infinity();
      const auto& m = env.action_mask();
      const double logn = std::log(std::max(1, n2.visits));
      for (int c : n2.children) {
        const Node& ch = nodes[c];
        if (!m[ch.action]) continue;
        const double u = ch.visits == 0 ? std::numeric_limits<double>::infinity() - m_rng.uniform()
                                        : ch.value / ch.visits + m_p.c_uct * std::sqrt(logn / ch.visits);
        if (u > best_u) { best_u = u; best = c; }
      }
      if (best < 0) break;
      const bool fresh = nodes[best].visits == 0;
      ret += env.step(nodes[best].action).reward;
      cur = best;
      if (fresh) break;
    }
    // rollout
    for (int d = 0; d < m_p.rollout_depth && !env.done(); ++d) {
      const auto& m = env.action_mask();
      valid.clear();
      for (int a = 0; a < env.n_actions(); ++a) if (m[a]) valid.push_back(a);
      if (valid.empty()) break;
      ret += env.step(valid[m_rng.below(valid.size())]).reward;
    }
    // backpropagation
    for (int k = cur; k >= 0; k = nodes[k].parent) {
      nodes[k].visits += 1;
      nodes[k].value += ret;
    }
  }
  int best = -1, best_visits = -1;
  for (int c : nodes[0].children)
    if (nodes[c].visits > best_visits) { best_visits = nodes[c].visits; best = nodes[c].action; }
  return best >= 0 ? best : first_valid(root_env);
}

// ---- beam search ----
namespace {
struct Beam {
  Env env;
  int first = -1;
  double reward = 0.0;
  // Visits so far, then fuel and time left; a state that can no longer reach a depot is a dead
  // end once its tank runs dry, so it pays more than the horizon can gain.
  double score() const {
    const double depot_dv = env.nearest_depot().cost.dv;
    const double stranded = depot_dv > env.fuel() ? 5.0 : 0.0;
    return reward + 0.5 * env.fuel_fraction() + 0.2 * (1.0 - env.time() / env.config().t_max()) - stranded;
  }
};
}  // namespace

int BeamSearch::choose(const Env& root) {
  std::vector<Beam> beams;
  Beam b0{root, -1, 0.0};
  b0.env.set_recording(false);
  b0.env.disable_hazards();
  beams.push_back(std::move(b0));
  Beam best_done{root, -1, -1e300};
  bool have_best = false;
  const int n = root.n_debris();
  for (int level = 0; level < m_p.depth; ++level) {
    std::vector<Beam> next;
    for (const Beam& b : beams) {
      if (b.env.done()) { next.push_back(b); continue; }
      const auto& m = b.env.action_mask();
      for (int a = 0; a <= n; ++a) {  // Visit and Refuel (the model has no hazards)
        if (!m[a]) continue;
        if (!b.env.affordable(a)) continue;  // would end the episode
        Beam c = b;
        if (c.first < 0) c.first = a;
        c.reward += c.env.step(a).reward;
        next.push_back(std::move(c));
      }
    }
    if (next.empty()) break;
    std::vector<std::pair<double, int>> order;
    for (int k = 0; k < static_cast<int>(next.size()); ++k) order.push_back({-next[k].score(), k});
    std::stable_sort(order.begin(), order.end());
    std::vector<Beam> kept;
    for (int k = 0; k < std::min<int>(m_p.width, static_cast<int>(order.size())); ++k) kept.push_back(std::move(next[order[k].second]));
    next = std::move(kept);
    beams = std::move(next);
    if (!have_best || beams.front().score() > best_done.score()) { best_done = beams.front(); have_best = true; }
  }
  if (have_best && best_done.first >= 0 && root.valid(best_done.first)) return best_done.first;
  // nothing affordable: fall back to the greedy choice (which ends the episode as the model says)
  GreedySequence g;
  return g.choose(root);
}

}  // namespace kessler
