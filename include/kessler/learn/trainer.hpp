#pragma once
// `kessler train`: masked PPO on the vector environment, with progress output, progress.csv,
// validation evaluations, atomic checkpoints, resume and the exported inference policy.
//
// A run folder holds config.toml (the resolved configuration), checkpoint.kckpt (latest),
// progress.csv, validation.csv and policy.kpol (the exported policy, rewritten at each checkpoint).

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "kessler/env/vector_env.hpp"
#include "kessler/learn/ppo.hpp"

namespace kessler::learn {

class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Validation scenarios are seeds VALIDATION_SEED_BASE + case: disjoint from training (below
// 1,000,000) and from the test set (1,000,000 + case).
inline constexpr std::uint64_t VALIDATION_SEED_BASE = 2000000;

struct TrainOptions {
  std::string out_dir = "runs/ppo";
  // PPO environment steps in total; -1: 10,000,000, or 0 when [expert] rounds > 0 (expert
  // iteration alone)
  std::int64_t total_steps = -1;
  std::uint64_t seed = 0;
  int threads = 2;
  bool resume = false;
  bool progress = true;      // progress bar on stderr
  std::string command_line;  // recorded in the policy file
};

struct UpdateStats {
  std::int64_t global_step = 0;
  int update = 0;
  double episodic_return = 0.0,
         debris_visited = 0.0;  // mean over episodes finished in this update (NaN if none)
  int episodes = 0;
  double policy_loss = 0.0, value_loss = 0.0, entropy = 0.0, approx_kl = 0.0, clipfrac = 0.0;
  double sps = 0.0, learning_rate = 0.0;
  double env_s = 0.0, inference_s = 0.0, update_s = 0.0;  // wall time of this update's phases
};

struct TrainSummary {
  std::int64_t steps = 0;
  int updates = 0;
  double wall_s = 0.0, env_s = 0.0, inference_s = 0.0, update_s = 0.0;
  double sps = 0.0;
  long peak_rss_kib = 0;
  double last_validation = -1.0;       // mean debris visited (rl-rl, greedy) on the validation set
  double clone_s = 0.0;                // wall time of behaviour cloning (0 without)
  int expert_rounds = 0;               // expert-iteration rounds run in this session
  double expert_s = 0.0;               // their wall time
  int ranks = 1;                       // MPI ranks that trained together (data-parallel)
  std::uint64_t weights_checksum = 0;  // FNV-1a of the final weights, checked equal on every rank
};

// One expert-iteration round's record (a row of expert.csv; round 0 is the initial network).
struct ExpertStats {
  int round = 0;
  int episodes = 0;
  std::int64_t samples = 0;
  double expert_debris = std::numeric_limits<double>::quiet_NaN();  // mean over the round's self-play
  double policy_ce = std::numeric_limits<double>::quiet_NaN();      // last epoch: cross-entropy to the visits
  double value_mse = std::numeric_limits<double>::quiet_NaN();      // last epoch: squared error in visits
  double agreement =
      std::numeric_limits<double>::quiet_NaN();  // share of the most visited root edges matched
  double val_rl = 0.0, val_search = std::numeric_limits<double>::quiet_NaN(), val_value_mae = 0.0;
  double search_s = 0.0, fit_s = 0.0, eval_s = 0.0;
};

// The cloning target at a state when [ppo] bc_temperature > 0 (writes env.n_actions() entries):
// softmax(q / temperature) over the actions whose completion_values(env, completion) are finite,
// or, with a prior ([ppo] bc_prior), softmax(prior's logit + q / temperature) over them: the
// prior's distribution over those actions times exp(q / temperature), normalised. At a pending
// detour a prior's target is its own distribution over the valid actions. Where no value is finite
// otherwise (a pending detour without a prior, nothing affordable) it is one-hot on the teacher's
// label; with label < 0 it then writes nothing and returns false (the caller asks the teacher and
// calls again).
// With `hazards` ([ppo] bc_hazard_seeds > 0) the values are hazard_completion_values(env, completion,
// *hazards->completion, hazards->seeds, hazards->top, derive_seed(env.hazard_seed(),
// Stream::label_hazard, env.steps())) instead: the same state gets the same values.
// With a prior and margin > 0 ([ppo] bc_margin) the target moves off the prior only where the
// prior's own choice (its most probable valid action) is valued and some valued action beats it
// by at least `margin` visits; elsewhere it is the prior's own distribution over the valid actions.
// q is scratch (left holding the values). Returns true when the target was written.
struct LabelHazards {
  Planner* completion = nullptr;  // flies the hazard completions (detours included)
  int seeds = 0, top = 0;
};
bool soft_cloning_target(const Env& env, const MlpPolicy* completion, double temperature, int label,
                         std::vector<double>& q, float* out, const MlpPolicy* prior = nullptr,
                         const LabelHazards* hazards = nullptr, double margin = 0.0);

class Trainer {
 public:
  // With opt.resume, the run folder's checkpoint and config.toml are loaded (config is ignored).
  Trainer(const TrainConfig& config, TrainOptions opt);
  ~Trainer();
  // Trains until opt.total_steps environment steps (counted over all environments).
  TrainSummary run();
  // One rollout and update; returns its statistics (run() calls this in a loop).
  UpdateStats step_update();
  struct CloneStats {
    int episodes = 0;
    std::int64_t samples = 0;
    double demo_debris = 0.0;           // mean debris visited by the demonstrations
    double loss = 0.0, accuracy = 0.0;  // last epoch: cross-entropy, share of the teacher's actions matched
  };
  // Behaviour cloning of the bc_teacher planner's demonstrations (policy cross-entropy with the
  // masks, value regression to the discounted returns) on training scenarios; run() calls it
  // first in a fresh run when bc_episodes > 0.
  // With bc_dagger_rounds > 0 the DAgger rounds follow (one dagger.csv row each).
  CloneStats clone_teacher();

  void save_checkpoint(const std::string& path) const;  // atomic
  void load_checkpoint(const std::string& path);
  [[nodiscard]] MlpPolicy export_policy() const;
  void init_from_policy(const std::string& path);
  // Mean debris visited by the greedy policy (rl-rl) on `cases` validation scenarios.
  [[nodiscard]] double validate(int cases) const;
  // The same for greedy-greedy (the baseline printed at the start of a run).
  [[nodiscard]] double validate_greedy(int cases) const;

  // One expert-iteration round: searched self-play, then the fit; run() calls it before PPO
  // while fewer than [expert] rounds are done.
  ExpertStats expert_round();
  // rl-rl's mean debris on `cases` validation scenarios and the value network's mean absolute
  // error against the rewards that followed in those episodes (in visits).
  [[nodiscard]] std::pair<double, double> validate_with_value(int cases) const;
  // rl-mcts's mean debris on `cases` validation scenarios (parallel over the cases).
  [[nodiscard]] double validate_search(int cases) const;
  [[nodiscard]] int expert_rounds_done() const { return m_expert_round; }
  // FNV-1a 64 of the network's parameters (equal on every MPI rank after each update).
  [[nodiscard]] std::uint64_t weights_checksum() const;

  [[nodiscard]] std::int64_t global_step() const { return m_step; }
  [[nodiscard]] int updates() const { return m_update; }
  [[nodiscard]] const TrainConfig& config() const { return m_config; }
  [[nodiscard]] ActorCritic& net() { return m_net; }
  // Called after each update (tests, custom logging).
  std::function<void(const UpdateStats&)> on_update;
  // Called after each expert-iteration round, once its checkpoint is written.
  std::function<void(const ExpertStats&)> on_expert_round;

 private:
  struct Rollout;
  struct Demonstrations;
  // A searched self-play episode, stored as its seeds, actions and root visits: the states are
  // replayed from them (the environment is deterministic), so a checkpoint holds the replay.
  struct ExpertEpisode {
    std::uint64_t scenario = 0, hazard = 0;
    std::vector<int> actions;
    std::vector<std::vector<std::pair<int, int>>> visits;  // per decision: (action, root visits)
    int visited = 0;
  };
  // An episode in the checkpoint's replay form (JSON); as text it is sent between MPI ranks.
  // episode_from_json checks the form only (std::invalid_argument); the loader checks the ranges.
  static nlohmann::json episode_json(const ExpertEpisode& ep);
  static ExpertEpisode episode_from_json(const nlohmann::json& j);
  void fit_expert(ExpertStats& st);
  void expert_validation(ExpertStats& st);
  // `episodes` episodes on training scenarios from the seed `base` on: flown by the teacher, or by
  // `student` with the teacher's choice in each state it reaches as the label (DAgger).
  Demonstrations collect_demonstrations(int episodes, std::uint64_t base,
                                        std::shared_ptr<const MlpPolicy> student);
  void fit_demonstrations(Demonstrations& d, int epochs, CloneStats& cs);
  void prepare_obs(const float* raw, float* out, int rows);
  void collect(Rollout& r, UpdateStats& st);
  void record_step(Rollout& r, int t);
  void bootstrap(Rollout& r, UpdateStats& st);
  void update(Rollout& r, UpdateStats& st);
  void log_update(const UpdateStats& st);
  void make_envs();
  void write_progress() const;
  void check_ranks() const;
  void sync_weights();
  void allreduce_gradients();
  [[nodiscard]] std::vector<torch::Tensor> parameters_in_order() const;
  TrainConfig m_config;
  TrainOptions m_opt;
  std::shared_ptr<const Catalogue> m_catalogue;  // loaded once: environments, cloning, validation
  ActorCritic m_net{nullptr};
  std::unique_ptr<torch::optim::Adam> m_optim;
  std::unique_ptr<VectorEnv> m_venv;
  Rng m_rng;
  RunningStat m_obs_stat;
  std::int64_t m_step = 0;
  int m_update = 0;
  std::uint64_t m_env_generation = 0;  // bumps on resume so restarted envs get fresh seeds
  bool m_cloned = false;
  std::vector<std::string> m_progress_rows, m_validation_rows, m_expert_rows, m_dagger_rows;
  int m_expert_round = 0;
  std::vector<std::vector<ExpertEpisode>> m_replay;  // the latest replay_rounds rounds
  std::string m_value_target = "discounted";         // what the value network was last fitted to
  std::vector<float> m_recent_returns, m_recent_visited;
  int m_rank = 0, m_ranks = 1;       // MPI rank and ranks (1 without mpirun)
  std::vector<float> m_grad_buffer;  // the flattened gradients reduced over the ranks
};

// Peak resident memory of this process [KiB] (VmHWM), 0 where unavailable.
[[nodiscard]] long peak_rss_kib();

}  // namespace kessler::learn
