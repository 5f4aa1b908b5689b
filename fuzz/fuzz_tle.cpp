// libFuzzer target: the TLE reader (docs/reliability.md). Any input either parses or throws
// TleError naming the source and line; nothing else may escape, crash or hang.
#include <cstddef>
#include <cstdint>
#include <string>

#include "kessler/astro/tle.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  for (bool skip : {false, true}) {
    try {
      const auto r = kessler::astro::parse_tle(text, "fuzz.tle", skip);
      for (const auto& t : r.records)
        if (!(t.elements.a > 0.0) || !(t.elements.e >= 0.0 && t.elements.e < 1.0)) __builtin_trap();
    } catch (const kessler::astro::TleError&) {
    }
  }
  return 0;
}
