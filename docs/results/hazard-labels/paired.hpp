#pragma once
// Shared by the measuring programs partial.cpp, gate.cpp and moves.cpp: one variant's results paired
// with the first variant's over the same cases (common random numbers), as scripts/paired.py pairs
// two evaluations.
#include <algorithm>
#include <cmath>
#include <vector>

namespace kessler::records {

struct Paired {
  double mean = 0.0;  // the variant's mean over the cases
  double diff = 0.0;  // its mean difference to variant 0
  double t = 0.0;     // that difference over its standard error (0 when every difference is equal)
};

// res holds `cases` rows of `variants` results (row-major); variant v paired with variant 0.
inline Paired paired_with_first(const std::vector<double>& res, int variants, int cases, int v) {
  double s = 0, d = 0, d2 = 0;
  for (int c = 0; c < cases; ++c) {
    const double y = res[static_cast<std::size_t>(variants * c + v)];
    const double x = y - res[static_cast<std::size_t>(variants * c)];
    s += y;
    d += x;
    d2 += x * x;
  }
  const double md = d / cases, sd = std::sqrt(std::max(0.0, d2 / cases - md * md));
  return {s / cases, md, sd > 0 ? md / (sd / std::sqrt(cases)) : 0.0};
}

}  // namespace kessler::records
