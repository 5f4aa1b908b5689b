#pragma once
// Lambert's problem by Izzo's method: D. Izzo, "Revisiting Lambert's problem", Celestial
// Mechanics and Dynamical Astronomy 121 (2015) 1-15. Householder iterations on the x variable,
// with the Lagrange, Battin and Lancaster time-of-flight expressions, every multi-revolution
// branch, prograde and retrograde.

#include <string>
#include <vector>

#include "kessler/astro/constants.hpp"
#include "kessler/astro/vec.hpp"

namespace kessler::astro {

struct LambertSolution {
  Vec3 v1;                 // departure velocity [km/s]
  Vec3 v2;                 // arrival velocity [km/s]
  int revs = 0;            // complete revolutions
  std::string branch;      // "single" (revs = 0), "left" or "right" (revs >= 1)
  double x = 0.0;          // Izzo's iteration variable at the solution
  bool converged = false;  // the Householder iteration met its tolerance
  int iterations = 0;
};

// All solutions with up to max_revs complete revolutions that exist for this time of flight:
// the single-revolution one first, then for each revs = 1..N the "left" branch (initial guess
// from the short-period side) and the "right" branch, as in Izzo's reference code (docs/astro.md).
// prograde = true: the transfer moves counter-clockwise about +z (transfer angle measured so).
// Throws std::domain_error for tof <= 0, mu <= 0, zero vectors or r1 parallel to r2 within 1e-12
// (the transfer plane is undefined).
[[nodiscard]] std::vector<LambertSolution> lambert(const Vec3& r1, const Vec3& r2, double tof,
                                                   double mu = MU_EARTH, bool prograde = true,
                                                   int max_revs = 0);

}  // namespace kessler::astro
