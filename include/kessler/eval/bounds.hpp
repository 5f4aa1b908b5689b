#pragma once
// kessler bound's protocol: bounds for a range of test cases (in parallel, rows written as cases
// finish), bounds.csv, and each strategy's gap to the best known mission and to the bound.

#include <functional>
#include <string>
#include <vector>

#include "kessler/eval/evaluate.hpp"
#include "kessler/plan/bound.hpp"

namespace kessler {

struct BoundJob {
  int cases = 100, first_case = 0;
  int jobs = 1;
  bool progress = true;
  BoundOptions options;
};

// Bounds for cases first_case .. first_case + cases - 1, in case order. `done` is called (under a
// lock, in completion order, on the root) with every finished case; `known` holds cases already
// done. Under MPI ranks the rows are returned on the root only (an empty vector elsewhere).
[[nodiscard]] std::vector<BoundResult> bound_cases(const Config& config, const BoundJob& job,
                                                   const std::function<void(const BoundResult&)>& done = {},
                                                   const std::vector<BoundResult>& known = {});

// kessler bound --trials N: per-trial bounds (bound_trials) for trials 0 .. N - 1 of every case, with
// the evaluation's hazard seeds; job.options.time_limit_s is per case (all its trials together).
// `hazard_free` (optional) holds bounds.csv rows whose missions start the searches; `known` holds
// trials already done (a case is kept when all its N trials are). `done` gets each case's trials.
[[nodiscard]] std::vector<TrialBoundResult> bound_cases_trials(
    const Config& config, const BoundJob& job, int trials,
    const std::function<void(const std::vector<TrialBoundResult>&)>& done = {},
    const std::vector<TrialBoundResult>& known = {}, const std::vector<BoundResult>& hazard_free = {});
[[nodiscard]] std::string trials_csv(const std::vector<TrialBoundResult>& rows, double time_limit_s);
// Reads trials.csv; errors name the file and line.
[[nodiscard]] std::vector<TrialBoundResult> read_trials_csv(const std::string& path,
                                                            double* time_limit_s = nullptr);
[[nodiscard]] std::string trials_markdown(const std::vector<TrialBoundResult>& rows);

// Per strategy, over its episodes whose trial has a row: the episode's debris against the trial's
// best known and bound.
struct TrialGap {
  std::string strategy;
  int episodes = 0;
  double avg = 0, best_known = 0, upper_bound = 0;  // means over the episodes
  int above_best = 0;                               // episodes that beat their trial's best known
  int above_bound = 0;                              // episodes above their trial's bound (a bug if ever > 0)
};
[[nodiscard]] std::vector<TrialGap> trial_gaps(const std::vector<EpisodeResult>& episodes,
                                               const std::vector<TrialBoundResult>& trials);
[[nodiscard]] std::string trial_gaps_markdown(const std::vector<TrialGap>& gaps);

[[nodiscard]] std::string bounds_csv(const std::vector<BoundResult>& rows, double time_limit_s);
// Reads bounds.csv; errors name the file and line.
[[nodiscard]] std::vector<BoundResult> read_bounds_csv(const std::string& path,
                                                       double* time_limit_s = nullptr);
[[nodiscard]] std::string bounds_markdown(const std::vector<BoundResult>& rows);

// Per strategy and case: the strategy's mean debris against the case's best known and bound.
struct StrategyGap {
  std::string strategy;
  int cases = 0;
  double avg = 0, best_known = 0, upper_bound = 0;  // means over the cases
  double gap_best = 0, gap_bound = 0;               // means of best - avg, bound - avg
  int above_best_cases = 0;                         // cases where some trial beat the best known
  int above_bound_cases = 0;  // cases where some episode is above the bound (a bug if ever > 0)
  struct Case {
    int test_case;
    double avg;
    int max, best_known, upper_bound;
  };
  std::vector<Case> per_case;
};
// Throws if a case of the summaries has no bound row.
[[nodiscard]] std::vector<StrategyGap> strategy_gaps(const std::vector<StrategySummary>& summaries,
                                                     const std::vector<BoundResult>& bounds);
[[nodiscard]] std::string gaps_csv(const std::vector<StrategyGap>& gaps);
[[nodiscard]] std::string gaps_markdown(const std::vector<StrategyGap>& gaps);

}  // namespace kessler
