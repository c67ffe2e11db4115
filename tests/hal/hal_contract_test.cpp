// SPDX-License-Identifier: MIT
// The HAL contract for the in-process backends: SimHal and ReplayHal.
#include "hal_contract.hpp"

#include <filesystem>

#include "hal/replay/recorder.hpp"
#include "hal/replay/replay_hal.hpp"
#include "hal/sim/surveys.hpp"
#include "sim_support.hpp"
#include "temp_path.hpp"

namespace glossy::testing {
namespace {

struct SimInstance {
  hal::sim::SimHal hal;
  explicit SimInstance(const hal::sim::SimOptions& o) : hal(TankWorld(), o) {}
  hal::SensorSource& sensors() { return hal; }
  hal::CommandSink& commands() { return hal; }
  std::int64_t timeout_us() const { return 100000; }
};

struct SimBackend {
  static constexpr const char* kName = "sim";
  static constexpr bool kReactsToCommands = true;
  std::unique_ptr<SimInstance> Make() {
    hal::sim::SimOptions o = hal::sim::SimOptionsFromConfig(DefaultConfig());
    o.duration_us = 120000000;
    return std::make_unique<SimInstance>(o);
  }
};

struct ReplayInstance {
  hal::replay::ReplayHal hal;
  explicit ReplayInstance(const hal::replay::ReplayOptions& o) : hal(o) {}
  hal::SensorSource& sensors() { return hal; }
  hal::CommandSink& commands() { return hal; }
  std::int64_t timeout_us() const { return 100000; }
};

struct ReplayBackend {
  static constexpr const char* kName = "replay";
  static constexpr bool kReactsToCommands = false;
  std::unique_ptr<ReplayInstance> Make() {
    const std::string path = TempPath("contract_replay.log").string();
    {
      const config::Config c = DefaultConfig();
      hal::sim::SimOptions o = hal::sim::SimOptionsFromConfig(c);
      o.duration_us = 30000000;
      hal::sim::SimHal simhal(TankWorld(), o);
      hal::replay::Recorder rec;
      EXPECT_TRUE(rec.Open(path, {hal::replay::kVersion, config::ConfigHash(c),
                                  hal::replay::LogSource::kSim})
                      .ok());
      static_cast<hal::SensorSource&>(simhal).SetObserver(&rec);
      simhal.SetTruthSink(&rec);
      hal::Trajectory t;
      EXPECT_TRUE(hal::sim::MakeSurvey("perimeter", TankWorld(), 0.3, t).ok());
      EXPECT_TRUE(static_cast<hal::CommandSink&>(simhal).Send(t).ok());
      hal::SensorSample s;
      while (simhal.Next(s, 0).outcome == hal::NextOutcome::kSample) {
      }
      EXPECT_TRUE(rec.Close().ok());
    }
    hal::replay::ReplayOptions ro;
    ro.validation = hal::sim::SimOptionsFromConfig(DefaultConfig()).validation;
    auto inst = std::make_unique<ReplayInstance>(ro);
    EXPECT_TRUE(inst->hal.Open(path).ok());
    return inst;
  }
};

using Backends = ::testing::Types<SimBackend, ReplayBackend>;
INSTANTIATE_TYPED_TEST_SUITE_P(InProcess, HalContract, Backends);

}  // namespace
}  // namespace glossy::testing
