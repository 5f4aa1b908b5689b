// kessler eval / plan / main / report.
#include <fmt/core.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "commands.hpp"
#include "kessler/eval/evaluate.hpp"

namespace kessler::cli {

namespace {

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string x;
  while (std::getline(ss, x, ',')) if (!x.empty()) out.push_back(x);
  return out;
}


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
  for (const auto& e : env.trace())
    tr.push_back({{"label", e.label}, {"executed", e.executed}, {"dv_kms", e.dv}, {"duration_s", e.duration},
                  {"fuel_after", e.fuel_after}, {"time_after_h", e.time_after / 3600.0}, {"hazard", e.hazard},
                  {"reason", reason_name(e.reason)}});
  auto& arcs = j["arcs"] = nlohmann::json::array();
  for (const auto& p : env.executed_plans()) {
    std::vector<std::array<double, 3>> pts;
    const double t1 = p.t_start + p.t_wait + p.t_hohmann + p.t_correction;  // the pass (phasing drawn separately would clutter)
    for (double t = p.t_start + p.t_wait; t <= t1 + 1e-9; t += 60.0) {
      const auto x = p.position(t);
      pts.push_back({x.x(), x.y(), x.z()});
    }
    arcs.push_back(pts);
  }
  auto& orbits = j["debris_orbits"] = nlohmann::json::array();
  for (const auto& d : env.scenario().debris)
    orbits.push_back({{"a", d.orbit.a}, {"i", d.orbit.i}, {"raan", d.orbit.raan}, {"visited", env.visited(d.index)}});
  return j;
}

int run_eval(const Config& cfg, std::vector<EvalJob> jobs, const EvalOptions& opt, const std::string& out_dir, bool print_table) {
  const auto t0 = std::chrono::steady_clock::now();
  auto results = evaluate(cfg, jobs, opt);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto summary = summarize(results);
  namespace fs = std::filesystem;
  fs::create_directories(out_dir);
  write_atomic((fs::path(out_dir) / "episodes.csv").string(), episodes_csv(results));
  write_atomic((fs::path(out_dir) / "summary.csv").string(), summary_csv(summary));
  std::string md = "# Kessler evaluation\n\n";
  for (const auto& j : jobs) md += fmt::format("- {}: {} cases x {} trials\n", j.strategy, j.cases, j.trials);
  const auto& m = opt.params.mcts;
  md += fmt::format("- MCTS: {} simulations, rollout depth {}, c = {}, evaluator {} ({} rollouts), prior {}, tree reuse {}; "
                    "beam: width {}, depth {}\n- wall time {:.1f} s on {} jobs\n\n",
                    m.simulations, m.rollout_depth, m.c_uct, m.evaluator, m.rollout_policy, m.prior, m.reuse_tree ? "on" : "off",
                    opt.params.beam.width, opt.params.beam.depth, wall, opt.jobs);
  md += summary_markdown(summary);
  write_atomic((fs::path(out_dir) / "summary.md").string(), md);
  // one example mission per strategy (case 0, trial 0) for the report's timeline and 3-D view
  const auto cat = load_catalogue(cfg);
  nlohmann::json ex = nlohmann::json::array();
  for (const auto& j : jobs) {
    Env proto(cfg, cat), fin(cfg, cat);
    auto pl = make_planner(j.strategy, opt.params);
    const auto r = run_episode(proto, *pl, j.strategy, 0, 0, &fin);
    ex.push_back(mission_json(fin, r));
  }
  write_atomic((fs::path(out_dir) / "missions.json").string(), ex.dump());
  if (print_table) fmt::print("{}", md);
  fmt::print("wrote {}/episodes.csv, summary.csv, summary.md, missions.json\n", out_dir);
  return 0;
}

}  // namespace

void add_eval(CLI::App& app) {
  {
    auto* sub = app.add_subcommand("eval", "Run the evaluation protocol: strategies x test cases x trials");
    static ConfigOptions copt;
    static std::string strategies;
    static int cases = 100, trials = 10, jobs = 2;
    static std::string out = "results/eval";
    static EvalOptions opt;
    static PolicyOptions popt;
    static PlannerOptions plopt;
    static bool quiet = false;
    static int first_case = 0;
    copt.add(sub);
    popt.add(sub);
    sub->add_option("--strategies", strategies, fmt::format("Comma-separated: {} [default: all seven when a policy is available, "
                                                            "else the four non-learned ones]", fmt::join(strategy_names(), ", ")));
    sub->add_option("--cases", cases, "Test cases (scenario seeds), at most 100 in the protocol")->capture_default_str()->check(CLI::Range(1, 100000));
    sub->add_option("--trials", trials, "Hazard seeds per case")->capture_default_str()->check(CLI::Range(1, 100000));
    sub->add_option("--first-case", first_case, "First test case: cases K .. K + N - 1 (scenario seeds 1,000,000 + k); "
                                                "cases past 99 check a result outside the protocol's")
        ->capture_default_str()->check(CLI::Range(0, 999999));
    sub->add_option("--jobs", jobs, "Parallel workers")->capture_default_str()->check(CLI::Range(1, 256));
    sub->add_option("--out", out, "Output folder")->capture_default_str();
    sub->add_flag("--quiet", quiet, "No progress bar");
    plopt.add(sub);
    registry().push_back({sub, [] {
      std::vector<EvalJob> js;
      std::string list = strategies;
      if (list.empty()) {
        if (popt.available()) list = fmt::format("{}", fmt::join(strategy_names(), ","));
        else {
          list = "greedy-greedy,beam,mcts,random";
          fmt::print(stderr, "kessler eval: no policy at {}; running the non-learned strategies ({})\n",
                     popt.file.empty() ? PolicyOptions::bundled() : popt.file, list);
        }
      }
      bool rl = false;
      for (const auto& s : split(list)) {
        js.push_back({s, cases, trials, first_case});
        rl = rl || needs_policy(s);
      }
      const Config cfg = plopt.apply(copt.resolve());
      opt.params.mcts = cfg.mcts;
      opt.params.beam = cfg.beam;
      if (rl) popt.load_into(opt.params, cfg);
      opt.jobs = jobs;
      opt.progress = !quiet;
      return run_eval(cfg, js, opt, out, true);
    }});
  }
  {
    auto* sub = app.add_subcommand("main", "The main job: every strategy on the 100-case test set (the RL ones with the bundled policy)");
    static ConfigOptions copt;
    static bool full = false;
    static int jobs = 2;
    static std::string out = "results/main";
    static PlannerOptions plopt;
    copt.add(sub);
    plopt.add(sub);
    sub->add_flag("--full", full, "The complete protocol: 100 cases x 10 trials for every strategy, MCTS at 200 simulations");
    sub->add_option("--jobs", jobs, "Parallel workers")->capture_default_str()->check(CLI::Range(1, 256));
    sub->add_option("--out", out, "Output folder")->capture_default_str();
    registry().push_back({sub, [] {
      EvalOptions opt;
      opt.jobs = jobs;
      std::vector<EvalJob> js;
      if (full) {
        js = {{"greedy-greedy", 100, 10}, {"beam", 100, 10}, {"mcts", 100, 10}, {"random", 100, 10}};
      } else {
        js = {{"greedy-greedy", 100, 10}, {"beam", 100, 10}, {"mcts", 100, 3}, {"random", 100, 10}};
      }
      const Config cfg = plopt.apply(copt.resolve());
      opt.params.mcts = cfg.mcts;
      opt.params.beam = cfg.beam;
      PolicyOptions popt;
      if (popt.available()) {
        try {
          popt.load_into(opt.params, cfg);
          js.insert(js.begin(), {{"rl-rl", 100, 10}, {"rl-greedy", 100, 10}, {"greedy-rl", 100, 10}});
        } catch (const PolicyError& e) {
          fmt::print(stderr, "kessler main: skipping the RL strategies: {}\n", e.what());
        }
      }
      fmt::print("Kessler main job ({}): {}\n", full ? "full protocol" : "default: MCTS on 3 trials per case instead of 10; --full for the complete protocol",
                 copt.file.empty() ? "preset " + copt.preset : copt.file);
      return run_eval(cfg, js, opt, out, true);
    }});
  }
  {
    auto* sub = app.add_subcommand("plan", "Fly one mission with a strategy and print the mission string");
    static ConfigOptions copt;
    static std::string strategy = "greedy-greedy";
    static int test_case = 0, trial = 0;
    static StrategyParams params;
    static PolicyOptions popt;
    static PlannerOptions plopt;
    static std::string out;
    copt.add(sub);
    popt.add(sub);
    sub->add_option("--strategy", strategy, "Strategy name")->capture_default_str();
    sub->add_option("--case", test_case, "Test case (scenario seed 1000000 + case)")->capture_default_str()->check(CLI::NonNegativeNumber);
    sub->add_option("--trial", trial, "Trial (hazard seed)")->capture_default_str()->check(CLI::NonNegativeNumber);
    sub->add_option("--out", out, "Write mission.json (trace and trajectory) into this folder");
    plopt.add(sub);
    registry().push_back({sub, [] {
      const Config cfg = plopt.apply(copt.resolve());
      params.mcts = cfg.mcts;
      params.beam = cfg.beam;
      const auto cat = load_catalogue(cfg);
      Env proto(cfg, cat), fin(cfg, cat);
      if (needs_policy(strategy)) {
        popt.load_into(params, cfg);
      }
      auto pl = make_planner(strategy, params);
      const auto r = run_episode(proto, *pl, strategy, test_case, trial, &fin);
      fmt::print("{}\n\n", r.mission.empty() ? "(nothing executed)" : r.mission);
      fmt::print("strategy {} | case {} trial {} (scenario seed {}, hazard seed {})\n", strategy, test_case, trial, r.scenario_seed, r.hazard_seed);
      fmt::print("debris visited {} | mission time {:.1f} h | total dv {:.3f} km/s | refuels {} | CA {} | hazards {} | collisions {} | end: {} | {:.3f} ms/decision\n",
                 r.debris_visited, r.mission_time_h, r.total_dv_kms, r.refuels, r.ca_maneuvers, r.hazards, r.collisions, r.reason, r.decision_ms);
      if (!out.empty()) {
        nlohmann::json arr = nlohmann::json::array();
        arr.push_back(mission_json(fin, r));
        write_atomic((std::filesystem::path(out) / "missions.json").string(), arr.dump());
      }
      return 0;
    }});
  }
  {
    auto* sub = app.add_subcommand("report", "Draw the figures (PNG) of an evaluation output folder");
    static std::string dir;
    sub->add_option("dir", dir, "Output folder of kessler eval / main")->required();
    registry().push_back({sub, [] {
      const std::string script = data_path("../scripts/report.py");
      const std::string cmd = fmt::format("/usr/bin/python3 '{}' '{}'", script, dir);
      return std::system(cmd.c_str()) == 0 ? 0 : 1;
    }});
  }
}

}  // namespace kessler::cli
