// kessler sweep: the evaluation protocol at every point of a grid over configuration keys
// (docs/cluster.md). Completed points are kept: an interrupted sweep resumes where it stopped.
#include <fmt/core.h>
#include <fmt/format.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "commands.hpp"
#include "kessler/eval/sweep.hpp"
#include "kessler/util/dist.hpp"
#include "kessler/util/io.hpp"

namespace kessler::cli {

namespace {

namespace fs = std::filesystem;

struct SweepArgs {
  ConfigOptions config;
  PolicyOptions policy;
  PlannerOptions planner;
  std::string grid, out = "results/sweep";
  int jobs = 2;
  bool quiet = false;
};

// What kessler sweep writes into its folder (and kessler report draws there).
bool ours(const fs::path& p) {
  const std::string n = p.filename().string();
  return n == "grid.toml" || n == "config.toml" || n == "sweep.csv" || n == "sweep.md" || n == "points" ||
         (n.size() > 4 && n.compare(n.size() - 4, 4, ".png") == 0);
}

std::string point_file(const fs::path& dir, int index, const char* suffix) {
  return (dir / "points" / fmt::format("{:04d}{}", index, suffix)).string();
}

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(fmt::format("cannot read '{}'", path));
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The points already evaluated in `dir` by a sweep of the same grid and configuration (empty for
// a new folder); refuses a folder holding anything else.
std::vector<bool> completed_points(const fs::path& dir, const std::string& grid_text,
                                   const std::string& config_text, size_t n_points) {
  std::vector<bool> done(n_points, false);
  if (!fs::exists(dir)) return done;
  if (!fs::is_directory(dir))
    throw std::runtime_error(fmt::format("--out: '{}' is not a folder", dir.string()));
  for (const auto& e : fs::directory_iterator(dir))
    if (!ours(e.path()))
      throw std::runtime_error(
          fmt::format("--out: '{}' holds other results ({}); choose an empty or new folder", dir.string(),
                      e.path().filename().string()));
  const fs::path g = dir / "grid.toml", c = dir / "config.toml";
  if (!fs::exists(g) && !fs::exists(c)) return done;
  if (!fs::exists(g) || !fs::exists(c))
    throw std::runtime_error(
        fmt::format("--out: '{}' holds an incomplete sweep record (grid.toml or config.toml "
                    "missing); choose another folder",
                    dir.string()));
  std::string diff = first_difference(read_text(g.string()), grid_text, "its grid.toml", "--grid");
  if (diff.empty())
    diff = first_difference(read_text(c.string()), config_text, "its config.toml", "this run");
  if (!diff.empty())
    throw std::runtime_error(
        fmt::format("--out: '{}' holds a sweep of another grid or configuration ({}); choose another folder",
                    dir.string(), diff));
  for (size_t p = 0; p < n_points; ++p)
    done[p] = fs::exists(point_file(dir, static_cast<int>(p), ".csv")) &&
              fs::exists(point_file(dir, static_cast<int>(p), "-episodes.csv"));
  return done;
}

std::string fmt_eta(double s) {
  const long t = static_cast<long>(s + 0.5);
  return t >= 3600 ? fmt::format("{}h{:02d}m", t / 3600, (t % 3600) / 60)
                   : fmt::format("{}m{:02d}s", t / 60, t % 60);
}

int sweep_command(const SweepArgs& a) {
  const std::string grid_text = read_config_file(a.grid);
  const SweepGrid grid = parse_sweep_grid(grid_text, a.grid);
  const Config base = a.planner.apply(a.config.resolve());
  const auto points = sweep_points(grid, base);  // every point checked before any work
  const auto jobs = sweep_jobs(grid);
  StrategyParams params;
  bool rl = false;
  for (const auto& j : jobs) rl = rl || needs_policy(j.strategy);
  if (rl) {
    a.policy.load_into(params, base);
    for (const auto& p : points) params.policy->check_compatible(p.config, params.policy_source);
  }
  const std::string config_text = config_to_toml(base);
  const fs::path dir(a.out);
  // every rank reads the folder (the same points to do) before the root writes into it
  auto done = completed_points(dir, grid_text, config_text, points.size());
  dist::barrier();
  const bool root = dist::is_root();
  const size_t kept = static_cast<size_t>(std::count(done.begin(), done.end(), true));
  if (root) {
    fs::create_directories(dir / "points");
    write_atomic((dir / "grid.toml").string(), grid_text);
    write_atomic((dir / "config.toml").string(), config_text);
    fmt::print(stderr, "kessler sweep: {} points x {} strategies x {} cases x {} trials on {}{}\n",
               points.size(), jobs.size(), grid.cases, grid.trials, jobs_text(a.jobs),
               kept ? fmt::format(" ({} points kept from {})", kept, a.out) : "");
  }
  auto write_table = [&] {
    std::string csv = sweep_csv_header(grid);
    for (size_t p = 0; p < points.size(); ++p)
      if (done[p]) csv += read_text(point_file(dir, static_cast<int>(p), ".csv"));
    write_atomic((dir / "sweep.csv").string(), csv);
    return csv;
  };
  const auto t0 = std::chrono::steady_clock::now();
  size_t ran = 0;
  const size_t todo = points.size() - kept;
  for (const auto& pt : points) {
    if (done[pt.index]) continue;
    EvalOptions opt;
    opt.jobs = a.jobs;
    opt.progress = false;  // one line per point instead
    opt.params = params;
    opt.params.mcts = pt.config.mcts;
    opt.params.beam = pt.config.beam;
    opt.params.rollout = pt.config.rollout;
    const auto tp = std::chrono::steady_clock::now();
    const auto results = evaluate(pt.config, jobs, opt);
    ++ran;
    if (!root) continue;
    const auto summary = summarize(results);
    // the point's files first, then the table: an interrupted sweep keeps every finished point
    write_atomic(point_file(dir, pt.index, "-episodes.csv"), episodes_csv(results));
    write_atomic(point_file(dir, pt.index, ".csv"), sweep_csv_rows(pt, summary));
    done[pt.index] = true;
    write_table();
    if (!a.quiet) {
      std::vector<std::string> vals, res;
      for (size_t k = 0; k < grid.keys.size(); ++k) vals.push_back(grid.keys[k] + " = " + pt.values[k]);
      for (const auto& s : summary) res.push_back(fmt::format("{} {:.2f}", s.strategy, s.avg));
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      fmt::print(stderr, "point {}/{} ({}): {} | {:.1f} s | ETA {}\n", ran, todo, fmt::join(vals, ", "),
                 fmt::join(res, ", "),
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - tp).count(),
                 fmt_eta(el / ran * (todo - ran)));
    }
  }
  if (!root) return 0;
  const std::string csv = write_table();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::string md = fmt::format(
      "# Kessler sweep\n\n- grid {}: {} points ({}), strategies {}, {} cases x {} trials "
      "(first case {})\n- {}: {} points evaluated in {:.1f} s on {}, {} kept\n\n",
      a.grid, points.size(), fmt::join(grid.keys, ", "), fmt::join(grid.strategies, ", "), grid.cases,
      grid.trials, grid.first_case, a.config.file.empty() ? "preset " + a.config.preset : a.config.file, ran,
      wall, jobs_text(a.jobs), kept);
  md += sweep_markdown_table(grid, csv, (dir / "sweep.csv").string());
  write_atomic((dir / "sweep.md").string(), md);
  fmt::print("{}wrote {}/sweep.csv, sweep.md, grid.toml, config.toml, points/\n", md, a.out);
  return 0;
}

}  // namespace

void add_sweep(CLI::App& app) {
  auto a = std::make_shared<SweepArgs>();
  auto* sub = app.add_subcommand(
      "sweep", "The evaluation protocol at every point of a grid over configuration keys (docs/cluster.md)");
  sub->add_option("--grid", a->grid,
                  "Grid file (TOML): strategies, cases, trials and [grid] \"section.key\" = [values]")
      ->required();
  a->config.add(sub);
  a->policy.add(sub);
  sub->add_option("--jobs", a->jobs, "Parallel workers (per rank under mpirun)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  sub->add_option("--out", a->out,
                  "Output folder (sweep.csv, sweep.md, grid.toml, config.toml, points/); a folder "
                  "holding a sweep of the same grid resumes it")
      ->capture_default_str();
  sub->add_flag("--quiet", a->quiet, "No progress lines");
  a->planner.add(sub);
  registry().push_back({sub, [a] { return sweep_command(*a); }});
}

}  // namespace kessler::cli
