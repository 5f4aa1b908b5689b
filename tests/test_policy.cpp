// Policy files and the RL planners (MODEL.md sections 8 and 9); the LibTorch side is tested in
// tests/learn.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <limits>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include "kessler/eval/evaluate.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/util/framed_file.hpp"
#include "test_policies.hpp"

using namespace kessler;
namespace fs = std::filesystem;

namespace {
std::shared_ptr<const Catalogue> catalogue() {
  static auto c = load_catalogue(Config{});
  return c;
}

// A policy of the paper's shape with seeded random weights and statistics.
MlpPolicy random_policy(const Config& c, bool norm_obs, std::uint64_t seed) {
  const Env e(c, catalogue());
  PolicyInfo info;
  info.obs_size = e.obs_size();
  info.n_actions = e.n_actions();
  info.hidden = 32;
  info.norm_obs = norm_obs;
  info.config_toml = config_to_toml(c, true);
  info.trained_steps = 1234;
  info.seed = seed;
  MlpPolicy p(info);
  kessler_test::randomize(p, seed, norm_obs);
  return p;
}

std::string temp_file(const std::string& name) {
  const auto dir = fs::temp_directory_path() / "kessler-test-policy";
  fs::create_directories(dir);
  return (dir / name).string();
}

std::string read(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}
void write(const std::string& p, const std::string& d) { std::ofstream(p, std::ios::binary) << d; }

std::string load_error(const std::string& path) {
  try {
    (void)MlpPolicy::load(path);
  } catch (const PolicyError& e) { return e.what(); }
  return "";
}
}  // namespace

TEST(Policy, HandComputedForwardPass) {
  // 2 inputs, 2 hidden tanh units, 1 layer, 2 actions: logits = W2 tanh(W1 x + b1) + b2.
  PolicyInfo info;
  info.obs_size = 2;
  info.n_actions = 2;
  info.hidden = 2;
  info.layers = 1;
  MlpPolicy p(info);
  p.policy_layers()[0].w << 1.0f, -2.0f, 0.5f, 0.25f;
  p.policy_layers()[0].b << 0.1f, -0.1f;
  p.policy_layers()[1].w << 1.0f, 1.0f, -1.0f, 2.0f;
  p.policy_layers()[1].b << 0.0f, 0.5f;
  const float x[2] = {0.3f, 0.2f};
  float out[2];
  p.logits(x, out);
  const double h0 = std::tanh(0.3 - 0.4 + 0.1), h1 = std::tanh(0.15 + 0.05 - 0.1);
  EXPECT_NEAR(out[0], h0 + h1, 1e-6);
  EXPECT_NEAR(out[1], -h0 + 2 * h1 + 0.5, 1e-6);
}

TEST(Policy, FileRoundTripIsExact) {
  const Config c;
  for (bool norm : {false, true}) {
    const MlpPolicy p = random_policy(c, norm, 3);
    const std::string path = temp_file(norm ? "norm.kpol" : "plain.kpol");
    p.save(path);
    EXPECT_FALSE(fs::exists(path + ".tmp"));
    const MlpPolicy q = MlpPolicy::load(path);
    EXPECT_EQ(q.info().trained_steps, 1234);
    EXPECT_EQ(q.info().norm_obs, norm);
    EXPECT_NO_THROW(q.check_compatible(c, path));
    Env e(c, catalogue());
    e.reset(5, 5);
    const auto obs = e.observation();
    std::vector<float> a(e.n_actions()), b(e.n_actions());
    p.logits(obs.data(), a.data());
    q.logits(obs.data(), b.data());
    EXPECT_EQ(a, b);
    EXPECT_EQ(p.value(obs.data()), q.value(obs.data()));
    // the loaded policy names its file by the FNV-1a 64 checksum of every byte read; computed here
    // byte by byte from the FNV specification (offset basis 0xcbf29ce484222325, prime 0x100000001b3;
    // Fowler, Noll, Vo, Eastlake: "The FNV Non-Cryptographic Hash Algorithm", IETF draft)
    std::ifstream in(path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::uint64_t h = 0xcbf29ce484222325ULL;
    for (unsigned char ch : bytes) {
      h ^= ch;
      h *= 0x100000001b3ULL;
    }
    EXPECT_EQ(q.file_fnv1a64(), h);
    EXPECT_EQ(p.file_fnv1a64(), 0U);  // not loaded from a file
  }
}

// Every set network ("set", "attn", "attn2": 5, 9 and 13 policy layers) saves and loads to the
// same logits; the attention layers change them (each network differs from the one with fewer
// attentions on the same leading weights).
TEST(Policy, SetNetworkFilesRoundTripAndEachAttentionCounts) {
  const Config c;
  const Env e(c, catalogue());
  Env env(c, catalogue());
  env.reset(5, 5);
  const auto obs = env.observation();
  std::vector<float> previous;
  for (const std::string net : {"set", "attn", "attn2"}) {
    PolicyInfo info;
    info.obs_size = e.obs_size();
    info.n_actions = e.n_actions();
    info.network = net;
    info.global_size = e.obs_global_size();
    info.per_debris = e.obs_per_debris_size();
    info.set_hidden = 8;
    info.hidden = 16;
    info.config_toml = config_to_toml(c, true);
    MlpPolicy p(info);
    ASSERT_EQ(p.policy_layers().size(), set_network_layers(net)) << net;
    kessler_test::randomize(p, 11);  // the leading layers draw the same weights in every network
    const std::string path = temp_file(net + ".kpol");
    p.save(path);
    const MlpPolicy q = MlpPolicy::load(path);
    EXPECT_EQ(q.info().network, net);
    std::vector<float> a(e.n_actions()), b(e.n_actions());
    p.logits(obs.data(), a.data());
    q.logits(obs.data(), b.data());
    EXPECT_EQ(a, b) << net;
    if (!previous.empty()) { EXPECT_NE(a, previous) << net << " computes what the network before it does"; }
    previous = a;
  }
}

TEST(Policy, CorruptTruncatedAndForeignFilesAreRejected) {
  const Config c;
  const std::string path = temp_file("good.kpol");
  random_policy(c, false, 4).save(path);
  const std::string data = read(path);

  EXPECT_NE(load_error(temp_file("missing.kpol")).find("cannot open"), std::string::npos);
  write(temp_file("trunc.kpol"), data.substr(0, data.size() - 100));
  EXPECT_NE(load_error(temp_file("trunc.kpol")).find("truncated"), std::string::npos);
  std::string flipped = data;
  flipped[data.size() - 50] ^= 0x5A;
  write(temp_file("flip.kpol"), flipped);
  const std::string e1 = load_error(temp_file("flip.kpol"));
  EXPECT_NE(e1.find("checksum"), std::string::npos) << e1;
  EXPECT_NE(e1.find("flip.kpol"), std::string::npos) << e1;
  write(temp_file("foreign.kpol"), "hello\nworld\n");
  EXPECT_NE(load_error(temp_file("foreign.kpol")).find("KESSLER-POLICY"), std::string::npos);
  write(temp_file("header.kpol"), data.substr(0, 40));
  EXPECT_NE(load_error(temp_file("header.kpol")).find("truncated header"), std::string::npos);
}

TEST(Policy, MismatchingConfigurationIsAClearError) {
  const Config c;
  const MlpPolicy p = random_policy(c, false, 5);
  Config other = c;
  other.hazard.probability = 0.5;
  try {
    p.check_compatible(other, "p.kpol");
    FAIL() << "expected a PolicyError";
  } catch (const PolicyError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("p.kpol"), std::string::npos) << m;
    EXPECT_NE(m.find("[hazard]"), std::string::npos) << m;
    EXPECT_NE(m.find("probability = 0.5"), std::string::npos) << m;
  }
  Config fewer = c;
  fewer.scenario.n_debris = 20;
  try {
    p.check_compatible(fewer, "p.kpol");
    FAIL() << "expected a PolicyError";
  } catch (const PolicyError& e) {
    EXPECT_NE(std::string(e.what()).find("observation size"), std::string::npos) << e.what();
  }
  // planner settings are not part of the mission model
  Config planners = c;
  planners.mcts.simulations = 1234;
  planners.beam.width = 3;
  EXPECT_NO_THROW(p.check_compatible(planners, "p.kpol"));
}

TEST(Policy, ObservationBlocksAreThePoliciesOwn) {
  // A policy trained with the lookahead block ([env] observe_lookahead) drives an environment of
  // the plain configuration: the planner observes with the policy's blocks, so its choices equal
  // the best valid logit over the observation with the lookahead; the other way round too.
  Config plain;
  plain.hazard.probability = 0.4;
  Config with = plain;
  with.env.observe_lookahead = true;
  for (const bool policy_looks : {true, false}) {
    const Config& trained = policy_looks ? with : plain;
    const Config& here = policy_looks ? plain : with;
    auto pol = std::make_shared<const MlpPolicy>(random_policy(trained, false, 9));
    EXPECT_EQ(pol->observation().lookahead, policy_looks);
    EXPECT_NO_THROW(pol->check_compatible(here, "p.kpol"));
    RlPlanner rl(pol, RlRole::all);
    Env e(here, catalogue()), ref(trained, catalogue());
    int decisions = 0;
    for (std::uint64_t s = 0; s < 12; ++s) {
      e.reset(s, s + 7);
      ref.reset(s, s + 7);
      while (!e.done()) {
        const auto obs = ref.observation();
        ASSERT_EQ(obs.size(), static_cast<std::size_t>(pol->info().obs_size));
        std::vector<float> lg(e.n_actions());
        pol->logits(obs.data(), lg.data());
        int best = -1;
        for (int a = 0; a < e.n_actions(); ++a)
          if (e.valid(a) && (best < 0 || lg[a] > lg[best])) best = a;
        ASSERT_EQ(rl.choose(e), best);
        (void)e.step(best);
        (void)ref.step(best);
        ++decisions;
      }
    }
    EXPECT_GT(decisions, 12);
    // the mission model itself must still match
    Config other = here;
    other.hazard.probability = 0.5;
    EXPECT_THROW(pol->check_compatible(other, "p.kpol"), PolicyError);
  }
}

TEST(RlPlanner, GreedyActionIsTheBestValidLogitAndRolesAreRespected) {
  Config c;
  c.hazard.probability = 0.6;  // many pending hazards
  auto pol = std::make_shared<const MlpPolicy>(random_policy(c, true, 6));
  RlPlanner all(pol, RlRole::all), seq(pol, RlRole::sequence), ca(pol, RlRole::ca);
  Env e(c, catalogue());
  int ca_decisions = 0;
  for (std::uint64_t s = 0; s < 30; ++s) {
    e.reset(s, s + 100);
    while (!e.done()) {
      const auto obs = e.observation();
      std::vector<float> lg(e.n_actions());
      pol->logits(obs.data(), lg.data());
      int best = -1;
      for (int a = 0; a < e.n_actions(); ++a)
        if (e.valid(a) && (best < 0 || lg[a] > lg[best])) best = a;
      EXPECT_EQ(all.choose(e), best);
      EXPECT_EQ(all.last_logits(), lg);  // what rl-rollout's fallback ranks by
      const int a_seq = seq.choose(e);
      EXPECT_TRUE(e.valid(a_seq));
      bool seq_option = false;
      for (int a = 0; a <= e.n_debris(); ++a) seq_option = seq_option || e.valid(a);
      if (seq_option) { EXPECT_LE(a_seq, e.n_debris()); }
      if (ca_decision_pending(e)) {
        ++ca_decisions;
        const int a_ca = ca.choose(e);
        EXPECT_GT(a_ca, e.n_debris());
        EXPECT_TRUE(e.valid(a_ca));
      }
      (void)e.step(best);
    }
  }
  EXPECT_GT(ca_decisions, 5);
}

TEST(RlPlanner, SamplingDrawsOnlyValidActionsAndIsSeeded) {
  const Config c;
  auto pol = std::make_shared<const MlpPolicy>(random_policy(c, false, 7));
  RlPlanner a(pol, RlRole::all, true), b(pol, RlRole::all, true);
  Env e(c, catalogue());
  e.reset(9, 9);
  a.begin_episode(42);
  b.begin_episode(42);
  std::set<int> seen;
  for (int k = 0; k < 2000; ++k) {
    const int x = a.choose(e);
    EXPECT_TRUE(e.valid(x));
    EXPECT_EQ(x, b.choose(e));
    seen.insert(x);
  }
  EXPECT_GT(seen.size(), 3u);  // random weights near zero: close to uniform over the valid actions
}

TEST(Eval, RlStrategiesNeedAPolicyAndRunWithOne) {
  const Config c;
  StrategyParams p;
  for (const auto& s : {"rl-rl", "rl-greedy", "greedy-rl"}) {
    try {
      (void)make_planner(s, p);
      FAIL() << s;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("--policy"), std::string::npos);
    }
  }
  p.policy = std::make_shared<const MlpPolicy>(random_policy(c, false, 8));
  p.policy_source = "test.kpol";
  EvalOptions opt;
  opt.progress = false;
  opt.params = p;
  const auto res = evaluate(c, {{"rl-rl", 3, 2}, {"rl-greedy", 3, 2}, {"greedy-rl", 3, 2}}, opt);
  ASSERT_EQ(res.size(), 18u);
  for (const auto& r : res) EXPECT_FALSE(r.reason.empty());
  // the same policy in another configuration is refused before any episode runs
  Config other = c;
  other.budget.dv_max_kms = 4.0;
  EXPECT_THROW((void)evaluate(other, {{"rl-rl", 1, 1}}, opt), PolicyError);
}

TEST(BundledPolicy, LoadsAndFitsThePaperPreset) {
  // models/paper-dagger.kpol is what kessler eval uses by default for the paper preset; paper.kpol
  // (the PPO policy before it) is kept and fits the same preset.
  for (const char* name : {"../models/paper-dagger.kpol", "../models/paper.kpol"}) {
    const std::string path = data_path(name);
    ASSERT_TRUE(fs::exists(path)) << path;
    const MlpPolicy p = MlpPolicy::load(path);
    EXPECT_EQ(p.info().observation_version, OBSERVATION_VERSION);
    EXPECT_NO_THROW(p.check_compatible(preset("paper"), path));
    EXPECT_THROW(p.check_compatible(preset("coplanar-depot"), path), PolicyError);
    // it plays valid actions through a whole test episode
    auto pol = std::make_shared<const MlpPolicy>(p);
    RlPlanner rl(pol, RlRole::all);
    Env e(preset("paper"), catalogue());
    e.reset(test_scenario_seed(0), test_hazard_seed(0, 0));
    while (!e.done()) {
      const int a = rl.choose(e);
      ASSERT_TRUE(e.valid(a));
      (void)e.step(a);
    }
    EXPECT_GT(e.visited_count(), 0) << path;
  }
}

// Header fields are outside the payload's checksum, and a diverged run writes a well-formed file of
// NaNs: an edited size is refused before anything is allocated, NaN weights when loading.
TEST(Policy, EditedHeaderSizesAndNonFiniteWeightsAreRefused) {
  const std::string src = data_path("../models/paper.kpol");
  std::string magic;
  {
    std::ifstream in(src);
    std::getline(in, magic);
  }
  auto [header, payload] = kessler::read_framed<PolicyError>(src, magic, "policy file");
  const auto dir = std::filesystem::temp_directory_path() / "kessler_policy_edit";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "edited.kpol").string();
  auto expect_refused = [&](const nlohmann::json& h, const std::string& p, const std::string& needle) {
    kessler::write_framed(path, magic, h, p);
    try {
      (void)MlpPolicy::load(path);
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const PolicyError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  };
  for (const auto& [key, value, needle] :
       {std::tuple<const char*, long long, const char*>{"hidden", 1LL << 30, "hidden"},
        {"layers", 1000, "layers"},
        {"hidden", 4096, "needs more than the payload"},
        {"obs_size", -5, "obs_size"},
        {"trained_steps", -1, "trained_steps"}}) {
    nlohmann::json h = header;
    h[key] = value;
    expect_refused(h, payload, needle);
  }
  std::string nan_payload = payload;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan_payload.data() + 4 * 100, &nan, sizeof nan);
  expect_refused(header, nan_payload, "non-finite weights");
  // the untouched frame still loads
  kessler::write_framed(path, magic, header, payload);
  EXPECT_NO_THROW((void)MlpPolicy::load(path));
  std::filesystem::remove_all(dir);
}
