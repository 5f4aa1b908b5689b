#pragma once
#include <nlohmann/json.hpp>

#include <functional>
#include <vector>

namespace kessler::cli {
// Median time per call [ns] of body(n) over reps repetitions of n calls.
double time_ns_per_call(const std::function<void(int)>& body, int calls, int reps);
void sink(double x);
// Further figure groups (environment, planners, learning) append themselves here.
std::vector<std::function<void(nlohmann::ordered_json&, bool quick)>>& bench_sections();
}  // namespace kessler::cli
