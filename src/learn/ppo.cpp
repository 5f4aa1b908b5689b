#include "kessler/learn/ppo.hpp"
#include "kessler/util/dist.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace kessler::learn {

namespace {
void ortho(torch::nn::Linear& lin, double gain) {
  torch::NoGradGuard ng;
  torch::nn::init::orthogonal_(lin->weight, gain);
  torch::nn::init::zeros_(lin->bias);
}

torch::nn::Sequential mlp(int in, int hidden, int layers, int out, bool init, double head_gain) {
  torch::nn::Sequential net;
  int width = in;
  for (int k = 0; k < layers; ++k) {
    auto lin = torch::nn::Linear(width, hidden);
    if (init) ortho(lin, std::sqrt(2.0));
    net->push_back(lin);
    net->push_back(torch::nn::Tanh());
    width = hidden;
  }
  auto head = torch::nn::Linear(width, out);
  if (init) ortho(head, head_gain);
  net->push_back(head);
  return net;
}

std::vector<torch::nn::Linear> linears(torch::nn::Sequential& seq) {
  std::vector<torch::nn::Linear> out;
  for (const auto& m : seq->children())
    if (m->as<torch::nn::LinearImpl>())
      out.push_back(torch::nn::Linear(std::dynamic_pointer_cast<torch::nn::LinearImpl>(m)));
  return out;
}

// Attention a's query, key, value and output layers (a = 0: after the first layer; 1: "attn2"'s
// second); the policy file lists them as layers 5 + 4a to 8 + 4a.
std::array<torch::nn::Linear*, 4> attention_layers(ActorCriticImpl& net, int a) {
  if (a == 0) return {&net.aq, &net.ak, &net.av, &net.ao};
  return {&net.aq2, &net.ak2, &net.av2, &net.ao2};
}
}  // namespace

PolicyInfo network_shape(const TrainConfig& c, std::shared_ptr<const Catalogue> catalogue) {
  const Env probe = catalogue ? Env(c, std::move(catalogue)) : Env(c);
  PolicyInfo s;
  s.obs_size = probe.obs_size();
  s.n_actions = probe.n_actions();
  s.network = c.ppo.network;
  s.global_size = probe.obs_global_size();
  s.per_debris = probe.obs_per_debris_size();
  s.set_hidden = c.ppo.set_hidden;
  s.hidden = c.ppo.hidden;
  s.layers = c.ppo.layers;
  s.norm_obs = c.ppo.norm_obs;
  s.config_toml = config_to_toml(c, true);
  return s;
}

ActorCriticImpl::ActorCriticImpl(const PolicyInfo& sh, bool init) : shape(sh) {
  if (is_set_network(sh.network)) {
    const int G = sh.global_size, F = sh.per_debris, H = sh.set_hidden;
    s1 = register_module("s1", torch::nn::Linear(G, H));  // global part of the first layer (with its bias)
    s1f =
        register_module("s1f", torch::nn::Linear(torch::nn::LinearOptions(F, H).bias(false)));  // debris part
    s2 = register_module("s2", torch::nn::Linear(H, H));
    s3 = register_module("s3", torch::nn::Linear(H, 3));
    sr1 = register_module("sr1", torch::nn::Linear(G + 2 * H, H));  // refuel head: [g; mean h; max h]
    sr = register_module("sr", torch::nn::Linear(H, 1));
    if (init) {
      {  // one orthogonal matrix over the whole first layer [global | debris]
        torch::NoGradGuard ng;
        auto w = torch::empty({H, G + F});
        torch::nn::init::orthogonal_(w, std::sqrt(2.0));
        s1->weight.copy_(w.narrow(1, 0, G));
        s1f->weight.copy_(w.narrow(1, G, F));
        torch::nn::init::zeros_(s1->bias);
      }
      ortho(s2, std::sqrt(2.0));
      ortho(s3, 0.01);
      ortho(sr1, std::sqrt(2.0));
      ortho(sr, 0.01);
    }
    // each attention's residual branch starts at zero: a fresh "attn" network computes what "set"
    // would, a fresh "attn2" what "attn" would
    auto attention = [&](int a) {
      const auto layers = attention_layers(*this, a);
      const char* names[4] = {"aq", "ak", "av", "ao"};
      for (int i = 0; i < 4; ++i)
        *layers[i] = register_module(names[i] + std::string(a == 0 ? "" : "2"), torch::nn::Linear(H, H));
      if (init) {
        for (int i = 0; i < 3; ++i) ortho(*layers[i], 1.0);  // query, key, value
        torch::NoGradGuard ng;
        torch::nn::init::zeros_((*layers[3])->weight);
        torch::nn::init::zeros_((*layers[3])->bias);
      }
    };
    for (int a = 0; a < attention_count(sh.network); ++a) attention(a);
  } else {
    pi = register_module("pi", mlp(sh.obs_size, sh.hidden, sh.layers, sh.n_actions, init, 0.01));
  }
  vf = register_module("vf", mlp(sh.obs_size, sh.hidden, sh.layers, 1, init, 1.0));
}

torch::Tensor ActorCriticImpl::policy_logits(const torch::Tensor& obs) {
  if (!is_set_network(shape.network)) return pi->forward(obs);
  const int64_t B = obs.size(0), G = shape.global_size, F = shape.per_debris, n = (shape.n_actions - 1) / 3;
  const auto g = obs.narrow(1, 0, G);
  const auto blocks = obs.narrow(1, G, n * F).reshape({B, n, F});
  // Plain 2-D products over B n rows; the first layer's global part is computed once per sample.
  // ReLU, not tanh: this LibTorch's tanh is scalar and would dominate the B n x set_hidden layers.
  const auto shared = s1->forward(g);  // B, H
  const auto pre = s1f->forward(blocks.reshape({B * n, F})).view({B, n, -1}) + shared.unsqueeze(1);
  // h += W_o softmax(Q K^T / sqrt H) V over the debris slots (h: B, n, H)
  const double scale = std::sqrt(static_cast<double>(shape.set_hidden));
  auto attend = [&](const torch::Tensor& h, int a) {
    const auto [q, k, v, o] = attention_layers(*this, a);
    const auto scores = torch::bmm((*q)->forward(h), (*k)->forward(h).transpose(1, 2)) / scale;
    return h + (*o)->forward(torch::bmm(torch::softmax(scores, 2), (*v)->forward(h)));
  };
  auto h1 = torch::relu(pre);  // B, n, H
  if (has_attention(shape.network)) h1 = attend(h1, 0);
  h1 = h1.reshape({B * n, -1});
  auto h2 = torch::relu(s2->forward(h1));  // B n, H
  if (shape.network == "attn2") h2 = attend(h2.view({B, n, -1}), 1).reshape({B * n, -1});
  const auto lg = s3->forward(h2).view({B, n, 3});
  const auto hv = h2.view({B, n, -1});
  const auto pooled = torch::cat({g, hv.mean(1), std::get<0>(hv.max(1))}, 1);
  const auto refuel = sr->forward(torch::relu(sr1->forward(pooled)));  // B, 1
  return torch::cat({lg.select(2, 0), refuel, lg.select(2, 1), lg.select(2, 2)}, 1);
}

std::pair<torch::Tensor, torch::Tensor> ActorCriticImpl::forward(const torch::Tensor& obs) {
  return {policy_logits(obs), vf->forward(obs).squeeze(-1)};
}

torch::Tensor ActorCriticImpl::value(const torch::Tensor& obs) { return vf->forward(obs).squeeze(-1); }

void export_weights(ActorCritic& net, MlpPolicy& out) {
  torch::NoGradGuard ng;
  auto put = [](const torch::nn::Linear& lin, MlpPolicy::Layer& L) {
    const torch::Tensor w = lin->weight.detach().to(torch::kFloat32).contiguous();
    const torch::Tensor b = lin->bias.detach().to(torch::kFloat32).contiguous();
    if (w.size(0) != L.w.rows() || w.size(1) != L.w.cols()) throw PolicyError("export: layer shape mismatch");
    L.w = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        w.data_ptr<float>(), w.size(0), w.size(1));
    L.b = Eigen::Map<const Eigen::VectorXf>(b.data_ptr<float>(), b.size(0));
  };
  auto copy = [&](std::vector<torch::nn::Linear> lins, std::vector<MlpPolicy::Layer>& layers) {
    if (lins.size() != layers.size())
      throw PolicyError("export: the network and the policy have different layer counts");
    for (size_t k = 0; k < lins.size(); ++k) put(lins[k], layers[k]);
  };
  if (is_set_network(net->shape.network)) {
    auto& L = out.policy_layers();
    const std::size_t want = set_network_layers(net->shape.network);
    if (L.size() != want)
      throw PolicyError(fmt::format("export: the {} policy needs {} layers", net->shape.network, want));
    const int G = net->shape.global_size;
    MlpPolicy::Layer g{Eigen::MatrixXf(L[0].w.rows(), G), L[0].b},
        f{Eigen::MatrixXf(L[0].w.rows(), L[0].w.cols() - G), Eigen::VectorXf()};
    put(net->s1, g);
    {
      const torch::Tensor w = net->s1f->weight.detach().contiguous();
      if (w.size(0) != f.w.rows() || w.size(1) != f.w.cols())
        throw PolicyError("export: layer shape mismatch");
      f.w = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          w.data_ptr<float>(), w.size(0), w.size(1));
    }
    L[0].w << g.w, f.w;
    L[0].b = g.b;
    put(net->s2, L[1]);
    put(net->s3, L[2]);
    put(net->sr1, L[3]);
    put(net->sr, L[4]);
    for (int a = 0; a < attention_count(net->shape.network); ++a) {
      const auto lins = attention_layers(*net, a);
      for (int k = 0; k < 4; ++k) put(*lins[k], L[5 + 4 * a + k]);
    }
  } else {
    copy(linears(net->pi), out.policy_layers());
  }
  copy(linears(net->vf), out.value_layers());
}

namespace {
// Copies the file's layer w (r x c) and bias b into the r leading rows of lin (R x C), scaled:
// file column j goes to column col(j), the other columns of those rows become zero (no input from
// a new unit); the rows past r keep lin's values, or become zero with zero_new_rows.
template <class Col>
void embed(const Eigen::MatrixXf& w, const Eigen::VectorXf* b, torch::nn::Linear& lin, Col col, float scale,
           bool zero_new_rows, const std::string& source, const char* what) {
  using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const auto R = lin->weight.size(0), C = lin->weight.size(1);
  const auto r = w.rows(), c = w.cols();
  if (r > R || c == 0 || col(static_cast<int>(c) - 1) >= C)
    throw PolicyError(fmt::format("{}: layer {} is {} x {} in the file and does not fit {} x {}", source,
                                  what, r, c, R, C));
  const torch::Tensor cur = lin->weight.detach().to(torch::kFloat32).contiguous();
  RowMajor t = Eigen::Map<const RowMajor>(cur.data_ptr<float>(), R, C);
  t.topRows(r).setZero();
  for (Eigen::Index i = 0; i < r; ++i)
    for (Eigen::Index j = 0; j < c; ++j) t(i, col(static_cast<int>(j))) = scale * w(i, j);
  if (zero_new_rows) t.bottomRows(R - r).setZero();
  lin->weight.copy_(torch::from_blob(t.data(), {R, C}, torch::kFloat32).to(lin->weight.dtype()));
  if (b) {
    if (!lin->bias.defined()) throw PolicyError(fmt::format("{}: layer {} has no bias here", source, what));
    const torch::Tensor cb = lin->bias.detach().to(torch::kFloat32).contiguous();
    Eigen::VectorXf v = Eigen::Map<const Eigen::VectorXf>(cb.data_ptr<float>(), R);
    v.head(r) = scale * (*b);
    if (zero_new_rows) v.tail(R - r).setZero();
    lin->bias.copy_(torch::from_blob(v.data(), {R}, torch::kFloat32).to(lin->bias.dtype()));
  }
}

// A "set" or "attn" policy of h units per debris slot into a network of H > h (function-preserving
// widening, Net2WiderNet of Chen, Goodfellow & Shlens 2016, with zero outgoing weights in place of
// split ones): the file's units are the first h, the new units keep their fresh incoming weights,
// and every weight from a new unit into an old unit or an output is zero. The network computes the
// file's policy, and the new units' activations are not zero, so their outgoing weights learn from
// the first gradient step. The attention keeps its scores: its scale is 1 / sqrt(H), so the old
// queries are scaled by sqrt(H / h), and the new keys are zero (their queries are then free).
void widen_set_layers(const std::vector<MlpPolicy::Layer>& L, ActorCritic& net, const std::string& source) {
  const int G = net->shape.global_size, H = net->shape.set_hidden;
  const int h = static_cast<int>(L[1].w.rows());
  const auto same = [](int j) { return j; };
  // the refuel head reads [g; mean h2; max h2]: the file's max block moves up by H - h
  const auto pooled = [&](int j) { return j < G + h ? j : j + (H - h); };
  const int F = static_cast<int>(L[0].w.cols()) - G;
  embed(L[0].w.leftCols(G), &L[0].b, net->s1, same, 1.0f, false, source, "set 0 (global part)");
  embed(L[0].w.rightCols(F), nullptr, net->s1f, same, 1.0f, false, source, "set 0 (debris part)");
  embed(L[1].w, &L[1].b, net->s2, same, 1.0f, false, source, "set 1");
  embed(L[2].w, &L[2].b, net->s3, same, 1.0f, false, source, "set 2");
  embed(L[3].w, &L[3].b, net->sr1, pooled, 1.0f, false, source, "refuel 0");
  embed(L[4].w, &L[4].b, net->sr, same, 1.0f, false, source, "refuel 1");
  if (L.size() < 9) return;  // a "set" file: import_weights zeroes the attention's output
  const auto q_scale = static_cast<float>(std::sqrt(static_cast<double>(H) / h));
  embed(L[5].w, &L[5].b, net->aq, same, q_scale, false, source, "attention query");
  embed(L[6].w, &L[6].b, net->ak, same, 1.0f, true, source, "attention key");
  embed(L[7].w, &L[7].b, net->av, same, 1.0f, false, source, "attention value");
  embed(L[8].w, &L[8].b, net->ao, same, 1.0f, true, source, "attention output");
}
}  // namespace

void import_weights(const MlpPolicy& policy, ActorCritic& net, const std::string& source) {
  torch::NoGradGuard ng;
  const MlpPolicy& pol = policy;
  auto set = [&](const Eigen::MatrixXf& w, const Eigen::VectorXf* b, torch::nn::Linear& lin,
                 const char* what) {
    if (lin->weight.size(0) != w.rows() || lin->weight.size(1) != w.cols())
      throw PolicyError(fmt::format("{}: layer {} is {} x {} in the file, {} x {} in this network", source,
                                    what, w.rows(), w.cols(), lin->weight.size(0), lin->weight.size(1)));
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm = w;
    lin->weight.copy_(torch::from_blob(const_cast<float*>(rm.data()), {w.rows(), w.cols()}, torch::kFloat32)
                          .to(lin->weight.dtype()));
    if (b) {
      if (!lin->bias.defined() || lin->bias.size(0) != b->size())
        throw PolicyError(fmt::format("{}: the bias of layer {} differs in size", source, what));
      lin->bias.copy_(torch::from_blob(const_cast<float*>(b->data()), {b->size()}, torch::kFloat32)
                          .to(lin->bias.dtype()));
    }
  };
  auto copy = [&](std::vector<torch::nn::Linear> lins, const std::vector<MlpPolicy::Layer>& layers,
                  const char* which) {
    if (lins.size() != layers.size())
      throw PolicyError(fmt::format("{}: the {} network has {} layers in the file, {} here", source, which,
                                    layers.size(), lins.size()));
    for (std::size_t k = 0; k < lins.size(); ++k)
      set(layers[k].w, &layers[k].b, lins[k], fmt::format("{} {}", which, k).c_str());
  };
  if (is_set_network(net->shape.network)) {
    const auto& L = pol.policy_layers();
    const std::string& file_network = pol.info().network;
    if (!imports_into(file_network, net->shape.network))
      throw PolicyError(
          fmt::format("{}: its network is {}, this one's {}", source, file_network, net->shape.network));
    const std::size_t want = set_network_layers(file_network);
    if (L.size() != want)
      throw PolicyError(fmt::format("{}: the {} network has {} policy layers, the file {}", source,
                                    file_network, want, L.size()));
    const int G = net->shape.global_size;
    if (L[0].w.cols() <= G)
      throw PolicyError(fmt::format("{}: the first layer has {} inputs, fewer than the {} global entries",
                                    source, L[0].w.cols(), G));
    const int h = static_cast<int>(L[1].w.rows()), H = net->shape.set_hidden;
    if (h > H)
      throw PolicyError(
          fmt::format("{}: its set_hidden is {}, this network's {}: a policy starts a network "
                      "as wide or wider, not a narrower one",
                      source, h, H));
    if (h < H) {
      if (file_network == "attn2")
        throw PolicyError(fmt::format("{}: an attn2 policy (set_hidden {}) does not widen into set_hidden {}",
                                      source, h, H));
      widen_set_layers(L, net, source);
    } else {
      set(L[0].w.leftCols(G), &L[0].b, net->s1, "set 0 (global part)");
      set(L[0].w.rightCols(L[0].w.cols() - G), nullptr, net->s1f, "set 0 (debris part)");
      set(L[1].w, &L[1].b, net->s2, "set 1");
      set(L[2].w, &L[2].b, net->s3, "set 2");
      set(L[3].w, &L[3].b, net->sr1, "refuel 0");
      set(L[4].w, &L[4].b, net->sr, "refuel 1");
    }
    // an attention the file lacks starts with a zero output (the same policy); widen_set_layers
    // has filled the file's first attention when it widened
    static constexpr std::array<const char*, 4> part{"query", "key", "value", "output"};
    for (int a = 0; a < attention_count(net->shape.network); ++a) {
      const auto lins = attention_layers(*net, a);
      if (a >= attention_count(file_network)) {
        torch::nn::init::zeros_((*lins[3])->weight);
        torch::nn::init::zeros_((*lins[3])->bias);
      } else if (h == H) {
        for (int k = 0; k < 4; ++k) {
          const auto& layer = L[static_cast<std::size_t>(5 + 4 * a + k)];
          set(layer.w, &layer.b, *lins[k],
              fmt::format("{}attention {}", a ? "second " : "", part[k]).c_str());
        }
      }
    }
  } else {
    copy(linears(net->pi), pol.policy_layers(), "policy");
  }
  if (policy.has_value()) copy(linears(net->vf), pol.value_layers(), "value");
}

torch::Tensor masked_log_softmax(const torch::Tensor& logits, const torch::Tensor& mask) {
  const auto neg_inf = torch::full_like(logits, -std::numeric_limits<float>::infinity());
  return torch::log_softmax(torch::where(mask, logits, neg_inf), -1);
}

torch::Tensor masked_entropy(const torch::Tensor& log_probs, const torch::Tensor& mask) {
  // Masked entries have log p = -inf; zero them before the product so neither the value nor the
  // gradient meets 0 * -inf.
  const auto safe = torch::where(mask, log_probs, torch::zeros_like(log_probs));
  return -(safe.exp() * safe * mask.to(log_probs.dtype())).sum(-1);
}

void sample_actions(const torch::Tensor& probs, Rng& rng, int* out) {
  const auto p = probs.contiguous().to(torch::kFloat32);
  const int B = static_cast<int>(p.size(0)), A = static_cast<int>(p.size(1));
  const float* d = p.data_ptr<float>();
  for (int b = 0; b < B; ++b) {
    const float* row = d + static_cast<size_t>(b) * A;
    double total = 0.0;
    int last = -1;
    for (int a = 0; a < A; ++a)
      if (row[a] > 0.0f) {
        total += row[a];
        last = a;
      }
    if (last < 0) throw std::runtime_error("sample_actions: a row has no action of positive probability");
    double u = rng.uniform() * total;
    int pick = last;
    for (int a = 0; a < A; ++a) {
      if (row[a] <= 0.0f) continue;
      u -= row[a];
      if (u < 0.0) {
        pick = a;
        break;
      }
    }
    out[b] = pick;
  }
}

void compute_gae(int T, int N, const float* rewards, const float* values, const float* next_values,
                 const std::uint8_t* terminated, const std::uint8_t* truncated, double gamma, double lambda,
                 float* adv, float* ret) {
  for (int i = 0; i < N; ++i) {
    double next_adv = 0.0;
    for (int t = T - 1; t >= 0; --t) {
      const size_t k = static_cast<size_t>(t) * N + i;
      const bool term = terminated[k] != 0, done = term || truncated[k] != 0;
      const double nv = term ? 0.0 : next_values[k];
      const double delta = rewards[k] + gamma * nv - values[k];
      const double a = delta + (done ? 0.0 : gamma * lambda * next_adv);
      adv[k] = static_cast<float>(a);
      ret[k] = static_cast<float>(a + values[k]);
      next_adv = a;
    }
  }
}

torch::Tensor normalise_advantages_over_ranks(const torch::Tensor& adv) {
  const auto a = adv.to(torch::kFloat64);
  double x[3] = {a.sum().item<double>(), (a * a).sum().item<double>(), static_cast<double>(adv.numel())};
  dist::allreduce_sum(x, 3);
  const double n = x[2], mean = n > 0 ? x[0] / n : 0.0;
  const double var = n > 1 ? std::max(0.0, (x[1] - n * mean * mean) / (n - 1)) : 0.0;
  return (adv - static_cast<float>(mean)) / static_cast<float>(std::sqrt(var) + 1e-8);
}

PpoLoss ppo_loss(const torch::Tensor& new_logp, const torch::Tensor& old_logp, torch::Tensor adv,
                 const torch::Tensor& new_values, const torch::Tensor& returns, const torch::Tensor& entropy,
                 const PpoConfig& c) {
  if (c.norm_adv && adv.numel() > 1) adv = (adv - adv.mean()) / (adv.std() + 1e-8);
  const auto log_ratio = new_logp - old_logp;
  const auto ratio = log_ratio.exp();
  const auto pg1 = -adv * ratio;
  const auto pg2 = -adv * torch::clamp(ratio, 1.0 - c.clip, 1.0 + c.clip);
  PpoLoss L;
  L.policy = torch::max(pg1, pg2).mean();
  L.value = (new_values - returns).pow(2).mean();
  L.entropy = entropy.mean();
  L.total = L.policy + c.vf_coef * L.value - c.ent_coef * L.entropy;
  {
    torch::NoGradGuard ng;
    L.approx_kl = ((ratio - 1.0) - log_ratio).mean().item<double>();
    L.clipfrac = ((ratio - 1.0).abs() > c.clip).to(torch::kFloat64).mean().item<double>();
  }
  return L;
}

void RunningStat::update(const float* x, int rows, int cols) {
  if (rows <= 0) return;
  std::vector<double> bm(cols, 0.0), bv(cols, 0.0);
  for (int r = 0; r < rows; ++r)
    for (int j = 0; j < cols; ++j) bm[j] += x[static_cast<size_t>(r) * cols + j];
  for (int j = 0; j < cols; ++j) bm[j] /= rows;
  for (int r = 0; r < rows; ++r)
    for (int j = 0; j < cols; ++j) {
      const double d = x[static_cast<size_t>(r) * cols + j] - bm[j];
      bv[j] += d * d;
    }
  for (int j = 0; j < cols; ++j) bv[j] /= rows;
  const double tot = count + rows;
  for (int j = 0; j < cols; ++j) {
    const double delta = bm[j] - mean[j];
    const double m2 = var[j] * count + bv[j] * rows + delta * delta * count * rows / tot;
    mean[j] += delta * rows / tot;
    var[j] = m2 / tot;
  }
  count = tot;
}

void RunningStat::normalise(const float* x, float* out, int rows, int cols) const {
  for (int r = 0; r < rows; ++r)
    for (int j = 0; j < cols; ++j) {
      const size_t k = static_cast<size_t>(r) * cols + j;
      const double z = (x[k] - mean[j]) / std::sqrt(var[j] + MlpPolicy::OBS_EPS);
      out[k] = static_cast<float>(std::clamp(z, -double(MlpPolicy::OBS_CLIP), double(MlpPolicy::OBS_CLIP)));
    }
}

}  // namespace kessler::learn
