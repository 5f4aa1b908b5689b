#include "kessler/env/vector_env.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace kessler {

namespace {
// How long a waiting thread spins before it blocks.
constexpr auto SPIN = std::chrono::microseconds(50);
template <class Ready>
bool spin_until(Ready ready) {
  const auto until = std::chrono::steady_clock::now() + SPIN;
  do {
    for (int k = 0; k < 64; ++k) if (ready()) return true;
  } while (std::chrono::steady_clock::now() < until);
  return ready();
}
}  // namespace

ThreadPool::ThreadPool(int threads) : m_threads(std::max(1, threads)) {
  for (int i = 1; i < m_threads; ++i) m_workers.emplace_back([this, i] { worker(i); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lk(m_mutex);
    m_stop.store(true);
  }
  m_cv.notify_all();
  for (auto& t : m_workers) t.join();
}

void ThreadPool::worker(int) {
  std::uint64_t seen = 0;
  while (true) {
    auto ready = [&] { return m_stop.load(std::memory_order_acquire) || m_generation.load(std::memory_order_acquire) != seen; };
    if (!spin_until(ready)) {
      std::unique_lock<std::mutex> lk(m_mutex);
      m_cv.wait(lk, ready);
    }
    if (m_stop.load()) return;
    seen = m_generation.load(std::memory_order_acquire);  // publishes m_fn and m_n
    run_items(*m_fn, m_n);
    if (m_pending.fetch_sub(1, std::memory_order_acq_rel) == 1) {
      std::lock_guard<std::mutex> lk(m_mutex);
      m_done_cv.notify_one();
    }
  }
}

void ThreadPool::run_items(const std::function<void(int, int)>& fn, int n) {
  // Dynamic scheduling: items differ in cost (resets, hazard draws), so threads take the next one
  // as they finish instead of a fixed share.
  for (int i = m_next.fetch_add(1, std::memory_order_relaxed); i < n; i = m_next.fetch_add(1, std::memory_order_relaxed)) fn(i, i + 1);
}

void ThreadPool::parallel_for(int n, const std::function<void(int, int)>& fn) {
  if (m_threads == 1) { fn(0, n); return; }
  {
    std::lock_guard<std::mutex> lk(m_mutex);
    m_next.store(0, std::memory_order_relaxed);
    m_fn = &fn;
    m_n = n;
    m_pending.store(m_threads - 1, std::memory_order_relaxed);
    m_generation.fetch_add(1, std::memory_order_release);
  }
  m_cv.notify_all();
  run_items(fn, n);
  auto done = [&] { return m_pending.load(std::memory_order_acquire) == 0; };
  if (spin_until(done)) return;
  std::unique_lock<std::mutex> lk(m_mutex);
  m_done_cv.wait(lk, done);
}

VectorEnv::VectorEnv(int num_envs, const Config& config, std::uint64_t seed, int threads,
                     std::shared_ptr<const Catalogue> catalogue, bool observe)
    : m_seed(seed), m_observe(observe) {
  if (num_envs < 1) throw std::invalid_argument("VectorEnv: num_envs must be >= 1, got " + std::to_string(num_envs));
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
  if (m_pool) m_pool->parallel_for(num_envs(), body); else body(0, num_envs());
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
  if (m_pool) m_pool->parallel_for(num_envs(), [&](int b, int e) { step_range(b, e, actions); });
  else step_range(0, num_envs(), actions);
}

}  // namespace kessler
