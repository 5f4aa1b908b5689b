// kessler config: print the resolved configuration; kessler scenario: the sampled debris table.
#include <fmt/core.h>

#include "commands.hpp"
#include "kessler/astro/elements.hpp"
#include "kessler/astro/tle.hpp"
#include "kessler/mission/scenario.hpp"

namespace kessler::cli {

void add_config(CLI::App& app) {
  auto* sub =
      app.add_subcommand("config", "Print the whole resolved configuration as TOML (loads back unchanged)");
  auto opt = std::make_shared<ConfigOptions>();
  opt->add(sub);
  registry().push_back({sub, [opt] {
#ifdef KESSLER_WITH_TORCH
                          fmt::print("{}", train_config_to_toml(opt->resolve_training()));
#else
                          fmt::print("{}", config_to_toml(opt->resolve()));
#endif
                          return 0;
                        }});
}

void add_scenario(CLI::App& app) {
  auto* sub = app.add_subcommand("scenario", "Print the debris sampled for a scenario seed");
  struct Args {
    ConfigOptions config;
    std::uint64_t seed = 0;
  };
  auto a = std::make_shared<Args>();
  a->config.add(sub);
  sub->add_option("--seed", a->seed, "Scenario seed")->capture_default_str()->check(seed_validator());
  registry().push_back(
      {sub, [a] {
         using namespace kessler::astro;
         const std::uint64_t seed = a->seed;
         const Config c = a->config.resolve();
         const auto cat = load_catalogue(c);
         const Scenario s = make_scenario(c, *cat, seed);
         fmt::print("# source {} ({} eligible objects), scenario seed {}, epoch JD {:.6f} ({})\n",
                    cat->source, cat->objects.size(), seed, s.epoch_jd,
                    s.epoch_jd > 0 ? jd_to_iso(s.epoch_jd) : "synthetic");
         for (size_t d = 0; d < s.depots.size(); ++d)
           fmt::print("# depot {}: alt_km {:.1f} i_deg {:.3f} raan_deg {:.3f} u_deg {:.3f}\n", d,
                      s.depots[d].a - R_EARTH, s.depots[d].i / DEG, s.depots[d].raan / DEG,
                      wrap_two_pi(s.depots[d].u0) / DEG);
         fmt::print("{:>5} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9}\n", "index", "norad", "alt_km", "e", "i_deg",
                    "raan_deg", "u0_deg");
         for (const auto& d : s.debris)
           fmt::print("{:>5} {:>8} {:>8.1f} {:>8.5f} {:>8.3f} {:>9.3f} {:>9.3f}\n", d.index, d.norad_id,
                      d.orbit.a - R_EARTH, d.e, d.orbit.i / DEG, d.orbit.raan / DEG,
                      wrap_two_pi(d.orbit.u0) / DEG);
         return 0;
       }});
}

}  // namespace kessler::cli
