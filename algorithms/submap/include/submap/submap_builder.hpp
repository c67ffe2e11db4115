// SPDX-License-Identifier: MIT
// The submap builder of the front end (ARCHITECTURE.md §4.4): sonar scans become points in the
// current submap's base frame (the vehicle pose of its first scan); after `scans_per_submap`
// scans the submap is closed. Storage comes from an arena; adding a scan never allocates.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "alloc/arena.hpp"
#include "alloc/fixed_vector.hpp"
#include "geometry/se3.hpp"
#include "hal/messages.hpp"

namespace glossy::submap {

/// One submap: base pose and points in the base frame.
struct Submap {
  std::uint32_t index = 0;         ///< 0, 1, 2, … in order of creation.
  std::int64_t base_stamp_us = 0;  ///< Stamp of the first scan.
  geometry::Pose3 base_pose;       ///< Vehicle pose (estimate) at the first scan, world.
  std::uint32_t scans = 0;
  alloc::FixedVector<Eigen::Vector3f> points;   ///< Returns, base frame.
  alloc::FixedVector<Eigen::Vector3f> origins;  ///< Sonar origin of each scan, base frame.
  Eigen::Vector3f mean_origin = Eigen::Vector3f::Zero();  ///< Mean of `origins` (a viewpoint).
};

/// Accumulates scans into submaps.
class SubmapBuilder {
 public:
  /// Arena bytes Init needs.
  static std::size_t RequiredBytes(std::size_t scans_per_submap, std::size_t beams) noexcept;
  /// Takes storage for one submap of `scans_per_submap` scans of up to `beams` beams.
  [[nodiscard]] Status Init(alloc::Arena& arena, std::size_t scans_per_submap, std::size_t beams);

  /// Adds a scan taken at vehicle pose `vehicle` (world). Returns true when this scan closed
  /// the current submap (then Current() is complete until the next call).
  bool AddScan(const hal::SonarScan& scan, const geometry::Pose3& vehicle) noexcept;
  /// The submap being built, or just closed.
  [[nodiscard]] const Submap& Current() const noexcept { return submap_; }
  /// Submaps closed so far.
  [[nodiscard]] std::uint32_t Closed() const noexcept { return closed_; }
  /// Returns beyond the configured beam count that were dropped (counted, never silent).
  [[nodiscard]] std::uint64_t DroppedReturns() const noexcept { return dropped_; }

 private:
  Submap submap_;
  std::size_t scans_per_submap_ = 0;
  std::uint32_t closed_ = 0;
  bool start_new_ = true;
  geometry::Pose3 base_inverse_;
  std::uint64_t dropped_ = 0;
};

}  // namespace glossy::submap
