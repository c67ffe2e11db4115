// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "alloc/crc32.hpp"
#include "replay/recorder.hpp"
#include "replay/replay_hal.hpp"
#include "sim_support.hpp"
#include "temp_path.hpp"

namespace glossy::replay {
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
  sim::SimOptions o = sim::SimOptionsFromConfig(c);
  o.seed = seed;
  o.duration_us = 3000000;
  sim::SimHal sim(glossy::testing::TankWorld(), o);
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
      ASSERT_TRUE(DecodeSample(static_cast<RecordType>(rec.type), rec.stamp_us, rec.payload, s).ok());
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
  EXPECT_EQ(counts[1], 15);   // DVL 5 Hz × 3 s
  EXPECT_EQ(counts[2], 60);   // attitude 20 Hz
  EXPECT_EQ(counts[3], 30);   // depth 10 Hz
  EXPECT_EQ(counts[4], 30);   // sonar 10 Hz
  EXPECT_EQ(counts[5], 6);    // status 2 Hz
  EXPECT_EQ(counts[16], 1);
  EXPECT_EQ(counts[32], 60);
  EXPECT_EQ(counts[33], 30);
}

// Replays until something other than a sample, checking each sample against `sent` in order;
// `count` is the number of samples delivered.
hal::NextResult ReplayAgainst(ReplayHal& replay, const std::vector<hal::SensorSample>& sent, std::size_t& count) {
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
    const auto expected = static_cast<std::size_t>(
        std::upper_bound(ends.begin(), ends.end(), cut) - ends.begin());
    ASSERT_EQ(n, expected) << cut;
    if (n < ends.size() && cut != (n == 0 ? kHeaderBytes : ends[n - 1])) {
      ASSERT_EQ(o, ReadOutcome::kError) << cut;
      const std::string want = "byte " + std::to_string(n == 0 ? kHeaderBytes : ends[n - 1]) + ": truncated";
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
            std::string_view::npos) << r.status.c_str();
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

}  // namespace
}  // namespace glossy::replay
