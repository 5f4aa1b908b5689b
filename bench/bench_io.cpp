#include <benchmark/benchmark.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "kessler/util/io.hpp"

using namespace kessler;

// write_atomic of a 4 KiB file into a folder that holds st.range(0) other files: each write also
// scans the folder for the temporary names of killed writers of the same file (io.cpp,
// remove_stale_names), so its cost grows with the folder. Arg(0) is the baseline.
static void BM_WriteAtomic(benchmark::State& st) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("kessler_bench_write_atomic." + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (int i = 0; i < st.range(0); ++i) std::ofstream(dir / ("other" + std::to_string(i) + ".csv")) << i;
  const std::string text(4096, 'x'), path = (dir / "progress.csv").string();
  for (auto _ : st) write_atomic(path, text);
  fs::remove_all(dir);
}
BENCHMARK(BM_WriteAtomic)->Arg(0)->Arg(100)->Arg(10000)->Unit(benchmark::kMicrosecond);
