// Planners and the evaluation protocol (MODEL.md section 8).
#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <sstream>

#include "kessler/eval/evaluate.hpp"
#include "kessler/plan/episode.hpp"

using namespace kessler;

namespace {
std::shared_ptr<const Catalogue> catalogue() {
  static auto c = load_catalogue(Config{});
  return c;
}
}  // namespace

TEST(Greedy, PicksLeastDvValidVisitByBruteForce) {
  Config c;
  c.hazard.probability = 0.0;
  Env e(c, catalogue());
  GreedySequence g;
  for (std::uint64_t s = 0; s < 5; ++s) {
    e.reset(s, s);
    for (int step = 0; step < 6 && !e.done(); ++step) {
      const int a = g.choose(e);
      if (a < e.n_debris()) {
        double best = 1e300;
        int arg = -1;
        for (int j = 0; j < e.n_debris(); ++j) {
          if (!e.valid(j)) continue;
          const double dv = e.transfer(j).dv;  // full plan, independent of the cache
          if (dv < best) {
            best = dv;
            arg = j;
          }
        }
        EXPECT_EQ(a, arg);
      }
      (void)e.step(a);
    }
  }
}

TEST(Greedy, FollowsTheRefuelRule) {
  Config c;
  c.hazard.probability = 0.0;
  Env e(c, catalogue());
  GreedySequence g;
  int refuels = 0;
  for (std::uint64_t s = 0; s < 5; ++s) {
    e.reset(s, s);
    while (!e.done()) {
      const int a = g.choose(e);
      const ActionSpace s = e.actions();
      // The least-dv valid Visit, found by flying each one in a copy of the environment.
      int cheapest = -1;
      double cheapest_dv = 1e300;
      for (int j = 0; j < e.n_debris(); ++j) {
        if (!e.valid(j)) continue;
        Env probe = e;
        const double dv = probe.step(s.visit(j)).dv;
        if (!probe.done() && dv < cheapest_dv) {
          cheapest_dv = dv;
          cheapest = j;
        }
      }
      if (s.is_visit(a) && cheapest >= 0) {
        EXPECT_EQ(a, cheapest);
        // it only chains on when the way back to a depot stays affordable (or refuelling is not)
        Env after = e;
        (void)after.step(a);
        if (e.refuel_eligible() && e.affordable(s.refuel()) && !after.done()) {
          EXPECT_LE(after.nearest_depot().cost.dv, after.fuel() + 1e-12);
        }
      } else if (s.is_refuel(a)) {
        ++refuels;
        EXPECT_LE(e.action_cost(a).dv, e.fuel());
        if (cheapest >= 0) {  // flying the cheapest instead would leave a depot out of reach
          Env after = e;
          (void)after.step(s.visit(cheapest));
          EXPECT_GT(after.nearest_depot().cost.dv, after.fuel());
        }
      }
      (void)e.step(a);
    }
  }
  EXPECT_GT(refuels, 0);
}

// n = 6, hazards off: MCTS with many simulations and a wide beam find the exhaustive optimum.
TEST(Planners, FindTheExhaustiveOptimumOnASmallCase) {
  Config c;
  c.hazard.probability = 0.0;
  c.scenario.n_debris = 6;
  c.budget.dv_max_kms = 3.0;
  Env root(c, catalogue());
  root.reset(42, 42);
  root.set_recording(false);
  std::function<int(const Env&)> best_visits = [&](const Env& e) -> int {
    if (e.done()) return e.visited_count();
    int best = e.visited_count();
    const auto& m = e.action_mask();
    for (int a = 0; a <= e.n_debris(); ++a) {
      if (!m[a]) continue;
      Env c2 = e;
      (void)c2.step(a);
      best = std::max(best, best_visits(c2));
    }
    return best;
  };
  const int optimum = best_visits(root);
  ASSERT_GE(optimum, 2);
  auto play = [&](Planner& p) {
    Env e = root;
    (void)play_episode(e, p, 1);
    return e.visited_count();
  };
  Mcts mcts(MctsParams{3000, 15, 1.5});
  BeamSearch beam(BeamParams{64, 7});
  EXPECT_EQ(play(beam), optimum);
  EXPECT_EQ(play(mcts), optimum);
}

TEST(Eval, CommonRandomNumbersAcrossStrategies) {
  // the same (case, trial) gives every strategy the same seeds, and the first Visit of the same
  // debris draws the same hazard whatever came before
  // Trials of a case get distinct hazard seeds, and so do the same trial of different cases.
  std::vector<std::uint64_t> seeds;
  for (int c = 0; c < 20; ++c)
    for (int t = 0; t < 10; ++t) seeds.push_back(test_hazard_seed(c, t));
  std::sort(seeds.begin(), seeds.end());
  EXPECT_EQ(std::adjacent_find(seeds.begin(), seeds.end()), seeds.end());
  // The first Visit of each debris draws the same zone in two environments on the same seeds even
  // when one of them visited other debris first (compared over every debris that draws a hazard).
  Config always;
  always.hazard.probability = 1.0;
  Env fresh(always, catalogue()), other(always, catalogue());
  int compared = 0;
  for (int j = 1; j < 50; ++j) {
    fresh.reset(test_scenario_seed(2), test_hazard_seed(2, 3));
    other.reset(test_scenario_seed(2), test_hazard_seed(2, 3));
    (void)other.step(0);  // a hazard on debris 0 first
    ASSERT_TRUE(fresh.step(j).hazard);
    ASSERT_TRUE(other.step(j).hazard);
    const Zone& z1 = fresh.hazard(j)->zone;
    const Zone& z2 = other.hazard(j)->zone;
    EXPECT_EQ(z1.nu, z2.nu);
    EXPECT_EQ(z1.offset, z2.offset);
    EXPECT_EQ(z1.centre.x(), z2.centre.x());
    ++compared;
  }
  EXPECT_EQ(compared, 49);
  Env a(Config{}, catalogue()), b(Config{}, catalogue());
  a.reset(test_scenario_seed(1), test_hazard_seed(1, 0));
  b.reset(test_scenario_seed(1), test_hazard_seed(1, 0));
  (void)b.step(3);
  if (!b.done()) {
    const bool hz_b = b.step(9).hazard;
    const bool hz_a = a.step(9).hazard;
    EXPECT_EQ(hz_a, hz_b);
  }
}

TEST(Eval, IdenticalForOneAndTwoJobsAndCsvSchema) {
  Config c;
  std::vector<EvalJob> jobs = {{"greedy-greedy", 3, 2}, {"random", 3, 2}, {"beam", 2, 1}};
  EvalOptions o1, o2;
  o1.jobs = 1;
  o2.jobs = 2;
  o1.progress = o2.progress = false;
  const auto r1 = evaluate(c, jobs, o1), r2 = evaluate(c, jobs, o2);
  ASSERT_EQ(r1.size(), r2.size());
  ASSERT_EQ(r1.size(), 14u);
  for (size_t k = 0; k < r1.size(); ++k) {
    EXPECT_EQ(r1[k].mission, r2[k].mission);
    EXPECT_EQ(r1[k].debris_visited, r2[k].debris_visited);
    EXPECT_EQ(r1[k].total_dv_kms, r2[k].total_dv_kms);
    EXPECT_EQ(r1[k].reason, r2[k].reason);
  }
  const std::string csv = episodes_csv(r1);
  const std::string header = csv.substr(0, csv.find('\n'));
  for (const char* col : {"strategy", "case", "trial", "scenario_seed", "hazard_seed", "debris_visited",
                          "mission_time_h", "total_dv_kms", "collisions", "refuels", "ca_maneuvers",
                          "hazards", "reason", "decision_ms", "mission"})
    EXPECT_NE(header.find(col), std::string::npos) << col;
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 15);
  // summary arithmetic against a hand computation
  const auto s = summarize(r1);
  ASSERT_EQ(s.size(), 3u);
  double sum = 0, mn = 1e9, mx = -1;
  for (const auto& r : r1)
    if (r.strategy == "greedy-greedy") {
      sum += r.debris_visited;
      mn = std::min<double>(mn, r.debris_visited);
      mx = std::max<double>(mx, r.debris_visited);
    }
  EXPECT_DOUBLE_EQ(s[0].avg, sum / 6.0);
  EXPECT_EQ(s[0].min, mn);
  EXPECT_EQ(s[0].max, mx);
  EXPECT_EQ(s[0].cases, 3);
  EXPECT_THROW((void)make_planner("rl-rl", {}), std::invalid_argument);
  EXPECT_THROW((void)make_planner("nope", {}), std::invalid_argument);
}
