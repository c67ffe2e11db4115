// SPDX-License-Identifier: MIT
#include "hal/dds/dds_hal.hpp"
#include "hal/from_config.hpp"

namespace glossy::hal::dds {

DdsOptions DdsOptionsFromConfig(const config::Config& c) {
  // The vehicle's nominal rates (hal.*), never the simulator's options: a live vehicle has none.
  const hal::SensorPeriods periods = hal::SensorPeriodsFromConfig(c);
  DdsOptions d;
  d.config_file = c.hal.dds_config_file;
  d.domain_id = static_cast<std::uint32_t>(c.hal.dds_domain_id);
  d.history_depth = static_cast<std::uint32_t>(c.queues.sonar_depth);
  d.attitude_period_us = periods.attitude_us;
  d.depth_period_us = periods.depth_us;
  d.sonar_period_us = periods.sonar_us;
  d.validation = hal::ValidationFromConfig(c);
  d.fan = hal::SonarFanFromConfig(c);
  return d;
}

}  // namespace glossy::hal::dds
