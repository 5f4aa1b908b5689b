// Environment and planner figures for kessler bench.
#include <algorithm>
#include <chrono>

#include "bench_registry.hpp"
#include "kessler/env/vector_env.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/policy.hpp"

namespace kessler::cli {

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Random valid steps per second on one environment, with or without observations: the median
// of five runs of `steps` steps (the same episodes each time), after a warm-up run.
double env_steps_per_s(const Config& c, std::shared_ptr<const Catalogue> cat, bool observe, int steps) {
  Env e(c, cat);
  e.set_recording(false);
  std::vector<float> obs(e.obs_size());
  std::vector<double> rates;
  for (int rep = 0; rep < 6; ++rep) {
    RandomPlanner rnd;
    rnd.begin_episode(1);
    std::uint64_t seed = 0;
    e.reset(seed, seed);
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < steps; ++k) {
      if (e.done() || e.n_valid() == 0) {
        ++seed;
        e.reset(seed, seed);
      }
      (void)e.step(rnd.choose(e));
      if (observe) e.observe(obs.data());
    }
    if (rep > 0) rates.push_back(steps / seconds_since(t0));
  }
  std::sort(rates.begin(), rates.end());
  return rates[rates.size() / 2];
}

// Steps per second of a 16-environment vector env (random valid actions): median of three runs.
double vector_steps_per_s(const Config& c, std::shared_ptr<const Catalogue> cat, int threads, int iters) {
  std::vector<double> rates;
  for (int rep = 0; rep < 3; ++rep) {
    VectorEnv v(16, c, 0, threads, cat, true);
    RandomPlanner rnd;
    rnd.begin_episode(2);
    std::vector<int> act(16);
    const auto t0 = std::chrono::steady_clock::now();
    for (int it = 0; it < iters; ++it) {
      for (int i = 0; i < 16; ++i) act[i] = rnd.choose(v.env(i));
      v.step(act.data());
    }
    rates.push_back(16.0 * iters / seconds_since(t0));
  }
  std::sort(rates.begin(), rates.end());
  return rates[1];
}

// The stronger MCTS budget the README reports beside the paper's 200 simulations.
constexpr int MCTS_STRONG_SIMULATIONS = 500;

double decision_ms(Planner& p, const Config& c, std::shared_ptr<const Catalogue> cat, int decisions) {
  Env e(c, cat);
  double total = 0.0;
  int n = 0;
  std::uint64_t seed = 0;
  e.reset(seed, seed);
  p.begin_episode(seed);
  while (n < decisions) {
    if (e.done() || e.n_valid() == 0) {
      ++seed;
      e.reset(seed, seed);
      p.begin_episode(seed);
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const int a = p.choose(e);
    total += seconds_since(t0) * 1e3;
    ++n;
    (void)e.step(a);
  }
  return total / n;
}

struct Register {
  Register() {
    bench_sections().push_back([](nlohmann::ordered_json& j, bool quick) {
      Config c;
      c.env.mask_infeasible = true;  // longer episodes: representative of a trained policy's steps
      const auto cat = load_catalogue(c);
      const int steps = quick ? 5000 : 40000;
      j["env_step_obs_per_s"] = env_steps_per_s(c, cat, true, steps);
      Config looks = c;  // the same steps with the lookahead block (O(n^2) table look-ups)
      looks.env.observe_lookahead = true;
      j["env_step_obs_lookahead_per_s"] = env_steps_per_s(looks, cat, true, steps);
      j["lookahead_obs_slowdown"] =
          j["env_step_obs_per_s"].get<double>() / j["env_step_obs_lookahead_per_s"].get<double>();
      Config paper;
      j["env_step_noobs_per_s"] = env_steps_per_s(paper, cat, false, steps);
      const Scenario s = make_scenario(paper, *cat, 1);
      // one transfer evaluation: the cost (dv, duration) the environment computes per debris and step
      j["transfer_ns"] = time_ns_per_call(
          [&](int n) {
            for (int k = 0; k < n; ++k) {
              const TransferCost c =
                  transfer_cost(s.debris[k % 50].orbit, s.debris[(k + 7) % 50].orbit, 1000.0 + k, paper);
              sink(c.dv + c.duration);
            }
          },
          quick ? 20000 : 100000, 5);
      // the same from the catalogue's pair table of Hohmann legs, as the environment evaluates
      // its cost table between debris
      j["transfer_cached_ns"] = time_ns_per_call(
          [&](int n) {
            for (int k = 0; k < n; ++k) {
              const auto& a = s.debris[k % 50];
              const auto& b = s.debris[(k + 7) % 50];
              const TransferCost c = transfer_cost(a.orbit, b.orbit, 1000.0 + k, paper,
                                                   *cat->leg(a.catalogue_index, b.catalogue_index));
              sink(c.dv + c.duration);
            }
          },
          quick ? 20000 : 100000, 5);
      // the full plan with burns and arcs (executed actions, drawing)
      j["transfer_plan_ns"] = time_ns_per_call(
          [&](int n) {
            for (int k = 0; k < n; ++k)
              sink(plan_transfer(s.debris[k % 50].orbit, s.debris[(k + 7) % 50].orbit, 1000.0 + k, paper).dv);
          },
          quick ? 20000 : 100000, 5);
      const int iters = quick ? 200 : 1500;
      const double one = vector_steps_per_s(c, cat, 1, iters), two = vector_steps_per_s(c, cat, 2, iters);
      j["vector_env_1thread_steps_per_s"] = one;
      j["vector_env_2threads_steps_per_s"] = two;
      j["vector_env_speedup"] = two / one;
      Env e(paper, cat);
      e.set_recording(false);
      j["env_memory_bytes"] = e.memory_bytes();
      GreedySequence g;
      j["greedy_decision_us"] = decision_ms(g, paper, cat, quick ? 200 : 2000) * 1e3;
      Mcts m;  // the paper's settings: 200 simulations, rollout depth 15, c = 1.5
      j["mcts_decision_ms"] = decision_ms(m, paper, cat, quick ? 5 : 40);
      MctsConfig strong;
      strong.simulations = MCTS_STRONG_SIMULATIONS;
      Mcts ms(strong);
      j["mcts_strong_simulations"] = strong.simulations;
      j["mcts_strong_decision_ms"] = decision_ms(ms, paper, cat, quick ? 3 : 20);
      BeamSearch b;  // 8 / 4
      j["beam_decision_ms"] = decision_ms(b, paper, cat, quick ? 10 : 60);
      BeamConfig wide;
      wide.width = 32;
      wide.depth = 8;
      BeamSearch bw(wide);
      j["beam_32x8_decision_ms"] = decision_ms(bw, paper, cat, quick ? 5 : 30);
      // One RL decision (observation + MLP forward + masked argmax) with the paper's network;
      // the weights are random (the cost does not depend on their values).
      PolicyInfo info;
      info.obs_size = e.obs_size();
      info.n_actions = e.n_actions();
      MlpPolicy pol(info);
      Rng wr(7);
      for (auto* net : {&pol.policy_layers(), &pol.value_layers()})
        for (auto& l : *net)
          l.w = l.w.unaryExpr([&](float) { return static_cast<float>(wr.uniform(-0.05, 0.05)); });
      RlPlanner rl(std::make_shared<const MlpPolicy>(pol), RlRole::all);
      j["policy_decision_us"] = decision_ms(rl, paper, cat, quick ? 200 : 2000) * 1e3;
    });
  }
} g_register;
}  // namespace

}  // namespace kessler::cli
