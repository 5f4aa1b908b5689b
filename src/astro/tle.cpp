#include "kessler/astro/tle.hpp"

#include <fmt/core.h>

#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>

namespace kessler::astro {

TleError::TleError(const std::string& source, int line, const std::string& reason)
    : std::runtime_error(source + ":" + std::to_string(line) + ": " + reason),
      m_source(source),
      m_line(line) {}

int tle_checksum(const std::string& line) {
  int sum = 0;
  for (size_t k = 0; k < 68 && k < line.size(); ++k) {
    const char ch = line[k];
    if (ch >= '0' && ch <= '9') sum += ch - '0';
    else if (ch == '-') sum += 1;
  }
  return sum % 10;
}

double julian_date(int year, int month, int day, int hour, int minute, double second) {
  return 367.0 * year - std::floor(7.0 * (year + std::floor((month + 9) / 12.0)) * 0.25) +
         std::floor(275.0 * month / 9.0) + day + 1721013.5 + ((second / 60.0 + minute) / 60.0 + hour) / 24.0;
}

std::string jd_to_iso(double jd) {
  // Fliegel-Van Flandern inverse, then the time of day rounded to the millisecond.
  double jd_shift = jd + 0.5;
  double z = std::floor(jd_shift);
  double frac = jd_shift - z;
  long long ms = std::llround(frac * 86400000.0);
  if (ms >= 86400000LL) {
    ms -= 86400000LL;
    z += 1.0;
  }
  long long l = static_cast<long long>(z) + 68569;
  const long long n = 4 * l / 146097;
  l = l - (146097 * n + 3) / 4;
  const long long i = 4000 * (l + 1) / 1461001;
  l = l - 1461 * i / 4 + 31;
  const long long j = 80 * l / 2447;
  const long long day = l - 2447 * j / 80;
  l = j / 11;
  const long long month = j + 2 - 12 * l;
  const long long year = 100 * (n - 49) + i + l;
  const long long hh = ms / 3600000, mm = (ms / 60000) % 60, ss = (ms / 1000) % 60, mss = ms % 1000;
  return fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}.{:03d}Z", year, month, day, hh, mm, ss, mss);
}

namespace {

std::string trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

struct FieldReader {
  const std::string& src;
  int line;
  const std::string& text;

  std::string field(size_t col0, size_t len) const { return text.substr(col0, len); }

  double number(size_t col0, size_t len, const char* what) const {
    const std::string f = trim(field(col0, len));
    if (f.empty()) throw TleError(src, line, std::string("empty field: ") + what);
    for (char ch : f)
      if (!(std::isdigit(static_cast<unsigned char>(ch)) || ch == '.' || ch == '-' || ch == '+'))
        throw TleError(src, line, std::string("non-numeric ") + what + " '" + f + "'");
    try {
      size_t pos = 0;
      const double v = std::stod(f, &pos);
      if (pos != f.size()) throw std::invalid_argument("trailing");
      return v;
    } catch (const std::exception&) {
      throw TleError(src, line, std::string("bad number for ") + what + " '" + f + "'");
    }
  }

  // Implied-decimal-point fields with exponent, e.g. " 28529-4" = 0.28529e-4.
  double implied_exp(size_t col0, size_t len, const char* what) const {
    std::string f = trim(field(col0, len));
    if (f.empty()) return 0.0;
    double sign = 1.0;
    if (f[0] == '-' || f[0] == '+') {
      if (f[0] == '-') sign = -1.0;
      f = f.substr(1);
    }
    const size_t ep = f.find_last_of("+-");
    if (ep == std::string::npos || ep == 0)
      throw TleError(src, line, std::string("bad exponent field ") + what + " '" + f + "'");
    const std::string mant = f.substr(0, ep), ex = f.substr(ep);
    if (ex.size() < 2)
      throw TleError(src, line,
                     std::string("bad exponent field ") + what + " '" + f + "' (no exponent digit)");
    for (char ch : mant)
      if (!std::isdigit(static_cast<unsigned char>(ch)))
        throw TleError(src, line, std::string("bad ") + what + " '" + f + "'");
    for (size_t k = 1; k < ex.size(); ++k)
      if (!std::isdigit(static_cast<unsigned char>(ex[k])))
        throw TleError(src, line, std::string("bad ") + what + " '" + f + "'");
    return sign * std::stod("0." + mant) * std::pow(10.0, std::stod(ex));
  }
};

void check_line(const std::string& src, int lineno, const std::string& l, char expected) {
  if (l.size() < 69)
    throw TleError(src, lineno, "truncated line: " + std::to_string(l.size()) + " characters, 69 expected");
  if (l[0] != expected || l[1] != ' ') {
    if (l[0] == (expected == '1' ? '2' : '1'))
      throw TleError(
          src, lineno,
          std::string("line ") + l[0] + " found where line " + expected + " was expected (line order)");
    throw TleError(src, lineno, std::string("line ") + expected + " must begin with '" + expected + " '");
  }
  if (!std::isdigit(static_cast<unsigned char>(l[68])))
    throw TleError(src, lineno, "checksum column 69 is not a digit");
  const int want = l[68] - '0';
  const int got = tle_checksum(l);
  if (want != got)
    throw TleError(
        src, lineno,
        "checksum mismatch: line says " + std::to_string(want) + ", computed " + std::to_string(got));
}

Tle parse_record(const std::string& src, const std::string& name, const std::string& l1, int n1,
                 const std::string& l2, int n2, double mu) {
  check_line(src, n1, l1, '1');
  check_line(src, n2, l2, '2');
  Tle t;
  t.line_number = n1;
  FieldReader f1{src, n1, l1}, f2{src, n2, l2};
  const int id1 = static_cast<int>(f1.number(2, 5, "satellite number"));
  const int id2 = static_cast<int>(f2.number(2, 5, "satellite number"));
  if (id1 != id2)
    throw TleError(
        src, n2, "satellite number " + std::to_string(id2) + " differs from line 1's " + std::to_string(id1));
  t.norad_id = id1;
  t.name = name.empty() ? "NORAD " + std::to_string(id1) : name;
  t.intl_designator = trim(f1.field(9, 8));
  // Epoch YYDDD.DDDDDDDD in columns 19-32.
  const std::string ep = f1.field(18, 14);
  bool ok = ep.size() == 14 && ep[5] == '.';
  for (size_t k = 0; ok && k < 14; ++k)
    if (k != 5 && !std::isdigit(static_cast<unsigned char>(ep[k])) && !(k > 5 && ep[k] == ' ')) ok = false;
  for (size_t k = 0; ok && k < 5; ++k)
    if (!std::isdigit(static_cast<unsigned char>(ep[k]))) ok = false;
  if (!ok) throw TleError(src, n1, "unknown epoch format '" + ep + "' (expected YYDDD.DDDDDDDD)");
  const int yy = std::stoi(ep.substr(0, 2));
  const double doy = std::stod(trim(ep.substr(2)));
  const int year = yy < 57 ? 2000 + yy : 1900 + yy;
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  if (!(doy >= 1.0 && doy < (leap ? 367.0 : 366.0)))
    throw TleError(src, n1, "epoch day of year " + trim(ep.substr(2)) + " out of range");
  t.epoch_jd = julian_date(year, 1, 1, 0, 0, 0.0) + (doy - 1.0);
  t.epoch_iso = jd_to_iso(t.epoch_jd);
  t.bstar = f1.implied_exp(53, 8, "B*");

  auto& el = t.elements;
  const double inc = f2.number(8, 8, "inclination");
  const double raan = f2.number(17, 8, "RAAN");
  const std::string ecc = f2.field(26, 7);
  for (char ch : ecc)
    if (!std::isdigit(static_cast<unsigned char>(ch)))
      throw TleError(src, n2, "eccentricity '" + ecc + "' must be 7 digits");
  const double argp = f2.number(34, 8, "argument of perigee");
  const double ma = f2.number(43, 8, "mean anomaly");
  const double mm = f2.number(52, 11, "mean motion");
  if (!(inc >= 0.0 && inc <= 180.0))
    throw TleError(src, n2, "inclination " + std::to_string(inc) + " deg outside [0, 180]");
  if (!(raan >= 0.0 && raan < 360.0))
    throw TleError(src, n2, "RAAN " + std::to_string(raan) + " deg outside [0, 360)");
  if (!(argp >= 0.0 && argp < 360.0))
    throw TleError(src, n2, "argument of perigee " + std::to_string(argp) + " deg outside [0, 360)");
  if (!(ma >= 0.0 && ma < 360.0))
    throw TleError(src, n2, "mean anomaly " + std::to_string(ma) + " deg outside [0, 360)");
  if (!(mm > 0.0 && mm < 20.0))
    throw TleError(src, n2, "mean motion " + std::to_string(mm) + " rev/day outside (0, 20)");
  el.e = std::stod("0." + ecc);
  el.i = inc * DEG;
  el.raan = raan * DEG;
  el.argp = argp * DEG;
  el.mean_anomaly = ma * DEG;
  el.mean_motion = mm * TWO_PI / SECONDS_PER_DAY;
  el.a = std::cbrt(mu / (el.mean_motion * el.mean_motion));
  const double perigee_km = el.a * (1.0 - el.e) - R_EARTH;
  if (!(perigee_km > 0.0))
    throw TleError(src, n2,
                   "perigee " + std::to_string(perigee_km) + " km below the Earth's surface (mean motion " +
                       std::to_string(mm) + " rev/day, eccentricity " + std::to_string(el.e) + ")");
  return t;
}

}  // namespace

TleLoadResult parse_tle(const std::string& text, const std::string& source, bool skip_invalid, double mu) {
  std::vector<std::pair<int, std::string>> lines;
  {
    std::istringstream in(text);
    std::string l;
    int n = 0;
    while (std::getline(in, l)) {
      ++n;
      if (!l.empty() && l.back() == '\r') l.pop_back();
      if (trim(l).empty()) continue;
      lines.emplace_back(n, l);
    }
  }
  TleLoadResult out;
  size_t k = 0;
  while (k < lines.size()) {
    const size_t start = k;
    std::string name;
    try {
      const auto& [n0, l0] = lines[k];
      const bool looks_data = l0.size() >= 2 && (l0[0] == '1' || l0[0] == '2') && l0[1] == ' ';
      if (!looks_data) {
        name = trim(l0);
        if (name.size() > 2 && name[0] == '0' && name[1] == ' ')
          name = trim(name.substr(2));  // "0 NAME" form
        ++k;
      }
      if (k >= lines.size()) throw TleError(source, lines[start].first, "record ends after its name line");
      if (k + 1 >= lines.size()) throw TleError(source, lines[k].first, "record has line 1 but no line 2");
      const auto& [n1, l1] = lines[k];
      const auto& [n2, l2] = lines[k + 1];
      k += 2;
      out.records.push_back(parse_record(source, name, l1, n1, l2, n2, mu));
    } catch (const TleError& e) {
      if (!skip_invalid) throw;
      out.skipped += 1;
      out.errors.emplace_back(e.what());
      // Resynchronise: skip to the next line that could start a record (a name or a line 1).
      k = std::max(k, start + 1);
      while (k < lines.size() && lines[k].second.size() >= 2 && lines[k].second[0] == '2' &&
             lines[k].second[1] == ' ')
        ++k;
    }
  }
  return out;
}

TleLoadResult load_tle(const std::string& path, bool skip_invalid, double mu) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("load_tle: cannot open '" + path + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_tle(ss.str(), path, skip_invalid, mu);
}

}  // namespace kessler::astro
