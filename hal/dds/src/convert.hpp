// SPDX-License-Identifier: MIT
// Conversion between the HAL's messages and the IDL types of hal/dds/hauv.idl (the mapping of
// docs/dds.md), as pure functions: no DDS entity, no allocation. Internal to glossy_hal_dds (and
// its unit tests, dds_convert_tests).
#pragma once

#include <cstdint>

#include "hal/messages.hpp"
#include "hauv.h"

namespace glossy::hal::dds::convert {

using Time = builtin_interfaces_msg_dds__Time_;
using Dvl = hauv_msg_dds__Dvl_;
using Imu = sensor_msgs_msg_dds__Imu_;
using Pressure = sensor_msgs_msg_dds__FluidPressure_;
using Scan = sensor_msgs_msg_dds__LaserScan_;
using VStatus = hauv_msg_dds__VehicleStatus_;
using Traj = hauv_msg_dds__Trajectory_;
using Waypoint = hauv_msg_dds__Waypoint_;

/// A stamp in µs as a ROS 2 time (seconds and nanoseconds; negative stamps floor the seconds).
[[nodiscard]] Time ToTime(std::int64_t stamp_us) noexcept;
/// A ROS 2 time in µs (nanoseconds truncated).
[[nodiscard]] std::int64_t FromTime(const Time& t) noexcept;
/// The sequence number of a sample of a stream with nominal period `period_us`:
/// round(stamp / period); 0 when the period is not positive (docs/dds.md, "Sequence numbers").
[[nodiscard]] std::uint32_t SeqFromStamp(std::int64_t stamp_us, std::int64_t period_us) noexcept;

/// Storage a LaserScan's range and intensity sequences borrow while it is written.
struct ScanBuffers {
  float ranges[hal::kMaxBeams];
  float intensities[hal::kMaxBeams];
};
/// Storage a Trajectory's waypoint sequence borrows while it is written.
struct TrajectoryBuffer {
  Waypoint waypoints[hal::kMaxWaypoints];
};

/// The DVL sample as hauv/Dvl (frame "hauv/dvl").
[[nodiscard]] Dvl ToDds(const hal::DvlSample& d) noexcept;
/// The attitude as sensor_msgs/Imu: orientation = quaternion of Euler ZYX, angular_velocity =
/// the roll, pitch and yaw rates, linear acceleration marked not provided (covariance[0] = −1).
[[nodiscard]] Imu ToDds(const hal::AttitudeSample& a) noexcept;
/// The depth sample as sensor_msgs/FluidPressure (the raw pressure in Pa).
[[nodiscard]] Pressure ToDds(const hal::DepthSample& p) noexcept;
/// The scan as sensor_msgs/LaserScan: angles ∓fov/2 with fov/(n−1) steps, scan_time =
/// `scan_period_us`, the range window, no return as +∞. The sequences point into `storage`
/// (not released); a scan of more than kMaxBeams beams is written with none.
[[nodiscard]] Scan ToDds(const hal::SonarScan& s, std::int64_t scan_period_us,
                         ScanBuffers& storage) noexcept;
/// The vehicle status as hauv/VehicleStatus (frame "hauv/base").
[[nodiscard]] VStatus ToDds(const hal::VehicleStatus& v) noexcept;
/// The trajectory as hauv/Trajectory (frame "world"); the waypoints point into `storage`.
[[nodiscard]] Traj ToDds(const hal::Trajectory& t, TrajectoryBuffer& storage) noexcept;

/// The DVL sample of a hauv/Dvl.
[[nodiscard]] hal::DvlSample FromDds(const Dvl& m) noexcept;
/// The attitude of a sensor_msgs/Imu, numbered by its stamp and `attitude_period_us`. An
/// orientation that is not a unit quaternion (|‖q‖ − 1| > 1e-3, or not finite) gives a NaN roll,
/// which the SensorSource rejects as non_finite.
[[nodiscard]] hal::AttitudeSample FromDds(const Imu& m, std::int64_t attitude_period_us) noexcept;
/// The depth sample of a sensor_msgs/FluidPressure, numbered by `depth_period_us`.
[[nodiscard]] hal::DepthSample FromDds(const Pressure& m, std::int64_t depth_period_us) noexcept;
/// The scan of a sensor_msgs/LaserScan into `out`. Beam width and mount come from `fan`
/// (LaserScan has no field for them); beam count, fov and window from the message; numbered by
/// scan_time (0.1 s when not positive). The beam count is the message's (even above kMaxBeams,
/// so that validation rejects it as bad_beam_count); a fan whose angle_increment disagrees with
/// fov/(n−1), or whose intensities are not one per range, gets fov −1 (rejected as
/// out_of_range). ±∞ and NaN ranges are no return (REP 117).
void FromDds(const Scan& m, const hal::SonarFan& fan, hal::SonarScan& out) noexcept;
/// The vehicle status of a hauv/VehicleStatus.
[[nodiscard]] hal::VehicleStatus FromDds(const VStatus& m) noexcept;
/// The trajectory of a hauv/Trajectory into `out`; more than kMaxWaypoints waypoints give a
/// count of 0 (a trajectory CommandSink::Send would refuse).
void FromDds(const Traj& m, hal::Trajectory& out) noexcept;

}  // namespace glossy::hal::dds::convert
