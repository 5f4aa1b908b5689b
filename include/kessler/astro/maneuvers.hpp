#pragma once
// Impulsive manoeuvres between circular orbits: Hohmann transfer, simple plane change, Hohmann
// with the plane change split optimally between the two burns, and coplanar phasing.
// References: Vallado, Fundamentals of Astrodynamics and Applications, Algorithms 36-38, 44-45,
// Examples 6-1, 6-4, 6-7, 6-8.

#include "kessler/astro/constants.hpp"

namespace kessler::astro {

[[nodiscard]] double circular_velocity(double r, double mu = MU_EARTH);
[[nodiscard]] double orbital_period(double a, double mu = MU_EARTH);

struct HohmannResult {
  double dv1 = 0.0;         // first burn [km/s]
  double dv2 = 0.0;         // second burn [km/s]
  double dv_total = 0.0;    // [km/s]
  double tof = 0.0;         // half the transfer-orbit period [s]
  double a_transfer = 0.0;  // transfer semi-major axis [km]
};

// Coplanar Hohmann transfer between circular orbits of radii r1, r2 (r2 < r1 allowed).
[[nodiscard]] HohmannResult hohmann(double r1, double r2, double mu = MU_EARTH);

// Delta-v of a pure plane change by dtheta at speed v (both velocities of magnitude v).
[[nodiscard]] double plane_change_dv(double v, double dtheta);

// Delta-v to turn velocity of magnitude v1 into magnitude v2 at an angle dtheta between them
// (law of cosines).
[[nodiscard]] double combined_burn_dv(double v1, double v2, double dtheta);

struct HohmannPlaneChangeResult {
  double dv1 = 0.0;
  double dv2 = 0.0;
  double dv_total = 0.0;
  double tof = 0.0;
  double dtheta1 = 0.0;  // share of the plane change done at the first burn [rad]
  double a_transfer = 0.0;
};

// Hohmann transfer from circular r1 to circular r2 whose planes differ by dtheta in [0, pi];
// dtheta1 minimises dv1 + dv2 (safeguarded Newton on the derivative).
[[nodiscard]] HohmannPlaneChangeResult hohmann_plane_change(double r1, double r2, double dtheta,
                                                            double mu = MU_EARTH);

struct PhasingResult {
  double a = 0.0;            // phasing-orbit semi-major axis [km]
  double period = 0.0;       // phasing-orbit period [s]
  double dv_total = 0.0;     // both burns [km/s]
  double tof = 0.0;          // k phasing periods [s]
  double other_apsis = 0.0;  // radius of the phasing orbit's apsis opposite the burn point [km]
};

// Coplanar phasing on a circular orbit of radius r: the target leads the chaser by `lead` rad
// (in [0, 2 pi)). Catch-up flies a lower, faster orbit for k revolutions
// (T_ph = T (1 - lead / (2 pi k))); fall-back flies a higher one
// (T_ph = T (1 + (2 pi - lead) / (2 pi k))). dv = 2 |v_circ - v_ph(r)|.
[[nodiscard]] PhasingResult phasing(double r, double lead, int k, bool catch_up = true, double mu = MU_EARTH);

}  // namespace kessler::astro
