#include "kessler/util/thread_pool.hpp"

#include <algorithm>
#include <chrono>
#include <utility>

namespace kessler {

namespace {
// How long a waiting thread spins before it blocks.
constexpr auto SPIN = std::chrono::microseconds(50);
template <class Ready>
bool spin_until(Ready ready) {
  const auto until = std::chrono::steady_clock::now() + SPIN;
  do {
    for (int k = 0; k < 64; ++k)
      if (ready()) return true;
  } while (std::chrono::steady_clock::now() < until);
  return ready();
}
}  // namespace

ThreadPool::ThreadPool(int threads) : m_threads(std::max(1, threads)) {
  try {
    for (int i = 1; i < m_threads; ++i) m_workers.emplace_back([this, i] { worker(i); });
  } catch (...) {
    stop_workers();  // the threads already started see the stop flag and end
    throw;
  }
}

ThreadPool::~ThreadPool() { stop_workers(); }

void ThreadPool::stop_workers() {
  {
    std::lock_guard<std::mutex> lk(m_mutex);
    m_stop.store(true);
  }
  m_cv.notify_all();
  for (auto& t : m_workers) t.join();
  m_workers.clear();
}

void ThreadPool::worker(int) {
  std::uint64_t seen = 0;
  while (true) {
    auto ready = [&] {
      return m_stop.load(std::memory_order_acquire) || m_generation.load(std::memory_order_acquire) != seen;
    };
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
  try {
    for (int i = m_next.fetch_add(1, std::memory_order_relaxed); i < n;
         i = m_next.fetch_add(1, std::memory_order_relaxed))
      fn(i, i + 1);
  } catch (...) {
    m_next.store(n, std::memory_order_relaxed);  // no thread takes another item
    std::lock_guard<std::mutex> lk(m_error_mutex);
    if (!m_error) m_error = std::current_exception();
  }
}

void ThreadPool::parallel_for(int n, const std::function<void(int, int)>& fn) {
  if (m_threads == 1) {
    fn(0, n);
    return;
  }
  m_error = nullptr;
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
  if (!spin_until(done)) {
    std::unique_lock<std::mutex> lk(m_mutex);
    m_done_cv.wait(lk, done);
  }
  if (m_error) std::rethrow_exception(std::exchange(m_error, nullptr));
}

void parallel_items(int n, int threads, const std::function<void(int, int)>& fn) {
  std::atomic<int> next{0};
  std::mutex error_mutex;
  std::exception_ptr error;
  auto worker = [&](int id) {
    try {
      while (true) {
        const int k = next.fetch_add(1);
        if (k >= n) return;
        fn(k, id);
      }
    } catch (...) {
      next.store(n);
      std::lock_guard<std::mutex> lk(error_mutex);
      if (!error) error = std::current_exception();
    }
  };
  const int count = std::max(1, std::min(threads, n));
  std::vector<std::thread> pool;
  try {
    for (int t = 1; t < count; ++t) pool.emplace_back(worker, t);
  } catch (...) {  // a thread that cannot be started: the others finish the work
  }
  worker(0);
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace kessler
