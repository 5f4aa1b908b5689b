// Mission model: configuration, scenario, transfer model (MODEL.md sections 3-5).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include "kessler/astro/maneuvers.hpp"
#include "kessler/astro/propagate.hpp"
#include "kessler/env/env.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/hazard.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/util/rng.hpp"

using namespace kessler;
using namespace kessler::astro;

namespace {
std::string config_error(const std::string& text) {
  try {
    (void)config_from_toml(text, "test.toml");
  } catch (const ConfigError& e) { return e.what(); }
  ADD_FAILURE() << "no error for " << text;
  return "";
}
}  // namespace

TEST(Config, PresetRoundTripsThroughToml) {
  for (const auto& name : preset_names()) {
    const Config c = preset(name);
    const std::string text = config_to_toml(c);
    const Config back = config_from_toml(text, "roundtrip.toml", Config{});
    EXPECT_EQ(config_to_toml(back), text) << name;
  }
  EXPECT_EQ(preset("coplanar-depot").depot.plane, "debris-mean");
  EXPECT_THROW((void)preset("nope"), ConfigError);
}

TEST(Config, ErrorsNameFileLineAndKey) {
  std::string m = config_error("[budget]\ndv_max_kms = 3.0\nfuel_kg = 5\n");
  EXPECT_NE(m.find("test.toml:3"), std::string::npos) << m;
  EXPECT_NE(m.find("[budget] fuel_kg"), std::string::npos) << m;
  EXPECT_NE(m.find("unknown key"), std::string::npos) << m;
  m = config_error("[hazard]\nprobability = \"high\"\n");
  EXPECT_NE(m.find("[hazard] probability"), std::string::npos) << m;
  EXPECT_NE(m.find("expected a number"), std::string::npos) << m;
  m = config_error("[hazard]\nprobability = 1.5\n");
  EXPECT_NE(m.find("out of range"), std::string::npos) << m;
  m = config_error("[nonsense]\nx = 1\n");
  EXPECT_NE(m.find("unknown section [nonsense]"), std::string::npos) << m;
  m = config_error("[depot]\nplane = \"tilted\"\n");
  EXPECT_NE(m.find("not one of"), std::string::npos) << m;
  m = config_error("[depot]\naltitude_km = [700.0, 710.0]\n");
  EXPECT_NE(m.find("one entry per depot"), std::string::npos) << m;
  m = config_error("[budget\n");
  EXPECT_NE(m.find("test.toml:1"), std::string::npos) << m;
  // [ppo] belongs to the learning layer: refused here unless named as another layer's table
  m = config_error("[ppo]\nminibatch = 4096\n");
  EXPECT_NE(m.find("unknown section [ppo]"), std::string::npos) << m;
  EXPECT_NO_THROW((void)config_from_toml("[ppo]\nminibatch = 4096\n", "test.toml", Config{}, {"ppo"}));
  EXPECT_THROW((void)load_config("/nonexistent/k.toml"), ConfigError);
  // a folder where a file is expected is refused, not read as an empty file
  try {
    (void)load_config(std::filesystem::temp_directory_path().string());
    ADD_FAILURE() << "a folder was accepted as a config file";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("is a folder"), std::string::npos) << e.what();
  }
  // control characters in a string value are escaped, so the output loads back
  Config odd;
  odd.scenario.source = "line1\nline2\t\x01\"q\"";
  const Config back = config_from_toml(config_to_toml(odd), "odd.toml", Config{});
  EXPECT_EQ(back.scenario.source, odd.scenario.source);
}

TEST(Scenario, CatalogueFilterAndSampling) {
  Config c;
  const auto cat = load_catalogue(c);
  EXPECT_EQ(cat->objects.size(), 163u);  // data/README.md: 164 in the band, minus the parent
  const Scenario s1 = make_scenario(c, *cat, 7), s2 = make_scenario(c, *cat, 7),
                 s3 = make_scenario(c, *cat, 8);
  ASSERT_EQ(s1.debris.size(), 50u);
  std::set<int> ids;
  for (const auto& d : s1.debris) ids.insert(d.norad_id);
  EXPECT_EQ(ids.size(), 50u);  // without replacement
  EXPECT_EQ(s1.debris[10].norad_id, s2.debris[10].norad_id);
  EXPECT_EQ(s1.epoch_jd, s2.epoch_jd);
  EXPECT_NE(s1.epoch_jd, s3.epoch_jd);
  EXPECT_GE(s1.epoch_jd, cat->latest_epoch_jd);
  EXPECT_LT(s1.epoch_jd, cat->latest_epoch_jd + 1.0);
  // depot: 700 km, 96 deg, the catalogue's circular mean RAAN
  EXPECT_NEAR(s1.depots[0].a, R_EARTH + 700.0, 1e-9);
  EXPECT_NEAR(s1.depots[0].i, 96.0 * DEG, 1e-12);
  EXPECT_NEAR(s1.depots[0].raan, cat->mean_raan, 1e-12);
  const Scenario cp = make_scenario(preset("coplanar-depot"), *cat, 7);
  EXPECT_NEAR(cp.depots[0].i, cat->mean_plane_i, 1e-12);
  EXPECT_NEAR(cp.depots[0].i / DEG, 86.36, 0.2);  // data/README.md: median inclination
}

TEST(Scenario, SyntheticGenerator) {
  Config c;
  c.scenario.source = "synthetic";
  const auto cat = load_catalogue(c);
  const Scenario s = make_scenario(c, *cat, 3);
  ASSERT_EQ(s.debris.size(), 50u);
  for (const auto& d : s.debris) {
    EXPECT_GE(d.orbit.a - R_EARTH, 700.0);
    EXPECT_LE(d.orbit.a - R_EARTH, 800.0);
    EXPECT_LT(d.e, 0.005);
  }
}

TEST(Transfer, BestPhasingMatchesBruteForce) {
  Config c;
  Rng rng(11);
  for (int k = 0; k < 400; ++k) {
    const double r = R_EARTH + rng.uniform(650, 900), lead = rng.uniform(0, TWO_PI);
    if (k % 4 == 0) c.transfer.time_weight = rng.uniform(0.0, 5.0);
    const auto fast = best_phasing(r, lead, c), ref = best_phasing_brute_force(r, lead, c);
    ASSERT_EQ(fast.feasible, ref.feasible) << k;
    EXPECT_EQ(fast.k, ref.k) << k << " lead " << lead;
    EXPECT_EQ(fast.catch_up, ref.catch_up) << k;
    EXPECT_NEAR(fast.cost, ref.cost, 1e-12) << k;
  }
}

TEST(Transfer, CostOnlyPathIsBitIdenticalToThePlan) {
  // transfer_cost skips the arcs and burns; its dv and duration must equal plan_transfer's exactly.
  const Config c;
  const auto cat = load_catalogue(c);
  Rng rng(12);
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    const Scenario s = make_scenario(c, *cat, seed);
    for (int k = 0; k < 50; ++k) {
      const auto& a = k % 10 == 0 ? s.depots[0] : s.debris[rng.below(50)].orbit;
      const auto& b = s.debris[rng.below(50)].orbit;
      const double t = rng.uniform(0, 6e5);
      const TransferCost x = transfer_cost(a, b, t, c);
      const TransferPlan p = plan_transfer(a, b, t, c);
      ASSERT_EQ(x.dv, p.dv);
      ASSERT_EQ(x.duration, p.duration);
    }
  }
}

TEST(Transfer, CachedLegsAreBitIdentical) {
  // The catalogue's pair table holds hohmann_plane_change for every ordered pair; a plan or cost
  // built from it must equal the one computed from scratch, field for field.
  const Config c;
  const auto cat = load_catalogue(c);
  ASSERT_EQ(cat->pair_legs.size(), cat->objects.size() * cat->objects.size());
  Rng rng(13);
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    const Scenario s = make_scenario(c, *cat, seed);
    for (int k = 0; k < 200; ++k) {
      const auto& a = s.debris[rng.below(50)];
      const auto& b = s.debris[rng.below(50)];
      // the scenario's orbit is the catalogue object's plane with its own u0
      ASSERT_EQ(a.orbit.h.x(), cat->objects[a.catalogue_index].plane.h.x());
      const auto* leg = cat->leg(a.catalogue_index, b.catalogue_index);
      ASSERT_NE(leg, nullptr);
      const double t = rng.uniform(0, 6e5);
      const TransferPlan fresh = plan_transfer(a.orbit, b.orbit, t, c);
      const TransferPlan cached = plan_transfer(a.orbit, b.orbit, t, c, *leg);
      ASSERT_EQ(cached.dv, fresh.dv);
      ASSERT_EQ(cached.duration, fresh.duration);
      ASSERT_EQ(cached.dtheta1, fresh.dtheta1);
      ASSERT_EQ(cached.h_transfer.x(), fresh.h_transfer.x());
      for (int q = 0; q < fresh.n_burns; ++q) ASSERT_EQ(cached.burns[q].dv, fresh.burns[q].dv);
      const TransferCost x = transfer_cost(a.orbit, b.orbit, t, c, *leg);
      ASSERT_EQ(x.dv, fresh.dv);
      ASSERT_EQ(x.duration, fresh.duration);
    }
  }
  // a catalogue filled by hand (no planes, no table) samples the same orbits
  Catalogue hand = *cat;
  for (auto& o : hand.objects) o.plane = CircularOrbit{};
  hand.pair_legs.clear();
  const Scenario a = make_scenario(c, *cat, 4), b = make_scenario(c, hand, 4);
  for (int j = 0; j < 50; ++j) {
    ASSERT_EQ(a.debris[j].orbit.u0, b.debris[j].orbit.u0);
    ASSERT_EQ(a.debris[j].orbit.h.y(), b.debris[j].orbit.h.y());
    ASSERT_EQ(a.debris[j].orbit.n, b.debris[j].orbit.n);
  }
  EXPECT_EQ(hand.leg(0, 1), nullptr);
  // and an environment on it gives the same costs (legs computed as needed)
  Env on_hand(c, std::make_shared<const Catalogue>(hand)), on_cat(c, cat);
  on_hand.reset(4, 5);
  on_cat.reset(4, 5);
  for (int j = 0; j < 50; ++j) {
    const TransferCost x1 = on_hand.transfer_cost(j), x2 = on_cat.transfer_cost(j);
    ASSERT_EQ(x1.dv, x2.dv);
    ASSERT_EQ(x1.duration, x2.duration);
  }
  // a synthetic catalogue has no table
  Config syn;
  syn.scenario.source = "synthetic";
  EXPECT_TRUE(load_catalogue(syn)->pair_legs.empty());
}

// Recomposition of the transfer model from the astro primitives for chosen geometries.
TEST(Transfer, CoplanarIsHohmannPlusPhasing) {
  Config c;
  const auto from = make_circular_orbit(R_EARTH + 700, 1.5, 0.3, 0.2);
  const auto to = make_circular_orbit(R_EARTH + 780, 1.5, 0.3, 1.9);
  const auto p = plan_transfer(from, to, 100.0, c);
  EXPECT_EQ(p.t_wait, 0.0);
  const auto h = hohmann(from.a, to.a);
  EXPECT_NEAR(p.dv_hohmann, h.dv_total, 1e-12);
  EXPECT_NEAR(p.t_hohmann, h.tof, 1e-9);
  // lead on arrival: target angle minus the arrival angle (departure + pi)
  const double t_arr = 100.0 + h.tof;
  const double lead = wrap_two_pi(to.u_at(t_arr) - (from.u_at(100.0) + PI));
  EXPECT_NEAR(std::remainder(p.lead - lead, TWO_PI), 0.0, 1e-9);
  const auto ph = best_phasing_brute_force(to.a, lead, c);
  EXPECT_EQ(p.k, ph.k);
  EXPECT_NEAR(p.dv_phasing, ph.dv, 1e-12);
  EXPECT_NEAR(p.dv, h.dv_total + ph.dv, 1e-12);
  EXPECT_NEAR(p.duration, h.tof + ph.time, 1e-6);
}

TEST(Transfer, PurePlaneChange) {
  Config c;
  const double r = R_EARTH + 750;
  const auto from = make_circular_orbit(r, 1.5, 0.3, 0.0);
  const auto to = make_circular_orbit(r, 1.5, 0.3 + 0.05, 0.0);
  const auto p = plan_transfer(from, to, 0.0, c);
  // same radius: the whole plane change in one burn, 2 v sin(theta / 2) (Vallado Eq. 6-23)
  EXPECT_NEAR(p.dv_hohmann, plane_change_dv(circular_velocity(r), p.theta), 1e-12);
  EXPECT_NEAR(p.theta, std::acos(from.h.dot(to.h)), 1e-12);
  EXPECT_LT(p.t_wait, 0.5 * from.period());
  // departure is on the line of nodes: perpendicular to both normals
  EXPECT_NEAR(p.d_depart.dot(from.h), 0.0, 1e-12);
  EXPECT_NEAR(p.d_depart.dot(to.h), 0.0, 1e-12);
}

TEST(Transfer, PurePhasing) {
  Config c;
  const double r = R_EARTH + 750;
  const auto from = make_circular_orbit(r, 1.5, 0.3, 0.0);
  const auto to = make_circular_orbit(r, 1.5, 0.3, 0.8);
  const auto p = plan_transfer(from, to, 0.0, c);
  EXPECT_NEAR(p.dv_hohmann, 0.0, 1e-12);
  const auto ph = best_phasing_brute_force(r, p.lead, c);
  EXPECT_NEAR(p.dv, ph.dv, 1e-12);
  const auto again = phasing(r, p.lead, p.k, p.catch_up);
  EXPECT_NEAR(p.dv_phasing, again.dv_total, 1e-12);
}

// The plan flown by propagation: each arc ends where the next burn is, and the servicer meets the
// target at the end (the rendezvous invariant).
TEST(Transfer, PlanArcsMeetTheTarget) {
  Config c;
  const auto cat = load_catalogue(c);
  const Scenario s = make_scenario(c, *cat, 1);
  Rng rng(5);
  for (int k = 0; k < 60; ++k) {
    const auto& from = (k == 0) ? s.depots[0] : s.debris[rng.below(50)].orbit;
    const auto& to = s.debris[rng.below(50)].orbit;
    if (&from == &to) continue;
    const double t = rng.uniform(0, 3e5);
    for (double detour : {0.0, 12.0, -9.0}) {
      const auto p = plan_transfer(from, to, t, c, detour);
      if (!p.feasible) continue;
      for (int a = 0; a + 1 < p.n_arcs; ++a) {
        const Vec3 end = propagate(p.arcs[a].r0, p.arcs[a].v0, p.arcs[a].t1 - p.arcs[a].t0).r;
        EXPECT_LT((end - p.arcs[a + 1].r0).norm(), 1e-5) << k << " arc " << a;
      }
      const Vec3 end = p.position(p.t_end());
      EXPECT_LT((end - to.position(p.t_end())).norm(), c.transfer.phasing_gap_km + 1e-6)
          << k << " detour " << detour;
    }
  }
}

TEST(Hazard, OverlapMetricIsTheScaledBoxDistance) {
  Zone z;
  z.half = 2.5;
  Keepout k{5, 5, 5};
  EXPECT_EQ(overlap_metric(z, k, Vec3(0, 0, 0)), 0.0);
  EXPECT_NEAR(overlap_metric(z, k, Vec3(7.5, 0, 0)), 1.0, 1e-12);  // touching a face
  EXPECT_NEAR(overlap_metric(z, k, Vec3(7.6, 0, 0)), 1.02, 1e-12);
  // corner: sphere of radius 5 around (2.5 + 3, 2.5 + 4, 0) touches the corner edge (3-4-5)
  EXPECT_NEAR(overlap_metric(z, k, Vec3(5.5, 6.5, 0.0)), 1.0, 1e-12);
  // an ellipsoid: semi-axis 10 along R makes a 12.5 km radial gap just touch
  EXPECT_NEAR(overlap_metric(z, Keepout{10, 5, 5}, Vec3(12.5, 0, 0)), 1.0, 1e-12);
}

TEST(Hazard, NominalCollidesAndBothDetoursClear) {
  Config c;
  const auto cat = load_catalogue(c);
  const Scenario s = make_scenario(c, *cat, 2);
  const Keepout k{5, 5, 5};
  Rng rng(9);
  int checked = 0;
  for (int j = 0; j < 20; ++j) {
    const auto& from = s.depots[0];
    const auto& to = s.debris[j].orbit;
    const auto nominal = plan_transfer(from, to, 1000.0 * j, c);
    const Zone z = draw_zone(nominal, c, rng);
    EXPECT_LE(closest_approach(nominal, z, k, 60.0).metric, 1.0) << j;
    for (bool above : {true, false}) {
      const Detour d = find_detour(from, to, 1000.0 * j, z, above, c);
      if (!d.valid) continue;
      ++checked;
      EXPECT_GT(closest_approach(d.plan, z, k, 60.0).metric, 1.0) << j;
      EXPECT_TRUE(above ? d.offset > 0 : d.offset < 0);
      EXPECT_LE(std::abs(d.offset), c.hazard.max_detour_km);
      // never below the first-order estimate (needed separation) / ((1 - cos nu) / 2)
      const double need = above ? z.half + k.r + z.offset : z.half + k.r - z.offset;
      EXPECT_GE(std::abs(d.offset), need / (0.5 * (1 - std::cos(z.nu))) - 1e-9) << j;
      // the detour flies the correction Hohmann
      EXPECT_GT(d.plan.t_correction, 0.0);
    }
  }
  EXPECT_GE(checked, 30);
}

// The plan-level check skips refining an arc that provably can't beat the best arc so far: its
// minimum must equal, bit for bit, the minimum of the exact per-arc checks; with a cutoff of 1 the
// collision decision must agree with the exact one, and every skipped arc's exact minimum must lie
// above the cutoff it was skipped for.
TEST(Hazard, SkippedRefinementChangesNothing) {
  Config c;
  const auto cat = load_catalogue(c);
  const Scenario s = make_scenario(c, *cat, 5);
  const Keepout k{5, 5, 5};
  Rng rng(21);
  int skipped = 0, collide = 0;
  for (int j = 0; j < 40; ++j) {
    const auto& from = s.debris[(j + 11) % 50].orbit;
    const auto& to = s.debris[j % 50].orbit;
    const double t = 500.0 * j;
    const auto nominal = plan_transfer(from, to, t, c);
    if (!nominal.feasible) continue;
    const Zone z = draw_zone(nominal, c, rng);
    for (double off : {0.0, 5.0, -5.0, 12.0, -25.0}) {
      const auto p = off == 0.0 ? nominal : plan_transfer(from, to, t, c, off);
      if (!p.feasible) continue;
      ClosestApproach exact;
      for (int a = 0; a < p.n_arcs; ++a) {
        if (p.arcs[a].kind != ArcKind::transfer && p.arcs[a].kind != ArcKind::correction) continue;
        const auto e = closest_approach(p.arcs[a], z, k, 60.0);
        if (e.metric < exact.metric) exact = e;
        for (double cut : {1.0, 3.0}) {
          const auto b = closest_approach(p.arcs[a], z, k, 60.0, Refine::exact, cut);
          if (b.bounded) {
            ++skipped;
            EXPECT_GT(e.metric, cut) << j << " " << off;
            EXPECT_GT(b.metric, cut);
          } else EXPECT_EQ(b.metric, e.metric);
        }
      }
      const auto plan = closest_approach(p, z, k, 60.0);
      EXPECT_EQ(plan.metric, exact.metric) << j << " " << off;
      EXPECT_EQ(plan.t, exact.t) << j << " " << off;
      const auto decided = closest_approach(p, z, k, 60.0, false, 1.0);
      EXPECT_EQ(decided.metric <= 1.0, exact.metric <= 1.0) << j << " " << off;
      collide += exact.metric <= 1.0;
    }
  }
  EXPECT_GT(skipped, 20);  // the correction legs are far from the zone
  EXPECT_GT(collide, 10);  // the nominal arcs collide
}

TEST(Hazard, EccentricArcSamplesTheRightWindow) {
  // On an e = 0.3 arc from periapsis the angular rate falls fourfold: the time the arc passes the
  // zone's direction must come from Kepler's equation, not from the starting rate (which puts it
  // 1,240 s early here, far outside the +-3 samples).
  Elements el;
  el.a = 8000;
  el.e = 0.3;
  el.i = 0.5;
  el.raan = 1.0;
  el.argp = 0.3;
  el.nu = 0.0;
  const State s0 = coe_to_rv(el);
  const double period = TWO_PI * std::sqrt(el.a * el.a * el.a / MU_EARTH);
  const Arc arc{ArcKind::transfer, 0.0, 0.5 * period, s0.r, s0.v};
  const double t_zone = 0.4 * period + 17.0;
  const Vec3 c = propagate(arc.r0, arc.v0, t_zone).r;
  Zone z;
  z.centre = c;
  z.axis_r = c.normalized();
  z.axis_n = s0.r.cross(s0.v).normalized();
  z.axis_t = z.axis_n.cross(z.axis_r);
  const Keepout k{5, 5, 5};
  const auto ca = closest_approach(arc, z, k, 60.0);
  EXPECT_EQ(ca.metric, 0.0);  // the arc passes through the zone's centre
  EXPECT_NEAR(ca.t, t_zone, 1.0);
}

TEST(Hazard, PassBetweenSamplesIsCaught) {
  // A circular arc at 7.5 km/s: put a zone on the arc halfway between two 60 s samples.
  const double r = R_EARTH + 700, v = std::sqrt(MU_EARTH / r);
  Arc arc{ArcKind::transfer, 0.0, 3000.0, Vec3(r, 0, 0), Vec3(0, v, 0)};
  const double t_mid = 30.0 + 60.0 * 10;
  const Vec3 c = propagate(arc.r0, arc.v0, t_mid).r;
  Zone z;
  z.centre = c;
  z.axis_r = c.normalized();
  z.axis_n = Vec3(0, 0, 1);
  z.axis_t = z.axis_n.cross(z.axis_r);
  z.half = 2.5;
  const Keepout k{5, 5, 5};
  const auto samples_only = closest_approach(arc, z, k, 60.0, Refine::none);
  const auto refined = closest_approach(arc, z, k, 60.0, Refine::exact);
  EXPECT_GT(samples_only.metric, 1.0);  // the nearest samples are 225 km away
  EXPECT_LE(refined.metric, 1.0);
  EXPECT_NEAR(refined.t, t_mid, 1.0);
}

// A catalogue that lists an object twice is refused, naming the file, the line and the object.
TEST(Scenario, DuplicateCatalogueObjectIsRefused) {
  const std::string src = kessler::data_path("iridium33_debris_2021-10.tle");
  std::ifstream in(src);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  ASSERT_GE(lines.size(), 6U);
  const auto path = std::filesystem::temp_directory_path() / "kessler_duplicate.tle";
  {
    std::ofstream out(path);
    for (const auto& l : lines) out << l << "\n";
    for (int k = 0; k < 3; ++k) out << lines[k] << "\n";  // the first record once more
  }
  kessler::Config c;
  c.scenario.source = path.string();
  try {
    (void)kessler::load_catalogue(c);
    FAIL() << "a duplicate object was accepted";
  } catch (const std::exception& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path.string() + ":" + std::to_string(lines.size() + 2)), std::string::npos) << msg;
    EXPECT_NE(msg.find("appears twice"), std::string::npos) << msg;
  }
  std::filesystem::remove(path);
}
