#include "commands.hpp"

#include <cstdlib>
#include <filesystem>

namespace kessler::cli {

std::vector<Command>& registry() {
  static std::vector<Command> r;
  return r;
}

void add_all_commands(CLI::App& app) {
  add_demo(app);
  add_bench(app);
}

int run_selected(CLI::App& app) {
  for (auto& c : registry())
    if (c.app->parsed()) return c.run();
  return 1;
}

std::string data_file(const std::string& name) {
  namespace fs = std::filesystem;
  if (const char* d = std::getenv("KESSLER_DATA")) return (fs::path(d) / name).string();
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    for (fs::path p = exe.parent_path(); !p.empty() && p != p.root_path(); p = p.parent_path()) {
      const fs::path cand = p / "data" / name;
      if (fs::exists(cand)) return cand.string();
    }
  }
  return (fs::path(KESSLER_DATA_DIR) / name).string();
}

}  // namespace kessler::cli
