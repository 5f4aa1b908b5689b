#pragma once
// How good can a mission be (MODEL.md section 8, "Bounds"; docs/bounds.md): an anytime exact
// search over a test case's hazard-free model, and a proven upper bound on the debris that any
// mission of that case can visit, hazards included.

#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "kessler/env/env.hpp"
#include "kessler/plan/departures.hpp"
#include "kessler/plan/planner.hpp"

namespace kessler {

// Lower bounds of every leg's dv and duration, valid for any history: the servicer always sits at
// the phase of the object whose orbit it is on (after a rendezvous, a depot visit or a tanker's
// coast), so the cost of a leg depends only on the node it leaves from, the node it goes to and
// the departure: the next crossing of the two planes' line of nodes. Per ordered pair of nodes
// (debris 0..n-1, then the depots) and per departure bucket b (times >= b * T_max / buckets), the
// least dv and the least duration over every crossing in the bucket or later (the leg must end by
// T_max). With detours (the bound for trials with hazards) a leg into a debris may also be any
// collision-avoidance detour of the model (offset up to max_detour_km either side): its Hohmann
// part is bounded over the offset and its phasing over the interval of leads it can arrive with.
class LegBounds {
 public:
  LegBounds(const Scenario& scenario, const Config& config, bool with_detours, int buckets = 28);
  // The same tables from departures already enumerated (the scenario's own, detours included).
  LegBounds(const Scenario& scenario, const DepartureTable& departures, const Config& config,
            bool with_detours, int buckets = 28);
  // A trial's tables: legs into the debris flagged in `detour_into` from `any` (direct or detour),
  // every other leg from `direct` (two tables of one scenario and configuration).
  LegBounds(const LegBounds& direct, const LegBounds& any, const std::vector<char>& detour_into);
  [[nodiscard]] int nodes() const { return m_nodes; }
  [[nodiscard]] int n_debris() const { return m_n; }
  [[nodiscard]] int depot_node(int d) const { return m_n + d; }
  [[nodiscard]] int bucket(double t) const;
  // dv [km/s] and duration [s] lower bounds of the leg from -> to departing at time t or later
  // (infinite when no such leg is feasible).
  [[nodiscard]] double dv(int from, int to, double t) const { return m_dv[index(from, to, bucket(t))]; }
  [[nodiscard]] double duration(int from, int to, double t) const {
    return m_dur[index(from, to, bucket(t))];
  }
  // The earliest time [s] a servicer at time t or later reaches `to`: the later of t + the least
  // duration and the earliest arrival (the least departure + duration over the legs departing in
  // t's bucket or later, which sees that a fast leg may depart only days later: the phasing's lead
  // drifts slowly).
  [[nodiscard]] double arrive(int from, int to, double t) const {
    const std::size_t i = index(from, to, bucket(t));
    return std::max(t + m_dur[i], m_arr[i]);
  }
  [[nodiscard]] double dv_at(int from, int to, int b) const { return m_dv[index(from, to, b)]; }
  [[nodiscard]] double duration_at(int from, int to, int b) const { return m_dur[index(from, to, b)]; }
  [[nodiscard]] bool with_detours() const { return m_detours; }
  [[nodiscard]] std::size_t memory_bytes() const {
    return (m_dv.size() + m_dur.size() + m_arr.size()) * sizeof(double);
  }

 private:
  // bucket-major: a search reads one bucket's legs out of a node (or into many) together
  [[nodiscard]] std::size_t index(int from, int to, int b) const {
    return (static_cast<std::size_t>(b) * m_nodes + from) * m_nodes + to;
  }
  LegBounds(const Scenario& scenario, const DepartureTable* departures, const Config& config,
            bool with_detours, int buckets);
  void fill_pair(int from, int to, const DepartureLegs& legs);
  int m_n = 0, m_nodes = 0, m_buckets = 1;
  double m_t_max = 0.0, m_width = 1.0;
  bool m_detours = false;
  std::vector<double> m_dv, m_dur, m_arr;
};

// What is left of a mission, for the relaxation: the servicer's node, time, fuel, eligibility and
// the debris not yet visited.
struct RelaxedState {
  int node = 0;
  double time = 0.0, fuel = 0.0;
  bool eligible = false;
  std::vector<int> unvisited;
};

// An upper bound on the further visits from a state: each visit needs a leg in (at least the
// least bound over its possible predecessors), each refuel the way to a depot and the service;
// the m cheapest legs by dv and, separately, by duration must fit the fuel (topped up by at most
// a tank per refuel) and the time left, with at most one refuel per visit (docs/bounds.md).
[[nodiscard]] int remaining_visits_bound(const LegBounds& lb, const RelaxedState& s, const Config& config);
// The least total of k legs between distinct debris of `nodes` that form a forest (paths inside
// tank segments are one), by dv and by duration, for k = 0, 1, ...: Kruskal's order over the
// cheaper direction of each pair at the bucket of `time`. Computed for a state, they stay valid for
// its successors (fewer debris, later times), so a search computes them once per node.
struct Forests {
  std::vector<double> dv, duration;
};
[[nodiscard]] Forests forests(const LegBounds& lb, const std::vector<int>& nodes, double time);
[[nodiscard]] int remaining_visits_bound(const LegBounds& lb, const RelaxedState& s, const Config& config,
                                         const Forests& forests);
// Per debris j of `nodes`, the two least leg bounds into j from the other debris of `nodes` at
// one bucket (and which debris gives the least), by dv and by duration: a search computes them
// once per node, and for a child that leaves `nodes` less one debris (or all of them) the in-leg
// minima are the least or, when the least came from the removed debris, the second least.
struct InLegs {
  // the two least weights into one debris and where the least comes from
  struct Least2 {
    double w1 = std::numeric_limits<double>::infinity(), w2 = std::numeric_limits<double>::infinity();
    int arg = -1;
    void keep(double w, int from) {
      if (w < w1) {
        w2 = w1;
        w1 = w;
        arg = from;
      } else if (w < w2) {
        w2 = w;
      }
    }
    // the least with debris `removed` taken out (-1: none)
    [[nodiscard]] double without(int removed) const { return arg != removed ? w1 : w2; }
  };
  int bucket = -1;
  std::vector<Least2> dv, duration;  // by debris index
};
[[nodiscard]] InLegs in_legs(const LegBounds& lb, const std::vector<int>& nodes, int bucket);
// The same bound for a child of the state whose unvisited debris gave `in`, with `removed` taken out
// (-1: none); identical to the bound without `in` (which is ignored for another bucket).
[[nodiscard]] int remaining_visits_bound(const LegBounds& lb, const RelaxedState& s, const Config& config,
                                         const Forests& forests, const InLegs* in, int removed);

struct BoundOptions {
  double time_limit_s = 60.0;                   // wall time for the whole case
  std::size_t memory_limit_bytes = 4ULL << 30;  // the dominance table stops growing beyond this
  int beam_width = 32, beam_depth = 8;          // the first best known mission
  int buckets = 28;
  // window of the bounds that follow time (time_bound.hpp) [s]; 0: not used
  double time_windows_s = 900.0;
  // further planners whose hazard-free missions start the best known besides greedy and beam
  // (kessler bound --best-from): `make` makes a fresh one per case; `name` is the row's best_source
  // when its mission is the best
  struct Source {
    std::string name;
    std::function<std::unique_ptr<Planner>()> make;
  };
  std::vector<Source> best_from;
};

struct BoundResult {
  int test_case = 0;
  std::uint64_t scenario_seed = 0;
  int best_known = 0;             // debris of the best mission found (hazard-free, replayed)
  std::string best_source;        // greedy, beam, search or a best_from planner's name
  std::vector<int> best_actions;  // its actions
  std::string mission;            // its mission string
  int hazard_free_bound = 0;      // proven: no hazard-free mission visits more
  bool proven = false;            // hazard_free_bound == best_known: the best known is optimal
  int upper_bound = 0;            // proven for every mission of the case, hazards included
  // the last search for every trial ended at upper_bound: it found a mission of its model (the
  // relaxed one, or the search over the departures) of that many visits or met the best known, so
  // it cannot lower the bound further, whichever bound set its first target (docs/bounds.md)
  bool upper_bound_exact = false;
  double seconds = 0.0;
  std::uint64_t nodes = 0;  // hazard-free search nodes expanded
  std::uint64_t relaxed_nodes =
      0;                         // nodes of the searches for every trial (relaxed, then over the departures)
  std::size_t memory_bytes = 0;  // peak of the search's own tables
};

// Bounds for test case `test_case` (scenario seed scenario_seed) of `config`.
[[nodiscard]] BoundResult bound_case(const Config& config, std::shared_ptr<const Catalogue> catalogue,
                                     int test_case, std::uint64_t scenario_seed, const BoundOptions& options);

// One trial: a test case flown with one hazard seed. Hazard draws are fixed per debris and attempt
// by the seed (Env::hazard_on_attempt), whatever the strategy, so every episode of the trial is an
// action sequence of one deterministic environment, and the most debris any action sequence of it
// visits bounds every strategy on that trial. The search follows exact time: a visit is flown
// direct at the attempt that draws no hazard, or as a detour at an attempt that draws one, the
// attempts before it spent at earlier decisions (docs/bounds.md, "Per trial").
struct TrialBoundResult {
  int test_case = 0, trial = 0;
  std::uint64_t scenario_seed = 0, hazard_seed = 0;
  int best_known = 0;             // debris of the best action sequence found, replayed in the trial
  std::vector<int> best_actions;  // its actions, the Visits that only draw a hazard included
  std::string mission;            // its mission string
  int upper_bound = 0;            // proven: no action sequence of the trial visits more
  bool proven = false;            // upper_bound == best_known
  double seconds = 0.0;
  std::uint64_t nodes = 0;
};

// Per-trial bounds for test case `test_case` and each of `hazard_seeds` (trials 0, 1, ...);
// `options.time_limit_s` is the wall time for all of them together (each trial gets an equal
// share of what is left). `case_bounds` (optional) is the case's bound_case row: its hazard-free
// mission starts the searches and its upper bound, valid for every trial, caps each trial's.
[[nodiscard]] std::vector<TrialBoundResult> bound_trials(const Config& config,
                                                         std::shared_ptr<const Catalogue> catalogue,
                                                         int test_case, std::uint64_t scenario_seed,
                                                         const std::vector<std::uint64_t>& hazard_seeds,
                                                         const BoundOptions& options,
                                                         const BoundResult* case_bounds = nullptr);

// Replays an action sequence in the trial (scenario seed, hazard seed); returns the debris visited
// (throws std::logic_error if an action is masked or the episode ends on a failure).
[[nodiscard]] int replay_trial(const Config& config, std::shared_ptr<const Catalogue> catalogue,
                               std::uint64_t scenario_seed, std::uint64_t hazard_seed,
                               const std::vector<int>& actions, std::string* mission = nullptr);

// Replays a mission's actions in the hazard-free model from the start of the scenario; returns
// the debris visited (throws std::logic_error if an action is masked or the episode ends on a
// failure).
[[nodiscard]] int replay_hazard_free(const Config& config, std::shared_ptr<const Catalogue> catalogue,
                                     std::uint64_t scenario_seed, const std::vector<int>& actions,
                                     std::string* mission = nullptr);

}  // namespace kessler
