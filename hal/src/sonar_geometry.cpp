// SPDX-License-Identifier: MIT
#include "hal/sonar_geometry.hpp"

#include <cmath>

namespace glossy::hal {

double BeamAngle(const SonarFan& fan, int i) noexcept {
  const int n = fan.beam_count;
  return n > 1 ? -0.5 * fan.fov_rad + fan.fov_rad * i / (n - 1) : 0.0;
}

Eigen::Vector3d BeamDirection(const SonarFan& fan, int i) noexcept {
  const double a = BeamAngle(fan, i);
  return {std::cos(a), 0.0, std::sin(a)};
}

geometry::Pose3 ToPose3(const PoseXyzRpy& p) noexcept {
  return {geometry::FromEulerZYX(p.roll_rad, p.pitch_rad, p.yaw_rad),
          geometry::Vec3(p.x_m, p.y_m, p.z_m)};
}

geometry::Pose3 MountPose(const SonarFan& fan) noexcept { return ToPose3(fan.mount); }

}  // namespace glossy::hal
