#pragma once
// The legs the model can fly between two orbits, departure by departure: the one enumeration of
// the planes' crossings that both bounds are built from (the leg tables of bound.hpp keep their
// least costs per time bucket, the time-expanded bound of time_bound.hpp every crossing's own;
// docs/bounds.md).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/mission/transfer.hpp"

namespace kessler {

// Rounding allowances: a bound is lowered by these so that the float arithmetic of the model (a
// departure evaluated half a second before its crossing) can never put a real leg below it.
inline constexpr double BOUND_DV_SLACK = 1e-9;    // km/s
inline constexpr double BOUND_TIME_SLACK = 1e-3;  // s

// A lower bound of a detour's Hohmann part (the leg to r_to + dr with the plane change theta, then
// the coplanar correction back to r_to) over every offset dr in [-max_km, max_km].
[[nodiscard]] double detour_hohmann_dv(double r_from, double r_to, double theta, double max_km);

// The phasing bounds of one target radius over the leads, cell by cell (1,024 cells of 2 pi): the
// bound over an interval of leads is the least (and, for the greatest time, the greatest) over the
// cells it meets, each cell's bound (phasing_lower_bound) holding for every lead in it. Far cheaper
// than a bound per interval, and the cells are narrow beside a detour's interval of leads.
class PhasingCells {
 public:
  static constexpr int CELLS = 1024;
  PhasingCells(double r, const Config& config);
  // over the leads [lo, hi]; either may lie outside [0, 2 pi) (leads wrap)
  [[nodiscard]] PhasingBound over(double lo, double hi) const;
  // The same option by option (phasing_options): each option that the model can choose in a cell
  // the interval meets, with its least dv and least and greatest time over those cells.
  void options_over(double lo, double hi, std::vector<PhasingOption>& out) const;

 private:
  // each cell's fold of its options, kept beside them for over()'s speed
  std::vector<PhasingBound> m_cells;
  // the options of cell i: m_options[m_first[i] .. m_first[i + 1])
  std::vector<std::uint32_t> m_first;
  std::vector<PhasingOption> m_options;
};

// Every departure of one ordered pair of orbits: the planes' crossings t0 + k * half up to T_max
// (without a wait action a leg departs at the first one after the time it starts from), the dv and
// the duration from the crossing of the leg the model flies from each (lowered by the rounding
// allowances), or, for coplanar orbits, a departure at once with only the Hohmann part known.
// With detours (which need the target's phasing cells), also the Hohmann part of any
// collision-avoidance detour (offset up to max_detour_km either side: its least dv and its shortest
// and longest time) and per crossing the least dv of any detour from it and an interval holding its
// duration: the phasing over the cells that the interval of arrival leads of its detours meets;
// and, per crossing, the same per phasing option the model can choose for those leads (its dv
// bound and an interval holding its duration: a detour from that crossing is one of them).
struct DetourOption {
  double dv = 0.0, lo = 0.0, hi = 0.0;
};
struct DepartureLegs {
  static constexpr double INF = std::numeric_limits<double>::infinity();
  bool coplanar = false;
  double t0 = 0.0, half = 0.0;
  std::vector<double> dv, dur;
  double hohmann_dv = INF, hohmann_tof = INF;
  // with detours
  double detour_hohmann = INF, detour_tof = INF, detour_tof_max = INF;
  // per crossing, any detour's bound (the cells' fold over the arrival leads: the leg tables read
  // these). Not the fold of the options below: a cell with no feasible option folds to time 0,
  // which can lower detour_lo under every option's lo.
  std::vector<double> detour_dv, detour_lo, detour_hi;
  // crossing k's options: detour_options[detour_first[k] .. detour_first[k + 1])
  std::vector<std::uint32_t> detour_first;
  std::vector<DetourOption> detour_options;
};
[[nodiscard]] DepartureLegs departure_legs(const CircularOrbit& from, const CircularOrbit& to,
                                           const Config& config, bool detours,
                                           const PhasingCells* cells = nullptr);

// Every leg a servicer whose time lies in [lo, hi] can fly from one pair's departures: from each
// crossing from lo to the first at or after hi (CROSSING_SLACK each side), the direct leg and, with
// detours, each phasing option's detour; for coplanar orbits (a departure at once, only the Hohmann
// part known) the Hohmann parts, arriving any time from lo + their time on (arrival_hi infinite).
// fn(arrival_lo, arrival_hi, dv): that leg arrives in [arrival_lo, arrival_hi], costing at least dv.
inline constexpr double CROSSING_SLACK = 1.0;  // s: a crossing this close to lo or hi counts on both sides
template <class Fn>
void for_each_departure(const DepartureLegs& p, double lo, double hi, bool detours, Fn&& fn) {
  if (p.coplanar) {
    fn(lo + p.hohmann_tof, DepartureLegs::INF, p.hohmann_dv);
    if (detours && p.detour_hohmann < DepartureLegs::INF)
      fn(lo + p.detour_tof, DepartureLegs::INF, p.detour_hohmann);
    return;
  }
  if (p.dv.empty()) return;
  const int k_lo = std::max(0, static_cast<int>(std::ceil((lo - CROSSING_SLACK - p.t0) / p.half)));
  const int k_hi = std::min(static_cast<int>(p.dv.size()) - 1,
                            static_cast<int>(std::ceil((hi + CROSSING_SLACK - p.t0) / p.half)));
  for (int k = k_lo; k <= k_hi; ++k) {
    const double tc = p.t0 + k * p.half;
    fn(tc + p.dur[k], tc + p.dur[k], p.dv[k]);
    if (!detours || p.detour_first.empty()) continue;
    // a detour from the crossing: by the phasing option the model chooses for its arrival lead
    for (std::uint32_t x = p.detour_first[k]; x < p.detour_first[k + 1]; ++x) {
      const DetourOption& d = p.detour_options[x];
      fn(tc + d.lo, tc + d.hi, d.dv);
    }
  }
}

// The departures of every ordered pair of a scenario's nodes (debris 0..n-1, then the depots; no
// leg between two depots), with the detours of every leg into a debris and their phasing cells.
class DepartureTable {
 public:
  DepartureTable(const Scenario& scenario, const Config& config);
  [[nodiscard]] int n_debris() const { return m_n; }
  [[nodiscard]] int nodes() const { return m_nodes; }
  [[nodiscard]] const DepartureLegs& operator()(int from, int to) const {
    return m_legs[static_cast<std::size_t>(from) * m_nodes + to];
  }
  [[nodiscard]] std::size_t memory_bytes() const;

 private:
  int m_n = 0, m_nodes = 0;
  std::vector<DepartureLegs> m_legs;
};

}  // namespace kessler
