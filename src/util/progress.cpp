#include "kessler/util/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace kessler {

ProgressLine::ProgressLine(double interval_s) : m_tty(isatty(fileno(stderr)) != 0), m_interval(interval_s) {}

void ProgressLine::show(const std::string& text, bool last) {
  const auto now = std::chrono::steady_clock::now();
  if (m_tty) {
    std::fprintf(stderr, "\r%s%s", text.c_str(), last ? "\n" : "");
    std::fflush(stderr);
    return;
  }
  if (!last && m_shown && std::chrono::duration<double>(now - m_last).count() < m_interval) return;
  m_shown = true;
  m_last = now;
  std::fprintf(stderr, "%s\n", text.c_str());
  std::fflush(stderr);
}

}  // namespace kessler
