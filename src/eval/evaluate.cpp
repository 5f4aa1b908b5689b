#include "kessler/eval/evaluate.hpp"
#include "kessler/util/dist.hpp"
#include "kessler/util/progress.hpp"
#include "kessler/util/thread_pool.hpp"

#include "kessler/plan/episode.hpp"
#include "kessler/plan/policy_search.hpp"

#include <fmt/core.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace kessler {

std::vector<std::string> default_strategy_names() {
  return {"rl-rl", "rl-greedy", "greedy-rl", "rl-mcts", "greedy-greedy", "mcts", "beam", "random"};
}

std::vector<std::string> strategy_names() {
  auto all = default_strategy_names();
  all.emplace_back("rl-beam");
  all.emplace_back("rl-rollout");
  all.emplace_back("rl-lookahead");
  return all;
}

std::unique_ptr<Planner> make_planner(const std::string& s, const StrategyParams& p) {
  if (s == "greedy-greedy")
    return std::make_unique<Mode>(s, std::make_unique<GreedySequence>(), std::make_unique<GreedyCA>());
  if (s == "mcts") return std::make_unique<Mcts>(p.mcts);
  if (s == "beam")
    return std::make_unique<Mode>(s, std::make_unique<BeamSearch>(p.beam), std::make_unique<GreedyCA>());
  if (s == "random") return std::make_unique<RandomPlanner>();
  if (needs_policy(s)) {
    if (!p.policy)
      throw std::invalid_argument(fmt::format("strategy '{}' needs a trained policy (--policy FILE)", s));
    if (s == "rl-rl") return std::make_unique<RlPlanner>(p.policy, RlRole::all, p.rl_sample);
    if (s == "rl-mcts") return make_rl_mcts(p.policy, p.mcts, p.policy_source);
    if (s == "rl-beam") return std::make_unique<BeamSearch>(rl_beam_params(p.beam), p.policy);
    if (s == "rl-rollout") return std::make_unique<PolicyRollout>(p.policy, p.rollout);
    if (s == "rl-lookahead") return std::make_unique<PolicyLookahead>(p.policy, p.lookahead, p.policy_source);
    if (s == "rl-greedy")
      return std::make_unique<Mode>(s, std::make_unique<RlPlanner>(p.policy, RlRole::sequence, p.rl_sample),
                                    std::make_unique<GreedyCA>());
    return std::make_unique<Mode>(s, std::make_unique<GreedySequence>(),
                                  std::make_unique<RlPlanner>(p.policy, RlRole::ca, p.rl_sample));
  }
  throw std::invalid_argument(
      fmt::format("unknown strategy '{}' (known: {})", s, fmt::join(strategy_names(), ", ")));
}

BeamParams rl_beam_params(const BeamConfig& c) {
  BeamParams p = c;
  p.width = c.rl_width;
  p.depth = c.rl_depth;
  return p;
}

bool needs_policy(const std::string& s) {
  return s == "rl-rl" || s == "rl-greedy" || s == "greedy-rl" || s == "rl-mcts" || s == "rl-beam" ||
         s == "rl-rollout" || s == "rl-lookahead";
}

std::uint64_t test_scenario_seed(int c) { return TEST_SEED_BASE + static_cast<std::uint64_t>(c); }
std::uint64_t test_hazard_seed(int c, int trial) {
  return derive_seed(test_scenario_seed(c), Stream::test_hazard, static_cast<std::uint64_t>(trial));
}

EpisodeResult run_episode(const Env& prototype, Planner& planner, const std::string& strategy, int c,
                          int trial, Env* final_state) {
  Env env = prototype;
  EpisodeResult r;
  r.strategy = strategy;
  r.test_case = c;
  r.trial = trial;
  r.scenario_seed = test_scenario_seed(c);
  r.hazard_seed = test_hazard_seed(c, trial);
  env.reset(r.scenario_seed, r.hazard_seed);
  const EpisodeRun run = play_episode(env, planner, derive_seed(r.hazard_seed, Stream::planner));
  r.decisions = run.decisions;
  const double wall = run.decision_ms;
  r.debris_visited = env.visited_count();
  r.mission_time_h = env.log().mission_time / 3600.0;
  r.total_dv_kms = env.log().total_dv;
  r.collisions = env.log().collisions;
  r.refuels = env.log().refuels;
  for (double t : env.log().refuel_times) r.refuel_times_h.push_back(t / 3600.0);
  r.ca_maneuvers = env.log().ca_maneuvers;
  r.hazards = env.log().hazards_drawn;
  r.reason = reason_name(env.reason());
  r.decision_ms = r.decisions > 0 ? wall / r.decisions : 0.0;
  r.mission = env.log().mission_string();
  if (final_state) *final_state = env;
  return r;
}

namespace {
// An episode's result as JSON (doubles written to round-trip exactly), for results sent between
// MPI ranks.
nlohmann::json episode_to_json(const EpisodeResult& r) {
  return {{"s", r.strategy},     {"c", r.test_case},       {"t", r.trial},           {"ss", r.scenario_seed},
          {"hs", r.hazard_seed}, {"d", r.debris_visited},  {"mt", r.mission_time_h}, {"dv", r.total_dv_kms},
          {"col", r.collisions}, {"ref", r.refuels},       {"ca", r.ca_maneuvers},   {"hz", r.hazards},
          {"dec", r.decisions},  {"rt", r.refuel_times_h}, {"why", r.reason},        {"ms", r.decision_ms},
          {"m", r.mission}};
}

EpisodeResult episode_from_json(const nlohmann::json& j) {
  EpisodeResult r;
  r.strategy = j.at("s").get<std::string>();
  r.test_case = j.at("c").get<int>();
  r.trial = j.at("t").get<int>();
  r.scenario_seed = j.at("ss").get<std::uint64_t>();
  r.hazard_seed = j.at("hs").get<std::uint64_t>();
  r.debris_visited = j.at("d").get<int>();
  r.mission_time_h = j.at("mt").get<double>();
  r.total_dv_kms = j.at("dv").get<double>();
  r.collisions = j.at("col").get<int>();
  r.refuels = j.at("ref").get<int>();
  r.ca_maneuvers = j.at("ca").get<int>();
  r.hazards = j.at("hz").get<int>();
  r.decisions = j.at("dec").get<int>();
  r.refuel_times_h = j.at("rt").get<std::vector<double>>();
  r.reason = j.at("why").get<std::string>();
  r.decision_ms = j.at("ms").get<double>();
  r.mission = j.at("m").get<std::string>();
  return r;
}
}  // namespace

std::vector<EpisodeResult> evaluate(const Config& config, const std::vector<EvalJob>& jobs,
                                    const EvalOptions& opt) {
  const auto cat = load_catalogue(config);
  const Env prototype(config, cat);
  struct Item {
    int job, c, trial;
  };
  std::vector<Item> items;
  for (int j = 0; j < static_cast<int>(jobs.size()); ++j) {
    (void)make_planner(jobs[j].strategy, opt.params);  // fail early on a bad name or a missing policy
    if (needs_policy(jobs[j].strategy)) opt.params.policy->check_compatible(config, opt.params.policy_source);
    for (int c = jobs[j].first_case; c < jobs[j].first_case + jobs[j].cases; ++c)
      for (int t = 0; t < jobs[j].trials; ++t) items.push_back({j, c, t});
  }
  std::vector<EpisodeResult> out(items.size());
  size_t done = 0;  // items collected (on the root: of every rank)
  std::mutex print_mutex;
  ProgressLine progress;
  const auto start = std::chrono::steady_clock::now();
  auto report = [&](size_t d) {
    if (!opt.progress || !dist::is_root()) return;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double eta = d > 0 ? el / d * (items.size() - d) : 0.0;
    const int width = 30, filled = static_cast<int>(width * d / std::max<size_t>(1, items.size()));
    std::lock_guard<std::mutex> lk(print_mutex);
    progress.show(
        fmt::format("[{}{}] {}/{} episodes  {:.0f}s elapsed  ETA {:.0f}s ", std::string(filled, '#'),
                    std::string(width - filled, '.'), d, items.size(), el, eta),
        d == items.size());
  };
  const int nthreads = std::max(1, std::min<int>(opt.jobs, static_cast<int>(items.size())));
  std::vector<std::vector<std::unique_ptr<Planner>>> planners(nthreads);  // per worker, per job
  for (auto& p : planners) p.resize(jobs.size());
  // Over MPI ranks the items are handed out by the root and the other ranks' results sent back
  // serialised; the root's own and a single process's are stored directly. On the root (or in one
  // process) out[k] is item k's result; the other ranks return an empty vector.
  const bool remote = !dist::is_root();
  dist::for_items(
      static_cast<int>(items.size()), nthreads,
      [&](int k, int worker) -> std::string {
        const Item& it = items[k];
        auto& pl = planners[worker][it.job];
        if (!pl) pl = make_planner(jobs[it.job].strategy, opt.params);
        EpisodeResult r = run_episode(prototype, *pl, jobs[it.job].strategy, it.c, it.trial);
        if (remote) return episode_to_json(r).dump();
        out[k] = std::move(r);
        return {};
      },
      [&](int k, std::string&& text) {  // on the root; text is empty for its own items
        if (!text.empty()) out[k] = episode_from_json(nlohmann::json::parse(text));
        report(++done);
      });
  if (remote) out.clear();
  return out;
}

std::vector<StrategySummary> summarize(const std::vector<EpisodeResult>& results) {
  std::vector<StrategySummary> out;
  std::map<std::string, size_t> index;
  std::map<std::pair<std::string, int>, std::vector<int>> per_case;
  for (const auto& r : results) {
    if (!index.count(r.strategy)) {
      index[r.strategy] = out.size();
      out.push_back(StrategySummary{});
      out.back().strategy = r.strategy;
    }
    auto& s = out[index[r.strategy]];
    if (s.episodes == 0) {
      s.min = r.debris_visited;
      s.max = r.debris_visited;
    }
    s.episodes += 1;
    s.avg += r.debris_visited;
    s.min = std::min<double>(s.min, r.debris_visited);
    s.max = std::max<double>(s.max, r.debris_visited);
    s.mean_time_h += r.mission_time_h;
    s.mean_dv += r.total_dv_kms;
    s.mean_collisions += r.collisions;
    s.mean_refuels += r.refuels;
    s.mean_ca += r.ca_maneuvers;
    s.mean_hazards += r.hazards;
    s.mean_decision_ms += r.decision_ms;
    per_case[{r.strategy, r.test_case}].push_back(r.debris_visited);
  }
  for (auto& s : out) {
    const double n = s.episodes;
    s.avg /= n;
    s.mean_time_h /= n;
    s.mean_dv /= n;
    s.mean_collisions /= n;
    s.mean_refuels /= n;
    s.mean_ca /= n;
    s.mean_hazards /= n;
    s.mean_decision_ms /= n;
  }
  for (const auto& [key, v] : per_case) {
    auto& s = out[index[key.first]];
    double sum = 0;
    for (int x : v) sum += x;
    s.per_case.push_back({key.second, sum / v.size(),
                          static_cast<double>(*std::min_element(v.begin(), v.end())),
                          static_cast<double>(*std::max_element(v.begin(), v.end()))});
    s.cases += 1;
  }
  return out;
}

std::string episodes_csv(const std::vector<EpisodeResult>& results) {
  std::string s =
      "strategy,case,trial,scenario_seed,hazard_seed,debris_visited,mission_time_h,total_dv_kms,collisions,"
      "refuels,refuel_times_h,ca_maneuvers,hazards,reason,decisions,decision_ms,mission\n";
  for (const auto& r : results) {
    std::vector<std::string> rt;
    for (double t : r.refuel_times_h) rt.push_back(fmt::format("{:.4f}", t));
    s += fmt::format("{},{},{},{},{},{},{:.6f},{:.6f},{},{},\"{}\",{},{},{},{},{:.4f},\"{}\"\n", r.strategy,
                     r.test_case, r.trial, r.scenario_seed, r.hazard_seed, r.debris_visited, r.mission_time_h,
                     r.total_dv_kms, r.collisions, r.refuels, fmt::join(rt, ";"), r.ca_maneuvers, r.hazards,
                     r.reason, r.decisions, r.decision_ms, r.mission);
  }
  return s;
}

std::string summary_csv(const std::vector<StrategySummary>& ss) {
  std::string s =
      "strategy,case,episodes,avg_debris,max_debris,min_debris,mean_mission_time_h,mean_total_dv_kms,"
      "mean_collisions,mean_refuels,mean_ca_maneuvers,mean_hazards,mean_decision_ms\n";
  for (const auto& x : ss) {
    s += fmt::format("{},all,{},{:.4f},{},{},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f}\n", x.strategy,
                     x.episodes, x.avg, x.max, x.min, x.mean_time_h, x.mean_dv, x.mean_collisions,
                     x.mean_refuels, x.mean_ca, x.mean_hazards, x.mean_decision_ms);
    for (const auto& c : x.per_case)
      s += fmt::format("{},{},{},{:.4f},{},{},,,,,,,\n", x.strategy, c.test_case,
                       x.episodes / std::max(1, x.cases), c.avg, c.max, c.min);
  }
  return s;
}

std::string summary_markdown(const std::vector<StrategySummary>& ss) {
  std::string s =
      "| strategy | episodes | avg debris | max | min | mission time [h] | total dv [km/s] | collisions | "
      "refuels | CA | hazards | decision [ms] |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& x : ss)
    s += fmt::format(
        "| {} | {} | {:.2f} | {:.0f} | {:.0f} | {:.1f} | {:.3f} | {:.3f} | {:.2f} | {:.2f} | {:.2f} | {:.3f} "
        "|\n",
        x.strategy, x.episodes, x.avg, x.max, x.min, x.mean_time_h, x.mean_dv, x.mean_collisions,
        x.mean_refuels, x.mean_ca, x.mean_hazards, x.mean_decision_ms);
  return s;
}

}  // namespace kessler
