// Masked PPO (MODEL.md section 9): the masked categorical, GAE, the loss, the trainer,
// checkpoints and the exported policy.
#include <gtest/gtest.h>

#include "kessler/util/framed_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "kessler/learn/trainer.hpp"
#include "kessler/eval/evaluate.hpp"
#include "kessler/plan/episode.hpp"
#include "kessler/util/rng.hpp"
#include "../test_paths.hpp"

using namespace kessler;
using namespace kessler::learn;
namespace fs = std::filesystem;

namespace {
std::string fresh_dir(const std::string& name) {
  const auto d = fs::temp_directory_path() / "kessler-test-learn" / name;
  fs::remove_all(d);
  fs::create_directories(d.parent_path());
  return d.string();
}

// A small, fast configuration: 3 synthetic debris, no hazards, a small network.
TrainConfig tiny() {
  TrainConfig c;
  c.scenario.source = "synthetic";
  c.scenario.n_debris = 3;
  c.hazard.probability = 0.0;
  c.ppo.hidden = 32;
  c.ppo.num_envs = 4;
  c.ppo.n_steps = 64;
  c.ppo.minibatch = 32;
  c.ppo.epochs = 2;
  c.ppo.eval_every = 0;
  c.ppo.checkpoint_every = 1;
  c.ppo.learning_rate = 1e-3;
  return c;
}

TrainOptions options(const std::string& dir, std::int64_t steps) {
  TrainOptions o;
  o.out_dir = dir;
  o.total_steps = steps;
  o.threads = 1;
  o.progress = false;
  o.seed = 11;
  return o;
}

std::string read(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}
}  // namespace

// ---- masked categorical ----
TEST(MaskedCategorical, UniformLogitsGiveLogOfValidCount) {
  const auto logits = torch::zeros({3, 6});
  const auto mask =
      torch::tensor({1, 1, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0, 0, 1, 0, 0}, torch::kBool).reshape({3, 6});
  const auto lp = masked_log_softmax(logits, mask);
  const auto h = masked_entropy(lp, mask);
  EXPECT_NEAR(h[0].item<double>(), std::log(2.0), 1e-6);
  EXPECT_NEAR(h[1].item<double>(), std::log(6.0), 1e-6);
  EXPECT_NEAR(h[2].item<double>(), 0.0, 1e-6);  // one valid action: no uncertainty
  // masked entries have probability exactly 0
  EXPECT_EQ(lp.exp()[0][3].item<float>(), 0.0f);
}

TEST(MaskedCategorical, GradientsStayFiniteWithMaskedEntries) {
  auto logits = torch::randn({4, 5}, torch::requires_grad());
  const auto mask = torch::tensor({1, 0, 1, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 0, 1, 0, 1, 0}, torch::kBool)
                        .reshape({4, 5});
  const auto lp = masked_log_softmax(logits, mask);
  const auto h = masked_entropy(lp, mask).sum();
  const auto chosen = lp.gather(1, torch::tensor({0, 4, 2, 3}, torch::kInt64).unsqueeze(1)).sum();
  (h + chosen).backward();
  EXPECT_TRUE(torch::isfinite(logits.grad()).all().item<bool>());
  EXPECT_TRUE(torch::isfinite(h).item<bool>());
  // masked logits receive no gradient
  EXPECT_EQ(logits.grad()[0][1].item<float>(), 0.0f);
}

TEST(MaskedCategorical, MaskedActionsAreNeverSampled) {
  // 100,000 draws from a masked row with large logits on the masked actions.
  const auto logits = torch::tensor({5.0f, 0.0f, 9.0f, -1.0f, 7.0f, 0.5f}).reshape({1, 6}).repeat({1000, 1});
  const auto mask = torch::tensor({0, 1, 0, 1, 0, 1}, torch::kBool).reshape({1, 6}).repeat({1000, 1});
  const auto probs = masked_log_softmax(logits, mask).exp();
  Rng rng(1);
  std::vector<int> counts(6, 0), out(1000);
  for (int k = 0; k < 100; ++k) {
    sample_actions(probs, rng, out.data());
    for (int a : out) ++counts[a];
  }
  EXPECT_EQ(counts[0] + counts[2] + counts[4], 0);
  // the valid ones follow softmax(0, -1, 0.5): a 5-sigma binomial check on each
  const double z = std::exp(0.0) + std::exp(-1.0) + std::exp(0.5);
  const double p[3] = {1 / z, std::exp(-1.0) / z, std::exp(0.5) / z};
  const int idx[3] = {1, 3, 5};
  for (int k = 0; k < 3; ++k) {
    const double sd = std::sqrt(1e5 * p[k] * (1 - p[k]));
    EXPECT_NEAR(counts[idx[k]], 1e5 * p[k], 5 * sd);
  }
}

// ---- GAE ----
TEST(Gae, HandComputedCaseWithTruncationAndTermination) {
  // One environment (duplicated in two columns to check the t*N+i layout), gamma 0.9, lambda 0.8.
  // Step 1 is truncated (bootstrapped from V(final) = 2.0), step 3 terminates, step 4 continues
  // (bootstrapped from V(next) = 0.7). By hand, backwards:
  //   t4: delta = 0.5 + 0.9*0.7 - 0.3 = 0.83             A4 = 0.83
  //   t3: delta = 1 - 0.2 = 0.8 (terminal)               A3 = 0.8
  //   t2: delta = 2 + 0.9*0.2 - 1.5 = 0.68               A2 = 0.68 + 0.72*0.8 = 1.256
  //   t1: delta = 0 + 0.9*2.0 - 1.0 = 0.8 (truncated)    A1 = 0.8
  //   t0: delta = 1 + 0.9*1.0 - 0.5 = 1.4                A0 = 1.4 + 0.72*0.8 = 1.976
  const int T = 5, N = 2;
  const float r1[T] = {1, 0, 2, 1, 0.5f}, v1[T] = {0.5f, 1.0f, 1.5f, 0.2f, 0.3f},
              nv1[T] = {1.0f, 2.0f, 0.2f, 99.0f, 0.7f};
  const std::uint8_t te1[T] = {0, 0, 0, 1, 0}, tr1[T] = {0, 1, 0, 0, 0};
  float r[T * N], v[T * N], nv[T * N], adv[T * N], ret[T * N];
  std::uint8_t te[T * N], tr[T * N];
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < N; ++i) {
      r[t * N + i] = r1[t];
      v[t * N + i] = v1[t];
      nv[t * N + i] = nv1[t];
      te[t * N + i] = te1[t];
      tr[t * N + i] = tr1[t];
    }
  compute_gae(T, N, r, v, nv, te, tr, 0.9, 0.8, adv, ret);
  const double want[T] = {1.976, 0.8, 1.256, 0.8, 0.83};
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < N; ++i) {
      EXPECT_NEAR(adv[t * N + i], want[t], 1e-5) << t;
      EXPECT_NEAR(ret[t * N + i], want[t] + v1[t], 1e-5) << t;
    }
}

TEST(Gae, LambdaOneIsTheDiscountedReturnMinusValue) {
  // Invariant: with lambda = 1 and no episode end, A_t + V_t = sum_k gamma^k r_{t+k} + gamma^(T-t) V_T.
  const int T = 6;
  float r[T], v[T], nv[T], adv[T], ret[T];
  std::uint8_t z[T] = {};
  Rng g(3);
  for (int t = 0; t < T; ++t) {
    r[t] = static_cast<float>(g.uniform(-1, 1));
    v[t] = static_cast<float>(g.uniform(-1, 1));
  }
  for (int t = 0; t < T; ++t) nv[t] = t + 1 < T ? v[t + 1] : 0.4f;
  compute_gae(T, 1, r, v, nv, z, z, 0.95, 1.0, adv, ret);
  for (int t = 0; t < T; ++t) {
    double G = 0, d = 1;
    for (int k = t; k < T; ++k) {
      G += d * r[k];
      d *= 0.95;
    }
    G += d * 0.4;
    EXPECT_NEAR(ret[t], G, 1e-5);
  }
}

// ---- loss ----
TEST(PpoLoss, MatchesAHandComputationOnAFixedBatch) {
  PpoConfig c;
  c.clip = 0.2;
  c.vf_coef = 0.5;
  c.ent_coef = 0.01;
  c.norm_adv = false;
  const std::vector<double> nl = {-1.0, -0.5, -2.0, -0.1}, ol = {-1.1, -0.9, -1.5, -0.1},
                            ad = {1.0, -2.0, 0.5, 3.0};
  const std::vector<double> nv = {0.2, 0.4, -0.3, 1.0}, rt = {0.5, 0.0, 0.0, 1.5}, en = {1.2, 0.8, 1.0, 0.3};
  auto T = [](const std::vector<double>& x) { return torch::tensor(std::vector<float>(x.begin(), x.end())); };
  const auto L = ppo_loss(T(nl), T(ol), T(ad), T(nv), T(rt), T(en), c);
  // By hand: ratio = exp(new - old); per sample max(-A ratio, -A clip(ratio, 0.8, 1.2)).
  double pg = 0, vl = 0, ent = 0, kl = 0, cf = 0;
  for (int k = 0; k < 4; ++k) {
    const double ratio = std::exp(nl[k] - ol[k]);
    const double clipped = std::min(1.2, std::max(0.8, ratio));
    pg += std::max(-ad[k] * ratio, -ad[k] * clipped) / 4;
    vl += (nv[k] - rt[k]) * (nv[k] - rt[k]) / 4;
    ent += en[k] / 4;
    kl += ((ratio - 1) - std::log(ratio)) / 4;
    cf += (std::abs(ratio - 1) > 0.2) / 4.0;
  }
  EXPECT_NEAR(L.policy.item<double>(), pg, 1e-6);
  EXPECT_NEAR(L.value.item<double>(), vl, 1e-6);
  EXPECT_NEAR(L.entropy.item<double>(), ent, 1e-6);
  EXPECT_NEAR(L.total.item<double>(), pg + 0.5 * vl - 0.01 * ent, 1e-6);
  EXPECT_NEAR(L.approx_kl, kl, 1e-6);
  EXPECT_NEAR(L.clipfrac, cf, 1e-12);
  EXPECT_NEAR(cf, 0.5,
              1e-12);  // samples 1 (ratio 1.49) and 2 (0.61) are clipped: the case exercises both sides
  // with advantage normalisation the advantages are standardised (unbiased std) first
  c.norm_adv = true;
  const auto L2 = ppo_loss(T(nl), T(ol), T(ad), T(nv), T(rt), T(en), c);
  double m = 0, s = 0;
  for (double a : ad) m += a / 4;
  for (double a : ad) s += (a - m) * (a - m) / 3;
  s = std::sqrt(s);
  double pg2 = 0;
  for (int k = 0; k < 4; ++k) {
    const double a = (ad[k] - m) / (s + 1e-8), ratio = std::exp(nl[k] - ol[k]);
    pg2 += std::max(-a * ratio, -a * std::min(1.2, std::max(0.8, ratio))) / 4;
  }
  EXPECT_NEAR(L2.policy.item<double>(), pg2, 1e-6);
}

TEST(RunningStat, MatchesTheBatchMeanAndVariance) {
  RunningStat rs;
  rs.init(2);
  rs.count = 0.0;  // exact statistics for the check
  std::vector<float> x;
  Rng g(5);
  for (int k = 0; k < 300; ++k) {
    x.push_back(static_cast<float>(g.normal() * 2 + 1));
    x.push_back(static_cast<float>(g.uniform()));
  }
  rs.update(x.data(), 100, 2);
  rs.update(x.data() + 200, 150, 2);
  rs.update(x.data() + 500, 50, 2);
  for (int j = 0; j < 2; ++j) {
    double m = 0, v = 0;
    for (int k = 0; k < 300; ++k) m += x[2 * k + j] / 300.0;
    for (int k = 0; k < 300; ++k) v += (x[2 * k + j] - m) * (x[2 * k + j] - m) / 300.0;
    EXPECT_NEAR(rs.mean[j], m, 1e-9);
    EXPECT_NEAR(rs.var[j], v, 1e-9);
  }
}

// ---- network export ----
TEST(Export, EigenInferenceMatchesTheTorchNetwork) {
  // Two implementations of the same forward pass (LibTorch and Eigen) must agree, for every
  // network; the set networks on a real observation layout (3 debris).
  TrainConfig c = tiny();
  for (const std::string net_name : {"mlp", "set", "attn", "attn2"}) {
    c.ppo.network = net_name;
    const PolicyInfo shape = network_shape(c);
    ActorCritic net(shape, true);
    {  // larger weights than the orthogonal init's 0.01 heads, so the comparison is not trivial
      torch::NoGradGuard ng;
      for (auto& p : net->parameters()) p.copy_(torch::randn_like(p) * 0.3);
    }
    MlpPolicy pol(shape);
    export_weights(net, pol);
    const auto x = torch::randn({3, shape.obs_size});
    torch::NoGradGuard ng;
    auto [logits, v] = net->forward(x);
    ASSERT_EQ(logits.size(1), shape.n_actions);
    for (int b = 0; b < 3; ++b) {
      const auto row = x[b].contiguous();
      std::vector<float> out(shape.n_actions);
      pol.logits(row.data_ptr<float>(), out.data());
      // float rounding relative to the logits (up to about 50 with these weights); the attention's
      // sharp softmax amplifies it, a second attention compounds it (2.5e-4 of a logit measured in the
      // sanitizer build), and LibTorch's thread split (which varies with the machine's load)
      // changes it from run to run
      const double tol = net_name == "attn2" ? 2e-3 : net_name == "attn" ? 2e-4 : 2e-5;
      for (int a = 0; a < shape.n_actions; ++a) {
        const float want = logits[b][a].item<float>();
        EXPECT_NEAR(out[a], want, tol * std::max(1.0f, std::abs(want))) << net_name << " " << a;
      }
      EXPECT_NEAR(pol.value(row.data_ptr<float>()), v[b].item<float>(), 2e-5) << net_name;
    }
  }
}

// import_weights inverts export_weights (every network): a second network filled from the policy
// exports to the same floats; a policy of another shape is refused, naming the layer.
TEST(Export, ImportIsTheInverseOfExport) {
  TrainConfig c = tiny();
  for (const std::string net_name : {"mlp", "set", "attn", "attn2"}) {
    c.ppo.network = net_name;
    const PolicyInfo shape = network_shape(c);
    ActorCritic a(shape, true), b(shape, false);
    {
      torch::NoGradGuard ng;
      for (auto& p : a->parameters()) p.copy_(torch::randn_like(p) * 0.3);
    }
    MlpPolicy pa(shape), pb(shape);
    export_weights(a, pa);
    import_weights(pa, b, "a.kpol");
    export_weights(b, pb);
    ASSERT_EQ(pa.policy_layers().size(), pb.policy_layers().size());
    for (std::size_t k = 0; k < pa.policy_layers().size(); ++k) {
      EXPECT_EQ(pa.policy_layers()[k].w, pb.policy_layers()[k].w) << net_name << " layer " << k;
      EXPECT_EQ(pa.policy_layers()[k].b, pb.policy_layers()[k].b) << net_name << " layer " << k;
    }
    for (std::size_t k = 0; k < pa.value_layers().size(); ++k)
      EXPECT_EQ(pa.value_layers()[k].w, pb.value_layers()[k].w) << net_name << " value " << k;
    TrainConfig wide = c;
    wide.ppo.hidden = 48;
    wide.ppo.set_hidden = 16;
    ActorCritic other(network_shape(wide), false);
    try {
      import_weights(pa, other, "a.kpol");
      ADD_FAILURE() << net_name << ": a policy of another shape was imported";
    } catch (const PolicyError& e) {
      EXPECT_NE(std::string(e.what()).find("a.kpol: "), std::string::npos) << e.what();
    }
  }
}

TEST(Export, SetNetworksAreEquivariantToDebrisOrder) {
  // Swapping two debris blocks of the observation swaps their Visit and CA logits and leaves the
  // Refuel logit unchanged; with attention too (softmax attention is permutation equivariant).
  TrainConfig c = tiny();
  for (const std::string net_name : {"set", "attn", "attn2"}) {
    c.ppo.network = net_name;
    const PolicyInfo shape = network_shape(c);
    ActorCritic net(shape, false);  // LibTorch's default init: the attention output is not zero
    torch::NoGradGuard ng;
    auto x = torch::randn({1, shape.obs_size});
    auto y = x.clone();
    const int G = shape.global_size, F = shape.per_debris, n = 3;
    y.narrow(1, G, F).copy_(x.narrow(1, G + 2 * F, F));
    y.narrow(1, G + 2 * F, F).copy_(x.narrow(1, G, F));
    const auto lx = net->policy_logits(x)[0], ly = net->policy_logits(y)[0];
    for (int k : {0, n + 1, 2 * n + 1}) {
      EXPECT_NEAR(lx[k].item<float>(), ly[k + 2].item<float>(), 1e-5) << net_name;
      EXPECT_NEAR(lx[k + 1].item<float>(), ly[k + 1].item<float>(), 1e-5) << net_name;
    }
    EXPECT_NEAR(lx[n].item<float>(), ly[n].item<float>(), 1e-5) << net_name;
    if (has_attention(net_name)) {  // and the attention changes the logits of a slot from the others'
      auto z = x.clone();
      z.narrow(1, G + 2 * F, F).add_(1.0);  // the third debris block only
      const auto lz = net->policy_logits(z)[0];
      EXPECT_GT(std::abs(lz[0].item<float>() - lx[0].item<float>()), 1e-6) << "slot 0 ignored slot 2";
    }
  }
}

namespace {
// The policy exported from a network of `shape` whose every weight is drawn from N(0, scale^2).
MlpPolicy random_exported(const PolicyInfo& shape, double scale) {
  ActorCritic net(shape, false);
  {
    torch::NoGradGuard ng;
    for (auto& p : net->parameters()) p.copy_(torch::randn_like(p) * scale);
  }
  MlpPolicy pol(shape);
  export_weights(net, pol);
  return pol;
}

// The Eigen logits of two policies agree (to float rounding) on every row of x.
void expect_same_logits(const MlpPolicy& want, const MlpPolicy& got, const torch::Tensor& x,
                        const std::string& what) {
  const int A = want.info().n_actions;
  for (int64_t b = 0; b < x.size(0); ++b) {
    const auto row = x[b].contiguous();
    std::vector<float> w(A), g(A);
    want.logits(row.data_ptr<float>(), w.data());
    got.logits(row.data_ptr<float>(), g.data());
    for (int k = 0; k < A; ++k) EXPECT_FLOAT_EQ(g[k], w[k]) << what << " " << k;
  }
}
}  // namespace

TEST(Export, SetPolicyStartsAnAttentionNetworkAsTheSamePolicy) {
  // import_weights of a "set" policy into an "attn" network (init_policy): the attention's output
  // is zeroed, so the Eigen logits of the two policies agree; an "attn" policy is refused by a
  // "set" network, naming both networks.
  TrainConfig c = tiny();
  c.ppo.network = "set";
  const PolicyInfo set_shape = network_shape(c);
  const MlpPolicy set_pol = random_exported(set_shape, 0.3);
  c.ppo.network = "attn";
  const PolicyInfo attn_shape = network_shape(c);
  ActorCritic attn_net(attn_shape, false);  // default init: a non-zero attention before the import
  import_weights(set_pol, attn_net, "set.kpol");
  MlpPolicy attn_pol(attn_shape);
  export_weights(attn_net, attn_pol);
  ASSERT_EQ(attn_pol.policy_layers().size(), 9u);
  expect_same_logits(set_pol, attn_pol, torch::randn({4, set_shape.obs_size}), "attn");
  ActorCritic back(set_shape, false);
  try {
    import_weights(attn_pol, back, "attn.kpol");
    ADD_FAILURE() << "an attn policy was imported into a set network";
  } catch (const PolicyError& e) {
    EXPECT_NE(std::string(e.what()).find("attn.kpol: its network is attn, this one's set"), std::string::npos)
        << e.what();
  }
}

// import_weights of a "set" or "attn" policy into an "attn2" network (init_policy): every attention
// the file lacks starts with a zero output, so the Eigen logits of the file and of the network
// agree; the second attention is live (the loss has a gradient on its zero output weights); an
// "attn2" policy is refused by an "attn" network, naming both networks.
TEST(Export, FewerAttentionsStartAnAttn2NetworkAsTheSamePolicy) {
  for (const std::string file_net : {"set", "attn"}) {
    TrainConfig c = tiny();
    c.ppo.network = file_net;
    const PolicyInfo file_shape = network_shape(c);
    const MlpPolicy file = random_exported(file_shape, 0.3);  // a non-zero attention
    c.ppo.network = "attn2";
    const PolicyInfo shape = network_shape(c);
    ActorCritic net(shape, false);  // non-zero attentions before the import
    import_weights(file, net, file_net + ".kpol");
    MlpPolicy pol(shape);
    export_weights(net, pol);
    ASSERT_EQ(pol.policy_layers().size(), 13u);
    const auto x = torch::randn({4, file_shape.obs_size});
    expect_same_logits(file, pol, x, file_net);
    net->zero_grad();
    net->policy_logits(x).pow(2).sum().backward();
    EXPECT_GT(net->ao2->weight.grad().abs().sum().item<float>(), 0.0f)
        << file_net << ": the second attention is dead";
  }
  TrainConfig c = tiny();
  c.ppo.network = "attn2";
  const PolicyInfo shape = network_shape(c);
  ActorCritic net(shape, true);
  MlpPolicy pol(shape);
  export_weights(net, pol);
  c.ppo.network = "attn";
  ActorCritic back(network_shape(c), false);
  try {
    import_weights(pol, back, "attn2.kpol");
    ADD_FAILURE() << "an attn2 policy was imported into an attn network";
  } catch (const PolicyError& e) {
    EXPECT_NE(std::string(e.what()).find("attn2.kpol: its network is attn2, this one's attn"),
              std::string::npos)
        << e.what();
  }
  c.ppo.network = "attn2";
  c.ppo.set_hidden *= 2;
  ActorCritic wide(network_shape(c), false);
  try {
    import_weights(pol, wide, "attn2.kpol");
    ADD_FAILURE() << "an attn2 policy was widened";
  } catch (const PolicyError& e) {
    EXPECT_NE(std::string(e.what()).find("attn2.kpol: an attn2 policy"), std::string::npos) << e.what();
  }
}

TEST(Export, NarrowerPolicyWidensIntoTheSamePolicy) {
  // import_weights into a larger set_hidden (function-preserving widening): the Eigen logits of
  // the widened network equal the file's (a second inference of the same function) on random
  // observations; the new units are live (the loss has a gradient on their zero outgoing weights);
  // a wider policy is refused by a narrower network, naming the file and both widths.
  for (const std::string net_name : {"set", "attn"}) {
    TrainConfig c = tiny();
    c.ppo.network = net_name;
    c.ppo.set_hidden = 8;
    const PolicyInfo narrow = network_shape(c);
    ActorCritic small(narrow, true);
    {
      torch::NoGradGuard ng;
      for (auto& p : small->parameters()) p.copy_(torch::randn_like(p) * 0.5);
    }
    MlpPolicy file(narrow);
    export_weights(small, file);
    c.ppo.set_hidden = 20;
    const PolicyInfo wide = network_shape(c);
    ActorCritic big(wide, true);
    import_weights(file, big, "narrow.kpol");
    MlpPolicy widened(wide);
    export_weights(big, widened);
    const auto x = torch::randn({6, narrow.obs_size});
    for (int b = 0; b < 6; ++b) {
      const auto row = x[b].contiguous();
      std::vector<float> want(narrow.n_actions), got(narrow.n_actions);
      file.logits(row.data_ptr<float>(), want.data());
      widened.logits(row.data_ptr<float>(), got.data());
      for (int k = 0; k < narrow.n_actions; ++k)
        EXPECT_NEAR(got[k], want[k], 1e-5f * std::max(1.0f, std::abs(want[k]))) << net_name << " " << k;
      EXPECT_FLOAT_EQ(widened.value(row.data_ptr<float>()), file.value(row.data_ptr<float>())) << net_name;
    }
    big->zero_grad();
    big->policy_logits(x).pow(2).sum().backward();
    const auto new_cols = big->s3->weight.grad().narrow(1, 8, 12);
    EXPECT_GT(new_cols.abs().sum().item<float>(), 0.0f) << net_name << ": the new units are dead";
    ActorCritic back(narrow, false);
    try {
      import_weights(widened, back, "wide.kpol");
      ADD_FAILURE() << net_name << ": a wider policy was imported into a narrower network";
    } catch (const PolicyError& e) {
      EXPECT_NE(std::string(e.what()).find("wide.kpol: its set_hidden is 20, this network's 8"),
                std::string::npos)
          << e.what();
    }
  }
}

// ---- trainer ----
TEST(Trainer, OneThreadRunsAreBitIdentical) {
  auto run = [](const std::string& dir) {
    Trainer t(tiny(), options(dir, 256));
    std::vector<double> losses;
    t.on_update = [&](const UpdateStats& s) {
      losses.push_back(s.policy_loss);
      losses.push_back(s.value_loss);
    };
    (void)t.run();
    return std::make_pair(losses, read(dir + "/policy.kpol"));
  };
  const auto a = run(fresh_dir("det-a")), b = run(fresh_dir("det-b"));
  EXPECT_EQ(a.first, b.first);
  EXPECT_EQ(a.second, b.second);
}

// [ppo] init_policy: a new run starts from the file's weights (its first exported policy, before
// any update, is that file's network); a file of another network or mission is refused by name.
TEST(Trainer, InitPolicyStartsFromTheFilesWeightsAndRefusesAnotherShape) {
  const std::string first = fresh_dir("init-first");
  {
    Trainer t(tiny(), options(first, 256));
    (void)t.run();
  }
  const std::string file = first + "/policy.kpol";
  const MlpPolicy src = MlpPolicy::load(file);
  TrainConfig c = tiny();
  c.ppo.init_policy = file;
  {
    Trainer t(c, options(fresh_dir("init-second"), 0));
    const MlpPolicy got = t.export_policy();
    for (std::size_t k = 0; k < src.policy_layers().size(); ++k)
      EXPECT_EQ(got.policy_layers()[k].w, src.policy_layers()[k].w) << "layer " << k;
    for (std::size_t k = 0; k < src.value_layers().size(); ++k)
      EXPECT_EQ(got.value_layers()[k].b, src.value_layers()[k].b) << "value " << k;
  }
  // and it trains on from there
  {
    Trainer t(c, options(fresh_dir("init-train"), 128));
    (void)t.run();
  }
  TrainConfig set = c;
  set.ppo.network = "set";
  try {
    Trainer t(set, options(fresh_dir("init-set"), 0));
    ADD_FAILURE() << "an MLP policy initialised a set network";
  } catch (const PolicyError& e) {
    EXPECT_NE(std::string(e.what()).find("its network is mlp, this run's set"), std::string::npos)
        << e.what();
  }
  TrainConfig more = c;
  more.scenario.n_debris = 4;
  EXPECT_THROW(Trainer(more, options(fresh_dir("init-n"), 0)), PolicyError);
  // the observation blocks: an evaluation may observe with the policy's, a training run may not
  TrainConfig looks = c;
  looks.env.observe_lookahead = true;
  try {
    Trainer t(looks, options(fresh_dir("init-lookahead"), 0));
    ADD_FAILURE() << "a policy without the lookahead block initialised a run with it";
  } catch (const PolicyError& e) {
    EXPECT_NE(std::string(e.what()).find("observe_lookahead = false; this run with true"), std::string::npos)
        << e.what();
  }
  TrainConfig missing = tiny();
  missing.ppo.init_policy = first + "/none.kpol";
  try {
    Trainer t(missing, options(fresh_dir("init-missing"), 0));
    ADD_FAILURE() << "a missing init policy was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("none.kpol"), std::string::npos) << e.what();
  }
}

// init_policy with a smaller set_hidden: a --steps 0 run (no cloning) writes the widened network as
// its policy.kpol, and that file computes the narrow policy's logits (the narrow file's Eigen
// inference is the reference); a larger set_hidden in the file is refused, naming both widths.
TEST(Trainer, StepsZeroRunWritesTheWidenedInitialPolicy) {
  TrainConfig c = tiny();
  c.ppo.network = "attn";
  c.ppo.set_hidden = 8;
  const std::string narrow_dir = fresh_dir("widen-narrow");
  {
    Trainer t(c, options(narrow_dir, 256));
    (void)t.run();
  }
  const MlpPolicy narrow = MlpPolicy::load(narrow_dir + "/policy.kpol");
  c.ppo.init_policy = narrow_dir + "/policy.kpol";
  c.ppo.set_hidden = 24;
  const std::string wide_dir = fresh_dir("widen-wide");
  {
    Trainer t(c, options(wide_dir, 0));
    (void)t.run();
  }
  const MlpPolicy wide = MlpPolicy::load(wide_dir + "/policy.kpol");
  EXPECT_EQ(wide.info().set_hidden, 24);
  Rng rng(5);
  std::vector<float> x(narrow.info().obs_size), want(narrow.info().n_actions), got(want.size());
  for (int s = 0; s < 5; ++s) {
    for (auto& v : x) v = static_cast<float>(rng.uniform() * 2.0 - 1.0);
    narrow.logits(x.data(), want.data());
    wide.logits(x.data(), got.data());
    for (std::size_t k = 0; k < want.size(); ++k)
      EXPECT_NEAR(got[k], want[k], 1e-5f * std::max(1.0f, std::abs(want[k]))) << k;
  }
  c.ppo.init_policy = wide_dir + "/policy.kpol";
  c.ppo.set_hidden = 8;
  try {
    Trainer t(c, options(fresh_dir("widen-back"), 0));
    ADD_FAILURE() << "a wider policy initialised a narrower network";
  } catch (const PolicyError& e) {
    EXPECT_NE(std::string(e.what()).find("its set_hidden is 24, this run's 8"), std::string::npos)
        << e.what();
  }
}

TEST(Trainer, WritesProgressWithTheStableMetricNames) {
  const std::string dir = fresh_dir("progress");
  TrainConfig c = tiny();
  c.ppo.eval_every = 2;
  c.ppo.eval_cases = 3;
  Trainer t(c, options(dir, 256));
  const auto s = t.run();
  EXPECT_EQ(s.steps, 256);
  EXPECT_EQ(s.updates, 4);
  const std::string csv = read(dir + "/progress.csv");
  for (const char* k :
       {"global_step", "charts/episodic_return", "charts/debris_visited", "losses/policy_loss",
        "losses/value_loss", "losses/entropy", "losses/approx_kl", "losses/clipfrac", "charts/SPS"})
    EXPECT_NE(csv.find(k), std::string::npos) << k;
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5);  // header + 4 updates
  const std::string val = read(dir + "/validation.csv");
  EXPECT_EQ(std::count(val.begin(), val.end(), '\n'), 3);  // header + updates 2 and 4
  EXPECT_TRUE(fs::exists(dir + "/config.toml"));
  EXPECT_NO_THROW(MlpPolicy::load(dir + "/policy.kpol").check_compatible(c, "policy.kpol"));
  EXPECT_FALSE(fs::exists(dir + "/policies"));  // keep_policies is off by default
}

// [ppo] keep_policies: every checkpoint's policy stays in policies/ under its step; the last is
// policy.kpol itself, byte for byte, and an earlier one is another network.
TEST(Trainer, KeepPoliciesKeepsEachCheckpointsPolicyUnderItsStep) {
  const std::string dir = fresh_dir("keep");
  TrainConfig c = tiny();
  c.ppo.checkpoint_every = 2;
  c.ppo.keep_policies = true;
  Trainer t(c, options(dir, 256));
  (void)t.run();  // 4 updates of 64 steps: checkpoints after updates 2 and 4
  std::vector<std::string> kept;
  for (const auto& e : fs::directory_iterator(dir + "/policies"))
    kept.push_back(e.path().filename().string());
  std::sort(kept.begin(), kept.end());
  EXPECT_EQ(kept, (std::vector<std::string>{"policy-128.kpol", "policy-256.kpol"}));
  EXPECT_EQ(read(dir + "/policies/policy-256.kpol"), read(dir + "/policy.kpol"));
  const MlpPolicy first = MlpPolicy::load(dir + "/policies/policy-128.kpol");
  EXPECT_EQ(first.info().trained_steps, 128);
  EXPECT_NE(read(dir + "/policies/policy-128.kpol"), read(dir + "/policy.kpol"));
}

// keep_policies only writes more files: a resume may turn it on in the run's config.toml. Any other
// edit of that file is refused, naming the key that changed.
TEST(Checkpoint, ResumeMayTurnOnKeepPoliciesAndNamesAnyOtherChange) {
  const std::string dir = fresh_dir("keep-resume");
  TrainConfig c = tiny();
  c.ppo.checkpoint_every = 2;
  Trainer a(c, options(dir, 128));
  (void)a.run();
  EXPECT_FALSE(fs::exists(dir + "/policies"));
  const std::string cfg = dir + "/config.toml";
  const std::string as_run = read(cfg);
  auto write_config = [&](const TrainConfig& x) {
    std::ofstream(cfg, std::ios::trunc) << train_config_to_toml(x);
  };
  TrainOptions o = options(dir, 256);
  o.resume = true;

  // another learning rate: refused before anything is written, the key named
  TrainConfig edited = load_train_config(cfg);
  edited.ppo.learning_rate *= 2;
  write_config(edited);
  try {
    Trainer t(TrainConfig{}, o);
    ADD_FAILURE() << "resumed with another learning rate";
  } catch (const CheckpointError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("another configuration"), std::string::npos) << m;
    EXPECT_NE(m.find("[ppo]"), std::string::npos) << m;
    EXPECT_NE(m.find("learning_rate"), std::string::npos) << m;
  }

  // keep_policies turned on: the run goes on and keeps the checkpoints written from now on
  std::ofstream(cfg, std::ios::trunc) << as_run;
  TrainConfig keep = load_train_config(cfg);
  keep.ppo.keep_policies = true;
  write_config(keep);
  Trainer b(TrainConfig{}, o);
  EXPECT_EQ(b.global_step(), 128);
  (void)b.run();
  EXPECT_EQ(b.global_step(), 256);
  EXPECT_FALSE(fs::exists(dir + "/policies/policy-128.kpol"));  // written before the key was on
  EXPECT_EQ(read(dir + "/policies/policy-256.kpol"), read(dir + "/policy.kpol"));
}

// The output keys decide only which files a run writes and what it validates. Two runs that
// differ only in them, each resumed with them changed again, train the same network byte for
// byte, and each validates and keeps policies on its own schedule (tiny(): 64 steps an update).
TEST(Checkpoint, ResumeMayChangeTheOutputKeysAndTrainsTheSame) {
  PpoConfig probe;
  std::vector<std::string> names;
  for (const auto& f : ppo_fields(probe)) names.push_back(f.key);
  for (const auto& k : ppo_output_keys())
    EXPECT_NE(std::find(names.begin(), names.end(), k), names.end()) << k << " is not a [ppo] key";

  struct Keys {
    int checkpoint_every, eval_every, eval_cases;
    bool keep_policies;
  };
  auto run = [](const std::string& dir, Keys first, Keys second) {
    TrainConfig c = tiny();
    c.ppo.checkpoint_every = first.checkpoint_every;
    c.ppo.eval_every = first.eval_every;
    c.ppo.eval_cases = first.eval_cases;
    c.ppo.keep_policies = first.keep_policies;
    Trainer a(c, options(dir, 256));
    (void)a.run();
    const std::string cfg = dir + "/config.toml";
    TrainConfig edited = load_train_config(cfg);
    edited.ppo.checkpoint_every = second.checkpoint_every;
    edited.ppo.eval_every = second.eval_every;
    edited.ppo.eval_cases = second.eval_cases;
    edited.ppo.keep_policies = second.keep_policies;
    std::ofstream(cfg, std::ios::trunc) << train_config_to_toml(edited);
    TrainOptions o = options(dir, 512);
    o.resume = true;
    Trainer b(TrainConfig{}, o);  // accepted: only output keys differ from the checkpoint's
    EXPECT_EQ(b.global_step(), 256);
    (void)b.run();
    EXPECT_EQ(b.global_step(), 512);
    return read(dir + "/policy.kpol");
  };
  const std::string da = fresh_dir("output-keys-a"), db = fresh_dir("output-keys-b");
  const std::string a = run(da, {4, 0, 2, false}, {4, 0, 2, false});
  const std::string b = run(db, {1, 1, 2, true}, {3, 2, 5, false});
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  // b validated after updates 1-4 and then 6 and 8 (header + 6 rows), and kept the policies of
  // its first part only
  const std::string v = read(db + "/validation.csv");
  EXPECT_EQ(std::count(v.begin(), v.end(), '\n'), 7) << v;
  EXPECT_TRUE(fs::exists(db + "/policies/policy-256.kpol"));
  EXPECT_FALSE(fs::exists(db + "/policies/policy-384.kpol"));
  EXPECT_FALSE(fs::exists(da + "/policies"));
}

TEST(Checkpoint, RoundTripResumeAndRefusals) {
  const std::string dir = fresh_dir("ckpt");
  Trainer a(tiny(), options(dir, 128));
  (void)a.run();
  ASSERT_EQ(a.global_step(), 128);
  const MlpPolicy pa = a.export_policy();

  // resume: the step count and the network come back; identical actions after reload
  TrainOptions o = options(dir, 192);
  o.resume = true;
  Trainer b(TrainConfig{}, o);  // the run's config.toml is used
  EXPECT_EQ(b.global_step(), 128);
  EXPECT_EQ(b.updates(), 2);
  const MlpPolicy pb = b.export_policy();
  Env env(tiny());
  RlPlanner ra(std::make_shared<const MlpPolicy>(pa), RlRole::all),
      rb(std::make_shared<const MlpPolicy>(pb), RlRole::all);
  for (std::uint64_t s = 0; s < 10; ++s) {
    env.reset(s, s);
    while (!env.done()) {
      const int x = ra.choose(env);
      EXPECT_EQ(x, rb.choose(env));
      (void)env.step(x);
    }
  }
  (void)b.run();
  EXPECT_EQ(b.global_step(), 192);
  const std::string csv = read(dir + "/progress.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4);  // header + updates 1, 2 (restored) and 3
  EXPECT_FALSE(fs::exists(dir + "/checkpoint.kckpt.tmp"));

  // a new run into a folder that holds one, and a resume without a checkpoint, are refused
  EXPECT_THROW(Trainer(tiny(), options(dir, 64)), CheckpointError);
  TrainOptions none = options(fresh_dir("empty"), 64);
  none.resume = true;
  EXPECT_THROW(Trainer(tiny(), none), CheckpointError);

  // corrupt checkpoints: truncated, a flipped payload byte, a foreign file
  const std::string good = read(dir + "/checkpoint.kckpt");
  auto expect_refused = [&](const std::string& data, const std::string& what) {
    std::ofstream(dir + "/checkpoint.kckpt", std::ios::binary | std::ios::trunc) << data;
    try {
      Trainer t(TrainConfig{}, o);
      ADD_FAILURE() << "accepted a " << what << " checkpoint";
    } catch (const CheckpointError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("checkpoint.kckpt"), std::string::npos) << m;
      EXPECT_NE(m.find(what), std::string::npos) << m;
    }
  };
  expect_refused(good.substr(0, good.size() / 2), "truncated");
  std::string flipped = good;
  flipped[good.size() - 1000] ^= 0x21;
  expect_refused(flipped, "checksum");
  expect_refused("not a checkpoint\n", "first line");

  // header fields are outside the payload's checksum: edited counters are refused, not trusted
  const std::string magic = good.substr(0, good.find('\n'));
  std::ofstream(dir + "/checkpoint.kckpt", std::ios::binary | std::ios::trunc) << good;
  auto [header, payload] =
      kessler::read_framed<CheckpointError>(dir + "/checkpoint.kckpt", magic, "checkpoint");
  for (const auto& [key, value] :
       {std::pair<const char*, long long>{"global_step", 500000}, {"update", 400000}, {"update", -1}}) {
    nlohmann::json h = header;
    h[key] = value;
    kessler::write_framed(dir + "/checkpoint.kckpt", magic, h, payload);
    std::ifstream in(dir + "/checkpoint.kckpt", std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    expect_refused(ss.str(), "header");
  }
  nlohmann::json h = header;
  h["obs_count"] = -3.0;
  kessler::write_framed(dir + "/checkpoint.kckpt", magic, h, payload);
  {
    std::ifstream in(dir + "/checkpoint.kckpt", std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    expect_refused(ss.str(), "observation statistics");
  }
}

TEST(Learning, ReachesTheKnownOptimumOfASmallDeterministicScenario) {
  // One fixed scenario (train_seeds = 1, no hazards) of 4 debris; its optimal return is found by
  // exhaustive search over action sequences. PPO must reach it with the greedy policy.
  TrainConfig c = tiny();
  c.scenario.n_debris = 4;
  c.synthetic.raan_spread_deg = 2.0;  // a tight cloud: several debris are reachable, and the order matters
  c.ppo.train_seeds = 1;
  c.ppo.num_envs = 8;
  c.ppo.n_steps = 256;
  c.ppo.minibatch = 64;
  c.ppo.epochs = 4;
  c.ppo.hidden = 64;
  c.ppo.learning_rate = 1e-3;
  c.ppo.ent_coef = 0.0;
  Env env(c);
  env.set_recording(false);
  // the trainer's environments reset scenario seed 0 (seeds wrap modulo 1)
  env.reset(0, 0);
  std::function<double(const Env&)> best = [&](const Env& e) {
    double b = -1e9;
    for (int a = 0; a < e.n_actions(); ++a) {
      if (!e.valid(a)) continue;
      Env x = e;
      const auto r = x.step(a);
      b = std::max(b, r.reward + (x.done() ? 0.0 : best(x)));
    }
    return b;
  };
  const double optimum = best(env);
  // a uniformly random valid policy does worse on average, so the test can fail
  RandomPlanner rnd;
  double rnd_mean = 0.0;
  for (int k = 0; k < 400; ++k) {
    Env x = env;
    rnd.begin_episode(k);
    double ret = 0.0;
    while (!x.done()) ret += x.step(rnd.choose(x)).reward;
    rnd_mean += ret / 400;
  }
  ASSERT_LT(rnd_mean, optimum - 0.5);

  Trainer t(c, options(fresh_dir("learn"), 40000));
  (void)t.run();
  auto pol = std::make_shared<const MlpPolicy>(t.export_policy());
  RlPlanner greedy(pol, RlRole::all);
  Env x = env;
  double ret = 0.0;
  while (!x.done()) ret += x.step(greedy.choose(x)).reward;
  std::printf("optimum return %.1f, random policy %.2f, PPO greedy policy %.1f\n", optimum, rnd_mean, ret);
  EXPECT_EQ(ret, optimum) << "random policy mean " << rnd_mean;
}

// The cloning tests' set-up: 6 synthetic debris in nearby planes, hazards on, a set network.
TrainConfig cloning_config() {
  TrainConfig c = tiny();
  c.scenario.n_debris = 6;
  c.synthetic.raan_spread_deg = 2.0;
  c.hazard.probability = 0.3;
  c.ppo.network = "set";
  return c;
}

TEST(Cloning, TheClonedPolicyActsLikeGreedyOnNewScenarios) {
  // Behaviour cloning of greedy-greedy: on scenarios it was not trained on, the cloned policy's
  // most likely action is the greedy action in most states (before cloning it is at chance level).
  TrainConfig c = cloning_config();
  c.ppo.bc_episodes = 400;
  c.ppo.bc_epochs = 30;
  c.ppo.minibatch = 64;
  Trainer t(c, options(fresh_dir("clone"), 64));
  auto agreement = [&] {
    RlPlanner rl(std::make_shared<const MlpPolicy>(t.export_policy()), RlRole::all);
    Mode greedy("greedy-greedy", std::make_unique<GreedySequence>(), std::make_unique<GreedyCA>());
    Env e(c);
    int same = 0, total = 0;
    for (std::uint64_t s = 500000; s < 500100; ++s) {
      e.reset(s, s);
      while (!e.done()) {
        const int g = greedy.choose(e);
        same += rl.choose(e) == g;
        ++total;
        (void)e.step(g);
      }
    }
    return static_cast<double>(same) / total;
  };
  const double before = agreement();
  const auto cs = t.clone_teacher();
  EXPECT_GT(cs.samples, 1000);
  const double after = agreement();
  std::printf("greedy agreement before cloning %.2f, after %.2f (training accuracy %.2f)\n", before, after,
              cs.accuracy);
  EXPECT_LT(before, 0.6);
  EXPECT_GT(after, 0.8);
}

namespace {
// The mean visits of `planner` on the first `episodes` cloning demonstrations' own seeds: the
// cloning stream of the run seed (options' default), episode k's training scenario raw %
// train_seeds and its default hazard seed, as Trainer::clone_teacher draws them.
double demonstration_visits(const TrainConfig& c, std::unique_ptr<Planner> planner, int episodes) {
  Env env(c);
  const std::uint64_t base = derive_seed(options("", 0).seed, Stream::cloning);
  double visited = 0.0;
  for (int k = 0; k < episodes; ++k) {
    const std::uint64_t raw = base + static_cast<std::uint64_t>(k);
    env.reset(raw % static_cast<std::uint64_t>(c.ppo.train_seeds), Env::default_hazard_seed(raw));
    (void)play_episode(env, *planner, raw, {});
    visited += env.visited_count();
  }
  return visited / episodes;
}

// cloning_config with 12 debris, `episodes` demonstrations of `teacher` and one epoch.
TrainConfig teacher_config(const std::string& teacher, int episodes) {
  TrainConfig c = cloning_config();
  c.scenario.n_debris = 12;
  c.ppo.bc_episodes = episodes;
  c.ppo.bc_epochs = 1;
  c.ppo.bc_teacher = teacher;
  return c;
}
}  // namespace

TEST(Cloning, TheTeacherPlansWithTheConfigurationsSearchTables) {
  // bc_teacher "beam" and "mcts" plan with the training configuration's [beam] / [mcts] tables, not
  // the planners' defaults. Reference: the same planner built from those tables and played here on
  // the demonstrations' own seeds (the cloning stream of the run seed, episode k's training
  // scenario raw % train_seeds, its default hazard seed); a teacher with the default tables
  // visits a different number of debris on them, so the check tells the two apart.
  auto replay = [](const TrainConfig& c, const std::string& strategy, int episodes) {
    return demonstration_visits(c, make_planner(strategy, search_params(c)), episodes);
  };
  for (const std::string teacher : {"beam", "mcts"}) {
    TrainConfig c = teacher_config(teacher, 12);
    const TrainConfig defaults = c;
    c.beam.width = 1;
    c.beam.depth = 1;
    c.beam.completion = "none";
    c.mcts.simulations = 4;
    c.mcts.rollout_depth = 1;
    Trainer t(c, options(fresh_dir("teacher-" + teacher), 0));
    const double flown = t.clone_teacher().demo_debris;
    EXPECT_DOUBLE_EQ(flown, replay(c, teacher, c.ppo.bc_episodes)) << teacher;
    EXPECT_NE(flown, replay(defaults, teacher, c.ppo.bc_episodes)) << teacher;
  }
}

TEST(Cloning, TheRlBeamAndRlLookaheadTeachersSearchTheInitialPolicysCompletions) {
  // bc_teacher "rl-beam" and "rl-lookahead" clone those planners over [ppo] init_policy's completions
  // (one step of policy iteration). Without init_policy the run is refused naming the key.
  // Reference: the planner built here from the same policy file and played on the demonstrations'
  // own seeds, as above.
  for (const std::string teacher : {"rl-beam", "rl-lookahead"}) {
    TrainConfig c = teacher_config(teacher, 6);
    try {
      Trainer refused(c, options(fresh_dir(teacher + "-refused"), 0));
      FAIL() << "bc_teacher = " << teacher << " without init_policy was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("init_policy"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(teacher), std::string::npos) << e.what();
    }
    TrainConfig first = c;  // a policy to start from: the untrained network of this configuration
    first.ppo.bc_episodes = 0;
    const std::string dir0 = fresh_dir(teacher + "-initial");
    fs::create_directories(dir0);
    Trainer(first, options(dir0, 0)).export_policy().save(dir0 + "/initial.kpol");
    c.ppo.init_policy = dir0 + "/initial.kpol";
    c.beam.rl_width = 20;
    c.lookahead.depth = 3;
    Trainer t(c, options(fresh_dir(teacher + "-teacher"), 0));
    const double flown = t.clone_teacher().demo_debris;
    StrategyParams params = search_params(c);
    params.policy = std::make_shared<const MlpPolicy>(MlpPolicy::load(c.ppo.init_policy));
    const double visited = demonstration_visits(c, make_planner(teacher, params), c.ppo.bc_episodes);
    EXPECT_DOUBLE_EQ(flown, visited) << teacher;
    const double reactive = demonstration_visits(c, make_planner("rl-rl", params), c.ppo.bc_episodes);
    if (teacher == "rl-beam")
      EXPECT_GT(visited, reactive) << "the search should improve on the untrained policy";
    else  // an untrained value network need not help; the teacher must still differ from rl-rl
      EXPECT_NE(visited, reactive) << "rl-lookahead flew the untrained policy's missions";
  }
}

TEST(Cloning, SoftTargetsAreTheSoftmaxOfTheCompletionValues) {
  // [ppo] bc_temperature > 0: the policy's target at a state is softmax(q / T) over the actions
  // that completion_values scores (the rollout algorithm's values), one-hot on the teacher's label
  // at a pending detour. Checked here from the values: it sums to 1, is zero on unscored actions
  // and the ratio of two actions' weights is exp((q_a - q_b) / T). A network cloned on them, on
  // new scenarios, loses less than half the visits per decision (against the best value) that it
  // lost before (0.83 -> 0.31 here; hard labels of the same teacher reach 0.41).
  TrainConfig c = cloning_config();
  const double T = 0.5;
  Env env(c);
  Mode greedy("greedy-greedy", std::make_unique<GreedySequence>(), std::make_unique<GreedyCA>());
  std::vector<double> q;
  std::vector<float> w(env.n_actions());
  int checked = 0, detours = 0;
  for (std::uint64_t s = 700000; s < 700020; ++s) {
    env.reset(s, s);
    while (!env.done()) {
      const int label = greedy.choose(env);
      soft_cloning_target(env, nullptr, T, label, q, w.data());
      double sum = 0.0;
      for (float x : w) sum += x;
      EXPECT_NEAR(sum, 1.0, 1e-5);
      if (ca_decision_pending(env)) {
        EXPECT_EQ(w[label], 1.0f);
        ++detours;
      } else {
        int first = -1;
        for (int a = 0; a < env.n_actions(); ++a) {
          if (!std::isfinite(q[a])) {
            EXPECT_EQ(w[a], 0.0f) << "action " << a;
            continue;
          }
          if (first < 0) first = a;
          EXPECT_NEAR(w[a] / w[first], std::exp((q[a] - q[first]) / T),
                      1e-4 * std::exp((q[a] - q[first]) / T));
          ++checked;
        }
      }
      (void)env.step(label);
    }
  }
  EXPECT_GT(checked, 100);
  EXPECT_GT(detours, 0) << "no pending detour met: the one-hot case went untested";

  c.scenario.n_debris = 12;  // enough debris that the values seldom all tie
  c.ppo.set_hidden = 16;
  c.ppo.bc_episodes = 150;
  c.ppo.bc_epochs = 20;
  c.ppo.minibatch = 64;
  c.ppo.bc_teacher = "beam";
  c.ppo.bc_temperature = 0.25;
  auto regret = [&](const Trainer& t) {  // visits the network's picks lose against the best value
    RlPlanner rl(std::make_shared<const MlpPolicy>(t.export_policy()), RlRole::all);
    Env e(c);
    double lost = 0.0;
    int total = 0;
    for (std::uint64_t s = 500000; s < 500040; ++s) {
      e.reset(s, s);
      while (!e.done()) {
        const int a = rl.choose(e);
        if (!ca_decision_pending(e)) {
          completion_values(e, nullptr, q);
          const double top = *std::max_element(q.begin(), q.end());
          if (std::isfinite(top)) {  // something is affordable; an unaffordable pick ends the mission here
            lost += std::isfinite(q[a]) ? top - q[a] : top - e.visited_count();
            ++total;
          }
        }
        (void)e.step(greedy.choose(e));
      }
    }
    return lost / std::max(1, total);
  };
  auto train = [&](const std::string& dir, int threads) {
    TrainOptions o = options(dir, 0);
    o.threads = threads;
    Trainer t(c, o);
    const double before = regret(t);
    (void)t.run();
    const double after = regret(t);
    EXPECT_LT(after, 0.5 * before) << "before " << before;
    std::printf("soft-target cloning: regret %.3f visits per decision before, %.3f after\n", before, after);
    return t.weights_checksum();
  };
  // bit-identical on one thread (the fit's sums are not, in general, across intra-op thread counts)
  EXPECT_EQ(train(fresh_dir("soft-1"), 1), train(fresh_dir("soft-2"), 1));
}

// The prior tests' setup: the bundled paper-dagger.kpol, its rl-rl planner and a paper environment.
struct PaperPrior {
  std::shared_ptr<const MlpPolicy> policy = std::make_shared<const MlpPolicy>(
      MlpPolicy::load(kessler_test::data_path("../models/paper-dagger.kpol")));
  RlPlanner rl{policy, RlRole::all};
  Env env{preset("paper")};
  std::vector<double> q;  // the completion values' scratch
  int A = env.n_actions();
};

TEST(Cloning, PriorTargetsKeepTheInitialPolicysPreferenceWhereTheValuesTie) {
  // [ppo] bc_prior: the target is pi(a) exp(q(a) / T) normalised over the valued actions (MPO's
  // KL-regularised improvement step, Abdolmaleki et al. 2018). Checked against two references on
  // the bundled paper-dagger.kpol over 20 paper scenarios: (1) at a huge T the target is the
  // policy's own distribution over those actions, and its argmax is the action rl-rl plays (a
  // second route: RlPlanner) wherever that action is valued; (2) at a tiny T it lies on the
  // best-valued actions only, shared among ties in the ratio of (1); (3) at T = 0.5 each ratio is
  // (1)'s ratio times exp((q_a - q_b) / T); (4) at a pending detour it is the policy's own
  // distribution over the valid actions (the completions value no detour), whose argmax is rl-rl's
  // detour.
  PaperPrior f;
  auto& [policy, rl, env, q, A] = f;
  std::vector<float> flat(A), sharp(A), mid(A);
  int argmax_checked = 0, ties = 0, states = 0, detours = 0;
  for (std::uint64_t s = 2100000; s < 2100020; ++s) {
    env.reset(s, Env::default_hazard_seed(s));
    while (!env.done()) {
      const int played = rl.choose(env);
      if (ca_decision_pending(env)) {  // the prior's own distribution over the valid actions
        ASSERT_TRUE(soft_cloning_target(env, policy.get(), 0.5, -1, q, mid.data(), policy.get()));
        EXPECT_EQ(std::max_element(mid.begin(), mid.end()) - mid.begin(), played) << "seed " << s;
        for (int a = 0; a < A; ++a)
          if (!env.action_mask()[a]) { EXPECT_EQ(mid[a], 0.0f) << "invalid action " << a; }
        ++detours;
      } else if (soft_cloning_target(env, policy.get(), 1e6, -1, q, flat.data(), policy.get())) {
        (void)soft_cloning_target(env, policy.get(), 1e-3, -1, q, sharp.data(), policy.get());
        (void)soft_cloning_target(env, policy.get(), 0.5, -1, q, mid.data(), policy.get());
        ++states;
        const double top = *std::max_element(q.begin(), q.end());
        if (std::isfinite(q[played])) {
          EXPECT_EQ(std::max_element(flat.begin(), flat.end()) - flat.begin(), played) << "seed " << s;
          ++argmax_checked;
        }
        int first_best = -1, first = -1, best_count = 0;
        double sum = 0.0;
        for (int a = 0; a < A; ++a) {
          sum += sharp[a];
          if (!std::isfinite(q[a])) {
            EXPECT_EQ(flat[a] + sharp[a] + mid[a], 0.0f) << "action " << a;
            continue;
          }
          if (first < 0) first = a;
          const double r = (static_cast<double>(flat[a]) / flat[first]) * std::exp((q[a] - q[first]) / 0.5);
          EXPECT_NEAR(mid[a] / mid[first], r, 1e-3 * r + 1e-30) << "action " << a;
          if (q[a] < top) {
            EXPECT_LT(sharp[a], 1e-30f) << "a worse-valued action kept weight";
            continue;
          }
          ++best_count;
          if (first_best < 0) first_best = a;
          else
            EXPECT_NEAR(sharp[a] / sharp[first_best], flat[a] / flat[first_best],
                        1e-3 * flat[a] / flat[first_best]);
        }
        EXPECT_NEAR(sum, 1.0, 1e-5);
        ties += best_count > 1;
      }
      (void)env.step(played);
    }
  }
  EXPECT_GT(states, 100);
  EXPECT_GT(argmax_checked, 100);
  EXPECT_GT(ties, 10) << "too few tied values met: the shared-weight case went untested";
  EXPECT_GT(detours, 0) << "no pending detour met: the prior's detour target went untested";

  // the prior is the initial policy: without one the run is refused naming the key
  TrainConfig c = cloning_config();
  c.ppo.bc_episodes = 4;
  c.ppo.bc_temperature = 0.25;
  c.ppo.bc_prior = true;
  try {
    validate(c.ppo, "prior.toml");
    FAIL() << "bc_prior without init_policy was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("prior.toml: [ppo] bc_prior"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("init_policy"), std::string::npos) << e.what();
  }
  // hazard-valued targets value the soft target: without bc_temperature they are refused
  c.ppo.bc_prior = false;
  c.ppo.bc_temperature = 0.0;
  c.ppo.bc_hazard_seeds = 4;
  try {
    validate(c.ppo, "hz.toml");
    FAIL() << "bc_hazard_seeds without bc_temperature was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("hz.toml: [ppo] bc_hazard_seeds = 4"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("bc_temperature"), std::string::npos) << e.what();
  }
}

TEST(Cloning, HazardValuedTargetsCoverTheTopActionsWithTheStatesOwnValues) {
  // [ppo] bc_hazard_seeds: the target's values are hazard_completion_values with the state's own
  // seed (env.hazard_seed(), env.steps()), so the soft target covers at most bc_hazard_top actions,
  // is the softmax of those values, and comes out the same when the state is labelled again.
  TrainConfig c = cloning_config();
  const double T = 0.5;
  Env env(c);
  Mode greedy("greedy-greedy", std::make_unique<GreedySequence>(), std::make_unique<GreedyCA>());
  LabelHazards hz{&greedy, 2, 3};
  std::vector<double> q, ref;
  std::vector<float> w(env.n_actions()), again(env.n_actions());
  int checked = 0;
  for (std::uint64_t s = 700000; s < 700004; ++s) {
    env.reset(s, s);
    while (!env.done()) {
      const int label = greedy.choose(env);
      ASSERT_TRUE(soft_cloning_target(env, nullptr, T, label, q, w.data(), nullptr, &hz));
      ASSERT_TRUE(soft_cloning_target(env, nullptr, T, label, q, again.data(), nullptr, &hz));
      EXPECT_EQ(w, again);
      if (!ca_decision_pending(env)) {
        hazard_completion_values(
            env, nullptr, greedy, 2, 3,
            derive_seed(env.hazard_seed(), Stream::label_hazard, static_cast<std::uint64_t>(env.steps())),
            ref);
        EXPECT_EQ(q, ref);
        int covered = 0, first = -1;
        for (int a = 0; a < env.n_actions(); ++a) {
          if (!std::isfinite(ref[a])) {
            EXPECT_EQ(w[a], 0.0f) << "action " << a;
            continue;
          }
          ++covered;
          if (first < 0) first = a;
          EXPECT_NEAR(w[a] / w[first], std::exp((ref[a] - ref[first]) / T),
                      1e-4 * std::exp((ref[a] - ref[first]) / T));
        }
        EXPECT_LE(covered, 3);
        checked += covered > 1 ? 1 : 0;
      }
      (void)env.step(label);
    }
  }
  EXPECT_GT(checked, 10);
}

TEST(Cloning, MarginTargetsLeaveThePriorOnlyWhereAValuedActionBeatsItsChoice) {
  // [ppo] bc_margin = m: the prior-weighted target of bc_prior where some valued action beats the
  // prior's own choice by at least m visits, else the prior's own distribution over the valid
  // actions. Checked on the bundled paper-dagger.kpol over 12 paper scenarios against two second
  // routes: the prior's choice is the action rl-rl plays (RlPlanner), and its own distribution is
  // the masked softmax of its logits computed here. The hazard-free completion values are whole
  // visits, so m = 1 separates "beats by one" (moved) from a tie (kept): a strict comparison fails.
  PaperPrior f;
  auto& [policy, rl, env, q, A] = f;
  std::vector<float> plain(A), margin(A), never(A), obs(policy->info().obs_size), logits(A);
  int moved = 0, kept = 0, beaten_by_one = 0;
  for (std::uint64_t s = 2100100; s < 2100112; ++s) {
    env.reset(s, Env::default_hazard_seed(s));
    while (!env.done()) {
      const int played = rl.choose(env);
      if (!ca_decision_pending(env) &&
          soft_cloning_target(env, policy.get(), 0.5, -1, q, plain.data(), policy.get())) {
        ASSERT_TRUE(
            soft_cloning_target(env, policy.get(), 0.5, -1, q, margin.data(), policy.get(), nullptr, 1.0));
        ASSERT_TRUE(
            soft_cloning_target(env, policy.get(), 0.5, -1, q, never.data(), policy.get(), nullptr, 1e6));
        // the prior's own distribution over the valid actions
        env.observe(obs.data(), policy->observation());
        policy->logits(obs.data(), logits.data());
        const auto& m = env.action_mask();
        double top = -1e300, z = 0.0;
        for (int a = 0; a < A; ++a)
          if (m[a]) top = std::max(top, static_cast<double>(logits[a]));
        for (int a = 0; a < A; ++a)
          if (m[a]) z += std::exp(logits[a] - top);
        const double best = *std::max_element(q.begin(), q.end());
        const bool beats = std::isfinite(q[played]) && best - q[played] >= 1.0;
        for (int a = 0; a < A; ++a) {
          const double own = m[a] ? std::exp(logits[a] - top) / z : 0.0;
          EXPECT_NEAR(never[a], own, 1e-5) << "seed " << s << " action " << a;
          if (beats) EXPECT_EQ(margin[a], plain[a]) << "seed " << s << " action " << a;
          else EXPECT_NEAR(margin[a], own, 1e-5) << "seed " << s << " action " << a;
        }
        moved += beats;
        kept += !beats;
        beaten_by_one += beats && best - q[played] == 1.0;
      }
      (void)env.step(played);
    }
  }
  EXPECT_GT(moved, 10);
  EXPECT_GT(kept, 100);
  EXPECT_GT(beaten_by_one, 0) << "no gain of exactly the margin met: the boundary went untested";

  // the margin compares with the prior's choice: without bc_prior it is refused naming the key
  TrainConfig c = cloning_config();
  c.ppo.bc_temperature = 0.25;
  c.ppo.bc_margin = 0.5;
  try {
    validate(c.ppo, "margin.toml");
    FAIL() << "bc_margin without bc_prior was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("margin.toml: [ppo] bc_margin = 0.5"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("bc_prior"), std::string::npos) << e.what();
  }
}

TEST(Cloning, DaggerRoundsAreDeterministicRecordedAndNotRepeatedOnResume) {
  // [ppo] bc_dagger_rounds (Ross et al. 2011): after the cloning, rounds in which the network flies
  // and greedy-greedy labels the states it reaches. The rounds' episodes are merged in episode
  // order, so one and two threads give the same network; dagger.csv has a row per round whose
  // label count grows by the decisions flown; the run's checkpoint after the cloning (--steps 0)
  // records it, so --resume goes on to PPO without cloning again.
  TrainConfig c = cloning_config();
  c.ppo.set_hidden = 16;
  c.ppo.bc_episodes = 60;
  c.ppo.bc_epochs = 4;
  c.ppo.bc_dagger_rounds = 2;
  c.ppo.bc_dagger_episodes = 40;
  c.ppo.bc_dagger_epochs = 3;
  c.ppo.eval_every = 1;
  c.ppo.eval_cases = 5;
  auto train = [&](const std::string& dir, int threads) {
    TrainOptions o = options(dir, 0);
    o.threads = threads;
    Trainer t(c, o);
    (void)t.run();
    return t.weights_checksum();
  };
  const std::string one = fresh_dir("dagger-1"), two = fresh_dir("dagger-2");
  const auto w1 = train(one, 1), w2 = train(two, 2);
  EXPECT_EQ(w1, w2);
  std::istringstream rows(read(one + "/dagger.csv"));
  std::string line;
  std::getline(rows, line);
  EXPECT_EQ(line,
            "round,samples,dagger/debris_flown,eval/rl_rl,losses/policy_ce,charts/agreement,time/round_s");
  std::vector<long> samples;
  while (std::getline(rows, line)) samples.push_back(std::stol(line.substr(line.find(',') + 1)));
  ASSERT_EQ(samples.size(), 2u);
  EXPECT_GE(samples[1], samples[0] + 40);         // at least one labelled decision per episode flown
  auto strip_time = [](const std::string& csv) {  // the rows without their time column
    std::string out;
    std::istringstream in(csv);
    for (std::string l; std::getline(in, l);) out += l.substr(0, l.rfind(',')) + "\n";
    return out;
  };
  EXPECT_EQ(strip_time(read(one + "/dagger.csv")), strip_time(read(two + "/dagger.csv")));
  const std::string validation = read(one + "/validation.csv"), dagger = read(one + "/dagger.csv");
  {
    TrainOptions o = options(one, 64);
    o.resume = true;
    Trainer t(TrainConfig{}, o);
    (void)t.run();
    EXPECT_EQ(t.global_step(), 64);
  }
  EXPECT_EQ(read(one + "/dagger.csv"), dagger);
  const std::string after = read(one + "/validation.csv");
  EXPECT_EQ(after.substr(0, validation.size()), validation);  // the cloning's row, then PPO's only
  EXPECT_EQ(after.find("\n0,0,", validation.size() - 1), std::string::npos);
}

TEST(TrainConfig, PpoTableRoundTripsAndItsErrorsNameTheKey) {
  TrainConfig c;
  c.ppo.hidden = 77;
  c.ppo.bc_teacher = "beam";
  c.hazard.probability = 0.5;
  const std::string text = train_config_to_toml(c);
  const TrainConfig back = train_config_from_toml(text, "run.toml");
  EXPECT_EQ(train_config_to_toml(back), text);
  EXPECT_EQ(back.ppo.hidden, 77);
  EXPECT_EQ(back.hazard.probability, 0.5);
  // the mission part alone does not hold the learning keys
  EXPECT_EQ(config_to_toml(back).find("[ppo]"), std::string::npos);
  auto error = [](const std::string& t) -> std::string {
    try {
      (void)train_config_from_toml(t, "test.toml");
    } catch (const ConfigError& e) { return e.what(); }
    ADD_FAILURE() << "no error for " << t;
    return "";
  };
  std::string m = error("[ppo]\nminibatch = 4096\n");
  EXPECT_NE(m.find("test.toml: [ppo] minibatch (4096) must not exceed n_steps (2048)"), std::string::npos)
      << m;
  m = error("[ppo]\nnum_envs = 3\n");
  EXPECT_NE(m.find("multiple of num_envs"), std::string::npos) << m;
  m = error("[ppo]\nnetwork = \"cnn\"\n");
  EXPECT_NE(m.find("[ppo] network"), std::string::npos) << m;
  EXPECT_NE(m.find("attn2"), std::string::npos) << m;  // the choices are named
  EXPECT_EQ(train_config_from_toml("[ppo]\nnetwork = \"attn2\"\n", "test.toml").ppo.network, "attn2");
  m = error("[ppo]\nlearnin_rate = 1.0\n");
  EXPECT_NE(m.find("test.toml:2: [ppo] learnin_rate: unknown key"), std::string::npos) << m;
  m = error("[hazard]\nprobability = 2.0\n");
  EXPECT_NE(m.find("[hazard] probability"), std::string::npos) << m;
  m = error("[learning]\nx = 1\n");
  EXPECT_NE(m.find("unknown section [learning]"), std::string::npos) << m;
}

TEST(PpoLoss, AdvantagesNormalisedOverRanksAreTorchsNormalisationInOneProcess) {
  // reference: ppo_loss's own (adv - mean) / (std + 1e-8), torch's unbiased std
  torch::manual_seed(3);
  const auto adv = torch::randn({512}) * 3.0 + 1.5;
  const auto ref = (adv - adv.mean()) / (adv.std() + 1e-8);
  const auto got = learn::normalise_advantages_over_ranks(adv);
  EXPECT_LT((got - ref).abs().max().item<double>(), 1e-5);
  EXPECT_NEAR(got.mean().item<double>(), 0.0, 1e-5);
  EXPECT_NEAR(got.std().item<double>(), 1.0, 1e-5);
}
