// SPDX-License-Identifier: MIT
// Ray-casting helpers shared by the primitives (ray_cast.cpp) and the meshes (triangle_mesh.cpp).
#pragma once

#include "hal/sim/world.hpp"

namespace glossy::hal::sim::internal {

// Hits closer than this are the ray's own origin.
inline constexpr double kEps = 1e-9;

// Keeps `n` facing against the ray.
inline Vec3 Facing(const Vec3& n, const Vec3& dir) { return n.dot(dir) > 0 ? Vec3(-n) : n; }

// True when a hit at `t` is in range and closer than the one held (if any).
inline bool Better(double t, double max_range, const RayHit& hit, bool have) {
  return t > kEps && t <= max_range && (!have || t < hit.distance_m);
}

}  // namespace glossy::hal::sim::internal
