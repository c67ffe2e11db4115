// SPDX-License-Identifier: MIT
// The submap builder of the front end (ARCHITECTURE.md §4.4): sonar scans become points in the
// current submap's frame; after `scans_per_submap` scans the submap is closed and re-based at
// its anchor scan (the middle one by default, docs/loop-closures.md §9–10): dead reckoning drifts
// inside a submap, and a cloud fitted rigidly sits closest to the pose of its middle scan.
// Storage comes from an arena; adding a scan never allocates.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "alloc/arena.hpp"
#include "alloc/fixed_vector.hpp"
#include "geometry/se3.hpp"
#include "hal/messages.hpp"

namespace glossy::submap {

/// Which scan's vehicle pose is a closed submap's base.
enum class Anchor : std::uint8_t {
  kMiddle,  ///< Scan scans_per_submap / 2 (0-based): the default.
  kFirst,   ///< Scan 0 (kept selectable: `slam.submap_anchor` "first").
};

/// One submap: base pose and points in the base frame. While it is being built the base is its
/// first scan; when it closes, everything is re-based at the anchor scan. In both states
/// base_pose.Transform(p) is the world position of a point p.
struct Submap {
  std::uint32_t index = 0;         ///< 0, 1, 2, … in order of creation.
  std::int64_t base_stamp_us = 0;  ///< Stamp of the base scan.
  geometry::Pose3 base_pose;       ///< Vehicle pose (estimate) at the base scan, world.
  /// Pose of the first scan's frame (the one scans are accumulated in) in the base frame:
  /// identity until the submap closes, and for Anchor::kFirst.
  geometry::Pose3 first_in_base;
  std::uint32_t scans = 0;
  alloc::FixedVector<Eigen::Vector3f> points;   ///< Returns, base frame.
  alloc::FixedVector<Eigen::Vector3f> origins;  ///< Sonar origin of each scan, base frame.
  /// points.size() after each scan: scan i's points are [scan_ends[i-1], scan_ends[i]).
  alloc::FixedVector<std::uint32_t> scan_ends;
  Eigen::Vector3f mean_origin = Eigen::Vector3f::Zero();  ///< Mean of `origins` (a viewpoint).
};

/// Accumulates scans into submaps.
class SubmapBuilder {
 public:
  /// Arena bytes Init needs.
  static std::size_t RequiredBytes(std::size_t scans_per_submap, std::size_t beams) noexcept;
  /// Takes storage for one submap of `scans_per_submap` scans of up to `beams` beams.
  [[nodiscard]] Status Init(alloc::Arena& arena, std::size_t scans_per_submap, std::size_t beams,
                            Anchor anchor = Anchor::kMiddle);

  /// Adds a scan taken at vehicle pose `vehicle` (world). Returns true when this scan closed
  /// the current submap (then Current() is complete, re-based at its anchor, until the next
  /// call; the re-basing transforms every point once, within the closing call).
  bool AddScan(const hal::SonarScan& scan, const geometry::Pose3& vehicle) noexcept;
  /// The submap being built, or just closed.
  [[nodiscard]] const Submap& Current() const noexcept { return submap_; }
  /// Submaps closed so far.
  [[nodiscard]] std::uint32_t Closed() const noexcept { return closed_; }
  /// The scan (0-based) whose vehicle pose becomes the base at close.
  [[nodiscard]] std::size_t AnchorScan() const noexcept { return anchor_scan_; }
  /// Returns beyond the configured beam count that were dropped (counted, never silent).
  [[nodiscard]] std::uint64_t DroppedReturns() const noexcept { return dropped_; }

 private:
  Submap submap_;
  void Rebase() noexcept;

  std::size_t scans_per_submap_ = 0;
  std::size_t anchor_scan_ = 0;
  geometry::Pose3 anchor_vehicle_;  // world pose of the vehicle at the anchor scan
  std::int64_t anchor_stamp_us_ = 0;
  std::uint32_t closed_ = 0;
  bool start_new_ = true;
  geometry::Pose3 base_inverse_;
  std::uint64_t dropped_ = 0;
};

}  // namespace glossy::submap
