#pragma once
// A fixed set of threads that run the items of a parallel loop, taken dynamically.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace kessler {

class ThreadPool {
 public:
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  // Runs fn(i, i + 1) for every i in [0, n), items taken dynamically by the threads; returns when
  // every thread has stopped working on them. An exception thrown by fn on any thread stops the
  // loop from taking further items and is rethrown here (the first one) once all threads stopped.
  void parallel_for(int n, const std::function<void(int, int)>& fn);
  [[nodiscard]] int size() const { return m_threads; }

 private:
  void worker(int id);
  void run_items(const std::function<void(int, int)>& fn, int n);
  void stop_workers();
  std::atomic<int> m_next{0};
  int m_threads;
  std::vector<std::thread> m_workers;
  std::mutex m_mutex;
  std::condition_variable m_cv, m_done_cv;
  const std::function<void(int, int)>* m_fn = nullptr;
  int m_n = 0;
  std::mutex m_error_mutex;
  std::exception_ptr m_error;
  // Waiting first spins for a short while (a vector step is often followed by the next within
  // microseconds, and waking a blocked thread costs tens of microseconds), then blocks.
  std::atomic<int> m_pending{0};
  std::atomic<std::uint64_t> m_generation{0};
  std::atomic<bool> m_stop{false};
};

// Runs fn(item, worker) for every item in [0, n) on up to `threads` threads started for the call
// (the caller is worker 0), items taken dynamically; for long items such as episodes or bound
// searches. An exception on any worker stops every worker from taking more items and is rethrown
// here (the first one) once all of them have stopped. A thread that cannot be started leaves the
// work to the others.
void parallel_items(int n, int threads, const std::function<void(int item, int worker)>& fn);

}  // namespace kessler
