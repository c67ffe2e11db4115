// SPDX-License-Identifier: MIT
// The simulator's world (ARCHITECTURE.md §4.3): primitives and triangle meshes in the world
// frame (x north, y east, z down), loaded from JSON, with ray casting for the sonar and for
// the vehicle's collision checks. Loaded once at start; ray casts never allocate.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "alloc/status.hpp"

namespace glossy::hal::sim {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// A ray hit: distance along the (unit) direction and the surface normal facing the ray.
struct RayHit {
  double distance_m = 0;
  Vec3 normal = Vec3::Zero();
  int object = -1;  ///< Index of the object hit.
};

/// A triangle mesh with a bounding-volume hierarchy (median split, ≤ 4 triangles per leaf).
class TriangleMesh {
 public:
  /// Builds the BVH over the triangles in `corners` (three consecutive corners each, world frame).
  void Build(std::vector<Vec3> corners);
  /// Closest hit within (0, max_range_m], if any.
  bool Cast(const Vec3& origin, const Vec3& dir, double max_range_m, RayHit& hit) const noexcept;
  /// Number of triangles.
  [[nodiscard]] std::size_t TriangleCount() const noexcept { return corners_.size() / 3; }

 private:
  struct Node {
    Eigen::Vector3f lo, hi;
    std::uint32_t first = 0;  ///< Leaf: first triangle; inner: right child (left is next).
    std::uint16_t count = 0;  ///< Triangles in a leaf; 0 for an inner node.
  };
  std::uint32_t BuildNode(std::uint32_t begin, std::uint32_t end, std::vector<Vec3>& centroid);

  Vec3 centre_ = Vec3::Zero();  // boxes are relative to it
  std::vector<Vec3> corners_;
  std::vector<std::uint32_t> order_;
  std::vector<Node> nodes_;
};

/// One object of the world.
struct WorldObject {
  enum class Type : std::uint8_t { kPlane, kBox, kSphere, kCylinder, kCylinderWall, kMesh };
  Type type = Type::kPlane;
  Vec3 center = Vec3::Zero();        ///< Plane: a point on it; cylinder: middle of its axis.
  Vec3 normal = Vec3::UnitZ();       ///< Plane normal; cylinder axis (unit).
  Vec3 half_size = Vec3::Zero();     ///< Box half extents.
  Mat3 rotation = Mat3::Identity();  ///< Box orientation (box frame to world).
  double radius = 0;
  double z_min = 0, z_max = 0;  ///< Cylinder wall vertical extent.
  double half_height = 0;       ///< Solid cylinder.
  int mesh = -1;                ///< Index into World::meshes.
};

/// A loaded world.
struct World {
  std::string name;
  Vec3 bounds_min = Vec3::Zero(), bounds_max = Vec3::Zero();
  Vec3 start_position = Vec3::Zero();
  double start_yaw_rad = 0;
  std::vector<WorldObject> objects;
  std::vector<TriangleMesh> meshes;

  /// Closest hit of the ray from `origin` along unit `dir` within max_range_m.
  bool Cast(const Vec3& origin, const Vec3& dir, double max_range_m, RayHit& hit) const noexcept;
  /// Triangles of all meshes.
  [[nodiscard]] std::size_t TriangleCount() const noexcept;
};

/// The vertical extent of a world's water, for the planner's depth limits.
struct WaterColumnExtent {
  double surface_z_m = 0;  ///< The water surface: max(0, bounds.min z).
  double floor_z_m = 0;    ///< The deepest floor: the deepest downward hit, else bounds.max z.
};

/// The water column of `world`: rays cast straight down from the surface at the centres of a
/// `grid` × `grid` lattice over the bounds' x–y extent (points inside a box, sphere or cylinder
/// skipped: those are solid, not water), the floor being the deepest hit within the bounds.
[[nodiscard]] WaterColumnExtent WaterColumn(const World& world, int grid = 64) noexcept;

/// Loads a world JSON file; mesh paths are relative to the file. Errors name the file and the
/// JSON path ("tank.json: objects[3].radius: must be positive").
[[nodiscard]] Status LoadWorld(const std::string& path, World& world);
/// Parses world JSON text; `source` names it in errors and `base_dir` resolves mesh files.
[[nodiscard]] Status ParseWorld(const std::string& text, const std::string& source,
                                const std::string& base_dir, World& world);
/// Reads a triangle mesh into corners, three per triangle (polygons are fanned): PLY in any of
/// its three formats (io/ply.hpp, with its limits) or OBJ, faces of at most 64 vertices.
[[nodiscard]] Status ReadMesh(const std::string& path, std::vector<Vec3>& corners);

}  // namespace glossy::hal::sim
