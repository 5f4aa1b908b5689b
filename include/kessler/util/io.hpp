#pragma once
// File output that never leaves a half-written file, and the checksum of framed files.

#include <cstddef>
#include <cstdint>
#include <string>

namespace kessler {

// Writes text to path atomically: a temporary file in the same folder (named after the process
// and a counter, so two writers never share one), flushed, then renamed over path. Creates the
// parent folders. On failure the temporary file is removed and path is left as it was.
void write_atomic(const std::string& path, const std::string& text);

// FNV-1a 64-bit hash (Fowler, Noll, Vo); the checksum of policy files and checkpoints.
[[nodiscard]] std::uint64_t fnv1a64(const void* data, std::size_t n, std::uint64_t h = 0xcbf29ce484222325ULL);

}  // namespace kessler
