// kessler bound: the best known mission and proven upper bounds per test case (docs/bounds.md).
#include <fmt/core.h>

#include <filesystem>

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
  bool quiet = false;
};

// The files kessler bound writes; a folder holding anything else holds other results.
bool ours(const fs::path& p) {
  const std::string n = p.filename().string();
  return n == "bounds.csv" || n == "bounds.md" || n == "config.toml" || n.rfind("bounds.csv.", 0) == 0;
}

// Rows of an earlier run of the same configuration and time limit in `dir` (kept), after checking
// that the folder holds nothing else.
std::vector<BoundResult> earlier_rows(const std::string& dir, const std::string& config_text, double limit) {
  std::vector<BoundResult> rows;
  if (!fs::exists(dir)) return rows;
  if (!fs::is_directory(dir)) throw std::runtime_error(fmt::format("--out: '{}' is not a folder", dir));
  for (const auto& e : fs::directory_iterator(dir))
    if (!ours(e.path()))
      throw std::runtime_error(
          fmt::format("--out: '{}' holds other results ({}); choose an empty or new folder", dir,
                      e.path().filename().string()));
  const fs::path csv = fs::path(dir) / "bounds.csv", cfg = fs::path(dir) / "config.toml";
  if (!fs::exists(csv)) return rows;
  if (!fs::exists(cfg) || read_config_file(cfg.string()) != config_text)
    throw std::runtime_error(fmt::format(
        "--out: '{}' holds bounds of another configuration (its config.toml differs); choose another folder",
        dir));
  double old_limit = 0.0;
  rows = read_bounds_csv(csv.string(), &old_limit);
  if (!rows.empty() && old_limit != limit) {
    fmt::print(stderr, "kessler bound: {} has rows for --time-limit {}; recomputing all cases\n",
               csv.string(), old_limit);
    rows.clear();
  }
  return rows;
}

int bound_command(const BoundArgs& a) {
  const Config cfg = a.config.resolve();
  const std::string config_text = config_to_toml(cfg, true);
  BoundJob job;
  job.cases = a.cases;
  job.first_case = a.first_case;
  job.jobs = a.jobs;
  job.progress = !a.quiet;
  job.options.time_limit_s = a.time_limit;
  // under MPI every rank reads the earlier rows (the same cases to do) before the root writes
  auto known = earlier_rows(a.out, config_text, a.time_limit);
  dist::barrier();
  const bool root = dist::is_root();
  if (!known.empty() && root)
    fmt::print(stderr, "kessler bound: keeping {} finished cases of {}\n", known.size(), a.out);
  if (root) {
    fs::create_directories(a.out);
    write_atomic((fs::path(a.out) / "config.toml").string(), config_text);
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
  sub->add_flag("--quiet", a->quiet, "No progress bar");
  registry().push_back({sub, [a] { return bound_command(*a); }});
}

}  // namespace kessler::cli
