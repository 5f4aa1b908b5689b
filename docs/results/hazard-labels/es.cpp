// Experiment (docs/results/hazard-labels/README.md): antithetic evolution strategies on the policy layers, common random numbers.
// smoke: models/tanker-attn.kpol @BUILD@/records/hazard-labels/es-smoke.kpol 1 1 1 0.03 0.003 1 100000
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <numeric>
#include <string>
#include <vector>
#include "kessler/env/env.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/scenario.hpp"
#include "kessler/plan/episode.hpp"
#include "kessler/plan/policy.hpp"
#include "kessler/util/rng.hpp"
#include "kessler/util/thread_pool.hpp"
using namespace kessler;

static std::vector<float*> params(MlpPolicy& p, std::vector<int>& layer_of) {
  std::vector<float*> v; layer_of.clear();
  int l = 0;
  for (auto& L : p.policy_layers()) {
    for (int i = 0; i < L.w.size(); ++i) { v.push_back(L.w.data() + i); layer_of.push_back(l); }
    for (int i = 0; i < L.b.size(); ++i) { v.push_back(L.b.data() + i); layer_of.push_back(l); }
    ++l;
  }
  return v;
}

int main(int argc, char** argv) {
  if (argc < 10) { std::fprintf(stderr, "es in.kpol out.kpol gens pairs episodes sigma lr threads seed_base\n"); return 2; }
  const std::string in = argv[1], out = argv[2];
  const int G = std::atoi(argv[3]), P = std::atoi(argv[4]), E = std::atoi(argv[5]);
  const double sigma = std::atof(argv[6]), lr = std::atof(argv[7]);
  const int threads = std::atoi(argv[8]);
  const std::uint64_t seed_base = std::strtoull(argv[9], nullptr, 10);
  Config cfg = preset("tanker");
  auto cat = load_catalogue(cfg);
  MlpPolicy base = MlpPolicy::load(in);
  base.check_compatible(cfg, in);
  std::vector<int> layer_of;
  auto ptrs = params(base, layer_of);
  const int N = static_cast<int>(ptrs.size());
  std::vector<double> scale(base.policy_layers().size());
  for (std::size_t l = 0; l < scale.size(); ++l) {
    auto& L = base.policy_layers()[l];
    double rms = std::sqrt(L.w.squaredNorm() / std::max<long>(1, L.w.size()));
    scale[l] = std::max(rms, 1e-3);
  }
  std::vector<char> active(N, 1);
  if (argc > 10) {
    std::vector<int> ls; std::string a = argv[10]; std::size_t b = 0;
    while (b < a.size()) { std::size_t c = a.find(',', b); if (c == std::string::npos) c = a.size(); ls.push_back(std::atoi(a.substr(b, c - b).c_str())); b = c + 1; }
    int na = 0;
    for (int i = 0; i < N; ++i) { active[i] = std::find(ls.begin(), ls.end(), layer_of[i]) != ls.end(); na += active[i]; }
    std::fprintf(stderr, "%d active parameters\n", na);
  }
  std::vector<double> theta0(N), z(N, 0.0), m(N, 0.0), v(N, 0.0);
  for (int i = 0; i < N; ++i) theta0[i] = *ptrs[i];
  std::fprintf(stderr, "%d parameters, %zu layers\n", N, scale.size());
  ThreadPool pool(threads);
  auto make = [&](const std::vector<double>& zz, const std::vector<double>* eps, double sgn) {
    auto p = std::make_shared<MlpPolicy>(base);
    std::vector<int> lo; auto q = params(*p, lo);
    for (int i = 0; i < N; ++i) {
      double zi = zz[i] + (eps ? sgn * sigma * (*eps)[i] : 0.0);
      *q[i] = static_cast<float>(theta0[i] + scale[layer_of[i]] * zi);
    }
    return p;
  };
  auto fly = [&](std::shared_ptr<MlpPolicy> p, std::uint64_t s0, int n, bool val) {
    Env env(cfg, cat);
    env.set_recording(false);
    RlPlanner pl(p, RlRole::all);
    double sum = 0;
    for (int k = 0; k < n; ++k) {
      std::uint64_t s = val ? 2000000 + k : (s0 + k) % 1000000;
      env.reset(s, Env::default_hazard_seed(s));
      (void)play_episode(env, pl, 0);
      sum += env.visited_count();
    }
    return sum / n;
  };
  auto validate = [&](const std::vector<double>& zz) {
    // 200 validation scenarios, split over the threads
    const int V = 200; std::vector<double> r(threads, 0.0);
    auto p = make(zz, nullptr, 0);
    pool.parallel_for(threads, [&](int b, int e) {
      for (int t = b; t < e; ++t) {
        Env env(cfg, cat); env.set_recording(false); RlPlanner pl(p, RlRole::all);
        for (int k = t; k < V; k += threads) {
          std::uint64_t s = 2000000 + k; env.reset(s, Env::default_hazard_seed(s));
          (void)play_episode(env, pl, 0); r[t] += env.visited_count();
        }
      }
    });
    return std::accumulate(r.begin(), r.end(), 0.0) / V;
  };
  std::fprintf(stderr, "gen 0 validation %.3f\n", validate(z));
  double best_val = -1;
  for (int g = 1; g <= G; ++g) {
    const std::uint64_t s0 = seed_base + static_cast<std::uint64_t>(g) * E;
    std::vector<std::vector<double>> eps(P, std::vector<double>(N));
    for (int i = 0; i < P; ++i) {
      Rng r(derive_seed(seed_base * 7919 + g, i));
      for (int k = 0; k < N; ++k) eps[i][k] = active[k] ? r.normal() : 0.0;
    }
    std::vector<double> fp(P), fm(P);
    pool.parallel_for(2 * P, [&](int b, int e) {
      for (int j = b; j < e; ++j) {
        int i = j / 2; double sgn = (j % 2) ? -1.0 : 1.0;
        double f = fly(make(z, &eps[i], sgn), s0, E, false);
        (j % 2 ? fm : fp)[i] = f;
      }
    });
    double mean = 0, sd = 0;
    std::vector<double> d(P);
    for (int i = 0; i < P; ++i) { d[i] = fp[i] - fm[i]; mean += (fp[i] + fm[i]) / 2; }
    mean /= P;
    for (double x : d) sd += x * x;
    sd = std::sqrt(sd / P) + 1e-9;
    std::vector<double> grad(N, 0.0);
    for (int i = 0; i < P; ++i)
      for (int k = 0; k < N; ++k) grad[k] += d[i] / sd * eps[i][k] / (2.0 * P);
    // Adam ascent
    const double b1 = 0.9, b2 = 0.999;
    for (int k = 0; k < N; ++k) {
      m[k] = b1 * m[k] + (1 - b1) * grad[k];
      v[k] = b2 * v[k] + (1 - b2) * grad[k] * grad[k];
      double mh = m[k] / (1 - std::pow(b1, g)), vh = v[k] / (1 - std::pow(b2, g));
      z[k] += lr * mh / (std::sqrt(vh) + 1e-8);
    }
    double zn = 0; for (double x : z) zn += x * x;
    std::fprintf(stderr, "gen %d pop mean %.3f diff rms %.3f |z| %.3f\n", g, mean, sd, std::sqrt(zn / N));
    if (g % 10 == 0 || g == G) {
      double val = validate(z);
      std::fprintf(stderr, "gen %d validation %.3f\n", g, val);
      auto p = make(z, nullptr, 0);
      p->save(out + ".gen" + std::to_string(g));
      if (val > best_val) { best_val = val; p->save(out); }
    }
  }
  return 0;
}
