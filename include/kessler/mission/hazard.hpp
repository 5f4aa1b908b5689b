#pragma once
// Collision hazards and avoidance (MODEL.md section 5).

#include <cmath>

#include "kessler/mission/transfer.hpp"
#include "kessler/util/rng.hpp"

namespace kessler {

// A cubic zone, static in inertial space, with axes along the RTN frame of the nominal Hohmann
// arc at angle nu past departure.
struct Zone {
  Vec3 centre{0, 0, 0};
  Vec3 axis_r{1, 0, 0}, axis_t{0, 1, 0}, axis_n{0, 0, 1};
  double half = 2.5;    // half edge [km]
  double nu = 0.0;      // [rad] past departure
  double offset = 0.0;  // radial offset of the centre from the arc [km]
};

struct Keepout {
  double r = 5.0, t = 5.0, n = 5.0;  // semi-axes [km]
};

// Overlap metric of the keep-out ellipsoid centred at x with the zone: the distance, in the
// zone's axes scaled by the semi-axes, from x to the scaled box. Overlap iff metric <= 1.
[[nodiscard]] double overlap_metric(const Zone& z, const Keepout& k, const Vec3& x);

[[nodiscard]] Zone make_zone(const TransferPlan& nominal, double nu, double offset, double size);
// Draws nu ~ U[nu_min, nu_max] and offset ~ U[-offset_max, offset_max].
[[nodiscard]] Zone draw_zone(const TransferPlan& nominal, const Config& c, Rng& rng);

struct ClosestApproach {
  double metric = 1e300;  // smallest overlap metric found (<= 1: collision)
  double t = 0.0;         // when [s]
  int samples = 0;        // samples evaluated
  bool bounded = false;   // refinement skipped: the true minimum is known to exceed the cutoff
};

enum class Refine : unsigned char { none, exact };

// Closest approach of one Keplerian arc to the zone: samples every `step` seconds from the arc's
// start (only the samples that can lie near the zone: see docs/model.md), then refines around the
// best sample on the exact arc (Newton on the distance to the centre, then golden section on the
// metric). Refine::none returns the samples alone (to show what they miss). When a bound shows
// that refining can't find a metric at or below `cutoff`, it is skipped and the samples' minimum
// (above the cutoff) is returned with `bounded` set.
[[nodiscard]] ClosestApproach closest_approach(const Arc& arc, const Zone& z, const Keepout& k, double step,
                                               Refine refine = Refine::exact, double cutoff = INFINITY);
// Over the arcs of a plan that make the pass: the Hohmann leg and its correction, plus the
// phasing arc when include_phasing is set. The minimum is exact; with a cutoff, a minimum above
// it may be returned as any value above it (enough to decide "metric <= cutoff").
[[nodiscard]] ClosestApproach closest_approach(const TransferPlan& plan, const Zone& z, const Keepout& k,
                                               double step, bool include_phasing = false,
                                               double cutoff = INFINITY);

struct Detour {
  bool valid = false;
  double offset = 0.0;  // signed radial offset [km]
  TransferPlan plan;
  ClosestApproach clearance;
};

// The smallest offset (above: +, below: -) whose detour clears the zone: the first-order estimate
// (needed radial separation) / ((1 - cos nu) / 2), verified with the collision test and grown by
// detour_step_km up to max_detour_km.
[[nodiscard]] Detour find_detour(const CircularOrbit& from, const CircularOrbit& to, double t, const Zone& z,
                                 bool above, const Config& c);

}  // namespace kessler
