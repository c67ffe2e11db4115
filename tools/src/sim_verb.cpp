// SPDX-License-Identifier: MIT
// glossy sim: runs the simulator along a scripted survey, in-process (recording a log) or as the
// vehicle process on DDS (--dds).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "firmware_app/number_option.hpp"
#include "hal/replay/recorder.hpp"
#include "hal/sim/sim_hal.hpp"
#include "hal/sim/surveys.hpp"
#include "tools/sim_dds.hpp"
#include "tools/verbs.hpp"

namespace glossy::tools {
namespace {

constexpr const char* kUsage =
    "usage: glossy sim [--world FILE] [--seed N] [--survey perimeter|lawnmower|FILE.json]\n"
    "                  [--duration S] [--speed MPS] [--record LOG]\n"
    "                  [--dds [--time-scale F] [--wait-subscriber S]]\n"
    "                  [--config FILE] [--set path=value]...\n"
    "Runs the simulated HAUV in a world along a survey (repeated until --duration seconds of\n"
    "simulated time, default 60) and records every sample, command and the ground truth to LOG.\n"
    "With --dds it is the vehicle process instead: it publishes the sensors on DDS at wall-clock\n"
    "rate (hal.dds_config_file, loopback only) and follows the waypoints it receives; without a\n"
    "waypoint command it flies the survey; --time-scale runs F simulated seconds per second,\n"
    "--wait-subscriber waits up to S seconds for a sonar subscriber before starting. Defaults: "
    "world hal.world_file, seed hal.seed,\n"
    "survey perimeter, speed 0.3 m/s.\n";

int Usage(const std::string& message) { return UsageError("sim", message, kUsage); }

void PrintStats(std::FILE* out, const hal::SensorSource& s) {
  std::fputs("\"streams\":{", out);
  for (int k = 0; k < hal::kStreamCount; ++k) {
    const hal::StreamStats& st = s.Stats(static_cast<hal::Stream>(k));
    std::fprintf(out, "%s\"%s\":{\"delivered\":%llu,\"rejected\":%llu,\"missed\":%llu}",
                 k == 0 ? "" : ",", hal::StreamName(static_cast<hal::Stream>(k)),
                 static_cast<unsigned long long>(st.delivered),
                 static_cast<unsigned long long>(st.TotalRejected()),
                 static_cast<unsigned long long>(st.missed));
  }
  std::fputs("}", out);
}

// Tracks the true path length for the summary.
struct PathTruth final : hal::TruthSink {
  hal::TrueScan last_scan{};
  hal::TruePose last{};
  bool have = false;
  double distance_m = 0;
  hal::TruthSink* next = nullptr;
  void OnTruePose(const hal::TruePose& p) override {
    if (have)
      distance_m += std::hypot(p.pose.x_m - last.pose.x_m, p.pose.y_m - last.pose.y_m,
                               p.pose.z_m - last.pose.z_m);
    last = p;
    have = true;
    if (next != nullptr) next->OnTruePose(p);
  }
  void OnTrueScan(const hal::TrueScan& s) override {
    if (next != nullptr) next->OnTrueScan(s);
  }
};

}  // namespace

int RunSim(int argc, char** argv) {
  firmware_app::ConfigArgs cargs;
  std::string world_file, survey = "perimeter", record;
  double duration_s = 60, speed = 0.3;
  std::uint64_t seed = 0;
  bool have_seed = false;
  bool dds = false;
  SimDdsOptions dds_options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    std::string error;
    if (cargs.Consume(argc, argv, i, error)) continue;
    if (!error.empty()) return Usage(error);
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return firmware_app::kExitOk;
    }
    if (a == "--dds") {
      dds = true;
      continue;
    }
    if (i + 1 >= argc) return Usage(a + " needs a value");
    const char* v = argv[++i];
    // Stores the parsed value of the option (in the type it is used in) or the error.
    Status parsed;
    auto take = [&](auto* out, auto range, const char* noun) {
      const auto r = firmware_app::ParseOption(a, v, range, noun);
      if (r.ok()) *out = *r;
      parsed = r.status();
    };
    if (a == "--world")
      world_file = v;
    else if (a == "--survey")
      survey = v;
    else if (a == "--record")
      record = v;
    else if (a == "--duration") {
      take(&duration_s, firmware_app::OptionRange<double>{0.001, 1e7}, "seconds");
    } else if (a == "--speed") {
      take(&speed, firmware_app::OptionRange<double>{0.01, 5}, "m/s");
    } else if (a == "--time-scale") {
      take(&dds_options.time_scale, firmware_app::OptionRange<double>{0.01, 1000}, "a factor");
    } else if (a == "--wait-subscriber") {
      take(&dds_options.wait_subscriber_s, firmware_app::OptionRange<double>{0, 3600}, "seconds");
    } else if (a == "--seed") {
      take(&seed, firmware_app::OptionRange<std::uint64_t>{}, "a non-negative integer");
      have_seed = parsed.ok();
    } else {
      return Usage("unknown option '" + a + "'");
    }
    if (!parsed.ok()) return Usage(parsed.c_str());
  }
  config::Config c;
  if (!firmware_app::LoadOrReport("glossy sim", cargs, c)) return firmware_app::kExitFailure;
  if (world_file.empty()) world_file = c.hal.world_file;
  if (have_seed) c.hal.seed = seed;
  hal::sim::World world;
  if (Status s = hal::sim::LoadWorld(world_file, world); !s.ok()) {
    std::fprintf(stderr, "glossy sim: %s\n", s.c_str());
    return firmware_app::kExitFailure;
  }
  hal::Trajectory plan;
  if (Status s = hal::sim::MakeSurvey(survey, world, speed, plan); !s.ok()) {
    std::fprintf(stderr, "glossy sim: %s\n", s.c_str());
    return firmware_app::kExitFailure;
  }
  hal::sim::SimOptions o = hal::sim::SimOptionsFromConfig(c);
  o.duration_us = static_cast<std::int64_t>(std::llround(duration_s * 1e6));
  if (dds) {
    dds_options.record = record;
    return RunSimDds(c, world, o, plan, dds_options);
  }

  hal::sim::SimHal simhal(world, o);
  hal::SensorSource& sensors = simhal;
  hal::CommandSink& commands = simhal;
  hal::replay::Recorder rec;
  PathTruth path;
  simhal.SetTruthSink(&path);
  if (!record.empty()) {
    if (Status s = rec.Open(
            record, {hal::replay::kVersion, config::ConfigHash(c), hal::replay::LogSource::kSim});
        !s.ok()) {
      std::fprintf(stderr, "glossy sim: %s\n", s.c_str());
      return firmware_app::kExitFailure;
    }
    sensors.SetObserver(&rec);
    commands.SetObserver(&rec);
    path.next = &rec;
  }
  std::uint32_t loops = 0;
  hal::SensorSample s;
  for (;;) {
    if (simhal.CurrentStatus().idle) {
      hal::Trajectory t = plan;
      t.id = ++loops;
      t.stamp_us = o.start_stamp_us + simhal.SimTimeUs();
      if (Status st = commands.Send(t); !st.ok()) {
        std::fprintf(stderr, "glossy sim: %s\n", st.c_str());
        return firmware_app::kExitFailure;
      }
    }
    const hal::NextResult r = sensors.Next(s, 0);
    if (r.outcome != hal::NextOutcome::kSample) break;
  }
  const Status closed = rec.Close();
  std::printf("{\"world\":\"%s\",\"seed\":%llu,\"survey\":\"%s\",\"duration_s\":%.3f,",
              world.name.c_str(), static_cast<unsigned long long>(c.hal.seed), survey.c_str(),
              static_cast<double>(simhal.SimTimeUs()) * 1e-6);
  PrintStats(stdout, sensors);
  std::printf(
      ",\"survey_loops\":%u,\"collisions\":%u,\"distance_m\":%.3f,\"rays\":%llu,"
      "\"final_position_m\":[%.4f,%.4f,%.4f]",
      loops, simhal.CurrentStatus().collisions, path.distance_m,
      static_cast<unsigned long long>(simhal.RaysCast()), path.last.pose.x_m, path.last.pose.y_m,
      path.last.pose.z_m);
  if (!record.empty()) {
    std::printf(",\"log\":\"%s\",\"records\":%llu,\"bytes\":%llu", record.c_str(),
                static_cast<unsigned long long>(rec.Stats().records),
                static_cast<unsigned long long>(rec.Stats().bytes));
  }
  std::printf("}\n");
  if (!closed.ok()) {
    std::fprintf(stderr, "glossy sim: %s\n", closed.c_str());
    return firmware_app::kExitFailure;
  }
  return firmware_app::kExitOk;
}

}  // namespace glossy::tools
