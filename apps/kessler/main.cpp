// kessler: the command-line front end.
#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include <malloc.h>

#include <cstdlib>
#include <exception>

#include "commands.hpp"
#include "kessler/util/dist.hpp"

int main(int argc, char** argv) {
  namespace dist = kessler::dist;
  dist::init(&argc, &argv);  // MPI only when launched by mpirun / srun (docs/cluster.md)
  // glibc malloc: serve blocks up to 32 MiB from the heap and keep up to 128 MiB of freed memory
  // instead of mapping and unmapping them. Under mpirun, Open MPI's memory hooks defeat glibc's
  // dynamic mmap threshold, so the planners' large per-decision tables became fresh mappings and
  // page faults: beam decisions took about twice as long (n = 100) as in one process; with these
  // settings ranks run as fast as threads (docs/cluster.md). In one process the change is within noise.
  // KESSLER_GLIBC_MALLOC=1 keeps glibc's defaults (for comparisons; docs/cluster.md).
  if (!std::getenv("KESSLER_GLIBC_MALLOC")) {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 128 << 20);
  }
  CLI::App app{"Kessler: multi-debris rendezvous planning with refuelling and collision avoidance"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("kessler 0.1.0") + (dist::built_with_mpi() ? " (MPI)" : ""));
  kessler::cli::add_all_commands(app);
  for (int k = 0; k < argc; ++k) kessler::cli::command_line() += (k ? " " : "") + std::string(argv[k]);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // every rank parses the same arguments: the root alone prints help or the error
    const int rc = dist::is_root() ? app.exit(e) : e.get_exit_code();
    dist::finalize();
    return rc;
  }
  int rc = 1;
  try {
    rc = kessler::cli::run_selected(app);
  } catch (const std::exception& e) {
    if (dist::size() > 1) dist::abort_run(e.what());  // ends every rank with this one's message
    fmt::print(stderr, "kessler: error: {}\n", e.what());
    return 1;
  }
  dist::finalize();
  return rc;
}
