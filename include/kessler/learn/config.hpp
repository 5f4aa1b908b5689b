#pragma once
// The learning layer's configuration: the [ppo] table of a Kessler TOML file (docs/learning.md).
// The mission layer reads every other table and skips this one.

#include <string>
#include <vector>

#include "kessler/mission/config.hpp"

namespace kessler {

// Masked PPO (MODEL.md section 9). The paper's values are the defaults; the unstated ones are
// documented choices (docs/learning.md).
struct PpoConfig {
  double learning_rate = 5e-6;  // Adam step size (paper)
  int num_envs = 16;            // environments stepped together
  int n_steps = 2048;           // samples per rollout, all environments together (paper)
  int epochs = 10;              // passes over each rollout
  int minibatch = 512;          // samples per gradient step
  double gamma = 0.99;          // discount (paper)
  double gae_lambda = 0.95;     // GAE lambda
  double clip = 0.2;            // surrogate clip range (paper)
  double ent_coef = 0.01;       // entropy bonus
  double vf_coef = 0.5;         // value loss weight
  double max_grad_norm = 0.5;   // global gradient-norm clip
  double adam_eps = 1e-5;
  std::string network = "mlp";  // policy network: "mlp" (paper) or "set" (shared per-debris scorer)
  int set_hidden = 64;          // units of the "set" network's per-debris layers
  int hidden = 256;             // units per hidden layer (paper: 2 x 256 tanh)
  int layers = 2;
  bool ortho_init = true;                    // orthogonal initialisation (gain sqrt 2; heads 0.01 and 1)
  bool norm_adv = true;                      // normalise advantages per minibatch
  bool norm_obs = false;                     // running mean / variance normalisation of observations
  bool anneal_lr = false;                    // linear learning-rate decay to 0
  double target_kl = 0.0;                    // stop an update's epochs early above this KL (0: off)
  int train_seeds = 1000000;                 // distinct training scenarios (seeds wrap modulo this)
  int bc_episodes = 0;                       // demonstration episodes cloned before PPO (0: off)
  std::string bc_teacher = "greedy-greedy";  // the planner cloned: "greedy-greedy", "beam" or "mcts"
  int bc_epochs = 10;                        // passes over the demonstrations
  double bc_learning_rate = 1e-3;            // Adam step size of the cloning phase
  // DAgger after the cloning (Ross et al. 2011): rounds in which the network flies bc_dagger_episodes
  // episodes, the teacher labels every state it reaches, and the network is refitted on all the
  // labels so far for bc_dagger_epochs passes.
  int bc_dagger_rounds = 0;
  int bc_dagger_episodes = 2000;
  int bc_dagger_epochs = 5;
  // > 0: the policy is fitted to softmax(completion visits / this) over the affordable Visit and
  // Refuel actions (completion_values: greedy's completion, or for bc_teacher = "rl-beam" the initial
  // policy's) instead of the teacher's one choice; the teacher still flies the cloning episodes
  // and labels pending detours. 0: the teacher's choice (one-hot).
  double bc_temperature = 0.0;
  // With bc_temperature > 0: weight the soft target by init_policy's own distribution over the same
  // actions, pi_init(a) exp(q(a) / T) normalised (the KL-regularised improvement step of MPO,
  // Abdolmaleki et al. 2018): where the completions tie, the initial policy's preference stays the
  // target, and only a completion that visits more moves it. Needs init_policy.
  bool bc_prior = false;
  // With bc_temperature > 0 and bc_hazard_seeds = K > 0: the bc_hazard_top actions of the largest
  // completion values are valued again by the mean visits of K completions that fly with hazards
  // (hazard_completion_values: fresh hazard streams, the completion's own detours; rl-beam: the
  // initial policy flies them, otherwise greedy-greedy), and the target covers only those actions.
  // The hazard-free completions rank a detour-free future; these value the one the policy meets.
  int bc_hazard_seeds = 0;
  int bc_hazard_top = 8;
  // With bc_prior: > 0 moves the target off the initial policy only where a valued action beats the
  // policy's own choice by at least this many visits (and that choice is valued); elsewhere the
  // target is the policy's own distribution. An imitation that misses part of its labels then
  // errs towards the initial policy, not towards another action (docs/learning.md).
  double bc_margin = 0.0;
  std::string init_policy;    // start from this .kpol's weights ("": fresh initialisation)
  int checkpoint_every = 50;  // updates between checkpoints
  // Also keep each checkpoint's policy as policies/policy-STEP.kpol in the run folder (weight
  // averages of a run's checkpoints, docs/learning.md).
  bool keep_policies = false;
  int eval_every = 50;        // updates between validation evaluations (0: off)
  int eval_cases = 20;        // validation scenarios (seeds 2,000,000 + case)
};

// Expert iteration (docs/learning.md, "Expert iteration"): rounds of searched self-play on
// training scenarios; the policy is fitted to the search's root visit distribution and the value
// network to the rewards that followed; each round searches with the network of the last. PPO
// (the [ppo] table) may fine-tune afterwards (kessler train --steps).
struct ExpertConfig {
  int rounds = 0;                     // 0: off (pure PPO, or cloning then PPO)
  int episodes = 400;                 // searched self-play episodes per round
  int simulations = 100;              // search simulations per self-play decision
  std::string first_expert = "mcts";  // round 1's search: "mcts" (the [mcts] planner) or "policy"
  double value_mix = 0.5;             // leaf value of the policy-guided search: (1 - x) network + x rollout
  int explore_steps = 8;              // decisions drawn from the visit counts at the start of an episode
  double policy_play = 0.0;  // share of self-play decisions that play the network's own choice (DAgger)
  int replay_rounds = 2;     // rounds whose episodes each fit uses (the latest ones)
  int epochs = 8;            // passes over the replayed samples per round
  int minibatch = 256;
  double learning_rate = 1e-3;  // Adam step size of the fits
  double value_weight = 1.0;    // value loss weight (mean squared error in visits)
  bool eval_search = true;      // validate rl-mcts too after each round
};

// A mission configuration plus the learning keys: what a training run reads from its TOML file.
struct TrainConfig : Config {
  PpoConfig ppo;
  ExpertConfig expert;
  TrainConfig() = default;
  explicit TrainConfig(const Config& mission) : Config(mission) {}
};

std::vector<ConfigField> ppo_fields(PpoConfig& p);
std::vector<ConfigField> expert_fields(ExpertConfig& e);
// The [ppo] keys that decide only which files a run writes and what it validates, never what it
// trains (checkpoint_every, keep_policies, eval_every, eval_cases): a resume may change them.
[[nodiscard]] const std::vector<std::string>& ppo_output_keys();
// `to` with the output keys (ppo_output_keys) of `from`; every other key stays as it was.
void adopt_output_keys(PpoConfig& to, const PpoConfig& from);
// The tables of the learning layer ([ppo], [expert]).
[[nodiscard]] std::vector<std::string> learning_tables();
// Cross-field checks of [ppo]; throws ConfigError naming the source.
void validate(const PpoConfig& p, const std::string& source = "<config>");
// Why bc_teacher = "rl-beam" or "rl-lookahead" or bc_prior cannot run (they need init_policy), or "" when they can (or
// are not used).
[[nodiscard]] std::string rl_beam_teacher_problem(const PpoConfig& p);
// Both layers' tables from TOML text (errors name the source, line, table and key).
[[nodiscard]] TrainConfig train_config_from_toml(const std::string& text, const std::string& source,
                                                 TrainConfig base = {});
[[nodiscard]] TrainConfig load_train_config(const std::string& path, TrainConfig base = {});
// The mission tables, then [ppo] and [expert]; loads back unchanged.
[[nodiscard]] std::string train_config_to_toml(const TrainConfig& c);

}  // namespace kessler
