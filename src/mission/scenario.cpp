#include "kessler/mission/scenario.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <map>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "kessler/astro/elements.hpp"
#include "kessler/astro/tle.hpp"
#include "kessler/mission/transfer.hpp"
#include "kessler/util/rng.hpp"

namespace kessler {

using namespace astro;

std::string data_path(const std::string& name) {
  namespace fs = std::filesystem;
  if (const char* d = std::getenv("KESSLER_DATA")) return (fs::path(d) / name).string();
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    for (fs::path p = exe.parent_path(); !p.empty() && p != p.root_path(); p = p.parent_path()) {
      const fs::path cand = p / "data" / name;
      if (fs::exists(cand, ec)) return cand.string();
    }
  }
  return (fs::path(KESSLER_DATA_DIR) / name).string();
}

std::shared_ptr<const Catalogue> load_catalogue(const Config& config) {
  auto cat = std::make_shared<Catalogue>();
  const auto& sc = config.scenario;
  if (sc.source == "synthetic") {
    cat->source = "synthetic";
    const auto& sy = config.synthetic;
    cat->mean_raan = wrap_two_pi(sy.raan_deg * DEG);
    cat->mean_plane_i = sy.inclination_deg * DEG;
    cat->mean_plane_raan = cat->mean_raan;
    return cat;
  }
  const std::string path = sc.source == "iridium33" ? data_path("iridium33_debris_2021-10.tle") : sc.source;
  cat->source = path;
  const auto tles = load_tle(path);
  cat->records_read = static_cast<int>(tles.records.size());
  double sx = 0, sy = 0, si = 0;
  std::map<int, int> first_line;  // NORAD id -> line of its first record
  for (const auto& t : tles.records) {
    const auto [it, fresh] = first_line.emplace(t.norad_id, t.line_number);
    if (!fresh)
      throw ConfigError(
          fmt::format("{}:{}: object {} appears twice (first at line {}); a catalogue lists each "
                      "object once",
                      path, t.line_number, t.norad_id, it->second));
    const double alt = t.elements.a - R_EARTH;
    if (alt < sc.min_altitude_km || alt > sc.max_altitude_km) continue;
    if (std::find(sc.exclude_norad.begin(), sc.exclude_norad.end(), t.norad_id) != sc.exclude_norad.end())
      continue;
    CatalogueObject o;
    o.norad_id = t.norad_id;
    o.name = t.name;
    o.a = t.elements.a;
    o.e = t.elements.e;
    o.i = t.elements.i;
    o.raan = t.elements.raan;
    o.argp = t.elements.argp;
    o.mean_anomaly = t.elements.mean_anomaly;
    o.n = std::sqrt(MU_EARTH / (o.a * o.a * o.a));
    o.epoch_jd = t.epoch_jd;
    o.plane = make_circular_orbit(o.a, o.i, o.raan, 0.0);
    cat->latest_epoch_jd = std::max(cat->latest_epoch_jd, o.epoch_jd);
    cat->objects.push_back(o);
    sx += std::cos(o.raan);
    sy += std::sin(o.raan);
    si += o.i;
  }
  if (static_cast<int>(cat->objects.size()) < sc.n_debris)
    throw ConfigError(fmt::format(
        "{}: {} objects pass the altitude filter [{}, {}] km, fewer than [scenario] n_debris = {}", path,
        cat->objects.size(), sc.min_altitude_km, sc.max_altitude_km, sc.n_debris));
  // The cloud's mean plane: mean inclination and circular mean RAAN.
  cat->mean_raan = wrap_two_pi(std::atan2(sy, sx));
  cat->mean_plane_i = si / static_cast<double>(cat->objects.size());
  cat->mean_plane_raan = cat->mean_raan;
  const std::size_t m = cat->objects.size();
  if (m <= Catalogue::MAX_PAIR_TABLE) {
    cat->pair_legs.resize(m * m);
    for (std::size_t a = 0; a < m; ++a)
      for (std::size_t b = 0; b < m; ++b)
        cat->pair_legs[a * m + b] = transfer_leg(cat->objects[a].plane, cat->objects[b].plane);
  }
  return cat;
}

Scenario make_scenario(const Config& config, const Catalogue& cat, std::uint64_t seed) {
  Scenario s;
  s.seed = seed;
  Rng rng(derive_seed(seed, Stream::scenario));
  const int n = config.scenario.n_debris;
  s.debris.reserve(n);
  if (cat.source == "synthetic") {
    const auto& sy = config.synthetic;
    s.epoch_jd = 0.0;
    for (int k = 0; k < n; ++k) {
      Debris d;
      d.index = k;
      d.norad_id = 900000 + k;
      const double a = R_EARTH + rng.uniform(sy.min_altitude_km, sy.max_altitude_km);
      d.e = rng.uniform(0.0, sy.max_eccentricity);
      const double inc =
          std::clamp(sy.inclination_deg + sy.inclination_spread_deg * rng.normal(), 0.0, 180.0) * DEG;
      const double raan = wrap_two_pi((sy.raan_deg + sy.raan_spread_deg * rng.normal()) * DEG);
      d.orbit = make_circular_orbit(a, inc, raan, rng.uniform(0.0, TWO_PI));
      s.debris.push_back(d);
    }
  } else {
    s.epoch_jd = cat.latest_epoch_jd + rng.uniform(0.0, config.scenario.epoch_offset_max_days);
    // Partial Fisher-Yates: n objects without replacement.
    std::vector<int> idx(cat.objects.size());
    for (size_t k = 0; k < idx.size(); ++k) idx[k] = static_cast<int>(k);
    for (int k = 0; k < n; ++k) {
      const int j = k + static_cast<int>(rng.below(idx.size() - k));
      std::swap(idx[k], idx[j]);
      const auto& o = cat.objects[idx[k]];
      Debris d;
      d.index = k;
      d.catalogue_index = idx[k];
      d.norad_id = o.norad_id;
      d.e = o.e;
      // Two-body motion from the TLE epoch to t0; u = argp + M (circular planning orbit).
      const double dt = (s.epoch_jd - o.epoch_jd) * SECONDS_PER_DAY;
      d.orbit = cat.plane_of(idx[k]);  // plane vectors computed once by load_catalogue
      d.orbit.u0 = wrap_two_pi(o.argp + o.mean_anomaly + o.n * dt);
      s.debris.push_back(d);
    }
  }
  const auto& dp = config.depot;
  for (size_t k = 0; k < dp.altitude_km.size(); ++k) {
    double inc, raan;
    if (dp.plane == "debris-mean") {
      inc = cat.mean_plane_i;
      raan = wrap_two_pi(cat.mean_plane_raan + dp.raan_offset_deg[k] * DEG);
    } else {
      inc = dp.inclination_deg[k] * DEG;
      raan = wrap_two_pi(cat.mean_raan + dp.raan_offset_deg[k] * DEG);
    }
    s.depots.push_back(make_circular_orbit(R_EARTH + dp.altitude_km[k], inc, raan, dp.u_deg[k] * DEG));
  }
  return s;
}

}  // namespace kessler
