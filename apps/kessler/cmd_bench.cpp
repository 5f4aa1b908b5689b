// kessler bench --json: one JSON object of named speed figures, measured in this run.
#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <vector>

#include "commands.hpp"
#include "kessler/astro/lambert.hpp"
#include "kessler/astro/maneuvers.hpp"
#include "kessler/astro/propagate.hpp"
#include "bench_registry.hpp"

namespace kessler::cli {

namespace {
volatile double g_sink = 0.0;
}

double time_ns_per_call(const std::function<void(int)>& body, int calls, int reps) {
  std::vector<double> t;
  body(calls / 10 + 1);  // warm-up
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    body(calls);
    const auto t1 = std::chrono::steady_clock::now();
    t.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / calls);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];  // median of the repetitions
}

void sink(double x) { g_sink = g_sink + x; }

static nlohmann::ordered_json astro_figures() {
  using namespace kessler::astro;
  nlohmann::ordered_json j;
  const Vec3 r0(1131.340, -2282.343, 6672.423), v0(-5.64305, 4.30333, 2.42879);
  j["propagate_ns"] = time_ns_per_call(
      [&](int n) {
        for (int k = 0; k < n; ++k) sink(propagate(r0, v0, 2400.0 + (k & 7)).r.x());
      },
      200000, 5);
  const Vec3 r1(15945.34, 0, 0), r2(12214.83399, 10249.46731, 0);
  j["lambert_ns"] = time_ns_per_call(
      [&](int n) {
        for (int k = 0; k < n; ++k) sink(lambert(r1, r2, 4560.0 + (k & 7))[0].v1.x());
      },
      100000, 5);
  j["hohmann_plane_change_ns"] = time_ns_per_call(
      [&](int n) {
        for (int k = 0; k < n; ++k)
          sink(hohmann_plane_change(6569.137, 42158.137, 0.4974 + 1e-4 * (k & 7)).dv_total);
      },
      500000, 5);
  return j;
}

void add_bench(CLI::App& app) {
  auto* sub =
      app.add_subcommand("bench", "Measure Kessler's speed figures on this machine (one core unless stated)");
  struct Args {
    bool json = false, quick = false;
  };
  auto a = std::make_shared<Args>();
  sub->add_flag("--json", a->json, "Print one JSON object of named figures");
  sub->add_flag("--quick", a->quick, "Fewer repetitions (noisier figures)");
  registry().push_back({sub, [a] {
                          nlohmann::ordered_json j = astro_figures();
                          for (auto& f : bench_sections()) f(j, a->quick);
                          if (a->json) {
                            fmt::print("{}\n", j.dump(2));
                          } else {
                            for (auto& [k, v] : j.items()) fmt::print("{:<28} {}\n", k, v.dump());
                          }
                          return 0;
                        }});
}

std::vector<std::function<void(nlohmann::ordered_json&, bool)>>& bench_sections() {
  static std::vector<std::function<void(nlohmann::ordered_json&, bool)>> s;
  return s;
}

}  // namespace kessler::cli
