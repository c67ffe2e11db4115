// SPDX-License-Identifier: MIT
// Dead reckoning (ARCHITECTURE.md §4.4): DVL velocity rotated by the AHRS attitude and
// integrated in the horizontal plane (trapezoid rule); depth replaces z; roll, pitch and yaw
// come from the latest AHRS sample. No allocation.
#pragma once

#include <cstdint>

#include "geometry/se3.hpp"
#include "hal/messages.hpp"

namespace glossy::nav {

/// The integrator.
class DeadReckoning {
 public:
  /// Starts at `x_m`, `y_m` (the vehicle's start, or the origin).
  explicit DeadReckoning(double x_m = 0, double y_m = 0) noexcept : x_(x_m), y_(y_m) {}

  void OnAttitude(const hal::AttitudeSample& s) noexcept;
  void OnDepth(const hal::DepthSample& s) noexcept;
  /// Integrates from the previous DVL sample; samples without bottom lock reuse the last
  /// velocity with lock (counted).
  void OnDvl(const hal::DvlSample& s) noexcept;
  /// Dispatches any sample (sonar and status are ignored).
  void OnSample(const hal::SensorSample& s) noexcept;

  /// True once attitude, depth and DVL have all been seen.
  [[nodiscard]] bool Ready() const noexcept { return have_attitude_ && have_depth_ && have_dvl_; }
  /// The estimated pose at `stamp_us`, extrapolating x, y with the last world velocity.
  [[nodiscard]] hal::PoseXyzRpy PoseAt(std::int64_t stamp_us) const noexcept;
  /// The same pose as a rigid transform (body to world).
  [[nodiscard]] geometry::Pose3 Pose3At(std::int64_t stamp_us) const noexcept;
  /// DVL samples without bottom lock so far.
  [[nodiscard]] std::uint64_t LostLock() const noexcept { return lost_lock_; }

 private:
  double x_ = 0, y_ = 0, z_ = 0;
  double roll_ = 0, pitch_ = 0, yaw_ = 0;
  double vwx_ = 0, vwy_ = 0;  // world velocity at the last DVL sample
  std::int64_t last_dvl_us_ = 0;
  bool have_attitude_ = false, have_depth_ = false, have_dvl_ = false;
  std::uint64_t lost_lock_ = 0;
  double last_vx_ = 0, last_vy_ = 0, last_vz_ = 0;  // last body velocity with lock
};

}  // namespace glossy::nav
