#include "commands.hpp"


namespace kessler::cli {

std::vector<Command>& registry() {
  static std::vector<Command> r;
  return r;
}

void add_all_commands(CLI::App& app) {
  add_config(app);
  add_scenario(app);
  add_eval(app);
  add_bench(app);
}

int run_selected(CLI::App& app) {
  for (auto& c : registry())
    if (c.app->parsed()) return c.run();
  return 1;
}

void ConfigOptions::add(CLI::App* sub) {
  sub->add_option("--preset", preset, "Configuration preset (paper, coplanar-depot)")->capture_default_str();
  sub->add_option("--config", file, "TOML configuration file (applied over the preset)");
}

kessler::Config ConfigOptions::resolve() const {
  kessler::Config base = kessler::preset(preset);
  if (file.empty()) return base;
  return kessler::load_config(file, base);
}

}  // namespace kessler::cli
