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

// Repeated propagation of one elliptic orbit from (r0, v0): the quantities that do not depend on
// dt are computed once, and each call solves Kepler's equation in the difference form
//   n dt = dE - (1 - r0/a) sin dE + (r0.v0 / sqrt(mu a)) (1 - cos dE)
// by Newton's method (stopping once a step is small enough that the next would be below 2e-17,
// and sin, cos of the last iterate follow by a second-order Taylor step), then applies the f and
// g functions in dE (Vallado, "Fundamentals of
// Astrodynamics and Applications", 4th ed., section 2.3; Battin, "An Introduction to the
// Mathematics and Methods of Astrodynamics", section 4.6). About five times cheaper than
// propagate() for the many samples of one arc. Orbits that are not elliptic fall back to
// propagate().
class KeplerArc {
 public:
  // Warm start: the previous call's solution, so the next one starts from its first-order
  // extrapolation (dE/dM = a / r) and usually needs a single Newton step.
  struct Warm {
    double M = 0.0, x = 0.0, dxdM = 0.0;
    double s = 0.0, c = 1.0;  // sin x, cos x
    int chain = 0;            // angle additions since the last fresh sin, cos
    bool set = false;
  };
  KeplerArc(const Vec3& r0, const Vec3& v0, double mu = MU_EARTH);
  // State at t0 + dt (warm started when `warm` is given; it then receives this call's solution).
  [[nodiscard]] PropagateResult at(double dt, Warm* warm = nullptr) const;
  // The position alone (cheaper).
  [[nodiscard]] Vec3 position(double dt, Warm* warm = nullptr) const;
  [[nodiscard]] bool elliptic() const { return m_elliptic; }
  // Largest speed on the orbit (at periapsis) [km/s]; infinite when not elliptic.
  [[nodiscard]] double max_speed() const;
  // Time after t0 at which the position vector has turned by `angle` in [0, 2 pi) in the direction
  // of motion (Kepler's equation from the true-anomaly change); elliptic orbits only.
  [[nodiscard]] double time_to_angle(double angle) const;

 private:
  // Eccentric-anomaly change at t0 + dt (dt reduced to t in [0, period)) with its sine and cosine.
  double solve(double dt, Warm* warm, double& t, double& s, double& c, bool& converged) const;

  Vec3 m_r0, m_v0;
  double m_mu, m_r0n, m_a = 0, m_n = 0, m_period = 0, m_A = 0, m_B = 0, m_e = 0, m_sqrt_mu_a = 0;
  double m_a_r0 = 0, m_inv_n = 0, m_newton_tol = 1e-9;
  bool m_elliptic = false;
};

// Two-body motion near t0 as a Taylor polynomial in tau = t - t0, its coefficients from the
// recurrences of the Taylor-series method (x'' = -mu x s^(-3/2), s = x.x; the power of s by the
// rule s w' = alpha s' w; Jorba and Zou, "A software package for the numerical integration of
// ODEs by means of high-order Taylor methods", Experimental Mathematics 14, 2005). One position is
// a Horner evaluation (no Kepler solve); for |tau| <= reach() the truncation error is below 1e-13
// of the radius.
class TaylorArc {
 public:
  static constexpr int ORDER = 8;
  TaylorArc(const Vec3& r0, const Vec3& v0, double mu = MU_EARTH);
  [[nodiscard]] Vec3 position(double tau) const;
  // |tau| up to which the polynomial is accurate: 0.05 of the fastest angular rate's inverse.
  [[nodiscard]] double reach() const { return m_reach; }

 private:
  Vec3 m_c[ORDER + 1];
  double m_reach = 0.0;
};

}  // namespace kessler::astro
