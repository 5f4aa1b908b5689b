#pragma once
// Progress output on stderr: on a terminal one line redrawn in place; otherwise (a log file, a
// pipe) a full line at most every `interval_s` seconds plus the last one, so unattended logs stay
// small.

#include <chrono>
#include <string>

namespace kessler {

class ProgressLine {
 public:
  explicit ProgressLine(double interval_s = 5.0);
  // Shows `text` (no line break); `last` ends the line and is always written.
  void show(const std::string& text, bool last = false);
  [[nodiscard]] bool terminal() const { return m_tty; }

 private:
  bool m_tty;
  double m_interval;
  bool m_shown = false;
  std::chrono::steady_clock::time_point m_last;
};

}  // namespace kessler
