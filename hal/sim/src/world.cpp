// SPDX-License-Identifier: MIT
#include "sim/world.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>
#include <sstream>

#include "geometry/se3.hpp"
#include "io/file.hpp"
#include "io/json.hpp"

namespace glossy::sim {
namespace {

// Largest coordinate, size or angle a world file may give (1,000 km or degrees): beyond any
// harbour, and small enough that ray casting stays accurate in double.
constexpr double kMaxWorldExtent_m = 1e6;

using nlohmann::json;
constexpr double kEps = 1e-9;

// Keeps `n` facing against the ray.
Vec3 Facing(const Vec3& n, const Vec3& dir) { return n.dot(dir) > 0 ? Vec3(-n) : n; }

bool Better(double t, double max_range, const RayHit& hit, bool have) {
  return t > kEps && t <= max_range && (!have || t < hit.distance_m);
}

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

bool SlabHit(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, const Eigen::Vector3f& org,
             const Eigen::Vector3f& inv, float t_max) {
  float t0 = 0.0F, t1 = t_max;
  for (int a = 0; a < 3; ++a) {
    float n = (lo[a] - org[a]) * inv[a];
    float f = (hi[a] - org[a]) * inv[a];
    if (n > f) std::swap(n, f);
    t0 = std::max(t0, n);
    t1 = std::min(t1, f);
    if (t0 > t1) return false;
  }
  return true;
}

// ---------------------------------------------------------------- JSON helpers

struct Ctx {
  const std::string& source;
  Status error;
  bool Fail(const std::string& path, const char* what) {
    if (error.ok()) {
      const char* p = path.c_str();
      if (*p == '.') ++p;  // paths are built as ".objects[3].radius"; print "objects[3].radius"
      error = Status::Error(ErrorCode::kParseError, "%s: %s: %s", source.c_str(), p, what);
    }
    return false;
  }
};

bool Number(Ctx& c, const json& j, const std::string& path, double& out) {
  if (!j.is_number()) return c.Fail(path, "must be a number");
  out = j.get<double>();
  if (!std::isfinite(out)) return c.Fail(path, "must be finite");
  if (std::fabs(out) > kMaxWorldExtent_m) return c.Fail(path, "must lie within +-1e6 (m or deg)");
  return true;
}

bool Member(Ctx& c, const json& obj, const std::string& path, const char* key, double& out,
            bool required = true) {
  auto it = obj.find(key);
  if (it == obj.end()) return required ? c.Fail(path + "." + key, "missing") : true;
  return Number(c, *it, path + "." + key, out);
}

bool Vector(Ctx& c, const json& obj, const std::string& path, const char* key, int n, double* out,
            bool required = true) {
  auto it = obj.find(key);
  const std::string p = path + "." + key;
  if (it == obj.end()) return required ? c.Fail(p, "missing") : true;
  if (!it->is_array() || static_cast<int>(it->size()) != n) {
    return c.Fail(p, n == 2 ? "must be an array of 2 numbers" : "must be an array of 3 numbers");
  }
  for (int i = 0; i < n; ++i) {
    if (!Number(c, (*it)[static_cast<std::size_t>(i)], p + "[" + std::to_string(i) + "]", out[i]))
      return false;
  }
  return true;
}

bool OnlyKeys(Ctx& c, const json& obj, const std::string& path,
              std::initializer_list<const char*> keys) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool known = false;
    for (const char* k : keys) known = known || it.key() == k;
    if (!known) return c.Fail(path + "." + io::Abbreviate(it.key()), "unknown key");
  }
  return true;
}

// "inside the box" (sphere, cylinder) when `p` lies in the closed solid `o`, else nullptr.
// Planes, tank walls and meshes are two-sided surfaces here (the ray casts treat them so), with no
// inside to start in.
const char* StartInside(const WorldObject& o, const Vec3& p) {
  switch (o.type) {
    case WorldObject::Type::kSphere:
      return (p - o.center).norm() <= o.radius ? "inside the sphere" : nullptr;
    case WorldObject::Type::kBox: {
      const Vec3 q = o.rotation.transpose() * (p - o.center);
      return (q.array().abs() <= o.half_size.array()).all() ? "inside the box" : nullptr;
    }
    case WorldObject::Type::kCylinder: {
      const Vec3 d = p - o.center;
      const double along = d.dot(o.normal);
      return std::fabs(along) <= o.half_height && (d - along * o.normal).norm() <= o.radius
                 ? "inside the cylinder"
                 : nullptr;
    }
    case WorldObject::Type::kPlane:
    case WorldObject::Type::kCylinderWall:
    case WorldObject::Type::kMesh:
      return nullptr;
  }
  return nullptr;
}

Mat3 YawPitchRoll(double yaw_deg, double pitch_deg, double roll_deg) {
  constexpr double d = std::numbers::pi / 180.0;
  return geometry::FromEulerZYX(roll_deg * d, pitch_deg * d, yaw_deg * d);
}

bool ParseObject(Ctx& c, const json& j, const std::string& p, const std::string& base_dir,
                 World& w) {
  if (!j.is_object()) return c.Fail(p, "must be an object");
  auto type_it = j.find("type");
  if (type_it == j.end() || !type_it->is_string())
    return c.Fail(p + ".type", "missing or not a string");
  const std::string type = type_it->get<std::string>();
  WorldObject o;
  double v[3] = {0, 0, 0};
  if (type == "plane") {
    if (!OnlyKeys(c, j, p, {"type", "point", "normal"})) return false;
    o.type = WorldObject::Type::kPlane;
    if (!Vector(c, j, p, "point", 3, v)) return false;
    o.center = Vec3(v[0], v[1], v[2]);
    if (!Vector(c, j, p, "normal", 3, v)) return false;
    o.normal = Vec3(v[0], v[1], v[2]);
    if (o.normal.norm() < 1e-9) return c.Fail(p + ".normal", "must not be zero");
    o.normal.normalize();
  } else if (type == "box") {
    if (!OnlyKeys(c, j, p, {"type", "center", "size", "yaw_deg", "pitch_deg", "roll_deg"}))
      return false;
    o.type = WorldObject::Type::kBox;
    if (!Vector(c, j, p, "center", 3, v)) return false;
    o.center = Vec3(v[0], v[1], v[2]);
    if (!Vector(c, j, p, "size", 3, v)) return false;
    if (v[0] <= 0 || v[1] <= 0 || v[2] <= 0) return c.Fail(p + ".size", "must be positive");
    o.half_size = 0.5 * Vec3(v[0], v[1], v[2]);
    double yaw = 0, pitch = 0, roll = 0;
    if (!Member(c, j, p, "yaw_deg", yaw, false) || !Member(c, j, p, "pitch_deg", pitch, false) ||
        !Member(c, j, p, "roll_deg", roll, false))
      return false;
    o.rotation = YawPitchRoll(yaw, pitch, roll);
  } else if (type == "sphere") {
    if (!OnlyKeys(c, j, p, {"type", "center", "radius"})) return false;
    o.type = WorldObject::Type::kSphere;
    if (!Vector(c, j, p, "center", 3, v) || !Member(c, j, p, "radius", o.radius)) return false;
    o.center = Vec3(v[0], v[1], v[2]);
    if (o.radius <= 0) return c.Fail(p + ".radius", "must be positive");
  } else if (type == "cylinder") {
    if (!OnlyKeys(c, j, p, {"type", "center", "radius", "height", "axis"})) return false;
    o.type = WorldObject::Type::kCylinder;
    double height = 0;
    if (!Vector(c, j, p, "center", 3, v) || !Member(c, j, p, "radius", o.radius) ||
        !Member(c, j, p, "height", height))
      return false;
    o.center = Vec3(v[0], v[1], v[2]);
    double a[3] = {0, 0, 1};
    if (!Vector(c, j, p, "axis", 3, a, false)) return false;
    o.normal = Vec3(a[0], a[1], a[2]);
    if (o.radius <= 0) return c.Fail(p + ".radius", "must be positive");
    if (height <= 0) return c.Fail(p + ".height", "must be positive");
    if (o.normal.norm() < 1e-9) return c.Fail(p + ".axis", "must not be zero");
    o.normal.normalize();
    o.half_height = 0.5 * height;
  } else if (type == "cylinder_wall") {
    if (!OnlyKeys(c, j, p, {"type", "center", "radius", "z_min", "z_max"})) return false;
    o.type = WorldObject::Type::kCylinderWall;
    if (!Vector(c, j, p, "center", 2, v) || !Member(c, j, p, "radius", o.radius) ||
        !Member(c, j, p, "z_min", o.z_min) || !Member(c, j, p, "z_max", o.z_max))
      return false;
    o.center = Vec3(v[0], v[1], 0);
    if (o.radius <= 0) return c.Fail(p + ".radius", "must be positive");
    if (!(o.z_min < o.z_max)) return c.Fail(p + ".z_max", "must exceed z_min");
  } else if (type == "mesh") {
    if (!OnlyKeys(c, j, p,
                  {"type", "file", "position", "yaw_deg", "pitch_deg", "roll_deg", "scale"}))
      return false;
    o.type = WorldObject::Type::kMesh;
    auto f = j.find("file");
    if (f == j.end() || !f->is_string()) return c.Fail(p + ".file", "missing or not a string");
    double pos[3] = {0, 0, 0}, yaw = 0, pitch = 0, roll = 0, scale = 1;
    if (!Vector(c, j, p, "position", 3, pos, false) || !Member(c, j, p, "yaw_deg", yaw, false) ||
        !Member(c, j, p, "pitch_deg", pitch, false) || !Member(c, j, p, "roll_deg", roll, false) ||
        !Member(c, j, p, "scale", scale, false))
      return false;
    if (scale <= 0) return c.Fail(p + ".scale", "must be positive");
    std::filesystem::path file = f->get<std::string>();
    if (file.is_relative()) file = std::filesystem::path(base_dir) / file;
    std::vector<Vec3> corners;
    Status s = ReadMesh(file.string(), corners);
    if (!s.ok()) {
      return c.Fail(p + ".file", s.c_str());
    }
    const Mat3 R = YawPitchRoll(yaw, pitch, roll);
    const Vec3 t(pos[0], pos[1], pos[2]);
    for (Vec3& q : corners) {
      q = R * (scale * q) + t;
      if (!(q.array().abs() <= kMaxWorldExtent_m).all())
        return c.Fail(p, "a transformed mesh vertex lies beyond +-1e6 m");
    }
    o.mesh = static_cast<int>(w.meshes.size());
    w.meshes.emplace_back().Build(std::move(corners));
  } else {
    return c.Fail(p + ".type", "unknown type (plane, box, sphere, cylinder, cylinder_wall, mesh)");
  }
  w.objects.push_back(o);
  return true;
}

}  // namespace

// ---------------------------------------------------------------- TriangleMesh

void TriangleMesh::Build(std::vector<Vec3> corners) {
  corners_ = std::move(corners);
  const auto count = static_cast<std::uint32_t>(corners_.size() / 3);
  order_.resize(count);
  std::vector<Vec3> centroid(count);
  for (std::uint32_t i = 0; i < count; ++i) {
    order_[i] = i;
    centroid[i] = (corners_[3 * i] + corners_[3 * i + 1] + corners_[3 * i + 2]) / 3.0;
  }
  nodes_.clear();
  nodes_.reserve(2 * count + 1);
  centre_.setZero();
  for (const Vec3& c : centroid) centre_ += c / static_cast<double>(count);
  if (count > 0) BuildNode(0, count, centroid);
}

std::uint32_t TriangleMesh::BuildNode(std::uint32_t begin, std::uint32_t end,
                                      std::vector<Vec3>& centroid) {
  const auto index = static_cast<std::uint32_t>(nodes_.size());
  nodes_.emplace_back();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (std::uint32_t i = begin; i < end; ++i) {
    for (int k = 0; k < 3; ++k) {
      lo = lo.cwiseMin(corners_[3 * order_[i] + static_cast<std::uint32_t>(k)]);
      hi = hi.cwiseMax(corners_[3 * order_[i] + static_cast<std::uint32_t>(k)]);
    }
  }
  // Boxes are stored relative to the mesh's centre (float keeps ~1 µm resolution there even in
  // UTM-sized world coordinates), padded so they never cut the double-precision triangles.
  const Eigen::Vector3d rlo = lo - centre_, rhi = hi - centre_;
  const double pad = 1e-6 * (1.0 + std::max(rlo.cwiseAbs().maxCoeff(), rhi.cwiseAbs().maxCoeff()));
  nodes_[index].lo = (rlo.array() - pad).cast<float>();
  nodes_[index].hi = (rhi.array() + pad).cast<float>();
  if (end - begin <= 4) {
    nodes_[index].first = begin;
    nodes_[index].count = static_cast<std::uint16_t>(end - begin);
    return index;
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  const std::uint32_t mid = begin + (end - begin) / 2;
  std::nth_element(
      order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
      [&](std::uint32_t a, std::uint32_t b) { return centroid[a][axis] < centroid[b][axis]; });
  BuildNode(begin, mid, centroid);
  const std::uint32_t right = BuildNode(mid, end, centroid);
  nodes_[index].first = right;
  nodes_[index].count = 0;
  return index;
}

bool TriangleMesh::Cast(const Vec3& origin, const Vec3& dir, double max_range_m,
                        RayHit& hit) const noexcept {
  if (nodes_.empty()) return false;
  const Eigen::Vector3f org = (origin - centre_).cast<float>();
  Eigen::Vector3f inv;
  for (int a = 0; a < 3; ++a) {
    inv[a] = std::fabs(dir[a]) > 1e-12 ? static_cast<float>(1.0 / dir[a])
                                       : std::copysign(1e30F, static_cast<float>(dir[a]) + 0.0F);
  }
  bool have = false;
  double best = max_range_m;
  std::uint32_t stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (!SlabHit(node.lo, node.hi, org, inv, static_cast<float>(best) + 1e-4F)) continue;
    if (node.count == 0) {
      const std::uint32_t self = static_cast<std::uint32_t>(&node - nodes_.data());
      if (top + 2 > 64) continue;  // Depth is bounded by log2(triangles) + 1; cannot happen.
      stack[top++] = node.first;
      stack[top++] = self + 1;
      continue;
    }
    for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
      const std::uint32_t tri = order_[i];
      const Vec3& a = corners_[3 * tri];
      const Vec3 e1 = corners_[3 * tri + 1] - a;
      const Vec3 e2 = corners_[3 * tri + 2] - a;
      const Vec3 pv = dir.cross(e2);
      const double det = e1.dot(pv);
      if (std::fabs(det) < 1e-14) continue;
      const double inv_det = 1.0 / det;
      const Vec3 tv = origin - a;
      const double u = tv.dot(pv) * inv_det;
      if (u < 0 || u > 1) continue;
      const Vec3 qv = tv.cross(e1);
      const double v = dir.dot(qv) * inv_det;
      if (v < 0 || u + v > 1) continue;
      const double t = e2.dot(qv) * inv_det;
      if (t <= kEps || t > best) continue;
      best = t;
      have = true;
      hit.distance_m = t;
      hit.normal = Facing(e1.cross(e2).normalized(), dir);
    }
  }
  return have;
}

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

Status ParseWorld(const std::string& text, const std::string& source, const std::string& base_dir,
                  World& world) {
  Result<json> parsed = io::ParseJson(text, source);
  if (!parsed.ok()) return parsed.status();
  const json& j = *parsed;
  Ctx c{source, Status::Ok()};
  world = World();
  if (!j.is_object()) {
    c.Fail("(top level)", "must be an object");
    return c.error;
  }
  if (!OnlyKeys(c, j, "", {"name", "bounds", "start", "objects"})) return c.error;
  if (auto n = j.find("name"); n != j.end()) {
    if (!n->is_string()) {
      c.Fail(".name", "must be a string");
      return c.error;
    }
    world.name = n->get<std::string>();
  }
  auto b = j.find("bounds");
  if (b == j.end() || !b->is_object()) {
    c.Fail(".bounds", "missing or not an object");
    return c.error;
  }
  double lo[3], hi[3];
  if (!OnlyKeys(c, *b, ".bounds", {"min", "max"}) || !Vector(c, *b, ".bounds", "min", 3, lo) ||
      !Vector(c, *b, ".bounds", "max", 3, hi))
    return c.error;
  world.bounds_min = Vec3(lo[0], lo[1], lo[2]);
  world.bounds_max = Vec3(hi[0], hi[1], hi[2]);
  if (!(world.bounds_min.array() < world.bounds_max.array()).all()) {
    c.Fail(".bounds.max", "must exceed bounds.min on every axis");
    return c.error;
  }
  if (auto s = j.find("start"); s != j.end()) {
    double p[3] = {0, 0, 0}, yaw = 0;
    if (!s->is_object() || !OnlyKeys(c, *s, ".start", {"position", "yaw_deg"}) ||
        !Vector(c, *s, ".start", "position", 3, p) ||
        !Member(c, *s, ".start", "yaw_deg", yaw, false)) {
      if (c.error.ok()) c.Fail(".start", "must be an object");
      return c.error;
    }
    world.start_position = Vec3(p[0], p[1], p[2]);
    world.start_yaw_rad = yaw * std::numbers::pi / 180.0;
  }
  // The default start (the origin) must meet the same conditions as a given one.
  if (!(world.start_position.array() > world.bounds_min.array()).all() ||
      !(world.start_position.array() < world.bounds_max.array()).all()) {
    c.Fail(".start.position", j.contains("start") ? "must lie inside bounds"
                                                  : "(default [0, 0, 0]) must lie inside bounds");
    return c.error;
  }
  auto objs = j.find("objects");
  if (objs == j.end() || !objs->is_array()) {
    c.Fail(".objects", "missing or not an array");
    return c.error;
  }
  for (std::size_t i = 0; i < objs->size(); ++i) {
    if (!ParseObject(c, (*objs)[i], ".objects[" + std::to_string(i) + "]", base_dir, world))
      return c.error;
  }
  for (std::size_t i = 0; i < world.objects.size(); ++i) {
    if (const char* where = StartInside(world.objects[i], world.start_position)) {
      const std::string what =
          std::string("the vehicle would start ") + where + " objects[" + std::to_string(i) + "]";
      c.Fail(j.contains("start") ? ".start.position" : ".start.position (default [0, 0, 0])",
             what.c_str());
      return c.error;
    }
  }
  return Status::Ok();
}

Status LoadWorld(const std::string& path, World& world) {
  Result<std::string> text = io::ReadRegularFile(path, io::kMaxJsonFileBytes, "world");
  if (!text.ok()) return text.status();
  return ParseWorld(*text, path, std::filesystem::path(path).parent_path().string(), world);
}

}  // namespace glossy::sim
