// SPDX-License-Identifier: MIT
// Evaluation of a simulated mission against the simulator's ground truth (ARCHITECTURE.md §4.11):
// what glossyd --hal sim writes beside the mission's own outputs, and what glossy eval
// aggregates. Ground truth never reaches the pipeline; this code sees both. Offline code: it
// may allocate. Every file is written to a temporary name in its directory and renamed, so a
// reader never sees a half-written file and an interrupted write loses nothing written before.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "alloc/status.hpp"
#include "geometry/se3.hpp"

namespace glossy::firmware_app {

/// A pose with its time.
struct StampedPose {
  std::int64_t stamp_us = 0;
  geometry::Pose3 pose;
};

/// Writes `content` to `path` through `path.tmp` (written, fsynced, closed, then renamed over
/// `path`); errors name the file and the errno text, and leave no `path.tmp` behind.
[[nodiscard]] Status WriteFileAtomically(const std::string& path, std::string_view content);
/// TUM trajectory format ("stamp_s tx ty tz qx qy qz qw" per line, readable by evo): stamps
/// with 6 decimals (exact microseconds), the rest %.9g, the quaternion with qw ≥ 0.
[[nodiscard]] Status WriteTum(const std::string& path, std::span<const StampedPose> poses);
/// Binary little-endian PLY point cloud (x, y, z float); non-finite points are refused.
[[nodiscard]] Status WritePointsPly(const std::string& path,
                                    std::span<const Eigen::Vector3f> points);

/// Cloud-to-cloud error: for every estimated point the distance to its nearest ground-truth
/// point (brute-force-checked kd-tree search), summarised. Of the n distances sorted ascending
/// (d_0 … d_{n−1}): median_m is d_{n/2} for odd n and (d_{n/2−1} + d_{n/2}) / 2 for even n;
/// p95_m is the nearest-rank 95th percentile d_k with k = ceil(0.95 n) − 1.
struct CloudError {
  std::size_t points = 0;  ///< Estimated points measured (0: nothing estimated, all zero).
  double mean_m = 0, median_m = 0, p95_m = 0, max_m = 0;
};
/// CloudError of `estimated` against `truth`; an empty `estimated` gives points = 0, an empty
/// `truth` (with points to measure) is an error.
[[nodiscard]] Result<CloudError> CloudToCloud(std::span<const Eigen::Vector3f> estimated,
                                              std::span<const Eigen::Vector3f> truth);

/// Absolute trajectory error: RMSE of the position differences of poses matched by index over
/// the first min(sizes) poses (both in the world frame the mission started in: no alignment, the
/// start is known); 0 when either is empty.
[[nodiscard]] double AteRmse(std::span<const StampedPose> estimated,
                             std::span<const StampedPose> truth);

/// A loop closure's XYH measurement (L(x_a, x_b) of Eq. 3) against the truth: correct when the
/// horizontal error is under `max_xy_m` and the heading error under `max_yaw_rad`.
struct LoopCheck {
  double xy_error_m = 0;
  double yaw_error_rad = 0;
  bool correct = false;
};
/// Compares `measured_xyh` with geometry::RelativeXYH(true_a, true_b), the yaw difference wrapped
/// to (−π, π]; both errors must be strictly under their limits (defaults 0.1 m and 2°).
[[nodiscard]] LoopCheck CheckLoopClosure(const Eigen::Vector3d& measured_xyh,
                                         const geometry::Pose3& true_a,
                                         const geometry::Pose3& true_b, double max_xy_m = 0.1,
                                         double max_yaw_rad = 0.034906585039886591);
/// The same for a partial closure (mission::LoopAttempt::partial), judged in what it measures:
/// the error's components along Γ's eigenvectors of variance ≥ 1 (m² or rad²: the held motion)
/// are removed first.
[[nodiscard]] LoopCheck CheckPartialLoopClosure(const Eigen::Vector3d& measured_xyh,
                                                const Eigen::Matrix3d& gamma,
                                                const geometry::Pose3& true_a,
                                                const geometry::Pose3& true_b,
                                                double max_xy_m = 0.1,
                                                double max_yaw_rad = 0.034906585039886591);

}  // namespace glossy::firmware_app
