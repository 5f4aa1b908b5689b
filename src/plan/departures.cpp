#include "kessler/plan/departures.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "kessler/astro/elements.hpp"

namespace kessler {

namespace {
constexpr double INF = std::numeric_limits<double>::infinity();
constexpr double DETOUR_GRID_KM = 0.25;
constexpr double CELL = astro::TWO_PI / PhasingCells::CELLS;

std::size_t bytes(const std::vector<double>& v) { return v.capacity() * sizeof(double); }
}  // namespace

// On a grid of DETOUR_GRID_KM, lowered by twice the largest step between grid neighbours (the
// function is smooth: it cannot dip further between two grid points).
double detour_hohmann_dv(double r_from, double r_to, double theta, double max_km) {
  double best = INF, worst_step = 0.0, prev = NAN;
  for (double dr = -max_km; dr <= max_km + 1e-9; dr += DETOUR_GRID_KM) {
    const double h = astro::hohmann_plane_change(r_from, r_to + dr, theta).dv_total +
                     (dr == 0.0 ? 0.0 : astro::hohmann(r_to + dr, r_to).dv_total);
    best = std::min(best, h);
    if (!std::isnan(prev)) worst_step = std::max(worst_step, std::abs(h - prev));
    prev = h;
  }
  return std::max(0.0, best - 2.0 * worst_step);
}

PhasingCells::PhasingCells(double r, const Config& c) : m_cells(CELLS), m_first(CELLS + 1, 0) {
  std::vector<PhasingOption> options;
  for (int i = 0; i < CELLS; ++i) {
    phasing_options(r, i * CELL, i + 1 == CELLS ? std::nextafter(astro::TWO_PI, 0.0) : (i + 1) * CELL, c,
                    options);
    m_cells[i] = fold(options);  // the cell's bound, as phasing_lower_bound's
    m_options.insert(m_options.end(), options.begin(), options.end());
    m_first[i + 1] = static_cast<std::uint32_t>(m_options.size());
  }
}

void PhasingCells::options_over(double lo, double hi, std::vector<PhasingOption>& out) const {
  out.clear();
  const int first = static_cast<int>(std::floor(lo / CELL)), last = static_cast<int>(std::floor(hi / CELL));
  for (int i = first; i <= std::min(last, first + CELLS - 1); ++i) {
    const auto cell = static_cast<std::size_t>(((i % CELLS) + CELLS) % CELLS);
    for (std::uint32_t x = m_first[cell]; x < m_first[cell + 1]; ++x) {
      const PhasingOption& o = m_options[x];
      auto it = std::find_if(out.begin(), out.end(), [&](const PhasingOption& q) { return q.id == o.id; });
      if (it == out.end()) {
        out.push_back(o);
        continue;
      }
      it->dv = std::min(it->dv, o.dv);
      it->time = std::min(it->time, o.time);
      it->time_max = std::max(it->time_max, o.time_max);
    }
  }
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

DepartureLegs departure_legs(const CircularOrbit& A, const CircularOrbit& B, const Config& c, bool detours,
                             const PhasingCells* cells) {
  if (detours && !cells)
    throw std::invalid_argument("departure_legs: detours need the target's phasing cells");
  DepartureLegs p;
  const auto leg = transfer_leg(A, B);
  const Vec3 nodes = A.h.cross(B.h);
  const double theta = std::atan2(nodes.norm(), std::clamp(A.h.dot(B.h), -1.0, 1.0));  // as the model's
  const double max_km = c.hazard.max_detour_km;
  // the detour's Hohmann part and correction: the least dv over the offsets, and the least and
  // greatest time (both grow with the offset)
  if (detours) {
    p.detour_hohmann = detour_hohmann_dv(A.a, B.a, std::min(theta, astro::PI), max_km);
    p.detour_tof = astro::hohmann_plane_change(A.a, B.a - max_km, std::min(theta, astro::PI)).tof +
                   astro::hohmann(B.a - max_km, B.a).tof;
    p.detour_tof_max = astro::hohmann_plane_change(A.a, B.a + max_km, std::min(theta, astro::PI)).tof +
                       astro::hohmann(B.a + max_km, B.a).tof;
  }
  if (!(theta > c.transfer.plane_tolerance_rad)) {
    // coplanar: departure at once, any lead can arrive; only the Hohmann parts are bounded
    p.coplanar = true;
    p.hohmann_dv = leg.dv_total;
    p.hohmann_tof = leg.tof;
    return p;
  }
  const Vec3 N = nodes / nodes.norm();
  p.half = astro::PI / A.n;  // between crossings of +N and -N
  p.t0 = std::fmod(astro::wrap_two_pi(A.angle_of(N) - A.u0), astro::PI) / A.n;
  // The lead of the detour arrival relative to the direct one: the detour's Hohmann leg and the
  // correction back take T1(dr) + T2(dr) instead of T1(0), and arrive on the other node.
  const double d_lo = B.n * (p.detour_tof - leg.tof) - astro::PI;
  const double d_hi = B.n * (p.detour_tof_max - leg.tof) - astro::PI;
  std::vector<PhasingOption> options;
  for (double tc = p.t0; tc <= c.t_max(); tc += p.half) {
    const double t_eval = std::max(0.0, tc - 0.5);
    const TransferCost cost = transfer_cost(A, B, t_eval, c, leg);
    p.dv.push_back(cost.dv - BOUND_DV_SLACK);
    p.dur.push_back(cost.duration - (tc - t_eval) - BOUND_TIME_SLACK);
    if (!detours) continue;
    // direct arrival lead: the target's angle past the node opposite the departure
    const Vec3 d_dep = A.direction_at_u(A.u_at(tc));
    const double lead = astro::wrap_two_pi(B.u_at(tc + leg.tof) - B.angle_of(-1.0 * d_dep));
    const PhasingBound ph = cells->over(lead + d_lo, lead + d_hi);
    p.detour_dv.push_back(p.detour_hohmann + ph.dv - BOUND_DV_SLACK);
    p.detour_lo.push_back(p.detour_tof + ph.time - BOUND_TIME_SLACK);
    p.detour_hi.push_back(p.detour_tof_max + ph.time_max + BOUND_TIME_SLACK);
    cells->options_over(lead + d_lo, lead + d_hi, options);
    if (p.detour_first.empty()) p.detour_first.push_back(0);
    for (const PhasingOption& o : options)
      p.detour_options.push_back({p.detour_hohmann + o.dv - BOUND_DV_SLACK,
                                  p.detour_tof + o.time - BOUND_TIME_SLACK,
                                  p.detour_tof_max + o.time_max + BOUND_TIME_SLACK});
    p.detour_first.push_back(static_cast<std::uint32_t>(p.detour_options.size()));
  }
  return p;
}

DepartureTable::DepartureTable(const Scenario& sc, const Config& c)
    : m_n(static_cast<int>(sc.debris.size())),
      m_nodes(m_n + static_cast<int>(sc.depots.size())),
      m_legs(static_cast<std::size_t>(m_nodes) * m_nodes) {
  auto orbit = [&](int node) -> const CircularOrbit& {
    return node < m_n ? sc.debris[node].orbit : sc.depots[node - m_n];
  };
  std::vector<PhasingCells> cells;
  cells.reserve(static_cast<std::size_t>(m_n));
  for (int j = 0; j < m_n; ++j) cells.emplace_back(sc.debris[j].orbit.a, c);
  for (int a = 0; a < m_nodes; ++a)
    for (int b = 0; b < m_nodes; ++b)
      if (a != b && (a < m_n || b < m_n))
        m_legs[static_cast<std::size_t>(a) * m_nodes + b] = departure_legs(
            orbit(a), orbit(b), c, b < m_n, b < m_n ? &cells[static_cast<std::size_t>(b)] : nullptr);
}

std::size_t DepartureTable::memory_bytes() const {
  std::size_t s = m_legs.capacity() * sizeof(DepartureLegs);
  for (const DepartureLegs& p : m_legs)
    s += bytes(p.dv) + bytes(p.dur) + bytes(p.detour_dv) + bytes(p.detour_lo) + bytes(p.detour_hi) +
         p.detour_first.capacity() * sizeof(std::uint32_t) +
         p.detour_options.capacity() * sizeof(DetourOption);
  return s;
}

}  // namespace kessler
