#include "kessler/astro/propagate.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace kessler::astro {

void stumpff(double psi, double& c2, double& c3) {
  if (psi > 1e-6) {
    const double sp = std::sqrt(psi);
    c2 = (1.0 - std::cos(sp)) / psi;
    c3 = (sp - std::sin(sp)) / (sp * psi);
  } else if (psi < -1e-6) {
    const double sp = std::sqrt(-psi);
    c2 = (1.0 - std::cosh(sp)) / psi;
    c3 = (std::sinh(sp) - sp) / (sp * -psi);
  } else {
    // Series: c2 = 1/2 - psi/24 + psi^2/720 - ..., c3 = 1/6 - psi/120 + psi^2/5040 - ...
    c2 = 0.5 - psi * (1.0 / 24.0 - psi * (1.0 / 720.0 - psi / 40320.0));
    c3 = 1.0 / 6.0 - psi * (1.0 / 120.0 - psi * (1.0 / 5040.0 - psi / 362880.0));
  }
}

namespace {
// The universal Kepler equation of one propagation: F(chi) = sqrt(mu) t - (its right-hand side),
// with the Stumpff values and r of the last point evaluated. F decreases monotonically
// (dF/dchi = -r), so a bracket on chi plus Newton steps converges for every orbit type.
struct UniversalKepler {
  double smu, rdv_s, r0m, alpha, t;
  double c2 = 0.5, c3 = 1.0 / 6.0, psi = 0.0;
  double residual(double x, double& rr) {
    const double ps = x * x * alpha;
    double cc2, cc3;
    stumpff(ps, cc2, cc3);
    psi = ps;
    c2 = cc2;
    c3 = cc3;
    const double x2 = x * x;
    rr = x2 * cc2 + rdv_s * x * (1.0 - ps * cc3) + r0m * (1.0 - ps * cc2);
    return smu * t - x2 * x * cc3 - rdv_s * x2 * cc2 - r0m * x * (1.0 - ps * cc3);
  }
};

// The first guess of chi and a bracket [lo, hi] around the root; an elliptic orbit's time is
// reduced to one period first (k.t).
void initial_bracket(UniversalKepler& k, const Vec3& r0, const Vec3& v0, double rdv, double mu, double dt,
                     double& chi, double& lo, double& hi) {
  const double alpha = k.alpha, r0m = k.r0m;
  double& t = k.t;
  if (alpha * r0m > 1e-9) {
    // Elliptic: the motion is periodic, so reduce t to [0, period); then chi in [0, 2 pi sqrt(a)].
    const double period = TWO_PI / (std::sqrt(mu * alpha) * alpha);
    t = std::fmod(dt, period);
    if (t < 0.0) t += period;
    chi = k.smu * t * alpha;
    lo = 0.0;
    hi = TWO_PI / std::sqrt(alpha);
  } else {
    if (alpha < 0.0) {
      const double a = 1.0 / alpha;
      const double sgn = t > 0 ? 1.0 : -1.0;
      const double arg = -2.0 * mu * alpha * t / (rdv + sgn * std::sqrt(-mu * a) * (1.0 - r0m * alpha));
      chi = (arg > 0.0) ? sgn * std::sqrt(-a) * std::log(arg) : sgn * std::sqrt(-a);
    } else {
      // Near-parabolic: Barker's solution as the initial guess.
      const Vec3 h = r0.cross(v0);
      const double p = h.squaredNorm() / mu;
      const double s = 0.5 * std::atan(1.0 / (3.0 * std::sqrt(mu / (p * p * p)) * t));
      const double w = std::atan(std::cbrt(std::tan(s)));
      chi = std::sqrt(p) * 2.0 / std::tan(2.0 * w);
    }
    if (!std::isfinite(chi) || chi * t <= 0.0) chi = t > 0 ? std::sqrt(r0m) : -std::sqrt(r0m);
    // Grow the far end of the bracket until the residual changes sign.
    double rr;
    double far = chi;
    for (int g = 0; g < 200 && (t > 0 ? k.residual(far, rr) > 0.0 : k.residual(far, rr) < 0.0); ++g)
      far *= 2.0;
    lo = t > 0 ? 0.0 : far;
    hi = t > 0 ? far : 0.0;
  }
  if (!(chi > lo && chi < hi)) chi = 0.5 * (lo + hi);
}

// Safeguarded Newton on the bracket; leaves k's Stumpff values and r at the returned chi.
double solve_chi(UniversalKepler& k, double chi, double lo, double hi, double& r, PropagateResult& out) {
  int it = 0;
  double prev_step = INFINITY;
  for (; it < 100; ++it) {
    const double f = k.residual(chi, r);
    if (f > 0.0) lo = chi;
    else hi = chi;
    double next = chi + f / r;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);  // Newton left the bracket: bisect
    const double step = std::abs(next - chi), scale = 1.0 + std::abs(chi);
    // Converged at 1e-13, or stalled at the round-off floor (the step stopped shrinking). The
    // Stumpff values and r of the point just evaluated are then used for f and g: the remaining
    // step is below the tolerance.
    if (step <= 1e-13 * scale || hi - lo <= 1e-15 * scale) {
      out.converged = true;
      ++it;
      break;
    }
    if (step <= 1e-9 * scale && step >= prev_step) {
      chi = next;
      k.residual(chi, r);
      out.converged = true;
      ++it;
      break;
    }
    chi = next;
    prev_step = step;
  }
  if (!out.converged) k.residual(chi, r);
  out.iterations = it;
  return chi;
}
}  // namespace

PropagateResult propagate(const Vec3& r0, const Vec3& v0, double dt, double mu) {
  if (!(mu > 0.0)) throw std::domain_error("propagate: mu must be positive, got " + std::to_string(mu));
  if (!std::isfinite(dt)) throw std::domain_error("propagate: dt must be finite");
  const double r0m = r0.norm();
  if (!(r0m > 0.0)) throw std::domain_error("propagate: initial position is zero");
  PropagateResult out;
  if (dt == 0.0) {
    out.r = r0;
    out.v = v0;
    out.converged = true;
    return out;
  }
  const double smu = std::sqrt(mu);
  const double v2 = v0.squaredNorm();
  const double rdv = r0.dot(v0);
  UniversalKepler k{smu, rdv / smu, r0m, 2.0 / r0m - v2 / mu, dt};  // alpha = 1/a
  double chi, lo, hi, r = r0m;
  initial_bracket(k, r0, v0, rdv, mu, dt, chi, lo, hi);
  chi = solve_chi(k, chi, lo, hi, r, out);
  const double t = k.t, c2 = k.c2, c3 = k.c3, psi = k.psi;
  const double chi2 = chi * chi;
  const double f = 1.0 - chi2 / r0m * c2;
  const double g = t - chi2 * chi / smu * c3;
  const double gdot = 1.0 - chi2 / r * c2;
  const double fdot = smu / (r * r0m) * chi * (psi * c3 - 1.0);
  out.r = f * r0 + g * v0;
  out.v = fdot * r0 + gdot * v0;
  return out;
}

KeplerArc::KeplerArc(const Vec3& r0, const Vec3& v0, double mu)
    : m_r0(r0), m_v0(v0), m_mu(mu), m_r0n(r0.norm()) {
  if (!(mu > 0.0)) throw std::domain_error("KeplerArc: mu must be positive, got " + std::to_string(mu));
  if (!(m_r0n > 0.0)) throw std::domain_error("KeplerArc: initial position is zero");
  const double alpha = 2.0 / m_r0n - v0.squaredNorm() / mu;  // 1/a
  if (!(alpha * m_r0n > 1e-6)) return;                       // not (safely) elliptic: propagate()
  m_elliptic = true;
  m_a = 1.0 / alpha;
  m_n = std::sqrt(mu * alpha * alpha * alpha);
  m_period = TWO_PI / m_n;
  m_sqrt_mu_a = std::sqrt(mu * m_a);
  m_A = r0.dot(v0) / m_sqrt_mu_a;  // e sin E0
  m_B = 1.0 - m_r0n / m_a;         // e cos E0
  m_e = std::sqrt(m_A * m_A + m_B * m_B);
  m_a_r0 = m_a / m_r0n;
  m_inv_n = 1.0 / m_n;
  // Newton steps below this leave an error under 2e-17 (see solve), at most 1e-6.
  m_newton_tol = std::min(1e-6, std::sqrt(4e-17 * (1.0 - m_e) / std::max(m_e, 1e-30)));
}

double KeplerArc::max_speed() const {
  if (!m_elliptic) return INFINITY;
  return std::sqrt(m_mu * (1.0 + m_e) / (m_a * std::max(1e-300, 1.0 - m_e)));
}

namespace {
// sin and cos of |d| <= 0.1 by their Taylor series (first omitted terms below 2e-23).
inline void series_sin_cos(double d, double& s, double& c) {
  const double d2 = d * d;
  // Horner in d^2 with the coefficients 1 / (2k + 1)! and 1 / (2k)!.
  constexpr double s3 = -1.0 / 6.0, s5 = 1.0 / 120.0, s7 = -1.0 / 5040.0, s9 = 1.0 / 362880.0,
                   s11 = -1.0 / 39916800.0;
  constexpr double c2 = -0.5, c4 = 1.0 / 24.0, c6 = -1.0 / 720.0, c8 = 1.0 / 40320.0, c10 = -1.0 / 3628800.0,
                   c12 = 1.0 / 479001600.0;
  s = d + d * d2 * (s3 + d2 * (s5 + d2 * (s7 + d2 * (s9 + d2 * s11))));
  c = 1.0 + d2 * (c2 + d2 * (c4 + d2 * (c6 + d2 * (c8 + d2 * (c10 + d2 * c12)))));
}
constexpr double SERIES_MAX = 0.1;
constexpr int CHAIN_MAX = 8;  // angle additions before a fresh sin, cos (bounds the round-off)
}  // namespace

double KeplerArc::solve(double dt, Warm* warm, double& t, double& s, double& c, bool& converged) const {
  if (!std::isfinite(dt)) throw std::domain_error("KeplerArc: dt must be finite");
  // Whole periods change nothing: reduce dt to [0, period).
  t = dt;
  if (t < 0.0 || t >= m_period) {
    t = std::fmod(dt, m_period);
    if (t < 0.0) t += m_period;
  }
  const double M = m_n * t;
  // F(x) = x - B sin x + A (1 - cos x) - M is increasing (F' = r / a > 0) and its root lies within
  // [M - 2e, M + 2e]; Newton kept inside that bracket.
  double lo = M - 2.0 * m_e - 1e-12, hi = M + 2.0 * m_e + 1e-12;
  double x = M;
  // The sine and cosine of the last point are kept: a nearby one follows by the angle-addition
  // formulas with the series of the (small) difference, a fresh evaluation every CHAIN_MAX.
  double xr = 0.0, sr = 0.0, cr = 1.0;
  int chain = 0;
  bool ref = false;
  if (warm && warm->set) {
    const double g = warm->x + (M - warm->M) * warm->dxdM;
    if (g > lo && g < hi) x = g;
    xr = warm->x;
    sr = warm->s;
    cr = warm->c;
    chain = warm->chain;
    ref = true;
  }
  auto sin_cos = [&](double y) {
    const double d = y - xr;
    if (ref && chain < CHAIN_MAX && std::abs(d) <= SERIES_MAX) {
      double sd, cd;
      series_sin_cos(d, sd, cd);
      s = sr * cd + cr * sd;
      c = cr * cd - sr * sd;
      ++chain;
    } else if (std::abs(y) <= SERIES_MAX) {
      series_sin_cos(y, s, c);
      chain = 0;
    } else {
      s = std::sin(y);
      c = std::cos(y);
      chain = 0;
    }
    xr = y;
    sr = s;
    cr = c;
    ref = true;
  };
  double inv_fp = 1.0;
  converged = false;
  for (int it = 0; it < 60; ++it) {
    sin_cos(x);
    const double f = x - m_B * s + m_A * (1.0 - c) - M;
    inv_fp = 1.0 / (1.0 - m_B * c + m_A * s);
    if (f > 0.0) hi = x;
    else lo = x;
    double xn = x - f * inv_fp;
    if (!(xn >= lo && xn <= hi)) xn = 0.5 * (lo + hi);
    const double dx = xn - x;
    x = xn;
    if (std::abs(dx) <= m_newton_tol) {
      // Newton's error after this step is below (e / 2) dx^2 / (1 - e) <= 2e-17: under an ulp of
      // x. The sine and cosine at the new iterate by Taylor, with an error below dx^3 / 6.
      const double s0 = s;
      s = s0 + dx * (c - 0.5 * dx * s0);
      c = c - dx * (s0 + 0.5 * dx * c);
      converged = true;
      break;
    }
  }
  if (!converged) {
    s = std::sin(x);
    c = std::cos(x);
    chain = 0;
  }
  if (warm) *warm = Warm{M, x, inv_fp, s, c, chain, true};  // dE/dM = a / r
  return x;
}

double KeplerArc::time_to_angle(double angle) const {
  if (!m_elliptic) throw std::domain_error("KeplerArc::time_to_angle: the orbit is not elliptic");
  // Eccentric anomaly at the start from (e sin E0, e cos E0), then true anomalies through the
  // half-angle relation tan(E/2) = sqrt((1 - e) / (1 + e)) tan(nu/2) (e = 0: all three agree).
  const double E0 = m_e > 0.0 ? std::atan2(m_A, m_B) : 0.0;
  const double sp = std::sqrt(1.0 + m_e), sm = std::sqrt(1.0 - m_e);
  const double nu0 = 2.0 * std::atan2(sp * std::sin(0.5 * E0), sm * std::cos(0.5 * E0));
  const double nu = nu0 + angle;
  const double E = 2.0 * std::atan2(sm * std::sin(0.5 * nu), sp * std::cos(0.5 * nu));
  const double dE = wrap_two_pi(E - E0);
  return (dE - m_B * std::sin(dE) + m_A * (1.0 - std::cos(dE))) * m_inv_n;
}

PropagateResult KeplerArc::at(double dt, Warm* warm) const {
  if (!m_elliptic) return propagate(m_r0, m_v0, dt, m_mu);
  PropagateResult out;
  double t, s, c;
  const double x = solve(dt, warm, t, s, c, out.converged);
  const double r = m_a + (m_r0n - m_a) * c + m_A * m_a * s;  // A a = sigma0 sqrt(a)
  const double f = 1.0 - m_a_r0 * (1.0 - c);
  const double g = t - (x - s) * m_inv_n;
  const double fdot = -m_sqrt_mu_a * s / (r * m_r0n);
  const double gdot = 1.0 - m_a / r * (1.0 - c);
  out.r = f * m_r0 + g * m_v0;
  out.v = fdot * m_r0 + gdot * m_v0;
  return out;
}

Vec3 KeplerArc::position(double dt, Warm* warm) const {
  if (!m_elliptic) return propagate(m_r0, m_v0, dt, m_mu).r;
  double t, s, c;
  bool converged;
  const double x = solve(dt, warm, t, s, c, converged);
  const double f = 1.0 - m_a_r0 * (1.0 - c);
  const double g = t - (x - s) * m_inv_n;
  return f * m_r0 + g * m_v0;
}

TaylorArc::TaylorArc(const Vec3& r0, const Vec3& v0, double mu) {
  if (!(mu > 0.0)) throw std::domain_error("TaylorArc: mu must be positive, got " + std::to_string(mu));
  const double r0n = r0.norm();
  if (!(r0n > 0.0)) throw std::domain_error("TaylorArc: initial position is zero");
  constexpr int N = ORDER;
  double S[N + 1], W[N + 1];
  m_c[0] = r0;
  m_c[1] = v0;
  constexpr double alpha = -1.5;
  for (int k = 0; k + 2 <= N; ++k) {
    S[k] = 0.0;
    for (int j = 0; j <= k; ++j) S[k] += m_c[j].dot(m_c[k - j]);
    if (k == 0) {
      W[0] = 1.0 / (S[0] * std::sqrt(S[0]));
    } else {
      double acc = 0.0;
      for (int j = 1; j <= k; ++j) acc += (alpha * j - (k - j)) * S[j] * W[k - j];
      W[k] = acc / (k * S[0]);
    }
    Vec3 a(0, 0, 0);
    for (int j = 0; j <= k; ++j) a += W[j] * m_c[k - j];
    m_c[k + 2] = (-mu / ((k + 1.0) * (k + 2.0))) * a;
  }
  // The series of a two-body orbit converges within a fraction of the shortest time scale, the
  // angular rate at the nearest point; |v| / r bounds the rate here from above within the reach.
  const double rate = v0.norm() / r0n + std::sqrt(mu / (r0n * r0n * r0n));
  m_reach = 0.05 / rate;
}

Vec3 TaylorArc::position(double tau) const {
  Vec3 x = m_c[ORDER];
  for (int k = ORDER - 1; k >= 0; --k) x = m_c[k] + tau * x;
  return x;
}

}  // namespace kessler::astro
