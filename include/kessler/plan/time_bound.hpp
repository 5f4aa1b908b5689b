#pragma once
// A bound that follows time: dynamic programming over (visits, node, eligibility, the debris
// visited before, time window) with the most fuel any mission can have there, every leg flown by
// the model from the crossing it departs at (docs/bounds.md, "The time-expanded bound").

#include <limits>
#include <vector>

#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/mission/transfer.hpp"

namespace kessler {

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
// the duration from the crossing of the leg the model flies from each (lowered by rounding
// allowances), or, for coplanar orbits, a departure at once with only the Hohmann part known. With
// `detours` (the target's phasing cells), per crossing also the least dv of any collision-avoidance
// detour from it (offset up to max_detour_km either side) and an interval holding its duration.
struct DepartureLegs {
  bool coplanar = false;
  double t0 = 0.0, half = 0.0;
  std::vector<double> dv, dur;
  std::vector<double> detour_dv, detour_lo, detour_hi;
  double hohmann_dv = std::numeric_limits<double>::infinity(),
         hohmann_tof = std::numeric_limits<double>::infinity();
  double detour_hohmann = std::numeric_limits<double>::infinity(),
         detour_tof = std::numeric_limits<double>::infinity();
};
[[nodiscard]] DepartureLegs departure_legs(const CircularOrbit& from, const CircularOrbit& to,
                                           const Config& config, const PhasingCells* detours);

struct TimeBoundOptions {
  double window_s = 900.0;  // width of a time window [s]
  // wall time [s]: a bound not finished by then says nothing (n, complete = false)
  double time_limit_s = std::numeric_limits<double>::infinity();
};

struct TimeBoundResult {
  int hazard_free = 0;   // no hazard-free mission visits more debris
  int every_trial = 0;   // no mission of any trial does, every detour a hazard can force included
  bool complete = true;  // both finished within the time limit
  double seconds = 0.0;
};

[[nodiscard]] TimeBoundResult time_expanded_bounds(const Scenario& scenario, const Config& config,
                                                   const TimeBoundOptions& options = {});

}  // namespace kessler
