// SPDX-License-Identifier: MIT
// What crosses the HAL boundary: sensor samples, commands and vehicle status. Plain, fixed-size,
// trivially copyable types (no heap), stamped with a monotonic time in microseconds.
#pragma once

#include <array>
#include <cstdint>
#include <type_traits>
#include <variant>

namespace glossy::hal {

/// Most beams a profiling sonar scan may carry (the paper's sonar has 96).
inline constexpr int kMaxBeams = 96;
/// Most waypoints in one trajectory command.
inline constexpr int kMaxWaypoints = 64;

/// A rigid pose as position and Euler ZYX angles (world NED-like or body frame, as stated).
struct PoseXyzRpy {
  double x_m = 0, y_m = 0, z_m = 0;
  double roll_rad = 0, pitch_rad = 0, yaw_rad = 0;
};

/// Doppler velocity log: body-frame (forward, right, down) velocity over the bottom.
struct DvlSample {
  std::int64_t stamp_us = 0;
  std::uint32_t seq = 0;  ///< Per-stream sequence number from the source.
  double vx_mps = 0, vy_mps = 0, vz_mps = 0;
  bool bottom_lock = false;  ///< False: no bottom track; velocities are not to be used.
  double altitude_m = 0;     ///< Range to the bottom (0 when unknown).
};

/// AHRS: absolute attitude (Euler ZYX) and body rates.
struct AttitudeSample {
  std::int64_t stamp_us = 0;
  std::uint32_t seq = 0;
  double roll_rad = 0, pitch_rad = 0, yaw_rad = 0;
  double roll_rate_rps = 0, pitch_rate_rps = 0, yaw_rate_rps = 0;
};

/// Pressure sensor: absolute pressure and the depth the HAL derives from it
/// (depth = (pressure − atmospheric) / (ρ g)); z of the world frame.
struct DepthSample {
  std::int64_t stamp_us = 0;
  std::uint32_t seq = 0;
  double pressure_pa = 0;
  double depth_m = 0;  ///< Filled by the HAL from pressure_pa; sources leave it 0.
};

/// The fan of a profiling sonar: `beam_count` beams spread evenly over `fov_rad` in the sonar
/// frame's x–z plane (beam i at elevation −fov/2 + i·fov/(n−1) about the sonar y axis), each
/// `beam_width_rad` wide across; the sonar frame sits at `mount` in the vehicle body frame.
struct SonarFan {
  std::uint16_t beam_count = 0;
  double fov_rad = 0;
  double beam_width_rad = 0;
  double min_range_m = 0;
  double max_range_m = 0;
  PoseXyzRpy mount;
};

/// One profiling-sonar scan. A range of exactly 0 (kNoReturn) means nothing was detected up to
/// max_range_m; every other range lies in [min_range_m, max_range_m].
struct SonarScan {
  static constexpr float kNoReturn = 0.0F;
  std::int64_t stamp_us = 0;
  std::uint32_t seq = 0;
  SonarFan fan;
  std::array<float, kMaxBeams> range_m{};
  std::array<float, kMaxBeams> intensity{};
};

/// Vehicle-side state of command execution.
struct VehicleStatus {
  std::int64_t stamp_us = 0;
  std::uint32_t seq = 0;
  std::uint32_t trajectory_id = 0;        ///< Trajectory being followed (0: none yet).
  std::uint32_t waypoint_index = 0;       ///< Next waypoint to reach.
  bool idle = true;                       ///< True when the last waypoint was reached.
  bool collision = false;                 ///< True when the vehicle was stopped by an obstacle.
  std::uint32_t collisions = 0;           ///< Collisions since start.
  std::uint32_t waypoints_abandoned = 0;  ///< Waypoints given up after 2 s blocked.
};

/// One waypoint: a world position and heading, and the speed to travel towards it.
struct Waypoint {
  double x_m = 0, y_m = 0, z_m = 0;
  double yaw_rad = 0;
  double speed_mps = 0;  ///< 0: the vehicle's default speed.
};

/// A trajectory command: waypoints to visit in order; it replaces the previous one.
struct Trajectory {
  std::int64_t stamp_us = 0;
  std::uint32_t id = 0;
  std::uint16_t count = 0;
  std::array<Waypoint, kMaxWaypoints> waypoints{};
};

/// Any sample a SensorSource delivers.
using SensorSample = std::variant<DvlSample, AttitudeSample, DepthSample, SonarScan, VehicleStatus>;

/// The streams a SensorSource delivers, in SensorSample's order.
enum class Stream : std::uint8_t { kDvl = 0, kAttitude, kDepth, kSonar, kStatus };
inline constexpr int kStreamCount = 5;

/// Lower-case name of a stream ("sonar").
const char* StreamName(Stream s) noexcept;

/// The stream a sample belongs to.
inline Stream StreamOf(const SensorSample& s) noexcept { return static_cast<Stream>(s.index()); }

/// The sample's stamp.
std::int64_t StampOf(const SensorSample& s) noexcept;

static_assert(std::is_trivially_copyable_v<SonarScan>);
static_assert(std::is_trivially_copyable_v<Trajectory>);

}  // namespace glossy::hal
