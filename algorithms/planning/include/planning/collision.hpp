// SPDX-License-Identifier: MIT
// Path collision checks (ARCHITECTURE.md §4.9): the vehicle as a box against an fcl::OcTree of
// the global map (occupied voxels), and unknown space treated as an obstacle outside the
// initial free space. An edge is free when the box is free at samples no farther apart than half
// a voxel along it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>

#include "mapping/global_map.hpp"

namespace glossy::planning {

/// Why a pose or edge is not free.
enum class Blocked : std::uint8_t { kNo = 0, kOccupied, kUnknown, kOutOfVolume };

/// Counters of the checker.
struct CollisionStats {
  std::uint64_t pose_checks = 0;
  std::uint64_t fcl_queries = 0;    ///< fcl::collide calls against the map's OcTree.
  std::uint64_t occupied_hits = 0;  ///< Poses FCL found in contact with occupied voxels.
  std::uint64_t unknown_hits = 0;   ///< Poses whose box reaches unknown space.
};

/// A pose of the vehicle for planning: position and heading (hovering: roll = pitch = 0).
struct PlanPose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double yaw_rad = 0;
};

/// Collision checker of the vehicle box against a global map.
class CollisionChecker {
 public:
  /// The box is `size_m` (forward, right, down), centred on the vehicle's position.
  explicit CollisionChecker(const Eigen::Vector3d& size_m);
  ~CollisionChecker();
  CollisionChecker(const CollisionChecker&) = delete;
  CollisionChecker& operator=(const CollisionChecker&) = delete;

  /// Takes the map's current OctoMap into FCL (call after the map changed).
  void Update(mapping::GlobalMap& map);
  /// Whether the box at `pose` is free.
  [[nodiscard]] Blocked CheckPose(const PlanPose& pose) noexcept;
  /// Whether the straight edge from `a` to `b` (heading interpolated) is free.
  [[nodiscard]] Blocked CheckEdge(const PlanPose& a, const PlanPose& b) noexcept;
  /// Counters.
  [[nodiscard]] const CollisionStats& Stats() const noexcept { return stats_; }

 private:
  struct Fcl;
  Eigen::Vector3d size_;
  const mapping::GlobalMap* map_ = nullptr;
  std::unique_ptr<Fcl> fcl_;
  CollisionStats stats_;
};

/// The pose at fraction `s` ∈ [0, 1] of the edge a → b (shortest heading change).
PlanPose Interpolate(const PlanPose& a, const PlanPose& b, double s) noexcept;

}  // namespace glossy::planning
