// SPDX-License-Identifier: MIT
#include "hal/from_config.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace glossy::hal {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::int64_t PeriodUs(double rate_hz, std::int64_t step_us) {
  const auto steps =
      std::max<std::int64_t>(1, std::llround(1e6 / rate_hz / static_cast<double>(step_us)));
  return steps * step_us;
}

}  // namespace

ValidationOptions ValidationFromConfig(const config::Config& c) {
  ValidationOptions v;
  v.beams_per_scan = static_cast<std::uint16_t>(c.capacities.beams_per_scan);
  v.water_density_kgm3 = c.hal.water_density_kgm3;
  v.atmospheric_pressure_pa = c.hal.atmospheric_pressure_pa;
  return v;
}

SonarFan SonarFanFromConfig(const config::Config& c) {
  SonarFan f;
  f.beam_count = static_cast<std::uint16_t>(c.capacities.beams_per_scan);
  f.fov_rad = c.hal.sonar.fov_deg * kDeg;
  f.beam_width_rad = c.hal.sonar.beam_width_deg * kDeg;
  f.min_range_m = c.hal.sonar.min_range_m;
  f.max_range_m = c.hal.sonar.max_range_m;
  f.mount = {c.hal.sonar.mount_position_m[0],     c.hal.sonar.mount_position_m[1],
             c.hal.sonar.mount_position_m[2],     c.hal.sonar.mount_rpy_deg[0] * kDeg,
             c.hal.sonar.mount_rpy_deg[1] * kDeg, c.hal.sonar.mount_rpy_deg[2] * kDeg};
  return f;
}

SensorPeriods SensorPeriodsFromConfig(const config::Config& c, std::int64_t step_us) {
  return {PeriodUs(c.hal.dvl_rate_hz, step_us), PeriodUs(c.hal.attitude_rate_hz, step_us),
          PeriodUs(c.hal.depth_rate_hz, step_us), PeriodUs(c.hal.sonar.rate_hz, step_us),
          PeriodUs(c.hal.status_rate_hz, step_us)};
}

}  // namespace glossy::hal
