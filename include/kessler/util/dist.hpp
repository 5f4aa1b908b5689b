#pragma once
// Running one job over several processes with MPI (Open MPI; docs/cluster.md). Built with
// KESSLER_WITH_MPI, MPI is started only when the program was launched by mpirun or srun (their
// environment variables say so): a plain `kessler ...` is a single process, exactly as a build
// without MPI. Everything here works in both: with one process the functions do the local thing.
//
// Only src/util/dist.cpp includes <mpi.h>; the layers above see this interface.

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace kessler::dist {

// Starts MPI when launched by mpirun / srun (MPI_THREAD_SERIALIZED: a process's threads call MPI
// one at a time, which this file guarantees with a lock); otherwise does nothing. Call once from main.
void init(int* argc, char*** argv);
// Ends MPI (after every rank finished its work); nothing without it.
void finalize();
[[nodiscard]] bool built_with_mpi();
[[nodiscard]] int rank();
[[nodiscard]] int size();
[[nodiscard]] inline bool is_root() { return rank() == 0; }

// Prints "kessler: error (rank R of N): message" and ends every process of the run
// (MPI_Abort); with one process, prints "kessler: error: message" and exits with status 1.
[[noreturn]] void abort_run(const std::string& message);

void barrier();
// The root's text on every rank.
[[nodiscard]] std::string broadcast(const std::string& text);
// Element-wise sums over the ranks, in place, identical on every rank.
void allreduce_sum(float* data, std::size_t n);
void allreduce_sum(double* data, std::size_t n);
// Every rank's text, in rank order, on the root (empty elsewhere).
[[nodiscard]] std::vector<std::string> gather(const std::string& text);

// Runs fn(item, worker) for every item in [0, n) over every rank's `threads` worker threads,
// items handed out one at a time by the root as workers ask (a worker that finishes early takes
// more; the next item is requested while the current one runs, so handing out costs no wait).
// fn's text (the item's serialised result) reaches collect(item, text) on the root, called
// under a lock in completion order; on other ranks collect is never called. Returns on every
// rank once all items are done and their results collected on the root. An exception in fn or
// collect on any rank ends the whole run with that rank's message (abort_run); with one process
// it is rethrown as parallel_items does.
void for_items(int n, int threads, const std::function<std::string(int item, int worker)>& fn,
               const std::function<void(int item, std::string&& text)>& collect);

}  // namespace kessler::dist
