// Bounds (MODEL.md section 8, docs/bounds.md): the phasing and leg lower bounds against the model
// itself, the exact search against an exhaustive enumeration written here, and the upper bound
// against every episode of a test evaluation with hazards.
#include <fmt/core.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include "kessler/astro/elements.hpp"
#include "kessler/eval/bounds.hpp"
#include "kessler/plan/episode.hpp"
#include "kessler/plan/planner.hpp"
#include "kessler/plan/time_bound.hpp"
#include "kessler/util/rng.hpp"

using namespace kessler;

namespace {

std::shared_ptr<const Catalogue> catalogue() {
  static auto c = load_catalogue(Config{});
  return c;
}

Config small(const std::string& name, int n) {
  Config c = preset(name);
  c.scenario.n_debris = n;
  return c;
}

// The most debris any mission visits, by trying every affordable action in every state (no bound,
// no ordering): an independent reference for the exact search. With hazards on it is the most any
// action sequence of one trial visits, the Visits that draw a hazard included (a hazard left
// pending and another action chosen advances that debris's attempts, as a strategy that re-plans
// does): the reference for the per-trial search, which chooses the attempts after the fact.
int exhaustive(const Env& env) {
  int best = env.visited_count();
  if (env.done()) return best;
  for (int a = 0; a < env.n_actions(); ++a) {
    if (!env.affordable(a)) continue;
    Env next = env;
    next.step(a);
    best = std::max(best, exhaustive(next));
  }
  return best;
}

// A test evaluation (hazards on): greedy-greedy, MCTS (40 simulations), beam and random.
std::vector<EpisodeResult> test_episodes(Config c, int cases, int trials) {
  c.mcts.simulations = 40;
  EvalOptions eo;
  eo.jobs = 2;
  eo.progress = false;
  eo.params.mcts = c.mcts;
  eo.params.beam = c.beam;
  std::vector<EvalJob> jobs;
  for (const char* s : {"greedy-greedy", "mcts", "beam", "random"}) jobs.push_back({s, cases, trials, 0});
  return evaluate(c, jobs, eo);
}

Env hazard_free(const Config& c, std::uint64_t seed) {
  Env env(c, catalogue());
  env.reset(seed, 1);
  env.disable_hazards();
  env.set_recording(false);
  return env;
}

}  // namespace

// Reference: best_phasing (the model's own choice, itself checked against the brute force over
// every k in test_mission) sampled densely inside each interval.
TEST(Bounds, PhasingBoundsHoldInsideTheirIntervalAndAreTightAtAPoint) {
  const Config c = preset("paper");
  Rng rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const double r = 6378.137 + 650.0 + 200.0 * rng.uniform();
    const double lo = 0.01 + 6.2 * rng.uniform();
    const double hi = std::min(astro::TWO_PI - 1e-3, lo + 0.3 * rng.uniform());
    const PhasingBound b = phasing_lower_bound(r, lo, hi, c);
    // the cells of the time-expanded bound (every tenth interval: 1,024 cells each)
    const PhasingBound cb =
        trial % 10 == 0 ? PhasingCells(r, c).over(lo, hi) : PhasingBound{0.0, 0.0, INFINITY};
    // the options behind the bounds, one by one (and the cells' options every tenth interval)
    std::vector<PhasingOption> options, cell_options;
    phasing_options(r, lo, hi, c, options);
    if (trial % 10 == 0) PhasingCells(r, c).options_over(lo, hi, cell_options);
    auto holds = [&](const std::vector<PhasingOption>& list, int id, double dv, double time) {
      for (const PhasingOption& o : list)
        if (o.id == id) return dv >= o.dv - 1e-12 && time >= o.time - 1e-6 && time <= o.time_max + 1e-6;
      return false;
    };
    for (int k = 0; k <= 200; ++k) {
      const double lead = lo + (hi - lo) * k / 200.0;
      const double gap = 2.0 * r * std::sin(0.5 * lead);
      if (std::abs(gap) < c.transfer.phasing_gap_km) {
        EXPECT_EQ(b.dv, 0.0);
        ASSERT_TRUE(holds(options, PhasingOption::NONE, 0.0, 0.0)) << "r " << r << " lead " << lead;
        continue;
      }
      const PhasingChoice p = best_phasing(r, lead, c);
      if (!p.feasible) continue;
      // the model's choice is one of the options, inside that option's bounds
      const int id = (p.catch_up ? 0 : c.transfer.k_max) + p.k - 1;
      ASSERT_TRUE(holds(options, id, p.dv, p.time)) << "r " << r << " lead " << lead << " k " << p.k;
      if (trial % 10 == 0) {
        ASSERT_TRUE(holds(cell_options, id, p.dv, p.time)) << "cells: r " << r << " lead " << lead;
      }
      ASSERT_GE(p.dv, b.dv - 1e-12) << "r " << r << " lead " << lead << " in [" << lo << ", " << hi << "]";
      ASSERT_GE(p.time, b.time - 1e-6) << "r " << r << " lead " << lead;
      // and the greatest time any choice in the interval takes
      ASSERT_LE(p.time, b.time_max + 1e-6)
          << "r " << r << " lead " << lead << " in [" << lo << ", " << hi << "]";
      ASSERT_GE(p.dv, cb.dv - 1e-12) << "cells: r " << r << " lead " << lead;
      ASSERT_GE(p.time, cb.time - 1e-6) << "cells: r " << r << " lead " << lead;
      ASSERT_LE(p.time, cb.time_max + 1e-6) << "cells: r " << r << " lead " << lead;
    }
    // a single lead: the bound is the choice itself
    const PhasingChoice p = best_phasing(r, lo, c);
    const PhasingBound one = phasing_lower_bound(r, lo, lo, c);
    if (p.feasible && 2.0 * r * std::sin(0.5 * lo) >= c.transfer.phasing_gap_km) {
      EXPECT_NEAR(one.dv, p.dv, 1e-12);
      EXPECT_NEAR(one.time, p.time, 1e-6);
      EXPECT_NEAR(one.time_max, p.time, 1e-6);
    }
  }
}

// Reference: the model's transfer (plan_transfer, direct and with every detour offset) from random
// states of a real scenario; the servicer sits at the phase of the debris it is on.
TEST(Bounds, LegBoundsAreBelowEveryDirectAndDetourLegTheModelFlies) {
  const Config c = preset("paper");
  Env env(c, catalogue());
  env.reset(test_scenario_seed(3), 1);
  const Scenario& sc = env.scenario();
  const LegBounds direct(sc, c, false), any(sc, c, true);
  const int n = env.n_debris();
  Rng rng(11);
  int checked = 0, detours = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int from = static_cast<int>(rng.uniform() * (n + 1)), to = static_cast<int>(rng.uniform() * n);
    if (from == to) continue;
    const CircularOrbit& A = from < n ? sc.debris[from].orbit : sc.depots[0];
    const CircularOrbit& B = sc.debris[to].orbit;
    const double t = rng.uniform() * c.t_max();
    const TransferPlan p = plan_transfer(A, B, t, c);
    if (p.feasible && t + p.duration <= c.t_max()) {
      ASSERT_GE(p.dv, direct.dv(from, to, t)) << from << " -> " << to << " at " << t;
      ASSERT_GE(p.duration, direct.duration(from, to, t)) << from << " -> " << to << " at " << t;
      ASSERT_GE(p.dv, any.dv(from, to, t));
      // it arrives no earlier than the earliest arrival
      ASSERT_GE(t + p.duration, direct.arrive(from, to, t)) << from << " -> " << to << " at " << t;
      ++checked;
    }
    for (double dr : {-50.0, -31.5, -7.25, -0.25, 0.25, 3.0, 18.75, 50.0}) {
      const TransferPlan d = plan_transfer(A, B, t, c, dr);
      if (!d.feasible || t + d.duration > c.t_max()) continue;
      ASSERT_GE(d.dv, any.dv(from, to, t)) << from << " -> " << to << " at " << t << " detour " << dr;
      ASSERT_GE(d.duration, any.duration(from, to, t)) << from << " -> " << to << " detour " << dr;
      ASSERT_GE(t + d.duration, any.arrive(from, to, t)) << from << " -> " << to << " detour " << dr;
      ++detours;
    }
  }
  EXPECT_GT(checked, 100);
  EXPECT_GT(detours, 500);
  // Every 15 minutes of the horizon for a few pairs: departures just after a bucket starts are
  // bounded by that bucket's entries too (a detour bound once filed a group of crossings that
  // straddled two buckets under the earlier one only; the arrival check found it).
  int dense = 0;
  for (const auto& [from, to] : std::vector<std::pair<int, int>>{{42, 34}, {0, 1}, {7, 19}, {n, 5}}) {
    const CircularOrbit& A = from < n ? sc.debris[from].orbit : sc.depots[0];
    const CircularOrbit& B = sc.debris[to].orbit;
    for (double t = 0.0; t < c.t_max(); t += 900.0)
      for (double dr : {0.0, -50.0, -7.25, 18.75, 50.0}) {
        const TransferPlan d = plan_transfer(A, B, t, c, dr);
        if (!d.feasible || t + d.duration > c.t_max()) continue;
        ASSERT_GE(d.dv, any.dv(from, to, t)) << from << " -> " << to << " at " << t << " detour " << dr;
        ASSERT_GE(t + d.duration, any.arrive(from, to, t))
            << from << " -> " << to << " at " << t << " detour " << dr;
        if (dr == 0.0) {
          ASSERT_GE(t + d.duration, direct.arrive(from, to, t)) << from << " -> " << to << " at " << t;
        }
        ++dense;
      }
  }
  EXPECT_GT(dense, 2000);
  // the depot legs too
  for (int j = 0; j < n; ++j) {
    const double t = rng.uniform() * c.t_max();
    const TransferPlan p = plan_transfer(sc.debris[j].orbit, sc.depots[0], t, c);
    if (p.feasible && t + p.duration <= c.t_max()) {
      EXPECT_GE(p.dv, direct.dv(j, direct.depot_node(0), t));
      EXPECT_GE(t + p.duration, direct.arrive(j, direct.depot_node(0), t));
    }
  }
}

// Reference: the model's transfer (plan_transfer, direct and with detour offsets), planned from
// just before each crossing and from a third of a half orbit before it (the model waits for the
// crossing either way), against the time-expanded bound's table of departures: the direct leg is
// the model's own, every detour's dv is at least the table's and its arrival inside the table's
// interval (its upper end matters too: the bound puts a detour's child only in the windows it meets).
TEST(Bounds, DepartureLegsHoldEveryDirectAndDetourLegFromTheirCrossing) {
  const Config c = preset("paper");
  Env env(c, catalogue());
  env.reset(test_scenario_seed(3), 1);
  const Scenario& sc = env.scenario();
  const int n = env.n_debris();
  Rng rng(5);
  int direct = 0, detours = 0, narrow = 0, options = 0, narrow_options = 0;
  for (int pair = 0; pair < 30; ++pair) {
    const int from = static_cast<int>(rng.uniform() * (n + 1)), to = static_cast<int>(rng.uniform() * n);
    if (from == to) continue;
    const CircularOrbit& A = from < n ? sc.debris[from].orbit : sc.depots[0];
    const CircularOrbit& B = sc.debris[to].orbit;
    const PhasingCells cells(B.a, c);
    const DepartureLegs legs = departure_legs(A, B, c, true, &cells);
    ASSERT_FALSE(legs.coplanar);
    ASSERT_EQ(legs.detour_dv.size(), legs.dv.size());
    for (std::size_t k = 0; k < legs.dv.size(); k += 3) {
      const double tc = legs.t0 + static_cast<double>(k) * legs.half;
      for (double t : {std::max(0.0, tc - 0.5), tc - legs.half / 3.0}) {
        if (t < 0.0) continue;
        const TransferPlan p = plan_transfer(A, B, t, c);
        if (p.feasible) {
          ASSERT_GE(p.dv, legs.dv[k]) << from << " -> " << to << " crossing " << k;
          ASSERT_NEAR(p.dv, legs.dv[k], 1e-6);
          ASSERT_NEAR(t + p.duration, tc + legs.dur[k], 0.01) << from << " -> " << to << " crossing " << k;
          ++direct;
        }
        for (double dr : {-50.0, -31.5, -7.25, -0.25, 0.25, 3.0, 18.75, 50.0, 100.0 * rng.uniform() - 50.0}) {
          const TransferPlan d = plan_transfer(A, B, t, c, dr);
          if (!d.feasible) continue;
          ASSERT_GE(d.dv, legs.detour_dv[k]) << from << " -> " << to << " crossing " << k << " detour " << dr;
          ASSERT_GE(t + d.duration, tc + legs.detour_lo[k])
              << from << " -> " << to << " crossing " << k << " detour " << dr;
          ASSERT_LE(t + d.duration, tc + legs.detour_hi[k])
              << from << " -> " << to << " crossing " << k << " detour " << dr;
          // and inside one of the crossing's phasing options
          bool inside = false;
          for (std::uint32_t x = legs.detour_first[k]; x < legs.detour_first[k + 1] && !inside; ++x) {
            const DetourOption& o = legs.detour_options[x];
            inside = d.dv >= o.dv && t + d.duration >= tc + o.lo && t + d.duration <= tc + o.hi;
          }
          ASSERT_TRUE(inside) << from << " -> " << to << " crossing " << k << " detour " << dr;
          ++detours;
        }
        narrow += legs.detour_hi[k] - legs.detour_lo[k] < 3.0 * 3600.0;
        for (std::uint32_t x = legs.detour_first[k]; x < legs.detour_first[k + 1]; ++x) {
          ++options;
          narrow_options += legs.detour_options[x].hi - legs.detour_options[x].lo < 600.0;
        }
      }
    }
  }
  EXPECT_GT(direct, 1000);
  EXPECT_GT(detours, 8000);
  EXPECT_GT(narrow, direct / 2);  // the interval says something: mostly under three hours
  // an option's interval is the Hohmann part's spread and a sliver of one phasing orbit
  EXPECT_GT(narrow_options, 9 * options / 10);
  fmt::print(
      "{} direct legs, {} detours checked; {} detour intervals under 3 h; {} of {} options under 10 min\n",
      direct, detours, narrow, narrow_options, options);
}

// Reference: the model's own missions. Action sequences (random, or the least-dv affordable Visit)
// are flown in the environment, with hazards (p = 0.5) against the programme with detours and
// without against the one without; at every state on the way, with k more visits to come in that
// mission, the backward programme's need for k visits is at most the fuel there.
TEST(Bounds, FuelToGoIsBelowTheFuelOfEveryMissionFlown) {
  int states = 0, binding = 0;
  for (const char* name : {"paper", "tanker"})
    for (int n : {8, 50}) {
      Config c = small(name, n);
      c.hazard.probability = 0.5;
      Env start(c, catalogue());
      start.reset(test_scenario_seed(5), 1);
      const DepartureTable legs(start.scenario(), c);
      const int levels = n == 8 ? 8 : 24;
      const FuelToGo any(legs, c, true, levels), direct(legs, c, false, levels);
      ASSERT_TRUE(any.complete());
      ASSERT_EQ(any.levels(), levels + 1);
      // it says something: 24 visits from the start need most of the tank (the revisits it allows
      // make them possible at all), and more visits never need less
      if (n == 50 && std::string(name) == "paper") {
        EXPECT_GT(any.need(24, n, false, 0.0, 0.0), 0.5 * c.dv_max());
      }
      for (int m = 1; m <= levels; ++m) {
        ASSERT_GE(any.need(m, n, false, 0.0, 0.0), any.need(m - 1, n, false, 0.0, 0.0));
        ASSERT_LE(any.need(m, n, false, 0.0, 0.0), direct.need(m, n, false, 0.0, 0.0));  // detours only add
      }
      Rng rng(3);
      for (int ep = 0; ep < 24; ++ep) {
        const bool hazards = ep % 2 == 0, greedy = ep % 4 < 2;
        Env env(c, catalogue());
        env.reset(test_scenario_seed(5), 100 + static_cast<std::uint64_t>(ep));
        if (!hazards) env.disable_hazards();
        env.set_recording(false);
        struct State {
          int node;
          bool eligible;
          double time, fuel;
          int visits;
        };
        auto here = [&] {
          const int loc = env.location();
          return State{loc >= 0 ? loc : n - 1 - loc, env.refuel_eligible(), env.time(), env.fuel(),
                       env.visited_count()};
        };
        std::vector<State> path{here()};
        while (!env.done()) {
          std::vector<int> ok;
          int best = -1;
          double best_dv = INFINITY;
          for (int a = 0; a < env.n_actions(); ++a) {
            if (!env.affordable(a)) continue;
            ok.push_back(a);
            if (a < n && env.transfer_cost(a).dv < best_dv) {
              best_dv = env.transfer_cost(a).dv;
              best = a;
            }
          }
          if (ok.empty()) break;
          env.step(greedy && best >= 0 ? best : ok[static_cast<std::size_t>(rng.uniform() * ok.size())]);
          path.push_back(here());
        }
        const FuelToGo& g = hazards ? any : direct;
        for (const State& s : path) {
          const int k = env.visited_count() - s.visits;
          const double need = g.need(k, s.node, s.eligible, s.time, s.time);
          ASSERT_LE(need, s.fuel + 1e-6) << name << " n=" << n << " episode " << ep << " at " << s.time
                                         << " on " << s.node << " with " << k << " visits to come";
          ++states;
          binding += need > 0.5 * s.fuel;
        }
      }
    }
  EXPECT_GT(binding, 0);  // the need is not 0 everywhere
  fmt::print("{} states of flown missions checked; the need above half the fuel in {}\n", states, binding);
}

// Reference: the leg tables built pair by pair (each pair's crossings enumerated by itself, as the
// per-trial bounds and the benchmarks build them) against the tables bound_case builds from the
// case's one DepartureTable, entry by entry and bit for bit; the time-expanded bound from the
// table against the one that enumerates its own; a table of another scenario is refused.
TEST(Bounds, TablesFromTheSharedDeparturesEqualThoseBuiltPairByPair) {
  for (const char* name : {"paper", "coplanar-depot"}) {
    const Config c = small(name, 20);
    Env env(c, catalogue());
    env.reset(test_scenario_seed(3), 1);
    const DepartureTable departures(env.scenario(), c);
    ASSERT_EQ(departures.nodes(), env.n_debris() + static_cast<int>(env.scenario().depots.size()));
    for (bool detours : {false, true}) {
      const LegBounds own(env.scenario(), c, detours), shared(env.scenario(), departures, c, detours);
      int finite = 0;
      for (int b = 0; b < 28; ++b)
        for (int x = 0; x < own.nodes(); ++x)
          for (int y = 0; y < own.nodes(); ++y) {
            const double t = b * c.t_max() / 28;
            ASSERT_EQ(own.dv_at(x, y, b), shared.dv_at(x, y, b))
                << name << " " << x << " -> " << y << " " << b;
            ASSERT_EQ(own.duration_at(x, y, b), shared.duration_at(x, y, b));
            ASSERT_EQ(own.arrive(x, y, t), shared.arrive(x, y, t));
            finite += own.dv_at(x, y, b) < INFINITY;
          }
      EXPECT_GT(finite, 28 * env.n_debris() * env.n_debris() / 2) << name;
    }
    const TimeBoundResult a = time_expanded_bounds(env.scenario(), c),
                          b = time_expanded_bounds(departures, c);
    EXPECT_EQ(a.hazard_free, b.hazard_free) << name;
    EXPECT_EQ(a.every_trial, b.every_trial) << name;
    EXPECT_TRUE(a.complete && b.complete);
    EXPECT_GT(b.memory_bytes, 0u);
  }
  const Config c = preset("paper");
  Config small_c = small("paper", 8);
  Env big(c, catalogue()), little(small_c, catalogue());
  big.reset(test_scenario_seed(0), 1);
  little.reset(test_scenario_seed(0), 1);
  const DepartureTable other(little.scenario(), small_c);
  EXPECT_THROW((void)LegBounds(big.scenario(), other, c, true), std::invalid_argument);
}

// Reference: Kruskal's algorithm written here (every edge sorted, union-find), against the
// minimum spanning forest that forests() finds with Prim's algorithm; and the in-leg minima kept
// per node against the bound computed from scratch, for the children a search makes.
TEST(Bounds, ForestsEqualKruskalAndCachedInLegsChangeNoBound) {
  const Config c = preset("paper");
  Env env(c, catalogue());
  env.reset(test_scenario_seed(5), 1);
  const LegBounds lb(env.scenario(), c, true);
  const int n = env.n_debris();
  Rng rng(17);
  auto kruskal = [&](const std::vector<int>& nodes, int b, bool by_dv) {
    struct E {
      double w;
      int a, b;
    };
    std::vector<E> edges;
    for (std::size_t x = 0; x < nodes.size(); ++x)
      for (std::size_t y = x + 1; y < nodes.size(); ++y) {
        const int p = nodes[x], q = nodes[y];
        const double w = by_dv ? std::min(lb.dv_at(p, q, b), lb.dv_at(q, p, b))
                               : std::min(lb.duration_at(p, q, b), lb.duration_at(q, p, b));
        if (w < INFINITY) edges.push_back({w, static_cast<int>(x), static_cast<int>(y)});
      }
    std::sort(edges.begin(), edges.end(), [](const E& l, const E& r) { return l.w < r.w; });
    std::vector<int> parent(nodes.size());
    for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
    std::function<int(int)> find = [&](int x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
    std::vector<double> prefix(1, 0.0);
    for (const E& e : edges)
      if (find(e.a) != find(e.b)) {
        parent[find(e.a)] = find(e.b);
        prefix.push_back(prefix.back() + e.w);
      }
    return prefix;
  };
  int compared = 0;
  for (int trial = 0; trial < 60; ++trial) {
    RelaxedState s;
    s.time = rng.uniform() * 0.8 * c.t_max();
    s.fuel = c.dv_max() * rng.uniform();
    s.eligible = rng.uniform() < 0.5;
    for (int j = 0; j < n; ++j)
      if (rng.uniform() < 0.6) s.unvisited.push_back(j);
    if (s.unvisited.size() < 3) continue;
    s.node = rng.uniform() < 0.2 ? lb.depot_node(0) : s.unvisited[0];
    const Forests f = forests(lb, s.unvisited, s.time);
    const auto kd = kruskal(s.unvisited, lb.bucket(s.time), true);
    const auto kt = kruskal(s.unvisited, lb.bucket(s.time), false);
    ASSERT_EQ(f.dv.size(), kd.size());
    ASSERT_EQ(f.duration.size(), kt.size());
    for (std::size_t k = 0; k < kd.size(); ++k) {
      ASSERT_NEAR(f.dv[k], kd[k], 1e-12 * (1.0 + kd[k]));
      ASSERT_NEAR(f.duration[k], kt[k], 1e-9 * (1.0 + kt[k]));
    }
    // every child of s: a visit of one of its debris (or a refuel, nothing removed) a little later
    const InLegs in = in_legs(lb, s.unvisited, lb.bucket(s.time));
    for (int removed : {-1, s.unvisited[1], s.unvisited.back()}) {
      RelaxedState k = s;
      k.time = s.time + 3600.0 * rng.uniform() * (rng.uniform() < 0.3 ? 30.0 : 1.0);
      k.fuel = s.fuel * rng.uniform();
      if (removed >= 0) {
        k.node = removed;
        k.unvisited.erase(std::find(k.unvisited.begin(), k.unvisited.end(), removed));
      }
      ASSERT_EQ(remaining_visits_bound(lb, k, c, f, &in, removed), remaining_visits_bound(lb, k, c, f))
          << "trial " << trial << " removed " << removed;
      ++compared;
    }
  }
  EXPECT_GT(compared, 100);
}

// The exact search proves the optimum of small hazard-free cases; the exhaustive enumeration above
// must agree, in the depot and in the tanker regime.
TEST(Bounds, ExactSearchEqualsExhaustiveEnumerationOnSmallCases) {
  BoundOptions o;
  o.time_limit_s = 20.0;
  o.beam_width = 2;
  o.beam_depth = 1;        // a weak first mission, so the search has to find the best one itself
  o.time_windows_s = 0.0;  // and no time-expanded bound to start it at the optimum (checked below)
  int short_of_all = 0, found_by_search = 0, tight_time_bounds = 0;
  for (const char* name : {"paper", "tanker", "coplanar-depot"})
    for (int n : {5, 6, 8})
      for (int k = 0; k < 2; ++k) {
        if (n == 8 && std::string(name) == "tanker") continue;  // 8! orders x refuels: too many to enumerate
        const Config c = small(name, n);
        const std::uint64_t seed = test_scenario_seed(200 + k);
        const int truth = exhaustive(hazard_free(c, seed));
        const BoundResult r = bound_case(c, catalogue(), 200 + k, seed, o);
        SCOPED_TRACE(fmt::format("{} n={} case {}", name, n, 200 + k));
        EXPECT_TRUE(r.proven);
        EXPECT_EQ(r.best_known, truth);
        EXPECT_EQ(r.hazard_free_bound, truth);
        EXPECT_GE(r.upper_bound, truth);
        EXPECT_EQ(replay_hazard_free(c, catalogue(), seed, r.best_actions), truth);
        // the bounds that follow time, alone (bound_case takes the least of them and the others),
        // at a few window widths: the crossings a window can depart at are the delicate part
        const Env start = hazard_free(c, seed);
        const Scenario& sc = start.scenario();
        for (double w : {300.0, 900.0, 3600.0}) {
          TimeBoundOptions to;
          to.window_s = w;
          const TimeBoundResult tb = time_expanded_bounds(sc, c, to);
          const int direct = tb.hazard_free;
          EXPECT_GE(direct, truth) << "window " << w;
          EXPECT_GE(tb.every_trial, direct) << "window " << w;
          tight_time_bounds += direct == truth;
        }
        short_of_all += truth < n;
        found_by_search += r.best_source == "search";
      }
  EXPECT_GT(short_of_all, 3);  // the cases are not all "visit everything"
  fmt::print(
      "{} of the small cases cannot visit every debris, {} optima found by the search itself, "
      "{} of the time-expanded bounds equal to the optimum\n",
      short_of_all, found_by_search, tight_time_bounds);
}

// A best_from planner (kessler bound --best-from) starts the best known: beam 8 / 4 flown after
// greedy and a beam of width 1 is the row's source where it visits more than they and the search
// did not find more; the best known is never below its own hazard-free mission, and it replays.
TEST(Bounds, BestFromPlannersStartTheBestKnown) {
  BoundOptions o;
  o.time_limit_s = 1.0;  // the first missions do not depend on it
  o.beam_width = 1;
  o.beam_depth = 1;
  const Config c = small("paper", 50);
  BoundOptions with = o;
  with.best_from.push_back({"beam-8-4", [&c] { return std::make_unique<BeamSearch>(c.beam); }});
  int taken = 0;
  for (int k = 0; k < 3; ++k) {
    const std::uint64_t seed = test_scenario_seed(k);
    Env e = hazard_free(c, seed);
    BeamSearch beam(c.beam);
    play_episode(e, beam, 0);
    const int own = e.visited_count();
    const BoundResult r0 = bound_case(c, catalogue(), k, seed, o);
    const BoundResult r1 = bound_case(c, catalogue(), k, seed, with);
    SCOPED_TRACE(fmt::format("case {}: beam 8 / 4 {}, without it {} from {}, with it {} from {}", k, own,
                             r0.best_known, r0.best_source, r1.best_known, r1.best_source));
    EXPECT_GE(r1.best_known, own);
    EXPECT_EQ(replay_hazard_free(c, catalogue(), seed, r1.best_actions), r1.best_known);
    if (r1.best_source == "beam-8-4") {
      EXPECT_EQ(r1.best_known, own);
      ++taken;
    } else if (r1.best_source != "search") {  // greedy or the narrow beam: at least as good
      EXPECT_GE(r1.best_known, own);
    }
    if (own > r0.best_known) {  // more than greedy, the narrow beam and r0's search
      EXPECT_TRUE(r1.best_source == "beam-8-4" || (r1.best_source == "search" && r1.best_known > own));
    }
    EXPECT_LE(r1.best_known, r1.hazard_free_bound);
  }
  EXPECT_GT(taken, 0);
  fmt::print("beam 8 / 4 is the best known's source in {} of 3 cases\n", taken);
}

// No episode of any strategy, hazards included, exceeds its case's upper bound.
TEST(Bounds, NoEpisodeOfAnyStrategyExceedsTheUpperBound) {
  BoundOptions o;
  o.time_limit_s = 2.0;
  o.beam_width = 4;
  o.beam_depth = 2;
  for (const char* name : {"paper", "tanker"})
    for (int n : {8, 50}) {
      const Config c = small(name, n);
      const int cases = n == 8 ? 4 : 2, trials = n == 8 ? 4 : 2;
      const auto episodes = test_episodes(c, cases, trials);
      BoundJob bj;
      bj.cases = cases;
      bj.jobs = 2;
      bj.progress = false;
      bj.options = o;
      const auto bounds = bound_cases(c, bj);
      // the time-expanded bound alone (at 2 s per case bound_case stops it before it ends for n = 50;
      // on tanker with n = 50 it takes tens of seconds: left out here)
      std::vector<int> time_bound(cases, n);
      for (int k = 0; k < cases && !(n == 50 && std::string(name) == "tanker"); ++k) {
        const TimeBoundResult tb = time_expanded_bounds(hazard_free(c, test_scenario_seed(k)).scenario(), c);
        ASSERT_TRUE(tb.complete);
        if (n == 50) {
          EXPECT_LT(tb.every_trial, 25) << "paper case " << k;
        }  // 13-17 on the first test cases
        time_bound[k] = tb.every_trial;
      }
      for (const auto& e : episodes) {
        const BoundResult& b = bounds[e.test_case];
        ASSERT_LE(e.debris_visited, b.upper_bound)
            << name << " n=" << n << " " << e.strategy << " case " << e.test_case << " trial " << e.trial;
        ASSERT_LE(e.debris_visited, time_bound[e.test_case])
            << name << " n=" << n << " " << e.strategy << " case " << e.test_case << " trial " << e.trial;
        ASSERT_GE(b.upper_bound, b.best_known);
        ASSERT_GE(b.hazard_free_bound, b.best_known);
      }
    }
}

// On small cases with hazards (probability raised so that detours matter), per trial: the search's
// best sequence replays to what it claims, is at most the exhaustive optimum, and its bound is at
// least that optimum; when proven, all three agree.
TEST(Bounds, TrialSearchEqualsExhaustiveEnumerationWithHazards) {
  BoundOptions o;
  o.time_limit_s = 30.0;
  int trials = 0, proven = 0, above_hazard_free = 0, with_detour = 0, case_bound_tight = 0;
  for (const char* name : {"paper", "tanker"})
    for (int n : {4, 5})
      for (int k = 0; k < 2; ++k) {
        Config c = small(name, n);
        c.hazard.probability = 0.5;
        const std::uint64_t seed = test_scenario_seed(300 + k);
        const std::vector<std::uint64_t> hs = {11, 12, 13};
        const auto res = bound_trials(c, catalogue(), 300 + k, seed, hs, o);
        ASSERT_EQ(res.size(), hs.size());
        const int hazard_free_truth = exhaustive(hazard_free(c, seed));
        const int time_bound = time_expanded_bounds(hazard_free(c, seed).scenario(), c).every_trial;
        // the case's bound for every trial (its searches over every trial at once included)
        const BoundResult cb = bound_case(c, catalogue(), 300 + k, seed, o);
        for (std::size_t t = 0; t < hs.size(); ++t) {
          SCOPED_TRACE(fmt::format("{} n={} case {} hazard seed {}", name, n, 300 + k, hs[t]));
          Env env(c, catalogue());
          env.reset(seed, hs[t]);
          env.set_recording(false);
          const int truth = exhaustive(env);
          const auto& r = res[t];
          std::string mission;
          EXPECT_EQ(replay_trial(c, catalogue(), seed, hs[t], r.best_actions, &mission), r.best_known);
          EXPECT_EQ(mission, r.mission);
          EXPECT_LE(r.best_known, truth);
          EXPECT_GE(r.upper_bound, truth);
          EXPECT_GE(time_bound, truth);  // the time-expanded bound with detours holds for every trial
          EXPECT_GE(cb.upper_bound, truth);
          case_bound_tight += cb.upper_bound == cb.hazard_free_bound;
          EXPECT_TRUE(r.proven) << r.best_known << " " << r.upper_bound << " " << truth << " " << r.mission;
          if (r.proven) { EXPECT_EQ(r.best_known, truth); }
          ++trials;
          proven += r.proven;
          above_hazard_free += truth > hazard_free_truth;
          with_detour += mission.find("CA_") != std::string::npos;
        }
      }
  fmt::print(
      "{} trials, {} proven, {} above the hazard-free optimum, {} best missions with a detour, {} with the "
      "case's bound for every trial at its hazard-free bound\n",
      trials, proven, above_hazard_free, with_detour, case_bound_tight);
  EXPECT_GT(with_detour, 0);  // the detours are searched, not only the direct legs
}

// No episode of any strategy exceeds its trial's bound, and trials.csv round-trips.
TEST(Bounds, NoEpisodeExceedsItsTrialBoundAndTrialsCsvRoundTrips) {
  for (const char* name : {"paper", "tanker"}) {
    const Config c = small(name, 8);
    const auto episodes = test_episodes(c, 3, 3);
    BoundJob bj;
    bj.cases = 3;
    bj.jobs = 2;
    bj.progress = false;
    bj.options.time_limit_s = 9.0;
    const auto rows = bound_cases_trials(c, bj, 3);
    ASSERT_EQ(rows.size(), 9U);
    const auto gaps = trial_gaps(episodes, rows);
    ASSERT_EQ(gaps.size(), 4U);
    for (const auto& g : gaps) {
      EXPECT_EQ(g.episodes, 9) << g.strategy;
      EXPECT_EQ(g.above_bound, 0) << name << " " << g.strategy;
      EXPECT_GE(g.upper_bound, g.avg);
    }
    for (const auto& r : rows)
      EXPECT_EQ(replay_trial(c, catalogue(), r.scenario_seed, r.hazard_seed, r.best_actions), r.best_known);
    const auto dir = std::filesystem::temp_directory_path() / "kessler_trials_test";
    std::filesystem::create_directories(dir);
    const std::string path = (dir / "trials.csv").string();
    write_atomic(path, trials_csv(rows, 9.0));
    double limit = 0;
    const auto back = read_trials_csv(path, &limit);
    EXPECT_EQ(limit, 9.0);
    ASSERT_EQ(back.size(), rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
      EXPECT_EQ(back[i].best_actions, rows[i].best_actions);
      EXPECT_EQ(back[i].mission, rows[i].mission);
      EXPECT_EQ(back[i].upper_bound, rows[i].upper_bound);
      EXPECT_EQ(back[i].hazard_seed, rows[i].hazard_seed);
    }
    {
      std::ofstream out(path, std::ios::app);
      out << "5,0,1,2,9,8,0,-1,1.0,1,9,0 1,\"DEBRIS_0\"\n";  // a bound below the best known
    }
    try {
      (void)read_trials_csv(path);
      FAIL() << "a malformed trials.csv row was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(fmt::format("{}:{}", path, rows.size() + 2)), std::string::npos)
          << e.what();
    }
  }
}

TEST(Bounds, CsvRoundTripGapsAndBadInput) {
  BoundResult a;
  a.test_case = 3;
  a.scenario_seed = test_scenario_seed(3);
  a.best_known = 9;
  a.best_source = "search";
  a.hazard_free_bound = 9;
  a.proven = true;
  a.upper_bound = 12;
  a.mission = "DEBRIS_1 -> REFUEL -> DEBRIS_2";
  const auto dir = std::filesystem::temp_directory_path() / "kessler_bounds_test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "bounds.csv").string();
  write_atomic(path, bounds_csv({a}, 60.0));
  double limit = 0;
  const auto back = read_bounds_csv(path, &limit);
  ASSERT_EQ(back.size(), 1U);
  EXPECT_EQ(limit, 60.0);
  EXPECT_EQ(back[0].best_known, 9);
  EXPECT_EQ(back[0].upper_bound, 12);
  EXPECT_TRUE(back[0].proven);
  EXPECT_EQ(back[0].mission, a.mission);
  // gaps: a strategy averaging 7.5 on case 3
  StrategySummary s;
  s.strategy = "greedy-greedy";
  s.per_case.push_back({3, 7.5, 7, 8});
  const auto g = strategy_gaps({s}, back);
  EXPECT_DOUBLE_EQ(g[0].gap_best, 1.5);
  EXPECT_DOUBLE_EQ(g[0].gap_bound, 4.5);
  s.per_case[0].test_case = 4;
  EXPECT_THROW((void)strategy_gaps({s}, back), std::invalid_argument);
  // a malformed row names the file and line
  {
    std::ofstream out(path, std::ios::app);
    out << "4,1000004,x,greedy,9,1,12,1,3,1.0,1,1,1.0,60,\"DEBRIS_1\"\n";
  }
  try {
    (void)read_bounds_csv(path);
    FAIL() << "a malformed row was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bounds.csv:3"), std::string::npos) << e.what();
  }
  // a row with a field too few (the mission left out) is named with its field count
  write_atomic(path, bounds_csv({a}, 60.0) + "4,1000004,9,greedy,9,1,12,1,3,1.0,1,1,1.0,60\n");
  try {
    (void)read_bounds_csv(path);
    FAIL() << "a short row was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bounds.csv:3: expected 15 fields, found 14"), std::string::npos)
        << e.what();
  }
  BoundOptions o;
  o.time_limit_s = 0.0;
  EXPECT_THROW((void)bound_case(preset("paper"), catalogue(), 0, test_scenario_seed(0), o),
               std::invalid_argument);
  BoundJob bj;
  bj.options.time_limit_s = -1.0;
  EXPECT_THROW((void)bound_cases(preset("paper"), bj), std::invalid_argument);
  std::filesystem::remove_all(dir);
}
