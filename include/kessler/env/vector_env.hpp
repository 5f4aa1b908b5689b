#pragma once
// N environments stepped with one call into contiguous buffers, with auto-reset, optionally on a
// thread pool. Environment i starts with scenario seed `seed + i`; its k-th auto-reset uses
// `seed + i + k * N`, so every episode of a run has its own seed.

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "kessler/env/env.hpp"
#include "kessler/util/thread_pool.hpp"

namespace kessler {

class VectorEnv {
 public:
  VectorEnv(int num_envs, const Config& config, std::uint64_t seed = 0, int threads = 1,
            std::shared_ptr<const Catalogue> catalogue = nullptr, bool observe = true);

  void reset();  // every env with its initial seed
  // actions: num_envs entries. Finished envs are reset at once; their terminal observation is
  // kept in final_observation() for bootstrapping truncated episodes.
  void step(const int* actions);

  [[nodiscard]] int num_envs() const { return static_cast<int>(m_envs.size()); }
  [[nodiscard]] int obs_size() const { return m_obs_size; }
  [[nodiscard]] int n_actions() const { return m_n_actions; }
  [[nodiscard]] const float* observations() const { return m_obs.data(); }    // num_envs x obs_size
  [[nodiscard]] const std::uint8_t* masks() const { return m_masks.data(); }  // num_envs x n_actions
  [[nodiscard]] const float* rewards() const { return m_rewards.data(); }
  [[nodiscard]] const std::uint8_t* terminated() const { return m_terminated.data(); }
  [[nodiscard]] const std::uint8_t* truncated() const { return m_truncated.data(); }
  [[nodiscard]] const float* final_observations() const { return m_final_obs.data(); }  // valid where done
  // Per finished episode (where terminated or truncated): debris visited and return.
  [[nodiscard]] const std::vector<int>& episode_visited() const { return m_ep_visited; }
  [[nodiscard]] const std::vector<float>& episode_returns() const { return m_ep_return_done; }
  [[nodiscard]] Env& env(int i) { return m_envs[i]; }
  [[nodiscard]] const Env& env(int i) const { return m_envs[i]; }
  [[nodiscard]] std::uint64_t seed_of(int i) const { return m_seed + i + m_resets[i] * m_envs.size(); }
  // Scenario seeds wrap modulo this (0: no wrap) so that a long training run stays below the test
  // seeds; the hazard seed still follows the unwrapped seed, so repeated scenarios see new draws.
  // Takes effect at the next reset of each environment.
  void set_seed_modulus(std::uint64_t m) { m_modulus = m; }
  [[nodiscard]] std::uint64_t scenario_seed_of(int i) const {
    return m_modulus ? seed_of(i) % m_modulus : seed_of(i);
  }

 private:
  void step_range(int begin, int end, const int* actions);
  void write(int i);
  std::vector<Env> m_envs;
  std::uint64_t m_seed, m_modulus = 0;
  bool m_observe;
  int m_obs_size = 0, m_n_actions = 0;
  std::vector<float> m_obs, m_final_obs, m_rewards, m_ep_return, m_ep_return_done;
  std::vector<std::uint8_t> m_masks, m_terminated, m_truncated;
  std::vector<int> m_ep_visited;
  std::vector<std::uint64_t> m_resets;
  std::unique_ptr<ThreadPool> m_pool;
};

}  // namespace kessler
