// SPDX-License-Identifier: MIT
// Shared set-up of simulator tests: the default configuration and the tank world.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "config/config.hpp"
#include "hal/replay/log_format.hpp"
#include "hal/sim/sim_hal.hpp"
#include "hal/sim/world.hpp"

namespace glossy::testing {

/// The default configuration with `overrides` ("path=value").
inline config::Config DefaultConfig(std::vector<std::string> overrides = {}) {
  config::LoadOptions o;
  o.overrides = std::move(overrides);
  config::LoadResult r = config::LoadConfig(o);
  EXPECT_TRUE(r.ok()) << r.Message();
  return r.ok() ? *r.config : config::Config{};
}

/// The paper's tank (config/worlds/tank.json).
inline const hal::sim::World& TankWorld() {
  static const hal::sim::World world = [] {
    hal::sim::World w;
    Status s = hal::sim::LoadWorld(std::string(GLOSSY_SOURCE_DIR) + "/config/worlds/tank.json", w);
    EXPECT_TRUE(s.ok()) << s.c_str();
    return w;
  }();
  return world;
}

/// The bytes a sample would have in a log (for exact comparisons).
inline std::vector<std::byte> SampleBytes(const hal::SensorSample& s) {
  std::vector<std::byte> b(hal::replay::kMaxPayloadBytes + 16);
  hal::replay::RecordType type{};
  const std::size_t n = hal::replay::EncodeSample(s, b.data() + 16, type);
  const std::int64_t stamp = hal::StampOf(s);
  std::memcpy(b.data(), &stamp, 8);
  b[8] = static_cast<std::byte>(type);
  b.resize(16 + n);
  return b;
}

}  // namespace glossy::testing
