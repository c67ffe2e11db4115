// SPDX-License-Identifier: MIT
// World files (JSON, docs/ARCHITECTURE.md §4.3): parsing, validation and loading.
#include "hal/sim/world.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>

#include "geometry/se3.hpp"
#include "io/file.hpp"
#include "io/json.hpp"

namespace glossy::hal::sim {
namespace {

// Largest coordinate, size or angle a world file may give (1,000 km or degrees): beyond any
// harbour, and small enough that ray casting stays accurate in double.
constexpr double kMaxWorldExtent_m = 1e6;

using nlohmann::json;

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

WaterColumnExtent WaterColumn(const World& world, int grid) noexcept {
  WaterColumnExtent w;
  w.surface_z_m = std::max(0.0, world.bounds_min.z());
  w.floor_z_m = world.bounds_max.z();
  if (grid < 1 || w.surface_z_m >= world.bounds_max.z()) return w;
  const double range = world.bounds_max.z() - w.surface_z_m;
  const Vec3 span = world.bounds_max - world.bounds_min;
  bool any = false;
  double deepest = w.surface_z_m;
  for (int i = 0; i < grid; ++i) {
    for (int j = 0; j < grid; ++j) {
      const Vec3 origin(world.bounds_min.x() + (i + 0.5) / grid * span.x(),
                        world.bounds_min.y() + (j + 0.5) / grid * span.y(), w.surface_z_m);
      bool solid = false;
      for (const WorldObject& o : world.objects) solid = solid || StartInside(o, origin) != nullptr;
      if (solid) continue;
      RayHit hit;
      if (!world.Cast(origin, Vec3::UnitZ(), range, hit)) continue;
      deepest = std::max(deepest, w.surface_z_m + hit.distance_m);
      any = true;
    }
  }
  if (any) w.floor_z_m = deepest;
  return w;
}

Status LoadWorld(const std::string& path, World& world) {
  Result<std::string> text = io::ReadRegularFile(path, io::kMaxJsonFileBytes, "world");
  if (!text.ok()) return text.status();
  return ParseWorld(*text, path, std::filesystem::path(path).parent_path().string(), world);
}

}  // namespace glossy::hal::sim
