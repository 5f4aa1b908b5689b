// Observation layout version 2 (docs/observation.md lists every index).
#include <algorithm>
#include <cmath>

#include "kessler/astro/elements.hpp"
#include "kessler/env/env.hpp"

namespace kessler {

using namespace astro;

namespace {
constexpr double POS_SCALE = 8000.0;    // km
constexpr double VEL_SCALE = 8.0;       // km/s
constexpr double DIST_SCALE = 16000.0;  // km
constexpr double DA_SCALE = 200.0;      // km
constexpr double E_SCALE = 0.05;
constexpr int GLOBAL = 9;
constexpr int PER_DEPOT = 3;
constexpr int PER_DEPOT_LOOKAHEAD = 1;  // cheapest first leg after a refuel there
constexpr int PER_DEBRIS_BASE = 9;      // visited, da, e, di, sin/cos draan, sin/cos du, hazard
constexpr int PER_DEBRIS_TRANSFER = 4;  // direct dv, time, fuel and time left after it
constexpr int PER_DEBRIS_LOOKAHEAD =
    4;  // way home, fuel left after it, cheapest onward, fuel left after one more and home
constexpr int PER_DEBRIS_HAZARD = 9;  // offset, nu, distance, above valid/dv/time, below valid/dv/time
inline float clip(double x, double lo, double hi) { return static_cast<float>(std::clamp(x, lo, hi)); }
}  // namespace

ObservationOptions Env::observation_options() const {
  return {m_config.env.observe_transfers, m_config.env.observe_lookahead};
}

int Env::obs_per_debris_size(const ObservationOptions& o) const {
  return PER_DEBRIS_BASE + (o.transfers ? PER_DEBRIS_TRANSFER : 0) +
         (o.lookahead ? PER_DEBRIS_LOOKAHEAD : 0) + PER_DEBRIS_HAZARD;
}

int Env::obs_global_size(const ObservationOptions& o) const {
  return GLOBAL +
         (PER_DEPOT + (o.lookahead ? PER_DEPOT_LOOKAHEAD : 0)) * static_cast<int>(m_scenario.depots.size());
}

int Env::obs_size(const ObservationOptions& o) const {
  return obs_global_size(o) + obs_per_debris_size(o) * n_debris();
}

std::vector<float> Env::observation() const {
  std::vector<float> o(obs_size());
  observe(o.data());
  return o;
}

double Env::leg_dv_bound(int j, int k) const {
  const Debris &a = m_scenario.debris[j], &b = m_scenario.debris[k];
  if (const auto* leg = m_catalogue->leg(a.catalogue_index, b.catalogue_index)) return leg->dv_total;
  return transfer_leg(a.orbit, b.orbit).dv_total;
}

double Env::home_dv_bound(int j) const {
  if (m_tanker) return 0.0;
  const Debris& deb = m_scenario.debris[j];
  double best = INFINITY;
  for (int d = 0; d < static_cast<int>(m_scenario.depots.size()); ++d) {
    const auto* leg = leg_to_depot(deb.catalogue_index, d);
    best = std::min(best, leg ? leg->dv_total : transfer_leg(deb.orbit, m_scenario.depots[d]).dv_total);
  }
  return best;
}

double Env::depot_leg_dv_bound(int d, int k) const {
  const Debris& deb = m_scenario.debris[k];
  if (m_depot_legs && deb.catalogue_index >= 0)
    return m_depot_legs
        ->from_depot[static_cast<std::size_t>(d) * m_depot_legs->objects +
                     static_cast<std::size_t>(deb.catalogue_index)]
        .dv_total;
  return transfer_leg(m_scenario.depots[d], deb.orbit).dv_total;
}

void Env::observe(float* out, const ObservationOptions& opt) const {
  const double tmax = m_config.t_max();
  // dv entries are scaled by two tanks (a transfer can cost more than one), margins by one
  const double dv_scale = 2.0 * m_config.dv_max(), dvmax = m_config.dv_max();
  const Vec3 r = m_orbit.position(m_time), v = m_orbit.velocity(m_time);
  float* p = out;
  for (int k = 0; k < 3; ++k) *p++ = clip(r[k] / POS_SCALE, -1.5, 1.5);
  for (int k = 0; k < 3; ++k) *p++ = clip(v[k] / VEL_SCALE, -1.5, 1.5);
  *p++ = clip(fuel_fraction(), 0.0, 1.0);
  *p++ = clip(1.0 - m_time / tmax, 0.0, 1.0);
  *p++ = m_eligible ? 1.0f : 0.0f;
  ensure_depots();
  const bool transfers = opt.transfers, lookahead = opt.lookahead;
  const int n = n_debris();
  // Lookahead: the lower bounds of the way home from each unvisited debris and of the cheapest
  // way on from it (to another unvisited debris), and of that way on plus home.
  std::vector<double> home, onward, onward_home;
  if (lookahead) {
    home.assign(n, 0.0);
    onward.assign(n, INFINITY);
    onward_home.assign(n, INFINITY);
    for (int j = 0; j < n; ++j)
      if (!m_visited[j]) home[j] = home_dv_bound(j);
    for (int j = 0; j < n; ++j) {
      if (m_visited[j]) continue;
      for (int k = 0; k < n; ++k) {
        if (k == j || m_visited[k]) continue;
        const double dv = leg_dv_bound(j, k);
        onward[j] = std::min(onward[j], dv);
        onward_home[j] = std::min(onward_home[j], dv + home[k]);
      }
    }
  }
  for (int k = 0; k < static_cast<int>(m_scenario.depots.size()); ++k) {
    const CircularOrbit& d = m_scenario.depots[k];
    const double dv_d = m_cache.depot_costs[k].dv;
    *p++ = clip((d.position(m_time) - r).norm() / DIST_SCALE, 0.0, 1.0);
    *p++ = clip(dv_d / dv_scale, 0.0, 1.0);
    *p++ = clip((m_fuel - dv_d) / dvmax, -1.0, 1.0);  // fuel left on arrival at the depot
    if (lookahead) {
      // the cheapest first leg after a refuel: from the depot's orbit, or (tanker) from here
      double first = INFINITY;
      for (int j = 0; j < n; ++j)
        if (!m_visited[j]) {
          const auto* leg = m_tanker ? leg_to(j) : nullptr;
          first = std::min(first, !m_tanker ? depot_leg_dv_bound(k, j)
                                  : leg     ? leg->dv_total
                                            : transfer_leg(m_orbit, m_scenario.debris[j].orbit).dv_total);
        }
      *p++ = clip(first / dv_scale, 0.0, 1.0);
    }
  }
  if (transfers || lookahead) ensure_transfers();
  const auto& hz = m_config.hazard;
  const double nu_mid = 0.5 * (hz.nu_min_deg + hz.nu_max_deg) * DEG;
  const double nu_half = std::max(1e-9, 0.5 * (hz.nu_max_deg - hz.nu_min_deg) * DEG);
  const int per = obs_per_debris_size(opt);
  const double u_s = m_orbit.u_at(m_time);
  for (int j = 0; j < n; ++j) {
    float* q = p + j * per;
    std::fill(q, q + per, 0.0f);
    if (m_visited[j]) {
      q[0] = 1.0f;
      continue;
    }
    const auto& o = m_scenario.debris[j].orbit;
    q[1] = clip((o.a - m_orbit.a) / DA_SCALE, -1.0, 1.0);
    q[2] = clip(m_scenario.debris[j].e / E_SCALE, 0.0, 1.0);
    q[3] = clip((o.i - m_orbit.i) / PI, -1.0, 1.0);
    const double draan = o.raan - m_orbit.raan, du = o.u_at(m_time) - u_s;
    q[4] = static_cast<float>(std::sin(draan));
    q[5] = static_cast<float>(std::cos(draan));
    q[6] = static_cast<float>(std::sin(du));
    q[7] = static_cast<float>(std::cos(du));
    const PendingHazard* h = hazard(j);
    q[8] = h ? 1.0f : 0.0f;
    int c = PER_DEBRIS_BASE;
    if (transfers) {
      q[c++] = clip(m_cache.costs[j].dv / dv_scale, 0.0, 1.0);
      q[c++] = clip(m_cache.costs[j].duration / tmax, 0.0, 1.0);
      q[c++] = clip((m_fuel - m_cache.costs[j].dv) / dvmax, -1.0, 1.0);              // fuel left after it
      q[c++] = clip((tmax - m_time - m_cache.costs[j].duration) / tmax, -1.0, 1.0);  // time left after it
    }
    if (lookahead) {
      const double after = m_fuel - m_cache.costs[j].dv;
      q[c++] = clip(home[j] / dv_scale, 0.0, 1.0);
      q[c++] = clip((after - home[j]) / dvmax, -1.0, 1.0);  // fuel left after j and home
      q[c++] = std::isfinite(onward[j]) ? clip(onward[j] / dv_scale, 0.0, 1.0) : 1.0f;
      // fuel left after j, one more debris and home (-1 when no other debris is left)
      q[c++] = std::isfinite(onward_home[j]) ? clip((after - onward_home[j]) / dvmax, -1.0, 1.0) : -1.0f;
    }
    if (h) {
      q[c++] = clip(h->zone.offset / std::max(1e-9, hz.offset_max_km), -1.0, 1.0);
      q[c++] = clip((h->zone.nu - nu_mid) / nu_half, -1.0, 1.0);
      q[c++] = clip((h->zone.centre - r).norm() / DIST_SCALE, 0.0, 1.0);
      for (const Detour* d : {&h->above, &h->below}) {
        q[c++] = d->valid ? 1.0f : 0.0f;
        q[c++] = d->valid ? clip(d->plan.dv / dv_scale, 0.0, 1.0) : 1.0f;
        q[c++] = d->valid ? clip(d->plan.duration / tmax, 0.0, 1.0) : 1.0f;
      }
    }
  }
}

}  // namespace kessler
