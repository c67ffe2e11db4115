// SPDX-License-Identifier: MIT
#pragma once

#include <cstdint>

#include "config/config.hpp"
#include "hal/interfaces.hpp"
#include "hal/messages.hpp"

namespace glossy::hal {

/// Sample validation for every backend: the configured beam count (capacities.beams_per_scan)
/// and the water for depth from pressure (hal.water_density_kgm3, hal.atmospheric_pressure_pa).
[[nodiscard]] ValidationOptions ValidationFromConfig(const config::Config& c);

/// The profiling sonar's fan and mount (hal.sonar.*, capacities.beams_per_scan).
[[nodiscard]] SonarFan SonarFanFromConfig(const config::Config& c);

/// The vehicle's nominal sample periods (hal.*_rate_hz, hal.sonar.rate_hz), in microseconds.
struct SensorPeriods {
  std::int64_t dvl_us = 0;
  std::int64_t attitude_us = 0;
  std::int64_t depth_us = 0;
  std::int64_t sonar_us = 0;
  std::int64_t status_us = 0;
};

/// The nominal periods of the configured rates, each rounded to a whole multiple of `step_us`
/// (1: to the microsecond; the simulator passes its physics step).
[[nodiscard]] SensorPeriods SensorPeriodsFromConfig(const config::Config& c,
                                                    std::int64_t step_us = 1);

}  // namespace glossy::hal
