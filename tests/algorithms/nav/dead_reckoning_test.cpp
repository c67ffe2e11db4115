// SPDX-License-Identifier: MIT
// Dead reckoning against analytic motions: straight lines, a circle (trapezoid integration is
// second order), pitch, loss of bottom lock, depth, extrapolation; nothing allocates.
#include "nav/dead_reckoning.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "no_allocation.hpp"

namespace glossy::nav {
namespace {

hal::AttitudeSample Attitude(std::int64_t t_us, double yaw, double pitch = 0, double roll = 0) {
  hal::AttitudeSample a;
  a.stamp_us = t_us;
  a.yaw_rad = yaw;
  a.pitch_rad = pitch;
  a.roll_rad = roll;
  return a;
}

hal::DvlSample Dvl(std::int64_t t_us, double vx, double vy = 0, double vz = 0, bool lock = true) {
  hal::DvlSample d;
  d.stamp_us = t_us;
  d.vx_mps = vx;
  d.vy_mps = vy;
  d.vz_mps = vz;
  d.bottom_lock = lock;
  return d;
}

hal::DepthSample Depth(std::int64_t t_us, double z) {
  hal::DepthSample d;
  d.stamp_us = t_us;
  d.depth_m = z;
  return d;
}

TEST(DeadReckoning, ReadyOnlyOnceEverySensorWasSeen) {
  DeadReckoning dr;
  EXPECT_FALSE(dr.Ready());
  dr.OnSample(Attitude(0, 0));
  dr.OnSample(Dvl(0, 0));
  EXPECT_FALSE(dr.Ready());
  dr.OnSample(Depth(0, 1.5));
  EXPECT_TRUE(dr.Ready());
}

// Forward at 0.5 m/s heading east (yaw 90°) for 10 s at 5 Hz: 5 m along y, nothing along x.
TEST(DeadReckoning, StraightLineAtAHeading) {
  DeadReckoning dr(1.0, 2.0);
  dr.OnDepth(Depth(0, 1.25));
  for (int k = 0; k <= 50; ++k) {
    const std::int64_t t = k * 200000;
    dr.OnAttitude(Attitude(t, std::numbers::pi / 2));
    dr.OnDvl(Dvl(t, 0.5));
  }
  const hal::PoseXyzRpy p = dr.PoseAt(10'000'000);
  EXPECT_NEAR(p.x_m, 1.0, 1e-12);
  EXPECT_NEAR(p.y_m, 2.0 + 5.0, 1e-12);
  EXPECT_EQ(p.z_m, 1.25);  // depth replaces z
  EXPECT_DOUBLE_EQ(p.yaw_rad, std::numbers::pi / 2);
  // Extrapolation with the last world velocity.
  EXPECT_NEAR(dr.PoseAt(11'000'000).y_m, 7.5, 1e-12);
}

// A circle: forward speed v, yaw rate ω. The exact position is (v/ω sin ωt, v/ω (1 − cos ωt));
// the trapezoid rule's error is second order in the DVL period.
double CircleError(std::int64_t period_us) {
  constexpr double v = 0.5, w = 0.1, T = 20.0;
  DeadReckoning dr;
  dr.OnDepth(Depth(0, 1));
  const auto steps = static_cast<int>(T * 1e6 / static_cast<double>(period_us));
  for (int k = 0; k <= steps; ++k) {
    const std::int64_t t = k * period_us;
    dr.OnAttitude(Attitude(t, w * static_cast<double>(t) * 1e-6));
    dr.OnDvl(Dvl(t, v));
  }
  const hal::PoseXyzRpy p = dr.PoseAt(static_cast<std::int64_t>(T * 1e6));
  return std::hypot(p.x_m - v / w * std::sin(w * T), p.y_m - v / w * (1 - std::cos(w * T)));
}

TEST(DeadReckoning, CircleIsIntegratedToSecondOrder) {
  const double coarse = CircleError(200000), fine = CircleError(100000);
  // |E| <= T dt² max|f''| / 12 = 20 · 0.04 · 0.005 / 12 ≈ 3.3e-4 m at 5 Hz.
  EXPECT_LT(coarse, 3.4e-4);
  EXPECT_GT(coarse, 0.0);
  EXPECT_NEAR(coarse / fine, 4.0, 0.2) << coarse << " " << fine;
}

// Pitched down 30° and moving forward in the body frame: the horizontal speed is v cos 30°;
// the vertical part is not integrated (depth gives z).
TEST(DeadReckoning, PitchProjectsTheBodyVelocity) {
  DeadReckoning dr;
  dr.OnDepth(Depth(0, 2.0));
  const double pitch = -std::numbers::pi / 6;
  for (int k = 0; k <= 10; ++k) {
    dr.OnAttitude(Attitude(k * 1000000, 0, pitch));
    dr.OnDvl(Dvl(k * 1000000, 1.0));
  }
  const hal::PoseXyzRpy p = dr.PoseAt(10'000'000);
  EXPECT_NEAR(p.x_m, 10 * std::cos(pitch), 1e-12);
  EXPECT_NEAR(p.y_m, 0, 1e-12);
  EXPECT_EQ(p.z_m, 2.0);
}

// Without bottom lock the last velocity with lock is held, and each such sample is counted.
TEST(DeadReckoning, LostBottomLockHoldsTheLastVelocityAndIsCounted) {
  DeadReckoning dr;
  dr.OnDepth(Depth(0, 1));
  dr.OnAttitude(Attitude(0, 0));
  dr.OnDvl(Dvl(0, 0.4));
  for (int k = 1; k <= 5; ++k) dr.OnDvl(Dvl(k * 1000000, 9.0, 9.0, 9.0, /*lock=*/false));
  EXPECT_EQ(dr.LostLock(), 5u);
  EXPECT_NEAR(dr.PoseAt(5'000'000).x_m, 2.0, 1e-12);
  EXPECT_NEAR(dr.PoseAt(5'000'000).y_m, 0.0, 1e-12);
}

// Held time (the odometry's Ψ grows with it): intervals that begin or end without bottom lock,
// the part of a gap between DVL samples beyond one period, and a gap still open.
TEST(DeadReckoning, HeldSecondsCountLostLockAndGaps) {
  DeadReckoning dr;
  dr.Configure({200000, 0, 0});
  dr.OnDepth(Depth(0, 1));
  dr.OnAttitude(Attitude(0, 0));
  for (int k = 0; k <= 10; ++k) dr.OnDvl(Dvl(k * 200000, 0.25));  // 2 s at 5 Hz
  EXPECT_EQ(dr.HoldSecondsAt(2'000'000), 0.0);
  EXPECT_EQ(dr.HoldSecondsAt(2'250'000), 0.0);  // within 1.5 periods of the last sample
  // 3 s without lock (15 samples): every interval ending or beginning without lock is held.
  for (int k = 1; k <= 15; ++k) dr.OnDvl(Dvl(2'000'000 + k * 200000, 0, 0, 0, false));
  EXPECT_NEAR(dr.HoldSecondsAt(5'000'000), 3.0, 1e-9);
  EXPECT_NEAR(dr.HoldSecondsAt(5'100'000), 3.1, 1e-9);  // the open interval, still no lock
  dr.OnDvl(Dvl(5'200'000, 0.25));                       // lock again: that interval too
  EXPECT_NEAR(dr.HoldSecondsAt(5'200'000), 3.2, 1e-9);
  // A dropout: no sample for 4 s, then one; the 4 s less one period are held.
  EXPECT_NEAR(dr.HoldSecondsAt(9'200'000), 3.2 + 3.8, 1e-9);  // open
  dr.OnDvl(Dvl(9'200'000, 0.25));
  EXPECT_NEAR(dr.HoldSecondsAt(9'200'000), 3.2 + 3.8, 1e-9);  // closed, the same
  EXPECT_NEAR(dr.HoldSecondsAt(9'400'000), 7.0, 1e-9);
  // Over the dropout the position went on at the held velocity (0.25 m/s in x).
  EXPECT_NEAR(dr.PoseAt(9'200'000).x_m, 0.25 * 9.2, 1e-9);
}

// AHRS spikes are ignored and counted; five in a row are taken (the sensor moved on).
TEST(DeadReckoning, AttitudeSpikesAreIgnoredUnlessTheyPersist) {
  DeadReckoning dr;
  dr.Configure({200000, 10 * std::numbers::pi / 180, 0});
  dr.OnAttitude(Attitude(0, 0.1));
  dr.OnAttitude(Attitude(50000, 0.1 + 0.5));  // a 29 degree spike in yaw
  EXPECT_EQ(dr.AttitudeSpikes(), 1u);
  EXPECT_DOUBLE_EQ(dr.PoseAt(0).yaw_rad, 0.1);
  dr.OnAttitude(Attitude(100000, 0.1, 0, 0.4));  // in roll
  EXPECT_EQ(dr.AttitudeSpikes(), 2u);
  dr.OnAttitude(Attitude(150000, 0.11));  // a normal change is taken
  EXPECT_DOUBLE_EQ(dr.PoseAt(0).yaw_rad, 0.11);
  for (int k = 0; k < 5; ++k) dr.OnAttitude(Attitude(200000 + k * 50000, 1.0));
  EXPECT_EQ(dr.AttitudeSpikes(), 6u);  // four refused, the fifth taken
  EXPECT_DOUBLE_EQ(dr.PoseAt(0).yaw_rad, 1.0);
  // After a second without attitude any value is taken.
  dr.OnAttitude(Attitude(2'000'000, -1.0));
  EXPECT_DOUBLE_EQ(dr.PoseAt(0).yaw_rad, -1.0);
  EXPECT_EQ(dr.AttitudeSpikes(), 6u);
}

// A turn at the rate the AHRS reports is not a spike, even at 1 Hz, and angles wrap at ±π.
TEST(DeadReckoning, ATurnAtItsReportedRateIsNotASpike) {
  DeadReckoning dr;
  dr.Configure({200000, 10 * std::numbers::pi / 180, 0});
  const double rate = 15 * std::numbers::pi / 180;  // the vehicle's maximum yaw rate
  for (int k = 0; k < 30; ++k) {
    hal::AttitudeSample a = Attitude(k * 1000000, geometry::WrapAngle(3.0 + rate * k));
    a.yaw_rate_rps = rate;
    dr.OnAttitude(a);
  }
  EXPECT_EQ(dr.AttitudeSpikes(), 0u);  // through ±π too
  EXPECT_NEAR(dr.PoseAt(0).yaw_rad, geometry::WrapAngle(3.0 + rate * 29), 1e-12);
  hal::AttitudeSample spike = Attitude(29'500'000, geometry::WrapAngle(3.0 + rate * 29.5 + 0.5));
  spike.yaw_rate_rps = rate;
  dr.OnAttitude(spike);
  EXPECT_EQ(dr.AttitudeSpikes(), 1u);
}

// A depth sensor that repeats its reading exactly, more than slam.frozen_depth_readings times
// in a row, is frozen: its seconds and readings from then on are counted. A few repeats (a
// quantised sensor at a steady depth) are not.
TEST(DeadReckoning, FrozenDepthIsTimed) {
  DeadReckoning dr;
  dr.Configure({200000, 0, 5});
  dr.OnDepth(Depth(0, 2.0));
  dr.OnDepth(Depth(100000, 2.0001));
  for (int k = 2; k <= 5; ++k) dr.OnDepth(Depth(k * 100000, 2.0001));  // 4 repeats
  EXPECT_EQ(dr.DepthFrozenSeconds(), 0.0);
  EXPECT_EQ(dr.FrozenReadings(), 0u);
  for (int k = 6; k <= 12; ++k) dr.OnDepth(Depth(k * 100000, 2.0001));  // repeats 5 to 11
  EXPECT_NEAR(dr.DepthFrozenSeconds(), 0.7, 1e-12);
  EXPECT_EQ(dr.FrozenReadings(), 7u);
  dr.OnDepth(Depth(1'300'000, 2.0002));  // a new reading ends it
  dr.OnDepth(Depth(1'400'000, 2.0002));
  EXPECT_EQ(dr.FrozenReadings(), 7u);
  DeadReckoning off;  // 0: never frozen
  for (int k = 0; k < 100; ++k) off.OnDepth(Depth(k * 100000, 3.0));
  EXPECT_EQ(off.FrozenReadings(), 0u);
}

TEST(DeadReckoning, SamplesAllocateNothing) {
  DeadReckoning dr;
  hal::SensorSample a = Attitude(0, 0.3), d = Depth(0, 1), v = Dvl(0, 0.2), s = hal::SonarScan{};
  testing::ScopedNoAllocation guard("dead reckoning");
  for (int k = 0; k < 100; ++k) {
    dr.OnSample(a);
    dr.OnSample(d);
    dr.OnSample(v);
    dr.OnSample(s);  // ignored
  }
  EXPECT_TRUE(dr.Ready());
}

}  // namespace
}  // namespace glossy::nav
