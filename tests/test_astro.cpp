// Astrodynamics core against textbook examples and invariants.
// Vallado = Fundamentals of Astrodynamics and Applications (4th ed.); Curtis = Orbital Mechanics
// for Engineering Students (mu = 398600 km^3/s^2 in Curtis).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "kessler/astro/elements.hpp"
#include "kessler/astro/lambert.hpp"
#include "kessler/astro/maneuvers.hpp"
#include "kessler/astro/propagate.hpp"

using namespace kessler::astro;

namespace {
constexpr double MU_CURTIS = 398600.0;
double rel(const Vec3& a, const Vec3& b) { return (a - b).norm() / b.norm(); }
}  // namespace

// Curtis Example 4.3: state vector to elements.
TEST(Elements, CurtisExample4_3) {
  const Vec3 r(-6045, -3490, 2500), v(-3.457, 6.618, 2.533);
  const Elements el = rv_to_coe(r, v, MU_CURTIS);
  EXPECT_NEAR(r.cross(v).norm(), 58311.67, 0.01);
  EXPECT_NEAR(el.e, 0.1712123, 1e-6);
  EXPECT_NEAR(el.i / DEG, 153.2492, 1e-3);
  EXPECT_NEAR(el.raan / DEG, 255.2793, 1e-3);
  EXPECT_NEAR(el.argp / DEG, 20.0683, 1e-3);
  EXPECT_NEAR(el.nu / DEG, 28.4456, 1e-3);
  EXPECT_NEAR(el.a, 8788.0951, 0.01);
  // and back again
  const State s = coe_to_rv(el, MU_CURTIS);
  EXPECT_LT(rel(s.r, r), 1e-12);
  EXPECT_LT(rel(s.v, v), 1e-12);
}

// Round trip rv -> elements -> rv over a fixed-seed sweep of elliptic and hyperbolic orbits.
TEST(Elements, RoundTripSweep) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 5000; ++k) {
    Elements el;
    const bool hyper = (k % 5 == 0);
    el.e = hyper ? 1.05 + 3.0 * u(rng) : 0.95 * u(rng);
    el.a = hyper ? -(7000.0 + 40000.0 * u(rng)) : 6600.0 + 40000.0 * u(rng);
    el.i = 0.01 + 3.12 * u(rng);
    el.raan = TWO_PI * u(rng);
    el.argp = TWO_PI * u(rng);
    if (hyper) {
      const double nu_inf = std::acos(-1.0 / el.e);
      el.nu = (2.0 * u(rng) - 1.0) * 0.95 * nu_inf;
    } else {
      el.nu = TWO_PI * u(rng);
    }
    const State s = coe_to_rv(el);
    const Elements back = rv_to_coe(s.r, s.v);
    const State s2 = coe_to_rv(back);
    EXPECT_LT(rel(s2.r, s.r), 1e-9) << k;
    EXPECT_LT(rel(s2.v, s.v), 1e-9) << k;
    EXPECT_NEAR(back.e, el.e, 1e-9);
    EXPECT_NEAR(back.a / el.a, 1.0, 1e-9);
  }
}

// Circular and equatorial conventions (elements.hpp): argp = 0 and nu = argument of latitude;
// equatorial raan = 0.
TEST(Elements, CircularAndEquatorialConventions) {
  Elements el{7000.0, 0.0, 0.7, 1.1, 0.0, 2.3};
  State s = coe_to_rv(el);
  Elements b = rv_to_coe(s.r, s.v);
  EXPECT_NEAR(b.e, 0.0, 1e-12);
  EXPECT_EQ(b.argp, 0.0);
  EXPECT_NEAR(b.nu, 2.3, 1e-12);
  EXPECT_NEAR(b.raan, 1.1, 1e-12);
  Elements eq{7000.0, 0.1, 0.0, 0.0, 0.4, 1.0};
  s = coe_to_rv(eq);
  b = rv_to_coe(s.r, s.v);
  EXPECT_EQ(b.raan, 0.0);
  EXPECT_NEAR(b.argp, 0.4, 1e-10);
  EXPECT_NEAR(b.nu, 1.0, 1e-10);
  Elements ceq{7000.0, 0.0, 0.0, 0.0, 0.0, 5.0};
  s = coe_to_rv(ceq);
  b = rv_to_coe(s.r, s.v);
  EXPECT_NEAR(b.nu, 5.0, 1e-12);
}

TEST(Elements, BadInputsThrow) {
  EXPECT_THROW((void)coe_to_rv(Elements{7000, 1.0, 0, 0, 0, 0}), std::domain_error);
  EXPECT_THROW((void)coe_to_rv(Elements{-7000, 0.5, 0, 0, 0, 0}), std::domain_error);
  EXPECT_THROW((void)coe_to_rv(Elements{7000, 1.5, 0, 0, 0, 0}), std::domain_error);
  EXPECT_THROW((void)coe_to_rv(Elements{-7000, 1.5, 0, 0, 0, 3.0}), std::domain_error);  // past asymptote
  EXPECT_THROW((void)rv_to_coe(Vec3(0, 0, 0), Vec3(1, 0, 0)), std::domain_error);
  EXPECT_THROW((void)rv_to_coe(Vec3(7000, 0, 0), Vec3(1, 0, 0)), std::domain_error);  // rectilinear
  try {
    (void)coe_to_rv(Elements{7000, -0.1, 0, 0, 0, 0});
    FAIL();
  } catch (const std::domain_error& e) {
    EXPECT_NE(std::string(e.what()).find("coe_to_rv"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("-0.1"), std::string::npos);
  }
}

TEST(Elements, KeplerEquation) {
  // Vallado Example 2-1: M = 235.4 deg, e = 0.4 -> E = 220.512074767522 deg.
  EXPECT_NEAR(mean_to_eccentric(235.4 * DEG, 0.4) / DEG, 220.512074767522, 1e-9);
  for (double e : {0.0, 0.1, 0.5, 0.9, 0.99})
    for (double M = 0.0; M < TWO_PI; M += 0.37) EXPECT_NEAR(true_to_mean(mean_to_true(M, e), e), M, 1e-10);
}

// wrap_two_pi's fused multiply-add path against the exact fmod definition, bit for bit.
TEST(Elements, WrapTwoPiIsExact) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto reference = [](double x) {
    double y = std::fmod(x, TWO_PI);
    if (y < 0.0) y += TWO_PI;
    if (y >= TWO_PI) y = 0.0;
    return y;
  };
  for (int k = 0; k < 200000; ++k) {
    const double scale = std::pow(10.0, -3.0 + 12.0 * u(rng));
    const double x = (k % 5 == 0 ? -1.0 : 1.0) * scale * u(rng);
    ASSERT_EQ(wrap_two_pi(x), reference(x)) << x;
  }
  // multiples of 2pi and their neighbours, where the rounded quotient may be off by one
  for (int m = -100000; m < 100000; m += 7) {
    const double x = m * TWO_PI;
    for (double y : {x, std::nextafter(x, 0.0), std::nextafter(x, 1e300)})
      ASSERT_EQ(wrap_two_pi(y), reference(y)) << y;
  }
  EXPECT_EQ(wrap_two_pi(TWO_PI), 0.0);
  EXPECT_TRUE(std::signbit(wrap_two_pi(-0.0)));  // the sign of zero survives, as with fmod
  EXPECT_EQ(wrap_two_pi(-1e-300), reference(-1e-300));
}

// Vallado Example 2-4.
TEST(Propagate, ValladoExample2_4) {
  const Vec3 r0(1131.340, -2282.343, 6672.423), v0(-5.64305, 4.30333, 2.42879);
  const auto p = propagate(r0, v0, 40.0 * 60.0);
  EXPECT_TRUE(p.converged);
  EXPECT_NEAR(p.r.x(), -4219.7527, 1e-3);
  EXPECT_NEAR(p.r.y(), 4363.0292, 1e-3);
  EXPECT_NEAR(p.r.z(), -3958.7666, 1e-3);
  EXPECT_NEAR(p.v.x(), 3.689866, 1e-6);
  EXPECT_NEAR(p.v.y(), -1.916735, 1e-6);
  EXPECT_NEAR(p.v.z(), -6.112511, 1e-6);
}

// Invariants and a second method: energy and angular momentum conserved, forward/backward round
// trip, and agreement with Kepler's equation through the elements.
TEST(Propagate, InvariantsAndSecondMethod) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 3000; ++k) {
    Elements el;
    const int kind = k % 3;  // 0 elliptic, 1 hyperbolic, 2 near-parabolic
    if (kind == 0) {
      el.e = 0.9 * u(rng);
      el.a = 6700 + 30000 * u(rng);
    } else if (kind == 1) {
      el.e = 1.1 + 2 * u(rng);
      el.a = -(8000 + 30000 * u(rng));
    } else {
      el.e = 0.999 + 0.0009 * u(rng);
      el.a = 7000.0 / (1 - el.e);
    }
    el.i = 3.1 * u(rng);
    el.raan = TWO_PI * u(rng);
    el.argp = TWO_PI * u(rng);
    el.nu = kind == 1 ? 0.5 * (2 * u(rng) - 1) : (kind == 2 ? 0.3 * (2 * u(rng) - 1) : TWO_PI * u(rng));
    const State s = coe_to_rv(el);
    const double dt = (2 * u(rng) - 1) * 20000.0;
    const auto p = propagate(s.r, s.v, dt);
    ASSERT_TRUE(p.converged) << k;
    const double en0 = 0.5 * s.v.squaredNorm() - MU_EARTH / s.r.norm();
    const double en1 = 0.5 * p.v.squaredNorm() - MU_EARTH / p.r.norm();
    // relative to the potential-energy scale (the energy itself is ~0 for near-parabolic orbits)
    EXPECT_LT(std::abs(en1 - en0) / (MU_EARTH / s.r.norm()), 1e-9) << k;
    EXPECT_LT(rel(p.r.cross(p.v), s.r.cross(s.v)), 1e-9) << k;
    const auto back = propagate(p.r, p.v, -dt);
    EXPECT_LT(rel(back.r, s.r), 1e-8) << k;
    if (kind == 0) {
      // Kepler's equation: M(t) = M0 + n dt.
      const double n = std::sqrt(MU_EARTH / (el.a * el.a * el.a));
      Elements e2 = el;
      e2.nu = mean_to_true(true_to_mean(el.nu, el.e) + n * dt, el.e);
      const State s2 = coe_to_rv(e2);
      EXPECT_LT(rel(p.r, s2.r), 1e-8) << k;
    }
  }
}

// A second method for the same motion: KeplerArc (Kepler's equation in the eccentric-anomaly
// difference, f and g in dE; Vallado 4th ed. section 2.3) against the universal-variable
// propagate(), cold and warm started, forward, backward and past whole periods.
TEST(Propagate, KeplerArcAgreesWithUniversalVariables) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 2000; ++k) {
    Elements el;
    el.e = k % 4 == 0 ? 0.0 : (k % 4 == 1 ? 0.02 * u(rng) : 0.9 * u(rng));
    el.a = 6700 + 30000 * u(rng);
    el.i = 3.1 * u(rng);
    el.raan = TWO_PI * u(rng);
    el.argp = TWO_PI * u(rng);
    el.nu = TWO_PI * u(rng);
    const State s = coe_to_rv(el);
    const KeplerArc arc(s.r, s.v);
    ASSERT_TRUE(arc.elliptic()) << k;
    const double period = TWO_PI * std::sqrt(el.a * el.a * el.a / MU_EARTH);
    KeplerArc::Warm warm;
    for (int q = 0; q < 8; ++q) {
      const double dt = q < 6 ? period * (0.2 * q - 0.3) + 1.7 * u(rng) : (2 * u(rng) - 1) * 5 * period;
      const auto ref = propagate(s.r, s.v, dt);
      const auto cold = arc.at(dt);
      const auto hot = arc.at(dt, &warm);
      ASSERT_TRUE(cold.converged && hot.converged) << k;
      EXPECT_LT(rel(cold.r, ref.r), 1e-10) << k << " dt " << dt;
      EXPECT_LT(rel(cold.v, ref.v), 1e-10) << k << " dt " << dt;
      EXPECT_LT(rel(hot.r, ref.r), 1e-10) << k << " dt " << dt;
    }
    // a sweep of small steps, as the collision sampling makes them, warm started throughout
    KeplerArc::Warm sweep;
    for (double dt = 0.0; dt < period; dt += period / 97.0) {
      const auto hot = arc.at(dt, &sweep);
      ASSERT_TRUE(hot.converged);
      EXPECT_LT(rel(hot.r, propagate(s.r, s.v, dt).r), 1e-10) << k << " dt " << dt;
    }
    // short steps either side of the start (the series branch for small anomaly changes)
    KeplerArc::Warm near;
    for (double dt : {-40.0, -3.0, -1e-3, 0.0, 1e-6, 0.5, 2.0, 7.5, 31.0, 60.0}) {
      const auto hot = arc.at(dt, &near);
      const auto ref = propagate(s.r, s.v, dt);
      EXPECT_LT(rel(hot.r, ref.r), 1e-12) << k << " dt " << dt;
      EXPECT_LT(rel(hot.v, ref.v), 1e-11) << k << " dt " << dt;
      EXPECT_LT(rel(arc.position(dt), ref.r), 1e-12) << k << " dt " << dt;
    }
    // time_to_angle inverts the motion: the position at that time has turned by the angle
    const Vec3 hh = s.r.cross(s.v).normalized(), e1 = s.r.normalized(), e2 = hh.cross(e1);
    for (double ang : {0.0, 0.3, 1.7, 3.1, 4.4, 6.2}) {
      const double tt = arc.time_to_angle(ang);
      EXPECT_GE(tt, -1e-9);
      EXPECT_LT(tt, period * (1 + 1e-12));
      const Vec3 x = propagate(s.r, s.v, tt).r;
      const double got = wrap_two_pi(std::atan2(x.dot(e2), x.dot(e1)));
      EXPECT_LT(std::abs(wrap_pi(got - ang)), 1e-9) << k << " angle " << ang;
    }
    // the speed bound holds at a few points
    for (double dt : {0.1 * period, 0.5 * period, 0.77 * period})
      EXPECT_LE(arc.at(dt).v.norm(), arc.max_speed() * (1 + 1e-12));
  }
  // Vallado Example 2-4 through the second method.
  const KeplerArc v24(Vec3(1131.340, -2282.343, 6672.423), Vec3(-5.64305, 4.30333, 2.42879));
  const auto p = v24.at(40.0 * 60.0);
  EXPECT_NEAR(p.r.x(), -4219.7527, 1e-3);
  EXPECT_NEAR(p.v.z(), -6.112511, 1e-6);
  // A hyperbola is handed to propagate().
  const KeplerArc hyp(Vec3(7000, 0, 0), Vec3(0, 12.0, 0));
  EXPECT_FALSE(hyp.elliptic());
  EXPECT_LT(rel(hyp.at(600.0).r, propagate(Vec3(7000, 0, 0), Vec3(0, 12.0, 0), 600.0).r), 1e-14);
}

// The Taylor polynomial against the universal-variable propagator within its reach, for nearly
// circular LEO arcs and eccentric orbits near periapsis and apoapsis.
TEST(Propagate, TaylorArcAgreesWithinItsReach) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double worst = 0.0;
  for (int k = 0; k < 500; ++k) {
    Elements el;
    el.e = k % 3 == 0 ? 0.01 * u(rng) : 0.7 * u(rng);
    el.a = (6700 + 3000 * u(rng)) / (1.0 - el.e);
    el.i = 3.1 * u(rng);
    el.raan = TWO_PI * u(rng);
    el.argp = TWO_PI * u(rng);
    el.nu = TWO_PI * u(rng);
    const State s = coe_to_rv(el);
    const TaylorArc arc(s.r, s.v);
    ASSERT_GT(arc.reach(), 0.5);  // LEO: several seconds
    for (double f : {-1.0, -0.5, -0.1, 0.0, 0.03, 0.4, 0.9, 1.0}) {
      const double tau = f * arc.reach();
      const double err = rel(arc.position(tau), propagate(s.r, s.v, tau).r);
      worst = std::max(worst, err);
      EXPECT_LT(err, 1e-13) << k << " tau " << tau;
    }
  }
  EXPECT_GT(worst, 0.0);
}

TEST(Propagate, BadInputsThrow) {
  EXPECT_THROW((void)propagate(Vec3(0, 0, 0), Vec3(1, 0, 0), 10.0), std::domain_error);
  EXPECT_THROW((void)propagate(Vec3(7000, 0, 0), Vec3(0, 7.5, 0), NAN), std::domain_error);
}

// Vallado Example 6-1.
TEST(Maneuvers, HohmannValladoExample6_1) {
  const auto h = hohmann(6569.48111, 42159.48557);
  EXPECT_NEAR(h.dv1, 2.457038, 1e-5);
  EXPECT_NEAR(h.dv2, 1.478187, 1e-5);
  EXPECT_NEAR(h.dv_total, 3.935224, 1e-5);
  EXPECT_NEAR(h.tof, 18924.17, 0.05);
  // Symmetry: the way back costs the same.
  const auto b = hohmann(42159.48557, 6569.48111);
  EXPECT_NEAR(b.dv_total, h.dv_total, 1e-12);
}

// Vallado Example 6-4.
TEST(Maneuvers, PlaneChangeValladoExample6_4) {
  EXPECT_NEAR(plane_change_dv(5.892311, 15.0 * DEG), 1.538202, 1e-6);
  EXPECT_THROW((void)plane_change_dv(-1.0, 0.1), std::domain_error);
}

// Vallado Example 6-7: optimum split 2.1667 deg, 2.480231 + 1.789996 = 4.270227 km/s.
TEST(Maneuvers, HohmannPlaneChangeValladoExample6_7) {
  const auto h = hohmann_plane_change(6569.137, 42158.137, 28.5 * DEG);
  EXPECT_NEAR(h.dtheta1 / DEG, 2.1667, 1e-3);
  EXPECT_NEAR(h.dv1, 2.480231, 2e-5);
  EXPECT_NEAR(h.dv2, 1.789996, 2e-5);
  EXPECT_NEAR(h.dv_total, 4.270227, 2e-5);
  // All of the plane change at apogee (the book's comparison): 4.294246 km/s.
  const auto hm = hohmann(6569.137, 42158.137);
  const double v1 = circular_velocity(6569.137), v2 = circular_velocity(42158.137);
  const double vp = v1 + hm.dv1, va = v2 - hm.dv2;
  EXPECT_NEAR(hm.dv1 + combined_burn_dv(va, v2, 28.5 * DEG), 4.294246, 2e-5);
  (void)vp;
}

// The optimum is no worse than a fine grid over the split (a second method).
TEST(Maneuvers, HohmannPlaneChangeIsGridOptimal) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    const double r1 = 6700 + 2000 * u(rng), r2 = 6700 + 2000 * u(rng), th = PI * u(rng);
    const auto h = hohmann_plane_change(r1, r2, th);
    const auto hm = hohmann(r1, r2);
    const double v1 = circular_velocity(r1), v2 = circular_velocity(r2);
    const double vp = std::sqrt(MU_EARTH * (2 / r1 - 1 / hm.a_transfer)),
                 va = std::sqrt(MU_EARTH * (2 / r2 - 1 / hm.a_transfer));
    double best = 1e9;
    for (int g = 0; g <= 2000; ++g) {
      const double x = th * g / 2000.0;
      best = std::min(best, combined_burn_dv(v1, vp, x) + combined_burn_dv(va, v2, th - x));
    }
    EXPECT_LE(h.dv_total, best + 1e-12) << k;
    EXPECT_GE(h.dv_total, best - 1e-3) << k;  // the grid step is theta / 2000
    // and it is a local minimum at a far finer scale
    const double x = h.dtheta1;
    for (double d : {-1e-6, 1e-6}) {
      const double xx = std::clamp(x + d, 0.0, th);
      EXPECT_LE(h.dv_total, combined_burn_dv(v1, vp, xx) + combined_burn_dv(va, v2, th - xx) + 1e-13) << k;
    }
  }
  EXPECT_THROW((void)hohmann_plane_change(7000, 7100, -0.1), std::domain_error);
  EXPECT_THROW((void)hohmann_plane_change(0, 7100, 0.1), std::domain_error);
}

// Vallado Example 6-8: phasing, target 20 deg ahead.
TEST(Maneuvers, PhasingValladoExample6_8) {
  const auto p1 = phasing(12756.274, 20.0 * DEG, 1, true);
  EXPECT_NEAR(p1.a, 12279.3332, 1e-3);
  EXPECT_NEAR(p1.tof, 13541.70, 0.01);
  EXPECT_NEAR(p1.dv_total, 0.219269, 1e-6);
  const auto p2 = phasing(12756.274, 20.0 * DEG, 2, true);
  EXPECT_NEAR(p2.a, 12518.9393, 1e-3);
  EXPECT_NEAR(p2.tof, 27879.97, 0.01);
  EXPECT_NEAR(p2.dv_total, 0.106481, 1e-6);
  // Fall-back: flying a higher orbit, the chaser arrives after the target has gone round once
  // more; check by propagation that both meet at the burn point after k revolutions.
  const double r = 7000.0, lead = 1.0;
  for (bool cu : {true, false}) {
    const auto p = phasing(r, lead, 3, cu);
    const double nT = std::sqrt(MU_EARTH / (r * r * r));
    const double target_angle = lead + nT * p.tof;  // target's angle from the burn point
    EXPECT_NEAR(std::remainder(target_angle, TWO_PI), 0.0, 1e-9) << cu;
    EXPECT_TRUE(cu ? p.a < r : p.a > r);
  }
  EXPECT_THROW((void)phasing(7000, 1.0, 0), std::domain_error);
  EXPECT_THROW((void)phasing(7000, 7.0, 1), std::domain_error);
}

// Vallado Example 7-5.
TEST(Lambert, ValladoExample7_5) {
  const auto sols = lambert(Vec3(15945.34, 0, 0), Vec3(12214.83399, 10249.46731, 0), 76.0 * 60.0);
  ASSERT_EQ(sols.size(), 1u);
  EXPECT_TRUE(sols[0].converged);
  EXPECT_EQ(sols[0].branch, "single");
  EXPECT_NEAR(sols[0].v1.x(), 2.058913, 1e-5);
  EXPECT_NEAR(sols[0].v1.y(), 2.915965, 1e-5);
  EXPECT_NEAR(sols[0].v2.x(), -3.451565, 1e-5);
  EXPECT_NEAR(sols[0].v2.y(), 0.910315, 1e-5);
}

// Curtis Example 5.2.
TEST(Lambert, CurtisExample5_2) {
  const auto sols = lambert(Vec3(5000, 10000, 2100), Vec3(-14600, 2500, 7000), 3600.0, MU_CURTIS);
  ASSERT_GE(sols.size(), 1u);
  const auto& s = sols[0];
  EXPECT_NEAR(s.v1.x(), -5.992495, 1e-4);
  EXPECT_NEAR(s.v1.y(), 1.925363, 1e-4);
  EXPECT_NEAR(s.v1.z(), 3.245637, 1e-4);
  EXPECT_NEAR(s.v2.x(), -3.312460, 1e-4);
  EXPECT_NEAR(s.v2.y(), -4.196617, 1e-4);
  EXPECT_NEAR(s.v2.z(), -0.385288, 1e-4);
}

// Every solution, propagated from r1 with v1 for tof, arrives at r2 (kep3/tudat style check),
// over fixed-seed random geometries including multi-revolution and retrograde cases.
TEST(Lambert, RandomCasesPropagateToTarget) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int checked = 0, multirev = 0, retro = 0;
  for (int k = 0; k < 1500; ++k) {
    const Vec3 r1 =
        Vec3(2 * u(rng) - 1, 2 * u(rng) - 1, 2 * u(rng) - 1).normalized() * (6700 + 20000 * u(rng));
    const Vec3 r2 =
        Vec3(2 * u(rng) - 1, 2 * u(rng) - 1, 2 * u(rng) - 1).normalized() * (6700 + 20000 * u(rng));
    const double tof = 600.0 + 80000.0 * u(rng);
    const bool prograde = (k % 3) != 0;
    const auto sols = lambert(r1, r2, tof, MU_EARTH, prograde, 5);
    for (const auto& s : sols) {
      ASSERT_TRUE(s.converged) << k << " " << s.revs << s.branch;
      const auto p = propagate(r1, s.v1, tof);
      EXPECT_LT(rel(p.r, r2), 1e-8) << k << " revs " << s.revs << " " << s.branch;
      EXPECT_LT(rel(p.v, s.v2), 1e-7) << k;
      // direction of motion: h along +z for prograde, -z for retrograde
      const double hz = r1.cross(s.v1).z();
      EXPECT_TRUE(prograde ? hz >= -1e-9 : hz <= 1e-9) << k;
      ++checked;
      if (s.revs > 0) ++multirev;
      if (!prograde) ++retro;
    }
  }
  EXPECT_GE(checked, 1000);
  EXPECT_GE(multirev, 300);
  EXPECT_GE(retro, 300);
}

TEST(Lambert, BadInputsThrow) {
  EXPECT_THROW((void)lambert(Vec3(7000, 0, 0), Vec3(0, 7000, 0), -1.0), std::domain_error);
  EXPECT_THROW((void)lambert(Vec3(7000, 0, 0), Vec3(8000, 0, 0), 100.0), std::domain_error);
  EXPECT_THROW((void)lambert(Vec3(0, 0, 0), Vec3(8000, 0, 0), 100.0), std::domain_error);
  EXPECT_THROW((void)lambert(Vec3(7000, 0, 0), Vec3(0, 7000, 0), 100.0, MU_EARTH, true, -1),
               std::domain_error);
}
