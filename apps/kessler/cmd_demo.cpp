// kessler demo: the cheapest Hohmann + plane-change transfers from the depot orbit to the bundled
// Iridium 33 debris (a first look at the catalogue; the mission evaluation is `kessler eval`).
#include <fmt/core.h>

#include <algorithm>
#include <cmath>

#include "commands.hpp"
#include "kessler/astro/maneuvers.hpp"
#include "kessler/astro/tle.hpp"

namespace kessler::cli {

void add_demo(CLI::App& app) {
  auto* sub = app.add_subcommand("demo", "Cheapest transfers from the 700 km, 96 deg depot orbit to the Iridium 33 debris");
  static int top = 10;
  sub->add_option("--top", top, "How many transfers to list")->check(CLI::PositiveNumber);
  registry().push_back({sub, [] {
    using namespace kessler::astro;
    const auto cat = load_tle(data_file("iridium33_debris_2021-10.tle"));
    std::vector<const Tle*> deb;
    double sx = 0, sy = 0;
    for (const auto& t : cat.records) {
      const double alt = t.elements.a - R_EARTH;
      if (t.norad_id == 24946 || alt < 700.0 || alt > 800.0) continue;
      deb.push_back(&t);
      sx += std::cos(t.elements.raan);
      sy += std::sin(t.elements.raan);
    }
    const double raan0 = wrap_two_pi(std::atan2(sy, sx));
    const double r0 = R_EARTH + 700.0, i0 = 96.0 * DEG;
    const Vec3 h0(std::sin(i0) * std::sin(raan0), -std::sin(i0) * std::cos(raan0), std::cos(i0));
    struct Row { const Tle* t; double theta, dv, tof; };
    std::vector<Row> rows;
    for (const Tle* t : deb) {
      const auto& e = t->elements;
      const Vec3 h(std::sin(e.i) * std::sin(e.raan), -std::sin(e.i) * std::cos(e.raan), std::cos(e.i));
      const double th = std::acos(std::clamp(h0.dot(h), -1.0, 1.0));
      const auto x = hohmann_plane_change(r0, e.a, th);
      rows.push_back({t, th, x.dv_total, x.tof});
    }
    std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.dv < b.dv; });
    fmt::print("Iridium 33 debris with mean altitude 700-800 km: {} objects; depot RAAN {:.2f} deg\n",
               deb.size(), raan0 / DEG);
    fmt::print("{:>8} {:>10} {:>12} {:>10} {:>10}\n", "norad", "alt_km", "plane_deg", "dv_mps", "tof_min");
    for (int k = 0; k < std::min<int>(top, static_cast<int>(rows.size())); ++k) {
      const auto& r = rows[k];
      fmt::print("{:>8} {:>10.1f} {:>12.3f} {:>10.1f} {:>10.1f}\n", r.t->norad_id, r.t->elements.a - R_EARTH,
                 r.theta / DEG, r.dv * 1000.0, r.tof / 60.0);
    }
    return 0;
  }});
}

}  // namespace kessler::cli
