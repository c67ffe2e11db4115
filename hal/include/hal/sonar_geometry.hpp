// SPDX-License-Identifier: MIT
#pragma once

#include "geometry/se3.hpp"
#include "hal/messages.hpp"

namespace glossy::hal {

/// The angle of beam `i` of `fan` in the sonar's fan plane (rad; 0 straight ahead, positive
/// down): beams spread evenly over fov_rad, a single beam points straight ahead.
[[nodiscard]] double BeamAngle(const SonarFan& fan, int i) noexcept;
/// The direction of beam `i` of `fan` in the sonar frame (unit; x forward, z down).
[[nodiscard]] Eigen::Vector3d BeamDirection(const SonarFan& fan, int i) noexcept;
/// A position + Euler ZYX pose of the HAL as a rigid transform.
[[nodiscard]] geometry::Pose3 ToPose3(const PoseXyzRpy& p) noexcept;
/// The sonar frame in the body frame.
[[nodiscard]] geometry::Pose3 MountPose(const SonarFan& fan) noexcept;

}  // namespace glossy::hal
