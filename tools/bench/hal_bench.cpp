// SPDX-License-Identifier: MIT
// glossy bench hal: simulated sonar scans per second (ray casting against the tank and against
// a ≥100k-triangle mesh world), a whole simulated second of all sensors, and log throughput.
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "config/config.hpp"
#include "hal/replay/recorder.hpp"
#include "hal/replay/replay_hal.hpp"
#include "hal/sim/sim_hal.hpp"
#include "hal/sim/surveys.hpp"

namespace glossy {
namespace {

config::Config Defaults() {
  config::LoadResult r = config::LoadConfig({});
  return *r.config;
}

const hal::sim::World& Tank() {
  static const hal::sim::World w = [] {
    hal::sim::World world;
    Status s =
        hal::sim::LoadWorld(std::string(GLOSSY_SOURCE_DIR) + "/config/worlds/tank.json", world);
    if (!s.ok()) std::fprintf(stderr, "%s\n", s.c_str());
    return world;
  }();
  return w;
}

// A 240 × 240 height field (114,242 triangles) as the sea bed of a 20 m box.
const hal::sim::World& MeshWorld() {
  static const hal::sim::World w = [] {
    const auto dir = std::filesystem::temp_directory_path() / "glossy_bench_mesh";
    std::filesystem::create_directories(dir);
    {
      std::ofstream obj(dir / "seabed.obj");
      constexpr int n = 240;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          const double x = -10 + 20.0 * i / (n - 1), y = -10 + 20.0 * j / (n - 1);
          obj << "v " << x << ' ' << y << ' ' << 3.0 + 0.3 * std::sin(1.7 * x) * std::cos(1.3 * y)
              << '\n';
        }
      for (int i = 0; i + 1 < n; ++i)
        for (int j = 0; j + 1 < n; ++j) {
          const int a = i * n + j + 1, b = a + 1, c = a + n, d = c + 1;
          obj << "f " << a << ' ' << b << ' ' << d << "\nf " << a << ' ' << d << ' ' << c << '\n';
        }
      std::ofstream(dir / "world.json")
          << R"({"name": "seabed", "bounds": {"min": [-10, -10, -1], "max": [10, 10, 5]},
                 "start": {"position": [0, 0, 1], "yaw_deg": 0},
                 "objects": [{"type": "mesh", "file": "seabed.obj"}]})";
    }
    hal::sim::World world;
    Status s = hal::sim::LoadWorld((dir / "world.json").string(), world);
    if (!s.ok()) std::fprintf(stderr, "%s\n", s.c_str());
    return world;
  }();
  return w;
}

void ScanBench(benchmark::State& state, const hal::sim::World& world, double pitch_deg) {
  config::Config c = Defaults();
  c.hal.sonar.mount_rpy_deg[1] = pitch_deg;
  hal::sim::SimHal sim(world, hal::sim::SimOptionsFromConfig(c));
  hal::SonarScan scan;
  hal::TrueScan truth;
  int hits = 0;
  for (auto _ : state) {
    sim.CastScan(scan, truth);
    for (int i = 0; i < 96; ++i) hits += truth.hit[static_cast<std::size_t>(i)];
    benchmark::DoNotOptimize(scan);
  }
  state.counters["scans_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["hit_fraction"] =
      static_cast<double>(hits) / (96.0 * static_cast<double>(state.iterations()));
  state.counters["triangles"] = static_cast<double>(world.TriangleCount());
}

void BM_ScanTank(benchmark::State& state) { ScanBench(state, Tank(), -15); }
BENCHMARK(BM_ScanTank)->Name("hal/sim_scan_tank");

void BM_ScanMesh(benchmark::State& state) { ScanBench(state, MeshWorld(), -60); }
BENCHMARK(BM_ScanMesh)->Name("hal/sim_scan_mesh_114k_triangles");

// One simulated second of every sensor at the configured rates (10 scans, 100 physics steps).
void BM_SimSecond(benchmark::State& state) {
  const config::Config c = Defaults();
  hal::sim::SimHal sim(Tank(), hal::sim::SimOptionsFromConfig(c));
  hal::Trajectory t;
  (void)hal::sim::MakeSurvey("perimeter", Tank(), 0.3, t);
  (void)static_cast<hal::CommandSink&>(sim).Send(t);
  hal::SensorSample s;
  for (auto _ : state) {
    const std::int64_t end = sim.SimTimeUs() + 1000000;
    while (sim.SimTimeUs() < end) (void)sim.Next(s, 0);
  }
  state.counters["realtime_factor"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimSecond)->Name("hal/sim_one_second_all_sensors");

std::string RecordLog() {
  static const std::string path = [] {
    const std::string p =
        (std::filesystem::temp_directory_path() / "glossy_bench_replay.log").string();
    const config::Config c = Defaults();
    hal::sim::SimOptions o = hal::sim::SimOptionsFromConfig(c);
    o.duration_us = 60000000;
    hal::sim::SimHal sim(Tank(), o);
    hal::replay::Recorder rec;
    (void)rec.Open(p, {hal::replay::kVersion, config::ConfigHash(c), hal::replay::LogSource::kSim});
    static_cast<hal::SensorSource&>(sim).SetObserver(&rec);
    sim.SetTruthSink(&rec);
    hal::SensorSample s;
    while (sim.Next(s, 0).outcome == hal::NextOutcome::kSample) {
    }
    (void)rec.Close();
    return p;
  }();
  return path;
}

// Replay as fast as possible: read, check CRC, decode and validate every sample of a 60 s log.
void BM_Replay(benchmark::State& state) {
  const std::string path = RecordLog();
  std::uint64_t records = 0, bytes = 0;
  for (auto _ : state) {
    hal::replay::ReplayHal replay({});
    (void)replay.Open(path);
    hal::SensorSample s;
    std::uint64_t n = 0;
    while (replay.Next(s, 0).outcome == hal::NextOutcome::kSample) ++n;
    records += n + replay.Skipped();
    bytes += replay.Reader().GoodBytes();
  }
  state.counters["records_per_s"] =
      benchmark::Counter(static_cast<double>(records), benchmark::Counter::kIsRate);
  state.SetBytesProcessed(static_cast<std::int64_t>(bytes));
}
BENCHMARK(BM_Replay)->Name("hal/replay_60s_log")->Unit(benchmark::kMillisecond);

// Recording: encode, CRC and write one sonar scan record.
void BM_RecordScan(benchmark::State& state) {
  hal::replay::Recorder rec;
  const std::string p =
      (std::filesystem::temp_directory_path() / "glossy_bench_record.log").string();
  (void)rec.Open(p, {});
  hal::SonarScan scan;
  scan.fan.beam_count = 96;
  for (auto _ : state) {
    ++scan.stamp_us;
    rec.OnSample(scan);
  }
  (void)rec.Close();
  state.counters["records_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RecordScan)->Name("hal/record_sonar_scan");

}  // namespace
}  // namespace glossy
