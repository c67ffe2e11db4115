// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <limits>

#include "hal/interfaces.hpp"

namespace glossy::hal {
namespace {

// A source that delivers a scripted list of raw samples.
class ScriptedSource final : public SensorSource {
 public:
  explicit ScriptedSource(std::deque<SensorSample> s) : SensorSource({}), samples_(std::move(s)) {}

 private:
  NextResult DoNext(SensorSample& out, std::int64_t) noexcept override {
    if (samples_.empty()) return {NextOutcome::kEndOfStream, {}};
    out = samples_.front();
    samples_.pop_front();
    return {NextOutcome::kSample, {}};
  }
  std::deque<SensorSample> samples_;
};

class NullSink final : public CommandSink {
 public:
  int sent = 0;

 private:
  Status DoSend(const Trajectory&) noexcept override {
    ++sent;
    return Status::Ok();
  }
};

SonarScan GoodScan(std::int64_t stamp, std::uint32_t seq) {
  SonarScan s;
  s.stamp_us = stamp;
  s.seq = seq;
  s.fan.beam_count = 96;
  s.fan.fov_rad = 29.0 * M_PI / 180;
  s.fan.beam_width_rad = M_PI / 180;
  s.fan.min_range_m = 0.3;
  s.fan.max_range_m = 8.0;
  for (int i = 0; i < 96; ++i) s.range_m[static_cast<std::size_t>(i)] = 2.0F;
  return s;
}

TEST(SensorSource, RejectsInvalidSamplesPerReasonAndDeliversTheRest) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::deque<SensorSample> in;
  in.push_back(GoodScan(100, 0));
  SonarScan neg = GoodScan(200, 1);
  neg.range_m[5] = -1.0F;
  in.push_back(neg);
  SonarScan far = GoodScan(300, 2);
  far.range_m[7] = 9.0F;  // beyond max range
  in.push_back(far);
  SonarScan inf = GoodScan(400, 3);
  inf.range_m[0] = std::numeric_limits<float>::infinity();
  in.push_back(inf);
  SonarScan beams = GoodScan(500, 4);
  beams.fan.beam_count = 97;
  in.push_back(beams);
  SonarScan beams64 = GoodScan(550, 5);
  beams64.fan.beam_count = 64;  // not the configured 96
  in.push_back(beams64);
  in.push_back(GoodScan(50, 6));   // time backwards
  in.push_back(GoodScan(600, 9));  // valid, but 2 scans missing by sequence
  DvlSample dvl;
  dvl.stamp_us = 10;
  dvl.vx_mps = nan;
  in.push_back(dvl);
  DepthSample depth;
  depth.stamp_us = 10;
  depth.pressure_pa = 101325.0 + 9806.65 * 2.0;
  in.push_back(depth);
  AttitudeSample att;
  att.stamp_us = 20;
  att.pitch_rad = 2.0;  // beyond ±π/2
  in.push_back(att);

  ScriptedSource src(in);
  std::vector<SensorSample> got;
  SensorSample s;
  while (src.Next(s, 1000).outcome == NextOutcome::kSample) got.push_back(s);
  ASSERT_EQ(got.size(), 3U);
  EXPECT_EQ(std::get<SonarScan>(got[0]).stamp_us, 100);
  EXPECT_EQ(std::get<SonarScan>(got[1]).stamp_us, 600);
  EXPECT_NEAR(std::get<DepthSample>(got[2]).depth_m, 2.0, 1e-12);
  const StreamStats& sonar = src.Stats(Stream::kSonar);
  EXPECT_EQ(sonar.received, 8U);
  EXPECT_EQ(sonar.delivered, 2U);
  EXPECT_EQ(sonar.rejected[static_cast<int>(RejectReason::kOutOfRange)], 2U);
  EXPECT_EQ(sonar.rejected[static_cast<int>(RejectReason::kNonFinite)], 1U);
  EXPECT_EQ(sonar.rejected[static_cast<int>(RejectReason::kBadBeamCount)], 2U);
  EXPECT_EQ(sonar.rejected[static_cast<int>(RejectReason::kTimeBackwards)], 1U);
  EXPECT_EQ(sonar.missed, 2U);  // seq 0..6 were received (most rejected), 7 and 8 never came
  EXPECT_EQ(sonar.gaps, 1U);
  EXPECT_EQ(src.Stats(Stream::kDvl).rejected[static_cast<int>(RejectReason::kNonFinite)], 1U);
  EXPECT_EQ(src.Stats(Stream::kAttitude).rejected[static_cast<int>(RejectReason::kOutOfRange)], 1U);
}

TEST(SensorSource, SequenceGoingBackIsARestart) {
  std::deque<SensorSample> in{GoodScan(100, 40), GoodScan(200, 41), GoodScan(300, 0),
                              GoodScan(400, 1)};
  ScriptedSource src(in);
  SensorSample s;
  while (src.Next(s, 1000).outcome == NextOutcome::kSample) {
  }
  EXPECT_EQ(src.Stats(Stream::kSonar).delivered, 4U);
  EXPECT_EQ(src.Stats(Stream::kSonar).restarts, 1U);
  EXPECT_EQ(src.Stats(Stream::kSonar).missed, 0U);
}

TEST(SensorSource, AWildFutureStampDoesNotJamTheStreamButARealOutageIsBelieved) {
  // seq 3 carries a stamp 1000 s ahead: rejected, and the stream goes on.
  std::deque<SensorSample> in{GoodScan(100000, 0),     GoodScan(200000, 1), GoodScan(300000, 2),
                              GoodScan(1000000000, 3), GoodScan(400000, 4), GoodScan(500000, 5)};
  // Then the source is silent for 120 s and resumes: after three consistent samples it is
  // believed, and the outage is the stream's largest gap.
  for (std::uint32_t i = 0; i < 5; ++i) in.push_back(GoodScan(120500000 + 100000 * i, 6 + i));
  ScriptedSource src(in);
  SensorSample s;
  std::vector<std::int64_t> stamps;
  while (src.Next(s, 1000).outcome == NextOutcome::kSample) stamps.push_back(StampOf(s));
  const StreamStats& st = src.Stats(Stream::kSonar);
  EXPECT_EQ(st.rejected[static_cast<int>(RejectReason::kTimeJump)], 3U);  // wild one + 2 to confirm
  EXPECT_EQ(stamps, (std::vector<std::int64_t>{100000, 200000, 300000, 400000, 500000, 120700000,
                                               120800000, 120900000}));
  EXPECT_EQ(st.largest_gap_us, 120700000 - 500000);
}

TEST(CommandSink, ValidatesBeforeSending) {
  NullSink sink;
  Trajectory t;
  EXPECT_FALSE(sink.Send(t).ok());  // no waypoints
  t.count = 1;
  t.waypoints[0].x_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(sink.Send(t).ok());
  t.waypoints[0].x_m = 1;
  t.waypoints[0].speed_mps = -1;
  EXPECT_FALSE(sink.Send(t).ok());
  t.waypoints[0].speed_mps = 0.3;
  EXPECT_TRUE(sink.Send(t).ok());
  EXPECT_EQ(sink.sent, 1);
  EXPECT_EQ(sink.Stats().rejected, 3U);
  EXPECT_EQ(sink.Stats().sent, 1U);
}

TEST(Depth, PressureConversionRoundTrips) {
  ValidationOptions o;
  o.water_density_kgm3 = 1025;
  EXPECT_NEAR(DepthFromPressure(PressureAtDepth(12.5, o), o), 12.5, 1e-12);
  EXPECT_NEAR(PressureAtDepth(10, o) - o.atmospheric_pressure_pa, 1025 * 9.80665 * 10, 1e-9);
}

}  // namespace
}  // namespace glossy::hal
