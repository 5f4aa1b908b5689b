// The util layer: atomic writes, checksums, the thread pool's error handling.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "kessler/env/vector_env.hpp"
#include "kessler/util/io.hpp"
#include "kessler/util/progress.hpp"
#include "kessler/util/thread_pool.hpp"

using namespace kessler;

TEST(ThreadPool, AWorkersExceptionReachesTheCallerAfterAllThreadsStopped) {
  ThreadPool pool(2);
  std::atomic<int> active{0}, ran{0};
  auto body = [&](int b, int) {
    ++active;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
    ++ran;
    --active;
    if (b == 3) throw std::out_of_range("item 3");
  };
  EXPECT_THROW(pool.parallel_for(40, body), std::out_of_range);
  EXPECT_EQ(active.load(), 0);  // nothing still running when parallel_for returned
  EXPECT_LT(ran.load(), 40);    // the loop stopped taking items
  // and the pool goes on working
  std::atomic<int> sum{0};
  pool.parallel_for(100, [&](int b, int) { sum += b; });
  EXPECT_EQ(sum.load(), 4950);
}

TEST(VectorEnvThreads, OutOfRangeActionsThrowWithoutSteppingAnything) {
  VectorEnv v(4, Config{}, 0, 2);
  v.reset();
  const int steps_before = v.env(0).steps();
  std::vector<int> bad(4, -1);
  EXPECT_THROW(v.step(bad.data()), std::out_of_range);
  bad.assign(4, v.n_actions());
  EXPECT_THROW(v.step(bad.data()), std::out_of_range);
  EXPECT_EQ(v.env(0).steps(), steps_before);
}

TEST(WriteAtomic, WritesWholeFilesAndLeavesNoTemporaries) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "kessler_write_atomic_test";
  fs::remove_all(dir);
  write_atomic((dir / "a" / "x.txt").string(), "one");
  write_atomic((dir / "a" / "x.txt").string(), "two");
  std::ifstream in(dir / "a" / "x.txt");
  std::string s;
  in >> s;
  EXPECT_EQ(s, "two");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir / "a")) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);
  // a folder that cannot be written: an error naming the file, nothing left behind
  fs::create_directories(dir / "ro");
  fs::create_directories(dir / "ro" / "y.txt");  // a folder where the file should go
  EXPECT_THROW(write_atomic((dir / "ro" / "y.txt").string(), "z"), std::runtime_error);
  files = 0;
  for (const auto& e : fs::directory_iterator(dir / "ro")) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);
  fs::remove_all(dir);
}

// A writer killed between naming its data and the rename leaves "<file>.<pid>.<n>.tmp"; the next
// write of that file removes such names of processes that no longer run, and only those: its own
// process's (another thread may be writing) and another running process's (pid 1), another file's
// and names of another form stay.
TEST(WriteAtomic, RemovesTheTemporaryNamesOfKilledWritersOfTheSameFile) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "kessler_write_atomic_stale_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string dead = "99999999";  // above any pid_max: no such process
  ASSERT_FALSE(fs::exists("/proc/" + dead));
  const std::string own = std::to_string(::getpid());
  const std::vector<std::string> stale = {"x.txt." + dead + ".3.tmp", "x.txt." + dead + ".0.tmp"};
  const std::vector<std::string> kept = {"x.txt." + own + ".7.tmp",  "x.txt.1.2.tmp",
                                         "y.txt." + dead + ".1.tmp", "x.txt." + dead + ".tmp",
                                         "x.txt.abc.1.tmp",          "x.txt." + dead + ".3"};
  for (const auto& n : stale) std::ofstream(dir / n) << "partial";
  for (const auto& n : kept) std::ofstream(dir / n) << "other";
  write_atomic((dir / "x.txt").string(), "whole");
  for (const auto& n : stale) EXPECT_FALSE(fs::exists(dir / n)) << n;
  for (const auto& n : kept) EXPECT_TRUE(fs::exists(dir / n)) << n;
  std::ifstream in(dir / "x.txt");
  std::string s;
  in >> s;
  EXPECT_EQ(s, "whole");
  fs::remove_all(dir);
}

// The output folder's check before an evaluation's work: it passes on a folder that can be written
// and leaves it as it was (no name of any kind: a kill during the check cannot leave one either,
// since the file it creates is unnamed), and it fails naming the folder where no file can be made.
// The same holds for the named probe it falls back to where the file system lacks O_TMPFILE.
TEST(CheckWritableFolder, LeavesNothingAndNamesAFolderThatCannotBeWritten) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "kessler_writable_folder_test";
  fs::remove_all(dir);
  fs::create_directories(dir / "ok");
  std::ofstream(dir / "file") << "not a folder";
  for (const bool unnamed_first : {true, false}) {  // false: the named probe, the fallback
    for (int k = 0; k < 3; ++k) check_writable_folder((dir / "ok").string(), unnamed_first);
    EXPECT_TRUE(fs::is_empty(dir / "ok")) << unnamed_first;
    for (const fs::path& bad : {dir / "missing", dir / "file"}) {
      try {
        check_writable_folder(bad.string(), unnamed_first);
        ADD_FAILURE() << bad << " was taken as writable (unnamed_first " << unnamed_first << ")";
      } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(bad.string()), std::string::npos) << e.what();
      }
    }
  }
  fs::remove_all(dir);
}

TEST(Fnv1a64, KnownVectors) {
  // Reference values of the FNV-1a 64-bit hash (Fowler, Noll, Vo; the published test vectors).
  EXPECT_EQ(fnv1a64("", 0), 0xcbf29ce484222325ULL);
  EXPECT_EQ(fnv1a64("a", 1), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(fnv1a64("foobar", 6), 0x85944171f73967e8ULL);
}

// Without a terminal (as under ctest) the progress line writes its first update, then at most one
// per interval, and always the last: a log of a long run stays a few lines long.
TEST(ProgressLine, WithoutATerminalWritesFewLines) {
  kessler::ProgressLine p(1000.0);
  if (p.terminal()) GTEST_SKIP() << "stderr is a terminal";
  testing::internal::CaptureStderr();
  for (int k = 0; k < 1000; ++k) p.show("update " + std::to_string(k), k == 999);
  const std::string out = testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "update 0\nupdate 999\n");
}

// parallel_items runs every item exactly once over its workers and hands back the first exception
// only after every worker stopped.
TEST(ParallelItems, EveryItemOnceAndExceptionsReachTheCaller) {
  std::vector<std::atomic<int>> runs(500);
  std::atomic<int> max_worker{0};
  kessler::parallel_items(500, 3, [&](int k, int w) {
    runs[k].fetch_add(1);
    int m = max_worker.load();
    while (w > m && !max_worker.compare_exchange_weak(m, w)) {}
  });
  for (const auto& r : runs) EXPECT_EQ(r.load(), 1);
  EXPECT_LE(max_worker.load(), 2);
  std::atomic<int> active{0};
  EXPECT_THROW(kessler::parallel_items(100, 2,
                                       [&](int k, int) {
                                         active.fetch_add(1);
                                         std::this_thread::sleep_for(std::chrono::milliseconds(1));
                                         active.fetch_sub(1);
                                         if (k == 10) throw std::runtime_error("item 10");
                                       }),
               std::runtime_error);
  EXPECT_EQ(active.load(), 0);  // nobody is still working when the exception arrives
  kessler::parallel_items(0, 4, [](int, int) { FAIL() << "no items"; });
}
