#include "kessler/eval/sweep.hpp"

#include <fmt/core.h>
#include <fmt/format.h>

#include <algorithm>
#include <sstream>
#include <toml++/toml.h>

#include "kessler/util/csv.hpp"

namespace kessler {

namespace {

int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

// A value as TOML text, floats in their shortest exact form (0.66, not 0.66000000000000003).
std::string toml_text(const toml::node& n) {
  if (const auto* f = n.as_floating_point()) {
    std::string t = fmt::format("{}", f->get());
    if (t.find_first_of(".eEn") == std::string::npos) t += ".0";  // stays a float ("inf", "nan" have n)
    return t;
  }
  if (const auto* a = n.as_array()) {
    std::vector<std::string> parts;
    for (const auto& e : *a) parts.push_back(toml_text(e));
    return fmt::format("[{}]", fmt::join(parts, ", "));
  }
  std::ostringstream os;
  n.visit([&](const auto& v) { os << v; });
  return os.str();
}

int read_int(const toml::node& n, const std::string& source, const std::string& key, int lo, int hi) {
  const auto v = n.value<std::int64_t>();
  if (!n.is_integer() || !v || *v < lo || *v > hi)
    throw ConfigError(
        fmt::format("{}:{}: '{}' must be an integer in [{}, {}]", source, line_of(n), key, lo, hi));
  return static_cast<int>(*v);
}

}  // namespace

SweepGrid parse_sweep_grid(const std::string& text, const std::string& source) {
  toml::table tbl;
  try {
    tbl = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}:{}: {}", source, e.source().begin.line, e.description()));
  }
  SweepGrid g;
  g.source = source;
  bool have_strategies = false, have_grid = false;
  Config probe;
  const auto fields = config_fields(probe);
  for (const auto& [k, node] : tbl) {
    const std::string key(k.str());
    if (key == "strategies") {
      const auto* arr = node.as_array();
      if (!arr || arr->empty())
        throw ConfigError(fmt::format("{}:{}: 'strategies' must be a non-empty list of strategy names",
                                      source, line_of(node)));
      const auto known = strategy_names();
      for (const auto& s : *arr) {
        const auto name = s.value<std::string>();
        if (!name || std::find(known.begin(), known.end(), *name) == known.end())
          throw ConfigError(fmt::format("{}:{}: 'strategies': unknown strategy {} (known: {})", source,
                                        line_of(s), toml_text(s), fmt::join(known, ", ")));
        if (std::find(g.strategies.begin(), g.strategies.end(), *name) != g.strategies.end())
          throw ConfigError(
              fmt::format("{}:{}: 'strategies': '{}' is named more than once", source, line_of(s), *name));
        g.strategies.push_back(*name);
      }
      have_strategies = true;
    } else if (key == "cases") {
      g.cases = read_int(node, source, key, 1, 100000);
    } else if (key == "trials") {
      g.trials = read_int(node, source, key, 1, 100000);
    } else if (key == "first_case") {
      g.first_case = read_int(node, source, key, 0, 999999);
    } else if (key == "grid") {
      const auto* t = node.as_table();
      if (!t || t->empty())
        throw ConfigError(fmt::format("{}:{}: [grid] must be a table of \"section.key\" = [values]", source,
                                      line_of(node)));
      for (const auto& [gk, gv] : *t) {
        const std::string name(gk.str());
        const auto dot = name.find('.');
        const std::string sec = dot == std::string::npos ? "" : name.substr(0, dot),
                          fk = dot == std::string::npos ? name : name.substr(dot + 1);
        const bool known = std::any_of(fields.begin(), fields.end(),
                                       [&](const ConfigField& f) { return f.section == sec && f.key == fk; });
        if (!known)
          throw ConfigError(fmt::format(
              "{}:{}: [grid] \"{}\" is not a configuration key (write \"section.key\", for example "
              "\"hazard.probability\"; `kessler config` lists them)",
              source, line_of(gv), name));
        const auto* arr = gv.as_array();
        if (!arr || arr->empty())
          throw ConfigError(fmt::format("{}:{}: [grid] \"{}\" must be a non-empty list of values", source,
                                        line_of(gv), name));
        std::vector<std::string> vals;
        for (const auto& v : *arr) vals.push_back(toml_text(v));
        g.keys.push_back(name);
        g.values.push_back(std::move(vals));
        g.lines.push_back(line_of(gv));
      }
      have_grid = true;
    } else {
      throw ConfigError(fmt::format(
          "{}:{}: unknown key '{}' (a grid file has strategies, cases, trials, first_case and [grid])",
          source, line_of(node), key));
    }
  }
  if (!have_strategies)
    throw ConfigError(
        fmt::format("{}: no 'strategies' list (for example strategies = [\"greedy-greedy\"])", source));
  if (!have_grid) throw ConfigError(fmt::format("{}: no [grid] table of \"section.key\" = [values]", source));
  // keys in name order (toml++ tables are ordered by key already; sort to make it explicit)
  std::vector<size_t> order(g.keys.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return g.keys[a] < g.keys[b]; });
  SweepGrid sorted = g;
  for (size_t k = 0; k < order.size(); ++k) {
    sorted.keys[k] = g.keys[order[k]];
    sorted.values[k] = g.values[order[k]];
    sorted.lines[k] = g.lines[order[k]];
  }
  return sorted;
}

std::vector<SweepPoint> sweep_points(const SweepGrid& grid, const Config& base) {
  size_t total = 1;
  for (const auto& v : grid.values) total *= v.size();
  std::vector<SweepPoint> out;
  out.reserve(total);
  for (size_t p = 0; p < total; ++p) {
    SweepPoint pt;
    pt.index = static_cast<int>(p);
    pt.config = base;
    size_t rest = p;
    pt.values.resize(grid.keys.size());
    for (size_t k = grid.keys.size(); k-- > 0;) {  // the last key varies fastest
      pt.values[k] = grid.values[k][rest % grid.values[k].size()];
      rest /= grid.values[k].size();
    }
    std::vector<std::string> desc;
    for (size_t k = 0; k < grid.keys.size(); ++k) {
      const auto dot = grid.keys[k].find('.');
      const std::string text = fmt::format("[{}]\n{} = {}\n", grid.keys[k].substr(0, dot),
                                           grid.keys[k].substr(dot + 1), pt.values[k]);
      try {
        read_fields(text, grid.source, config_fields(pt.config), {});
      } catch (const ConfigError& e) {
        // the message names the key (after its own "source:line: "); say which grid line and value
        std::string why = e.what();
        const auto at = why.find(": [");
        if (at != std::string::npos) why = why.substr(at + 2);
        throw ConfigError(fmt::format("{}:{}: [grid] \"{}\" = {}: {}", grid.source,
                                      k < grid.lines.size() ? grid.lines[k] : 0, grid.keys[k], pt.values[k],
                                      why));
      }
      desc.push_back(fmt::format("{} = {}", grid.keys[k], pt.values[k]));
    }
    validate(pt.config, fmt::format("{}: point {} ({})", grid.source, p, fmt::join(desc, ", ")));
    out.push_back(std::move(pt));
  }
  return out;
}

std::vector<EvalJob> sweep_jobs(const SweepGrid& grid) {
  std::vector<EvalJob> js;
  for (const auto& s : grid.strategies) js.push_back({s, grid.cases, grid.trials, grid.first_case});
  return js;
}

std::string sweep_csv_header(const SweepGrid& grid) {
  std::string h = "point";
  for (const auto& k : grid.keys) h += "," + k;
  return h +
         ",strategy,episodes,cases,avg_debris,max_debris,min_debris,mean_mission_time_h,mean_total_dv_kms,"
         "mean_collisions,mean_refuels,mean_ca_maneuvers,mean_hazards,mean_decision_ms\n";
}

std::string sweep_csv_rows(const SweepPoint& point, const std::vector<StrategySummary>& summary) {
  std::string prefix = std::to_string(point.index);
  for (const auto& v : point.values) {
    prefix += ',';
    prefix += csv_field(v);
  }
  std::string s;
  for (const auto& x : summary)
    s += fmt::format("{},{},{},{},{:.4f},{},{},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f}\n", prefix,
                     x.strategy, x.episodes, x.cases, x.avg, x.max, x.min, x.mean_time_h, x.mean_dv,
                     x.mean_collisions, x.mean_refuels, x.mean_ca, x.mean_hazards, x.mean_decision_ms);
  return s;
}

std::string sweep_markdown_table(const SweepGrid& grid, const std::string& csv, const std::string& source) {
  const std::size_t k = grid.keys.size();
  std::string md = "| point | " + fmt::format("{}", fmt::join(grid.keys, " | ")) +
                   " | strategy | avg debris | refuels | dv [km/s] |\n|";
  for (std::size_t q = 0; q < k + 5; ++q) md += "---|";
  md += "\n";
  std::istringstream rows(csv);
  std::string line;
  std::getline(rows, line);  // the header
  // columns: point, keys..., strategy, episodes, cases, avg, max, min, time, dv, collisions, refuels, ...
  for (int line_no = 2; std::getline(rows, line); ++line_no) {
    if (line.empty()) continue;
    const auto f = split_csv_line(line);
    if (f.size() != k + 14)
      throw std::runtime_error(
          fmt::format("{}:{}: expected {} fields, found {}", source, line_no, k + 14, f.size()));
    md += "| " + f[0];
    for (std::size_t q = 1; q <= k; ++q) md += " | " + f[q];
    md += fmt::format(" | {} | {} | {} | {} |\n", f[k + 1], f[k + 4], f[k + 10], f[k + 8]);
  }
  return md;
}

}  // namespace kessler
