#pragma once
// A bound that follows time: dynamic programming over (visits, node, eligibility, the debris
// visited before, time window) with the most fuel any mission can have there, every leg flown by
// the model from the crossing it departs at (docs/bounds.md, "The time-expanded bound").

#include <cstddef>
#include <functional>
#include <limits>
#include <vector>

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

// The same programme run backward, for pruning a search that follows time (docs/bounds.md, "Every
// trial, searched"): per number of visits m, node, refuel eligibility and time window, a lower
// bound of the fuel that any mission there needs for m more visits (infinite: none can make them).
// The visited set is relaxed as in the programme forward (a debris may be visited again, though
// not the one the servicer is on). With detours (every detour a hazard can force) it holds for
// every trial; without, for the hazard-free model.
class FuelToGo {
 public:
  // levels m = 0 .. m_max; `late` is asked once per level: true stops it (complete() false, and
  // every bound from the levels not computed says nothing)
  FuelToGo(const DepartureTable& departures, const Config& config, bool detours, int m_max,
           double window_s = 900.0, const std::function<bool()>& late = {});
  [[nodiscard]] bool complete() const { return m_complete; }
  [[nodiscard]] int levels() const { return m_levels; }
  // the least fuel that a mission on `node` with eligibility e, its time in [lo, hi], needs for m
  // more visits (0 for m beyond the levels computed: no bound)
  [[nodiscard]] double need(int m, int node, bool eligible, double lo, double hi) const;
  [[nodiscard]] std::size_t memory_bytes() const { return m_need.capacity() * sizeof(float); }

 private:
  [[nodiscard]] std::size_t index(int m, int e, int node, int w) const {
    return ((static_cast<std::size_t>(m) * 2 + e) * m_nodes + node) * m_windows + w;
  }
  [[nodiscard]] int window(double t) const;
  // the least of level m's need over the windows [lo, hi] meets (every time there is possible)
  [[nodiscard]] float least(int m, int e, int node, double lo, double hi) const;
  int m_nodes = 0, m_windows = 0, m_levels = 0;
  double m_window_s = 900.0, m_t_max = 0.0;
  bool m_complete = true;
  std::vector<float> m_need;  // rounded down to float
};

}  // namespace kessler
