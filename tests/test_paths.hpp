#pragma once
#include <cstdlib>
#include <string>

namespace kessler_test {
// The bundled data folder (KESSLER_DATA_DIR is set by the build to the source tree's data/).
inline std::string data_path(const std::string& name) {
  if (const char* d = std::getenv("KESSLER_DATA")) return std::string(d) + "/" + name;
  return std::string(KESSLER_DATA_DIR) + "/" + name;
}
}  // namespace kessler_test
