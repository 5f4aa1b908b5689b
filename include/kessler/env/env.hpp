#pragma once
// The masked decision process of MODEL.md section 7 as a value type: copying an Env copies its
// whole state, random generator included, so tree search can clone it.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "kessler/mission/hazard.hpp"
#include "kessler/mission/scenario.hpp"

namespace kessler {

// Termination reasons; their names (reason_name) are part of the API.
enum class Reason : unsigned char {
  none,
  fuel_exhausted,
  time_exhausted,
  collision,
  invalid_action,
  no_feasible_action,
  all_visited,
  step_limit
};
[[nodiscard]] const char* reason_name(Reason r);

enum class ActionKind : unsigned char { visit, refuel, ca_above, ca_below };
struct Action {
  ActionKind kind;
  int debris;  // -1 for refuel
};

// The action encoding of MODEL.md section 7 for n debris, in one place: [0, n) Visit(j), n Refuel,
// [n + 1, 2n + 1) CA_Above(j), [2n + 1, 3n + 1) CA_Below(j).
struct ActionSpace {
  int n = 0;
  [[nodiscard]] constexpr int size() const { return 3 * n + 1; }
  [[nodiscard]] constexpr int visit(int j) const { return j; }
  [[nodiscard]] constexpr int refuel() const { return n; }
  [[nodiscard]] constexpr int ca_above(int j) const { return n + 1 + j; }
  [[nodiscard]] constexpr int ca_below(int j) const { return 2 * n + 1 + j; }
  [[nodiscard]] constexpr int first_ca() const { return n + 1; }
  [[nodiscard]] constexpr bool is_visit(int a) const { return a >= 0 && a < n; }
  [[nodiscard]] constexpr bool is_refuel(int a) const { return a == n; }
  [[nodiscard]] constexpr bool is_ca(int a) const { return a > n && a < size(); }
  // The debris an action concerns (-1 for Refuel).
  [[nodiscard]] constexpr int debris(int a) const {
    return a < n ? a : a == n ? -1 : a <= 2 * n ? a - n - 1 : a - 2 * n - 1;
  }
};

// The nearest depot (least dv to reach it) and the transfer there.
struct DepotChoice {
  int depot = 0;
  TransferCost cost;
};

inline constexpr int OBSERVATION_VERSION = 2;

struct StepResult {
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
  Reason reason = Reason::none;
  double dv = 0.0;        // executed delta-v [km/s]
  double duration = 0.0;  // executed time [s]
  bool hazard = false;    // this step drew a hazard (nothing executed)
};

struct TraceEntry {
  int action = 0;
  std::string label;  // DEBRIS_15, REFUEL, CA_BELOW_DEBRIS_37
  bool executed = false;
  double dv = 0.0, duration = 0.0;
  double fuel_after = 0.0;  // fraction of the tank
  double time_after = 0.0;  // [s]
  bool hazard = false;
  double reward = 0.0;
  Reason reason = Reason::none;
};

// What an episode did: the metrics of MODEL.md section 8 and, while recording is on, the trace and
// the plans flown. The environment feeds it as it steps.
struct EpisodeLog {
  double mission_time = 0.0;  // time of the last rendezvous [s]
  double total_dv = 0.0;      // [km/s]
  int refuels = 0, ca_maneuvers = 0, hazards_drawn = 0, collisions = 0;
  std::vector<double> refuel_times;  // [s]
  bool recording = true;             // keep the trace and the plans (off saves time in training)
  std::vector<TraceEntry> trace;
  std::vector<TransferPlan> executed;  // one per executed action, in order (for drawing)
  // DEBRIS_0 -> REFUEL -> CA_BELOW_DEBRIS_37 -> ...: the executed labels.
  [[nodiscard]] std::string mission_string() const;
  void clear();
};

struct PendingHazard {
  int debris = -1;
  Zone zone;
  Detour above, below;
};

// The optional blocks of an observation ([env] observe_transfers, observe_lookahead).
struct ObservationOptions {
  bool transfers = true;  // per debris: the direct transfer's dv, time and the margins after it
  bool lookahead =
      false;  // per debris: the way home and onward after it; per depot: the first leg after a refuel
  bool operator==(const ObservationOptions&) const = default;
};

class Env {
 public:
  Env(const Config& config, std::shared_ptr<const Catalogue> catalogue);
  explicit Env(const Config& config);  // loads the catalogue named by the config

  // Starts an episode. The scenario seed fixes the debris sample and epoch, the hazard seed the
  // collision draws.
  void reset(std::uint64_t scenario_seed, std::uint64_t hazard_seed);
  // Hazard seed used by reset(seed) when none is given.
  [[nodiscard]] static std::uint64_t default_hazard_seed(std::uint64_t scenario_seed);

  StepResult step(int action);

  [[nodiscard]] int n_debris() const { return static_cast<int>(m_scenario.debris.size()); }
  [[nodiscard]] int n_actions() const { return actions().size(); }
  [[nodiscard]] ActionSpace actions() const { return ActionSpace{n_debris()}; }
  // The layout of docs/observation.md: global and per-depot entries first, then one block per
  // debris. Without options the blocks that [env] selects; a policy observes with its own options
  // (the ones it was trained with), which are not part of the mission model.
  [[nodiscard]] ObservationOptions observation_options() const;
  [[nodiscard]] int obs_size() const { return obs_size(observation_options()); }
  [[nodiscard]] int obs_global_size() const { return obs_global_size(observation_options()); }
  [[nodiscard]] int obs_per_debris_size() const { return obs_per_debris_size(observation_options()); }
  [[nodiscard]] int obs_size(const ObservationOptions& o) const;
  [[nodiscard]] int obs_global_size(const ObservationOptions& o) const;
  [[nodiscard]] int obs_per_debris_size(const ObservationOptions& o) const;
  [[nodiscard]] Action decode(int action) const;
  [[nodiscard]] int encode(const Action& a) const;
  [[nodiscard]] std::string action_label(int action) const;

  // Mask of valid actions (1 = valid), n_actions entries.
  [[nodiscard]] const std::vector<std::uint8_t>& action_mask() const;
  [[nodiscard]] bool valid(int action) const { return action_mask()[action] != 0; }
  [[nodiscard]] int n_valid() const;
  // Observation (OBSERVATION_VERSION, docs/observation.md), computed on request.
  void observe(float* out) const { observe(out, observation_options()); }
  void observe(float* out, const ObservationOptions& o) const;
  [[nodiscard]] std::vector<float> observation() const;

  // The rendezvous plan to debris j from the current state (no hazard, no execution).
  [[nodiscard]] TransferPlan transfer(int j) const;
  // The direct transfer to debris j (cached per state).
  [[nodiscard]] TransferCost transfer_cost(int j) const;
  // The plan an action would fly from the current state; empty when it has none (a CA without a
  // pending hazard or detour). Refuel gives the plan to the nearest depot (without the service).
  [[nodiscard]] std::optional<TransferPlan> action_plan(int action) const;
  // What an action would execute (Refuel includes the service time); infinite dv when it has no plan.
  [[nodiscard]] TransferCost action_cost(int action) const;
  // True when the action is valid and its dv and end time are within the fuel and time left (so
  // stepping it cannot end the episode for fuel or time).
  [[nodiscard]] bool affordable(int action) const;
  [[nodiscard]] DepotChoice nearest_depot() const;
  // Least dv [km/s] from debris j's orbit at time t to a depot (the way back after visiting j).
  [[nodiscard]] double depot_dv_after(int j, double t) const;

  [[nodiscard]] bool done() const { return m_done; }
  [[nodiscard]] Reason reason() const { return m_reason; }
  [[nodiscard]] double time() const { return m_time; }
  [[nodiscard]] double fuel() const { return m_fuel; }  // km/s left
  [[nodiscard]] double fuel_fraction() const { return m_fuel / m_config.dv_max(); }
  [[nodiscard]] bool refuel_eligible() const { return m_eligible; }
  // Refuel mode "tanker" (MODEL.md section 6): a refuel flies no transfer.
  [[nodiscard]] bool tanker() const { return m_tanker; }
  [[nodiscard]] int steps() const { return m_steps; }
  [[nodiscard]] int visited_count() const { return m_n_visited; }
  [[nodiscard]] bool visited(int j) const { return m_visited[j] != 0; }
  // The pending hazard on debris j, or nullptr.
  [[nodiscard]] const PendingHazard* hazard(int j) const {
    return m_hazard_slot[j] < 0 ? nullptr : &m_pending[m_hazard_slot[j]];
  }
  [[nodiscard]] bool any_hazard() const { return !m_pending.empty(); }
  [[nodiscard]] const std::vector<PendingHazard>& pending_hazards() const { return m_pending; }
  // Planning copies: a model without hazards (beam search) and quiet copies (no trace).
  void disable_hazards() { m_config.hazard.probability = 0.0; }
  // Replaces the hazard stream (a planner's clone must not see the real future draws).
  void reseed_hazards(std::uint64_t hazard_seed) { m_hazard_seed = hazard_seed; }
  [[nodiscard]] std::uint64_t hazard_seed() const { return m_hazard_seed; }
  // Hazard draws are per debris and attempt: attempt k of Visit(j) (k earlier Visit(j) without a
  // pending hazard on j) draws a hazard or not from the hazard seed alone, for every strategy.
  [[nodiscard]] int attempts(int j) const { return m_attempts[j]; }
  [[nodiscard]] bool hazard_on_attempt(int j, int attempt) const;
  // Sets the attempts already made of Visit(j), as a history that tried j `attempt` times (each
  // drew a hazard, then another action was executed) would leave them: for the per-trial bound
  // search (docs/bounds.md), which chooses that history after the fact.
  void set_attempts(int j, int attempt);
  [[nodiscard]] const CircularOrbit& servicer_orbit() const { return m_orbit; }
  // Where the servicer is: the debris whose orbit it is on, or -1 - d on depot d.
  [[nodiscard]] int location() const { return m_orbit_debris >= 0 ? m_orbit_debris : -1 - m_orbit_depot; }
  [[nodiscard]] const Scenario& scenario() const { return m_scenario; }
  [[nodiscard]] const Config& config() const { return m_config; }
  [[nodiscard]] const Catalogue& catalogue() const { return *m_catalogue; }
  // The episode's metrics, trace and plans flown.
  [[nodiscard]] const EpisodeLog& log() const { return m_log; }
  // Keep the per-step trace and executed plans (default on; off saves time in training).
  void set_recording(bool on) { m_log.recording = on; }
  // Approximate heap + inline bytes of this environment (for the memory target).
  [[nodiscard]] std::size_t memory_bytes() const;

 private:
  void invalidate();
  // The cached Hohmann leg from the servicer's orbit to debris j, when both are catalogue objects.
  [[nodiscard]] const astro::HohmannPlaneChangeResult* leg_to(int j) const;
  [[nodiscard]] const astro::HohmannPlaneChangeResult* leg_to_depot(int object, int d) const;
  [[nodiscard]] TransferCost depot_cost(int d) const;
  [[nodiscard]] TransferCost depot_cost_from(const CircularOrbit& from, int object, double t, int d) const;
  [[nodiscard]] TransferPlan depot_plan(int d) const;
  [[nodiscard]] TransferCost direct_cost(int j) const;
  // Time-independent lower bounds (Hohmann with plane change, no wait or phasing) of the dv from
  // debris j's orbit to debris k's and to the nearest depot (0 in tanker mode), for the lookahead.
  [[nodiscard]] double leg_dv_bound(int j, int k) const;
  [[nodiscard]] double home_dv_bound(int j) const;
  [[nodiscard]] double depot_leg_dv_bound(int d, int k) const;
  void ensure_transfers() const;
  void ensure_depots() const;
  void compute_mask() const;
  // Stream of draw number m_attempts[j] of Visit(j): Bernoulli draw first, then the zone.
  [[nodiscard]] Rng hazard_stream(int j) const;
  [[nodiscard]] Rng hazard_stream(int j, int attempt) const;
  void draw_hazard(int j);
  void clear_hazards();
  void finish(StepResult& r, Reason why, double reward);
  bool collides_with_pending(const TransferPlan& p, int skip) const;
  // target_depot: the depot index when the target orbit is a depot, else -1.
  void execute(int action, const TransferPlan& plan, double duration, const CircularOrbit& target,
               int target_depot, StepResult& r);
  void record(int action, const StepResult& r, bool executed);

  Config m_config;
  std::shared_ptr<const Catalogue> m_catalogue;
  Scenario m_scenario;
  // The random state: draw number a of Visit(j) uses the stream (hazard seed, j, a), so the same
  // hazard seed gives every strategy the same draws (common random numbers).
  std::uint64_t m_hazard_seed = 0;
  std::vector<std::uint16_t> m_attempts;
  CircularOrbit m_orbit;    // servicer's planning orbit
  int m_orbit_object = -1;  // its catalogue object (-1: a depot, or a synthetic scenario)
  int m_orbit_depot = -1;   // or its depot
  int m_orbit_debris = -1;  // the debris whose orbit it is (-1: a depot)
  // Hohmann legs between each depot and every catalogue object (from_depot[d * objects + o],
  // to_depot[o * depots + d]); shared by copies.
  struct DepotLegs {
    std::size_t objects = 0, depots = 0;
    std::vector<astro::HohmannPlaneChangeResult> from_depot, to_depot;
  };
  std::shared_ptr<const DepotLegs> m_depot_legs;
  double m_time = 0.0, m_fuel = 0.0;
  bool m_eligible = false, m_done = true, m_applied = false;
  bool m_tanker = false;  // refuel mode "tanker": refuelling flies no transfer
  Reason m_reason = Reason::none;
  int m_steps = 0, m_n_visited = 0;
  std::vector<std::uint8_t> m_visited;
  std::vector<PendingHazard> m_pending;
  std::vector<std::int16_t> m_hazard_slot;  // index into m_pending, or -1
  EpisodeLog m_log;
  // What the current state's queries computed; cleared by every change of state.
  struct StateCache {
    std::vector<TransferCost> costs;  // direct transfers
    bool costs_ok = false;
    std::vector<std::uint8_t> mask;
    bool mask_ok = false;
    std::vector<TransferCost> depot_costs;  // transfer to each depot, valid with depot_index
    int depot_index = -1;                   // nearest depot for the current state (-1: not computed)
  };
  mutable StateCache m_cache;
};

}  // namespace kessler
