#include "kessler/learn/trainer.hpp"
#include "kessler/util/progress.hpp"

#include <fmt/core.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>

#include "kessler/env/vector_env.hpp"
#include "kessler/eval/evaluate.hpp"
#include "kessler/plan/episode.hpp"
#include "kessler/util/dist.hpp"
#include "kessler/util/framed_file.hpp"

namespace kessler::learn {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {
constexpr const char* CKPT_MAGIC = "KESSLER-CHECKPOINT 1";
constexpr const char* PROGRESS_HEADER =
    "global_step,update,charts/episodic_return,charts/debris_visited,charts/episodes,losses/policy_loss,"
    "losses/value_loss,losses/entropy,losses/approx_kl,losses/clipfrac,charts/learning_rate,charts/SPS,"
    "time/env_s,time/inference_s,time/update_s";
constexpr const char* EXPERT_HEADER =
    "round,episodes,samples,expert/debris_visited,losses/policy_ce,losses/value_mse,charts/agreement,"
    "eval/rl_rl,eval/rl_mcts,eval/value_mae,time/search_s,time/fit_s,time/eval_s";
// One row per DAgger round: eval/rl_rl is the validation of the network that flew the round
constexpr const char* DAGGER_HEADER =
    "round,samples,dagger/debris_flown,eval/rl_rl,losses/policy_ce,charts/agreement,time/round_s";

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string fmt_num(double x) { return std::isfinite(x) ? fmt::format("{:.6g}", x) : std::string(); }

std::string fmt_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  const long t = static_cast<long>(s + 0.5);
  if (t >= 3600) return fmt::format("{}h{:02d}m", t / 3600, static_cast<int>((t % 3600) / 60));
  return fmt::format("{}m{:02d}s", t / 60, static_cast<int>(t % 60));
}

}  // namespace

long peak_rss_kib() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  return 0;
}

Trainer::Trainer(const TrainConfig& config, TrainOptions opt) : m_config(config), m_opt(std::move(opt)) {
  const fs::path dir(m_opt.out_dir);
  if (m_opt.resume) {
    const fs::path cfg = dir / "config.toml";
    if (!fs::exists(dir / "checkpoint.kckpt"))
      throw CheckpointError(
          fmt::format("--resume: no checkpoint at '{}'", (dir / "checkpoint.kckpt").string()));
    m_config = load_train_config(cfg.string());
  }
  kessler::validate(m_config, "training configuration");
  m_rank = dist::rank();
  m_ranks = dist::size();
  if (m_ranks > 1) check_ranks();
  m_opt.progress = m_opt.progress && m_rank == 0;  // the root reports for every rank
  if (m_opt.total_steps < 0) m_opt.total_steps = m_config.expert.rounds > 0 ? 0 : 10000000;
  torch::manual_seed(m_opt.seed);
  torch::set_num_threads(std::max(1, m_opt.threads));
  // over MPI ranks each rank samples its own actions and minibatches (rank 0 as one process does)
  m_rng.reseed(m_rank == 0
                   ? derive_seed(m_opt.seed, Stream::trainer_sampler)
                   : derive_seed(m_opt.seed, Stream::trainer_sampler, static_cast<std::uint64_t>(m_rank)));
  const auto& p = m_config.ppo;
  m_catalogue = load_catalogue(m_config);
  m_net = ActorCritic(network_shape(m_config, m_catalogue), p.ortho_init);
  m_optim = std::make_unique<torch::optim::Adam>(m_net->parameters(),
                                                 torch::optim::AdamOptions(p.learning_rate).eps(p.adam_eps));
  m_obs_stat.init(m_net->shape.obs_size);
  if (const std::string why = rl_beam_teacher_problem(p); !why.empty()) throw std::invalid_argument(why);
  if (!m_opt.resume && !p.init_policy.empty()) init_from_policy(p.init_policy);
  if (m_opt.resume) {
    load_checkpoint((dir / "checkpoint.kckpt").string());
    // the checkpoint holds rank 0's generator; the other ranks continue on streams of their own
    if (m_rank > 0)
      m_rng.reseed(
          derive_seed(m_opt.seed, Stream::trainer_sampler,
                      (static_cast<std::uint64_t>(m_update) << 20) + static_cast<std::uint64_t>(m_rank)));
    ++m_env_generation;  // episodes in flight at the checkpoint are not saved; start fresh ones
  } else {
    if (fs::exists(dir / "checkpoint.kckpt"))
      throw CheckpointError(fmt::format(
          "'{}' already holds a run (checkpoint.kckpt); use --resume or another --out", dir.string()));
    if (m_rank == 0) {
      fs::create_directories(dir);
      write_atomic((dir / "config.toml").string(), train_config_to_toml(m_config));
    }
  }
  sync_weights();
  make_envs();
}

// Data-parallel training over MPI ranks (docs/cluster.md): each rank steps num_envs / ranks
// environments and computes gradients on minibatch / ranks samples of each minibatch; the
// gradients are averaged over the ranks before every optimiser step. Expert iteration spreads its
// searched episodes over the ranks; the root fits and sends its network to every rank.
void Trainer::check_ranks() const {
  const auto& p = m_config.ppo;
  auto refuse = [&](const std::string& why) {
    throw std::invalid_argument(fmt::format("training on {} MPI ranks: {}", m_ranks, why));
  };
  if (p.num_envs % m_ranks != 0)
    refuse(fmt::format("[ppo] num_envs ({}) must be a multiple of the number of ranks", p.num_envs));
  if (p.minibatch % m_ranks != 0)
    refuse(fmt::format("[ppo] minibatch ({}) must be a multiple of the number of ranks", p.minibatch));
  if (p.norm_obs)
    refuse("[ppo] norm_obs = true is not supported (each rank would keep its own observation statistics)");
}

std::vector<torch::Tensor> Trainer::parameters_in_order() const { return m_net->parameters(); }

// The root's weights on every rank (non-root ranks contribute zeros to a sum).
void Trainer::sync_weights() {
  if (m_ranks == 1) return;
  torch::NoGradGuard ng;
  auto params = parameters_in_order();
  std::vector<float> flat;
  for (const auto& t : params) {
    const auto c = t.detach().contiguous();
    flat.insert(flat.end(), c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  }
  if (m_rank != 0) std::fill(flat.begin(), flat.end(), 0.0f);
  dist::allreduce_sum(flat.data(), flat.size());
  size_t at = 0;
  for (auto& t : params) {
    t.copy_(torch::from_blob(flat.data() + at, t.sizes(), torch::kFloat32));
    at += static_cast<size_t>(t.numel());
  }
}

// The gradients averaged over the ranks (one MPI_Allreduce over all of them).
void Trainer::allreduce_gradients() {
  auto params = parameters_in_order();
  m_grad_buffer.clear();
  for (const auto& t : params) {
    const auto g = t.grad().contiguous();
    m_grad_buffer.insert(m_grad_buffer.end(), g.data_ptr<float>(), g.data_ptr<float>() + g.numel());
  }
  dist::allreduce_sum(m_grad_buffer.data(), m_grad_buffer.size());
  const float scale = 1.0f / static_cast<float>(m_ranks);
  for (auto& x : m_grad_buffer) x *= scale;
  size_t at = 0;
  for (auto& t : params) {
    t.grad().copy_(torch::from_blob(m_grad_buffer.data() + at, t.sizes(), torch::kFloat32));
    at += static_cast<size_t>(t.numel());
  }
}

std::uint64_t Trainer::weights_checksum() const {
  std::uint64_t h = fnv1a64(nullptr, 0);
  for (const auto& t : parameters_in_order()) {
    const auto c = t.detach().contiguous();
    h = fnv1a64(c.data_ptr<float>(), sizeof(float) * static_cast<size_t>(c.numel()), h);
  }
  return h;
}

Trainer::~Trainer() = default;

void Trainer::make_envs() {
  const auto& p = m_config.ppo;
  std::uint64_t base = derive_seed(m_opt.seed, Stream::trainer_envs, m_env_generation);
  if (m_rank > 0) base = derive_seed(base, Stream::trainer_envs, static_cast<std::uint64_t>(m_rank));
  m_venv =
      std::make_unique<VectorEnv>(p.num_envs / m_ranks, m_config, base, m_opt.threads, m_catalogue, true);
  m_venv->set_seed_modulus(static_cast<std::uint64_t>(p.train_seeds));
  m_venv->reset();
}

// One rollout's buffers: T steps of N environments (B = T N samples).
struct Trainer::Rollout {
  int N = 0, T = 0, B = 0, O = 0, A = 0;
  std::vector<float> obs, rewards, values, next_values, logp, adv, ret;
  std::vector<std::uint8_t> masks, term, trunc;
  std::vector<int> actions;
  double ret_sum = 0.0, vis_sum = 0.0;
  int episodes = 0;
  Rollout(int n, int t, int o, int a)
      : N(n),
        T(t),
        B(n * t),
        O(o),
        A(a),
        obs(static_cast<size_t>(B) * O),
        rewards(B),
        values(B),
        next_values(B),
        logp(B),
        adv(B),
        ret(B),
        masks(static_cast<size_t>(B) * A),
        term(B),
        trunc(B),
        actions(B) {}
};

// A normalised copy of raw observations (or a plain copy without observation normalisation).
void Trainer::prepare_obs(const float* raw, float* out, int rows) {
  const int O = m_venv->obs_size();
  if (m_config.ppo.norm_obs) m_obs_stat.normalise(raw, out, rows, O);
  else std::memcpy(out, raw, sizeof(float) * static_cast<size_t>(rows) * O);
}

// Steps the environments T times with actions sampled from the policy, recording everything
// the update needs; truncated episodes get V(final observation) as their next value.
void Trainer::collect(Rollout& r, UpdateStats& st) {
  const int N = r.N, O = r.O, A = r.A;
  for (int t = 0; t < r.T; ++t) {
    auto t0 = Clock::now();
    if (m_config.ppo.norm_obs) m_obs_stat.update(m_venv->observations(), N, O);
    float* o = r.obs.data() + static_cast<size_t>(t) * N * O;
    prepare_obs(m_venv->observations(), o, N);
    std::memcpy(r.masks.data() + static_cast<size_t>(t) * N * A, m_venv->masks(), static_cast<size_t>(N) * A);
    const auto obs_t = torch::from_blob(o, {N, O}, torch::kFloat32);
    const auto mask_t =
        torch::from_blob(r.masks.data() + static_cast<size_t>(t) * N * A, {N, A}, torch::kUInt8)
            .to(torch::kBool);
    auto [logits, v] = m_net->forward(obs_t);
    const auto lp = masked_log_softmax(logits, mask_t);
    int* act = r.actions.data() + static_cast<size_t>(t) * N;
    sample_actions(lp.exp(), m_rng, act);
    const auto act_t = torch::from_blob(act, {N}, torch::kInt32).to(torch::kInt64);
    const auto chosen = lp.gather(1, act_t.unsqueeze(1)).squeeze(1).contiguous();
    const auto vc = v.contiguous();
    std::memcpy(r.logp.data() + static_cast<size_t>(t) * N, chosen.data_ptr<float>(), sizeof(float) * N);
    std::memcpy(r.values.data() + static_cast<size_t>(t) * N, vc.data_ptr<float>(), sizeof(float) * N);
    st.inference_s += seconds_since(t0);

    t0 = Clock::now();
    m_venv->step(act);
    st.env_s += seconds_since(t0);

    t0 = Clock::now();
    record_step(r, t);
    st.inference_s += seconds_since(t0);
  }
}

// Rewards and episode ends of step t; V(final observation) for the truncated episodes.
void Trainer::record_step(Rollout& r, int t) {
  const int N = r.N, O = r.O;
  std::vector<int> truncated_rows;
  for (int i = 0; i < N; ++i) {
    const size_t k = static_cast<size_t>(t) * N + i;
    r.rewards[k] = m_venv->rewards()[i];
    r.term[k] = m_venv->terminated()[i];
    r.trunc[k] = m_venv->truncated()[i];
    if (r.term[k] || r.trunc[k]) {
      r.ret_sum += m_venv->episode_returns()[i];
      r.vis_sum += m_venv->episode_visited()[i];
      ++r.episodes;
      m_recent_returns.push_back(m_venv->episode_returns()[i]);
      m_recent_visited.push_back(static_cast<float>(m_venv->episode_visited()[i]));
    }
    if (r.trunc[k] && !r.term[k]) truncated_rows.push_back(i);
  }
  if (truncated_rows.empty()) return;
  const int R = static_cast<int>(truncated_rows.size());
  std::vector<float> fo(static_cast<size_t>(R) * O);
  for (int q = 0; q < R; ++q)
    prepare_obs(m_venv->final_observations() + static_cast<size_t>(truncated_rows[q]) * O,
                fo.data() + static_cast<size_t>(q) * O, 1);
  const auto fv = m_net->value(torch::from_blob(fo.data(), {R, O}, torch::kFloat32)).contiguous();
  for (int q = 0; q < R; ++q)
    r.next_values[static_cast<size_t>(t) * N + truncated_rows[q]] = fv.data_ptr<float>()[q];
}

// V(s_{t+1}) for every step that did not end its episode, then GAE.
void Trainer::bootstrap(Rollout& r, UpdateStats& st) {
  const auto& p = m_config.ppo;
  const int N = r.N, T = r.T;
  const auto t0 = Clock::now();
  std::vector<float> scratch(static_cast<size_t>(N) * r.O);
  prepare_obs(m_venv->observations(), scratch.data(), N);
  const auto last_v = m_net->value(torch::from_blob(scratch.data(), {N, r.O}, torch::kFloat32)).contiguous();
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < N; ++i) {
      const size_t k = static_cast<size_t>(t) * N + i;
      if (r.trunc[k] && !r.term[k]) continue;
      r.next_values[k] = t + 1 < T ? r.values[k + N] : last_v.data_ptr<float>()[i];
    }
  st.inference_s += seconds_since(t0);
  compute_gae(T, N, r.rewards.data(), r.values.data(), r.next_values.data(), r.term.data(), r.trunc.data(),
              p.gamma, p.gae_lambda, r.adv.data(), r.ret.data());
}

// The clipped-surrogate epochs over shuffled minibatches (early stop above target_kl).
void Trainer::update(Rollout& r, UpdateStats& st) {
  const auto& p = m_config.ppo;
  const int B = r.B;
  const auto t_up = Clock::now();
  m_net->train();
  const auto b_obs = torch::from_blob(r.obs.data(), {B, r.O}, torch::kFloat32);
  const auto b_mask = torch::from_blob(r.masks.data(), {B, r.A}, torch::kUInt8).to(torch::kBool);
  const auto b_act = torch::from_blob(r.actions.data(), {B}, torch::kInt32).to(torch::kInt64);
  const auto b_logp = torch::from_blob(r.logp.data(), {B}, torch::kFloat32);
  const auto b_adv = torch::from_blob(r.adv.data(), {B}, torch::kFloat32);
  const auto b_ret = torch::from_blob(r.ret.data(), {B}, torch::kFloat32);
  // over ranks the advantages are normalised over the whole minibatch (every rank's share) here,
  // not in ppo_loss over this rank's share
  PpoConfig ranks_ppo = p;
  ranks_ppo.norm_adv = false;
  // this rank's share of each minibatch (B is this rank's share of the rollout)
  const int mb = std::min(p.minibatch, B * m_ranks) / m_ranks;
  std::vector<std::int64_t> perm(B);
  double sum_pl = 0, sum_vl = 0, sum_ent = 0, sum_kl = 0, sum_cf = 0;
  int n_mb = 0;
  bool stop = false;
  for (int epoch = 0; epoch < p.epochs && !stop; ++epoch) {
    std::iota(perm.begin(), perm.end(), 0);
    for (int k = B - 1; k > 0; --k) std::swap(perm[k], perm[m_rng.below(static_cast<std::uint64_t>(k) + 1)]);
    double epoch_kl = 0.0;
    int epoch_mb = 0;
    for (int s = 0; s + mb <= B; s += mb) {
      const auto idx = torch::from_blob(perm.data() + s, {mb}, torch::kInt64);
      auto [logits, v] = m_net->forward(b_obs.index_select(0, idx));
      const auto m = b_mask.index_select(0, idx);
      const auto lp = masked_log_softmax(logits, m);
      const auto new_logp = lp.gather(1, b_act.index_select(0, idx).unsqueeze(1)).squeeze(1);
      const auto ent = masked_entropy(lp, m);
      auto adv = b_adv.index_select(0, idx);
      if (m_ranks > 1 && p.norm_adv) adv = normalise_advantages_over_ranks(adv);
      auto L = ppo_loss(new_logp, b_logp.index_select(0, idx), adv, v, b_ret.index_select(0, idx), ent,
                        m_ranks > 1 ? ranks_ppo : p);
      m_optim->zero_grad();
      L.total.backward();
      if (m_ranks > 1) allreduce_gradients();
      if (p.max_grad_norm > 0) torch::nn::utils::clip_grad_norm_(m_net->parameters(), p.max_grad_norm);
      m_optim->step();
      sum_pl += L.policy.item<double>();
      sum_vl += L.value.item<double>();
      sum_ent += L.entropy.item<double>();
      sum_kl += L.approx_kl;
      sum_cf += L.clipfrac;
      epoch_kl += L.approx_kl;
      ++n_mb;
      ++epoch_mb;
    }
    if (p.target_kl > 0 && m_ranks > 1) {  // every rank stops after the same epoch
      double x[2] = {epoch_kl, static_cast<double>(epoch_mb)};
      dist::allreduce_sum(x, 2);
      epoch_kl = x[0];
      epoch_mb = static_cast<int>(x[1]);
    }
    if (p.target_kl > 0 && epoch_mb > 0 && epoch_kl / epoch_mb > p.target_kl) stop = true;
  }
  if (m_ranks > 1) {  // the statistics of the whole minibatches
    double x[6] = {sum_pl, sum_vl, sum_ent, sum_kl, sum_cf, static_cast<double>(n_mb)};
    dist::allreduce_sum(x, 6);
    sum_pl = x[0];
    sum_vl = x[1];
    sum_ent = x[2];
    sum_kl = x[3];
    sum_cf = x[4];
    n_mb = static_cast<int>(x[5]);
  }
  st.update_s = seconds_since(t_up);
  const double k = std::max(1, n_mb);
  st.policy_loss = sum_pl / k;
  st.value_loss = sum_vl / k;
  st.entropy = sum_ent / k;
  st.approx_kl = sum_kl / k;
  st.clipfrac = sum_cf / k;
}

// The update's row of progress.csv and the progress bar's running means.
void Trainer::log_update(const UpdateStats& st) {
  m_progress_rows.push_back(fmt::format(
      "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}", st.global_step, st.update, fmt_num(st.episodic_return),
      fmt_num(st.debris_visited), st.episodes, fmt_num(st.policy_loss), fmt_num(st.value_loss),
      fmt_num(st.entropy), fmt_num(st.approx_kl), fmt_num(st.clipfrac), fmt_num(st.learning_rate),
      fmt_num(st.sps), fmt_num(st.env_s), fmt_num(st.inference_s), fmt_num(st.update_s)));
  const size_t keep = 200;  // episodes in the progress bar's running means
  if (m_recent_returns.size() > keep) {
    m_recent_returns.erase(m_recent_returns.begin(), m_recent_returns.end() - keep);
    m_recent_visited.erase(m_recent_visited.begin(), m_recent_visited.end() - keep);
  }
}

UpdateStats Trainer::step_update() {
  const auto& p = m_config.ppo;
  UpdateStats st;
  const auto t_start = Clock::now();
  const double lr =
      p.anneal_lr ? p.learning_rate * std::max(0.0, 1.0 - static_cast<double>(m_step) /
                                                              std::max<std::int64_t>(1, m_opt.total_steps))
                  : p.learning_rate;
  for (auto& g : m_optim->param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
  st.learning_rate = lr;
  Rollout r(p.num_envs / m_ranks, p.n_steps / p.num_envs, m_venv->obs_size(), m_venv->n_actions());
  {
    torch::NoGradGuard ng;
    m_net->eval();
    collect(r, st);
    bootstrap(r, st);
  }
  update(r, st);
  m_value_target = "discounted";
  if (m_ranks > 1) {  // episodes finished on every rank
    double x[3] = {r.ret_sum, r.vis_sum, static_cast<double>(r.episodes)};
    dist::allreduce_sum(x, 3);
    r.ret_sum = x[0];
    r.vis_sum = x[1];
    r.episodes = static_cast<int>(x[2]);
  }
  m_step += static_cast<std::int64_t>(r.B) * m_ranks;
  ++m_update;
  st.global_step = m_step;
  st.update = m_update;
  st.episodes = r.episodes;
  st.episodic_return = r.episodes ? r.ret_sum / r.episodes : std::numeric_limits<double>::quiet_NaN();
  st.debris_visited = r.episodes ? r.vis_sum / r.episodes : std::numeric_limits<double>::quiet_NaN();
  st.sps = static_cast<double>(r.B) * m_ranks / std::max(1e-9, seconds_since(t_start));
  log_update(st);
  if (on_update) on_update(st);
  return st;
}

// The teacher's decisions on training scenarios, concatenated in episode order.
struct Trainer::Demonstrations {
  std::vector<float> obs, rets;
  std::vector<float> targets;  // with bc_temperature > 0: the policy's target distributions [B, A]
  std::vector<std::uint8_t> masks;
  std::vector<std::int64_t> acts;
  double debris = 0.0;  // visits summed over the episodes

  void append(Demonstrations&& more) {
    obs.insert(obs.end(), more.obs.begin(), more.obs.end());
    masks.insert(masks.end(), more.masks.begin(), more.masks.end());
    acts.insert(acts.end(), more.acts.begin(), more.acts.end());
    rets.insert(rets.end(), more.rets.begin(), more.rets.end());
    targets.insert(targets.end(), more.targets.begin(), more.targets.end());
    more = Demonstrations{};
  }
};

bool soft_cloning_target(const Env& env, const MlpPolicy* completion, double temperature, int label,
                         std::vector<double>& q, float* out, const MlpPolicy* prior,
                         const LabelHazards* hazards, double margin) {
  const int A = env.n_actions();
  const bool detour = ca_decision_pending(env);
  if (!detour && hazards)
    hazard_completion_values(
        env, completion, *hazards->completion, hazards->seeds, hazards->top,
        derive_seed(env.hazard_seed(), Stream::label_hazard, static_cast<std::uint64_t>(env.steps())), q);
  else if (!detour) completion_values(env, completion, q);
  else q.assign(A, -std::numeric_limits<double>::infinity());
  const double best = *std::max_element(q.begin(), q.end());
  const bool valued = std::isfinite(best);
  if (!valued && !(prior && detour)) {
    if (label < 0) return false;
    std::fill(out, out + A, 0.0f);
    out[label] = 1.0f;
    return true;
  }
  // the exponent of each valued action: q / T, plus the prior's logit (its log-probability up to
  // the normalisation, which cancels); at a pending detour with a prior, the prior's own
  // distribution over the valid actions (the completions value no detour), and likewise with a
  // margin where no valued action beats the prior's own choice by that margin
  std::vector<double> e(A, -std::numeric_limits<double>::infinity());
  if (prior) {
    std::vector<float> obs(prior->info().obs_size), logits(prior->info().n_actions);
    env.observe(obs.data(), prior->observation());
    prior->logits(obs.data(), logits.data());
    const auto& m = env.action_mask();
    bool improve = valued;
    if (valued && margin > 0.0) {
      int own = -1;  // the prior's own choice: its most probable valid action
      for (int a = 0; a < A; ++a)
        if (m[a] != 0 && (own < 0 || logits[a] > logits[own])) own = a;
      improve = std::isfinite(q[own]) && best - q[own] >= margin;
    }
    for (int a = 0; a < A; ++a)
      if (improve ? std::isfinite(q[a]) : m[a] != 0)
        e[a] = static_cast<double>(logits[a]) + (improve ? q[a] / temperature : 0.0);
  } else {
    for (int a = 0; a < A; ++a)
      if (std::isfinite(q[a])) e[a] = q[a] / temperature;
  }
  const double top = *std::max_element(e.begin(), e.end());
  double z = 0.0;
  for (int a = 0; a < A; ++a)
    if (std::isfinite(e[a])) z += std::exp(e[a] - top);
  std::fill(out, out + A, 0.0f);
  for (int a = 0; a < A; ++a)
    if (std::isfinite(e[a])) out[a] = static_cast<float>(std::exp(e[a] - top) / z);
  return true;
}

// Demonstrations: the teacher on training scenarios (a seed stream of its own), collected in
// parallel and merged in episode order, so the result does not depend on the thread count.
Trainer::Demonstrations Trainer::collect_demonstrations(int episodes, std::uint64_t base,
                                                        std::shared_ptr<const MlpPolicy> student) {
  const auto& p = m_config.ppo;
  const int O = m_net->shape.obs_size;
  struct Episode {
    std::vector<float> obs, ret, target;
    std::vector<std::uint8_t> mask;
    std::vector<std::int64_t> act;
    int visited = 0;
  };
  std::vector<Episode> eps(episodes);
  const auto& cat = m_catalogue;
  // the teacher plans with the configuration's [mcts] / [beam] / [lookahead] tables; rl-beam and
  // rl-lookahead search over the completions of the initial policy (a fixed teacher: one step of
  // policy iteration)
  StrategyParams params = search_params(m_config);
  const int A = m_net->shape.n_actions;
  const bool soft = p.bc_temperature > 0.0;
  std::shared_ptr<const MlpPolicy> prior;
  const bool over_policy = p.bc_teacher == "rl-beam" || p.bc_teacher == "rl-lookahead";
  if (over_policy || (soft && p.bc_prior)) {
    auto pol = std::make_shared<const MlpPolicy>(MlpPolicy::load(p.init_policy));
    pol->check_compatible(m_config, p.init_policy);
    if (p.bc_prior) prior = pol;
    if (over_policy) {
      params.policy = std::move(pol);
      params.policy_source = p.init_policy;
    }
  }
  auto collect = [&](int b, int e) {
    Env env(m_config, cat);
    env.set_recording(false);
    auto teacher = make_planner(p.bc_teacher, params);
    std::unique_ptr<RlPlanner> flier = student ? std::make_unique<RlPlanner>(student, RlRole::all) : nullptr;
    // bc_hazard_seeds: the completions that fly with hazards (the initial policy's, or greedy-greedy)
    std::unique_ptr<Planner> hazard_flier;
    LabelHazards hz;
    if (soft && p.bc_hazard_seeds > 0) {
      hazard_flier = params.policy ? std::make_unique<RlPlanner>(params.policy, RlRole::all)
                                   : make_planner("greedy-greedy", params);
      hz = {hazard_flier.get(), p.bc_hazard_seeds, p.bc_hazard_top};
    }
    const LabelHazards* hazards = hazard_flier ? &hz : nullptr;
    std::vector<float> o(O), rew;
    std::vector<double> q;
    for (int k = b; k < e; ++k) {
      Episode& ep = eps[k];
      const std::uint64_t raw = base + static_cast<std::uint64_t>(k);
      env.reset(raw % static_cast<std::uint64_t>(p.train_seeds), Env::default_hazard_seed(raw));
      rew.clear();
      EpisodeHooks hooks;
      hooks.before_step = [&](const Env& now, int a) {
        now.observe(o.data());
        ep.obs.insert(ep.obs.end(), o.begin(), o.end());
        const auto& m = now.action_mask();
        ep.mask.insert(ep.mask.end(), m.begin(), m.end());
        if (!soft) {
          ep.act.push_back(flier ? teacher->choose(now) : a);  // DAgger: the teacher's label
          return;
        }
        // soft targets: the teacher's label is needed only where no completion is valued (a
        // pending detour), so under DAgger it is asked only there
        ep.target.resize(ep.target.size() + A);
        float* t = ep.target.data() + ep.target.size() - A;
        int label = flier ? -1 : a;
        if (!soft_cloning_target(now, params.policy.get(), p.bc_temperature, label, q, t, prior.get(),
                                 hazards, p.bc_margin)) {
          label = teacher->choose(now);
          (void)soft_cloning_target(now, params.policy.get(), p.bc_temperature, label, q, t, prior.get(),
                                    hazards, p.bc_margin);
        }
        ep.act.push_back(label < 0 ? static_cast<int>(std::max_element(t, t + A) - t) : label);
      };
      hooks.after_step = [&](const StepResult& r) { rew.push_back(static_cast<float>(r.reward)); };
      if (flier) teacher->begin_episode(derive_seed(raw, Stream::planner));
      (void)play_episode(env, flier ? static_cast<Planner&>(*flier) : *teacher, raw, hooks);
      ep.ret.resize(rew.size());
      double run = 0.0;
      for (int t = static_cast<int>(rew.size()) - 1; t >= 0; --t)
        ep.ret[t] = static_cast<float>(run = rew[t] + p.gamma * run);
      ep.visited = env.visited_count();
    }
  };
  if (m_opt.progress && !student)
    fmt::print(stderr, "collecting {} {} demonstration episodes on {} threads\n", episodes, p.bc_teacher,
               m_opt.threads);
  ThreadPool pool(std::max(1, m_opt.threads));
  pool.parallel_for(episodes, collect);
  Demonstrations d;
  for (auto& ep : eps) {
    if (p.norm_obs) m_obs_stat.update(ep.obs.data(), static_cast<int>(ep.act.size()), O);
    d.obs.insert(d.obs.end(), ep.obs.begin(), ep.obs.end());
    d.masks.insert(d.masks.end(), ep.mask.begin(), ep.mask.end());
    d.acts.insert(d.acts.end(), ep.act.begin(), ep.act.end());
    d.rets.insert(d.rets.end(), ep.ret.begin(), ep.ret.end());
    d.targets.insert(d.targets.end(), ep.target.begin(), ep.target.end());
    d.debris += ep.visited;
    ep = Episode{};
  }
  return d;
}

Trainer::CloneStats Trainer::clone_teacher() {
  const auto& p = m_config.ppo;
  CloneStats cs;
  Demonstrations d = collect_demonstrations(p.bc_episodes, derive_seed(m_opt.seed, Stream::cloning), nullptr);
  const int B = static_cast<int>(d.acts.size());
  cs.episodes = p.bc_episodes;
  cs.samples = B;
  cs.demo_debris = d.debris / std::max(1, p.bc_episodes);
  if (B > 0) fit_demonstrations(d, p.bc_epochs, cs);
  m_value_target = "discounted";
  // DAgger: the network flies, the teacher labels the states it reaches; refit on every label so far
  for (int round = 1; round <= p.bc_dagger_rounds; ++round) {
    const auto t0 = Clock::now();
    const double before =
        p.eval_every > 0 ? validate(p.eval_cases) : std::numeric_limits<double>::quiet_NaN();
    const auto student = std::make_shared<const MlpPolicy>(export_policy());
    Demonstrations more = collect_demonstrations(
        p.bc_dagger_episodes, derive_seed(m_opt.seed, Stream::cloning, static_cast<std::uint64_t>(round)),
        student);
    const double flown = more.debris / std::max(1, p.bc_dagger_episodes);
    d.append(std::move(more));
    fit_demonstrations(d, p.bc_dagger_epochs, cs);
    cs.samples = static_cast<std::int64_t>(d.acts.size());
    m_dagger_rows.push_back(fmt::format("{},{},{:.4f},{:.4f},{:.4f},{:.4f},{:.1f}", round, cs.samples, flown,
                                        before, cs.loss, cs.accuracy, seconds_since(t0)));
    if (m_opt.progress)
      fmt::print(
          stderr,
          "DAgger round {}/{}: the network flew {:.2f} debris ({:.2f} on validation before), {} labels, "
          "cross-entropy {:.4f}, {:.1f}% matched, {:.0f} s\n",
          round, p.bc_dagger_rounds, flown, before, cs.samples, cs.loss, 100.0 * cs.accuracy,
          seconds_since(t0));
  }
  return cs;
}

// Policy cross-entropy with the masks and value regression to the returns, bc_epochs passes.
void Trainer::fit_demonstrations(Demonstrations& d, int epochs, CloneStats& cs) {
  const auto& p = m_config.ppo;
  const int O = m_net->shape.obs_size, A = m_net->shape.n_actions;
  const int B = static_cast<int>(d.acts.size());
  // with normalisation the fit reads a normalised copy: the demonstrations stay raw for the
  // DAgger rounds that refit on them
  auto& masks = d.masks;
  auto& acts = d.acts;
  auto& rets = d.rets;
  std::vector<float> normalised;
  if (p.norm_obs) {
    normalised.resize(d.obs.size());
    m_obs_stat.normalise(d.obs.data(), normalised.data(), B, O);
  }
  auto& obs = p.norm_obs ? normalised : d.obs;
  const auto b_obs = torch::from_blob(obs.data(), {B, O}, torch::kFloat32);
  const auto b_mask = torch::from_blob(masks.data(), {B, A}, torch::kUInt8).to(torch::kBool);
  const auto b_act = torch::from_blob(acts.data(), {B}, torch::kInt64);
  const auto b_ret = torch::from_blob(rets.data(), {B}, torch::kFloat32);
  const bool soft = !d.targets.empty();
  const auto b_target = soft ? torch::from_blob(d.targets.data(), {B, A}, torch::kFloat32) : torch::Tensor();
  torch::optim::Adam opt(m_net->parameters(), torch::optim::AdamOptions(p.bc_learning_rate).eps(p.adam_eps));
  m_net->train();
  const int mb = std::min(p.minibatch, B);
  std::vector<std::int64_t> perm(B);
  for (int epoch = 0; epoch < epochs; ++epoch) {
    std::iota(perm.begin(), perm.end(), 0);
    for (int k = B - 1; k > 0; --k) std::swap(perm[k], perm[m_rng.below(static_cast<std::uint64_t>(k) + 1)]);
    double loss_sum = 0.0, hit = 0.0;
    int n = 0;
    for (int s0 = 0; s0 + mb <= B; s0 += mb) {
      const auto idx = torch::from_blob(perm.data() + s0, {mb}, torch::kInt64);
      auto [logits, v] = m_net->forward(b_obs.index_select(0, idx));
      const auto m = b_mask.index_select(0, idx);
      const auto lp = masked_log_softmax(logits, m);
      const auto a = b_act.index_select(0, idx);
      const auto t = soft ? b_target.index_select(0, idx) : torch::Tensor();
      // the target's zeros cover the masked actions: their -inf log-probabilities are zeroed first
      const auto ce = soft ? -(torch::where(m, lp, torch::zeros_like(lp)) * t).sum(1).mean()
                           : -lp.gather(1, a.unsqueeze(1)).mean();
      const auto vl = (v - b_ret.index_select(0, idx)).pow(2).mean();
      const auto loss = ce + p.vf_coef * vl;
      opt.zero_grad();
      loss.backward();
      if (p.max_grad_norm > 0) torch::nn::utils::clip_grad_norm_(m_net->parameters(), p.max_grad_norm);
      opt.step();
      loss_sum += ce.item<double>();
      if (soft) {  // the network's choice is one of the best-valued actions
        const auto chosen = t.gather(1, lp.argmax(1).unsqueeze(1)).squeeze(1);
        hit += (chosen >= std::get<0>(t.max(1)) - 1e-6f).to(torch::kFloat64).mean().item<double>();
      } else {
        hit += (lp.argmax(1) == a).to(torch::kFloat64).mean().item<double>();
      }
      ++n;
    }
    cs.loss = loss_sum / std::max(1, n);
    cs.accuracy = hit / std::max(1, n);
    if (m_opt.progress)
      fmt::print(stderr,
                 "\rcloning {}: epoch {}/{} | cross-entropy {:.4f} | teacher actions matched {:.1f}%   ",
                 p.bc_teacher, epoch + 1, epochs, cs.loss, 100.0 * cs.accuracy);
  }
  if (m_opt.progress) fmt::print(stderr, "\n");
  m_cloned = true;
}

// A warm start: the weights (and observation statistics) of a trained policy of the same network
// (or one with fewer attention layers: "set" for "attn" or "attn2", "attn" for "attn2"; and a
// narrower set_hidden for a wider one) and mission
// configuration. A policy without a value network leaves the fresh value network.
void Trainer::init_from_policy(const std::string& path) {
  const MlpPolicy pol = MlpPolicy::load(path);
  pol.check_compatible(m_config, path);
  if (const Env probe(m_config); !(pol.observation() == probe.observation_options()))
    throw PolicyError(
        fmt::format("[ppo] init_policy = \"{}\": it observes with observe_transfers = {}, observe_lookahead "
                    "= {}; this run "
                    "with {}, {}",
                    path, pol.observation().transfers, pol.observation().lookahead,
                    probe.observation_options().transfers, probe.observation_options().lookahead));
  const PolicyInfo& a = pol.info();
  const PolicyInfo& b = m_net->shape;
  auto differ = [&](const char* what, const std::string& file, const std::string& here) {
    throw PolicyError(
        fmt::format("[ppo] init_policy = \"{}\": its {} is {}, this run's {}", path, what, file, here));
  };
  if (!imports_into(a.network, b.network)) differ("network", a.network, b.network);
  if (is_set_network(a.network) && a.set_hidden > b.set_hidden)  // a narrower one is widened
    differ("set_hidden", std::to_string(a.set_hidden),
           fmt::format("{} (a policy starts a network as wide or wider)", b.set_hidden));
  if (a.hidden != b.hidden || a.layers != b.layers)  // the value network's (and the MLP policy's) shape
    differ(is_set_network(a.network) ? "value network" : "MLP shape",
           fmt::format("{} x {}", a.layers, a.hidden), fmt::format("{} x {}", b.layers, b.hidden));
  if (a.norm_obs != b.norm_obs)
    differ("norm_obs", a.norm_obs ? "true" : "false", b.norm_obs ? "true" : "false");
  import_weights(pol, m_net, path);
  if (a.norm_obs) {  // the statistics as if from the observations of the policy's training
    for (int j = 0; j < b.obs_size; ++j) {
      m_obs_stat.mean[j] = pol.obs_mean()[j];
      m_obs_stat.var[j] = pol.obs_var()[j];
    }
    m_obs_stat.count = std::max(1e-4, static_cast<double>(a.trained_steps));
  }
  if (m_opt.progress)
    fmt::print(stderr, "initial weights from {} ({} steps, value {})\n", path, a.trained_steps,
               a.value_target);
}

MlpPolicy Trainer::export_policy() const {
  PolicyInfo info = m_net->shape;
  info.trained_steps = m_step;
  info.seed = m_opt.seed;
  info.trained_with = m_opt.command_line;
  info.value_target = m_value_target;
  MlpPolicy pol(info);
  ActorCritic net = m_net;
  export_weights(net, pol);
  if (info.norm_obs)
    for (int j = 0; j < info.obs_size; ++j) {
      pol.obs_mean()[j] = static_cast<float>(m_obs_stat.mean[j]);
      pol.obs_var()[j] = static_cast<float>(m_obs_stat.var[j]);
    }
  return pol;
}

namespace {
double validation_mean(const Config& config, std::shared_ptr<const Catalogue> catalogue, Planner& planner,
                       int cases) {
  Env env(config, std::move(catalogue));
  env.set_recording(false);
  double sum = 0.0;
  for (int c = 0; c < cases; ++c) {
    const std::uint64_t s = VALIDATION_SEED_BASE + static_cast<std::uint64_t>(c);
    env.reset(s, Env::default_hazard_seed(s));
    (void)play_episode(env, planner, s);
    sum += env.visited_count();
  }
  return sum / std::max(1, cases);
}
}  // namespace

double Trainer::validate(int cases) const {
  RlPlanner planner(std::make_shared<const MlpPolicy>(export_policy()), RlRole::all);
  return validation_mean(m_config, m_catalogue, planner, cases);
}

double Trainer::validate_greedy(int cases) const {
  Mode greedy("greedy-greedy", std::make_unique<GreedySequence>(), std::make_unique<GreedyCA>());
  return validation_mean(m_config, m_catalogue, greedy, cases);
}

void Trainer::save_checkpoint(const std::string& path) const {
  torch::serialize::OutputArchive root, model, optim;
  m_net->save(model);
  m_optim->save(optim);
  root.write("model", model);
  root.write("optim", optim);
  std::ostringstream bytes;
  root.save_to(bytes);
  const std::string payload = bytes.str();
  nlohmann::json h;
  std::uint64_t rs[4];
  m_rng.get_state(rs);
  h["global_step"] = m_step;
  h["update"] = m_update;
  h["env_generation"] = m_env_generation;
  h["seed"] = m_opt.seed;
  h["rng_state"] = {rs[0], rs[1], rs[2], rs[3]};
  h["config"] = train_config_to_toml(m_config);
  h["obs_count"] = m_obs_stat.count;
  h["obs_mean"] = m_obs_stat.mean;
  h["obs_var"] = m_obs_stat.var;
  h["progress"] = m_progress_rows;
  h["validation"] = m_validation_rows;
  h["value_target"] = m_value_target;
  h["expert_round"] = m_expert_round;
  h["expert"] = m_expert_rows;
  h["dagger"] = m_dagger_rows;
  h["cloned"] = m_cloned;
  nlohmann::json replay = nlohmann::json::array();
  for (const auto& round : m_replay) {
    nlohmann::json r = nlohmann::json::array();
    for (const auto& ep : round) r.push_back(episode_json(ep));
    replay.push_back(r);
  }
  h["replay"] = replay;
  write_framed(path, CKPT_MAGIC, std::move(h), payload);
}

void Trainer::load_checkpoint(const std::string& path) {
  auto [h, payload] = read_framed<CheckpointError>(path, CKPT_MAGIC, "checkpoint");
  auto bad = [&](const std::string& why) {
    return CheckpointError(fmt::format("{}: not a valid checkpoint: {}", path, why));
  };
  try {
    // the recorded configuration resolved by this build (a key added since takes its default);
    // the output keys only decide which files are written and what is validated, so a resume may
    // change them
    std::string cfg = h.at("config").get<std::string>();
    try {
      TrainConfig recorded = train_config_from_toml(cfg, path + " (recorded configuration)");
      adopt_output_keys(recorded.ppo, m_config.ppo);
      cfg = train_config_to_toml(recorded);
    } catch (const ConfigError&) {
      // a key this build no longer knows: compare the text as recorded
    }
    const std::string now = train_config_to_toml(m_config);
    if (cfg != now)
      throw bad("it was written with another configuration than this run's config.toml (" +
                first_difference(cfg, now, "the checkpoint", "config.toml") + ")");
    const auto mean = h.at("obs_mean").get<std::vector<double>>();
    const auto var = h.at("obs_var").get<std::vector<double>>();
    if (mean.size() != m_obs_stat.mean.size() || var.size() != mean.size())
      throw bad("observation statistics have the wrong size");
    std::istringstream is(payload);
    torch::serialize::InputArchive root, model, optim;
    root.load_from(is);
    root.read("model", model);
    root.read("optim", optim);
    m_net->load(model);
    m_optim->load(optim);
    m_step = h.at("global_step").get<std::int64_t>();
    m_update = h.at("update").get<int>();
    m_env_generation = h.at("env_generation").get<std::uint64_t>();
    const auto rs = h.at("rng_state").get<std::vector<std::uint64_t>>();
    if (rs.size() != 4) throw bad("rng_state needs 4 words");
    m_rng.set_state(rs.data());
    m_obs_stat.mean = mean;
    m_obs_stat.var = var;
    m_obs_stat.count = h.at("obs_count").get<double>();
    m_progress_rows = h.at("progress").get<std::vector<std::string>>();
    m_validation_rows = h.at("validation").get<std::vector<std::string>>();
    m_value_target = h.value("value_target", std::string("discounted"));
    if (m_value_target != "discounted" && m_value_target != "return")
      throw bad("header: value_target '" + m_value_target + "' is not one of: discounted, return");
    m_expert_round = h.value("expert_round", 0);
    m_expert_rows = h.value("expert", std::vector<std::string>{});
    m_dagger_rows = h.value("dagger", std::vector<std::string>{});
    m_cloned = h.value("cloned", false);
    m_replay.clear();
    for (const auto& r : h.value("replay", nlohmann::json::array())) {
      std::vector<ExpertEpisode> round;
      for (const auto& e : r) {
        ExpertEpisode ep;
        try {
          ep = episode_from_json(e);
        } catch (const std::invalid_argument& ex) { throw bad(std::string("header: ") + ex.what()); }
        for (const auto& dec : ep.visits)
          for (const auto& [a, n] : dec)
            if (a < 0 || a >= m_net->shape.n_actions || n < 0)
              throw bad(fmt::format("header: replay action {} / visits {} out of range", a, n));
        for (int a : ep.actions)
          if (a < 0 || a >= m_net->shape.n_actions)
            throw bad(fmt::format("header: replay action {} out of range", a));
        round.push_back(std::move(ep));
      }
      m_replay.push_back(std::move(round));
    }
    if (m_expert_round < 0 || m_expert_round > m_config.expert.rounds ||
        (!m_expert_rows.empty() && m_expert_rows.size() != static_cast<std::size_t>(m_expert_round) + 1) ||
        static_cast<int>(m_replay.size()) > std::min(m_expert_round, m_config.expert.replay_rounds))
      throw bad(fmt::format("header: expert round {} with {} rows and {} replayed rounds (edited?)",
                            m_expert_round, m_expert_rows.size(), m_replay.size()));
    // The header is outside the payload's checksum: its counters must agree with each other and
    // with the configuration (every update adds one rollout of samples and one progress row).
    const auto& p = m_config.ppo;
    const std::int64_t per_update = static_cast<std::int64_t>(p.n_steps / p.num_envs) * p.num_envs;
    if (m_update < 0 || m_step != per_update * m_update)
      throw bad(fmt::format("header: global_step {} is not update {} x {} samples per rollout (edited?)",
                            m_step, m_update, per_update));
    if (m_progress_rows.size() != static_cast<std::size_t>(m_update))
      throw bad(fmt::format("header: {} progress rows for {} updates", m_progress_rows.size(), m_update));
    if (m_validation_rows.size() > static_cast<std::size_t>(m_update) + 1)
      throw bad(fmt::format("header: {} validation rows for {} updates", m_validation_rows.size(), m_update));
    auto finite = [](const std::vector<double>& v) {
      return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
    };
    if (!(m_obs_stat.count >= 0.0) || !std::isfinite(m_obs_stat.count) || !finite(mean) || !finite(var) ||
        std::any_of(var.begin(), var.end(), [](double x) { return x < 0.0; }))
      throw bad("header: non-finite or negative observation statistics");
  } catch (const nlohmann::json::exception& e) {
    throw bad(std::string("header: ") + e.what());
  } catch (const c10::Error& e) { throw bad(std::string("network state: ") + e.what_without_backtrace()); }
}

void Trainer::write_progress() const {
  const fs::path dir(m_opt.out_dir);
  std::string csv = std::string(PROGRESS_HEADER) + "\n";
  for (const auto& r : m_progress_rows) csv += r + "\n";
  write_atomic((dir / "progress.csv").string(), csv);
  std::string v = "global_step,update,eval/debris_visited\n";
  for (const auto& r : m_validation_rows) v += r + "\n";
  write_atomic((dir / "validation.csv").string(), v);
  if (!m_expert_rows.empty()) {
    std::string e = std::string(EXPERT_HEADER) + "\n";
    for (const auto& r : m_expert_rows) e += r + "\n";
    write_atomic((dir / "expert.csv").string(), e);
  }
  if (!m_dagger_rows.empty()) {
    std::string g = std::string(DAGGER_HEADER) + "\n";
    for (const auto& r : m_dagger_rows) g += r + "\n";
    write_atomic((dir / "dagger.csv").string(), g);
  }
}

TrainSummary Trainer::run() {
  const auto& p = m_config.ppo;
  const fs::path dir(m_opt.out_dir);
  TrainSummary sum;
  const auto t0 = Clock::now();
  const std::int64_t step0 = m_step;
  ProgressLine progress;
  if (m_opt.progress && m_opt.total_steps > m_step)
    fmt::print(stderr,
               "training {} -> {} steps: {} envs x {} steps per rollout, {} epochs, minibatch {}, lr {}, {} "
               "threads\n",
               m_step, m_opt.total_steps, p.num_envs, p.n_steps / p.num_envs, p.epochs, p.minibatch,
               p.learning_rate, m_opt.threads);
  if (m_opt.progress && p.eval_every > 0)
    fmt::print(stderr, "validation baseline (greedy-greedy, {} scenarios): {:.2f} debris\n", p.eval_cases,
               validate_greedy(p.eval_cases));
  const bool clone_now = p.bc_episodes > 0 && m_step == 0 && !m_cloned && m_expert_rows.empty();
  if (clone_now) {
    const auto tc = Clock::now();
    const auto cs = clone_teacher();
    sum.clone_s = seconds_since(tc);
    if (m_opt.progress)
      fmt::print(
          stderr,
          "cloned {} {} episodes ({:.2f} debris each){}: {} samples in {:.1f} s: cross-entropy {:.4f}, "
          "{:.1f}% matched\n",
          cs.episodes, p.bc_teacher, cs.demo_debris,
          p.bc_dagger_rounds > 0 ? fmt::format(" and {} DAgger rounds", p.bc_dagger_rounds) : "", cs.samples,
          sum.clone_s, cs.loss, 100.0 * cs.accuracy);
    if (p.eval_every > 0 && m_rank == 0) {
      sum.last_validation = validate(p.eval_cases);
      m_validation_rows.push_back(fmt::format("{},{},{:.4f}", m_step, m_update, sum.last_validation));
      if (m_opt.progress)
        fmt::print(stderr, "validation after cloning: {:.2f} debris\n", sum.last_validation);
    }
  }
  auto checkpoint = [&] {
    if (m_rank != 0) return;  // the root writes the run's files
    save_checkpoint((dir / "checkpoint.kckpt").string());
    const MlpPolicy pol = export_policy();
    pol.save((dir / "policy.kpol").string());
    if (p.keep_policies) {
      fs::create_directories(dir / "policies");
      pol.save((dir / "policies" / fmt::format("policy-{}.kpol", m_step)).string());
    }
    write_progress();
  };
  if (clone_now)
    checkpoint();  // the cloned network (a run with --steps 0 ends here; --resume goes on to PPO)
  const auto& ex = m_config.expert;
  if (ex.rounds > 0 && m_expert_round < ex.rounds && m_step == 0) {
    const auto te = Clock::now();
    auto row = [&](const ExpertStats& st) {
      m_expert_rows.push_back(fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{}", st.round, st.episodes,
                                          st.samples, fmt_num(st.expert_debris), fmt_num(st.policy_ce),
                                          fmt_num(st.value_mse), fmt_num(st.agreement), fmt_num(st.val_rl),
                                          fmt_num(st.val_search), fmt_num(st.val_value_mae),
                                          fmt_num(st.search_s), fmt_num(st.fit_s), fmt_num(st.eval_s)));
    };
    if (m_expert_rows.empty()) {
      // round 0: the network expert iteration starts from (the value error "before")
      ExpertStats st0;
      const auto t2 = Clock::now();
      if (m_rank == 0) expert_validation(st0);
      st0.eval_s = seconds_since(t2);
      row(st0);
      if (m_opt.progress)
        fmt::print(stderr,
                   "expert iteration: {} rounds of {} searched episodes ({} simulations per decision); "
                   "initial network: rl-rl {:.2f} debris, value error {:.2f} visits\n",
                   ex.rounds, ex.episodes, ex.simulations, st0.val_rl, st0.val_value_mae);
    }
    while (m_expert_round < ex.rounds) {
      const ExpertStats st = expert_round();
      row(st);
      ++sum.expert_rounds;
      checkpoint();
      if (on_expert_round) on_expert_round(st);
      sum.last_validation = st.val_rl;
      if (m_opt.progress)
        fmt::print(
            stderr,
            "round {}/{}: search {:.2f} debris ({:.0f} s); fit {} samples: cross-entropy {:.3f}, value mse "
            "{:.2f}, {:.1f}% of the search's choices ({:.0f} s); validation rl-rl {:.2f}{}, value error "
            "{:.2f} visits ({:.0f} s)\n",
            st.round, ex.rounds, st.expert_debris, st.search_s, st.samples, st.policy_ce, st.value_mse,
            100.0 * st.agreement, st.fit_s, st.val_rl,
            std::isfinite(st.val_search) ? fmt::format(", rl-mcts {:.2f}", st.val_search) : "",
            st.val_value_mae, st.eval_s);
    }
    sum.expert_s = seconds_since(te);
  }
  while (m_step < m_opt.total_steps) {
    const UpdateStats st = step_update();
    sum.env_s += st.env_s;
    sum.inference_s += st.inference_s;
    sum.update_s += st.update_s;
    ++sum.updates;
    const bool last = m_step >= m_opt.total_steps;
    if (p.eval_every > 0 && (m_update % p.eval_every == 0 || last) && m_rank == 0) {
      sum.last_validation = validate(p.eval_cases);
      m_validation_rows.push_back(fmt::format("{},{},{:.4f}", m_step, m_update, sum.last_validation));
    }
    if (m_update % p.checkpoint_every == 0 || last) checkpoint();
    else if (m_update % 10 == 0 && m_rank == 0) write_progress();
    if (m_opt.progress) {
      const double el = seconds_since(t0);
      const double sps = (m_step - step0) / std::max(1e-9, el);
      const double frac = std::min(1.0, static_cast<double>(m_step) / m_opt.total_steps);
      const int w = 24, fill = static_cast<int>(frac * w);
      auto mean = [](const std::vector<float>& v) {
        return v.empty() ? std::numeric_limits<double>::quiet_NaN()
                         : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
      };
      progress.show(
          fmt::format(
              "[{}{}] {:>10}/{} steps | {:>6.0f} sps | ETA {:>7} | return {:6.2f} | debris {:5.2f}{}   ",
              std::string(fill, '#'), std::string(w - fill, '.'), m_step, m_opt.total_steps, sps,
              fmt_duration((m_opt.total_steps - m_step) / std::max(1e-9, sps)), mean(m_recent_returns),
              mean(m_recent_visited),
              sum.last_validation >= 0 ? fmt::format(" | val {:.2f}", sum.last_validation) : ""),
          last);
    }
  }
  // a run that trained nothing (--steps 0 without cloning or expert rounds) still writes its
  // files: the initial network as a policy (init_policy's weights, widened where set_hidden grew)
  if (!clone_now && sum.expert_rounds == 0 && sum.updates == 0) checkpoint();
  if (m_ranks > 1) {  // every rank must end with the root's network
    sum.weights_checksum = weights_checksum();
    const auto all = dist::gather(fmt::format("{:016x}", sum.weights_checksum));
    for (size_t r = 1; r < all.size(); ++r)
      if (all[r] != all[0])
        throw std::runtime_error(fmt::format(
            "rank {} ends with other weights than rank 0 (checksum {} against {})", r, all[r], all[0]));
  }
  sum.ranks = m_ranks;
  sum.steps = m_step;
  sum.wall_s = seconds_since(t0);
  sum.sps = (m_step - step0) / std::max(1e-9, sum.wall_s);
  sum.peak_rss_kib = peak_rss_kib();
  return sum;
}

}  // namespace kessler::learn
