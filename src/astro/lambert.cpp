#include "kessler/astro/lambert.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace kessler::astro {

namespace {

struct IzzoSolver {
  double lambda = 0.0;

  double hypergeometric_f(double z, double tol) const {
    double sj = 1.0, cj = 1.0, err = 1.0;
    int j = 0;
    while (err > tol && j < 200) {
      const double cj1 = cj * (3.0 + j) * (1.0 + j) / (2.5 + j) * z / (j + 1);
      sj += cj1;
      err = std::abs(cj1);
      cj = cj1;
      ++j;
    }
    return sj;
  }

  // Lagrange's expression, used near x = 1 where Lancaster's loses precision.
  double x2tof_lagrange(double x, int n) const {
    const double a = 1.0 / (1.0 - x * x);
    if (a > 0.0) {
      const double alfa = 2.0 * std::acos(x);
      double beta = 2.0 * std::asin(std::sqrt(lambda * lambda / a));
      if (lambda < 0.0) beta = -beta;
      return a * std::sqrt(a) * ((alfa - std::sin(alfa)) - (beta - std::sin(beta)) + 2.0 * PI * n) / 2.0;
    }
    const double alfa = 2.0 * std::acosh(x);
    double beta = 2.0 * std::asinh(std::sqrt(-lambda * lambda / a));
    if (lambda < 0.0) beta = -beta;
    return -a * std::sqrt(-a) * ((beta - std::sinh(beta)) - (alfa - std::sinh(alfa))) / 2.0;
  }

  // Non-dimensional time of flight T(x) for n revolutions.
  double x2tof(double x, int n) const {
    constexpr double battin = 0.01, lagrange = 0.2;
    const double dist = std::abs(x - 1.0);
    if (dist < lagrange && dist > battin) return x2tof_lagrange(x, n);
    const double k = lambda * lambda;
    const double e = x * x - 1.0;
    const double rho = std::abs(e);
    const double z = std::sqrt(1.0 + k * e);
    if (dist < battin) {
      const double eta = z - lambda * x;
      const double s1 = 0.5 * (1.0 - lambda - x * eta);
      const double q = 4.0 / 3.0 * hypergeometric_f(s1, 1e-11);
      return (eta * eta * eta * q + 4.0 * lambda * eta) / 2.0 + n * PI / std::pow(rho, 1.5);
    }
    const double y = std::sqrt(rho);
    const double g = x * z - lambda * e;
    double d;
    if (e < 0.0) {
      d = n * PI + std::acos(std::clamp(g, -1.0, 1.0));
    } else {
      const double f = y * (z - lambda * x);
      d = std::log(f + g);
    }
    return (x - lambda * z - d / y) / e;
  }

  void dtdx(double x, double t, double& dt, double& ddt, double& dddt) const {
    const double l2 = lambda * lambda, l3 = l2 * lambda;
    const double umx2 = 1.0 - x * x;
    const double y = std::sqrt(1.0 - l2 * umx2);
    const double y2 = y * y, y3 = y2 * y;
    dt = 1.0 / umx2 * (3.0 * t * x - 2.0 + 2.0 * l3 * x / y);
    ddt = 1.0 / umx2 * (3.0 * t + 5.0 * x * dt + 2.0 * (1.0 - l2) * l3 / y3);
    dddt = 1.0 / umx2 * (7.0 * x * ddt + 8.0 * dt - 6.0 * (1.0 - l2) * l2 * l3 * x / y3 / y2);
  }

  // Householder (third-order) iterations for T(x) = target.
  int householder(double target, double& x0, int n, double eps, int iter_max, bool& converged) const {
    int it = 0;
    double err = 1.0;
    converged = false;
    while (it < iter_max) {
      const double tof = x2tof(x0, n);
      double dt, ddt, dddt;
      dtdx(x0, tof, dt, ddt, dddt);
      const double delta = tof - target;
      const double dt2 = dt * dt;
      const double xnew =
          x0 - delta * (dt2 - delta * ddt / 2.0) / (dt * (dt2 - delta * ddt) + dddt * delta * delta / 6.0);
      err = std::abs(x0 - xnew);
      x0 = xnew;
      ++it;
      if (!std::isfinite(x0)) return it;
      if (err <= eps) {
        converged = true;
        break;
      }
    }
    return it;
  }
};

}  // namespace

std::vector<LambertSolution> lambert(const Vec3& r1, const Vec3& r2, double tof, double mu, bool prograde,
                                     int max_revs) {
  if (!(tof > 0.0) || !std::isfinite(tof))
    throw std::domain_error("lambert: time of flight must be positive, got " + std::to_string(tof));
  if (!(mu > 0.0)) throw std::domain_error("lambert: mu must be positive, got " + std::to_string(mu));
  if (max_revs < 0)
    throw std::domain_error("lambert: max_revs must be >= 0, got " + std::to_string(max_revs));
  const double R1 = r1.norm(), R2 = r2.norm();
  if (!(R1 > 0.0) || !(R2 > 0.0)) throw std::domain_error("lambert: position vectors must be non-zero");
  const Vec3 cvec = r2 - r1;
  const double c = cvec.norm();
  const double s = 0.5 * (c + R1 + R2);
  const Vec3 ir1 = r1 / R1, ir2 = r2 / R2;
  Vec3 ih = ir1.cross(ir2);
  const double ihn = ih.norm();
  if (ihn < 1e-12)
    throw std::domain_error("lambert: r1 and r2 are (anti)parallel, the transfer plane is undefined");
  ih /= ihn;
  IzzoSolver sol;
  const double lambda2 = 1.0 - c / s;
  double lambda = std::sqrt(std::max(0.0, lambda2));
  Vec3 it1, it2;
  if (ih.z() < 0.0) {  // transfer angle larger than pi (for a prograde transfer)
    lambda = -lambda;
    it1 = ir1.cross(ih);
    it2 = ir2.cross(ih);
  } else {
    it1 = ih.cross(ir1);
    it2 = ih.cross(ir2);
  }
  it1.normalize();
  it2.normalize();
  if (!prograde) {
    lambda = -lambda;
    it1 = -it1;
    it2 = -it2;
  }
  sol.lambda = lambda;
  const double lambda3 = lambda * lambda2;
  const double T = std::sqrt(2.0 * mu / (s * s * s)) * tof;

  // Largest number of revolutions this time of flight allows.
  int nmax = static_cast<int>(std::floor(T / PI));
  const double t00 = std::acos(lambda) + lambda * std::sqrt(1.0 - lambda2);
  const double t0 = t00 + nmax * PI;
  const double t1 = 2.0 / 3.0 * (1.0 - lambda3);
  if (nmax > 0 && T < t0) {
    // Find the minimum time of flight for nmax revolutions by Halley iterations on dT/dx = 0.
    double x_old = 0.0, x_new = 0.0, tmin = t0;
    for (int it = 0; it < 12; ++it) {
      double dt, ddt, dddt;
      sol.dtdx(x_old, tmin, dt, ddt, dddt);
      if (dt != 0.0) x_new = x_old - dt * ddt / (ddt * ddt - dt * dddt / 2.0);
      const double err = std::abs(x_old - x_new);
      if (err < 1e-13) break;
      tmin = sol.x2tof(x_new, nmax);
      x_old = x_new;
    }
    if (tmin > T) nmax -= 1;
  }
  nmax = std::min(max_revs, nmax);

  std::vector<double> xs;
  std::vector<LambertSolution> out;
  out.reserve(1 + 2 * static_cast<size_t>(std::max(0, nmax)));
  auto push = [&](double x, int revs, const char* branch, int iters, bool conv) {
    LambertSolution ls;
    ls.x = x;
    ls.revs = revs;
    ls.branch = branch;
    ls.iterations = iters;
    ls.converged = conv;
    out.push_back(ls);
  };
  {
    double x0;
    if (T >= t00) x0 = -(T - t00) / (T - t00 + 4.0);
    else if (T <= t1) x0 = t1 * (t1 - T) / (2.0 / 5.0 * (1.0 - lambda2 * lambda3) * T) + 1.0;
    else x0 = std::pow(T / t00, 0.69314718055994531 / std::log(t1 / t00)) - 1.0;
    bool conv;
    const int iters = sol.householder(T, x0, 0, 1e-5, 15, conv);
    push(x0, 0, "single", iters, conv);
  }
  for (int i = 1; i <= nmax; ++i) {
    double tmp = std::pow((i * PI + PI) / (8.0 * T), 2.0 / 3.0);
    double x0 = (tmp - 1.0) / (tmp + 1.0);
    bool conv;
    int iters = sol.householder(T, x0, i, 1e-8, 15, conv);
    push(x0, i, "left", iters, conv);
    tmp = std::pow((8.0 * T) / (i * PI), 2.0 / 3.0);
    x0 = (tmp - 1.0) / (tmp + 1.0);
    iters = sol.householder(T, x0, i, 1e-8, 15, conv);
    push(x0, i, "right", iters, conv);
  }

  // Velocities from x (Izzo 2015, Algorithm 1, last block).
  const double gamma = std::sqrt(mu * s / 2.0);
  const double rho = (R1 - R2) / c;
  const double sigma = std::sqrt(std::max(0.0, 1.0 - rho * rho));
  for (auto& ls : out) {
    const double x = ls.x;
    const double y = std::sqrt(1.0 - lambda2 + lambda2 * x * x);
    const double vr1 = gamma * ((lambda * y - x) - rho * (lambda * y + x)) / R1;
    const double vr2 = -gamma * ((lambda * y - x) + rho * (lambda * y + x)) / R2;
    const double vt = gamma * sigma * (y + lambda * x);
    ls.v1 = vr1 * ir1 + (vt / R1) * it1;
    ls.v2 = vr2 * ir2 + (vt / R2) * it2;
    if (!ls.v1.allFinite() || !ls.v2.allFinite()) ls.converged = false;
  }
  return out;
}

}  // namespace kessler::astro
