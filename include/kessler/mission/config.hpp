#pragma once
// Every number of the mission model as a named configuration value (docs/model.md). Configs are
// TOML files; `kessler config --preset paper` prints a complete one.

#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace kessler {

struct ScenarioConfig {
  std::string source = "iridium33";      // "iridium33" (bundled), "synthetic", or a TLE file path
  int n_debris = 50;                     // debris sampled per episode
  double min_altitude_km = 700.0;        // catalogue filter on mean altitude a - R
  double max_altitude_km = 800.0;
  std::vector<int> exclude_norad = {24946};  // never targets (the parent satellite)
  double epoch_offset_max_days = 1.0;    // t0 = latest TLE epoch + U[0, this)
};

struct SyntheticConfig {
  double min_altitude_km = 700.0;
  double max_altitude_km = 800.0;
  double max_eccentricity = 0.005;
  double inclination_deg = 86.4;
  double inclination_spread_deg = 0.3;   // standard deviation
  double raan_deg = 320.0;
  double raan_spread_deg = 30.0;         // standard deviation
};

struct DepotConfig {
  std::string plane = "fixed";           // "fixed" (inclination_deg) or "debris-mean" (the cloud's mean plane)
  std::vector<double> altitude_km = {700.0};    // one entry per depot
  std::vector<double> inclination_deg = {96.0};
  std::vector<double> raan_offset_deg = {0.0};  // from the catalogue's circular mean RAAN
  std::vector<double> u_deg = {0.0};            // argument of latitude at t0
  double service_time_h = 2.5;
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
  double phasing_gap_km = 1.0;             // no phasing below this arrival gap
  double plane_tolerance_rad = 1e-8;       // planes closer than this are coplanar
};

struct HazardConfig {
  double probability = 0.33;
  double zone_size_km = 5.0;               // cube edge
  double nu_min_deg = 120.0;               // zone position past departure on the Hohmann arc
  double nu_max_deg = 175.0;
  double offset_max_km = 2.5;              // radial offset of the zone centre, U[-this, this]
  double keepout_r_km = 5.0;               // keep-out ellipsoid semi-axes
  double keepout_t_km = 5.0;
  double keepout_n_km = 5.0;
  double sample_step_s = 60.0;
  double max_detour_km = 50.0;             // no clearing offset up to this: the detour is invalid
  double detour_step_km = 0.25;            // growth of the offset while verifying
};

struct EnvConfig {
  bool mask_infeasible = false;   // also mask actions beyond the fuel or time left
  bool observe_transfers = true;  // per-debris direct transfer dv and time in the observation
  int max_steps = 1000;           // truncation
  bool checked = false;           // a masked action throws instead of ending the episode
  bool enforce_mask = true;       // false: masked actions are executed (to study ignored hazards)
};

struct RewardConfig {
  double visit = 1.0;
  double collision = 1.0;
  double penalty = 1.0;  // infeasible or masked action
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
[[nodiscard]] Config config_from_toml(const std::string& text, const std::string& source, Config base = {});
[[nodiscard]] Config load_config(const std::string& path, Config base = {});
[[nodiscard]] std::string config_to_toml(const Config& c);
// Cross-field checks (list lengths, min < max); throws ConfigError.
void validate(const Config& c, const std::string& source = "<config>");

}  // namespace kessler
