#pragma once
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace kessler::cli {

// Each command registers itself with a callback run after parsing.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

std::vector<Command>& registry();
void add_all_commands(CLI::App& app);
int run_selected(CLI::App& app);

void add_demo(CLI::App& app);
void add_bench(CLI::App& app);

// Path of a bundled data file: $KESSLER_DATA, then data/ next to the executable's parents, then
// the source tree's data/ recorded at build time.
std::string data_file(const std::string& name);

}  // namespace kessler::cli
