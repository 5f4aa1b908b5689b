#include "kessler/plan/policy.hpp"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "kessler/util/framed_file.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

namespace kessler {

static_assert(std::endian::native == std::endian::little, "policy files are little-endian float32");

namespace {
constexpr const char* MAGIC = "KESSLER-POLICY 1";

std::vector<MlpPolicy::Layer> make_net(int in, int hidden, int layers, int out) {
  std::vector<MlpPolicy::Layer> net;
  int width = in;
  for (int l = 0; l < layers; ++l) {
    net.push_back({Eigen::MatrixXf::Zero(hidden, width), Eigen::VectorXf::Zero(hidden)});
    width = hidden;
  }
  net.push_back({Eigen::MatrixXf::Zero(out, width), Eigen::VectorXf::Zero(out)});
  return net;
}

}  // namespace

namespace {
// The observation blocks a recorded configuration selects (the defaults when it cannot be read:
// the policy is then refused by check_compatible's comparison of the text).
ObservationOptions recorded_observation(const std::string& config_toml) {
  ObservationOptions o;
  try {
    const Config c = config_from_toml(config_toml, "policy (recorded configuration)");
    o = {c.env.observe_transfers, c.env.observe_lookahead};
  } catch (const std::exception&) {}
  return o;
}
}  // namespace

MlpPolicy::MlpPolicy(const PolicyInfo& info)
    : m_info(info),
      m_observation(recorded_observation(info.config_toml)),
      m_set(is_set_network(info.network)),
      m_attn(has_attention(info.network)),
      m_attn2(info.network == "attn2") {
  if (info.obs_size < 1 || info.n_actions < 1 || info.hidden < 1 || info.layers < 1)
    throw PolicyError(fmt::format("policy shape must be positive (obs {}, actions {}, hidden {}, layers {})",
                                  info.obs_size, info.n_actions, info.hidden, info.layers));
  if (info.network == "mlp") {
    m_pi = make_net(info.obs_size, info.hidden, info.layers, info.n_actions);
  } else if (is_set_network(info.network)) {
    const int n = (info.n_actions - 1) / 3, G = info.global_size, F = info.per_debris, H = info.set_hidden;
    if (G < 1 || F < 1 || H < 1 || G + n * F != info.obs_size || ActionSpace{n}.size() != info.n_actions)
      throw PolicyError(
          fmt::format("set network: global {} + {} debris x {} does not make the observation size {}", G, n,
                      F, info.obs_size));
    m_pi = make_net(G + F, H, 2, 3);
    m_pi.push_back({Eigen::MatrixXf::Zero(H, G + 2 * H), Eigen::VectorXf::Zero(H)});
    m_pi.push_back({Eigen::MatrixXf::Zero(1, H), Eigen::VectorXf::Zero(1)});
    while (m_pi.size() < set_network_layers(info.network))
      m_pi.push_back({Eigen::MatrixXf::Zero(H, H), Eigen::VectorXf::Zero(H)});
  } else {
    throw PolicyError("unknown policy network '" + info.network + "' (known: mlp, set, attn, attn2)");
  }
  if (info.value_target != "discounted" && info.value_target != "return" && info.value_target != "none")
    throw PolicyError("unknown value target '" + info.value_target + "' (known: discounted, return, none)");
  if (info.value_target != "none") m_vf = make_net(info.obs_size, info.hidden, info.layers, 1);
  if (info.norm_obs) {
    m_mean = Eigen::VectorXf::Zero(info.obs_size);
    m_var = Eigen::VectorXf::Ones(info.obs_size);
  }
}

void MlpPolicy::normalise(const float* obs, Eigen::VectorXf& x) const {
  x = Eigen::Map<const Eigen::VectorXf>(obs, m_info.obs_size);
  if (m_info.norm_obs)
    x = ((x - m_mean).array() / (m_var.array() + OBS_EPS).sqrt())
            .cwiseMax(-OBS_CLIP)
            .cwiseMin(OBS_CLIP)
            .matrix();
}

float MlpPolicy::run(const std::vector<Layer>& net, Eigen::VectorXf& x, float* out) {
  for (size_t l = 0; l + 1 < net.size(); ++l) x = (net[l].w * x + net[l].b).array().tanh().matrix();
  const Layer& head = net.back();
  Eigen::VectorXf y = head.w * x + head.b;
  if (out) std::memcpy(out, y.data(), sizeof(float) * y.size());
  return y[0];
}

namespace {
// One self-attention layer over the debris columns of h (set_hidden x n), added to h:
// h_j += W_o sum_k a(k, j) V_k + b_o.
void attend(Eigen::MatrixXf& h, const MlpPolicy::Layer& q, const MlpPolicy::Layer& k,
            const MlpPolicy::Layer& v, const MlpPolicy::Layer& o) {
  const Eigen::MatrixXf Q = (q.w * h).colwise() + q.b, K = (k.w * h).colwise() + k.b,
                        V = (v.w * h).colwise() + v.b;
  // a(k, j): the weight of slot k in slot j's context, softmax over k (each column sums to 1)
  Eigen::MatrixXf a = (K.transpose() * Q) / std::sqrt(static_cast<float>(h.rows()));
  a = (a.rowwise() - a.colwise().maxCoeff()).array().exp().matrix();
  a = a.array().rowwise() / a.colwise().sum().array();
  h += (o.w * (V * a)).colwise() + o.b;
}
}  // namespace

void MlpPolicy::set_logits(const Eigen::VectorXf& x, float* out) const {
  const int G = m_info.global_size, F = m_info.per_debris, n = (m_info.n_actions - 1) / 3;
  const Layer &l1 = m_pi[0], &l2 = m_pi[1], &l3 = m_pi[2], &lr1 = m_pi[3], &lr = m_pi[4];
  // first layer: the global part is shared by every debris column
  const Eigen::VectorXf shared = l1.w.leftCols(G) * x.head(G) + l1.b;
  const Eigen::Map<const Eigen::MatrixXf> blocks(x.data() + G, F, n);
  Eigen::MatrixXf h = ((l1.w.rightCols(F) * blocks).colwise() + shared).cwiseMax(0.0f);
  if (m_attn) attend(h, m_pi[5], m_pi[6], m_pi[7], m_pi[8]);
  h = ((l2.w * h).colwise() + l2.b).cwiseMax(0.0f);
  if (m_attn2) attend(h, m_pi[9], m_pi[10], m_pi[11], m_pi[12]);
  const Eigen::MatrixXf lg = (l3.w * h).colwise() + l3.b;  // 3 x n
  Eigen::VectorXf pooled_in(G + 2 * h.rows());
  pooled_in << x.head(G), h.rowwise().mean(), h.rowwise().maxCoeff();
  const ActionSpace s{n};
  for (int j = 0; j < n; ++j) {
    out[s.visit(j)] = lg(0, j);
    out[s.ca_above(j)] = lg(1, j);
    out[s.ca_below(j)] = lg(2, j);
  }
  const Eigen::VectorXf hr = (lr1.w * pooled_in + lr1.b).cwiseMax(0.0f);
  out[n] = (lr.w * hr + lr.b)[0];
}

void MlpPolicy::logits(const float* obs, float* out) const {
  Eigen::VectorXf x;
  normalise(obs, x);
  if (m_set) set_logits(x, out);
  else (void)run(m_pi, x, out);
}

float MlpPolicy::value(const float* obs) const {
  if (m_vf.empty()) throw PolicyError("this policy has no value network (value_target \"none\")");
  Eigen::VectorXf x;
  normalise(obs, x);
  return run(m_vf, x, nullptr);
}

std::string RlPlanner::name() const {
  if (m_role == RlRole::sequence) return "rl-sequence";
  if (m_role == RlRole::ca) return "rl-ca";
  return "rl";
}

void MlpPolicy::check_compatible(const Config& config, const std::string& source) const {
  const Env probe(config);
  auto fail = [&](const std::string& why) {
    throw PolicyError(fmt::format("{}: policy does not fit this configuration: {}", source, why));
  };
  if (m_info.observation_version != OBSERVATION_VERSION)
    fail(fmt::format("observation version {} (this build: {})", m_info.observation_version,
                     OBSERVATION_VERSION));
  if (m_info.obs_size != probe.obs_size(m_observation))
    fail(fmt::format("observation size {} (this configuration: {})", m_info.obs_size,
                     probe.obs_size(m_observation)));
  if (m_info.n_actions != probe.n_actions())
    fail(fmt::format("{} actions (this configuration: {})", m_info.n_actions, probe.n_actions()));
  Config as_observed = config;  // the observation blocks are the policy's
  as_observed.env.observe_transfers = m_observation.transfers;
  as_observed.env.observe_lookahead = m_observation.lookahead;
  const std::string here = config_to_toml(as_observed, true);
  // The recorded configuration resolved by this build: a key added since the policy was written
  // takes its default, which is the model the policy was trained on.
  std::string recorded = m_info.config_toml;
  try {
    recorded =
        config_to_toml(config_from_toml(m_info.config_toml, source + " (recorded configuration)"), true);
  } catch (const ConfigError&) {
    // a key this build no longer knows: compare the text as recorded
  }
  if (here != recorded)
    fail("the mission configuration differs: " + first_difference(recorded, here, "policy", "this run"));
}

void MlpPolicy::save(const std::string& path) const {
  std::string payload;
  auto put = [&](const float* p, std::size_t n) {
    payload.append(reinterpret_cast<const char*>(p), n * sizeof(float));
  };
  for (const auto* net : {&m_pi, &m_vf})
    for (const auto& l : *net) {
      const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> w = l.w;
      put(w.data(), w.size());
      put(l.b.data(), l.b.size());
    }
  if (m_info.norm_obs) {
    put(m_mean.data(), m_mean.size());
    put(m_var.data(), m_var.size());
  }
  nlohmann::json h;
  h["observation_version"] = m_info.observation_version;
  h["obs_size"] = m_info.obs_size;
  h["n_actions"] = m_info.n_actions;
  h["network"] = m_info.network;
  h["global_size"] = m_info.global_size;
  h["per_debris"] = m_info.per_debris;
  h["set_hidden"] = m_info.set_hidden;
  h["hidden"] = m_info.hidden;
  h["layers"] = m_info.layers;
  h["activation"] = "tanh";
  h["norm_obs"] = m_info.norm_obs;
  h["value_target"] = m_info.value_target;
  h["config"] = m_info.config_toml;
  h["trained_steps"] = m_info.trained_steps;
  h["seed"] = m_info.seed;
  h["trained_with"] = m_info.trained_with;
  write_framed(path, MAGIC, std::move(h), payload);
}

MlpPolicy MlpPolicy::load(const std::string& path) {
  std::uint64_t file_checksum = 0;
  auto [h, payload] = read_framed<PolicyError>(path, MAGIC, "policy file", &file_checksum);
  auto bad = [&](const std::string& why) {
    return PolicyError(fmt::format("{}: not a valid policy file: {}", path, why));
  };
  PolicyInfo info;
  try {
    info.observation_version = h.at("observation_version").get<int>();
    info.obs_size = h.at("obs_size").get<int>();
    info.n_actions = h.at("n_actions").get<int>();
    info.network = h.value("network", "mlp");
    info.global_size = h.value("global_size", 0);
    info.per_debris = h.value("per_debris", 0);
    info.set_hidden = h.value("set_hidden", 64);
    info.hidden = h.at("hidden").get<int>();
    info.layers = h.at("layers").get<int>();
    info.norm_obs = h.at("norm_obs").get<bool>();
    info.value_target = h.value("value_target", "discounted");
    if (info.value_target != "discounted" && info.value_target != "return" && info.value_target != "none")
      throw bad("header: value_target '" + info.value_target + "' is not one of: discounted, return, none");
    info.config_toml = h.at("config").get<std::string>();
    info.trained_steps = h.at("trained_steps").get<std::int64_t>();
    info.seed = h.at("seed").get<std::uint64_t>();
    info.trained_with = h.value("trained_with", "");
    if (h.value("activation", "tanh") != "tanh")
      throw bad("unsupported activation " + h.value("activation", ""));
  } catch (const nlohmann::json::exception& e) { throw bad(std::string("header: ") + e.what()); }
  const std::size_t payload_bytes = payload.size();
  // The header is not under the payload's checksum: its sizes are checked against sane ranges and
  // against the payload they describe before anything is allocated from them.
  auto in_range = [&](const char* key, long long v, long long lo, long long hi) {
    if (v < lo || v > hi) throw bad(fmt::format("header: {} = {} outside [{}, {}]", key, v, lo, hi));
  };
  in_range("observation_version", info.observation_version, 1, 1000);
  in_range("obs_size", info.obs_size, 1, 1 << 20);
  in_range("n_actions", info.n_actions, 2, 1 << 20);
  in_range("hidden", info.hidden, 1, 1 << 14);
  in_range("layers", info.layers, 1, 64);
  in_range("set_hidden", info.set_hidden, 1, 1 << 14);
  in_range("global_size", info.global_size, 0, info.obs_size);
  in_range("per_debris", info.per_debris, 0, info.obs_size);
  in_range("trained_steps", info.trained_steps, 0, std::numeric_limits<std::int64_t>::max());
  if (info.value_target != "none") {
    // the value network is always the MLP: its floats alone must fit in the payload
    const double h = info.hidden, vf = info.obs_size * h + h + (info.layers - 1) * (h * h + h) + h + 1;
    if (vf * sizeof(float) > static_cast<double>(payload_bytes))
      throw bad(
          fmt::format("header: a network of {} x {} over {} inputs needs more than the payload's {} bytes",
                      info.layers, info.hidden, info.obs_size, payload_bytes));
  }
  MlpPolicy p = [&] {
    try {
      return MlpPolicy(info);
    } catch (const PolicyError& e) { throw bad(e.what()); }
  }();
  std::size_t expect = 0;
  for (const auto* net : {&p.m_pi, &p.m_vf})
    for (const auto& l : *net) expect += l.w.size() + l.b.size();
  if (info.norm_obs) expect += 2 * static_cast<std::size_t>(info.obs_size);
  if (expect * sizeof(float) != payload_bytes)
    throw bad(fmt::format("payload of {} bytes does not match the network shape ({} floats)", payload_bytes,
                          expect));
  const char* cur = payload.data();
  auto take = [&](float* dst, std::size_t n) {
    std::memcpy(dst, cur, n * sizeof(float));
    cur += n * sizeof(float);
  };
  for (auto* net : {&p.m_pi, &p.m_vf})
    for (auto& l : *net) {
      Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> w(l.w.rows(), l.w.cols());
      take(w.data(), w.size());
      l.w = w;
      take(l.b.data(), l.b.size());
    }
  if (info.norm_obs) {
    take(p.m_mean.data(), p.m_mean.size());
    take(p.m_var.data(), p.m_var.size());
  }
  // a diverged training run writes a well-formed file of NaNs: refuse it here, not in a planner
  for (const auto* net : {&p.m_pi, &p.m_vf})
    for (std::size_t l = 0; l < net->size(); ++l)
      if (!(*net)[l].w.allFinite() || !(*net)[l].b.allFinite())
        throw bad(
            fmt::format("non-finite weights in {} network layer {}", net == &p.m_pi ? "policy" : "value", l));
  if (info.norm_obs && (!p.m_mean.allFinite() || !p.m_var.allFinite() || (p.m_var.array() < 0.0f).any()))
    throw bad("non-finite or negative observation statistics");
  p.m_file_fnv1a64 = file_checksum;
  return p;
}

// ---- RL planner ----
RlPlanner::RlPlanner(std::shared_ptr<const MlpPolicy> policy, RlRole role, bool sample)
    : m_policy(std::move(policy)), m_role(role), m_sample(sample) {
  if (!m_policy) throw PolicyError("RlPlanner needs a policy");
  m_obs.resize(m_policy->info().obs_size);
  m_logits.resize(m_policy->info().n_actions);
}

void MlpPolicy::check_fits(const Env& env) const {
  if (env.obs_size(m_observation) != m_info.obs_size || env.n_actions() != m_info.n_actions)
    throw PolicyError(fmt::format("policy expects {} observations / {} actions, the environment has {} / {}",
                                  m_info.obs_size, m_info.n_actions, env.obs_size(m_observation),
                                  env.n_actions()));
}

int RlPlanner::choose(const Env& env) {
  m_policy->check_fits(env);
  env.observe(m_obs.data(), m_policy->observation());
  m_policy->logits(m_obs.data(), m_logits.data());
  const int n = env.n_debris();
  const auto& mask = env.action_mask();
  auto in_role = [&](int a) {
    switch (m_role) {
      case RlRole::all: return true;
      case RlRole::sequence: return a <= n;
      case RlRole::ca: return a > n;
    }
    return true;
  };
  bool any = false;
  for (int a = 0; a < env.n_actions(); ++a) any = any || (mask[a] && in_role(a));
  auto allowed = [&](int a) {
    return mask[a] && (!any || in_role(a));
  };  // no action of the role: any valid one
  int best = -1;
  for (int a = 0; a < env.n_actions(); ++a)
    if (allowed(a) && (best < 0 || m_logits[a] > m_logits[best])) best = a;
  if (best < 0) throw std::logic_error("RlPlanner: no valid action");
  if (!m_sample) return best;
  double total = 0.0;
  for (int a = 0; a < env.n_actions(); ++a)
    if (allowed(a)) total += std::exp(static_cast<double>(m_logits[a] - m_logits[best]));
  double u = m_rng.uniform() * total;
  for (int a = 0; a < env.n_actions(); ++a) {
    if (!allowed(a)) continue;
    u -= std::exp(static_cast<double>(m_logits[a] - m_logits[best]));
    if (u < 0.0) return a;
  }
  return best;
}

}  // namespace kessler
