#include "kessler/mission/transfer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "kessler/astro/elements.hpp"
#include "kessler/astro/maneuvers.hpp"
#include "kessler/astro/propagate.hpp"

namespace kessler {

using namespace astro;

namespace {

struct Family {
  double r, T, lead_eff, lambda, vc;
  double a_lim;  // semi-major axis limit from the other-apsis bound
  bool catch_up;
  int k_lo;  // smallest k within the altitude band
};

// Phasing evaluation for one k: semi-major axis, dv, time, cost.
inline void eval_k(const Family& f, int k, double mu, double& a, double& dv, double& time, double& cost) {
  const double kk = static_cast<double>(k);
  const double tph =
      f.catch_up ? f.T * (1.0 - f.lead_eff / (TWO_PI * kk)) : f.T * (1.0 + f.lead_eff / (TWO_PI * kk));
  const double w = tph / TWO_PI;
  a = std::cbrt(mu * w * w);
  const double vph = std::sqrt(mu * (2.0 / f.r - 1.0 / a));
  dv = 2.0 * std::abs(f.vc - vph);
  time = kk * tph;
  cost = dv + f.lambda * time;
}

bool make_family(double r, double lead, bool catch_up, const Config& c, Family& f) {
  const double mu = MU_EARTH;
  f.r = r;
  f.T = TWO_PI * std::sqrt(r * r * r / mu);
  f.vc = std::sqrt(mu / r);
  f.catch_up = catch_up;
  f.lambda = c.lambda();
  f.lead_eff = catch_up ? lead : TWO_PI - lead;
  const double other =
      catch_up ? R_EARTH + c.transfer.phasing_min_altitude_km : R_EARTH + c.transfer.phasing_max_altitude_km;
  f.a_lim = 0.5 * (r + other);
  const double t_lim = TWO_PI * std::sqrt(f.a_lim * f.a_lim * f.a_lim / mu);
  // catch-up: T (1 - L / (2 pi k)) >= t_lim; fall-back: T (1 + L / (2 pi k)) <= t_lim.
  const double margin = catch_up ? 1.0 - t_lim / f.T : t_lim / f.T - 1.0;
  if (!(margin > 0.0)) return false;
  const double kmin = f.lead_eff / (TWO_PI * margin);
  double k_lo = std::max(1.0, std::ceil(kmin - 1e-12));
  if (k_lo > c.transfer.k_max) return false;
  f.k_lo = static_cast<int>(k_lo);
  return true;
}

// a: the phasing orbit's semi-major axis for the chosen k (from eval_k)
bool within_band(const Family& f, double a, const Config& c) {
  const double other = 2.0 * a - f.r;
  return other >= R_EARTH + c.transfer.phasing_min_altitude_km - 1e-9 &&
         other <= R_EARTH + c.transfer.phasing_max_altitude_km + 1e-9;
}

void consider(PhasingChoice& best, bool catch_up, int k, double dv, double time, double cost) {
  if (cost < best.cost || (cost == best.cost && !best.feasible)) {
    best.feasible = true;
    best.k = k;
    best.catch_up = catch_up;
    best.dv = dv;
    best.time = time;
    best.cost = cost;
  }
}

}  // namespace

PhasingChoice best_phasing(double r, double lead, const Config& c) {
  PhasingChoice best;
  for (bool cu : {true, false}) {
    Family f;
    if (!make_family(r, lead, cu, c, f)) continue;
    const double kmax = c.transfer.k_max;
    // small-lead optimum of dv ~ v L / (3 pi k) plus lambda k T
    const double v = std::sqrt(MU_EARTH / r);
    double kstar = f.lambda > 0 ? std::sqrt(v * f.lead_eff / (3.0 * PI * f.lambda * f.T)) : kmax;
    int k = static_cast<int>(std::clamp(std::round(kstar), static_cast<double>(f.k_lo), kmax));
    double a, dv, time, cost;
    eval_k(f, k, MU_EARTH, a, dv, time, cost);
    // descend to the integer minimum (the cost is convex in k)
    for (int dir : {-1, +1}) {
      while (true) {
        const int kn = k + dir;
        if (kn < f.k_lo || kn > c.transfer.k_max) break;
        double a2, dv2, t2, c2;
        eval_k(f, kn, MU_EARTH, a2, dv2, t2, c2);
        if (!(c2 < cost)) break;
        k = kn;
        a = a2;
        dv = dv2;
        time = t2;
        cost = c2;
      }
    }
    if (within_band(f, a, c)) consider(best, cu, k, dv, time, cost);
  }
  return best;
}

PhasingChoice best_phasing_brute_force(double r, double lead, const Config& c) {
  PhasingChoice best;
  for (bool cu : {true, false}) {
    for (int k = 1; k <= c.transfer.k_max; ++k) {
      const auto p = phasing(r, lead, k, cu);
      if (p.other_apsis < R_EARTH + c.transfer.phasing_min_altitude_km - 1e-9 ||
          p.other_apsis > R_EARTH + c.transfer.phasing_max_altitude_km + 1e-9)
        continue;
      consider(best, cu, k, p.dv_total, p.tof, p.dv_total + c.lambda() * p.tof);
    }
  }
  return best;
}

namespace {
// One phasing option (family, k) at one lead: feasible within the band, dv and time.
struct OptionAt {
  bool feasible = false;
  double dv = 0.0, time = 0.0;
};
OptionAt option_at(double r, double lead, int k, bool catch_up, const Config& c) {
  const auto p = phasing(r, lead, k, catch_up);
  OptionAt o;
  o.feasible = p.other_apsis >= R_EARTH + c.transfer.phasing_min_altitude_km - 1e-9 &&
               p.other_apsis <= R_EARTH + c.transfer.phasing_max_altitude_km + 1e-9;
  o.dv = p.dv_total;
  o.time = p.tof;
  return o;
}
}  // namespace

void phasing_options(double r, double lo, double hi, const Config& c, std::vector<PhasingOption>& out) {
  out.clear();
  const double no_phasing = 2.0 * std::asin(std::min(1.0, c.transfer.phasing_gap_km / (2.0 * r)));
  if (lo <= no_phasing || hi >= TWO_PI - no_phasing) out.push_back({PhasingOption::NONE, 0.0, 0.0, 0.0});
  const double lambda = c.lambda();
  const int kmax = c.transfer.k_max;
  // Least "greatest cost over the interval" among options feasible at both ends (so throughout).
  // Catch-up: dv grows and time falls with the lead; fall-back: both fall.
  double u = std::numeric_limits<double>::infinity();
  struct Ends {
    OptionAt lo, hi;
  };
  std::vector<Ends> ends(2 * static_cast<std::size_t>(kmax));
  for (int f = 0; f < 2; ++f)
    for (int k = 1; k <= kmax; ++k) {
      const bool cu = f == 0;
      Ends& e = ends[static_cast<std::size_t>(f * kmax + k - 1)];
      e.lo = option_at(r, lo, k, cu, c);
      e.hi = option_at(r, hi, k, cu, c);
      if (e.lo.feasible && e.hi.feasible) u = std::min(u, (cu ? e.hi.dv : e.lo.dv) + lambda * e.lo.time);
    }
  for (int f = 0; f < 2; ++f)
    for (int k = 1; k <= kmax; ++k) {
      const bool cu = f == 0;
      const Ends& e = ends[static_cast<std::size_t>(f * kmax + k - 1)];
      // feasible somewhere: catch-up's band holds small leads, fall-back's large ones
      if (!(cu ? e.lo.feasible : e.hi.feasible)) continue;
      const double dv_min = cu ? e.lo.dv : e.hi.dv, t_min = e.hi.time;
      if (dv_min + lambda * t_min > u * (1.0 + 1e-12) + 1e-12) continue;  // never the cheapest here
      // both families' time falls with the lead
      out.push_back({f * kmax + k - 1, dv_min, t_min, e.lo.time});
    }
}

PhasingBound fold(const std::vector<PhasingOption>& options) {
  PhasingBound b{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(), 0.0};
  for (const PhasingOption& o : options) {
    b.dv = std::min(b.dv, o.dv);
    b.time = std::min(b.time, o.time);
    b.time_max = std::max(b.time_max, o.time_max);
  }
  if (!std::isfinite(b.time)) b.time = 0.0;
  return b;
}

PhasingBound phasing_lower_bound(double r, double lo, double hi, const Config& c) {
  std::vector<PhasingOption> options;
  phasing_options(r, lo, hi, c, options);
  return fold(options);
}

const Arc* TransferPlan::arc(ArcKind kind) const {
  for (int k = 0; k < n_arcs; ++k)
    if (arcs[k].kind == kind) return &arcs[k];
  return nullptr;
}

Vec3 TransferPlan::position(double t) const {
  if (n_arcs == 0) return Vec3(0, 0, 0);
  const Arc* a = &arcs[0];
  for (int k = 0; k < n_arcs; ++k) {
    a = &arcs[k];
    if (t < arcs[k].t1) break;
  }
  const double tt = std::clamp(t, a->t0, a->t1);
  return propagate(a->r0, a->v0, tt - a->t0).r;
}

LegPoint TransferPlan::hohmann_point(double nu) const {
  // Departure is an apsis of the leg: periapsis when climbing, apoapsis when descending.
  const double ra = r_depart, rb = r_leg;
  const double e = std::abs(rb - ra) / (ra + rb);
  const double p = 2.0 * ra * rb / (ra + rb);
  const double s = rb >= ra ? 1.0 : -1.0;
  const double rad = p / (1.0 + s * e * std::cos(nu));
  const Vec3 e1 = d_depart, e2 = h_transfer.cross(d_depart);
  LegPoint q;
  q.R = std::cos(nu) * e1 + std::sin(nu) * e2;
  q.r = rad * q.R;
  q.N = h_transfer;
  q.T = q.N.cross(q.R);
  return q;
}

namespace {
// The section 3 model. Build = false computes only what dv and duration need (no arcs, burns or
// transfer-plane normal), with the same arithmetic, so both give bit-identical costs.
// The angle between the planes and their (unnormalised) line of nodes from.h x to.h.
inline double plane_angle(const CircularOrbit& from, const CircularOrbit& to, Vec3& nodes,
                          double& sin_theta) {
  const double cos_theta = std::clamp(from.h.dot(to.h), -1.0, 1.0);
  nodes = from.h.cross(to.h);
  sin_theta = nodes.norm();
  return std::atan2(sin_theta, cos_theta);
}

// leg: hohmann_plane_change(from.a, to.a, theta) when known (only used without a detour).
template <bool Build>
TransferPlan transfer_impl(const CircularOrbit& from, const CircularOrbit& to, double t, const Config& c,
                           double detour, const HohmannPlaneChangeResult* leg) {
  const double mu = MU_EARTH;
  TransferPlan plan;
  plan.t_start = t;
  plan.detour = detour;
  // 1. Node wait.
  Vec3 nodes;
  double sin_theta;
  plan.theta = plane_angle(from, to, nodes, sin_theta);
  const double u_now = from.u_at(t);
  double u_dep;
  if (plan.theta > c.transfer.plane_tolerance_rad) {
    nodes /= sin_theta;
    const double u_node = from.angle_of(nodes);
    double du = wrap_two_pi(u_node - u_now);
    if (du >= PI) du -= PI;
    plan.t_wait = du / from.n;
    u_dep = u_now + du;
  } else {
    plan.t_wait = 0.0;
    u_dep = u_now;
    nodes = from.h.cross(from.direction_at_u(u_now));  // unused rotation axis (theta ~ 0)
    if (nodes.norm() > 0) nodes.normalize();
  }
  const double t_dep = t + plan.t_wait;
  const Vec3 d_dep = from.direction_at_u(u_dep);
  plan.d_depart = d_dep;
  // 2. Hohmann with the plane change split optimally.
  const double r1 = from.a, r2 = to.a + detour;
  plan.r_depart = r1;
  plan.r_leg = r2;
  const auto hp = leg && detour == 0.0 ? *leg : hohmann_plane_change(r1, r2, std::min(plan.theta, PI));
  plan.dtheta1 = hp.dtheta1;
  plan.dv_hohmann = hp.dv_total;
  plan.t_hohmann = hp.tof;
  auto& arcs = plan.arcs;
  auto& burns = plan.burns;
  int na = 0, nb = 0;
  if constexpr (Build) {
    // Transfer-plane normal: from.h turned about the line of nodes by dtheta1 (towards to.h).
    if (plan.theta > c.transfer.plane_tolerance_rad) {
      const double cx = std::cos(hp.dtheta1), sx = std::sin(hp.dtheta1);
      plan.h_transfer = cx * from.h + sx * nodes.cross(from.h);
    } else {
      plan.h_transfer = from.h;
    }
    const double vp = std::sqrt(mu * (2.0 / r1 - 1.0 / hp.a_transfer));
    arcs[na++] = Arc{ArcKind::wait, t, t_dep, from.position(t), from.velocity(t)};
    arcs[na++] = Arc{ArcKind::transfer, t_dep, t_dep + hp.tof, r1 * d_dep, vp * plan.h_transfer.cross(d_dep)};
    burns[nb++] = Burn{t_dep, hp.dv1, r1 * d_dep};
    burns[nb++] = Burn{t_dep + hp.tof, hp.dv2, -r2 * d_dep};
  }
  double t_arr = t_dep + hp.tof;
  Vec3 d_arr = -d_dep;
  // Optional correction Hohmann back to the target radius (coplanar, in the target plane).
  if (detour != 0.0) {
    const auto hc = hohmann(r2, to.a);
    plan.dv_correction = hc.dv_total;
    plan.t_correction = hc.tof;
    if constexpr (Build) {
      const double v_start = std::sqrt(mu * (2.0 / r2 - 1.0 / hc.a_transfer));
      arcs[na++] = Arc{ArcKind::correction, t_arr, t_arr + hc.tof, r2 * d_arr, v_start * to.h.cross(d_arr)};
      burns[nb++] = Burn{t_arr, hc.dv1, r2 * d_arr};
      burns[nb++] = Burn{t_arr + hc.tof, hc.dv2, -to.a * d_arr};
    }
    t_arr += hc.tof;
    d_arr = -d_arr;
  }
  // 3. Phasing on the target orbit.
  const double u_arr = to.angle_of(d_arr);
  plan.lead = wrap_two_pi(to.u_at(t_arr) - u_arr);
  const double gap = 2.0 * to.a * std::sin(0.5 * plan.lead);
  if (std::abs(gap) < c.transfer.phasing_gap_km) {
    plan.k = 0;
    plan.feasible = true;
  } else {
    const auto ph = best_phasing(to.a, plan.lead, c);
    plan.feasible = ph.feasible;
    if (ph.feasible) {
      plan.k = ph.k;
      plan.catch_up = ph.catch_up;
      plan.dv_phasing = ph.dv;
      plan.t_phasing = ph.time;
      if constexpr (Build) {
        const double tph = ph.time / ph.k;
        const double w = tph / TWO_PI;
        const double a_ph = std::cbrt(mu * w * w);
        const double vph = std::sqrt(mu * (2.0 / to.a - 1.0 / a_ph));
        const Vec3 r_arr = to.a * to.direction_at_u(u_arr);
        arcs[na++] = Arc{ArcKind::phasing, t_arr, t_arr + ph.time, r_arr, vph * to.h.cross(d_arr)};
        burns[nb++] = Burn{t_arr, 0.5 * ph.dv, r_arr};
        burns[nb++] = Burn{t_arr + ph.time, 0.5 * ph.dv, r_arr};
      }
    }
  }
  plan.n_arcs = na;
  plan.n_burns = nb;
  plan.duration = plan.t_wait + plan.t_hohmann + plan.t_correction + plan.t_phasing;
  plan.dv = plan.feasible ? plan.dv_hohmann + plan.dv_correction + plan.dv_phasing
                          : std::numeric_limits<double>::infinity();
  return plan;
}
}  // namespace

TransferPlan plan_transfer(const CircularOrbit& from, const CircularOrbit& to, double t, const Config& c,
                           double detour) {
  return transfer_impl<true>(from, to, t, c, detour, nullptr);
}

TransferPlan plan_transfer(const CircularOrbit& from, const CircularOrbit& to, double t, const Config& c,
                           const HohmannPlaneChangeResult& leg) {
  return transfer_impl<true>(from, to, t, c, 0.0, &leg);
}

TransferCost transfer_cost(const CircularOrbit& from, const CircularOrbit& to, double t, const Config& c) {
  return transfer_impl<false>(from, to, t, c, 0.0, nullptr).cost();
}

TransferCost transfer_cost(const CircularOrbit& from, const CircularOrbit& to, double t, const Config& c,
                           const HohmannPlaneChangeResult& leg) {
  return transfer_impl<false>(from, to, t, c, 0.0, &leg).cost();
}

TransferPlan coast_plan(const CircularOrbit& orbit, double t, double duration) {
  TransferPlan p;
  p.feasible = true;
  p.dv = 0.0;
  p.duration = duration;
  p.t_start = t;
  p.t_wait = duration;
  p.r_depart = p.r_leg = orbit.a;
  p.h_transfer = orbit.h;
  p.d_depart = orbit.position(t) / orbit.a;
  p.arcs[0] = Arc{ArcKind::wait, t, t + duration, orbit.position(t), orbit.velocity(t)};
  p.n_arcs = 1;
  return p;
}

HohmannPlaneChangeResult transfer_leg(const CircularOrbit& from, const CircularOrbit& to) {
  Vec3 nodes;
  double sin_theta;
  const double theta = plane_angle(from, to, nodes, sin_theta);
  return hohmann_plane_change(from.a, to.a, std::min(theta, PI));
}

}  // namespace kessler
