#pragma once
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "kessler/eval/evaluate.hpp"
#include "kessler/mission/config.hpp"
#ifdef KESSLER_WITH_TORCH
#include "kessler/learn/config.hpp"
#endif

namespace kessler::cli {

// Each command registers itself with a callback run after parsing.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

std::vector<Command>& registry();
void add_all_commands(CLI::App& app);
int run_selected(CLI::App& app);

void add_config(CLI::App& app);
void add_scenario(CLI::App& app);
void add_bench(CLI::App& app);
void add_eval(CLI::App& app);
void add_bound(CLI::App& app);
void add_sweep(CLI::App& app);
void add_train(CLI::App& app);  // with LibTorch only

// A seed option: a non-negative integer (an unsigned option would otherwise wrap -1 to 2^64 - 1).
inline CLI::Validator seed_validator() {
  return CLI::Validator(
      [](std::string& v) {
        if (v.empty() || v.find_first_not_of("0123456789") != std::string::npos)
          return std::string("a seed is a non-negative integer, got '") + v + "'";
        return std::string();
      },
      "SEED");
}

// The strategies of a comma-separated list (kessler eval's names), each known and named once;
// throws std::invalid_argument naming `option` otherwise.
std::vector<std::string> strategy_list(const std::string& list, const std::string& option);

// "N jobs", or "R ranks x N jobs" under MPI, for the records of a run.
std::string jobs_text(int jobs);

// The command line as typed (recorded in trained policies).
std::string& command_line();

// --policy FILE / --rl-sample for the RL strategies. The default is the bundled policy.
struct PolicyOptions {
  std::string file;
  bool sample = false;
  void add(CLI::App* sub);
  [[nodiscard]] static std::string bundled();  // models/paper-dagger.kpol of the source tree
  // Loads the policy into p and checks that it fits `config`; throws naming the file.
  void load_into(kessler::StrategyParams& p, const kessler::Config& config) const;
  [[nodiscard]] bool available() const;
  // How a policy file is named in results: "models/NAME (bundled)" for a bundled one, else the path.
  [[nodiscard]] static std::string label(const std::string& path);
};

// The planner options (--mcts-sims, --beam-width, ...): each sets one key of [mcts] or [beam] over
// the configuration, validated like the key in a file (range, allowed values).
struct PlannerOptions {
  struct Value {
    std::string flag, key, toml;  // the option, its section.key, its value as TOML
  };
  std::vector<Value> values;
  void add(CLI::App* sub);
  // cfg with the options applied; throws ConfigError naming the option's key.
  [[nodiscard]] kessler::Config apply(kessler::Config cfg) const;
};

// --preset NAME / --config FILE on a subcommand; resolve() gives the configuration.
struct ConfigOptions {
  std::string preset = "paper";
  std::string file;
  void add(CLI::App* sub);
  // The mission configuration; a file's [ppo] table is left to the learning layer.
  [[nodiscard]] kessler::Config resolve() const;
#ifdef KESSLER_WITH_TORCH
  // The mission configuration and the [ppo] table (kessler train, kessler config).
  [[nodiscard]] kessler::TrainConfig resolve_training() const;
#endif
};

}  // namespace kessler::cli
