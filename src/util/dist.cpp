#include "kessler/util/dist.hpp"
#include "kessler/util/thread_pool.hpp"

#include <fmt/core.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

#ifdef KESSLER_WITH_MPI
#include <mpi.h>
#endif

namespace kessler::dist {

namespace {

int g_rank = 0, g_size = 1;

[[noreturn]] void local_exit(const std::string& message) {
  std::fflush(stdout);
  fmt::print(stderr, "kessler: error: {}\n", message);
  std::fflush(stderr);
  std::_Exit(1);
}

#ifdef KESSLER_WITH_MPI
bool g_mpi = false;  // MPI_Init_thread was called (and MPI_Finalize not yet)

// Every MPI call of a process goes through this lock (MPI_THREAD_SERIALIZED); it is held only for
// single non-blocking calls, never while waiting.
std::mutex g_mpi_mutex;

constexpr int TAG_REQUEST = 101;     // worker -> root: results so far, and "give me an item" or "final"
constexpr int TAG_ITEM_BASE = 1000;  // root -> worker thread t: the next item (tag 1000 + t), -1: none

void check(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(rc, text, &len);
  abort_run(fmt::format("{} failed: {}", what, std::string(text, static_cast<size_t>(len))));
}

// Waits for a request without holding the lock between tests (other threads of the process may
// send and receive meanwhile).
void wait(MPI_Request& req) {
  int pause_us = 10;
  while (true) {
    int flag = 0;
    {
      std::lock_guard<std::mutex> lk(g_mpi_mutex);
      check(MPI_Test(&req, &flag, MPI_STATUS_IGNORE), "MPI_Test");
    }
    if (flag) return;
    std::this_thread::sleep_for(std::chrono::microseconds(pause_us));
    pause_us = std::min(2 * pause_us, 200);
  }
}

// A worker's message to the root: its thread, whether it is its last message, and finished
// items' results.
struct Message {
  std::int32_t thread = 0, final = 0;
  std::vector<std::pair<std::int32_t, std::string>> results;
};

std::string encode(const Message& m) {
  std::string out;
  auto put = [&](const void* p, size_t n) { out.append(static_cast<const char*>(p), n); };
  const std::int32_t count = static_cast<std::int32_t>(m.results.size());
  put(&m.thread, 4);
  put(&m.final, 4);
  put(&count, 4);
  for (const auto& [item, text] : m.results) {
    const std::uint64_t len = text.size();
    put(&item, 4);
    put(&len, 8);
    put(text.data(), text.size());
  }
  return out;
}

Message decode(const std::string& s) {
  Message m;
  size_t at = 0;
  auto get = [&](void* p, size_t n) {
    if (at + n > s.size()) abort_run("dist: a truncated message from a worker (a bug)");
    std::memcpy(p, s.data() + at, n);
    at += n;
  };
  std::int32_t count = 0;
  get(&m.thread, 4);
  get(&m.final, 4);
  get(&count, 4);
  for (std::int32_t k = 0; k < count; ++k) {
    std::int32_t item = 0;
    std::uint64_t len = 0;
    get(&item, 4);
    get(&len, 8);
    if (at + len > s.size()) abort_run("dist: a truncated message from a worker (a bug)");
    m.results.emplace_back(item, s.substr(at, len));
    at += len;
  }
  return m;
}

// A worker thread on a rank other than the root: asks for an item, asks for the next one while it
// runs the current (sending the results finished so far), and sends the rest with its final message.
void remote_worker(int t, const std::function<std::string(int, int)>& fn) {
  Message pending;
  pending.thread = t;
  std::string send_buf;
  MPI_Request send_req = MPI_REQUEST_NULL, recv_req = MPI_REQUEST_NULL;
  std::int32_t next = -1;
  auto ask = [&](bool final) {
    if (send_req != MPI_REQUEST_NULL) wait(send_req);  // the buffer of the previous message is free
    pending.final = final ? 1 : 0;
    send_buf = encode(pending);
    pending.results.clear();
    std::lock_guard<std::mutex> lk(g_mpi_mutex);
    check(MPI_Isend(send_buf.data(), static_cast<int>(send_buf.size()), MPI_BYTE, 0, TAG_REQUEST,
                    MPI_COMM_WORLD, &send_req),
          "MPI_Isend");
    if (!final)
      check(MPI_Irecv(&next, 1, MPI_INT32_T, 0, TAG_ITEM_BASE + t, MPI_COMM_WORLD, &recv_req), "MPI_Irecv");
  };
  ask(false);
  while (true) {
    wait(recv_req);
    const int item = next;
    if (item < 0) break;
    ask(false);  // the next item is handed out while this one runs
    std::string text;
    try {
      text = fn(item, t);
    } catch (const std::exception& e) { abort_run(e.what()); } catch (...) {
      abort_run("unknown exception in a worker");
    }
    pending.results.emplace_back(item, std::move(text));
  }
  ask(true);
  wait(send_req);
}
#endif

}  // namespace

bool built_with_mpi() {
#ifdef KESSLER_WITH_MPI
  return true;
#else
  return false;
#endif
}

void init(int* argc, char*** argv) {
#ifdef KESSLER_WITH_MPI
  // launched by Open MPI's mpirun, or by a PMI / PMIx launcher such as srun --mpi=pmix
  const bool launched = std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK") ||
                        std::getenv("PMI_RANK") || std::getenv("PMI_SIZE");
  if (!launched || g_mpi) return;
  int provided = 0;
  if (MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided) != MPI_SUCCESS)
    local_exit("MPI_Init_thread failed");
  g_mpi = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_size);
  if (provided < MPI_THREAD_SERIALIZED)
    abort_run(
        fmt::format("this MPI library provides thread level {} (MPI_THREAD_SERIALIZED needed)", provided));
#else
  (void)argc;
  (void)argv;
#endif
}

void finalize() {
#ifdef KESSLER_WITH_MPI
  if (!g_mpi) return;
  MPI_Finalize();
  g_mpi = false;
#endif
}

int rank() { return g_rank; }
int size() { return g_size; }

void abort_run(const std::string& message) {
#ifdef KESSLER_WITH_MPI
  if (g_mpi && g_size > 1) {
    std::fflush(stdout);
    fmt::print(stderr, "kessler: error (rank {} of {}): {}\n", g_rank, g_size, message);
    std::fflush(stderr);
    // another thread holds the lock only for one non-blocking call; do not wait on it for long
    for (int k = 0; k < 1000 && !g_mpi_mutex.try_lock(); ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    MPI_Abort(MPI_COMM_WORLD, 1);
    std::_Exit(1);
  }
#endif
  local_exit(message);
}

void barrier() {
#ifdef KESSLER_WITH_MPI
  if (g_size > 1) {
    std::lock_guard<std::mutex> lk(g_mpi_mutex);
    check(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier");
  }
#endif
}

std::string broadcast(const std::string& text) {
#ifdef KESSLER_WITH_MPI
  if (g_size > 1) {
    std::lock_guard<std::mutex> lk(g_mpi_mutex);
    std::uint64_t len = text.size();
    check(MPI_Bcast(&len, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD), "MPI_Bcast");
    std::string out = g_rank == 0 ? text : std::string(len, '\0');
    // in pieces below 2^31 bytes (MPI counts are int)
    for (std::uint64_t at = 0; at < len;) {
      const int n = static_cast<int>(std::min<std::uint64_t>(len - at, 1u << 30));
      check(MPI_Bcast(out.data() + at, n, MPI_BYTE, 0, MPI_COMM_WORLD), "MPI_Bcast");
      at += static_cast<std::uint64_t>(n);
    }
    return out;
  }
#endif
  return text;
}

#ifdef KESSLER_WITH_MPI
namespace {
void allreduce_in_place(void* data, std::size_t n, MPI_Datatype type) {
  std::lock_guard<std::mutex> lk(g_mpi_mutex);
  check(MPI_Allreduce(MPI_IN_PLACE, data, static_cast<int>(n), type, MPI_SUM, MPI_COMM_WORLD),
        "MPI_Allreduce");
}
}  // namespace
#endif

void allreduce_sum(float* data, std::size_t n) {
#ifdef KESSLER_WITH_MPI
  if (g_size > 1) allreduce_in_place(data, n, MPI_FLOAT);
#else
  (void)data;
  (void)n;
#endif
}

void allreduce_sum(double* data, std::size_t n) {
#ifdef KESSLER_WITH_MPI
  if (g_size > 1) allreduce_in_place(data, n, MPI_DOUBLE);
#else
  (void)data;
  (void)n;
#endif
}

std::vector<std::string> gather(const std::string& text) {
#ifdef KESSLER_WITH_MPI
  if (g_size > 1) {
    std::lock_guard<std::mutex> lk(g_mpi_mutex);
    int len = static_cast<int>(text.size());
    std::vector<int> lens(g_rank == 0 ? g_size : 0), offsets;
    check(MPI_Gather(&len, 1, MPI_INT, lens.data(), 1, MPI_INT, 0, MPI_COMM_WORLD), "MPI_Gather");
    std::string all;
    if (g_rank == 0) {
      int total = 0;
      for (int l : lens) {
        offsets.push_back(total);
        total += l;
      }
      all.resize(static_cast<size_t>(total));
    }
    check(MPI_Gatherv(text.data(), len, MPI_BYTE, all.data(), lens.data(), offsets.data(), MPI_BYTE, 0,
                      MPI_COMM_WORLD),
          "MPI_Gatherv");
    std::vector<std::string> out;
    for (int r = 0; r < static_cast<int>(lens.size()); ++r) out.push_back(all.substr(offsets[r], lens[r]));
    return out;
  }
#endif
  return {text};
}

void for_items(int n, int threads, const std::function<std::string(int, int)>& fn,
               const std::function<void(int, std::string&&)>& collect) {
  threads = std::max(1, threads);
  std::mutex collect_mutex;
  auto collect_locked = [&](int item, std::string&& text) {
    std::lock_guard<std::mutex> lk(collect_mutex);
    collect(item, std::move(text));
  };
#ifdef KESSLER_WITH_MPI
  if (g_size > 1) {
    // the root counts the worker threads of the other ranks: each sends one final message
    int mine = g_rank == 0 ? 0 : threads, remote = 0;
    {
      std::lock_guard<std::mutex> lk(g_mpi_mutex);
      check(MPI_Reduce(&mine, &remote, 1, MPI_INT, MPI_SUM, 0, MPI_COMM_WORLD), "MPI_Reduce");
    }
    if (g_rank != 0) {
      std::vector<std::thread> pool;
      for (int t = 1; t < threads; ++t) pool.emplace_back(remote_worker, t, std::cref(fn));
      remote_worker(0, fn);
      for (auto& th : pool) th.join();
      return;
    }
    std::atomic<int> next{0};
    auto guarded = [&](auto&& body) {
      try {
        body();
      } catch (const std::exception& e) { abort_run(e.what()); } catch (...) {
        abort_run("unknown exception in a worker");
      }
    };
    // the scheduler: answers requests and collects the results that come with them
    std::thread scheduler([&] {
      guarded([&] {
        int finals = 0;
        std::string buf;
        // polling backs off while no request comes (up to 1 ms between probes: a probe makes
        // MPI's progress engine poll every transport, which would otherwise take a fifth of a
        // core from the workers), and is fast again as soon as one does
        int pause_us = 10;
        while (finals < remote) {
          int flag = 0;
          MPI_Status status;
          {
            std::lock_guard<std::mutex> lk(g_mpi_mutex);
            check(MPI_Iprobe(MPI_ANY_SOURCE, TAG_REQUEST, MPI_COMM_WORLD, &flag, &status), "MPI_Iprobe");
            if (flag) {
              int count = 0;
              MPI_Get_count(&status, MPI_BYTE, &count);
              buf.resize(static_cast<size_t>(count));
              check(MPI_Recv(buf.data(), count, MPI_BYTE, status.MPI_SOURCE, TAG_REQUEST, MPI_COMM_WORLD,
                             MPI_STATUS_IGNORE),
                    "MPI_Recv");
            }
          }
          if (!flag) {
            std::this_thread::sleep_for(std::chrono::microseconds(pause_us));
            pause_us = std::min(2 * pause_us, 1000);
            continue;
          }
          pause_us = 10;
          Message m = decode(buf);
          if (!m.final) {
            const int k = next.fetch_add(1);
            const std::int32_t reply = k < n ? k : -1;
            std::lock_guard<std::mutex> lk(g_mpi_mutex);
            check(
                MPI_Send(&reply, 1, MPI_INT32_T, status.MPI_SOURCE, TAG_ITEM_BASE + m.thread, MPI_COMM_WORLD),
                "MPI_Send");
          } else {
            ++finals;
          }
          for (auto& [item, text] : m.results) {
            if (item < 0 || item >= n)
              abort_run(fmt::format("dist: result for item {} of {} (a bug)", item, n));
            collect_locked(item, std::move(text));
          }
        }
      });
    });
    std::vector<std::thread> pool;
    auto local = [&](int id) {
      guarded([&] {
        while (true) {
          const int k = next.fetch_add(1);
          if (k >= n) return;
          std::string text = fn(k, id);
          collect_locked(k, std::move(text));
        }
      });
    };
    for (int t = 1; t < threads; ++t) pool.emplace_back(local, t);
    local(0);
    for (auto& th : pool) th.join();
    scheduler.join();
    return;
  }
#endif
  parallel_items(n, threads, [&](int k, int worker) { collect_locked(k, fn(k, worker)); });
}

}  // namespace kessler::dist
