// The rebuilt search planners, their evaluator, their configuration, and the tanker refuel mode
// (MODEL.md sections 6 and 8).
#include <gtest/gtest.h>

#include <cmath>

#include "kessler/eval/evaluate.hpp"
#include "kessler/plan/episode.hpp"
#include "kessler/plan/evaluator.hpp"

using namespace kessler;

namespace {
std::shared_ptr<const Catalogue> catalogue() {
  static auto c = load_catalogue(Config{});
  return c;
}

// Mean debris of a strategy over cases first .. first + n - 1, `trials` trials each.
double mean_debris(const Config& c, const std::string& strategy, int first, int n, int trials) {
  EvalOptions o;
  o.jobs = 2;
  o.progress = false;
  o.params.mcts = c.mcts;
  o.params.beam = c.beam;
  double sum = 0.0;
  const auto r = evaluate(c, {{strategy, n, trials, first}}, o);
  for (const auto& e : r) sum += e.debris_visited;
  return sum / static_cast<double>(r.size());
}
}  // namespace

// Quality, not only mechanics: a fixed set of paper cases outside the 100-case protocol.
TEST(SearchQuality, MctsAtThePaperSettingsIsAtLeastGreedy) {
  const Config c;
  const double greedy = mean_debris(c, "greedy-greedy", 300, 8, 2);
  const double mcts = mean_debris(c, "mcts", 300, 8, 2);
  EXPECT_GE(mcts, greedy) << "mcts " << mcts << " greedy " << greedy;
}

TEST(SearchQuality, WiderDeeperBeamIsAtLeastTheNarrowOneInTheHazardFreeModel) {
  Config narrow;
  narrow.hazard.probability = 0.0;
  Config wide = narrow;
  wide.beam.width = 32;
  wide.beam.depth = 8;
  const double a = mean_debris(narrow, "beam", 300, 10, 1);
  const double b = mean_debris(wide, "beam", 300, 10, 1);
  EXPECT_GE(b, a) << "32/8 " << b << " 8/4 " << a;
}

TEST(Mcts, DeterministicAndReusesItsTree) {
  const Config c;
  Env e(c, catalogue());
  auto run = [&](bool reuse, std::vector<int>& reused) {
    MctsConfig m;
    m.simulations = 60;
    m.reuse_tree = reuse;
    Mcts p(m);
    Env x = e;
    x.reset(test_scenario_seed(3), test_hazard_seed(3, 0));
    EpisodeHooks h;
    h.after_step = [&](const StepResult&) { reused.push_back(p.reused_visits()); };
    (void)play_episode(x, p, 42, h);
    return x.log().mission_string();
  };
  std::vector<int> r1, r2, r3;
  const std::string m1 = run(true, r1), m2 = run(true, r2);
  EXPECT_EQ(m1, m2);
  EXPECT_EQ(r1, r2);
  ASSERT_GT(r1.size(), 2u);
  EXPECT_EQ(r1.front(), 0);  // the first decision has no tree yet
  int reused = 0;
  for (std::size_t k = 1; k < r1.size(); ++k) reused += r1[k] > 0;
  EXPECT_GT(reused, 0);
  (void)run(false, r3);
  for (int v : r3) EXPECT_EQ(v, 0);
}

TEST(Evaluator, AffordableActionsAndHeuristicValue) {
  Config c;
  c.hazard.probability = 0.0;
  Env e(c, catalogue());
  e.reset(5, 5);
  const auto acts = affordable_actions(e);
  ASSERT_FALSE(acts.empty());
  for (int a : acts) {
    EXPECT_TRUE(e.valid(a));
    EXPECT_LE(e.action_cost(a).dv, e.fuel());
  }
  // the heuristic is finite, non-negative, and 0 once nothing is affordable
  const double h0 = heuristic_value(e);
  EXPECT_TRUE(std::isfinite(h0));
  EXPECT_GT(h0, 0.0);
  Config tiny = c;
  tiny.budget.dv_max_kms = 0.05;
  Env t(tiny, catalogue());
  t.reset(5, 5);
  EXPECT_EQ(heuristic_value(t), 0.0);
  // a greedy rollout to the end of the episode is exactly greedy's remaining visits
  MctsConfig m;
  m.rollout_depth = 10000;
  RolloutEvaluator ev(m);
  Rng rng(1);
  Env g = e;
  auto greedy = make_planner("greedy-greedy", {});
  (void)play_episode(g, *greedy, 1);
  EXPECT_EQ(ev.value(e, rng), g.visited_count());
  // the cost prior is a distribution that prefers cheaper transfers
  std::vector<double> p(acts.size());
  CostPrior(0.25)(e, acts, p);
  double sum = 0.0;
  for (double x : p) {
    EXPECT_GE(x, 0.0);
    sum += x;
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  int cheap = 0, dear = 0;
  for (std::size_t q = 0; q < acts.size(); ++q) {
    if (e.action_cost(acts[q]).dv < e.action_cost(acts[cheap]).dv) cheap = static_cast<int>(q);
    if (e.action_cost(acts[q]).dv > e.action_cost(acts[dear]).dv) dear = static_cast<int>(q);
  }
  EXPECT_GT(p[cheap], p[dear]);
}

TEST(SearchConfig, TablesRoundTripAndBadValuesAreRefused) {
  Config c;
  c.mcts.simulations = 777;
  c.mcts.prior = "cost";
  c.beam.width = 13;
  c.beam.time_weight = 0.75;
  const Config back = config_from_toml(config_to_toml(c), "<test>");
  EXPECT_EQ(back.mcts.simulations, 777);
  EXPECT_EQ(back.mcts.prior, "cost");
  EXPECT_EQ(back.beam.width, 13);
  EXPECT_EQ(back.beam.time_weight, 0.75);
  // planner settings are not part of the mission a policy file records
  EXPECT_EQ(config_to_toml(c, true), config_to_toml(Config{}, true));
  {  // every table is either the mission's (in the recorded text) or a planner's (left out of it)
    Config all;
    const std::string mission = config_to_toml(all, true);
    std::vector<std::string> left_out;
    for (const auto& t : config_tables())
      if (mission.find("\n[" + t + "]\n") == std::string::npos) left_out.push_back(t);
    EXPECT_EQ(left_out, (std::vector<std::string>{"mcts", "beam", "rollout", "lookahead"}));
    EXPECT_NE(config_to_toml(all).find("\n[lookahead]\n"), std::string::npos);
  }
  auto refused = [](const std::string& text, const std::string& needle) {
    try {
      (void)config_from_toml(text, "bad.toml");
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "accepted: " << text;
  };
  refused("[mcts]\nsimulations = 0\n", "[mcts] simulations");
  refused("[mcts]\nsimulations = -5\n", "out of range");
  refused("[mcts]\nevaluator = \"oracle\"\n", "rollout, heuristic");
  refused("[mcts]\nrollouts = 3\n", "unknown key");
  refused("[beam]\nwidth = 0\n", "[beam] width");
  refused("[beam]\nfuel_weight = -1.0\n", "[beam] fuel_weight");
  refused("[depot]\nrefuel = \"teleport\"\n", "depot, tanker");
}

TEST(Eval, FirstCaseShiftsTheCases) {
  const Config c;
  EvalOptions o;
  o.progress = false;
  const auto r = evaluate(c, {{"greedy-greedy", 2, 1, 100}}, o);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].test_case, 100);
  EXPECT_EQ(r[1].test_case, 101);
  EXPECT_EQ(r[0].scenario_seed, 1000100u);
}

TEST(Tanker, RefuelCostsNoDvTakesTheServiceAndCoastsOnTheOrbit) {
  Config c = preset("tanker");
  c.hazard.probability = 0.0;
  Env e(c, catalogue());
  e.reset(7, 7);
  const int refuel = e.actions().refuel();
  const auto r1 = e.step(0);
  ASSERT_EQ(r1.reward, 1.0);
  ASSERT_TRUE(e.valid(refuel));
  EXPECT_EQ(e.action_cost(refuel).dv, 0.0);
  EXPECT_EQ(e.action_cost(refuel).duration, 2.5 * 3600.0);
  EXPECT_EQ(e.nearest_depot().cost.dv, 0.0);
  const CircularOrbit before = e.servicer_orbit();
  const double t0 = e.time(), fuel0 = e.fuel();
  const auto r = e.step(refuel);
  EXPECT_EQ(r.dv, 0.0);
  EXPECT_EQ(r.duration, 2.5 * 3600.0);
  EXPECT_EQ(e.time(), t0 + 2.5 * 3600.0);
  EXPECT_EQ(e.fuel(), c.dv_max());
  EXPECT_LT(fuel0, c.dv_max());
  EXPECT_FALSE(e.refuel_eligible());
  EXPECT_EQ(e.location(), 0);  // still on debris 0's orbit
  EXPECT_EQ(e.servicer_orbit().a, before.a);
  EXPECT_EQ(e.servicer_orbit().raan, before.raan);
  // it coasted: the drawn plan is one wait arc that ends where the orbit's phase has advanced to
  const TransferPlan& p = e.log().executed.back();
  EXPECT_EQ(p.n_burns, 0);
  const Vec3 end = p.position(e.time()), expect = before.position(e.time());
  EXPECT_LT((end - expect).norm(), 1e-6 * before.a);  // two-body coast vs the circular orbit's u(t)
  // the observation's depot entries keep their layout: reaching the tanker costs nothing
  const auto o = e.observation();
  EXPECT_NEAR(o[11], 1.0, 1e-6);  // fuel left on arrival at the refuel = a full tank
  // depot mode on the same state costs a real transfer
  Env d(Config{}, catalogue());
  d.reset(7, 7);
  (void)d.step(0);
  EXPECT_GT(d.action_cost(refuel).dv, 0.5);
}

TEST(Tanker, GreedyRefuelsWhenTheCheapestVisitIsUnaffordable) {
  Config c = preset("tanker");
  c.hazard.probability = 0.0;
  Env e(c, catalogue());
  GreedySequence g;
  int refuels = 0;
  for (std::uint64_t s = 0; s < 3; ++s) {
    e.reset(s, s);
    while (!e.done()) {
      const int a = g.choose(e);
      if (a == e.actions().refuel()) {
        ++refuels;
        // the rule with a free refuel: the cheapest visit no longer fits in the tank
        double cheapest = 1e300;
        for (int j = 0; j < e.n_debris(); ++j)
          if (e.valid(j)) cheapest = std::min(cheapest, e.transfer(j).dv);
        EXPECT_GT(cheapest, e.fuel());
      }
      (void)e.step(a);
    }
    EXPECT_GT(e.visited_count(), 10);  // the paper's regime: many visits, limited by the 7 days
  }
  EXPECT_GT(refuels, 3);
}
