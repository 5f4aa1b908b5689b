// Experiment (docs/results/attention/README.md, "Weight averages"): a PPO run on the tanker
// plateau moves one checkpoint by up to +-0.25 visits on a case set. Is the mean of its
// checkpoints' weights (stochastic weight averaging, Izmailov et al. 2018, "Averaging Weights
// Leads to Wider Optima and Better Generalization", eq. 2: w_SWA = sum_i w_i / n) a better reactive
// policy than any one of them? Writes OUT.kpol, every policy and value layer's weight and bias and
// the observation normalisation the element-wise mean of the inputs'. The inputs must share the
// network, its shape, the observation and the mission configuration (refused naming the first
// difference); the provenance records the inputs' checksums.
//
// Check: the mean of a policy with itself is the policy (every weight equal, the same logits).
//
// smoke: @BUILD@/records/attention/average-smoke.kpol models/tanker-attn.kpol models/tanker-attn.kpol
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "kessler/plan/policy.hpp"
using namespace kessler;

namespace {
// The first way `b` (from file `name`) differs from `a` in what the mean needs to be the same.
std::string difference(const MlpPolicy& a, const MlpPolicy& b) {
  const PolicyInfo &x = a.info(), &y = b.info();
  if (x.network != y.network) return fmt::format("network {} against {}", y.network, x.network);
  if (x.obs_size != y.obs_size || x.n_actions != y.n_actions || x.observation_version != y.observation_version)
    return "observation or action size";
  if (x.set_hidden != y.set_hidden || x.hidden != y.hidden || x.layers != y.layers) return "network shape";
  if (x.norm_obs != y.norm_obs) return "norm_obs";
  if (x.value_target != y.value_target) return fmt::format("value_target {} against {}", y.value_target, x.value_target);
  if (x.config_toml != y.config_toml) return "mission configuration";
  if (a.policy_layers().size() != b.policy_layers().size() || a.value_layers().size() != b.value_layers().size())
    return "layer count";
  return "";
}

void add(std::vector<MlpPolicy::Layer>& sum, const std::vector<MlpPolicy::Layer>& x, float scale) {
  for (std::size_t l = 0; l < sum.size(); ++l) {
    sum[l].w += scale * x[l].w;
    sum[l].b += scale * x[l].b;
  }
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: average OUT.kpol IN.kpol [IN.kpol...]\n");
    return 2;
  }
  try {
    std::vector<MlpPolicy> in;
    for (int i = 2; i < argc; ++i) {
      in.push_back(MlpPolicy::load(argv[i]));
      if (const std::string d = difference(in.front(), in.back()); !d.empty()) {
        std::fprintf(stderr, "average: %s differs from %s: %s\n", argv[i], argv[2], d.c_str());
        return 1;
      }
    }
    PolicyInfo info = in.front().info();
    std::string sums;
    for (const auto& p : in) {
      info.trained_steps = std::max(info.trained_steps, p.info().trained_steps);
      sums += fmt::format("{}{:016x}", sums.empty() ? "" : " ", p.file_fnv1a64());
    }
    info.trained_with = fmt::format("weight average of {} policies (FNV-1a 64: {})", in.size(), sums);
    MlpPolicy out(info);
    out.policy_layers() = in.front().policy_layers();
    out.value_layers() = in.front().value_layers();
    out.obs_mean() = in.front().obs_mean();
    out.obs_var() = in.front().obs_var();
    const float n = static_cast<float>(in.size());
    for (auto& l : out.policy_layers()) l.w /= n, l.b /= n;
    for (auto& l : out.value_layers()) l.w /= n, l.b /= n;
    out.obs_mean() /= n;
    out.obs_var() /= n;
    for (std::size_t i = 1; i < in.size(); ++i) {
      add(out.policy_layers(), in[i].policy_layers(), 1.0f / n);
      add(out.value_layers(), in[i].value_layers(), 1.0f / n);
      out.obs_mean() += in[i].obs_mean() / n;
      out.obs_var() += in[i].obs_var() / n;
    }
    out.save(argv[1]);
    // The check: with every input the same policy, the mean must give that policy's logits.
    bool same = true;
    for (std::size_t i = 1; i < in.size(); ++i) same = same && in[i].file_fnv1a64() == in[0].file_fnv1a64();
    if (same) {
      const MlpPolicy back = MlpPolicy::load(argv[1]);
      std::vector<float> obs(static_cast<std::size_t>(info.obs_size)), la(static_cast<std::size_t>(info.n_actions)),
          lb(la.size());
      double worst = 0.0;
      for (int k = 0; k < 16; ++k) {
        for (std::size_t j = 0; j < obs.size(); ++j) obs[j] = static_cast<float>(((j * 7919 + k * 104729) % 2001) / 1000.0 - 1.0);
        in[0].logits(obs.data(), la.data());
        back.logits(obs.data(), lb.data());
        for (std::size_t j = 0; j < la.size(); ++j) worst = std::max(worst, static_cast<double>(std::abs(la[j] - lb[j])));
      }
      std::printf("mean of one policy: largest logit difference %.3g\n", worst);
      if (worst > 1e-4) {
        std::fprintf(stderr, "average: the mean of a policy with itself changed its logits\n");
        return 1;
      }
    }
    std::printf("%s: weight average of %zu policies, %s\n", argv[1], in.size(), sums.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "average: %s\n", e.what());
    return 1;
  }
  return 0;
}
