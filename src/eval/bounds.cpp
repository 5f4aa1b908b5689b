#include "kessler/eval/bounds.hpp"
#include "kessler/util/csv.hpp"
#include "kessler/util/dist.hpp"
#include "kessler/util/progress.hpp"
#include "kessler/util/thread_pool.hpp"

#include <fmt/core.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace kessler {

namespace {
// A case's row as JSON, for rows sent between MPI ranks.
nlohmann::json bound_to_json(const BoundResult& r) {
  return {{"c", r.test_case},           {"ss", r.scenario_seed}, {"bk", r.best_known},
          {"src", r.best_source},       {"a", r.best_actions},   {"m", r.mission},
          {"hfb", r.hazard_free_bound}, {"p", r.proven},         {"ub", r.upper_bound},
          {"ux", r.upper_bound_exact},  {"sec", r.seconds},      {"n", r.nodes},
          {"rn", r.relaxed_nodes},      {"mem", r.memory_bytes}};
}

BoundResult bound_from_json(const nlohmann::json& j) {
  BoundResult r;
  r.test_case = j.at("c").get<int>();
  r.scenario_seed = j.at("ss").get<std::uint64_t>();
  r.best_known = j.at("bk").get<int>();
  r.best_source = j.at("src").get<std::string>();
  r.best_actions = j.at("a").get<std::vector<int>>();
  r.mission = j.at("m").get<std::string>();
  r.hazard_free_bound = j.at("hfb").get<int>();
  r.proven = j.at("p").get<bool>();
  r.upper_bound = j.at("ub").get<int>();
  r.upper_bound_exact = j.at("ux").get<bool>();
  r.seconds = j.at("sec").get<double>();
  r.nodes = j.at("n").get<std::uint64_t>();
  r.relaxed_nodes = j.at("rn").get<std::uint64_t>();
  r.memory_bytes = j.at("mem").get<std::size_t>();
  return r;
}
}  // namespace

std::vector<BoundResult> bound_cases(const Config& config, const BoundJob& job,
                                     const std::function<void(const BoundResult&)>& done,
                                     const std::vector<BoundResult>& known) {
  if (job.cases < 1) throw std::invalid_argument("bound: --cases must be at least 1");
  if (job.first_case < 0) throw std::invalid_argument("bound: --first-case must be at least 0");
  if (!(job.options.time_limit_s > 0.0))
    throw std::invalid_argument(
        fmt::format("bound: --time-limit must be positive (got {} s)", job.options.time_limit_s));
  const auto cat = load_catalogue(config);
  std::vector<BoundResult> out(job.cases);
  std::vector<int> todo;
  for (int k = 0; k < job.cases; ++k) {
    const int c = job.first_case + k;
    const auto it = std::find_if(known.begin(), known.end(), [&](const BoundResult& r) {
      return r.test_case == c && r.scenario_seed == test_scenario_seed(c);
    });
    if (it != known.end()) out[k] = *it;
    else todo.push_back(k);
  }
  ProgressLine progress;
  std::size_t finished = 0;
  int proven = 0;
  double gap = 0.0;
  const auto start = std::chrono::steady_clock::now();
  // over MPI ranks: cases handed out by the root, the other ranks' rows sent back serialised
  // (written by the root); the other ranks return an empty vector
  const bool remote = !dist::is_root();
  dist::for_items(
      static_cast<int>(todo.size()), job.jobs,
      [&](int i, int) -> std::string {
        const int k = todo[i], c = job.first_case + k;
        BoundResult r = bound_case(config, cat, c, test_scenario_seed(c), job.options);
        if (remote) return bound_to_json(r).dump();
        out[k] = std::move(r);
        return {};
      },
      [&](int i, std::string&& text) {
        const int k = todo[i];
        if (!text.empty()) out[k] = bound_from_json(nlohmann::json::parse(text));  // empty: the root's own
        const BoundResult& r = out[k];
        ++finished;
        proven += r.proven ? 1 : 0;
        gap += r.upper_bound - r.best_known;
        if (done) done(r);
        if (job.progress && dist::is_root()) {
          const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          const int width = 30, filled = static_cast<int>(width * finished / todo.size());
          progress.show(
              fmt::format("[{}{}] {}/{} cases  optimal (hazard-free) {}  mean bound - best {:.2f}  "
                          "{:.0f}s elapsed  ETA {:.0f}s ",
                          std::string(filled, '#'), std::string(width - filled, '.'), finished, todo.size(),
                          proven, gap / finished, el, el / finished * (todo.size() - finished)),
              finished == todo.size());
        }
      });
  if (remote) out.clear();
  return out;
}

namespace {
int strict_int(const std::string& s) {
  std::size_t pos = 0;
  const int v = std::stoi(s, &pos);
  if (pos != s.size()) throw std::invalid_argument(s);
  return v;
}

// The rows of a CSV file kessler bound wrote: the header must be `header` and every row have
// `fields` fields; `parse` turns one into a row (throwing on a bad value). Errors name the file
// and line.
template <class Row>
std::vector<Row> read_rows(const std::string& path, const char* header, std::size_t fields, const char* what,
                           const std::function<Row(const std::vector<std::string>&)>& parse) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("{}: cannot read the {} file", path, what));
  std::string line;
  if (!std::getline(in, line) || line != header)
    throw std::runtime_error(fmt::format("{}:1: not a {} of kessler bound (header differs)", path, what));
  std::vector<Row> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    const auto f = split_csv_line(line);
    if (f.size() != fields)
      throw std::runtime_error(
          fmt::format("{}:{}: expected {} fields, found {}", path, line_no, fields, f.size()));
    try {
      rows.push_back(parse(f));
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("{}:{}: malformed row ({})", path, line_no, e.what()));
    }
  }
  return rows;
}

nlohmann::json trial_to_json(const TrialBoundResult& r) {
  return {{"c", r.test_case},   {"t", r.trial},        {"ss", r.scenario_seed}, {"hs", r.hazard_seed},
          {"bk", r.best_known}, {"a", r.best_actions}, {"m", r.mission},        {"ub", r.upper_bound},
          {"p", r.proven},      {"sec", r.seconds},    {"n", r.nodes}};
}

TrialBoundResult trial_from_json(const nlohmann::json& j) {
  TrialBoundResult r;
  r.test_case = j.at("c").get<int>();
  r.trial = j.at("t").get<int>();
  r.scenario_seed = j.at("ss").get<std::uint64_t>();
  r.hazard_seed = j.at("hs").get<std::uint64_t>();
  r.best_known = j.at("bk").get<int>();
  r.best_actions = j.at("a").get<std::vector<int>>();
  r.mission = j.at("m").get<std::string>();
  r.upper_bound = j.at("ub").get<int>();
  r.proven = j.at("p").get<bool>();
  r.seconds = j.at("sec").get<double>();
  r.nodes = j.at("n").get<std::uint64_t>();
  return r;
}
}  // namespace

std::vector<TrialBoundResult> bound_cases_trials(
    const Config& config, const BoundJob& job, int trials,
    const std::function<void(const std::vector<TrialBoundResult>&)>& done,
    const std::vector<TrialBoundResult>& known, const std::vector<BoundResult>& hazard_free) {
  if (job.cases < 1) throw std::invalid_argument("bound: --cases must be at least 1");
  if (job.first_case < 0) throw std::invalid_argument("bound: --first-case must be at least 0");
  if (trials < 1) throw std::invalid_argument("bound: --trials must be at least 1");
  if (!(job.options.time_limit_s > 0.0))
    throw std::invalid_argument(
        fmt::format("bound: --time-limit must be positive (got {} s)", job.options.time_limit_s));
  const auto cat = load_catalogue(config);
  std::vector<std::vector<TrialBoundResult>> out(job.cases);
  std::vector<int> todo;
  for (int k = 0; k < job.cases; ++k) {
    const int c = job.first_case + k;
    for (int t = 0; t < trials; ++t) {
      const auto it = std::find_if(known.begin(), known.end(), [&](const TrialBoundResult& r) {
        return r.test_case == c && r.trial == t && r.hazard_seed == test_hazard_seed(c, t);
      });
      if (it == known.end()) break;
      out[k].push_back(*it);
    }
    if (static_cast<int>(out[k].size()) < trials) {
      out[k].clear();
      todo.push_back(k);
    }
  }
  ProgressLine progress;
  std::size_t finished = 0;
  int proven = 0, rows = 0;
  double gap = 0.0;
  const auto start = std::chrono::steady_clock::now();
  const bool remote = !dist::is_root();
  dist::for_items(
      static_cast<int>(todo.size()), job.jobs,
      [&](int i, int) -> std::string {
        const int k = todo[i], c = job.first_case + k;
        std::vector<std::uint64_t> seeds;
        for (int t = 0; t < trials; ++t) seeds.push_back(test_hazard_seed(c, t));
        const auto hf = std::find_if(hazard_free.begin(), hazard_free.end(), [&](const BoundResult& r) {
          return r.test_case == c && r.scenario_seed == test_scenario_seed(c);
        });
        auto res = bound_trials(config, cat, c, test_scenario_seed(c), seeds, job.options,
                                hf != hazard_free.end() ? &*hf : nullptr);
        if (remote) {
          nlohmann::json a = nlohmann::json::array();
          for (const auto& r : res) a.push_back(trial_to_json(r));
          return a.dump();
        }
        out[k] = std::move(res);
        return {};
      },
      [&](int i, std::string&& text) {
        const int k = todo[i];
        if (!text.empty()) {
          out[k].clear();
          for (const auto& j : nlohmann::json::parse(text)) out[k].push_back(trial_from_json(j));
        }
        ++finished;
        for (const auto& r : out[k]) {
          ++rows;
          proven += r.proven ? 1 : 0;
          gap += r.upper_bound - r.best_known;
        }
        if (done) done(out[k]);
        if (job.progress && dist::is_root()) {
          const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          const int width = 30, filled = static_cast<int>(width * finished / todo.size());
          progress.show(fmt::format("[{}{}] {}/{} cases  trials proven {}/{}  mean bound - best {:.2f}  "
                                    "{:.0f}s elapsed  ETA {:.0f}s ",
                                    std::string(filled, '#'), std::string(width - filled, '.'), finished,
                                    todo.size(), proven, rows, gap / std::max(1, rows), el,
                                    el / finished * (todo.size() - finished)),
                        finished == todo.size());
        }
      });
  std::vector<TrialBoundResult> flat;
  if (remote) return flat;
  for (auto& v : out)
    for (auto& r : v) flat.push_back(std::move(r));
  return flat;
}

namespace {
const char* const TRIALS_HEADER =
    "case,trial,scenario_seed,hazard_seed,best_known,upper_bound,proven,gap,seconds,nodes,time_limit_s,"
    "actions,mission";
}

std::string trials_csv(const std::vector<TrialBoundResult>& rows, double time_limit_s) {
  std::string s = std::string(TRIALS_HEADER) + "\n";
  for (const auto& r : rows)
    s += fmt::format("{},{},{},{},{},{},{},{},{:.3f},{},{},{},{}\n", r.test_case, r.trial, r.scenario_seed,
                     r.hazard_seed, r.best_known, r.upper_bound, r.proven ? 1 : 0,
                     r.upper_bound - r.best_known, r.seconds, r.nodes, time_limit_s,
                     fmt::join(r.best_actions, " "), csv_quoted(r.mission));
  return s;
}

std::vector<TrialBoundResult> read_trials_csv(const std::string& path, double* time_limit_s) {
  return read_rows<TrialBoundResult>(path, TRIALS_HEADER, 13, "trials.csv",
                                     [&](const std::vector<std::string>& f) {
                                       TrialBoundResult r;
                                       r.test_case = strict_int(f[0]);
                                       r.trial = strict_int(f[1]);
                                       r.scenario_seed = std::stoull(f[2]);
                                       r.hazard_seed = std::stoull(f[3]);
                                       r.best_known = strict_int(f[4]);
                                       r.upper_bound = strict_int(f[5]);
                                       r.proven = strict_int(f[6]) != 0;
                                       r.seconds = std::stod(f[8]);
                                       r.nodes = std::stoull(f[9]);
                                       if (time_limit_s) *time_limit_s = std::stod(f[10]);
                                       std::istringstream acts(f[11]);
                                       std::string a;
                                       while (acts >> a) r.best_actions.push_back(strict_int(a));
                                       r.mission = f[12];
                                       if (r.upper_bound < r.best_known)
                                         throw std::invalid_argument("a bound below the best known");
                                       if (r.proven != (r.upper_bound == r.best_known))
                                         throw std::invalid_argument("proven disagrees");
                                       return r;
                                     });
}

std::string trials_markdown(const std::vector<TrialBoundResult>& rows) {
  double best = 0, ub = 0, secs = 0;
  int proven = 0, gap_max = 0;
  std::map<int, int> cases;
  for (const auto& r : rows) {
    best += r.best_known;
    ub += r.upper_bound;
    secs += r.seconds;
    proven += r.proven;
    gap_max = std::max(gap_max, r.upper_bound - r.best_known);
    ++cases[r.test_case];
  }
  const double n = std::max<std::size_t>(1, rows.size());
  return fmt::format(
      "| cases | trials | best known (per trial) | bound (per trial) | proven | bound - best | largest gap | "
      "seconds per case |\n|---|---|---|---|---|---|---|---|\n"
      "| {} | {} | {:.2f} | {:.2f} | {} | {:.2f} | {} | {:.1f} |\n",
      cases.size(), rows.size(), best / n, ub / n, proven, (ub - best) / n, gap_max,
      secs / std::max<std::size_t>(1, cases.size()));
}

std::vector<TrialGap> trial_gaps(const std::vector<EpisodeResult>& episodes,
                                 const std::vector<TrialBoundResult>& trials) {
  std::map<std::pair<int, int>, const TrialBoundResult*> by;
  for (const auto& t : trials) by[{t.test_case, t.trial}] = &t;
  std::vector<TrialGap> out;
  for (const auto& e : episodes) {
    const auto it = by.find({e.test_case, e.trial});
    if (it == by.end() || it->second->hazard_seed != e.hazard_seed) continue;
    auto g =
        std::find_if(out.begin(), out.end(), [&](const TrialGap& x) { return x.strategy == e.strategy; });
    if (g == out.end()) {
      out.push_back({e.strategy});
      g = out.end() - 1;
    }
    ++g->episodes;
    g->avg += e.debris_visited;
    g->best_known += it->second->best_known;
    g->upper_bound += it->second->upper_bound;
    g->above_best += e.debris_visited > it->second->best_known;
    g->above_bound += e.debris_visited > it->second->upper_bound;
  }
  for (auto& g : out) {
    g.avg /= g.episodes;
    g.best_known /= g.episodes;
    g.upper_bound /= g.episodes;
  }
  return out;
}

std::string trial_gaps_markdown(const std::vector<TrialGap>& gaps) {
  std::string s =
      "| strategy | episodes | avg debris | best known (trial) | gap to best known | bound (trial) | gap to "
      "bound | episodes above the best known |\n|---|---|---|---|---|---|---|---|\n";
  for (const auto& g : gaps)
    s += fmt::format("| {} | {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {} |\n", g.strategy,
                     g.episodes, g.avg, g.best_known, g.best_known - g.avg, g.upper_bound,
                     g.upper_bound - g.avg, g.above_best);
  return s;
}

namespace {
const char* const HEADER =
    "case,scenario_seed,best_known,best_source,hazard_free_bound,proven,upper_bound,upper_bound_exact,"
    "gap,seconds,nodes,relaxed_nodes,memory_mb,time_limit_s,mission";
}

std::string bounds_csv(const std::vector<BoundResult>& rows, double time_limit_s) {
  std::string s = std::string(HEADER) + "\n";
  for (const auto& r : rows)
    s += fmt::format("{},{},{},{},{},{},{},{},{},{:.3f},{},{},{:.1f},{},{}\n", r.test_case, r.scenario_seed,
                     r.best_known, r.best_source, r.hazard_free_bound, r.proven ? 1 : 0, r.upper_bound,
                     r.upper_bound_exact ? 1 : 0, r.upper_bound - r.best_known, r.seconds, r.nodes,
                     r.relaxed_nodes, r.memory_bytes / 1048576.0, time_limit_s, csv_quoted(r.mission));
  return s;
}

std::vector<BoundResult> read_bounds_csv(const std::string& path, double* time_limit_s) {
  return read_rows<BoundResult>(path, HEADER, 15, "bounds.csv", [&](const std::vector<std::string>& f) {
    BoundResult r;
    r.test_case = strict_int(f[0]);
    r.scenario_seed = std::stoull(f[1]);
    r.best_known = strict_int(f[2]);
    r.best_source = f[3];
    r.hazard_free_bound = strict_int(f[4]);
    r.proven = strict_int(f[5]) != 0;
    r.upper_bound = strict_int(f[6]);
    r.upper_bound_exact = strict_int(f[7]) != 0;
    r.seconds = std::stod(f[9]);
    r.nodes = std::stoull(f[10]);
    r.relaxed_nodes = std::stoull(f[11]);
    r.memory_bytes = static_cast<std::size_t>(std::stod(f[12]) * 1048576.0);
    if (time_limit_s) *time_limit_s = std::stod(f[13]);
    r.mission = f[14];
    if (r.upper_bound < r.best_known || r.hazard_free_bound < r.best_known)
      throw std::invalid_argument("a bound below the best known");
    return r;
  });
}

std::string bounds_markdown(const std::vector<BoundResult>& rows) {
  double best = 0, hf = 0, ub = 0, secs = 0;
  int proven = 0, exact = 0;
  std::size_t mem = 0;
  for (const auto& r : rows) {
    best += r.best_known;
    hf += r.hazard_free_bound;
    ub += r.upper_bound;
    secs += r.seconds;
    proven += r.proven;
    exact += r.upper_bound_exact;
    mem = std::max(mem, r.memory_bytes);
  }
  const double n = std::max<std::size_t>(1, rows.size());
  return fmt::format(
      "| cases | best known | hazard-free bound | optimal (hazard-free) | bound (all trials) | bound search "
      "ended | "
      "bound - best | seconds per case | peak table memory |\n|---|---|---|---|---|---|---|---|---|\n"
      "| {} | {:.2f} | {:.2f} | {} | {:.2f} | {} | {:.2f} | {:.1f} | {:.1f} MiB |\n",
      rows.size(), best / n, hf / n, proven, ub / n, exact, (ub - best) / n, secs / n, mem / 1048576.0);
}

std::vector<StrategyGap> strategy_gaps(const std::vector<StrategySummary>& summaries,
                                       const std::vector<BoundResult>& bounds) {
  std::map<int, const BoundResult*> by_case;
  for (const auto& b : bounds) by_case[b.test_case] = &b;
  std::vector<StrategyGap> out;
  for (const auto& s : summaries) {
    StrategyGap g;
    g.strategy = s.strategy;
    for (const auto& c : s.per_case) {
      const auto it = by_case.find(c.test_case);
      if (it == by_case.end())
        throw std::invalid_argument(fmt::format("--bounds: no bound for test case {}", c.test_case));
      const BoundResult& b = *it->second;
      g.per_case.push_back({c.test_case, c.avg, static_cast<int>(c.max), b.best_known, b.upper_bound});
      g.avg += c.avg;
      g.best_known += b.best_known;
      g.upper_bound += b.upper_bound;
      if (c.max > b.best_known) ++g.above_best_cases;
      if (c.max > b.upper_bound) ++g.above_bound_cases;
    }
    g.cases = static_cast<int>(g.per_case.size());
    const double n = std::max(1, g.cases);
    g.avg /= n;
    g.best_known /= n;
    g.upper_bound /= n;
    g.gap_best = g.best_known - g.avg;
    g.gap_bound = g.upper_bound - g.avg;
    out.push_back(std::move(g));
  }
  return out;
}

std::string gaps_csv(const std::vector<StrategyGap>& gaps) {
  std::string s = "strategy,case,avg_debris,max_debris,best_known,upper_bound,gap_best,gap_bound\n";
  for (const auto& g : gaps) {
    s += fmt::format("{},all,{:.4f},,{:.4f},{:.4f},{:.4f},{:.4f}\n", g.strategy, g.avg, g.best_known,
                     g.upper_bound, g.gap_best, g.gap_bound);
    for (const auto& c : g.per_case)
      s += fmt::format("{},{},{:.4f},{},{},{},{:.4f},{:.4f}\n", g.strategy, c.test_case, c.avg, c.max,
                       c.best_known, c.upper_bound, c.best_known - c.avg, c.upper_bound - c.avg);
  }
  return s;
}

std::string gaps_markdown(const std::vector<StrategyGap>& gaps) {
  std::string s =
      "| strategy | avg debris | best known | gap to best known | bound | gap to bound | cases some trial "
      "beat "
      "the best known |\n|---|---|---|---|---|---|---|\n";
  for (const auto& g : gaps)
    s += fmt::format("| {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {} |\n", g.strategy, g.avg,
                     g.best_known, g.gap_best, g.upper_bound, g.gap_bound, g.above_best_cases);
  return s;
}

}  // namespace kessler
