#pragma once
// Circular planning orbits (MODEL.md section 2): radius a, plane (i, RAAN), argument of latitude
// u(t) = u0 + n t with t in seconds since the scenario epoch.

#include <cmath>

#include "kessler/astro/constants.hpp"
#include "kessler/astro/vec.hpp"

namespace kessler {

using astro::Vec3;

struct CircularOrbit {
  double a = 0.0;     // radius [km]
  double i = 0.0;     // inclination [rad]
  double raan = 0.0;  // [rad]
  double u0 = 0.0;    // argument of latitude at t = 0 [rad]
  double n = 0.0;     // mean motion [rad/s]
  Vec3 p{1, 0, 0};    // unit vector to the ascending node
  Vec3 q{0, 1, 0};    // in-plane unit vector 90 deg ahead of the node
  Vec3 h{0, 0, 1};    // unit orbit normal

  [[nodiscard]] double u_at(double t) const { return u0 + n * t; }
  [[nodiscard]] double speed() const { return n * a; }
  [[nodiscard]] double period() const { return astro::TWO_PI / n; }
  [[nodiscard]] Vec3 direction_at_u(double u) const { return std::cos(u) * p + std::sin(u) * q; }
  [[nodiscard]] Vec3 position(double t) const { return a * direction_at_u(u_at(t)); }
  [[nodiscard]] Vec3 velocity(double t) const {
    const double u = u_at(t);
    return speed() * (-std::sin(u) * p + std::cos(u) * q);
  }
  // Argument of latitude of a direction lying in (or projected onto) this plane.
  [[nodiscard]] double angle_of(const Vec3& d) const { return std::atan2(d.dot(q), d.dot(p)); }
};

[[nodiscard]] inline CircularOrbit make_circular_orbit(double a, double i, double raan, double u0,
                                                       double mu = astro::MU_EARTH) {
  CircularOrbit o;
  o.a = a;
  o.i = i;
  o.raan = raan;
  o.u0 = u0;
  o.n = std::sqrt(mu / (a * a * a));
  const double ci = std::cos(i), si = std::sin(i), cO = std::cos(raan), sO = std::sin(raan);
  o.p = Vec3(cO, sO, 0.0);
  o.q = Vec3(-sO * ci, cO * ci, si);
  o.h = Vec3(sO * si, -cO * si, ci);
  return o;
}

}  // namespace kessler
