#pragma once
// Every number of the mission model as a named configuration value (docs/model.md). Configs are
// TOML files; `kessler config --preset paper` prints a complete one.

#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace kessler {

struct ScenarioConfig {
  std::string source = "iridium33";  // "iridium33" (bundled), "synthetic", or a TLE file path
  int n_debris = 50;                 // debris sampled per episode
  double min_altitude_km = 700.0;    // catalogue filter on mean altitude a - R
  double max_altitude_km = 800.0;
  std::vector<int> exclude_norad = {24946};  // never targets (the parent satellite)
  double epoch_offset_max_days = 1.0;        // t0 = latest TLE epoch + U[0, this)
};

struct SyntheticConfig {
  double min_altitude_km = 700.0;
  double max_altitude_km = 800.0;
  double max_eccentricity = 0.005;
  double inclination_deg = 86.4;
  double inclination_spread_deg = 0.3;  // standard deviation
  double raan_deg = 320.0;
  double raan_spread_deg = 30.0;  // standard deviation
};

struct DepotConfig {
  std::string plane = "fixed";  // "fixed" (inclination_deg) or "debris-mean" (the cloud's mean plane)
  std::vector<double> altitude_km = {700.0};  // one entry per depot
  std::vector<double> inclination_deg = {96.0};
  std::vector<double> raan_offset_deg = {0.0};  // from the catalogue's circular mean RAAN
  std::vector<double> u_deg = {0.0};            // argument of latitude at t0
  double service_time_h = 2.5;
  // "depot": the servicer flies to the nearest depot (MODEL.md section 6); "tanker": a tanker comes
  // to the servicer, no transfer is flown and the servicer coasts on its orbit during the service.
  std::string refuel = "depot";
};

struct BudgetConfig {
  double dv_max_kms = 3.0;
  double t_max_days = 7.0;
};

struct TransferConfig {
  int k_max = 100;                         // most phasing revolutions
  double time_weight = 1.0;                // lambda = time_weight * dv_max / T_max
  double phasing_min_altitude_km = 300.0;  // the phasing orbit's other apsis stays in this band
  double phasing_max_altitude_km = 2000.0;
  double phasing_gap_km = 1.0;        // no phasing below this arrival gap
  double plane_tolerance_rad = 1e-8;  // planes closer than this are coplanar
};

struct HazardConfig {
  double probability = 0.33;
  double zone_size_km = 5.0;  // cube edge
  double nu_min_deg = 120.0;  // zone position past departure on the Hohmann arc
  double nu_max_deg = 175.0;
  double offset_max_km = 2.5;  // radial offset of the zone centre, U[-this, this]
  double keepout_r_km = 5.0;   // keep-out ellipsoid semi-axes
  double keepout_t_km = 5.0;
  double keepout_n_km = 5.0;
  double sample_step_s = 60.0;
  double max_detour_km = 50.0;   // no clearing offset up to this: the detour is invalid
  double detour_step_km = 0.25;  // growth of the offset while verifying
};

struct EnvConfig {
  bool mask_infeasible = false;    // also mask actions beyond the fuel or time left
  bool observe_transfers = true;   // per-debris direct transfer dv and time in the observation
  bool observe_lookahead = false;  // per-debris way home and cheapest onward leg in the observation
  int max_steps = 1000;            // truncation
  bool checked = false;            // a masked action throws instead of ending the episode
  bool enforce_mask = true;        // false: masked actions are executed (to study ignored hazards)
};

struct RewardConfig {
  double visit = 1.0;
  double collision = 1.0;
  double penalty = 1.0;  // infeasible or masked action
};

// Monte Carlo tree search (MODEL.md section 8). The paper's numbers are the defaults.
struct MctsConfig {
  int simulations = 200;              // per decision (paper)
  int rollout_depth = 15;             // steps of the rollout policy below a new leaf (paper)
  double c_uct = 1.5;                 // exploration constant on normalised returns (paper)
  std::string evaluator = "rollout";  // leaf value: "rollout" (rollout, then the heuristic) or "heuristic"
  std::string rollout_policy = "greedy";  // "greedy" (least dv, refuel rule) or "random" (affordable actions)
  std::string prior = "none";     // "none" (UCT) or "cost" (PUCT with a prior from the transfer costs)
  double prior_scale_kms = 0.25;  // cost prior: weight exp(-(dv + lambda * time) / this)
  bool reuse_tree = true;         // keep the subtree of the action played and the outcome seen
  // Progressive widening: a node with N visits considers its first widening_base + N^widening
  // edges, ordered greedy's choice first, Refuel next, then by transfer cost (0: every edge).
  double widening = 0.3;
  int widening_base = 2;
  // rl-mcts: the same search guided by a trained policy (its masked distribution is the PUCT
  // prior, its value network the leaf value), with a budget and widening of its own. A leaf's
  // value is (1 - rl_value_mix) x the value network + rl_value_mix x the rollout evaluator's.
  // The defaults are docs/learning.md's measured choice ("rl-mcts on the completions"); the
  // tanker preset lowers rl_simulations to keep a decision within 50 ms.
  int rl_simulations = 200;
  double rl_value_mix = 0.8;
  double rl_widening = 0.5;
  double rl_c_uct = 5.0;  // rl-mcts's exploration constant, in place of c_uct
  // rl-mcts's rollout below a leaf: "greedy" (the rollout evaluator above, rollout_policy and
  // rollout_depth), "policy" (the policy's own most likely affordable Visit or Refuel at every
  // step of a hazard-free copy, to the episode's end: the completion that rl-beam ranks by) or
  // "best" (the larger of that completion's rewards and greedy's hazard-free completion's).
  std::string rl_rollout = "best";
};

// Beam search over the hazard-free model (MODEL.md section 8); score = visit_weight * visits +
// fuel_weight * fuel fraction + time_weight * time-left fraction - stranded_penalty when no depot
// is reachable with the fuel left.
struct BeamConfig {
  int width = 8;
  int depth = 4;
  double visit_weight = 1.0;
  double fuel_weight = 0.5;
  double time_weight = 0.2;
  double stranded_penalty = 5.0;
  // The deepest level's states are ranked by visits plus what a greedy completion to the end of the
  // episode adds ("greedy"), or by the score alone ("none").
  std::string completion = "greedy";
  // rl-beam: the same search ranked by the policy's completion; at depth 1 with the width to keep
  // every first action it is the rollout algorithm over the policy.
  int rl_width = 64;
  int rl_depth = 1;
};

// rl-rollout: one step of policy improvement over the policy's own completions with hazards
// (docs/learning.md, "The rollout planner"). At every decision (without `detours`, every decision
// with no pending detour) the `top` actions of the largest hazard-free completion values, and the
// detours while one is pending, are valued again by `hazard_seeds` completions of the policy with
// fresh hazard streams; the best of them is played where it beats the policy's own choice by at
// least `margin` visits, the policy's choice everywhere else.
struct RolloutConfig {
  int hazard_seeds = 4;
  int top = 8;
  double margin = 1.0;
  // Also value the decisions while a detour is pending: CA_Above, CA_Below and the `top` Visit and
  // Refuel actions, by the same completions with hazards, under the same margin.
  bool detours = true;
};

// rl-lookahead: the reactive budget's planner (docs/learning.md, "Truncated rollouts at the
// reactive cost"). At every decision the policy's own choice and its `top` most likely other valid
// actions that fit the fuel and time left are each flown on a copy with no new hazard drawn: the
// action, then `depth` - 1 steps of the policy's most likely affordable Visit or Refuel, valued by
// their rewards plus the value network where they stop. The best is played where it beats the
// policy's choice by at least `margin` visits, the policy's choice everywhere else.
struct LookaheadConfig {
  int top = 1;
  int depth = 5;
  double margin = 0.25;
  // Carry the played action's completion over to the next decision where the episode flew it (the
  // same values to the bit, fewer steps flown; false flies every completion afresh). Not a model
  // setting and not a TOML key: for the tests and the benchmark that compare the two.
  bool reuse = true;
};

struct Config {
  ScenarioConfig scenario;
  SyntheticConfig synthetic;
  DepotConfig depot;
  BudgetConfig budget;
  TransferConfig transfer;
  HazardConfig hazard;
  EnvConfig env;
  RewardConfig reward;
  MctsConfig mcts;
  BeamConfig beam;
  RolloutConfig rollout;
  LookaheadConfig lookahead;

  [[nodiscard]] double dv_max() const { return budget.dv_max_kms; }
  [[nodiscard]] double t_max() const { return budget.t_max_days * 86400.0; }
  [[nodiscard]] double lambda() const { return transfer.time_weight * dv_max() / t_max(); }
};

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One configuration value: section.key, a pointer into a Config, its range and its meaning.
struct ConfigField {
  std::string section;
  std::string key;
  std::variant<bool*, int*, double*, std::string*, std::vector<double>*, std::vector<int>*> value;
  double lo, hi;  // inclusive range for numbers (and list entries)
  std::string help;
  std::vector<std::string> choices;  // for strings with a fixed set (empty: free text)
};
std::vector<ConfigField> config_fields(Config& c);

[[nodiscard]] std::vector<std::string> preset_names();
[[nodiscard]] Config preset(const std::string& name);  // throws ConfigError for an unknown name
// Parses TOML text over `base`; errors name `source`, the line, the section and the key.
// `other_tables` names tables that another layer reads (the learning layer's [ppo]): they are
// skipped here, not refused.
[[nodiscard]] Config config_from_toml(const std::string& text, const std::string& source, Config base = {},
                                      const std::vector<std::string>& other_tables = {});
[[nodiscard]] Config load_config(const std::string& path, Config base = {},
                                 const std::vector<std::string>& other_tables = {});
// The text of a TOML file; throws ConfigError naming it when it cannot be read or is not a file.
[[nodiscard]] std::string read_config_file(const std::string& path);
// The first line where two configuration texts differ, for a readable mismatch message:
// "[section] <label_a> has 'line', <label_b> has 'line'" (comments stripped); empty when equal.
[[nodiscard]] std::string first_difference(const std::string& a, const std::string& b,
                                           const std::string& label_a, const std::string& label_b);
// Applies the keys of TOML text to `fields` (range and allowed values checked; errors name the
// source, line, table and key). A table no field belongs to is refused unless it is one of
// `other_tables`.
void read_fields(const std::string& text, const std::string& source, const std::vector<ConfigField>& fields,
                 const std::vector<std::string>& other_tables);
// The fields as TOML tables with their help as comments.
[[nodiscard]] std::string fields_to_toml(const std::vector<ConfigField>& fields);
// The tables of the configuration ([scenario] ... [lookahead]): the mission's, then the planners'.
[[nodiscard]] std::vector<std::string> config_tables();
// The whole configuration as TOML; mission_only writes the mission model's tables alone, without
// the search planners' ([mcts], [beam], [rollout], [lookahead]): what a policy file records,
// since planner settings do not change the mission.
[[nodiscard]] std::string config_to_toml(const Config& c, bool mission_only = false);
// Cross-field checks (list lengths, min < max); throws ConfigError.
void validate(const Config& c, const std::string& source = "<config>");

}  // namespace kessler
