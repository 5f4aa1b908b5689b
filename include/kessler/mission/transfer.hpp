#pragma once
// The transfer model of MODEL.md section 3: node wait, Hohmann with an optimally split plane
// change, optional radial detour with a coplanar correction Hohmann (section 5), and coplanar
// phasing with the best k revolutions.

#include <array>
#include <limits>
#include <vector>

#include "kessler/astro/maneuvers.hpp"
#include "kessler/mission/config.hpp"
#include "kessler/mission/orbit.hpp"

namespace kessler {

struct Burn {
  double t = 0.0;   // absolute scenario time [s]
  double dv = 0.0;  // magnitude [km/s]
  Vec3 position{0, 0, 0};
};

enum class ArcKind : unsigned char { wait, transfer, correction, phasing };

// A Keplerian coast between two burns, given by its state at t0.
struct Arc {
  ArcKind kind = ArcKind::wait;
  double t0 = 0.0, t1 = 0.0;
  Vec3 r0{0, 0, 0}, v0{0, 0, 0};
};

// What a transfer costs: total dv [km/s] (infinite when infeasible) and duration [s].
struct TransferCost {
  double dv = std::numeric_limits<double>::infinity();
  double duration = 0.0;
};

// A point of a Hohmann leg with the local RTN axes there.
struct LegPoint {
  Vec3 r, R, T, N;
};

struct TransferPlan {
  bool feasible = false;  // false when no phasing orbit satisfies the altitude limits
  double dv = std::numeric_limits<double>::infinity();  // total [km/s]
  double duration = 0.0;                                // t_wait + t_hohmann + t_correction + t_phasing [s]
  double t_start = 0.0;                                 // when the plan was made [s]
  double t_wait = 0.0, t_hohmann = 0.0, t_correction = 0.0, t_phasing = 0.0;
  double dv_hohmann = 0.0, dv_correction = 0.0, dv_phasing = 0.0;
  double theta = 0.0;    // angle between the planes [rad]
  double dtheta1 = 0.0;  // plane change at the first burn [rad]
  double detour = 0.0;   // radial offset of the Hohmann leg [km] (0: direct)
  int k = 0;             // phasing revolutions (0: none needed)
  bool catch_up = true;
  double lead = 0.0;                   // target's lead on arrival [rad]
  Vec3 d_depart{1, 0, 0};              // unit departure direction (a node)
  Vec3 h_transfer{0, 0, 1};            // unit normal of the Hohmann leg
  double r_depart = 0.0, r_leg = 0.0;  // departure radius, Hohmann-leg arrival radius
  std::array<Burn, 6> burns{};
  int n_burns = 0;
  std::array<Arc, 4> arcs{};
  int n_arcs = 0;

  [[nodiscard]] double t_end() const { return t_start + duration; }
  [[nodiscard]] TransferCost cost() const { return {dv, duration}; }
  [[nodiscard]] const Arc* arc(ArcKind kind) const;
  // Position on the plan at absolute time t (clamped to the plan's span).
  [[nodiscard]] Vec3 position(double t) const;
  // Point of the Hohmann leg at angle nu past departure, with the local RTN axes (columns).
  [[nodiscard]] LegPoint hohmann_point(double nu) const;
};

// Plans the rendezvous from circular orbit `from` to circular orbit `to` starting at time t.
// `detour` [km] raises (positive) or lowers (negative) the Hohmann leg's arrival radius, followed
// by a coplanar Hohmann back to the target radius.
[[nodiscard]] TransferPlan plan_transfer(const CircularOrbit& from, const CircularOrbit& to, double t,
                                         const Config& config, double detour = 0.0);
// The dv and duration of plan_transfer(from, to, t, config), bit-identical, without building the
// arcs and burns (the environment's per-step cost table).
[[nodiscard]] TransferCost transfer_cost(const CircularOrbit& from, const CircularOrbit& to, double t,
                                         const Config& config);
// The direct transfer's Hohmann leg, which depends on the two orbits' radii and planes only (not
// on the time): hohmann_plane_change(from.a, to.a, angle between the planes).
[[nodiscard]] astro::HohmannPlaneChangeResult transfer_leg(const CircularOrbit& from,
                                                           const CircularOrbit& to);
// plan_transfer and transfer_cost without a detour, given transfer_leg(from, to) (a cached value,
// Catalogue::leg): bit-identical results.
[[nodiscard]] TransferPlan plan_transfer(const CircularOrbit& from, const CircularOrbit& to, double t,
                                         const Config& config, const astro::HohmannPlaneChangeResult& leg);
[[nodiscard]] TransferCost transfer_cost(const CircularOrbit& from, const CircularOrbit& to, double t,
                                         const Config& config, const astro::HohmannPlaneChangeResult& leg);

// Coasting on circular orbit `orbit` from t for `duration` s with no burn: a feasible plan of zero dv
// with one wait arc (a tanker refuel: the servicer stays on its orbit while it is serviced).
[[nodiscard]] TransferPlan coast_plan(const CircularOrbit& orbit, double t, double duration);

struct PhasingChoice {
  bool feasible = false;
  int k = 0;
  bool catch_up = true;
  double dv = 0.0, time = 0.0, cost = std::numeric_limits<double>::infinity();
};
// Best phasing for a target leading by `lead` on circular radius r: minimises dv + lambda * time
// over k = 1..k_max in both families, within the altitude band. Exact (the cost is convex in k, so
// a descent from the small-lead optimum k* = sqrt(v lead / (3 pi lambda T)) finds the minimum).
[[nodiscard]] PhasingChoice best_phasing(double r, double lead, const Config& config);
// Reference implementation: every k of both families (tests and benchmarks only).
[[nodiscard]] PhasingChoice best_phasing_brute_force(double r, double lead, const Config& config);

// Lower bounds of the dv and of the time of the phasing that the model chooses (best_phasing, or
// none when the gap is under phasing_gap_km) for any lead in [lead_lo, lead_hi] (0 <= lo <= hi <
// 2 pi). For a fixed k and family the phasing dv and time are monotone in the lead, and so is
// the altitude band's feasibility; an option can be chosen somewhere in the interval only if its
// least cost there is at most the greatest cost of an option feasible throughout. The bound is
// the least endpoint value over those options (docs/bounds.md). Both are 0 when the interval
// holds a lead needing no phasing; dv is infinite when no option is feasible anywhere.
// `time_max` is at least the phasing time of any option the model can choose in the interval (0
// when none needs phasing there).
struct PhasingBound {
  double dv = 0.0, time = 0.0, time_max = 0.0;
};
[[nodiscard]] PhasingBound phasing_lower_bound(double r, double lead_lo, double lead_hi,
                                               const Config& config);

// The options behind that bound, one by one: each option (family and k, or none when the interval
// holds a lead needing no phasing) that the model can choose somewhere in [lead_lo, lead_hi], with
// its least dv there and the least and greatest time it takes there. Whatever the lead in the
// interval, the model's choice is one of them, inside its bounds; the bound above is their least
// dv and time and greatest time.
struct PhasingOption {
  static constexpr int NONE = -1;  // no phasing
  int id = NONE;                   // catch-up: k - 1, fall-back: k_max + k - 1
  double dv = 0.0, time = 0.0, time_max = 0.0;
};
void phasing_options(double r, double lead_lo, double lead_hi, const Config& config,
                     std::vector<PhasingOption>& out);
// The bound of a list of options: their least dv and time and greatest time (dv infinite and time
// 0 for an empty list: no option is feasible).
[[nodiscard]] PhasingBound fold(const std::vector<PhasingOption>& options);

}  // namespace kessler
