#pragma once
// File output that never leaves a half-written file, and the checksum of framed files.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace kessler {

// Writes text to path atomically: an unnamed temporary file in the same folder (O_TMPFILE, so a
// killed process leaves nothing behind; where the file system lacks it, a temporary named after
// the process and a counter), its data synced, given a unique temporary name and renamed over
// path by the next system call (a kill can leave the name only between those two calls: the next
// write of the same path removes such a name once its process no longer runs).
// Creates the parent folders. On failure path is left as it was.
void write_atomic(const std::string& path, const std::string& text);

// Throws std::runtime_error naming dir and the reason when a file cannot be created in the folder
// dir. It creates an unnamed file (O_TMPFILE) and closes it, so a kill at any moment leaves
// nothing behind; where the file system lacks O_TMPFILE it writes and removes a file named after
// the process (write_atomic's temporary names). unnamed_first = false takes that named probe
// alone (the tests exercise the fallback with it).
void check_writable_folder(const std::string& dir, bool unnamed_first = true);

// A set of result files that replaces the results of a folder as a whole: the files are written
// into a hidden sibling folder (`.NAME.staging-PID`) which is then exchanged with the folder in
// one rename (Linux renameat2 RENAME_EXCHANGE), so a reader sees the old complete set or the new
// one, never a mixture. Entries of the folder that are not results (`is_result` false) are
// carried over; old results the new set does not name are dropped with the old folder. Staging
// folders left by killed processes are removed when the next set for the folder is committed.
class OutputSet {
 public:
  OutputSet(std::string dir, std::function<bool(const std::string& name)> is_result);
  void add(const std::string& name, std::string text);
  // Writes the set and swaps it in; throws std::runtime_error (the folder unchanged) on failure.
  void commit();

 private:
  std::string m_dir;
  std::function<bool(const std::string&)> m_is_result;
  std::vector<std::pair<std::string, std::string>> m_files;
};

// FNV-1a 64-bit hash (Fowler, Noll, Vo); the checksum of policy files and checkpoints.
[[nodiscard]] std::uint64_t fnv1a64(const void* data, std::size_t n, std::uint64_t h = 0xcbf29ce484222325ULL);

}  // namespace kessler
