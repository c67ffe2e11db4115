// SPDX-License-Identifier: MIT
// A submap's local occupancy map (ARCHITECTURE.md §4.8): an OctoMap in the submap's base frame,
// filled by ray insertion of every sonar scan from its sensor origin. OctoMap allocates its
// nodes itself; the node count is bounded by the volume a submap's scans can reach.
#pragma once

#include <octomap/OcTree.h>

#include <vector>

#include "geometry/se3.hpp"
#include "hal/messages.hpp"

namespace glossy::mapping {

/// Occupancy of a voxel.
enum class Occupancy : std::uint8_t { kUnknown = 0, kFree, kOccupied };

/// The local map of one submap.
class SubmapMap {
 public:
  /// An empty map with voxels of `resolution_m` (Table III: 0.15 m).
  explicit SubmapMap(double resolution_m);
  SubmapMap(const SubmapMap&) = delete;
  SubmapMap& operator=(const SubmapMap&) = delete;

  /// Ray-inserts one scan taken with the sonar at `sonar_in_base` (sonar frame → base frame):
  /// every beam's voxels from the origin to the return are observed free and the return's voxel
  /// occupied; a beam with no return clears free space up to the fan's max range, no hit.
  void InsertScan(const hal::SonarScan& scan, const geometry::Pose3& sonar_in_base);
  /// Marks the voxels of the vehicle box's axis-aligned bound (size_m, centred on and turned
  /// with `vehicle_in_base`) free: the vehicle was there, so that water is free even where the
  /// sonar never looked (behind it). It is the region the collision checker asks about.
  void InsertVehicle(const geometry::Pose3& vehicle_in_base, const Eigen::Vector3d& size_m);
  /// Clears the map for reuse.
  void Clear();

  /// Occupancy of the voxel containing `p` (base frame).
  [[nodiscard]] Occupancy State(const Eigen::Vector3d& p) const;
  /// The OctoMap (base frame).
  [[nodiscard]] const octomap::OcTree& Tree() const noexcept { return tree_; }
  /// Scans inserted.
  [[nodiscard]] std::uint32_t Scans() const noexcept { return scans_; }

 private:
  octomap::OcTree tree_;
  octomap::KeyRay ray_;
  std::vector<octomap::OcTreeKey> free_, occupied_;  // reused per scan
  std::uint32_t scans_ = 0;
};

}  // namespace glossy::mapping
