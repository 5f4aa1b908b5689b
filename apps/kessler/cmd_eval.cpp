// kessler eval / plan / main / report.
#include <fmt/core.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string_view>

#include "commands.hpp"
#include "kessler/eval/bounds.hpp"
#include "kessler/eval/evaluate.hpp"
#include "kessler/util/dist.hpp"

extern char** environ;

namespace kessler::cli {

namespace {

// Episode trace and sampled trajectory of one mission, for the report's timeline and 3-D figure.
nlohmann::json mission_json(const Env& env, const EpisodeResult& r) {
  nlohmann::json j;
  j["strategy"] = r.strategy;
  j["case"] = r.test_case;
  j["trial"] = r.trial;
  j["scenario_seed"] = r.scenario_seed;
  j["hazard_seed"] = r.hazard_seed;
  j["mission"] = r.mission;
  j["reason"] = r.reason;
  j["dv_max_kms"] = env.config().dv_max();
  j["t_max_h"] = env.config().t_max() / 3600.0;
  auto& tr = j["trace"] = nlohmann::json::array();
  for (const auto& e : env.log().trace)
    tr.push_back({{"label", e.label},
                  {"executed", e.executed},
                  {"dv_kms", e.dv},
                  {"duration_s", e.duration},
                  {"fuel_after", e.fuel_after},
                  {"time_after_h", e.time_after / 3600.0},
                  {"hazard", e.hazard},
                  {"reason", reason_name(e.reason)}});
  auto& arcs = j["arcs"] = nlohmann::json::array();
  for (const auto& p : env.log().executed) {
    std::vector<std::array<double, 3>> pts;
    const double t1 = p.t_start + p.t_wait + p.t_hohmann +
                      p.t_correction;  // the pass (phasing drawn separately would clutter)
    const double step = env.config().hazard.sample_step_s;  // the collision check's sampling step
    for (double t = p.t_start + p.t_wait; t <= t1 + 1e-9; t += step) {
      const auto x = p.position(t);
      pts.push_back({x.x(), x.y(), x.z()});
    }
    arcs.push_back(pts);
  }
  auto& orbits = j["debris_orbits"] = nlohmann::json::array();
  for (const auto& d : env.scenario().debris)
    orbits.push_back(
        {{"a", d.orbit.a}, {"i", d.orbit.i}, {"raan", d.orbit.raan}, {"visited", env.visited(d.index)}});
  return j;
}

// The files an evaluation writes, and the figures kessler report draws from them: replaced as a
// set (an old gaps.csv or figure does not survive a new evaluation).
bool is_eval_result(const std::string& name) {
  static const char* files[] = {"episodes.csv", "summary.csv", "summary.md", "missions.json",
                                "gaps.csv",     "bounds.csv",  "trials.csv", "trial-gaps.csv"};
  for (const char* f : files)
    if (name == f) return true;
  return name.size() > 4 && name.compare(name.size() - 4, 4, ".png") == 0;
}

// Fails before any work when the output folder cannot be created or written, or holds the
// results of an earlier evaluation and force is not set.
void check_writable(const std::string& out_dir, bool force) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!force)
    for (const char* f : {"episodes.csv", "summary.csv", "missions.json"})
      if (fs::exists(fs::path(out_dir) / f))
        throw std::runtime_error(fmt::format(
            "--out: '{}' already holds results ({}); pass --force to replace them, or choose another --out",
            out_dir, f));
  fs::create_directories(out_dir, ec);
  if (ec || !fs::is_directory(out_dir))
    throw std::runtime_error(
        fmt::format("--out: cannot create the folder '{}'{}", out_dir, ec ? ": " + ec.message() : ""));
  check_writable_folder(out_dir);
}

// The bounds of `dir` (kessler bound) for the evaluation's cases, checked before any work: the same
// mission configuration and every case present.
// A trials.csv beside it (kessler bound --trials) is read too (`trials`); its rows bound the
// evaluation's episodes of those trials.
std::vector<BoundResult> load_bounds(const std::string& dir, const Config& cfg,
                                     const std::vector<EvalJob>& jobs, double& time_limit,
                                     std::vector<TrialBoundResult>& trials, double& trial_limit) {
  namespace fs = std::filesystem;
  const fs::path csv = fs::path(dir) / "bounds.csv", conf = fs::path(dir) / "config.toml";
  const fs::path tcsv = fs::path(dir) / "trials.csv";
  if (!fs::is_regular_file(csv))
    throw std::runtime_error(
        fmt::format("--bounds: no bounds.csv in '{}' (run kessler bound --out {})", dir, dir));
  if (fs::is_regular_file(tcsv)) trials = read_trials_csv(tcsv.string(), &trial_limit);
  if (!fs::is_regular_file(conf))
    throw std::runtime_error(
        fmt::format("--bounds: no config.toml in '{}' (not a kessler bound folder)", dir));
  const std::string diff =
      first_difference(read_config_file(conf.string()), config_to_toml(cfg, true), "there", "here");
  if (!diff.empty())
    throw std::runtime_error(
        fmt::format("--bounds: {} was made for another configuration ({})", conf.string(), diff));
  auto rows = read_bounds_csv(csv.string(), &time_limit);
  for (const auto& j : jobs)
    for (int c = j.first_case; c < j.first_case + j.cases; ++c)
      if (std::none_of(rows.begin(), rows.end(), [&](const BoundResult& r) { return r.test_case == c; }))
        throw std::runtime_error(fmt::format("--bounds: {} has no row for test case {}", csv.string(), c));
  return rows;
}

int run_eval(const Config& cfg, std::vector<EvalJob> jobs, const EvalOptions& opt, const std::string& out_dir,
             bool print_table, bool force, const std::string& bounds_dir = "") {
  const bool root = dist::is_root();  // under MPI every rank evaluates, the root alone writes
  if (root) check_writable(out_dir, force);
  double bound_limit = 0.0, trial_limit = 0.0;
  std::vector<TrialBoundResult> trials;
  const auto bounds = bounds_dir.empty()
                          ? std::vector<BoundResult>{}
                          : load_bounds(bounds_dir, cfg, jobs, bound_limit, trials, trial_limit);
  const auto t0 = std::chrono::steady_clock::now();
  auto results = evaluate(cfg, jobs, opt);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!root) return 0;
  const auto summary = summarize(results);
  namespace fs = std::filesystem;
  OutputSet set(out_dir, is_eval_result);
  set.add("episodes.csv", episodes_csv(results));
  set.add("summary.csv", summary_csv(summary));
  std::string md = "# Kessler evaluation\n\n";
  for (const auto& j : jobs) md += fmt::format("- {}: {} cases x {} trials\n", j.strategy, j.cases, j.trials);
  const auto& m = opt.params.mcts;
  md += fmt::format(
      "- MCTS: {} simulations, rollout depth {}, c = {}, evaluator {} ({} rollouts), prior {}, tree reuse "
      "{}; "
      "beam: width {}, depth {}\n- wall time {:.1f} s on {}\n\n",
      m.simulations, m.rollout_depth, m.c_uct, m.evaluator, m.rollout_policy, m.prior,
      m.reuse_tree ? "on" : "off", opt.params.beam.width, opt.params.beam.depth, wall, jobs_text(opt.jobs));
  // a line for each planner evaluated that has settings of its own, before the blank line
  auto runs = [&](std::string_view s) {
    return std::any_of(jobs.begin(), jobs.end(), [&](const EvalJob& j) { return j.strategy == s; });
  };
  auto setting = [&](const std::string& line) { md.insert(md.size() - 1, line); };
  if (runs("rl-mcts"))
    setting(fmt::format(
        "- rl-mcts: {} simulations, leaf value {:g} x value network + {:g} x "
        "{} rollout, widening {:g}, c = {:g}\n",
        m.rl_simulations, 1.0 - m.rl_value_mix, m.rl_value_mix, m.rl_rollout, m.rl_widening, m.rl_c_uct));
  if (runs("rl-beam"))
    setting(fmt::format("- rl-beam: width {}, depth {}, ranked by the policy's completion\n",
                        opt.params.beam.rl_width, opt.params.beam.rl_depth));
  if (runs("rl-rollout"))
    setting(
        fmt::format("- rl-rollout: the top {} actions valued by {} completions with hazards each, margin "
                    "{:g} visits{}\n",
                    opt.params.rollout.top, opt.params.rollout.hazard_seeds, opt.params.rollout.margin,
                    opt.params.rollout.detours ? ", detours valued too" : ", detours not valued"));
  if (runs("rl-lookahead"))
    setting(
        fmt::format("- rl-lookahead: the policy's choice and its {} most likely other affordable {}, each "
                    "flown {} steps with no new hazard, then the value network; margin {:g} visits\n",
                    opt.params.lookahead.top, opt.params.lookahead.top == 1 ? "action" : "actions",
                    opt.params.lookahead.depth, opt.params.lookahead.margin));
  if (opt.params.policy &&
      std::any_of(jobs.begin(), jobs.end(), [](const EvalJob& j) { return needs_policy(j.strategy); }))
    setting(fmt::format("- policy: {}\n", PolicyOptions::label(opt.params.policy_source)));
  md += summary_markdown(summary);
  std::vector<std::string> written = {"episodes.csv", "summary.csv", "summary.md", "missions.json"};
  if (!bounds_dir.empty()) {
    const auto gaps = strategy_gaps(summary, bounds);
    md += fmt::format("\n## Gap to the best known mission and to the upper bound ({})\n\n", bounds_dir);
    md += gaps_markdown(gaps);
    set.add("gaps.csv", gaps_csv(gaps));
    std::vector<BoundResult> used;  // the rows of this evaluation's cases, for the report
    for (const auto& b : bounds)
      for (const auto& j : jobs)
        if (b.test_case >= j.first_case && b.test_case < j.first_case + j.cases) {
          used.push_back(b);
          break;
        }
    set.add("bounds.csv", bounds_csv(used, bound_limit));
    written.push_back("gaps.csv");
    written.push_back("bounds.csv");
    const auto tg = trial_gaps(results, trials);
    if (!tg.empty()) {
      md += fmt::format(
          "\n## Per trial: gap to the trial's best known sequence and to its bound (trials.csv, {} s per "
          "case)\n\n",
          trial_limit);
      md += trial_gaps_markdown(tg);
      std::string tcsv =
          "strategy,episodes,avg_debris,best_known,upper_bound,gap_best,gap_bound,above_best\n";
      for (const auto& g : tg)
        tcsv += fmt::format("{},{},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{}\n", g.strategy, g.episodes, g.avg,
                            g.best_known, g.upper_bound, g.best_known - g.avg, g.upper_bound - g.avg,
                            g.above_best);
      set.add("trial-gaps.csv", tcsv);
      written.push_back("trial-gaps.csv");
      for (const auto& g : tg)
        if (g.above_bound > 0)
          throw std::logic_error(fmt::format("{}: {} episodes above their trial's proven bound (a bug)",
                                             g.strategy, g.above_bound));
    }
    for (const auto& g : gaps)
      if (g.above_bound_cases > 0)
        throw std::logic_error(
            fmt::format("{}: {} cases with an episode above the proven upper bound (a bug)", g.strategy,
                        g.above_bound_cases));
  }
  set.add("summary.md", md);
  // one example mission per strategy (the first evaluated case, trial 0) for the report's timeline
  // and 3-D view
  const auto cat = load_catalogue(cfg);
  nlohmann::json ex = nlohmann::json::array();
  for (const auto& j : jobs) {
    Env proto(cfg, cat), fin(cfg, cat);
    auto pl = make_planner(j.strategy, opt.params);
    const auto r = run_episode(proto, *pl, j.strategy, j.first_case, 0, &fin);
    ex.push_back(mission_json(fin, r));
  }
  set.add("missions.json", ex.dump());
  set.commit();  // the whole set at once: a reader sees the old results or these
  if (print_table) fmt::print("{}", md);
  fmt::print("wrote {}/{}\n", out_dir, fmt::join(written, ", "));
  return 0;
}

// ---- kessler eval ----
struct EvalArgs {
  ConfigOptions config;
  PolicyOptions policy;
  PlannerOptions planner;
  std::string strategies, out = "results/eval", bounds;
  int cases = 100, trials = 10, jobs = 2, first_case = 0;
  bool quiet = false, force = false;
};

int eval_command(const EvalArgs& a) {
  std::string list = a.strategies;
  if (list.empty()) {
    if (a.policy.available()) list = fmt::format("{}", fmt::join(default_strategy_names(), ","));
    else {
      list = "greedy-greedy,beam,mcts,random";
      if (dist::is_root())
        fmt::print(stderr, "kessler eval: no policy at {}; running the non-learned strategies ({})\n",
                   a.policy.file.empty() ? PolicyOptions::bundled() : a.policy.file, list);
    }
  }
  std::vector<EvalJob> js;
  bool rl = false;
  for (const auto& s : strategy_list(list, "--strategies")) {
    js.push_back({s, a.cases, a.trials, a.first_case});
    rl = rl || needs_policy(s);
  }
  const Config cfg = a.planner.apply(a.config.resolve());
  EvalOptions opt;
  opt.params = search_params(cfg);
  if (rl) a.policy.load_into(opt.params, cfg);
  opt.jobs = a.jobs;
  opt.progress = !a.quiet;
  return run_eval(cfg, js, opt, a.out, true, a.force, a.bounds);
}

void add_eval_command(CLI::App& app) {
  auto a = std::make_shared<EvalArgs>();
  auto* sub = app.add_subcommand("eval", "Run the evaluation protocol: strategies x test cases x trials");
  a->config.add(sub);
  a->policy.add(sub);
  sub->add_option(
      "--strategies", a->strategies,
      fmt::format("Comma-separated: {} [default: all eight when a policy is available, "
                  "else the four non-learned ones; rl-beam, rl-rollout and rl-lookahead only when named]",
                  fmt::join(strategy_names(), ", ")));
  sub->add_option("--cases", a->cases, "Test cases (scenario seeds), at most 100 in the protocol")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  sub->add_option("--trials", a->trials, "Hazard seeds per case")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  sub->add_option("--first-case", a->first_case,
                  "First test case: cases K .. K + N - 1 (scenario seeds 1,000,000 + k); "
                  "cases past 99 check a result outside the protocol's")
      ->capture_default_str()
      ->check(CLI::Range(0, 999999));
  sub->add_option("--jobs", a->jobs, "Parallel workers")->capture_default_str()->check(CLI::Range(1, 256));
  sub->add_option("--out", a->out, "Output folder")->capture_default_str();
  sub->add_flag("--quiet", a->quiet, "No progress bar");
  sub->add_flag("--force", a->force, "Replace the results already in --out");
  sub->add_option("--bounds", a->bounds,
                  "Folder of kessler bound for the same configuration and cases: adds each strategy's gap to "
                  "the best known mission and to the upper bound (summary.md, gaps.csv)");
  a->planner.add(sub);
  registry().push_back({sub, [a] { return eval_command(*a); }});
}

// ---- kessler main ----
struct MainArgs {
  ConfigOptions config;
  PlannerOptions planner;
  bool full = false;
  int jobs = 2;
  std::string out = "results/main";
  bool force = false;
};

int main_command(const MainArgs& a) {
  EvalOptions opt;
  opt.jobs = a.jobs;
  // MCTS on 3 trials per case by default (its decisions take milliseconds), all 10 with --full
  std::vector<EvalJob> js = {
      {"greedy-greedy", 100, 10}, {"beam", 100, 10}, {"mcts", 100, a.full ? 10 : 3}, {"random", 100, 10}};
  const Config cfg = a.planner.apply(a.config.resolve());
  opt.params = search_params(cfg);
  PolicyOptions popt;
  if (popt.available()) {
    try {
      popt.load_into(opt.params, cfg);
      js.insert(js.begin(), {{"rl-rl", 100, 10}, {"rl-greedy", 100, 10}, {"greedy-rl", 100, 10}});
    } catch (const PolicyError& e) {
      if (dist::is_root()) fmt::print(stderr, "kessler main: skipping the RL strategies: {}\n", e.what());
    }
  }
  if (dist::is_root())
    fmt::print("Kessler main job ({}): {}\n",
               a.full ? "full protocol"
                      : "default: MCTS on 3 trials per case instead of 10; --full for the complete protocol",
               a.config.file.empty() ? "preset " + a.config.preset : a.config.file);
  return run_eval(cfg, js, opt, a.out, true, a.force);
}

void add_main_command(CLI::App& app) {
  auto a = std::make_shared<MainArgs>();
  auto* sub = app.add_subcommand(
      "main", "The main job: every strategy on the 100-case test set (the RL ones with the bundled policy)");
  a->config.add(sub);
  a->planner.add(sub);
  sub->add_flag("--full", a->full,
                "The complete protocol: 100 cases x 10 trials for every strategy, MCTS included");
  sub->add_option("--jobs", a->jobs, "Parallel workers")->capture_default_str()->check(CLI::Range(1, 256));
  sub->add_option("--out", a->out, "Output folder")->capture_default_str();
  sub->add_flag("--force", a->force, "Replace the results already in --out");
  registry().push_back({sub, [a] { return main_command(*a); }});
}

// ---- kessler plan ----
struct PlanArgs {
  ConfigOptions config;
  PolicyOptions policy;
  PlannerOptions planner;
  std::string strategy = "greedy-greedy", out;
  int test_case = 0, trial = 0;
};

int plan_command(const PlanArgs& a) {
  const Config cfg = a.planner.apply(a.config.resolve());
  StrategyParams params = search_params(cfg);
  const auto cat = load_catalogue(cfg);
  Env proto(cfg, cat), fin(cfg, cat);
  if (needs_policy(a.strategy)) a.policy.load_into(params, cfg);
  auto pl = make_planner(a.strategy, params);
  const auto r = run_episode(proto, *pl, a.strategy, a.test_case, a.trial, &fin);
  fmt::print("{}\n\n", r.mission.empty() ? "(nothing executed)" : r.mission);
  fmt::print("strategy {} | case {} trial {} (scenario seed {}, hazard seed {})\n", a.strategy, a.test_case,
             a.trial, r.scenario_seed, r.hazard_seed);
  fmt::print(
      "debris visited {} | mission time {:.1f} h | total dv {:.3f} km/s | refuels {} | CA {} | hazards {} | "
      "collisions {} | "
      "end: {} | {:.3f} ms/decision\n",
      r.debris_visited, r.mission_time_h, r.total_dv_kms, r.refuels, r.ca_maneuvers, r.hazards, r.collisions,
      r.reason, r.decision_ms);
  if (!a.out.empty()) {
    nlohmann::json arr = nlohmann::json::array();
    arr.push_back(mission_json(fin, r));
    write_atomic((std::filesystem::path(a.out) / "missions.json").string(), arr.dump());
  }
  return 0;
}

void add_plan_command(CLI::App& app) {
  auto a = std::make_shared<PlanArgs>();
  auto* sub = app.add_subcommand("plan", "Fly one mission with a strategy and print the mission string");
  a->config.add(sub);
  a->policy.add(sub);
  sub->add_option("--strategy", a->strategy, "Strategy name")->capture_default_str();
  sub->add_option("--case", a->test_case, "Test case (scenario seed 1000000 + case)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--trial", a->trial, "Trial (hazard seed)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--out", a->out, "Write mission.json (trace and trajectory) into this folder");
  a->planner.add(sub);
  registry().push_back({sub, [a] { return plan_command(*a); }});
}

// ---- kessler report ----
// Runs a program with an argument vector (no shell, so no quoting of the folder name); returns its
// exit status.
int run_program(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const auto& x : argv) args.push_back(const_cast<char*>(x.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0], nullptr, nullptr, args.data(), environ);
  if (rc != 0) throw std::runtime_error(fmt::format("cannot run {}: {}", argv[0], std::strerror(rc)));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR)
      throw std::runtime_error(fmt::format("waiting for {}: {}", argv[0], std::strerror(errno)));
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}

void add_report_command(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  auto* sub = app.add_subcommand("report", "Draw the figures (PNG) of an evaluation output folder");
  sub->add_option("dir", *dir, "Output folder of kessler eval / main, or a training run folder")->required();
  registry().push_back(
      {sub, [dir] {
         if (!std::filesystem::is_directory(*dir))
           throw std::runtime_error(fmt::format("kessler report: '{}' is not a folder", *dir));
         return run_program({"/usr/bin/python3", data_path("../scripts/report.py"), *dir}) == 0 ? 0 : 1;
       }});
}

}  // namespace

void add_eval(CLI::App& app) {
  add_eval_command(app);
  add_main_command(app);
  add_plan_command(app);
  add_report_command(app);
}

}  // namespace kessler::cli
