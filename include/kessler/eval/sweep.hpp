#pragma once
// kessler sweep: the evaluation protocol at every point of a grid over configuration keys
// (docs/cluster.md, "Parameter sweeps").
//
// A grid file is TOML:
//
//   strategies = ["greedy-greedy", "beam"]   # required
//   cases = 20                               # test cases per point (default 100)
//   trials = 2                               # hazard seeds per case (default 10)
//   first_case = 0                           # default 0
//   [grid]                                   # "section.key" = [values], at least one key
//   "hazard.probability" = [0.0, 0.33, 0.66]
//   "budget.dv_max_kms" = [2.0, 3.0, 4.0]
//
// The points are the Cartesian product of the value lists, keys in name order, the last key
// varying fastest. Every value is applied over the base configuration exactly as the same key in
// a configuration file would be (type, range and cross-field checks), so a bad key or value is
// refused before any work, naming the grid file and the key.

#include <string>
#include <vector>

#include "kessler/eval/evaluate.hpp"
#include "kessler/mission/config.hpp"

namespace kessler {

struct SweepGrid {
  std::string source;                            // the grid file, for messages
  std::vector<std::string> keys;                 // "section.key", in name order
  std::vector<std::vector<std::string>> values;  // per key, each value as TOML text
  std::vector<int> lines;                        // per key, its line in the grid file
  std::vector<std::string> strategies;
  int cases = 100, trials = 10, first_case = 0;
};

// Parses a grid file's text; throws ConfigError naming `source` and the key or line.
[[nodiscard]] SweepGrid parse_sweep_grid(const std::string& text, const std::string& source);

struct SweepPoint {
  int index = 0;
  std::vector<std::string> values;  // one per grid key, as TOML text
  Config config;                    // the base configuration with the point's values applied
};

// Every point of the grid over `base`, each configuration validated; throws ConfigError naming
// the grid file, the key and the value of the first point that is refused.
[[nodiscard]] std::vector<SweepPoint> sweep_points(const SweepGrid& grid, const Config& base);

// The evaluation jobs of one point.
[[nodiscard]] std::vector<EvalJob> sweep_jobs(const SweepGrid& grid);

// sweep.csv: its header, and one row per strategy of a point (the summary columns of
// summary.csv's "all" rows, after the point's index and key values).
[[nodiscard]] std::string sweep_csv_header(const SweepGrid& grid);
[[nodiscard]] std::string sweep_csv_rows(const SweepPoint& point,
                                         const std::vector<StrategySummary>& summary);
// sweep.md's table from sweep.csv's text (read with split_csv_line, util/csv.hpp): one row per
// (point, strategy) with the key values, the average debris, refuels and total dv; throws
// std::runtime_error naming `source` and the line of a malformed row.
[[nodiscard]] std::string sweep_markdown_table(const SweepGrid& grid, const std::string& csv,
                                               const std::string& source = "sweep.csv");

}  // namespace kessler
