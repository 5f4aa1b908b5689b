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
constexpr int PER_DEBRIS_BASE = 9;      // visited, da, e, di, sin/cos draan, sin/cos du, hazard
constexpr int PER_DEBRIS_TRANSFER = 4;  // direct dv, time, fuel and time left after it
constexpr int PER_DEBRIS_HAZARD = 9;    // offset, nu, distance, above valid/dv/time, below valid/dv/time
inline float clip(double x, double lo, double hi) { return static_cast<float>(std::clamp(x, lo, hi)); }
}  // namespace

int Env::obs_per_debris_size() const {
  return PER_DEBRIS_BASE + (m_config.env.observe_transfers ? PER_DEBRIS_TRANSFER : 0) + PER_DEBRIS_HAZARD;
}

int Env::obs_global_size() const { return GLOBAL + PER_DEPOT * static_cast<int>(m_scenario.depots.size()); }

int Env::obs_size() const { return obs_global_size() + obs_per_debris_size() * n_debris(); }

std::vector<float> Env::observation() const {
  std::vector<float> o(obs_size());
  observe(o.data());
  return o;
}

void Env::observe(float* out) const {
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
  for (int k = 0; k < static_cast<int>(m_scenario.depots.size()); ++k) {
    const CircularOrbit& d = m_scenario.depots[k];
    const double dv_d = m_cache.depot_costs[k].dv;
    *p++ = clip((d.position(m_time) - r).norm() / DIST_SCALE, 0.0, 1.0);
    *p++ = clip(dv_d / dv_scale, 0.0, 1.0);
    *p++ = clip((m_fuel - dv_d) / dvmax, -1.0, 1.0);  // fuel left on arrival at the depot
  }
  const bool transfers = m_config.env.observe_transfers;
  if (transfers) ensure_transfers();
  const auto& hz = m_config.hazard;
  const double nu_mid = 0.5 * (hz.nu_min_deg + hz.nu_max_deg) * DEG;
  const double nu_half = std::max(1e-9, 0.5 * (hz.nu_max_deg - hz.nu_min_deg) * DEG);
  const int per = PER_DEBRIS_BASE + (transfers ? PER_DEBRIS_TRANSFER : 0) + PER_DEBRIS_HAZARD;
  const double u_s = m_orbit.u_at(m_time);
  for (int j = 0; j < n_debris(); ++j) {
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
