#include "kessler/util/io.hpp"

#include <fcntl.h>
#include <stdio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace kessler {

namespace {
namespace fs = std::filesystem;

std::string unique_suffix() {
  static std::atomic<unsigned> counter{0};
  std::string s(".");
  s.append(std::to_string(::getpid())).append(".").append(std::to_string(counter.fetch_add(1)));
  return s;
}

// Writes all of text to fd; false on an error.
bool write_all(int fd, const std::string& text) {
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  return true;
}

std::string errno_text() { return std::error_code(errno, std::generic_category()).message(); }

// Whether the process of this id (decimal digits) still runs: this process too.
bool process_runs(const std::string& pid) { return fs::exists("/proc/" + pid); }

// Removes the temporary names "<name>.<pid>.<counter>.tmp" in dir that a writer of the same file
// left when it was killed between giving its data a name and the rename, where that process no
// longer runs (the test OutputSet uses for its staging folders).
void remove_stale_names(const fs::path& dir, const std::string& name) {
  const std::string prefix = name + ".", suffix = ".tmp";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.size() <= prefix.size() + suffix.size() || n.rfind(prefix, 0) != 0 ||
        n.compare(n.size() - suffix.size(), suffix.size(), suffix) != 0)
      continue;
    const std::string mid = n.substr(prefix.size(), n.size() - prefix.size() - suffix.size());
    const std::size_t dot = mid.find('.');
    const std::string pid = mid.substr(0, dot), count = dot == std::string::npos ? "" : mid.substr(dot + 1);
    if (pid.empty() || count.empty() || (pid + count).find_first_not_of("0123456789") != std::string::npos)
      continue;
    if (process_runs(pid)) continue;  // another thread of this process may be writing
    fs::remove(e.path(), ec);
  }
}
}  // namespace

void write_atomic(const std::string& path, const std::string& text) {
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  if (p.has_parent_path()) fs::create_directories(dir);
  const fs::path tmp = p.string() + unique_suffix() + ".tmp";
  // an unnamed file first: nothing is left behind if the process dies while writing it
  int fd = ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0644);
  const bool unnamed = fd >= 0;
  if (!unnamed) fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot write '" + tmp.string() + "': " + errno_text());
  auto fail = [&](const std::string& why) {
    const std::string e = errno_text();
    if (fd >= 0) ::close(fd);
    std::error_code ec;
    fs::remove(tmp, ec);
    throw std::runtime_error(why + ": " + e);
  };
  if (!write_all(fd, text)) fail("write failed for '" + p.string() + "'");
  if (unnamed) {
    // write errors the file system defers to close must show before the file replaces the old one
    if (::fdatasync(fd) != 0) fail("write failed for '" + p.string() + "'");
    // give it a name for the instant before the rename: the two calls follow each other directly
    // (the file is closed after the rename), so a kill can leave the name only between them
    const std::string self = "/proc/self/fd/" + std::to_string(fd);
    if (::linkat(AT_FDCWD, self.c_str(), AT_FDCWD, tmp.c_str(), AT_SYMLINK_FOLLOW) != 0)
      fail("cannot link '" + tmp.string() + "'");
    if (::rename(tmp.c_str(), p.c_str()) != 0)
      fail("cannot rename '" + tmp.string() + "' to '" + p.string() + "'");
    if (::close(fd) != 0) {
      fd = -1;
      fail("write failed for '" + p.string() + "'");
    }
    remove_stale_names(dir, p.filename().string());
    return;
  }
  if (::close(fd) != 0) {
    fd = -1;
    fail("write failed for '" + p.string() + "'");
  }
  fd = -1;
  if (::rename(tmp.c_str(), p.c_str()) != 0)
    fail("cannot rename '" + tmp.string() + "' to '" + p.string() + "'");
  remove_stale_names(dir, p.filename().string());
}

void check_writable_folder(const std::string& dir, bool unnamed_first) {
  if (unnamed_first) {
    const int fd = ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0644);
    if (fd >= 0) {
      ::close(fd);
      return;
    }
    if (errno != EOPNOTSUPP && errno != EISDIR && errno != EINVAL)
      throw std::runtime_error("cannot write in '" + dir + "': " + errno_text());
  }
  const fs::path probe = fs::path(dir) / (".write-test" + unique_suffix() + ".tmp");
  const int named = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (named < 0) throw std::runtime_error("cannot write '" + probe.string() + "': " + errno_text());
  ::close(named);
  std::error_code ec;
  fs::remove(probe, ec);
}

OutputSet::OutputSet(std::string dir, std::function<bool(const std::string&)> is_result)
    : m_dir(std::move(dir)), m_is_result(std::move(is_result)) {}

void OutputSet::add(const std::string& name, std::string text) {
  m_files.emplace_back(name, std::move(text));
}

void OutputSet::commit() {
  fs::path dir = fs::path(m_dir).lexically_normal();
  if (dir.filename().empty()) dir = dir.parent_path();  // a trailing slash
  const fs::path parent = dir.has_parent_path() ? dir.parent_path() : fs::path(".");
  const std::string base = dir.filename().string();
  fs::create_directories(parent);
  // staging folders of processes that no longer run
  const std::string prefix = "." + base + ".staging-";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(parent, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) != 0) continue;
    const std::string pid = n.substr(prefix.size());
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    if (!process_runs(pid) || std::stol(pid) == ::getpid()) fs::remove_all(e.path(), ec);
  }
  const fs::path staging = parent / (prefix + std::to_string(::getpid()));
  fs::remove_all(staging, ec);
  fs::create_directory(staging);
  try {
    for (const auto& [name, text] : m_files) write_atomic((staging / name).string(), text);
    const bool exists = fs::is_directory(dir);
    if (exists)
      for (const auto& e : fs::directory_iterator(dir)) {
        const std::string n = e.path().filename().string();
        if (m_is_result(n)) continue;
        if (std::any_of(m_files.begin(), m_files.end(), [&](const auto& f) { return f.first == n; }))
          continue;
        fs::copy(e.path(), staging / n, fs::copy_options::recursive | fs::copy_options::copy_symlinks);
      }
    if (!exists) {
      if (::rename(staging.c_str(), dir.c_str()) != 0)
        throw std::runtime_error("cannot rename '" + staging.string() + "' to '" + dir.string() +
                                 "': " + errno_text());
      return;
    }
    if (::renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, dir.c_str(), RENAME_EXCHANGE) != 0)
      throw std::runtime_error("cannot exchange '" + staging.string() + "' with '" + dir.string() +
                               "': " + errno_text());
  } catch (...) {
    fs::remove_all(staging, ec);
    throw;
  }
  fs::remove_all(staging, ec);  // now the old set
}

std::uint64_t fnv1a64(const void* data, std::size_t n, std::uint64_t h) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t k = 0; k < n; ++k) {
    h ^= p[k];
    h *= 0x100000001b3ULL;
  }
  return h;
}

}  // namespace kessler
