#include "kessler/plan/time_bound.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "kessler/astro/elements.hpp"
#include "kessler/mission/transfer.hpp"
#include "kessler/plan/bound.hpp"

namespace kessler {

namespace {
constexpr double INF = std::numeric_limits<double>::infinity();
constexpr double DV_SLACK = 1e-9;       // km/s, as LegBounds
constexpr double TIME_SLACK = 1e-3;     // s
constexpr double CROSSING_SLACK = 1.0;  // s: a crossing this close to a window's edge counts on both sides
constexpr double CELL = astro::TWO_PI / PhasingCells::CELLS;
}  // namespace

PhasingCells::PhasingCells(double r, const Config& c) : m_cells(CELLS) {
  for (int i = 0; i < CELLS; ++i)
    m_cells[i] = phasing_lower_bound(r, i * CELL,
                                     i + 1 == CELLS ? std::nextafter(astro::TWO_PI, 0.0) : (i + 1) * CELL, c);
}

PhasingBound PhasingCells::over(double lo, double hi) const {
  const int first = static_cast<int>(std::floor(lo / CELL)), last = static_cast<int>(std::floor(hi / CELL));
  PhasingBound b{INF, INF, 0.0};
  for (int i = first; i <= std::min(last, first + CELLS - 1); ++i) {
    const PhasingBound& x = m_cells[static_cast<std::size_t>(((i % CELLS) + CELLS) % CELLS)];
    b.dv = std::min(b.dv, x.dv);
    b.time = std::min(b.time, x.time);
    b.time_max = std::max(b.time_max, x.time_max);
  }
  return b;
}

DepartureLegs departure_legs(const CircularOrbit& A, const CircularOrbit& B, const Config& c,
                             const PhasingCells* detours) {
  DepartureLegs p;
  const auto leg = transfer_leg(A, B);
  const Vec3 nodes = A.h.cross(B.h);
  const double theta = std::atan2(nodes.norm(), std::clamp(A.h.dot(B.h), -1.0, 1.0));
  const double max_km = c.hazard.max_detour_km;
  // the detour's Hohmann part and correction: the least dv over the offsets, and the least and
  // greatest time (both grow with the offset)
  double t_short = 0.0, t_long = 0.0;
  if (detours) {
    p.detour_hohmann = detour_hohmann_dv(A.a, B.a, std::min(theta, astro::PI), max_km);
    t_short = astro::hohmann_plane_change(A.a, B.a - max_km, std::min(theta, astro::PI)).tof +
              astro::hohmann(B.a - max_km, B.a).tof;
    t_long = astro::hohmann_plane_change(A.a, B.a + max_km, std::min(theta, astro::PI)).tof +
             astro::hohmann(B.a + max_km, B.a).tof;
    p.detour_tof = t_short;
  }
  if (!(theta > c.transfer.plane_tolerance_rad)) {
    p.coplanar = true;
    p.hohmann_dv = leg.dv_total;
    p.hohmann_tof = leg.tof;
    return p;
  }
  const Vec3 N = nodes / nodes.norm();
  p.half = astro::PI / A.n;
  p.t0 = std::fmod(astro::wrap_two_pi(A.angle_of(N) - A.u0), astro::PI) / A.n;
  // the detour's arrival lead relative to the direct one (as LegBounds)
  const double d_lo = B.n * (t_short - leg.tof) - astro::PI, d_hi = B.n * (t_long - leg.tof) - astro::PI;
  for (double tc = p.t0; tc <= c.t_max(); tc += p.half) {
    const double t_eval = std::max(0.0, tc - 0.5);
    const TransferCost cost = transfer_cost(A, B, t_eval, c, leg);
    p.dv.push_back(cost.dv - DV_SLACK);
    p.dur.push_back(cost.duration - (tc - t_eval) - TIME_SLACK);
    if (!detours) continue;
    const Vec3 d_dep = A.direction_at_u(A.u_at(tc));
    const double lead = astro::wrap_two_pi(B.u_at(tc + leg.tof) - B.angle_of(-1.0 * d_dep));
    const PhasingBound ph = detours->over(lead + d_lo, lead + d_hi);
    p.detour_dv.push_back(p.detour_hohmann + ph.dv - DV_SLACK);
    p.detour_lo.push_back(t_short + ph.time - TIME_SLACK);
    p.detour_hi.push_back(t_long + ph.time_max + TIME_SLACK);
  }
  return p;
}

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
int solve(const std::vector<DepartureLegs>& legs, int n, int n_depots, const Config& c,
          const TimeBoundOptions& o, bool detours, const Late& late) {
  const int nodes = n + n_depots, NONE = nodes;
  const double t_max = c.t_max(), F = c.dv_max(), service = c.depot.service_time_h * 3600.0;
  const bool tanker = c.depot.refuel == "tanker";
  const int W = static_cast<int>(std::ceil(t_max / o.window_s)) + 1;
  auto window = [&](double t) { return std::clamp(static_cast<int>(std::floor(t / o.window_s)), 0, W - 1); };
  // [(e * nodes + node) * W + w]: the states with m visits on `node` (debris or depot), refuel
  // eligibility e and their time in window w
  const std::size_t size = static_cast<std::size_t>(2) * nodes * W;
  std::vector<Cell> cur(size), next(size);
  auto at = [&](std::vector<Cell>& v, int e, int node, int w) -> Cell& {
    return v[(static_cast<std::size_t>(e) * nodes + node) * W + w];
  };
  // Every leg from `from` to `to` that a state in window w can fly: the crossings from the window's
  // start to the first one at or after its end, direct and (with detours) every detour.
  // fn(arrival_lo, arrival_hi, dv): the leg arrives in [arrival_lo, arrival_hi].
  auto each_leg = [&](int from, int to, int w, auto&& fn) {
    const DepartureLegs& p = legs[static_cast<std::size_t>(from) * nodes + to];
    const double lo = w * o.window_s, hi = (w + 1) * o.window_s;
    if (p.coplanar) {  // a departure at once: any arrival from then on
      fn(lo + p.hohmann_tof, INF, p.hohmann_dv);
      if (detours && p.detour_hohmann < INF) fn(lo + p.detour_tof, INF, p.detour_hohmann);
      return;
    }
    if (p.dv.empty()) return;
    const int k_lo = std::max(0, static_cast<int>(std::ceil((lo - CROSSING_SLACK - p.t0) / p.half)));
    const int k_hi = std::min(static_cast<int>(p.dv.size()) - 1,
                              static_cast<int>(std::ceil((hi + CROSSING_SLACK - p.t0) / p.half)));
    for (int k = k_lo; k <= k_hi; ++k) {
      const double tc = p.t0 + k * p.half;
      fn(tc + p.dur[k], tc + p.dur[k], p.dv[k]);
      if (detours && !p.detour_dv.empty()) fn(tc + p.detour_lo[k], tc + p.detour_hi[k], p.detour_dv[k]);
    }
  };
  // children: into every window the arrival interval meets (those by T_max)
  auto child = [&](std::vector<Cell>& v, int e, int node, double a_lo, double a_hi, double fuel, int q) {
    if (!(a_lo <= t_max + TIME_SLACK) || fuel < -1e-9) return;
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
          if (lo <= t_max + TIME_SLACK)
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
    if (std::none_of(cur.begin(), cur.end(), [](const Cell& x) { return x.reached(); })) break;
    bound = m;
    if (m >= n) break;
    if (late()) return -1;
    std::fill(next.begin(), next.end(), Cell{});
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
  if (!(o.window_s > 0.0))
    throw std::invalid_argument(
        fmt::format("time_expanded_bounds: the window must be positive (got {} s)", o.window_s));
  const auto start = std::chrono::steady_clock::now();
  const int n = static_cast<int>(sc.debris.size());
  const int n_depots = static_cast<int>(sc.depots.size());
  const int nodes = n + n_depots;
  auto orbit = [&](int node) -> const CircularOrbit& {
    return node < n ? sc.debris[node].orbit : sc.depots[node - n];
  };
  std::vector<PhasingCells> cells;
  cells.reserve(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) cells.emplace_back(sc.debris[j].orbit.a, c);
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
  std::vector<DepartureLegs> legs(static_cast<std::size_t>(nodes) * nodes);
  for (int a = 0; a < nodes; ++a) {
    if (late()) return stopped();
    for (int b = 0; b < nodes; ++b)
      if (a != b && (a < n || b < n))
        legs[static_cast<std::size_t>(a) * nodes + b] =
            departure_legs(orbit(a), orbit(b), c, b < n ? &cells[static_cast<std::size_t>(b)] : nullptr);
  }
  res.hazard_free = solve(legs, n, n_depots, c, o, false, late);
  if (res.hazard_free < 0) return stopped();
  res.every_trial = solve(legs, n, n_depots, c, o, true, late);
  if (res.every_trial < 0) return stopped();
  res.seconds = seconds();
  return res;
}

}  // namespace kessler
