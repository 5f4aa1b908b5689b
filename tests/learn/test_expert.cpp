// Expert iteration (docs/learning.md, "Expert iteration"): searched self-play, the fit to the
// search's visits and the rewards that followed, records, determinism and resume.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "kessler/learn/trainer.hpp"
#include "kessler/util/framed_file.hpp"
#include "kessler/plan/policy_search.hpp"

using namespace kessler;
using namespace kessler::learn;
namespace fs = std::filesystem;

namespace {
std::string fresh_dir(const std::string& name) {
  const auto d = fs::temp_directory_path() / "kessler-test-expert" / name;
  fs::remove_all(d);
  fs::create_directories(d.parent_path());
  return d.string();
}

std::string read(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

// 8 synthetic debris, hazards on, a small set network; 3 rounds of 6 searched episodes.
TrainConfig small() {
  TrainConfig c;
  c.scenario.source = "synthetic";
  c.scenario.n_debris = 8;
  c.ppo.network = "set";
  c.ppo.set_hidden = 16;
  c.ppo.hidden = 32;
  c.ppo.eval_cases = 3;
  c.mcts.rl_simulations = 8;
  c.expert.rounds = 3;
  c.expert.episodes = 6;
  c.expert.simulations = 12;
  c.expert.epochs = 3;
  c.expert.minibatch = 32;
  c.expert.replay_rounds = 2;
  return c;
}

TrainOptions options(const std::string& dir, int threads = 1) {
  TrainOptions o;
  o.out_dir = dir;
  o.threads = threads;
  o.progress = false;
  o.seed = 5;
  return o;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream s(text);
  for (std::string l; std::getline(s, l);) out.push_back(l);
  return out;
}
}  // namespace

TEST(ExpertIteration, RunsItsRoundsAndWritesTheirRecord) {
  const std::string dir = fresh_dir("run");
  Trainer t(small(), options(dir));
  std::vector<ExpertStats> seen;
  t.on_expert_round = [&](const ExpertStats& s) { seen.push_back(s); };
  const auto sum = t.run();
  EXPECT_EQ(sum.steps, 0);  // [expert] rounds > 0 and no --steps: expert iteration alone
  EXPECT_EQ(sum.expert_rounds, 3);
  EXPECT_EQ(t.expert_rounds_done(), 3);
  ASSERT_EQ(seen.size(), 3u);
  for (const auto& s : seen) {
    EXPECT_EQ(s.episodes, 6);
    EXPECT_GT(s.samples, 6);  // episodes of more than one decision, up to two rounds replayed
    EXPECT_GE(s.agreement, 0.0);
    EXPECT_LE(s.agreement, 1.0);
    EXPECT_TRUE(std::isfinite(s.policy_ce) && s.policy_ce >= 0.0);
    EXPECT_TRUE(std::isfinite(s.value_mse));
    EXPECT_TRUE(std::isfinite(s.val_search));
  }
  EXPECT_GT(seen[2].samples, seen[0].samples);  // the replay holds two rounds
  const auto csv = lines(read(dir + "/expert.csv"));
  ASSERT_EQ(csv.size(), 5u);  // header, round 0 (the initial network) and 3 rounds
  EXPECT_EQ(csv[0].rfind("round,episodes,samples,expert/debris_visited,", 0), 0u);
  EXPECT_EQ(csv[1].rfind("0,0,0,", 0), 0u);
  EXPECT_EQ(csv[4].rfind("3,6,", 0), 0u);
  // the exported policy predicts the undiscounted rewards to come and guides rl-mcts
  const auto pol = std::make_shared<const MlpPolicy>(MlpPolicy::load(dir + "/policy.kpol"));
  EXPECT_EQ(pol->info().value_target, "return");
  EXPECT_NO_THROW(pol->check_compatible(t.config(), "policy.kpol"));
  EXPECT_NO_THROW((void)make_rl_mcts(pol, t.config().mcts));
}

// The fit moves the policy toward the search: its agreement with the search's choices on the
// samples it was fitted to exceeds that of the untrained network (the first epoch's measure is
// taken while learning, the last one after 39 more passes).
TEST(ExpertIteration, TheFitLearnsTheSearchsChoices) {
  TrainConfig c = small();
  c.expert.rounds = 1;
  c.expert.episodes = 10;
  c.expert.epochs = 1;
  c.expert.minibatch = 8;
  c.expert.learning_rate = 3e-3;
  Trainer one(c, options(fresh_dir("fit1")));
  const double a1 = one.expert_round().agreement;
  c.expert.epochs = 40;
  Trainer many(c, options(fresh_dir("fit30")));
  const ExpertStats s = many.expert_round();
  EXPECT_GT(s.agreement, a1 + 0.1) << "1 epoch " << a1 << ", 40 epochs " << s.agreement << ", " << s.samples
                                   << " samples";
  EXPECT_GT(s.agreement, 0.8);
}

// One thread: bit-identical policies for a seed. Interrupted after round 1 and resumed, the run
// ends with the same policy as the uninterrupted one (the replay is in the checkpoint).
TEST(ExpertIteration, DeterministicAndResumesFromItsCheckpoint) {
  const std::string a = fresh_dir("a"), b = fresh_dir("b"), r = fresh_dir("resumed");
  {
    Trainer t(small(), options(a));
    (void)t.run();
  }
  {
    Trainer t(small(), options(b));
    (void)t.run();
  }
  EXPECT_EQ(read(a + "/policy.kpol"), read(b + "/policy.kpol"));
  {
    Trainer t(small(), options(r));
    t.on_expert_round = [](const ExpertStats& s) {
      if (s.round == 1) throw std::runtime_error("interrupted");
    };
    EXPECT_THROW((void)t.run(), std::runtime_error);
  }
  TrainOptions o = options(r);
  o.resume = true;
  Trainer t(TrainConfig{}, o);
  EXPECT_EQ(t.expert_rounds_done(), 1);
  (void)t.run();
  EXPECT_EQ(t.expert_rounds_done(), 3);
  EXPECT_EQ(read(a + "/policy.kpol"), read(r + "/policy.kpol"));
  // expert.csv alike but for the wall times (its last three columns)
  auto untimed = [](const std::string& text) {
    std::vector<std::string> out;
    for (const auto& l : lines(text)) {
      std::string x = l;
      for (int k = 0; k < 3; ++k) x = x.substr(0, x.rfind(','));
      out.push_back(x);
    }
    return out;
  };
  EXPECT_EQ(untimed(read(a + "/expert.csv")), untimed(read(r + "/expert.csv")));
}

// The replay is in the checkpoint's header, outside the payload's checksum: an edited replay is
// refused naming the checkpoint and what is wrong, not trusted.
TEST(ExpertIteration, AnEditedReplayInTheCheckpointIsRefused) {
  const std::string dir = fresh_dir("edited-replay");
  {
    Trainer t(small(), options(dir));
    t.on_expert_round = [](const ExpertStats& s) {
      if (s.round == 1) throw std::runtime_error("interrupted");
    };
    EXPECT_THROW((void)t.run(), std::runtime_error);
  }
  const std::string path = dir + "/checkpoint.kckpt";
  const std::string good = read(path);
  const std::string magic = good.substr(0, good.find('\n'));
  const auto [header, payload] = read_framed<CheckpointError>(path, magic, "checkpoint");
  ASSERT_FALSE(header.at("replay").empty());
  ASSERT_FALSE(header.at("replay")[0].empty());
  auto refused = [&](const nlohmann::json& h, const std::string& what) {
    write_framed(path, magic, h, payload);
    TrainOptions o = options(dir);
    o.resume = true;
    try {
      Trainer t(TrainConfig{}, o);
      ADD_FAILURE() << "accepted a checkpoint with " << what;
    } catch (const CheckpointError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("checkpoint.kckpt"), std::string::npos) << m;
      EXPECT_NE(m.find(what), std::string::npos) << m;
    }
  };
  nlohmann::json h = header;
  h["replay"][0][0]["a"][0] = 100000;
  refused(h, "replay action 100000 out of range");
  h = header;
  h["replay"][0][0]["v"][0].push_back(3);  // an odd-length (action, visits) list
  refused(h, "(action, visits) pairs");
  h = header;
  h["replay"][0][0]["v"].push_back(nlohmann::json::array());
  refused(h, "visits and actions differ in length");
  h = header;
  h["replay"][0][0]["v"][0][1] = -2;  // negative visits
  refused(h, "visits -2 out of range");
  // the unedited header is accepted again
  write_framed(path, magic, header, payload);
  TrainOptions o = options(dir);
  o.resume = true;
  Trainer t(TrainConfig{}, o);
  EXPECT_EQ(t.expert_rounds_done(), 1);
}

// Two threads search the same episodes as one (each episode has its own seeds).
TEST(ExpertIteration, SelfPlayIsIndependentOfTheThreadCount) {
  TrainConfig c = small();
  c.expert.rounds = 1;
  c.expert.eval_search = false;
  Trainer t1(c, options(fresh_dir("t1"), 1));
  Trainer t2(c, options(fresh_dir("t2"), 2));
  const ExpertStats s1 = t1.expert_round(), s2 = t2.expert_round();
  EXPECT_EQ(s1.samples, s2.samples);
  EXPECT_EQ(s1.expert_debris, s2.expert_debris);
}

// policy_play 1: after round 1 every self-play decision is the network's own; the search's
// visits remain the targets, and the run stays repeatable.
TEST(ExpertIteration, PolicyPlayRunsAndIsRepeatable) {
  TrainConfig c = small();
  c.expert.rounds = 2;
  c.expert.policy_play = 1.0;
  c.expert.eval_search = false;
  const std::string a = fresh_dir("pp-a"), b = fresh_dir("pp-b");
  std::vector<ExpertStats> sa;
  {
    Trainer t(c, options(a));
    t.on_expert_round = [&](const ExpertStats& s) { sa.push_back(s); };
    (void)t.run();
  }
  {
    Trainer t(c, options(b));
    (void)t.run();
  }
  ASSERT_EQ(sa.size(), 2u);
  EXPECT_GT(sa[1].samples, sa[0].samples);
  EXPECT_EQ(read(a + "/policy.kpol"), read(b + "/policy.kpol"));
}

TEST(ExpertIteration, ConfigurationIsValidatedAndRoundTrips) {
  TrainConfig c = small();
  c.expert.first_expert = "policy";
  c.expert.value_mix = 0.25;
  const TrainConfig back = train_config_from_toml(train_config_to_toml(c), "round trip");
  EXPECT_EQ(train_config_to_toml(back), train_config_to_toml(c));
  EXPECT_EQ(back.expert.first_expert, "policy");
  auto refused = [](const std::string& text, const std::string& word) {
    try {
      (void)train_config_from_toml(text, "bad.toml");
      return std::string("accepted");
    } catch (const ConfigError& e) {
      const std::string m = e.what();
      return m.find(word) != std::string::npos ? std::string() : m;
    }
  };
  EXPECT_EQ(refused("[expert]\nrounds = -1\n", "rounds"), "");
  EXPECT_EQ(refused("[expert]\nvalue_mix = 1.5\n", "value_mix"), "");
  EXPECT_EQ(refused("[expert]\npolicy_play = -0.1\n", "policy_play"), "");
  EXPECT_EQ(refused("[expert]\nfirst_expert = \"beam\"\n", "first_expert"), "");
  EXPECT_EQ(refused("[expert]\nepisodes_per_round = 3\n", "episodes_per_round"), "");
}
