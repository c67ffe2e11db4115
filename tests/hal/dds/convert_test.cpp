// SPDX-License-Identifier: MIT
// The DDS message conversion (hal/dds/src/convert.hpp) as pure functions: round trips of every
// sample type and the trajectory, sequence numbers from stamps, and bad values. No network
// namespace and no DDS participant are needed.
#include "convert.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "hal/interfaces.hpp"
#include "no_allocation.hpp"

namespace glossy::hal::dds::convert {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr float kInfF = std::numeric_limits<float>::infinity();
constexpr float kNaNF = std::numeric_limits<float>::quiet_NaN();

// The paper's sonar: 96 beams over 29°, 1° beam width, a 0.5–20 m window, mounted ahead.
hal::SonarFan PaperFan() {
  hal::SonarFan f;
  f.beam_count = 96;
  f.fov_rad = 29.0 * std::numbers::pi / 180.0;
  f.beam_width_rad = 1.0 * std::numbers::pi / 180.0;
  f.min_range_m = 0.5;
  f.max_range_m = 20.0;
  f.mount = {0.4, 0.0, 0.1, 0.0, 0.3, 0.0};
  return f;
}

hal::SonarScan PaperScan() {
  hal::SonarScan s;
  s.stamp_us = 1'234'500'000;
  s.seq = 12345;
  s.fan = PaperFan();
  for (std::size_t i = 0; i < hal::kMaxBeams; ++i) {
    s.range_m[i] = i % 7 == 0 ? hal::SonarScan::kNoReturn : 0.5F + 0.19F * static_cast<float>(i);
    s.intensity[i] = 0.01F * static_cast<float>(i);
  }
  return s;
}

// What the SensorSource's field checks make of `s`: `accepted`, or the reason it is refused.
hal::RejectReason Rejection(const hal::SensorSample& s, bool& accepted) {
  hal::RejectReason reason = hal::RejectReason::kTimeJump;
  accepted = hal::CheckSample(s, hal::ValidationOptions{}, reason);
  return reason;
}

TEST(DdsConvert, TimeRoundTripsEveryMicrosecondIncludingNegativeStamps) {
  for (const std::int64_t us :
       {std::int64_t{0}, std::int64_t{1}, std::int64_t{999'999}, std::int64_t{1'000'000},
        std::int64_t{1'700'000'123'456}, std::int64_t{-1}, std::int64_t{-1'500'000}}) {
    const Time t = ToTime(us);
    EXPECT_LT(t.nanosec, 1'000'000'000u) << us;
    EXPECT_EQ(t.nanosec % 1000, 0u) << us;
    EXPECT_EQ(FromTime(t), us);
  }
  EXPECT_EQ(ToTime(-1).sec, -1);  // seconds floor, nanoseconds stay positive
  EXPECT_EQ(ToTime(-1).nanosec, 999'999'000u);
}

TEST(DdsConvert, SequenceNumbersAreStampsOverTheNominalPeriodRounded) {
  constexpr std::int64_t kPeriod = 50'000;
  EXPECT_EQ(SeqFromStamp(0, kPeriod), 0u);
  EXPECT_EQ(SeqFromStamp(20 * kPeriod, kPeriod), 20u);
  // Jitter of up to half a period keeps the number; past it the next one is taken.
  EXPECT_EQ(SeqFromStamp(20 * kPeriod + kPeriod / 2 - 1, kPeriod), 20u);
  EXPECT_EQ(SeqFromStamp(20 * kPeriod - kPeriod / 2, kPeriod), 20u);
  EXPECT_EQ(SeqFromStamp(20 * kPeriod + kPeriod / 2, kPeriod), 21u);
  // Consecutive samples get consecutive numbers; an outage shows as the gap it was.
  EXPECT_EQ(SeqFromStamp(1'700'000'050'000, kPeriod) - SeqFromStamp(1'700'000'000'000, kPeriod),
            1u);
  EXPECT_EQ(SeqFromStamp(1'700'001'700'000, kPeriod) - SeqFromStamp(1'700'000'000'000, kPeriod),
            34u);
  EXPECT_EQ(SeqFromStamp(123456, 0), 0u);  // no nominal period: no number
  EXPECT_EQ(SeqFromStamp(123456, -5), 0u);
}

TEST(DdsConvert, DvlRoundTrips) {
  hal::DvlSample d;
  d.stamp_us = 1'700'000'000'123'000;
  d.seq = 77;
  d.vx_mps = 0.25;
  d.vy_mps = -0.125;
  d.vz_mps = 0.03;
  d.bottom_lock = true;
  d.altitude_m = 2.5;
  const Dvl m = ToDds(d);
  EXPECT_STREQ(m.header.frame_id, "hauv/dvl");
  const hal::DvlSample back = FromDds(m);
  EXPECT_EQ(back.stamp_us, d.stamp_us);
  EXPECT_EQ(back.seq, d.seq);
  EXPECT_EQ(back.vx_mps, d.vx_mps);
  EXPECT_EQ(back.vy_mps, d.vy_mps);
  EXPECT_EQ(back.vz_mps, d.vz_mps);
  EXPECT_EQ(back.bottom_lock, d.bottom_lock);
  EXPECT_EQ(back.altitude_m, d.altitude_m);
}

TEST(DdsConvert, AttitudeRoundTripsThroughTheQuaternion) {
  constexpr std::int64_t kPeriod = 50'000;
  for (const double yaw : {0.0, 1.0, -2.5, 3.1}) {
    hal::AttitudeSample a;
    a.stamp_us = 40 * kPeriod;
    a.roll_rad = 0.05;
    a.pitch_rad = -0.2;
    a.yaw_rad = yaw;
    a.roll_rate_rps = 0.01;
    a.pitch_rate_rps = -0.02;
    a.yaw_rate_rps = 0.3;
    const Imu m = ToDds(a);
    EXPECT_STREQ(m.header.frame_id, "hauv/ahrs");
    EXPECT_NEAR(std::hypot(std::hypot(m.orientation.x, m.orientation.y),
                           std::hypot(m.orientation.z, m.orientation.w)),
                1.0, 1e-12);
    EXPECT_EQ(m.linear_acceleration_covariance[0], -1.0);  // ROS: not provided
    const hal::AttitudeSample back = FromDds(m, kPeriod);
    EXPECT_EQ(back.stamp_us, a.stamp_us);
    EXPECT_EQ(back.seq, 40u) << "numbered by stamp / period";
    EXPECT_NEAR(back.roll_rad, a.roll_rad, 1e-12);
    EXPECT_NEAR(back.pitch_rad, a.pitch_rad, 1e-12);
    EXPECT_NEAR(back.yaw_rad, a.yaw_rad, 1e-12);
    EXPECT_EQ(back.roll_rate_rps, a.roll_rate_rps);
    EXPECT_EQ(back.pitch_rate_rps, a.pitch_rate_rps);
    EXPECT_EQ(back.yaw_rate_rps, a.yaw_rate_rps);
  }
}

TEST(DdsConvert, DepthRoundTripsThePressure) {
  hal::DepthSample p;
  p.stamp_us = 7 * 100'000 + 3'000;
  p.pressure_pa = 101325.0 + 1000.0 * 9.80665 * 1.5;
  const Pressure m = ToDds(p);
  EXPECT_STREQ(m.header.frame_id, "hauv/pressure");
  const hal::DepthSample back = FromDds(m, 100'000);
  EXPECT_EQ(back.stamp_us, p.stamp_us);
  EXPECT_EQ(back.seq, 7u);
  EXPECT_EQ(back.pressure_pa, p.pressure_pa);
  EXPECT_EQ(back.depth_m, 0.0) << "the HAL derives depth, not the conversion";
}

TEST(DdsConvert, SonarScanRoundTripsWithNoReturnAsInfinity) {
  const hal::SonarScan s = PaperScan();
  ScanBuffers storage;
  const Scan m = ToDds(s, 100'000, storage);
  EXPECT_STREQ(m.header.frame_id, "hauv/sonar");
  ASSERT_EQ(m.ranges._length, 96u);
  ASSERT_EQ(m.intensities._length, 96u);
  EXPECT_FALSE(m.ranges._release) << "the sequences borrow the caller's storage";
  EXPECT_EQ(m.ranges._buffer, storage.ranges);
  EXPECT_EQ(m.ranges._buffer[0], kInfF) << "REP 117: no return is +inf";
  EXPECT_FLOAT_EQ(m.angle_min, static_cast<float>(-0.5 * s.fan.fov_rad));
  EXPECT_FLOAT_EQ(m.angle_max, static_cast<float>(0.5 * s.fan.fov_rad));
  EXPECT_FLOAT_EQ(m.angle_increment, static_cast<float>(s.fan.fov_rad / 95));
  EXPECT_FLOAT_EQ(m.scan_time, 0.1F);

  hal::SonarScan back;
  FromDds(m, PaperFan(), back);
  EXPECT_EQ(back.stamp_us, s.stamp_us);
  EXPECT_EQ(back.seq, 12345u) << "numbered by stamp / scan_time";
  EXPECT_EQ(back.fan.beam_count, 96);
  EXPECT_NEAR(back.fan.fov_rad, s.fan.fov_rad, 1e-6);
  EXPECT_NEAR(back.fan.min_range_m, s.fan.min_range_m, 1e-6);
  EXPECT_NEAR(back.fan.max_range_m, s.fan.max_range_m, 1e-6);
  EXPECT_EQ(back.fan.beam_width_rad, s.fan.beam_width_rad) << "from the options";
  EXPECT_EQ(back.fan.mount.x_m, s.fan.mount.x_m);
  EXPECT_EQ(back.fan.mount.pitch_rad, s.fan.mount.pitch_rad);
  for (std::size_t i = 0; i < hal::kMaxBeams; ++i) {
    EXPECT_EQ(back.range_m[i], s.range_m[i]) << "beam " << i;
    EXPECT_EQ(back.intensity[i], s.intensity[i]) << "beam " << i;
  }
  bool accepted = false;
  (void)Rejection(back, accepted);
  EXPECT_TRUE(accepted);
}

TEST(DdsConvert, VehicleStatusRoundTrips) {
  hal::VehicleStatus v;
  v.stamp_us = 42'000'000;
  v.seq = 420;
  v.trajectory_id = 7;
  v.waypoint_index = 3;
  v.idle = false;
  v.collision = true;
  v.collisions = 2;
  v.waypoints_abandoned = 1;
  const VStatus m = ToDds(v);
  EXPECT_STREQ(m.header.frame_id, "hauv/base");
  const hal::VehicleStatus back = FromDds(m);
  EXPECT_EQ(back.stamp_us, v.stamp_us);
  EXPECT_EQ(back.seq, v.seq);
  EXPECT_EQ(back.trajectory_id, v.trajectory_id);
  EXPECT_EQ(back.waypoint_index, v.waypoint_index);
  EXPECT_EQ(back.idle, v.idle);
  EXPECT_EQ(back.collision, v.collision);
  EXPECT_EQ(back.collisions, v.collisions);
  EXPECT_EQ(back.waypoints_abandoned, v.waypoints_abandoned);
}

TEST(DdsConvert, TrajectoryRoundTripsEveryWaypoint) {
  hal::Trajectory t;
  t.stamp_us = 5'000'000;
  t.id = 9;
  t.count = hal::kMaxWaypoints;
  for (std::size_t i = 0; i < hal::kMaxWaypoints; ++i) {
    const double k = static_cast<double>(i);
    t.waypoints[i] = {k, -k, 1.0 + 0.01 * k, 0.1 * k, 0.2};
  }
  TrajectoryBuffer storage;
  const Traj m = ToDds(t, storage);
  EXPECT_STREQ(m.header.frame_id, "world");
  ASSERT_EQ(m.waypoints._length, 64u);
  EXPECT_FALSE(m.waypoints._release);
  hal::Trajectory back;
  back.count = 3;  // overwritten
  FromDds(m, back);
  EXPECT_EQ(back.stamp_us, t.stamp_us);
  EXPECT_EQ(back.id, t.id);
  ASSERT_EQ(back.count, t.count);
  for (std::size_t i = 0; i < hal::kMaxWaypoints; ++i) {
    EXPECT_EQ(back.waypoints[i].x_m, t.waypoints[i].x_m);
    EXPECT_EQ(back.waypoints[i].y_m, t.waypoints[i].y_m);
    EXPECT_EQ(back.waypoints[i].z_m, t.waypoints[i].z_m);
    EXPECT_EQ(back.waypoints[i].yaw_rad, t.waypoints[i].yaw_rad);
    EXPECT_EQ(back.waypoints[i].speed_mps, t.waypoints[i].speed_mps);
  }
}

TEST(DdsConvert, TooManyWaypointsGiveAnEmptyTrajectory) {
  Waypoint many[hal::kMaxWaypoints + 1] = {};
  Traj m{};
  m.waypoints._buffer = many;
  m.waypoints._length = hal::kMaxWaypoints + 1;
  m.waypoints._maximum = hal::kMaxWaypoints + 1;
  hal::Trajectory out;
  FromDds(m, out);
  EXPECT_EQ(out.count, 0);
}

TEST(DdsConvert, NonUnitOrNanQuaternionsAreRejectedAsNonFinite) {
  Imu m = ToDds(hal::AttitudeSample{});
  for (const double w : {std::nan(""), 2.0, 0.0, kInf}) {
    m.orientation = {0.0, 0.0, 0.0, w};
    const hal::SensorSample a = FromDds(m, 50'000);
    EXPECT_TRUE(std::isnan(std::get<hal::AttitudeSample>(a).roll_rad)) << w;
    bool accepted = true;
    EXPECT_EQ(Rejection(a, accepted), hal::RejectReason::kNonFinite) << w;
    EXPECT_FALSE(accepted);
  }
  // A NaN rate passes through, to be rejected by validation.
  m = ToDds(hal::AttitudeSample{});
  m.angular_velocity.z = std::nan("");
  bool accepted = true;
  EXPECT_EQ(Rejection(FromDds(m, 50'000), accepted), hal::RejectReason::kNonFinite);
  EXPECT_FALSE(accepted);
}

TEST(DdsConvert, NanAndInfiniteRangesAreNoReturnButNanWindowsAreRejected) {
  const hal::SonarScan s = PaperScan();
  ScanBuffers storage;
  Scan m = ToDds(s, 100'000, storage);
  storage.ranges[1] = kNaNF;   // REP 117: invalid measurement
  storage.ranges[2] = -kInfF;  // too close
  storage.ranges[3] = kInfF;   // nothing within range
  hal::SonarScan back;
  FromDds(m, PaperFan(), back);
  EXPECT_EQ(back.range_m[1], hal::SonarScan::kNoReturn);
  EXPECT_EQ(back.range_m[2], hal::SonarScan::kNoReturn);
  EXPECT_EQ(back.range_m[3], hal::SonarScan::kNoReturn);
  bool accepted = false;
  (void)Rejection(back, accepted);
  EXPECT_TRUE(accepted);
  m.range_max = kNaNF;
  FromDds(m, PaperFan(), back);
  EXPECT_EQ(Rejection(back, accepted), hal::RejectReason::kNonFinite);
  EXPECT_FALSE(accepted);
}

TEST(DdsConvert, WrongBeamCountsAreRejected) {
  hal::SonarScan s = PaperScan();
  ScanBuffers storage;
  bool accepted = true;
  hal::SonarScan back;
  // More beams than a SonarScan holds: the count is kept, so that validation refuses it.
  float many_ranges[200], many_intensities[200];
  for (int i = 0; i < 200; ++i) {
    many_ranges[i] = 5.0F;
    many_intensities[i] = 1.0F;
  }
  Scan m = ToDds(s, 100'000, storage);
  m.ranges = {200, 200, many_ranges, false};
  m.intensities = {200, 200, many_intensities, false};
  m.angle_increment = static_cast<float>(s.fan.fov_rad / 199);
  FromDds(m, PaperFan(), back);
  EXPECT_EQ(back.fan.beam_count, 200);
  EXPECT_EQ(Rejection(back, accepted), hal::RejectReason::kBadBeamCount);
  // Fewer beams than configured (validation expects beams_per_scan = 96).
  s.fan.beam_count = 48;
  m = ToDds(s, 100'000, storage);
  FromDds(m, PaperFan(), back);
  EXPECT_EQ(back.fan.beam_count, 48);
  EXPECT_EQ(Rejection(back, accepted), hal::RejectReason::kBadBeamCount);
  // No beams at all.
  s.fan.beam_count = 0;
  m = ToDds(s, 100'000, storage);
  FromDds(m, PaperFan(), back);
  EXPECT_EQ(back.fan.beam_count, 0);
  EXPECT_EQ(Rejection(back, accepted), hal::RejectReason::kBadBeamCount);
  // A scan above kMaxBeams is not written at all by the vehicle side.
  s.fan.beam_count = hal::kMaxBeams + 1;
  m = ToDds(s, 100'000, storage);
  EXPECT_EQ(m.ranges._length, 0u);
}

TEST(DdsConvert, InconsistentFansAreRejectedAsOutOfRange) {
  const hal::SonarScan s = PaperScan();
  ScanBuffers storage;
  bool accepted = true;
  hal::SonarScan back;
  // An angle increment that does not span the fov.
  Scan m = ToDds(s, 100'000, storage);
  m.angle_increment *= 1.5F;
  FromDds(m, PaperFan(), back);
  EXPECT_EQ(back.fan.fov_rad, -1.0);
  EXPECT_EQ(Rejection(back, accepted), hal::RejectReason::kOutOfRange);
  // Not one intensity per range.
  m = ToDds(s, 100'000, storage);
  m.intensities._length = 95;
  FromDds(m, PaperFan(), back);
  EXPECT_EQ(back.fan.fov_rad, -1.0);
  EXPECT_EQ(back.intensity[95], 0.0F);
  EXPECT_EQ(Rejection(back, accepted), hal::RejectReason::kOutOfRange);
  EXPECT_FALSE(accepted);
}

TEST(DdsConvert, ScanPeriodFallsBackToATenthOfASecond) {
  const hal::SonarScan s = PaperScan();  // stamp 1234.5 s
  ScanBuffers storage;
  Scan m = ToDds(s, 200'000, storage);
  hal::SonarScan back;
  FromDds(m, PaperFan(), back);
  EXPECT_EQ(back.seq, 6173u) << "1234.5 s / 0.2 s, rounded";
  m.scan_time = 0.0F;
  FromDds(m, PaperFan(), back);
  EXPECT_EQ(back.seq, 12345u);
  m.scan_time = -1.0F;
  FromDds(m, PaperFan(), back);
  EXPECT_EQ(back.seq, 12345u);
}

TEST(DdsConvert, ConversionsNeverAllocate) {
  const hal::SonarScan s = PaperScan();
  hal::Trajectory t;
  t.count = 10;
  ScanBuffers scan_storage;
  TrajectoryBuffer traj_storage;
  hal::SonarScan back;
  hal::Trajectory traj_back;
  {
    testing::ScopedNoAllocation no_alloc("DDS conversion");
    FromDds(ToDds(s, 100'000, scan_storage), PaperFan(), back);
    FromDds(ToDds(t, traj_storage), traj_back);
    (void)FromDds(ToDds(hal::AttitudeSample{}), 50'000);
    (void)FromDds(ToDds(hal::DvlSample{}));
    (void)FromDds(ToDds(hal::DepthSample{}), 100'000);
    (void)FromDds(ToDds(hal::VehicleStatus{}));
  }
  EXPECT_EQ(traj_back.count, 10);
}

}  // namespace
}  // namespace glossy::hal::dds::convert
