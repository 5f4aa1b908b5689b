#pragma once
// Exact two-body propagation by universal variables (Vallado, Algorithm 8 "KEPLER";
// Curtis, Algorithm 3.4). Valid for elliptic, near-parabolic and hyperbolic orbits, forward and
// backward in time.

#include "kessler/astro/elements.hpp"

namespace kessler::astro {

struct PropagateResult {
  Vec3 r;              // position at t0 + dt [km]
  Vec3 v;              // velocity at t0 + dt [km/s]
  int iterations = 0;  // Newton iterations used on the universal anomaly
  bool converged = false;
};

// Stumpff functions c2(psi), c3(psi).
void stumpff(double psi, double& c2, double& c3);

// Throws std::domain_error for r0 = 0 or a non-finite dt. Non-convergence (only for extreme
// inputs) is reported in the result rather than thrown.
[[nodiscard]] PropagateResult propagate(const Vec3& r0, const Vec3& v0, double dt, double mu = MU_EARTH);

}  // namespace kessler::astro
