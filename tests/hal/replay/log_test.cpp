// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include "alloc/crc32.hpp"
#include "hal/from_config.hpp"
#include "hal/replay/command_check.hpp"
#include "hal/replay/recorder.hpp"
#include "hal/replay/replay_hal.hpp"
#include "sim_support.hpp"
#include "temp_path.hpp"

namespace glossy::hal::replay {
namespace {

std::string TempPath(const std::string& name) {
  return glossy::testing::TempPath("log_test_" + name).string();
}

std::vector<std::byte> ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<char> c((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::byte> b(c.size());
  std::memcpy(b.data(), c.data(), c.size());
  return b;
}

void WriteAll(const std::string& path, const std::vector<std::byte>& b) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

// Records 3 s of the simulator (samples, a command, truth) and returns the samples seen.
std::vector<hal::SensorSample> RecordSim(const std::string& path, std::uint64_t seed = 1) {
  const config::Config c = glossy::testing::DefaultConfig();
  hal::sim::SimOptions o = hal::sim::SimOptionsFromConfig(c);
  o.seed = seed;
  o.duration_us = 3000000;
  hal::sim::SimHal sim(glossy::testing::TankWorld(), o);
  Recorder rec;
  EXPECT_TRUE(rec.Open(path, {kVersion, config::ConfigHash(c), LogSource::kSim}).ok());
  static_cast<hal::SensorSource&>(sim).SetObserver(&rec);
  static_cast<hal::CommandSink&>(sim).SetObserver(&rec);
  sim.SetTruthSink(&rec);
  hal::Trajectory t;
  t.stamp_us = 1;
  t.id = 7;
  t.count = 1;
  t.waypoints[0] = {1.0, 0.5, 1.0, 0.3, 0.2};
  EXPECT_TRUE(static_cast<hal::CommandSink&>(sim).Send(t).ok());
  std::vector<hal::SensorSample> out;
  hal::SensorSample s;
  while (sim.Next(s, 0).outcome == hal::NextOutcome::kSample) out.push_back(s);
  EXPECT_TRUE(rec.Close().ok());
  return out;
}

TEST(Log, RoundTripsEveryRecordType) {
  const std::string path = TempPath("roundtrip.log");
  const std::vector<hal::SensorSample> sent = RecordSim(path);
  LogReader r;
  ASSERT_TRUE(r.Open(path).ok());
  EXPECT_EQ(r.Header().source, LogSource::kSim);
  std::map<std::uint16_t, int> counts;
  std::size_t k = 0;
  Record rec;
  while (r.Next(rec) == ReadOutcome::kRecord) {
    ++counts[rec.type];
    if (rec.type < 16) {
      hal::SensorSample s;
      ASSERT_TRUE(
          DecodeSample(static_cast<RecordType>(rec.type), rec.stamp_us, rec.payload, s).ok());
      ASSERT_LT(k, sent.size());
      EXPECT_EQ(glossy::testing::SampleBytes(s), glossy::testing::SampleBytes(sent[k])) << k;
      ++k;
    } else if (rec.type == static_cast<std::uint16_t>(RecordType::kTrajectory)) {
      hal::Trajectory t;
      ASSERT_TRUE(DecodeTrajectory(rec.stamp_us, rec.payload, t).ok());
      EXPECT_EQ(t.id, 7U);
      EXPECT_DOUBLE_EQ(t.waypoints[0].yaw_rad, 0.3);
    } else if (rec.type == static_cast<std::uint16_t>(RecordType::kTrueScan)) {
      hal::TrueScan t;
      ASSERT_TRUE(DecodeTrueScan(rec.stamp_us, rec.payload, t).ok());
      EXPECT_EQ(t.beam_count, 96);
    } else if (rec.type == static_cast<std::uint16_t>(RecordType::kTruePose)) {
      hal::TruePose t;
      ASSERT_TRUE(DecodeTruePose(rec.stamp_us, rec.payload, t).ok());
    }
  }
  EXPECT_TRUE(r.Error().ok()) << r.Error().c_str();
  EXPECT_EQ(k, sent.size());
  EXPECT_EQ(counts[1], 15);  // DVL 5 Hz × 3 s
  EXPECT_EQ(counts[2], 60);  // attitude 20 Hz
  EXPECT_EQ(counts[3], 30);  // depth 10 Hz
  EXPECT_EQ(counts[4], 30);  // sonar 10 Hz
  EXPECT_EQ(counts[5], 6);   // status 2 Hz
  EXPECT_EQ(counts[16], 1);
  EXPECT_EQ(counts[32], 60);
  EXPECT_EQ(counts[33], 30);
}

// Replays until something other than a sample, checking each sample against `sent` in order;
// `count` is the number of samples delivered.
hal::NextResult ReplayAgainst(ReplayHal& replay, const std::vector<hal::SensorSample>& sent,
                              std::size_t& count) {
  hal::SensorSample s;
  hal::NextResult res;
  count = 0;
  while ((res = replay.Next(s, 0)).outcome == hal::NextOutcome::kSample) {
    if (count >= sent.size()) {
      ADD_FAILURE() << "more samples replayed than were sent";
      break;
    }
    EXPECT_EQ(glossy::testing::SampleBytes(s), glossy::testing::SampleBytes(sent[count])) << count;
    ++count;
  }
  return res;
}

TEST(Log, ReplayDeliversOnlySamplesInOrder) {
  const std::string path = TempPath("replay.log");
  const std::vector<hal::SensorSample> sent = RecordSim(path);
  ReplayHal replay({});
  ASSERT_TRUE(replay.Open(path).ok());
  std::size_t k = 0;
  const hal::NextResult res = ReplayAgainst(replay, sent, k);
  ASSERT_LE(k, sent.size());
  EXPECT_EQ(res.outcome, hal::NextOutcome::kEndOfStream);
  EXPECT_EQ(k, sent.size());
  EXPECT_EQ(replay.Skipped(), 91U);  // 1 command + 60 true poses + 30 true scans
}

// Every truncation point yields exactly the records before it, then an error naming the offset.
TEST(Log, TruncationAtEveryByteKeepsTheGoodPrefix) {
  const std::string path = TempPath("trunc_src.log");
  RecordSim(path);
  const std::vector<std::byte> full = ReadAll(path);
  std::vector<std::uint64_t> ends;  // end offset of each record
  {
    LogReader r;
    ASSERT_TRUE(r.Open(path).ok());
    Record rec;
    while (r.Next(rec) == ReadOutcome::kRecord) ends.push_back(r.GoodBytes());
  }
  for (std::size_t cut = 0; cut < full.size(); cut += (cut < 2000 ? 1 : 97)) {
    LogReader r;
    Status open = r.OpenMemory(std::span<const std::byte>(full.data(), cut));
    if (cut < kHeaderBytes) {
      ASSERT_FALSE(open.ok()) << cut;
      continue;
    }
    ASSERT_TRUE(open.ok()) << cut;
    std::size_t n = 0;
    Record rec;
    ReadOutcome o;
    while ((o = r.Next(rec)) == ReadOutcome::kRecord) ++n;
    const auto expected =
        static_cast<std::size_t>(std::upper_bound(ends.begin(), ends.end(), cut) - ends.begin());
    ASSERT_EQ(n, expected) << cut;
    if (n < ends.size() && cut != (n == 0 ? kHeaderBytes : ends[n - 1])) {
      ASSERT_EQ(o, ReadOutcome::kError) << cut;
      const std::string want =
          "byte " + std::to_string(n == 0 ? kHeaderBytes : ends[n - 1]) + ": truncated";
      EXPECT_NE(r.Error().message().find(want), std::string_view::npos) << r.Error().c_str();
    } else {
      EXPECT_EQ(o, ReadOutcome::kEnd) << cut;
    }
  }
}

TEST(Log, CorruptionForeignAndEmptyFilesGiveLocatedErrors) {
  const std::string path = TempPath("corrupt.log");
  RecordSim(path);
  std::vector<std::byte> bytes = ReadAll(path);
  bytes[kHeaderBytes + 20] ^= std::byte{0x40};  // inside the first record's payload
  WriteAll(path, bytes);
  LogReader r;
  ASSERT_TRUE(r.Open(path).ok());
  Record rec;
  EXPECT_EQ(r.Next(rec), ReadOutcome::kError);
  EXPECT_NE(r.Error().message().find("byte 32: record CRC mismatch"), std::string_view::npos)
      << r.Error().c_str();

  WriteAll(path, std::vector<std::byte>(100, std::byte{'x'}));
  EXPECT_NE(r.Open(path).message().find("not a Glossy log"), std::string_view::npos);
  WriteAll(path, {});
  EXPECT_NE(r.Open(path).message().find("shorter than the 32-byte header"), std::string_view::npos);
  EXPECT_NE(r.Open("/nonexistent/x.log").message().find("/nonexistent/x.log: cannot open"),
            std::string_view::npos);
  // A huge length field is refused before any read.
  RecordSim(path);
  bytes = ReadAll(path);
  const std::uint32_t huge = 0x7fffffff;
  std::memcpy(bytes.data() + kHeaderBytes + 4, &huge, 4);
  WriteAll(path, bytes);
  ASSERT_TRUE(r.Open(path).ok());
  EXPECT_EQ(r.Next(rec), ReadOutcome::kError);
  EXPECT_NE(r.Error().message().find("exceeds the 4096-byte limit"), std::string_view::npos);
}

TEST(Log, ReplayReportsTheErrorAfterTheGoodPrefix) {
  const std::string path = TempPath("prefix.log");
  const std::vector<hal::SensorSample> sent = RecordSim(path);
  std::vector<std::byte> bytes = ReadAll(path);
  bytes.resize(bytes.size() / 2);
  WriteAll(path, bytes);
  ReplayHal replay({});
  ASSERT_TRUE(replay.Open(path).ok());
  std::size_t k = 0;
  const hal::NextResult res = ReplayAgainst(replay, sent, k);
  EXPECT_GT(k, sent.size() / 3);
  hal::SensorSample s;
  ASSERT_EQ(res.outcome, hal::NextOutcome::kError);
  EXPECT_NE(res.status.message().find("truncated"), std::string_view::npos) << res.status.c_str();
  EXPECT_EQ(replay.Next(s, 0).outcome, hal::NextOutcome::kEndOfStream);
}

void AppendRecord(std::vector<std::byte>& b, std::uint16_t type, std::int64_t stamp,
                  const std::vector<std::byte>& payload) {
  std::vector<std::byte> r(kRecordHeaderBytes + payload.size());
  const auto len = static_cast<std::uint32_t>(payload.size());
  std::memcpy(r.data(), &type, 2);
  std::memcpy(r.data() + 4, &len, 4);
  std::memcpy(r.data() + 8, &stamp, 8);
  if (!payload.empty()) std::memcpy(r.data() + kRecordHeaderBytes, payload.data(), payload.size());
  const std::uint32_t crc = Crc32(r);
  b.insert(b.end(), r.begin(), r.end());
  const auto* c = reinterpret_cast<const std::byte*>(&crc);
  b.insert(b.end(), c, c + 4);
}

std::vector<std::byte> DepthPayload(std::uint32_t seq, double pressure) {
  hal::DepthSample d;
  d.seq = seq;
  d.pressure_pa = pressure;
  std::vector<std::byte> p(kMaxPayloadBytes);
  RecordType t{};
  p.resize(EncodeSample(d, p.data(), t));
  return p;
}

TEST(Log, UnknownTypesAreSkippedAndAMalformedSampleEndsTheStream) {
  std::vector<std::byte> b(kHeaderBytes);
  EncodeHeader({}, std::span<std::byte, kHeaderBytes>(b.data(), kHeaderBytes));
  AppendRecord(b, 3, 100, DepthPayload(0, 110000));
  AppendRecord(b, 7, 150, {std::byte{1}, std::byte{2}});  // a type this build does not know
  AppendRecord(b, 3, 200, DepthPayload(1, 110000));
  const std::size_t bad_at = b.size();
  AppendRecord(b, 3, 300, {std::byte{1}, std::byte{2}, std::byte{3}});  // CRC fine, payload not
  AppendRecord(b, 3, 400, DepthPayload(3, 110000));
  const std::string path = TempPath("malformed.log");
  WriteAll(path, b);
  ReplayHal replay({});
  ASSERT_TRUE(replay.Open(path).ok());
  hal::SensorSample s;
  EXPECT_EQ(replay.Next(s, 0).outcome, hal::NextOutcome::kSample);
  EXPECT_EQ(replay.Next(s, 0).outcome, hal::NextOutcome::kSample);
  EXPECT_EQ(hal::StampOf(s), 200);
  const hal::NextResult r = replay.Next(s, 0);
  ASSERT_EQ(r.outcome, hal::NextOutcome::kError);
  EXPECT_NE(r.status.message().find(path + ": byte " + std::to_string(bad_at) + ": depth payload"),
            std::string_view::npos)
      << r.status.c_str();
  EXPECT_EQ(replay.Next(s, 0).outcome, hal::NextOutcome::kEndOfStream);
  EXPECT_EQ(replay.Next(s, 0).outcome, hal::NextOutcome::kEndOfStream);
  EXPECT_EQ(replay.Skipped(), 1U);
}

TEST(Log, RecordedSpeedPacesByStamps) {
  const std::string path = TempPath("paced.log");
  RecordSim(path);
  ReplayOptions o;
  o.recorded_speed = true;
  ReplayHal replay(o);
  ASSERT_TRUE(replay.Open(path).ok());
  hal::SensorSample s;
  hal::SteadyClock clock;
  const std::int64_t t0 = clock.NowUs();
  std::int64_t first = -1, last = 0;
  int n = 0;
  while (n < 40 && replay.Next(s, 1000000).outcome == hal::NextOutcome::kSample) {
    if (first < 0) first = hal::StampOf(s);
    last = hal::StampOf(s);
    ++n;
  }
  const std::int64_t elapsed = clock.NowUs() - t0;
  EXPECT_GE(elapsed, (last - first) * 9 / 10);  // never faster than recorded
}

// ---- Hostile logs (issue 17). Each is crafted with the log-format writer (EncodeSample,
// AppendRecord) or the Recorder, as a hostile user would write them.

std::vector<std::byte> HeaderBytes() {
  std::vector<std::byte> b(kHeaderBytes);
  EncodeHeader({}, std::span<std::byte, kHeaderBytes>(b.data(), kHeaderBytes));
  return b;
}

std::vector<std::byte> Payload(const hal::SensorSample& s) {
  std::vector<std::byte> p(kMaxPayloadBytes);
  RecordType t{};
  p.resize(EncodeSample(s, p.data(), t));
  return p;
}

// A scan every check accepts at the default configuration: 96 beams, all at 2 m.
hal::SonarScan GoodScan(std::uint32_t seq, std::int64_t stamp_us) {
  hal::SonarScan s;
  s.seq = seq;
  s.stamp_us = stamp_us;
  s.fan = hal::SonarFanFromConfig(glossy::testing::DefaultConfig());
  for (std::size_t i = 0; i < s.fan.beam_count; ++i) {
    s.range_m[i] = 2.0F;
    s.intensity[i] = 1.0F;
  }
  return s;
}

// A status record whose boolean `idle` byte is 2 (offset 12 of the payload).
std::vector<std::byte> BadBoolLog(std::size_t& bad_at) {
  std::vector<std::byte> b = HeaderBytes();
  AppendRecord(b, 3, 100, DepthPayload(0, 110000));
  hal::VehicleStatus st;
  st.stamp_us = 200;
  std::vector<std::byte> p = Payload(st);
  p[12] = std::byte{2};
  bad_at = b.size();
  AppendRecord(b, 5, 200, p);
  AppendRecord(b, 3, 300, DepthPayload(1, 110000));
  return b;
}

// A sonar record of 97 beams, its length consistent with them (86 + 8 × 97 bytes).
std::vector<std::byte> Beams97Log(std::size_t& bad_at) {
  std::vector<std::byte> b = HeaderBytes();
  AppendRecord(b, 3, 100, DepthPayload(0, 110000));
  std::vector<std::byte> p = Payload(GoodScan(0, 200));
  EXPECT_EQ(p.size(), 86U + 8U * 96U);  // docs/log-format.md: 86 + 8 n
  const std::uint16_t n = 97;
  std::memcpy(p.data() + 4, &n, 2);
  p.resize(p.size() + 8);
  bad_at = b.size();
  AppendRecord(b, 4, 200, p);
  return b;
}

// Every reader of a log (LogReader for glossy log info, the decoded records glossy log export
// writes, ReplayHal for glossy map) stops at the same record with the same located error.
void ExpectEveryReaderStopsAt(const std::string& path, std::size_t bad_at,
                              const std::string& what) {
  const std::string want = path + ": byte " + std::to_string(bad_at) + ": " + what;
  LogReader r;
  ASSERT_TRUE(r.Open(path).ok());
  Record rec;
  ReadOutcome o;
  std::size_t good = 0;
  while ((o = r.Next(rec)) == ReadOutcome::kRecord) {
    EXPECT_FALSE(std::holds_alternative<std::monostate>(rec.value)) << "decoded";
    ++good;
  }
  ASSERT_EQ(o, ReadOutcome::kError);
  EXPECT_EQ(good, 1U);
  EXPECT_NE(r.Error().message().find(want), std::string_view::npos) << r.Error().c_str();
  ReplayHal replay({});
  ASSERT_TRUE(replay.Open(path).ok());
  hal::SensorSample s;
  EXPECT_EQ(replay.Next(s, 0).outcome, hal::NextOutcome::kSample);
  const hal::NextResult res = replay.Next(s, 0);
  ASSERT_EQ(res.outcome, hal::NextOutcome::kError);
  EXPECT_EQ(std::string(res.status.message()), std::string(r.Error().message()));
}

TEST(HostileLog, EveryReaderRejectsABooleanByteOf2AndA97BeamScanAtTheSameByte) {
  std::size_t bad_at = 0;
  const std::string bool_path = TempPath("bad_bool.log");
  WriteAll(bool_path, BadBoolLog(bad_at));
  ExpectEveryReaderStopsAt(bool_path, bad_at, "status payload is malformed");
  const std::string beams_path = TempPath("beams97.log");
  WriteAll(beams_path, Beams97Log(bad_at));
  ExpectEveryReaderStopsAt(beams_path, bad_at, "sonar payload is malformed");
  // A true scan's hit flag is a boolean too.
  hal::TrueScan ts;
  ts.beam_count = 1;
  std::vector<std::byte> p(kMaxPayloadBytes);
  p.resize(EncodeTrueScan(ts, p.data()));
  p[4 + 48 + 2] = std::byte{2};  // seq, vehicle pose, n, then the first hit byte
  RecordValue v;
  EXPECT_FALSE(DecodeRecord(static_cast<std::uint16_t>(RecordType::kTrueScan), 0, p, v).ok());
}

TEST(HostileLog, DirectoriesAndFifosAreRefusedAsLogsWithoutBlocking) {
  const std::string dir = TempPath("a_directory.log");
  std::filesystem::create_directories(dir);
  LogReader r;
  Status s = r.Open(dir);
  EXPECT_NE(s.message().find(dir + ": is a directory, not a log file"), std::string_view::npos)
      << s.c_str();
  const std::string fifo = TempPath("a_fifo.log");
  std::filesystem::remove(fifo);
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  s = r.Open(fifo);  // no writer: a plain open would block here
  EXPECT_NE(s.message().find("is a FIFO"), std::string_view::npos) << s.c_str();
  ReplayHal replay({});
  EXPECT_FALSE(replay.Open("/dev/zero").ok());
}

// A log whose sonar descriptions are absurd (mount offset 1e308, maximum range 1e308, beam width
// 1e30, a NaN mount angle) and whose ground truth is NaN or far away, around valid records.
void WriteAbsurdLog(const std::string& path) {
  Recorder rec;
  ASSERT_TRUE(rec.Open(path, {kVersion, 0, LogSource::kSim}).ok());
  std::uint32_t seq = 0;
  std::int64_t t = 100000;
  auto scan = [&](auto&& spoil) {
    hal::SonarScan s = GoodScan(seq++, t += 100000);
    spoil(s.fan);
    hal::TrueScan ts;
    ts.stamp_us = s.stamp_us;
    ts.seq = s.seq;
    ts.beam_count = 96;
    rec.OnTrueScan(ts);
    rec.OnSample(s);
  };
  scan([](hal::SonarFan& f) { f.mount.x_m = 1e308; });
  scan([](hal::SonarFan& f) { f.max_range_m = 1e308; });
  scan([](hal::SonarFan& f) { f.beam_width_rad = 1e30; });
  scan([](hal::SonarFan& f) { f.mount.pitch_rad = std::numeric_limits<double>::quiet_NaN(); });
  scan([](hal::SonarFan&) {});  // valid
  hal::TruePose p;
  p.stamp_us = t;
  rec.OnTruePose(p);  // valid
  p.pose.x_m = std::numeric_limits<double>::quiet_NaN();
  rec.OnTruePose(p);
  p.pose.x_m = 1e300;
  rec.OnTruePose(p);
  hal::TrueScan ts;
  ts.beam_count = 1;
  ts.vehicle.yaw_rad = std::numeric_limits<double>::infinity();
  rec.OnTrueScan(ts);
  ts.vehicle.yaw_rad = 0;
  ts.hit[0] = 1;
  ts.point_m[0] = 1e30F;
  rec.OnTrueScan(ts);
  ASSERT_TRUE(rec.Close().ok());
}

TEST(HostileLog, AbsurdSonarFansAndGroundTruthAreRejectedAndCountedByReason) {
  const std::string path = TempPath("absurd.log");
  WriteAbsurdLog(path);
  hal::LatestTruth truth;
  ReplayOptions o;
  o.validation = hal::ValidationFromConfig(glossy::testing::DefaultConfig());
  ReplayHal replay(o);
  replay.SetTruthSink(&truth);
  ASSERT_TRUE(replay.Open(path).ok());
  hal::SensorSample s;
  int delivered = 0;
  while (replay.Next(s, 0).outcome == hal::NextOutcome::kSample) ++delivered;
  EXPECT_EQ(delivered, 1);
  const hal::StreamStats& sonar =
      static_cast<hal::SensorSource&>(replay).Stats(hal::Stream::kSonar);
  EXPECT_EQ(sonar.received, 5U);
  EXPECT_EQ(sonar.rejected[static_cast<std::size_t>(hal::RejectReason::kOutOfRange)], 3U);
  EXPECT_EQ(sonar.rejected[static_cast<std::size_t>(hal::RejectReason::kNonFinite)], 1U);
  const hal::StreamStats& poses = replay.TruePoseStats();
  EXPECT_EQ(poses.received, 3U);
  EXPECT_EQ(poses.delivered, 1U);
  EXPECT_EQ(poses.rejected[static_cast<std::size_t>(hal::RejectReason::kNonFinite)], 1U);
  EXPECT_EQ(poses.rejected[static_cast<std::size_t>(hal::RejectReason::kOutOfRange)], 1U);
  const hal::StreamStats& scans = replay.TrueScanStats();
  EXPECT_EQ(scans.received, 7U);
  EXPECT_EQ(scans.delivered, 5U);
  EXPECT_EQ(scans.rejected[static_cast<std::size_t>(hal::RejectReason::kNonFinite)], 1U);
  EXPECT_EQ(scans.rejected[static_cast<std::size_t>(hal::RejectReason::kOutOfRange)], 1U);
  EXPECT_EQ(truth.Scans(), 5U);  // only valid truth reaches the sink
  EXPECT_TRUE(std::isfinite(truth.Pose().pose.x_m));

  // The bounds themselves (docs/hal.md): just inside is accepted, just outside is not.
  const hal::ValidationOptions v = o.validation;
  hal::RejectReason reason{};
  hal::SonarFan f = GoodScan(0, 1).fan;
  EXPECT_TRUE(hal::CheckFan(f, v, reason));
  f.max_range_m = hal::kMaxSonarRangeM;
  EXPECT_TRUE(hal::CheckFan(f, v, reason));
  f.max_range_m = std::nextafter(hal::kMaxSonarRangeM, 1e9);
  EXPECT_FALSE(hal::CheckFan(f, v, reason));
  f = GoodScan(0, 1).fan;
  f.mount.z_m = -hal::kMaxMountOffsetM - 1e-9;
  EXPECT_FALSE(hal::CheckFan(f, v, reason));
  EXPECT_EQ(reason, hal::RejectReason::kOutOfRange);
  hal::TruePose tp;
  tp.u_mps = v.max_speed_mps * 1.01;
  EXPECT_FALSE(hal::CheckTruePose(tp, v, reason));
  tp.u_mps = 0;
  tp.pose.pitch_rad = 2.0;
  EXPECT_FALSE(hal::CheckTruePose(tp, v, reason));
  tp.pose.pitch_rad = 0;
  tp.pose.z_m = hal::kMaxWorldCoordinateM;
  EXPECT_TRUE(hal::CheckTruePose(tp, v, reason));
}

// Writes the hostile logs the CLI tests of glossy log and glossy map read (tests/CMakeLists.txt)
// into $GLOSSY_HOSTILE_LOG_DIR; skipped when it is not set.
TEST(HostileLog, WriteLogsForTheCliTests) {
  const char* dir = std::getenv("GLOSSY_HOSTILE_LOG_DIR");
  if (dir == nullptr) GTEST_SKIP() << "GLOSSY_HOSTILE_LOG_DIR is not set";
  std::filesystem::create_directories(dir);
  const std::filesystem::path d(dir);
  std::size_t bad_at = 0;
  WriteAll((d / "bad_bool.log").string(), BadBoolLog(bad_at));
  WriteAll((d / "beams97.log").string(), Beams97Log(bad_at));
  // Every scan has an absurd fan.
  {
    Recorder rec;
    ASSERT_TRUE(rec.Open((d / "absurd_fan.log").string(), {kVersion, 0, LogSource::kSim}).ok());
    for (std::uint32_t i = 0; i < 30; ++i) {
      hal::SonarScan s = GoodScan(i, 100000 * (i + 1));
      if (i % 3 == 0) s.fan.mount.x_m = 1e308;
      if (i % 3 == 1) s.fan.max_range_m = 1e308;
      if (i % 3 == 2) s.fan.beam_width_rad = 1e30;
      rec.OnSample(s);
    }
    ASSERT_TRUE(rec.Close().ok());
  }
  // Valid scans whose true scans (the poses of --poses true) are NaN.
  {
    Recorder rec;
    ASSERT_TRUE(rec.Open((d / "nan_truth.log").string(), {kVersion, 0, LogSource::kSim}).ok());
    for (std::uint32_t i = 0; i < 20; ++i) {
      const hal::SonarScan s = GoodScan(i, 100000 * (i + 1));
      hal::TruePose p;
      p.stamp_us = s.stamp_us;
      p.pose.x_m = std::numeric_limits<double>::quiet_NaN();
      rec.OnTruePose(p);
      hal::TrueScan ts;
      ts.stamp_us = s.stamp_us;
      ts.seq = s.seq;
      ts.beam_count = 96;
      ts.vehicle = p.pose;
      rec.OnTrueScan(ts);
      rec.OnSample(s);
    }
    ASSERT_TRUE(rec.Close().ok());
  }
}

// A log of three commands (and a sample between them, which CommandCheck skips).
std::string CommandLog(const std::string& name, std::vector<hal::Trajectory>& commands) {
  const std::string path = TempPath(name);
  Recorder rec;
  EXPECT_TRUE(rec.Open(path, {kVersion, 0, LogSource::kSim}).ok());
  for (std::uint32_t k = 0; k < 3; ++k) {
    hal::Trajectory t;
    t.stamp_us = 1000 * (k + 1);
    t.id = k + 1;
    t.count = 2;
    t.waypoints[0] = {1.0 * k, 0.5, 1.0, 0.3, 0.2};
    t.waypoints[1] = {2.0 * k, -0.5, 1.5, -0.3, 0.0};
    rec.OnCommand(t);
    hal::DepthSample d;
    d.stamp_us = t.stamp_us + 1;
    d.pressure_pa = 110000;
    rec.OnSample(d);
    commands.push_back(t);
  }
  EXPECT_TRUE(rec.Close().ok());
  return path;
}

TEST(CommandCheck, TheLogsOwnCommandsMatch) {
  std::vector<hal::Trajectory> logged;
  const std::string path = CommandLog("commands_same.log", logged);
  CommandCheck check;
  ASSERT_TRUE(check.Open(path).ok());
  for (const hal::Trajectory& t : logged) check.Compare(t);
  check.Finish();
  EXPECT_EQ(check.Stats().sent, 3U);
  EXPECT_EQ(check.Stats().matched, 3U);
  EXPECT_EQ(check.Stats().differing, 0U);
  EXPECT_EQ(check.Stats().unsent, 0U);
  EXPECT_STREQ(check.FirstDifference(), "");
  EXPECT_TRUE(check.ReadError().ok());
}

TEST(CommandCheck, NamesTheFirstDifferenceAndCountsEveryOne) {
  std::vector<hal::Trajectory> logged;
  const std::string path = CommandLog("commands_differ.log", logged);
  CommandCheck check;
  ASSERT_TRUE(check.Open(path).ok());
  hal::Trajectory moved = logged[1];
  moved.waypoints[1].y_m = -0.25;
  hal::Trajectory shorter = logged[2];
  shorter.count = 1;
  check.Compare(logged[0]);
  check.Compare(moved);
  check.Compare(shorter);
  check.Compare(logged[2]);  // one more than the log has
  EXPECT_EQ(check.Stats().sent, 4U);
  EXPECT_EQ(check.Stats().matched, 1U);
  EXPECT_EQ(check.Stats().differing, 3U);
  EXPECT_STREQ(check.FirstDifference(),
               "command 2: (id 2) waypoint 1 y_m is -0.5 in the log, -0.25 sent");
}

TEST(CommandCheck, CountsTheLogsCommandsNeverSent) {
  std::vector<hal::Trajectory> logged;
  const std::string path = CommandLog("commands_unsent.log", logged);
  CommandCheck check;
  ASSERT_TRUE(check.Open(path).ok());
  check.Compare(logged[0]);
  check.Finish();
  EXPECT_EQ(check.Stats().matched, 1U);
  EXPECT_EQ(check.Stats().unsent, 2U);
}

TEST(CommandCheck, ADamagedLogEndsTheComparisonWithItsError) {
  std::vector<hal::Trajectory> logged;
  const std::string path = CommandLog("commands_damaged.log", logged);
  std::vector<std::byte> bytes = ReadAll(path);
  bytes.resize(bytes.size() - 3);  // the last record (a depth sample) is cut
  WriteAll(path, bytes);
  CommandCheck check;
  ASSERT_TRUE(check.Open(path).ok());
  for (const hal::Trajectory& t : logged) check.Compare(t);
  hal::Trajectory extra = logged[2];
  extra.id = 9;
  check.Compare(extra);
  EXPECT_EQ(check.Stats().matched, 3U);
  EXPECT_EQ(check.Stats().differing, 1U);
  EXPECT_FALSE(check.ReadError().ok());
  EXPECT_NE(std::string(check.FirstDifference())
                .find("command 4: id 9 sent, but the log has no "
                      "more commands ("),
            std::string::npos)
      << check.FirstDifference();
  EXPECT_NE(std::string(check.FirstDifference()).find("truncated"), std::string::npos);
}

TEST(CommandCheck, AMissingLogIsRefusedByName) {
  CommandCheck check;
  const Status s = check.Open(TempPath("no_such_commands.log"));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(std::string(s.c_str()).find("no_such_commands.log"), std::string::npos) << s.c_str();
}

}  // namespace
}  // namespace glossy::hal::replay
