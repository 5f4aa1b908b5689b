#include "kessler/astro/elements.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace kessler::astro {

namespace {
[[noreturn]] void fail(const char* fn, const std::string& what) {
  throw std::domain_error(std::string(fn) + ": " + what);
}
}  // namespace

namespace {
// fmod(x, 2pi). fmod is exact: x - q 2pi with q = trunc(x / 2pi) is representable, so one fused
// multiply-add with that q returns it exactly. A q off by one from the rounded division gives a
// remainder outside [0, 2pi) (x > 0) or (-2pi, 0] (x < 0), left to fmod, as are zeros (whose
// sign fmod keeps) and huge x.
inline double remainder_two_pi(double x) {
  if (x != 0.0 && std::abs(x) < 1e15) {
    const double y = std::fma(-std::trunc(x / TWO_PI), TWO_PI, x);
    if (x > 0.0 ? (y >= 0.0 && y < TWO_PI) : (y <= 0.0 && y > -TWO_PI)) return y;
  }
  return std::fmod(x, TWO_PI);
}
}  // namespace

double wrap_two_pi(double x) {
  double y = remainder_two_pi(x);
  if (y < 0.0) y += TWO_PI;
  if (y >= TWO_PI) y = 0.0;  // fmod of -tiny + 2pi can round up to 2pi
  return y;
}

double wrap_pi(double x) {
  double y = wrap_two_pi(x + PI) - PI;
  return y;
}

State coe_to_rv(const Elements& el, double mu) {
  if (!(mu > 0.0)) fail("coe_to_rv", "mu must be positive, got " + std::to_string(mu));
  if (!(el.e >= 0.0)) fail("coe_to_rv", "eccentricity must be >= 0, got " + std::to_string(el.e));
  if (el.e == 1.0) fail("coe_to_rv", "parabolic orbit (e = 1) has no finite semi-major axis");
  if (el.e < 1.0 && !(el.a > 0.0))
    fail("coe_to_rv", "elliptic orbit needs a > 0, got a = " + std::to_string(el.a));
  if (el.e > 1.0 && !(el.a < 0.0))
    fail("coe_to_rv", "hyperbolic orbit needs a < 0, got a = " + std::to_string(el.a));
  const double p = el.a * (1.0 - el.e * el.e);
  const double cnu = std::cos(el.nu), snu = std::sin(el.nu);
  const double denom = 1.0 + el.e * cnu;
  if (!(denom > 0.0))
    fail("coe_to_rv", "true anomaly " + std::to_string(el.nu) + " rad is beyond the asymptote");
  const double rmag = p / denom;
  const double sp = std::sqrt(mu / p);
  // Perifocal frame, then rotate by R3(-raan) R1(-i) R3(-argp).
  const double xp = rmag * cnu, yp = rmag * snu;
  const double vxp = -sp * snu, vyp = sp * (el.e + cnu);
  const double cO = std::cos(el.raan), sO = std::sin(el.raan);
  const double ci = std::cos(el.i), si = std::sin(el.i);
  const double cw = std::cos(el.argp), sw = std::sin(el.argp);
  const double m11 = cO * cw - sO * sw * ci, m12 = -cO * sw - sO * cw * ci;
  const double m21 = sO * cw + cO * sw * ci, m22 = -sO * sw + cO * cw * ci;
  const double m31 = sw * si, m32 = cw * si;
  State s;
  s.r = Vec3(m11 * xp + m12 * yp, m21 * xp + m22 * yp, m31 * xp + m32 * yp);
  s.v = Vec3(m11 * vxp + m12 * vyp, m21 * vxp + m22 * vyp, m31 * vxp + m32 * vyp);
  return s;
}

Elements rv_to_coe(const Vec3& r, const Vec3& v, double mu) {
  if (!(mu > 0.0)) fail("rv_to_coe", "mu must be positive, got " + std::to_string(mu));
  const double rmag = r.norm();
  if (!(rmag > 0.0)) fail("rv_to_coe", "position vector is zero");
  const Vec3 h = r.cross(v);
  const double hmag = h.norm();
  if (!(hmag > 1e-12 * rmag * v.norm()) || hmag == 0.0)
    fail("rv_to_coe", "rectilinear motion (angular momentum " + std::to_string(hmag) + ")");
  const double v2 = v.squaredNorm();
  const Vec3 evec = ((v2 - mu / rmag) * r - r.dot(v) * v) / mu;
  Elements el;
  el.e = evec.norm();
  const double energy = 0.5 * v2 - mu / rmag;
  if (std::abs(el.e - 1.0) < 1e-14)
    fail("rv_to_coe", "parabolic orbit (e = 1) has no finite semi-major axis");
  el.a = -mu / (2.0 * energy);
  el.i = std::acos(std::clamp(h.z() / hmag, -1.0, 1.0));
  const Vec3 n(-h.y(), h.x(), 0.0);  // z x h
  const double nmag = n.norm();
  const bool equatorial = nmag < ELEMENT_TOL * hmag;
  const bool circular = el.e < ELEMENT_TOL;
  if (!equatorial) {
    el.raan = wrap_two_pi(std::atan2(n.y(), n.x()));
  } else {
    el.raan = 0.0;
  }
  if (!circular) {
    if (!equatorial) {
      // argp: angle from node to eccentricity vector, in the orbit plane.
      const double cosw = n.dot(evec) / (nmag * el.e);
      const double sinw = h.dot(n.cross(evec)) / (hmag * nmag * el.e);
      el.argp = wrap_two_pi(std::atan2(sinw, cosw));
    } else {
      // longitude of periapsis, measured in the direction of motion
      double w = std::atan2(evec.y(), evec.x());
      if (h.z() < 0.0) w = -w;
      el.argp = wrap_two_pi(w);
    }
    const double cosnu = evec.dot(r) / (el.e * rmag);
    const double sinnu = h.dot(evec.cross(r)) / (hmag * el.e * rmag);
    el.nu = wrap_two_pi(std::atan2(sinnu, cosnu));
  } else {
    el.argp = 0.0;
    if (!equatorial) {
      // argument of latitude
      const double cosu = n.dot(r) / (nmag * rmag);
      const double sinu = h.dot(n.cross(r)) / (hmag * nmag * rmag);
      el.nu = wrap_two_pi(std::atan2(sinu, cosu));
    } else {
      // true longitude
      double l = std::atan2(r.y(), r.x());
      if (h.z() < 0.0) l = -l;
      el.nu = wrap_two_pi(l);
    }
  }
  return el;
}

double mean_to_eccentric(double M, double e) {
  if (!(e >= 0.0 && e < 1.0)) fail("mean_to_eccentric", "needs 0 <= e < 1, got " + std::to_string(e));
  const double Mw = wrap_pi(M);
  double E = (e < 0.8) ? Mw : (Mw >= 0 ? PI : -PI);
  for (int it = 0; it < 50; ++it) {
    const double f = E - e * std::sin(E) - Mw;
    const double fp = 1.0 - e * std::cos(E);
    const double d = f / fp;
    E -= d;
    if (std::abs(d) < 1e-15) break;
  }
  return E + (M - Mw);
}

double eccentric_to_true(double E, double e) {
  return 2.0 * std::atan2(std::sqrt(1.0 + e) * std::sin(0.5 * E), std::sqrt(1.0 - e) * std::cos(0.5 * E));
}

double true_to_eccentric(double nu, double e) {
  return 2.0 * std::atan2(std::sqrt(1.0 - e) * std::sin(0.5 * nu), std::sqrt(1.0 + e) * std::cos(0.5 * nu));
}

double mean_to_true(double M, double e) { return wrap_two_pi(eccentric_to_true(mean_to_eccentric(M, e), e)); }

double true_to_mean(double nu, double e) {
  if (!(e >= 0.0 && e < 1.0)) fail("true_to_mean", "needs 0 <= e < 1, got " + std::to_string(e));
  const double E = true_to_eccentric(nu, e);
  return wrap_two_pi(E - e * std::sin(E));
}

}  // namespace kessler::astro
