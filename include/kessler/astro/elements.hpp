#pragma once
// Classical orbital elements <-> inertial state vectors.
//
// Conventions (km, s, rad):
//  - a < 0 for hyperbolic orbits; e = 1 exactly (parabolic) has no finite a and is rejected.
//  - Circular orbits (e < ELEMENT_TOL): argp = 0 and nu is the argument of latitude.
//  - Equatorial orbits (i < ELEMENT_TOL or pi - i < ELEMENT_TOL): raan = 0 and argp is the
//    longitude of periapsis measured from the x axis.
//  - Circular equatorial: raan = argp = 0 and nu is the true longitude.

#include "kessler/astro/constants.hpp"
#include "kessler/astro/vec.hpp"

namespace kessler::astro {

inline constexpr double ELEMENT_TOL = 1e-11;

struct Elements {
  double a = 0.0;     // semi-major axis [km] (negative for hyperbolic)
  double e = 0.0;     // eccentricity
  double i = 0.0;     // inclination [rad]
  double raan = 0.0;  // right ascension of the ascending node [rad]
  double argp = 0.0;  // argument of periapsis [rad]
  double nu = 0.0;    // true anomaly [rad]
};

struct State {
  Vec3 r;  // position [km]
  Vec3 v;  // velocity [km/s]
};

// Elements to state. Throws std::domain_error for e < 0, e == 1, a of the wrong sign for e,
// or a true anomaly beyond the asymptote of a hyperbola.
[[nodiscard]] State coe_to_rv(const Elements& el, double mu = MU_EARTH);

// State to elements. Throws std::domain_error for r = 0, or for rectilinear motion (h = 0).
[[nodiscard]] Elements rv_to_coe(const Vec3& r, const Vec3& v, double mu = MU_EARTH);

// Anomaly conversions (elliptic: E; hyperbolic: H).
[[nodiscard]] double mean_to_eccentric(double M, double e);  // solves Kepler's equation, e < 1
[[nodiscard]] double eccentric_to_true(double E, double e);
[[nodiscard]] double true_to_eccentric(double nu, double e);
[[nodiscard]] double mean_to_true(double M, double e);   // e < 1
[[nodiscard]] double true_to_mean(double nu, double e);  // e < 1

// Wraps an angle into [0, 2 pi).
[[nodiscard]] double wrap_two_pi(double x);
// Wraps an angle into [-pi, pi).
[[nodiscard]] double wrap_pi(double x);

}  // namespace kessler::astro
