// kessler bound: the best known mission and proven upper bounds per test case (docs/bounds.md).
#include <fmt/core.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "commands.hpp"
#include "kessler/eval/bounds.hpp"
#include "kessler/util/dist.hpp"
#include "kessler/util/io.hpp"

namespace kessler::cli {

namespace {

namespace fs = std::filesystem;

struct BoundArgs {
  ConfigOptions config;
  std::string out = "results/bounds";
  int cases = 100, first_case = 0, jobs = 2;
  double time_limit = 60.0;
  int trials = 0;  // > 0: per-trial bounds (trials.csv) instead of the case bounds
  bool quiet = false;
  std::string best_from;  // further strategies whose hazard-free missions start the best known
  PolicyOptions policy;   // for the RL ones among them
};

// The files kessler bound writes; a folder holding anything else holds other results.
bool ours(const fs::path& p) {
  const std::string n = p.filename().string();
  return n == "bounds.csv" || n == "bounds.md" || n == "config.toml" || n.rfind("bounds.csv.", 0) == 0 ||
         n == "trials.csv" || n == "trials.md" || n.rfind("trials.csv.", 0) == 0 || n == "best_from.txt" ||
         n.rfind("best_from.txt.", 0) == 0;
}

// What --best-from adds, as best_from.txt records it: the strategies and the policy file (its label
// and the checksum of its bytes) when one of them needs it. Empty: no --best-from.
struct BestFrom {
  std::vector<std::string> strategies;
  std::string policy;  // PolicyOptions::label, "" for none
  std::uint64_t policy_fnv1a64 = 0;
  [[nodiscard]] bool empty() const { return strategies.empty(); }
  [[nodiscard]] std::vector<std::string> lines() const {
    if (empty()) return {};
    std::vector<std::string> l{fmt::format("strategies: {}", fmt::join(strategies, ","))};
    if (!policy.empty()) l.push_back(fmt::format("policy: {} (fnv1a64 {:016x})", policy, policy_fnv1a64));
    return l;
  }
  // best_from.txt's contents ("" for none)
  [[nodiscard]] std::string file_text() const {
    std::string t;
    for (const auto& l : lines()) t += l + "\n";
    return t;
  }
};

// --best-from: the planners of the strategies named, into job.options.best_from.
BestFrom add_best_from(const BoundArgs& a, const Config& cfg, BoundJob& job) {
  BestFrom b;
  if (a.best_from.empty()) return b;
  b.strategies = strategy_list(a.best_from, "--best-from");
  StrategyParams params;
  params.mcts = cfg.mcts;
  params.beam = cfg.beam;
  params.rollout = cfg.rollout;
  params.rl_sample = a.policy.sample;
  if (std::any_of(b.strategies.begin(), b.strategies.end(), needs_policy)) a.policy.load_into(params, cfg);
  for (const auto& name : b.strategies) {
    (void)make_planner(name, params);  // fail before any case is searched
    job.options.best_from.push_back({name, [name, params] { return make_planner(name, params); }});
  }
  if (params.policy) {
    b.policy = PolicyOptions::label(params.policy_source);
    b.policy_fnv1a64 = params.policy->file_fnv1a64();
  }
  return b;
}

// An earlier run in `dir` must have started its best known from the same planners.
void check_best_from(const std::string& dir, const std::string& text) {
  const fs::path f = fs::path(dir) / "best_from.txt";
  const bool rows = fs::exists(fs::path(dir) / "bounds.csv") || fs::exists(fs::path(dir) / "trials.csv");
  const std::string old = fs::exists(f) ? read_config_file(f.string()) : std::string();
  if (rows && old != text)
    throw std::runtime_error(fmt::format(
        "--out: '{}' holds bounds whose best known missions came from other planners ({}: '{}', now '{}'); "
        "choose another folder",
        dir, f.filename().string(), old.empty() ? "none" : old.substr(0, old.find('\n')),
        text.empty() ? "none" : text.substr(0, text.find('\n'))));
}

// Rows of an earlier run of the same configuration and time limit in `dir` (kept), after checking
// that the folder holds nothing else.
std::vector<BoundResult> earlier_rows(const std::string& dir, const std::string& config_text, double limit,
                                      bool read = true) {
  std::vector<BoundResult> rows;
  if (!fs::exists(dir)) return rows;
  if (!fs::is_directory(dir)) throw std::runtime_error(fmt::format("--out: '{}' is not a folder", dir));
  for (const auto& e : fs::directory_iterator(dir))
    if (!ours(e.path()))
      throw std::runtime_error(
          fmt::format("--out: '{}' holds other results ({}); choose an empty or new folder", dir,
                      e.path().filename().string()));
  const fs::path csv = fs::path(dir) / "bounds.csv", cfg = fs::path(dir) / "config.toml";
  const bool any = fs::exists(csv) || fs::exists(fs::path(dir) / "trials.csv");
  if (any && (!fs::exists(cfg) || read_config_file(cfg.string()) != config_text))
    throw std::runtime_error(fmt::format(
        "--out: '{}' holds bounds of another configuration (its config.toml differs); choose another folder",
        dir));
  if (!read || !fs::exists(csv)) return rows;
  double old_limit = 0.0;
  rows = read_bounds_csv(csv.string(), &old_limit);
  if (!rows.empty() && old_limit != limit) {
    fmt::print(stderr, "kessler bound: {} has rows for --time-limit {}; recomputing all cases\n",
               csv.string(), old_limit);
    rows.clear();
  }
  return rows;
}

BoundJob bound_job(const BoundArgs& a) {
  BoundJob job;
  job.cases = a.cases;
  job.first_case = a.first_case;
  job.jobs = a.jobs;
  job.progress = !a.quiet;
  job.options.time_limit_s = a.time_limit;
  return job;
}

// kessler bound --trials N: the per-trial bounds of trials 0 .. N - 1 of every case; the missions of a
// bounds.csv in the same folder (the same configuration) start the searches.
int trials_command(const BoundArgs& a, const Config& cfg, const std::string& config_text) {
  const BoundJob job = bound_job(a);
  std::vector<BoundResult> hazard_free;
  std::vector<TrialBoundResult> known;
  if (fs::exists(a.out)) {
    (void)earlier_rows(a.out, config_text, a.time_limit, false);  // the folder's checks
    const fs::path b = fs::path(a.out) / "bounds.csv", t = fs::path(a.out) / "trials.csv";
    if (fs::exists(b)) hazard_free = read_bounds_csv(b.string());
    if (fs::exists(t)) {
      double old_limit = 0.0;
      known = read_trials_csv(t.string(), &old_limit);
      if (!known.empty() && old_limit != a.time_limit) {
        fmt::print(stderr, "kessler bound: {} has rows for --time-limit {}; recomputing all trials\n",
                   t.string(), old_limit);
        known.clear();
      }
    }
  }
  dist::barrier();
  const bool root = dist::is_root();
  if (root) {
    if (!known.empty())
      fmt::print(stderr, "kessler bound: keeping {} finished trials of {}\n", known.size(), a.out);
    if (!hazard_free.empty())
      fmt::print(stderr, "kessler bound: starting from the {} missions of {}/bounds.csv\n",
                 hazard_free.size(), a.out);
    fs::create_directories(a.out);
    write_atomic((fs::path(a.out) / "config.toml").string(), config_text);
  }
  std::vector<TrialBoundResult> rows = known;
  auto save = [&](const std::vector<TrialBoundResult>& rs) {
    rows.insert(rows.end(), rs.begin(), rs.end());
    std::sort(rows.begin(), rows.end(), [](const TrialBoundResult& x, const TrialBoundResult& y) {
      return std::pair(x.test_case, x.trial) < std::pair(y.test_case, y.trial);
    });
    write_atomic((fs::path(a.out) / "trials.csv").string(), trials_csv(rows, a.time_limit));
  };
  const auto res = bound_cases_trials(cfg, job, a.trials, save, known, hazard_free);
  if (!root) return 0;
  write_atomic((fs::path(a.out) / "trials.csv").string(), trials_csv(res, a.time_limit));
  std::string md = fmt::format(
      "# Kessler bounds per trial\n\n- {}: cases {} .. {}, trials 0 .. {} (the evaluation's hazard seeds), "
      "time limit {} s per case (all its trials), {}\n\n",
      a.config.file.empty() ? "preset " + a.config.preset : a.config.file, a.first_case,
      a.first_case + a.cases - 1, a.trials - 1, a.time_limit, jobs_text(a.jobs));
  md += trials_markdown(res);
  write_atomic((fs::path(a.out) / "trials.md").string(), md);
  fmt::print("{}wrote {}/trials.csv, trials.md, config.toml\n", md, a.out);
  return 0;
}

int bound_command(const BoundArgs& a) {
  const Config cfg = a.config.resolve();
  const std::string config_text = config_to_toml(cfg, true);
  if (a.trials > 0 && !a.best_from.empty())
    throw std::invalid_argument(
        "--best-from: applies to the case bounds (bounds.csv), not to --trials (whose searches start from "
        "the folder's bounds.csv missions)");
  if (a.trials > 0) return trials_command(a, cfg, config_text);
  BoundJob job = bound_job(a);
  const BestFrom best_from = add_best_from(a, cfg, job);
  // under MPI every rank reads the earlier rows (the same cases to do) before the root writes
  auto known = earlier_rows(a.out, config_text, a.time_limit);
  const std::string best_from_text = best_from.file_text();
  check_best_from(a.out, best_from_text);
  dist::barrier();
  const bool root = dist::is_root();
  if (!known.empty() && root)
    fmt::print(stderr, "kessler bound: keeping {} finished cases of {}\n", known.size(), a.out);
  if (root) {
    fs::create_directories(a.out);
    write_atomic((fs::path(a.out) / "config.toml").string(), config_text);
    const fs::path f = fs::path(a.out) / "best_from.txt";
    if (!best_from.empty()) write_atomic(f.string(), best_from_text);
    else fs::remove(f);
  }
  // every finished case rewrites bounds.csv (atomically), so an interrupted run leaves complete rows
  std::vector<BoundResult> rows = known;
  auto save = [&](const BoundResult& r) {
    rows.push_back(r);
    std::sort(rows.begin(), rows.end(),
              [](const BoundResult& x, const BoundResult& y) { return x.test_case < y.test_case; });
    write_atomic((fs::path(a.out) / "bounds.csv").string(), bounds_csv(rows, a.time_limit));
  };
  const auto res = bound_cases(cfg, job, save, known);  // save is called on the root only
  if (!root) return 0;
  write_atomic((fs::path(a.out) / "bounds.csv").string(), bounds_csv(res, a.time_limit));
  std::string md = fmt::format("# Kessler bounds\n\n- {}: cases {} .. {}, time limit {} s per case, {}\n\n",
                               a.config.file.empty() ? "preset " + a.config.preset : a.config.file,
                               a.first_case, a.first_case + a.cases - 1, a.time_limit, jobs_text(a.jobs));
  if (!best_from.empty())
    md.insert(md.size() - 1, fmt::format("- best known missions also from (best_from.txt): {}\n",
                                         fmt::join(best_from.lines(), "; ")));
  md += bounds_markdown(res);
  write_atomic((fs::path(a.out) / "bounds.md").string(), md);
  fmt::print("{}wrote {}/bounds.csv, bounds.md, config.toml\n", md, a.out);
  return 0;
}

}  // namespace

void add_bound(CLI::App& app) {
  auto a = std::make_shared<BoundArgs>();
  auto* sub = app.add_subcommand(
      "bound", "Best known mission and proven upper bounds on the debris visited, per test case");
  a->config.add(sub);
  sub->add_option("--cases", a->cases, "Test cases")->capture_default_str()->check(CLI::Range(1, 100000));
  sub->add_option("--first-case", a->first_case, "First test case: cases K .. K + N - 1")
      ->capture_default_str()
      ->check(CLI::Range(0, 999999));
  sub->add_option("--time-limit", a->time_limit, "Wall time per case [s]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--jobs", a->jobs, "Cases searched in parallel")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  sub->add_option("--out", a->out, "Output folder (bounds.csv, bounds.md, config.toml)")
      ->capture_default_str();
  sub->add_option("--trials", a->trials,
                  "Per-trial bounds of the evaluation's trials 0 .. N - 1 (trials.csv; --time-limit is per "
                  "case, all its trials together)")
      ->check(CLI::Range(1, 1000));
  sub->add_option("--best-from", a->best_from,
                  "Comma-separated strategies (kessler eval's names, e.g. rl-rl,rl-mcts) whose hazard-free "
                  "missions also start each case's best known, after greedy and beam (recorded in "
                  "best_from.txt)");
  a->policy.add(sub);
  sub->add_flag("--quiet", a->quiet, "No progress bar");
  registry().push_back({sub, [a] { return bound_command(*a); }});
}

}  // namespace kessler::cli
