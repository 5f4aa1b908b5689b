#pragma once
// The legs the model can fly between two orbits, departure by departure: the one enumeration of
// the planes' crossings that both bounds are built from (the leg tables of bound.hpp keep their
// least costs per time bucket, the time-expanded bound of time_bound.hpp every crossing's own;
// docs/bounds.md).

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

 private:
  std::vector<PhasingBound> m_cells;
};

// Every departure of one ordered pair of orbits: the planes' crossings t0 + k * half up to T_max
// (without a wait action a leg departs at the first one after the time it starts from), the dv and
// the duration from the crossing of the leg the model flies from each (lowered by the rounding
// allowances), or, for coplanar orbits, a departure at once with only the Hohmann part known.
// With detours (which need the target's phasing cells), also the Hohmann part of any
// collision-avoidance detour (offset up to max_detour_km either side: its least dv and its shortest
// and longest time) and per crossing the least dv of any detour from it and an interval holding its
// duration: the phasing over the cells that the interval of arrival leads of its detours meets.
struct DepartureLegs {
  static constexpr double INF = std::numeric_limits<double>::infinity();
  bool coplanar = false;
  double t0 = 0.0, half = 0.0;
  std::vector<double> dv, dur;
  double hohmann_dv = INF, hohmann_tof = INF;
  // with detours
  double detour_hohmann = INF, detour_tof = INF, detour_tof_max = INF;
  std::vector<double> detour_dv, detour_lo, detour_hi;
};
[[nodiscard]] DepartureLegs departure_legs(const CircularOrbit& from, const CircularOrbit& to,
                                           const Config& config, bool detours,
                                           const PhasingCells* cells = nullptr);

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
