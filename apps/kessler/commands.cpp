#include "commands.hpp"

#include <fmt/core.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "kessler/mission/scenario.hpp"
#include "kessler/util/dist.hpp"

namespace kessler::cli {

std::vector<Command>& registry() {
  static std::vector<Command> r;
  return r;
}

void add_all_commands(CLI::App& app) {
  add_config(app);
  add_scenario(app);
  add_eval(app);
  add_bound(app);
  add_bench(app);
  add_sweep(app);
#ifdef KESSLER_WITH_TORCH
  add_train(app);
#endif
}

std::vector<std::string> strategy_list(const std::string& list, const std::string& option) {
  std::vector<std::string> names;
  std::stringstream ss(list);
  std::string x;
  while (std::getline(ss, x, ','))
    if (!x.empty()) names.push_back(x);
  const auto known = kessler::strategy_names();
  if (names.empty())
    throw std::invalid_argument(
        fmt::format("{}: no strategy given (known: {})", option, fmt::join(known, ", ")));
  for (const auto& s : names) {
    if (std::find(known.begin(), known.end(), s) == known.end())
      throw std::invalid_argument(
          fmt::format("{}: unknown strategy '{}' (known: {})", option, s, fmt::join(known, ", ")));
    if (std::count(names.begin(), names.end(), s) > 1)
      throw std::invalid_argument(fmt::format("{}: '{}' is named more than once", option, s));
  }
  return names;
}

std::string jobs_text(int jobs) {
  return dist::size() > 1 ? fmt::format("{} ranks x {} jobs", dist::size(), jobs)
                          : fmt::format("{} jobs", jobs);
}

std::string& command_line() {
  static std::string s;
  return s;
}

namespace {
// The bundled policies, one per preset it was trained for (models/README.md); the first is the
// default and the one a configuration that none fits is compared with.
constexpr const char* BUNDLED[] = {"paper-dagger.kpol", "tanker-gamma1.kpol", "coplanar-depot.kpol"};
std::string bundled_path(const char* name) { return kessler::data_path(std::string("../models/") + name); }
}  // namespace

void PolicyOptions::add(CLI::App* sub) {
  std::vector<std::string> names;
  for (const char* name : BUNDLED) names.push_back(fmt::format("models/{}", name));
  sub->add_option("--policy", file,
                  fmt::format("Trained policy (.kpol) for the RL strategies [default: the bundled policy "
                              "trained for the configuration: {}]",
                              fmt::join(names, ", ")));
  sub->add_flag("--rl-sample", sample,
                "rl-rl, rl-greedy and greedy-rl sample from the masked policy instead of taking its most "
                "likely action (rl-mcts, rl-beam, rl-rollout and rl-lookahead always take it)");
}

std::string PolicyOptions::bundled() { return bundled_path(BUNDLED[0]); }

std::string PolicyOptions::label(const std::string& path) {
  for (const char* name : BUNDLED)
    if (path == bundled_path(name)) return fmt::format("models/{} (bundled)", name);
  return path;
}

bool PolicyOptions::available() const { return std::filesystem::exists(file.empty() ? bundled() : file); }

void PolicyOptions::load_into(kessler::StrategyParams& p, const kessler::Config& config) const {
  std::string path = file.empty() ? bundled() : file;
  auto policy = std::make_shared<const kessler::MlpPolicy>(kessler::MlpPolicy::load(path));
  if (file.empty()) {
    // the bundled policy trained for this configuration: the first of BUNDLED that fits
    bool fits = true;
    try {
      policy->check_compatible(config, path);
    } catch (const kessler::PolicyError&) { fits = false; }
    for (std::size_t k = 1; !fits && k < std::size(BUNDLED); ++k) {
      const std::string other_path = bundled_path(BUNDLED[k]);
      if (!std::filesystem::exists(other_path)) continue;
      auto other = std::make_shared<const kessler::MlpPolicy>(kessler::MlpPolicy::load(other_path));
      try {
        other->check_compatible(config, other_path);
        policy = std::move(other);
        path = other_path;
        fits = true;
      } catch (const kessler::PolicyError&) {
        // none fits: the error below names paper-dagger.kpol's first difference
      }
    }
  }
  policy->check_compatible(config, path);
  p.policy = std::move(policy);
  p.policy_source = path;
  p.rl_sample = sample;
}

int run_selected(CLI::App& app) {
  for (auto& c : registry())
    if (c.app->parsed()) return c.run();
  return 1;
}

void ConfigOptions::add(CLI::App* sub) {
  sub->add_option("--preset", preset, "Configuration preset (paper, coplanar-depot, tanker)")
      ->capture_default_str();
  sub->add_option("--config", file, "TOML configuration file (applied over the preset)");
}

void PlannerOptions::add(CLI::App* sub) {
  struct Opt {
    const char* flag;
    const char* key;
    const char* help;
    bool quoted;
  };
  static const Opt opts[] = {
      {"--mcts-sims", "mcts.simulations", "MCTS simulations per decision ([mcts] simulations, paper 200)",
       false},
      {"--mcts-depth", "mcts.rollout_depth", "MCTS rollout depth ([mcts] rollout_depth, paper 15)", false},
      {"--mcts-c", "mcts.c_uct", "MCTS exploration constant ([mcts] c_uct, paper 1.5)", false},
      {"--mcts-evaluator", "mcts.evaluator", "MCTS leaf evaluator: rollout or heuristic", true},
      {"--mcts-rollout", "mcts.rollout_policy", "MCTS rollout policy: greedy or random", true},
      {"--mcts-prior", "mcts.prior", "MCTS prior: none (UCT) or cost (PUCT)", true},
      {"--mcts-reuse", "mcts.reuse_tree", "MCTS tree reuse between decisions: true or false", false},
      {"--rl-mcts-sims", "mcts.rl_simulations", "rl-mcts simulations per decision ([mcts] rl_simulations)",
       false},
      {"--rl-mcts-mix", "mcts.rl_value_mix",
       "rl-mcts leaf value: (1 - X) value network + X rollout ([mcts] rl_value_mix)", false},
      {"--rl-mcts-c", "mcts.rl_c_uct", "rl-mcts exploration constant ([mcts] rl_c_uct)", false},
      {"--rl-mcts-rollout", "mcts.rl_rollout", "rl-mcts rollout: greedy, policy or best ([mcts] rl_rollout)",
       true},
      {"--beam-width", "beam.width", "Beam width ([beam] width)", false},
      {"--beam-depth", "beam.depth", "Beam depth, decisions looked ahead ([beam] depth)", false},
      {"--rl-beam-width", "beam.rl_width", "rl-beam width ([beam] rl_width)", false},
      {"--rl-beam-depth", "beam.rl_depth", "rl-beam depth before the policy's completion ([beam] rl_depth)",
       false},
      {"--rl-rollout-seeds", "rollout.hazard_seeds",
       "rl-rollout completions with hazards per valued action ([rollout] hazard_seeds)", false},
      {"--rl-rollout-top", "rollout.top", "rl-rollout actions valued ([rollout] top)", false},
      {"--rl-rollout-margin", "rollout.margin",
       "rl-rollout visits by which the best must beat the policy's choice ([rollout] margin)", false},
      {"--rl-rollout-detours", "rollout.detours",
       "rl-rollout also values detours: true or false ([rollout] detours)", false},
      {"--rl-lookahead-top", "lookahead.top",
       "rl-lookahead: other actions valued beside the policy's choice ([lookahead] top)", false},
      {"--rl-lookahead-depth", "lookahead.depth",
       "rl-lookahead: steps flown per valued action before the value network ([lookahead] depth)", false},
      {"--rl-lookahead-margin", "lookahead.margin",
       "rl-lookahead: visits by which the best must beat the policy's choice ([lookahead] margin)", false},
  };
  for (const Opt& o : opts) {
    sub->add_option_function<std::string>(
        o.flag,
        [this, o](const std::string& v) {
          std::string val = v;
          if (!o.quoted)
            for (char ch : v)
              if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '.' && ch != '+' && ch != '-')
                throw CLI::ValidationError(o.flag, fmt::format("'{}' is not a number or true/false", v));
          if (o.quoted) {
            val = "\"";
            for (char ch : v) {
              if (ch == '"' || ch == '\\') val += '\\';
              if (static_cast<unsigned char>(ch) < 0x20) continue;  // no control characters in a name
              val += ch;
            }
            val += "\"";
          }
          values.push_back({o.flag, o.key, val});
        },
        o.help);
  }
}

kessler::Config PlannerOptions::apply(kessler::Config cfg) const {
  for (const auto& v : values) {
    const auto dot = v.key.find('.');
    const std::string text = fmt::format("{} = {}\n", v.key.substr(dot + 1), v.toml);
    cfg = kessler::config_from_toml("[" + v.key.substr(0, dot) + "]\n" + text, "option " + v.flag, cfg);
  }
  return cfg;
}

kessler::Config ConfigOptions::resolve() const {
  kessler::Config base = kessler::preset(preset);
  if (file.empty()) return base;
  return kessler::load_config(file, base, {"ppo", "expert"});  // the learning layer's tables
}

#ifdef KESSLER_WITH_TORCH
kessler::TrainConfig ConfigOptions::resolve_training() const {
  kessler::TrainConfig base(kessler::preset(preset));
  if (file.empty()) return base;
  return kessler::load_train_config(file, base);
}
#endif

}  // namespace kessler::cli
