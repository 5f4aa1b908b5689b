#include "kessler/mission/hazard.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "kessler/astro/constants.hpp"
#include "kessler/astro/propagate.hpp"

namespace kessler {

using namespace astro;

double overlap_metric(const Zone& z, const Keepout& k, const Vec3& x) {
  const Vec3 d = x - z.centre;
  const double dr = std::abs(d.dot(z.axis_r)), dt = std::abs(d.dot(z.axis_t)), dn = std::abs(d.dot(z.axis_n));
  const double er = std::max(0.0, dr - z.half) / k.r;
  const double et = std::max(0.0, dt - z.half) / k.t;
  const double en = std::max(0.0, dn - z.half) / k.n;
  return std::sqrt(er * er + et * et + en * en);
}

Zone make_zone(const TransferPlan& nominal, double nu, double offset, double size) {
  Zone z;
  const LegPoint q = nominal.hohmann_point(nu);
  z.axis_r = q.R;
  z.axis_t = q.T;
  z.axis_n = q.N;
  z.centre = q.r + offset * q.R;
  z.half = 0.5 * size;
  z.nu = nu;
  z.offset = offset;
  return z;
}

Zone draw_zone(const TransferPlan& nominal, const Config& c, Rng& rng) {
  const auto& h = c.hazard;
  const double nu = rng.uniform(h.nu_min_deg, h.nu_max_deg) * DEG;
  const double off = rng.uniform(-h.offset_max_km, h.offset_max_km);
  return make_zone(nominal, nu, off, h.zone_size_km);
}

namespace {
struct ArcEval {
  Vec3 r, v;
};
// Positions along one arc: Kepler's equation on the arc's fixed elements, warm started from the
// previous evaluation (the samples and refinement steps move by at most one sampling step).
class ArcSampler {
 public:
  explicit ArcSampler(const Arc& a) : m_arc(a), m_kepler(a.r0, a.v0) {}
  ArcEval operator()(double t) {
    const auto p = m_kepler.at(t - m_arc.t0, &m_warm);
    return {p.r, p.v};
  }
  Vec3 position(double t) { return m_kepler.position(t - m_arc.t0, &m_warm); }
  [[nodiscard]] double max_speed() const { return m_kepler.max_speed(); }
  [[nodiscard]] bool elliptic() const { return m_kepler.elliptic(); }
  [[nodiscard]] double time_to_angle(double a) const { return m_kepler.time_to_angle(a); }

 private:
  const Arc& m_arc;
  KeplerArc m_kepler;
  KeplerArc::Warm m_warm;
};

// overlap_metric squared, with the semi-axes inverted once (the search compares squares).
struct SquaredMetric {
  const Zone& z;
  double ir, it, in;
  SquaredMetric(const Zone& zone, const Keepout& k) : z(zone), ir(1.0 / k.r), it(1.0 / k.t), in(1.0 / k.n) {}
  double operator()(const Vec3& x) const {
    const Vec3 d = x - z.centre;
    const double er = std::max(0.0, std::abs(d.dot(z.axis_r)) - z.half) * ir;
    const double et = std::max(0.0, std::abs(d.dot(z.axis_t)) - z.half) * it;
    const double en = std::max(0.0, std::abs(d.dot(z.axis_n)) - z.half) * in;
    return er * er + et * et + en * en;
  }
};
}  // namespace

ClosestApproach closest_approach(const Arc& arc, const Zone& z, const Keepout& k, double step, Refine refine,
                                 double cutoff) {
  ClosestApproach best;
  const double dur = arc.t1 - arc.t0;
  if (!(dur > 0.0)) return best;
  // Which samples can be near the zone: those within +-3 steps of the time the arc passes the
  // zone centre's direction; the others are farther than a step of travel from the zone and can't
  // be the closest (docs/model.md).
  ArcSampler at(arc);
  const double r0n = arc.r0.norm();
  const Vec3 hvec = arc.r0.cross(arc.v0);
  const Vec3 e1 = arc.r0 / r0n, e2 = hvec.normalized().cross(e1);
  double ang = std::atan2(z.centre.dot(e2), z.centre.dot(e1));
  if (ang < 0) ang += TWO_PI;
  double t_est, w = 3.0 * step;
  if (at.elliptic()) {
    t_est = at.time_to_angle(ang);  // exact, from Kepler's equation
  } else {
    // unbound arcs: the angle over the starting rate, with a wide allowance
    t_est = ang / (hvec.norm() / (r0n * r0n));
    w += 0.5 * t_est;
  }
  const long long i_lo = std::max(0LL, static_cast<long long>(std::floor((t_est - w) / step)));
  const long long i_hi = std::min(static_cast<long long>(std::floor(dur / step)),
                                  static_cast<long long>(std::ceil((t_est + w) / step)));
  double best_d2 = 1e300, best_t = arc.t0;
  double best_m2 = INFINITY;  // squared metric of best.t
  const SquaredMetric metric2(z, k);
  auto result = [&] {
    if (best_m2 < INFINITY) best.metric = std::sqrt(best_m2);
    return best;
  };
  auto sample = [&](double t) {
    const Vec3 x = at.position(t);
    const double m2 = metric2(x);
    ++best.samples;
    if (m2 < best_m2) {
      best_m2 = m2;
      best.t = t;
    }
    const double d2 = (x - z.centre).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best_t = t;
    }
  };
  for (long long i = i_lo; i <= i_hi; ++i) sample(arc.t0 + static_cast<double>(i) * step);
  if (i_hi < i_lo || t_est > dur + w) {
    // the zone is not within this arc's sweep: an end point is the closest sample
    sample(arc.t0);
    sample(arc.t1);
  }
  if (refine == Refine::none) return result();
  // Every refined point lies within one step of the closest sample, so within (largest speed x
  // step) of it; its metric is at least (distance to the centre - half diagonal) / largest
  // semi-axis. When that bound and the samples are above the cutoff, refining changes nothing
  // the caller needs.
  const double bound =
      (std::sqrt(best_d2) - at.max_speed() * step - std::sqrt(3.0) * z.half) / std::max({k.r, k.t, k.n});
  if (bound > cutoff && std::sqrt(best_m2) > cutoff) {
    best.bounded = true;
    return result();
  }
  // Newton on d/dt |x - c|^2 = 0 from the closest sample, kept within one step of it.
  double t = best_t;
  const double lo = std::max(arc.t0, best_t - step), hi = std::min(arc.t1, best_t + step);
  for (int it = 0; it < 6; ++it) {
    const ArcEval e = at(t);
    const Vec3 d = e.r - z.centre;
    const double rn = e.r.norm();
    const Vec3 acc = -MU_EARTH / (rn * rn * rn) * e.r;
    const double g = d.dot(e.v);
    const double gp = e.v.squaredNorm() + d.dot(acc);
    if (!(gp > 0)) break;
    const double tn = std::clamp(t - g / gp, lo, hi);
    if (std::abs(tn - t) < 1e-6) {
      t = tn;
      break;
    }
    t = tn;
  }
  // Golden section on the metric around it (a box is not a point: its closest time differs by
  // about the box size over the speed), propagating from the Newton point: the steps are short,
  // so a Taylor polynomial there gives the positions (Kepler's equation beyond its reach).
  const ArcEval mid = at(t);
  const double span = 4.0 * (z.half + std::max({k.r, k.t, k.n})) / std::max(1e-9, mid.v.norm());
  const TaylorArc series(mid.r, mid.v);
  std::optional<KeplerArc> local;
  if (span > series.reach()) local.emplace(mid.r, mid.v);
  KeplerArc::Warm warm;
  auto metric_at = [&](double tt) {
    return metric2(local ? local->position(tt - t, &warm) : series.position(tt - t));
  };
  double a = std::max(lo, t - span), b = std::min(hi, t + span);
  constexpr double gr = 0.6180339887498949;
  double x1 = b - gr * (b - a), x2 = a + gr * (b - a);
  double f1 = metric_at(x1), f2 = metric_at(x2);
  best.samples += 2;
  for (int it = 0; it < 24 && b - a > 1e-3; ++it) {
    if (f1 < f2) {
      b = x2;
      x2 = x1;
      f2 = f1;
      x1 = b - gr * (b - a);
      f1 = metric_at(x1);
    } else {
      a = x1;
      x1 = x2;
      f1 = f2;
      x2 = a + gr * (b - a);
      f2 = metric_at(x2);
    }
    ++best.samples;
  }
  const double fm = std::min(f1, f2);
  if (fm < best_m2) {
    best_m2 = fm;
    best.t = f1 < f2 ? x1 : x2;
  }
  const double ft = metric2(mid.r);
  if (ft < best_m2) {
    best_m2 = ft;
    best.t = t;
  }
  return result();
}

ClosestApproach closest_approach(const TransferPlan& plan, const Zone& z, const Keepout& k, double step,
                                 bool include_phasing, double cutoff) {
  ClosestApproach best;
  for (int i = 0; i < plan.n_arcs; ++i) {
    const Arc& a = plan.arcs[i];
    if (a.kind == ArcKind::wait) continue;
    if (a.kind == ArcKind::phasing && !include_phasing) continue;
    // An arc that provably can't come below the best so far leaves the minimum as it is.
    const auto c = closest_approach(a, z, k, step, Refine::exact, std::min(cutoff, best.metric));
    best.samples += c.samples;
    if (c.metric < best.metric) {
      best.metric = c.metric;
      best.t = c.t;
    }
  }
  return best;
}

Detour find_detour(const CircularOrbit& from, const CircularOrbit& to, double t, const Zone& z, bool above,
                   const Config& c) {
  const auto& h = c.hazard;
  const Keepout k{h.keepout_r_km, h.keepout_t_km, h.keepout_n_km};
  Detour d;
  // The nominal arc passes the centre at -offset along R; the keep-out must clear the box's face.
  const double need = above ? z.half + k.r + z.offset : z.half + k.r - z.offset;
  const double gain = 0.5 * (1.0 - std::cos(z.nu));
  double mag = std::max(h.detour_step_km, need / std::max(gain, 1e-6));
  for (; mag <= h.max_detour_km + 1e-12; mag += h.detour_step_km) {
    const double off = above ? mag : -mag;
    TransferPlan p = plan_transfer(from, to, t, c, off);
    if (!p.feasible) continue;
    const auto ca = closest_approach(p, z, k, h.sample_step_s);
    if (ca.metric > 1.0) {
      d.valid = true;
      d.offset = off;
      d.plan = p;
      d.clearance = ca;
      return d;
    }
  }
  return d;
}

}  // namespace kessler
