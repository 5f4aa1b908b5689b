#include "kessler/env/vector_env.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace kessler {

VectorEnv::VectorEnv(int num_envs, const Config& config, std::uint64_t seed, int threads,
                     std::shared_ptr<const Catalogue> catalogue, bool observe)
    : m_seed(seed), m_observe(observe) {
  if (num_envs < 1)
    throw std::invalid_argument("VectorEnv: num_envs must be >= 1, got " + std::to_string(num_envs));
  if (!catalogue) catalogue = load_catalogue(config);
  m_envs.reserve(num_envs);
  m_envs.emplace_back(config, catalogue);
  m_envs.back().set_recording(false);
  // copies share what an environment computes once (the depot legs); reset() seeds each below
  for (int i = 1; i < num_envs; ++i) m_envs.push_back(m_envs.front());
  m_obs_size = m_envs[0].obs_size();
  m_n_actions = m_envs[0].n_actions();
  m_obs.assign(static_cast<size_t>(num_envs) * m_obs_size, 0.0f);
  m_final_obs.assign(m_obs.size(), 0.0f);
  m_masks.assign(static_cast<size_t>(num_envs) * m_n_actions, 0);
  m_rewards.assign(num_envs, 0.0f);
  m_ep_return.assign(num_envs, 0.0f);
  m_ep_return_done.assign(num_envs, 0.0f);
  m_ep_visited.assign(num_envs, 0);
  m_terminated.assign(num_envs, 0);
  m_truncated.assign(num_envs, 0);
  m_resets.assign(num_envs, 0);
  if (threads > 1) m_pool = std::make_unique<ThreadPool>(threads);
  reset();
}

void VectorEnv::write(int i) {
  const Env& e = m_envs[i];
  if (m_observe) e.observe(m_obs.data() + static_cast<size_t>(i) * m_obs_size);
  const auto& m = e.action_mask();
  std::memcpy(m_masks.data() + static_cast<size_t>(i) * m_n_actions, m.data(), m_n_actions);
}

void VectorEnv::reset() {
  auto body = [&](int b, int e) {
    for (int i = b; i < e; ++i) {
      m_resets[i] = 0;
      m_envs[i].reset(scenario_seed_of(i), Env::default_hazard_seed(seed_of(i)));
      m_ep_return[i] = 0.0f;
      write(i);
    }
  };
  if (m_pool) m_pool->parallel_for(num_envs(), body);
  else body(0, num_envs());
}

void VectorEnv::step_range(int b, int e, const int* actions) {
  for (int i = b; i < e; ++i) {
    Env& env = m_envs[i];
    const StepResult r = env.step(actions[i]);
    m_rewards[i] = static_cast<float>(r.reward);
    m_terminated[i] = r.terminated;
    m_truncated[i] = r.truncated;
    m_ep_return[i] += static_cast<float>(r.reward);
    if (r.terminated || r.truncated) {
      if (m_observe) env.observe(m_final_obs.data() + static_cast<size_t>(i) * m_obs_size);
      m_ep_visited[i] = env.visited_count();
      m_ep_return_done[i] = m_ep_return[i];
      m_ep_return[i] = 0.0f;
      ++m_resets[i];
      env.reset(scenario_seed_of(i), Env::default_hazard_seed(seed_of(i)));
    }
    write(i);
  }
}

void VectorEnv::step(const int* actions) {
  // every action is checked before any environment steps, so a bad one changes nothing
  for (int i = 0; i < num_envs(); ++i)
    if (actions[i] < 0 || actions[i] >= m_n_actions)
      throw std::out_of_range(fmt::format("VectorEnv::step: action {} of environment {} is outside [0, {})",
                                          actions[i], i, m_n_actions));
  if (m_pool) m_pool->parallel_for(num_envs(), [&](int b, int e) { step_range(b, e, actions); });
  else step_range(0, num_envs(), actions);
}

}  // namespace kessler
