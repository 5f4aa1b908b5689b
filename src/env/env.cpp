#include "kessler/env/env.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "kessler/astro/elements.hpp"

namespace kessler {

using namespace astro;

const char* reason_name(Reason r) {
  // in the order of the enum
  static constexpr const char* NAMES[] = {"",
                                          "fuel_exhausted",
                                          "time_exhausted",
                                          "collision",
                                          "invalid_action",
                                          "no_feasible_action",
                                          "all_visited",
                                          "step_limit"};
  const auto k = static_cast<std::size_t>(r);
  return k < std::size(NAMES) ? NAMES[k] : "?";
}

Env::Env(const Config& config, std::shared_ptr<const Catalogue> catalogue)
    : m_config(config), m_catalogue(std::move(catalogue)) {
  validate(m_config);
  m_tanker = m_config.depot.refuel == "tanker";
  if (!m_catalogue) throw std::invalid_argument("Env: catalogue is null");
  reset(0, default_hazard_seed(0));
  // Depot planes do not depend on the scenario seed: the legs between each depot and every
  // catalogue object are computed once (clones share them).
  const std::size_t m = m_catalogue->objects.size(), nd = m_scenario.depots.size();
  if (m > 0 && m <= Catalogue::MAX_PAIR_TABLE) {
    auto legs = std::make_shared<DepotLegs>();
    legs->objects = m;
    legs->depots = nd;
    legs->from_depot.resize(nd * m);
    legs->to_depot.resize(m * nd);
    for (std::size_t d = 0; d < nd; ++d)
      for (std::size_t o = 0; o < m; ++o) {
        const CircularOrbit plane = m_catalogue->plane_of(o);
        legs->from_depot[d * m + o] = transfer_leg(m_scenario.depots[d], plane);
        legs->to_depot[o * nd + d] = transfer_leg(plane, m_scenario.depots[d]);
      }
    m_depot_legs = std::move(legs);
  }
}

Env::Env(const Config& config) : Env(config, load_catalogue(config)) {}

std::uint64_t Env::default_hazard_seed(std::uint64_t scenario_seed) {
  return derive_seed(scenario_seed, Stream::default_hazard);
}

void Env::reset(std::uint64_t scenario_seed, std::uint64_t hazard_seed) {
  m_scenario = make_scenario(m_config, *m_catalogue, scenario_seed);
  const int n = n_debris();
  m_hazard_seed = hazard_seed;
  m_attempts.assign(n, 0);
  m_orbit = m_scenario.depots.front();
  m_orbit_object = -1;
  m_orbit_depot = 0;
  m_orbit_debris = -1;
  m_time = 0.0;
  m_fuel = m_config.dv_max();
  m_eligible = false;
  m_done = false;
  m_reason = Reason::none;
  m_steps = 0;
  m_n_visited = 0;
  m_visited.assign(n, 0);
  m_pending.clear();
  m_hazard_slot.assign(n, -1);
  m_log.clear();
  m_cache.costs.assign(n, TransferCost{0, 0});
  m_cache.depot_costs.assign(m_scenario.depots.size(), TransferCost{0, 0});
  m_cache.mask.assign(n_actions(), 0);
  invalidate();
  // MODEL.md section 7: an episode with no valid action ends at once (an empty scenario, or a
  // budget that masks every transfer with mask_infeasible).
  if (n_valid() == 0) {
    m_done = true;
    m_reason = Reason::no_feasible_action;
    m_cache.mask_ok = false;
  }
}

void Env::invalidate() {
  m_cache.costs_ok = false;
  m_cache.mask_ok = false;
  m_cache.depot_index = -1;
}

Action Env::decode(int action) const {
  const ActionSpace s = actions();
  if (action < 0 || action >= s.size())
    throw std::out_of_range(fmt::format("Env: action {} outside [0, {})", action, s.size()));
  if (s.is_visit(action)) return {ActionKind::visit, action};
  if (s.is_refuel(action)) return {ActionKind::refuel, -1};
  return {action < s.ca_below(0) ? ActionKind::ca_above : ActionKind::ca_below, s.debris(action)};
}

int Env::encode(const Action& a) const {
  const ActionSpace s = actions();
  switch (a.kind) {
    case ActionKind::visit: return s.visit(a.debris);
    case ActionKind::refuel: return s.refuel();
    case ActionKind::ca_above: return s.ca_above(a.debris);
    case ActionKind::ca_below: return s.ca_below(a.debris);
  }
  return -1;
}

std::string Env::action_label(int action) const {
  const Action a = decode(action);
  switch (a.kind) {
    case ActionKind::visit: return fmt::format("DEBRIS_{}", a.debris);
    case ActionKind::refuel: return "REFUEL";
    case ActionKind::ca_above: return fmt::format("CA_ABOVE_DEBRIS_{}", a.debris);
    case ActionKind::ca_below: return fmt::format("CA_BELOW_DEBRIS_{}", a.debris);
  }
  return "?";
}

const astro::HohmannPlaneChangeResult* Env::leg_to(int j) const {
  const int o = m_scenario.debris[j].catalogue_index;
  if (m_orbit_depot >= 0) {
    if (!m_depot_legs || o < 0) return nullptr;
    return &m_depot_legs->from_depot[static_cast<std::size_t>(m_orbit_depot) * m_depot_legs->objects + o];
  }
  return m_catalogue->leg(m_orbit_object, o);
}

const astro::HohmannPlaneChangeResult* Env::leg_to_depot(int object, int d) const {
  if (!m_depot_legs || object < 0) return nullptr;
  return &m_depot_legs->to_depot[static_cast<std::size_t>(object) * m_depot_legs->depots + d];
}

TransferCost Env::depot_cost(int d) const { return depot_cost_from(m_orbit, m_orbit_object, m_time, d); }

TransferCost Env::depot_cost_from(const CircularOrbit& from, int object, double t, int d) const {
  if (m_tanker) return {0.0, 0.0};  // the tanker comes to the servicer
  const CircularOrbit& depot = m_scenario.depots[d];
  if (const auto* leg = leg_to_depot(object, d))
    return kessler::transfer_cost(from, depot, t, m_config, *leg);
  return kessler::transfer_cost(from, depot, t, m_config);
}

double Env::depot_dv_after(int j, double t) const {
  if (j < 0 || j >= n_debris())
    throw std::out_of_range(fmt::format("Env::depot_dv_after: debris {} outside [0, {})", j, n_debris()));
  const Debris& deb = m_scenario.debris[j];
  double best = INFINITY;
  for (int d = 0; d < static_cast<int>(m_scenario.depots.size()); ++d)
    best = std::min(best, depot_cost_from(deb.orbit, deb.catalogue_index, t, d).dv);
  return best;
}

TransferPlan Env::depot_plan(int d) const {
  if (m_tanker) return coast_plan(m_orbit, m_time, 0.0);
  const CircularOrbit& depot = m_scenario.depots[d];
  if (const auto* leg = leg_to_depot(m_orbit_object, d))
    return plan_transfer(m_orbit, depot, m_time, m_config, *leg);
  return plan_transfer(m_orbit, depot, m_time, m_config);
}

TransferCost Env::direct_cost(int j) const {
  if (const auto* leg = leg_to(j))
    return kessler::transfer_cost(m_orbit, m_scenario.debris[j].orbit, m_time, m_config, *leg);
  return kessler::transfer_cost(m_orbit, m_scenario.debris[j].orbit, m_time, m_config);
}

void Env::ensure_transfers() const {
  if (m_cache.costs_ok) return;
  for (int j = 0; j < n_debris(); ++j) {
    m_cache.costs[j] = m_visited[j] ? TransferCost{0, 0} : direct_cost(j);
  }
  m_cache.costs_ok = true;
}

TransferPlan Env::transfer(int j) const {
  if (j < 0 || j >= n_debris())
    throw std::out_of_range(fmt::format("Env::transfer: debris {} outside [0, {})", j, n_debris()));
  if (const auto* leg = leg_to(j))
    return plan_transfer(m_orbit, m_scenario.debris[j].orbit, m_time, m_config, *leg);
  return plan_transfer(m_orbit, m_scenario.debris[j].orbit, m_time, m_config);
}

TransferCost Env::transfer_cost(int j) const {
  if (j < 0 || j >= n_debris())
    throw std::out_of_range(fmt::format("Env::transfer_cost: debris {} outside [0, {})", j, n_debris()));
  if (m_cache.costs_ok || m_visited[j]) {
    ensure_transfers();
    return m_cache.costs[j];
  }
  return direct_cost(j);
}

void Env::ensure_depots() const {
  if (m_cache.depot_index >= 0) return;
  double best = INFINITY;
  int bi = 0;
  for (int d = 0; d < static_cast<int>(m_scenario.depots.size()); ++d) {
    m_cache.depot_costs[d] = depot_cost(d);
    if (m_cache.depot_costs[d].dv < best) {
      best = m_cache.depot_costs[d].dv;
      bi = d;
    }
  }
  m_cache.depot_index = bi;
}

DepotChoice Env::nearest_depot() const {
  ensure_depots();
  return {m_cache.depot_index, m_cache.depot_costs[m_cache.depot_index]};
}

std::optional<TransferPlan> Env::action_plan(int action) const {
  const Action a = decode(action);
  switch (a.kind) {
    case ActionKind::visit: return transfer(a.debris);
    case ActionKind::refuel: {
      return depot_plan(nearest_depot().depot);
    }
    case ActionKind::ca_above:
    case ActionKind::ca_below: {
      const PendingHazard* h = hazard(a.debris);
      if (!h) return std::nullopt;
      const Detour& d = a.kind == ActionKind::ca_above ? h->above : h->below;
      if (!d.valid) return std::nullopt;
      return d.plan;
    }
  }
  return std::nullopt;
}

TransferCost Env::action_cost(int action) const {
  const Action a = decode(action);
  switch (a.kind) {
    case ActionKind::visit: return transfer_cost(a.debris);
    case ActionKind::refuel: {
      const TransferCost c = nearest_depot().cost;
      // no depot reachable: the service time alone (the action is unaffordable anyway)
      return {c.dv, (c.dv < INFINITY ? c.duration : 0.0) + m_config.depot.service_time_h * 3600.0};
    }
    case ActionKind::ca_above:
    case ActionKind::ca_below: {
      const PendingHazard* h = hazard(a.debris);
      if (!h) return {};
      const Detour& d = a.kind == ActionKind::ca_above ? h->above : h->below;
      if (!d.valid) return {};
      return d.plan.cost();
    }
  }
  return {};
}

bool Env::affordable(int action) const {
  if (!valid(action)) return false;
  const TransferCost c = action_cost(action);
  return c.dv <= m_fuel && m_time + c.duration <= m_config.t_max();
}

void Env::compute_mask() const {
  const int n = n_debris();
  std::fill(m_cache.mask.begin(), m_cache.mask.end(), 0);
  if (m_done) {
    m_cache.mask_ok = true;
    return;
  }
  const bool inf = m_config.env.mask_infeasible;
  const double tmax = m_config.t_max();
  auto feasible = [&](int action) {
    const TransferCost c = action_cost(action);
    return c.dv <= m_fuel && m_time + c.duration <= tmax;
  };
  if (inf) ensure_transfers();
  for (int j = 0; j < n; ++j) {
    const bool ok = !m_visited[j] && m_hazard_slot[j] < 0;
    m_cache.mask[j] = ok && (!inf || feasible(j));
  }
  m_cache.mask[n] = m_eligible && (!inf || feasible(n));
  const ActionSpace s = actions();
  for (const auto& h : m_pending) {
    const int j = h.debris;
    m_cache.mask[s.ca_above(j)] = h.above.valid && (!inf || feasible(s.ca_above(j)));
    m_cache.mask[s.ca_below(j)] = h.below.valid && (!inf || feasible(s.ca_below(j)));
  }
  m_cache.mask_ok = true;
}

const std::vector<std::uint8_t>& Env::action_mask() const {
  if (!m_cache.mask_ok) compute_mask();
  return m_cache.mask;
}

int Env::n_valid() const {
  const auto& m = action_mask();
  return static_cast<int>(std::count(m.begin(), m.end(), 1));
}

Rng Env::hazard_stream(int j) const { return hazard_stream(j, m_attempts[j]); }

Rng Env::hazard_stream(int j, int attempt) const {
  return Rng(derive_seed(m_hazard_seed ^ (0x9E37ULL * static_cast<std::uint64_t>(j + 1)), Stream::hazard_draw,
                         static_cast<std::uint64_t>(attempt)));
}

bool Env::hazard_on_attempt(int j, int attempt) const {
  if (attempt < 0 || attempt > 65535) throw std::out_of_range("Env::hazard_on_attempt: attempt out of range");
  Rng rng = hazard_stream(j, attempt);
  return rng.uniform() < m_config.hazard.probability;
}

void Env::set_attempts(int j, int attempt) {
  if (attempt < 0 || attempt > 65535) throw std::out_of_range("Env::set_attempts: attempt out of range");
  m_attempts.at(static_cast<std::size_t>(j)) = static_cast<std::uint16_t>(attempt);
}

void Env::draw_hazard(int j) {
  const TransferPlan nominal = transfer(j);
  Rng rng = hazard_stream(j);
  (void)rng.uniform();  // the Bernoulli draw (see step)
  PendingHazard h;
  h.debris = j;
  h.zone = draw_zone(nominal, m_config, rng);
  const auto& to = m_scenario.debris[j].orbit;
  h.above = find_detour(m_orbit, to, m_time, h.zone, true, m_config);
  h.below = find_detour(m_orbit, to, m_time, h.zone, false, m_config);
  m_hazard_slot[j] = static_cast<std::int16_t>(m_pending.size());
  m_pending.push_back(std::move(h));
  ++m_log.hazards_drawn;
  m_cache.mask_ok = false;
}

void Env::clear_hazards() {
  for (const auto& h : m_pending) m_hazard_slot[h.debris] = -1;
  m_pending.clear();
}

bool Env::collides_with_pending(const TransferPlan& p, int skip) const {
  const auto& hc = m_config.hazard;
  const Keepout k{hc.keepout_r_km, hc.keepout_t_km, hc.keepout_n_km};
  for (const auto& h : m_pending) {
    if (h.debris == skip) continue;
    if (closest_approach(p, h.zone, k, hc.sample_step_s, false, 1.0).metric <= 1.0) return true;
  }
  return false;
}

void Env::finish(StepResult& r, Reason why, double reward) {
  r.terminated = true;
  r.reason = why;
  r.reward = reward;
  m_done = true;
  m_reason = why;
  m_cache.mask_ok = false;
}

void Env::record(int action, const StepResult& r, bool executed) {
  if (!m_log.recording) return;
  TraceEntry e;
  e.action = action;
  e.label = action_label(action);
  e.executed = executed;
  e.dv = r.dv;
  e.duration = r.duration;
  e.fuel_after = fuel_fraction();
  e.time_after = m_time;
  e.hazard = r.hazard;
  e.reward = r.reward;
  e.reason = r.reason;
  m_log.trace.push_back(std::move(e));
}

void Env::execute(int action, const TransferPlan& plan, double duration, const CircularOrbit& target,
                  int target_depot, StepResult& r) {
  const Action a = decode(action);
  const double dv = plan.dv;
  m_applied = false;
  if (!plan.feasible || dv > m_fuel) {
    finish(r, Reason::fuel_exhausted, -m_config.reward.penalty);
    return;
  }
  if (m_time + duration > m_config.t_max()) {
    finish(r, Reason::time_exhausted, -m_config.reward.penalty);
    return;
  }
  // A CA detour was verified against its own zone; every other pending zone is checked here.
  const int own = (a.kind == ActionKind::ca_above || a.kind == ActionKind::ca_below) ? a.debris : -1;
  if (!m_pending.empty() && collides_with_pending(plan, own)) {
    ++m_log.collisions;
    finish(r, Reason::collision, -m_config.reward.collision);
    return;
  }
  m_applied = true;
  r.dv = dv;
  r.duration = duration;
  m_fuel -= dv;
  m_time += duration;
  m_log.total_dv += dv;
  if (!(a.kind == ActionKind::refuel && m_tanker)) {  // a tanker refuel leaves the servicer on its orbit
    m_orbit = target;
    m_orbit_object = a.kind == ActionKind::refuel ? -1 : m_scenario.debris[a.debris].catalogue_index;
    m_orbit_depot = target_depot;
    m_orbit_debris = a.kind == ActionKind::refuel ? -1 : a.debris;
  }
  clear_hazards();
  invalidate();
  if (m_log.recording) m_log.executed.push_back(plan);
  if (a.kind == ActionKind::refuel) {
    m_fuel = m_config.dv_max();
    m_eligible = false;
    ++m_log.refuels;
    m_log.refuel_times.push_back(m_time);
    r.reward = 0.0;
  } else {
    m_visited[a.debris] = 1;
    ++m_n_visited;
    m_eligible = true;
    m_log.mission_time = m_time;
    if (a.kind != ActionKind::visit) ++m_log.ca_maneuvers;
    r.reward = m_config.reward.visit;
  }
  if (m_n_visited == n_debris()) {
    const double rew = r.reward;
    finish(r, Reason::all_visited, rew);
  }
}

StepResult Env::step(int action) {
  if (m_done) throw std::logic_error("Env::step: the episode is over; call reset()");
  const Action a = decode(action);  // throws for an action outside the space
  StepResult r;
  ++m_steps;
  const bool ok = valid(action);
  bool executed = false;
  auto invalid = [&] { finish(r, Reason::invalid_action, -m_config.reward.penalty); };
  if (!ok && m_config.env.checked)
    throw std::invalid_argument(
        fmt::format("Env::step: action {} ({}) is masked", action, action_label(action)));
  if (!ok && m_config.env.enforce_mask) {
    invalid();
  } else {
    switch (a.kind) {
      case ActionKind::visit: {
        const int j = a.debris;
        if (m_visited[j]) {
          invalid();
          break;
        }
        if (m_hazard_slot[j] < 0) {
          // Draw number m_attempts[j] of Visit(j): the same for every strategy.
          Rng rng = hazard_stream(j);
          const bool drawn = rng.uniform() < m_config.hazard.probability;
          if (drawn) {
            draw_hazard(j);
            ++m_attempts[j];
            r.hazard = true;
            break;
          }
          ++m_attempts[j];
        }
        const TransferPlan p = transfer(j);
        executed = true;
        execute(action, p, p.duration, m_scenario.debris[j].orbit, -1, r);
        break;
      }
      case ActionKind::refuel: {
        if (!m_eligible) {
          invalid();
          break;
        }
        const int d = nearest_depot().depot;
        const double service = m_config.depot.service_time_h * 3600.0;
        // tanker: the servicer coasts on its orbit through the service (checked against pending zones)
        const TransferPlan p = m_tanker ? coast_plan(m_orbit, m_time, service) : depot_plan(d);
        executed = true;
        execute(action, p, m_tanker ? service : p.duration + service, m_scenario.depots[d], d, r);
        break;
      }
      case ActionKind::ca_above:
      case ActionKind::ca_below: {
        const PendingHazard* h = hazard(a.debris);
        const Detour* d = h ? (a.kind == ActionKind::ca_above ? &h->above : &h->below) : nullptr;
        if (!d || !d->valid) {
          invalid();
          break;
        }
        const TransferPlan p = d->plan;  // copy: executing clears the hazard
        executed = true;
        execute(action, p, p.duration, m_scenario.debris[a.debris].orbit, -1, r);
        break;
      }
    }
  }
  executed = executed && m_applied;
  if (!m_done && n_valid() == 0) finish(r, Reason::no_feasible_action, r.reward);
  if (!m_done && m_steps >= m_config.env.max_steps) {
    r.truncated = true;
    r.reason = Reason::step_limit;
    m_done = true;
    m_reason = Reason::step_limit;
    m_cache.mask_ok = false;
  }
  record(action, r, executed);
  return r;
}

void EpisodeLog::clear() {
  mission_time = total_dv = 0.0;
  refuels = ca_maneuvers = hazards_drawn = collisions = 0;
  refuel_times.clear();
  trace.clear();
  executed.clear();
}

std::string EpisodeLog::mission_string() const {
  std::string s;
  for (const auto& e : trace) {
    if (!e.executed) continue;
    if (!s.empty()) s += " -> ";
    s += e.label;
  }
  return s;
}

std::size_t Env::memory_bytes() const {
  std::size_t b = sizeof(Env);
  b += m_scenario.debris.capacity() * sizeof(Debris) + m_scenario.depots.capacity() * sizeof(CircularOrbit);
  b += m_attempts.capacity() * sizeof(std::uint16_t) + m_visited.capacity() +
       m_hazard_slot.capacity() * sizeof(std::int16_t);
  b += m_pending.capacity() * sizeof(PendingHazard);
  b += m_log.refuel_times.capacity() * sizeof(double);
  b += m_log.trace.capacity() * sizeof(TraceEntry) + m_log.executed.capacity() * sizeof(TransferPlan);
  b += (m_cache.costs.capacity() + m_cache.depot_costs.capacity()) * sizeof(TransferCost) +
       m_cache.mask.capacity();
  if (m_depot_legs)  // shared by clones, counted in full
    b += sizeof(DepotLegs) + (m_depot_legs->from_depot.capacity() + m_depot_legs->to_depot.capacity()) *
                                 sizeof(astro::HohmannPlaneChangeResult);
  return b;
}

}  // namespace kessler
