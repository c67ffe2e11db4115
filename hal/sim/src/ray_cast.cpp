// SPDX-License-Identifier: MIT
// Ray casts against the world's primitives (plane, sphere, box, cylinder, tank wall) and the
// world as a whole.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "hal/sim/world.hpp"
#include "ray_math.hpp"

namespace glossy::hal::sim {
namespace {

using internal::Better;
using internal::Facing;
using internal::kEps;

bool CastPlane(const WorldObject& o, const Vec3& org, const Vec3& dir, double max_range,
               RayHit& hit) {
  const double den = dir.dot(o.normal);
  if (std::fabs(den) < 1e-12) return false;
  const double t = (o.center - org).dot(o.normal) / den;
  if (!Better(t, max_range, hit, false)) return false;
  hit.distance_m = t;
  hit.normal = Facing(o.normal, dir);
  return true;
}

bool CastSphere(const WorldObject& o, const Vec3& org, const Vec3& dir, double max_range,
                RayHit& hit) {
  const Vec3 oc = org - o.center;
  const double b = oc.dot(dir);
  const double c = oc.squaredNorm() - o.radius * o.radius;
  const double disc = b * b - c;
  if (disc < 0) return false;
  const double s = std::sqrt(disc);
  double t = -b - s;
  if (t <= kEps) t = -b + s;
  if (!Better(t, max_range, hit, false)) return false;
  hit.distance_m = t;
  hit.normal = Facing((org + t * dir - o.center) / o.radius, dir);
  return true;
}

bool CastBox(const WorldObject& o, const Vec3& org, const Vec3& dir, double max_range,
             RayHit& hit) {
  const Vec3 lo = o.rotation.transpose() * (org - o.center);
  const Vec3 ld = o.rotation.transpose() * dir;
  double t_near = -std::numeric_limits<double>::infinity();
  double t_far = std::numeric_limits<double>::infinity();
  int axis_near = 0, axis_far = 0;
  for (int a = 0; a < 3; ++a) {
    if (std::fabs(ld[a]) < 1e-15) {
      if (std::fabs(lo[a]) > o.half_size[a]) return false;
      continue;
    }
    double t0 = (-o.half_size[a] - lo[a]) / ld[a];
    double t1 = (o.half_size[a] - lo[a]) / ld[a];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_near) {
      t_near = t0;
      axis_near = a;
    }
    if (t1 < t_far) {
      t_far = t1;
      axis_far = a;
    }
    if (t_near > t_far) return false;
  }
  double t = t_near;
  int axis = axis_near;
  if (t <= kEps) {
    t = t_far;
    axis = axis_far;
  }
  if (!Better(t, max_range, hit, false)) return false;
  hit.distance_m = t;
  hit.normal = Facing(o.rotation.col(axis), dir);
  return true;
}

// Roots of the ray against the infinite cylinder |p_perp| = r around `axis` through `c`.
int CylinderRoots(const Vec3& c, const Vec3& axis, double r, const Vec3& org, const Vec3& dir,
                  double t[2]) {
  const Vec3 oc = org - c;
  const Vec3 d_perp = dir - dir.dot(axis) * axis;
  const Vec3 o_perp = oc - oc.dot(axis) * axis;
  const double a = d_perp.squaredNorm();
  if (a < 1e-15) return 0;
  const double b = o_perp.dot(d_perp);
  const double cc = o_perp.squaredNorm() - r * r;
  const double disc = b * b - a * cc;
  if (disc < 0) return 0;
  const double s = std::sqrt(disc);
  t[0] = (-b - s) / a;
  t[1] = (-b + s) / a;
  return 2;
}

bool CastCylinder(const WorldObject& o, const Vec3& org, const Vec3& dir, double max_range,
                  RayHit& hit) {
  bool have = false;
  double t[2];
  const int n = CylinderRoots(o.center, o.normal, o.radius, org, dir, t);
  for (int i = 0; i < n; ++i) {
    const Vec3 p = org + t[i] * dir - o.center;
    const double h = p.dot(o.normal);
    if (std::fabs(h) > o.half_height || !Better(t[i], max_range, hit, have)) continue;
    hit.distance_m = t[i];
    hit.normal = Facing((p - h * o.normal).normalized(), dir);
    have = true;
  }
  const double den = dir.dot(o.normal);
  if (std::fabs(den) > 1e-12) {
    for (double side : {-1.0, 1.0}) {
      const Vec3 cap = o.center + side * o.half_height * o.normal;
      const double tc = (cap - org).dot(o.normal) / den;
      const Vec3 p = org + tc * dir - cap;
      if (p.squaredNorm() > o.radius * o.radius || !Better(tc, max_range, hit, have)) continue;
      hit.distance_m = tc;
      hit.normal = Facing(o.normal, dir);
      have = true;
    }
  }
  return have;
}

bool CastCylinderWall(const WorldObject& o, const Vec3& org, const Vec3& dir, double max_range,
                      RayHit& hit) {
  bool have = false;
  double t[2];
  const int n = CylinderRoots(o.center, Vec3::UnitZ(), o.radius, org, dir, t);
  for (int i = 0; i < n; ++i) {
    const Vec3 p = org + t[i] * dir;
    if (p.z() < o.z_min || p.z() > o.z_max || !Better(t[i], max_range, hit, have)) continue;
    hit.distance_m = t[i];
    hit.normal = Facing(Vec3(p.x() - o.center.x(), p.y() - o.center.y(), 0).normalized(), dir);
    have = true;
  }
  return have;
}

}  // namespace

// ---------------------------------------------------------------- World

bool World::Cast(const Vec3& origin, const Vec3& dir, double max_range_m,
                 RayHit& hit) const noexcept {
  bool have = false;
  double range = max_range_m;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const WorldObject& o = objects[i];
    RayHit h;
    bool got = false;
    switch (o.type) {
      case WorldObject::Type::kPlane:
        got = CastPlane(o, origin, dir, range, h);
        break;
      case WorldObject::Type::kBox:
        got = CastBox(o, origin, dir, range, h);
        break;
      case WorldObject::Type::kSphere:
        got = CastSphere(o, origin, dir, range, h);
        break;
      case WorldObject::Type::kCylinder:
        got = CastCylinder(o, origin, dir, range, h);
        break;
      case WorldObject::Type::kCylinderWall:
        got = CastCylinderWall(o, origin, dir, range, h);
        break;
      case WorldObject::Type::kMesh:
        got = meshes[static_cast<std::size_t>(o.mesh)].Cast(origin, dir, range, h);
        break;
    }
    if (got && h.distance_m <= range) {
      hit = h;
      hit.object = static_cast<int>(i);
      range = h.distance_m;
      have = true;
    }
  }
  return have;
}

std::size_t World::TriangleCount() const noexcept {
  std::size_t n = 0;
  for (const TriangleMesh& m : meshes) n += m.TriangleCount();
  return n;
}

}  // namespace glossy::hal::sim
