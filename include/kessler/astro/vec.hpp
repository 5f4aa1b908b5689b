#pragma once
// Three-vectors used throughout the library (Eigen fixed-size, no heap).

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace kessler::astro {

using Vec3 = Eigen::Vector3d;

}  // namespace kessler::astro
