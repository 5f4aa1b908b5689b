#include "kessler/mission/config.hpp"

#include <fmt/core.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <toml++/toml.h>

namespace kessler {

namespace {
constexpr double INF = 1e300;

// The mission model's tables: what a policy file records and checks (config_to_toml with
// mission_only). A planner's settings go in planner_fields below, never here.
std::vector<ConfigField> mission_fields(Config& c) {
  auto& s = c.scenario;
  auto& y = c.synthetic;
  auto& d = c.depot;
  auto& b = c.budget;
  auto& t = c.transfer;
  auto& h = c.hazard;
  auto& e = c.env;
  auto& r = c.reward;
  return {
      {"scenario",
       "source",
       &s.source,
       0,
       0,
       "\"iridium33\" (bundled catalogue), \"synthetic\", or a TLE file path",
       {}},
      {"scenario", "n_debris", &s.n_debris, 1, 400, "debris sampled per episode", {}},
      {"scenario",
       "min_altitude_km",
       &s.min_altitude_km,
       0,
       40000,
       "catalogue filter: lowest mean altitude a - R",
       {}},
      {"scenario",
       "max_altitude_km",
       &s.max_altitude_km,
       0,
       40000,
       "catalogue filter: highest mean altitude",
       {}},
      {"scenario", "exclude_norad", &s.exclude_norad, 0, 999999, "NORAD ids that are never targets", {}},
      {"scenario",
       "epoch_offset_max_days",
       &s.epoch_offset_max_days,
       0,
       3650,
       "t0 = latest TLE epoch + U[0, this) days",
       {}},
      {"synthetic",
       "min_altitude_km",
       &y.min_altitude_km,
       100,
       40000,
       "altitude band of generated debris",
       {}},
      {"synthetic", "max_altitude_km", &y.max_altitude_km, 100, 40000, "", {}},
      {"synthetic", "max_eccentricity", &y.max_eccentricity, 0, 0.5, "eccentricity drawn in [0, this)", {}},
      {"synthetic", "inclination_deg", &y.inclination_deg, 0, 180, "mean inclination", {}},
      {"synthetic",
       "inclination_spread_deg",
       &y.inclination_spread_deg,
       0,
       90,
       "standard deviation of inclination",
       {}},
      {"synthetic", "raan_deg", &y.raan_deg, 0, 360, "mean RAAN", {}},
      {"synthetic", "raan_spread_deg", &y.raan_spread_deg, 0, 180, "standard deviation of RAAN", {}},
      {"depot",
       "plane",
       &d.plane,
       0,
       0,
       "\"fixed\" (inclination_deg) or \"debris-mean\" (the cloud's mean plane)",
       {"fixed", "debris-mean"}},
      {"depot",
       "altitude_km",
       &d.altitude_km,
       100,
       40000,
       "circular depot altitude, one entry per depot",
       {}},
      {"depot", "inclination_deg", &d.inclination_deg, 0, 180, "depot inclination (plane = \"fixed\")", {}},
      {"depot",
       "raan_offset_deg",
       &d.raan_offset_deg,
       -360,
       360,
       "depot RAAN minus the catalogue's circular mean RAAN",
       {}},
      {"depot", "u_deg", &d.u_deg, -360, 360, "depot argument of latitude at t0", {}},
      {"depot", "service_time_h", &d.service_time_h, 0, 1000, "refuelling service time", {}},
      {"depot",
       "refuel",
       &d.refuel,
       0,
       0,
       "\"depot\" (fly to the nearest depot) or \"tanker\" (a tanker comes; no transfer, the servicer "
       "coasts)",
       {"depot", "tanker"}},
      {"budget", "dv_max_kms", &b.dv_max_kms, 1e-6, 100, "tank capacity as delta-v", {}},
      {"budget", "t_max_days", &b.t_max_days, 1e-6, 3650, "mission duration", {}},
      {"transfer", "k_max", &t.k_max, 1, 100000, "most phasing revolutions", {}},
      {"transfer",
       "time_weight",
       &t.time_weight,
       0,
       1e6,
       "phasing cost J = dv + time_weight * (dv_max / T_max) * time",
       {}},
      {"transfer",
       "phasing_min_altitude_km",
       &t.phasing_min_altitude_km,
       0,
       40000,
       "lowest other apsis of a phasing orbit",
       {}},
      {"transfer",
       "phasing_max_altitude_km",
       &t.phasing_max_altitude_km,
       0,
       400000,
       "highest other apsis of a phasing orbit",
       {}},
      {"transfer",
       "phasing_gap_km",
       &t.phasing_gap_km,
       0,
       1e5,
       "arrival gap below which no phasing is flown",
       {}},
      {"transfer",
       "plane_tolerance_rad",
       &t.plane_tolerance_rad,
       0,
       0.1,
       "planes closer than this are coplanar (no node wait)",
       {}},
      {"hazard", "probability", &h.probability, 0, 1, "chance that a Visit draws a collision zone", {}},
      {"hazard", "zone_size_km", &h.zone_size_km, 1e-3, 1000, "edge of the cubic zone", {}},
      {"hazard", "nu_min_deg", &h.nu_min_deg, 0, 180, "zone position past departure on the Hohmann arc", {}},
      {"hazard", "nu_max_deg", &h.nu_max_deg, 0, 180, "", {}},
      {"hazard",
       "offset_max_km",
       &h.offset_max_km,
       0,
       1000,
       "zone centre radial offset drawn in [-this, this]",
       {}},
      {"hazard", "keepout_r_km", &h.keepout_r_km, 1e-3, 1000, "keep-out ellipsoid semi-axis, radial", {}},
      {"hazard",
       "keepout_t_km",
       &h.keepout_t_km,
       1e-3,
       1000,
       "keep-out ellipsoid semi-axis, along-track",
       {}},
      {"hazard", "keepout_n_km", &h.keepout_n_km, 1e-3, 1000, "keep-out ellipsoid semi-axis, normal", {}},
      {"hazard",
       "sample_step_s",
       &h.sample_step_s,
       1e-3,
       3600,
       "trajectory sampling step before refinement",
       {}},
      {"hazard", "max_detour_km", &h.max_detour_km, 0, 1000, "largest detour offset tried", {}},
      {"hazard",
       "detour_step_km",
       &h.detour_step_km,
       1e-3,
       100,
       "growth step of the detour offset while verifying",
       {}},
      {"env",
       "mask_infeasible",
       &e.mask_infeasible,
       0,
       0,
       "also mask actions beyond the fuel or time left",
       {}},
      {"env",
       "observe_transfers",
       &e.observe_transfers,
       0,
       0,
       "per-debris direct transfer dv and time in the observation",
       {}},
      {"env",
       "observe_lookahead",
       &e.observe_lookahead,
       0,
       0,
       "per-debris way home and cheapest onward leg in the observation (docs/observation.md)",
       {}},
      {"env", "max_steps", &e.max_steps, 1, 1000000, "step cap (truncation)", {}},
      {"env", "checked", &e.checked, 0, 0, "a masked action throws instead of ending the episode", {}},
      {"env",
       "enforce_mask",
       &e.enforce_mask,
       0,
       0,
       "false: masked actions are executed (to study ignored hazards)",
       {}},
      {"reward", "visit", &r.visit, -INF, INF, "reward per rendezvous", {}},
      {"reward", "collision", &r.collision, -INF, INF, "cost of a collision", {}},
      {"reward", "penalty", &r.penalty, -INF, INF, "cost of an infeasible or masked action", {}},
  };
}

// The search planners' tables: settings of how a mission is planned, not of the mission.
std::vector<ConfigField> planner_fields(Config& c) {
  auto& m = c.mcts;
  auto& bm = c.beam;
  auto& ro = c.rollout;
  auto& la = c.lookahead;
  return {
      {"mcts", "simulations", &m.simulations, 1, 10000000, "simulations per decision (paper 200)", {}},
      {"mcts",
       "rollout_depth",
       &m.rollout_depth,
       0,
       100000,
       "rollout-policy steps below a new leaf (paper 15)",
       {}},
      {"mcts",
       "c_uct",
       &m.c_uct,
       0,
       1e6,
       "exploration constant on returns normalised to [0, 1] (paper 1.5)",
       {}},
      {"mcts",
       "evaluator",
       &m.evaluator,
       0,
       0,
       "leaf value: \"rollout\" (rollout policy, then the heuristic) or \"heuristic\" alone",
       {"rollout", "heuristic"}},
      {"mcts",
       "rollout_policy",
       &m.rollout_policy,
       0,
       0,
       "rollout policy over affordable actions",
       {"greedy", "random"}},
      {"mcts",
       "prior",
       &m.prior,
       0,
       0,
       "\"none\" (UCT) or \"cost\" (PUCT, prior from the transfer costs)",
       {"none", "cost"}},
      {"mcts",
       "prior_scale_kms",
       &m.prior_scale_kms,
       1e-6,
       1e6,
       "cost prior: weight exp(-(dv + lambda * time) / this)",
       {}},
      {"mcts",
       "reuse_tree",
       &m.reuse_tree,
       0,
       0,
       "keep the subtree of the action played and the outcome seen",
       {}},
      {"mcts",
       "widening",
       &m.widening,
       0,
       1,
       "progressive widening: a node with N visits considers widening_base + N^this edges (0: all)",
       {}},
      {"mcts",
       "widening_base",
       &m.widening_base,
       1,
       100000,
       "edges a new node considers (greedy's choice first, Refuel next, then by cost)",
       {}},
      {"mcts", "rl_simulations", &m.rl_simulations, 1, 10000000, "rl-mcts: simulations per decision", {}},
      {"mcts",
       "rl_value_mix",
       &m.rl_value_mix,
       0,
       1,
       "rl-mcts: leaf value = (1 - this) x value network + this x rollout (rl_rollout)",
       {}},
      {"mcts",
       "rl_widening",
       &m.rl_widening,
       0,
       1,
       "rl-mcts: progressive widening exponent over edges ordered by the policy (0: all)",
       {}},
      {"mcts", "rl_c_uct", &m.rl_c_uct, 0, 1e6, "rl-mcts: exploration constant (in place of c_uct)", {}},
      {"mcts",
       "rl_rollout",
       &m.rl_rollout,
       0,
       0,
       "rl-mcts: rollout below a leaf, \"greedy\" (rollout_policy, rollout_depth), \"policy\" (the "
       "policy's own completion to the end) or \"best\" (the better of the policy's and greedy's)",
       {"greedy", "policy", "best"}},
      {"beam", "width", &bm.width, 1, 100000, "states kept per level", {}},
      {"beam", "depth", &bm.depth, 1, 10000, "decisions looked ahead", {}},
      {"beam", "visit_weight", &bm.visit_weight, 0, 1e6, "score per visit", {}},
      {"beam", "fuel_weight", &bm.fuel_weight, 0, 1e6, "score per fuel fraction left", {}},
      {"beam",
       "time_weight",
       &bm.time_weight,
       0,
       1e6,
       "score per fraction of the mission time left (charges for service hours)",
       {}},
      {"beam",
       "stranded_penalty",
       &bm.stranded_penalty,
       0,
       1e6,
       "score lost when no depot is reachable with the fuel left",
       {}},
      {"beam",
       "completion",
       &bm.completion,
       0,
       0,
       "rank the deepest level by visits + a greedy completion (\"greedy\") or by the score (\"none\")",
       {"greedy", "none"}},
      {"beam", "rl_width", &bm.rl_width, 1, 100000, "rl-beam: states kept per level", {}},
      {"beam",
       "rl_depth",
       &bm.rl_depth,
       1,
       1000,
       "rl-beam: decisions looked ahead before the policy's completion",
       {}},
      {"rollout",
       "hazard_seeds",
       &ro.hazard_seeds,
       1,
       10000,
       "rl-rollout: completions with hazards per valued action",
       {}},
      {"rollout",
       "top",
       &ro.top,
       1,
       100000,
       "rl-rollout: actions valued, the best by hazard-free completion",
       {}},
      {"rollout",
       "margin",
       &ro.margin,
       0,
       1000,
       "rl-rollout: visits by which the best value must beat the policy's own choice",
       {}},
      {"rollout",
       "detours",
       &ro.detours,
       0,
       0,
       "rl-rollout: also value the decisions while a detour is pending (CA_Above, CA_Below, the top)",
       {}},
      {"lookahead",
       "top",
       &la.top,
       0,
       100000,
       "rl-lookahead: the policy's most likely other affordable actions valued beside its own choice",
       {}},
      {"lookahead",
       "depth",
       &la.depth,
       1,
       100000,
       "rl-lookahead: steps flown per valued action (the action, then the policy's) before the value "
       "network",
       {}},
      {"lookahead",
       "margin",
       &la.margin,
       0,
       1000,
       "rl-lookahead: visits by which the best value must beat the policy's own choice",
       {}},
  };
}
}  // namespace

std::vector<ConfigField> config_fields(Config& c) {
  std::vector<ConfigField> f = mission_fields(c);
  for (auto& p : planner_fields(c)) f.push_back(std::move(p));
  return f;
}

std::vector<std::string> preset_names() { return {"paper", "coplanar-depot", "tanker"}; }

Config preset(const std::string& name) {
  Config c;
  if (name == "paper") return c;
  if (name == "coplanar-depot") {
    c.depot.plane = "debris-mean";
    return c;
  }
  if (name == "tanker") {
    c.depot.refuel = "tanker";
    // rl-mcts's completions are three times longer here (docs/learning.md): fewer simulations,
    // 40 to stay within 50 ms a decision with the default tanker-gamma1.kpol's longer missions
    c.mcts.rl_simulations = 40;
    return c;
  }
  throw ConfigError(fmt::format("unknown preset '{}' (known: {})", name, fmt::join(preset_names(), ", ")));
}

namespace {

std::string where(const std::string& source, const toml::node& n, const std::string& sec,
                  const std::string& key) {
  const auto& src = n.source();
  return fmt::format("{}:{}: [{}] {}", source, src.begin.line, sec, key);
}

double number_of(const toml::node& n, bool& ok) {
  ok = true;
  if (auto v = n.as_floating_point()) return v->get();
  if (auto v = n.as_integer()) return static_cast<double>(v->get());
  ok = false;
  return 0.0;
}

void check_range(const std::string& at, double x, double lo, double hi) {
  if (!std::isfinite(x) || x < lo || x > hi)
    throw ConfigError(fmt::format("{}: value {} is out of range [{}, {}]", at, x, lo, hi));
}

void assign(const ConfigField& f, const toml::node& n, const std::string& at) {
  std::visit(
      [&](auto* p) {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, bool>) {
          auto v = n.as_boolean();
          if (!v) throw ConfigError(at + ": expected true or false");
          *p = v->get();
        } else if constexpr (std::is_same_v<T, int>) {
          auto v = n.as_integer();
          if (!v) throw ConfigError(at + ": expected an integer");
          check_range(at, static_cast<double>(v->get()), f.lo, f.hi);
          *p = static_cast<int>(v->get());
        } else if constexpr (std::is_same_v<T, double>) {
          bool ok;
          const double x = number_of(n, ok);
          if (!ok) throw ConfigError(at + ": expected a number");
          check_range(at, x, f.lo, f.hi);
          *p = x;
        } else if constexpr (std::is_same_v<T, std::string>) {
          auto v = n.as_string();
          if (!v) throw ConfigError(at + ": expected a string");
          if (!f.choices.empty() &&
              std::find(f.choices.begin(), f.choices.end(), v->get()) == f.choices.end())
            throw ConfigError(
                fmt::format("{}: '{}' is not one of: {}", at, v->get(), fmt::join(f.choices, ", ")));
          *p = v->get();
        } else {
          using E = typename T::value_type;
          auto arr = n.as_array();
          if (!arr) throw ConfigError(at + ": expected a list");
          T out;
          for (const auto& el : *arr) {
            if constexpr (std::is_same_v<E, int>) {
              auto v = el.as_integer();
              if (!v) throw ConfigError(at + ": list entries must be integers");
              check_range(at, static_cast<double>(v->get()), f.lo, f.hi);
              out.push_back(static_cast<int>(v->get()));
            } else {
              bool ok;
              const double x = number_of(el, ok);
              if (!ok) throw ConfigError(at + ": list entries must be numbers");
              check_range(at, x, f.lo, f.hi);
              out.push_back(x);
            }
          }
          *p = std::move(out);
        }
      },
      f.value);
}

std::string fmt_double(double x) {
  std::string s = fmt::format("{}", x);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

}  // namespace

void validate(const Config& c, const std::string& source) {
  auto fail = [&](const std::string& m) { throw ConfigError(source + ": " + m); };
  if (c.scenario.min_altitude_km >= c.scenario.max_altitude_km)
    fail("[scenario] min_altitude_km must be below max_altitude_km");
  if (c.synthetic.min_altitude_km >= c.synthetic.max_altitude_km)
    fail("[synthetic] min_altitude_km must be below max_altitude_km");
  const auto& d = c.depot;
  const size_t n = d.altitude_km.size();
  if (n == 0) fail("[depot] altitude_km needs at least one depot");
  if (d.raan_offset_deg.size() != n || d.u_deg.size() != n ||
      (d.plane == "fixed" && d.inclination_deg.size() != n))
    fail(fmt::format(
        "[depot] altitude_km, inclination_deg, raan_offset_deg and u_deg must have one entry per depot ({})",
        n));
  if (c.hazard.nu_min_deg > c.hazard.nu_max_deg) fail("[hazard] nu_min_deg must not exceed nu_max_deg");
  if (c.transfer.phasing_min_altitude_km >= c.transfer.phasing_max_altitude_km)
    fail("[transfer] phasing_min_altitude_km must be below phasing_max_altitude_km");
}

void read_fields(const std::string& text, const std::string& source, const std::vector<ConfigField>& fields,
                 const std::vector<std::string>& other_tables) {
  toml::table tbl;
  try {
    tbl = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}:{}: {}", source, e.source().begin.line, e.description()));
  }
  for (const auto& [sec_key, sec_node] : tbl) {
    const std::string sec(sec_key.str());
    if (std::find(other_tables.begin(), other_tables.end(), sec) != other_tables.end()) continue;
    const bool known_section =
        std::any_of(fields.begin(), fields.end(), [&](const ConfigField& f) { return f.section == sec; });
    if (!known_section)
      throw ConfigError(
          fmt::format("{}:{}: unknown section [{}]", source, sec_node.source().begin.line, sec));
    const auto* t = sec_node.as_table();
    if (!t)
      throw ConfigError(
          fmt::format("{}:{}: [{}] must be a table", source, sec_node.source().begin.line, sec));
    for (const auto& [key, node] : *t) {
      const std::string k(key.str());
      auto it = std::find_if(fields.begin(), fields.end(),
                             [&](const ConfigField& f) { return f.section == sec && f.key == k; });
      const std::string at = where(source, node, sec, k);
      if (it == fields.end()) throw ConfigError(at + ": unknown key");
      assign(*it, node, at);
    }
  }
}

std::vector<std::string> config_tables() {
  Config c;
  std::vector<std::string> out;
  for (const auto& f : config_fields(c))
    if (std::find(out.begin(), out.end(), f.section) == out.end()) out.push_back(f.section);
  return out;
}

Config config_from_toml(const std::string& text, const std::string& source, Config base,
                        const std::vector<std::string>& other_tables) {
  Config c = std::move(base);
  read_fields(text, source, config_fields(c), other_tables);
  validate(c, source);
  return c;
}

std::string first_difference(const std::string& a, const std::string& b, const std::string& label_a,
                             const std::string& label_b) {
  std::istringstream sa(a), sb(b);
  std::string la, lb, section;
  while (true) {
    const bool ga = static_cast<bool>(std::getline(sa, la)), gb = static_cast<bool>(std::getline(sb, lb));
    if (!ga && !gb) return "";
    if (!ga) la.clear();
    if (!gb) lb.clear();
    if (!la.empty() && la[0] == '[') section = la;
    if (la != lb) {
      auto strip = [](const std::string& x) { return x.substr(0, x.find("  #")); };
      return fmt::format("{} {} has '{}', {} has '{}'", section, label_a, strip(la), label_b, strip(lb));
    }
  }
}

std::string read_config_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw ConfigError("config file '" + path + "' is a folder, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError("cannot open config file '" + path + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Config load_config(const std::string& path, Config base, const std::vector<std::string>& other_tables) {
  return config_from_toml(read_config_file(path), path, std::move(base), other_tables);
}

namespace {
// A TOML basic string: quotes, backslashes and control characters escaped, so it loads back.
std::string toml_string(const std::string& v) {
  std::string s = "\"";
  for (char ch : v) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      s += '\\';
      s += ch;
    } else if (u < 0x20 || u == 0x7f) {
      s += fmt::format("\\u{:04x}", u);
    } else {
      s += ch;
    }
  }
  return s + "\"";
}
}  // namespace

std::string fields_to_toml(const std::vector<ConfigField>& fields) {
  std::string out, section;
  for (const auto& f : fields) {
    if (f.section != section) {
      section = f.section;
      out += "\n[" + section + "]\n";
    }
    std::string val = std::visit(
        [&](auto* p) -> std::string {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, bool>) return *p ? "true" : "false";
          else if constexpr (std::is_same_v<T, int>) return std::to_string(*p);
          else if constexpr (std::is_same_v<T, double>) return fmt_double(*p);
          else if constexpr (std::is_same_v<T, std::string>) return toml_string(*p);
          else {
            std::vector<std::string> parts;
            for (auto x : *p) {
              if constexpr (std::is_same_v<typename T::value_type, int>) parts.push_back(std::to_string(x));
              else parts.push_back(fmt_double(x));
            }
            return "[" + fmt::format("{}", fmt::join(parts, ", ")) + "]";
          }
        },
        f.value);
    out += fmt::format("{} = {}", f.key, val);
    if (!f.help.empty()) out += "  # " + f.help;
    out += "\n";
  }
  return out;
}

std::string config_to_toml(const Config& cc, bool mission_only) {
  Config c = cc;
  return "# Kessler mission configuration (units in the key names; see docs/model.md)\n" +
         fields_to_toml(mission_only ? mission_fields(c) : config_fields(c));
}

}  // namespace kessler
