#pragma once
// Physical constants and unit conversions. Internal units: km, s, km/s, rad.

#include <numbers>

namespace kessler::astro {

inline constexpr double MU_EARTH = 398600.4418;  // km^3/s^2 (Vallado, WGS-84 value)
inline constexpr double R_EARTH = 6378.137;      // km, equatorial radius
inline constexpr double PI = std::numbers::pi;
inline constexpr double TWO_PI = 2.0 * std::numbers::pi;
inline constexpr double DEG = PI / 180.0;  // radians per degree
inline constexpr double SECONDS_PER_DAY = 86400.0;

}  // namespace kessler::astro
