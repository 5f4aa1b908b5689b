#include "kessler/plan/time_bound.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace kessler {

namespace {
constexpr double INF = std::numeric_limits<double>::infinity();
}  // namespace

namespace {
// What is known of the missions in one state (visits, node, eligibility, window): per debris
// visited before the last one (`q`), the most fuel of those missions, for the K debris with the
// most fuel; `rest`: the most fuel of the others (their debris before the last could be any). A leg
// into j may use every entry but j's (no A -> B -> A), and the rest. NONE: no debris before.
struct Cell {
  static constexpr int K = 4;
  std::array<double, K> f{-INF, -INF, -INF, -INF};  // in decreasing order
  std::array<int, K> q{-1, -1, -1, -1};
  double rest = -INF;
  void keep(double fuel, int prev) {
    int k = 0;
    while (k < K && q[k] != prev) ++k;
    if (k < K) {  // this debris before has an entry: raise it
      if (fuel <= f[k]) return;
    } else {  // a new one, in place of the least entry, which goes to the rest
      k = K - 1;
      if (fuel <= f[k]) {
        rest = std::max(rest, fuel);
        return;
      }
      rest = std::max(rest, f[k]);
      q[k] = prev;
    }
    f[k] = fuel;
    for (; k > 0 && f[k] > f[k - 1]; --k) {
      std::swap(f[k], f[k - 1]);
      std::swap(q[k], q[k - 1]);
    }
  }
  // the most fuel of the missions that may fly into j
  [[nodiscard]] double usable(int j) const {
    double best = rest;
    for (int k = 0; k < K; ++k)
      if (q[k] != j) best = std::max(best, f[k]);
    return best;
  }
  [[nodiscard]] bool reached() const { return f[0] > -INF || rest > -INF; }
  [[nodiscard]] double most() const { return std::max(f[0], rest); }
};

// The dynamic programme over the visits, with or without the detours; -1 when stopped by `late`.
template <class Late>
int solve(const DepartureTable& legs, int n, int n_depots, const Config& c, const TimeBoundOptions& o,
          bool detours, const Late& late, std::size_t& memory) {
  const int nodes = n + n_depots, NONE = nodes;
  const double t_max = c.t_max(), F = c.dv_max(), service = c.depot.service_time_h * 3600.0;
  const bool tanker = c.depot.refuel == "tanker";
  const int W = static_cast<int>(std::ceil(t_max / o.window_s)) + 1;
  auto window = [&](double t) { return std::clamp(static_cast<int>(std::floor(t / o.window_s)), 0, W - 1); };
  // [(e * nodes + node) * W + w]: the states with m visits on `node` (debris or depot), refuel
  // eligibility e and their time in window w
  const std::size_t size = static_cast<std::size_t>(2) * nodes * W;
  std::vector<Cell> cur(size), next(size);
  memory = std::max(memory, 2 * size * sizeof(Cell));
  auto at = [&](std::vector<Cell>& v, int e, int node, int w) -> Cell& {
    return v[(static_cast<std::size_t>(e) * nodes + node) * W + w];
  };
  // Every leg from `from` to `to` that a state in window w can fly: the crossings from the window's
  // start to the first one at or after its end, direct and (with detours) every detour.
  // fn(arrival_lo, arrival_hi, dv): the leg arrives in [arrival_lo, arrival_hi].
  auto each_leg = [&](int from, int to, int w, auto&& fn) {
    for_each_departure(legs(from, to), w * o.window_s, (w + 1) * o.window_s, detours, fn);
  };
  // children: into every window the arrival interval meets (those by T_max)
  // whether a transition reached any state of the next level (every keep() reaches its cell)
  bool next_reached = true;  // level 0: the start
  auto child = [&](std::vector<Cell>& v, int e, int node, double a_lo, double a_hi, double fuel, int q) {
    if (!(a_lo <= t_max + BOUND_TIME_SLACK) || fuel < -1e-9) return;
    next_reached = true;
    const int w_hi = a_hi < t_max ? window(a_hi) : W - 1;
    for (int w = window(a_lo); w <= w_hi; ++w) at(v, e, node, w).keep(fuel, q);
  };

  int bound = 0;
  at(cur, 0, n, 0).keep(F, NONE);  // docked at the first depot at t = 0, a full tank
  for (int m = 0;; ++m) {
    // refuels keep the visits: from eligible states on debris into ineligible ones
    for (int i = 0; i < n; ++i)
      for (int w = 0; w < W; ++w) {
        const Cell s = at(cur, 1, i, w);
        if (!s.reached()) continue;
        if (tanker) {  // on the same debris, coasting through the service: the debris before stays
          const double lo = w * o.window_s + service, hi = (w + 1) * o.window_s + service;
          if (lo <= t_max + BOUND_TIME_SLACK)
            for (int x = window(lo); x <= window(hi); ++x) {
              Cell& t = at(cur, 0, i, x);
              for (int k = 0; k < Cell::K; ++k)
                if (s.f[k] > -INF) t.keep(F, s.q[k]);
              if (s.rest > -INF) t.keep(F, NONE);
            }
          continue;
        }
        for (int d = 0; d < n_depots; ++d)  // any depot (the model takes the cheapest)
          each_leg(i, n + d, w, [&](double a_lo, double a_hi, double dv) {
            if (dv <= s.most() + 1e-9) child(cur, 0, n + d, a_lo + service, a_hi + service, F, i);
          });
      }
    if (!next_reached) break;  // (a refuel only leaves a reached state)
    bound = m;
    if (m >= n) break;
    if (late()) return -1;
    std::fill(next.begin(), next.end(), Cell{});
    next_reached = false;
    for (int e = 0; e < 2; ++e)
      for (int i = 0; i < nodes; ++i)
        for (int w = 0; w < W; ++w) {
          const Cell s = at(cur, e, i, w);
          if (!s.reached()) continue;
          for (int j = 0; j < n; ++j) {
            if (j == i) continue;
            const double f = s.usable(j);
            if (f == -INF) continue;
            each_leg(i, j, w, [&](double a_lo, double a_hi, double dv) {
              if (!(dv <= f + 1e-9)) return;
              if (i < n) {  // from a debris: it is the one before j
                child(next, 1, j, a_lo, a_hi, f - dv, i);
                return;
              }
              // from a depot: the debris before the refuel is, entry by entry
              for (int k = 0; k < Cell::K; ++k)
                if (s.q[k] != j && s.f[k] > -INF) child(next, 1, j, a_lo, a_hi, s.f[k] - dv, s.q[k]);
              if (s.rest > -INF) child(next, 1, j, a_lo, a_hi, s.rest - dv, NONE);
            });
          }
        }
    std::swap(cur, next);
  }
  return bound;
}
}  // namespace

TimeBoundResult time_expanded_bounds(const Scenario& sc, const Config& c, const TimeBoundOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const DepartureTable legs(sc, c);
  TimeBoundOptions left = o;
  left.time_limit_s -= std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  TimeBoundResult res = time_expanded_bounds(legs, c, left);
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return res;
}

TimeBoundResult time_expanded_bounds(const DepartureTable& legs, const Config& c, const TimeBoundOptions& o) {
  if (!(o.window_s > 0.0))
    throw std::invalid_argument(
        fmt::format("time_expanded_bounds: the window must be positive (got {} s)", o.window_s));
  const auto start = std::chrono::steady_clock::now();
  const int n = legs.n_debris();
  const int n_depots = legs.nodes() - n;
  auto seconds = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  auto late = [&] { return seconds() > o.time_limit_s; };
  TimeBoundResult res;
  auto stopped = [&] {
    res.hazard_free = res.every_trial = n;
    res.complete = false;
    res.seconds = seconds();
    return res;
  };
  if (late()) return stopped();
  res.hazard_free = solve(legs, n, n_depots, c, o, false, late, res.memory_bytes);
  if (res.hazard_free < 0) return stopped();
  res.every_trial = solve(legs, n, n_depots, c, o, true, late, res.memory_bytes);
  if (res.every_trial < 0) return stopped();
  res.seconds = seconds();
  return res;
}

int FuelToGo::window(double t) const {
  return std::clamp(static_cast<int>(std::floor(t / m_window_s)), 0, m_windows - 1);
}

FuelToGo::FuelToGo(const DepartureTable& legs, const Config& c, bool detours, int m_max, double window_s,
                   const std::function<bool()>& late)
    : m_nodes(legs.nodes()), m_window_s(window_s), m_t_max(c.t_max()) {
  if (!(window_s > 0.0))
    throw std::invalid_argument(fmt::format("FuelToGo: the window must be positive (got {} s)", window_s));
  const int n = legs.n_debris(), n_depots = m_nodes - n;
  const double F = c.dv_max(), service = c.depot.service_time_h * 3600.0;
  const bool tanker = c.depot.refuel == "tanker";
  m_windows = static_cast<int>(std::ceil(m_t_max / window_s)) + 1;
  const int W = m_windows;
  m_need.assign(index(std::max(0, m_max) + 1, 0, 0, 0), 0.0F);  // level 0: nothing more to fly
  // a float no greater than x (the table is a lower bound)
  auto down = [](double x) {
    if (!std::isfinite(x)) return std::numeric_limits<float>::infinity();
    const auto f = static_cast<float>(x);
    return static_cast<double>(f) > x ? std::nextafter(f, -std::numeric_limits<float>::infinity()) : f;
  };
  m_levels = 1;
  for (int m = 1; m <= m_max; ++m) {
    if (late && late()) {
      m_complete = false;
      return;
    }
    // windows from the last: a refuel arrives in a later window of the same level
    for (int w = W - 1; w >= 0; --w) {
      const double lo = w * window_s, hi = (w + 1) * window_s;
      for (int i = 0; i < m_nodes; ++i) {
        // a visit first (any debris but the one the servicer is on), then m - 1 more from it
        double visit = INF;
        for (int j = 0; j < n; ++j) {
          if (j == i) continue;
          for_each_departure(legs(i, j), lo, hi, detours, [&](double a_lo, double a_hi, double dv) {
            if (!(a_lo <= m_t_max + BOUND_TIME_SLACK) || !(dv < visit)) return;
            visit = std::min(visit, dv + static_cast<double>(least(m - 1, 1, j, a_lo, a_hi)));
          });
        }
        m_need[index(m, 0, i, w)] = down(visit);
        if (i >= n) {  // at a depot: no refuel to make (ineligible)
          m_need[index(m, 1, i, w)] = down(visit);
          continue;
        }
        // eligible: or a refuel first, then m visits with a full tank
        double refuel = INF;
        if (tanker) {
          if (lo + service <= m_t_max + BOUND_TIME_SLACK && least(m, 0, i, lo + service, hi + service) <= F)
            refuel = 0.0;
        } else {
          for (int d = 0; d < n_depots; ++d)
            for_each_departure(legs(i, n + d), lo, hi, false, [&](double a_lo, double a_hi, double dv) {
              if (!(a_lo + service <= m_t_max + BOUND_TIME_SLACK) || !(dv < refuel)) return;
              if (least(m, 0, n + d, a_lo + service, a_hi + service) <= F) refuel = dv;
            });
        }
        m_need[index(m, 1, i, w)] = down(std::min(visit, refuel));
      }
    }
    m_levels = m + 1;
  }
}

float FuelToGo::least(int m, int e, int node, double lo, double hi) const {
  float best = std::numeric_limits<float>::infinity();
  const int w_hi = hi < m_t_max ? window(hi) : m_windows - 1;
  for (int w = window(lo); w <= w_hi; ++w) best = std::min(best, m_need[index(m, e, node, w)]);
  return best;
}

double FuelToGo::need(int m, int node, bool eligible, double lo, double hi) const {
  if (m <= 0 || m >= m_levels) return 0.0;
  return least(m, eligible ? 1 : 0, node, lo, hi);
}

}  // namespace kessler
