#pragma once
// Scenarios (MODEL.md section 4): a debris sample, the depots and the scenario epoch.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "kessler/astro/maneuvers.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/orbit.hpp"

namespace kessler {

// One eligible catalogue object as two-body elements at its own epoch.
struct CatalogueObject {
  int norad_id = 0;
  std::string name;
  double a = 0, e = 0, i = 0, raan = 0, argp = 0, mean_anomaly = 0;  // km, rad
  double n = 0;                                                      // mean motion [rad/s]
  double epoch_jd = 0;                                               // element epoch
  CircularOrbit plane;  // the circular planning orbit with u0 = 0 (load_catalogue fills it)
};

// The filtered catalogue a scenario samples from (immutable; shared by environments and clones).
struct Catalogue {
  std::string source;  // path, or "synthetic"
  std::vector<CatalogueObject> objects;
  double latest_epoch_jd = 0;  // scenario epochs are this plus a random offset
  double mean_raan = 0;        // circular mean RAAN of the eligible objects [rad]
  double mean_plane_i = 0;     // the cloud's mean plane: mean inclination, circular mean RAAN
  double mean_plane_raan = 0;
  int records_read = 0;  // before filtering
  // The Hohmann leg between every ordered pair of objects, hohmann_plane_change(a_i, a_j, angle
  // between the planes), row-major [from * size + to]: planes and radii never change, so the
  // environment's transfer costs between debris reuse it. Empty for catalogues larger than
  // MAX_PAIR_TABLE objects (the legs are then computed as needed).
  static constexpr std::size_t MAX_PAIR_TABLE = 1024;
  // Object o's circular planning orbit with u0 = 0: its `plane`, or computed when the catalogue
  // was filled by hand without it.
  [[nodiscard]] CircularOrbit plane_of(std::size_t o) const {
    const CatalogueObject& c = objects[o];
    if (c.plane.a == c.a && c.plane.i == c.i && c.plane.raan == c.raan) return c.plane;
    return make_circular_orbit(c.a, c.i, c.raan, 0.0);
  }
  std::vector<astro::HohmannPlaneChangeResult> pair_legs;
  [[nodiscard]] const astro::HohmannPlaneChangeResult* leg(int from, int to) const {
    if (pair_legs.empty() || from < 0 || to < 0) return nullptr;
    return &pair_legs[static_cast<std::size_t>(from) * objects.size() + static_cast<std::size_t>(to)];
  }
};

struct Debris {
  int index = 0;             // position in the scenario (action index)
  int catalogue_index = -1;  // position in Catalogue::objects (-1: synthetic)
  int norad_id = 0;
  double e = 0.0;  // catalogue eccentricity (the planning orbit is circular)
  CircularOrbit orbit;
};

struct Scenario {
  std::uint64_t seed = 0;
  double epoch_jd = 0.0;  // t = 0
  std::vector<Debris> debris;
  std::vector<CircularOrbit> depots;
};

// Bundled data file: $KESSLER_DATA/<name>, else data/<name> beside the executable's folders,
// else the source tree's data/ recorded at build time.
[[nodiscard]] std::string data_path(const std::string& name);

// Reads and filters the catalogue named by config.scenario (a synthetic config gives an empty
// catalogue whose mean plane comes from [synthetic]). Errors name the file.
[[nodiscard]] std::shared_ptr<const Catalogue> load_catalogue(const Config& config);

// Samples a scenario. Deterministic in (config, catalogue, seed).
[[nodiscard]] Scenario make_scenario(const Config& config, const Catalogue& catalogue, std::uint64_t seed);

}  // namespace kessler
