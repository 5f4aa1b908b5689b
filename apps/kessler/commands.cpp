#include "commands.hpp"

#include <filesystem>

#include "kessler/mission/scenario.hpp"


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
#ifdef KESSLER_WITH_TORCH
  add_train(app);
#endif
}

std::string& command_line() {
  static std::string s;
  return s;
}

void PolicyOptions::add(CLI::App* sub) {
  sub->add_option("--policy", file, "Trained policy (.kpol) for the RL strategies [default: the bundled models/paper.kpol]");
  sub->add_flag("--rl-sample", sample, "RL planners sample from the masked policy instead of taking its most likely action");
}

std::string PolicyOptions::bundled() { return kessler::data_path("../models/paper.kpol"); }

bool PolicyOptions::available() const { return std::filesystem::exists(file.empty() ? bundled() : file); }

void PolicyOptions::load_into(kessler::StrategyParams& p, const kessler::Config& config) const {
  const std::string path = file.empty() ? bundled() : file;
  auto policy = std::make_shared<const kessler::MlpPolicy>(kessler::MlpPolicy::load(path));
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
  sub->add_option("--preset", preset, "Configuration preset (paper, coplanar-depot)")->capture_default_str();
  sub->add_option("--config", file, "TOML configuration file (applied over the preset)");
}

kessler::Config ConfigOptions::resolve() const {
  kessler::Config base = kessler::preset(preset);
  if (file.empty()) return base;
  return kessler::load_config(file, base);
}

}  // namespace kessler::cli
