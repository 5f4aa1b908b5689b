#include "kessler/learn/config.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <type_traits>
#include <variant>

namespace kessler {

std::vector<ConfigField> ppo_fields(PpoConfig& p) {
  return {
      {"ppo", "learning_rate", &p.learning_rate, 0, 1, "Adam step size (paper 5e-6)", {}},
      {"ppo", "num_envs", &p.num_envs, 1, 4096, "environments stepped together", {}},
      {"ppo",
       "n_steps",
       &p.n_steps,
       1,
       1 << 24,
       "samples per rollout, all environments together (paper 2048); a multiple of num_envs",
       {}},
      {"ppo", "epochs", &p.epochs, 1, 1000, "passes over each rollout", {}},
      {"ppo", "minibatch", &p.minibatch, 1, 1 << 24, "samples per gradient step", {}},
      {"ppo", "gamma", &p.gamma, 0, 1, "discount factor", {}},
      {"ppo", "gae_lambda", &p.gae_lambda, 0, 1, "GAE lambda", {}},
      {"ppo", "clip", &p.clip, 0, 10, "clip range of the probability ratio", {}},
      {"ppo", "ent_coef", &p.ent_coef, 0, 10, "entropy bonus weight (masked actions excluded)", {}},
      {"ppo", "vf_coef", &p.vf_coef, 0, 100, "value loss weight", {}},
      {"ppo", "max_grad_norm", &p.max_grad_norm, 0, 1e6, "global gradient-norm clip (0: off)", {}},
      {"ppo", "adam_eps", &p.adam_eps, 0, 1, "Adam epsilon", {}},
      {"ppo",
       "network",
       &p.network,
       0,
       0,
       "policy network: \"mlp\" (the paper's), \"set\" (one scorer shared by all debris), \"attn\" (set "
       "with self-attention over the debris) or \"attn2\" (attn with a second attention after the second "
       "layer), docs/learning.md",
       {"mlp", "set", "attn", "attn2"}},
      {"ppo",
       "set_hidden",
       &p.set_hidden,
       1,
       4096,
       "units of each of the two per-debris layers of the \"set\", \"attn\" and \"attn2\" networks",
       {}},
      {"ppo",
       "hidden",
       &p.hidden,
       1,
       65536,
       "units per hidden layer (tanh), policy and value networks alike",
       {}},
      {"ppo", "layers", &p.layers, 1, 16, "hidden layers per network", {}},
      {"ppo",
       "ortho_init",
       &p.ortho_init,
       0,
       0,
       "orthogonal initialisation (hidden gain sqrt 2, policy head 0.01, value head 1)",
       {}},
      {"ppo", "norm_adv", &p.norm_adv, 0, 0, "normalise advantages per minibatch", {}},
      {"ppo", "norm_obs", &p.norm_obs, 0, 0, "running mean / variance normalisation of observations", {}},
      {"ppo", "anneal_lr", &p.anneal_lr, 0, 0, "decay the learning rate linearly to 0 over the run", {}},
      {"ppo",
       "target_kl",
       &p.target_kl,
       0,
       100,
       "stop an update's epochs early when approx KL exceeds this (0: off)",
       {}},
      {"ppo",
       "train_seeds",
       &p.train_seeds,
       1,
       1000000,
       "distinct training scenarios; seeds wrap modulo this (below the test seeds)",
       {}},
      {"ppo",
       "bc_episodes",
       &p.bc_episodes,
       0,
       10000000,
       "demonstration episodes cloned (policy and value) before PPO; 0: pure PPO",
       {}},
      {"ppo",
       "bc_teacher",
       &p.bc_teacher,
       0,
       0,
       "planner whose decisions are cloned (with the [mcts] / [beam] / [lookahead] tables' settings; rl-beam "
       "and rl-lookahead search the completions of [ppo] init_policy)",
       {"greedy-greedy", "beam", "mcts", "rl-beam", "rl-lookahead"}},
      {"ppo", "bc_epochs", &p.bc_epochs, 1, 1000, "passes over the demonstrations", {}},
      {"ppo", "bc_learning_rate", &p.bc_learning_rate, 0, 1, "Adam step size of the cloning phase", {}},
      {"ppo",
       "bc_dagger_rounds",
       &p.bc_dagger_rounds,
       0,
       1000,
       "DAgger rounds after the cloning: the network flies, the teacher labels its states, refit on all "
       "labels",
       {}},
      {"ppo",
       "bc_dagger_episodes",
       &p.bc_dagger_episodes,
       1,
       10000000,
       "episodes flown per DAgger round",
       {}},
      {"ppo",
       "bc_dagger_epochs",
       &p.bc_dagger_epochs,
       1,
       1000,
       "passes over all labels after each DAgger round",
       {}},
      {"ppo",
       "bc_temperature",
       &p.bc_temperature,
       0,
       100,
       "> 0: fit the policy to softmax(completion visits / this) over the affordable actions (greedy's "
       "completion; rl-beam: init_policy's) instead of the teacher's choice; 0: the teacher's choice",
       {}},
      {"ppo",
       "bc_prior",
       &p.bc_prior,
       0,
       0,
       "with bc_temperature > 0: the target is init_policy's distribution times exp(completion visits / "
       "bc_temperature), normalised; at a pending detour its own distribution (needs init_policy)",
       {}},
      {"ppo",
       "bc_hazard_seeds",
       &p.bc_hazard_seeds,
       0,
       1000,
       "with bc_temperature > 0: value the bc_hazard_top best actions again by the mean visits of this many "
       "completions flown with hazards (their own detours), the target covering only them; 0: the "
       "hazard-free completions",
       {}},
      {"ppo",
       "bc_hazard_top",
       &p.bc_hazard_top,
       1,
       1000,
       "with bc_hazard_seeds > 0: actions valued again with hazards (the best by the hazard-free "
       "completions)",
       {}},
      {"ppo",
       "bc_margin",
       &p.bc_margin,
       0,
       100,
       "with bc_prior: > 0 moves the target off init_policy only where a valued action beats its own choice "
       "by at least this many visits; elsewhere the target is init_policy's own distribution; 0: everywhere",
       {}},
      {"ppo",
       "init_policy",
       &p.init_policy,
       0,
       0,
       "policy file (.kpol) whose weights a new run starts from (same network and mission; a \"set\" policy "
       "starts an \"attn\" network, a smaller set_hidden a larger one); \"\": fresh",
       {}},
      {"ppo", "checkpoint_every", &p.checkpoint_every, 1, 1000000, "updates between checkpoints", {}},
      {"ppo",
       "keep_policies",
       &p.keep_policies,
       0,
       0,
       "also keep each checkpoint's policy as policies/policy-STEP.kpol in the run folder (weight averages)",
       {}},
      {"ppo", "eval_every", &p.eval_every, 0, 1000000, "updates between validation evaluations (0: off)", {}},
      {"ppo", "eval_cases", &p.eval_cases, 1, 100000, "validation scenarios (seeds 2,000,000 + case)", {}},
  };
}

const std::vector<std::string>& ppo_output_keys() {
  static const std::vector<std::string> keys{"checkpoint_every", "keep_policies", "eval_every", "eval_cases"};
  return keys;
}

void adopt_output_keys(PpoConfig& to, const PpoConfig& from) {
  PpoConfig source = from;
  auto dst = ppo_fields(to);
  const auto src = ppo_fields(source);
  const auto& keys = ppo_output_keys();
  for (std::size_t i = 0; i < dst.size(); ++i) {
    if (std::find(keys.begin(), keys.end(), dst[i].key) == keys.end()) continue;
    std::visit(
        [](auto* d, auto* s) {
          if constexpr (std::is_same_v<decltype(d), decltype(s)>) *d = *s;
        },
        dst[i].value, src[i].value);
  }
}

std::vector<ConfigField> expert_fields(ExpertConfig& e) {
  return {
      {"expert", "rounds", &e.rounds, 0, 100000, "expert-iteration rounds before PPO (0: off)", {}},
      {"expert", "episodes", &e.episodes, 1, 10000000, "searched self-play episodes per round", {}},
      {"expert", "simulations", &e.simulations, 1, 1000000, "search simulations per self-play decision", {}},
      {"expert",
       "first_expert",
       &e.first_expert,
       0,
       0,
       "round 1's search: \"mcts\" (the [mcts] planner) or \"policy\" (guided by the initial network)",
       {"mcts", "policy"}},
      {"expert",
       "value_mix",
       &e.value_mix,
       0,
       1,
       "self-play leaf value: (1 - this) x value network + this x rollout evaluator",
       {}},
      {"expert",
       "explore_steps",
       &e.explore_steps,
       0,
       100000,
       "decisions drawn in proportion to the root visits at the start of each self-play episode",
       {}},
      {"expert",
       "policy_play",
       &e.policy_play,
       0,
       1,
       "share of self-play decisions (after round 1) that play the network's own choice; the search's "
       "visits are the target at every state (DAgger: the reactive policy learns on its own states)",
       {}},
      {"expert",
       "replay_rounds",
       &e.replay_rounds,
       1,
       1000,
       "latest rounds whose episodes each fit uses",
       {}},
      {"expert", "epochs", &e.epochs, 1, 1000, "passes over the replayed samples per round", {}},
      {"expert", "minibatch", &e.minibatch, 1, 1 << 24, "samples per gradient step", {}},
      {"expert", "learning_rate", &e.learning_rate, 0, 1, "Adam step size of the fits", {}},
      {"expert", "value_weight", &e.value_weight, 0, 1e6, "value loss weight (squared error in visits)", {}},
      {"expert",
       "eval_search",
       &e.eval_search,
       0,
       0,
       "validate rl-mcts as well as rl-rl after each round",
       {}},
  };
}

std::vector<std::string> learning_tables() { return {"ppo", "expert"}; }

void validate(const PpoConfig& p, const std::string& source) {
  auto fail = [&](const std::string& m) { throw ConfigError(source + ": " + m); };
  if (p.minibatch > p.n_steps)
    fail(fmt::format("[ppo] minibatch ({}) must not exceed n_steps ({})", p.minibatch, p.n_steps));
  if (p.n_steps % p.num_envs != 0)
    fail(fmt::format("[ppo] n_steps ({}) must be a multiple of num_envs ({})", p.n_steps, p.num_envs));
  if (const std::string why = rl_beam_teacher_problem(p); !why.empty()) fail(why);
  if (p.bc_margin > 0.0 && !(p.bc_temperature > 0.0 && p.bc_prior))
    fail(
        fmt::format("[ppo] bc_margin = {} compares with the initial policy's choice: set [ppo] bc_prior = "
                    "true and bc_temperature > 0",
                    p.bc_margin));
  if (p.bc_hazard_seeds > 0 && !(p.bc_temperature > 0.0))
    fail(fmt::format("[ppo] bc_hazard_seeds = {} values the soft target: set [ppo] bc_temperature > 0",
                     p.bc_hazard_seeds));
}

std::string rl_beam_teacher_problem(const PpoConfig& p) {
  if ((p.bc_teacher == "rl-beam" || p.bc_teacher == "rl-lookahead") && p.bc_episodes > 0 &&
      p.init_policy.empty())
    return fmt::format(
        "[ppo] bc_teacher = \"{}\" searches the completions of a trained policy: set [ppo] init_policy",
        p.bc_teacher);
  if (p.bc_prior && p.bc_temperature > 0.0 && p.bc_episodes > 0 && p.init_policy.empty())
    return "[ppo] bc_prior = true weights the soft target by the initial policy's distribution: set [ppo] "
           "init_policy";
  return {};
}

TrainConfig train_config_from_toml(const std::string& text, const std::string& source, TrainConfig base) {
  TrainConfig c(config_from_toml(text, source, static_cast<const Config&>(base), learning_tables()));
  c.ppo = base.ppo;
  c.expert = base.expert;
  auto fields = ppo_fields(c.ppo);
  for (auto& f : expert_fields(c.expert)) fields.push_back(std::move(f));
  read_fields(text, source, fields, config_tables());
  validate(c.ppo, source);
  return c;
}

TrainConfig load_train_config(const std::string& path, TrainConfig base) {
  return train_config_from_toml(read_config_file(path), path, std::move(base));
}

std::string train_config_to_toml(const TrainConfig& cc) {
  PpoConfig p = cc.ppo;
  ExpertConfig e = cc.expert;
  return config_to_toml(cc) + fields_to_toml(ppo_fields(p)) + fields_to_toml(expert_fields(e));
}

}  // namespace kessler
