// The decision process of MODEL.md section 7.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "kessler/astro/maneuvers.hpp"
#include "kessler/env/vector_env.hpp"
#include "kessler/plan/planner.hpp"

using namespace kessler;

namespace {
std::shared_ptr<const Catalogue> catalogue() {
  static auto c = load_catalogue(Config{});
  return c;
}
int random_valid(const Env& e, Rng& rng) {
  std::vector<int> v;
  for (int a = 0; a < e.n_actions(); ++a)
    if (e.valid(a)) v.push_back(a);
  return v[rng.below(v.size())];
}
Config no_hazards() {
  Config c;
  c.hazard.probability = 0.0;
  return c;
}
}  // namespace

TEST(Env, ActionSpaceAndInitialMask) {
  Env e(Config{}, catalogue());
  e.reset(1, 2);
  EXPECT_EQ(e.n_debris(), 50);
  EXPECT_EQ(e.n_actions(), 151);
  for (int j = 0; j < 50; ++j) EXPECT_TRUE(e.valid(j));
  EXPECT_FALSE(e.valid(50));  // refuel needs a rendezvous first
  for (int a = 51; a < 151; ++a) EXPECT_FALSE(e.valid(a));
  EXPECT_EQ(e.action_label(0), "DEBRIS_0");
  EXPECT_EQ(e.action_label(50), "REFUEL");
  EXPECT_EQ(e.action_label(51 + 37), "CA_ABOVE_DEBRIS_37");
  EXPECT_EQ(e.action_label(101 + 37), "CA_BELOW_DEBRIS_37");
  EXPECT_THROW((void)e.step(151), std::out_of_range);
  // ActionSpace and decode/encode agree on every action
  const ActionSpace s = e.actions();
  EXPECT_EQ(s.size(), 151);
  for (int a = 0; a < s.size(); ++a) {
    const Action x = e.decode(a);
    EXPECT_EQ(e.encode(x), a);
    EXPECT_EQ(s.debris(a), x.debris);
    EXPECT_EQ(s.is_visit(a), x.kind == ActionKind::visit);
    EXPECT_EQ(s.is_refuel(a), x.kind == ActionKind::refuel);
    EXPECT_EQ(s.is_ca(a), x.kind == ActionKind::ca_above || x.kind == ActionKind::ca_below);
  }
  EXPECT_EQ(s.ca_above(37), 51 + 37);
  EXPECT_EQ(s.ca_below(37), 101 + 37);
  EXPECT_FALSE(s.is_ca(151));
}

TEST(Env, VisitRefuelEligibilityAndTrace) {
  Env e(no_hazards(), catalogue());
  e.reset(3, 4);
  double dv = 1e9, dur = 0;
  int cheapest = -1;
  for (int j = 0; j < 50; ++j) {
    const TransferCost c = e.transfer_cost(j);
    if (c.dv < dv) {
      dv = c.dv;
      dur = c.duration;
      cheapest = j;
    }
  }
  const auto r = e.step(cheapest);
  EXPECT_EQ(r.reward, 1.0);
  EXPECT_FALSE(r.terminated);
  EXPECT_NEAR(r.dv, dv, 1e-12);
  EXPECT_NEAR(e.fuel(), 3.0 - dv, 1e-12);
  EXPECT_NEAR(e.time(), dur, 1e-9);
  EXPECT_FALSE(e.valid(cheapest));  // visited
  EXPECT_TRUE(e.valid(50));         // eligible after a rendezvous
  const double rdur = e.action_cost(50).duration;
  const auto rr = e.step(50);
  EXPECT_EQ(rr.reward, 0.0);
  EXPECT_NEAR(e.fuel(), 3.0, 1e-12);
  EXPECT_FALSE(e.refuel_eligible());
  EXPECT_FALSE(e.valid(50));
  EXPECT_NEAR(rr.duration, rdur, 1e-9);
  EXPECT_GE(rr.duration, 2.5 * 3600.0);
  EXPECT_EQ(e.log().refuels, 1);
  EXPECT_EQ(e.log().mission_string(), "DEBRIS_" + std::to_string(cheapest) + " -> REFUEL");
  ASSERT_EQ(e.log().trace.size(), 2u);
  EXPECT_EQ(e.log().trace[0].label, "DEBRIS_" + std::to_string(cheapest));
  EXPECT_NEAR(e.log().trace[1].fuel_after, 1.0, 1e-12);
}

TEST(Env, MaskedActionEndsOrThrows) {
  Env e(no_hazards(), catalogue());
  e.reset(3, 4);
  const auto r = e.step(50);  // refuel before any rendezvous
  EXPECT_TRUE(r.terminated);
  EXPECT_EQ(r.reason, Reason::invalid_action);
  EXPECT_EQ(r.reward, -1.0);
  EXPECT_THROW((void)e.step(0), std::logic_error);
  Config c = no_hazards();
  c.env.checked = true;
  Env ch(c, catalogue());
  ch.reset(3, 4);
  EXPECT_THROW((void)ch.step(50), std::invalid_argument);
}

TEST(Env, FuelAndTimeExhaustion) {
  Config c = no_hazards();
  c.budget.dv_max_kms = 0.5;  // less than any first transfer from the depot (~1.2 km/s)
  Env e(c, catalogue());
  e.reset(3, 4);
  const double fuel0 = e.fuel();
  const auto r = e.step(0);
  EXPECT_EQ(r.reason, Reason::fuel_exhausted);
  EXPECT_EQ(r.reward, -1.0);
  EXPECT_EQ(e.fuel(), fuel0);  // not executed
  EXPECT_EQ(e.visited_count(), 0);
  Config t = no_hazards();
  t.budget.t_max_days = 0.05;  // 72 minutes
  Env et(t, catalogue());
  et.reset(3, 4);
  const auto rt = et.step(0);
  EXPECT_EQ(rt.reason, Reason::time_exhausted);
  EXPECT_EQ(et.time(), 0.0);
}

TEST(Env, MaskInfeasibleRemovesUnaffordableActions) {
  Config c = no_hazards();
  c.env.mask_infeasible = true;
  c.budget.dv_max_kms = 1.45;  // affords some of the first transfers, not all
  Env e(c, catalogue());
  e.reset(3, 4);
  ASSERT_FALSE(e.done());
  EXPECT_GT(e.n_valid(), 0);
  EXPECT_LT(e.n_valid(), 50);
  for (int j = 0; j < 50; ++j) {
    const TransferCost x = e.transfer_cost(j);
    EXPECT_EQ(e.valid(j), x.dv <= e.fuel() && x.duration <= c.t_max()) << j;
  }
  Config tiny = c;
  tiny.budget.dv_max_kms = 0.1;
  Env none(tiny, catalogue());
  none.reset(3, 4);
  // no action affordable from the start: MODEL.md section 7 ends the episode at reset
  EXPECT_EQ(none.n_valid(), 0);
  EXPECT_TRUE(none.done());
  EXPECT_EQ(none.reason(), Reason::no_feasible_action);
  EXPECT_THROW((void)none.step(0), std::logic_error);
  // and a budget that affords something starts a running episode again
  Env some(c, catalogue());
  some.reset(3, 4);
  EXPECT_FALSE(some.done());
  EXPECT_GT(some.n_valid(), 0);
}

TEST(Env, HazardFrequencyMatchesProbability) {
  Env e(Config{}, catalogue());
  int visits = 0, hazards = 0;
  for (std::uint64_t s = 0; s < 400; ++s) {
    e.reset(s, 1000 + s);
    for (int j = 0; j < 10 && !e.done(); ++j) {
      if (!e.valid(j)) continue;
      const auto r = e.step(j);
      ++visits;
      if (r.hazard) {
        ++hazards;
        EXPECT_EQ(r.reward, 0.0);
        EXPECT_EQ(r.dv, 0.0);
        EXPECT_FALSE(e.valid(j));  // visit masked while the hazard is pending
        EXPECT_TRUE(e.hazard(j) != nullptr);
        EXPECT_EQ(e.valid(51 + j), e.hazard(j)->above.valid);
        EXPECT_EQ(e.valid(101 + j), e.hazard(j)->below.valid);
        break;
      }
      if (r.terminated) break;
    }
  }
  // binomial: |k - n p| < 4 sqrt(n p (1 - p))
  const double p = 0.33, n = visits;
  EXPECT_LT(std::abs(hazards - n * p), 4.0 * std::sqrt(n * p * (1 - p))) << hazards << " of " << visits;
  EXPECT_GT(visits, 400);
}

TEST(Env, DetourExecutesAndClearsHazards) {
  Env e(Config{}, catalogue());
  for (std::uint64_t s = 0; s < 50; ++s) {
    e.reset(s, s);
    const auto r = e.step(0);
    if (!r.hazard || !e.valid(51)) continue;
    const double dv = e.action_cost(51).dv;
    const auto c = e.step(51);
    if (c.terminated && c.reason != Reason::none) continue;  // out of fuel on the detour
    EXPECT_EQ(c.reward, 1.0);
    EXPECT_NEAR(c.dv, dv, 1e-12);
    EXPECT_TRUE(e.visited(0));
    EXPECT_FALSE(e.any_hazard());
    EXPECT_EQ(e.log().ca_maneuvers, 1);
    EXPECT_EQ(e.log().mission_string(), "CA_ABOVE_DEBRIS_0");
    return;
  }
  FAIL() << "no hazard with a valid detour in 50 seeds";
}

TEST(Env, IgnoredHazardCollidesWithMasksOff) {
  Config c;
  c.hazard.probability = 1.0;
  c.env.enforce_mask = false;
  Env e(c, catalogue());
  e.reset(3, 4);
  const auto r = e.step(7);
  ASSERT_TRUE(r.hazard);
  const auto again = e.step(7);  // fly the nominal transfer through the zone
  EXPECT_TRUE(again.terminated);
  EXPECT_EQ(again.reason, Reason::collision);
  EXPECT_EQ(again.reward, -1.0);
  EXPECT_EQ(e.log().collisions, 1);
}

TEST(Env, AllVisitedAndTruncation) {
  Config c = no_hazards();
  c.scenario.n_debris = 3;
  c.budget.dv_max_kms = 100.0;
  c.budget.t_max_days = 100.0;
  Env e(c, catalogue());
  e.reset(5, 6);
  StepResult r;
  for (int j = 0; j < 3; ++j) r = e.step(j);
  EXPECT_TRUE(r.terminated);
  EXPECT_EQ(r.reason, Reason::all_visited);
  EXPECT_EQ(r.reward, 1.0);
  Config t = c;
  t.env.max_steps = 2;
  Env et(t, catalogue());
  et.reset(5, 6);
  (void)et.step(0);
  const auto rt = et.step(1);
  EXPECT_TRUE(rt.truncated);
  EXPECT_FALSE(rt.terminated);
  EXPECT_EQ(rt.reason, Reason::step_limit);
}

TEST(Env, CachedCostsEqualFreshPlans) {
  // The cost table uses the catalogue's pair legs while the servicer sits on a debris orbit and
  // computes them at a depot; either way each entry must equal a plan made from scratch.
  Config c;
  c.env.mask_infeasible = true;
  Env e(c, catalogue());
  Rng rng(31);
  int checked = 0, refuels = 0;
  for (std::uint64_t seed = 0; seed < 6; ++seed) {
    e.reset(seed, seed + 100);
    while (!e.done()) {
      for (int j = 0; j < e.n_debris(); ++j) {
        if (e.visited(j)) continue;
        const TransferCost x = e.transfer_cost(j);
        const auto p = plan_transfer(e.servicer_orbit(), e.scenario().debris[j].orbit, e.time(), e.config());
        ASSERT_EQ(x.dv, p.dv);
        ASSERT_EQ(x.duration, p.duration);
        ASSERT_EQ(e.transfer(j).dv, p.dv);
        // the way back to a depot after visiting j (the greedy refuel rule)
        const double back = transfer_cost(e.scenario().debris[j].orbit, e.scenario().depots[0],
                                          e.time() + p.duration, e.config())
                                .dv;
        ASSERT_EQ(e.depot_dv_after(j, e.time() + p.duration), back);
        ++checked;
      }
      // the way to the depot (cached legs from a debris orbit)
      const auto [d, depot_cost] = e.nearest_depot();
      const double depot_dv = depot_cost.dv;
      const auto to_depot = plan_transfer(e.servicer_orbit(), e.scenario().depots[d], e.time(), e.config());
      ASSERT_EQ(depot_dv, to_depot.dv);
      if (e.valid(e.n_debris())) {
        ASSERT_EQ(e.action_plan(e.n_debris())->dv, to_depot.dv);
        ASSERT_EQ(e.action_plan(e.n_debris())->duration, to_depot.duration);
      }
      const int refuel = e.n_debris();
      const int a = e.valid(refuel) && rng.uniform() < 0.5 ? refuel : random_valid(e, rng);
      refuels += a == refuel;
      (void)e.step(a);
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_GT(refuels, 0);
}

TEST(Env, DeterminismAndCloneIndependence) {
  auto run = [](Env& e, std::uint64_t pick_seed) {
    Rng rng(pick_seed);
    std::vector<double> out;
    while (!e.done()) {
      const auto r = e.step(random_valid(e, rng));
      out.push_back(r.reward);
      out.push_back(r.dv);
      out.push_back(r.duration);
      out.push_back(r.hazard);
    }
    return out;
  };
  Config c;
  c.env.mask_infeasible = true;  // longer episodes
  Env a(c, catalogue()), b(c, catalogue());
  a.reset(11, 12);
  b.reset(11, 12);
  EXPECT_EQ(run(a, 1), run(b, 1));
  EXPECT_EQ(a.log().mission_string(), b.log().mission_string());
  // a clone continues exactly like the original, and stepping it leaves the original untouched
  a.reset(21, 22);
  (void)a.step(first_valid(a));
  Env clone = a;
  const double t0 = a.time();
  const auto from_clone = run(clone, 3);
  EXPECT_EQ(a.time(), t0);
  EXPECT_FALSE(a.done());
  EXPECT_EQ(run(a, 3), from_clone);
  // another scenario seed gives another episode
  Env d(c, catalogue());
  d.reset(12, 12);
  b.reset(11, 12);
  EXPECT_NE(run(b, 1), run(d, 1));
}

TEST(Env, ObservationMarginEntriesFollowTheirDefinition) {
  // docs/observation.md, version 2: depot offset 2 is (fuel - dv to the depot) / dv_max; debris
  // offsets 11 and 12 are the fuel and time left after the direct transfer, scaled and clipped.
  Config c;
  c.hazard.probability = 0.0;
  Env e(c, catalogue());
  GreedySequence g;
  e.reset(3, 3);
  for (int step = 0; step < 4 && !e.done(); ++step) {
    const auto o = e.observation();
    const double dv_depot = e.nearest_depot().cost.dv;
    EXPECT_NEAR(o[11], std::clamp((e.fuel() - dv_depot) / c.dv_max(), -1.0, 1.0), 1e-6);
    const int G = e.obs_global_size(), F = e.obs_per_debris_size();
    ASSERT_EQ(G, 12);
    ASSERT_EQ(F, 22);
    for (int j = 0; j < e.n_debris(); ++j) {
      if (e.visited(j)) continue;
      const TransferCost x = e.transfer_cost(j);
      EXPECT_NEAR(o[G + F * j + 11], std::clamp((e.fuel() - x.dv) / c.dv_max(), -1.0, 1.0), 1e-6) << j;
      EXPECT_NEAR(o[G + F * j + 12], std::clamp((c.t_max() - e.time() - x.duration) / c.t_max(), -1.0, 1.0),
                  1e-6)
          << j;
    }
    (void)e.step(g.choose(e));
  }
}

TEST(Env, LookaheadEntriesAreLowerBoundsOfTheLegsTheyName) {
  // docs/observation.md, [env] observe_lookahead: per depot offset 3 the cheapest first leg after a
  // refuel, per debris offsets 13-16 the way home, the fuel left after j and home, the cheapest
  // onward leg and the fuel left after j, one more debris and home. Each leg is recomputed here
  // from the orbit normals (the Hohmann transfer with plane change of MODEL.md section 3 over the
  // angle between the planes, without wait or phasing) and checked to bound the transfers flown
  // after the rendezvous (wait and phasing only add dv).
  for (const char* refuel : {"depot", "tanker"}) {
    Config c;
    c.hazard.probability = 0.0;
    c.env.observe_lookahead = true;
    c.depot.refuel = refuel;
    const bool tanker = c.depot.refuel == "tanker";
    Env e(c, catalogue());
    ASSERT_EQ(e.obs_global_size(), 13);
    ASSERT_EQ(e.obs_per_debris_size(), 26);
    ASSERT_EQ(e.obs_size(ObservationOptions{}), 9 + 3 + 50 * 22);  // a policy without the block
    const double dvs = 2.0 * c.dv_max();
    auto normal = [](const CircularOrbit& o) {
      return astro::Vec3{std::sin(o.i) * std::sin(o.raan), -std::sin(o.i) * std::cos(o.raan), std::cos(o.i)};
    };
    auto leg = [&](const CircularOrbit& a, const CircularOrbit& b) {
      const double ct = std::clamp(normal(a).dot(normal(b)), -1.0, 1.0);
      return astro::hohmann_plane_change(a.a, b.a, std::acos(ct)).dv_total;
    };
    e.reset(5, 5);
    GreedySequence g;
    int checked = 0;
    for (int step = 0; step < 3 && !e.done(); ++step) {
      const auto o = e.observation();
      const int G = 13, F = 26;
      const CircularOrbit& depot = e.scenario().depots[0];
      double first = INFINITY;
      for (int k = 0; k < e.n_debris(); ++k)
        if (!e.visited(k))
          first = std::min(first, leg(tanker ? e.servicer_orbit() : depot, e.scenario().debris[k].orbit));
      EXPECT_NEAR(o[12], std::clamp(first / dvs, 0.0, 1.0), 2e-6);
      for (int j = 0; j < e.n_debris(); ++j) {
        if (e.visited(j)) continue;
        const CircularOrbit& oj = e.scenario().debris[j].orbit;
        const double home = tanker ? 0.0 : leg(oj, depot);
        double onward = INFINITY, onward_home = INFINITY;
        for (int k = 0; k < e.n_debris(); ++k) {
          if (k == j || e.visited(k)) continue;
          const double d = leg(oj, e.scenario().debris[k].orbit);
          onward = std::min(onward, d);
          onward_home = std::min(onward_home, d + (tanker ? 0.0 : leg(e.scenario().debris[k].orbit, depot)));
        }
        const double after = e.fuel() - e.transfer_cost(j).dv;
        const float* q = o.data() + G + F * j;
        EXPECT_NEAR(q[13], std::clamp(home / dvs, 0.0, 1.0), 2e-6) << j;
        EXPECT_NEAR(q[14], std::clamp((after - home) / c.dv_max(), -1.0, 1.0), 2e-6) << j;
        EXPECT_NEAR(q[15], std::clamp(onward / dvs, 0.0, 1.0), 2e-6) << j;
        EXPECT_NEAR(q[16], std::clamp((after - onward_home) / c.dv_max(), -1.0, 1.0), 2e-6) << j;
        if (j % 7 != 0) continue;  // the bound property on a sample of the targets
        Env at = e;
        at.set_recording(false);
        (void)at.step(j);
        if (!at.visited(j)) continue;  // beyond the fuel or time left
        if (!tanker) { EXPECT_GE(at.nearest_depot().cost.dv, home - 1e-9) << j; }
        for (int k = 0; k < e.n_debris(); ++k)
          if (!at.visited(k)) {
            EXPECT_GE(at.transfer_cost(k).dv, onward - 1e-9) << j << " -> " << k;
            ++checked;
          }
      }
      (void)e.step(g.choose(e));
    }
    EXPECT_GT(checked, 100);
  }
}

TEST(Env, ObservationFiniteAndWithinScale) {
  Config c;
  c.env.mask_infeasible = true;
  Env e(c, catalogue());
  Rng rng(77);
  std::vector<float> o(e.obs_size());
  EXPECT_EQ(e.obs_size(), 9 + 3 + 50 * 22);
  int steps = 0;
  std::uint64_t seed = 0;
  e.reset(seed, seed);
  while (steps < 10000) {
    if (e.done()) {
      ++seed;
      e.reset(seed, seed);
    }
    if (e.n_valid() == 0) {
      ++seed;
      e.reset(seed, seed);
      continue;
    }
    e.observe(o.data());
    for (size_t k = 0; k < o.size(); ++k) {
      ASSERT_TRUE(std::isfinite(o[k])) << k;
      ASSERT_LE(std::abs(o[k]), 1.5f) << k;
    }
    (void)e.step(random_valid(e, rng));
    ++steps;
  }
}

TEST(VectorEnv, MatchesSingleEnvsAndThreadsAgree) {
  Config c;
  VectorEnv v1(8, c, 100, 1, catalogue()), v2(8, c, 100, 2, catalogue());
  std::vector<Env> singles;
  for (int i = 0; i < 8; ++i) {
    singles.emplace_back(c, catalogue());
    singles.back().reset(100 + i, Env::default_hazard_seed(100 + i));
  }
  Rng rng(4);
  std::vector<int> act(8);
  for (int t = 0; t < 200; ++t) {
    for (int i = 0; i < 8; ++i) {
      std::vector<int> valid;
      for (int a = 0; a < v1.n_actions(); ++a)
        if (v1.masks()[i * v1.n_actions() + a]) valid.push_back(a);
      act[i] = valid[rng.below(valid.size())];
    }
    v1.step(act.data());
    v2.step(act.data());
    ASSERT_EQ(0, std::memcmp(v1.observations(), v2.observations(), sizeof(float) * 8 * v1.obs_size()));
    for (int i = 0; i < 8; ++i) {
      const auto r = singles[i].step(act[i]);
      ASSERT_EQ(v1.rewards()[i], static_cast<float>(r.reward));
      if (r.terminated || r.truncated) {
        singles[i].reset(v1.seed_of(i), Env::default_hazard_seed(v1.seed_of(i)));
      }
    }
  }
}

TEST(Env, MemoryPerEnvironment) {
  Env e(Config{}, catalogue());
  e.set_recording(false);
  Rng rng(1);
  e.reset(1, 1);
  while (!e.done()) (void)e.step(random_valid(e, rng));
  EXPECT_LE(e.memory_bytes(), 64u * 1024u);
}
