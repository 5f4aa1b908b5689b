#pragma once
// `kessler train`: masked PPO on the vector environment, with progress output, progress.csv,
// validation evaluations, atomic checkpoints, resume and the exported inference policy.
//
// A run folder holds config.toml (the resolved configuration), checkpoint.kckpt (latest),
// progress.csv, validation.csv and policy.kpol (the exported policy, rewritten at each checkpoint).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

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
  std::int64_t total_steps = 10000000;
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
  double last_validation = -1.0;  // mean debris visited (rl-rl, greedy) on the validation set
  double clone_s = 0.0;           // wall time of behaviour cloning (0 without)
};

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
  CloneStats clone_teacher();

  void save_checkpoint(const std::string& path) const;  // atomic
  void load_checkpoint(const std::string& path);
  [[nodiscard]] MlpPolicy export_policy() const;
  // Mean debris visited by the greedy policy (rl-rl) on `cases` validation scenarios.
  [[nodiscard]] double validate(int cases) const;
  // The same for greedy-greedy (the baseline printed at the start of a run).
  [[nodiscard]] double validate_greedy(int cases) const;

  [[nodiscard]] std::int64_t global_step() const { return m_step; }
  [[nodiscard]] int updates() const { return m_update; }
  [[nodiscard]] const TrainConfig& config() const { return m_config; }
  [[nodiscard]] ActorCritic& net() { return m_net; }
  // Called after each update (tests, custom logging).
  std::function<void(const UpdateStats&)> on_update;

 private:
  struct Rollout;
  struct Demonstrations;
  Demonstrations collect_demonstrations();
  void fit_demonstrations(Demonstrations& d, CloneStats& cs);
  void prepare_obs(const float* raw, float* out, int rows);
  void collect(Rollout& r, UpdateStats& st);
  void record_step(Rollout& r, int t);
  void bootstrap(Rollout& r, UpdateStats& st);
  void update(Rollout& r, UpdateStats& st);
  void log_update(const UpdateStats& st);
  void make_envs();
  void write_progress() const;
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
  std::vector<std::string> m_progress_rows, m_validation_rows;
  std::vector<float> m_recent_returns, m_recent_visited;
};

// Peak resident memory of this process [KiB] (VmHWM), 0 where unavailable.
[[nodiscard]] long peak_rss_kib();

}  // namespace kessler::learn
