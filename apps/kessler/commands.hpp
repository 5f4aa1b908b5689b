#pragma once
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "kessler/mission/config.hpp"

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

// --preset NAME / --config FILE on a subcommand; resolve() gives the configuration.
struct ConfigOptions {
  std::string preset = "paper";
  std::string file;
  void add(CLI::App* sub);
  [[nodiscard]] kessler::Config resolve() const;
};

}  // namespace kessler::cli
