#include "kessler/astro/maneuvers.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace kessler::astro {

namespace {
void require_positive(const char* fn, const char* name, double x) {
  if (!(x > 0.0) || !std::isfinite(x))
    throw std::domain_error(std::string(fn) + ": " + name + " must be positive and finite, got " + std::to_string(x));
}
}  // namespace

double circular_velocity(double r, double mu) {
  require_positive("circular_velocity", "r", r);
  return std::sqrt(mu / r);
}

double orbital_period(double a, double mu) {
  require_positive("orbital_period", "a", a);
  return TWO_PI * std::sqrt(a * a * a / mu);
}

HohmannResult hohmann(double r1, double r2, double mu) {
  require_positive("hohmann", "r1", r1);
  require_positive("hohmann", "r2", r2);
  require_positive("hohmann", "mu", mu);
  HohmannResult h;
  h.a_transfer = 0.5 * (r1 + r2);
  const double v1 = std::sqrt(mu / r1), v2 = std::sqrt(mu / r2);
  const double vp = std::sqrt(mu * (2.0 / r1 - 1.0 / h.a_transfer));
  const double va = std::sqrt(mu * (2.0 / r2 - 1.0 / h.a_transfer));
  h.dv1 = std::abs(vp - v1);
  h.dv2 = std::abs(v2 - va);
  h.dv_total = h.dv1 + h.dv2;
  h.tof = PI * std::sqrt(h.a_transfer * h.a_transfer * h.a_transfer / mu);
  return h;
}

double plane_change_dv(double v, double dtheta) {
  if (!(v >= 0.0) || !std::isfinite(v))
    throw std::domain_error("plane_change_dv: v must be >= 0, got " + std::to_string(v));
  return 2.0 * v * std::abs(std::sin(0.5 * dtheta));
}

double combined_burn_dv(double v1, double v2, double dtheta) {
  // sqrt(v1^2 + v2^2 - 2 v1 v2 cos dtheta), written to stay accurate for small dtheta.
  const double s = std::sin(0.5 * dtheta);
  const double d = v1 - v2;
  return std::sqrt(std::max(0.0, d * d + 4.0 * v1 * v2 * s * s));
}

HohmannPlaneChangeResult hohmann_plane_change(double r1, double r2, double dtheta, double mu) {
  require_positive("hohmann_plane_change", "r1", r1);
  require_positive("hohmann_plane_change", "r2", r2);
  require_positive("hohmann_plane_change", "mu", mu);
  if (!(dtheta >= 0.0 && dtheta <= PI))
    throw std::domain_error("hohmann_plane_change: dtheta must be in [0, pi], got " + std::to_string(dtheta));
  HohmannPlaneChangeResult out;
  out.a_transfer = 0.5 * (r1 + r2);
  const double a = out.a_transfer;
  const double v1 = std::sqrt(mu / r1), v2 = std::sqrt(mu / r2);
  const double vp = std::sqrt(mu * (2.0 / r1 - 1.0 / a));  // transfer speed at r1
  const double va = std::sqrt(mu * (2.0 / r2 - 1.0 / a));  // transfer speed at r2
  out.tof = PI * std::sqrt(a * a * a / mu);
  // J(x) = |dv1(x)| + |dv2(theta - x)|; J is convex on [0, theta] and J'(0) <= 0 <= J'(theta),
  // so the root of J' is the minimum. Newton on J', kept inside a shrinking bracket.
  const double A1 = v1 * vp, A2 = va * v2;
  auto dv_at = [](double vx, double vy, double ang) { return combined_burn_dv(vx, vy, ang); };
  double x = 0.0;
  if (dtheta > 0.0) {
    double lo = 0.0, hi = dtheta;
    // Start with most of the turn at the slower of the two burns.
    x = dtheta * va / (vp + va);
    for (int it = 0; it < 40; ++it) {
      const double d1 = dv_at(v1, vp, x), d2 = dv_at(va, v2, dtheta - x);
      const double s1 = std::sin(x), c1 = std::cos(x);
      const double s2 = std::sin(dtheta - x), c2 = std::cos(dtheta - x);
      const double g = (d1 > 0 ? A1 * s1 / d1 : 0.0) - (d2 > 0 ? A2 * s2 / d2 : 0.0);
      if (g < 0) lo = x; else hi = x;
      const double gp = (d1 > 0 ? (A1 * c1 * d1 * d1 - A1 * A1 * s1 * s1) / (d1 * d1 * d1) : 0.0) +
                        (d2 > 0 ? (A2 * c2 * d2 * d2 - A2 * A2 * s2 * s2) / (d2 * d2 * d2) : 0.0);
      double xn = (gp > 0) ? x - g / gp : 0.5 * (lo + hi);
      if (!(xn > lo && xn < hi)) xn = 0.5 * (lo + hi);
      if (std::abs(xn - x) < 1e-15 * (1.0 + dtheta) || hi - lo < 1e-15) { x = xn; break; }
      x = xn;
    }
  }
  // With nearly equal radii the total is concave rather than convex (its minimum is then at an
  // end of the interval), so the ends are compared too.
  auto total = [&](double xx) { return dv_at(v1, vp, xx) + dv_at(va, v2, dtheta - xx); };
  if (total(0.0) < total(x)) x = 0.0;
  if (total(dtheta) < total(x)) x = dtheta;
  out.dtheta1 = x;
  out.dv1 = dv_at(v1, vp, x);
  out.dv2 = dv_at(va, v2, dtheta - x);
  out.dv_total = out.dv1 + out.dv2;
  return out;
}

PhasingResult phasing(double r, double lead, int k, bool catch_up, double mu) {
  require_positive("phasing", "r", r);
  require_positive("phasing", "mu", mu);
  if (k < 1) throw std::domain_error("phasing: k must be >= 1, got " + std::to_string(k));
  if (!(lead >= 0.0 && lead < TWO_PI))
    throw std::domain_error("phasing: lead must be in [0, 2 pi), got " + std::to_string(lead));
  const double T = TWO_PI * std::sqrt(r * r * r / mu);
  PhasingResult out;
  const double kk = static_cast<double>(k);
  out.period = catch_up ? T * (1.0 - lead / (TWO_PI * kk)) : T * (1.0 + (TWO_PI - lead) / (TWO_PI * kk));
  out.a = std::cbrt(mu * (out.period / TWO_PI) * (out.period / TWO_PI));
  out.other_apsis = 2.0 * out.a - r;
  const double vc = std::sqrt(mu / r);
  const double vph = std::sqrt(mu * (2.0 / r - 1.0 / out.a));
  out.dv_total = 2.0 * std::abs(vc - vph);
  out.tof = kk * out.period;
  return out;
}

}  // namespace kessler::astro
