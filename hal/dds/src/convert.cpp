// SPDX-License-Identifier: MIT
#include "convert.hpp"

#include <cmath>
#include <limits>

#include "geometry/se3.hpp"

namespace glossy::hal::dds::convert {

namespace {

// Frame ids of the headers (the IDL's strings are char*, hence not const).
char kFrameDvl[] = "hauv/dvl";
char kFrameImu[] = "hauv/ahrs";
char kFramePressure[] = "hauv/pressure";
char kFrameSonar[] = "hauv/sonar";
char kFrameBase[] = "hauv/base";
char kFrameWorld[] = "world";

}  // namespace

Time ToTime(std::int64_t stamp_us) noexcept {
  Time t{};
  std::int64_t sec = stamp_us / 1000000, rem = stamp_us % 1000000;
  if (rem < 0) {
    rem += 1000000;
    --sec;
  }
  t.sec = static_cast<std::int32_t>(sec);
  t.nanosec = static_cast<std::uint32_t>(rem * 1000);
  return t;
}

std::int64_t FromTime(const Time& t) noexcept {
  return static_cast<std::int64_t>(t.sec) * 1000000 + static_cast<std::int64_t>(t.nanosec / 1000);
}

std::uint32_t SeqFromStamp(std::int64_t stamp_us, std::int64_t period_us) noexcept {
  if (period_us <= 0) return 0;
  return static_cast<std::uint32_t>((stamp_us + period_us / 2) / period_us);
}

// ---------------------------------------------------------------- hal -> DDS

Dvl ToDds(const hal::DvlSample& d) noexcept {
  Dvl m{};
  m.header.stamp = ToTime(d.stamp_us);
  m.header.frame_id = kFrameDvl;
  m.seq = d.seq;
  m.velocity = {d.vx_mps, d.vy_mps, d.vz_mps};
  m.bottom_lock = d.bottom_lock;
  m.altitude = d.altitude_m;
  return m;
}

Imu ToDds(const hal::AttitudeSample& a) noexcept {
  Imu m{};
  m.header.stamp = ToTime(a.stamp_us);
  m.header.frame_id = kFrameImu;
  const Eigen::Quaterniond q(geometry::FromEulerZYX(a.roll_rad, a.pitch_rad, a.yaw_rad));
  m.orientation = {q.x(), q.y(), q.z(), q.w()};
  m.angular_velocity = {a.roll_rate_rps, a.pitch_rate_rps, a.yaw_rate_rps};
  m.linear_acceleration_covariance[0] = -1;  // ROS: not provided
  return m;
}

Pressure ToDds(const hal::DepthSample& p) noexcept {
  Pressure m{};
  m.header.stamp = ToTime(p.stamp_us);
  m.header.frame_id = kFramePressure;
  m.fluid_pressure = p.pressure_pa;
  return m;
}

Scan ToDds(const hal::SonarScan& s, std::int64_t scan_period_us, ScanBuffers& storage) noexcept {
  Scan m{};
  const std::uint32_t n = s.fan.beam_count <= hal::kMaxBeams ? s.fan.beam_count : 0;
  m.header.stamp = ToTime(s.stamp_us);
  m.header.frame_id = kFrameSonar;
  m.angle_min = static_cast<float>(-0.5 * s.fan.fov_rad);
  m.angle_max = static_cast<float>(0.5 * s.fan.fov_rad);
  m.angle_increment = n > 1 ? static_cast<float>(s.fan.fov_rad / (n - 1)) : 0.0F;
  m.scan_time = static_cast<float>(static_cast<double>(scan_period_us) * 1e-6);
  m.range_min = static_cast<float>(s.fan.min_range_m);
  m.range_max = static_cast<float>(s.fan.max_range_m);
  for (std::uint32_t i = 0; i < n; ++i) {
    storage.ranges[i] = s.range_m[i] == hal::SonarScan::kNoReturn
                            ? std::numeric_limits<float>::infinity()
                            : s.range_m[i];
    storage.intensities[i] = s.intensity[i];
  }
  m.ranges = {n, n, storage.ranges, false};
  m.intensities = {n, n, storage.intensities, false};
  return m;
}

VStatus ToDds(const hal::VehicleStatus& v) noexcept {
  VStatus m{};
  m.header.stamp = ToTime(v.stamp_us);
  m.header.frame_id = kFrameBase;
  m.seq = v.seq;
  m.trajectory_id = v.trajectory_id;
  m.waypoint_index = v.waypoint_index;
  m.idle = v.idle;
  m.collision = v.collision;
  m.collisions = v.collisions;
  m.waypoints_abandoned = v.waypoints_abandoned;
  return m;
}

Traj ToDds(const hal::Trajectory& t, TrajectoryBuffer& storage) noexcept {
  Traj m{};
  const std::uint32_t n = t.count <= hal::kMaxWaypoints ? t.count : 0;
  m.header.stamp = ToTime(t.stamp_us);
  m.header.frame_id = kFrameWorld;
  m.id = t.id;
  for (std::uint32_t i = 0; i < n; ++i) {
    const hal::Waypoint& w = t.waypoints[i];
    storage.waypoints[i].position = {w.x_m, w.y_m, w.z_m};
    storage.waypoints[i].yaw = w.yaw_rad;
    storage.waypoints[i].speed = w.speed_mps;
  }
  m.waypoints._buffer = storage.waypoints;
  m.waypoints._length = n;
  m.waypoints._maximum = n;
  m.waypoints._release = false;
  return m;
}

// ---------------------------------------------------------------- DDS -> hal

hal::DvlSample FromDds(const Dvl& m) noexcept {
  hal::DvlSample d;
  d.stamp_us = FromTime(m.header.stamp);
  d.seq = m.seq;
  d.vx_mps = m.velocity.x;
  d.vy_mps = m.velocity.y;
  d.vz_mps = m.velocity.z;
  d.bottom_lock = m.bottom_lock;
  d.altitude_m = m.altitude;
  return d;
}

hal::AttitudeSample FromDds(const Imu& m, std::int64_t attitude_period_us) noexcept {
  hal::AttitudeSample a;
  a.stamp_us = FromTime(m.header.stamp);
  a.seq = SeqFromStamp(a.stamp_us, attitude_period_us);
  const Eigen::Quaterniond q(m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z);
  if (std::fabs(q.norm() - 1.0) > 1e-3 || !std::isfinite(q.norm())) {
    a.roll_rad = std::numeric_limits<double>::quiet_NaN();  // rejected as non-finite
  } else {
    const geometry::EulerZYX e = geometry::ToEulerZYX(q.normalized().toRotationMatrix());
    a.roll_rad = e.roll_rad;
    a.pitch_rad = e.pitch_rad;
    a.yaw_rad = e.yaw_rad;
  }
  a.roll_rate_rps = m.angular_velocity.x;
  a.pitch_rate_rps = m.angular_velocity.y;
  a.yaw_rate_rps = m.angular_velocity.z;
  return a;
}

hal::DepthSample FromDds(const Pressure& m, std::int64_t depth_period_us) noexcept {
  hal::DepthSample d;
  d.stamp_us = FromTime(m.header.stamp);
  d.seq = SeqFromStamp(d.stamp_us, depth_period_us);
  d.pressure_pa = m.fluid_pressure;
  return d;
}

void FromDds(const Scan& m, const hal::SonarFan& fan, hal::SonarScan& out) noexcept {
  out = hal::SonarScan{};
  out.stamp_us = FromTime(m.header.stamp);
  const double period_s = m.scan_time > 0 ? static_cast<double>(m.scan_time) : 0.1;
  out.seq = SeqFromStamp(out.stamp_us, std::llround(period_s * 1e6));
  const std::uint32_t n = m.ranges._length;
  out.fan = fan;
  out.fan.beam_count = static_cast<std::uint16_t>(n > 0xFFFF ? 0xFFFF : n);
  out.fan.fov_rad = static_cast<double>(m.angle_max) - static_cast<double>(m.angle_min);
  out.fan.min_range_m = static_cast<double>(m.range_min);
  out.fan.max_range_m = static_cast<double>(m.range_max);
  const double inc = static_cast<double>(m.angle_increment);
  if (n > 1 && std::fabs(inc * (n - 1) - out.fan.fov_rad) > 1e-4) out.fan.fov_rad = -1;
  if (m.intensities._length != n) out.fan.fov_rad = -1;  // not one intensity per range
  const std::uint32_t beams = n < hal::kMaxBeams ? n : hal::kMaxBeams;
  for (std::uint32_t i = 0; i < beams; ++i) {
    const float r = m.ranges._buffer[i];
    // REP 117: ±inf (nothing within range / too close) and NaN (invalid) are no return.
    out.range_m[i] = std::isfinite(r) ? r : hal::SonarScan::kNoReturn;
    out.intensity[i] = i < m.intensities._length ? m.intensities._buffer[i] : 0.0F;
  }
}

hal::VehicleStatus FromDds(const VStatus& m) noexcept {
  hal::VehicleStatus v;
  v.stamp_us = FromTime(m.header.stamp);
  v.seq = m.seq;
  v.trajectory_id = m.trajectory_id;
  v.waypoint_index = m.waypoint_index;
  v.idle = m.idle;
  v.collision = m.collision;
  v.collisions = m.collisions;
  v.waypoints_abandoned = m.waypoints_abandoned;
  return v;
}

void FromDds(const Traj& m, hal::Trajectory& out) noexcept {
  out = {};
  out.stamp_us = FromTime(m.header.stamp);
  out.id = m.id;
  const std::uint32_t n = m.waypoints._length;
  out.count = static_cast<std::uint16_t>(n <= hal::kMaxWaypoints ? n : 0);
  for (std::uint32_t i = 0; i < out.count; ++i) {
    const Waypoint& w = m.waypoints._buffer[i];
    out.waypoints[i] = {w.position.x, w.position.y, w.position.z, w.yaw, w.speed};
  }
}

}  // namespace glossy::hal::dds::convert
