#pragma once
// The evaluation protocol (MODEL.md section 8): test cases x trials with common random numbers,
// strategies run in parallel, results written atomically.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/util/io.hpp"

namespace kessler {

struct StrategyParams {
  MctsParams mcts;
  BeamParams beam;
  RolloutConfig rollout;
  LookaheadConfig lookahead;
  std::shared_ptr<const MlpPolicy> policy;  // for the strategies that needs_policy names
  std::string policy_source;                // its file, for messages
  bool rl_sample = false;                   // sample the policy instead of its most likely action
};

// A configuration's search-planner settings (its [mcts] and [beam] tables), no policy.
[[nodiscard]] inline StrategyParams search_params(const Config& c) {
  StrategyParams p;
  p.mcts = c.mcts;
  p.beam = c.beam;
  p.rollout = c.rollout;
  p.lookahead = c.lookahead;
  return p;
}

// Strategy names: rl-rl, rl-greedy, greedy-rl, rl-mcts, rl-beam, rl-rollout, rl-lookahead (these need
// StrategyParams::policy), greedy-greedy, mcts, beam, random. rl-beam is beam search (the [beam] table
// with rl_width and rl_depth) whose deepest level is ranked by the policy's own completion; it also
// decides while a detour is pending (a detour or another target, as rl-rl may). rl-rollout is
// PolicyRollout with the [rollout] table, rl-lookahead PolicyLookahead with the [lookahead] table.
[[nodiscard]] std::vector<std::string> strategy_names();
// The eight that `kessler eval` runs when no list is given (all but rl-beam, rl-rollout and
// rl-lookahead).
[[nodiscard]] std::vector<std::string> default_strategy_names();
[[nodiscard]] std::unique_ptr<Planner> make_planner(const std::string& strategy, const StrategyParams& p);
[[nodiscard]] bool needs_policy(const std::string& strategy);
// The search parameters rl-beam runs with: [beam] with rl_width and rl_depth in place of width and depth.
[[nodiscard]] BeamParams rl_beam_params(const BeamConfig& c);

// Test-set seeds: scenario seeds 1,000,000 + case (training uses seeds below 1,000,000) and
// hazard seeds derived from (scenario seed, trial), identical for every strategy.
inline constexpr std::uint64_t TEST_SEED_BASE = 1000000;
[[nodiscard]] std::uint64_t test_scenario_seed(int test_case);
[[nodiscard]] std::uint64_t test_hazard_seed(int test_case, int trial);

struct EpisodeResult {
  std::string strategy;
  int test_case = 0, trial = 0;
  std::uint64_t scenario_seed = 0, hazard_seed = 0;
  int debris_visited = 0;
  double mission_time_h = 0.0;
  double total_dv_kms = 0.0;
  int collisions = 0, refuels = 0, ca_maneuvers = 0, hazards = 0, decisions = 0;
  std::vector<double> refuel_times_h;
  std::string reason;
  double decision_ms = 0.0;  // mean wall time per decision
  std::string mission;
};

// Runs one episode of a strategy.
[[nodiscard]] EpisodeResult run_episode(const Env& prototype, Planner& planner, const std::string& strategy,
                                        int test_case, int trial, Env* final_state = nullptr);

struct EvalJob {
  std::string strategy;
  int cases = 100;
  int trials = 10;
  int first_case = 0;  // cases first_case .. first_case + cases - 1 (scenario seeds 1,000,000 + k)
};

struct EvalOptions {
  int jobs = 1;
  bool progress = true;
  StrategyParams params;
};

// All episodes, in (job, case, trial) order whatever the number of jobs. Under MPI ranks, on the
// root only: the other ranks return an empty vector.
[[nodiscard]] std::vector<EpisodeResult> evaluate(const Config& config, const std::vector<EvalJob>& jobs,
                                                  const EvalOptions& opt);

struct StrategySummary {
  std::string strategy;
  int episodes = 0, cases = 0;
  double avg = 0, min = 0, max = 0;  // debris visited over all episodes
  double mean_time_h = 0, mean_dv = 0, mean_collisions = 0, mean_refuels = 0, mean_ca = 0, mean_hazards = 0,
         mean_decision_ms = 0;
  struct Case {
    int test_case;
    double avg, min, max;
  };
  std::vector<Case> per_case;
};
[[nodiscard]] std::vector<StrategySummary> summarize(const std::vector<EpisodeResult>& results);

[[nodiscard]] std::string episodes_csv(const std::vector<EpisodeResult>& results);
[[nodiscard]] std::string summary_csv(const std::vector<StrategySummary>& s);
[[nodiscard]] std::string summary_markdown(const std::vector<StrategySummary>& s);

}  // namespace kessler
