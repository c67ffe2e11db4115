// SPDX-License-Identifier: MIT
// Dead reckoning (ARCHITECTURE.md §4.4): DVL velocity rotated by the AHRS attitude and
// integrated in the horizontal plane (trapezoid rule); depth replaces z; roll, pitch and yaw
// come from the latest AHRS sample. No allocation.
#pragma once

#include <cstdint>

#include "geometry/se3.hpp"
#include "hal/messages.hpp"

namespace glossy::nav {

/// Dead reckoning's fault handling (docs/reliability.md, "Sensor faults"); the defaults handle
/// none (the value of a DeadReckoning never configured).
struct FaultOptions {
  /// The DVL's nominal period (0: off): a longer gap between its samples is held time.
  std::int64_t dvl_period_us = 0;
  /// (0: off) An AHRS sample whose roll, pitch or yaw is further than this from where the last
  /// one taken (within 1 s) and its rates put it is a spike and is ignored (counted), unless it
  /// is the fifth in a row (then the sensor has really moved on, and it is taken).
  double attitude_spike_rad = 0;
  /// (0: off) After this many depth readings in a row that repeat the one before exactly, the
  /// sensor counts as frozen.
  std::uint32_t frozen_depth_readings = 0;
};

/// The integrator.
class DeadReckoning {
 public:
  /// Starts at `x_m`, `y_m` (the vehicle's start, or the origin).
  explicit DeadReckoning(double x_m = 0, double y_m = 0) noexcept : x_(x_m), y_(y_m) {}

  /// Fault handling (FaultOptions); without it none.
  void Configure(const FaultOptions& o) noexcept { faults_ = o; }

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
  /// Seconds integrated with a held velocity up to `stamp_us`: intervals that begin or end
  /// without bottom lock, and the part of a gap between DVL samples beyond one period (the
  /// gap still open at `stamp_us` included).
  [[nodiscard]] double HoldSecondsAt(std::int64_t stamp_us) const noexcept;
  /// AHRS samples ignored as spikes.
  [[nodiscard]] std::uint64_t AttitudeSpikes() const noexcept { return spikes_; }
  /// Seconds the depth sensor counted as frozen: from the Configure'd number of exact repeats
  /// in a row on (a quantised sensor at a steady depth repeats a few times; a stuck one forever).
  [[nodiscard]] double DepthFrozenSeconds() const noexcept { return frozen_s_; }
  /// Depth readings taken while the sensor counted as frozen.
  [[nodiscard]] std::uint64_t FrozenReadings() const noexcept { return frozen_readings_; }
  /// True when dead reckoning is holding its velocity at `stamp_us`: the last DVL sample had
  /// no bottom lock, or none came for more than 1.5 periods.
  [[nodiscard]] bool HoldingAt(std::int64_t stamp_us) const noexcept;
  /// True while the depth sensor counts as frozen (its last readings repeat).
  [[nodiscard]] bool DepthFrozen() const noexcept {
    return faults_.frozen_depth_readings > 0 && repeats_ >= faults_.frozen_depth_readings;
  }
  /// The stamp of the last attitude sample ignored as a spike (0: none).
  [[nodiscard]] std::int64_t LastSpikeUs() const noexcept { return last_spike_us_; }

 private:
  // Held seconds of the DVL interval still open at `stamp_us` (since the last sample): all of
  // it after a sample without lock, the part beyond one period of a gap, else 0.
  [[nodiscard]] double OpenHoldSeconds(std::int64_t stamp_us) const noexcept;

  double x_ = 0, y_ = 0, z_ = 0;
  double roll_ = 0, pitch_ = 0, yaw_ = 0;
  double vwx_ = 0, vwy_ = 0;  // world velocity at the last DVL sample
  std::int64_t last_dvl_us_ = 0;
  bool have_attitude_ = false, have_depth_ = false, have_dvl_ = false;
  std::uint64_t lost_lock_ = 0;
  FaultOptions faults_;
  bool last_locked_ = true;  // the last DVL sample had bottom lock
  double hold_s_ = 0;        // closed intervals
  std::uint64_t spikes_ = 0;
  int spikes_in_row_ = 0;
  std::int64_t last_spike_us_ = 0;
  std::int64_t last_attitude_us_ = 0, last_depth_us_ = 0;
  double frozen_s_ = 0;
  std::uint64_t frozen_readings_ = 0;
  std::uint32_t repeats_ = 0;
  double roll_rate_ = 0, pitch_rate_ = 0, yaw_rate_ = 0;  // of the last attitude taken
  double last_vx_ = 0, last_vy_ = 0, last_vz_ = 0;        // last body velocity with lock
};

}  // namespace glossy::nav
