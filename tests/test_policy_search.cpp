// The policy-guided search (rl-mcts) and its evaluator; the training side (expert iteration) is
// tested in tests/learn/test_expert.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <algorithm>
#include <filesystem>
#include <limits>
#include <map>
#include <numeric>
#include <set>

#include "kessler/eval/evaluate.hpp"
#include "kessler/plan/episode.hpp"
#include "kessler/plan/policy_search.hpp"
#include "kessler/util/rng.hpp"
#include "test_paths.hpp"
#include "test_policies.hpp"

using namespace kessler;
namespace fs = std::filesystem;

namespace {
std::shared_ptr<const Catalogue> catalogue() {
  static auto c = load_catalogue(Config{});
  return c;
}

// A policy of the configuration's shape with seeded random weights.
MlpPolicy random_policy(const Config& c, std::uint64_t seed, const std::string& value_target = "return") {
  const Env e(c, catalogue());
  PolicyInfo info;
  info.obs_size = e.obs_size();
  info.n_actions = e.n_actions();
  info.hidden = 16;
  info.value_target = value_target;
  info.config_toml = config_to_toml(c, true);
  MlpPolicy p(info);
  kessler_test::randomize(p, seed);
  return p;
}

// A strategy that needs a policy (refused without one) and that `kessler eval` runs only when named.
void expect_policy_strategy_named_only(const std::string& name) {
  EXPECT_TRUE(needs_policy(name));
  EXPECT_THROW((void)make_planner(name, StrategyParams{}), std::invalid_argument) << name;
  const auto all = strategy_names(), plain = default_strategy_names();
  EXPECT_NE(std::find(all.begin(), all.end(), name), all.end()) << name;
  EXPECT_EQ(std::find(plain.begin(), plain.end(), name), plain.end()) << name;
}

Env started(const Config& c, std::uint64_t seed) {
  Env env(c, catalogue());
  env.reset(seed, Env::default_hazard_seed(seed));
  return env;
}
}  // namespace

// The prior is the policy's softmax restricted to the actions given: computed here from the
// logits independently (max-shifted exponentials, normalised).
TEST(PolicyEvaluator, PriorIsTheSoftmaxOfTheLogitsOverTheAffordableActions) {
  const Config c;
  auto pol = std::make_shared<const MlpPolicy>(random_policy(c, 3));
  PolicyEvaluator ev(pol, c.mcts, 0.0);
  Env env = started(c, 1000001);
  const auto actions = affordable_actions(env);
  ASSERT_GT(actions.size(), 2u);
  std::vector<double> prior(actions.size());
  ASSERT_TRUE(ev.prior(env, actions, prior));
  std::vector<float> obs(env.obs_size()), logits(env.n_actions());
  env.observe(obs.data());
  pol->logits(obs.data(), logits.data());
  double z = 0.0;
  for (int a : actions) z += std::exp(static_cast<double>(logits[a]));
  for (std::size_t q = 0; q < actions.size(); ++q)
    EXPECT_NEAR(prior[q], std::exp(static_cast<double>(logits[actions[q]])) / z, 1e-7);
  EXPECT_NEAR(std::accumulate(prior.begin(), prior.end(), 0.0), 1.0, 1e-12);
}

// value mix 0 is the network's value clamped to [0, unvisited]; with rl_rollout "greedy" mix 1 is
// the rollout evaluator's value exactly (same generator state); mix 0.5 their mean.
TEST(PolicyEvaluator, ValueMixesTheNetworkAndTheRolloutEvaluator) {
  Config c;
  c.mcts.rl_rollout = "greedy";  // the rollout evaluator's (the default, "best", is tested below)
  auto pol = std::make_shared<const MlpPolicy>(random_policy(c, 4));
  Env env = started(c, 1000002);
  std::vector<float> obs(env.obs_size());
  env.observe(obs.data());
  const double raw = pol->value(obs.data());
  const double cap = c.reward.visit * env.n_debris();
  PolicyEvaluator net(pol, c.mcts, 0.0), roll(pol, c.mcts, 1.0), half(pol, c.mcts, 0.5);
  Rng r0(9), r1(9), r2(9);
  const double v_net = net.value(env, r0);
  EXPECT_DOUBLE_EQ(v_net, std::clamp(raw, 0.0, cap));
  RolloutEvaluator reference(c.mcts);
  const double v_ref = reference.value(env, r1);
  EXPECT_DOUBLE_EQ(roll.value(env, r2), v_ref);
  Rng r3(9);
  EXPECT_NEAR(half.value(env, r3), 0.5 * v_net + 0.5 * v_ref, 1e-12);
  // a finished episode is worth nothing
  Env end = env;
  auto greedy = make_planner("greedy-greedy", StrategyParams{});
  (void)play_episode(end, *greedy, 1);
  ASSERT_TRUE(end.done());
  EXPECT_EQ(net.value(end, r0), 0.0);
}

// rl-mcts plays valid actions, records its root visits (summing to the simulations of a fresh
// tree), is repeatable for a seed, and self-play exploration draws among the root edges.
TEST(RlMcts, PlaysRepeatablyAndRecordsItsRootVisits) {
  Config c;
  c.mcts.rl_simulations = 30;
  auto pol = std::make_shared<const MlpPolicy>(random_policy(c, 5));
  auto run = [&](int explore) {
    auto m = make_rl_mcts(pol, c.mcts);
    EXPECT_EQ(m->name(), "rl-mcts");
    m->set_exploration(explore);
    Env env = started(c, 1000003);
    std::vector<int> acts;
    EpisodeHooks hooks;
    bool first = true;
    hooks.before_step = [&](const Env& now, int a) {
      EXPECT_TRUE(now.valid(a));
      acts.push_back(a);
      const auto& rv = m->root_visits();
      if (!rv.empty()) {
        EXPECT_TRUE(std::any_of(rv.begin(), rv.end(), [&](const auto& e) { return e.first == a; }));
        if (first) {
          int n = 0;
          for (const auto& e : rv) n += e.second;
          EXPECT_EQ(n, 30);  // the first decision builds a fresh tree
        }
      }
      first = false;
    };
    (void)play_episode(env, *m, 77, hooks);
    return acts;
  };
  const auto a = run(0), b = run(0);
  EXPECT_EQ(a, b);
  EXPECT_GT(a.size(), 2u);
  const auto x = run(1000), y = run(1000);
  EXPECT_EQ(x, y);  // exploration draws from the planner's seeded generator
}

// rl-mcts's own budget, widening and exploration constant replace the [mcts] planner's; the rest
// (rollout depth, tree reuse) is shared.
TEST(RlMcts, ParamsTakeTheRlKeys) {
  MctsConfig c;
  c.simulations = 200;
  c.widening = 0.3;
  c.c_uct = 1.5;
  c.rl_simulations = 123;
  c.rl_widening = 0.7;
  c.rl_c_uct = 5.0;
  c.rollout_depth = 9;
  const MctsParams p = rl_mcts_params(c);
  EXPECT_EQ(p.simulations, 123);
  EXPECT_EQ(p.widening, 0.7);
  EXPECT_EQ(p.c_uct, 5.0);
  EXPECT_EQ(p.rollout_depth, 9);
  EXPECT_EQ(p.reuse_tree, c.reuse_tree);
}

// The strategy: refuses a policy without a value network naming its file; runs with one; two
// evaluations give identical episodes.
TEST(RlMcts, StrategyNeedsAValueNetworkAndIsDeterministic) {
  Config c;
  c.scenario.n_debris = 12;
  c.mcts.rl_simulations = 20;
  StrategyParams p;
  p.mcts = c.mcts;
  EXPECT_THROW((void)make_planner("rl-mcts", p), std::invalid_argument);  // no policy at all
  p.policy = std::make_shared<const MlpPolicy>(random_policy(c, 6, "none"));
  p.policy_source = "novalue.kpol";
  try {
    (void)make_planner("rl-mcts", p);
    FAIL() << "a policy without a value network was accepted";
  } catch (const PolicyError& e) {
    EXPECT_NE(std::string(e.what()).find("novalue.kpol"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("value network"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW((void)make_planner("rl-rl", p));  // the reactive policy needs no value
  p.policy = std::make_shared<const MlpPolicy>(random_policy(c, 7));
  EvalOptions o;
  o.progress = false;
  o.jobs = 2;
  o.params = p;
  const auto r1 = evaluate(c, {{"rl-mcts", 3, 2}}, o);
  o.jobs = 1;
  const auto r2 = evaluate(c, {{"rl-mcts", 3, 2}}, o);
  ASSERT_EQ(r1.size(), 6u);
  for (std::size_t k = 0; k < r1.size(); ++k) {
    EXPECT_EQ(r1[k].mission, r2[k].mission);
    EXPECT_EQ(r1[k].strategy, "rl-mcts");
  }
  Config other = c;
  other.budget.dv_max_kms = 4.0;
  EXPECT_THROW((void)evaluate(other, {{"rl-mcts", 1, 1}}, o), PolicyError);
}

// value_target round-trips through the file; "none" writes no value network and stays loadable.
TEST(Policy, ValueTargetRoundTripsAndNoneHasNoValueNetwork) {
  const Config c;
  const auto dir = fs::temp_directory_path() / "kessler-test-policy-search";
  fs::create_directories(dir);
  for (const std::string vt : {"discounted", "return", "none"}) {
    const std::string path = (dir / (vt + ".kpol")).string();
    random_policy(c, 8, vt).save(path);
    const MlpPolicy q = MlpPolicy::load(path);
    EXPECT_EQ(q.info().value_target, vt);
    EXPECT_EQ(q.has_value(), vt != "none");
    std::vector<float> obs(q.info().obs_size, 0.1f);
    if (vt == "none") EXPECT_THROW((void)q.value(obs.data()), PolicyError);
    else EXPECT_TRUE(std::isfinite(q.value(obs.data())));
  }
  PolicyInfo bad;
  bad.obs_size = 4;
  bad.n_actions = 4;
  bad.value_target = "advantage";
  EXPECT_THROW((void)MlpPolicy(bad), PolicyError);
}

// A caller that plays another action than the search's (self-play's DAgger) tells it so; the
// next decision then reuses that action's subtree (its visits less the one that created it).
TEST(Mcts, AnotherActionPlayedKeepsItsSubtree) {
  Config c;
  c.hazard.probability = 0.0;  // one outcome per action: the subtree is the executed child
  c.mcts.simulations = 80;
  Mcts m(c.mcts);
  m.begin_episode(3);
  Env env = started(c, 1000004);
  const int a = m.choose(env);
  int b = -1, nb = 0;
  for (const auto& [act, n] : m.root_visits())
    if (act != a && n > nb) b = act, nb = n;
  ASSERT_GE(nb, 2) << "no second edge with visits";
  m.played(b);
  (void)env.step(b);
  (void)m.choose(env);
  EXPECT_EQ(m.reused_visits(), nb - 1);
  // an action without an edge: nothing to reuse
  m.played(-5);
  (void)env.step(m.root_visits().back().first);
  (void)m.choose(env);
  EXPECT_EQ(m.reused_visits(), 0);
}

namespace {
// The policy's most likely affordable Visit or Refuel until nothing is affordable: written out here
// (not policy_rollout) as the reference the rl-beam tests compare with.
int reference_completion(Env& env, const MlpPolicy& pol) {
  std::vector<float> obs(pol.info().obs_size), logits(pol.info().n_actions);
  const int refuel = env.actions().refuel();
  while (!env.done()) {
    env.observe(obs.data());
    pol.logits(obs.data(), logits.data());
    int best = -1;
    for (int a = 0; a <= refuel; ++a)
      if (env.action_mask()[a] && env.affordable(a) && (best < 0 || logits[a] > logits[best])) best = a;
    if (best < 0) break;
    (void)env.step(best);
  }
  return env.visited_count();
}

BeamParams every_action_once() {
  BeamParams p;
  p.width = 1000;  // keep every first action
  p.depth = 1;
  return p;
}
}  // namespace

// rl_rollout "policy": the rollout below a leaf is the policy's own hazard-free completion to the
// episode's end, recomputed here with reference_completion (visits x the visit reward, as no step
// of a hazard-free completion earns anything else); the leaf's state is left as it was, mix 0.5 is
// the mean with the network's value; "best" takes the larger of that and greedy's completion (the
// rollout algorithm with several base heuristics, Bertsekas 2013, "Rollout algorithms for discrete
// optimization: a survey"); an unknown rollout is refused.
TEST(PolicyEvaluator, PolicyRolloutIsThePolicysHazardFreeCompletion) {
  Config c;
  c.reward.visit = 2.0;  // the value is in rewards, not visits
  c.mcts.rl_rollout = "policy";
  auto pol = std::make_shared<const MlpPolicy>(random_policy(c, 13));
  PolicyEvaluator roll(pol, c.mcts, 1.0), half(pol, c.mcts, 0.5);
  std::set<double> seen;
  for (std::uint64_t seed : {1000020ULL, 1000021ULL, 1000022ULL}) {
    Env env = started(c, seed);
    // a few greedy steps first, so that the leaf is not a fresh episode
    auto greedy = make_planner("greedy-greedy", StrategyParams{});
    for (int s = 0; s < 3 && !env.done(); ++s) (void)env.step(greedy->choose(env));
    ASSERT_FALSE(env.done());
    const int before = env.visited_count();
    const double fuel = env.fuel(), time = env.time();
    Env x = env;
    x.set_recording(false);
    x.disable_hazards();
    const double expected = c.reward.visit * (reference_completion(x, *pol) - before);
    Rng r(5);
    const double v = roll.value(env, r);
    EXPECT_DOUBLE_EQ(v, expected) << "seed " << seed;
    EXPECT_EQ(env.visited_count(), before);
    EXPECT_EQ(env.fuel(), fuel);
    EXPECT_EQ(env.time(), time);
    EXPECT_NEAR(half.value(env, r), 0.5 * half.network_value(env) + 0.5 * expected, 1e-12);
    seen.insert(v);
  }
  EXPECT_GT(seen.size(), 1u) << "every leaf had the same completion: the test would not see a wrong one";
  // "best": the larger of that completion and greedy's whole hazard-free episode from the leaf
  // (flown here by the greedy-greedy planner, a second route to greedy's completion), with the
  // bundled paper policy so that each side of the max wins somewhere
  Config cb = preset("paper");
  cb.mcts.rl_rollout = "best";
  auto paper = std::make_shared<const MlpPolicy>(
      MlpPolicy::load(kessler_test::data_path("../models/paper-dagger.kpol")));
  PolicyEvaluator best(paper, cb.mcts, 1.0);
  int greedy_won = 0, policy_won = 0;
  auto greedy = make_planner("greedy-greedy", StrategyParams{});
  for (std::uint64_t seed = 1000030; seed < 1000050; ++seed) {
    Env env = started(cb, seed);
    for (int s = 0; s < 2 && !env.done(); ++s) (void)env.step(greedy->choose(env));
    const int before = env.visited_count();
    Env x = env, y = env;
    x.set_recording(false);
    x.disable_hazards();
    y.disable_hazards();
    const double by_policy = cb.reward.visit * (reference_completion(x, *paper) - before);
    while (!y.done()) (void)y.step(greedy->choose(y));
    const double by_greedy = cb.reward.visit * (y.visited_count() - before);
    Rng r(6);
    EXPECT_DOUBLE_EQ(best.value(env, r), std::max(by_policy, by_greedy)) << "seed " << seed;
    greedy_won += by_greedy > by_policy;
    policy_won += by_policy > by_greedy;
  }
  EXPECT_GT(greedy_won, 0) << "the policy's completion always won: the test would not see a missing max";
  EXPECT_GT(policy_won, 0) << "greedy's completion always won: the test would not see a missing max";
  MctsConfig bad = c.mcts;
  bad.rl_rollout = "beam";
  EXPECT_THROW(PolicyEvaluator(pol, bad, 1.0), std::invalid_argument);
}

// rl-beam at depth 1 with the width to keep every first action is the rollout algorithm over the
// policy (Bertsekas, "Rollout algorithms for discrete optimization", 2013): the action it plays is
// one whose hazard-free completion by the policy visits the most, recomputed here action by action.
TEST(RlBeam, PlaysAnActionWhosePolicyCompletionVisitsMost) {
  const Config c;
  auto pol = std::make_shared<const MlpPolicy>(random_policy(c, 11));
  BeamSearch rl_beam(every_action_once(), pol);
  EXPECT_EQ(rl_beam.name(), "rl-beam");
  int spread = 0;
  for (std::uint64_t seed : {1000003ULL, 1000004ULL, 1000005ULL}) {
    Env env = started(c, seed);
    std::map<int, int> visits;  // first action -> debris visited after its completion
    for (int a : affordable_actions(env)) {
      if (a > env.actions().refuel()) continue;
      Env x = env;
      x.set_recording(false);
      x.disable_hazards();
      (void)x.step(a);
      visits[a] = reference_completion(x, *pol);
    }
    ASSERT_GT(visits.size(), 2u);
    int lo = 1 << 30, hi = -1;
    for (const auto& [a, v] : visits) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    spread += hi - lo;
    const int played = rl_beam.choose(env);
    ASSERT_TRUE(visits.count(played)) << "played " << played << ", not an affordable Visit or Refuel";
    EXPECT_EQ(visits[played], hi) << "seed " << seed;
  }
  EXPECT_GT(spread, 0) << "the completions all tie: the test would not see a wrong choice";
}

// The rollout algorithm's cost improvement: without hazards the model is the environment, the
// policy's own first action is among those compared and its completion is the policy's episode,
// so the mission rl-beam flies visits at least as many debris as the policy alone, every time.
TEST(RlBeam, WithoutHazardsNeverVisitsFewerThanItsPolicy) {
  Config c;
  c.hazard.probability = 0.0;
  auto pol = std::make_shared<const MlpPolicy>(random_policy(c, 12));
  BeamSearch rl_beam(every_action_once(), pol);
  int gained = 0;
  for (std::uint64_t seed = 1000010; seed < 1000016; ++seed) {
    Env base = started(c, seed);
    const int alone = reference_completion(base, *pol);
    Env env = started(c, seed);
    while (!env.done()) (void)env.step(rl_beam.choose(env));
    EXPECT_GE(env.visited_count(), alone) << "seed " << seed;
    gained += env.visited_count() - alone;
  }
  EXPECT_GT(gained, 0) << "no improvement on any scenario: the comparison would not show a wrong search";
}

// rl-beam is a strategy of its own: it needs a policy, and `kessler eval` runs it only when named.
TEST(RlBeam, StrategyNeedsAPolicyAndIsNotInTheDefaultList) {
  StrategyParams p;
  expect_policy_strategy_named_only("rl-beam");
  EXPECT_EQ(strategy_names().size(),
            default_strategy_names().size() + 3);  // rl-beam, rl-rollout, rl-lookahead
  // its own width and depth ([beam] rl_width, rl_depth); beam's stay beam's
  BeamConfig bc;
  bc.rl_width = 33;
  bc.rl_depth = 2;
  const BeamParams rp = rl_beam_params(bc);
  EXPECT_EQ(rp.width, 33);
  EXPECT_EQ(rp.depth, 2);
  EXPECT_EQ(BeamConfig{}.rl_width, 64);
  EXPECT_EQ(BeamConfig{}.rl_depth, 1);
  const Config c;
  p.policy = std::make_shared<const MlpPolicy>(random_policy(c, 13));
  auto planner = make_planner("rl-beam", p);
  EXPECT_EQ(planner->name(), "rl-beam");
  Env env = started(c, 1000020);
  EXPECT_TRUE(env.valid(planner->choose(env)));
}

// completion_values are the rollout algorithm's action values: with a policy, each affordable
// Visit or Refuel's value is the visits of the policy's completion after it, recomputed here; every
// other action has none. Without a policy the completion is greedy's, so greedy's own choice is
// valued at greedy's whole hazard-free episode (a second route to the same number), and beam search
// at depth 1 keeping every action plays a best-valued one.
TEST(CompletionValues, AreThePolicysOrGreedysCompletionVisitsAfterEachAction) {
  const Config c;
  auto pol = std::make_shared<const MlpPolicy>(random_policy(c, 14));
  BeamSearch beam(every_action_once());
  int spread = 0;
  for (std::uint64_t seed : {1000030ULL, 1000031ULL, 1000032ULL}) {
    Env env = started(c, seed);
    std::vector<double> q;
    completion_values(env, pol.get(), q);
    ASSERT_EQ(static_cast<int>(q.size()), env.n_actions());
    int finite = 0;
    for (int a = 0; a < env.n_actions(); ++a) {
      const bool scored = a <= env.actions().refuel() && env.action_mask()[a] && env.affordable(a);
      ASSERT_EQ(std::isfinite(q[a]), scored) << "action " << a;
      if (!scored) continue;
      ++finite;
      Env x = env;
      x.set_recording(false);
      x.disable_hazards();
      (void)x.step(a);
      EXPECT_EQ(q[a], reference_completion(x, *pol)) << "seed " << seed << " action " << a;
    }
    ASSERT_GT(finite, 2);

    completion_values(env, nullptr, q);
    Env whole = env;
    whole.set_recording(false);
    whole.disable_hazards();
    const int g = GreedySequence().choose(whole);
    (void)greedy_rollout(whole, std::numeric_limits<int>::max());
    EXPECT_EQ(q[g], whole.visited_count()) << "seed " << seed;
    const double top = *std::max_element(q.begin(), q.end());
    double lo = top;
    for (double v : q)
      if (std::isfinite(v)) lo = std::min(lo, v);
    spread += static_cast<int>(top - lo);
    EXPECT_EQ(q[beam.choose(env)], top) << "seed " << seed;
  }
  EXPECT_GT(spread, 0) << "every action ties: the test would not see a wrong value";
}

// hazard_completion_values: the `top` best actions by the hazard-free completions, each valued by
// the mean visits of `seeds` completions that fly with hazards. Without hazards the values are
// completion_values' own wherever the completion flies as greedy_rollout does (greedy-greedy: its
// hazard-free episode is greedy's rollout, a second route), and -infinity past the top. With
// hazards, each value is recomputed here from its definition (the copies' hazard streams
// derive_seed(seed, r), the same for every action), the call is repeatable, and the hazards change
// some values (else the test would not see them ignored).
TEST(CompletionValues, WithHazardsTheTopActionsAreValuedByCompletionsThatMeetThem) {
  const Config on;
  Config off = on;
  off.hazard.probability = 0.0;
  Mode greedy("greedy-greedy", std::make_unique<GreedySequence>(), std::make_unique<GreedyCA>());
  const int K = 3, top = 4;
  int compared = 0, cut = 0, changed = 0, recomputed = 0;
  for (std::uint64_t seed : {1000040ULL, 1000041ULL, 1000042ULL}) {
    for (const Config* c : {static_cast<const Config*>(&off), static_cast<const Config*>(&on)}) {
      Env env = started(*c, seed);
      for (int step = 0; step < 6 && !env.done(); ++step) {
        std::vector<double> q0, q1, again;
        completion_values(env, nullptr, q0);
        hazard_completion_values(env, nullptr, greedy, K, top, seed + step, q1);
        hazard_completion_values(env, nullptr, greedy, K, top, seed + step, again);
        EXPECT_EQ(q1, again) << "seed " << seed << " step " << step;
        std::vector<int> ranked;
        for (int a = 0; a < env.n_actions(); ++a)
          if (std::isfinite(q0[a])) ranked.push_back(a);
        std::stable_sort(ranked.begin(), ranked.end(), [&](int x, int y) { return q0[x] > q0[y]; });
        const std::set<int> kept(ranked.begin(), ranked.begin() + std::min<int>(top, ranked.size()));
        EXPECT_EQ(top_completion_actions(q0, top),
                  std::vector<int>(ranked.begin(), ranked.begin() + std::min<int>(top, ranked.size())));
        for (int a = 0; a < env.n_actions(); ++a) {
          if (!kept.count(a)) {
            EXPECT_FALSE(std::isfinite(q1[a])) << "action " << a;
            cut += std::isfinite(q0[a]) ? 1 : 0;
            continue;
          }
          if (c == &off) {
            EXPECT_EQ(q1[a], q0[a]) << "seed " << seed << " step " << step << " action " << a;
            ++compared;
            continue;
          }
          double sum = 0.0;
          for (int r = 0; r < K; ++r) {
            Env x = env;
            x.reseed_hazards(derive_seed(seed + step, static_cast<std::uint64_t>(r)));
            (void)x.step(a);
            greedy.begin_episode(derive_seed(seed + step, static_cast<std::uint64_t>(r)));
            while (!x.done()) (void)x.step(greedy.choose(x));
            sum += x.visited_count();
          }
          EXPECT_DOUBLE_EQ(q1[a], sum / K) << "seed " << seed << " step " << step << " action " << a;
          ++recomputed;
          changed += q1[a] != q0[a] ? 1 : 0;
        }
        (void)env.step(greedy.choose(env));
      }
    }
  }
  EXPECT_GT(compared, 20);
  EXPECT_GT(recomputed, 20);
  EXPECT_GT(cut, 20) << "the top cut was never met";
  EXPECT_GT(changed, 0) << "the hazards changed no value: the test would not see them ignored";
  std::vector<double> q;
  Env env = started(on, 1000040);
  EXPECT_THROW(hazard_completion_values(env, nullptr, greedy, 0, top, 1, q), std::invalid_argument);
  EXPECT_THROW(hazard_completion_values(env, nullptr, greedy, K, 0, 1, q), std::invalid_argument);
}

// top_completion_actions, on values written by hand: the largest finite values, best first, ties in
// action order, at most `top` of them.
TEST(CompletionValues, TopActionsAreTheLargestValuesBestFirstTiesInActionOrder) {
  const double no = -std::numeric_limits<double>::infinity();
  const std::vector<double> q = {3.0, no, 5.0, 3.0, no, 7.0, 3.0};
  EXPECT_EQ(top_completion_actions(q, 1), (std::vector<int>{5}));
  EXPECT_EQ(top_completion_actions(q, 3), (std::vector<int>{5, 2, 0}));
  EXPECT_EQ(top_completion_actions(q, 4), (std::vector<int>{5, 2, 0, 3}));
  EXPECT_EQ(top_completion_actions(q, 10), (std::vector<int>{5, 2, 0, 3, 6}));
  EXPECT_TRUE(top_completion_actions(q, 0).empty());
  EXPECT_TRUE(top_completion_actions(std::vector<double>(4, no), 8).empty());
}

namespace {
// Whether action a ends the mission at once: it does not fit the fuel or the time left, or, flown
// with no new hazard drawn, it meets a pending zone.
bool ends_at_once(const Env& env, int a) {
  if (!env.affordable(a)) return true;
  Env x = env;
  x.disable_hazards();
  (void)x.step(a);
  return x.done() && x.reason() == Reason::collision;
}

// The bundled paper policy: whole missions of some ten visits, where a random policy's end early.
MlpPolicy trained_policy() { return MlpPolicy::load(kessler_test::data_path("../models/paper-dagger.kpol")); }

// rl-rollout's rule recomputed from the parts: the hazard-free completion values, ranked here (ties
// in action order), the top ones valued one by one with hazard_completion_value on the documented
// streams, and the best played only where it beats the policy's own choice by the margin.
int rollout_rule(const Env& env, const MlpPolicy& pol, int own, const RolloutConfig& rc, std::uint64_t stream,
                 Planner& completion) {
  const bool pending = ca_decision_pending(env);
  auto safe = [&] {  // the policy's most likely valid action that does not end the mission
    std::vector<float> obs = env.observation(), lg(static_cast<std::size_t>(env.n_actions()));
    pol.logits(obs.data(), lg.data());
    int best = own;
    for (int a = 0; a < env.n_actions(); ++a)
      if (env.valid(a) && !ends_at_once(env, a) && (best == own || lg[a] > lg[best])) best = a;
    return best;
  };
  if (pending && !rc.detours) return ends_at_once(env, own) ? safe() : own;
  std::vector<double> q0;
  completion_values(env, &pol, q0);
  std::vector<int> ranked;
  for (int a = 0; a < env.n_actions(); ++a)
    if (std::isfinite(q0[a])) ranked.push_back(a);
  std::stable_sort(ranked.begin(), ranked.end(), [&](int x, int y) { return q0[x] > q0[y]; });
  ranked.resize(std::min<std::size_t>(ranked.size(), static_cast<std::size_t>(rc.top)));
  std::sort(ranked.begin(), ranked.end());  // a tie goes to the lower action; none to a tie with own
  if (pending) {  // with detours valued, every affordable detour joins the top (after them in order)
    for (int a = env.actions().first_ca(); a < env.n_actions(); ++a)
      if (env.valid(a) && env.affordable(a)) ranked.push_back(a);
    // and none of them that flies into the pending zone
    ranked.erase(std::remove_if(ranked.begin(), ranked.end(), [&](int a) { return ends_at_once(env, a); }),
                 ranked.end());
  }
  const bool valued = std::find(ranked.begin(), ranked.end(), own) != ranked.end();
  if (ranked.empty()) return pending && ends_at_once(env, own) ? safe() : own;
  if (!valued && !ends_at_once(env, own)) return own;
  // an own choice that does not fit is worth less than any valued action
  const double mine =
      valued ? hazard_completion_value(env, own, completion, rc.hazard_seeds, stream) : -1e300;
  int best = own;
  double top = mine;
  for (int a : ranked)
    if (const double v = hazard_completion_value(env, a, completion, rc.hazard_seeds, stream); v > top)
      best = a, top = v;
  return top - mine >= rc.margin ? best : own;
}

struct RuleCounts {
  int moved = 0, kept = 0, pending = 0, pending_moved = 0;
};

// Flies `paper-dagger.kpol` episodes (test cases from 50 on) with rl-rollout at rc and checks each
// of its choices against rollout_rule; counts the branches met.
RuleCounts check_rollout_rule(const RolloutConfig& rc, int episodes = 3) {
  const Config c;
  auto pol = std::make_shared<const MlpPolicy>(trained_policy());
  PolicyRollout ro(pol, rc);
  RlPlanner own(pol, RlRole::all), completion(pol, RlRole::all);
  RuleCounts n;
  for (std::uint64_t seed = 1000050; seed < 1000050ULL + static_cast<std::uint64_t>(episodes); ++seed) {
    Env env = started(c, seed);
    const std::uint64_t planner_seed = derive_seed(seed, 77);
    ro.begin_episode(planner_seed);
    int moves = 0;
    for (std::uint64_t decision = 0; !env.done(); ++decision) {
      const int mine = own.choose(env);
      const int want = rollout_rule(env, *pol, mine, rc, derive_seed(planner_seed, decision), completion);
      const int a = ro.choose(env);
      EXPECT_EQ(a, want) << "seed " << seed << " decision " << decision;
      if (a != want) return n;
      if (ca_decision_pending(env)) {
        ++n.pending;
        n.pending_moved += a != mine;
      }
      (a == mine ? n.kept : n.moved) += 1;
      moves += a != mine;
      (void)env.step(a);
    }
    EXPECT_EQ(ro.moves(), moves) << "seed " << seed;
  }
  return n;
}
}  // namespace

// rl-rollout plays the rule its header states: at every decision without a pending detour, the best
// hazard value among the policy's top actions where it beats the policy's own choice by the margin,
// the policy's choice elsewhere. Recomputed here from completion_values and hazard_completion_value
// at each state of its own episodes; the episodes must contain both branches.
TEST(RlRollout, PlaysTheBestHazardValueOnlyWhereItBeatsThePolicysChoiceByTheMargin) {
  RolloutConfig rc;
  rc.hazard_seeds = 4;
  rc.top = 5;
  rc.margin = 0.5;  // a gain of two completions' visits in four: exactly the margin, which moves
  rc.detours = false;
  const RuleCounts n = check_rollout_rule(rc);
  EXPECT_GT(n.moved, 0) << "the rule never moved: the test would not see a wrong move";
  EXPECT_GT(n.kept, n.moved) << "the margin kept no choice of the policy's";
  EXPECT_GT(n.pending, 0) << "no pending detour met";
}

// With [rollout] detours the decisions while a detour is pending are valued too: CA_Above, CA_Below
// and the top Visit and Refuel actions by the same completions, the best played where it beats the
// policy's choice by the margin.
TEST(RlRollout, WithDetoursValuedItAppliesTheRuleWhileADetourIsPending) {
  RolloutConfig rc;
  rc.hazard_seeds = 4;
  rc.top = 5;
  rc.margin = 0.25;  // at 0.5 the first three episodes overrule no pending decision
  rc.detours = true;
  const RuleCounts n = check_rollout_rule(rc, 8);
  EXPECT_GT(n.pending, 0) << "no pending detour met";
  EXPECT_GT(n.pending_moved, 0) << n.pending
                                << " pending decisions, none overruled: the branch was not exercised";
  EXPECT_GT(n.kept, n.moved);
}

// With a margin no value can reach, rl-rollout is rl-rl wherever the policy's choice does not end
// the mission at once; where it would (it does not fit the fuel or the time left, or it flies into a
// pending zone) it plays an action that does not. A random policy makes such choices often; on
// `tanker` (a Refuel coasts on through the zones ahead) case 61's episode has one that flies into a
// zone.
TEST(RlRollout, WithAnUnreachableMarginItIsThePolicyWhereItsChoiceDoesNotEndTheMission) {
  const Config c = preset("tanker");
  auto pol = std::make_shared<const MlpPolicy>(random_policy(c, 22));
  for (const bool detours : {false, true}) {  // with detours valued, a pending decision is valued too
    RolloutConfig rc;
    rc.margin = 1000.0;
    rc.detours = detours;
    int same = 0, overruled = 0, into_a_zone = 0;
    for (std::uint64_t seed : {1000054ULL, 1000055ULL, 1000061ULL}) {
      Env env = started(c, seed);
      PolicyRollout ro(pol, rc);
      RlPlanner rl(pol, RlRole::all);
      ro.begin_episode(5);
      int moves = 0;
      while (!env.done()) {
        const int own = rl.choose(env), a = ro.choose(env);
        if (!ends_at_once(env, own)) {
          ASSERT_EQ(a, own) << "seed " << seed << " detours " << detours;
          ++same;
        } else {
          bool any = false;
          for (int x = 0; x < env.n_actions(); ++x) any = any || (env.valid(x) && !ends_at_once(env, x));
          ASSERT_EQ(!ends_at_once(env, a), any) << "seed " << seed << " detours " << detours;
          moves += a != own;
          ++overruled;
          into_a_zone += env.affordable(own);
        }
        (void)env.step(a);
      }
      EXPECT_EQ(ro.moves(), moves);
    }
    EXPECT_GT(same, 0);
    EXPECT_GT(overruled, 0) << "the policy's choice always fitted: the fallback was not exercised";
    EXPECT_GT(into_a_zone, 0) << "no choice flew into a pending zone: that branch was not exercised";
  }
}

// With detours valued, an action that flies into the pending zone is never played for its value:
// a completion values a collision like any other end of the mission (the visits made), so at the
// end of a mission it can be the best value there is. `tanker-attn.kpol` on `tanker` test case 180,
// trial 1, meets that at its last decision, where every valid action ends the mission at once: with
// the flight into the zone played for its value the episode ends in a collision at 25 visits; the
// planner plays the policy's choice, which does not fit the time left and is not flown. At every
// decision the choice does not end the mission at once where a valid action would not.
TEST(RlRollout, NeverFliesIntoAPendingZoneForItsValue) {
  const Config c = preset("tanker");
  auto pol = std::make_shared<const MlpPolicy>(
      MlpPolicy::load(kessler_test::data_path("../models/tanker-attn.kpol")));
  PolicyRollout ro(pol, c.rollout);
  ASSERT_TRUE(c.rollout.detours);
  Env env(c, catalogue());
  const std::uint64_t hazard_seed = test_hazard_seed(180, 1);
  env.reset(test_scenario_seed(180), hazard_seed);
  ro.begin_episode(derive_seed(hazard_seed, Stream::planner));
  int pending = 0;
  while (!env.done()) {
    const int a = ro.choose(env);
    bool any = false;
    for (int x = 0; x < env.n_actions(); ++x) any = any || (env.valid(x) && !ends_at_once(env, x));
    ASSERT_EQ(!ends_at_once(env, a), any) << "step " << env.steps();
    pending += ca_decision_pending(env);
    (void)env.step(a);
  }
  EXPECT_GT(pending, 0);
  EXPECT_EQ(env.log().collisions, 0);
  EXPECT_NE(env.reason(), Reason::collision);
}

// The planner never sees the real future draws (MODEL.md section 8): its choice at a state does not
// change when the environment's own hazard stream is reseeded, and it repeats with the same seed.
TEST(RlRollout, DoesNotSeeTheRealHazardDrawsAndRepeats) {
  const Config c;
  auto pol = std::make_shared<const MlpPolicy>(trained_policy());
  RolloutConfig rc;
  rc.margin = 0.0;
  int states = 0;
  for (std::uint64_t seed : {1000056ULL, 1000057ULL}) {
    Env env = started(c, seed);
    PolicyRollout flier(pol, rc);
    flier.begin_episode(9);
    for (std::uint64_t decision = 0; !env.done() && decision < 6; ++decision) {
      Env other = env;
      other.reseed_hazards(derive_seed(seed, 1234));
      PolicyRollout p(pol, rc), q(pol, rc);
      p.begin_episode(9);
      q.begin_episode(9);
      for (std::uint64_t d = 0; d < decision; ++d) (void)p.choose(env), (void)q.choose(env);  // same index
      const int a = p.choose(env);
      EXPECT_EQ(q.choose(other), a) << "seed " << seed << " decision " << decision;
      ++states;
      (void)env.step(flier.choose(env));
    }
  }
  EXPECT_GE(states, 8);
  Env a = started(c, 1000058), b = a;
  PolicyRollout x(pol, rc), y(pol, rc);
  (void)play_episode(a, x, 3);
  (void)play_episode(b, y, 3);
  EXPECT_EQ(a.log().mission_string(), b.log().mission_string());
}

// The strategy: needs a policy, is named only on request, takes the [rollout] table (its keys checked
// and out-of-range values refused naming the key), and its settings are refused when impossible.
TEST(RlRollout, StrategyTakesTheRolloutTableAndNeedsAPolicy) {
  StrategyParams p;
  expect_policy_strategy_named_only("rl-rollout");
  EXPECT_TRUE(Config{}.rollout.detours);
  const Config c =
      config_from_toml("[rollout]\nhazard_seeds = 2\ntop = 3\nmargin = 0.25\ndetours = false\n", "t.toml");
  EXPECT_FALSE(c.rollout.detours);
  EXPECT_FALSE(search_params(c).rollout.detours);
  EXPECT_THROW((void)config_from_toml("[rollout]\ndetours = 1\n", "t.toml"), ConfigError);  // not a boolean
  EXPECT_EQ(c.rollout.hazard_seeds, 2);
  EXPECT_EQ(c.rollout.top, 3);
  EXPECT_EQ(c.rollout.margin, 0.25);
  EXPECT_EQ(search_params(c).rollout.top, 3);
  try {
    (void)config_from_toml("[rollout]\nhazard_seeds = 0\n", "t.toml");
    ADD_FAILURE() << "hazard_seeds = 0 accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("hazard_seeds"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)config_from_toml("[rollout]\nmargin = -1\n", "t.toml"), ConfigError);
  EXPECT_THROW((void)config_from_toml("[rollout]\nseeds = 4\n", "t.toml"), ConfigError);  // unknown key
  // the planner tables are not the mission's: a policy's recorded configuration leaves them out
  EXPECT_EQ(config_to_toml(c, true).find("[rollout]"), std::string::npos);
  EXPECT_NE(config_to_toml(c).find("[rollout]"), std::string::npos);
  p.policy = std::make_shared<const MlpPolicy>(random_policy(Config{}, 24));
  RolloutConfig bad;
  bad.top = 0;
  EXPECT_THROW((void)PolicyRollout(p.policy, bad), std::invalid_argument);
  auto planner = make_planner("rl-rollout", p);
  EXPECT_EQ(planner->name(), "rl-rollout");
  Env env = started(Config{}, 1000059);
  EXPECT_TRUE(env.valid(planner->choose(env)));
}

// rl-lookahead is a strategy of its own: it needs a policy with a value network (refused naming the
// file otherwise), `kessler eval` runs it only when named, and it takes the [lookahead] table, whose
// out-of-range values are refused naming the key.
TEST(RlLookahead, StrategyTakesTheLookaheadTableAndNeedsAValueNetwork) {
  StrategyParams p;
  expect_policy_strategy_named_only("rl-lookahead");
  EXPECT_EQ(LookaheadConfig{}.top, 1);
  EXPECT_EQ(LookaheadConfig{}.depth, 5);
  EXPECT_EQ(LookaheadConfig{}.margin, 0.25);
  const Config c = config_from_toml("[lookahead]\ntop = 3\ndepth = 7\nmargin = 0.5\n", "t.toml");
  EXPECT_EQ(search_params(c).lookahead.top, 3);
  EXPECT_EQ(search_params(c).lookahead.depth, 7);
  EXPECT_EQ(search_params(c).lookahead.margin, 0.5);
  for (const char* bad :
       {"[lookahead]\ndepth = 0\n", "[lookahead]\ntop = -1\n", "[lookahead]\nmargin = -1\n"}) {
    try {
      (void)config_from_toml(bad, "t.toml");
      ADD_FAILURE() << bad << " accepted";
    } catch (const ConfigError& e) {
      const std::string key = std::string(bad).substr(12, std::string(bad).find(' ') - 12);
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW((void)config_from_toml("[lookahead]\nwidth = 2\n", "t.toml"), ConfigError);  // unknown key
  p.policy = std::make_shared<const MlpPolicy>(random_policy(Config{}, 13, "none"));
  p.policy_source = "novalue.kpol";
  try {
    (void)make_planner("rl-lookahead", p);
    ADD_FAILURE() << "a policy without a value network was taken";
  } catch (const PolicyError& e) {
    EXPECT_NE(std::string(e.what()).find("novalue.kpol"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("value network"), std::string::npos) << e.what();
  }
  p.policy = std::make_shared<const MlpPolicy>(random_policy(Config{}, 13));
  EXPECT_EQ(make_planner("rl-lookahead", p)->name(), "rl-lookahead");
}

// Where the depth reaches the mission's end, an action's value is the policy's hazard-free
// completion after it: completion_values (search.cpp, rl-beam's and rl-rollout's ranking) computes
// the same by its own code (as the mission's visits: those made so far plus the rewards to come,
// one a visit here). Checked for every affordable Visit and Refuel at the states of a trained
// policy's episode without a pending detour.
TEST(RlLookahead, AtFullDepthTheValuesAreThePolicysHazardFreeCompletions) {
  const Config c;
  auto pol = std::make_shared<const MlpPolicy>(trained_policy());
  LookaheadConfig lc;
  lc.depth = 100000;
  PolicyLookahead la(pol, lc);
  RlPlanner rl(pol, RlRole::all);
  Env env = started(c, 1000052);
  std::vector<double> q;
  int checked = 0;
  while (!env.done()) {
    if (!ca_decision_pending(env)) {
      completion_values(env, pol.get(), q);
      for (int a = 0; a <= env.actions().refuel(); ++a)
        if (env.valid(a) && env.affordable(a)) {
          // completion_values counts the whole mission's visits, action_value the rewards to come
          EXPECT_DOUBLE_EQ(env.visited_count() + la.action_value(env, a), q[a])
              << "action " << a << " at step " << env.steps();
          ++checked;
        }
    }
    (void)env.step(rl.choose(env));
  }
  EXPECT_GT(checked, 50);
}

// rl-lookahead plays the rule its header states, recomputed here at every state of its own
// episodes: the policy's choice, its `top` most likely other valid affordable actions (ties in
// action order), the best of those played where it beats the policy's choice by the margin or
// where that choice does not fit; each value is action_value's (checked above at full depth; a
// flight into a pending zone is valued -infinity). The episodes must contain both branches.
TEST(RlLookahead, PlaysTheBestOfTheTopOnlyWhereItBeatsThePolicysChoiceByTheMargin) {
  const Config c;
  auto pol = std::make_shared<const MlpPolicy>(trained_policy());
  LookaheadConfig lc;
  lc.top = 2;
  lc.depth = 3;
  lc.margin = 0.25;
  PolicyLookahead la(pol, lc), values(pol, lc);
  RlPlanner own(pol, RlRole::all);
  int moved = 0, kept = 0, zones = 0;
  for (std::uint64_t seed = 1000050; seed < 1000054; ++seed) {
    Env env = started(c, seed);
    la.begin_episode(seed);
    int moves = 0;
    while (!env.done()) {
      const int mine = own.choose(env);
      std::vector<int> order;
      for (int a = 0; a < env.n_actions(); ++a)
        if (a != mine && env.valid(a) && env.affordable(a)) order.push_back(a);
      const auto& lg = own.last_logits();
      std::stable_sort(order.begin(), order.end(), [&](int x, int y) { return lg[x] > lg[y]; });
      if (order.size() > 2) order.resize(2);
      int want = mine, best = -1;
      double qb = -std::numeric_limits<double>::infinity();
      for (int a : order) {
        const double v = values.action_value(env, a);
        if (ends_at_once(env, a)) {
          EXPECT_EQ(v, -std::numeric_limits<double>::infinity());
          ++zones;
        }
        if (v > qb) best = a, qb = v;
      }
      const double qm =
          env.affordable(mine) ? values.action_value(env, mine) : -std::numeric_limits<double>::infinity();
      if (best >= 0 && (!std::isfinite(qm) || qb - qm >= lc.margin)) want = best;
      const int a = la.choose(env);
      ASSERT_EQ(a, want) << "seed " << seed << " step " << env.steps();
      (a == mine ? kept : moved) += 1;
      moves += a != mine;
      (void)env.step(a);
    }
    EXPECT_EQ(la.moves(), moves) << "seed " << seed;
  }
  EXPECT_GT(moved, 0) << "the rule never moved: the test would not see a wrong move";
  EXPECT_GT(kept, moved) << "the margin kept no choice of the policy's";
  RecordProperty("flights_into_a_zone", zones);
}

// The played action's completion carried over to the next decision (LookaheadConfig::reuse, on by
// default) is exact: Env::step differs from the hazard-free copy's step only where it draws a hazard,
// so where the episode flew the valued action (the own choice or the best other) and drew none, the
// completion from the new state is the old one moved on by a step. Checked against two fresh
// computations at every decision of rl-lookahead's own `tanker` episodes with the bundled
// tanker-gamma1.kpol: action_value (a flight of its own) and the planner with the reuse off, which
// must also choose the same actions. The reuse must be taken at most decisions, after decisions
// that played the other action too, and never right after a step that drew a hazard.
TEST(RlLookahead, ReusingThePlayedCompletionGivesTheFreshValuesToTheBit) {
  const Config c = preset("tanker");
  auto pol = std::make_shared<const MlpPolicy>(
      MlpPolicy::load(kessler_test::data_path("../models/tanker-gamma1.kpol")));
  pol->check_compatible(c, "models/tanker-gamma1.kpol");
  int decisions = 0, reused = 0, after_draws = 0, after_moves = 0;
  for (int depth : {2, 5, 12}) {
    LookaheadConfig on, off;
    on.depth = off.depth = depth;
    off.reuse = false;
    PolicyLookahead la(pol, on), fresh(pol, off), values(pol, off);
    RlPlanner own(pol, RlRole::all);
    for (std::uint64_t seed : {1000070ULL, 1000071ULL}) {
      Env a = started(c, seed), b = started(c, seed);
      la.begin_episode(seed);
      fresh.begin_episode(seed);
      bool drew = false, moved = false;
      while (!a.done()) {
        const int mine = own.choose(a);
        const int before = la.reused(), moves = la.moves();
        const int x = la.choose(a), y = fresh.choose(b);
        ASSERT_EQ(x, y) << "depth " << depth << " seed " << seed << " step " << a.steps();
        const double q =
            a.affordable(mine) ? values.action_value(a, mine) : -std::numeric_limits<double>::infinity();
        EXPECT_EQ(la.last_own_value(), q) << "depth " << depth << " seed " << seed << " step " << a.steps();
        EXPECT_EQ(fresh.last_own_value(), q)
            << "depth " << depth << " seed " << seed << " step " << a.steps();
        if (drew) {
          EXPECT_EQ(la.reused(), before) << "reused after a hazard draw, step " << a.steps();
          ++after_draws;
        } else if (moved && la.reused() > before) {
          ++after_moves;  // the other action's completion, played at the last decision
        }
        moved = la.moves() > moves;
        ++decisions;
        drew = a.step(x).hazard;
        (void)b.step(y);
      }
      EXPECT_EQ(a.log().mission_string(), b.log().mission_string());
      reused += la.reused();
      EXPECT_EQ(fresh.reused(), 0);
    }
  }
  EXPECT_GT(after_draws, 10) << "no hazard drawn: the test would not see a wrong reuse";
  EXPECT_GT(after_moves, 10) << "no other action's completion reused: the test would not see it wrong";
  EXPECT_GT(reused, decisions / 2) << reused << " of " << decisions;
  EXPECT_LT(reused, decisions - after_draws + 1);
}

// With no other action valued (top 0) rl-lookahead is rl-rl, episode for episode; and it is
// deterministic: the same episode twice gives the same mission.
TEST(RlLookahead, WithTopZeroItIsTheReactivePolicyAndItRepeatsItsEpisodes) {
  const Config c = preset("tanker");
  auto pol = std::make_shared<const MlpPolicy>(random_policy(c, 22));
  LookaheadConfig none;
  none.top = 0;
  for (std::uint64_t seed : {1000054ULL, 1000061ULL}) {
    PolicyLookahead la(pol, none), la1(pol, LookaheadConfig{});
    RlPlanner rl(pol, RlRole::all);
    Env a = started(c, seed), b = started(c, seed), x = started(c, seed), y = started(c, seed);
    (void)play_episode(a, la, 3);
    (void)play_episode(b, rl, 3);
    EXPECT_EQ(a.log().mission_string(), b.log().mission_string()) << seed;
    (void)play_episode(x, la1, 3);
    (void)play_episode(y, la1, 3);
    EXPECT_EQ(x.log().mission_string(), y.log().mission_string()) << seed;
  }
}
