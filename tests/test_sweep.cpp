// kessler sweep's grid (parse, points, refusals, table) and the single-process path of the MPI
// layer (dist.hpp): without mpirun every function must do the local thing.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <set>
#include <stdexcept>

#include "kessler/eval/sweep.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/util/csv.hpp"
#include "kessler/util/dist.hpp"

using namespace kessler;

namespace {
const char* GRID = R"(strategies = ["greedy-greedy", "beam"]
cases = 20
trials = 2
[grid]
"scenario.n_debris" = [25, 50, 100]
"hazard.probability" = [0.0, 0.33, 0.66]
"budget.dv_max_kms" = [2.0, 3.0, 4.0]
)";

std::string refusal(const std::string& text) {
  try {
    (void)sweep_points(parse_sweep_grid(text, "g.toml"), preset("paper"));
  } catch (const ConfigError& e) { return e.what(); }
  return "";
}
}  // namespace

TEST(SweepGrid, ParsesKeysInNameOrderAndTheProtocol) {
  const auto g = parse_sweep_grid(GRID, "g.toml");
  EXPECT_EQ(g.keys,
            (std::vector<std::string>{"budget.dv_max_kms", "hazard.probability", "scenario.n_debris"}));
  EXPECT_EQ(g.values[2], (std::vector<std::string>{"25", "50", "100"}));
  EXPECT_EQ(g.strategies, (std::vector<std::string>{"greedy-greedy", "beam"}));
  EXPECT_EQ(g.cases, 20);
  EXPECT_EQ(g.trials, 2);
  EXPECT_EQ(g.first_case, 0);
  const auto jobs = sweep_jobs(g);
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(jobs[1].strategy, "beam");
  EXPECT_EQ(jobs[1].cases, 20);
}

TEST(SweepGrid, PointsAreTheProductWithTheLastKeyFastestAndTheValuesApplied) {
  const Config base = preset("paper");
  const auto pts = sweep_points(parse_sweep_grid(GRID, "g.toml"), base);
  ASSERT_EQ(pts.size(), 27u);
  // point index = ((dv * 3) + probability) * 3 + n_debris, each digit an index into its list
  const double dv[] = {2.0, 3.0, 4.0}, prob[] = {0.0, 0.33, 0.66};
  const int n[] = {25, 50, 100};
  std::set<std::vector<std::string>> seen;
  for (const auto& p : pts) {
    const int i = p.index;
    EXPECT_DOUBLE_EQ(p.config.budget.dv_max_kms, dv[i / 9]) << i;
    EXPECT_DOUBLE_EQ(p.config.hazard.probability, prob[(i / 3) % 3]) << i;
    EXPECT_EQ(p.config.scenario.n_debris, n[i % 3]) << i;
    // everything else is the base configuration's
    EXPECT_EQ(p.config.depot.refuel, base.depot.refuel);
    EXPECT_DOUBLE_EQ(p.config.budget.t_max_days, base.budget.t_max_days);
    seen.insert(p.values);
  }
  EXPECT_EQ(seen.size(), 27u);  // every combination once
}

TEST(SweepGrid, BadKeysValuesAndListsAreRefusedNamingTheKey) {
  auto with = [](const std::string& grid) {
    return std::string("strategies = [\"greedy-greedy\"]\n[grid]\n") + grid;
  };
  std::string e = refusal(with("\"hazard.probabilty\" = [0.1]\n"));
  EXPECT_NE(e.find("hazard.probabilty"), std::string::npos) << e;
  EXPECT_NE(e.find("not a configuration key"), std::string::npos) << e;
  e = refusal(with("\"ppo.learning_rate\" = [1e-4]\n"));  // training keys are not the evaluation's
  EXPECT_NE(e.find("ppo.learning_rate"), std::string::npos) << e;
  e = refusal(with("\"hazard.probability\" = [\"high\"]\n"));  // wrong type
  EXPECT_NE(e.find("hazard.probability"), std::string::npos) << e;
  e = refusal(with("\"scenario.n_debris\" = [25, 2.5]\n"));  // an integer key given a fraction
  EXPECT_NE(e.find("scenario.n_debris"), std::string::npos) << e;
  e = refusal(with("\"hazard.probability\" = [0.5, 1.5]\n"));  // out of range
  EXPECT_NE(e.find("hazard.probability"), std::string::npos) << e;
  EXPECT_NE(e.find("1.5"), std::string::npos) << e;
  e = refusal(with("\"hazard.probability\" = []\n"));
  EXPECT_NE(e.find("non-empty list"), std::string::npos) << e;
  e = refusal(with("\"hazard.probability\" = 0.5\n"));
  EXPECT_NE(e.find("non-empty list"), std::string::npos) << e;
  e = refusal("[grid]\n\"hazard.probability\" = [0.5]\n");
  EXPECT_NE(e.find("strategies"), std::string::npos) << e;
  e = refusal("strategies = [\"greedy\"]\n[grid]\n\"hazard.probability\" = [0.5]\n");
  EXPECT_NE(e.find("unknown strategy"), std::string::npos) << e;
  e = refusal("strategies = [\"beam\"]\n");
  EXPECT_NE(e.find("[grid]"), std::string::npos) << e;
  e = refusal("strategies = [\"beam\"]\ntrails = 3\n[grid]\n\"hazard.probability\" = [0.5]\n");
  EXPECT_NE(e.find("trails"), std::string::npos) << e;
  // a cross-field check on the combined point: the altitude band inverted
  e = refusal(with("\"scenario.min_altitude_km\" = [900.0]\n"));
  EXPECT_NE(e.find("point 0"), std::string::npos) << e;
  EXPECT_NE(e.find("g.toml"), std::string::npos) << e;
}

TEST(SweepGrid, TableRowsCarryThePointAndItsListValues) {
  const auto g = parse_sweep_grid(
      "strategies = [\"beam\"]\n[grid]\n\"depot.altitude_km\" = [[700.0], [750.0]]\n\"hazard.probability\" = "
      "[0.66]\n",
      "g.toml");
  ASSERT_EQ(g.values.size(), 2u);
  const auto pts = sweep_points(g, preset("paper"));
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_DOUBLE_EQ(pts[1].config.depot.altitude_km.at(0), 750.0);
  EXPECT_EQ(g.values[1], std::vector<std::string>{"0.66"});  // the shortest exact text
  EXPECT_DOUBLE_EQ(pts[1].config.hazard.probability, 0.66);
  StrategySummary s;
  s.strategy = "beam";
  s.episodes = 4;
  s.cases = 2;
  s.avg = 8.5;
  const std::string row = sweep_csv_rows(pts[1], {s});
  EXPECT_EQ(row.rfind("1,[750.0],0.66,beam,4,2,8.5000,", 0), 0u) << row;
  EXPECT_EQ(sweep_csv_header(g).rfind(
                "point,depot.altitude_km,hazard.probability,strategy,episodes,cases,avg_debris", 0),
            0u);
}

TEST(DistSingleProcess, WithoutMpirunEveryFunctionIsLocal) {
  EXPECT_EQ(dist::rank(), 0);
  EXPECT_EQ(dist::size(), 1);
  EXPECT_TRUE(dist::is_root());
  EXPECT_EQ(dist::broadcast("abc"), "abc");
  EXPECT_EQ(dist::gather("x"), std::vector<std::string>{"x"});
  float f[2] = {1.5f, -2.0f};
  dist::allreduce_sum(f, 2);
  EXPECT_EQ(f[0], 1.5f);
  EXPECT_EQ(f[1], -2.0f);
  dist::barrier();
}

TEST(DistSingleProcess, ForItemsRunsEveryItemOnceAndCollectsItsText) {
  for (int threads : {1, 3}) {
    std::vector<int> got(50, 0);
    std::atomic<int> calls{0};
    dist::for_items(
        50, threads,
        [&](int k, int worker) {
          EXPECT_GE(worker, 0);
          EXPECT_LT(worker, threads);
          ++calls;
          return std::to_string(k * k);
        },
        [&](int k, std::string&& text) { got[k] += std::stoi(text) == k * k ? 1 : 100; });  // under a lock
    EXPECT_EQ(calls.load(), 50);
    EXPECT_TRUE(std::all_of(got.begin(), got.end(), [](int x) { return x == 1; })) << threads;
  }
  EXPECT_THROW(dist::for_items(
                   10, 2,
                   [](int k, int) -> std::string {
                     if (k == 4) throw std::runtime_error("item 4");
                     return "";
                   },
                   [](int, std::string&&) {}),
               std::runtime_error);
}

// split_csv_line inverts the rows' quoting: commas inside quotes, "" for a quote (RFC 4180).
TEST(SweepGrid, CsvLinesSplitAsTheyAreWritten) {
  EXPECT_EQ(split_csv_line(R"(1,"[700.0, 750.0]","""rollout""",beam,)"),
            (std::vector<std::string>{"1", "[700.0, 750.0]", "\"rollout\"", "beam", ""}));
  EXPECT_EQ(split_csv_line("a"), std::vector<std::string>{"a"});
  // csv_field quotes only what needs it; csv_quoted always; both read back unchanged
  EXPECT_EQ(csv_field("beam"), "beam");
  EXPECT_EQ(csv_field("a,\"b\""), R"("a,""b""")");
  EXPECT_EQ(csv_quoted("DEBRIS_1 -> REFUEL"), R"("DEBRIS_1 -> REFUEL")");
  EXPECT_EQ(split_csv_line(csv_field("x") + "," + csv_field("a,\"b\"") + "," + csv_quoted("y")),
            (std::vector<std::string>{"x", "a,\"b\"", "y"}));
  // a row written by sweep_csv_rows reads back field by field (a string value as its TOML text)
  const auto g =
      parse_sweep_grid("strategies = [\"mcts\"]\n[grid]\n\"mcts.evaluator\" = [\"heuristic\"]\n", "g.toml");
  const auto pts = sweep_points(g, preset("paper"));
  ASSERT_EQ(pts.size(), 1u);
  StrategySummary s;
  s.strategy = "mcts";
  s.avg = 9.25;
  s.mean_refuels = 3.5;
  s.mean_dv = 12.0;
  const std::string row = sweep_csv_rows(pts[0], {s});
  const auto f = split_csv_line(row.substr(0, row.size() - 1));
  ASSERT_EQ(f.size(), 15u) << row;
  EXPECT_EQ(f[1], pts[0].values[0]);
  EXPECT_EQ(f[2], "mcts");
  // the markdown table picks the key value, strategy, average, refuels and dv
  const std::string md = sweep_markdown_table(g, sweep_csv_header(g) + row);
  EXPECT_NE(md.find("| 0 | " + pts[0].values[0] + " | mcts | 9.2500 | 3.5000 | 12.0000 |"), std::string::npos)
      << md;
  try {
    (void)sweep_markdown_table(g, sweep_csv_header(g) + "0,1,2\n", "runs/s/sweep.csv");
    ADD_FAILURE() << "a short row was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("runs/s/sweep.csv:2: expected 15 fields, found 3"),
              std::string::npos)
        << e.what();
  }
}
