// libFuzzer target: the TOML configuration loader. Any input is refused with ConfigError or
// loads; a loaded configuration must round-trip: config_to_toml -> load -> config_to_toml is
// the same text.
#include <cstddef>
#include <cstdint>
#include <string>

#include "kessler/mission/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  kessler::Config c;
  try {
    c = kessler::config_from_toml(text, "fuzz.toml");
  } catch (const kessler::ConfigError&) {
    return 0;
  }
  const std::string once = kessler::config_to_toml(c);
  const std::string twice = kessler::config_to_toml(kessler::config_from_toml(once, "round trip"));
  if (once != twice) __builtin_trap();
  return 0;
}
