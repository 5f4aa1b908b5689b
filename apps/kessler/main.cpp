// kessler: the command-line front end.
#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include <exception>

#include "commands.hpp"
#include "kessler/util/dist.hpp"

int main(int argc, char** argv) {
  namespace dist = kessler::dist;
  dist::init(&argc, &argv);  // MPI only when launched by mpirun / srun (docs/cluster.md)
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
