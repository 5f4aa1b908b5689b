// Expert iteration (docs/learning.md, "Expert iteration"): searched self-play, then the policy
// fitted to the search's root visits and the value network to the rewards that followed.
#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <numeric>

#include "kessler/learn/trainer.hpp"
#include "kessler/plan/episode.hpp"
#include "kessler/plan/policy_search.hpp"
#include "kessler/util/dist.hpp"
#include "kessler/util/progress.hpp"
#include "kessler/util/thread_pool.hpp"

namespace kessler::learn {

namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The self-play search of a round: the [mcts] planner (first round, first_expert "mcts") or the
// search guided by the current network.
std::unique_ptr<Mcts> expert_planner(const TrainConfig& c, std::shared_ptr<const MlpPolicy> policy) {
  // rl-mcts's parameters (rl_widening) for the guided search, the [mcts] planner's otherwise;
  // the self-play budget in both
  MctsParams p = policy ? rl_mcts_params(c.mcts) : c.mcts;
  p.simulations = c.expert.simulations;
  std::unique_ptr<Mcts> m;
  if (!policy) m = std::make_unique<Mcts>(p);
  else m = std::make_unique<Mcts>(p, std::make_unique<PolicyEvaluator>(policy, c.mcts, c.expert.value_mix));
  m->set_exploration(c.expert.explore_steps);
  return m;
}

// Self-play that plays the network's own choice instead of the search's on a share of the
// decisions (drawn from a generator of its own), telling the search which action was played.
class SelfPlay : public Planner {
 public:
  SelfPlay(std::unique_ptr<Mcts> search, std::shared_ptr<const MlpPolicy> policy, double policy_play)
      : m_search(std::move(search)), m_play(policy ? policy_play : 0.0) {
    if (m_play > 0.0) m_rl = std::make_unique<RlPlanner>(std::move(policy), RlRole::all);
  }
  [[nodiscard]] std::string name() const override { return "expert"; }
  void begin_episode(std::uint64_t seed) override {
    m_search->begin_episode(seed);
    m_rng.reseed(derive_seed(seed, Stream::search, 1));
  }
  [[nodiscard]] int choose(const Env& env) override {
    const int a = m_search->choose(env);
    if (m_play <= 0.0 || m_rng.uniform() >= m_play) return a;
    const int b = m_rl->choose(env);
    if (b != a) m_search->played(b);
    return b;
  }
  [[nodiscard]] const Mcts& search() const { return *m_search; }

 private:
  std::unique_ptr<Mcts> m_search;
  std::unique_ptr<RlPlanner> m_rl;
  double m_play;
  Rng m_rng{0};
};
}  // namespace

nlohmann::json Trainer::episode_json(const ExpertEpisode& ep) {
  nlohmann::json v = nlohmann::json::array();
  for (const auto& dec : ep.visits) {
    std::vector<int> flat;
    for (const auto& [a, n] : dec) flat.insert(flat.end(), {a, n});
    v.push_back(flat);
  }
  return {{"s", ep.scenario}, {"h", ep.hazard}, {"a", ep.actions}, {"v", v}, {"n", ep.visited}};
}

Trainer::ExpertEpisode Trainer::episode_from_json(const nlohmann::json& j) {
  ExpertEpisode ep;
  ep.scenario = j.at("s").get<std::uint64_t>();
  ep.hazard = j.at("h").get<std::uint64_t>();
  ep.actions = j.at("a").get<std::vector<int>>();
  ep.visited = j.at("n").get<int>();
  for (const auto& dec : j.at("v")) {
    const auto flat = dec.get<std::vector<int>>();
    if (flat.size() % 2 != 0) throw std::invalid_argument("replay visits must be (action, visits) pairs");
    std::vector<std::pair<int, int>> d;
    for (std::size_t q = 0; q < flat.size(); q += 2) d.emplace_back(flat[q], flat[q + 1]);
    ep.visits.push_back(std::move(d));
  }
  if (ep.visits.size() != ep.actions.size())
    throw std::invalid_argument("replay visits and actions differ in length");
  return ep;
}

ExpertStats Trainer::expert_round() {
  const auto& ex = m_config.expert;
  ExpertStats st;
  st.round = m_expert_round + 1;
  const bool guided = m_expert_round > 0 || ex.first_expert == "policy";
  const std::shared_ptr<const MlpPolicy> policy =
      guided ? std::make_shared<const MlpPolicy>(export_policy()) : nullptr;
  // self-play: episode k of round r has its own seeds, so the result is independent of threads
  const auto t0 = Clock::now();
  std::vector<ExpertEpisode> eps(ex.episodes);
  const std::uint64_t base = derive_seed(m_opt.seed, Stream::expert, static_cast<std::uint64_t>(st.round));
  const int threads = std::max(1, std::min(m_opt.threads, ex.episodes));
  std::vector<std::unique_ptr<SelfPlay>> planners(threads);
  std::vector<std::unique_ptr<Env>> envs(threads);
  std::atomic<int> done{0};
  std::atomic<long> visited{0};
  std::mutex print;
  ProgressLine progress;
  // over MPI ranks the episodes are handed out by the root and the other ranks' come back
  // serialised; the root fits the network and sends its weights to every rank
  const bool remote = m_rank != 0;
  auto show = [&] {
    if (!m_opt.progress) return;
    const int d = done.load();
    const double el = seconds_since(t0);
    std::lock_guard<std::mutex> lk(print);
    progress.show(
        fmt::format("expert round {}/{}: {}/{} searched episodes | {:.2f} debris | {:.0f} s, ETA {:.0f} s   ",
                    st.round, ex.rounds, d, ex.episodes, static_cast<double>(visited) / d, el,
                    el / d * (ex.episodes - d)),
        d == ex.episodes);
  };
  dist::for_items(
      ex.episodes, threads,
      [&](int k, int w) -> std::string {
        if (!planners[w]) {
          planners[w] = std::make_unique<SelfPlay>(expert_planner(m_config, policy), policy, ex.policy_play);
          envs[w] = std::make_unique<Env>(m_config, m_catalogue);
          envs[w]->set_recording(false);
        }
        Env& env = *envs[w];
        SelfPlay& planner = *planners[w];
        ExpertEpisode ep;
        const std::uint64_t raw = base + static_cast<std::uint64_t>(k);
        ep.scenario = raw % static_cast<std::uint64_t>(m_config.ppo.train_seeds);
        ep.hazard = Env::default_hazard_seed(raw);
        env.reset(ep.scenario, ep.hazard);
        EpisodeHooks hooks;
        hooks.before_step = [&](const Env&, int a) {
          ep.actions.push_back(a);
          ep.visits.push_back(planner.search().root_visits());
        };
        (void)play_episode(env, planner, derive_seed(raw, Stream::planner), hooks);
        ep.visited = env.visited_count();
        if (remote) return episode_json(ep).dump();
        eps[k] = std::move(ep);
        return {};
      },
      [&](int k, std::string&& text) {  // on the root; text is empty for its own episodes
        if (!text.empty()) eps[k] = episode_from_json(nlohmann::json::parse(text));
        visited += eps[k].visited;
        ++done;
        show();
      });
  st.search_s = seconds_since(t0);
  st.episodes = ex.episodes;
  st.expert_debris = static_cast<double>(visited) / std::max(1, ex.episodes);
  const auto t1 = Clock::now();
  if (m_rank == 0) {  // the root holds the episodes (every episode, on any rank count)
    m_replay.push_back(std::move(eps));
    while (static_cast<int>(m_replay.size()) > ex.replay_rounds) m_replay.erase(m_replay.begin());
    fit_expert(st);
  }
  m_value_target = "return";
  sync_weights();  // the root's fitted network on every rank
  st.fit_s = seconds_since(t1);
  ++m_expert_round;
  const auto t2 = Clock::now();
  if (m_rank == 0) expert_validation(st);
  st.eval_s = seconds_since(t2);
  return st;
}

// Replays the stored episodes into dense samples, then fits the policy to the visit
// distributions (cross-entropy over the valid actions) and the value to the rewards to come.
void Trainer::fit_expert(ExpertStats& st) {
  const auto& ex = m_config.expert;
  const int O = m_net->shape.obs_size, A = m_net->shape.n_actions;
  std::vector<float> obs, target, ret;
  std::vector<std::uint8_t> masks;
  std::vector<std::int64_t> played;
  Env env(m_config, m_catalogue);
  env.set_recording(false);
  std::vector<float> o(O), rew;
  for (const auto& round : m_replay)
    for (const ExpertEpisode& ep : round) {
      env.reset(ep.scenario, ep.hazard);
      rew.clear();
      for (std::size_t t = 0; t < ep.actions.size(); ++t) {
        if (env.done())
          throw std::logic_error("expert replay: the episode ended before its recorded actions");
        env.observe(o.data());
        obs.insert(obs.end(), o.begin(), o.end());
        const auto& m = env.action_mask();
        masks.insert(masks.end(), m.begin(), m.end());
        std::vector<float> pi(A, 0.0f);
        double n = 0.0;
        for (const auto& [a, v] : ep.visits[t])
          if (m[a]) {
            pi[a] += static_cast<float>(v);
            n += v;
          }
        if (n <= 0.0) pi[ep.actions[t]] = 1.0f, n = 1.0;  // no search at this state: the action played
        for (float& x : pi) x = static_cast<float>(x / n);
        target.insert(target.end(), pi.begin(), pi.end());
        played.push_back(ep.actions[t]);
        rew.push_back(static_cast<float>(env.step(ep.actions[t]).reward));
      }
      if (!env.done() || env.visited_count() != ep.visited)
        throw std::logic_error("expert replay: the replayed episode differs from the one searched");
      float run = 0.0f;
      std::vector<float> r(rew.size());
      for (int t = static_cast<int>(rew.size()) - 1; t >= 0; --t) r[t] = run += rew[t];
      ret.insert(ret.end(), r.begin(), r.end());
    }
  const int B = static_cast<int>(played.size());
  st.samples = B;
  if (B == 0) return;
  if (m_config.ppo.norm_obs) {
    // the statistics follow the newest round's states only (the older ones were counted before)
    const std::size_t fresh = [&] {
      std::size_t n = 0;
      for (const auto& ep : m_replay.back()) n += ep.actions.size();
      return n;
    }();
    m_obs_stat.update(obs.data() + (static_cast<std::size_t>(B) - fresh) * O, static_cast<int>(fresh), O);
    m_obs_stat.normalise(obs.data(), obs.data(), B, O);
  }
  const auto b_obs = torch::from_blob(obs.data(), {B, O}, torch::kFloat32);
  const auto b_mask = torch::from_blob(masks.data(), {B, A}, torch::kUInt8).to(torch::kBool);
  const auto b_pi = torch::from_blob(target.data(), {B, A}, torch::kFloat32);
  const auto b_ret = torch::from_blob(ret.data(), {B}, torch::kFloat32);
  torch::optim::Adam opt(m_net->parameters(),
                         torch::optim::AdamOptions(ex.learning_rate).eps(m_config.ppo.adam_eps));
  m_net->train();
  const int mb = std::min(ex.minibatch, B);
  std::vector<std::int64_t> perm(B);
  for (int epoch = 0; epoch < ex.epochs; ++epoch) {
    std::iota(perm.begin(), perm.end(), 0);
    for (int k = B - 1; k > 0; --k) std::swap(perm[k], perm[m_rng.below(static_cast<std::uint64_t>(k) + 1)]);
    double ce_sum = 0.0, vl_sum = 0.0, hit = 0.0;
    int n = 0;
    for (int s0 = 0; s0 + mb <= B; s0 += mb) {
      const auto idx = torch::from_blob(perm.data() + s0, {mb}, torch::kInt64);
      auto [logits, v] = m_net->forward(b_obs.index_select(0, idx));
      const auto m = b_mask.index_select(0, idx);
      const auto lp = torch::where(m, masked_log_softmax(logits, m), torch::zeros({}, logits.options()));
      const auto ce = -(b_pi.index_select(0, idx) * lp).sum(1).mean();
      const auto vl = (v - b_ret.index_select(0, idx)).pow(2).mean();
      const auto loss = ce + ex.value_weight * vl;
      opt.zero_grad();
      loss.backward();
      opt.step();
      ce_sum += ce.item<double>();
      vl_sum += vl.item<double>();
      const auto greedy = torch::where(m, logits, torch::full({}, -1e30, logits.options())).argmax(1);
      hit += (greedy == b_pi.index_select(0, idx).argmax(1)).to(torch::kFloat64).mean().item<double>();
      ++n;
    }
    st.policy_ce = ce_sum / std::max(1, n);
    st.value_mse = vl_sum / std::max(1, n);
    st.agreement = hit / std::max(1, n);
  }
  m_value_target = "return";
}

std::pair<double, double> Trainer::validate_with_value(int cases) const {
  const auto policy = std::make_shared<const MlpPolicy>(export_policy());
  RlPlanner planner(policy, RlRole::all);
  Env env(m_config, m_catalogue);
  env.set_recording(false);
  std::vector<float> o(policy->info().obs_size);
  double debris = 0.0, err = 0.0;
  long states = 0;
  for (int c = 0; c < cases; ++c) {
    const std::uint64_t s = VALIDATION_SEED_BASE + static_cast<std::uint64_t>(c);
    env.reset(s, Env::default_hazard_seed(s));
    std::vector<double> pred, rew;
    EpisodeHooks hooks;
    hooks.before_step = [&](const Env& now, int) {
      now.observe(o.data());
      pred.push_back(policy->value(o.data()));
    };
    hooks.after_step = [&](const StepResult& r) { rew.push_back(r.reward); };
    (void)play_episode(env, planner, s, hooks);
    double togo = 0.0;
    for (int t = static_cast<int>(rew.size()) - 1; t >= 0; --t) {
      togo += rew[t];
      err += std::abs(pred[t] - togo);
      ++states;
    }
    debris += env.visited_count();
  }
  return {debris / std::max(1, cases), err / std::max<long>(1, states)};
}

double Trainer::validate_search(int cases) const {
  const auto policy = std::make_shared<const MlpPolicy>(export_policy());
  std::vector<int> visited(cases);
  const int threads = std::max(1, std::min(m_opt.threads, cases));
  std::vector<std::unique_ptr<Mcts>> planners(threads);
  parallel_items(cases, threads, [&](int c, int w) {
    if (!planners[w]) planners[w] = make_rl_mcts(policy, m_config.mcts);
    Env env(m_config, m_catalogue);
    env.set_recording(false);
    const std::uint64_t s = VALIDATION_SEED_BASE + static_cast<std::uint64_t>(c);
    env.reset(s, Env::default_hazard_seed(s));
    (void)play_episode(env, *planners[w], s);
    visited[c] = env.visited_count();
  });
  return std::accumulate(visited.begin(), visited.end(), 0.0) / std::max(1, cases);
}

void Trainer::expert_validation(ExpertStats& st) {
  const int cases = m_config.ppo.eval_cases;
  std::tie(st.val_rl, st.val_value_mae) = validate_with_value(cases);
  if (m_config.expert.eval_search) st.val_search = validate_search(cases);
}

}  // namespace kessler::learn
