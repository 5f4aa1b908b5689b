#pragma once
// Two-line element sets: CelesTrak 3-line files (name line, line 1, line 2) and bare 2-line
// files, LF or CRLF. Format: https://celestrak.org/columns/v04n03/ (Kelso, "Frequently asked
// questions: two-line element set format").
//
// The elements are SGP4 mean elements; Kessler uses them as osculating two-body elements at the
// TLE epoch (docs/astro.md states the approximation).

#include <stdexcept>
#include <string>
#include <vector>

#include "kessler/astro/elements.hpp"

namespace kessler::astro {

struct MeanElements {
  double a = 0.0;  // from the mean motion, a = (mu / n^2)^(1/3) [km]
  double e = 0.0;
  double i = 0.0;             // [rad]
  double raan = 0.0;          // [rad]
  double argp = 0.0;          // [rad]
  double mean_anomaly = 0.0;  // [rad]
  double mean_motion = 0.0;   // [rad/s]
};

struct Tle {
  std::string name;  // name line (trimmed), or "NORAD <id>" for 2-line files
  int norad_id = 0;
  std::string intl_designator;
  double epoch_jd = 0.0;  // Julian date (UTC) of the epoch
  std::string epoch_iso;  // e.g. 2021-10-02T05:15:46.610Z
  double bstar = 0.0;
  MeanElements elements;
  int line_number = 0;  // 1-based line of line 1 in the source
};

// A bad record: the message names the source, the line and the reason.
class TleError : public std::runtime_error {
 public:
  TleError(const std::string& source, int line, const std::string& reason);
  [[nodiscard]] int line() const { return m_line; }
  [[nodiscard]] const std::string& source() const { return m_source; }

 private:
  std::string m_source;
  int m_line;
};

struct TleLoadResult {
  std::vector<Tle> records;
  int skipped = 0;                  // bad records skipped (skip_invalid only)
  std::vector<std::string> errors;  // their messages
};

// Parses text. `source` names it in error messages (a path, or "<string>").
[[nodiscard]] TleLoadResult parse_tle(const std::string& text, const std::string& source = "<string>",
                                      bool skip_invalid = false, double mu = MU_EARTH);
// Reads a file; a missing file throws std::runtime_error naming the path.
[[nodiscard]] TleLoadResult load_tle(const std::string& path, bool skip_invalid = false,
                                     double mu = MU_EARTH);

// TLE line checksum: sum of digits plus one per '-' over columns 1-68, modulo 10.
[[nodiscard]] int tle_checksum(const std::string& line);

// Julian date of a Gregorian calendar date and time (UTC), Vallado Algorithm 14.
[[nodiscard]] double julian_date(int year, int month, int day, int hour, int minute, double second);
// ISO 8601 UTC text for a Julian date, millisecond resolution.
[[nodiscard]] std::string jd_to_iso(double jd);

}  // namespace kessler::astro
