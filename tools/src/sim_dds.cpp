// SPDX-License-Identifier: MIT
// glossy sim --dds: the vehicle process. Publishes the simulator's sensors on DDS at
// wall-clock pace (scaled by --time-scale) and follows the trajectories it receives.
#include "tools/sim_dds.hpp"

#include <time.h>

#include <atomic>
#include <csignal>
#include <cstdio>

#include "firmware_app/startup.hpp"
#include "hal/dds/dds_hal.hpp"
#include "hal/replay/recorder.hpp"
#include "mapping/from_config.hpp"
#include "planning/from_config.hpp"

namespace glossy::tools {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) { g_stop.store(true); }

void SleepUntil(std::int64_t wall_us, const hal::SteadyClock& clock) {
  for (;;) {
    const std::int64_t wait = wall_us - clock.NowUs();
    if (wait <= 0 || g_stop.load()) return;
    const std::int64_t chunk = wait < 100000 ? wait : 100000;
    timespec ts{0, static_cast<long>(chunk) * 1000};
    nanosleep(&ts, nullptr);
  }
}

}  // namespace

int RunSimDds(const config::Config& c, const hal::sim::World& world, hal::sim::SimOptions o,
              const hal::Trajectory& plan, const SimDdsOptions& dds) {
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  hal::SteadyClock clock;
  hal::dds::DdsVehicleLink link(hal::dds::DdsOptionsFromConfig(c));
  if (Status s = link.Open(); !s.ok()) {
    std::fprintf(stderr, "glossy sim: %s\n", s.c_str());
    return firmware_app::kExitFailure;
  }
  if (dds.wait_subscriber_s > 0) {
    const std::int64_t until =
        clock.NowUs() + static_cast<std::int64_t>(dds.wait_subscriber_s * 1e6);
    while (link.SonarSubscribers() == 0 && clock.NowUs() < until && !g_stop.load()) {
      timespec ts{0, 10000000};
      nanosleep(&ts, nullptr);
    }
    // Discovery is two-way: our writer has matched the reader, but the reader may not have
    // matched our writer yet, and best-effort samples it gets from a writer it does not know are
    // dropped without a trace (nothing counts a scan missing before the first one it receives).
    // Half a second covers the other half of the exchange on loopback.
    if (link.SonarSubscribers() > 0) {
      timespec settle{0, 500000000};
      nanosleep(&settle, nullptr);
    }
  }
  // Stamps are CLOCK_MONOTONIC, shared by every process of the machine: a restarted vehicle
  // continues forward in time (at --time-scale 1).
  const std::int64_t wall0 = clock.NowUs();
  o.start_stamp_us = wall0;
  // `malformed` spoils what the vehicle publishes, after the simulator's own HAL boundary (which
  // would refuse the samples): the other end's boundary is the one on trial.
  config::SimFaults malformed, kept;
  for (std::size_t i = 0; i < o.faults.count; ++i) {
    config::SimFaults& to =
        o.faults.items[i].kind == config::SimFaultKind::kMalformed ? malformed : kept;
    to.items[to.count++] = o.faults.items[i];
  }
  o.faults = kept;
  hal::sim::SimHal simhal(world, o);
  hal::SensorSource& sensors = simhal;
  hal::CommandSink& commands = simhal;
  hal::replay::Recorder rec;
  if (!dds.record.empty()) {
    if (Status s = rec.Open(dds.record, {hal::replay::kVersion, config::ConfigHash(c),
                                         hal::replay::LogSource::kSim});
        !s.ok()) {
      std::fprintf(stderr, "glossy sim: %s\n", s.c_str());
      return firmware_app::kExitFailure;
    }
    sensors.SetObserver(&rec);
    commands.SetObserver(&rec);
    simhal.SetTruthSink(&rec);
  }
  std::uint64_t published[hal::kStreamCount] = {};
  std::uint64_t spoiled[hal::kStreamCount][hal::kRejectReasonCount] = {};
  std::uint64_t spoiled_count[hal::kStreamCount] = {};
  std::uint64_t publish_errors = 0, commands_received = 0, commands_rejected = 0;
  bool external = false;
  std::uint32_t loops = 0;
  hal::SensorSample s;
  while (!g_stop.load()) {
    hal::Trajectory cmd;
    if (link.TakeCommand(cmd)) {
      ++commands_received;
      external = true;
      if (Status st = commands.Send(cmd); !st.ok()) {
        ++commands_rejected;
        std::fprintf(stderr, "glossy sim: rejected command: %s\n", st.c_str());
      }
    }
    if (!external && simhal.CurrentStatus().idle) {
      hal::Trajectory t = plan;
      t.id = ++loops;
      t.stamp_us = o.start_stamp_us + simhal.SimTimeUs();
      (void)commands.Send(t);
    }
    if (sensors.Next(s, 0).outcome != hal::NextOutcome::kSample) break;
    const double sim_us = static_cast<double>(hal::StampOf(s) - o.start_stamp_us);
    SleepUntil(wall0 + static_cast<std::int64_t>(sim_us / dds.time_scale), clock);
    if (g_stop.load()) break;
    const auto k = static_cast<std::size_t>(hal::StreamOf(s));
    int spoiled_for = -1;  // the reason the receiver must refuse it for, when spoiled
    // Simulated time as the simulator's own faults see it (time_jump moves the stamps only).
    if (config::ActiveFault(malformed, config::SimFaultKind::kMalformed,
                            static_cast<double>(simhal.SimTimeUs()) * 1e-6) != nullptr &&
        hal::sim::MalformDue(s)) {
      spoiled_for = static_cast<int>(hal::sim::Malform(s, spoiled_count[k]++));
    }
    if (link.Publish(s).ok()) {
      ++published[k];
      if (spoiled_for >= 0) ++spoiled[k][static_cast<std::size_t>(spoiled_for)];
    } else {
      ++publish_errors;
    }
  }
  (void)rec.Close();
  std::printf(
      "{\"mode\":\"dds\",\"world\":\"%s\",\"seed\":%llu,\"sim_time_s\":%.3f,\"published\":{",
      world.name.c_str(), static_cast<unsigned long long>(o.seed),
      static_cast<double>(simhal.SimTimeUs()) * 1e-6);
  for (int k = 0; k < hal::kStreamCount; ++k) {
    std::printf("%s\"%s\":%llu", k == 0 ? "" : ",", hal::StreamName(static_cast<hal::Stream>(k)),
                static_cast<unsigned long long>(published[k]));
  }
  // What was spoiled, per stream and the reason the receiver must give.
  std::printf("},\"malformed\":{");
  for (int k = 0; k < hal::kStreamCount; ++k) {
    std::printf("%s\"%s\":{", k == 0 ? "" : ",", hal::StreamName(static_cast<hal::Stream>(k)));
    for (int r = 0; r < hal::kRejectReasonCount; ++r) {
      std::printf("%s\"%s\":%llu", r == 0 ? "" : ",",
                  hal::RejectReasonName(static_cast<hal::RejectReason>(r)),
                  static_cast<unsigned long long>(spoiled[k][r]));
    }
    std::printf("}");
  }
  std::printf(
      "},\"publish_errors\":%llu,\"commands_received\":%llu,\"commands_rejected\":%llu,"
      "\"collisions\":%u,\"stopped_by_signal\":%s}\n",
      static_cast<unsigned long long>(publish_errors),
      static_cast<unsigned long long>(commands_received),
      static_cast<unsigned long long>(commands_rejected), simhal.CurrentStatus().collisions,
      g_stop.load() ? "true" : "false");
  std::fflush(stdout);
  return publish_errors == 0 ? firmware_app::kExitOk : firmware_app::kExitFailure;
}

}  // namespace glossy::tools
