// kessler: the command-line front end.
#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include <exception>

#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Kessler: multi-debris rendezvous planning with refuelling and collision avoidance"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "kessler 0.1.0");
  kessler::cli::add_all_commands(app);
  for (int k = 0; k < argc; ++k) kessler::cli::command_line() += (k ? " " : "") + std::string(argv[k]);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) { return app.exit(e); }
  try {
    return kessler::cli::run_selected(app);
  } catch (const std::exception& e) {
    fmt::print(stderr, "kessler: error: {}\n", e.what());
    return 1;
  }
}
