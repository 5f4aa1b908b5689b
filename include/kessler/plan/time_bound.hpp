#pragma once
// A bound that follows time: dynamic programming over (visits, node, eligibility, the debris
// visited before, time window) with the most fuel any mission can have there, every leg flown by
// the model from the crossing it departs at (docs/bounds.md, "The time-expanded bound").

#include <cstddef>
#include <limits>

#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/departures.hpp"

namespace kessler {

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
  std::size_t memory_bytes = 0;  // the programme's largest tables (one level and the next)
};

[[nodiscard]] TimeBoundResult time_expanded_bounds(const Scenario& scenario, const Config& config,
                                                   const TimeBoundOptions& options = {});
// The same from the scenario's departures already enumerated (the time limit counts from the call).
[[nodiscard]] TimeBoundResult time_expanded_bounds(const DepartureTable& departures, const Config& config,
                                                   const TimeBoundOptions& options = {});

}  // namespace kessler
