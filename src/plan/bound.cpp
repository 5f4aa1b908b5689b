#include "kessler/plan/bound.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <stdexcept>
#include <unordered_map>

#include "kessler/plan/episode.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/time_bound.hpp"

namespace kessler {

namespace {
constexpr double INF = std::numeric_limits<double>::infinity();

double service_s(const Config& c) { return c.depot.service_time_h * 3600.0; }
bool tanker_mode(const Config& c) { return c.depot.refuel == "tanker"; }

}  // namespace

// ---------------------------------------------------------------- leg bounds

LegBounds::LegBounds(const Scenario& sc, const Config& c, bool with_detours, int buckets)
    : LegBounds(sc, nullptr, c, with_detours, buckets) {}

LegBounds::LegBounds(const Scenario& sc, const DepartureTable& departures, const Config& c, bool with_detours,
                     int buckets)
    : LegBounds(sc, &departures, c, with_detours, buckets) {}

LegBounds::LegBounds(const Scenario& sc, const DepartureTable* departures, const Config& c, bool with_detours,
                     int buckets)
    : m_n(static_cast<int>(sc.debris.size())),
      m_nodes(m_n + static_cast<int>(sc.depots.size())),
      m_buckets(std::max(1, buckets)),
      m_t_max(c.t_max()),
      m_width(c.t_max() / std::max(1, buckets)),
      m_detours(with_detours) {
  if (departures && (departures->n_debris() != m_n || departures->nodes() != m_nodes))
    throw std::invalid_argument("LegBounds: the departure table is of another scenario");
  const std::size_t size = static_cast<std::size_t>(m_nodes) * m_nodes * m_buckets;
  m_dv.assign(size, INF);
  m_dur.assign(size, INF);
  m_arr.assign(size, INF);
  auto orbit = [&](int node) -> const CircularOrbit& {
    return node < m_n ? sc.debris[node].orbit : sc.depots[node - m_n];
  };
  // pair by pair, with the targets' phasing cells as the departure table builds them
  std::vector<PhasingCells> cells;
  if (!departures && with_detours)
    for (int j = 0; j < m_n; ++j) cells.emplace_back(sc.debris[j].orbit.a, c);
  for (int a = 0; a < m_nodes; ++a)
    for (int b = 0; b < m_nodes; ++b) {
      if (a == b || (a >= m_n && b >= m_n)) continue;
      if (departures) fill_pair(a, b, (*departures)(a, b));
      else {
        const bool detour = with_detours && b < m_n;
        fill_pair(a, b,
                  departure_legs(orbit(a), orbit(b), c, detour,
                                 detour ? &cells[static_cast<std::size_t>(b)] : nullptr));
      }
    }
}

LegBounds::LegBounds(const LegBounds& direct, const LegBounds& any, const std::vector<char>& detour_into)
    : LegBounds(direct) {
  if (any.m_nodes != m_nodes || any.m_buckets != m_buckets || !any.m_detours ||
      detour_into.size() != static_cast<std::size_t>(m_n))
    throw std::invalid_argument("LegBounds: the direct and detour tables do not match");
  m_detours = true;
  for (int b = 0; b < m_buckets; ++b)
    for (int from = 0; from < m_nodes; ++from)
      for (int to = 0; to < m_n; ++to)
        if (detour_into[to]) {
          const std::size_t i = index(from, to, b);
          m_dv[i] = any.m_dv[i];
          m_dur[i] = any.m_dur[i];
          m_arr[i] = any.m_arr[i];
        }
}

int LegBounds::bucket(double t) const {
  if (!(t > 0.0)) return 0;
  if (!(t < m_t_max)) return m_buckets - 1;  // an infinite time too
  return std::min(m_buckets - 1, static_cast<int>(t / m_width));
}

void LegBounds::fill_pair(int from, int to, const DepartureLegs& p) {
  // Per bucket, the least dv and duration of the legs departing in it; suffix minima below.
  // t_dep: no real departure of the legs it stands for is earlier (their duration counts from it).
  std::vector<double> dv(m_buckets, INF), dur(m_buckets, INF), arr(m_buckets, INF);
  auto add = [&](double t_dep, double d, double time) {
    if (!(d < INF) || t_dep + time > m_t_max + BOUND_TIME_SLACK) return;
    const int b = bucket(t_dep);
    dv[b] = std::min(dv[b], d);
    dur[b] = std::min(dur[b], time);
    arr[b] = std::min(arr[b], t_dep + time);
  };
  const bool detour = m_detours && to < m_n;
  if (detour && !p.coplanar && p.detour_dv.size() != p.dv.size())
    throw std::invalid_argument("LegBounds: the departures hold no detour bounds");
  if (p.coplanar) {
    // departure at once, any lead can arrive; only the Hohmann parts are bounded
    for (int b = 0; b < m_buckets; ++b) {
      add(b * m_width, p.hohmann_dv, p.hohmann_tof);
      if (detour) add(b * m_width, p.detour_hohmann, p.detour_tof);
    }
  } else {
    // each crossing's detours: the least dv over the phasing cells their leads meet, the shortest
    // Hohmann part and phasing (departures.cpp), filed under the crossing's own bucket
    double tc = p.t0;  // accumulated as departure_legs does
    for (std::size_t k = 0; k < p.dv.size(); ++k, tc += p.half) {
      add(tc, p.dv[k], p.dur[k]);
      if (detour) add(tc, p.detour_dv[k], p.detour_lo[k]);
    }
  }
  for (int b = m_buckets - 2; b >= 0; --b) {
    dv[b] = std::min(dv[b], dv[b + 1]);
    dur[b] = std::min(dur[b], dur[b + 1]);
    arr[b] = std::min(arr[b], arr[b + 1]);
  }
  for (int b = 0; b < m_buckets; ++b) {
    m_dv[index(from, to, b)] = std::max(0.0, dv[b]);
    m_dur[index(from, to, b)] = std::max(0.0, dur[b]);
    m_arr[index(from, to, b)] = std::max(0.0, arr[b]);
  }
}

// ---------------------------------------------------------------- the relaxation's bound

namespace {
// The k cheapest edges of a forest over `nodes`, as prefix sums: by the greedy property of the
// graphic matroid (Kruskal's order) no forest of k edges weighs less, and the legs between the
// visits of a mission's tank segments form a forest (paths on distinct debris). Kruskal's k-th
// edge is the k-th lightest edge of a minimum spanning forest, whose weights are unique as a
// multiset; Prim's algorithm on the dense graph finds one in O(n^2) without sorting the edges.
template <class Weight>
std::vector<double> forest_prefix(const std::vector<int>& nodes, const Weight& weight) {
  const int n = static_cast<int>(nodes.size());
  std::vector<double> key(n, INF), mst;
  std::vector<char> in(n, 0);
  mst.reserve(n);
  for (int root = 0; root < n; ++root) {  // one tree per component of finite edges
    if (in[root]) continue;
    in[root] = 1;
    int last = root;
    while (true) {
      int next = -1;
      for (int y = 0; y < n; ++y) {
        if (in[y]) continue;
        key[y] = std::min(key[y], weight(nodes[last], nodes[y]));
        if (key[y] < INF && (next < 0 || key[y] < key[next])) next = y;
      }
      if (next < 0) break;
      in[next] = 1;
      mst.push_back(key[next]);
      last = next;
    }
  }
  std::sort(mst.begin(), mst.end());
  std::vector<double> p(1, 0.0);
  p.reserve(mst.size() + 1);
  for (double w : mst) p.push_back(p.back() + w);
  return p;  // p[k] for k < p.size(); a larger forest does not exist
}
}  // namespace

Forests forests(const LegBounds& lb, const std::vector<int>& nodes, double time) {
  const int b = lb.bucket(time);
  Forests f;
  f.dv = forest_prefix(nodes, [&](int p, int q) { return std::min(lb.dv_at(p, q, b), lb.dv_at(q, p, b)); });
  f.duration = forest_prefix(
      nodes, [&](int p, int q) { return std::min(lb.duration_at(p, q, b), lb.duration_at(q, p, b)); });
  return f;
}

int remaining_visits_bound(const LegBounds& lb, const RelaxedState& s, const Config& c) {
  return remaining_visits_bound(lb, s, c, forests(lb, s.unvisited, s.time));
}

InLegs in_legs(const LegBounds& lb, const std::vector<int>& nodes, int bucket) {
  InLegs in;
  in.bucket = bucket;
  in.dv.resize(static_cast<std::size_t>(lb.n_debris()));
  in.duration.resize(in.dv.size());
  for (int p : nodes)
    for (int j : nodes)
      if (p != j) {
        in.dv[j].keep(lb.dv_at(p, j, bucket), p);
        in.duration[j].keep(lb.duration_at(p, j, bucket), p);
      }
  return in;
}

int remaining_visits_bound(const LegBounds& lb, const RelaxedState& s, const Config& c,
                           const Forests& forests) {
  return remaining_visits_bound(lb, s, c, forests, nullptr, -1);
}

int remaining_visits_bound(const LegBounds& lb, const RelaxedState& s, const Config& c,
                           const Forests& forests, const InLegs* in, int removed) {
  const int b = lb.bucket(s.time);
  if (in && in->bucket != b) in = nullptr;
  const bool tanker = tanker_mode(c);
  const int n_depots = lb.nodes() - lb.n_debris();
  const double t_left = c.t_max() - s.time, F = c.dv_max();
  // Per unvisited debris: its in-leg from another debris or the node the servicer is on now, and
  // (depot mode) the leg into it out of a depot and the leg from it to a depot.
  std::vector<double> in_dv, in_dur, entry_dv, entry_dur, exit_dv, exit_dur;
  auto to_depot = [&](int from, double& dv, double& dur) {
    dv = dur = INF;
    for (int k = 0; k < n_depots; ++k) {
      dv = std::min(dv, lb.dv_at(from, lb.depot_node(k), b));
      dur = std::min(dur, lb.duration_at(from, lb.depot_node(k), b));
    }
  };
  for (int j : s.unvisited) {
    double d = lb.dv_at(s.node, j, b), t = lb.duration_at(s.node, j, b);
    if (in) {  // the least over the parent's other debris, without the one just removed
      d = std::min(d, in->dv[j].without(removed));
      t = std::min(t, in->duration[j].without(removed));
    } else {
      for (int p : s.unvisited)
        if (p != j) {
          d = std::min(d, lb.dv_at(p, j, b));
          t = std::min(t, lb.duration_at(p, j, b));
        }
    }
    if (!(d <= F + 1e-9) || !(t <= t_left + BOUND_TIME_SLACK)) continue;  // no tank or time left reaches it
    in_dv.push_back(d);
    in_dur.push_back(t);
    if (tanker) continue;
    double ed = INF, et = INF;
    for (int k = 0; k < n_depots; ++k) {
      ed = std::min(ed, lb.dv_at(lb.depot_node(k), j, b));
      et = std::min(et, lb.duration_at(lb.depot_node(k), j, b));
    }
    entry_dv.push_back(ed);
    entry_dur.push_back(et);
    double xd, xt;
    to_depot(j, xd, xt);
    exit_dv.push_back(xd);
    exit_dur.push_back(xt);
  }
  if (!tanker && s.node < lb.n_debris()) {  // the first refuel may leave from where it is now
    double xd, xt;
    to_depot(s.node, xd, xt);
    exit_dv.push_back(xd);
    exit_dur.push_back(xt);
  }
  auto prefix = [](std::vector<double>& v) {
    std::sort(v.begin(), v.end());
    std::vector<double> p(v.size() + 1, 0.0);
    for (std::size_t i = 0; i < v.size(); ++i) p[i + 1] = p[i] + v[i];
    return p;
  };
  const auto sdv = prefix(in_dv), sdur = prefix(in_dur);
  const auto& fdv = forests.dv;
  const auto& fdur = forests.duration;
  // the first leg from where the servicer is now
  double first_dv = INF, first_dur = INF;
  for (int j : s.unvisited) {
    first_dv = std::min(first_dv, lb.dv_at(s.node, j, b));
    first_dur = std::min(first_dur, lb.arrive(s.node, j, s.time) - s.time);
  }
  // legs between visits inside the r + 1 segments: at least m - r - 1, a forest
  auto forest = [&](const std::vector<double>& f, int k) {
    return k <= 0 ? 0.0 : k < static_cast<int>(f.size()) ? f[k] : INF;
  };
  const auto edv = prefix(entry_dv), edur = prefix(entry_dur), xdv = prefix(exit_dv), xdur = prefix(exit_dur);
  // With r refuels (depot mode): r distinct visits are entered from a depot and r legs (from
  // distinct debris) go to one; each is at least the r cheapest of its kind. The other m - r
  // visits have in-legs. All of it is paid from the fuel left plus at most a tank per refuel.
  // Tanker: a refuel is the service alone and every visit has its in-leg.
  const int m_all = static_cast<int>(in_dv.size());
  const double service = service_s(c);
  int best = 0;
  for (int m = 1; m <= m_all; ++m) {
    const int r_max = s.eligible ? m : m - 1;  // a refuel needs a visit since the last one
    for (int r = 0; r <= r_max; ++r) {
      double dv, dur;
      // the first leg counts unless the mission may refuel before its next visit
      const bool first = !(s.eligible && r > 0) || tanker;
      const double f_dv = first ? first_dv : 0.0, f_dur = first ? first_dur : 0.0;
      if (tanker) {
        dv = std::max(sdv[m], forest(fdv, m - 1) + f_dv);
        dur = std::max(sdur[m], forest(fdur, m - 1) + f_dur) + r * service;
      } else {
        if (r > static_cast<int>(exit_dv.size()) - 1 + (s.node < lb.n_debris() ? 0 : 1)) break;
        dv = std::max(sdv[m - r], forest(fdv, m - r - 1) + f_dv) + edv[r] + xdv[r];
        dur = std::max(sdur[m - r], forest(fdur, m - r - 1) + f_dur) + edur[r] + xdur[r] + r * service;
        if (r > 0 && !(xdv[1] <= s.fuel + 1e-9)) break;  // the first segment must reach a depot
      }
      if (!(dur <= t_left + BOUND_TIME_SLACK)) continue;
      if (dv <= s.fuel + r * F + 1e-9) {
        best = m;
        break;
      }
    }
  }
  return best;
}

namespace {

using Clock = std::chrono::steady_clock;

// A node's in-leg minima (in_legs), one per bucket its children reach, computed when first asked.
class InLegCache {
 public:
  InLegCache(const LegBounds& lb, const std::vector<int>& nodes) : m_lb(lb), m_nodes(nodes) {}
  const InLegs* at(double time) {
    const int b = m_lb.bucket(time);
    for (const auto& e : m_list)
      if (e.bucket == b) return &e;
    return &m_list.emplace_back(in_legs(m_lb, m_nodes, b));
  }

 private:
  const LegBounds& m_lb;
  const std::vector<int>& m_nodes;
  std::deque<InLegs> m_list;
};

struct Deadline {
  Clock::time_point at;
  mutable unsigned counter = 0;
  mutable bool hit = false;
  [[nodiscard]] bool passed() const {
    if (hit) return true;
    if ((++counter & 63U) == 0 && Clock::now() >= at) hit = true;
    return hit;
  }
};

// ---------------------------------------------------------------- the relaxation, solved

// Unvisited set of up to 128 debris as two words.
struct Bits {
  std::array<std::uint64_t, 2> w{0, 0};
  void set(int j) { w[j >> 6] |= 1ULL << (j & 63); }
  void reset(int j) { w[j >> 6] &= ~(1ULL << (j & 63)); }
  [[nodiscard]] bool test(int j) const { return (w[j >> 6] >> (j & 63)) & 1ULL; }
  bool operator==(const Bits& o) const { return w == o.w; }
};

struct Key {
  Bits unvisited;
  int node;
  bool eligible;
  bool operator==(const Key& o) const {
    return unvisited == o.unvisited && node == o.node && eligible == o.eligible;
  }
};
struct KeyHash {
  std::size_t operator()(const Key& k) const {
    std::uint64_t h = k.unvisited.w[0] * 0x9E3779B97F4A7C15ULL ^ (k.unvisited.w[1] + 0x632BE59BD9B4E019ULL);
    h ^= (static_cast<std::uint64_t>(k.node) << 1 | static_cast<std::uint64_t>(k.eligible)) *
         0xBF58476D1CE4E5B9ULL;
    return static_cast<std::size_t>(h ^ (h >> 31));
  }
};

// The states a search has refuted, per unvisited set, node and eligibility: a state is skipped
// when an entry already there covers it (`covers(entry, state)`: every mission the state stands
// for is one of the entry's). The table stops growing at its memory limit (the search goes on
// without storing more).
template <class Entry>
class Refuted {
 public:
  explicit Refuted(std::size_t memory_limit) : m_limit(memory_limit) {}
  void clear() {
    m_seen.clear();
    m_memory = 0;
  }
  template <class Covers>
  bool covered(const Key& key, const Entry& e, const Covers& covers) {
    auto& list = m_seen[key];
    for (const Entry& x : list)
      if (covers(x, e)) return true;
    if (m_memory < m_limit) {
      list.push_back(e);
      m_memory += sizeof(Entry) + (list.size() == 1 ? 96 : 0);
      m_peak = std::max(m_peak, m_memory);
    }
    return false;
  }
  [[nodiscard]] std::size_t peak_memory() const { return m_peak; }

 private:
  std::size_t m_limit, m_memory = 0, m_peak = 0;
  std::unordered_map<Key, std::vector<Entry>, KeyHash> m_seen;
};

// Depth-first search of the relaxed model (every leg at its lower bound, which only grows with
// the departure time): is there a mission of `target` visits? States with the same unvisited set,
// node and eligibility and no more fuel and no less time than one already searched are skipped.
class RelaxedSearch {
 public:
  RelaxedSearch(const LegBounds& lb, const Config& c, const Deadline& dl, std::size_t memory_limit)
      : m_lb(lb), m_c(c), m_dl(dl), m_seen(memory_limit) {}

  // 1: found, 0: none exists, -1: stopped by the deadline.
  int search(const RelaxedState& root, int target) {
    m_target = target;
    m_seen.clear();
    RelaxedState s = root;
    Bits u;
    for (int j : s.unvisited) u.set(j);
    const int r = dfs(s, u, 0);
    return r;
  }
  [[nodiscard]] std::uint64_t nodes() const { return m_nodes; }
  [[nodiscard]] std::size_t peak_memory() const { return m_seen.peak_memory(); }

 private:
  struct Child {
    int bound;
    double dv;
    RelaxedState state;
  };
  // relaxed costs never fall with time: an earlier time with no less fuel covers it
  bool dominated(const RelaxedState& s, const Bits& u) {
    return m_seen.covered(
        Key{u, s.node, s.eligible}, {s.time, s.fuel},
        [](const TimeFuel& x, const TimeFuel& y) { return x.time <= y.time && x.fuel >= y.fuel; });
  }
  int dfs(const RelaxedState& s, const Bits& u, int visits) {
    if (visits >= m_target) return 1;
    if (m_dl.passed()) return -1;
    if (dominated(s, u)) return 0;
    ++m_nodes;
    std::vector<Child> kids;
    const double t_max = m_c.t_max();
    const Forests fo = forests(m_lb, s.unvisited, s.time);  // valid for every child (a subset, later)
    InLegCache in(m_lb, s.unvisited);
    auto consider = [&](RelaxedState&& k, int gained, double dv) {
      const int removed = gained ? k.node : -1;
      const int b = visits + gained + remaining_visits_bound(m_lb, k, m_c, fo, in.at(k.time), removed);
      if (b >= m_target) kids.push_back({b, dv, std::move(k)});
    };
    for (int j : s.unvisited) {
      // the time: both the least duration and the earliest arrival bound it
      const double dv = m_lb.dv(s.node, j, s.time), at = m_lb.arrive(s.node, j, s.time);
      if (dv > s.fuel + 1e-9 || at > t_max + BOUND_TIME_SLACK) continue;
      RelaxedState k{j, at, s.fuel - dv, true, {}};
      k.unvisited.reserve(s.unvisited.size() - 1);
      for (int x : s.unvisited)
        if (x != j) k.unvisited.push_back(x);
      consider(std::move(k), 1, dv);
    }
    if (s.eligible) {
      if (tanker_mode(m_c)) {
        if (s.time + service_s(m_c) <= t_max)
          consider({s.node, s.time + service_s(m_c), m_c.dv_max(), false, s.unvisited}, 0, 0.0);
      } else {
        for (int d = 0; d < m_lb.nodes() - m_lb.n_debris(); ++d) {
          const int node = m_lb.depot_node(d);
          const double dv = m_lb.dv(s.node, node, s.time);
          const double t = m_lb.arrive(s.node, node, s.time) + service_s(m_c);
          if (dv <= s.fuel + 1e-9 && t <= t_max + BOUND_TIME_SLACK)
            consider({node, t, m_c.dv_max(), false, s.unvisited}, 0, dv);
        }
      }
    }
    std::sort(kids.begin(), kids.end(), [](const Child& a, const Child& b) {
      return a.bound != b.bound ? a.bound > b.bound : a.dv < b.dv;
    });
    for (const auto& k : kids) {
      Bits ku = u;
      if (k.state.node < m_lb.n_debris() && u.test(k.state.node)) ku.reset(k.state.node);
      const int gained = k.state.unvisited.size() < s.unvisited.size() ? 1 : 0;
      const int r = dfs(k.state, ku, visits + gained);
      if (r != 0) return r;
    }
    return 0;
  }
  struct TimeFuel {
    double time, fuel;
  };
  const LegBounds& m_lb;
  const Config& m_c;
  const Deadline& m_dl;
  Refuted<TimeFuel> m_seen;
  int m_target = 0;
  std::uint64_t m_nodes = 0;
};

// ---------------------------------------------------------------- the hazard-free model, searched

RelaxedState relaxed_state(const Env& env, const LegBounds& lb) {
  RelaxedState s;
  const int loc = env.location();
  s.node = loc >= 0 ? loc : lb.depot_node(-1 - loc);
  s.time = env.time();
  s.fuel = env.fuel();
  s.eligible = env.refuel_eligible();
  for (int j = 0; j < env.n_debris(); ++j)
    if (!env.visited(j)) s.unvisited.push_back(j);
  return s;
}

// ---------------------------------------------------------------- one trial, searched

// A move of the per-trial search: Visit(debris) flown at attempt `attempt`, direct (action =
// Visit) when that attempt draws no hazard, else the detour `action` (CA_Above / CA_Below) of the
// hazard it draws; or Refuel (debris -1).
struct TrialMove {
  int action = 0, debris = -1, attempt = 0;
};

// The first attempt of each debris's Visit that draws no hazard (capped: a search deeper than the
// cap never needs more).
std::vector<int> first_clear_attempts(const Env& env, int cap) {
  std::vector<int> h(env.n_debris(), cap);
  for (int j = 0; j < env.n_debris(); ++j)
    for (int k = 0; k < cap; ++k)
      if (!env.hazard_on_attempt(j, k)) {
        h[j] = k;
        break;
      }
  return h;
}

// Steps one move: the attempts of its debris set to the move's, then Visit (and the detour).
void step_move(Env& env, const TrialMove& m) {
  if (m.debris < 0) {
    env.step(m.action);
    return;
  }
  env.set_attempts(m.debris, m.attempt);
  env.step(env.actions().visit(m.debris));
  if (m.action != env.actions().visit(m.debris)) env.step(m.action);
}

// The real action sequence of a list of moves: before decision i, each debris whose later move is
// flown at an attempt above the ones it has made is tried once more (its Visit draws a hazard and
// is left pending), either at the earliest decisions (`late` false) or at the latest ones.
std::vector<int> trial_actions(const Env& start, const std::vector<TrialMove>& moves, bool late) {
  const ActionSpace as = start.actions();
  std::vector<int> need(start.n_debris(), 0), when(start.n_debris(), -1), made(start.n_debris(), 0), out;
  for (std::size_t i = 0; i < moves.size(); ++i)
    if (moves[i].debris >= 0) {
      need[moves[i].debris] = moves[i].attempt;
      when[moves[i].debris] = static_cast<int>(i);
    }
  for (std::size_t i = 0; i < moves.size(); ++i) {
    for (int j = 0; j < start.n_debris(); ++j) {
      if (when[j] <= static_cast<int>(i) || made[j] >= need[j]) continue;
      // late: only in the need[j] decisions just before its move
      if (late && static_cast<int>(i) < when[j] - (need[j] - made[j])) continue;
      out.push_back(as.visit(j));
      ++made[j];
    }
    const TrialMove& m = moves[i];
    out.push_back(m.debris < 0 ? m.action : as.visit(m.debris));
    if (m.debris >= 0 && m.action != as.visit(m.debris)) out.push_back(m.action);
  }
  return out;
}

// Depth-first search of one trial for `target` visits (of the hazard-free model when no attempt
// draws a hazard: then every visit is direct and the children are the affordable Visits and Refuel): at
// decision s (s maneuvers flown) debris j can be visited direct if its first hazard-free attempt h_j is at
// most s (its earlier attempts, which all draw a hazard, spent at earlier decisions), or by either detour of
// the hazard that attempt k < h_j draws, k <= s. Children are pruned with the relaxation over the trial's
// tables (detour legs into the debris that have a hazard to fly around, direct legs elsewhere), which hold
// from the exact state, and (when given) with the backward programme's need for the visits still
// to come from the exact time and fuel.
class TrialSearch {
 public:
  // to_go (may be null): the backward programme, without detours when no attempt draws a hazard
  TrialSearch(const LegBounds& lb, const Config& c, const Deadline& dl, std::vector<int> first_clear,
              const FuelToGo* to_go = nullptr)
      : m_lb(lb), m_c(c), m_dl(dl), m_h(std::move(first_clear)), m_to_go(to_go) {}
  int search(const Env& root, int target, std::vector<TrialMove>& moves) {
    m_target = target;
    m_path.clear();
    m_stack.assign(1, root);
    const int r = dfs(0);
    if (r == 1) moves = m_path;
    return r;
  }
  [[nodiscard]] std::uint64_t nodes() const { return m_nodes; }

 private:
  struct Child {
    int bound;
    double dv;
    TrialMove move;
  };
  int dfs(std::size_t level) {
    if (m_stack[level].visited_count() >= m_target) return 1;
    if (m_stack[level].done() || m_dl.passed()) return m_dl.hit ? -1 : 0;
    ++m_nodes;
    std::vector<Child> kids;
    {
      const Env& env = m_stack[level];
      const int s = static_cast<int>(level);  // maneuvers flown: one per move
      const RelaxedState here = relaxed_state(env, m_lb);
      const ActionSpace as = env.actions();
      const int v = env.visited_count();
      const Forests fo = forests(m_lb, here.unvisited, here.time);
      InLegCache in(m_lb, here.unvisited);
      auto bound_after = [&](int j, double time, double fuel) {
        RelaxedState k{j, time, fuel, true, {}};
        for (int x : here.unvisited)
          if (x != j) k.unvisited.push_back(x);
        return v + 1 + remaining_visits_bound(m_lb, k, m_c, fo, in.at(k.time), j);
      };
      for (int j : here.unvisited) {
        if (m_h[j] <= s && env.affordable(as.visit(j))) {
          const TransferCost tc = env.transfer_cost(j);
          const double t = env.time() + tc.duration, f = env.fuel() - tc.dv;
          if (!m_to_go || !(f + 1e-9 < m_to_go->need(m_target - v - 1, j, true, t, t))) {
            const int b = bound_after(j, t, f);
            if (b >= m_target) kids.push_back({b, tc.dv, {as.visit(j), j, m_h[j]}});
          }
        }
        if (m_h[j] == 0) continue;
        // a detour costs at least its leg bounds: most are cut before the model flies them
        const double lo_dv = m_lb.dv(here.node, j, env.time()),
                     lo_t = m_lb.duration(here.node, j, env.time());
        if (!(lo_dv <= env.fuel()) || !(env.time() + lo_t <= m_c.t_max())) continue;
        if (bound_after(j, env.time() + lo_t, env.fuel() - lo_dv) < m_target) continue;
        for (int k = 0; k < m_h[j] && k <= s; ++k) {
          Env h = env;
          h.set_attempts(j, k);
          (void)h.step(as.visit(j));
          for (int ca : {as.ca_above(j), as.ca_below(j)}) {
            if (h.done() || !h.affordable(ca)) continue;
            const TransferCost tc = h.action_cost(ca);
            const int b = bound_after(j, env.time() + tc.duration, env.fuel() - tc.dv);
            if (b >= m_target) kids.push_back({b, tc.dv, {ca, j, k}});
          }
        }
      }
      if (env.refuel_eligible() && env.affordable(as.refuel())) {
        const TransferCost tc = env.action_cost(as.refuel());
        const int node = env.tanker() ? here.node : m_lb.depot_node(env.nearest_depot().depot);
        RelaxedState k{node, env.time() + tc.duration, m_c.dv_max(), false, here.unvisited};
        if (!m_to_go || !(k.fuel + 1e-9 < m_to_go->need(m_target - v, node, false, k.time, k.time))) {
          const int b = v + remaining_visits_bound(m_lb, k, m_c, fo, in.at(k.time), -1);
          if (b >= m_target) kids.push_back({b, tc.dv, {as.refuel(), -1, 0}});
        }
      }
    }
    std::sort(kids.begin(), kids.end(), [](const Child& a, const Child& b) {
      return a.bound != b.bound ? a.bound > b.bound : a.dv < b.dv;
    });
    if (m_stack.size() <= level + 1) m_stack.push_back(m_stack[level]);
    for (const auto& k : kids) {
      m_stack[level + 1] = m_stack[level];
      step_move(m_stack[level + 1], k.move);
      m_path.push_back(k.move);
      const int r = dfs(level + 1);
      if (r != 0) return r;
      m_path.pop_back();
    }
    return 0;
  }
  const LegBounds& m_lb;
  const Config& m_c;
  const Deadline& m_dl;
  std::vector<int> m_h;
  const FuelToGo* m_to_go;
  int m_target = 0;
  std::uint64_t m_nodes = 0;
  std::vector<Env> m_stack;
  std::vector<TrialMove> m_path;
};

// ---------------------------------------------------------------- every trial, searched over the departures

// Depth-first search of every trial at once for `target` visits: a mission is a sequence of legs
// out of the case's departures (each visit direct or, a hazard forcing it, any detour), refuels
// between them. A state holds an interval holding the time of each mission it stands for and a
// fuel that none exceeds: a direct leg from a known crossing arrives at a known time, a detour in
// the interval of the phasing option the model chooses; a state departs from every crossing from
// its interval's start to the first at or after its end. Children are pruned with the relaxation
// over the detour leg tables from the interval's start. Finding a mission of that model says
// nothing; refuting the target proves that no mission of any trial visits that many
// (docs/bounds.md, "Every trial, searched").
class EveryTrialSearch {
 public:
  EveryTrialSearch(const DepartureTable& legs, const LegBounds& any, const FuelToGo& to_go, const Config& c,
                   const Deadline& dl, std::size_t memory_limit)
      : m_legs(legs), m_lb(any), m_to_go(to_go), m_c(c), m_dl(dl), m_seen(memory_limit) {}

  // 1: a mission of the model found, 0: none exists, -1: stopped by the deadline.
  int search(const RelaxedState& root, int target) {
    m_target = target;
    m_seen.clear();
    // a refuel and a visit per level at most, and the call that reaches the target
    m_after.resize(2 * static_cast<std::size_t>(std::max(target, 0)) + 2);
    Bits u;
    for (int j : root.unvisited) u.set(j);
    return dfs(Span{root.node, root.time, root.time, root.fuel, root.eligible}, root.unvisited, u, 0, 0);
  }
  [[nodiscard]] std::uint64_t nodes() const { return m_nodes; }
  [[nodiscard]] std::size_t peak_memory() const { return m_seen.peak_memory(); }

 private:
  struct Span {
    int node;
    double lo, hi, fuel;
    bool eligible;
  };
  struct Child {
    int bound;
    double dv;
    Span span;
    int after = -1;  // a visit: its unvisited debris, m_after[depth][after]; -1: a refuel
  };
  struct Seen {
    double lo, hi, fuel;
  };
  // a state whose interval holds this one's and whose fuel is no less was refuted already
  bool dominated(const Span& s, const Bits& u) {
    return m_seen.covered(Key{u, s.node, s.eligible}, {s.lo, s.hi, s.fuel}, [](const Seen& x, const Seen& y) {
      return x.lo <= y.lo && x.hi >= y.hi && x.fuel >= y.fuel;
    });
  }
  // depth: the calls above this one (visits and refuels)
  int dfs(const Span& s, const std::vector<int>& unvisited, const Bits& u, int visits, int depth) {
    if (visits >= m_target) return 1;
    if (m_dl.passed()) return -1;
    if (dominated(s, u)) return 0;
    ++m_nodes;
    const double t_max = m_c.t_max(), F = m_c.dv_max();
    const Forests fo = forests(m_lb, unvisited, s.lo);  // valid for every child (a subset, later)
    InLegCache in(m_lb, unvisited);
    std::vector<Child> kids;
    // after a visit to j: unvisited less j, one list per j with children, kept for their searches.
    // A later sibling rebuilds this depth's lists only after this call returned; m_after is sized
    // once per search (growing it would move the lists that the calls above hold).
    std::vector<std::vector<int>>& lists = m_after.at(static_cast<std::size_t>(depth));
    int n_lists = 0;
    RelaxedState after{-1, 0.0, 0.0, true, {}};
    std::vector<Child> legs;
    for (int j : unvisited) {
      legs.clear();
      double lo = INF, fuel = -INF;
      for_each_departure(m_legs(s.node, j), s.lo, s.hi, true, [&](double a_lo, double a_hi, double dv) {
        if (!(dv <= s.fuel + 1e-9) || !(a_lo <= t_max + BOUND_TIME_SLACK)) return;
        const Span k{j, a_lo, std::min(a_hi, t_max), s.fuel - dv, true};
        // the programme backward: the fuel the visits still needed take from there
        if (k.fuel + 1e-9 < m_to_go.need(m_target - visits - 1, j, true, k.lo, k.hi)) return;
        legs.push_back({0, dv, k});
        lo = std::min(lo, a_lo);
        fuel = std::max(fuel, s.fuel - dv);
      });
      if (legs.empty()) continue;
      if (static_cast<int>(lists.size()) <= n_lists) lists.emplace_back();
      std::vector<int>& left = lists[static_cast<std::size_t>(n_lists)];
      left.clear();
      for (int x : unvisited)
        if (x != j) left.push_back(x);
      after.node = j;
      std::swap(after.unvisited, left);  // lent to the bound calls, given back below
      auto bound = [&](double time, double f) {
        after.time = time;
        after.fuel = f;
        return visits + 1 + remaining_visits_bound(m_lb, after, m_c, fo, in.at(time), j);
      };
      // the bound never rises with the time or falls with the fuel: one call at the earliest
      // arrival and the most fuel cuts every leg into j that falls short
      const int b_all = bound(lo, fuel);
      bool kept = false;
      if (b_all >= m_target)
        for (Child& k : legs) {
          k.bound = legs.size() == 1 ? b_all : bound(k.span.lo, k.span.fuel);
          k.after = n_lists;
          if (k.bound >= m_target) {
            kids.push_back(k);
            kept = true;
          }
        }
      std::swap(after.unvisited, left);
      if (kept) ++n_lists;
    }
    if (s.eligible) {
      if (tanker_mode(m_c)) {  // the tanker comes: the servicer coasts through the service
        const Span k{s.node, s.lo + service_s(m_c), std::min(s.hi + service_s(m_c), t_max), F, false};
        if (k.lo <= t_max && !(F + 1e-9 < m_to_go.need(m_target - visits, k.node, false, k.lo, k.hi))) {
          const RelaxedState r{k.node, k.lo, F, false, unvisited};
          const int b = visits + remaining_visits_bound(m_lb, r, m_c, fo, in.at(k.lo), -1);
          if (b >= m_target) kids.push_back({b, 0.0, k});
        }
      } else {
        for (int d = 0; d < m_lb.nodes() - m_lb.n_debris(); ++d) {  // any depot
          const int node = m_lb.depot_node(d);
          for_each_departure(
              m_legs(s.node, node), s.lo, s.hi, false, [&](double a_lo, double a_hi, double dv) {
                const Span k{node, a_lo + service_s(m_c), std::min(a_hi + service_s(m_c), t_max), F, false};
                if (!(dv <= s.fuel + 1e-9) || !(k.lo <= t_max + BOUND_TIME_SLACK)) return;
                if (F + 1e-9 < m_to_go.need(m_target - visits, node, false, k.lo, k.hi)) return;
                const RelaxedState r{node, k.lo, F, false, unvisited};
                const int b = visits + remaining_visits_bound(m_lb, r, m_c, fo, in.at(k.lo), -1);
                if (b >= m_target) kids.push_back({b, dv, k});
              });
        }
      }
    }
    std::sort(kids.begin(), kids.end(), [](const Child& a, const Child& b) {
      return a.bound != b.bound ? a.bound > b.bound : a.dv < b.dv;
    });
    for (const Child& k : kids) {
      int r;
      if (k.after >= 0) {
        Bits ku = u;
        ku.reset(k.span.node);
        r = dfs(k.span, lists[static_cast<std::size_t>(k.after)], ku, visits + 1, depth + 1);
      } else {
        r = dfs(k.span, unvisited, u, visits, depth + 1);
      }
      if (r != 0) return r;
    }
    return 0;
  }
  const DepartureTable& m_legs;
  const LegBounds& m_lb;
  const FuelToGo& m_to_go;
  const Config& m_c;
  const Deadline& m_dl;
  Refuted<Seen> m_seen;
  // by call depth: the unvisited debris after each visit a call keeps (Child::after)
  std::vector<std::vector<std::vector<int>>> m_after;
  int m_target = 0;
  std::uint64_t m_nodes = 0;
};

Env hazard_free_start(const Config& config, std::shared_ptr<const Catalogue> catalogue, std::uint64_t seed) {
  Env env(config, std::move(catalogue));
  env.reset(seed, Env::default_hazard_seed(seed));
  env.disable_hazards();
  return env;
}

// Flies a planner from `start`; the debris visited and its actions but a failing last one (with
// hazards, the Visits that only drew a hazard included: replaying them draws the same).
std::pair<int, std::vector<int>> fly(const Env& start, Planner& planner) {
  Env env = start;
  env.set_recording(true);
  play_episode(env, planner, 0);
  std::vector<int> actions;
  for (const auto& e : env.log().trace)
    if (e.reward >= 0.0) actions.push_back(e.action);
  return {env.visited_count(), actions};
}

}  // namespace

namespace {
// Steps `actions` from `env`; the debris visited (std::logic_error on a masked or failing action).
int replay(Env env, const std::vector<int>& actions, std::string* mission) {
  for (int a : actions) {
    if (env.done() || !env.valid(a))
      throw std::logic_error(fmt::format("replay: action {} is not valid at step {}", a, env.steps()));
    const StepResult r = env.step(a);
    if (r.reward < 0.0)
      throw std::logic_error(
          fmt::format("replay: action {} ended the mission ({})", a, reason_name(r.reason)));
  }
  if (mission) *mission = env.log().mission_string();
  return env.visited_count();
}
}  // namespace

int replay_hazard_free(const Config& config, std::shared_ptr<const Catalogue> catalogue, std::uint64_t seed,
                       const std::vector<int>& actions, std::string* mission) {
  return replay(hazard_free_start(config, std::move(catalogue), seed), actions, mission);
}

int replay_trial(const Config& config, std::shared_ptr<const Catalogue> catalogue,
                 std::uint64_t scenario_seed, std::uint64_t hazard_seed, const std::vector<int>& actions,
                 std::string* mission) {
  Env env(config, std::move(catalogue));
  env.reset(scenario_seed, hazard_seed);
  return replay(std::move(env), actions, mission);
}

std::vector<TrialBoundResult> bound_trials(const Config& config, std::shared_ptr<const Catalogue> catalogue,
                                           int test_case, std::uint64_t seed,
                                           const std::vector<std::uint64_t>& hazard_seeds,
                                           const BoundOptions& o, const BoundResult* case_bounds) {
  if (!(o.time_limit_s > 0.0))
    throw std::invalid_argument(
        fmt::format("bound: the time limit must be positive (got {})", o.time_limit_s));
  const auto t0 = Clock::now();
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  const Env hf = hazard_free_start(config, catalogue, seed);
  if (hf.n_debris() > 128)
    throw std::invalid_argument(
        fmt::format("bound: at most 128 debris per scenario (scenario.n_debris = {})", hf.n_debris()));
  const LegBounds direct(hf.scenario(), config, false, o.buckets);
  const LegBounds any(hf.scenario(), config, true, o.buckets);
  const int cap = config.env.max_steps;
  std::vector<TrialBoundResult> out;
  for (std::size_t t = 0; t < hazard_seeds.size(); ++t) {
    const auto t1 = Clock::now();
    const double share = (o.time_limit_s - since(t0)) / static_cast<double>(hazard_seeds.size() - t);
    TrialBoundResult res;
    res.test_case = test_case;
    res.trial = static_cast<int>(t);
    res.scenario_seed = seed;
    res.hazard_seed = hazard_seeds[t];
    Env root(config, catalogue);
    root.reset(seed, hazard_seeds[t]);
    root.set_recording(false);
    const std::vector<int> h = first_clear_attempts(root, std::min(cap, 64));
    std::vector<char> detour_into(root.n_debris(), 0);
    for (int j = 0; j < root.n_debris(); ++j) detour_into[j] = h[j] > 0;
    const LegBounds lb(direct, any, detour_into);
    // a first mission: the longest prefix of the hazard-free one whose visits are flown direct
    // (greedy-greedy's episode of the trial when that is longer)
    std::string replay_error;
    auto accept = [&](const std::vector<int>& actions) {
      try {
        std::string m;
        const int v = replay_trial(config, catalogue, seed, hazard_seeds[t], actions, &m);
        if (v > res.best_known || res.best_actions.empty()) {
          res.best_known = v;
          res.best_actions = actions;
          res.mission = m;
        }
        return true;
      } catch (const std::logic_error& e) {
        replay_error = e.what();  // a hazard left pending for a later attempt met the leg flown
        return false;
      }
    };
    {
      Mode greedy("greedy-greedy", std::make_unique<GreedySequence>(), std::make_unique<GreedyCA>());
      (void)accept(fly(root, greedy).second);
    }
    if (case_bounds) {
      std::vector<TrialMove> moves;
      for (int a : case_bounds->best_actions) {
        const int i = static_cast<int>(moves.size());
        if (a == root.actions().refuel()) moves.push_back({a, -1, 0});
        else if (a < root.n_debris() && h[a] <= i) moves.push_back({a, a, h[a]});
        else break;
      }
      for (bool late : {true, false})
        if (accept(trial_actions(root, moves, late))) break;
    }
    const RelaxedState rs = relaxed_state(root, lb);
    int ub = std::max(res.best_known, remaining_visits_bound(lb, rs, config));
    if (case_bounds) ub = std::max(res.best_known, std::min(ub, case_bounds->upper_bound));
    std::uint64_t nodes = 0;
    // Upward first (most of the time goes to refuting best + 1, which proves the best optimal):
    // each target found raises the best known; then, if time ran out before a refutation, downward
    // from the relaxation's bound with the rest of the share (the anytime bound).
    auto search_at = [&](int target, double until_s) {
      const Deadline dl{t1 +
                        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(until_s))};
      TrialSearch ts(lb, config, dl, h);
      std::vector<TrialMove> moves;
      const int r = ts.search(root, target, moves);
      nodes += ts.nodes();
      if (r == 1) {
        bool ok = false;
        for (bool late : {true, false})
          if ((ok = accept(trial_actions(root, moves, late)))) break;
        if (!ok) {
          fmt::print(stderr, "bound: case {} trial {}: a {}-visit sequence did not replay ({})\n", test_case,
                     t, target, replay_error);
          return -2;
        }
      }
      return r;
    };
    bool timed_out = false;
    while (res.best_known < ub) {
      const int r = search_at(res.best_known + 1, 0.7 * share);
      if (r == 0) ub = res.best_known;  // refuted: the best known is optimal
      if (r != 1) {
        timed_out = r == -1;
        break;  // refuted, out of time, or a sequence that did not replay (best + 1 not refuted)
      }
    }
    if (timed_out)
      while (ub > res.best_known + 1) {
        const int r = search_at(ub, share);
        if (r != 0) break;  // found (then the best known is ub: proven), out of time, or not replayed
        --ub;
      }
    res.upper_bound = ub;
    res.proven = ub == res.best_known;
    res.nodes = nodes;
    res.seconds = since(t1);
    out.push_back(std::move(res));
  }
  return out;
}

BoundResult bound_case(const Config& config, std::shared_ptr<const Catalogue> catalogue, int test_case,
                       std::uint64_t seed, const BoundOptions& o) {
  if (!(o.time_limit_s > 0.0))
    throw std::invalid_argument(
        fmt::format("bound: the time limit must be positive (got {})", o.time_limit_s));
  const auto t0 = Clock::now();
  BoundResult res;
  res.test_case = test_case;
  res.scenario_seed = seed;
  const Env start = hazard_free_start(config, catalogue, seed);
  if (start.n_debris() > 128)
    throw std::invalid_argument(
        fmt::format("bound: at most 128 debris per scenario (scenario.n_debris = {})", start.n_debris()));
  // every pair's departures, enumerated once for the leg tables and the time-expanded bound
  const DepartureTable departures(start.scenario(), config);
  const LegBounds direct(start.scenario(), departures, config, false, o.buckets);
  const LegBounds any(start.scenario(), departures, config, true, o.buckets);
  // 1. best known: greedy, then beam search with a wider beam, then the best_from planners
  {
    GreedySequence greedy;
    auto [v, acts] = fly(start, greedy);
    res.best_known = v;
    res.best_actions = acts;
    res.best_source = "greedy";
    BeamParams bp = config.beam;
    bp.width = o.beam_width;
    bp.depth = o.beam_depth;
    BeamSearch beam(bp);
    auto [vb, ab] = fly(start, beam);
    if (vb > res.best_known) {
      res.best_known = vb;
      res.best_actions = ab;
      res.best_source = "beam";
    }
    for (const BoundOptions::Source& from : o.best_from) {
      const std::unique_ptr<Planner> planner = from.make();
      auto [vp, ap] = fly(start, *planner);
      if (vp > res.best_known) {
        res.best_known = vp;
        res.best_actions = std::move(ap);
        res.best_source = from.name;
      }
    }
  }
  const double limit = o.time_limit_s;
  auto seconds = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  // 2. the hazard-free model: refute targets from the relaxation's bound down to best known + 1
  Env root = start;
  root.set_recording(false);
  const RelaxedState rs = relaxed_state(root, direct);
  int hf = remaining_visits_bound(direct, rs, config);
  // the bounds that follow time (every leg from the crossing it departs at): hazard-free, and with
  // every detour a hazard can force; each caps its search's first target
  int time_ub = start.n_debris();
  std::size_t time_memory = 0, hf_to_go_memory = 0;
  if (o.time_windows_s > 0.0) {
    TimeBoundOptions to;
    to.window_s = o.time_windows_s;
    to.time_limit_s = 0.5 * o.time_limit_s;  // the searches need the rest
    const TimeBoundResult tb = time_expanded_bounds(departures, config, to);
    time_memory = tb.memory_bytes;
    const int t_hf = tb.hazard_free;
    time_ub = tb.every_trial;
    if (t_hf < res.best_known || time_ub < t_hf)
      throw std::logic_error(
          fmt::format("bound: the time-expanded bounds {} and {} contradict a mission of {}", t_hf, time_ub,
                      res.best_known));
    hf = std::min(hf, t_hf);
  }
  if (hf > res.best_known) {  // else best known is proven already
    Deadline dl{t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(0.6 * limit))};
    // the programme backward without detours, to prune it (each level asks the deadline)
    const FuelToGo to_go(departures, config, false, hf, o.time_windows_s > 0.0 ? o.time_windows_s : 900.0,
                         [&] { return Clock::now() >= dl.at; });
    // the trial search with no hazards: every visit direct (first hazard-free attempt 0)
    TrialSearch ex(direct, config, dl, std::vector<int>(root.n_debris(), 0), &to_go);
    hf_to_go_memory = to_go.memory_bytes();
    while (hf > res.best_known) {
      std::vector<TrialMove> moves;
      const int r = ex.search(root, hf, moves);
      if (r < 0) break;
      if (r == 1) {
        res.best_known = hf;
        res.best_actions.clear();
        for (const auto& m : moves) res.best_actions.push_back(m.action);
        res.best_source = "search";
        break;
      }
      --hf;  // no mission of hf visits
    }
    res.nodes = ex.nodes();
  }
  // 3. every trial: the relaxation with detours, solved from its bound down
  const RelaxedState ra = relaxed_state(root, any);
  int ub = std::max(res.best_known, std::min(time_ub, remaining_visits_bound(any, ra, config)));
  {
    Deadline dl{t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(limit))};
    RelaxedSearch rx(any, config, dl, o.memory_limit_bytes);
    res.upper_bound_exact = false;
    while (true) {
      if (ub <= res.best_known) {
        res.upper_bound_exact = true;
        break;
      }
      const int r = rx.search(ra, ub);
      if (r < 0) break;
      if (r == 1) {
        res.upper_bound_exact = true;
        break;
      }
      --ub;
    }
    res.relaxed_nodes = rx.nodes();
    // 4. every trial again, each leg from the crossing it departs at: from the bound down, in the
    // time left
    std::size_t every_memory = 0;
    if (ub > res.best_known) {
      // the programme backward first (each level asks the deadline), then the search it prunes
      const FuelToGo to_go(departures, config, true, ub, o.time_windows_s > 0.0 ? o.time_windows_s : 900.0,
                           [&] { return Clock::now() >= dl.at; });
      EveryTrialSearch es(departures, any, to_go, config, dl, o.memory_limit_bytes);
      while (ub > res.best_known) {
        const int r = es.search(ra, ub);
        if (r != 0) {
          res.upper_bound_exact = r == 1;
          break;
        }
        --ub;  // no mission of any trial visits ub
        res.upper_bound_exact = ub <= res.best_known;
      }
      res.relaxed_nodes += es.nodes();
      every_memory = es.peak_memory() + to_go.memory_bytes();
    }
    // the tables kept throughout, and the largest of the programme's and the searches' own
    res.memory_bytes = departures.memory_bytes() + direct.memory_bytes() + any.memory_bytes() +
                       std::max({time_memory, hf_to_go_memory, rx.peak_memory(), every_memory});
  }
  res.upper_bound = ub;
  res.hazard_free_bound = std::min(hf, ub);
  res.proven = res.hazard_free_bound == res.best_known;
  // 5. the best known mission, replayed
  const int replayed = replay_hazard_free(config, catalogue, seed, res.best_actions, &res.mission);
  if (replayed != res.best_known)
    throw std::logic_error(
        fmt::format("bound: the best mission replays to {} visits, not {}", replayed, res.best_known));
  res.seconds = seconds();
  return res;
}

}  // namespace kessler
