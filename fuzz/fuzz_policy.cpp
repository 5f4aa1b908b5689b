// libFuzzer target: the policy file reader (the framed format shared with checkpoints). Any input
// loads or is refused with PolicyError naming the file; no crash, hang or runaway allocation.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include "kessler/plan/policy.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path =
      (std::filesystem::temp_directory_path() / ("kessler-fuzz-policy-" + std::to_string(getpid()) + ".kpol"))
          .string();
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    (void)kessler::MlpPolicy::load(path);
  } catch (const kessler::PolicyError&) {
  }
  return 0;
}
