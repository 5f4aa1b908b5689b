#include "kessler/astro/maneuvers.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace kessler::astro {

namespace {
void require_positive(const char* fn, const char* name, double x) {
  if (!(x > 0.0) || !std::isfinite(x))
    throw std::domain_error(std::string(fn) + ": " + name + " must be positive and finite, got " +
                            std::to_string(x));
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

namespace {
void check_hohmann_plane_change(double r1, double r2, double dtheta, double mu) {
  require_positive("hohmann_plane_change", "r1", r1);
  require_positive("hohmann_plane_change", "r2", r2);
  require_positive("hohmann_plane_change", "mu", mu);
  if (!(dtheta >= 0.0 && dtheta <= PI))
    throw std::domain_error("hohmann_plane_change: dtheta must be in [0, pi], got " + std::to_string(dtheta));
}
}  // namespace

HohmannPlaneChangeResult hohmann_plane_change(double r1, double r2, double dtheta, double mu) {
  check_hohmann_plane_change(r1, r2, dtheta, mu);
  HohmannPlaneChangeResult out;
  out.a_transfer = 0.5 * (r1 + r2);
  const double a = out.a_transfer;
  const double v1 = std::sqrt(mu / r1), v2 = std::sqrt(mu / r2);
  const double vp = std::sqrt(mu * (2.0 / r1 - 1.0 / a));  // transfer speed at r1
  const double va = std::sqrt(mu * (2.0 / r2 - 1.0 / a));  // transfer speed at r2
  out.tof = PI * std::sqrt(a * a * a / mu);
  const double A1 = v1 * vp, A2 = va * v2;
  const double e1 = v1 - vp, e2 = va - v2;
  // Every quantity at a split x comes from one sincos of x/2 and the half-angle of the whole turn
  // (angle subtraction for (theta - x)/2): burn magnitudes in the accurate half-angle form of
  // combined_burn_dv, sin and cos of both angles for J'(x) and J''(x).
  const double sh = std::sin(0.5 * dtheta), ch = std::cos(0.5 * dtheta);
  struct At {
    double d1, d2, g, gp;
  };
  auto at = [&](double x) {
    const double sa = std::sin(0.5 * x), ca = std::cos(0.5 * x);
    const double sb = sh * ca - ch * sa, cb = ch * ca + sh * sa;  // sin, cos of (theta - x) / 2
    const double s1 = 2.0 * sa * ca, c1 = 1.0 - 2.0 * sa * sa;
    const double s2 = 2.0 * sb * cb, c2 = 1.0 - 2.0 * sb * sb;
    At r;
    r.d1 = std::sqrt(std::max(0.0, e1 * e1 + 4.0 * A1 * sa * sa));
    r.d2 = std::sqrt(std::max(0.0, e2 * e2 + 4.0 * A2 * sb * sb));
    r.g = (r.d1 > 0 ? A1 * s1 / r.d1 : 0.0) - (r.d2 > 0 ? A2 * s2 / r.d2 : 0.0);
    r.gp = (r.d1 > 0 ? (A1 * c1 * r.d1 * r.d1 - A1 * A1 * s1 * s1) / (r.d1 * r.d1 * r.d1) : 0.0) +
           (r.d2 > 0 ? (A2 * c2 * r.d2 * r.d2 - A2 * A2 * s2 * s2) / (r.d2 * r.d2 * r.d2) : 0.0);
    return r;
  };
  double x = 0.0;
  At cur = at(0.0);
  if (dtheta > 0.0) {
    // J(x) = |dv1(x)| + |dv2(theta - x)|; J is convex on [0, theta] and J'(0) <= 0 <= J'(theta),
    // so the root of J' is the minimum. Newton on J', kept inside a shrinking bracket, starting
    // with most of the turn at the slower of the two burns.
    double lo = 0.0, hi = dtheta;
    x = dtheta * va / (vp + va);
    for (int it = 0; it < 40; ++it) {
      cur = at(x);
      if (cur.g < 0) lo = x;
      else hi = x;
      // A Newton step this small converges (quadratically) to the round-off floor of J': taken
      // as it is, even when it lands on the bracket's edge (bisecting there only wanders).
      if (cur.gp > 0 && std::abs(cur.g / cur.gp) < 1e-12 * (1.0 + dtheta)) {
        x -= cur.g / cur.gp;
        break;
      }
      double xn = (cur.gp > 0) ? x - cur.g / cur.gp : 0.5 * (lo + hi);
      if (!(xn > lo && xn < hi)) xn = 0.5 * (lo + hi);
      if (hi - lo < 1e-15) {
        x = xn;
        break;
      }
      x = xn;
    }
    cur = at(x);
  }
  // With nearly equal radii the total is concave rather than convex (its minimum is then at an
  // end of the interval), so the ends are compared too.
  const double j0 = std::abs(e1) + std::sqrt(e2 * e2 + 4.0 * A2 * sh * sh);  // x = 0
  const double jt = std::sqrt(e1 * e1 + 4.0 * A1 * sh * sh) + std::abs(e2);  // x = theta
  double d1 = cur.d1, d2 = cur.d2;
  if (j0 < d1 + d2) {
    x = 0.0;
    d1 = std::abs(e1);
    d2 = std::sqrt(e2 * e2 + 4.0 * A2 * sh * sh);
  }
  if (jt < d1 + d2) {
    x = dtheta;
    d1 = std::sqrt(e1 * e1 + 4.0 * A1 * sh * sh);
    d2 = std::abs(e2);
  }
  out.dtheta1 = x;
  out.dv1 = d1;
  out.dv2 = d2;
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
